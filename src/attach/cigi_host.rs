//! The CIGI host: the rig's cold side talking to a real image generator. A sender thread looks
//! at the rig every [`LOOK_EVERY`] and, for each new cycle, sends one CIGI 3.3 message (IG
//! Control, the vehicle's Entity Control, the camera's View Control and View Definition, the
//! water's Weather Control; [`crate::cigi::frame`]); a receiver thread reads the IG's Start of
//! Frame and keeps its frame counter and how far behind the host it is. A datagram that is not a
//! Start of Frame is counted and named, never fatal.
//!
//! Nothing here touches the cycle: the few values a frame needs are read under the snapshot's
//! lock (which the cycle only ever `try_lock`s) and nothing is allocated per frame; the sockets
//! are non-blocking or timed.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::cigi::frame::{FrameInput, write_frame};
use crate::cigi::packets::StartOfFrame;
use crate::dis::geodesy::TangentPlane;
use crate::rig::{RigInfo, RigLink, Snapshot};
use crate::view::ViewState;

/// How often the sender looks for a new cycle.
pub const LOOK_EVERY: Duration = Duration::from_millis(1);
/// How long the receiver waits for a datagram before it looks at the stop flag.
const RECEIVE_WAIT: Duration = Duration::from_millis(50);
/// The largest datagram read (an IG's message: Start of Frame and its responses).
const MAX_DATAGRAM: usize = 4096;

/// Where the host sends and listens.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HostConfig {
    /// The IG's address (loopback unless the user chose otherwise).
    pub target: SocketAddr,
    /// Where the IG's Start of Frame comes ([`default_listen`] when not given).
    pub listen: SocketAddr,
}

/// Where a host sending to `target` listens by default: the next port up on the target's
/// side (the CIGI Class Library's examples: 8000 host → IG, 8001 IG → host), on loopback when
/// the target is, else on every address.
pub fn default_listen(target: SocketAddr) -> SocketAddr {
    let port = target.port().wrapping_add(1).max(1);
    if target.ip().is_loopback() {
        SocketAddr::new(target.ip(), port)
    } else {
        SocketAddr::from(([0, 0, 0, 0], port))
    }
}

/// A host that cannot start.
#[derive(Debug)]
pub struct HostError {
    what: String,
    error: std::io::Error,
}

impl std::fmt::Display for HostError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} (hint: another port with --cigi-listen, or stop the program holding it)",
            self.what, self.error
        )
    }
}

impl std::error::Error for HostError {}

/// What the host has done and heard.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct HostStats {
    /// Host messages sent (one a cycle).
    pub frames_sent: u64,
    /// Messages the socket would not take.
    pub send_errors: u64,
    /// The last send error.
    pub last_send_error: Option<String>,
    /// Start of Frame packets heard.
    pub starts_of_frame: u64,
    /// Datagrams that were not a Start of Frame.
    pub not_understood: u64,
    /// Why the last of them was not.
    pub last_not_understood: Option<String>,
    /// The IG's last Start of Frame.
    pub last_start: Option<StartOfFrame>,
    /// The host frame sent when the last Start of Frame came.
    pub host_frame_then: Option<u32>,
    /// How many host frames the IG was behind then (host frame sent − the IG's last host frame).
    pub lag_frames: Option<u32>,
    /// Seconds since the host started, when the last Start of Frame came.
    pub heard_at_s: Option<f64>,
}

/// The host's counters, cloneable, read under a short lock (what the station shows).
#[derive(Clone, Debug, Default)]
pub struct HostBoard(Arc<Shared>);

#[derive(Debug, Default)]
struct Shared {
    stats: Mutex<HostStats>,
    stop: AtomicBool,
    last_host_frame: std::sync::atomic::AtomicU32,
    sent_any: AtomicBool,
}

impl PartialEq for HostBoard {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl HostBoard {
    /// The counters as they stand.
    pub fn read(&self) -> HostStats {
        self.stats().clone()
    }

    fn stats(&self) -> MutexGuard<'_, HostStats> {
        self.0.stats.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

/// A running host.
#[derive(Debug)]
pub struct CigiHost {
    board: HostBoard,
    threads: Vec<JoinHandle<()>>,
    listening: SocketAddr,
}

impl CigiHost {
    /// Starts telling the IG at `config.target` about the rig behind `link`.
    pub fn start(link: RigLink, config: HostConfig) -> Result<CigiHost, HostError> {
        let error = |what: String| move |error| HostError { what, error };
        let sending = format!("cannot open a socket to send CIGI to {}", config.target);
        let outgoing = super::udp::sending_socket(config.target).map_err(error(sending))?;
        let listening_what = format!("cannot listen for the IG on {}", config.listen);
        let incoming = UdpSocket::bind(config.listen).map_err(error(listening_what.clone()))?;
        incoming.set_read_timeout(Some(RECEIVE_WAIT)).map_err(error(listening_what.clone()))?;
        let listening = incoming.local_addr().map_err(error(listening_what))?;
        let board = HostBoard::default();
        let spawn = |name: &str, body: Box<dyn FnOnce() + Send>| {
            std::thread::Builder::new()
                .name(name.into())
                .spawn(body)
                .map_err(error("cannot start a CIGI thread".into()))
        };
        let receiver = spawn("hilbridge-cigi-in", {
            let board = board.clone();
            Box::new(move || receive(&incoming, &board))
        })?;
        let sender = spawn("hilbridge-cigi-out", {
            let board = board.clone();
            Box::new(move || Sender::new(link, config.target, outgoing).run(&board))
        })?;
        Ok(CigiHost { board, threads: vec![receiver, sender], listening })
    }

    /// The address it listens on (the port filled in when 0 was asked for).
    pub fn listening(&self) -> SocketAddr {
        self.listening
    }

    /// Its counters, for the station.
    pub fn board(&self) -> HostBoard {
        self.board.clone()
    }

    /// Stops both threads; returns the counters.
    pub fn stop(mut self) -> HostStats {
        self.halt();
        self.board.read()
    }

    fn halt(&mut self) {
        self.board.0.stop.store(true, Ordering::Relaxed);
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

impl Drop for CigiHost {
    fn drop(&mut self) {
        self.halt();
    }
}

/// The few values of a cycle a frame needs, copied out under the snapshot's lock.
#[derive(Clone, Copy, Debug)]
struct Moment {
    tick: u64,
    simulating: bool,
    eta: [f64; 6],
    view: ViewState,
}

impl Moment {
    fn of(snapshot: &Snapshot) -> Moment {
        Moment {
            tick: snapshot.report.tick,
            simulating: snapshot.report.lifecycle.simulates(),
            eta: snapshot.state.eta.into(),
            view: snapshot.view,
        }
    }
}

/// The sender thread's state.
struct Sender {
    link: RigLink,
    target: SocketAddr,
    socket: UdpSocket,
    plane: TangentPlane,
    message: Vec<u8>,
}

impl Sender {
    fn new(link: RigLink, target: SocketAddr, socket: UdpSocket) -> Sender {
        let plane = TangentPlane::at(link.info().origin);
        Sender { link, target, socket, plane, message: Vec::with_capacity(256) }
    }

    fn run(&mut self, board: &HostBoard) {
        let mut last_tick = 0;
        while !board.0.stop.load(Ordering::Relaxed) {
            let moment = self.link.read_snapshot(Moment::of);
            // Tick 0 is the rig before its first cycle: nothing to draw yet.
            if moment.tick > last_tick {
                last_tick = moment.tick;
                self.send(&moment, board);
            }
            std::thread::sleep(LOOK_EVERY);
        }
    }

    fn send(&mut self, moment: &Moment, board: &HostBoard) {
        let info: &RigInfo = self.link.info();
        let last_ig_frame = board.stats().last_start.map_or(0, |start| start.ig_frame);
        let input = FrameInput {
            host_frame: moment.tick as u32,
            timestamp_10us: timestamp_10us(moment.tick, info.rate_hz),
            last_ig_frame,
            operate: moment.simulating,
            eta: &moment.eta,
            view: &moment.view,
            settings: &info.view,
            plane: &self.plane,
            floor_depth_m: info.floor_depth_m,
        };
        write_frame(&input, &mut self.message);
        let outcome = self.socket.send_to(&self.message, self.target);
        board.0.last_host_frame.store(input.host_frame, Ordering::Relaxed);
        board.0.sent_any.store(true, Ordering::Relaxed);
        let mut stats = board.stats();
        match outcome {
            Ok(_) => stats.frames_sent += 1,
            Err(error) => {
                stats.send_errors += 1;
                if stats.last_send_error.is_none() {
                    stats.last_send_error = Some(format!("sending to {}: {error}", self.target));
                }
            }
        }
    }
}

/// The rig's time at `tick` in CIGI's 10 µs ticks (wrapping, as the field does).
pub fn timestamp_10us(tick: u64, rate_hz: f64) -> u32 {
    ((tick as f64 / rate_hz * 1e5) as u64 & u64::from(u32::MAX)) as u32
}

/// The receiver thread: every Start of Frame kept, everything else counted.
fn receive(socket: &UdpSocket, board: &HostBoard) {
    let started = Instant::now();
    let mut datagram = vec![0u8; MAX_DATAGRAM];
    while !board.0.stop.load(Ordering::Relaxed) {
        let Ok((length, _)) = socket.recv_from(&mut datagram) else { continue };
        let read = StartOfFrame::read(&datagram[..length]);
        let host_frame =
            board.0.sent_any.load(Ordering::Relaxed).then(|| board.0.last_host_frame.load(Ordering::Relaxed));
        let mut stats = board.stats();
        match read {
            Ok(start) => {
                stats.starts_of_frame += 1;
                stats.last_start = Some(start);
                stats.host_frame_then = host_frame;
                stats.lag_frames = host_frame.map(|sent| sent.wrapping_sub(start.last_host_frame));
                stats.heard_at_s = Some(started.elapsed().as_secs_f64());
            }
            Err(why) => {
                stats.not_understood += 1;
                stats.last_not_understood = Some(why.to_string());
            }
        }
    }
}
