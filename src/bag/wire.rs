//! The walk shared by the two message encodings: reads a value of a compiled [`Layout`]
//! from bytes, for ROS 1 serialization ([`super::ros1ser`]) and CDR ([`super::cdr`]). The
//! cursor's reads (alignment, lengths, strings, primitives) also serve [`super::walk`],
//! which visits the same bytes without building a [`Value`].
//!
//! The two differ in four rules, fixed per instantiation by the `CDR` and `LE` constants
//! (so each compiles to its own straight-line code): CDR aligns every primitive, length and
//! string to its size (4 for lengths and strings, up to 8), counted from `base`, the start
//! of the data after the encapsulation header, and aligns a primitive array's elements only
//! when it has any; CDR strings count and end with a NUL; an empty CDR struct takes one
//! byte; and CDR may be big-endian. Every length read from the data is checked against the
//! bytes left before anything is allocated for it.
use super::error::DecodeError;
use super::flatten::Leaf;
use super::layout::{in_field, FieldLayout, Kind, Layout, MAX_ZERO_SIZE_ELEMENTS};
use super::msgdef::{ArrayKind, Primitive};
use super::value::{Duration, Struct, Time, Value};

/// A cursor over one message's bytes.
pub(crate) struct Wire<'a, const CDR: bool, const LE: bool> {
    buf: &'a [u8],
    pos: usize,
    /// Where alignment is counted from, and what error offsets add (the CDR header).
    base: usize,
}

fn bytes<const N: usize>(b: &[u8]) -> [u8; N] {
    let mut a = [0u8; N];
    a.copy_from_slice(&b[..N]);
    a
}

macro_rules! num {
    ($t:ty, $b:expr, $le:expr) => {{
        let a = bytes::<{ std::mem::size_of::<$t>() }>($b);
        if $le {
            <$t>::from_le_bytes(a)
        } else {
            <$t>::from_be_bytes(a)
        }
    }};
}

impl<'a, const CDR: bool, const LE: bool> Wire<'a, CDR, LE> {
    /// A cursor over `buf`, starting at `base`.
    pub(crate) fn new(buf: &'a [u8], base: usize) -> Self {
        Wire {
            buf,
            pos: base,
            base,
        }
    }

    /// Bytes not read yet.
    pub(crate) fn remaining(&self) -> usize {
        self.buf.len().saturating_sub(self.pos)
    }

    pub(crate) fn error(&self, detail: impl Into<String>) -> DecodeError {
        DecodeError {
            // Alignment may have stepped past the end.
            offset: self.pos.min(self.buf.len()),
            len: self.buf.len(),
            field: "-".to_string(),
            detail: detail.into(),
        }
    }

    pub(super) fn align(&mut self, n: usize) {
        if CDR {
            let rel = self.pos - self.base;
            self.pos += (n - rel % n) % n;
        }
    }

    pub(super) fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
        match end {
            Some(end) => {
                let s = &self.buf[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => Err(self.error(format!("needs {n} bytes, {} left", self.remaining()))),
        }
    }

    pub(super) fn u32(&mut self) -> Result<u32, DecodeError> {
        self.align(4);
        let b = self.take(4)?;
        Ok(num!(u32, b, LE))
    }

    /// The bytes of `n` consecutive `p`s (aligned to `p`'s size first when there are any),
    /// checked to fit before they are taken.
    pub(super) fn prim_run(&mut self, p: Primitive, n: usize) -> Result<&'a [u8], DecodeError> {
        let size = p.size();
        self.check_count(n, size)?;
        if n > 0 {
            self.align(size);
        }
        self.take(n * size)
    }

    /// The fewest bytes an array element of `kind`, other than a primitive, takes in this
    /// encoding (a string or time: 4).
    pub(super) fn min_element(kind: &Kind) -> usize {
        match kind {
            Kind::Struct(l) if CDR => l.min_cdr,
            Kind::Struct(l) => l.min_ros1,
            _ => 4,
        }
    }

    /// Checks that `n` elements of at least `min` bytes each fit in what is left.
    pub(super) fn check_count(&self, n: usize, min: usize) -> Result<(), DecodeError> {
        let fits = match self.remaining().checked_div(min) {
            Some(most) => n <= most,
            None => n <= MAX_ZERO_SIZE_ELEMENTS,
        };
        if fits {
            Ok(())
        } else {
            Err(self.error(format!(
                "array of {n} elements of at least {min} bytes, {} bytes left",
                self.remaining()
            )))
        }
    }

    /// A primitive from its bytes (`b` holds at least its size), as a [`Leaf`].
    pub(super) fn leaf(p: Primitive, b: &[u8]) -> Leaf<'static> {
        match p {
            Primitive::Bool => Leaf::Bool(b[0] != 0),
            Primitive::I8 => Leaf::I8(b[0] as i8),
            Primitive::U8 => Leaf::U8(b[0]),
            Primitive::I16 => Leaf::I16(num!(i16, b, LE)),
            Primitive::U16 => Leaf::U16(num!(u16, b, LE)),
            Primitive::I32 => Leaf::I32(num!(i32, b, LE)),
            Primitive::U32 => Leaf::U32(num!(u32, b, LE)),
            Primitive::I64 => Leaf::I64(num!(i64, b, LE)),
            Primitive::U64 => Leaf::U64(num!(u64, b, LE)),
            Primitive::F32 => Leaf::F32(num!(f32, b, LE)),
            Primitive::F64 => Leaf::F64(num!(f64, b, LE)),
        }
    }

    fn prim(p: Primitive, b: &[u8]) -> Value {
        match p {
            Primitive::Bool => Value::Bool(b[0] != 0),
            Primitive::I8 => Value::I8(b[0] as i8),
            Primitive::U8 => Value::U8(b[0]),
            Primitive::I16 => Value::I16(num!(i16, b, LE)),
            Primitive::U16 => Value::U16(num!(u16, b, LE)),
            Primitive::I32 => Value::I32(num!(i32, b, LE)),
            Primitive::U32 => Value::U32(num!(u32, b, LE)),
            Primitive::I64 => Value::I64(num!(i64, b, LE)),
            Primitive::U64 => Value::U64(num!(u64, b, LE)),
            Primitive::F32 => Value::F32(num!(f32, b, LE)),
            Primitive::F64 => Value::F64(num!(f64, b, LE)),
        }
    }

    /// Reads a string's bytes (without CDR's final NUL), not yet checked as UTF-8.
    pub(super) fn string_bytes(&mut self) -> Result<&'a [u8], DecodeError> {
        let n = self.u32()? as usize;
        if n > self.remaining() {
            return Err(self.error(format!("string of {n} bytes, {} left", self.remaining())));
        }
        let b = self.take(n)?;
        if CDR {
            match b.split_last() {
                None => Ok(b),
                Some((0, s)) => Ok(s),
                Some(_) => {
                    self.pos -= 1;
                    Err(self.error("string does not end with a NUL"))
                }
            }
        } else {
            Ok(b)
        }
    }

    fn string(&mut self) -> Result<String, DecodeError> {
        let b = self.string_bytes()?;
        Ok(match std::str::from_utf8(b) {
            Ok(s) => s.to_string(),
            Err(_) => String::from_utf8_lossy(b).into_owned(),
        })
    }

    fn one(&mut self, kind: &Kind) -> Result<Value, DecodeError> {
        Ok(match kind {
            Kind::Prim(p) => {
                self.align(p.size());
                let b = self.take(p.size())?;
                Self::prim(*p, b)
            }
            Kind::String => Value::String(self.string()?),
            Kind::Time => {
                let sec = self.u32()?;
                let nanosec = self.u32()?;
                Value::Time(Time { sec, nanosec })
            }
            Kind::Duration => {
                let sec = self.u32()? as i32;
                let nanosec = self.u32()? as i32;
                Value::Duration(Duration { sec, nanosec })
            }
            Kind::Struct(l) => Value::Struct(self.read_struct(l)?),
        })
    }

    fn array(&mut self, kind: &Kind, n: usize) -> Result<Value, DecodeError> {
        match kind {
            Kind::Prim(p) => {
                let size = p.size();
                let b = self.prim_run(*p, n)?;
                if *p == Primitive::U8 {
                    return Ok(Value::Bytes(b.to_vec()));
                }
                Ok(Value::Array(
                    b.chunks_exact(size).map(|c| Self::prim(*p, c)).collect(),
                ))
            }
            _ => {
                self.check_count(n, Self::min_element(kind))?;
                let mut out = Vec::with_capacity(n);
                for i in 0..n {
                    out.push(self.one(kind).map_err(|e| in_field(e, &i.to_string()))?);
                }
                Ok(Value::Array(out))
            }
        }
    }

    fn field(&mut self, f: &FieldLayout) -> Result<Value, DecodeError> {
        match f.array {
            ArrayKind::Scalar => self.one(&f.kind),
            ArrayKind::Fixed(n) => self.array(&f.kind, n),
            ArrayKind::Bounded(_) | ArrayKind::Unbounded => {
                // `array` checks the length against the bytes left.
                let n = self.u32()? as usize;
                self.array(&f.kind, n)
            }
        }
    }

    /// Reads a struct of `layout`.
    pub(crate) fn read_struct(&mut self, layout: &Layout) -> Result<Struct, DecodeError> {
        if CDR && layout.fields.is_empty() {
            // An empty struct is one (padding) byte in CDR.
            self.take(1)?;
        }
        let mut values = Vec::with_capacity(layout.fields.len());
        for (f, name) in layout.fields.iter().zip(&layout.ty.fields) {
            values.push(self.field(f).map_err(|e| in_field(e, name))?);
        }
        Struct::new(layout.ty.clone(), values).ok_or_else(|| self.error("internal: field count"))
    }
}
