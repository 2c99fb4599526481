//! The can-utils text formats: cansend's compact frame syntax and every `candump` output style.
//!
//! Hand-written because no maintained crate reads them all: socketcan's `dump` reader wants
//! exactly six fraction digits and single spaces, cantools drops error frames. This reader takes
//! `candump -l`/`-L` lines (6 or 9 fraction digits, padded interface names, ` R`/` T` direction),
//! plain `candump` and `candump -ta/-td/-tz/-tA` columns, and bare cansend frames, and reports a
//! bad line with the reason instead of guessing.

use std::fmt;

use crate::frame::{CanId, Frame, FrameError, MAX_EXTENDED_ID};

/// The CAN_ERR_FLAG bit that marks an error frame in an 8-digit id.
const ERROR_FLAG: u32 = 0x2000_0000;

/// A `(seconds.fraction)` timestamp as candump prints it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Timestamp {
    /// Whole seconds.
    pub secs: u64,
    /// Nanoseconds within the second.
    pub nanos: u32,
}

impl Timestamp {
    /// The timestamp in seconds as a float, for display and plotting.
    pub fn as_secs_f64(self) -> f64 {
        self.secs as f64 + f64::from(self.nanos) * 1e-9
    }
}

/// Which way a frame went, from candump's `-x` flag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Received by the interface.
    Rx,
    /// Sent through the interface.
    Tx,
}

/// One parsed line of candump output or one bare cansend frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogRecord<'a> {
    /// The timestamp, when the line had one in seconds form.
    pub timestamp: Option<Timestamp>,
    /// The interface name, when the line had one.
    pub iface: Option<&'a str>,
    /// The frame.
    pub frame: Frame,
    /// The direction, when the line carried `-x` information.
    pub direction: Option<Direction>,
}

/// Why a frame text could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TextError {
    /// What is wrong, lowercase.
    pub reason: String,
    /// The offending text.
    pub text: String,
}

impl fmt::Display for TextError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot read frame '{}': {}", self.text, self.reason)
    }
}

impl std::error::Error for TextError {}

fn text_error(text: &str, reason: impl Into<String>) -> TextError {
    TextError { reason: reason.into(), text: text.to_owned() }
}

/// Reads a frame in cansend syntax: `123#DEADBEEF`, `123#DE.AD.BE.EF`, `1ABCDEF0#00FF`
/// (eight hex digits make an extended id), `123#R`, `123#R4`, `123#1122334455667788_B`
/// (raw DLC), `123##1DEADBEEF` (CAN FD with its flags nibble), `20000004#...` (error frame).
pub fn parse_compact(text: &str) -> Result<Frame, TextError> {
    match classic_data_frame(text.as_bytes()) {
        Some(frame) => Ok(frame),
        None => parse_compact_any(text),
    }
}

/// The common case of [`parse_compact`] in one pass over the bytes: a classic data frame with a
/// 3- or 8-digit id (no error flag) and up to 8 undotted byte pairs, as candump writes it and
/// bus.log holds it. Anything else, valid or not, gives `None` and goes to the general reader.
fn classic_data_frame(text: &[u8]) -> Option<Frame> {
    let hash = match text {
        [_, _, _, b'#', ..] => 3,
        [_, _, _, _, _, _, _, _, b'#', ..] => 8,
        _ => return None,
    };
    let raw_id =
        text[..hash].iter().try_fold(0u32, |id, &digit| Some(id << 4 | u32::from(nibble(digit)?)))?;
    let data = &text[hash + 1..];
    if !data.len().is_multiple_of(2) || data.len() > 16 {
        return None;
    }
    let mut payload = [0u8; 8];
    for (byte, pair) in payload.iter_mut().zip(data.chunks_exact(2)) {
        *byte = nibble(pair[0])? << 4 | nibble(pair[1])?;
    }
    let id = match hash {
        3 => CanId::standard(raw_id)?,
        _ if raw_id & ERROR_FLAG != 0 => return None,
        _ => CanId::extended(raw_id)?,
    };
    Frame::classic(id, &payload[..data.len() / 2]).ok()
}

fn nibble(digit: u8) -> Option<u8> {
    match digit {
        b'0'..=b'9' => Some(digit - b'0'),
        b'a'..=b'f' => Some(digit - b'a' + 10),
        b'A'..=b'F' => Some(digit - b'A' + 10),
        _ => None,
    }
}

/// Every form of cansend's syntax, with the reason when the text is none of them.
fn parse_compact_any(text: &str) -> Result<Frame, TextError> {
    let (id_text, body) = text
        .split_once('#')
        .ok_or_else(|| text_error(text, "no '#' between id and data (hint: 123#DEADBEEF)"))?;
    let raw_id = parse_hex_u32(id_text)
        .ok_or_else(|| text_error(text, format!("id '{id_text}' is not hexadecimal")))?;
    match id_text.len() {
        3 => parse_body(text, CanId::standard(raw_id), body),
        8 if raw_id & ERROR_FLAG != 0 => parse_error_body(text, raw_id, body),
        8 => parse_body(text, CanId::extended(raw_id), body),
        n => Err(text_error(
            text,
            format!("id has {n} hex digits (hint: 3 for a standard id, 8 for an extended id)"),
        )),
    }
}

fn parse_body(text: &str, id: Option<CanId>, body: &str) -> Result<Frame, TextError> {
    let id = id.ok_or_else(|| text_error(text, "id above 0x7FF in 3 digits"))?;
    if let Some(fd_body) = body.strip_prefix('#') {
        parse_fd(text, id, fd_body)
    } else if let Some(len) = body.strip_prefix('R').or_else(|| body.strip_prefix('r')) {
        parse_remote(text, id, len)
    } else {
        parse_classic(text, id, body)
    }
}

fn parse_fd(text: &str, id: CanId, body: &str) -> Result<Frame, TextError> {
    let mut chars = body.chars();
    let flags = chars
        .next()
        .and_then(|c| c.to_digit(16))
        .ok_or_else(|| text_error(text, "can fd frame needs a flags nibble after '##'"))?;
    let mut bytes = [0u8; 64];
    let len = parse_hex_bytes(text, chars.as_str(), &mut bytes)?;
    Frame::fd(id, &bytes[..len], flags & 1 != 0, flags & 2 != 0).map_err(|e| frame_error(text, e))
}

fn parse_remote(text: &str, id: CanId, len: &str) -> Result<Frame, TextError> {
    let len = match len {
        "" => 0,
        digit => u8::from_str_radix(digit, 16)
            .ok()
            .filter(|_| digit.len() == 1)
            .ok_or_else(|| text_error(text, format!("remote length '{digit}' is not 0..8")))?,
    };
    Frame::remote(id, len).map_err(|e| frame_error(text, e))
}

fn parse_classic(text: &str, id: CanId, body: &str) -> Result<Frame, TextError> {
    let (data, raw_dlc) = match body.split_once('_') {
        Some((data, dlc)) => (data, Some(dlc)),
        None => (body, None),
    };
    let mut bytes = [0u8; 64];
    let len = parse_hex_bytes(text, data, &mut bytes)?;
    let frame = Frame::classic(id, &bytes[..len]).map_err(|e| frame_error(text, e))?;
    match raw_dlc {
        None => Ok(frame),
        Some(dlc) => {
            let dlc = u8::from_str_radix(dlc, 16)
                .map_err(|_| text_error(text, format!("raw dlc '{dlc}' is not a hex digit")))?;
            frame.with_raw_dlc(dlc).map_err(|e| frame_error(text, e))
        }
    }
}

fn parse_error_body(text: &str, raw_id: u32, body: &str) -> Result<Frame, TextError> {
    let mut bytes = [0u8; 64];
    let len = parse_hex_bytes(text, body, &mut bytes)?;
    Frame::error(raw_id & MAX_EXTENDED_ID, &bytes[..len]).map_err(|e| frame_error(text, e))
}

fn frame_error(text: &str, error: FrameError) -> TextError {
    text_error(text, error.to_string())
}

/// Reads hex byte pairs, optionally separated by '.', into `out`; returns the count.
fn parse_hex_bytes(text: &str, hex: &str, out: &mut [u8; 64]) -> Result<usize, TextError> {
    let mut len = 0;
    let mut pending: Option<u8> = None;
    for c in hex.chars() {
        if c == '.' && pending.is_none() {
            continue;
        }
        let nibble =
            c.to_digit(16).ok_or_else(|| text_error(text, format!("'{c}' is not a hex digit in the data")))?
                as u8;
        match pending.take() {
            None => pending = Some(nibble),
            Some(high) => {
                if len == out.len() {
                    return Err(text_error(text, "more than 64 data bytes"));
                }
                out[len] = (high << 4) | nibble;
                len += 1;
            }
        }
    }
    if pending.is_some() {
        return Err(text_error(text, "odd number of hex digits in the data"));
    }
    Ok(len)
}

fn parse_hex_u32(text: &str) -> Option<u32> {
    if text.is_empty() || text.len() > 8 || !text.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    u32::from_str_radix(text, 16).ok()
}

/// The frame lines of a log with their 0-based line index; each unreadable line goes to
/// `skipped` with its 1-based number and its error, and is left out (blank lines too).
pub fn readable_lines<'a>(
    text: &'a str,
    mut skipped: impl FnMut(usize, TextError) + 'a,
) -> impl Iterator<Item = (usize, LogRecord<'a>)> + 'a {
    text.lines().enumerate().filter_map(move |(index, line)| match parse_line(line) {
        Ok(record) => record.map(|r| (index, r)),
        Err(error) => {
            skipped(index + 1, error);
            None
        }
    })
}

/// Reads one line of candump output in any of its styles, or a bare cansend frame.
/// Blank lines give `Ok(None)`.
pub fn parse_line(line: &str) -> Result<Option<LogRecord<'_>>, TextError> {
    if let Some(record) = log_line(line) {
        return Ok(Some(record));
    }
    let trimmed = line.trim();
    if trimmed.is_empty() {
        return Ok(None);
    }
    let (timestamp, rest) = split_timestamp(trimmed)?;
    let mut few = [""; 16];
    let mut count = 0;
    for token in rest.split_whitespace() {
        if let Some(slot) = few.get_mut(count) {
            *slot = token;
        }
        count += 1;
    }
    let many: Vec<&str>;
    let tokens = if count <= few.len() {
        &few[..count]
    } else {
        many = rest.split_whitespace().collect();
        &many[..]
    };
    let record = match tokens {
        [frame] => compact_record(timestamp, None, frame, None)?,
        [iface, frame, tail @ ..] if frame.contains('#') => {
            compact_record(timestamp, Some(iface), frame, direction_suffix(trimmed, tail)?)?
        }
        [iface, columns @ ..] => columns_record(trimmed, timestamp, iface, columns)?,
        [] => return Err(text_error(trimmed, "a timestamp with no frame")),
    };
    Ok(Some(record))
}

/// The common case read in one pass: `(SECONDS.MICROS) IFACE FRAME`, as `candump -L` and
/// `candump -l` write it (a six- or nine-digit fraction, single spaces, nothing after the
/// frame). Anything else is left to the general reader.
fn log_line(line: &str) -> Option<LogRecord<'_>> {
    let bytes = line.as_bytes();
    let (secs, after_secs) = decimal(bytes, 1, 19)?;
    let (fraction, after_fraction) = decimal(bytes, after_secs + 1, 9)?;
    let nanos = match after_fraction - after_secs - 1 {
        6 => fraction * 1000,
        9 => fraction,
        _ => return None,
    };
    let opened = bytes[0] == b'(' && bytes[after_secs] == b'.';
    if !opened || bytes.get(after_fraction..after_fraction + 2) != Some(b") ") {
        return None;
    }
    let iface_at = after_fraction + 2;
    let iface_len = bytes[iface_at..].iter().position(|&b| b == b' ').filter(|&len| len > 0)?;
    let frame = &line[iface_at + iface_len + 1..];
    let frame = frame.strip_suffix('\r').unwrap_or(frame);
    let frame = match classic_data_frame(frame.as_bytes()) {
        Some(frame) => frame,
        None if frame.is_empty() || frame.bytes().any(|b| b == b' ' || b == b'\t') => return None,
        None => parse_compact_any(frame).ok()?,
    };
    let timestamp = Timestamp { secs, nanos: u32::try_from(nanos).ok()? };
    let iface = &line[iface_at..iface_at + iface_len];
    Some(LogRecord { timestamp: Some(timestamp), iface: Some(iface), frame, direction: None })
}

/// The value of the 1 to `most` decimal digits of `bytes` from `from`, and where they end.
fn decimal(bytes: &[u8], from: usize, most: usize) -> Option<(u64, usize)> {
    let mut value = 0u64;
    let mut end = from;
    while let Some(digit) = bytes.get(end).map(|b| b.wrapping_sub(b'0')).filter(|d| *d < 10) {
        if end - from == most {
            return None;
        }
        value = value * 10 + u64::from(digit);
        end += 1;
    }
    (end > from).then_some((value, end))
}

fn compact_record<'a>(
    timestamp: Option<Timestamp>,
    iface: Option<&'a str>,
    frame: &str,
    direction: Option<Direction>,
) -> Result<LogRecord<'a>, TextError> {
    Ok(LogRecord { timestamp, iface, frame: parse_compact(frame)?, direction })
}

fn direction_suffix(line: &str, tail: &[&str]) -> Result<Option<Direction>, TextError> {
    match tail {
        [] => Ok(None),
        ["R"] => Ok(Some(Direction::Rx)),
        ["T"] => Ok(Some(Direction::Tx)),
        _ => Err(text_error(line, "unexpected text after the frame (hint: only ' R' or ' T')")),
    }
}

/// Splits a leading `(...)` timestamp off. `(1609779922.655421)`, `(000.000123)` and
/// `(2026-12-13 05:18:42.123456)` are accepted; only the seconds forms give a value.
fn split_timestamp(line: &str) -> Result<(Option<Timestamp>, &str), TextError> {
    let Some(inner) = line.strip_prefix('(') else {
        return Ok((None, line));
    };
    let (stamp, rest) =
        inner.split_once(')').ok_or_else(|| text_error(line, "timestamp has no closing ')'"))?;
    if is_date(stamp) {
        return Ok((None, rest));
    }
    Ok((Some(parse_seconds(line, stamp)?), rest))
}

/// candump `-t A`'s date form, `2026-12-13 05:18:42.123456`: digits where a date and a time have
/// them (a `(-5)` or a `(1:2)` is neither form, and is an error, not a line without a time).
fn is_date(stamp: &str) -> bool {
    let bytes = stamp.as_bytes();
    let shape = b"dddd-dd-dd dd:dd:dd";
    bytes.len() > shape.len()
        && bytes[shape.len()] == b'.'
        && shape
            .iter()
            .zip(bytes)
            .all(|(want, got)| if *want == b'd' { got.is_ascii_digit() } else { got == want })
        && bytes[shape.len() + 1..].iter().all(u8::is_ascii_digit)
}

fn parse_seconds(line: &str, stamp: &str) -> Result<Timestamp, TextError> {
    let bad = || text_error(line, format!("timestamp '{stamp}' is not seconds.fraction"));
    let (secs, frac) = stamp.split_once('.').ok_or_else(bad)?;
    let secs: u64 = secs.parse().map_err(|_| bad())?;
    if frac.is_empty() || frac.len() > 9 || !frac.bytes().all(|b| b.is_ascii_digit()) {
        return Err(text_error(
            line,
            format!("timestamp fraction '{frac}' must have 1 to 9 digits (candump writes 6 or 9)"),
        ));
    }
    let nanos = frac.parse::<u32>().map_err(|_| bad())? * 10u32.pow(9 - frac.len() as u32);
    Ok(Timestamp { secs, nanos })
}

/// Plain candump columns: `vcan0  123   [4]  DE AD BE EF`, with `-x` direction columns
/// (`RX - -`), `remote request`, and trailing ASCII or `ERRORFRAME` text ignored.
fn columns_record<'a>(
    line: &str,
    timestamp: Option<Timestamp>,
    iface: &'a str,
    columns: &[&str],
) -> Result<LogRecord<'a>, TextError> {
    let (direction, columns) = match columns {
        ["RX", _, _, rest @ ..] => (Some(Direction::Rx), rest),
        ["TX", _, _, rest @ ..] => (Some(Direction::Tx), rest),
        _ => (None, columns),
    };
    let [id_text, len_text, bytes @ ..] = columns else {
        return Err(text_error(line, "not a candump line (hint: vcan0  123   [4]  DE AD BE EF)"));
    };
    let raw_id = parse_hex_u32(id_text)
        .ok_or_else(|| text_error(line, format!("id '{id_text}' is not hexadecimal")))?;
    let len: usize = len_text
        .strip_prefix('[')
        .and_then(|l| l.strip_suffix(']'))
        .and_then(|l| l.parse().ok())
        .ok_or_else(|| text_error(line, format!("length '{len_text}' is not [n]")))?;
    let fd = len_text.len() == 4 || len > 8;
    let frame = columns_frame(line, id_text, raw_id, len, fd, bytes)?;
    Ok(LogRecord { timestamp, iface: Some(iface), frame, direction })
}

fn columns_frame(
    line: &str,
    id_text: &str,
    raw_id: u32,
    len: usize,
    fd: bool,
    bytes: &[&str],
) -> Result<Frame, TextError> {
    let id = match id_text.len() {
        3 => Some(CanId::standard(raw_id).ok_or_else(|| text_error(line, "id above 0x7FF in 3 digits"))?),
        8 if raw_id & ERROR_FLAG == 0 => CanId::extended(raw_id),
        8 => None,
        _ => {
            return Err(text_error(line, format!("id '{id_text}' needs 3 or 8 hex digits")));
        }
    };
    if bytes.first() == Some(&"remote") {
        let id = id.ok_or_else(|| text_error(line, "remote error frame"))?;
        return Frame::remote(id, len as u8).map_err(|e| frame_error(line, e));
    }
    if bytes.len() < len {
        return Err(text_error(line, format!("[{len}] announced but {} bytes follow", bytes.len())));
    }
    let mut data = [0u8; 64];
    for (slot, byte) in data.iter_mut().zip(&bytes[..len.min(64)]) {
        *slot = u8::from_str_radix(byte, 16)
            .ok()
            .filter(|_| byte.len() == 2)
            .ok_or_else(|| text_error(line, format!("'{byte}' is not a data byte")))?;
    }
    let payload = &data[..len.min(64)];
    let built = match id {
        None => Frame::error(raw_id & MAX_EXTENDED_ID, payload),
        Some(id) if fd => Frame::fd(id, payload, false, false),
        Some(id) => Frame::classic(id, payload),
    };
    built.map_err(|e| frame_error(line, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn the_one_pass_reader_agrees_with_the_general_one(text in "[0-9A-Fa-fRr#._ g]{0,22}") {
            if let Some(fast) = classic_data_frame(text.as_bytes()) {
                prop_assert_eq!(Ok(fast), parse_compact_any(&text));
            }
        }

        #[test]
        fn the_one_pass_reader_takes_every_plain_classic_frame(
            id in "[0-7][0-9A-Fa-f]{2}|[01][0-9A-Fa-f]{7}",
            data in "([0-9A-Fa-f]{2}){0,8}",
        ) {
            let text = format!("{id}#{data}");
            let fast = classic_data_frame(text.as_bytes());
            prop_assert!(fast.is_some(), "{text}");
            prop_assert_eq!(Ok(fast.unwrap()), parse_compact_any(&text));
        }
    }

    fn frame(line: &str) -> Frame {
        parse_line(line).unwrap().unwrap().frame
    }

    #[test]
    fn reads_cansend_syntax() {
        assert_eq!(frame("123#DEADBEEF").data(), &[0xDE, 0xAD, 0xBE, 0xEF]);
        assert_eq!(frame("123#DE.AD.BE.EF").data(), &[0xDE, 0xAD, 0xBE, 0xEF]);
        assert_eq!(frame("1ABCDEF0#00FF").id(), CanId::Extended(0x1ABC_DEF0));
        assert_eq!(frame("00000123#").id(), CanId::Extended(0x123));
        assert_eq!(frame("123#R").kind(), crate::frame::FrameKind::Remote);
        assert_eq!(frame("123#R3").len(), 3);
        assert_eq!(frame("123#1122334455667788_B").raw_dlc(), Some(0xB));
        let fd = frame("123##311223344556677889900AABB");
        assert_eq!(fd.kind(), crate::frame::FrameKind::Fd { brs: true, esi: true });
        assert_eq!(fd.len(), 12);
        assert_eq!(frame("20000004#0004000000000000").kind(), crate::frame::FrameKind::Error);
    }

    #[test]
    fn reads_every_candump_style() {
        let log = parse_line("(1609779922.655421) vcan0 00000343#B204B9049C049C04").unwrap().unwrap();
        assert_eq!(log.timestamp, Some(Timestamp { secs: 1_609_779_922, nanos: 655_421_000 }));
        assert_eq!(log.iface, Some("vcan0"));
        let nine = parse_line("(1609779922.655421123)  can1 123#00 T").unwrap().unwrap();
        assert_eq!(nine.timestamp.unwrap().nanos, 655_421_123);
        assert_eq!(nine.direction, Some(Direction::Tx));
        let plain = parse_line("  vcan0  123   [4]  DE AD BE EF").unwrap().unwrap();
        assert_eq!(plain.frame.to_string(), "123#DEADBEEF");
        let ta = parse_line(" (1700000000.000001)  vcan0  1ABCDEF0   [2]  00 FF  '..'").unwrap();
        assert_eq!(ta.unwrap().frame.to_string(), "1ABCDEF0#00FF");
        let date = parse_line("(2026-12-13 05:18:42.123456)  vcan0  123   [1]  01").unwrap().unwrap();
        assert_eq!((date.timestamp, date.frame.len()), (None, 1));
        for odd in ["(-5) can0 123#01", "(1:2) can0 123#01", "(2026-12-13) can0 123#01"] {
            let error = parse_line(odd).unwrap_err().to_string();
            assert!(
                error.contains("is not seconds.fraction"),
                "{odd}: a time that is neither form is an error: {error}"
            );
        }
        let fd = parse_line("  vcan0  123  [12]  00 01 02 03 04 05 06 07 08 09 0A 0B").unwrap();
        assert!(fd.unwrap().frame.is_fd());
        let rtr = parse_line("  vcan0  123   [4]  remote request").unwrap().unwrap();
        assert_eq!(rtr.frame.to_string(), "123#R4");
        let x = parse_line("  vcan0  RX - -  123   [1]  07").unwrap().unwrap();
        assert_eq!(x.direction, Some(Direction::Rx));
        let err = parse_line("  vcan0  20000040   [8]  00 00 00 00 00 00 00 00   ERRORFRAME");
        assert_eq!(err.unwrap().unwrap().frame.kind(), crate::frame::FrameKind::Error);
        assert_eq!(parse_line("   ").unwrap(), None);
    }

    #[test]
    fn explains_bad_text() {
        let cases = [
            ("123DEADBEEF", "no '#'"),
            ("12345#00", "5 hex digits"),
            ("800#00", "above 0x7ff"),
            ("123#0", "odd number"),
            ("123#001122334455667788", "at most 8"),
            ("123##1001122334455667788", "not a can fd length"),
            ("(12.3.4) vcan0 123#00", "fraction"),
            ("vcan0 123 [4] 00", "announced"),
            ("vcan0 123#00 X", "only ' r' or ' t'"),
        ];
        for (text, expected) in cases {
            let error = parse_line(text).unwrap_err().to_string().to_lowercase();
            assert!(error.contains(expected), "{text}: {error}");
        }
    }
}
