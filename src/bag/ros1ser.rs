//! Decoder of ROS 1 serialized messages: little-endian, packed (no alignment), strings and
//! unbounded arrays prefixed by a `uint32` length, fixed arrays without one, `time` and
//! `duration` as two 32-bit fields. A message must use its bytes exactly.
use super::error::DecodeError;
use super::layout::Layout;
use super::value::Value;
use super::walk::Visit;
use super::wire::Wire;

/// Decodes one ROS 1 message of `layout`.
pub(crate) fn decode(layout: &Layout, data: &[u8]) -> Result<Value, DecodeError> {
    let mut w = Wire::<false, true>::new(data, 0);
    let s = w.read_struct(layout)?;
    finish(&w)?;
    Ok(Value::Struct(s))
}

/// Walks one ROS 1 message of `layout` ([`super::walk`]), with `decode`'s checks.
pub(crate) fn walk(layout: &Layout, data: &[u8], v: &mut impl Visit) -> Result<(), DecodeError> {
    let mut w = Wire::<false, true>::new(data, 0);
    w.walk_struct(layout, v)?;
    finish(&w)
}

/// The end of a message: no bytes left over.
fn finish(w: &Wire<'_, false, true>) -> Result<(), DecodeError> {
    if w.remaining() != 0 {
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
    use crate::bag::value::{Duration, Time, Value};

    fn decoder(text: &str) -> Decoder {
        Decoder::from_text("t/T", Some(text), Dialect::Ros1, Encoding::Ros1).unwrap()
    }

    #[test]
    fn decodes_every_kind_of_field() {
        let d = decoder(
            "int8 a\nbyte b\nuint16 c\nstring s\ntime t\nduration d\nint32[2] f\nuint8[] u\nfloat32[] g\nstring[] ss\nbool z\n",
        );
        let mut data = vec![0xff, 0x80];
        data.extend(513u16.to_le_bytes());
        data.extend(3u32.to_le_bytes());
        data.extend("héé".as_bytes()[..3].iter()); // "hé": 3 bytes
        data.extend(5u32.to_le_bytes());
        data.extend(6u32.to_le_bytes());
        data.extend((-1i32).to_le_bytes());
        data.extend((-2i32).to_le_bytes());
        data.extend(7i32.to_le_bytes());
        data.extend((-8i32).to_le_bytes());
        data.extend(2u32.to_le_bytes());
        data.extend([9, 10]);
        data.extend(1u32.to_le_bytes());
        data.extend(1.5f32.to_le_bytes());
        data.extend(2u32.to_le_bytes());
        data.extend(0u32.to_le_bytes());
        data.extend(1u32.to_le_bytes());
        data.push(b'x');
        data.push(2);
        let v = d.decode(&data).unwrap();
        assert_eq!(v.get("a"), Some(&Value::I8(-1)));
        assert_eq!(v.get("b"), Some(&Value::I8(-128)));
        assert_eq!(v.get("c"), Some(&Value::U16(513)));
        assert_eq!(v.get("s"), Some(&Value::String("hé".into())));
        assert_eq!(v.get("t"), Some(&Value::Time(Time { sec: 5, nanosec: 6 })));
        assert_eq!(
            v.get("d"),
            Some(&Value::Duration(Duration {
                sec: -1,
                nanosec: -2
            }))
        );
        assert_eq!(
            v.get("f"),
            Some(&Value::Array(vec![Value::I32(7), Value::I32(-8)]))
        );
        assert_eq!(v.get("u"), Some(&Value::Bytes(vec![9, 10])));
        assert_eq!(v.get("g"), Some(&Value::Array(vec![Value::F32(1.5)])));
        assert_eq!(
            v.get("ss"),
            Some(&Value::Array(vec![
                Value::String("".into()),
                Value::String("x".into())
            ]))
        );
        assert_eq!(v.get("z"), Some(&Value::Bool(true)));

        // Every truncation is an error, never a panic; so is a trailing byte.
        for n in 0..data.len() {
            let e = d.decode(&data[..n]).unwrap_err();
            assert!(e.detail.contains("left"), "{e}");
        }
        let mut long = data.clone();
        long.push(0);
        let e = d.decode(&long).unwrap_err();
        assert!(e.detail.contains("1 bytes left over"), "{e}");
    }

    #[test]
    fn huge_lengths_fail_before_allocating() {
        let d = decoder("float64[] a\n");
        let e = d.decode(&u32::MAX.to_le_bytes()).unwrap_err();
        assert_eq!((e.field.as_str(), e.offset), ("a", 4));
        let d = decoder("string s\n");
        assert!(d.decode(&u32::MAX.to_le_bytes()).is_err());
        let d = decoder("Inner[] a\n===\nMSG: t/Inner\nstring s\n");
        let e = d.decode(&[0xff, 0xff, 0xff, 0x0f]).unwrap_err();
        assert!(e.detail.contains("at least 4 bytes"), "{e}");
        // Elements of zero size are capped by a constant.
        let d = decoder("Empty[] a\n===\nMSG: t/Empty\n");
        assert!(d.decode(&u32::MAX.to_le_bytes()).is_err());
        let v = d.decode(&3u32.to_le_bytes()).unwrap();
        assert!(matches!(v.get("a"), Some(Value::Array(a)) if a.len() == 3));
        // A fixed array larger than the data, from the definition.
        let d = decoder("uint64[100000000000] a\n");
        assert!(d.decode(&[0; 16]).is_err());
    }

    #[test]
    fn errors_name_the_field_path() {
        let d = decoder("Inner[] items\n===\nMSG: t/Inner\nint32 a\nstring name\n");
        let mut data = 2u32.to_le_bytes().to_vec();
        data.extend(1i32.to_le_bytes());
        data.extend(0u32.to_le_bytes());
        data.extend(2i32.to_le_bytes());
        data.extend(100u32.to_le_bytes());
        let e = d.decode(&data).unwrap_err();
        assert_eq!(e.field, "items.1.name");
        assert_eq!(e.offset, 20);
        assert!(e.to_string().contains("items.1.name"), "{e}");
    }

    #[test]
    fn invalid_utf8_is_replaced() {
        let d = decoder("string s\n");
        let mut data = 2u32.to_le_bytes().to_vec();
        data.extend([0xff, b'a']);
        assert_eq!(
            d.decode(&data).unwrap().get("s"),
            Some(&Value::String("\u{fffd}a".into()))
        );
    }
}
