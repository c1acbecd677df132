//! The kinematic structure the controller needs: which joints are on which link's chain,
//! and, for Eq. 13, which joints share a chain with a given joint.
use crate::model::{LinkPart, RobotSpec};

/// Kinematic structure of a robot, precomputed from a [`RobotSpec`].
#[derive(Debug, Clone, PartialEq)]
pub struct Structure {
    /// Number of joints N.
    pub dof: usize,
    /// Number of arm joints (the first ones).
    pub n_arm: usize,
    /// For each link, the joints from the base to it (inclusive of its parent joint).
    pub chains: Vec<Vec<usize>>,
    /// For each link, its parent joint (None for links fixed to the base).
    pub parent: Vec<Option<usize>>,
    /// For each joint i, the set S_i of Eq. 13 as a mask: joints on any chain from the base
    /// through i to a tip (ancestors, i itself and descendants).
    pub same_chain: Vec<Vec<bool>>,
    /// Lower joint limits (rad).
    pub lower: Vec<f64>,
    /// Upper joint limits (rad).
    pub upper: Vec<f64>,
    /// Whether the joint limits are real (limit avoidance only applies to those).
    pub limited: Vec<bool>,
    /// Rest posture (rad).
    pub rest: Vec<f64>,
    /// Whether a link is a finger link (vs arm or palm).
    pub is_finger: Vec<bool>,
}

impl Structure {
    /// Precomputes the structure of `spec`.
    pub fn new(spec: &RobotSpec) -> Self {
        let dof = spec.dof();
        let chains: Vec<Vec<usize>> = spec.links.iter().map(|l| l.chain.clone()).collect();
        let parent = spec.links.iter().map(|l| l.parent_joint()).collect();
        // Ancestors of every joint: the prefix of any chain that contains it.
        let mut ancestors: Vec<Vec<usize>> = vec![Vec::new(); dof];
        for chain in &chains {
            for (k, &j) in chain.iter().enumerate() {
                if ancestors[j].is_empty() {
                    ancestors[j] = chain[..=k].to_vec();
                }
            }
        }
        let mut same_chain = vec![vec![false; dof]; dof];
        for i in 0..dof {
            for j in 0..dof {
                // j is on a chain through i when j is an ancestor of i or i an ancestor of j.
                same_chain[i][j] = ancestors[i].contains(&j) || ancestors[j].contains(&i);
            }
            same_chain[i][i] = true;
        }
        Self {
            dof,
            n_arm: spec.n_arm,
            chains,
            parent,
            same_chain,
            lower: spec.joints.iter().map(|j| j.lower).collect(),
            upper: spec.joints.iter().map(|j| j.upper).collect(),
            limited: spec.joints.iter().map(|j| j.limited).collect(),
            rest: spec.joints.iter().map(|j| j.rest).collect(),
            is_finger: spec
                .links
                .iter()
                .map(|l| matches!(l.part, LinkPart::Finger { .. }))
                .collect(),
        }
    }

    /// Number of links.
    pub fn links(&self) -> usize {
        self.chains.len()
    }
}
