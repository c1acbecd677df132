//! Built-in definitions of common message types, for bags that carry none.
//!
//! ROS 1 bags always carry their definitions, and so do ROS 2 bags from Iron on (MCAP
//! schemas, the `message_definitions` table); ROS 2 `.db3` bags of Humble and before carry
//! only type names. This table covers the types palpate's users record most; any other type
//! in such a bag has no decoder ([`crate::bag::BagError::UnknownType`]).
//!
//! Each type is given per dialect where the two differ: the ROS 1 `std_msgs/Header` has a
//! `seq` and a `time stamp`, the ROS 2 one a `builtin_interfaces/Time stamp` (`int32 sec`,
//! `uint32 nanosec`) and no `seq`; ROS 1 durations are the builtin `duration`.
//! `visualization_msgs/Marker` is the Humble-to-Jazzy layout in ROS 2 (with `texture`,
//! `uv_coordinates`, `mesh_file`); Foxy and Galactic bags, whose markers lack those fields,
//! fail to decode with an error about their length rather than decode wrongly.
//! The table is checked field by field against the definitions Python `rosbags` ships
//! (Noetic, Humble, Jazzy) by `tests/bags.rs`.
use super::msgdef::{parse_msg, Dialect, MsgDef};

/// (normalized name, ROS 1 text, ROS 2 text); `None` where the type does not exist.
type Entry = (&'static str, Option<&'static str>, Option<&'static str>);

const POINT: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";

const MARKER_ROS1: &str = "\
uint8 ARROW=0
uint8 CUBE=1
uint8 SPHERE=2
uint8 CYLINDER=3
uint8 LINE_STRIP=4
uint8 LINE_LIST=5
uint8 CUBE_LIST=6
uint8 SPHERE_LIST=7
uint8 POINTS=8
uint8 TEXT_VIEW_FACING=9
uint8 MESH_RESOURCE=10
uint8 TRIANGLE_LIST=11
uint8 ADD=0
uint8 MODIFY=0
uint8 DELETE=2
uint8 DELETEALL=3
std_msgs/Header header
string ns
int32 id
int32 type
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
duration lifetime
bool frame_locked
geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors
string text
string mesh_resource
bool mesh_use_embedded_materials
";

const MARKER_ROS2: &str = "\
int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ARROW_STRIP=12
int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3
std_msgs/Header header
string ns
int32 id
int32 type
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
builtin_interfaces/Duration lifetime
bool frame_locked
geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors
string texture_resource
sensor_msgs/CompressedImage texture
visualization_msgs/UVCoordinate[] uv_coordinates
string text
string mesh_resource
visualization_msgs/MeshFile mesh_file
bool mesh_use_embedded_materials
";

const TABLE: &[Entry] = &[
    (
        "builtin_interfaces/msg/Time",
        None,
        Some("int32 sec\nuint32 nanosec\n"),
    ),
    (
        "builtin_interfaces/msg/Duration",
        None,
        Some("int32 sec\nuint32 nanosec\n"),
    ),
    (
        "std_msgs/msg/Header",
        Some("uint32 seq\ntime stamp\nstring frame_id\n"),
        Some("builtin_interfaces/Time stamp\nstring frame_id\n"),
    ),
    ("std_msgs/msg/String", Some("string data\n"), Some("string data\n")),
    ("std_msgs/msg/Bool", Some("bool data\n"), Some("bool data\n")),
    ("std_msgs/msg/Float32", Some("float32 data\n"), Some("float32 data\n")),
    ("std_msgs/msg/Float64", Some("float64 data\n"), Some("float64 data\n")),
    ("std_msgs/msg/Int32", Some("int32 data\n"), Some("int32 data\n")),
    ("std_msgs/msg/Int64", Some("int64 data\n"), Some("int64 data\n")),
    ("std_msgs/msg/UInt32", Some("uint32 data\n"), Some("uint32 data\n")),
    (
        "std_msgs/msg/ColorRGBA",
        Some("float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"),
        Some("float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"),
    ),
    (
        "std_msgs/msg/MultiArrayDimension",
        Some("string label\nuint32 size\nuint32 stride\n"),
        Some("string label\nuint32 size\nuint32 stride\n"),
    ),
    (
        "std_msgs/msg/MultiArrayLayout",
        Some("std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n"),
        Some("std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n"),
    ),
    (
        "std_msgs/msg/Float32MultiArray",
        Some("std_msgs/MultiArrayLayout layout\nfloat32[] data\n"),
        Some("std_msgs/MultiArrayLayout layout\nfloat32[] data\n"),
    ),
    (
        "std_msgs/msg/Float64MultiArray",
        Some("std_msgs/MultiArrayLayout layout\nfloat64[] data\n"),
        Some("std_msgs/MultiArrayLayout layout\nfloat64[] data\n"),
    ),
    ("geometry_msgs/msg/Point", Some(POINT), Some(POINT)),
    ("geometry_msgs/msg/Vector3", Some(POINT), Some(POINT)),
    ("geometry_msgs/msg/Quaternion", Some(QUATERNION), Some(QUATERNION)),
    (
        "geometry_msgs/msg/Pose",
        Some("geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"),
        Some("geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"),
    ),
    (
        "geometry_msgs/msg/PoseStamped",
        Some("std_msgs/Header header\ngeometry_msgs/Pose pose\n"),
        Some("std_msgs/Header header\ngeometry_msgs/Pose pose\n"),
    ),
    (
        "geometry_msgs/msg/Transform",
        Some("geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"),
        Some("geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"),
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        Some("std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"),
        Some("std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"),
    ),
    (
        "geometry_msgs/msg/Twist",
        Some("geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"),
        Some("geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"),
    ),
    (
        "geometry_msgs/msg/Wrench",
        Some("geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n"),
        Some("geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n"),
    ),
    (
        "geometry_msgs/msg/WrenchStamped",
        Some("std_msgs/Header header\ngeometry_msgs/Wrench wrench\n"),
        Some("std_msgs/Header header\ngeometry_msgs/Wrench wrench\n"),
    ),
    (
        "sensor_msgs/msg/JointState",
        Some("std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"),
        Some("std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"),
    ),
    (
        "sensor_msgs/msg/CompressedImage",
        Some("std_msgs/Header header\nstring format\nuint8[] data\n"),
        Some("std_msgs/Header header\nstring format\nuint8[] data\n"),
    ),
    (
        "tf2_msgs/msg/TFMessage",
        Some("geometry_msgs/TransformStamped[] transforms\n"),
        Some("geometry_msgs/TransformStamped[] transforms\n"),
    ),
    ("visualization_msgs/msg/Marker", Some(MARKER_ROS1), Some(MARKER_ROS2)),
    (
        "visualization_msgs/msg/MarkerArray",
        Some("visualization_msgs/Marker[] markers\n"),
        Some("visualization_msgs/Marker[] markers\n"),
    ),
    (
        "visualization_msgs/msg/UVCoordinate",
        None,
        Some("float32 u\nfloat32 v\n"),
    ),
    (
        "visualization_msgs/msg/MeshFile",
        None,
        Some("string filename\nuint8[] data\n"),
    ),
];

/// The built-in definition text of a type (normalized name, one type, no dependencies).
pub fn builtin_text(name: &str, dialect: Dialect) -> Option<&'static str> {
    let (_, ros1, ros2) = TABLE.iter().find(|(n, _, _)| *n == name)?;
    match dialect {
        Dialect::Ros1 => *ros1,
        Dialect::Ros2 => *ros2,
    }
}

/// The built-in definition of a type (normalized name).
pub fn builtin(name: &str, dialect: Dialect) -> Option<MsgDef> {
    // The table is checked to parse by the tests below.
    parse_msg(name, builtin_text(name, dialect)?, dialect).ok()
}

/// Names of the built-in types of a dialect, in table order.
pub fn builtin_names(dialect: Dialect) -> impl Iterator<Item = &'static str> {
    TABLE
        .iter()
        .filter_map(move |(n, ros1, ros2)| match dialect {
            Dialect::Ros1 => ros1.map(|_| *n),
            Dialect::Ros2 => ros2.map(|_| *n),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::msgdef::BaseType;

    #[test]
    fn table_parses_and_is_closed() {
        for dialect in [Dialect::Ros1, Dialect::Ros2] {
            for name in builtin_names(dialect) {
                let text = builtin_text(name, dialect).unwrap();
                let def = parse_msg(name, text, dialect).unwrap();
                for f in &def.fields {
                    if let BaseType::Named(dep) = &f.ty {
                        assert!(
                            builtin(dep, dialect).is_some(),
                            "{name} uses {dep}, not built in"
                        );
                    }
                }
            }
        }
        let header = builtin("std_msgs/msg/Header", Dialect::Ros1).unwrap();
        assert_eq!(header.fields[0].name, "seq");
        let header = builtin("std_msgs/msg/Header", Dialect::Ros2).unwrap();
        assert_eq!(header.fields[0].name, "stamp");
        assert!(builtin("builtin_interfaces/msg/Time", Dialect::Ros1).is_none());
    }
}
