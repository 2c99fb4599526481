//! Printing decoded frames, shared by `map decode` and `bus dump`: each signal's raw and
//! physical value and, for mapped signals, the role it feeds in engineering units; as a frame
//! line with a line per signal, one line per frame (`--single-line`), or one JSON object per
//! frame (`--json`). Numbers print in shortest round-trip form (Rust's `{}` for f64: read back,
//! they are the same f64), and everything is written straight into the (buffered) output: no
//! string is made per signal.

use std::io::Write;

use anyhow::{Result, bail};

use hilbridge::candump::LogRecord;
use hilbridge::codec::ValueType;
use hilbridge::frame::{Frame, FrameKind};
use hilbridge::profile::{Channel, ChannelMap, Direction, Lookup, Signal};
use hilbridge::transport::ErrorReport;

/// How decoded frames are printed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum Style {
    /// The frame, then a line per signal.
    #[default]
    Lines,
    /// One line per frame: `message(signal: value unit, ...)`, a mapped signal in its role's
    /// engineering units.
    SingleLine,
    /// One line per frame with every signal's physical value, exactly as cantools prints it.
    SingleLinePhysical,
    /// One JSON object per frame.
    Json,
}

/// Counts of what a decode run saw, printed at the end of a stream.
#[derive(Default)]
pub(super) struct DecodeTally {
    pub(super) decoded: usize,
    pub(super) unknown: usize,
    pub(super) malformed: usize,
    pub(super) unreadable: usize,
}

impl DecodeTally {
    /// The one-line summary printed at the end of a stream.
    pub(super) fn summary(&self) -> String {
        format!(
            "{} decoded, {} unknown id, {} not fitting the map, {} unreadable line(s)",
            self.decoded, self.unknown, self.malformed, self.unreadable
        )
    }
}

/// What the map makes of a frame.
enum Reading {
    /// No map given.
    Raw,
    /// An error frame.
    Error(ErrorReport),
    /// Not in the map.
    Unknown,
    /// A remote request for a message.
    Remote(usize),
    /// A message whose length does not fit its dlc.
    Misfit(usize),
    /// A message, decoded.
    Message(usize),
}

fn read_frame(map: Option<&ChannelMap>, bus: Option<usize>, frame: &Frame) -> Result<Reading> {
    if let Some(report) = ErrorReport::from_frame(frame) {
        return Ok(Reading::Error(report));
    }
    let Some(map) = map else { return Ok(Reading::Raw) };
    let message = match map.find(bus, frame.id()) {
        Lookup::Found(message) => message,
        Lookup::Unknown => return Ok(Reading::Unknown),
        Lookup::Ambiguous => {
            bail!("id 0x{:X} is on several buses of {} (hint: --bus NAME)", frame.id().raw(), map.source)
        }
    };
    Ok(if frame.kind() == FrameKind::Remote {
        Reading::Remote(message)
    } else if frame.len() != usize::from(map.messages[message].dlc) {
        Reading::Misfit(message)
    } else {
        Reading::Message(message)
    })
}

/// One frame to print: the record read, and the text it was read from, when it came as text
/// (echoed as it was, as cantools does, rather than formatted again).
pub(super) struct Input<'a> {
    /// The frame and what came with it.
    pub record: &'a LogRecord<'a>,
    /// The candump line it was read from.
    pub text: Option<&'a str>,
    /// The map's JSON fragments, made once for a stream (`--json`).
    pub keys: Option<&'a JsonKeys>,
}

/// Prints one frame in `style`, with what the map makes of it (when a map is given).
pub(super) fn decode_record(
    out: &mut impl Write,
    map: Option<&ChannelMap>,
    bus: Option<usize>,
    input: Input,
    tally: &mut DecodeTally,
    style: Style,
) -> Result<()> {
    let record = input.record;
    let reading = read_frame(map, bus, &record.frame)?;
    match reading {
        Reading::Unknown => tally.unknown += 1,
        Reading::Misfit(_) => tally.malformed += 1,
        _ => tally.decoded += 1,
    }
    match (style, map) {
        (Style::Json, _) => write_json(out, map, record, &reading, input.keys),
        (_, Some(map)) if style == Style::SingleLine => write_single_line(out, map, &input, &reading, false),
        (_, Some(map)) if style == Style::SingleLinePhysical => {
            write_single_line(out, map, &input, &reading, true)
        }
        _ => write_lines(out, map, &input, &reading),
    }
}

fn write_head(out: &mut impl Write, input: &Input) -> Result<()> {
    if let Some(text) = input.text {
        return Ok(out.write_all(text.as_bytes())?);
    }
    let record = input.record;
    if let Some(stamp) = record.timestamp {
        out.write_all(b"(")?;
        write_seconds(out, stamp.secs, stamp.nanos / 1000, 6)?;
        out.write_all(b") ")?;
    }
    if let Some(iface) = record.iface {
        write!(out, "{iface} ")?;
    }
    Ok(write!(out, "{}", record.frame)?)
}

fn write_lines(
    out: &mut impl Write,
    map: Option<&ChannelMap>,
    input: &Input,
    reading: &Reading,
) -> Result<()> {
    write_head(out, input)?;
    let frame = &input.record.frame;
    let map = match (reading, map) {
        (Reading::Error(report), _) => return Ok(writeln!(out, "  error frame: {report}")?),
        (Reading::Raw, _) | (_, None) => return Ok(writeln!(out)?),
        (_, Some(map)) => map,
    };
    let message = match *reading {
        Reading::Unknown => {
            return Ok(writeln!(out, "  unknown id 0x{:X} (not in the map)", frame.id().raw())?);
        }
        Reading::Remote(m) | Reading::Misfit(m) | Reading::Message(m) => m,
        Reading::Raw | Reading::Error(_) => unreachable!("handled above"),
    };
    let spec = &map.messages[message];
    let direction = match spec.direction {
        Direction::FromRig => "from rig",
        Direction::ToRig => "to rig",
    };
    writeln!(out, "  {} ({}, {direction})", spec.name, map.buses[spec.bus].name)?;
    match reading {
        Reading::Remote(_) => Ok(writeln!(out, "  remote request")?),
        Reading::Misfit(_) => Ok(writeln!(
            out,
            "  length {} does not fit dlc {} (counted, not decoded)",
            frame.len(),
            spec.dlc
        )?),
        _ => each_signal(map, message, frame, |_, signal, value| {
            out.write_all(b"  ")?;
            write_padded(out, &signal.name, 20)?;
            out.write_all(b" raw 0x")?;
            write_hex(out, value.raw, usize::from(value.codec_length).div_ceil(4))?;
            out.write_all(b"  value ")?;
            write_physical(out, &value)?;
            if !signal.unit.is_empty() {
                out.write_all(b" ")?;
                out.write_all(signal.unit.as_bytes())?;
            }
            if let Some(label) = value.label {
                out.write_all(b" \"")?;
                out.write_all(label.as_bytes())?;
                out.write_all(b"\"")?;
            }
            if let Some(channel) = signal.channel {
                out.write_all("  → ".as_bytes())?;
                write_reading(out, map, channel, value.physical)?;
            }
            Ok(out.write_all(b"\n")?)
        }),
    }
}

fn write_single_line(
    out: &mut impl Write,
    map: &ChannelMap,
    input: &Input,
    reading: &Reading,
    physical: bool,
) -> Result<()> {
    write_head(out, input)?;
    let frame = &input.record.frame;
    let message = match *reading {
        Reading::Error(ref report) => return Ok(writeln!(out, " :: error frame: {report}")?),
        Reading::Raw => return Ok(writeln!(out)?),
        Reading::Unknown => return Ok(writeln!(out, " :: unknown id 0x{:X}", frame.id().raw())?),
        Reading::Remote(m) => return Ok(writeln!(out, " :: {}(remote request)", map.messages[m].name)?),
        Reading::Misfit(m) => {
            let spec = &map.messages[m];
            return Ok(writeln!(
                out,
                " :: {}(length {} does not fit dlc {})",
                spec.name,
                frame.len(),
                spec.dlc
            )?);
        }
        Reading::Message(m) => m,
    };
    out.write_all(b" :: ")?;
    out.write_all(map.messages[message].name.as_bytes())?;
    out.write_all(b"(")?;
    let mut first = true;
    each_signal(map, message, frame, |_, signal, value| {
        if !first {
            out.write_all(b", ")?;
        }
        first = false;
        out.write_all(signal.name.as_bytes())?;
        out.write_all(b": ")?;
        match (value.label, signal.channel.filter(|_| !physical)) {
            (Some(label), _) => {
                out.write_all(b"'")?;
                out.write_all(label.as_bytes())?;
                out.write_all(b"'")?;
            }
            (None, Some(channel)) => {
                let mut buffer = ryu::Buffer::new();
                out.write_all(buffer.format(map.engineering_value(channel, value.physical)).as_bytes())?;
                let unit = map.role_of(channel).spec().unit;
                if !unit.is_empty() && unit != "bool" {
                    out.write_all(b" ")?;
                    out.write_all(unit.as_bytes())?;
                }
            }
            (None, None) => {
                write_physical(out, &value)?;
                if !signal.unit.is_empty() {
                    out.write_all(b" ")?;
                    out.write_all(signal.unit.as_bytes())?;
                }
            }
        }
        Ok(())
    })?;
    Ok(out.write_all(b")\n")?)
}

/// One frame as JSON: `t` (s, or null), `iface`, `id`, `extended`, `dlc` (the frame's length),
/// and, with a map, `bus`, `message` and `signals` (each `raw`, `value`, `unit`; `label` when
/// its value table names the value; `role` and `engineering` when mapped), or `unknown`,
/// `remote`, `misfit`; an error frame has `error`.
fn write_json(
    out: &mut impl Write,
    map: Option<&ChannelMap>,
    record: &LogRecord,
    reading: &Reading,
    keys: Option<&JsonKeys>,
) -> Result<()> {
    let frame = &record.frame;
    out.write_all(b"{\"t\":")?;
    match record.timestamp {
        Some(stamp) if stamp.nanos % 1000 == 0 => write_seconds(out, stamp.secs, stamp.nanos / 1000, 6)?,
        Some(stamp) => write_seconds(out, stamp.secs, stamp.nanos, 9)?,
        None => out.write_all(b"null")?,
    }
    out.write_all(b",\"iface\":")?;
    json_string_or_null(out, record.iface)?;
    let extended = matches!(frame.id(), hilbridge::frame::CanId::Extended(_));
    out.write_all(b",\"id\":")?;
    out.write_all(itoa::Buffer::new().format(frame.id().raw()).as_bytes())?;
    out.write_all(if extended { b",\"extended\":true,\"dlc\":" } else { b",\"extended\":false,\"dlc\":" })?;
    out.write_all(itoa::Buffer::new().format(frame.len()).as_bytes())?;
    let (map, message) = match (reading, map) {
        (Reading::Error(report), _) => {
            write!(out, ",\"error\":")?;
            json_string(out, &report.to_string())?;
            return Ok(writeln!(out, "}}")?);
        }
        (Reading::Unknown, _) => return Ok(writeln!(out, ",\"unknown\":true}}")?),
        (Reading::Remote(m) | Reading::Misfit(m) | Reading::Message(m), Some(map)) => (map, *m),
        _ => return Ok(writeln!(out, "}}")?),
    };
    let made;
    let keys = match keys {
        Some(keys) => keys,
        None => {
            made = JsonKeys::of(map);
            &made
        }
    };
    out.write_all(&keys.message[message])?;
    match reading {
        Reading::Remote(_) => return Ok(writeln!(out, ",\"remote\":true}}")?),
        Reading::Misfit(_) => return Ok(writeln!(out, ",\"misfit\":true}}")?),
        _ => {}
    }
    out.write_all(b",\"signals\":{")?;
    let mut first = true;
    each_signal(map, message, frame, |at, signal, value| {
        if !first {
            out.write_all(b",")?;
        }
        first = false;
        out.write_all(&keys.name[at])?;
        match value.signed_raw {
            Some(raw) => out.write_all(itoa::Buffer::new().format(raw).as_bytes())?,
            None => out.write_all(itoa::Buffer::new().format(value.raw).as_bytes())?,
        }
        out.write_all(b",\"value\":")?;
        match value.exact {
            true => write_physical(out, &value)?,
            false => json_number(out, value.physical)?,
        }
        out.write_all(&keys.unit[at])?;
        if let Some(label) = value.label {
            out.write_all(b",\"label\":")?;
            json_string(out, label)?;
        }
        if let Some(channel) = signal.channel {
            out.write_all(&keys.role[at])?;
            json_number(out, map.engineering_value(channel, value.physical))?;
        }
        Ok(out.write_all(b"}")?)
    })?;
    Ok(writeln!(out, "}}}}")?)
}

/// Each message's and signal's fixed JSON, written once per map rather than escaped again for
/// every frame: `,"bus":"cab","message":"name"`, `"name":{"raw":`, `,"unit":"V"` and
/// `,"role":"x","engineering":`.
pub(super) struct JsonKeys {
    message: Vec<Vec<u8>>,
    name: Vec<Vec<u8>>,
    unit: Vec<Vec<u8>>,
    role: Vec<Vec<u8>>,
}

impl JsonKeys {
    /// The fragments of every signal of `map`.
    pub(super) fn of(map: &ChannelMap) -> JsonKeys {
        let quoted = |text: &str| serde_json::to_string(text).unwrap_or_else(|_| "\"\"".into());
        let each = |fragment: &dyn Fn(&Signal) -> String| {
            map.signals.iter().map(|s| fragment(s).into_bytes()).collect::<Vec<_>>()
        };
        let message = map.messages.iter().map(|m| {
            format!(",\"bus\":{},\"message\":{}", quoted(&map.buses[m.bus].name), quoted(&m.name))
                .into_bytes()
        });
        JsonKeys {
            message: message.collect(),
            name: each(&|s| format!("{}:{{\"raw\":", quoted(&s.name))),
            unit: each(&|s| format!(",\"unit\":{}", quoted(&s.unit))),
            role: each(&|s| {
                let role = s.channel.map_or("", |c| map.role_of(c).spec().name);
                format!(",\"role\":{},\"engineering\":", quoted(role))
            }),
        }
    }
}

fn json_number(out: &mut impl Write, value: f64) -> Result<()> {
    if value.is_finite() { write_number(out, value) } else { Ok(out.write_all(b"null")?) }
}

/// A string in JSON: as it is, in quotes, when nothing in it needs escaping (names and units
/// nearly always), else through serde_json.
fn json_string(out: &mut impl Write, text: &str) -> Result<()> {
    if text.bytes().all(|b| b >= 0x20 && b != b'"' && b != b'\\') {
        out.write_all(b"\"")?;
        out.write_all(text.as_bytes())?;
        return Ok(out.write_all(b"\"")?);
    }
    Ok(serde_json::to_writer(out, text)?)
}

fn json_string_or_null(out: &mut impl Write, text: Option<&str>) -> Result<()> {
    match text {
        Some(text) => json_string(out, text),
        None => Ok(write!(out, "null")?),
    }
}

/// One present signal's decoded value.
struct Value<'a> {
    raw: u64,
    signed_raw: Option<i64>,
    physical: f64,
    /// True for an integer signal with factor 1 and offset 0: its physical value is its raw
    /// value exactly, written as the integer (a 64-bit value that f64 would round: u64::MAX is
    /// 18446744073709551615, not ...616).
    exact: bool,
    label: Option<&'a str>,
    codec_length: u16,
}

/// Writes the physical value: exact for an integer signal that is not scaled, else shortest
/// round-trip.
fn write_physical(out: &mut impl Write, value: &Value) -> Result<()> {
    match (value.exact, value.signed_raw) {
        (true, Some(signed)) => Ok(out.write_all(itoa::Buffer::new().format(signed).as_bytes())?),
        (true, None) => Ok(out.write_all(itoa::Buffer::new().format(value.raw).as_bytes())?),
        (false, _) => write_number(out, value.physical),
    }
}

/// Calls `write` for every signal of `message` present in `frame` (its multiplexer selecting
/// it), with its value: each signal's bits read once, scaled as [`SignalCodec::decode`] does.
fn each_signal<'m>(
    map: &'m ChannelMap,
    message: usize,
    frame: &Frame,
    mut write: impl FnMut(usize, &'m Signal, Value<'m>) -> Result<()>,
) -> Result<()> {
    let payload = frame.padded();
    let first = map.messages[message].signals.start;
    let signals = &map.signals[map.messages[message].signals.clone()];
    for (index, (signal, codec)) in signals.iter().zip(map.codecs_of(message)).enumerate() {
        if signal.multiplexed.is_some() && !map.is_present(message, index, payload) {
            continue;
        }
        let layout = &codec.layout;
        let raw = layout.extract(payload);
        let number = layout.number(raw);
        let physical = number * codec.scaling.factor + codec.scaling.offset;
        let signed_raw = (layout.value_type() == ValueType::Signed).then(|| {
            let unused = 64 - u32::from(layout.length());
            ((raw << unused) as i64) >> unused
        });
        let label = if signal.values.is_empty() { None } else { signal.label(number) };
        let unscaled = codec.scaling.factor == 1.0 && codec.scaling.offset == 0.0;
        let exact = unscaled && layout.value_type() != ValueType::Float;
        let codec_length = layout.length();
        write(first + index, signal, Value { raw, signed_raw, physical, exact, label, codec_length })?;
    }
    Ok(())
}

fn write_reading(out: &mut impl Write, map: &ChannelMap, channel: Channel, physical: f64) -> Result<()> {
    let role = map.role_of(channel).spec();
    let value = map.engineering_value(channel, physical);
    match channel {
        Channel::Discrete(_) | Channel::Lamp(_) => {
            write!(out, "{} = {}", role.name, if value != 0.0 { "active" } else { "inactive" })?
        }
        _ => write!(out, "{} = {} {}", role.name, Shortest(value), role.unit)?,
    }
    Ok(())
}

/// `text`, then spaces up to `width` characters (what `{:<width$}` gives).
fn write_padded(out: &mut impl Write, text: &str, width: usize) -> Result<()> {
    out.write_all(text.as_bytes())?;
    let shown = if text.is_ascii() { text.len() } else { text.chars().count() };
    let pad = width.saturating_sub(shown);
    Ok(out.write_all(&b"                                "[..pad.min(32)])?)
}

/// `secs.fraction` with the fraction zero-padded to `digits` (what `{}.{:0digits$}` gives).
fn write_seconds(out: &mut impl Write, secs: u64, fraction: u32, digits: usize) -> Result<()> {
    out.write_all(itoa::Buffer::new().format(secs).as_bytes())?;
    let mut text = [b'.', b'0', b'0', b'0', b'0', b'0', b'0', b'0', b'0', b'0'];
    let digits = digits.min(9);
    let mut rest = fraction;
    for slot in text[1..=digits].iter_mut().rev() {
        *slot = b'0' + (rest % 10) as u8;
        rest /= 10;
    }
    if rest > 0 {
        return Ok(write!(out, ".{fraction}")?);
    }
    Ok(out.write_all(&text[..=digits])?)
}

/// `value` in upper-case hex, zero-padded to `digits` (what `{:0digits$X}` gives).
fn write_hex(out: &mut impl Write, value: u64, digits: usize) -> Result<()> {
    const HEX: &[u8; 16] = b"0123456789ABCDEF";
    let mut text = [b'0'; 16];
    let needed = (16 - value.leading_zeros() as usize / 4).max(1);
    let width = needed.max(digits).min(16);
    for (i, slot) in text[16 - width..].iter_mut().rev().enumerate() {
        *slot = HEX[((value >> (4 * i)) & 0xF) as usize];
    }
    Ok(out.write_all(&text[16 - width..])?)
}

/// An f64 in shortest round-trip form (what `{}` gives), fast: an integer below 2^53 by itoa,
/// a fraction between 1e-4 and 1e15 of at most 15 digits by ryu (the same shortest digits, and
/// there both write them without an exponent), the rest by the standard formatter.
fn write_number(out: &mut impl Write, value: f64) -> Result<()> {
    const EXACT: f64 = 9_007_199_254_740_992.0;
    let magnitude = value.abs();
    if value.fract() == 0.0 && magnitude < EXACT {
        return Ok(out.write_all(itoa::Buffer::new().format(value as i64).as_bytes())?);
    }
    if (1e-4..1e15).contains(&magnitude) {
        let mut buffer = ryu::Buffer::new();
        let text = buffer.format_finite(value);
        // Where 16 or 17 digits are needed, an exact tie may round the last one either way:
        // there the standard formatter decides.
        if text.bytes().filter(u8::is_ascii_digit).skip_while(|d| *d == b'0').count() < 16 {
            return Ok(out.write_all(text.as_bytes())?);
        }
    }
    Ok(write!(out, "{}", Shortest(value))?)
}

/// An f64 in shortest round-trip form, `-0` written `0`.
struct Shortest(f64);

impl std::fmt::Display for Shortest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.0 == 0.0 { f.write_str("0") } else { write!(f, "{}", self.0) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn written(value: f64) -> String {
        let mut out = Vec::new();
        write_number(&mut out, value).unwrap();
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn numbers_print_exactly_as_the_standard_shortest_round_trip_form() {
        let edges =
            [0.0, -0.0, 1e15, 1e-4, 9.999e-5, 9_007_199_254_740_992.0, -3.5, 0.1 + 0.2, 1e300, 5e-324];
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let random = (0..2_000_000).map(|_| {
            let mantissa = (next() >> 11) as f64 / (1u64 << 53) as f64;
            let exponent = (next() % 40) as i32 - 20;
            let sign = if next() % 2 == 0 { 1.0 } else { -1.0 };
            sign * mantissa * 10f64.powi(exponent)
        });
        for value in edges.into_iter().chain(random) {
            assert_eq!(written(value), Shortest(value).to_string(), "{value:e}");
            assert_eq!(written(value).parse::<f64>().unwrap(), value, "round trip of {value:e}");
        }
    }

    #[test]
    fn hex_and_padding_match_the_format_specifiers() {
        let mut out = Vec::new();
        for (value, digits) in [(0u64, 1), (0x546, 3), (0xF, 4), (u64::MAX, 16), (0x1_0000, 2)] {
            out.clear();
            write_hex(&mut out, value, digits).unwrap();
            assert_eq!(String::from_utf8(out.clone()).unwrap(), format!("{value:0digits$X}"));
        }
        out.clear();
        write_padded(&mut out, "arm", 20).unwrap();
        assert_eq!(String::from_utf8(out).unwrap(), format!("{:<20}", "arm"));
    }

    #[test]
    fn seconds_match_the_format_specifiers() {
        let mut out = Vec::new();
        for (secs, fraction, digits) in [
            (0u64, 0u32, 6usize),
            (1_700_000_000, 123, 6),
            (5, 999_999, 6),
            (7, 1, 9),
            (u64::MAX, 999_999_999, 9),
        ] {
            out.clear();
            write_seconds(&mut out, secs, fraction, digits).unwrap();
            assert_eq!(String::from_utf8(out.clone()).unwrap(), format!("{secs}.{fraction:0digits$}"));
        }
        out.clear();
        write_seconds(&mut out, 3, 1_234_567, 6).unwrap();
        assert_eq!(String::from_utf8(out).unwrap(), "3.1234567", "a fraction wider than its digits is whole");
    }
}
