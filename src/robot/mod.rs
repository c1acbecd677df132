//! The controller on a robot: the hardware boundary ([`Hardware`]), the robot file that maps
//! a robot's ROS 2 topics and joints onto palpate's model ([`Robot`]), the ROS 2 bridge
//! ([`Ros2Robot`], pure Rust over RustDDS), the robot run loop ([`run_robot`]) with the
//! safety guard of [`crate::safety`], and a simulated robot that behaves like a real one on
//! the wire ([`simhw`], `palpate simhw`).
pub mod bridge;
mod error;
pub mod file;
pub mod hardware;
pub mod msgs;
pub mod node;
pub mod run;
pub mod sim_robot;
pub mod simhw;
pub mod tactile;

pub use bridge::{BridgeOptions, Ros2Robot};
pub use error::RobotError;
pub use file::{CommandType, Device, Robot, RobotFile, BUILTIN_ALLEGRO_KUKA};
pub use hardware::{Hardware, RawMessage, SensorFrame, Skin};
pub use node::{NodeOptionsPalpate, RosNode};
pub use run::{run_robot, RobotRunRequest, RobotRunResult, HARDWARE_SCENARIO};
pub use sim_robot::SimRobot;
