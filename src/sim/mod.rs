//! The MuJoCo driver: steps the world at 1 kHz, reads the simulated tactile skin and fills
//! the controller's [`ControlInput`](crate::control::ControlInput) from MuJoCo's kinematics
//! and dynamics.
mod error;
mod ik;
mod skin;
mod world;

pub use error::SimError;
pub use ik::IkResult;
pub use skin::{merge_contacts, RawContact, SkinContact, SkinOptions};
pub use world::{quat_of, Sim, Snapshot};
