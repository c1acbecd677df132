//! `robot_file`: a robot file (`--robot FILE`) parsed and checked against the model; an
//! accepted one must write and read back to the same text and check again, and its tactile
//! patches must encode a contact into, and decode from, readings of their topic's length.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::inputs::robot_file(data));
