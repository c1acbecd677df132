//! The robot's structure as plain data: joints in MuJoCo's dof order, the sensorised links,
//! and which joints lie on each link's kinematic chain. This is what the controller needs
//! to know about the robot besides the state-dependent kinematics and dynamics. The
//! structure of a given hand is built from the body tree by [`super::robot_spec`]
//! (`assembly.rs`).
use super::error::ModelError;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The hand variants of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord, Hash)]
#[serde(rename_all = "lowercase")]
pub enum HandKind {
    /// Allegro-like hand: index, middle, ring and thumb, with the Allegro joint limits.
    Allegro,
    /// The same hand with the flexion limits released so phalanxes bend both ways (Exp 3).
    Hand1,
    /// The Allegro hand with a fifth finger (four fingers and a thumb, Exp 3).
    Hand2,
}

impl HandKind {
    /// All variants, in the order used by listings.
    pub const ALL: [HandKind; 3] = [HandKind::Allegro, HandKind::Hand1, HandKind::Hand2];

    /// The name used on the command line and in logs.
    pub fn name(self) -> &'static str {
        match self {
            HandKind::Allegro => "allegro",
            HandKind::Hand1 => "hand1",
            HandKind::Hand2 => "hand2",
        }
    }
}

impl fmt::Display for HandKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for HandKind {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        HandKind::ALL
            .into_iter()
            .find(|h| h.name() == s)
            .ok_or_else(|| ModelError::UnknownHand(s.to_string()))
    }
}

/// One actuated hinge joint, in MuJoCo's dof order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointSpec {
    /// MuJoCo joint (and actuator) name.
    pub name: String,
    /// Lower position limit (rad).
    pub lower: f64,
    /// Upper position limit (rad).
    pub upper: f64,
    /// Whether the limits are enforced by the simulation and avoided by the controller. All
    /// built-in hands keep their limits (`hand1` widens its flexion limits to ±1.7 rad).
    pub limited: bool,
    /// Torque limit of the actuator (N·m).
    pub effort: f64,
    /// Rest posture (rad): where the rest-posture PD (τ_r) drives the joint.
    pub rest: f64,
    /// Initial position of the scenario's start posture (rad).
    pub initial: f64,
}

impl JointSpec {
    /// The joint's place along its finger, from its name (`index_j2` → 2); `None` for a
    /// name without a `_j<k>` suffix (the arm's `arm_j<k>` give their index too).
    pub fn segment(&self) -> Option<usize> {
        self.name.rsplit("_j").next().and_then(|d| d.parse().ok())
    }

    /// Makes `angle`, clamped to the limits, both the rest posture and the start position.
    pub fn set_rest_and_initial(&mut self, angle: f64) {
        let v = angle.clamp(self.lower, self.upper);
        self.rest = v;
        self.initial = v;
    }
}

/// What a sensorised link is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkPart {
    /// Arm link `i` (0-based, link i is moved by arm joint i).
    Arm(usize),
    /// The palm.
    Palm,
    /// Finger `finger` (0 = index, 1 = middle, 2 = ring, then thumb; `hand2` adds a little
    /// finger before the thumb), segment 0 = abduction link, 1 = proximal, 2 = middle,
    /// 3 = distal.
    Finger {
        /// Finger index (thumb last).
        finger: usize,
        /// Segment 0..=3 from the palm.
        segment: usize,
        /// Whether this finger is the thumb.
        thumb: bool,
    },
}

/// One sensorised link: a MuJoCo body whose collision geoms are covered by tactile skin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkSpec {
    /// MuJoCo body name.
    pub name: String,
    /// What the link is.
    pub part: LinkPart,
    /// Indices (into [`RobotSpec::joints`]) of the joints from the base to this link,
    /// inclusive of the link's own parent joint, in base-to-tip order.
    pub chain: Vec<usize>,
    /// Name of the MuJoCo site at the geometric centre of the link's collision geometry
    /// (where the paper places the link's desired contact point).
    pub center_site: String,
    /// Whether Exp 1 puts a desired contact point on this link (the proximal, middle and
    /// distal links of the non-thumb fingers).
    pub desired: bool,
}

impl LinkSpec {
    /// The joint that directly moves this link (the last of its chain).
    pub fn parent_joint(&self) -> Option<usize> {
        self.chain.last().copied()
    }
}

/// The robot's structure: everything about it that does not depend on its state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotSpec {
    /// Hand variant.
    pub hand: HandKind,
    /// Actuated joints in MuJoCo's dof order: 7 arm joints, then the hand's.
    pub joints: Vec<JointSpec>,
    /// Sensorised links: arm links, palm, finger links.
    pub links: Vec<LinkSpec>,
    /// Name of the end-effector site (base of the middle finger). Its frame: x = palmar
    /// direction (out of the palm, towards a grasped object), y = proximo-distal (palm
    /// towards fingertips), z = x × y.
    pub ee_site: String,
    /// Number of arm joints (the first `n_arm` entries of `joints`).
    pub n_arm: usize,
}

impl RobotSpec {
    /// Number of actuated joints (= dofs of the robot).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Index of the link with the given body name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Indices of the links that carry a desired contact point in Exp 1.
    pub fn default_desired_links(&self) -> Vec<usize> {
        (0..self.links.len())
            .filter(|&i| self.links[i].desired)
            .collect()
    }
}
