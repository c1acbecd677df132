//! `run_config`: a `--config` file over a scenario's preset, a log header's
//! `options_toml`, and, when the first line is `key=value`, that line as a `--set` over
//! the rest. An accepted configuration is what a run logs: its TOML must read back (as a
//! log's options) to the same text.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::inputs::run_config(data));
