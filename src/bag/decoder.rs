//! [`Decoder`]: a message type compiled once, from its definitions, into a resolved layout
//! that the ROS 1 ([`super::ros1ser`]) and CDR ([`super::cdr`]) decoders walk per message,
//! into a [`Value`] or leaf by leaf ([`super::walk`]).
//!
//! Compiling resolves every type name (the bag's own definitions first, then the built-in
//! table of [`super::types`]), rejects cycles, shares each nested type's layout and field
//! names between all its uses, and computes each type's smallest encoded size, which caps
//! array lengths read from a message before anything is allocated for them.
use std::collections::BTreeMap;
use std::sync::Arc;

use super::error::{BagError, BagResult, DecodeError};
pub use super::layout::Encoding;
use super::layout::{FieldLayout, Kind, Layout};
use super::msgdef::{normalize_type_name, BaseType, Definitions, Dialect};
use super::types::builtin;
use super::value::{StructType, Value};
use super::walk::Visit;
use super::{cdr, ros1ser};

/// Deepest nesting of message types accepted (the decoders recurse once per level).
pub const MAX_DEPTH: usize = 100;

/// A compiled message type: decodes the bytes of its messages into [`Value`]s.
#[derive(Debug, Clone)]
pub struct Decoder {
    msgtype: String,
    encoding: Encoding,
    root: Arc<Layout>,
}

impl Decoder {
    /// Compiles `msgtype` (any spelling) from `definitions`, falling back to the built-in
    /// table for types they lack. An error names the first type that cannot be resolved.
    pub fn new(
        msgtype: &str,
        definitions: &Definitions,
        dialect: Dialect,
        encoding: Encoding,
    ) -> BagResult<Self> {
        let top = normalize_type_name(msgtype)?;
        let mut compiler = Compiler {
            definitions,
            dialect,
            top: &top,
            done: BTreeMap::new(),
            stack: Vec::new(),
        };
        let root = compiler.compile(&top, None)?;
        Ok(Decoder {
            msgtype: top,
            encoding,
            root,
        })
    }

    /// Compiles `msgtype` from a (concatenated) definition text; with no text, from the
    /// built-in table alone. An empty text defines a message without fields
    /// (`std_msgs/Empty`), unless the type is built in (some writers leave the text empty).
    pub fn from_text(
        msgtype: &str,
        text: Option<&str>,
        dialect: Dialect,
        encoding: Encoding,
    ) -> BagResult<Self> {
        let definitions = match text {
            Some(t) if !t.trim().is_empty() => Definitions::parse(msgtype, t, dialect)?,
            Some(t) if builtin(&normalize_type_name(msgtype)?, dialect).is_none() => {
                Definitions::parse(msgtype, t, dialect)?
            }
            _ => Definitions::default(),
        };
        Self::new(msgtype, &definitions, dialect, encoding)
    }

    /// The normalized type name (`sensor_msgs/msg/JointState`).
    pub fn msgtype(&self) -> &str {
        &self.msgtype
    }

    /// The encoding it decodes.
    pub fn encoding(&self) -> Encoding {
        self.encoding
    }

    /// The top-level struct type (its field names).
    pub fn struct_type(&self) -> &Arc<StructType> {
        &self.root.ty
    }

    /// Decodes one message's bytes. Running out of bytes, lengths beyond the data,
    /// bytes left over (beyond CDR's final padding), and bad CDR headers or string
    /// terminators are errors naming the offset and the field.
    pub fn decode(&self, data: &[u8]) -> Result<Value, DecodeError> {
        match self.encoding {
            Encoding::Ros1 => ros1ser::decode(&self.root, data),
            Encoding::Cdr => cdr::decode(&self.root, data),
        }
    }

    /// Walks one message's bytes ([`super::walk`]): its leaves and array lengths go to `v`
    /// as they are read, without a [`Value`]. The checks and errors are [`Self::decode`]'s;
    /// on an error, `v` has seen the leaves before it.
    pub fn walk(&self, data: &[u8], v: &mut impl Visit) -> Result<(), DecodeError> {
        match self.encoding {
            Encoding::Ros1 => ros1ser::walk(&self.root, data, v),
            Encoding::Cdr => cdr::walk(&self.root, data, v),
        }
    }

    #[cfg(test)]
    pub(crate) fn layout(&self) -> &Arc<Layout> {
        &self.root
    }
}

struct Compiler<'a> {
    definitions: &'a Definitions,
    dialect: Dialect,
    top: &'a str,
    done: BTreeMap<String, Arc<Layout>>,
    stack: Vec<String>,
}

impl Compiler<'_> {
    fn compile(&mut self, name: &str, used_by: Option<&str>) -> BagResult<Arc<Layout>> {
        if let Some(l) = self.done.get(name) {
            return Ok(l.clone());
        }
        if self.stack.len() >= MAX_DEPTH {
            return Err(BagError::Definition {
                msgtype: self.top.to_string(),
                detail: format!("types nested more than {MAX_DEPTH} deep (at {name})"),
            });
        }
        if self.stack.iter().any(|s| s == name) {
            return Err(BagError::Definition {
                msgtype: self.top.to_string(),
                detail: format!("type {name} contains itself ({})", self.stack.join(" > ")),
            });
        }
        let def = match self.definitions.get(name) {
            Some(d) => d.clone(),
            None => builtin(name, self.dialect).ok_or_else(|| BagError::Definition {
                msgtype: self.top.to_string(),
                detail: match used_by {
                    Some(user) => format!("type {name}, used by {user}, has no definition"),
                    None => format!("type {name} has no definition"),
                },
            })?,
        };
        self.stack.push(name.to_string());
        let mut fields = Vec::with_capacity(def.fields.len());
        for f in &def.fields {
            let kind = match &f.ty {
                BaseType::Primitive(p) => Kind::Prim(*p),
                BaseType::String { .. } => Kind::String,
                BaseType::Time => Kind::Time,
                BaseType::Duration => Kind::Duration,
                BaseType::Named(n) => Kind::Struct(self.compile(n, Some(name))?),
            };
            fields.push(FieldLayout {
                kind,
                array: f.array,
            });
        }
        self.stack.pop();
        let min = |e| {
            fields
                .iter()
                .fold(0usize, |acc, f| acc.saturating_add(f.min_size(e)))
        };
        let (min_ros1, min_cdr) = (min(Encoding::Ros1), min(Encoding::Cdr).max(1));
        let layout = Arc::new(Layout {
            ty: Arc::new(StructType {
                name: name.to_string(),
                fields: def.fields.iter().map(|f| f.name.clone()).collect(),
            }),
            fields,
            min_ros1,
            min_cdr,
        });
        self.done.insert(name.to_string(), layout.clone());
        Ok(layout)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolves_with_builtins_and_rejects_cycles() {
        let d =
            Decoder::from_text("tf2_msgs/TFMessage", None, Dialect::Ros2, Encoding::Cdr).unwrap();
        assert_eq!(d.msgtype(), "tf2_msgs/msg/TFMessage");
        assert_eq!(d.struct_type().fields, vec!["transforms".to_string()]);
        let err = Decoder::from_text(
            "a/A",
            Some("B b\n===\nMSG: a/B\nA a\n"),
            Dialect::Ros1,
            Encoding::Ros1,
        )
        .unwrap_err();
        assert!(err.to_string().contains("contains itself"), "{err}");
        let err = Decoder::from_text("a/A", Some("Missing m\n"), Dialect::Ros1, Encoding::Ros1)
            .unwrap_err();
        assert!(
            err.to_string().contains("a/msg/Missing, used by a/msg/A"),
            "{err}"
        );
        let err = Decoder::from_text("a/Nothing", None, Dialect::Ros1, Encoding::Ros1).unwrap_err();
        assert!(
            err.to_string().contains("a/msg/Nothing has no definition"),
            "{err}"
        );
    }

    #[test]
    fn deep_nesting_is_refused() {
        let mut text = String::from("T1 a\n");
        for i in 1..=200 {
            text.push_str(&format!("===\nMSG: p/T{i}\nT{} a\n", i + 1));
        }
        text.push_str("===\nMSG: p/T201\nint8 x\n");
        let err =
            Decoder::from_text("p/T0", Some(&text), Dialect::Ros1, Encoding::Ros1).unwrap_err();
        assert!(err.to_string().contains("nested more than 100"), "{err}");
    }

    #[test]
    fn minimal_sizes() {
        let d = Decoder::from_text("std_msgs/Header", None, Dialect::Ros1, Encoding::Ros1).unwrap();
        assert_eq!(d.layout().min_ros1, 4 + 8 + 4);
        assert!(Decoder::from_text("p/E", None, Dialect::Ros2, Encoding::Cdr).is_err());
        let d = Decoder::from_text("p/E", Some(""), Dialect::Ros2, Encoding::Cdr).unwrap();
        assert_eq!((d.layout().min_ros1, d.layout().min_cdr), (0, 1));
        // An empty text for a built-in type is taken as missing.
        let d =
            Decoder::from_text("std_msgs/String", Some(""), Dialect::Ros1, Encoding::Ros1).unwrap();
        assert_eq!(d.struct_type().fields, vec!["data".to_string()]);
    }
}
