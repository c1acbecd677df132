//! The paper's multi-contact controller as a pure function of its inputs.
//!
//! [`Controller::step`] maps a [`ControlInput`] (joint state, inertia, bias torques, tactile
//! contacts with their Jacobians, desired-point and end-effector kinematics) to joint
//! torques. Nothing here touches MuJoCo, files or the clock: the simulator, a hardware
//! bridge and the replay all feed the same code.
//!
//! Conventions: contact normals point from the link into the environment, so the contact
//! Jacobian of Eq. 2 is `nᵀJ`, τ_c = Σ Jᵀn f_n presses, and Eq. 9's "≤ 0" means the projected
//! torques never push an undesired contact further into the surface.
mod arm_pose;
mod contact_buffer;
mod controller;
pub mod coverage;
mod desired;
mod enclose;
mod error;
mod exploration;
mod hold;
mod input;
pub mod linalg;
pub mod matmul;
mod motion;
pub mod nullspace;
mod options;
mod sets;
mod structure;
mod subchain;
pub mod tree;
mod workspace;

pub use arm_pose::{arm_pose_torque, joint_pd, ArmPoseOptions};
pub use contact_buffer::ContactBuffer;
pub use controller::{ArmTask, ControlOutput, Controller, ControllerState};
pub use coverage::{CoverageStrategyOptions, Strategy};
pub use desired::{DesiredPoint, DesiredReference};
pub use enclose::{Enclose, EncloseMode, EncloseOptions};
pub use error::ControlError;
pub use exploration::{
    angle_axis, exploration_step, hand_frame, median_normal, rotate_towards, tangential_reference,
    ExplorationOutput, ExplorationState, ExploreTask, Phase,
};
pub use hold::HeldContacts;
pub use input::{Contact, ControlInput, EndEffector, PointKinematics};
pub use motion::{exploration_velocity, DesiredMotion, Opposition};
pub use options::{ContactOptions, ControllerOptions, ExplorationOptions, LimitLevel};
pub use sets::ContactSets;
pub use structure::Structure;
pub use subchain::SubChain;
