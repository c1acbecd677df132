//! A step message's replay view decoded into a reused record
//! (`StepView::decode_protobuf_into`) against the derived decoding, on arbitrary bytes:
//! both must accept the same messages and give the same record. The input
//! holds its messages one after another, each the `len` bytes after a two-byte length, so
//! that the reused record carries state from one message to the next.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut reused = Default::default();
    let mut rest = data;
    while rest.len() >= 2 {
        let len = (usize::from(rest[0]) | usize::from(rest[1]) << 8).min(rest.len() - 2);
        palpate_fuzz::compare_step_inputs(&rest[2..2 + len], &mut reused);
        rest = &rest[2 + len..];
    }
});
