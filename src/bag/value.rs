//! [`Value`]: a decoded message as a dynamic tree (scalars, strings, times, arrays and
//! structs with their fields in definition order).
//!
//! A struct's field names live once per type in a shared [`StructType`], not in every
//! message, so decoding a message allocates only its values. [`Value::to_json`] turns a tree
//! into plain JSON data the way Python `rosbags` messages convert (a time is
//! `{"sec", "nanosec"}`, byte arrays are lists of numbers).
use std::sync::Arc;

use serde::ser::{SerializeMap, SerializeSeq};
use serde::{Serialize, Serializer};

/// A ROS 1 `time`: seconds and nanoseconds since the epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct Time {
    /// Seconds.
    pub sec: u32,
    /// Nanoseconds, normally below 10⁹.
    pub nanosec: u32,
}

impl Time {
    /// Nanoseconds since the epoch.
    pub fn as_nanos(self) -> u64 {
        u64::from(self.sec) * 1_000_000_000 + u64::from(self.nanosec)
    }
}

/// A ROS 1 `duration`: signed seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds (signed in ROS 1).
    pub nanosec: i32,
}

impl Duration {
    /// The duration in nanoseconds.
    pub fn as_nanos(self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }
}

/// The type of a struct value: its name and field names, shared by all its values.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StructType {
    /// Normalized type name (`geometry_msgs/msg/Point`).
    pub name: String,
    /// Field names, in definition order.
    pub fields: Vec<String>,
}

/// A struct value: one value per field of its [`StructType`], in the same order.
#[derive(Debug, Clone, PartialEq)]
pub struct Struct {
    ty: Arc<StructType>,
    values: Vec<Value>,
}

impl Struct {
    /// A struct of type `ty`. `None` when the number of values is not the number of fields.
    pub fn new(ty: Arc<StructType>, values: Vec<Value>) -> Option<Self> {
        (ty.fields.len() == values.len()).then_some(Struct { ty, values })
    }

    /// The struct's type.
    pub fn ty(&self) -> &Arc<StructType> {
        &self.ty
    }

    /// Normalized type name (`geometry_msgs/msg/Point`).
    pub fn type_name(&self) -> &str {
        &self.ty.name
    }

    /// The value of field `name`.
    pub fn get(&self, name: &str) -> Option<&Value> {
        let i = self.ty.fields.iter().position(|f| f == name)?;
        self.values.get(i)
    }

    /// Field names and values, in definition order.
    pub fn fields(&self) -> impl Iterator<Item = (&str, &Value)> {
        self.ty
            .fields
            .iter()
            .map(String::as_str)
            .zip(self.values.iter())
    }

    /// The values, in definition order.
    pub fn values(&self) -> &[Value] {
        &self.values
    }

    /// Number of fields.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the struct has no fields.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}

/// A decoded value.
///
/// `byte` and `char` follow their dialect: in ROS 1 `byte` is `int8` and `char` is `uint8`;
/// in ROS 2 `byte` (an IDL octet) and `char` are `uint8`. Arrays of `uint8` (of any kind:
/// fixed, bounded, unbounded) are [`Value::Bytes`]; other arrays are [`Value::Array`].
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `bool`.
    Bool(bool),
    /// `int8` (and ROS 1 `byte`).
    I8(i8),
    /// `uint8` (and `char`, ROS 2 `byte`).
    U8(u8),
    /// `int16`.
    I16(i16),
    /// `uint16`.
    U16(u16),
    /// `int32`.
    I32(i32),
    /// `uint32`.
    U32(u32),
    /// `int64`.
    I64(i64),
    /// `uint64`.
    U64(u64),
    /// `float32`.
    F32(f32),
    /// `float64`.
    F64(f64),
    /// `string` (bytes that are not UTF-8 are replaced by U+FFFD).
    String(String),
    /// ROS 1 `time`. (ROS 2 `builtin_interfaces/Time` is a [`Value::Struct`].)
    Time(Time),
    /// ROS 1 `duration`. (ROS 2 `builtin_interfaces/Duration` is a [`Value::Struct`].)
    Duration(Duration),
    /// An array of `uint8`.
    Bytes(Vec<u8>),
    /// Any other array.
    Array(Vec<Value>),
    /// A nested message.
    Struct(Struct),
}

impl Value {
    /// The struct, if this is one.
    pub fn as_struct(&self) -> Option<&Struct> {
        match self {
            Value::Struct(s) => Some(s),
            _ => None,
        }
    }

    /// Field `name`, if this is a struct that has it.
    pub fn get(&self, name: &str) -> Option<&Value> {
        self.as_struct()?.get(name)
    }

    /// Follows a dotted path of field names and array indices (`transforms.0.header`).
    pub fn at(&self, path: &str) -> Option<&Value> {
        let mut v = self;
        for part in path.split('.').filter(|p| !p.is_empty()) {
            v = match v {
                Value::Struct(s) => s.get(part)?,
                Value::Array(a) => a.get(part.parse::<usize>().ok()?)?,
                _ => return None,
            };
        }
        Some(v)
    }

    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    /// Any number (or bool, as 0/1) as `f64`; 64-bit integers beyond 2⁵³ round.
    pub fn as_f64(&self) -> Option<f64> {
        Some(match *self {
            Value::Bool(b) => f64::from(u8::from(b)),
            Value::I8(x) => f64::from(x),
            Value::U8(x) => f64::from(x),
            Value::I16(x) => f64::from(x),
            Value::U16(x) => f64::from(x),
            Value::I32(x) => f64::from(x),
            Value::U32(x) => f64::from(x),
            Value::I64(x) => x as f64,
            Value::U64(x) => x as f64,
            Value::F32(x) => f64::from(x),
            Value::F64(x) => x,
            _ => return None,
        })
    }

    /// Any integer (or bool) as `i64`, when it fits.
    pub fn as_i64(&self) -> Option<i64> {
        match *self {
            Value::Bool(b) => Some(i64::from(b)),
            Value::I8(x) => Some(x.into()),
            Value::U8(x) => Some(x.into()),
            Value::I16(x) => Some(x.into()),
            Value::U16(x) => Some(x.into()),
            Value::I32(x) => Some(x.into()),
            Value::U32(x) => Some(x.into()),
            Value::I64(x) => Some(x),
            Value::U64(x) => i64::try_from(x).ok(),
            _ => None,
        }
    }

    /// The value as plain JSON data: structs are objects, arrays (bytes too) are lists, a
    /// time or duration is `{"sec": …, "nanosec": …}`. A NaN or infinite float becomes
    /// `null`, which JSON cannot otherwise represent.
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::Value as J;
        match self {
            Value::Bool(b) => J::Bool(*b),
            Value::I8(x) => J::from(*x),
            Value::U8(x) => J::from(*x),
            Value::I16(x) => J::from(*x),
            Value::U16(x) => J::from(*x),
            Value::I32(x) => J::from(*x),
            Value::U32(x) => J::from(*x),
            Value::I64(x) => J::from(*x),
            Value::U64(x) => J::from(*x),
            Value::F32(x) => float_json(f64::from(*x)),
            Value::F64(x) => float_json(*x),
            Value::String(s) => J::String(s.clone()),
            Value::Time(t) => serde_json::json!({ "sec": t.sec, "nanosec": t.nanosec }),
            Value::Duration(d) => serde_json::json!({ "sec": d.sec, "nanosec": d.nanosec }),
            Value::Bytes(b) => J::Array(b.iter().map(|x| J::from(*x)).collect()),
            Value::Array(a) => J::Array(a.iter().map(Value::to_json).collect()),
            Value::Struct(s) => J::Object(
                s.fields()
                    .map(|(k, v)| (k.to_string(), v.to_json()))
                    .collect(),
            ),
        }
    }
}

fn float_json(x: f64) -> serde_json::Value {
    serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// Serializes like [`Value::to_json`] (struct fields in definition order), without building
/// the JSON tree first.
impl Serialize for Value {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Value::Bool(b) => s.serialize_bool(*b),
            Value::I8(x) => s.serialize_i8(*x),
            Value::U8(x) => s.serialize_u8(*x),
            Value::I16(x) => s.serialize_i16(*x),
            Value::U16(x) => s.serialize_u16(*x),
            Value::I32(x) => s.serialize_i32(*x),
            Value::U32(x) => s.serialize_u32(*x),
            Value::I64(x) => s.serialize_i64(*x),
            Value::U64(x) => s.serialize_u64(*x),
            Value::F32(x) if x.is_finite() => s.serialize_f32(*x),
            Value::F64(x) if x.is_finite() => s.serialize_f64(*x),
            Value::F32(_) | Value::F64(_) => s.serialize_none(),
            Value::String(x) => s.serialize_str(x),
            Value::Time(t) => t.serialize(s),
            Value::Duration(d) => d.serialize(s),
            Value::Bytes(b) => {
                let mut seq = s.serialize_seq(Some(b.len()))?;
                for x in b {
                    seq.serialize_element(x)?;
                }
                seq.end()
            }
            Value::Array(a) => {
                let mut seq = s.serialize_seq(Some(a.len()))?;
                for x in a {
                    seq.serialize_element(x)?;
                }
                seq.end()
            }
            Value::Struct(st) => {
                let mut map = s.serialize_map(Some(st.len()))?;
                for (k, v) in st.fields() {
                    map.serialize_entry(k, v)?;
                }
                map.end()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point() -> Value {
        let ty = Arc::new(StructType {
            name: "geometry_msgs/msg/Point".into(),
            fields: vec!["x".into(), "y".into()],
        });
        Value::Struct(Struct::new(ty, vec![Value::F64(1.5), Value::F64(f64::NAN)]).unwrap())
    }

    #[test]
    fn struct_needs_one_value_per_field() {
        let ty = Arc::new(StructType {
            name: "a/msg/B".into(),
            fields: vec!["x".into()],
        });
        assert!(Struct::new(ty, vec![]).is_none());
    }

    #[test]
    fn path_lookup_and_json() {
        let v = Value::Array(vec![point(), point()]);
        assert_eq!(v.at("1.x"), Some(&Value::F64(1.5)));
        assert_eq!(v.at("2.x"), None);
        assert_eq!(point().to_json(), serde_json::json!({"x": 1.5, "y": null}));
        assert_eq!(
            serde_json::to_string(&point()).unwrap(),
            r#"{"x":1.5,"y":null}"#
        );
        let t = Value::Time(Time { sec: 3, nanosec: 4 });
        assert_eq!(t.to_json(), serde_json::json!({"sec": 3, "nanosec": 4}));
    }
}
