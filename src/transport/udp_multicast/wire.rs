//! python-can's `udp_multicast` datagram: one CAN frame as a MessagePack map with the keyword
//! arguments of `can.Message` (`timestamp`, `arbitration_id`, `is_extended_id`,
//! `is_remote_frame`, `is_error_frame`, `channel`, `dlc`, `data`, `is_fd`, `bitrate_switch`,
//! `error_state_indicator`), as its `pack_message` writes and `unpack_message` reads them.
//!
//! Pure and allocation-free: [`encode`] writes into a caller's buffer, [`decode`] borrows the
//! datagram. The MessagePack markers and scalar reads come from the `rmp` crate; what it leaves
//! to its caller is walking a map and skipping values we do not read, done here with a depth
//! bound, so a hostile datagram cannot recurse without end. A frame is checked the way
//! `can.Message(check=True)` checks one, so what one side accepts the other does too.

use rmp::Marker;
use rmp::decode::{self, Bytes, RmpRead};

use crate::frame::{CanId, Frame, FrameKind};

/// The largest datagram [`encode`] writes, bytes (the eleven keys and a 64-byte payload).
pub const MAX_DATAGRAM: usize = 256;

/// How deep a value we skip may nest.
const MAX_DEPTH: usize = 16;

/// Why a datagram is not a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WireError {
    /// Not MessagePack, or cut off.
    Malformed,
    /// Not a map with string keys.
    NotAMap,
    /// A known key with a value of the wrong type.
    WrongType(&'static str),
    /// The fields do not make a frame `can.Message(check=True)` accepts.
    Invalid(&'static str),
}

impl std::fmt::Display for WireError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WireError::Malformed => f.write_str("not a messagepack value, or cut off"),
            WireError::NotAMap => f.write_str("not a messagepack map with string keys"),
            WireError::WrongType(key) => write!(f, "`{key}` has the wrong type"),
            WireError::Invalid(why) => f.write_str(why),
        }
    }
}

impl std::error::Error for WireError {}

/// One scalar of the map, or a container or extension that was skipped.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar<'a> {
    Nil,
    Bool(bool),
    Int(i128),
    Float(f64),
    Str(&'a str),
    Bin(&'a [u8]),
    Skipped,
}

/// The fields of a datagram, with `can.Message`'s defaults for the ones left out.
#[derive(Clone, Copy, Debug)]
struct Fields<'a> {
    arbitration_id: i128,
    is_extended_id: bool,
    is_remote_frame: bool,
    is_error_frame: bool,
    dlc: Option<i128>,
    data: &'a [u8],
    is_fd: bool,
    bitrate_switch: bool,
    error_state_indicator: bool,
}

impl Default for Fields<'_> {
    fn default() -> Self {
        Fields {
            arbitration_id: 0,
            is_extended_id: true,
            is_remote_frame: false,
            is_error_frame: false,
            dlc: None,
            data: &[],
            is_fd: false,
            bitrate_switch: false,
            error_state_indicator: false,
        }
    }
}

/// Writes `frame` as python-can packs a `can.Message`, with `timestamp_s` (seconds since the
/// Unix epoch); returns the datagram's length.
pub fn encode(frame: &Frame, timestamp_s: f64, out: &mut [u8; MAX_DATAGRAM]) -> usize {
    let mut cursor: &mut [u8] = out;
    let (remote, error, fd) = match frame.kind() {
        FrameKind::Classic => (false, false, None),
        FrameKind::Remote => (true, false, None),
        FrameKind::Error => (false, true, None),
        FrameKind::Fd { brs, esi } => (false, false, Some((brs, esi))),
    };
    let data: &[u8] = if remote { &[] } else { frame.data() };
    let (brs, esi) = fd.unwrap_or((false, false));
    let written = (|| -> Option<()> {
        let w = &mut cursor;
        rmp::encode::write_map_len(w, 11).ok()?;
        rmp::encode::write_str(w, "timestamp").ok()?;
        rmp::encode::write_f64(w, timestamp_s).ok()?;
        rmp::encode::write_str(w, "arbitration_id").ok()?;
        rmp::encode::write_uint(w, u64::from(frame.id().raw())).ok()?;
        rmp::encode::write_str(w, "is_extended_id").ok()?;
        rmp::encode::write_bool(w, frame.id().is_extended() || error).ok()?;
        rmp::encode::write_str(w, "is_remote_frame").ok()?;
        rmp::encode::write_bool(w, remote).ok()?;
        rmp::encode::write_str(w, "is_error_frame").ok()?;
        rmp::encode::write_bool(w, error).ok()?;
        rmp::encode::write_str(w, "channel").ok()?;
        rmp::encode::write_nil(w).ok()?;
        rmp::encode::write_str(w, "dlc").ok()?;
        rmp::encode::write_uint(w, frame.len() as u64).ok()?;
        rmp::encode::write_str(w, "data").ok()?;
        rmp::encode::write_bin(w, data).ok()?;
        rmp::encode::write_str(w, "is_fd").ok()?;
        rmp::encode::write_bool(w, fd.is_some()).ok()?;
        rmp::encode::write_str(w, "bitrate_switch").ok()?;
        rmp::encode::write_bool(w, brs).ok()?;
        rmp::encode::write_str(w, "error_state_indicator").ok()?;
        rmp::encode::write_bool(w, esi).ok()?;
        Some(())
    })();
    written.expect("a frame's datagram fits MAX_DATAGRAM");
    MAX_DATAGRAM - cursor.len()
}

/// Reads a datagram as python-can's `unpack_message(check=True)` does; unknown keys are
/// skipped, as python-can would refuse them only as keyword arguments it does not know.
pub fn decode(datagram: &[u8]) -> Result<Frame, WireError> {
    let mut input = Bytes::new(datagram);
    let entries = decode::read_map_len(&mut input).map_err(|_| WireError::NotAMap)?;
    let mut fields = Fields::default();
    for _ in 0..entries {
        let key = match scalar(&mut input, 0)? {
            Scalar::Str(key) => key,
            _ => return Err(WireError::NotAMap),
        };
        let value = scalar(&mut input, 0)?;
        fields.set(key, value)?;
    }
    if !input.remaining_slice().is_empty() {
        return Err(WireError::Malformed);
    }
    fields.frame()
}

impl<'a> Fields<'a> {
    fn set(&mut self, key: &str, value: Scalar<'a>) -> Result<(), WireError> {
        let flag = |name: &'static str| match value {
            Scalar::Bool(flag) => Ok(flag),
            _ => Err(WireError::WrongType(name)),
        };
        match key {
            "arbitration_id" => self.arbitration_id = int(value, "arbitration_id")?,
            "is_extended_id" => self.is_extended_id = flag("is_extended_id")?,
            "is_remote_frame" => self.is_remote_frame = flag("is_remote_frame")?,
            "is_error_frame" => self.is_error_frame = flag("is_error_frame")?,
            "is_fd" => self.is_fd = flag("is_fd")?,
            "bitrate_switch" => self.bitrate_switch = flag("bitrate_switch")?,
            "error_state_indicator" => self.error_state_indicator = flag("error_state_indicator")?,
            "dlc" => self.dlc = (value != Scalar::Nil).then(|| int(value, "dlc")).transpose()?,
            "data" => {
                self.data = match value {
                    Scalar::Bin(data) => data,
                    Scalar::Nil => &[],
                    _ => return Err(WireError::WrongType("data")),
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// The frame, checked as `can.Message._check` checks it.
    fn frame(&self) -> Result<Frame, WireError> {
        let dlc = self.dlc.unwrap_or(self.data.len() as i128);
        if self.is_remote_frame && (self.is_error_frame || self.is_fd) {
            return Err(WireError::Invalid("a remote frame cannot be an error frame or a can fd frame"));
        }
        if !self.is_fd && (self.bitrate_switch || self.error_state_indicator) {
            return Err(WireError::Invalid("bitrate_switch and error_state_indicator need is_fd"));
        }
        let max = if self.is_fd { 64 } else { 8 };
        if !(0..=max).contains(&dlc) {
            return Err(WireError::Invalid("the dlc is out of range for the frame kind"));
        }
        if self.is_remote_frame && !self.data.is_empty() {
            return Err(WireError::Invalid("a remote frame carries no data"));
        }
        if !self.is_remote_frame && dlc != self.data.len() as i128 {
            return Err(WireError::Invalid("the dlc and the length of the data differ"));
        }
        let raw =
            u32::try_from(self.arbitration_id).map_err(|_| WireError::Invalid("the id is out of range"))?;
        let id = if self.is_extended_id || self.is_error_frame {
            CanId::extended(raw)
        } else {
            CanId::standard(raw)
        }
        .ok_or(WireError::Invalid("the id is out of range"))?;
        let built = if self.is_error_frame {
            Frame::error(id.raw(), self.data)
        } else if self.is_remote_frame {
            Frame::remote(id, dlc as u8)
        } else if self.is_fd {
            Frame::fd(id, self.data, self.bitrate_switch, self.error_state_indicator)
        } else {
            Frame::classic(id, self.data)
        };
        built.map_err(|_| WireError::Invalid("the data does not fit the frame kind"))
    }
}

fn int(value: Scalar<'_>, key: &'static str) -> Result<i128, WireError> {
    match value {
        Scalar::Int(value) => Ok(value),
        _ => Err(WireError::WrongType(key)),
    }
}

/// Reads one value: a scalar, or a container or extension skipped whole.
fn scalar<'a>(input: &mut Bytes<'a>, depth: usize) -> Result<Scalar<'a>, WireError> {
    let &first = input.remaining_slice().first().ok_or(WireError::Malformed)?;
    Ok(match Marker::from_u8(first) {
        Marker::Null => {
            input.read_u8().map_err(malformed)?;
            Scalar::Nil
        }
        Marker::True | Marker::False => Scalar::Bool(decode::read_bool(input).map_err(malformed)?),
        Marker::FixPos(_) | Marker::U8 | Marker::U16 | Marker::U32 | Marker::U64 => {
            Scalar::Int(i128::from(decode::read_int::<u64, _>(input).map_err(malformed)?))
        }
        Marker::FixNeg(_) | Marker::I8 | Marker::I16 | Marker::I32 | Marker::I64 => {
            Scalar::Int(i128::from(decode::read_int::<i64, _>(input).map_err(malformed)?))
        }
        Marker::F32 => Scalar::Float(f64::from(decode::read_f32(input).map_err(malformed)?)),
        Marker::F64 => Scalar::Float(decode::read_f64(input).map_err(malformed)?),
        Marker::FixStr(_) | Marker::Str8 | Marker::Str16 | Marker::Str32 => {
            let len = decode::read_str_len(input).map_err(malformed)? as usize;
            let bytes = take(input, len)?;
            Scalar::Str(std::str::from_utf8(bytes).map_err(|_| WireError::Malformed)?)
        }
        Marker::Bin8 | Marker::Bin16 | Marker::Bin32 => {
            let len = decode::read_bin_len(input).map_err(malformed)? as usize;
            Scalar::Bin(take(input, len)?)
        }
        Marker::FixArray(_) | Marker::Array16 | Marker::Array32 => {
            let len = decode::read_array_len(input).map_err(malformed)?;
            skip_values(input, u64::from(len), depth)?
        }
        Marker::FixMap(_) | Marker::Map16 | Marker::Map32 => {
            let len = decode::read_map_len(input).map_err(malformed)?;
            skip_values(input, 2 * u64::from(len), depth)?
        }
        Marker::FixExt1
        | Marker::FixExt2
        | Marker::FixExt4
        | Marker::FixExt8
        | Marker::FixExt16
        | Marker::Ext8
        | Marker::Ext16
        | Marker::Ext32 => {
            let meta = decode::read_ext_meta(input).map_err(malformed)?;
            take(input, meta.size as usize)?;
            Scalar::Skipped
        }
        Marker::Reserved => return Err(WireError::Malformed),
    })
}

fn malformed<E>(_: E) -> WireError {
    WireError::Malformed
}

fn skip_values<'a>(input: &mut Bytes<'a>, count: u64, depth: usize) -> Result<Scalar<'a>, WireError> {
    if depth >= MAX_DEPTH || count > input.remaining_slice().len() as u64 {
        return Err(WireError::Malformed);
    }
    for _ in 0..count {
        scalar(input, depth + 1)?;
    }
    Ok(Scalar::Skipped)
}

fn take<'a>(input: &mut Bytes<'a>, len: usize) -> Result<&'a [u8], WireError> {
    let rest = input.remaining_slice();
    if rest.len() < len {
        return Err(WireError::Malformed);
    }
    let (taken, after) = rest.split_at(len);
    *input = Bytes::new(after);
    Ok(taken)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(raw: u32) -> CanId {
        CanId::standard(raw).unwrap()
    }

    fn round_trip(frame: Frame) {
        let mut out = [0u8; MAX_DATAGRAM];
        let len = encode(&frame, 1.5, &mut out);
        assert_eq!(decode(&out[..len]), Ok(frame));
    }

    #[test]
    fn every_frame_kind_round_trips() {
        round_trip(Frame::classic(id(0x123), &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap());
        round_trip(Frame::classic(CanId::extended(0x1ABC_DEF0).unwrap(), &[]).unwrap());
        round_trip(Frame::remote(id(0x7FF), 4).unwrap());
        round_trip(Frame::fd(id(0x10), &[7; 64], true, false).unwrap());
        round_trip(Frame::fd(id(0x10), &[1; 12], false, true).unwrap());
        round_trip(Frame::error(0x04, &[0, 0x20, 0, 0, 0, 0, 0, 0]).unwrap());
    }

    /// The bytes python-can 4.6.1's `pack_message` writes (hex) for
    /// `can.Message(timestamp=1.5, arbitration_id=0x123, is_extended_id=False, data=[1, 2])`.
    const PYTHON_CAN_CLASSIC: &str = concat!(
        "8ba974696d657374616d70cb3ff8000000000000ae6172626974726174696f6e5f6964cd0123ae69735f657874656e64",
        "65645f6964c2af69735f72656d6f74655f6672616d65c2ae69735f6572726f725f6672616d65c2a76368616e6e656cc0",
        "a3646c6302a464617461c4020102a569735f6664c2ae626974726174655f737769746368c2b56572726f725f73746174",
        "655f696e64696361746f72c2",
    );

    #[test]
    fn python_cans_bytes_decode_and_ours_are_the_same_bytes() {
        let python: Vec<u8> = (0..PYTHON_CAN_CLASSIC.len())
            .step_by(2)
            .map(|at| u8::from_str_radix(&PYTHON_CAN_CLASSIC[at..at + 2], 16).unwrap())
            .collect();
        let frame = Frame::classic(id(0x123), &[1, 2]).unwrap();
        assert_eq!(decode(&python), Ok(frame));
        let mut out = [0u8; MAX_DATAGRAM];
        let len = encode(&frame, 1.5, &mut out);
        assert_eq!(&out[..len], python.as_slice());
    }

    #[test]
    fn what_can_message_check_refuses_is_refused() {
        let mut out = [0u8; MAX_DATAGRAM];
        let len = encode(&Frame::classic(id(1), &[1, 2]).unwrap(), 0.0, &mut out);
        assert_eq!(decode(&out[..len - 1]), Err(WireError::Malformed));
        assert_eq!(decode(&[0x93, 1, 2, 3]), Err(WireError::NotAMap));
        assert_eq!(decode(&[0x81, 0xa3, b'd', b'l', b'c', 0xa1, b'x']), Err(WireError::WrongType("dlc")));
        let nine = [0x82, 0xa3, b'd', b'l', b'c', 9, 0xa4, b'd', b'a', b't', b'a', 0xc4, 0];
        assert!(matches!(decode(&nine), Err(WireError::Invalid(_))));
        let deep: Vec<u8> =
            std::iter::once(0x81).chain([0xa1, b'x']).chain([0x91; 64]).chain([0xc0]).collect();
        assert_eq!(decode(&deep), Err(WireError::Malformed));
        let huge = [0x81, 0xa1, b'x', 0xdd, 0xff, 0xff, 0xff, 0xff];
        assert_eq!(decode(&huge), Err(WireError::Malformed));
    }

    #[test]
    fn keys_python_can_leaves_out_take_can_messages_defaults() {
        let bare = [
            0x82, 0xae, b'a', b'r', b'b', b'i', b't', b'r', b'a', b't', b'i', b'o', b'n', b'_', b'i', b'd',
            0x05, 0xa4, b'd', b'a', b't', b'a', 0xc4, 1, 9,
        ];
        assert_eq!(decode(&bare), Ok(Frame::classic(CanId::extended(5).unwrap(), &[9]).unwrap()));
    }
}
