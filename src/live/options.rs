//! [`LiveOptions`]: where the live server listens and how much of a run it streams.
use std::net::{IpAddr, Ipv4Addr};

/// Options of the live server ([`super::LiveServer`]). The defaults listen on loopback only,
/// on Foxglove's usual port.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveOptions {
    /// Address to listen on. Default `127.0.0.1`: only this machine can connect. Any other
    /// address exposes the run (and the robot's state) to the network.
    pub bind: IpAddr,
    /// TCP port. Default 8765 (Foxglove's default); 0 lets the operating system pick a free
    /// one, which [`super::LiveServer::port`] then reports.
    pub port: u16,
    /// Messages queued per client before the oldest are dropped (the SDK's backlog), so a
    /// slow or stuck client loses old messages instead of holding up the run. Default 1024.
    pub backlog: usize,
    /// Largest rate (messages per second of wall-clock time) of each channel when the run is
    /// not paced. Ignored when [`Self::every_message`] is set.
    pub rates: LiveRates,
    /// Stream every message (a paced run, `--realtime` or `--pace`). Default false: channels
    /// are decimated to [`Self::rates`].
    pub every_message: bool,
    /// The header and the scene are written once, at the start of a run; they are sent again
    /// every this many seconds of wall-clock time so that a client that connects later still
    /// sees the robot and the object. Default 1 s.
    pub latch_period_s: f64,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port: 8765,
            backlog: 1024,
            rates: LiveRates::default(),
            every_message: false,
            latch_period_s: 1.0,
        }
    }
}

/// Per-channel rate caps (messages per wall-clock second) of an unpaced live stream. A rate
/// of 0 or below, or a non-finite one, streams every message of that channel.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveRates {
    /// `/palpate/step` (the whole controller state, a few kB a message). Default 50.
    pub step_hz: f64,
    /// `/palpate/stats` (contact count and forces, for plots). Default 200.
    pub stats_hz: f64,
    /// `/palpate/dynamics` and `/palpate/replay`. Default 50.
    pub dynamics_hz: f64,
    /// `/tf`, the poses of every body. Default 30.
    pub tf_hz: f64,
    /// `/tactile/contacts`, the contact arrows. Default 30.
    pub contacts_hz: f64,
    /// `/tactile/cloud`, the growing point cloud (the heaviest message). Default 5.
    pub cloud_hz: f64,
}

impl Default for LiveRates {
    fn default() -> Self {
        LiveRates {
            step_hz: 50.0,
            stats_hz: 200.0,
            dynamics_hz: 50.0,
            tf_hz: 30.0,
            contacts_hz: 30.0,
            cloud_hz: 5.0,
        }
    }
}

impl LiveRates {
    /// The cap of a topic (`None`: every message: the header, scene, log and footer
    /// channels, and any channel without a cap).
    pub fn for_topic(&self, topic: &str) -> Option<f64> {
        use crate::log::topic as t;
        let hz = match topic {
            t::STEP => self.step_hz,
            t::STATS => self.stats_hz,
            t::DYNAMICS | t::REPLAY => self.dynamics_hz,
            t::TF => self.tf_hz,
            t::TACTILE_CONTACTS => self.contacts_hz,
            t::TACTILE_CLOUD => self.cloud_hz,
            _ => return None,
        };
        (hz.is_finite() && hz > 0.0).then_some(hz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::topic;

    #[test]
    fn heavy_channels_are_capped_and_events_are_not() {
        let r = LiveRates::default();
        assert_eq!(r.for_topic(topic::TACTILE_CLOUD), Some(5.0));
        assert_eq!(r.for_topic(topic::TF), Some(30.0));
        assert_eq!(r.for_topic(topic::LOG), None);
        assert_eq!(r.for_topic(topic::HEADER), None);
        assert_eq!(r.for_topic(topic::FOOTER), None);
        let r = LiveRates {
            step_hz: 0.0,
            cloud_hz: f64::NAN,
            ..LiveRates::default()
        };
        assert_eq!(r.for_topic(topic::STEP), None);
        assert_eq!(r.for_topic(topic::TACTILE_CLOUD), None);
    }

    #[test]
    fn defaults_listen_on_loopback() {
        let o = LiveOptions::default();
        assert!(o.bind.is_loopback());
        assert_eq!(o.port, 8765);
    }
}
