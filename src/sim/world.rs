//! [`Sim`]: one MuJoCo model and data with the robot's joints, actuators, links and sites
//! resolved once, and the per-step conversions between MuJoCo and the controller.
//!
//! Step protocol (one control period):
//! 1. [`Sim::read_skin`]: contacts and forces of the last constraint solve (the skin has one
//!    control period of latency, like a real sensor);
//! 2. [`Sim::step1`]: kinematics, inertia and bias forces at the current state;
//! 3. [`Sim::control_input`], the controller, [`Sim::apply`];
//! 4. [`Sim::step2`]: actuation, constraint solve and integration.
use mujoco_rs::prelude::*;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::tekscan::{read_patches, LinkFrame};
use super::{
    merge_contacts, BodyState, RawContact, SensorKind, SimError, SkinContact, SkinOptions,
};
use crate::control::{Contact, ControlInput, PointKinematics};
use crate::log::BodyPose;
use crate::model::RobotSpec;

/// Robot and object state at one instant, in plain data.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulation time (s).
    pub t: f64,
    /// Joint positions of the robot (rad).
    pub q: Vec<f64>,
    /// Joint velocities of the robot (rad/s).
    pub qd: Vec<f64>,
    /// Object position (m), zero when there is no object body.
    pub object_pos: [f64; 3],
    /// Object orientation (w, x, y, z).
    pub object_quat: [f64; 4],
    /// End-effector position (m).
    pub ee_pos: [f64; 3],
    /// End-effector orientation (w, x, y, z).
    pub ee_quat: [f64; 4],
}

/// MuJoCo's warning kinds (`mjtWarning`), as [`Sim::warning_counts`] orders them.
pub const WARNING_NAMES: [&str; 8] = [
    "inertia too small",
    "contact buffer full",
    "constraint buffer full",
    "visual geom buffer full",
    "bad qpos",
    "bad qvel",
    "bad qacc",
    "bad ctrl",
];

/// A MuJoCo world with the robot resolved.
pub struct Sim {
    data: MjData<Box<MjModel>>,
    robot: RobotSpec,
    qpos_adr: Vec<usize>,
    dof_adr: Vec<usize>,
    actuator: Vec<usize>,
    body_link: Vec<Option<usize>>,
    link_body: Vec<usize>,
    center_site: Vec<usize>,
    ee_site: usize,
    object_body: Option<usize>,
    skin: SkinOptions,
    patches: Vec<super::tekscan::Patch>,
    skin_rng: ChaCha8Rng,
    /// Where each nonzero of MuJoCo's sparse M (CSR, rows up to the diagonal) that couples
    /// two robot joints goes in the robot's n×n mass matrix: (index in M, the two
    /// column-major positions (r, c) and (c, r)). The pattern is the model's, fixed.
    mass_map: Vec<(usize, usize, usize)>,
    /// Scratch of [`mj_jac_into`]: MuJoCo's positional and rotational Jacobians
    /// (3×nv each, row-major).
    jacp_buf: Vec<f64>,
    jacr_buf: Vec<f64>,
    /// [`Sim::contact_census`] of the contacts the last [`Sim::read_skin`] read.
    census: (usize, usize),
}

fn find(
    model: &MjModel,
    kind: MjtObjBase,
    label: &'static str,
    name: &str,
) -> Result<usize, SimError> {
    model
        .name_to_id(kind, name)
        .ok_or_else(|| SimError::Missing {
            kind: label,
            name: name.to_string(),
        })
}

/// Row-major 3×3 MuJoCo matrix to nalgebra.
fn mat3(m: &[f64; 9]) -> Matrix3<f64> {
    Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8])
}

/// Rotation matrix to a (w, x, y, z) quaternion.
pub fn quat_of(r: &Matrix3<f64>) -> [f64; 4] {
    let rot = nalgebra::Rotation3::from_matrix_unchecked(*r);
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&rot);
    [q.w, q.i, q.j, q.k]
}

/// [`Sim::mass_map`] of a model whose robot joint `r` is MuJoCo dof `dof_adr[r]`.
fn mass_map(data: &MjData<Box<MjModel>>, dof_adr: &[usize]) -> Vec<(usize, usize, usize)> {
    let m = data.model();
    let nv = m.ffi().nv as usize;
    let n = dof_adr.len();
    let mut robot_of_dof = vec![None; nv];
    for (r, &d) in dof_adr.iter().enumerate() {
        robot_of_dof[d] = Some(r);
    }
    let (rownnz, rowadr, colind) = (m.m_rownnz(), m.m_rowadr(), m.m_colind());
    let mut map = Vec::new();
    for (i, ri) in robot_of_dof.iter().enumerate() {
        let Some(ri) = *ri else { continue };
        let start = rowadr[i] as usize;
        for k in start..start + rownnz[i] as usize {
            if let Some(rj) = robot_of_dof[colind[k] as usize] {
                map.push((k, ri + rj * n, rj + ri * n));
            }
        }
    }
    map
}

/// MuJoCo's positional Jacobian of `point` on `body` into `jacp` and, when given, its
/// rotational one into `jacr`: over all of the model's dofs, 3×nv each, row-major.
fn mj_jac_into(
    data: &MjData<Box<MjModel>>,
    point: &Vector3<f64>,
    body: usize,
    jacp: &mut Vec<f64>,
    jacr: Option<&mut Vec<f64>>,
) {
    let model = data.model().ffi();
    let nv = model.nv as usize;
    assert!(body < model.nbody as usize, "body {body} outside the model");
    jacp.resize(3 * nv, 0.0);
    let jacr = match jacr {
        Some(r) => {
            r.resize(3 * nv, 0.0);
            r.as_mut_ptr()
        }
        None => std::ptr::null_mut(),
    };
    let point = [point.x, point.y, point.z];
    // SAFETY: `mj_jac` writes 3×nv numbers to each non-null buffer and both hold 3×nv;
    // `body` is a body of this model (checked above); the data is the model's.
    unsafe {
        mujoco_rs::mujoco_c::mj_jac(
            model,
            data.ffi(),
            jacp.as_mut_ptr(),
            jacr,
            &point,
            body as i32,
        );
    }
}

impl Sim {
    /// Wraps a loaded model, resolving the robot's joints, actuators, links and sites.
    pub fn new(model: MjModel, robot: RobotSpec, skin: SkinOptions) -> Result<Self, SimError> {
        let mut qpos_adr = Vec::new();
        let mut dof_adr = Vec::new();
        let mut actuator = Vec::new();
        for j in &robot.joints {
            let id = find(&model, MjtObjBase::mjOBJ_JOINT, "joint", &j.name)?;
            if model.jnt_type()[id] != MjtJoint::mjJNT_HINGE {
                return Err(SimError::NotHinge(j.name.clone()));
            }
            qpos_adr.push(model.jnt_qposadr()[id] as usize);
            dof_adr.push(model.jnt_dofadr()[id] as usize);
            let a = find(&model, MjtObjBase::mjOBJ_ACTUATOR, "actuator", &j.name)?;
            actuator.push(a);
        }
        let nbody = model.ffi().nbody as usize;
        let mut body_link = vec![None; nbody];
        let mut link_body = Vec::new();
        let mut center_site = Vec::new();
        for (i, l) in robot.links.iter().enumerate() {
            let b = find(&model, MjtObjBase::mjOBJ_BODY, "body", &l.name)?;
            body_link[b] = Some(i);
            link_body.push(b);
            center_site.push(find(
                &model,
                MjtObjBase::mjOBJ_SITE,
                "site",
                &l.center_site,
            )?);
        }
        let ee_site = find(&model, MjtObjBase::mjOBJ_SITE, "site", &robot.ee_site)?;
        let object_body = model.name_to_id(MjtObjBase::mjOBJ_BODY, "object");
        let nv = model.ffi().nv as usize;
        let data = MjData::new(Box::new(model));
        let patches = super::tekscan::patches(&robot);
        let mass_map = mass_map(&data, &dof_adr);
        Ok(Self {
            data,
            robot,
            qpos_adr,
            dof_adr,
            actuator,
            body_link,
            link_body,
            center_site,
            ee_site,
            object_body,
            skin,
            patches,
            skin_rng: ChaCha8Rng::seed_from_u64(0),
            mass_map,
            jacp_buf: vec![0.0; 3 * nv],
            jacr_buf: vec![0.0; 3 * nv],
            census: (0, 0),
        })
    }

    /// [`Sim::new`] for a model that is only evaluated, never stepped: the kinematics and
    /// dynamics of a replay ([`Sim::set_state`], then [`Sim::control_input`]) or of a robot
    /// run. Collision detection is disabled (MuJoCo's `mjDSBL_CONTACT`): the contacts come
    /// from the log or the robot's skin, and nothing [`Sim::control_input`] reads (poses,
    /// Jacobians, M, the bias forces) depends on the simulator's own contacts, so the bits
    /// are those of the run, without the cost of the collision pass.
    pub fn kinematic(
        mut model: MjModel,
        robot: RobotSpec,
        skin: SkinOptions,
    ) -> Result<Self, SimError> {
        model.opt_mut().disableflags |= MjtDisableBit::mjDSBL_CONTACT as i32;
        Self::new(model, robot, skin)
    }

    /// The robot's structure.
    pub fn robot(&self) -> &RobotSpec {
        &self.robot
    }

    /// The MuJoCo model.
    pub fn model(&self) -> &MjModel {
        self.data.model()
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.data.time()
    }

    /// Sets the robot's joint positions, zeroes velocities and recomputes everything.
    pub fn set_joint_positions(&mut self, q: &[f64]) -> Result<(), SimError> {
        if q.len() != self.qpos_adr.len() {
            return Err(SimError::Dimension {
                what: "joint positions",
                expected: self.qpos_adr.len(),
                got: q.len(),
            });
        }
        for (k, &adr) in self.qpos_adr.iter().enumerate() {
            self.data.qpos_mut()[adr] = q[k];
        }
        self.data.qvel_mut().fill(0.0);
        self.data.forward();
        Ok(())
    }

    /// Sets the time and the robot's joint positions and velocities (the object keeps its
    /// state) and recomputes the position- and velocity-dependent quantities, exactly as
    /// [`Sim::step1`] does for the quantities [`Sim::control_input`] reads (and nothing
    /// else: the constraints, actuators and passive forces are not computed). This turns the
    /// simulator into the kinematics and dynamics model of a replay: given the same state,
    /// [`Sim::control_input`] gives the same bits as during the run.
    pub fn set_state(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<(), SimError> {
        for (what, v) in [("joint positions", q), ("joint velocities", qd)] {
            if v.len() != self.qpos_adr.len() {
                return Err(SimError::Dimension {
                    what,
                    expected: self.qpos_adr.len(),
                    got: v.len(),
                });
            }
        }
        if !t.is_finite() || q.iter().chain(qd).any(|x| !x.is_finite()) {
            return Err(SimError::NonFinite { t });
        }
        for (k, &adr) in self.qpos_adr.iter().enumerate() {
            self.data.qpos_mut()[adr] = q[k];
        }
        for (k, &adr) in self.dof_adr.iter().enumerate() {
            self.data.qvel_mut()[adr] = qd[k];
        }
        self.data.set_time(t);
        // The parts of `mj_fwdPosition` and `mj_fwdVelocity` that [`Sim::control_input`]
        // and the poses read, each as those two call it: poses and sites, the dofs' motion
        // axes (Jacobians), tendons, M; the velocity products and the bias torques. What a
        // replay never reads is left out: the factorisation of M, the constraints (joint
        // limits, and contacts where collision is on), the actuators' transmission and the
        // passive forces. `palpate golden check` holds the bits to the run's.
        self.data.kinematics();
        self.data.com_pos();
        self.data.tendon_comp();
        self.data.make_m();
        self.data.com_vel();
        let model: *const mujoco_rs::mujoco_c::mjModel = self.data.model().ffi();
        // SAFETY: the model is the data's and outlives the call; `mj_rne` writes nv numbers
        // to `qfrc_bias`, an nv-array of this data, and with `flg_acc` 0 it reads only the
        // state and the quantities computed above, never its output: this is the call of
        // `mj_fwdVelocity` (MuJoCo's own code passes the same pointer).
        unsafe {
            let data = self.data.ffi_mut();
            let bias = data.qfrc_bias;
            mujoco_rs::mujoco_c::mj_rne(model, data, 0, bias);
        }
        Ok(())
    }

    /// The deepest robot–environment penetration of the current state: `(link, depth)`
    /// with depth > 0 in metres, or `None` when nothing overlaps. Meaningful after a forward
    /// pass (`set_joint_positions` does one).
    pub fn deepest_penetration(&self) -> Option<(usize, f64)> {
        let geom_body = self.data.model().geom_bodyid();
        let ncon = self.data.ncon().max(0) as usize;
        self.data
            .contact()
            .iter()
            .take(ncon)
            .filter(|c| c.exclude == 0 && c.dist < 0.0)
            .filter_map(|c| {
                let (link, _) = self.robot_side(geom_body, c.geom1, c.geom2)?;
                Some((link, -c.dist))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
    }

    /// The extent `(min, max)` along the unit direction `dir` (world frame) of the colliding
    /// geoms of robot links `links` at the current kinematics: each geom's bounding box in
    /// its own frame (MuJoCo's `geom_aabb`, exact along a capsule's or a box's axes) carried
    /// into the world. `None` when the links have no colliding geom.
    pub fn links_extent(&self, links: &[usize], dir: &Vector3<f64>) -> Option<(f64, f64)> {
        let model = self.data.model();
        let (body, contype, conaff) = (
            model.geom_bodyid(),
            model.geom_contype(),
            model.geom_conaffinity(),
        );
        let (aabb, xpos, xmat) = (
            model.geom_aabb(),
            self.data.geom_xpos(),
            self.data.geom_xmat(),
        );
        let bodies: Vec<usize> = links
            .iter()
            .filter_map(|&l| self.link_body.get(l).copied())
            .collect();
        let mut out: Option<(f64, f64)> = None;
        for g in 0..body.len() {
            if (contype[g] | conaff[g]) == 0 || !bodies.contains(&(body[g] as usize)) {
                continue;
            }
            let r = mat3(&xmat[g]);
            let (c, s) = (&aabb[g][..3], &aabb[g][3..]);
            let centre = Vector3::from(xpos[g]) + r * Vector3::new(c[0], c[1], c[2]);
            let half: f64 = (0..3).map(|i| s[i] * r.column(i).dot(dir).abs()).sum();
            let mid = centre.dot(dir);
            let (lo, hi) = out.unwrap_or((f64::INFINITY, f64::NEG_INFINITY));
            out = Some((lo.min(mid - half), hi.max(mid + half)));
        }
        out
    }

    /// For a contact between geoms `g1` and `g2`: the robot link touching the environment
    /// and the sign that turns the contact normal (geom1 to geom2) into one from the link
    /// into the environment; `None` for contacts within the robot or the environment.
    fn robot_side(&self, geom_body: &[i32], g1: i32, g2: i32) -> Option<(usize, f64)> {
        let b1 = geom_body[g1 as usize] as usize;
        let b2 = geom_body[g2 as usize] as usize;
        match (self.body_link[b1], self.body_link[b2]) {
            (Some(l), None) => Some((l, 1.0)),
            (None, Some(l)) => Some((l, -1.0)),
            _ => None,
        }
    }

    /// Raw robot–environment contacts of the last solve.
    pub fn raw_contacts(&self) -> Vec<RawContact> {
        let model = self.data.model();
        let geom_body = model.geom_bodyid();
        let ncon = self.data.ncon().max(0) as usize;
        let mut out = Vec::new();
        for (i, c) in self.data.contact().iter().enumerate().take(ncon) {
            if c.exclude != 0 || c.efc_address < 0 {
                continue;
            }
            let Some((link, sign)) = self.robot_side(geom_body, c.geom1, c.geom2) else {
                continue;
            };
            let f = self.data.contact_force(i);
            // The contact frame's first row is the normal from geom1 to geom2.
            let n = Vector3::new(c.frame[0], c.frame[1], c.frame[2]) * sign;
            out.push(RawContact {
                link,
                pos: Vector3::new(c.pos[0], c.pos[1], c.pos[2]),
                normal: n,
                force: f[0].max(0.0),
            });
        }
        out
    }

    /// How the last solve's robot–environment contacts count under other conventions than
    /// the skin's (one per link above [`SkinOptions::threshold`]): `(entries, links)`, the
    /// simulator's contact entries with a positive normal force (one per colliding geom
    /// pair and point: the authors' count) and the links with any positive force.
    /// Counted from the contacts [`Sim::read_skin`] read last (the same solve), so the
    /// run loop does not collect them twice a step.
    pub fn contact_census(&self) -> (usize, usize) {
        self.census
    }

    /// [`Sim::contact_census`] of raw contacts.
    fn census_of(raw: &[RawContact]) -> (usize, usize) {
        let touching = raw.iter().filter(|c| c.force > 0.0);
        let entries = touching.clone().count();
        let mut links: Vec<usize> = touching.map(|c| c.link).collect();
        links.sort_unstable();
        links.dedup();
        (entries, links.len())
    }

    /// Seeds the skin's noise (the Tekscan taxels'); a run seeds it from its own seed.
    pub fn seed_skin(&mut self, seed: u64) {
        self.skin_rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// The skin's readings of the last constraint solve: one contact per link, from the
    /// perfect skin or the Tekscan patches ([`SkinOptions::sensor`]).
    pub fn read_skin(&mut self) -> Vec<SkinContact> {
        let raw = self.raw_contacts();
        self.census = Self::census_of(&raw);
        match self.skin.sensor {
            SensorKind::Perfect => merge_contacts(&raw, self.robot.links.len(), &self.skin),
            SensorKind::Tekscan => {
                let frames: Vec<LinkFrame> = self
                    .link_body
                    .iter()
                    .map(|&b| LinkFrame {
                        pos: Vector3::from(self.data.xpos()[b]),
                        rot: mat3(&self.data.xmat()[b]),
                    })
                    .collect();
                read_patches(
                    &self.patches,
                    &frames,
                    &raw,
                    &self.skin.tekscan,
                    &mut self.skin_rng,
                )
            }
        }
    }

    /// First half of a step: kinematics, inertia, bias forces at the current state.
    pub fn step1(&mut self) {
        self.data.step1();
    }

    /// Second half of a step: actuation, constraints, integration.
    pub fn step2(&mut self) -> Result<(), SimError> {
        self.data.step2();
        let t = self.data.time();
        if self
            .data
            .qpos()
            .iter()
            .chain(self.data.qvel())
            .any(|x| !x.is_finite())
        {
            return Err(SimError::Diverged { t });
        }
        Ok(())
    }

    /// MuJoCo's warnings raised so far, per kind, in `mjtWarning` order (see
    /// [`WARNING_NAMES`]).
    pub fn warning_counts(&self) -> Vec<u64> {
        self.data
            .warning()
            .iter()
            .map(|w| w.number.max(0) as u64)
            .collect()
    }

    /// [`Sim::warning_counts`] without allocating.
    pub fn warning_counts_iter(&self) -> impl Iterator<Item = u64> + '_ {
        self.data.warning().iter().map(|w| w.number.max(0) as u64)
    }

    /// Number of MuJoCo warnings raised so far (all kinds).
    pub fn warnings(&self) -> u64 {
        self.data
            .warning()
            .iter()
            .map(|w| w.number.max(0) as u64)
            .sum()
    }

    /// The robot's columns of a 3×nv row-major MuJoCo Jacobian into `dst`'s rows
    /// `row0..row0 + 3`.
    fn robot_columns(
        dof_adr: &[usize],
        nv: usize,
        src: &[f64],
        dst: &mut DMatrix<f64>,
        row0: usize,
    ) {
        let rows = dst.nrows();
        let (x, y, z) = (&src[..nv], &src[nv..2 * nv], &src[2 * nv..3 * nv]);
        // Column-major: column k of `dst` starts at k × rows.
        for (col, &d) in dst.as_mut_slice().chunks_exact_mut(rows).zip(dof_adr) {
            col[row0] = x[d];
            col[row0 + 1] = y[d];
            col[row0 + 2] = z[d];
        }
    }

    /// The positional Jacobian (3×N, the robot's dofs) of `point` on `body` into `dst`,
    /// resized if it is not 3×N.
    fn point_jacobian_into(&mut self, point: &Vector3<f64>, body: usize, dst: &mut DMatrix<f64>) {
        let nv = self.data.model().ffi().nv as usize;
        let n = self.dof_adr.len();
        if dst.shape() != (3, n) {
            *dst = DMatrix::zeros(3, n);
        }
        mj_jac_into(&self.data, point, body, &mut self.jacp_buf, None);
        Self::robot_columns(&self.dof_adr, nv, &self.jacp_buf, dst, 0);
    }

    /// The controller's input at the current state (call after [`Sim::step1`]).
    pub fn control_input(&mut self, skin: &[SkinContact], desired: &[usize]) -> ControlInput {
        let mut input = ControlInput::default();
        self.control_input_into(skin, desired, &mut input);
        input
    }

    /// [`Sim::control_input`] into `input`, reusing its storage: once `input` has held a
    /// step with as many contacts and desired points, this allocates nothing. The values
    /// are the same bits as [`Sim::control_input`]'s.
    pub fn control_input_into(
        &mut self,
        skin: &[SkinContact],
        desired: &[usize],
        input: &mut ControlInput,
    ) {
        let n = self.dof_adr.len();
        let nv = self.data.model().ffi().nv as usize;
        input.t = self.data.time();
        let (qpos, qvel, bias) = (self.data.qpos(), self.data.qvel(), self.data.qfrc_bias());
        let gather = |dst: &mut DVector<f64>, src: &[f64], adr: &[usize]| {
            if dst.len() != n {
                *dst = DVector::zeros(n);
            }
            for (d, &a) in dst.iter_mut().zip(adr) {
                *d = src[a];
            }
        };
        gather(&mut input.q, qpos, &self.qpos_adr);
        gather(&mut input.qd, qvel, &self.dof_adr);
        gather(&mut input.bias, bias, &self.dof_adr);
        // M's robot block straight from MuJoCo's sparse M (CSR, each row's nonzeros up to
        // the diagonal: the dof and its ancestors), as `mj_fullM` would copy it into a dense
        // nv×nv matrix; the entries off the pattern are zero.
        if input.mass.shape() != (n, n) {
            input.mass = DMatrix::zeros(n, n);
        } else {
            // A contiguous fill (one memset), not nalgebra's element-by-element one.
            input.mass.as_mut_slice().fill(0.0);
        }
        let values = self.data.m();
        let mass = input.mass.as_mut_slice();
        for &(k, a, b) in &self.mass_map {
            mass[a] = values[k];
            mass[b] = values[k];
        }
        input.contacts.truncate(skin.len());
        for (k, s) in skin.iter().enumerate() {
            if k == input.contacts.len() {
                input.contacts.push(Contact {
                    link: s.link,
                    pos: s.pos,
                    normal: s.normal,
                    force: s.force,
                    jac: DMatrix::zeros(3, n),
                });
            }
            let c = &mut input.contacts[k];
            c.link = s.link;
            c.pos = s.pos;
            c.normal = s.normal;
            c.force = s.force;
            let mut jac = std::mem::take(&mut c.jac);
            self.point_jacobian_into(&s.pos, self.link_body[s.link], &mut jac);
            input.contacts[k].jac = jac;
        }
        let links = self.robot.links.len();
        input.points.resize(links, None);
        // Only the desired links' entries are kept (others are `None`, as the controller
        // may not read them); a kept entry's Jacobian storage is reused.
        for (l, p) in input.points.iter_mut().enumerate() {
            if !desired.contains(&l) {
                *p = None;
            }
        }
        for &l in desired {
            if l >= links {
                continue;
            }
            let x = self.data.site_xpos()[self.center_site[l]];
            let pos = Vector3::new(x[0], x[1], x[2]);
            let mut point = input.points[l].take().unwrap_or_else(|| PointKinematics {
                pos,
                jac: DMatrix::zeros(3, n),
            });
            point.pos = pos;
            self.point_jacobian_into(&pos, self.link_body[l], &mut point.jac);
            input.points[l] = Some(point);
        }
        let x = self.data.site_xpos()[self.ee_site];
        input.ee.pos = Vector3::new(x[0], x[1], x[2]);
        input.ee.rot = mat3(&self.data.site_xmat()[self.ee_site]);
        let ee_body = self.data.model().site_bodyid()[self.ee_site] as usize;
        if input.ee.jac.shape() != (6, n) {
            input.ee.jac = DMatrix::zeros(6, n);
        }
        let ee_pos = input.ee.pos;
        mj_jac_into(
            &self.data,
            &ee_pos,
            ee_body,
            &mut self.jacp_buf,
            Some(&mut self.jacr_buf),
        );
        Self::robot_columns(&self.dof_adr, nv, &self.jacp_buf, &mut input.ee.jac, 0);
        Self::robot_columns(&self.dof_adr, nv, &self.jacr_buf, &mut input.ee.jac, 3);
        input.desired.clear();
        input.desired.extend_from_slice(desired);
    }

    /// Position and orientation (world frame) of robot link `link`'s body at the current
    /// kinematics.
    pub fn link_pose(&self, link: usize) -> (Vector3<f64>, Matrix3<f64>) {
        let b = self.link_body[link];
        let p = self.data.xpos()[b];
        (Vector3::new(p[0], p[1], p[2]), mat3(&self.data.xmat()[b]))
    }

    /// The torque that holds the robot against gravity at the current positions (N·m, one
    /// per robot joint): `−Σ_b m_b J_bᵀ g` over every body's centre of mass, the gravity part
    /// of [`ControlInput::bias`] (which adds the Coriolis and centrifugal torques of the
    /// current velocities). Call after the kinematics are current (`step1`, `set_state`).
    pub fn gravity_torques(&self) -> Vec<f64> {
        let model = self.data.model();
        let g = model.opt().gravity;
        let nbody = model.ffi().nbody as usize;
        let nv = model.ffi().nv as usize;
        let mut tau = vec![0.0; self.dof_adr.len()];
        let mut full = Vec::new();
        let mut jp = DMatrix::zeros(3, self.dof_adr.len());
        for b in 1..nbody {
            let m = model.body_mass()[b];
            if m == 0.0 {
                continue;
            }
            let c = self.data.xipos()[b];
            mj_jac_into(
                &self.data,
                &Vector3::new(c[0], c[1], c[2]),
                b,
                &mut full,
                None,
            );
            Self::robot_columns(&self.dof_adr, nv, &full, &mut jp, 0);
            for (k, t) in tau.iter_mut().enumerate() {
                *t -= m * (jp[(0, k)] * g[0] + jp[(1, k)] * g[1] + jp[(2, k)] * g[2]);
            }
        }
        tau
    }

    /// Sets the actuator commands (N·m), one per robot joint.
    pub fn apply(&mut self, tau: &[f64]) -> Result<(), SimError> {
        if tau.len() != self.actuator.len() {
            return Err(SimError::Dimension {
                what: "torques",
                expected: self.actuator.len(),
                got: tau.len(),
            });
        }
        for (k, &a) in self.actuator.iter().enumerate() {
            self.data.ctrl_mut()[a] = tau[k];
        }
        Ok(())
    }

    /// Whether the object is a free body (held by a spring) rather than welded.
    pub fn object_is_free(&self) -> bool {
        self.object_body
            .is_some_and(|b| self.data.model().body_jntnum()[b] > 0)
    }

    /// The free object's state (body pose, centre-of-mass and angular velocity in the world
    /// frame); `None` for a static object.
    pub fn object_state(&self) -> Option<BodyState> {
        let b = self.object_body.filter(|_| self.object_is_free())?;
        let adr = self.data.model().body_dofadr()[b] as usize;
        let v = &self.data.qvel()[adr..adr + 6];
        let rot = mat3(&self.data.xmat()[b]);
        let pos = Vector3::from(self.data.xpos()[b]);
        let com = Vector3::from(self.data.xipos()[b]);
        // A free joint's velocity: linear of the body origin (world frame), angular in the
        // body frame.
        let w = rot * Vector3::new(v[3], v[4], v[5]);
        let com_vel = Vector3::new(v[0], v[1], v[2]) + w.cross(&(com - pos));
        Some(BodyState {
            pos,
            rot,
            com_vel,
            ang_vel: w,
        })
    }

    /// Sets the external force and torque on the free object at its centre of mass (world
    /// frame) for the next [`Sim::step2`]. Does nothing for a static object.
    pub fn set_object_wrench(&mut self, force: &Vector3<f64>, torque: &Vector3<f64>) {
        if let Some(b) = self.object_body.filter(|_| self.object_is_free()) {
            self.data.xfrc_applied_mut()[b] =
                [force.x, force.y, force.z, torque.x, torque.y, torque.z];
        }
    }

    /// The gravity vector of the model (m/s²).
    pub fn gravity(&self) -> Vector3<f64> {
        Vector3::from(self.data.model().opt().gravity)
    }

    /// The robot's and object's state.
    pub fn snapshot(&self) -> Snapshot {
        let (object_pos, object_quat) = match self.object_body {
            Some(b) => (self.data.xpos()[b], self.data.xquat()[b]),
            None => ([0.0; 3], [1.0, 0.0, 0.0, 0.0]),
        };
        let x = self.data.site_xpos()[self.ee_site];
        let rot = mat3(&self.data.site_xmat()[self.ee_site]);
        Snapshot {
            t: self.data.time(),
            q: self.qpos_adr.iter().map(|&a| self.data.qpos()[a]).collect(),
            qd: self.dof_adr.iter().map(|&a| self.data.qvel()[a]).collect(),
            object_pos,
            object_quat,
            ee_pos: x,
            ee_quat: quat_of(&rot),
        }
    }

    /// Poses of every named body, for the frame-transform channel.
    pub fn body_poses(&self) -> Vec<BodyPose> {
        let model = self.data.model();
        let nbody = model.ffi().nbody as usize;
        (1..nbody)
            .filter_map(|b| {
                let name = model.id_to_name(MjtObjBase::mjOBJ_BODY, b)?;
                Some(BodyPose {
                    name: name.to_string(),
                    pos: self.data.xpos()[b],
                    quat: self.data.xquat()[b],
                })
            })
            .collect()
    }
}

/// One simulator contact between a robot geom and an environment geom (the object's hulls,
/// the floor), as MuJoCo's solver left it: for diagnosing where a force comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactPair {
    /// The robot link.
    pub link: usize,
    /// The robot geom's name (empty when unnamed) and index.
    pub robot_geom: (String, usize),
    /// The environment geom's name (`object_geom<k>`, `floor`) and index.
    pub env_geom: (String, usize),
    /// Signed distance of the geoms (m; negative: penetration).
    pub dist: f64,
    /// Contact position (m).
    pub pos: Vector3<f64>,
    /// Unit normal from the robot geom into the environment geom.
    pub normal: Vector3<f64>,
    /// Normal force of the last solve (N; 0 for a contact outside the solver).
    pub force: f64,
}

impl Sim {
    /// The robot–environment contacts of the last forward pass or step, with their geoms,
    /// distances and normal forces ([`ContactPair`]), in MuJoCo's order.
    pub fn contact_pairs(&self) -> Vec<ContactPair> {
        let model = self.data.model();
        let geom_body = model.geom_bodyid();
        let ncon = self.data.ncon().max(0) as usize;
        let name = |g: i32| {
            let g = g as usize;
            let n = model.id_to_name(MjtObjBase::mjOBJ_GEOM, g).unwrap_or("");
            (n.to_string(), g)
        };
        let mut out = Vec::new();
        for (i, c) in self.data.contact().iter().enumerate().take(ncon) {
            if c.exclude != 0 {
                continue;
            }
            let Some((link, sign)) = self.robot_side(geom_body, c.geom1, c.geom2) else {
                continue;
            };
            let (rg, eg) = if sign > 0.0 {
                (c.geom1, c.geom2)
            } else {
                (c.geom2, c.geom1)
            };
            let force = if c.efc_address >= 0 {
                self.data.contact_force(i)[0].max(0.0)
            } else {
                0.0
            };
            out.push(ContactPair {
                link,
                robot_geom: name(rg),
                env_geom: name(eg),
                dist: c.dist,
                pos: Vector3::new(c.pos[0], c.pos[1], c.pos[2]),
                normal: Vector3::new(c.frame[0], c.frame[1], c.frame[2]) * sign,
                force,
            });
        }
        out
    }

    /// The summed normal force of the last solve's robot–environment contacts on each robot
    /// link into `out` (N, one entry per link, what the perfect skin reports before its
    /// threshold): without allocating, whatever the skin's sensor.
    pub fn link_forces_into(&self, out: &mut [f64]) {
        out.fill(0.0);
        let geom_body = self.data.model().geom_bodyid();
        let ncon = self.data.ncon().max(0) as usize;
        for (i, c) in self.data.contact().iter().enumerate().take(ncon) {
            if c.exclude != 0 || c.efc_address < 0 {
                continue;
            }
            let Some((link, _)) = self.robot_side(geom_body, c.geom1, c.geom2) else {
                continue;
            };
            if let Some(f) = out.get_mut(link) {
                *f += self.data.contact_force(i)[0].max(0.0);
            }
        }
    }
}

impl Sim {
    /// The visual description of every body's geoms, for the scene channel.
    pub fn scene_bodies(&self) -> Vec<crate::log::SceneBody> {
        use crate::log::{SceneBody, ScenePrimitive};
        let model = self.data.model();
        let nbody = model.ffi().nbody as usize;
        let mut bodies: Vec<SceneBody> = (0..nbody)
            .map(|b| SceneBody {
                name: if b == 0 {
                    "world".to_string()
                } else {
                    model
                        .id_to_name(MjtObjBase::mjOBJ_BODY, b)
                        .unwrap_or("")
                        .to_string()
                },
                primitives: Vec::new(),
            })
            .collect();
        let ngeom = model.ffi().ngeom as usize;
        for g in 0..ngeom {
            let s = model.geom_size()[g];
            let (kind, size) = match model.geom_type()[g] {
                MjtGeomBase::mjGEOM_SPHERE => ("sphere", [2.0 * s[0]; 3]),
                MjtGeomBase::mjGEOM_CAPSULE => ("capsule", [2.0 * s[0], 2.0 * s[0], 2.0 * s[1]]),
                MjtGeomBase::mjGEOM_CYLINDER => ("cylinder", [2.0 * s[0], 2.0 * s[0], 2.0 * s[1]]),
                MjtGeomBase::mjGEOM_BOX => ("box", [2.0 * s[0], 2.0 * s[1], 2.0 * s[2]]),
                MjtGeomBase::mjGEOM_ELLIPSOID => ("sphere", [2.0 * s[0], 2.0 * s[1], 2.0 * s[2]]),
                MjtGeomBase::mjGEOM_PLANE => ("box", [4.0, 4.0, 0.001]),
                MjtGeomBase::mjGEOM_MESH => ("mesh", [1.0; 3]),
                _ => continue,
            };
            let c = model.geom_rgba()[g];
            let b = model.geom_bodyid()[g] as usize;
            let triangles = if kind == "mesh" {
                mesh_triangles(model, model.geom_dataid()[g])
            } else {
                Vec::new()
            };
            bodies[b].primitives.push(ScenePrimitive {
                kind: kind.to_string(),
                pos: model.geom_pos()[g],
                quat: model.geom_quat()[g],
                size,
                rgba: [c[0] as f64, c[1] as f64, c[2] as f64, c[3] as f64],
                triangles,
            });
        }
        bodies.retain(|b| !b.name.is_empty() && !b.primitives.is_empty());
        bodies
    }
}

/// The triangles of MuJoCo mesh `id` (three corners each, in the mesh's frame, the geom's
/// frame of a mesh geom); none for an invalid id.
fn mesh_triangles(model: &MjModel, id: i32) -> Vec<[f64; 3]> {
    let Ok(m) = usize::try_from(id) else {
        return Vec::new();
    };
    if m >= model.ffi().nmesh as usize {
        return Vec::new();
    }
    let (va, fa) = (
        model.mesh_vertadr()[m] as usize,
        model.mesh_faceadr()[m] as usize,
    );
    let nf = model.mesh_facenum()[m] as usize;
    let verts = model.mesh_vert();
    model.mesh_face()[fa..fa + nf]
        .iter()
        .flat_map(|f| f.map(|k| verts[va + k as usize].map(f64::from)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{HandKind, ObjectMount, World};
    use rand::Rng;

    #[test]
    fn the_mass_matrix_is_the_robot_block_of_mujocos_dense_m_bit_for_bit() {
        // A free object adds six dofs of its own after the robot's, which the robot's block
        // must leave out; the dense M of `mj_fullM`, gathered, is the reference.
        let world = World::with_object(
            HandKind::Allegro,
            "sphere",
            [0.5, 0.0, 0.3],
            [1.0, 0.0, 0.0, 0.0],
        )
        .unwrap()
        .mounted(ObjectMount::Free);
        let robot = world.robot.clone();
        let mut sim = Sim::new(world.load().unwrap(), robot.clone(), Default::default()).unwrap();
        let nv = sim.data.model().ffi().nv as usize;
        assert_eq!(nv, robot.joints.len() + 6);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut input = ControlInput::default();
        for _ in 0..5 {
            let q: Vec<f64> = robot
                .joints
                .iter()
                .map(|j| j.lower + (j.upper - j.lower) * rng.gen::<f64>())
                .collect();
            let qd: Vec<f64> = q.iter().map(|_| rng.gen::<f64>() - 0.5).collect();
            sim.set_state(0.0, &q, &qd).unwrap();
            sim.control_input_into(&[], &[], &mut input);
            let mut dense = vec![0.0; nv * nv];
            sim.data.full_m(&mut dense).unwrap();
            let n = robot.joints.len();
            let mut zeros = 0;
            for r in 0..n {
                for c in 0..n {
                    let want = dense[sim.dof_adr[r] * nv + sim.dof_adr[c]];
                    let got = input.mass[(r, c)];
                    assert_eq!(got.to_bits(), want.to_bits(), "M[{r}, {c}]");
                    zeros += usize::from(want == 0.0);
                }
            }
            // The fingers do not couple: most of the block is off the tree's pattern.
            assert!(zeros > n * n / 3, "{zeros} zeros of {}", n * n);
        }
    }
}
