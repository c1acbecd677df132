//! The ROS 2 messages the bridge speaks, as plain serde structs in the field order of their
//! `.msg` definitions (CDR encodes fields in order, with no names on the wire).
use ros2_client::{Message, MessageTypeName};
use serde::{Deserialize, Serialize};

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Time {
    /// From integer nanoseconds (exact; negative times clamp to zero).
    pub fn from_nanos(ns: i64) -> Self {
        let ns = ns.max(0);
        Time {
            sec: (ns / 1_000_000_000).min(i32::MAX as i64) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// As integer nanoseconds.
    pub fn nanos(self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }

    /// As seconds.
    pub fn seconds(self) -> f64 {
        self.nanos() as f64 * 1e-9
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Time stamp.
    pub stamp: Time,
    /// Frame id.
    pub frame_id: String,
}

/// `sensor_msgs/JointState`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    /// Header (the stamp is the measurement's time).
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad).
    pub position: Vec<f64>,
    /// Velocities (rad/s).
    pub velocity: Vec<f64>,
    /// Efforts (N·m).
    pub effort: Vec<f64>,
}
impl Message for JointState {}

/// `std_msgs/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Label.
    pub label: String,
    /// Size.
    pub size: u32,
    /// Stride.
    pub stride: u32,
}

/// `std_msgs/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Dimensions.
    pub dim: Vec<MultiArrayDimension>,
    /// Offset of the first element.
    pub data_offset: u32,
}

impl MultiArrayLayout {
    /// One dimension of `n` elements with a label.
    pub fn vector(label: &str, n: usize) -> Self {
        MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: label.into(),
                size: n as u32,
                stride: n as u32,
            }],
            data_offset: 0,
        }
    }
}

/// `std_msgs/Float64MultiArray` (ros2_control's effort commands).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// Layout.
    pub layout: MultiArrayLayout,
    /// Values.
    pub data: Vec<f64>,
}
impl Message for Float64MultiArray {}

/// `std_msgs/Float32MultiArray` (tactile arrays).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Float32MultiArray {
    /// Layout.
    pub layout: MultiArrayLayout,
    /// Values.
    pub data: Vec<f32>,
}
impl Message for Float32MultiArray {}

/// The ROS 2 type names.
pub fn joint_state_type() -> MessageTypeName {
    MessageTypeName::new("sensor_msgs", "JointState")
}
/// `std_msgs/Float64MultiArray`.
pub fn float64_array_type() -> MessageTypeName {
    MessageTypeName::new("std_msgs", "Float64MultiArray")
}
/// `std_msgs/Float32MultiArray`.
pub fn float32_array_type() -> MessageTypeName {
    MessageTypeName::new("std_msgs", "Float32MultiArray")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_nanos_round_trip_exactly() {
        for ns in [0i64, 1, 999_999_999, 1_000_000_000, 12_345_678_901] {
            assert_eq!(Time::from_nanos(ns).nanos(), ns);
        }
        assert_eq!(
            Time::from_nanos(1_500_000_000),
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
    }

    #[test]
    fn type_names_follow_ros2_mangling() {
        assert_eq!(
            joint_state_type().dds_msg_type(),
            "sensor_msgs::msg::dds_::JointState_"
        );
        assert_eq!(
            float64_array_type().dds_msg_type(),
            "std_msgs::msg::dds_::Float64MultiArray_"
        );
    }
}
