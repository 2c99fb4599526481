//! The CAN frame value type shared by the codec, the transports and the tools.
//!
//! A [`Frame`] is `Copy` and holds up to 64 data bytes so one type carries classic CAN, CAN FD,
//! remote and error frames. The payload always lives in a 64-byte buffer (zero past `len`): the
//! codec can then load a fixed-size word at any signal offset without a bounds branch per signal.

use std::fmt;

/// The largest standard (11-bit) identifier.
pub const MAX_STANDARD_ID: u32 = 0x7FF;
/// The largest extended (29-bit) identifier.
pub const MAX_EXTENDED_ID: u32 = 0x1FFF_FFFF;
/// The largest classic CAN payload.
pub const CLASSIC_MAX_LEN: usize = 8;
/// The largest CAN FD payload.
pub const FD_MAX_LEN: usize = 64;
/// The payload lengths a CAN FD frame may have.
pub const FD_LENGTHS: [u8; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];

/// A CAN identifier: an 11-bit standard or a 29-bit extended id. The two spaces are distinct:
/// standard 0x39 and extended 0x39 are different messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
pub enum CanId {
    /// An 11-bit identifier, at most 0x7FF.
    Standard(u16),
    /// A 29-bit identifier, at most 0x1FFF_FFFF.
    Extended(u32),
}

impl CanId {
    /// A standard id, or `None` above 0x7FF.
    pub fn standard(raw: u32) -> Option<CanId> {
        (raw <= MAX_STANDARD_ID).then_some(CanId::Standard(raw as u16))
    }

    /// An extended id, or `None` above 0x1FFF_FFFF.
    pub fn extended(raw: u32) -> Option<CanId> {
        (raw <= MAX_EXTENDED_ID).then_some(CanId::Extended(raw))
    }

    /// The numeric identifier without the frame-format flag.
    pub fn raw(self) -> u32 {
        match self {
            CanId::Standard(id) => u32::from(id),
            CanId::Extended(id) => id,
        }
    }

    /// True for a 29-bit id.
    pub fn is_extended(self) -> bool {
        matches!(self, CanId::Extended(_))
    }
}

impl fmt::Display for CanId {
    /// can-utils spelling: three hex digits for a standard id, eight for an extended one.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CanId::Standard(id) => write!(f, "{id:03X}"),
            CanId::Extended(id) => write!(f, "{id:08X}"),
        }
    }
}

/// What kind of frame this is; the variants are exclusive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FrameKind {
    /// A classic CAN data frame (0..=8 bytes).
    #[default]
    Classic,
    /// A CAN FD data frame (0..=64 bytes) with its bit-rate-switch and error-state flags.
    Fd {
        /// Bit rate switch.
        brs: bool,
        /// Error state indicator.
        esi: bool,
    },
    /// A remote transmission request; `len` is the requested length.
    Remote,
    /// A kernel error frame; the id holds the error class bits (`CAN_ERR_*`).
    Error,
}

/// One CAN frame: id, kind, length and payload.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    id: CanId,
    kind: FrameKind,
    len: u8,
    /// A classic frame's DLC when it is 9..=15 (the length is then 8), as cansend's `_<dlc>`.
    raw_dlc: Option<u8>,
    data: [u8; FD_MAX_LEN],
}

/// Why a frame could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// More bytes than the frame kind allows.
    TooLong {
        /// The given length.
        len: usize,
        /// The kind's maximum.
        max: usize,
    },
    /// A CAN FD length that is not one of 0..=8, 12, 16, 20, 24, 32, 48, 64.
    BadFdLength(usize),
    /// A raw DLC outside 9..=15, or on a frame that is not 8 bytes long.
    BadRawDlc(u8),
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrameError::TooLong { len, max } => {
                write!(f, "{len} data bytes, at most {max} fit this frame kind")
            }
            FrameError::BadFdLength(len) => {
                write!(f, "{len} bytes is not a can fd length (hint: 0..=8, 12, 16, 20, 24, 32, 48, 64)")
            }
            FrameError::BadRawDlc(dlc) => {
                write!(f, "raw dlc {dlc:X} needs an 8-byte classic frame and a value 9..=F")
            }
        }
    }
}

impl std::error::Error for FrameError {}

impl Frame {
    /// A classic data frame of up to 8 bytes.
    pub fn classic(id: CanId, payload: &[u8]) -> Result<Frame, FrameError> {
        Frame::build(id, FrameKind::Classic, payload, CLASSIC_MAX_LEN)
    }

    /// A CAN FD data frame; the length must be a valid FD length.
    pub fn fd(id: CanId, payload: &[u8], brs: bool, esi: bool) -> Result<Frame, FrameError> {
        if !FD_LENGTHS.contains(&(payload.len().min(255) as u8)) {
            return Err(FrameError::BadFdLength(payload.len()));
        }
        Frame::build(id, FrameKind::Fd { brs, esi }, payload, FD_MAX_LEN)
    }

    /// A remote request for `len` bytes.
    pub fn remote(id: CanId, len: u8) -> Result<Frame, FrameError> {
        if usize::from(len) > CLASSIC_MAX_LEN {
            return Err(FrameError::TooLong { len: len.into(), max: CLASSIC_MAX_LEN });
        }
        let mut frame = Frame::build(id, FrameKind::Remote, &[], CLASSIC_MAX_LEN)?;
        frame.len = len;
        Ok(frame)
    }

    /// A kernel error frame with the error class bits and its 8 detail bytes.
    pub fn error(class: u32, detail: &[u8]) -> Result<Frame, FrameError> {
        Frame::build(CanId::Extended(class & MAX_EXTENDED_ID), FrameKind::Error, detail, CLASSIC_MAX_LEN)
    }

    /// A data frame of whichever kind fits: classic up to 8 bytes, FD above.
    pub fn data_frame(id: CanId, payload: &[u8]) -> Result<Frame, FrameError> {
        if payload.len() <= CLASSIC_MAX_LEN {
            Frame::classic(id, payload)
        } else {
            Frame::fd(id, payload, false, false)
        }
    }

    fn build(id: CanId, kind: FrameKind, payload: &[u8], max: usize) -> Result<Frame, FrameError> {
        if payload.len() > max {
            return Err(FrameError::TooLong { len: payload.len(), max });
        }
        let mut data = [0u8; FD_MAX_LEN];
        data[..payload.len()].copy_from_slice(payload);
        Ok(Frame { id, kind, len: payload.len() as u8, raw_dlc: None, data })
    }

    /// Sets a classic 8-byte frame's raw DLC (9..=15), as cansend's `_<dlc>` suffix does.
    pub fn with_raw_dlc(mut self, dlc: u8) -> Result<Frame, FrameError> {
        if self.kind != FrameKind::Classic || self.len != 8 || !(9..=15).contains(&dlc) {
            return Err(FrameError::BadRawDlc(dlc));
        }
        self.raw_dlc = Some(dlc);
        Ok(self)
    }

    /// The identifier.
    pub fn id(&self) -> CanId {
        self.id
    }

    /// The frame kind.
    pub fn kind(&self) -> FrameKind {
        self.kind
    }

    /// The payload length in bytes (the requested length for a remote frame).
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// True when the frame carries no data bytes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The raw DLC of a classic frame when it was given as 9..=15.
    pub fn raw_dlc(&self) -> Option<u8> {
        self.raw_dlc
    }

    /// The payload bytes (empty for a remote frame).
    pub fn data(&self) -> &[u8] {
        match self.kind {
            FrameKind::Remote => &[],
            _ => &self.data[..self.len()],
        }
    }

    /// The whole 64-byte buffer, zero past the payload: what the codec reads from.
    pub fn padded(&self) -> &[u8; FD_MAX_LEN] {
        &self.data
    }

    /// The whole 64-byte buffer for in-place encoding; `len` stays as built.
    pub fn padded_mut(&mut self) -> &mut [u8; FD_MAX_LEN] {
        &mut self.data
    }

    /// True for a CAN FD frame.
    pub fn is_fd(&self) -> bool {
        matches!(self.kind, FrameKind::Fd { .. })
    }
}

impl fmt::Display for Frame {
    /// The frame in cansend / `candump -L` syntax, e.g. `123#DEADBEEF`, `1ABCDEF0##1A0`,
    /// `123#R4`, `20000004#0000000000000000`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.kind {
            FrameKind::Error => write!(f, "{:08X}#", self.id.raw() | 0x2000_0000)?,
            _ => write!(f, "{}#", self.id)?,
        }
        match self.kind {
            FrameKind::Remote => {
                return if self.len == 0 { write!(f, "R") } else { write!(f, "R{}", self.len) };
            }
            FrameKind::Fd { brs, esi } => write!(f, "#{:X}", u8::from(brs) | (u8::from(esi) << 1))?,
            FrameKind::Classic | FrameKind::Error => {}
        }
        for byte in self.data() {
            write!(f, "{byte:02X}")?;
        }
        if let Some(dlc) = self.raw_dlc {
            write!(f, "_{dlc:X}")?;
        }
        Ok(())
    }
}

impl fmt::Debug for Frame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Frame({self})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn displays_in_cansend_syntax() {
        let std = Frame::classic(CanId::Standard(0x123), &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap();
        assert_eq!(std.to_string(), "123#DEADBEEF");
        let ext = Frame::classic(CanId::Extended(0x1ABC_DEF0), &[0x00, 0xFF]).unwrap();
        assert_eq!(ext.to_string(), "1ABCDEF0#00FF");
        let fd = Frame::fd(CanId::Standard(0x7FF), &[0x11; 12], true, false).unwrap();
        assert_eq!(fd.to_string(), "7FF##1111111111111111111111111");
        assert_eq!(Frame::remote(CanId::Standard(5), 3).unwrap().to_string(), "005#R3");
        let raw = Frame::classic(CanId::Standard(1), &[0; 8]).unwrap().with_raw_dlc(0xB).unwrap();
        assert_eq!(raw.to_string(), "001#0000000000000000_B");
        let err = Frame::error(0x4, &[0, 4, 0, 0, 0, 0, 0, 0]).unwrap();
        assert_eq!(err.to_string(), "20000004#0004000000000000");
    }

    #[test]
    fn rejects_impossible_frames() {
        assert_eq!(CanId::standard(0x800), None);
        assert_eq!(CanId::extended(0x2000_0000), None);
        assert!(matches!(
            Frame::classic(CanId::Standard(1), &[0; 9]),
            Err(FrameError::TooLong { len: 9, max: 8 })
        ));
        assert_eq!(Frame::fd(CanId::Standard(1), &[0; 9], false, false), Err(FrameError::BadFdLength(9)));
        let short = Frame::classic(CanId::Standard(1), &[0; 4]).unwrap();
        assert_eq!(short.with_raw_dlc(9), Err(FrameError::BadRawDlc(9)));
    }
}
