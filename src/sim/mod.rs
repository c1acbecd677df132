//! The MuJoCo driver: steps the world at 1 kHz, reads the simulated tactile skin and fills
//! the controller's [`ControlInput`](crate::control::ControlInput) from MuJoCo's kinematics
//! and dynamics.
mod contact;
mod error;
mod ik;
mod skin;
mod spring;
pub mod tekscan;
mod world;

pub use contact::{RawContact, SkinContact};
pub use error::SimError;
pub use ik::IkResult;
pub use skin::{merge_contacts, SensorKind, SkinOptions};
pub use spring::{spring_wrench, BodyState, SpringBody, SpringOptions};
pub use tekscan::TekscanOptions;
pub use world::{quat_of, ContactPair, Sim, Snapshot, WARNING_NAMES};
