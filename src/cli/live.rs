//! The live-view flags shared by `palpate run` and `palpate replay` (`--live`, `--realtime`,
//! `--pace`, ...) and the start of the live server they ask for; see [`palpate::live`].
use std::io::Write;
use std::time::Duration;

use clap::Args;
use palpate::live::{parse_bind, LiveOptions, LiveServer};
use palpate::scenario::Watch;

use super::CliError;

/// `--live` and pacing flags.
#[derive(Debug, Clone, Args)]
pub struct LiveArgs {
    /// Stream the run to Foxglove while it runs, over the Foxglove WebSocket protocol (in
    /// Foxglove: Open connection → Foxglove WebSocket → the URL printed on the `live:` line).
    /// The log is written as without it.
    #[arg(long)]
    pub live: bool,
    /// Address the live server listens on. The default, loopback, accepts connections from
    /// this machine only; any other address exposes the run to the network.
    #[arg(
        long,
        value_name = "ADDR",
        default_value = "127.0.0.1",
        requires = "live"
    )]
    pub live_bind: String,
    /// Port of the live server; 0 picks a free one (printed as `live: ws://ADDR:PORT`).
    #[arg(long, value_name = "PORT", default_value_t = 8765, requires = "live")]
    pub live_port: u16,
    /// Wait up to SECS for a client to subscribe to the step channel before the first step.
    #[arg(long, value_name = "SECS", requires = "live")]
    pub live_wait: Option<f64>,
    /// Run at real time (the same as --pace 1), streaming every message.
    #[arg(long, conflicts_with = "pace")]
    pub realtime: bool,
    /// Run at X times real time (0.5: half speed), streaming every message. Without it (or
    /// --realtime) the run goes as fast as it can and the live view gets each channel at a
    /// bounded rate.
    #[arg(long, value_name = "X")]
    pub pace: Option<f64>,
}

impl LiveArgs {
    /// The pace factor asked for, checked.
    pub fn pace(&self) -> Result<Option<f64>, CliError> {
        let pace = if self.realtime { Some(1.0) } else { self.pace };
        match pace {
            Some(x) if !(x.is_finite() && x > 0.0) => Err(CliError(format!(
                "--pace must be a positive number, got {x}"
            ))),
            p => Ok(p),
        }
    }

    /// Starts the live server when `--live` was given, and prints its `live:` line on
    /// standard output. Returns the server (keep it alive for the run) and the [`Watch`]
    /// of the run.
    pub fn start(&self) -> Result<(Option<LiveServer>, Watch), CliError> {
        let pace = self.pace()?;
        let wait = match self.live_wait {
            None => None,
            Some(s) if s.is_finite() && s >= 0.0 => Some(Duration::from_secs_f64(s)),
            Some(s) => {
                return Err(CliError(format!(
                    "--live-wait must be a number of seconds, got {s}"
                )))
            }
        };
        if !self.live {
            return Ok((
                None,
                Watch {
                    pace,
                    ..Watch::default()
                },
            ));
        }
        let bind = parse_bind(&self.live_bind).map_err(|e| CliError(e.to_string()))?;
        if !bind.is_loopback() {
            eprintln!("warning: the live server listens on {bind}, which other machines can reach");
        }
        let server = LiveServer::start(LiveOptions {
            bind,
            port: self.live_port,
            every_message: pace.is_some(),
            ..LiveOptions::default()
        })
        .map_err(|e| CliError::from_err(&e))?;
        super::print_line(&format!("live: {}", server.url()))?;
        let _ = std::io::stdout().flush();
        let watch = Watch {
            live: Some(server.tap()),
            pace,
            wait_for_client: wait,
        };
        Ok((Some(server), watch))
    }
}
