//! `ros1_records`: ROS 1 bag parsing (bag header, index, chunks with none, bz2 or lz4,
//! connection and message records) and ROS 1 decoding of the messages.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::targets::ros1_records(data));
