//! The hand controllers compared in the experiments: Table 2 of the paper for Exp 2, the
//! enclosing baselines of section 5.2 for Exp 4.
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
    /// Exp 4's *Enclose1*: close the finger joints one by one from base to tip, each until a
    /// contact (position-controlled).
    Enclose1,
    /// Exp 4's *Enclose2*: close all finger joints together, each until a contact on a link
    /// it moves (position-controlled).
    Enclose2,
}

impl Method {
    /// All methods.
    pub const ALL: [Method; 5] = [
        Method::Active,
        Method::LowCompliance,
        Method::HighCompliance,
        Method::Enclose1,
        Method::Enclose2,
    ];

    /// The methods of Exp 2 (Table 2).
    pub const EXP2: [Method; 3] = [
        Method::Active,
        Method::LowCompliance,
        Method::HighCompliance,
    ];

    /// The methods of Exp 4 (section 5.2).
    pub const EXP4: [Method; 3] = [Method::Active, Method::Enclose1, Method::Enclose2];

    /// The name on the command line and in logs.
    pub fn name(self) -> &'static str {
        match self {
            Method::Active => "active",
            Method::LowCompliance => "low-compliance",
            Method::HighCompliance => "high-compliance",
            Method::Enclose1 => "enclose1",
            Method::Enclose2 => "enclose2",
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
#[error(
    "unknown controller '{0}' (expected one of: active, low-compliance, high-compliance, enclose1, enclose2)"
)]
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
