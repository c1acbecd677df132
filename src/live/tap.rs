//! [`LiveTap`] and [`LivePublisher`]: the second sink of a log writer. The writer encodes
//! every message once; the bytes it hands to the MCAP file go, on the writer's own thread,
//! to the live server as well, on channels with the same topics, schemas and encodings.
//! Nothing here can block that thread: the SDK queues each message per client and drops the
//! oldest when a client falls behind.
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use foxglove::{Context, PartialMetadata, RawChannel, Schema};

use super::error::LiveError;
use super::options::LiveOptions;
use crate::log::{topic, Tee, TeeError, TeeSink, TeeSource};

/// A handle on a live server that log writers publish through (as a [`Tee`], see
/// [`LiveTap::tee`] and [`crate::log::WriterOptions::live`]). Cheap to clone; two taps are equal when they feed
/// the same server.
#[derive(Clone)]
pub struct LiveTap {
    pub(super) ctx: Arc<Context>,
    pub(super) opts: Arc<LiveOptions>,
}

impl std::fmt::Debug for LiveTap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveTap")
            .field("opts", &self.opts)
            .finish_non_exhaustive()
    }
}

impl PartialEq for LiveTap {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.ctx, &other.ctx)
    }
}

impl LiveTap {
    /// This tap as the second sink of a log writer
    /// ([`WriterOptions::live`](crate::log::WriterOptions::live)); tees of the same server
    /// compare equal.
    pub fn tee(&self) -> Tee {
        Tee::new(self.clone())
    }

    /// A publisher for one log writer's channels.
    pub fn publisher(&self) -> LivePublisher {
        LivePublisher {
            opts: self.opts.clone(),
            ctx: self.ctx.clone(),
            channels: BTreeMap::new(),
            last_log_time: 0,
            next_latch: None,
            counters: LiveCounters::default(),
        }
    }

    /// Whether some client has subscribed to `topic`.
    pub fn subscribed(&self, topic: &str) -> bool {
        self.ctx
            .get_channel_by_topic(topic)
            .is_some_and(|c| c.has_sinks())
    }

    /// Waits until some client has subscribed to `topic` (advertised by a log writer of
    /// this tap), for at most `timeout`; returns whether one did.
    pub fn wait_for_subscriber(&self, topic: &str, timeout: Duration) -> bool {
        let start = Instant::now();
        loop {
            if self.subscribed(topic) {
                return true;
            }
            if start.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl TeeSource for LiveTap {
    fn sink(&self) -> Box<dyn TeeSink> {
        Box::new(self.publisher())
    }

    fn identity(&self) -> usize {
        Arc::as_ptr(&self.ctx) as usize
    }
}

/// What a [`LivePublisher`] did with the messages it was given.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LiveCounters {
    /// Messages handed to the server (they reach every subscribed client unless its queue
    /// overflows).
    pub published: u64,
    /// Messages left out by the rate caps of an unpaced run.
    pub decimated: u64,
}

/// One live channel and its rate state.
struct LiveChannel {
    raw: Arc<RawChannel>,
    /// Minimum wall-clock time between two messages (`None`: every message).
    every: Option<Duration>,
    /// When the next message may go.
    next: Option<Instant>,
    /// The newest message held back by the cap, sent when the next slot opens so that the
    /// last state of a channel (say, the arrows cleared after the last contact) arrives.
    pending: Option<(u64, Vec<u8>)>,
    /// The last message of a latched channel (header, scene), sent again periodically.
    latched: Option<Vec<u8>>,
}

/// The live side of one log writer: owned by the writer's thread, fed the same bytes as the
/// file. Dropping it sends what the rate caps held back and closes its channels.
pub struct LivePublisher {
    opts: Arc<LiveOptions>,
    ctx: Arc<Context>,
    /// By the MCAP channel id of the writer.
    channels: BTreeMap<u16, LiveChannel>,
    last_log_time: u64,
    next_latch: Option<Instant>,
    counters: LiveCounters,
}

impl std::fmt::Debug for LivePublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LivePublisher")
            .field("channels", &self.channels.len())
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

fn latched(topic: &str) -> bool {
    topic == topic::HEADER || topic == topic::SCENE
}

impl LivePublisher {
    /// Advertises the writer's channel `id` on the server.
    pub fn add_channel(
        &mut self,
        id: u16,
        topic: &str,
        message_encoding: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
    ) -> Result<(), LiveError> {
        let raw = self
            .ctx
            .channel_builder(topic)
            .message_encoding(message_encoding)
            .schema(Schema::new(schema_name, schema_encoding, schema.to_vec()))
            .build_raw()
            .map_err(|e| LiveError::Channel {
                topic: topic.to_string(),
                detail: e.to_string(),
            })?;
        let every = if self.opts.every_message {
            None
        } else {
            self.opts
                .rates
                .for_topic(topic)
                .map(|hz| Duration::from_secs_f64(1.0 / hz))
        };
        self.channels.insert(
            id,
            LiveChannel {
                raw,
                every,
                next: None,
                pending: None,
                latched: None,
            },
        );
        Ok(())
    }

    /// Publishes one message of the writer's channel `id`, stamped `log_time` (ns), unless
    /// the channel's rate cap holds it back.
    pub fn publish(&mut self, id: u16, log_time: u64, data: &[u8]) {
        let now = Instant::now();
        self.last_log_time = self.last_log_time.max(log_time);
        if let Some(ch) = self.channels.get_mut(&id) {
            if latched(ch.raw.topic()) {
                ch.latched = Some(data.to_vec());
            }
            match ch.every {
                None => {
                    send(&ch.raw, log_time, data);
                    self.counters.published += 1;
                }
                Some(every) if ch.next.is_none_or(|n| now >= n) => {
                    send(&ch.raw, log_time, data);
                    ch.pending = None;
                    ch.next = Some(now + every);
                    self.counters.published += 1;
                }
                Some(_) => {
                    if ch.pending.take().is_some() {
                        self.counters.decimated += 1;
                    }
                    ch.pending = Some((log_time, data.to_vec()));
                }
            }
        }
        self.flush_due(now);
    }

    /// Sends the held-back messages whose slot has opened, and the latched messages when
    /// their period is over.
    fn flush_due(&mut self, now: Instant) {
        for ch in self.channels.values_mut() {
            if ch.pending.is_some() && ch.next.is_none_or(|n| now >= n) {
                if let Some((t, data)) = ch.pending.take() {
                    send(&ch.raw, t, &data);
                    self.counters.published += 1;
                    ch.next = ch.every.map(|e| now + e);
                }
            }
        }
        let period = Duration::from_secs_f64(self.opts.latch_period_s.max(0.01));
        match self.next_latch {
            None => self.next_latch = Some(now + period),
            Some(due) if now >= due => {
                self.next_latch = Some(now + period);
                for ch in self.channels.values() {
                    if let Some(data) = &ch.latched {
                        if ch.raw.has_sinks() {
                            send(&ch.raw, self.last_log_time, data);
                        }
                    }
                }
            }
            Some(_) => {}
        }
    }

    /// What was published so far.
    pub fn counters(&self) -> LiveCounters {
        self.counters
    }
}

impl TeeSink for LivePublisher {
    fn add_channel(
        &mut self,
        id: u16,
        topic: &str,
        message_encoding: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
    ) -> Result<(), TeeError> {
        LivePublisher::add_channel(
            self,
            id,
            topic,
            message_encoding,
            schema_name,
            schema_encoding,
            schema,
        )
        .map_err(TeeError::from)
    }

    fn publish(&mut self, id: u16, log_time: u64, data: &[u8]) {
        LivePublisher::publish(self, id, log_time, data)
    }
}

fn send(raw: &RawChannel, log_time: u64, data: &[u8]) {
    raw.log_with_meta(
        data,
        PartialMetadata {
            log_time: Some(log_time),
        },
    );
}

impl Drop for LivePublisher {
    fn drop(&mut self) {
        for ch in self.channels.values_mut() {
            if let Some((t, data)) = ch.pending.take() {
                send(&ch.raw, t, &data);
            }
            ch.raw.close();
        }
    }
}
