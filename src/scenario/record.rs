//! Turns one control step (input, output, sim snapshot) into the logged records.
use nalgebra::{DMatrix, DVector, Vector3};

use crate::control::{ControlInput, ControlOutput};
use crate::log::{ContactRecord, DesiredPointRecord, DynamicsFrame, StepFrame};
use crate::model::RobotSpec;
use crate::sim::Snapshot;

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn vec(v: &DVector<f64>) -> Vec<f64> {
    v.iter().copied().collect()
}

/// The step record of one control step.
pub fn step_frame(
    step: u64,
    robot: &RobotSpec,
    input: &ControlInput,
    out: &ControlOutput,
    snap: &Snapshot,
) -> StepFrame {
    let desired = &out.sets;
    let mut contacts: Vec<ContactRecord> = input
        .contacts
        .iter()
        .map(|c| ContactRecord {
            link: c.link,
            link_name: robot.links[c.link].name.clone(),
            pos: v3(&c.pos),
            normal: v3(&c.normal),
            force: c.force,
            desired: desired.c_and_d.contains(&c.link),
        })
        .collect();
    contacts.sort_by_key(|c| c.link);
    StepFrame {
        step,
        t: input.t,
        q: vec(&input.q),
        qd: vec(&input.qd),
        tau: vec(&out.tau),
        tau_c: vec(&out.tau_c),
        tau_d: vec(&out.tau_d),
        tau_r: vec(&out.tau_r),
        tau_e: vec(&out.tau_e),
        tau_null: vec(&out.tau_null),
        tau_limits: vec(&out.tau_limits),
        tau_bias: vec(&out.tau_bias),
        contacts,
        c_and_d: out.sets.c_and_d.clone(),
        c_minus_d: out.sets.c_minus_d.clone(),
        d_minus_c: out.sets.d_minus_c.clone(),
        blocking: out.blocking.clone(),
        k: out.sets.k.clone(),
        desired_points: out
            .desired_points
            .iter()
            .map(|d| DesiredPointRecord {
                link: d.link,
                pos: v3(&d.pos),
                reference: v3(&d.reference),
                velocity: v3(&d.velocity),
            })
            .collect(),
        ee_pos: v3(&input.ee.pos),
        ee_quat: crate::sim::quat_of(&input.ee.rot),
        ee_ref_pos: v3(&out.ee_ref_pos),
        ee_ref_quat: crate::sim::quat_of(&out.ee_ref_rot),
        median_normal: out.median_normal.map(|n| v3(&n)).unwrap_or([0.0; 3]),
        waypoint: out.waypoint,
        phase: out.phase.name().to_string(),
        object_pos: snap.object_pos,
        object_quat: snap.object_quat,
        guard: None,
    }
}

/// The dynamics record of one control step.
pub fn dynamics_frame(step: u64, input: &ControlInput, out: &ControlOutput) -> DynamicsFrame {
    let m: &DMatrix<f64> = &input.mass;
    let n = m.nrows();
    DynamicsFrame {
        step,
        t: input.t,
        n,
        mass: (0..n)
            .flat_map(|r| (0..n).map(move |c| m[(r, c)]))
            .collect(),
        j_c_and_d: out.rows_c_and_d.iter().map(vec).collect(),
        j_c_minus_d: out.rows_c_minus_d.iter().map(vec).collect(),
        tau0: vec(&out.tau0),
        n_tau0: vec(&out.tau_null),
    }
}

/// The guard's record of one step: `None` when it passed the controller's torque unchanged
/// from fresh data and `always` is false (a simulated run records only interventions; a robot
/// run records every step, since a replay needs its sensor ages).
pub fn guard_record(
    step: &crate::safety::GuardStep,
    tau_controller: &[f64],
    sensor_age: f64,
    deadline_missed: bool,
    command: &[f64],
    always: bool,
) -> Option<crate::log::GuardRecord> {
    let quiet = step.interventions.is_empty()
        && step.state == crate::safety::GuardState::Running
        && sensor_age == 0.0
        && !deadline_missed;
    if quiet && !always {
        return None;
    }
    let same = tau_controller
        .iter()
        .zip(command)
        .all(|(a, b)| a.to_bits() == b.to_bits());
    Some(crate::log::GuardRecord {
        state: step.state.name().to_string(),
        interventions: step.interventions.names(),
        sensor_age,
        deadline_missed,
        tau_controller: if same {
            Vec::new()
        } else {
            tau_controller.to_vec()
        },
    })
}
