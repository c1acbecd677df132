//! What the controller sees at one step: the robot's state with its kinematics and
//! dynamics, the tactile contacts, and the set of desired contact links. A simulator fills
//! it from MuJoCo, a hardware bridge or a replay from its own model.
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// One sensed contact: at most one per link (the skin reports the force-weighted mean).
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// Index into the robot's link list.
    pub link: usize,
    /// Contact position in the base (world) frame (m).
    pub pos: Vector3<f64>,
    /// Unit normal pointing from the link into the environment: the direction along which
    /// the link presses. The contact Jacobian of Eq. 2 is `nᵀ J`.
    pub normal: Vector3<f64>,
    /// Sensed normal force (N); only used for logging and statistics.
    pub force: f64,
    /// Positional Jacobian of the contact point (3×N).
    pub jac: DMatrix<f64>,
}

/// Kinematics of the point of a link that hosts its desired contact point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointKinematics {
    /// Position in the base frame (m).
    pub pos: Vector3<f64>,
    /// Positional Jacobian (3×N).
    pub jac: DMatrix<f64>,
}

/// Kinematics of the end-effector frame (base of the middle finger).
#[derive(Debug, Clone, PartialEq)]
pub struct EndEffector {
    /// Position (m).
    pub pos: Vector3<f64>,
    /// Orientation: columns are the palmar, proximo-distal and third axis.
    pub rot: Matrix3<f64>,
    /// Jacobian (6×N): three positional rows, then three rotational rows.
    pub jac: DMatrix<f64>,
}

/// The controller's input at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlInput {
    /// Time (s). Differences between consecutive inputs integrate the references.
    pub t: f64,
    /// Joint positions (rad).
    pub q: DVector<f64>,
    /// Joint velocities (rad/s).
    pub qd: DVector<f64>,
    /// Joint-space inertia matrix M (N×N), including reflected rotor inertia.
    pub mass: DMatrix<f64>,
    /// Gravity, Coriolis and centrifugal torques b + g (N·m), compensated directly.
    pub bias: DVector<f64>,
    /// Sensed contacts, at most one per link.
    pub contacts: Vec<Contact>,
    /// Desired-point kinematics per link, indexed like the robot's links; only the entries
    /// of links in `desired` are read (others may be `None`).
    pub points: Vec<Option<PointKinematics>>,
    /// End-effector kinematics.
    pub ee: EndEffector,
    /// The set D: links that host a desired contact point, chosen by the task.
    pub desired: Vec<usize>,
}

impl Default for ControlInput {
    /// An empty input (no joints, contacts or points) for [`crate::sim::Sim::control_input_into`]
    /// to fill.
    fn default() -> Self {
        Self {
            t: 0.0,
            q: DVector::zeros(0),
            qd: DVector::zeros(0),
            mass: DMatrix::zeros(0, 0),
            bias: DVector::zeros(0),
            contacts: Vec::new(),
            points: Vec::new(),
            ee: EndEffector {
                pos: Vector3::zeros(),
                rot: Matrix3::identity(),
                jac: DMatrix::zeros(6, 0),
            },
            desired: Vec::new(),
        }
    }
}
