//! `cdr_decode`: message decoding, CDR and ROS 1, of the bytes after the first with a few
//! fixed definitions (the first byte picks one), and of fuzzed definition text; the walk
//! of the same bytes must visit the decoded value's leaves, or fail with the decoder's
//! error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::targets::cdr_decode(data));
