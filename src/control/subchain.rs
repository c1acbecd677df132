//! Running a controller on part of the robot: the hand alone, with the arm treated as the
//! hand's fixed base (Exp 2, where the arm is position-controlled and the hand controller
//! must not move it). [`SubChain`] maps a full input to the sub-robot's input (the joints'
//! block of M, their bias, the Jacobians' columns) and the sub-robot's torques back.
use std::ops::Range;

use nalgebra::{DMatrix, DVector};

use super::{ControlInput, PointKinematics};
use crate::model::{LinkPart, RobotSpec};

/// A contiguous range of joints and the links they move.
#[derive(Debug, Clone, PartialEq)]
pub struct SubChain {
    joints: Range<usize>,
    /// For each sub-robot link, its index in the full robot.
    links: Vec<usize>,
    /// For each full-robot link, its index in the sub-robot (None when dropped).
    link_of: Vec<Option<usize>>,
    spec: RobotSpec,
    full_dof: usize,
}

impl SubChain {
    /// The hand of `spec`: every joint after the arm, every link but the arm's.
    pub fn hand(spec: &RobotSpec) -> Self {
        let joints = spec.n_arm..spec.dof();
        let mut links = Vec::new();
        let mut link_of = vec![None; spec.links.len()];
        let mut sub = spec.clone();
        sub.links.clear();
        for (i, l) in spec.links.iter().enumerate() {
            if matches!(l.part, LinkPart::Arm(_)) {
                continue;
            }
            let mut l = l.clone();
            l.chain = l
                .chain
                .iter()
                .filter(|&&j| joints.contains(&j))
                .map(|&j| j - joints.start)
                .collect();
            link_of[i] = Some(links.len());
            links.push(i);
            sub.links.push(l);
        }
        sub.joints = spec.joints[joints.clone()].to_vec();
        sub.n_arm = 0;
        Self {
            joints,
            links,
            link_of,
            spec: sub,
            full_dof: spec.dof(),
        }
    }

    /// The sub-robot's structure.
    pub fn spec(&self) -> &RobotSpec {
        &self.spec
    }

    /// Index in the full robot of sub-robot link `l`.
    pub fn full_link(&self, l: usize) -> usize {
        self.links[l]
    }

    /// Index in the sub-robot of full-robot link `l`.
    pub fn sub_link(&self, l: usize) -> Option<usize> {
        self.link_of.get(l).copied().flatten()
    }

    fn columns(&self, m: &DMatrix<f64>) -> DMatrix<f64> {
        m.columns(self.joints.start, self.joints.len()).into_owned()
    }

    /// The sub-robot's input: its block of M and bias, the Jacobian columns of its joints,
    /// the contacts and desired points on its links. The end-effector Jacobian is kept
    /// (restricted) so that a task on it still type-checks; for the hand it is zero.
    pub fn restrict(&self, input: &ControlInput) -> ControlInput {
        let r = self.joints.clone();
        let n = r.len();
        let contacts = input
            .contacts
            .iter()
            .filter_map(|c| {
                let l = self.sub_link(c.link)?;
                let mut c = c.clone();
                c.link = l;
                c.jac = self.columns(&c.jac);
                Some(c)
            })
            .collect();
        let points = self
            .links
            .iter()
            .map(|&full| {
                input
                    .points
                    .get(full)
                    .and_then(|p| p.as_ref())
                    .map(|p| PointKinematics {
                        pos: p.pos,
                        jac: self.columns(&p.jac),
                    })
            })
            .collect();
        let mut ee = input.ee.clone();
        ee.jac = self.columns(&input.ee.jac);
        ControlInput {
            t: input.t,
            q: input.q.rows(r.start, n).into_owned(),
            qd: input.qd.rows(r.start, n).into_owned(),
            mass: input.mass.view((r.start, r.start), (n, n)).into_owned(),
            bias: input.bias.rows(r.start, n).into_owned(),
            contacts,
            points,
            ee,
            desired: input
                .desired
                .iter()
                .filter_map(|&l| self.sub_link(l))
                .collect(),
        }
    }

    /// A sub-robot torque vector placed in a full-robot vector (zeros elsewhere).
    pub fn expand(&self, tau: &DVector<f64>) -> DVector<f64> {
        let mut out = DVector::zeros(self.full_dof);
        out.rows_mut(self.joints.start, self.joints.len())
            .copy_from(tau);
        out
    }

    /// Sub-robot link indices mapped back to full-robot indices.
    pub fn expand_links(&self, links: &[usize]) -> Vec<usize> {
        links.iter().map(|&l| self.links[l]).collect()
    }

    /// Sub-robot joint indices mapped back to full-robot indices.
    pub fn expand_joints(&self, joints: &[usize]) -> Vec<usize> {
        joints.iter().map(|&j| j + self.joints.start).collect()
    }
}
