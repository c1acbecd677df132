//! The records of palpate's run logs and their decoders, included by path (`src/log`
//! without the writer and the reader's glue, which need the rest of palpate).
#[path = "../../src/log/frame.rs"]
pub mod frame;
#[path = "../../src/log/lenient.rs"]
mod lenient;
#[path = "../../src/log/proto.rs"]
pub mod proto;
#[path = "../../src/log/proto_inputs.rs"]
mod proto_inputs;
#[path = "../../src/log/topic.rs"]
pub mod topic;
