//! `--cigi [ADDR:PORT]` on `run` and `demo`: a CIGI 3.3 host beside the rig
//! ([`hilbridge::attach::cigi_host`]) telling a real image generator the vehicle's pose and the
//! camera's view each cycle, and saying on stop what it sent and heard.

use std::net::SocketAddr;

use anyhow::Result;

use hilbridge::attach::cigi_host::{CigiHost, HostConfig, HostStats, default_listen};
use hilbridge::rig::RigLink;

/// Where CIGI goes when `--cigi` names no address: this machine only, the port the CIGI Class
/// Library's examples use for host → IG.
const DEFAULT_TARGET: &str = "127.0.0.1:8000";

/// The image generator's options.
#[derive(Debug, Clone, clap::Args)]
pub(super) struct CigiArgs {
    /// Drive a CIGI 3.3 image generator at ADDR:PORT (bare --cigi: 127.0.0.1:8000; any other
    /// address only when given here).
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, default_missing_value = DEFAULT_TARGET, value_parser = super::dis::address)]
    pub cigi: Option<SocketAddr>,
    /// Listen for the IG's Start of Frame on ADDR:PORT (default: the target's port + 1, on
    /// loopback for a loopback target).
    #[arg(long, value_name = "ADDR:PORT", requires = "cigi", value_parser = super::dis::address)]
    pub cigi_listen: Option<SocketAddr>,
}

impl CigiArgs {
    /// Starts the host if `--cigi` asks for one, and says where.
    pub fn start(&self, link: RigLink) -> Result<Option<CigiHost>> {
        let Some(target) = self.cigi else { return Ok(None) };
        let listen = self.cigi_listen.unwrap_or_else(|| default_listen(target));
        let host = CigiHost::start(link, HostConfig { target, listen })?;
        eprintln!("cigi: host frames to {target}, listening for the IG on {}", host.listening());
        Ok(Some(host))
    }
}

/// Stops the host and says what it did.
pub(super) fn stop(host: Option<CigiHost>) {
    if let Some(host) = host {
        report(&host.stop());
    }
}

fn report(s: &HostStats) {
    let ig = s.last_start.map_or_else(
        || "no start of frame heard".to_owned(),
        |start| format!("last IG frame {}, {} host frames behind", start.ig_frame, s.lag_frames.unwrap_or(0)),
    );
    eprintln!(
        "cigi: sent {} frames, send errors {}; heard {} starts of frame ({ig}), {} datagrams not understood",
        s.frames_sent, s.send_errors, s.starts_of_frame, s.not_understood
    );
    if let Some(why) = &s.last_not_understood {
        eprintln!("cigi: last datagram not understood: {why}");
    }
    if let Some(error) = &s.last_send_error {
        eprintln!("cigi: first send error: {error}");
    }
}
