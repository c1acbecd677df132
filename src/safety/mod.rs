//! The safety guard between the controller and every backend (the simulated robot, the
//! ROS 2 bridge): it turns the controller's torque into the command that is sent, holding the
//! robot when something is wrong. Robot drivers (the Allegro torque node, ros2_control's
//! effort controllers, KUKA FRI) neither time out nor reject NaN, so the guard is the only
//! layer that does.
//!
//! The guard is a pure state machine ([`Guard::step`]): its inputs are the controller's
//! torque, the measured state, the model's bias torques and two facts the driver measures
//! (how old the newest sensor data is, whether the last cycle missed its deadline). Logs store
//! those facts, so a replay runs the same guard and reproduces every command bit for bit.
//!
//! What it does, in order of precedence (each with an option in [`GuardOptions`]):
//! 1. a **latched fault** (non-finite controller torque, measured velocity over its limit,
//!    too many deadline misses) holds until [`Guard::reset`];
//! 2. **stale or non-finite sensor data** holds, and the guard re-arms through start gating;
//! 3. **start gating**: zero torque until fresh data has arrived for `start_cycles` cycles;
//! 4. otherwise the torque is clamped per joint, rate limited, and stripped of any part that
//!    pushes a joint further past its position limit.
//!
//! "Hold" ([`hold_torque`]) is damping only, plus the model's gravity and Coriolis torques
//! (which a bridge takes out again for a robot that compensates gravity itself).
mod guard;
mod options;

pub use guard::{hold_torque, Guard, GuardInput, GuardState, GuardStep, Intervention};
pub use options::{GuardOptions, JointLimits, DEFAULT_MAX_CONTACT_FORCE};
