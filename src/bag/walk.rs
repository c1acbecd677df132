//! A message's leaves straight from its bytes, without a [`Value`](super::Value) tree: the
//! walk of a compiled layout that hands each leaf, and each array's length, to a [`Visit`]
//! as it reads them ([`Decoder::walk`](super::Decoder::walk)).
//!
//! It visits what [`flatten::leaves`](super::flatten::leaves) gives for the decoded value,
//! in the same order: primitives and strings as [`Leaf`]s (bytes that are not UTF-8
//! replaced by U+FFFD), a ROS 1 `time` or `duration` as its two parts, a `uint8` array as
//! one [`Leaf::Bytes`] (without a length), and before the elements of any other array
//! (fixed ones too) its length, the *shape* of [`flatten::leaves`](super::flatten::leaves).
//! It reads the bytes with the decoder's cursor and checks, so a message it walks is one
//! the decoder decodes, and a message it refuses gives the decoder's error (offset and
//! field path).
use super::error::DecodeError;
use super::flatten::Leaf;
use super::layout::{in_field, FieldLayout, Kind, Layout};
use super::msgdef::{ArrayKind, Primitive};
use super::wire::Wire;

/// What receives a walked message.
pub trait Visit {
    /// Whether [`Self::leaf`] is wanted. A visitor of array lengths alone sets it to
    /// `false`: the walk then only reads lengths and skips over everything else (strings
    /// are not checked as UTF-8, which is never an error).
    const LEAVES: bool = true;

    /// The next leaf.
    fn leaf(&mut self, leaf: Leaf<'_>);

    /// The length of an array (other than a `uint8` one) whose elements come next.
    fn array(&mut self, len: usize) {
        let _ = len;
    }
}

/// A visitor that appends the shape (array lengths, in order) to its vector, and nothing
/// else.
#[derive(Debug)]
pub struct Shape<'s>(pub &'s mut Vec<usize>);

impl Visit for Shape<'_> {
    const LEAVES: bool = false;

    fn leaf(&mut self, _: Leaf<'_>) {}

    fn array(&mut self, len: usize) {
        self.0.push(len);
    }
}

impl<'a, const CDR: bool, const LE: bool> Wire<'a, CDR, LE> {
    /// Walks a struct of `layout`.
    pub(crate) fn walk_struct<V: Visit>(
        &mut self,
        layout: &Layout,
        v: &mut V,
    ) -> Result<(), DecodeError> {
        if CDR && layout.fields.is_empty() {
            // An empty struct is one (padding) byte in CDR.
            self.take(1)?;
        }
        for (f, name) in layout.fields.iter().zip(&layout.ty.fields) {
            self.walk_field(f, v).map_err(|e| in_field(e, name))?;
        }
        Ok(())
    }

    fn walk_field<V: Visit>(&mut self, f: &FieldLayout, v: &mut V) -> Result<(), DecodeError> {
        match f.array {
            ArrayKind::Scalar => self.walk_one(&f.kind, v),
            ArrayKind::Fixed(n) => self.walk_array(&f.kind, n, v),
            ArrayKind::Bounded(_) | ArrayKind::Unbounded => {
                // `walk_array` checks the length against the bytes left.
                let n = self.u32()? as usize;
                self.walk_array(&f.kind, n, v)
            }
        }
    }

    fn walk_one<V: Visit>(&mut self, kind: &Kind, v: &mut V) -> Result<(), DecodeError> {
        match kind {
            Kind::Prim(p) => {
                let size = p.size();
                self.align(size);
                let b = self.take(size)?;
                if V::LEAVES {
                    v.leaf(Self::leaf(*p, b));
                }
            }
            Kind::String => {
                let b = self.string_bytes()?;
                if V::LEAVES {
                    match std::str::from_utf8(b) {
                        Ok(s) => v.leaf(Leaf::Str(s)),
                        Err(_) => v.leaf(Leaf::Str(&String::from_utf8_lossy(b))),
                    }
                }
            }
            Kind::Time => {
                let sec = self.u32()?;
                let nanosec = self.u32()?;
                if V::LEAVES {
                    v.leaf(Leaf::U32(sec));
                    v.leaf(Leaf::U32(nanosec));
                }
            }
            Kind::Duration => {
                let sec = self.u32()? as i32;
                let nanosec = self.u32()? as i32;
                if V::LEAVES {
                    v.leaf(Leaf::I32(sec));
                    v.leaf(Leaf::I32(nanosec));
                }
            }
            Kind::Struct(l) => self.walk_struct(l, v)?,
        }
        Ok(())
    }

    fn walk_array<V: Visit>(
        &mut self,
        kind: &Kind,
        n: usize,
        v: &mut V,
    ) -> Result<(), DecodeError> {
        match kind {
            Kind::Prim(p) => {
                let size = p.size();
                let b = self.prim_run(*p, n)?;
                if *p == Primitive::U8 {
                    if V::LEAVES {
                        v.leaf(Leaf::Bytes(b));
                    }
                    return Ok(());
                }
                v.array(n);
                if V::LEAVES {
                    for c in b.chunks_exact(size) {
                        v.leaf(Self::leaf(*p, c));
                    }
                }
                Ok(())
            }
            _ => {
                self.check_count(n, Self::min_element(kind))?;
                v.array(n);
                for i in 0..n {
                    self.walk_one(kind, v)
                        .map_err(|e| in_field(e, &i.to_string()))?;
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::decoder::{Decoder, Encoding};
    use crate::bag::flatten::leaves;
    use crate::bag::msgdef::Dialect;

    /// Collects what the walk visits: each leaf (as its `Debug` text, which tells floats
    /// apart bit for bit, NaN aside) and the shape.
    #[derive(Default)]
    struct Collect {
        leaves: Vec<String>,
        shape: Vec<usize>,
    }

    impl Visit for Collect {
        fn leaf(&mut self, leaf: Leaf<'_>) {
            self.leaves.push(format!("{leaf:?}"));
        }
        fn array(&mut self, len: usize) {
            self.shape.push(len);
        }
    }

    /// A small deterministic generator (xorshift64*).
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
    }

    /// Writes a random message of a layout: arrays of 0 to 3 elements (up to a bound),
    /// strings mixing ASCII, multi-byte and invalid UTF-8, primitives of random bits (NaNs
    /// and all).
    struct Enc {
        cdr: bool,
        le: bool,
        out: Vec<u8>,
        rng: Rng,
    }

    impl Enc {
        fn align(&mut self, n: usize) {
            if self.cdr {
                while !(self.out.len() - 4).is_multiple_of(n) {
                    self.out.push(0);
                }
            }
        }
        fn num(&mut self, size: usize) {
            self.align(size);
            let bits = self.rng.next().to_le_bytes();
            let mut b = bits[..size].to_vec();
            if size == 1 && self.rng.below(2) == 0 {
                b[0] = self.rng.below(2) as u8;
            }
            if !self.le {
                b.reverse();
            }
            self.out.extend(b);
        }
        fn u32(&mut self, x: usize) {
            self.align(4);
            let b = (x as u32).to_le_bytes();
            if self.le {
                self.out.extend(b);
            } else {
                self.out.extend(b.iter().rev());
            }
        }
        fn string(&mut self) {
            let parts: [&[u8]; 4] = [b"ab", "é✓".as_bytes(), &[0xff, b'x'], b","];
            let mut s = Vec::new();
            for _ in 0..self.rng.below(4) {
                s.extend(parts[self.rng.below(4)]);
            }
            self.u32(s.len() + usize::from(self.cdr));
            self.out.extend(&s);
            if self.cdr {
                self.out.push(0);
            }
        }
        fn one(&mut self, kind: &Kind) {
            match kind {
                Kind::Prim(p) => self.num(p.size()),
                Kind::String => self.string(),
                Kind::Time | Kind::Duration => {
                    self.num(4);
                    self.num(4);
                }
                Kind::Struct(l) => self.message(l),
            }
        }
        fn message(&mut self, l: &Layout) {
            if self.cdr && l.fields.is_empty() {
                self.out.push(0);
            }
            for f in &l.fields {
                let n = match f.array {
                    ArrayKind::Scalar => {
                        self.one(&f.kind);
                        continue;
                    }
                    ArrayKind::Fixed(n) => n,
                    ArrayKind::Bounded(b) => {
                        let n = self.rng.below(b.min(3) + 1);
                        self.u32(n);
                        n
                    }
                    ArrayKind::Unbounded => {
                        let n = self.rng.below(4);
                        self.u32(n);
                        n
                    }
                };
                if let Kind::Prim(p) = f.kind {
                    if n > 0 {
                        self.align(p.size());
                    }
                }
                for _ in 0..n {
                    self.one(&f.kind);
                }
            }
        }
    }

    const ROS1: &str = "\
Header header
time t
duration d
int8 a
uint16[] u16s
float32[3] f3
float64[] f64s
string s
string[] ss
string[2] s2
uint8[] blob
uint8[4] quad
char[] chars
byte[] bytes
bool[] flags
Inner[] items
Inner[2] pair
Empty e
Empty[] es
time[] times
int64 after
===
MSG: std_msgs/Header
uint32 seq
time stamp
string frame_id
===
MSG: t/Inner
string name
float64[] xs
Point[] pts
uint8[] data
duration[2] ds
===
MSG: t/Point
float64 x
float32 y
===
MSG: t/Empty
";

    const ROS2: &str = "\
std_msgs/Header header
builtin_interfaces/Time t
int8 a
uint16[] u16s
float32[3] f3
float64[] f64s
string s
string<=4 short
string[] ss
string<=3[<=2] both
uint8[] blob
uint8[4] quad
byte[] bytes
bool[] flags
int32[<=5] bounded
Inner[] items
Inner[2] pair
Empty e
Empty[] es
int64 after
===
MSG: t/Inner
string name
float64[] xs
Point[] pts
uint8[] data
int16 last
===
MSG: t/Point
float64 x
float32 y
===
MSG: t/Empty
";

    /// The walk of `data` is the decoded value's leaves and shape, or the same error.
    fn same_as_decoded(d: &Decoder, data: &[u8]) -> bool {
        let mut walked = Collect::default();
        let walk = d.walk(data, &mut walked);
        let mut shape = Vec::new();
        let shape_only = d.walk(data, &mut Shape(&mut shape));
        match d.decode(data) {
            Ok(v) => {
                let (mut want, mut want_shape) = (Vec::new(), Vec::new());
                leaves(&v, &mut want, &mut want_shape);
                let want: Vec<String> = want.iter().map(|l| format!("{l:?}")).collect();
                assert_eq!(walk, Ok(()));
                assert_eq!(shape_only, Ok(()));
                assert_eq!(walked.leaves, want);
                assert_eq!(walked.shape, want_shape);
                assert_eq!(shape, want_shape);
                true
            }
            Err(e) => {
                assert_eq!(walk, Err(e.clone()));
                // A walk of lengths alone fails the same way (UTF-8 is never an error).
                assert_eq!(shape_only, Err(e));
                false
            }
        }
    }

    #[test]
    fn walks_what_the_decoder_decodes_in_both_encodings() {
        let cases = [
            (ROS1, Dialect::Ros1, Encoding::Ros1, false, true),
            (ROS2, Dialect::Ros2, Encoding::Cdr, true, true),
            (ROS2, Dialect::Ros2, Encoding::Cdr, true, false),
        ];
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for (text, dialect, encoding, cdr, le) in cases {
            let d = Decoder::from_text("t/T", Some(text), dialect, encoding).unwrap();
            let (mut decoded, mut refused) = (0, 0);
            for _ in 0..300 {
                let mut e = Enc {
                    cdr,
                    le,
                    out: if cdr {
                        vec![0, u8::from(le), 0, 0]
                    } else {
                        vec![]
                    },
                    rng: Rng(rng.next() | 1),
                };
                e.message(d.layout());
                let data = e.out;
                assert!(same_as_decoded(&d, &data), "a whole message decodes");
                decoded += 1;
                // Cut anywhere, or with a byte flipped, both refuse alike (or accept alike).
                let at = rng.below(data.len());
                if !same_as_decoded(&d, &data[..at]) {
                    refused += 1;
                }
                let mut flipped = data.clone();
                flipped[at] ^= 1 << rng.below(8);
                same_as_decoded(&d, &flipped);
                let mut long = data.clone();
                long.extend([0; 5]);
                assert!(!same_as_decoded(&d, &long), "bytes left over");
            }
            assert_eq!((decoded, refused), (300, 300));
        }
    }

    #[test]
    fn huge_lengths_are_refused_before_the_elements() {
        let d = Decoder::from_text("t/T", Some("float64[] a\n"), Dialect::Ros1, Encoding::Ros1)
            .unwrap();
        let mut c = Collect::default();
        let e = d.walk(&u32::MAX.to_le_bytes(), &mut c).unwrap_err();
        assert_eq!((e.field.as_str(), e.offset), ("a", 4));
        assert!(c.shape.is_empty() && c.leaves.is_empty());
        let d = Decoder::from_text(
            "t/T",
            Some("E[] a\n===\nMSG: t/E\n"),
            Dialect::Ros1,
            Encoding::Ros1,
        )
        .unwrap();
        assert!(d.walk(&u32::MAX.to_le_bytes(), &mut c).is_err());
    }
}
