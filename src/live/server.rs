//! [`LiveServer`]: the official Foxglove SDK's WebSocket server, with the channels of the
//! log writers that publish through its [`LiveTap`].
use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;

use foxglove::{Context, WebSocketServer, WebSocketServerHandle};

use super::error::LiveError;
use super::options::LiveOptions;
use super::tap::LiveTap;

/// A running live server. Dropping it (or [`LiveServer::stop`]) closes every connection.
pub struct LiveServer {
    handle: Option<WebSocketServerHandle>,
    addr: SocketAddr,
    tap: LiveTap,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

/// Parses a `--live-bind` value: an IPv4 or IPv6 address, or `localhost`.
pub fn parse_bind(s: &str) -> Result<IpAddr, LiveError> {
    let s = s.trim();
    if s.eq_ignore_ascii_case("localhost") {
        return Ok(IpAddr::V4(std::net::Ipv4Addr::LOCALHOST));
    }
    s.trim_start_matches('[')
        .trim_end_matches(']')
        .parse()
        .map_err(|_| LiveError::BadBind(s.to_string()))
}

impl LiveServer {
    /// Starts listening on `opts.bind:opts.port` (port 0: a free port the system picks).
    pub fn start(opts: LiveOptions) -> Result<Self, LiveError> {
        let ctx = Context::new();
        let asked = SocketAddr::new(opts.bind, opts.port);
        let info = HashMap::from([
            ("program".to_string(), "palpate".to_string()),
            ("version".to_string(), crate::VERSION.to_string()),
        ]);
        let handle = WebSocketServer::new()
            .name(format!("palpate {}", crate::VERSION))
            .bind(opts.bind.to_string(), opts.port)
            .message_backlog_size(opts.backlog.max(1))
            .server_info(info)
            .context(&ctx)
            .start_blocking()
            .map_err(|e| LiveError::Listen {
                addr: asked.to_string(),
                detail: match e {
                    foxglove::FoxgloveError::Bind(io) => io.to_string(),
                    other => other.to_string(),
                },
            })?;
        let addr = SocketAddr::new(opts.bind, handle.port());
        Ok(LiveServer {
            handle: Some(handle),
            addr,
            tap: LiveTap {
                ctx,
                opts: Arc::new(opts),
            },
        })
    }

    /// The address clients connect to.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The port listened on (the chosen one when the options said 0).
    pub fn port(&self) -> u16 {
        self.addr.port()
    }

    /// The WebSocket URL, `ws://ADDR:PORT`, as printed on the `live:` line.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// The tap that log writers publish through.
    pub fn tap(&self) -> LiveTap {
        self.tap.clone()
    }

    /// Clients connected now.
    pub fn client_count(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }

    /// Closes every connection and stops listening.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        if let Some(h) = self.handle.take() {
            h.stop().wait_blocking();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bind_addresses() {
        assert_eq!(parse_bind("127.0.0.1").unwrap().to_string(), "127.0.0.1");
        assert_eq!(parse_bind("localhost").unwrap().to_string(), "127.0.0.1");
        assert_eq!(parse_bind("::1").unwrap().to_string(), "::1");
        assert_eq!(parse_bind("[::1]").unwrap().to_string(), "::1");
        let e = parse_bind("not-an-address").unwrap_err().to_string();
        assert!(e.contains("not-an-address"), "{e}");
        assert!(parse_bind("127.0.0.1:80").is_err());
    }

    #[test]
    fn a_port_in_use_is_an_error_naming_the_address() {
        let first = LiveServer::start(LiveOptions {
            port: 0,
            ..LiveOptions::default()
        })
        .unwrap();
        assert_ne!(first.port(), 0);
        assert!(first.url().starts_with("ws://127.0.0.1:"));
        let again = LiveServer::start(LiveOptions {
            port: first.port(),
            ..LiveOptions::default()
        })
        .unwrap_err()
        .to_string();
        assert!(
            again.contains(&format!("127.0.0.1:{}", first.port())),
            "{again}"
        );
        first.stop();
    }
}
