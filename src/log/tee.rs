//! [`Tee`]: a second sink of a log writer, fed the very bytes the writer puts in the file.
//!
//! The log only says what a second sink must accept — channels advertised once, then
//! messages by channel id — so it does not depend on who consumes them. The live server
//! ([`crate::live::LiveTap`]) is the one implementation; it is higher in the layers than the
//! log and implements these traits, not the other way round.
use std::fmt;
use std::sync::Arc;

/// The error a [`TeeSink`] returns when it cannot advertise a channel; its message is shown
/// as it is (see [`LogError::Tee`](super::LogError::Tee)).
pub type TeeError = Box<dyn std::error::Error + Send + Sync>;

/// One log writer's side of a second sink: owned by the writer's thread and fed, after the
/// file, every channel and every message it writes.
pub trait TeeSink: Send {
    /// Advertises the writer's channel `id` with its topic, encodings and schema.
    fn add_channel(
        &mut self,
        id: u16,
        topic: &str,
        message_encoding: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
    ) -> Result<(), TeeError>;

    /// Takes one message of the writer's channel `id`, stamped `log_time` (ns). It must not
    /// block: the writer's thread is the one that writes the file.
    fn publish(&mut self, id: u16, log_time: u64, data: &[u8]);
}

/// What a [`Tee`] is made from: a destination that gives each log writer its own
/// [`TeeSink`].
pub trait TeeSource: Send + Sync + fmt::Debug {
    /// A sink for one log writer's channels.
    fn sink(&self) -> Box<dyn TeeSink>;

    /// Two sources with the same identity feed the same destination (and their [`Tee`]s
    /// compare equal).
    fn identity(&self) -> usize;
}

/// A second sink for a log writer (see [`WriterOptions::live`](super::WriterOptions::live)).
/// Cheap to clone; two tees are equal when their sources feed the same destination.
#[derive(Clone)]
pub struct Tee(Arc<dyn TeeSource>);

impl Tee {
    /// A tee of `source`.
    pub fn new(source: impl TeeSource + 'static) -> Self {
        Tee(Arc::new(source))
    }

    /// A sink for one log writer's channels.
    pub fn sink(&self) -> Box<dyn TeeSink> {
        self.0.sink()
    }
}

impl fmt::Debug for Tee {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("Tee").field(&self.0).finish()
    }
}

impl PartialEq for Tee {
    fn eq(&self, other: &Self) -> bool {
        self.0.identity() == other.0.identity()
    }
}
