//! `log_records`: run-log parsing, the bounded MCAP scanner (chunks, CRCs, damaged chunks
//! skipped, message indexes) and the decoding of palpate's records, protobuf and JSON.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::targets::log_records(data));
