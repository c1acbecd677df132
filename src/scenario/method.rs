//! The hand controllers compared in the experiments (Table 2 of the paper).
use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A hand controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Method {
    /// The paper's multi-contact controller.
    Active,
    /// Joint PD to the rest posture, P 0.05 N·m/rad, D 0.01 N·m·s/rad (Table 2).
    LowCompliance,
    /// Joint PD to the rest posture, P 0.005 N·m/rad, D 0.01 N·m·s/rad (Table 2).
    HighCompliance,
}

impl Method {
    /// All methods.
    pub const ALL: [Method; 3] = [
        Method::Active,
        Method::LowCompliance,
        Method::HighCompliance,
    ];

    /// The name on the command line and in logs.
    pub fn name(self) -> &'static str {
        match self {
            Method::Active => "active",
            Method::LowCompliance => "low-compliance",
            Method::HighCompliance => "high-compliance",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown controller name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown controller '{0}' (expected one of: active, low-compliance, high-compliance)")]
pub struct UnknownMethod(pub String);

impl FromStr for Method {
    type Err = UnknownMethod;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownMethod(s.to_string()))
    }
}
