//! [`LiveError`]: why the live server could not start or advertise a channel.

/// An error of [`crate::live`].
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// `--live-bind` is not an IP address.
    #[error("invalid live bind address '{0}': expected an IP address such as 127.0.0.1 or ::1")]
    BadBind(String),
    /// The server could not listen (the port is in use, the address is not this machine's).
    #[error("cannot listen on {addr}: {detail}")]
    Listen {
        /// `ADDR:PORT` as asked for.
        addr: String,
        /// The operating system's or the SDK's message.
        detail: String,
    },
    /// A channel could not be advertised.
    #[error("cannot advertise live channel {topic}: {detail}")]
    Channel {
        /// The channel's topic.
        topic: String,
        /// The SDK's message.
        detail: String,
    },
}
