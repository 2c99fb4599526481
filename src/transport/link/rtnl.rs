//! The few rtnetlink messages the socketcan crate does not make: one `RTM_GETLINK` read for a
//! link's kind, flags, MTU, queue length, `IFLA_STATS64` traffic counters and the CAN
//! controller's `IFLA_INFO_XSTATS` (`struct can_device_stats`), and one `RTM_NEWLINK` write of
//! `IFLA_TXQLEN`. Written by hand on a raw `NETLINK_ROUTE` socket (a request of 32 bytes and a
//! walk over the reply's attributes); the layouts are `linux/rtnetlink.h`, `linux/if_link.h` and
//! `linux/can/netlink.h`.

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};

const NLMSG_HEADER: usize = 16;
const IFINFOMSG: usize = 16;
const RTA_HEADER: usize = 4;
const NLMSG_ERROR: u16 = 2;
const RTM_NEWLINK: u16 = 16;
const RTM_GETLINK: u16 = 18;
const NLM_F_REQUEST: u16 = 1;
const NLM_F_ACK: u16 = 4;
const IFLA_MTU: u16 = 4;
const IFLA_TXQLEN: u16 = 13;
const IFLA_LINKINFO: u16 = 18;
const IFLA_STATS64: u16 = 23;
const IFLA_INFO_KIND: u16 = 1;
const IFLA_INFO_XSTATS: u16 = 3;
const IFF_UP: u32 = 1;
const NLA_TYPE_MASK: u16 = 0x3FFF;

/// A query the kernel refused, or a reply that made no sense.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RtnlError {
    /// No interface of that name.
    NoSuchInterface,
    /// The kernel's errno.
    Os(i32),
    /// A reply shorter than its headers say.
    Malformed(&'static str),
}

impl RtnlError {
    /// The errno, if the kernel gave one.
    pub fn errno(&self) -> Option<i32> {
        match self {
            RtnlError::Os(errno) => Some(*errno),
            RtnlError::NoSuchInterface => Some(libc::ENODEV),
            RtnlError::Malformed(_) => None,
        }
    }
}

impl std::fmt::Display for RtnlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RtnlError::NoSuchInterface => f.write_str("no such interface"),
            RtnlError::Os(errno) => std::io::Error::from_raw_os_error(*errno).fmt(f),
            RtnlError::Malformed(why) => write!(f, "malformed rtnetlink reply: {why}"),
        }
    }
}

impl std::error::Error for RtnlError {}

/// A CAN controller's statistics (`struct can_device_stats`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct CanDeviceStats {
    /// Bus errors.
    pub bus_error: u32,
    /// Changes to error-warning.
    pub error_warning: u32,
    /// Changes to error-passive.
    pub error_passive: u32,
    /// Changes to bus-off.
    pub bus_off: u32,
    /// Arbitrations lost.
    pub arbitration_lost: u32,
    /// Controller restarts.
    pub restarts: u32,
}

/// A link's traffic counters (`struct rtnl_link_stats64`, the first eight).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Traffic {
    /// Frames received.
    pub rx_packets: u64,
    /// Frames sent.
    pub tx_packets: u64,
    /// Bytes received.
    pub rx_bytes: u64,
    /// Bytes sent.
    pub tx_bytes: u64,
    /// Receive errors.
    pub rx_errors: u64,
    /// Transmit errors.
    pub tx_errors: u64,
    /// Frames dropped on receive.
    pub rx_dropped: u64,
    /// Frames dropped on transmit.
    pub tx_dropped: u64,
}

/// What one `RTM_GETLINK` says of a link.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinkFacts {
    /// Interface index.
    pub index: u32,
    /// Link kind (`can`, `vcan`, `vxcan`; empty if the driver gives none).
    pub kind: String,
    /// IFF_UP.
    pub up: bool,
    /// MTU, bytes.
    pub mtu: u32,
    /// Transmit queue length.
    pub txqueuelen: u32,
    /// The CAN controller's statistics (real controllers only).
    pub can_stats: Option<CanDeviceStats>,
    /// Traffic counters.
    pub traffic: Traffic,
}

impl LinkFacts {
    /// A CAN interface: ARPHRD_CAN links are of these kinds.
    pub fn is_can(&self) -> bool {
        matches!(self.kind.as_str(), "can" | "vcan" | "vxcan")
    }

    /// A CAN interface with no controller (no bit rate).
    pub fn is_virtual(&self) -> bool {
        matches!(self.kind.as_str(), "vcan" | "vxcan")
    }
}

fn route_socket() -> Result<OwnedFd, RtnlError> {
    // SAFETY: socket takes integers only; a non-negative result is a descriptor we own.
    let fd =
        unsafe { libc::socket(libc::AF_NETLINK, libc::SOCK_RAW | libc::SOCK_CLOEXEC, libc::NETLINK_ROUTE) };
    if fd < 0 {
        return Err(RtnlError::Os(std::io::Error::last_os_error().raw_os_error().unwrap_or(0)));
    }
    // SAFETY: `fd` was just returned by socket and is owned by nobody else.
    Ok(unsafe { OwnedFd::from_raw_fd(fd) })
}

fn index_of(iface: &str) -> Result<u32, RtnlError> {
    let name = std::ffi::CString::new(iface).map_err(|_| RtnlError::NoSuchInterface)?;
    // SAFETY: `name` is a valid NUL-terminated string for the duration of the call.
    let index = unsafe { libc::if_nametoindex(name.as_ptr()) };
    if index == 0 { Err(RtnlError::NoSuchInterface) } else { Ok(index) }
}

/// A request: the netlink header, an ifinfomsg for `index`, and `attributes` (type, payload).
fn request(kind: u16, flags: u16, index: u32, attributes: &[(u16, &[u8])]) -> Vec<u8> {
    let mut message = vec![0u8; NLMSG_HEADER + IFINFOMSG];
    message[NLMSG_HEADER + 4..NLMSG_HEADER + 8].copy_from_slice(&(index as i32).to_ne_bytes());
    for (kind, payload) in attributes {
        let length = RTA_HEADER + payload.len();
        message.extend_from_slice(&(length as u16).to_ne_bytes());
        message.extend_from_slice(&kind.to_ne_bytes());
        message.extend_from_slice(payload);
        message.resize(message.len().next_multiple_of(4), 0);
    }
    let total = message.len() as u32;
    message[0..4].copy_from_slice(&total.to_ne_bytes());
    message[4..6].copy_from_slice(&kind.to_ne_bytes());
    message[6..8].copy_from_slice(&(flags | NLM_F_REQUEST).to_ne_bytes());
    message[8..12].copy_from_slice(&1u32.to_ne_bytes());
    message
}

/// Sends `message` and returns the first reply.
fn exchange(message: &[u8]) -> Result<Vec<u8>, RtnlError> {
    let socket = route_socket()?;
    let os = |_| RtnlError::Os(std::io::Error::last_os_error().raw_os_error().unwrap_or(0));
    // SAFETY: `message` is a valid buffer of its length; the socket is open.
    let sent = unsafe { libc::send(socket.as_raw_fd(), message.as_ptr().cast(), message.len(), 0) };
    if sent < 0 {
        return Err(os(()));
    }
    let mut reply = vec![0u8; 32 * 1024];
    // SAFETY: `reply` is a writable buffer of its length.
    let read = unsafe { libc::recv(socket.as_raw_fd(), reply.as_mut_ptr().cast(), reply.len(), 0) };
    if read < 0 {
        return Err(os(()));
    }
    reply.truncate(read as usize);
    Ok(reply)
}

fn u16_at(bytes: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_ne_bytes(bytes.get(at..at + 2)?.try_into().ok()?))
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_ne_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
}

fn u64_at(bytes: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_ne_bytes(bytes.get(at..at + 8)?.try_into().ok()?))
}

/// The (type, payload) attributes in `bytes`, in order; stops at the first malformed one.
fn attributes(bytes: &[u8]) -> impl Iterator<Item = (u16, &[u8])> {
    let mut at = 0;
    std::iter::from_fn(move || {
        let length = usize::from(u16_at(bytes, at)?);
        let kind = u16_at(bytes, at + 2)? & NLA_TYPE_MASK;
        let payload = bytes.get(at + RTA_HEADER..at + length.max(RTA_HEADER))?;
        at += length.max(RTA_HEADER).next_multiple_of(4);
        Some((kind, payload))
    })
}

/// The kernel's answer to a request: an error's errno, an ACK's 0, or the payload of a reply.
fn payload_of(reply: &[u8]) -> Result<&[u8], RtnlError> {
    let length = u32_at(reply, 0).ok_or(RtnlError::Malformed("no header"))? as usize;
    let kind = u16_at(reply, 4).ok_or(RtnlError::Malformed("no type"))?;
    let body = reply.get(NLMSG_HEADER..length.min(reply.len())).ok_or(RtnlError::Malformed("short"))?;
    if kind == NLMSG_ERROR {
        let errno = u32_at(body, 0).ok_or(RtnlError::Malformed("no errno"))? as i32;
        return if errno == 0 { Ok(&[]) } else { Err(RtnlError::Os(-errno)) };
    }
    Ok(body)
}

/// What the kernel says of `iface`.
pub fn link_facts(iface: &str) -> Result<LinkFacts, RtnlError> {
    let index = index_of(iface)?;
    let reply = exchange(&request(RTM_GETLINK, 0, index, &[]))?;
    let body = payload_of(&reply)
        .map_err(|e| if e == RtnlError::Os(libc::ENODEV) { RtnlError::NoSuchInterface } else { e })?;
    let flags = u32_at(body, 8).ok_or(RtnlError::Malformed("no ifinfomsg"))?;
    let mut facts = LinkFacts { index, up: flags & IFF_UP != 0, ..LinkFacts::default() };
    for (kind, payload) in attributes(body.get(IFINFOMSG..).unwrap_or_default()) {
        match kind {
            IFLA_MTU => facts.mtu = u32_at(payload, 0).unwrap_or(0),
            IFLA_TXQLEN => facts.txqueuelen = u32_at(payload, 0).unwrap_or(0),
            IFLA_STATS64 => facts.traffic = traffic(payload),
            IFLA_LINKINFO => read_link_info(payload, &mut facts),
            _ => {}
        }
    }
    Ok(facts)
}

fn read_link_info(payload: &[u8], facts: &mut LinkFacts) {
    for (kind, inner) in attributes(payload) {
        match kind {
            IFLA_INFO_KIND => {
                facts.kind = String::from_utf8_lossy(inner).trim_end_matches('\0').to_owned();
            }
            IFLA_INFO_XSTATS if inner.len() >= 24 => {
                let field = |i: usize| u32_at(inner, 4 * i).unwrap_or(0);
                facts.can_stats = Some(CanDeviceStats {
                    bus_error: field(0),
                    error_warning: field(1),
                    error_passive: field(2),
                    bus_off: field(3),
                    arbitration_lost: field(4),
                    restarts: field(5),
                });
            }
            _ => {}
        }
    }
}

fn traffic(payload: &[u8]) -> Traffic {
    let field = |i: usize| u64_at(payload, 8 * i).unwrap_or(0);
    Traffic {
        rx_packets: field(0),
        tx_packets: field(1),
        rx_bytes: field(2),
        tx_bytes: field(3),
        rx_errors: field(4),
        tx_errors: field(5),
        rx_dropped: field(6),
        tx_dropped: field(7),
    }
}

/// Sets link `index`'s transmit queue length.
pub fn set_txqueuelen(index: u32, length: u32) -> Result<(), RtnlError> {
    let reply = exchange(&request(RTM_NEWLINK, NLM_F_ACK, index, &[(IFLA_TXQLEN, &length.to_ne_bytes())]))?;
    payload_of(&reply).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loopback_link_reads_as_the_kernel_reports_it_and_is_not_can() {
        let facts = link_facts("lo").unwrap();
        assert_eq!(facts.index, 1);
        assert_eq!(
            facts.mtu,
            std::fs::read_to_string("/sys/class/net/lo/mtu").unwrap().trim().parse::<u32>().unwrap()
        );
        assert!(facts.up);
        assert!(!facts.is_can());
        assert!(facts.can_stats.is_none());
        let packets: u64 = std::fs::read_to_string("/sys/class/net/lo/statistics/rx_packets")
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        assert!(facts.traffic.rx_packets <= packets + 1_000_000);
    }

    #[test]
    fn an_unknown_interface_is_named_as_such() {
        assert_eq!(link_facts("nosuch0").unwrap_err(), RtnlError::NoSuchInterface);
        assert_eq!(link_facts("bad\0name").unwrap_err(), RtnlError::NoSuchInterface);
    }

    #[test]
    fn a_request_is_aligned_and_names_its_length_and_index() {
        let message = request(RTM_NEWLINK, NLM_F_ACK, 7, &[(IFLA_TXQLEN, &10u32.to_ne_bytes()), (3, b"ab")]);
        assert_eq!(message.len(), 32 + 8 + 8);
        assert_eq!(u32_at(&message, 0), Some(48));
        assert_eq!(u16_at(&message, 6), Some(NLM_F_ACK | NLM_F_REQUEST));
        assert_eq!(u32_at(&message, 20), Some(7));
        let read: Vec<(u16, &[u8])> = attributes(&message[32..]).collect();
        assert_eq!(read, [(IFLA_TXQLEN, &10u32.to_ne_bytes()[..]), (3, &b"ab"[..])]);
    }
}
