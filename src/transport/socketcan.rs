//! The SocketCAN backend: the kernel's CAN stack through the `socketcan` crate (Linux only).
//!
//! One raw CAN FD socket receives classic and FD frames. It is non-blocking for the cycle;
//! the async side registers the same file descriptor with tokio. Error frames are switched on
//! and counted by cause. Frames are read with our own `recvmsg` (`receive`) because two of its
//! control messages matter and the crate reads only one: `SO_TIMESTAMPNS` (the receive time)
//! and `SO_RXQ_OVFL` (the kernel's count of frames it dropped for this socket, which becomes
//! `rx_dropped`, so the counter tells the truth when the reader falls behind). A full transmit queue
//! (ENOBUFS, or EAGAIN on a full socket buffer) parks the frame as the newest of its id
//! ([`super::pending`]); parked frames go out first on the next send. An interface that goes
//! down is reported once as `Down`; reading resumes on the same socket when it comes back up.

use std::io;
use std::os::fd::{AsRawFd, RawFd};
use std::sync::Arc;
use std::time::Duration;

use socketcan::{
    CanDataFrame, CanErrorFrame, CanFdFrame, CanFdSocket, CanFilter, CanRemoteFrame, EmbeddedFrame,
    ExtendedId, Id, Socket, SocketOptions, StandardId,
};
use tokio::io::unix::AsyncFd;

use super::pending::PendingFrames;
use super::{
    AsyncCanTransport, BusError, BusErrorKind, BusState, CanTransport, Health, OpenError, Received,
    SendOutcome,
};
use crate::frame::{CanId, Frame, FrameKind};

/// How to open an interface.
#[derive(Clone, Debug)]
pub struct SocketCanOptions {
    /// Kernel filters as (id, mask) pairs, `candump`'s `<id>:<mask>`; empty accepts all.
    pub filters: Vec<(u32, u32)>,
    /// Also receive the frames this socket sends.
    pub receive_own: bool,
    /// The socket's receive buffer in bytes (`SO_RCVBUF`), when set.
    pub receive_buffer_bytes: Option<usize>,
    /// How many distinct ids may wait for room in the transmit queue.
    pub pending_capacity: usize,
}

impl Default for SocketCanOptions {
    fn default() -> Self {
        SocketCanOptions {
            filters: Vec::new(),
            receive_own: false,
            receive_buffer_bytes: None,
            pending_capacity: 64,
        }
    }
}

/// The readiness handle tokio polls; it borrows the socket's descriptor, the socket owns it.
#[derive(Debug)]
struct Descriptor(RawFd);

impl AsRawFd for Descriptor {
    fn as_raw_fd(&self) -> RawFd {
        self.0
    }
}

/// A SocketCAN interface as a transport.
#[derive(Debug)]
pub struct SocketCanTransport {
    /// Declared before `socket` so it deregisters before the descriptor closes.
    reactor: Option<Arc<AsyncFd<Descriptor>>>,
    socket: CanFdSocket,
    iface: String,
    health: Health,
    pending: PendingFrames,
}

impl SocketCanTransport {
    /// Opens and configures a raw CAN FD socket on `iface`.
    pub fn open(iface: &str, options: &SocketCanOptions) -> Result<SocketCanTransport, OpenError> {
        let socket = CanFdSocket::open(iface).map_err(|error| open_error(iface, error))?;
        let configure = |error: io::Error| OpenError::Io { iface: iface.to_owned(), error };
        socket.set_nonblocking(true).map_err(configure)?;
        socket.set_error_filter_accept_all().map_err(configure)?;
        socket.set_recv_timestamp(true).map_err(configure)?;
        socket.set_socket_option_int(libc::SOL_SOCKET, libc::SO_RXQ_OVFL, 1).map_err(configure)?;
        socket.set_recv_own_msgs(options.receive_own).map_err(configure)?;
        if !options.filters.is_empty() {
            let filters: Vec<CanFilter> =
                options.filters.iter().map(|&(id, mask)| CanFilter::new(id, mask)).collect();
            socket.set_filters(&filters).map_err(configure)?;
        }
        if let Some(bytes) = options.receive_buffer_bytes {
            set_receive_buffer(&socket, bytes).map_err(configure)?;
        }
        Ok(SocketCanTransport {
            reactor: None,
            socket,
            iface: iface.to_owned(),
            health: Health::default(),
            pending: PendingFrames::new(options.pending_capacity),
        })
    }

    /// The interface name.
    pub fn iface(&self) -> &str {
        &self.iface
    }

    fn bus_error(&mut self, error: &io::Error) -> BusError {
        let errno = error.raw_os_error();
        let kind = match errno {
            Some(libc::ENETDOWN) => BusErrorKind::Down,
            Some(libc::ENODEV) | Some(libc::ENXIO) => BusErrorKind::Gone,
            _ => BusErrorKind::Io,
        };
        if matches!(kind, BusErrorKind::Down | BusErrorKind::Gone) {
            self.health.state = BusState::Down;
        }
        BusError { kind, errno }
    }

    fn reactor(&mut self) -> Result<Arc<AsyncFd<Descriptor>>, BusError> {
        if self.reactor.is_none() {
            // SAFETY: the descriptor is `self.socket`'s, which stays open for as long as this
            // `AsyncFd` lives: the field is declared before `socket`, so it is dropped first,
            // and the clones handed out live only inside `recv`, which borrows `self`.
            let registered = unsafe { AsyncFd::register(Descriptor(self.socket.as_raw_fd())) };
            let fd = registered
                .map_err(|e| BusError { kind: BusErrorKind::Io, errno: e.into_parts().1.raw_os_error() })?;
            self.reactor = Some(Arc::new(fd));
        }
        Ok(self.reactor.clone().expect("just set"))
    }
}

/// One frame as `recvmsg` returned it, with its control messages.
struct RawReceive {
    bytes: usize,
    frame: libc::canfd_frame,
    timestamp_ns: Option<u64>,
    kernel_drops: Option<u32>,
}

impl RawReceive {
    /// The frame, by its size on the wire: 16 bytes is classic CAN, 72 is CAN FD.
    fn frame(&self) -> Option<Frame> {
        let raw_id = self.frame.can_id;
        let id = if raw_id & libc::CAN_EFF_FLAG != 0 {
            CanId::Extended(raw_id & libc::CAN_EFF_MASK)
        } else {
            CanId::Standard((raw_id & libc::CAN_SFF_MASK) as u16)
        };
        let len = usize::from(self.frame.len).min(64);
        let data = &self.frame.data[..len];
        match self.bytes {
            libc::CAN_MTU if raw_id & libc::CAN_ERR_FLAG != 0 => {
                Frame::error(raw_id & libc::CAN_ERR_MASK, data).ok()
            }
            libc::CAN_MTU if raw_id & libc::CAN_RTR_FLAG != 0 => Frame::remote(id, self.frame.len).ok(),
            libc::CAN_MTU => Frame::classic(id, data).ok(),
            libc::CANFD_MTU => {
                let flags = self.frame.flags;
                let (brs, esi) = (flags & libc::CANFD_BRS as u8 != 0, flags & libc::CANFD_ESI as u8 != 0);
                Frame::fd(id, data, brs, esi).ok()
            }
            _ => None,
        }
    }
}

/// Reads one frame without blocking, with its receive time and the kernel's drop counter.
fn receive(fd: RawFd) -> io::Result<RawReceive> {
    // SAFETY: every pointer handed to recvmsg points into locals that outlive the call; the
    // buffers are sized by `size_of`, and the control-message walk uses the libc macros over
    // the length the kernel reports in `msg_controllen`.
    unsafe {
        let mut frame: libc::canfd_frame = std::mem::zeroed();
        let mut iov = libc::iovec {
            iov_base: (&mut frame as *mut libc::canfd_frame).cast(),
            iov_len: std::mem::size_of::<libc::canfd_frame>(),
        };
        let mut control = [0u64; 16];
        let mut msg: libc::msghdr = std::mem::zeroed();
        msg.msg_iov = &mut iov;
        msg.msg_iovlen = 1;
        msg.msg_control = control.as_mut_ptr().cast();
        msg.msg_controllen = std::mem::size_of_val(&control) as _;
        let bytes = libc::recvmsg(fd, &mut msg, libc::MSG_DONTWAIT);
        if bytes < 0 {
            return Err(io::Error::last_os_error());
        }
        let mut received =
            RawReceive { bytes: bytes as usize, frame, timestamp_ns: None, kernel_drops: None };
        let mut header = libc::CMSG_FIRSTHDR(&msg);
        while !header.is_null() {
            let data = libc::CMSG_DATA(header);
            match ((*header).cmsg_level, (*header).cmsg_type) {
                (libc::SOL_SOCKET, libc::SO_TIMESTAMPNS) => {
                    let time = std::ptr::read_unaligned(data.cast::<libc::timespec>());
                    received.timestamp_ns = Some(time.tv_sec as u64 * 1_000_000_000 + time.tv_nsec as u64);
                }
                (libc::SOL_SOCKET, libc::SO_RXQ_OVFL) => {
                    received.kernel_drops = Some(std::ptr::read_unaligned(data.cast::<u32>()));
                }
                _ => {}
            }
            header = libc::CMSG_NXTHDR(&msg, header);
        }
        Ok(received)
    }
}

/// Writes one frame to the socket now.
fn write_frame(socket: &CanFdSocket, frame: &Frame) -> io::Result<()> {
    let id = to_socketcan_id(frame.id());
    let invalid = || io::Error::from_raw_os_error(libc::EINVAL);
    match frame.kind() {
        FrameKind::Classic => socket.write_frame(&CanDataFrame::new(id, frame.data()).ok_or_else(invalid)?),
        FrameKind::Remote => {
            socket.write_frame(&CanRemoteFrame::new_remote(id, frame.len()).ok_or_else(invalid)?)
        }
        FrameKind::Fd { brs, esi } => {
            let mut fd = CanFdFrame::new(id, frame.data()).ok_or_else(invalid)?;
            fd.set_brs(brs);
            fd.set_esi(esi);
            socket.write_frame(&fd)
        }
        FrameKind::Error => socket
            .write_frame(&CanErrorFrame::new_error(frame.id().raw(), frame.data()).map_err(|_| invalid())?),
    }
}

fn open_error(iface: &str, error: io::Error) -> OpenError {
    if !kernel_has_can() {
        return OpenError::NoCanInKernel;
    }
    match error.raw_os_error() {
        Some(libc::ENODEV) | Some(libc::ENXIO) => OpenError::NoSuchInterface(iface.to_owned()),
        Some(libc::EAFNOSUPPORT) | Some(libc::EPROTONOSUPPORT) => OpenError::NoCanInKernel,
        _ if error.kind() == io::ErrorKind::NotFound => OpenError::NoSuchInterface(iface.to_owned()),
        _ => OpenError::Io { iface: iface.to_owned(), error },
    }
}

/// Sets `SO_RCVBUF`; as root, `SO_RCVBUFFORCE`, which may exceed `net.core.rmem_max`.
fn set_receive_buffer(socket: &CanFdSocket, bytes: usize) -> io::Result<()> {
    let value = libc::c_int::try_from(bytes).unwrap_or(libc::c_int::MAX);
    socket
        .set_socket_option_int(libc::SOL_SOCKET, libc::SO_RCVBUFFORCE, value)
        .or_else(|_| socket.as_raw_socket().set_recv_buffer_size(bytes))
}

/// Whether this kernel can make a CAN socket at all (it cannot where `CONFIG_CAN` is off).
fn kernel_has_can() -> bool {
    let domain = socket2::Domain::from(libc::AF_CAN);
    socket2::Socket::new(domain, socket2::Type::RAW, Some(socket2::Protocol::from(libc::CAN_RAW))).is_ok()
}

fn is_queue_full(error: &io::Error) -> bool {
    error.kind() == io::ErrorKind::WouldBlock || error.raw_os_error() == Some(libc::ENOBUFS)
}

fn to_socketcan_id(id: CanId) -> Id {
    match id {
        CanId::Standard(raw) => Id::Standard(StandardId::new(raw).expect("checked at construction")),
        CanId::Extended(raw) => Id::Extended(ExtendedId::new(raw).expect("checked at construction")),
    }
}

impl CanTransport for SocketCanTransport {
    fn try_recv(&mut self) -> Result<Option<Received>, BusError> {
        match receive(self.socket.as_raw_fd()) {
            Ok(raw) => {
                let frame =
                    raw.frame().ok_or(BusError { kind: BusErrorKind::Io, errno: Some(libc::EINVAL) })?;
                if self.health.state == BusState::Down {
                    self.health.state = BusState::Active;
                }
                self.health.count_received(&frame);
                if let Some(dropped) = raw.kernel_drops {
                    self.health.rx_dropped = u64::from(dropped);
                }
                Ok(Some(Received { frame, timestamp_ns: raw.timestamp_ns }))
            }
            Err(error) if error.kind() == io::ErrorKind::WouldBlock => Ok(None),
            Err(error) => Err(self.bus_error(&error)),
        }
    }

    fn try_send(&mut self, frame: &Frame) -> Result<SendOutcome, BusError> {
        let socket = &self.socket;
        let outcome =
            self.pending.send(frame, &mut self.health.tx_frames, |f| write_frame(socket, f), is_queue_full);
        outcome.map_err(|error| self.bus_error(&error))
    }

    fn health(&self) -> Health {
        self.pending.counted(self.health)
    }
}

impl AsyncCanTransport for SocketCanTransport {
    async fn recv(&mut self) -> Result<Received, BusError> {
        let reactor = self.reactor()?;
        loop {
            let mut ready = reactor
                .readable()
                .await
                .map_err(|e| BusError { kind: BusErrorKind::Io, errno: e.raw_os_error() })?;
            match self.try_recv()? {
                Some(received) => return Ok(received),
                None => ready.clear_ready(),
            }
        }
    }

    async fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        loop {
            let socket = &self.socket;
            let flushed =
                self.pending.flush(&mut self.health.tx_frames, |f| write_frame(socket, f), is_queue_full);
            flushed.map_err(|error| self.bus_error(&error))?;
            if self.pending.is_empty() {
                match write_frame(&self.socket, frame) {
                    Ok(()) => {
                        self.health.tx_frames += 1;
                        return Ok(());
                    }
                    Err(error) if is_queue_full(&error) => {}
                    Err(error) => return Err(self.bus_error(&error)),
                }
            }
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
    }
}
