//! Message decoding, CDR and ROS 1, of fuzzed bytes with a few fixed definitions (the first
//! byte picks one), and of fuzzed definition text.
#![no_main]
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use palpate_fuzz::bag::{Decoder, Dialect, Encoding};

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

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let ds = decoders();
    if usize::from(pick) < ds.len() {
        if let Ok(v) = ds[usize::from(pick)].decode(rest) {
            let _ = palpate_fuzz::bag::flatten(&v);
        }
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
            let _ = d.decode(rest);
        }
    }
});
