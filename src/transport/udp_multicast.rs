//! A bus that crosses processes without kernel CAN: CAN frames in UDP multicast datagrams,
//! wire-compatible with python-can's `udp_multicast` interface ([`wire`]).
//!
//! Spelled `udp` (python-can's IPv4 group 239.74.163.2, port 43113, on `lo`), `udp6` (its IPv6
//! group), `udp:GROUP[:PORT]` or `udp:[GROUP]:PORT`, each with an optional `@IFACE`. Unlike
//! python-can, which sends through the default route, the transport sends on the interface it
//! is given, `lo` unless told otherwise, with a hop limit of 1, so a bus meant for one machine
//! stays on it. It joins the group on that interface and binds the group's address and port
//! (sharing them with every other reader: `SO_REUSEADDR` and `SO_REUSEPORT`, as python-can
//! does). It sends from a socket of its own, so the datagrams it hears from that socket's port
//! are its own and are left out, as a CAN controller does not receive what it sends.
//!
//! Non-blocking for the cycle and allocation-free: one datagram buffer, encoded and decoded in
//! place. A datagram that is not a frame is counted in `rx_dropped` and skipped.

pub mod wire;

use std::io;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, UdpSocket};
use std::os::fd::AsRawFd;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use socket2::{Domain, InterfaceIndexOrAddress, Protocol, SockAddr, Socket, Type};

use super::pending::PendingFrames;
use super::{
    AsyncCanTransport, BusError, BusErrorKind, BusState, CanTransport, Health, OpenError, Received,
    SendOutcome,
};
use crate::frame::Frame;

/// python-can's default IPv4 group (`UdpMulticastBus.DEFAULT_GROUP_IPv4`).
pub const DEFAULT_GROUP_V4: Ipv4Addr = Ipv4Addr::new(239, 74, 163, 2);

/// python-can's default IPv6 group (`UdpMulticastBus.DEFAULT_GROUP_IPv6`).
pub const DEFAULT_GROUP_V6: Ipv6Addr =
    Ipv6Addr::new(0xff15, 0x7079, 0x7468, 0x6f6e, 0x6465, 0x6d6f, 0x6d63, 0x6173);

/// python-can's default port.
pub const DEFAULT_PORT: u16 = 43113;

/// The interface a bus uses unless told otherwise.
pub const DEFAULT_IFACE: &str = "lo";

/// Datagrams one `try_recv` looks at before it returns, so a flood of foreign datagrams cannot
/// hold the cycle.
const DATAGRAMS_PER_RECV: usize = 64;

/// Where a multicast bus is: group, port and the interface it uses.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UdpSpec {
    /// The multicast group.
    pub group: IpAddr,
    /// The UDP port.
    pub port: u16,
    /// The interface it joins and sends on.
    pub iface: String,
    /// Its name in candump lines and recordings: `udp` and the port (`udp43113`).
    pub name: String,
}

impl UdpSpec {
    /// A bus on `group`, `port` and `iface`.
    pub fn new(group: IpAddr, port: u16, iface: &str) -> UdpSpec {
        UdpSpec { group, port, iface: iface.to_owned(), name: format!("udp{port}") }
    }

    /// Parses what follows `udp` in a transport name: ``, `6`, `:GROUP`, `:GROUP:PORT`,
    /// `:[GROUP]:PORT`, each optionally followed by `@IFACE`; an error says what is wrong.
    pub fn parse(rest: &str) -> Result<UdpSpec, String> {
        let (place, iface) = match rest.rsplit_once('@') {
            Some((place, iface)) if valid_iface(iface) => (place, iface),
            Some((_, iface)) => return Err(format!("'{iface}' is not an interface name")),
            None => (rest, DEFAULT_IFACE),
        };
        let (group, port) = match place {
            "" => (IpAddr::V4(DEFAULT_GROUP_V4), DEFAULT_PORT),
            "6" => (IpAddr::V6(DEFAULT_GROUP_V6), DEFAULT_PORT),
            _ => group_and_port(place.strip_prefix(':').ok_or("expected udp, udp6 or udp:GROUP[:PORT]")?)?,
        };
        if !group.is_multicast() {
            return Err(format!("{group} is not a multicast group (hint: 224.0.0.0/4 or ff00::/8)"));
        }
        if port == 0 {
            return Err("port 0 is not a port".into());
        }
        Ok(UdpSpec::new(group, port, iface))
    }
}

impl std::fmt::Display for UdpSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.group {
            IpAddr::V4(group) => write!(f, "udp:{group}:{}", self.port)?,
            IpAddr::V6(group) => write!(f, "udp:[{group}]:{}", self.port)?,
        }
        if self.iface != DEFAULT_IFACE {
            write!(f, "@{}", self.iface)?;
        }
        Ok(())
    }
}

fn valid_iface(name: &str) -> bool {
    !name.is_empty() && name.len() < 16 && !name.contains(|c: char| c.is_whitespace() || c == '/')
}

fn group_and_port(text: &str) -> Result<(IpAddr, u16), String> {
    let port = |p: &str| p.parse::<u16>().map_err(|_| format!("'{p}' is not a port"));
    if let Some(bracketed) = text.strip_prefix('[') {
        let (group, after) = bracketed.split_once(']').ok_or("an IPv6 group in [ ] has no ]")?;
        let group: Ipv6Addr = group.parse().map_err(|_| format!("'{group}' is not an IPv6 address"))?;
        let port = match after.strip_prefix(':') {
            Some(p) => port(p)?,
            None if after.is_empty() => DEFAULT_PORT,
            None => return Err(format!("'{after}' after the group is not :PORT")),
        };
        return Ok((IpAddr::V6(group), port));
    }
    if let Ok(group) = text.parse::<IpAddr>() {
        return Ok((group, DEFAULT_PORT));
    }
    let (group, p) = text.rsplit_once(':').ok_or_else(|| format!("'{text}' is not GROUP[:PORT]"))?;
    let group: Ipv4Addr = group.parse().map_err(|_| format!("'{group}' is not an IPv4 address"))?;
    Ok((IpAddr::V4(group), port(p)?))
}

/// A multicast bus as a transport.
#[derive(Debug)]
pub struct UdpMulticastTransport {
    /// The receiving socket's duplicate registered with tokio, made on the first `recv`.
    reactor: Option<tokio::net::UdpSocket>,
    receiver: UdpSocket,
    sender: UdpSocket,
    destination: SocketAddr,
    own_port: u16,
    health: Health,
    pending: PendingFrames,
    datagram: [u8; 4096],
}

impl UdpMulticastTransport {
    /// Joins the group on the spec's interface and opens the two sockets.
    pub fn open(spec: &UdpSpec) -> Result<UdpMulticastTransport, OpenError> {
        let io = |error: io::Error| OpenError::Io { iface: spec.to_string(), error };
        let index =
            interface_index(&spec.iface).ok_or_else(|| OpenError::NoSuchInterface(spec.iface.clone()))?;
        let receiver = receiving_socket(spec, index).map_err(io)?;
        let sender = sending_socket(spec, index).map_err(io)?;
        let own_port = sender.local_addr().map_err(io)?.port();
        Ok(UdpMulticastTransport {
            reactor: None,
            receiver,
            sender,
            destination: SocketAddr::new(spec.group, spec.port),
            own_port,
            health: Health::default(),
            pending: PendingFrames::new(64),
            datagram: [0; 4096],
        })
    }

    fn bus_error(&mut self, error: &io::Error) -> BusError {
        let errno = error.raw_os_error();
        let kind = match errno {
            Some(libc::ENETDOWN) | Some(libc::ENETUNREACH) => BusErrorKind::Down,
            Some(libc::ENODEV) | Some(libc::ENXIO) => BusErrorKind::Gone,
            _ => BusErrorKind::Io,
        };
        if kind != BusErrorKind::Io {
            self.health.state = BusState::Down;
        }
        BusError { kind, errno }
    }
}

/// Writes one frame now as a datagram to the group.
fn write_datagram(sender: &UdpSocket, destination: SocketAddr, frame: &Frame) -> io::Result<()> {
    let mut out = [0u8; wire::MAX_DATAGRAM];
    let now = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64());
    let len = wire::encode(frame, now, &mut out);
    sender.send_to(&out[..len], destination).map(|_| ())
}

fn is_full(error: &io::Error) -> bool {
    error.kind() == io::ErrorKind::WouldBlock || error.raw_os_error() == Some(libc::ENOBUFS)
}

fn interface_index(iface: &str) -> Option<u32> {
    let name = std::ffi::CString::new(iface).ok()?;
    // SAFETY: `name` is a valid NUL-terminated string that outlives the call.
    let index = unsafe { libc::if_nametoindex(name.as_ptr()) };
    (index != 0).then_some(index)
}

fn domain(group: IpAddr) -> Domain {
    if group.is_ipv4() { Domain::IPV4 } else { Domain::IPV6 }
}

/// Bound to the group and port, shared with every other reader, joined on the interface.
fn receiving_socket(spec: &UdpSpec, index: u32) -> io::Result<UdpSocket> {
    let socket = Socket::new(domain(spec.group), Type::DGRAM, Some(Protocol::UDP))?;
    socket.set_reuse_address(true)?;
    socket.set_reuse_port(true)?;
    socket.bind(&SockAddr::from(SocketAddr::new(spec.group, spec.port)))?;
    match spec.group {
        IpAddr::V4(group) => socket.join_multicast_v4_n(&group, &InterfaceIndexOrAddress::Index(index))?,
        IpAddr::V6(group) => socket.join_multicast_v6(&group, index)?,
    }
    socket.set_nonblocking(true)?;
    Ok(socket.into())
}

/// An ephemeral port of its own, sending on the interface with a hop limit of 1.
fn sending_socket(spec: &UdpSpec, index: u32) -> io::Result<UdpSocket> {
    let socket = Socket::new(domain(spec.group), Type::DGRAM, Some(Protocol::UDP))?;
    match spec.group {
        IpAddr::V4(_) => {
            set_multicast_interface_v4(&socket, index)?;
            socket.set_multicast_ttl_v4(1)?;
            socket.set_multicast_loop_v4(true)?;
            socket.bind(&SockAddr::from(SocketAddr::new(Ipv4Addr::UNSPECIFIED.into(), 0)))?;
        }
        IpAddr::V6(_) => {
            socket.set_multicast_if_v6(index)?;
            socket.set_multicast_hops_v6(1)?;
            socket.set_multicast_loop_v6(true)?;
            socket.bind(&SockAddr::from(SocketAddr::new(Ipv6Addr::UNSPECIFIED.into(), 0)))?;
        }
    }
    socket.set_nonblocking(true)?;
    Ok(socket.into())
}

/// `IP_MULTICAST_IF` by interface index (`struct ip_mreqn`), which socket2 sets only by address.
fn set_multicast_interface_v4(socket: &Socket, index: u32) -> io::Result<()> {
    let request = libc::ip_mreqn {
        imr_multiaddr: libc::in_addr { s_addr: 0 },
        imr_address: libc::in_addr { s_addr: 0 },
        imr_ifindex: index as libc::c_int,
    };
    // SAFETY: the option value is a valid `ip_mreqn` that lives across the call, and its size
    // is the length passed.
    let result = unsafe {
        libc::setsockopt(
            socket.as_raw_fd(),
            libc::IPPROTO_IP,
            libc::IP_MULTICAST_IF,
            (&request as *const libc::ip_mreqn).cast(),
            std::mem::size_of::<libc::ip_mreqn>() as libc::socklen_t,
        )
    };
    if result == 0 { Ok(()) } else { Err(io::Error::last_os_error()) }
}

impl CanTransport for UdpMulticastTransport {
    fn try_recv(&mut self) -> Result<Option<Received>, BusError> {
        for _ in 0..DATAGRAMS_PER_RECV {
            let (len, from) = match self.receiver.recv_from(&mut self.datagram) {
                Ok(received) => received,
                Err(error) if error.kind() == io::ErrorKind::WouldBlock => return Ok(None),
                Err(error) => return Err(self.bus_error(&error)),
            };
            if from.port() == self.own_port {
                continue;
            }
            match wire::decode(&self.datagram[..len]) {
                Ok(frame) => {
                    self.health.state = BusState::Active;
                    self.health.count_received_from_peer(&frame);
                    return Ok(Some(Received { frame, timestamp_ns: None }));
                }
                Err(_) => self.health.rx_dropped += 1,
            }
        }
        Ok(None)
    }

    fn try_send(&mut self, frame: &Frame) -> Result<SendOutcome, BusError> {
        let (sender, destination) = (&self.sender, self.destination);
        let write = |f: &Frame| write_datagram(sender, destination, f);
        let outcome = self.pending.send(frame, &mut self.health.tx_frames, write, is_full);
        outcome.map_err(|error| self.bus_error(&error))
    }

    fn health(&self) -> Health {
        self.pending.counted(self.health)
    }
}

impl AsyncCanTransport for UdpMulticastTransport {
    async fn recv(&mut self) -> Result<Received, BusError> {
        let io = |e: io::Error| BusError { kind: BusErrorKind::Io, errno: e.raw_os_error() };
        let reactor = match self.reactor.take() {
            Some(reactor) => reactor,
            None => self.receiver.try_clone().and_then(tokio::net::UdpSocket::from_std).map_err(io)?,
        };
        let outcome = loop {
            match self.try_recv() {
                Ok(Some(received)) => break Ok(received),
                Err(error) => break Err(error),
                Ok(None) => {}
            }
            if let Err(error) = reactor.readable().await {
                break Err(io(error));
            }
            let clear = || Err::<(), _>(io::Error::from(io::ErrorKind::WouldBlock));
            let _ = reactor.try_io(tokio::io::Interest::READABLE, clear);
        };
        self.reactor = Some(reactor);
        outcome
    }

    async fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        loop {
            if self.try_send(frame)? == SendOutcome::Sent {
                return Ok(());
            }
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::CanId;

    /// A bus on `lo` on a port of this test process's own.
    fn spec(offset: u16) -> UdpSpec {
        UdpSpec::new(
            IpAddr::V4(DEFAULT_GROUP_V4),
            44_000 + (std::process::id() % 1000) as u16 * 4 + offset,
            "lo",
        )
    }

    fn next(transport: &mut UdpMulticastTransport) -> Frame {
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        loop {
            if let Some(received) = transport.try_recv().unwrap() {
                return received.frame;
            }
            assert!(std::time::Instant::now() < deadline, "no frame arrived");
            std::thread::yield_now();
        }
    }

    #[test]
    fn two_processes_ends_hear_each_other_but_not_themselves_and_skip_what_is_not_a_frame() {
        let on = spec(0);
        let (mut a, mut b) =
            (UdpMulticastTransport::open(&on).unwrap(), UdpMulticastTransport::open(&on).unwrap());
        let stranger = Socket::new(Domain::IPV4, Type::DGRAM, None).unwrap();
        stranger.set_multicast_if_v4(&Ipv4Addr::LOCALHOST).unwrap();
        stranger.set_multicast_ttl_v4(0).unwrap();
        let first = Frame::classic(CanId::standard(0x123).unwrap(), &[1, 2, 3]).unwrap();
        let second = Frame::fd(CanId::extended(0x1000).unwrap(), &[9; 16], true, false).unwrap();
        assert_eq!(a.try_send(&first), Ok(SendOutcome::Sent));
        assert_eq!(next(&mut b), first);
        stranger.send_to(b"not messagepack", &SockAddr::from(SocketAddr::new(on.group, on.port))).unwrap();
        assert_eq!(b.try_send(&second), Ok(SendOutcome::Sent));
        assert_eq!(next(&mut a), second, "a hears b, and skips the stranger's datagram");
        assert_eq!(a.try_recv(), Ok(None), "a does not hear its own frame");
        assert_eq!((a.health().rx_frames, a.health().rx_dropped, a.health().tx_frames), (1, 1, 1));
    }

    #[test]
    fn a_peers_error_frame_is_counted_by_cause_never_taken_as_this_buss_state() {
        let on = spec(3);
        let (mut a, mut b) =
            (UdpMulticastTransport::open(&on).unwrap(), UdpMulticastTransport::open(&on).unwrap());
        let bus_off = Frame::error(0x40, &[0; 8]).unwrap();
        a.try_send(&bus_off).unwrap();
        assert_eq!(next(&mut b), bus_off, "handed on, for the monitor and the recording");
        let health = b.health();
        assert_eq!((health.state, health.errors.frames), (BusState::Active, 1), "another node's report");
    }

    #[test]
    fn a_bus_on_another_port_is_not_heard() {
        let (mut a, mut b) =
            (UdpMulticastTransport::open(&spec(1)).unwrap(), UdpMulticastTransport::open(&spec(2)).unwrap());
        let mut c = UdpMulticastTransport::open(&spec(2)).unwrap();
        let frame = Frame::classic(CanId::standard(7).unwrap(), &[]).unwrap();
        a.try_send(&frame).unwrap();
        c.try_send(&frame).unwrap();
        assert_eq!(next(&mut b), frame, "c's frame");
        assert_eq!(b.try_recv(), Ok(None), "never a's");
    }

    #[test]
    fn an_interface_that_does_not_exist_is_named() {
        let error =
            UdpMulticastTransport::open(&UdpSpec::new(IpAddr::V4(DEFAULT_GROUP_V4), 43113, "nosuch0"))
                .unwrap_err();
        assert!(matches!(error, OpenError::NoSuchInterface(ref name) if name == "nosuch0"), "{error}");
    }

    #[test]
    fn bus_names_parse_with_python_cans_defaults() {
        let v4 = UdpSpec::parse("").unwrap();
        assert_eq!(
            (v4.group, v4.port, v4.iface.as_str(), v4.name.as_str()),
            (IpAddr::V4(DEFAULT_GROUP_V4), 43113, "lo", "udp43113")
        );
        assert_eq!(UdpSpec::parse("6").unwrap().group, IpAddr::V6(DEFAULT_GROUP_V6));
        let given = UdpSpec::parse(":239.1.2.3:5000@eth0").unwrap();
        assert_eq!(given.to_string(), "udp:239.1.2.3:5000@eth0");
        assert_eq!(UdpSpec::parse(":[ff15::1]:6000").unwrap().to_string(), "udp:[ff15::1]:6000");
        assert_eq!(UdpSpec::parse(":ff15::1").unwrap().port, DEFAULT_PORT);
        assert_eq!(UdpSpec::parse(":239.1.2.3").unwrap().port, DEFAULT_PORT);
        assert!(UdpSpec::parse(":10.0.0.1").unwrap_err().contains("not a multicast group"));
        assert!(UdpSpec::parse(":239.1.2.3:0").is_err());
        assert!(UdpSpec::parse(":239.1.2.3:99999").is_err());
        assert!(UdpSpec::parse("x").is_err());
    }
}
