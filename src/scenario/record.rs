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
    let mut frame = StepFrame::default();
    step_frame_into(&mut frame, step, robot, input, out, snap);
    frame
}

/// [`step_frame`] into `frame`, reusing its buffers (a frame the log writer handed back):
/// no allocation once they have grown to the run's sizes. Every field is overwritten but
/// `guard`, which is cleared.
pub fn step_frame_into(
    frame: &mut StepFrame,
    step: u64,
    robot: &RobotSpec,
    input: &ControlInput,
    out: &ControlOutput,
    snap: &Snapshot,
) {
    let set = |dst: &mut Vec<f64>, src: &DVector<f64>| {
        dst.clear();
        dst.extend_from_slice(src.as_slice());
    };
    let desired = &out.sets;
    let contacts = &mut frame.contacts;
    contacts.truncate(input.contacts.len());
    for (i, c) in input.contacts.iter().enumerate() {
        let name = &robot.links[c.link].name;
        let record = ContactRecord {
            link: c.link,
            link_name: String::new(),
            pos: v3(&c.pos),
            normal: v3(&c.normal),
            force: c.force,
            desired: desired.c_and_d.contains(&c.link),
        };
        match contacts.get_mut(i) {
            Some(r) => {
                let mut link_name = std::mem::take(&mut r.link_name);
                link_name.clone_from(name);
                *r = ContactRecord {
                    link_name,
                    ..record
                };
            }
            None => contacts.push(ContactRecord {
                link_name: name.clone(),
                ..record
            }),
        }
    }
    contacts.sort_by_key(|c| c.link);
    frame.step = step;
    frame.t = input.t;
    set(&mut frame.q, &input.q);
    set(&mut frame.qd, &input.qd);
    set(&mut frame.tau, &out.tau);
    set(&mut frame.tau_c, &out.tau_c);
    set(&mut frame.tau_d, &out.tau_d);
    set(&mut frame.tau_r, &out.tau_r);
    set(&mut frame.tau_e, &out.tau_e);
    set(&mut frame.tau_null, &out.tau_null);
    set(&mut frame.tau_limits, &out.tau_limits);
    set(&mut frame.tau_bias, &out.tau_bias);
    frame.c_and_d.clone_from(&out.sets.c_and_d);
    frame.c_minus_d.clone_from(&out.sets.c_minus_d);
    frame.d_minus_c.clone_from(&out.sets.d_minus_c);
    frame.blocking.clone_from(&out.blocking);
    frame.k.clone_from(&out.sets.k);
    frame.desired_points.clear();
    frame
        .desired_points
        .extend(out.desired_points.iter().map(|d| DesiredPointRecord {
            link: d.link,
            pos: v3(&d.pos),
            reference: v3(&d.reference),
            velocity: v3(&d.velocity),
        }));
    frame.ee_pos = v3(&input.ee.pos);
    frame.ee_quat = crate::sim::quat_of(&input.ee.rot);
    frame.ee_ref_pos = v3(&out.ee_ref_pos);
    frame.ee_ref_quat = crate::sim::quat_of(&out.ee_ref_rot);
    frame.median_normal = out.median_normal.map(|n| v3(&n)).unwrap_or([0.0; 3]);
    frame.waypoint = out.waypoint;
    frame.phase.clear();
    frame.phase.push_str(out.phase.name());
    frame.object_pos = snap.object_pos;
    frame.object_quat = snap.object_quat;
    frame.guard = None;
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
