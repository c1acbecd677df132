//! Flattening of decoded messages into leaf columns, for tabular export (Parquet, CSV).
//!
//! [`flatten`] turns one message into `(name, leaf)` pairs in definition order: nested
//! fields are joined with dots (`header.stamp.sec`), array elements get their index
//! (`position.0`, `transforms.1.child_frame_id`), a ROS 1 `time` or `duration` becomes its
//! `.sec` and `.nanosec` (the names of ROS 2's `builtin_interfaces/Time`), and a `uint8`
//! array stays one [`Leaf::Bytes`] (an image is one cell, not a million columns).
//!
//! Messages of a topic can flatten to different columns, since arrays vary in length.
//! [`TopicSchema`] is the union over the messages it has seen, in structural order (a
//! `position.2` first seen in a later message goes right after `position.1`), with each
//! column's type; [`TopicSchema::align`] places one message's leaves in those columns.
use std::collections::BTreeMap;

use serde::Serialize;

use super::value::Value;

/// A leaf value of a flattened message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Leaf<'a> {
    /// `bool`.
    Bool(bool),
    /// `int8`.
    I8(i8),
    /// `uint8`.
    U8(u8),
    /// `int16`.
    I16(i16),
    /// `uint16`.
    U16(u16),
    /// `int32` (also a ROS 1 duration's parts).
    I32(i32),
    /// `uint32` (also a ROS 1 time's parts).
    U32(u32),
    /// `int64`.
    I64(i64),
    /// `uint64`.
    U64(u64),
    /// `float32`.
    F32(f32),
    /// `float64`.
    F64(f64),
    /// `string`.
    Str(&'a str),
    /// A `uint8` array.
    Bytes(&'a [u8]),
}

/// The type of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnType {
    /// `bool`.
    Bool,
    /// `int8`.
    I8,
    /// `uint8`.
    U8,
    /// `int16`.
    I16,
    /// `uint16`.
    U16,
    /// `int32`.
    I32,
    /// `uint32`.
    U32,
    /// `int64`.
    I64,
    /// `uint64`.
    U64,
    /// `float32`.
    F32,
    /// `float64`.
    F64,
    /// UTF-8 string.
    String,
    /// Binary (`uint8` arrays).
    Bytes,
}

impl Leaf<'_> {
    /// The column type this leaf belongs in.
    pub fn column_type(&self) -> ColumnType {
        match self {
            Leaf::Bool(_) => ColumnType::Bool,
            Leaf::I8(_) => ColumnType::I8,
            Leaf::U8(_) => ColumnType::U8,
            Leaf::I16(_) => ColumnType::I16,
            Leaf::U16(_) => ColumnType::U16,
            Leaf::I32(_) => ColumnType::I32,
            Leaf::U32(_) => ColumnType::U32,
            Leaf::I64(_) => ColumnType::I64,
            Leaf::U64(_) => ColumnType::U64,
            Leaf::F32(_) => ColumnType::F32,
            Leaf::F64(_) => ColumnType::F64,
            Leaf::Str(_) => ColumnType::String,
            Leaf::Bytes(_) => ColumnType::Bytes,
        }
    }

    /// A number as `f64` (64-bit integers beyond 2⁵³ round); `None` for strings and bytes.
    pub fn as_f64(&self) -> Option<f64> {
        Some(match *self {
            Leaf::Bool(b) => f64::from(u8::from(b)),
            Leaf::I8(x) => x.into(),
            Leaf::U8(x) => x.into(),
            Leaf::I16(x) => x.into(),
            Leaf::U16(x) => x.into(),
            Leaf::I32(x) => x.into(),
            Leaf::U32(x) => x.into(),
            Leaf::I64(x) => x as f64,
            Leaf::U64(x) => x as f64,
            Leaf::F32(x) => x.into(),
            Leaf::F64(x) => x,
            Leaf::Str(_) | Leaf::Bytes(_) => return None,
        })
    }
}

/// A column of a [`TopicSchema`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Column {
    /// Dotted name (`header.stamp.sec`).
    pub name: String,
    /// Type, from the first message that had this column.
    pub ty: ColumnType,
}

/// Flattens a message into `(name, leaf)` pairs, in definition order. A value that is not a
/// struct flattens to one column named `value` (or to `value.0`, … for an array).
pub fn flatten(value: &Value) -> Vec<(String, Leaf<'_>)> {
    let mut out = Vec::new();
    let mut prefix = String::new();
    match value {
        Value::Struct(_) => flatten_into(value, &mut prefix, &mut out),
        _ => {
            prefix.push_str("value");
            flatten_into(value, &mut prefix, &mut out);
        }
    }
    out
}

/// Appends the leaves of `value` to `out`, their names starting with `prefix` (which is
/// restored before returning).
pub fn flatten_into<'a>(value: &'a Value, prefix: &mut String, out: &mut Vec<(String, Leaf<'a>)>) {
    let leaf = |l: Leaf<'a>, prefix: &String, out: &mut Vec<(String, Leaf<'a>)>| {
        out.push((prefix.clone(), l));
    };
    match value {
        Value::Bool(x) => leaf(Leaf::Bool(*x), prefix, out),
        Value::I8(x) => leaf(Leaf::I8(*x), prefix, out),
        Value::U8(x) => leaf(Leaf::U8(*x), prefix, out),
        Value::I16(x) => leaf(Leaf::I16(*x), prefix, out),
        Value::U16(x) => leaf(Leaf::U16(*x), prefix, out),
        Value::I32(x) => leaf(Leaf::I32(*x), prefix, out),
        Value::U32(x) => leaf(Leaf::U32(*x), prefix, out),
        Value::I64(x) => leaf(Leaf::I64(*x), prefix, out),
        Value::U64(x) => leaf(Leaf::U64(*x), prefix, out),
        Value::F32(x) => leaf(Leaf::F32(*x), prefix, out),
        Value::F64(x) => leaf(Leaf::F64(*x), prefix, out),
        Value::String(s) => leaf(Leaf::Str(s), prefix, out),
        Value::Bytes(b) => leaf(Leaf::Bytes(b), prefix, out),
        Value::Time(t) => {
            out.push((child_name(prefix, "sec"), Leaf::U32(t.sec)));
            out.push((child_name(prefix, "nanosec"), Leaf::U32(t.nanosec)));
        }
        Value::Duration(d) => {
            out.push((child_name(prefix, "sec"), Leaf::I32(d.sec)));
            out.push((child_name(prefix, "nanosec"), Leaf::I32(d.nanosec)));
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                descend(prefix, &i.to_string(), v, out);
            }
        }
        Value::Struct(s) => {
            for (name, v) in s.fields() {
                descend(prefix, name, v, out);
            }
        }
    }
}

/// The leaves of `value` in [`flatten`]'s order, without their names, and its *shape*: the
/// length of every array met on the way, in order. Two messages of one type with the same
/// shape flatten to the same names, so a caller that has seen a shape can place the leaves
/// by position without building the names again.
pub fn leaves<'a>(value: &'a Value, out: &mut Vec<Leaf<'a>>, shape: &mut Vec<usize>) {
    match value {
        Value::Bool(x) => out.push(Leaf::Bool(*x)),
        Value::I8(x) => out.push(Leaf::I8(*x)),
        Value::U8(x) => out.push(Leaf::U8(*x)),
        Value::I16(x) => out.push(Leaf::I16(*x)),
        Value::U16(x) => out.push(Leaf::U16(*x)),
        Value::I32(x) => out.push(Leaf::I32(*x)),
        Value::U32(x) => out.push(Leaf::U32(*x)),
        Value::I64(x) => out.push(Leaf::I64(*x)),
        Value::U64(x) => out.push(Leaf::U64(*x)),
        Value::F32(x) => out.push(Leaf::F32(*x)),
        Value::F64(x) => out.push(Leaf::F64(*x)),
        Value::String(s) => out.push(Leaf::Str(s)),
        Value::Bytes(b) => out.push(Leaf::Bytes(b)),
        Value::Time(t) => {
            out.push(Leaf::U32(t.sec));
            out.push(Leaf::U32(t.nanosec));
        }
        Value::Duration(d) => {
            out.push(Leaf::I32(d.sec));
            out.push(Leaf::I32(d.nanosec));
        }
        Value::Array(items) => {
            shape.push(items.len());
            for v in items {
                leaves(v, out, shape);
            }
        }
        Value::Struct(s) => {
            for (_, v) in s.fields() {
                leaves(v, out, shape);
            }
        }
    }
}

/// The *shape* of `value` alone, as [`leaves`] gives it: the length of every array met on
/// the way, in order (what a first pass over a topic needs to find its columns).
pub fn shape(value: &Value, shape: &mut Vec<usize>) {
    match value {
        Value::Array(items) => {
            shape.push(items.len());
            // Arrays of scalars have no arrays inside.
            if items
                .first()
                .is_some_and(|v| matches!(v, Value::Array(_) | Value::Struct(_)))
            {
                for v in items {
                    self::shape(v, shape);
                }
            }
        }
        Value::Struct(s) => {
            for (_, v) in s.fields() {
                self::shape(v, shape);
            }
        }
        _ => {}
    }
}

fn child_name(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    }
}

fn descend<'a>(prefix: &mut String, name: &str, v: &'a Value, out: &mut Vec<(String, Leaf<'a>)>) {
    let len = prefix.len();
    if !prefix.is_empty() {
        prefix.push('.');
    }
    prefix.push_str(name);
    flatten_into(v, prefix, out);
    prefix.truncate(len);
}

/// The columns of a topic: the union of the flattened messages seen, in structural order.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TopicSchema {
    columns: Vec<Column>,
    index: BTreeMap<String, usize>,
}

impl TopicSchema {
    /// An empty schema.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the columns of one flattened message that are new, each right after the column
    /// that precedes it in that message. Returns whether any was added.
    pub fn observe(&mut self, row: &[(String, Leaf<'_>)]) -> bool {
        let mut next = 0usize;
        let mut added = false;
        for (name, leaf) in row {
            match self.index.get(name) {
                Some(&i) => next = i + 1,
                None => {
                    for i in self.index.values_mut() {
                        if *i >= next {
                            *i += 1;
                        }
                    }
                    self.index.insert(name.clone(), next);
                    self.columns.insert(
                        next,
                        Column {
                            name: name.clone(),
                            ty: leaf.column_type(),
                        },
                    );
                    next += 1;
                    added = true;
                }
            }
        }
        added
    }

    /// The columns, in order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The index of a column.
    pub fn position(&self, name: &str) -> Option<usize> {
        self.index.get(name).copied()
    }

    /// One flattened message's leaves placed in this schema's columns (`None` where the
    /// message has no such column). Leaves of columns the schema lacks are dropped:
    /// [`Self::observe`] the message first.
    pub fn align<'a>(&self, row: &[(String, Leaf<'a>)]) -> Vec<Option<Leaf<'a>>> {
        let mut out = vec![None; self.columns.len()];
        for (name, leaf) in row {
            if let Some(&i) = self.index.get(name) {
                out[i] = Some(*leaf);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::bag::value::{Struct, StructType, Time};

    fn st(name: &str, fields: &[(&str, Value)]) -> Value {
        let ty = Arc::new(StructType {
            name: name.into(),
            fields: fields.iter().map(|(n, _)| n.to_string()).collect(),
        });
        Value::Struct(Struct::new(ty, fields.iter().map(|(_, v)| v.clone()).collect()).unwrap())
    }

    fn joint_state(n: usize) -> Value {
        let header = st(
            "std_msgs/msg/Header",
            &[
                ("seq", Value::U32(1)),
                ("stamp", Value::Time(Time { sec: 2, nanosec: 3 })),
                ("frame_id", Value::String("base".into())),
            ],
        );
        st(
            "sensor_msgs/msg/JointState",
            &[
                ("header", header),
                (
                    "position",
                    Value::Array((0..n).map(|i| Value::F64(i as f64)).collect()),
                ),
                ("data", Value::Bytes(vec![1, 2])),
                ("after", Value::Bool(true)),
            ],
        )
    }

    #[test]
    fn leaves_are_flattens_leaves_and_the_shape_tells_the_names() {
        for n in [0, 2, 5] {
            let v = joint_state(n);
            let (mut leaves_out, mut shape) = (Vec::new(), Vec::new());
            leaves(&v, &mut leaves_out, &mut shape);
            let named: Vec<Leaf> = flatten(&v).into_iter().map(|(_, l)| l).collect();
            assert_eq!(leaves_out, named);
            assert_eq!(shape, [n]);
        }
        // A nested array and a time inside an array element.
        let v = st(
            "t/T",
            &[(
                "a",
                Value::Array(vec![
                    Value::Array(vec![Value::U8(1)]),
                    Value::Array(vec![Value::Time(Time { sec: 4, nanosec: 5 })]),
                ]),
            )],
        );
        let (mut leaves_out, mut shape) = (Vec::new(), Vec::new());
        leaves(&v, &mut leaves_out, &mut shape);
        let named: Vec<Leaf> = flatten(&v).into_iter().map(|(_, l)| l).collect();
        assert_eq!(leaves_out, named);
        assert_eq!(shape, [2, 1, 1]);
    }

    #[test]
    fn names_and_leaves() {
        let v = joint_state(2);
        let row = flatten(&v);
        let names: Vec<&str> = row.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "header.seq",
                "header.stamp.sec",
                "header.stamp.nanosec",
                "header.frame_id",
                "position.0",
                "position.1",
                "data",
                "after"
            ]
        );
        assert_eq!(row[5].1, Leaf::F64(1.0));
        assert_eq!(row[6].1, Leaf::Bytes(&[1, 2]));
        assert_eq!(flatten(&Value::F64(1.0))[0].0, "value");
    }

    #[test]
    fn schema_is_the_union_in_structural_order() {
        let mut schema = TopicSchema::new();
        let (a, b, c) = (joint_state(1), joint_state(3), joint_state(0));
        assert!(schema.observe(&flatten(&a)));
        assert!(schema.observe(&flatten(&b)));
        assert!(!schema.observe(&flatten(&c)));
        let names: Vec<&str> = schema.columns().iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "header.seq",
                "header.stamp.sec",
                "header.stamp.nanosec",
                "header.frame_id",
                "position.0",
                "position.1",
                "position.2",
                "data",
                "after"
            ]
        );
        assert_eq!(schema.columns()[6].ty, ColumnType::F64);
        assert_eq!(schema.position("after"), Some(8));
        let row = schema.align(&flatten(&c));
        assert_eq!(row[4], None);
        assert_eq!(row[8], Some(Leaf::Bool(true)));
    }
}
