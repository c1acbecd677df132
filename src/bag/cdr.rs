//! Decoder of CDR (OMG Common Data Representation, XCDR1) messages, the ROS 2 wire format.
//!
//! The data starts with a 4-byte encapsulation header: `00 00` (big-endian) or `00 01`
//! (little-endian) and two option bytes. After it, each primitive is aligned to its size
//! (at most 8) counted from the end of the header; sequence lengths and strings are
//! `uint32`-prefixed (aligned to 4), a string's length counts its final NUL; fixed arrays
//! have no length. Up to 3 bytes of final padding may follow the message, as Python
//! `rosbags` allows; more is an error. Other encapsulations (parameter lists, XCDR2) are
//! reported as unsupported.
use super::error::DecodeError;
use super::layout::Layout;
use super::value::Value;
use super::walk::Visit;
use super::wire::Wire;

/// Length of the encapsulation header.
pub const HEADER_LEN: usize = 4;

/// Bytes of padding accepted after the message.
const MAX_TRAILING: usize = 3;

/// Decodes one CDR message of `layout`, header included.
pub(crate) fn decode(layout: &Layout, data: &[u8]) -> Result<Value, DecodeError> {
    if little_endian(data)? {
        let mut w = Wire::<true, true>::new(data, HEADER_LEN);
        let s = w.read_struct(layout)?;
        finish(&w)?;
        Ok(Value::Struct(s))
    } else {
        let mut w = Wire::<true, false>::new(data, HEADER_LEN);
        let s = w.read_struct(layout)?;
        finish(&w)?;
        Ok(Value::Struct(s))
    }
}

/// Walks one CDR message of `layout` ([`super::walk`]), with `decode`'s checks.
pub(crate) fn walk(layout: &Layout, data: &[u8], v: &mut impl Visit) -> Result<(), DecodeError> {
    if little_endian(data)? {
        let mut w = Wire::<true, true>::new(data, HEADER_LEN);
        w.walk_struct(layout, v)?;
        finish(&w)
    } else {
        let mut w = Wire::<true, false>::new(data, HEADER_LEN);
        w.walk_struct(layout, v)?;
        finish(&w)
    }
}

/// Whether the encapsulation header says little-endian (or big-endian): an error for a
/// header that is cut or not plain CDR.
fn little_endian(data: &[u8]) -> Result<bool, DecodeError> {
    let err = |offset, detail: String| DecodeError {
        offset,
        len: data.len(),
        field: "-".to_string(),
        detail,
    };
    let Some(head) = data.get(..HEADER_LEN) else {
        return Err(err(
            0,
            format!("{} bytes, shorter than the CDR header", data.len()),
        ));
    };
    match (head[0], head[1]) {
        (0, 0) => Ok(false),
        (0, 1) => Ok(true),
        (a, b) => Err(err(
            0,
            format!(
                "unsupported CDR encapsulation {a:02x} {b:02x} (only plain CDR, 00 00 and 00 01)"
            ),
        )),
    }
}

/// The end of a message: at most [`MAX_TRAILING`] bytes of padding left.
fn finish<const LE: bool>(w: &Wire<'_, true, LE>) -> Result<(), DecodeError> {
    if w.remaining() > MAX_TRAILING {
        return Err(w.error(format!(
            "{} bytes left over after the message",
            w.remaining()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::bag::decoder::{Decoder, Encoding};
    use crate::bag::msgdef::Dialect;
    use crate::bag::value::Value;

    fn decoder(text: &str) -> Decoder {
        Decoder::from_text("t/T", Some(text), Dialect::Ros2, Encoding::Cdr).unwrap()
    }

    /// A hand-written CDR encoder for the tests (alignment from the end of the header).
    struct Enc {
        le: bool,
        out: Vec<u8>,
    }

    impl Enc {
        fn new(le: bool) -> Self {
            Enc {
                le,
                out: vec![0, u8::from(le), 0, 0],
            }
        }
        fn align(&mut self, n: usize) {
            while !(self.out.len() - 4).is_multiple_of(n) {
                self.out.push(0);
            }
        }
        fn raw(&mut self, le: [u8; 8], n: usize) {
            self.align(n);
            let mut b = le[..n].to_vec();
            if !self.le {
                b.reverse();
            }
            self.out.extend(b);
        }
        fn u8(&mut self, x: u8) {
            self.out.push(x);
        }
        fn u32(&mut self, x: u32) {
            let mut b = [0; 8];
            b[..4].copy_from_slice(&x.to_le_bytes());
            self.raw(b, 4);
        }
        fn f64(&mut self, x: f64) {
            self.raw(x.to_le_bytes(), 8);
        }
        fn i16(&mut self, x: i16) {
            let mut b = [0; 8];
            b[..2].copy_from_slice(&x.to_le_bytes());
            self.raw(b, 2);
        }
        fn string(&mut self, s: &str) {
            self.u32(s.len() as u32 + 1);
            self.out.extend(s.as_bytes());
            self.out.push(0);
        }
    }

    const DEF: &str = "\
uint8 a
float64 b
string s
int16 c
float64[] empty
uint8 after
float64[] one
Inner[] inner
int16[2] fixed
===
MSG: t/Inner
uint8 x
float64 y
";

    fn sample(le: bool) -> Vec<u8> {
        let mut e = Enc::new(le);
        e.u8(7);
        e.f64(-1.25);
        e.string("ünï");
        e.i16(-3);
        e.u32(0); // empty: no alignment to 8 after its length
        e.u8(9);
        e.u32(1);
        e.f64(2.5);
        e.u32(2);
        e.u8(1);
        e.f64(1.0);
        e.u8(2);
        e.f64(2.0);
        e.i16(5);
        e.i16(-6);
        e.out
    }

    #[test]
    fn decodes_both_endiannesses_with_alignment() {
        let d = decoder(DEF);
        for le in [true, false] {
            let data = sample(le);
            let v = d.decode(&data).unwrap();
            assert_eq!(v.get("a"), Some(&Value::U8(7)));
            assert_eq!(v.get("b"), Some(&Value::F64(-1.25)));
            assert_eq!(v.get("s"), Some(&Value::String("ünï".into())));
            assert_eq!(v.get("c"), Some(&Value::I16(-3)));
            assert_eq!(v.get("empty"), Some(&Value::Array(vec![])));
            assert_eq!(v.get("after"), Some(&Value::U8(9)));
            assert_eq!(v.get("one"), Some(&Value::Array(vec![Value::F64(2.5)])));
            assert_eq!(v.at("inner.1.y"), Some(&Value::F64(2.0)));
            assert_eq!(
                v.get("fixed"),
                Some(&Value::Array(vec![Value::I16(5), Value::I16(-6)]))
            );
            // Up to 3 bytes of padding are fine, 4 are not.
            let mut padded = data.clone();
            padded.extend([0; 3]);
            assert!(d.decode(&padded).is_ok());
            padded.push(0);
            assert!(d.decode(&padded).unwrap_err().detail.contains("left over"));
            for n in 0..data.len() {
                assert!(d.decode(&data[..n]).is_err(), "prefix of {n} bytes");
            }
        }
    }

    #[test]
    fn bad_headers_strings_and_lengths() {
        let d = decoder("string s\n");
        assert!(d
            .decode(&[0, 1])
            .unwrap_err()
            .detail
            .contains("shorter than the CDR header"));
        let e = d.decode(&[0, 7, 0, 0, 1, 0, 0, 0, 0]).unwrap_err();
        assert!(
            e.detail.contains("unsupported CDR encapsulation 00 07"),
            "{e}"
        );
        let e = d.decode(&[0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b']).unwrap_err();
        assert!(e.detail.contains("NUL"), "{e}");
        assert_eq!(e.offset, 9);
        // A zero length is read as an empty string.
        assert_eq!(
            d.decode(&[0, 1, 0, 0, 0, 0, 0, 0]).unwrap().get("s"),
            Some(&Value::String(String::new()))
        );
        let d = decoder("float64[] a\n");
        let e = d.decode(&[0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff]).unwrap_err();
        assert!(e.detail.contains("array of 4294967295"), "{e}");
    }

    #[test]
    fn empty_struct_is_one_byte() {
        let d = decoder("Empty e\nuint8 x\n===\nMSG: t/Empty\n");
        let v = d.decode(&[0, 1, 0, 0, 0, 42]).unwrap();
        assert_eq!(v.get("x"), Some(&Value::U8(42)));
    }
}
