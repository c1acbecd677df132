//! Message decoding, CDR and ROS 1, of fuzzed bytes with a few fixed definitions (the first
//! byte picks one), and of fuzzed definition text; the walk of the same bytes must visit the
//! decoded value's leaves, or fail with the decoder's error.
#![no_main]
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use palpate_fuzz::bag::{Decoder, Dialect, Encoding, Leaf, Visit};

const CUSTOM: &str = "\
Header header
uint8 a
float64 b
string<=8 s
int16[2] fixed
Item[] items
float64[] floats
bool[] flags
uint8[] blob
===
MSG: t/Item
string name
geometry_msgs/Point[] points
uint8 tail
===
MSG: t/Empty
";

fn decoders() -> &'static Vec<Decoder> {
    static D: OnceLock<Vec<Decoder>> = OnceLock::new();
    D.get_or_init(|| {
        let mut out = Vec::new();
        for (dialect, encoding) in [
            (Dialect::Ros2, Encoding::Cdr),
            (Dialect::Ros1, Encoding::Ros1),
        ] {
            for ty in [
                "sensor_msgs/JointState",
                "tf2_msgs/TFMessage",
                "visualization_msgs/MarkerArray",
            ] {
                out.push(Decoder::from_text(ty, None, dialect, encoding).expect("built in"));
            }
            out.push(
                Decoder::from_text("t/Custom", Some(CUSTOM), dialect, encoding).expect("custom"),
            );
        }
        out
    })
}

/// What a walk visits: leaves as their `Debug` text (bit-exact floats, NaNs aside) and the
/// shape.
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

/// Decodes `data` and walks it: the same leaves and shape, or the same error.
fn decode_and_walk(d: &Decoder, data: &[u8]) {
    let mut walked = Collect::default();
    let walk = d.walk(data, &mut walked);
    match d.decode(data) {
        Ok(v) => {
            let (mut leaves, mut shape) = (Vec::new(), Vec::new());
            palpate_fuzz::bag::leaves(&v, &mut leaves, &mut shape);
            let leaves: Vec<String> = leaves.iter().map(|l| format!("{l:?}")).collect();
            assert_eq!(walk, Ok(()));
            assert_eq!(walked.leaves, leaves);
            assert_eq!(walked.shape, shape);
            let _ = palpate_fuzz::bag::flatten(&v);
        }
        Err(e) => assert_eq!(walk, Err(e)),
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let ds = decoders();
    if usize::from(pick) < ds.len() {
        decode_and_walk(&ds[usize::from(pick)], rest);
    } else if let Ok(text) = std::str::from_utf8(rest) {
        // Fuzzed definitions: parse, compile, decode their own text as data.
        let dialect = if pick % 2 == 0 {
            Dialect::Ros1
        } else {
            Dialect::Ros2
        };
        let encoding = if pick % 4 < 2 {
            Encoding::Ros1
        } else {
            Encoding::Cdr
        };
        if let Ok(d) = Decoder::from_text("f/Fuzz", Some(text), dialect, encoding) {
            decode_and_walk(&d, rest);
        }
    }
});
