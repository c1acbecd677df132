//! The bag reader and the log reader's parsing layers (the bounded MCAP scanner, the
//! protobuf and JSON records), included by path for the fuzz targets, and the targets'
//! bodies ([`targets`]; with the `palpate` feature also [`inputs`], the targets of
//! palpate's own input files, which need palpate itself).
// As in palpate's lib.rs: `!(x > 0.0)` is how the included code rejects NaNs.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#[path = "../../src/bag/mod.rs"]
pub mod bag;
#[path = "../../src/mcap_scan.rs"]
pub mod mcap_scan;

/// The records of palpate's run logs and their decoders (`src/log`, without the writer and
/// the reader's glue, which need the rest of palpate).
pub mod log;

pub mod targets;

#[cfg(feature = "palpate")]
pub mod inputs;

pub use targets::{compare_step_inputs, read_bag_bytes, read_log_bytes};
