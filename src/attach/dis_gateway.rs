//! The DIS gateway: the rig's cold side on the exercise network. A sender thread reads the rig's
//! snapshot 50 times a second, publishes the own vehicle's Entity State PDUs when they are due
//! ([`Publisher`]) and, on stop, a last one marking it deactivated; a receiver thread keeps the
//! other entities ([`ContactTable`]) from whatever arrives. Ten times a second the nearest of them
//! goes to the cycle through the command box (the `exercise.*` quantities) and every one of them
//! to the [`ExerciseBoard`] that the station and the monitor show.
//!
//! Nothing here touches the cycle: the snapshot is copied out under its lock (which the cycle
//! only ever `try_lock`s), the command box never blocks, the sockets are non-blocking or timed.
//! A flood of PDUs costs the receiver thread; a network that cannot send costs counted errors.

use std::net::{IpAddr, Ipv4Addr, SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bytes::BytesMut;
use nalgebra::Vector3;

use crate::cycle::Command;
use crate::dis::contacts::{ContactTable, ContactView, Nearest, Update};
use crate::dis::dead_reckoning::{Algorithm, Kinematics};
use crate::dis::geodesy::{Geodetic, TangentPlane, body_to_frame, ecef_to_geodetic};
use crate::dis::pdu::{EntityKey, decode, encode, entity_state};
use crate::dis::publish::{Appearance, Publisher, Reason};
use crate::dis::settings::ExerciseSettings;
use crate::dynamics::Mode;
use crate::rig::{RigInfo, RigLink, Snapshot};

/// How often the sender looks at the rig.
const LOOK_EVERY: Duration = Duration::from_millis(20);
/// Looks between two updates of the board and the nearest contact (10 Hz).
const LOOKS_PER_PICTURE: u32 = 5;
/// How long the receiver waits for a datagram before it looks at the stop flag.
const RECEIVE_WAIT: Duration = Duration::from_millis(50);
/// The largest DIS PDU (IEEE 1278.1: 8192 octets).
const MAX_DATAGRAM: usize = 8192;

/// Where the gateway sends and listens.
#[derive(Clone, Debug, PartialEq)]
pub struct GatewayConfig {
    /// Who the own vehicle is and how it is published.
    pub settings: ExerciseSettings,
    /// Where its PDUs go: loopback unless the user chose otherwise.
    pub target: SocketAddr,
    /// Where it listens for the exercise's PDUs ([`default_listen`] when not given).
    pub listen: SocketAddr,
}

/// Where a gateway sending to `target` listens by default. On loopback the next port up (two
/// programs on one machine cannot both receive one unicast port, and the target's belongs to
/// the peer); otherwise the exercise's own port, as DIS applications share it: the group for a
/// multicast target, every address for a broadcast or unicast one.
pub fn default_listen(target: SocketAddr) -> SocketAddr {
    match target.ip() {
        ip if ip.is_loopback() => SocketAddr::new(ip, target.port().wrapping_add(1).max(1)),
        ip if ip.is_multicast() => target,
        _ => SocketAddr::new(IpAddr::V4(Ipv4Addr::UNSPECIFIED), target.port()),
    }
}

/// A gateway that cannot start.
#[derive(Debug)]
pub enum GatewayError {
    /// A socket cannot be made, bound or set up.
    Socket {
        /// What was being done.
        what: String,
        /// Why.
        error: std::io::Error,
    },
}

impl std::fmt::Display for GatewayError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GatewayError::Socket { what, error } => {
                write!(
                    f,
                    "{what}: {error} (hint: another port with --dis-listen, or stop the program holding it)"
                )
            }
        }
    }
}

impl std::error::Error for GatewayError {}

/// What a gateway has done.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct GatewayStats {
    /// PDUs sent.
    pub sent: u64,
    /// PDUs the socket would not take (counted, never retried at once).
    pub send_errors: u64,
    /// PDUs sent by reason: first, heartbeat, position, orientation, appearance.
    pub sent_by_reason: [u64; 5],
    /// The last send error.
    pub last_send_error: Option<String>,
    /// Datagrams received.
    pub datagrams: u64,
    /// Entity state reports taken into the table.
    pub reports: u64,
    /// Reports of the own vehicle or of another exercise.
    pub ignored: u64,
    /// Datagrams that are not DIS.
    pub malformed: u64,
    /// Reports dropped because the table was full.
    pub table_full: u64,
    /// Entities dropped after their timeout.
    pub expired: u64,
    /// Nearest-contact updates the command box would not take.
    pub commands_refused: u64,
    /// Reports refused as no entity can be (off the Earth, impossibly fast, not numbers).
    pub implausible: u64,
    /// The last of them: the entity and why.
    pub last_implausible: Option<String>,
}

/// What the exercise looks like now, for the station and the monitor.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Board {
    /// Where the own vehicle is.
    pub own: Option<Geodetic>,
    /// The other entities, by id, reckoned to now.
    pub contacts: Vec<ContactView>,
    /// The nearest of them.
    pub nearest: Option<Nearest>,
    /// The gateway's counters.
    pub stats: GatewayStats,
}

/// The board a running gateway keeps: cloneable, read under a short lock.
#[derive(Clone, Debug, Default)]
pub struct ExerciseBoard(Arc<Mutex<Board>>);

impl PartialEq for ExerciseBoard {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl ExerciseBoard {
    /// A copy of the board as it stands.
    pub fn read(&self) -> Board {
        self.lock().clone()
    }

    fn lock(&self) -> MutexGuard<'_, Board> {
        self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

/// What the two threads share.
#[derive(Debug)]
struct Shared {
    table: Mutex<ContactTable>,
    stats: Mutex<GatewayStats>,
    started: Instant,
    stop: AtomicBool,
}

impl Shared {
    fn new(table: ContactTable) -> Arc<Shared> {
        Arc::new(Shared {
            table: Mutex::new(table),
            stats: Mutex::new(GatewayStats::default()),
            started: Instant::now(),
            stop: AtomicBool::new(false),
        })
    }

    fn table(&self) -> MutexGuard<'_, ContactTable> {
        self.table.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    fn stats(&self) -> MutexGuard<'_, GatewayStats> {
        self.stats.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    fn now_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// A running gateway.
#[derive(Debug)]
pub struct Gateway {
    shared: Arc<Shared>,
    board: ExerciseBoard,
    sender: Option<JoinHandle<()>>,
    receiver: Option<JoinHandle<()>>,
    listening: SocketAddr,
}

impl Gateway {
    /// Joins the exercise with the rig behind `link`.
    pub fn start(link: RigLink, config: GatewayConfig) -> Result<Gateway, GatewayError> {
        let outgoing = sending_socket(config.target)?;
        let incoming = listening_socket(config.listen)?;
        let listening = incoming.local_addr().map_err(socket_error("cannot read the listening address"))?;
        let identity = &config.settings.identity;
        let timeout_s = config.settings.contact_timeout_s;
        let shared = Shared::new(ContactTable::new(identity.key, identity.exercise, timeout_s));
        let board = ExerciseBoard::default();
        let receiver = spawn("hilbridge-dis-in", {
            let shared = shared.clone();
            move || receive(&incoming, &shared)
        })?;
        let sender = spawn("hilbridge-dis-out", {
            let (shared, board) = (shared.clone(), board.clone());
            let mut sender = Sender::new(link, config, outgoing);
            move || sender.run(&shared, &board)
        })?;
        Ok(Gateway { shared, board, sender: Some(sender), receiver: Some(receiver), listening })
    }

    /// The address it listens on (the port filled in when 0 was asked for).
    pub fn listening(&self) -> SocketAddr {
        self.listening
    }

    /// The exercise as the gateway sees it.
    pub fn board(&self) -> ExerciseBoard {
        self.board.clone()
    }

    /// Its counters now.
    pub fn stats(&self) -> GatewayStats {
        self.shared.stats().clone()
    }

    /// Leaves the exercise: a last PDU marks the vehicle deactivated; returns the counters.
    pub fn stop(mut self) -> GatewayStats {
        self.halt();
        self.stats()
    }

    fn halt(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        for thread in [self.sender.take(), self.receiver.take()].into_iter().flatten() {
            let _ = thread.join();
        }
    }
}

impl Drop for Gateway {
    fn drop(&mut self) {
        self.halt();
    }
}

/// A passive member of the exercise: the entities heard, nothing published (what the monitor
/// runs). It holds every entity, the bridge's own vehicle included, seen from the origin.
#[derive(Debug)]
pub struct Listener {
    shared: Arc<Shared>,
    plane: TangentPlane,
    receiver: Option<JoinHandle<()>>,
    listening: SocketAddr,
}

impl Listener {
    /// Listens on `listen` for exercise `exercise`, positions about `origin`, dropping an
    /// entity silent for `timeout_s`.
    pub fn start(
        listen: SocketAddr,
        exercise: u8,
        origin: Geodetic,
        timeout_s: f64,
    ) -> Result<Listener, GatewayError> {
        let incoming = listening_socket(listen)?;
        let listening = incoming.local_addr().map_err(socket_error("cannot read the listening address"))?;
        let nobody = crate::dis::pdu::EntityKey { site: 0, application: 0, entity: 0 };
        let shared = Shared::new(ContactTable::new(nobody, exercise, timeout_s));
        let receiver = spawn("hilbridge-dis-in", {
            let shared = shared.clone();
            move || receive(&incoming, &shared)
        })?;
        Ok(Listener { shared, plane: TangentPlane::at(origin), receiver: Some(receiver), listening })
    }

    /// The address it listens on.
    pub fn listening(&self) -> SocketAddr {
        self.listening
    }

    /// Every entity held, reckoned to now and seen from the origin.
    pub fn contacts(&self) -> Vec<ContactView> {
        let now_s = self.shared.now_s();
        let mut table = self.shared.table();
        table.expire(now_s);
        table.views(&self.plane, &Vector3::zeros(), now_s)
    }
}

impl Drop for Listener {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.receiver.take() {
            let _ = thread.join();
        }
    }
}

fn spawn(name: &str, body: impl FnOnce() + Send + 'static) -> Result<JoinHandle<()>, GatewayError> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(body)
        .map_err(socket_error("cannot start a DIS thread"))
}

fn socket_error(what: &str) -> impl FnOnce(std::io::Error) -> GatewayError + '_ {
    move |error| GatewayError::Socket { what: what.to_owned(), error }
}

/// A non-blocking socket that sends to `target` ([`super::udp::sending_socket`]).
fn sending_socket(target: SocketAddr) -> Result<UdpSocket, GatewayError> {
    let what = format!("cannot open a socket to send to {target}");
    super::udp::sending_socket(target).map_err(socket_error(&what))
}

/// A socket bound to `listen` (sharing the port with other programs on this host; joining the
/// group when it is a multicast address), waiting at most [`RECEIVE_WAIT`].
fn listening_socket(listen: SocketAddr) -> Result<UdpSocket, GatewayError> {
    use socket2::{Domain, Protocol, Socket, Type};
    let what = format!("cannot listen for DIS on {listen}");
    let domain = if listen.is_ipv4() { Domain::IPV4 } else { Domain::IPV6 };
    let socket = Socket::new(domain, Type::DGRAM, Some(Protocol::UDP)).map_err(socket_error(&what))?;
    socket.set_reuse_address(true).map_err(socket_error(&what))?;
    let bind = match listen.ip() {
        IpAddr::V4(group) if group.is_multicast() => {
            socket.join_multicast_v4(&group, &Ipv4Addr::UNSPECIFIED).map_err(socket_error(&what))?;
            SocketAddr::new(IpAddr::V4(Ipv4Addr::UNSPECIFIED), listen.port())
        }
        _ => listen,
    };
    socket.bind(&bind.into()).map_err(socket_error(&what))?;
    let socket: UdpSocket = socket.into();
    socket.set_read_timeout(Some(RECEIVE_WAIT)).map_err(socket_error(&what))?;
    Ok(socket)
}

/// The receiver thread: every datagram decoded into the table until stopped.
fn receive(socket: &UdpSocket, shared: &Shared) {
    let mut datagram = vec![0u8; MAX_DATAGRAM];
    while !shared.stop.load(Ordering::Relaxed) {
        let Ok((length, _)) = socket.recv_from(&mut datagram) else { continue };
        let now_s = shared.now_s();
        let decoded = decode(&datagram[..length]);
        let mut counted = [0u64; 4];
        match decoded {
            Ok(reports) => {
                let mut table = shared.table();
                for report in reports {
                    let why = crate::dis::contacts::implausible(&report).map(|why| (report.key, why));
                    match table.update(report, now_s) {
                        Update::Joined | Update::Updated | Update::Left => counted[0] += 1,
                        Update::Ignored => counted[1] += 1,
                        Update::Full => counted[2] += 1,
                        Update::Implausible => refused_implausible(shared, why),
                    }
                }
            }
            Err(_) => counted[3] += 1,
        }
        let mut stats = shared.stats();
        stats.datagrams += 1;
        stats.reports += counted[0];
        stats.ignored += counted[1];
        stats.table_full += counted[2];
        stats.malformed += counted[3];
    }
}

/// Counts an implausible report and logs the first of each entity (a flood of them is counted,
/// not logged line by line).
fn refused_implausible(shared: &Shared, why: Option<(EntityKey, String)>) {
    let Some((key, why)) = why else { return };
    let text = format!("entity {}:{}:{} refused: {why}", key.site, key.application, key.entity);
    let mut stats = shared.stats();
    stats.implausible += 1;
    if stats.last_implausible.as_deref() != Some(text.as_str()) {
        tracing::warn!("DIS: {text}; it is not taken as a contact");
        stats.last_implausible = Some(text);
    }
}

/// The own vehicle as the exercise is told it, from a snapshot of the rig: frozen (at rest,
/// not to be reckoned on) whenever the simulation does not run, in freeze mode and while the rig
/// starts, faults or parks.
pub fn own_state(snapshot: &Snapshot, info: &RigInfo, plane: &TangentPlane) -> (Kinematics, Appearance) {
    let state = &snapshot.state;
    let eta = &state.eta;
    let nu = &state.nu;
    let body_to_ned = body_to_frame(&[eta[5], eta[4], eta[3]]);
    let position = plane.position_to_ecef(&Vector3::new(eta[0], eta[1], eta[2]));
    let orientation = plane.ned_to_ecef() * body_to_ned;
    let simulating = snapshot.report.lifecycle.simulates();
    let frozen = !simulating || snapshot.report.mode == Mode::Freeze;
    let appearance = Appearance { frozen, deactivated: false };
    if frozen {
        return (Kinematics::at_rest(position, orientation), appearance);
    }
    let velocity_ned = body_to_ned * Vector3::new(nu[0], nu[1], nu[2]);
    let specific_force = Vector3::from(snapshot.cues.specific_force);
    let acceleration_ned = body_to_ned * specific_force + Vector3::new(0.0, 0.0, info.gravity_m_s2);
    let kinematics = Kinematics {
        position,
        orientation,
        velocity: plane.vector_to_ecef(&velocity_ned),
        acceleration: plane.vector_to_ecef(&acceleration_ned),
        angular_velocity: Vector3::new(nu[3], nu[4], nu[5]),
    };
    (kinematics, appearance)
}

/// The sender thread's state.
struct Sender {
    link: RigLink,
    config: GatewayConfig,
    plane: TangentPlane,
    socket: UdpSocket,
    publisher: Publisher,
    buffer: BytesMut,
    last_tick: Option<u64>,
    told_nearest: Option<Nearest>,
}

impl Sender {
    fn new(link: RigLink, config: GatewayConfig, socket: UdpSocket) -> Sender {
        Sender {
            plane: TangentPlane::at(config.settings.origin),
            publisher: Publisher::new(config.settings.thresholds),
            link,
            config,
            socket,
            buffer: BytesMut::with_capacity(MAX_DATAGRAM),
            last_tick: None,
            told_nearest: None,
        }
    }

    fn run(&mut self, shared: &Shared, board: &ExerciseBoard) {
        let mut looks = 0u32;
        while !shared.stop.load(Ordering::Relaxed) {
            let snapshot = self.link.snapshot();
            // Tick 0 is the rig before its first cycle: nothing to tell the exercise yet.
            if snapshot.report.tick > 0 && self.last_tick != Some(snapshot.report.tick) {
                self.last_tick = Some(snapshot.report.tick);
                self.publish(&snapshot, shared);
            }
            if looks.is_multiple_of(LOOKS_PER_PICTURE) {
                self.picture(&snapshot, shared, board);
            }
            looks = looks.wrapping_add(1);
            std::thread::sleep(LOOK_EVERY);
        }
        self.leave(shared);
    }

    /// The rig's clock at a snapshot, s.
    fn clock_s(&self, snapshot: &Snapshot) -> f64 {
        snapshot.report.tick as f64 / self.link.info().rate_hz
    }

    fn publish(&mut self, snapshot: &Snapshot, shared: &Shared) {
        let (kinematics, appearance) = own_state(snapshot, self.link.info(), &self.plane);
        let now_s = self.clock_s(snapshot);
        if let Some(reason) = self.publisher.due(now_s, &kinematics, appearance) {
            self.send(&kinematics, appearance, now_s, reason, shared);
        }
    }

    fn send(
        &mut self,
        kinematics: &Kinematics,
        appearance: Appearance,
        now_s: f64,
        reason: Reason,
        shared: &Shared,
    ) {
        let algorithm = if appearance.frozen { Algorithm::Static } else { self.config.settings.algorithm };
        let pdu = entity_state(&self.config.settings.identity, kinematics, algorithm, appearance, now_s);
        let wire = encode(&pdu, &mut self.buffer);
        let outcome = self.socket.send_to(wire, self.config.target);
        self.publisher.sent(now_s, reason, *kinematics, algorithm, appearance);
        let mut stats = shared.stats();
        stats.sent_by_reason = self.publisher.counts();
        match outcome {
            Ok(_) => stats.sent += 1,
            Err(error) => {
                stats.send_errors += 1;
                stats.last_send_error = Some(format!("sending to {}: {error}", self.config.target));
            }
        }
    }

    /// The last PDU: the vehicle where it stands, deactivated.
    fn leave(&mut self, shared: &Shared) {
        let snapshot = self.link.snapshot();
        let (kinematics, _) = own_state(&snapshot, self.link.info(), &self.plane);
        let resting = Kinematics::at_rest(kinematics.position, kinematics.orientation);
        let gone = Appearance { frozen: true, deactivated: true };
        self.send(&resting, gone, self.clock_s(&snapshot), Reason::Appearance, shared);
    }

    /// Reckons the other entities to now: the nearest to the cycle, every one to the board.
    fn picture(&mut self, snapshot: &Snapshot, shared: &Shared, board: &ExerciseBoard) {
        let eta = &snapshot.state.eta;
        let own_ned = Vector3::new(eta[0], eta[1], eta[2]);
        let heading_deg = eta[5].to_degrees().rem_euclid(360.0);
        let now_s = shared.now_s();
        let (contacts, nearest, expired) = {
            let mut table = shared.table();
            let expired = table.expire(now_s);
            let nearest = table.nearest(&self.plane, &own_ned, heading_deg, now_s);
            (table.views(&self.plane, &own_ned, now_s), nearest, expired)
        };
        self.tell_cycle(nearest, shared);
        let stats = {
            let mut stats = shared.stats();
            stats.expired += expired as u64;
            stats.clone()
        };
        let own = ecef_to_geodetic(&self.plane.position_to_ecef(&own_ned));
        *board.lock() = Board { own: Some(own), contacts, nearest, stats };
    }

    fn tell_cycle(&mut self, nearest: Option<Nearest>, shared: &Shared) {
        if nearest == self.told_nearest {
            return;
        }
        let command = match nearest {
            Some(nearest) => Command::SetNearestContact(nearest),
            None => Command::ClearContacts,
        };
        match self.link.commands().send(command) {
            Ok(()) => self.told_nearest = nearest,
            Err(error) => {
                shared.stats().commands_refused += 1;
                tracing::warn!(
                    "DIS: the nearest contact could not be shown ({error}); the panel's contact is cleared"
                );
                if self.link.commands().send(Command::ClearContacts).is_ok() {
                    self.told_nearest = None;
                }
            }
        }
    }
}
