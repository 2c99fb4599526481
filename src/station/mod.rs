//! The instructor's station in the browser (seed 000's instructor station: modes, the ocean,
//! emergencies): an HTTP server in the bridge process that serves one page (embedded in the
//! binary, no CDN, no build step), a JSON API the page itself uses, and a WebSocket that pushes
//! the rig's snapshot at [`LIVE_HZ`]. It attaches to the rig through its [`RigLink`] only: what
//! it shows is the snapshot (never the bus read a second time), what it changes goes through
//! the command box and the recorder. It runs on a thread and runtime of its own, so a slow or
//! vanished browser never delays a cycle, and a station that disconnects changes nothing.
//!
//! - `GET /` the page, its script and style inlined (one request, carrying the token).
//! - `GET /api/channels` the session's dials, axes, lamps, readings, failures ([`view::Channels`]).
//! - `GET /api/snapshot` a moment of the rig ([`view::LiveView`]); `GET /api/live` the same over
//!   a WebSocket, at [`LIVE_HZ`].
//! - `GET /api/history?seconds=N` the vehicle's last minutes ([`history`]): position, heading and
//!   readings, sampled at [`history::HISTORY_HZ`].
//! - `POST /api/command` one [`crate::cycle::Command`] as JSON (`{"command": "freeze"}`,
//!   `{"command": "set_current", "speed_m_s": 0.5, "towards_deg": 90}`); arm and disarm only where
//!   the profile sets `station_may_arm`.
//! - `POST /api/recording` `{"action": "start"}` or `{"action": "stop"}`: a recording of the
//!   session into the station's recordings folder.
//! - `GET /api/lessons` the lesson plans of the station's folder; `POST /api/lesson`
//!   `{"action": "start", "file": "NAME.toml"}` or `{"action": "stop"}` runs one ([`plans`]).
//! - `GET /debrief` the debrief page; `GET /api/recordings` the recordings folder's list,
//!   `GET /api/recordings/NAME` one's summary ([`debrief`]), `GET
//!   /api/recordings/NAME/rows?from_tick=T&count=N&every=K` its rows in pieces ([`recordings`]).
//!
//! - `GET /pilot` the pilot's monitor, `GET /api/scene` its still scene, `GET /api/pose` the
//!   pose and the camera's view of every cycle over a WebSocket ([`pilot`]).
//!
//! Access ([`access`]): a request whose `Host` is not the station's own address (or a name it was
//! given) is refused, which stops DNS rebinding; bound to a loopback address the station is open
//! to this machine; bound to any other it needs a token (`Authorization: Bearer TOKEN`, or
//! `?token=TOKEN` where a browser cannot set a header, as on the WebSocket), given on the command
//! line or made at start and printed. A request whose `Origin` is not the station's own is
//! refused, and commands are rate-limited per client (those that stop or hold the rig apart). Connections ([`server`]): each request
//! head within a deadline, a cap in all and per client; live WebSockets capped, their input
//! bounded to a few KiB (the station reads none).

pub mod access;
pub mod api;
pub mod debrief;
pub mod history;
pub mod lesson;
pub mod pilot;
pub mod plans;
pub mod recordings;
pub mod server;
pub mod view;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::thread::JoinHandle;

use tokio::sync::oneshot;

use crate::profile::ChannelMap;
use crate::rig::RigLink;

/// Snapshots pushed per second over the WebSocket.
pub const LIVE_HZ: f64 = 20.0;

/// How a station is served.
#[derive(Clone, Debug, PartialEq)]
pub struct StationConfig {
    /// Where it listens.
    pub bind: SocketAddr,
    /// The token every request must carry (required when `bind` is not loopback).
    pub token: Option<String>,
    /// Host names the station answers to besides its addresses (`--station-host`): a request
    /// naming any other host is refused (DNS rebinding).
    pub hosts: Vec<String>,
    /// Where the station's recordings go, one folder each.
    pub recordings: PathBuf,
    /// The folder of lesson plans the station offers (`*.toml`).
    pub lessons: PathBuf,
    /// The DIS exercise's board, when the rig has joined one.
    pub exercise: Option<crate::attach::dis_gateway::ExerciseBoard>,
    /// The CIGI host's counters, when the rig drives an image generator.
    pub image_generator: Option<crate::attach::cigi_host::HostBoard>,
}

/// A station that cannot start.
#[derive(Debug)]
pub enum StationError {
    /// The address cannot be bound.
    Bind {
        /// The address.
        bind: SocketAddr,
        /// Why.
        error: std::io::Error,
    },
    /// A non-loopback address without a token.
    NoToken(SocketAddr),
    /// Its thread or runtime cannot start.
    Start(std::io::Error),
}

impl std::fmt::Display for StationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StationError::Bind { bind, error } => {
                write!(
                    f,
                    "cannot serve the station on {bind}: {error} (hint: another port, or a free address)"
                )
            }
            StationError::NoToken(bind) => write!(
                f,
                "the station on {bind} would be open to the network without a token (hint: --station-token-file FILE, or bind 127.0.0.1)"
            ),
            StationError::Start(error) => write!(f, "cannot start the station: {error}"),
        }
    }
}

impl std::error::Error for StationError {}

/// A running station.
#[derive(Debug)]
pub struct Station {
    address: SocketAddr,
    shutdown: Option<oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

impl Station {
    /// Serves the station of the rig behind `link` (whose channel map is `map`).
    pub fn start(link: RigLink, map: &ChannelMap, config: StationConfig) -> Result<Station, StationError> {
        if !config.bind.ip().is_loopback() && config.token.is_none() {
            return Err(StationError::NoToken(config.bind));
        }
        let listener = std::net::TcpListener::bind(config.bind)
            .map_err(|error| StationError::Bind { bind: config.bind, error })?;
        listener.set_nonblocking(true).map_err(StationError::Start)?;
        let address = listener.local_addr().map_err(StationError::Start)?;
        let state = api::State::new(link, map, &config, address);
        let (shutdown, stopped) = oneshot::channel();
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(StationError::Start)?;
        let thread = std::thread::Builder::new()
            .name("hilbridge-station".into())
            .spawn(move || runtime.block_on(api::serve(listener, state, stopped)))
            .map_err(StationError::Start)?;
        Ok(Station { address, shutdown: Some(shutdown), thread: Some(thread) })
    }

    /// The address it listens on (the port filled in when 0 was asked for).
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// Stops serving: open connections are closed.
    pub fn stop(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        if let Some(shutdown) = self.shutdown.take() {
            let _ = shutdown.send(());
        }
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl Drop for Station {
    fn drop(&mut self) {
        self.halt();
    }
}

/// The shipped UTNRS cab and the names of a session flying the UTNRS from it at 100 Hz, for
/// the station's tests.
#[cfg(test)]
pub(crate) fn utnrs_cab() -> (ChannelMap, crate::rig::RigInfo) {
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let map = ChannelMap::load(&repo.join("hw-profiles/utnrs-cab.toml")).expect("the shipped cab loads");
    let vehicle =
        crate::vehicle::registry::load(&repo.join("hw-profiles/vehicles/utnrs.toml"), Default::default())
            .expect("the shipped UTNRS loads");
    let info = crate::rig::RigInfo::of_session(&map, vehicle.as_ref(), 100.0);
    (map, info)
}
