//! The UDP socket the cold-side senders (the DIS gateway, the CIGI host) send from: bound on
//! loopback for a loopback target, else on every address of the target's family; non-blocking;
//! allowed to broadcast when the target is a broadcast address; multicast kept to the local
//! network.

use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, UdpSocket};

/// A non-blocking socket that sends to `target`.
pub(crate) fn sending_socket(target: SocketAddr) -> std::io::Result<UdpSocket> {
    let local: SocketAddr = match target.ip() {
        ip if ip.is_loopback() => SocketAddr::new(ip, 0),
        IpAddr::V4(_) => (Ipv4Addr::UNSPECIFIED, 0).into(),
        IpAddr::V6(_) => (Ipv6Addr::UNSPECIFIED, 0).into(),
    };
    let socket = UdpSocket::bind(local)?;
    socket.set_nonblocking(true)?;
    if let IpAddr::V4(ip) = target.ip() {
        if ip.is_multicast() {
            socket.set_multicast_ttl_v4(1)?;
        } else if ip.is_broadcast() || ip.octets()[3] == 255 {
            socket.set_broadcast(true)?;
        }
    }
    Ok(socket)
}
