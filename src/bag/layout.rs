//! The resolved layout of a message type, which [`super::Decoder`] compiles once and the
//! per-message decoders walk: [`super::ros1ser`] and [`super::cdr`] into a
//! [`Value`](super::Value), [`super::walk`] leaf by leaf, over [`super::wire`]'s reads. A
//! leaf of those files, so the decoder that dispatches to them is the only file that
//! imports them.
use std::sync::Arc;

use super::error::DecodeError;
use super::msgdef::{ArrayKind, Primitive};
use super::value::StructType;

/// How a message's bytes are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// ROS 1 serialization: little-endian, packed, `uint32` lengths.
    Ros1,
    /// OMG CDR (XCDR1) with its 4-byte encapsulation header, little or big endian: ROS 2.
    Cdr,
}

/// The element type of a resolved field.
#[derive(Debug)]
pub(crate) enum Kind {
    Prim(Primitive),
    String,
    Time,
    Duration,
    Struct(Arc<Layout>),
}

/// A resolved field.
#[derive(Debug)]
pub(crate) struct FieldLayout {
    pub kind: Kind,
    pub array: ArrayKind,
}

/// A resolved message type.
#[derive(Debug)]
pub(crate) struct Layout {
    pub ty: Arc<StructType>,
    pub fields: Vec<FieldLayout>,
    /// Smallest size of a value of this type in ROS 1 serialization.
    pub min_ros1: usize,
    /// Smallest size in CDR, alignment padding not counted (an empty struct takes one byte).
    pub min_cdr: usize,
}

impl Kind {
    pub(crate) fn min_size(&self, encoding: Encoding) -> usize {
        match (self, encoding) {
            (Kind::Prim(p), _) => p.size(),
            (Kind::String, Encoding::Ros1) => 4,
            // Length and the NUL.
            (Kind::String, Encoding::Cdr) => 4,
            (Kind::Time | Kind::Duration, _) => 8,
            (Kind::Struct(l), Encoding::Ros1) => l.min_ros1,
            (Kind::Struct(l), Encoding::Cdr) => l.min_cdr,
        }
    }
}

impl FieldLayout {
    pub(crate) fn min_size(&self, encoding: Encoding) -> usize {
        match self.array {
            ArrayKind::Scalar => self.kind.min_size(encoding),
            ArrayKind::Fixed(n) => n.saturating_mul(self.kind.min_size(encoding)),
            ArrayKind::Bounded(_) | ArrayKind::Unbounded => 4,
        }
    }
}

/// Most elements accepted in one array whose elements may take no bytes (arrays of empty
/// ROS 1 messages), which the remaining bytes cannot bound.
pub(crate) const MAX_ZERO_SIZE_ELEMENTS: usize = 1 << 16;

/// Prepends a field name (or array index) to the path of an error coming out of it.
pub(crate) fn in_field(mut e: DecodeError, name: &str) -> DecodeError {
    e.field = if e.field == "-" {
        name.to_string()
    } else {
        format!("{name}.{}", e.field)
    };
    e
}
