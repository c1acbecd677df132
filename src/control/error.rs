//! Errors of the controller.

/// Why the controller refused an input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// An input vector or matrix has the wrong size.
    #[error("input '{field}' has size {got}, expected {expected}")]
    Dimension {
        /// Which input.
        field: &'static str,
        /// Expected size.
        expected: usize,
        /// Actual size.
        got: usize,
    },
    /// An input holds NaN or an infinity.
    #[error("input '{0}' is not finite")]
    NonFinite(&'static str),
    /// The joint-space inertia matrix is not positive definite.
    #[error("the mass matrix is not positive definite")]
    MassNotPositiveDefinite,
    /// A contact or desired link index outside the robot's link list.
    #[error("link index {index} out of range (robot has {count} links)")]
    UnknownLink {
        /// The index given.
        index: usize,
        /// Number of links.
        count: usize,
    },
    /// Options outside their valid range.
    #[error("invalid option {key}: {why}")]
    InvalidOption {
        /// Option key (`control.contact_force`, ...).
        key: String,
        /// What is wrong.
        why: String,
    },
}
