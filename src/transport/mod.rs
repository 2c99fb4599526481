//! The transport seam: one small non-blocking trait the real-time cycle uses, one async trait
//! for the tools, and the backends behind them.
//!
//! - [`CanTransport`] is what the cycle calls: `try_recv`, `try_send`, `health`, never blocking.
//!   Errors are a `Copy` [`BusError`] with a [`BusErrorKind`], so reporting one allocates nothing.
//! - [`AsyncCanTransport`] is the same traffic awaited, for `bus dump` and other tools.
//! - Backends: [`virtual_bus`] (in process, deterministic, with fault hooks) and, on Linux,
//!   [`socketcan`] (the kernel's CAN stack) and [`udp_multicast`] (python-can's cross-process
//!   bus over UDP multicast, for machines without kernel CAN). A transport is named on the
//!   command line as `socketcan:vcan0`, `virtual:rig` or `udp` ([`TransportSpec`]) and opened
//!   as an [`AnyTransport`].
//! - [`filter`]: candump's receive filters, in user space over any transport.
//! - [`link`]: a CAN interface's link (bit rate, state, counters) through rtnetlink, for
//!   `bus up|down|status`.

pub mod error_frame;
pub mod filter;
#[cfg(target_os = "linux")]
pub mod link;
pub mod pending;
pub mod reconnect;
#[cfg(target_os = "linux")]
pub mod socketcan;
#[cfg(target_os = "linux")]
pub mod udp_multicast;
pub mod virtual_bus;

use std::fmt;
use std::future::Future;

use crate::frame::Frame;
pub use error_frame::{ErrorClass, ErrorCounts, ErrorReport};

/// A received frame with the kernel's receive time when the backend has one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Received {
    /// The frame.
    pub frame: Frame,
    /// Receive time in nanoseconds since the Unix epoch (SocketCAN `SO_TIMESTAMPNS`).
    pub timestamp_ns: Option<u64>,
}

/// What went wrong on a bus.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BusErrorKind {
    /// The interface is down (ENETDOWN); it may come back.
    Down,
    /// The interface is gone (ENODEV, or the virtual bus was closed).
    Gone,
    /// The controller is bus-off: nothing can be sent until it restarts.
    BusOff,
    /// Any other operating-system error.
    Io,
}

/// A bus error: its kind and the OS error number when there was one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BusError {
    /// What kind of failure.
    pub kind: BusErrorKind,
    /// The errno, when the OS reported one.
    pub errno: Option<i32>,
}

impl BusError {
    /// An error of a kind without an errno.
    pub fn of(kind: BusErrorKind) -> BusError {
        BusError { kind, errno: None }
    }
}

impl fmt::Display for BusError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.kind {
            BusErrorKind::Down => "the interface is down",
            BusErrorKind::Gone => "the interface is gone",
            BusErrorKind::BusOff => "the controller is bus-off",
            BusErrorKind::Io => "i/o error",
        };
        match self.errno {
            Some(errno) => {
                let os = std::io::Error::from_raw_os_error(errno).to_string();
                write!(f, "{what} ({})", crate::text::lowercase_first(&os))
            }
            None => write!(f, "{what}"),
        }
    }
}

impl std::error::Error for BusError {}

/// Where a bus stands, as far as the backend knows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BusState {
    /// Working normally.
    #[default]
    Active,
    /// The controller reported error-passive.
    Passive,
    /// The controller is bus-off.
    BusOff,
    /// The interface is down or gone.
    Down,
}

impl BusState {
    /// Its number in a cycle record: active 0, passive 1, bus-off 2, down 3.
    pub fn code(self) -> u8 {
        match self {
            BusState::Active => 0,
            BusState::Passive => 1,
            BusState::BusOff => 2,
            BusState::Down => 3,
        }
    }

    /// The state a cycle record's number stands for.
    pub fn from_code(code: f64) -> BusState {
        match code as u8 {
            1 => BusState::Passive,
            2 => BusState::BusOff,
            3 => BusState::Down,
            _ => BusState::Active,
        }
    }
}

/// A snapshot of a transport's counters. `Copy`, so the cycle can publish it without allocating.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Health {
    /// Where the bus stands.
    pub state: BusState,
    /// Frames received (data, remote and error frames).
    pub rx_frames: u64,
    /// Frames handed to the bus.
    pub tx_frames: u64,
    /// Received frames lost before we read them (our queue's overflow).
    pub rx_dropped: u64,
    /// Frames not sent: replaced by a newer frame of the same id while the bus was full, or
    /// refused with the pending table full.
    pub tx_dropped: u64,
    /// Frames parked because the transmit queue was full.
    pub tx_pending: u64,
    /// Error frames by class.
    pub errors: ErrorCounts,
}

impl Health {
    /// Counts a frame received on a transport without a controller of its own (udp): an error
    /// frame there is another node's report, counted by its causes, never taken as this bus's
    /// state (a peer's bus-off is not ours).
    pub fn count_received_from_peer(&mut self, frame: &Frame) {
        self.rx_frames += 1;
        if let Some(report) = ErrorReport::from_frame(frame) {
            self.errors.count(&report);
        }
    }

    /// Counts a received frame; an error frame also updates the counts and the state.
    pub fn count_received(&mut self, frame: &Frame) {
        self.rx_frames += 1;
        let Some(report) = ErrorReport::from_frame(frame) else { return };
        self.errors.count(&report);
        if report.has(ErrorClass::BusOff) {
            self.state = BusState::BusOff;
        } else if report.has(ErrorClass::Restarted) || report.is_back_to_active() {
            self.state = BusState::Active;
        } else if report.is_error_passive() {
            self.state = BusState::Passive;
        }
    }
}

/// What `try_send` did with a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SendOutcome {
    /// Handed to the bus.
    Sent,
    /// The transmit queue was full; parked to go out first on the next send (newest per id).
    Parked,
}

/// The non-blocking transport the real-time cycle uses.
pub trait CanTransport {
    /// The next received frame, `Ok(None)` when none is waiting. Never blocks.
    fn try_recv(&mut self) -> Result<Option<Received>, BusError>;
    /// Sends a frame, or parks it when the transmit queue is full. Never blocks.
    fn try_send(&mut self, frame: &Frame) -> Result<SendOutcome, BusError>;
    /// The counters so far.
    fn health(&self) -> Health;
}

/// The same traffic, awaited: for tools that wait for frames.
pub trait AsyncCanTransport {
    /// Waits for the next received frame.
    fn recv(&mut self) -> impl Future<Output = Result<Received, BusError>> + Send;
    /// Sends a frame, waiting for room in the transmit queue.
    fn send(&mut self, frame: &Frame) -> impl Future<Output = Result<(), BusError>> + Send;
}

/// A transport named on the command line: `socketcan:IFACE`, `virtual:NAME` or `udp[...]`.
/// A bare interface name (`vcan0`) means SocketCAN, as candump reads it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TransportSpec {
    /// A SocketCAN interface.
    SocketCan(String),
    /// A named in-process virtual bus.
    Virtual(String),
    /// A UDP multicast bus, python-can's `udp_multicast`.
    #[cfg(target_os = "linux")]
    Udp(udp_multicast::UdpSpec),
}

/// A transport name that does not parse, and why when more can be said.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SpecError(pub String, pub Option<String>);

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "transport '{}' is not understood", self.0)?;
        if let Some(why) = &self.1 {
            write!(f, ": {why}")?;
        }
        f.write_str(" (hint: socketcan:vcan0, virtual:rig, udp (python-can's udp_multicast), udp:239.74.163.2:43113@lo, or an interface name)")
    }
}

impl std::error::Error for SpecError {}

impl TransportSpec {
    /// Parses `socketcan:vcan0`, `virtual:rig`, `udp…` or `vcan0`.
    pub fn parse(text: &str) -> Result<TransportSpec, SpecError> {
        let valid = |name: &str| !name.is_empty() && name.len() < 16 && !name.contains(char::is_whitespace);
        #[cfg(target_os = "linux")]
        if let Some(rest) =
            text.strip_prefix("udp").filter(|r| r.is_empty() || r.starts_with([':', '6', '@']))
        {
            return udp_multicast::UdpSpec::parse(rest)
                .map(TransportSpec::Udp)
                .map_err(|why| SpecError(text.to_owned(), Some(why)));
        }
        match text.split_once(':') {
            Some(("socketcan", iface)) if valid(iface) => Ok(TransportSpec::SocketCan(iface.to_owned())),
            Some(("virtual", name)) if valid(name) => Ok(TransportSpec::Virtual(name.to_owned())),
            None if valid(text) => Ok(TransportSpec::SocketCan(text.to_owned())),
            _ => Err(SpecError(text.to_owned(), None)),
        }
    }

    /// The interface or bus name, as candump lines show it.
    pub fn name(&self) -> &str {
        match self {
            TransportSpec::SocketCan(name) | TransportSpec::Virtual(name) => name,
            #[cfg(target_os = "linux")]
            TransportSpec::Udp(spec) => &spec.name,
        }
    }
}

impl fmt::Display for TransportSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TransportSpec::SocketCan(iface) => write!(f, "socketcan:{iface}"),
            TransportSpec::Virtual(name) => write!(f, "virtual:{name}"),
            #[cfg(target_os = "linux")]
            TransportSpec::Udp(spec) => spec.fmt(f),
        }
    }
}

/// What to do about an interface that does not exist: a virtual one is made with `ip link`,
/// a controller's appears when its driver loads; `udp` needs neither.
pub fn missing_interface_hint(iface: &str) -> String {
    if iface.starts_with("vcan") {
        format!(
            "make it: `sudo modprobe vcan && sudo ip link add {iface} type vcan && sudo ip link set up {iface}`; or the udp transport (`--bus NAME=udp`, `bus dump udp`), which needs no kernel CAN"
        )
    } else {
        "`ip -brief link` lists the interfaces; a USB adapter appears once its driver is loaded (`sudo modprobe gs_usb`, `peak_usb`, `kvaser_usb`); a virtual bus: `sudo ip link add vcan0 type vcan`; or the udp transport (`--bus NAME=udp`, `bus dump udp`), which needs no kernel CAN".into()
    }
}

/// Why a transport could not be opened.
#[derive(Debug)]
pub enum OpenError {
    /// The interface does not exist.
    NoSuchInterface(String),
    /// The kernel has no CAN support at all.
    NoCanInKernel,
    /// SocketCAN is only available on Linux.
    Unsupported,
    /// Another OS error while opening or configuring the socket.
    Io {
        /// The interface.
        iface: String,
        /// The OS error.
        error: std::io::Error,
    },
}

impl fmt::Display for OpenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OpenError::NoSuchInterface(iface) => {
                write!(f, "no such CAN interface '{iface}' (hint: {})", missing_interface_hint(iface))
            }
            OpenError::NoCanInKernel => write!(
                f,
                "this kernel has no CAN support: socket(AF_CAN) is not available (hint: load its CAN modules, `sudo modprobe can can-raw vcan`, then `sudo ip link add vcan0 type vcan && sudo ip link set up vcan0`; a kernel built without CAN, as in some containers and cloud VMs, cannot: there use the udp transport (`--bus NAME=udp`, `bus dump udp`), a bus across this machine's processes without kernel CAN)"
            ),
            OpenError::Unsupported => {
                write!(f, "socketcan is only available on linux (hint: use virtual:NAME)")
            }
            OpenError::Io { iface, error } => {
                write!(
                    f,
                    "cannot open CAN interface '{iface}': {}",
                    crate::text::lowercase_first(&error.to_string())
                )
            }
        }
    }
}

impl std::error::Error for OpenError {}

/// Any backend, chosen once at the command-line edge; the cycle is generic over the trait.
#[derive(Debug)]
pub enum AnyTransport {
    /// A SocketCAN interface.
    #[cfg(target_os = "linux")]
    SocketCan(socketcan::SocketCanTransport),
    /// A port on an in-process virtual bus.
    Virtual(virtual_bus::VirtualPort),
    /// A UDP multicast bus.
    #[cfg(target_os = "linux")]
    Udp(Box<udp_multicast::UdpMulticastTransport>),
}

impl AnyTransport {
    /// Opens what the spec names; a virtual bus is created on first use.
    pub fn open(spec: &TransportSpec) -> Result<AnyTransport, OpenError> {
        match spec {
            #[cfg(target_os = "linux")]
            TransportSpec::SocketCan(iface) => {
                Ok(AnyTransport::SocketCan(socketcan::SocketCanTransport::open(iface, &Default::default())?))
            }
            #[cfg(not(target_os = "linux"))]
            TransportSpec::SocketCan(_) => Err(OpenError::Unsupported),
            TransportSpec::Virtual(name) => {
                Ok(AnyTransport::Virtual(virtual_bus::VirtualBus::named(name).attach()))
            }
            #[cfg(target_os = "linux")]
            TransportSpec::Udp(spec) => {
                Ok(AnyTransport::Udp(Box::new(udp_multicast::UdpMulticastTransport::open(spec)?)))
            }
        }
    }
}

impl CanTransport for AnyTransport {
    fn try_recv(&mut self) -> Result<Option<Received>, BusError> {
        match self {
            #[cfg(target_os = "linux")]
            AnyTransport::SocketCan(t) => t.try_recv(),
            AnyTransport::Virtual(t) => t.try_recv(),
            #[cfg(target_os = "linux")]
            AnyTransport::Udp(t) => t.try_recv(),
        }
    }

    fn try_send(&mut self, frame: &Frame) -> Result<SendOutcome, BusError> {
        match self {
            #[cfg(target_os = "linux")]
            AnyTransport::SocketCan(t) => t.try_send(frame),
            AnyTransport::Virtual(t) => t.try_send(frame),
            #[cfg(target_os = "linux")]
            AnyTransport::Udp(t) => t.try_send(frame),
        }
    }

    fn health(&self) -> Health {
        match self {
            #[cfg(target_os = "linux")]
            AnyTransport::SocketCan(t) => t.health(),
            AnyTransport::Virtual(t) => t.health(),
            #[cfg(target_os = "linux")]
            AnyTransport::Udp(t) => t.health(),
        }
    }
}

impl AsyncCanTransport for AnyTransport {
    async fn recv(&mut self) -> Result<Received, BusError> {
        match self {
            #[cfg(target_os = "linux")]
            AnyTransport::SocketCan(t) => t.recv().await,
            AnyTransport::Virtual(t) => t.recv().await,
            #[cfg(target_os = "linux")]
            AnyTransport::Udp(t) => t.recv().await,
        }
    }

    async fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        match self {
            #[cfg(target_os = "linux")]
            AnyTransport::SocketCan(t) => t.send(frame).await,
            AnyTransport::Virtual(t) => t.send(frame).await,
            #[cfg(target_os = "linux")]
            AnyTransport::Udp(t) => t.send(frame).await,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_transport_names() {
        assert_eq!(TransportSpec::parse("socketcan:vcan0"), Ok(TransportSpec::SocketCan("vcan0".into())));
        assert_eq!(TransportSpec::parse("virtual:rig"), Ok(TransportSpec::Virtual("rig".into())));
        assert_eq!(TransportSpec::parse("can1"), Ok(TransportSpec::SocketCan("can1".into())));
        assert!(TransportSpec::parse("serial:/dev/ttyS0").is_err());
        assert!(TransportSpec::parse("virtual:").is_err());
        assert_eq!(TransportSpec::parse("udp").unwrap().name(), "udp43113");
        assert_eq!(TransportSpec::parse("udp:239.1.1.1:4000").unwrap().to_string(), "udp:239.1.1.1:4000");
        assert!(
            TransportSpec::parse("udp:1.2.3.4").unwrap_err().to_string().contains("not a multicast group")
        );
        assert_eq!(TransportSpec::parse("udpx"), Ok(TransportSpec::SocketCan("udpx".into())));
        assert_eq!(TransportSpec::parse("virtual:rig").unwrap().to_string(), "virtual:rig");
    }

    #[test]
    fn health_follows_error_frames() {
        let mut health = Health::default();
        health.count_received(&Frame::error(0x04, &[0, 0x20, 0, 0, 0, 0, 0, 0]).unwrap());
        assert_eq!(health.state, BusState::Passive);
        health.count_received(&Frame::error(0x40, &[0; 8]).unwrap());
        assert_eq!(health.state, BusState::BusOff);
        health.count_received(&Frame::error(0x100, &[0; 8]).unwrap());
        assert_eq!((health.state, health.rx_frames, health.errors.frames), (BusState::Active, 3, 3));
        let mut peer = Health::default();
        peer.count_received_from_peer(&Frame::error(0x40, &[0; 8]).unwrap());
        assert_eq!(
            (peer.state, peer.errors.frames),
            (BusState::Active, 1),
            "a peer's bus-off is counted, not ours"
        );
    }
}
