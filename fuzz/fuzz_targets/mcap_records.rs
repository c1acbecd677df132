//! `mcap_records`: ROS 2 MCAP parsing (summary, chunks with none, zstd or lz4, schema,
//! channel and message records) and CDR decoding of the messages with the definitions
//! found.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::targets::mcap_records(data));
