//! ROS 1 bag parsing: bag header, index, chunks (none, bz2, lz4), connection and message
//! records, and ROS 1 decoding of the messages with the definitions found.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    palpate_fuzz::read_bag_bytes(data, "bag");
});
