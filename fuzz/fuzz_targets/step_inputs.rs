//! `step_inputs`: a step message's replay view decoded into a reused record
//! (`StepView::decode_protobuf_into`) against the derived decoding: both must accept the
//! same messages and give the same record. The input holds its messages one after
//! another, each the `len` bytes after a two-byte length, so that the reused record carries
//! state from one message to the next.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::targets::step_inputs(data));
