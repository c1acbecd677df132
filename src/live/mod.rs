//! Live view: a run streamed to Foxglove while it happens, over the official Foxglove SDK's
//! WebSocket server (subprotocol `foxglove.sdk.v1`).
//!
//! The live channels are the log's channels. A [`LogWriter`](crate::log::LogWriter) given a
//! [`LiveTap`] (as a [`Tee`](crate::log::Tee), through
//! [`WriterOptions::live`](crate::log::WriterOptions::live)) advertises every channel it
//! writes, with the same topic, schema and encoding, and hands the server the very bytes it
//! writes to the file, on its own thread: the file and the server are two sinks of one
//! encoder. The log defines the tee and the live server implements it, so the log does not
//! depend on this module. Messages carry their simulation time as log time.
//!
//! Nothing live can slow the control loop or change the log: the server queues messages per
//! client and drops the oldest when a client is slow or stuck ([`LiveOptions::backlog`]); an
//! unpaced run caps the heavy channels to a few messages per wall-clock second
//! ([`LiveRates`]); a paced run ([`Pacer`], `--realtime`, `--pace X`) streams every message.
//! The header and scene, written once, are repeated every second so a client that connects
//! late still sees the world.
mod error;
mod options;
mod pace;
mod server;
mod tap;

pub use error::LiveError;
pub use options::{LiveOptions, LiveRates};
pub use pace::Pacer;
pub use server::{parse_bind, LiveServer};
pub use tap::{LiveCounters, LivePublisher, LiveTap};
