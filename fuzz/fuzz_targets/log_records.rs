//! Run-log parsing: the bounded MCAP scanner (chunks, CRCs, damaged chunks skipped,
//! message indexes) and the decoding of palpate's records, protobuf and JSON.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    palpate_fuzz::read_log_bytes(data);
});
