//! Parser of ROS `.msg` message definitions, single or concatenated.
//!
//! A bag stores, per connection, the definition of its type followed by the definitions of
//! every type it uses, each introduced by a line of `=` and a `MSG: pkg/Type` line:
//! ROS 1 in the connection header's `message_definition`, ROS 2 in the `ros2msg` schema
//! of an MCAP file or the `message_definitions` table of a `.db3` file. Both are read here,
//! in two dialects that differ in the builtin types: ROS 1 has `time` and `duration`
//! (two 32-bit fields each) and a `Header` with a `seq`, and its `byte` is signed; ROS 2
//! has `builtin_interfaces/Time` (a plain message), bounded strings and sequences
//! (`string<=N`, `T[<=N]`), default values after a field, and its `byte` is unsigned.
//!
//! Type names are normalized to the ROS 2 form `pkg/msg/Type`; a bare `Header` is
//! `std_msgs/msg/Header`, and any other bare name is looked up in the package of the type
//! that uses it.
use std::collections::BTreeMap;

use super::error::{BagError, BagResult};

/// Which ROS the definition text is written for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Dialect {
    /// ROS 1.
    Ros1,
    /// ROS 2.
    Ros2,
}

/// A fixed-size primitive type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Primitive {
    /// `bool`, one byte.
    Bool,
    /// `int8` (ROS 1 `byte`).
    I8,
    /// `uint8` (`char`, ROS 2 `byte`).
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
}

impl Primitive {
    /// Size in bytes (also its CDR alignment).
    pub fn size(self) -> usize {
        match self {
            Primitive::Bool | Primitive::I8 | Primitive::U8 => 1,
            Primitive::I16 | Primitive::U16 => 2,
            Primitive::I32 | Primitive::U32 | Primitive::F32 => 4,
            Primitive::I64 | Primitive::U64 | Primitive::F64 => 8,
        }
    }
}

/// The element type of a field.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum BaseType {
    /// A primitive.
    Primitive(Primitive),
    /// `string`, or `string<=N` with `bound: Some(N)`.
    String {
        /// Upper bound on the length, for bounded strings.
        bound: Option<usize>,
    },
    /// ROS 1 `time`.
    Time,
    /// ROS 1 `duration`.
    Duration,
    /// Another message type, normalized (`geometry_msgs/msg/Point`).
    Named(String),
}

/// Whether, and how, a field is an array.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ArrayKind {
    /// Not an array.
    Scalar,
    /// `T[N]`: exactly N elements, no length on the wire.
    Fixed(usize),
    /// `T[<=N]` (ROS 2): at most N elements, length on the wire.
    Bounded(usize),
    /// `T[]`: length on the wire.
    Unbounded,
}

/// A field of a message definition.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDef {
    /// Field name.
    pub name: String,
    /// Element type.
    pub ty: BaseType,
    /// Array kind.
    pub array: ArrayKind,
}

/// A constant of a message definition (not on the wire).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConstantDef {
    /// Constant name.
    pub name: String,
    /// Its type (a primitive or a string).
    pub ty: BaseType,
    /// Its value as written (a string constant's quotes removed).
    pub value: String,
}

/// One message type's definition.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MsgDef {
    /// Normalized type name (`sensor_msgs/msg/JointState`).
    pub name: String,
    /// Fields, in order.
    pub fields: Vec<FieldDef>,
    /// Constants, in order.
    pub constants: Vec<ConstantDef>,
}

/// A set of message definitions by normalized type name, as parsed from one connection's
/// (concatenated) definition text.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Definitions {
    types: BTreeMap<String, MsgDef>,
}

impl Definitions {
    /// Parses a concatenated definition whose first part defines `top` (its name in any
    /// spelling: `pkg/Type` or `pkg/msg/Type`). Later parts must start with `MSG: pkg/Type`.
    pub fn parse(top: &str, text: &str, dialect: Dialect) -> BagResult<Self> {
        let mut defs = Definitions::default();
        for def in parse_concatenated(top, text, dialect)? {
            // The first definition of a name wins (a name defined twice is the same type).
            defs.types.entry(def.name.clone()).or_insert(def);
        }
        Ok(defs)
    }

    /// The definition of a normalized type name.
    pub fn get(&self, name: &str) -> Option<&MsgDef> {
        self.types.get(name)
    }

    /// Adds a definition (replacing one of the same name).
    pub fn insert(&mut self, def: MsgDef) {
        self.types.insert(def.name.clone(), def);
    }

    /// The definitions, by name.
    pub fn iter(&self) -> impl Iterator<Item = &MsgDef> {
        self.types.values()
    }

    /// Number of definitions.
    pub fn len(&self) -> usize {
        self.types.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.types.is_empty()
    }
}

/// Normalizes a type name to `pkg/msg/Type`: `pkg/Type` gains the `msg`; names that already
/// have three parts (`pkg/msg/Type`, `pkg/srv/Type_Request`, `pkg/action/…`) are kept.
pub fn normalize_type_name(name: &str) -> BagResult<String> {
    let parts: Vec<&str> = name.trim().split('/').collect();
    let ok = |p: &str| !p.is_empty() && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    match parts.as_slice() {
        [pkg, ty] if ok(pkg) && ok(ty) => Ok(format!("{pkg}/msg/{ty}")),
        [pkg, kind, ty] if ok(pkg) && ok(kind) && ok(ty) => Ok(format!("{pkg}/{kind}/{ty}")),
        _ => Err(BagError::Definition {
            msgtype: name.to_string(),
            detail: "a type name must be `pkg/Type` or `pkg/msg/Type`".to_string(),
        }),
    }
}

/// Parses one message definition (no `MSG:` separators) of type `name`.
pub fn parse_msg(name: &str, text: &str, dialect: Dialect) -> BagResult<MsgDef> {
    let name = normalize_type_name(name)?;
    let mut def = MsgDef {
        name: name.clone(),
        fields: Vec::new(),
        constants: Vec::new(),
    };
    let package = name.split('/').next().unwrap_or_default().to_string();
    for (lineno, raw) in text.lines().enumerate() {
        parse_line(raw, &package, dialect, &mut def).map_err(|detail| BagError::Definition {
            msgtype: name.clone(),
            detail: format!("line {}: {detail}: `{}`", lineno + 1, raw.trim()),
        })?;
    }
    Ok(def)
}

/// Parses a concatenated definition: the first part defines `top`, each later part starts
/// after a separator line of `=` with `MSG: pkg/Type`.
pub fn parse_concatenated(top: &str, text: &str, dialect: Dialect) -> BagResult<Vec<MsgDef>> {
    let mut out = Vec::new();
    let mut name = top.to_string();
    let mut body = String::new();
    let mut expect_header = false;
    for line in text.lines() {
        let trimmed = line.trim();
        if is_separator(trimmed) {
            out.push(parse_msg(&name, &body, dialect)?);
            body.clear();
            expect_header = true;
            continue;
        }
        if expect_header {
            if trimmed.is_empty() {
                continue;
            }
            name = trimmed
                .strip_prefix("MSG:")
                .map(|n| n.trim().to_string())
                .ok_or_else(|| BagError::Definition {
                    msgtype: top.to_string(),
                    detail: format!(
                        "expected `MSG: pkg/Type` after a separator, found `{trimmed}`"
                    ),
                })?;
            expect_header = false;
            continue;
        }
        body.push_str(line);
        body.push('\n');
    }
    if expect_header {
        return Err(BagError::Definition {
            msgtype: top.to_string(),
            detail: "the definition ends with a separator".to_string(),
        });
    }
    out.push(parse_msg(&name, &body, dialect)?);
    Ok(out)
}

fn is_separator(line: &str) -> bool {
    line.len() >= 3 && line.bytes().all(|b| b == b'=')
}

fn is_ident(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn parse_line(raw: &str, package: &str, dialect: Dialect, def: &mut MsgDef) -> Result<(), String> {
    let line = raw.trim();
    if line.is_empty() || line.starts_with('#') || line.starts_with('@') {
        return Ok(());
    }
    let split = line
        .find(|c: char| c.is_ascii_whitespace())
        .ok_or("a field needs a type and a name")?;
    let (type_token, rest) = line.split_at(split);
    let rest = rest.trim_start();
    let name_len = rest
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    let (name, after) = rest.split_at(name_len);
    if !is_ident(name) {
        return Err(format!("bad field or constant name `{name}`"));
    }
    let after = after.trim_start();
    let (ty, array) = parse_type(type_token, package, dialect)?;
    if let Some(value) = after.strip_prefix('=') {
        // A constant. A string constant's value is the rest of the line (`#` included).
        if array != ArrayKind::Scalar {
            return Err("a constant cannot be an array".into());
        }
        let value = match ty {
            BaseType::String { .. } => unquote(value.trim()),
            BaseType::Primitive(_) => strip_comment(value).trim().to_string(),
            _ => return Err("a constant must be a primitive or a string".into()),
        };
        if value.is_empty() && !matches!(ty, BaseType::String { .. }) {
            return Err("a constant needs a value".into());
        }
        def.constants.push(ConstantDef {
            name: name.to_string(),
            ty,
            value,
        });
        return Ok(());
    }
    // A field; what follows the name is a comment or (ROS 2) a default value, not on the wire.
    let after = strip_comment(after).trim();
    if !after.is_empty() && dialect == Dialect::Ros1 {
        return Err(format!("unexpected `{after}` after the field name"));
    }
    def.fields.push(FieldDef {
        name: name.to_string(),
        ty,
        array,
    });
    Ok(())
}

fn strip_comment(s: &str) -> &str {
    s.find('#').map_or(s, |i| &s[..i])
}

fn unquote(s: &str) -> String {
    let b = s.as_bytes();
    if b.len() >= 2 && (b[0] == b'"' || b[0] == b'\'') && b[b.len() - 1] == b[0] {
        s[1..s.len() - 1].to_string()
    } else {
        s.to_string()
    }
}

fn parse_count(s: &str) -> Result<usize, String> {
    s.trim()
        .parse::<usize>()
        .map_err(|_| format!("bad array size or bound `{s}`"))
}

/// Parses a field's type token (`float64[3]`, `string<=5[<=2]`, `geometry_msgs/Point[]`).
fn parse_type(
    token: &str,
    package: &str,
    dialect: Dialect,
) -> Result<(BaseType, ArrayKind), String> {
    let (base, array) = match token.find('[') {
        None => (token, ArrayKind::Scalar),
        Some(i) => {
            let inner = token[i + 1..]
                .strip_suffix(']')
                .ok_or_else(|| format!("bad array type `{token}`"))?;
            let array = if inner.is_empty() {
                ArrayKind::Unbounded
            } else if let Some(bound) = inner.strip_prefix("<=") {
                ArrayKind::Bounded(parse_count(bound)?)
            } else {
                ArrayKind::Fixed(parse_count(inner)?)
            };
            (&token[..i], array)
        }
    };
    let ty = match base {
        "bool" => BaseType::Primitive(Primitive::Bool),
        "int8" => BaseType::Primitive(Primitive::I8),
        "uint8" | "char" => BaseType::Primitive(Primitive::U8),
        "byte" => BaseType::Primitive(match dialect {
            Dialect::Ros1 => Primitive::I8,
            Dialect::Ros2 => Primitive::U8,
        }),
        "int16" => BaseType::Primitive(Primitive::I16),
        "uint16" => BaseType::Primitive(Primitive::U16),
        "int32" => BaseType::Primitive(Primitive::I32),
        "uint32" => BaseType::Primitive(Primitive::U32),
        "int64" => BaseType::Primitive(Primitive::I64),
        "uint64" => BaseType::Primitive(Primitive::U64),
        "float32" => BaseType::Primitive(Primitive::F32),
        "float64" => BaseType::Primitive(Primitive::F64),
        "string" => BaseType::String { bound: None },
        "wstring" => return Err("wstring is not supported".into()),
        "time" if dialect == Dialect::Ros1 => BaseType::Time,
        "duration" if dialect == Dialect::Ros1 => BaseType::Duration,
        "time" => BaseType::Named("builtin_interfaces/msg/Time".into()),
        "duration" => BaseType::Named("builtin_interfaces/msg/Duration".into()),
        "Header" => BaseType::Named("std_msgs/msg/Header".into()),
        _ => {
            if let Some(bound) = base.strip_prefix("string<=") {
                BaseType::String {
                    bound: Some(parse_count(bound)?),
                }
            } else if base.contains('/') {
                BaseType::Named(
                    normalize_type_name(base).map_err(|_| format!("bad type `{base}`"))?,
                )
            } else if is_ident(base) {
                BaseType::Named(format!("{package}/msg/{base}"))
            } else {
                return Err(format!("bad type `{base}`"));
            }
        }
    };
    Ok((ty, array))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(name: &str, ty: BaseType, array: ArrayKind) -> FieldDef {
        FieldDef {
            name: name.into(),
            ty,
            array,
        }
    }

    #[test]
    fn ros1_concatenated_with_constants_and_builtins() {
        let text = "\
# comment line
uint8 MODE=1 # a comment
string GREETING=hello # kept
Header header
time t
duration d
byte b
char c
float64[3] fixed
Item[] items  # trailing comment
================================================================================
MSG: std_msgs/Header
uint32 seq
time stamp
string frame_id

================================================================================
MSG: my_pkg/Item
geometry_msgs/Point p
";
        let defs = Definitions::parse("my_pkg/Thing", text, Dialect::Ros1).unwrap();
        assert_eq!(defs.len(), 3);
        let thing = defs.get("my_pkg/msg/Thing").unwrap();
        assert_eq!(thing.constants.len(), 2);
        assert_eq!(thing.constants[0].value, "1");
        assert_eq!(thing.constants[1].value, "hello # kept");
        assert_eq!(
            thing.fields,
            vec![
                field(
                    "header",
                    BaseType::Named("std_msgs/msg/Header".into()),
                    ArrayKind::Scalar
                ),
                field("t", BaseType::Time, ArrayKind::Scalar),
                field("d", BaseType::Duration, ArrayKind::Scalar),
                field("b", BaseType::Primitive(Primitive::I8), ArrayKind::Scalar),
                field("c", BaseType::Primitive(Primitive::U8), ArrayKind::Scalar),
                field(
                    "fixed",
                    BaseType::Primitive(Primitive::F64),
                    ArrayKind::Fixed(3)
                ),
                field(
                    "items",
                    BaseType::Named("my_pkg/msg/Item".into()),
                    ArrayKind::Unbounded
                ),
            ]
        );
        let item = defs.get("my_pkg/msg/Item").unwrap();
        assert_eq!(
            item.fields[0].ty,
            BaseType::Named("geometry_msgs/msg/Point".into())
        );
        assert_eq!(defs.get("std_msgs/msg/Header").unwrap().fields.len(), 3);
    }

    #[test]
    fn ros2_bounds_defaults_and_quoted_constants() {
        let text = "\
string GREETING=\"hello\"
int32 X = -5
string<=8 short
int32[<=4] bounded
string<=3[<=2] both
int32 with_default 7
byte b
builtin_interfaces/Time stamp
";
        let def = parse_msg("p/msg/T", text, Dialect::Ros2).unwrap();
        assert_eq!(def.constants[0].value, "hello");
        assert_eq!(def.constants[1].value, "-5");
        assert_eq!(
            def.fields,
            vec![
                field(
                    "short",
                    BaseType::String { bound: Some(8) },
                    ArrayKind::Scalar
                ),
                field(
                    "bounded",
                    BaseType::Primitive(Primitive::I32),
                    ArrayKind::Bounded(4)
                ),
                field(
                    "both",
                    BaseType::String { bound: Some(3) },
                    ArrayKind::Bounded(2)
                ),
                field(
                    "with_default",
                    BaseType::Primitive(Primitive::I32),
                    ArrayKind::Scalar
                ),
                field("b", BaseType::Primitive(Primitive::U8), ArrayKind::Scalar),
                field(
                    "stamp",
                    BaseType::Named("builtin_interfaces/msg/Time".into()),
                    ArrayKind::Scalar
                ),
            ]
        );
    }

    #[test]
    fn errors_name_the_line() {
        let err = parse_msg("p/T", "int32 ok\nfloat64[x] bad\n", Dialect::Ros1).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("p/msg/T") && msg.contains("line 2"), "{msg}");
        assert!(parse_msg("p/T", "int32", Dialect::Ros1).is_err());
        assert!(parse_msg("p/T", "int32 a extra", Dialect::Ros1).is_err());
        assert!(parse_msg("p/T", "wstring w", Dialect::Ros2).is_err());
        assert!(parse_msg("p/T", "int32[] C=1", Dialect::Ros1).is_err());
        assert!(Definitions::parse("p/T", "int32 a\n=====\nint32 b\n", Dialect::Ros1).is_err());
        assert!(Definitions::parse("p/T", "int32 a\n=====\n", Dialect::Ros1).is_err());
        assert!(normalize_type_name("a/b/c/d").is_err());
        assert!(normalize_type_name("nope").is_err());
    }

    #[test]
    fn crlf_and_empty_definitions() {
        let def = parse_msg("std_msgs/Empty", "", Dialect::Ros2).unwrap();
        assert!(def.fields.is_empty());
        let def = parse_msg("p/T", "int32 a\r\nint8 b\r\n", Dialect::Ros1).unwrap();
        assert_eq!(def.fields.len(), 2);
    }
}
