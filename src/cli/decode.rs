//! Printing decoded frames, shared by `map decode` and `bus dump`: each signal's raw and
//! physical value and, for mapped signals, the role it feeds in engineering units; as a frame
//! line with a line per signal, one line per frame (`--single-line`), or one JSON object per
//! frame (`--json`). Numbers print in shortest round-trip form (Rust's `{}` for f64: read back,
//! they are the same f64), and everything is written straight into the (buffered) output: no
//! string is made per signal.

use std::io::Write;

use anyhow::{Result, bail};

use hilbridge::candump::LogRecord;
use hilbridge::codec::{ValueType, decode_message};
use hilbridge::frame::{Frame, FrameKind};
use hilbridge::profile::{Channel, ChannelMap, Direction, Lookup, Signal};
use hilbridge::transport::ErrorReport;

/// How decoded frames are printed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum Style {
    /// The frame, then a line per signal.
    #[default]
    Lines,
    /// One line per frame: `message(signal: value unit, ...)`.
    SingleLine,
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

/// Prints one frame in `style`, with what the map makes of it (when a map is given).
pub(super) fn decode_record(
    out: &mut impl Write,
    map: Option<&ChannelMap>,
    bus: Option<usize>,
    record: &LogRecord,
    tally: &mut DecodeTally,
    style: Style,
) -> Result<()> {
    let reading = read_frame(map, bus, &record.frame)?;
    match reading {
        Reading::Unknown => tally.unknown += 1,
        Reading::Misfit(_) => tally.malformed += 1,
        _ => tally.decoded += 1,
    }
    match (style, map) {
        (Style::Json, _) => write_json(out, map, record, &reading),
        (_, Some(map)) if style == Style::SingleLine => write_single_line(out, map, record, &reading),
        _ => write_lines(out, map, record, &reading),
    }
}

fn write_head(out: &mut impl Write, record: &LogRecord) -> Result<()> {
    if let Some(stamp) = record.timestamp {
        write!(out, "({}.{:06}) ", stamp.secs, stamp.nanos / 1000)?;
    }
    if let Some(iface) = record.iface {
        write!(out, "{iface} ")?;
    }
    Ok(write!(out, "{}", record.frame)?)
}

fn write_lines(
    out: &mut impl Write,
    map: Option<&ChannelMap>,
    record: &LogRecord,
    reading: &Reading,
) -> Result<()> {
    write_head(out, record)?;
    let frame = &record.frame;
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
        _ => each_signal(map, message, frame, |signal, value| {
            let digits = usize::from(value.codec_length).div_ceil(4);
            write!(
                out,
                "  {:<20} raw 0x{:0digits$X}  value {}",
                signal.name,
                value.raw,
                Shortest(value.physical)
            )?;
            if !signal.unit.is_empty() {
                write!(out, " {}", signal.unit)?;
            }
            if let Some(label) = value.label {
                write!(out, " \"{label}\"")?;
            }
            if let Some(channel) = signal.channel {
                write!(out, "  → ")?;
                write_reading(out, map, channel, value.physical)?;
            }
            Ok(writeln!(out)?)
        }),
    }
}

fn write_single_line(
    out: &mut impl Write,
    map: &ChannelMap,
    record: &LogRecord,
    reading: &Reading,
) -> Result<()> {
    write_head(out, record)?;
    let frame = &record.frame;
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
    write!(out, " :: {}(", map.messages[message].name)?;
    let mut first = true;
    each_signal(map, message, frame, |signal, value| {
        write!(out, "{}{}: ", if first { "" } else { ", " }, signal.name)?;
        first = false;
        match value.label {
            Some(label) => write!(out, "'{label}'")?,
            None => write!(out, "{}", Shortest(value.physical))?,
        }
        if !signal.unit.is_empty() && value.label.is_none() {
            write!(out, " {}", signal.unit)?;
        }
        Ok(())
    })?;
    Ok(writeln!(out, ")")?)
}

/// One frame as JSON: `t` (s, or null), `iface`, `id`, `extended`, `dlc` (the frame's length),
/// and, with a map, `bus`, `message` and `signals` (each `raw`, `value`, `unit`, `label`,
/// `role`, `engineering`), or `unknown`, `remote`, `misfit`; an error frame has `error`.
fn write_json(
    out: &mut impl Write,
    map: Option<&ChannelMap>,
    record: &LogRecord,
    reading: &Reading,
) -> Result<()> {
    let frame = &record.frame;
    write!(out, "{{\"t\":")?;
    match record.timestamp {
        Some(stamp) => write!(out, "{}.{:09}", stamp.secs, stamp.nanos)?,
        None => write!(out, "null")?,
    }
    write!(out, ",\"iface\":")?;
    json_string_or_null(out, record.iface)?;
    let extended = matches!(frame.id(), hilbridge::frame::CanId::Extended(_));
    write!(out, ",\"id\":{},\"extended\":{extended},\"dlc\":{}", frame.id().raw(), frame.len())?;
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
    let spec = &map.messages[message];
    write!(out, ",\"bus\":")?;
    json_string(out, &map.buses[spec.bus].name)?;
    write!(out, ",\"message\":")?;
    json_string(out, &spec.name)?;
    match reading {
        Reading::Remote(_) => return Ok(writeln!(out, ",\"remote\":true}}")?),
        Reading::Misfit(_) => return Ok(writeln!(out, ",\"misfit\":true}}")?),
        _ => {}
    }
    write!(out, ",\"signals\":{{")?;
    let mut first = true;
    each_signal(map, message, frame, |signal, value| {
        if !first {
            write!(out, ",")?;
        }
        first = false;
        json_string(out, &signal.name)?;
        write!(out, ":{{\"raw\":")?;
        match value.signed_raw {
            Some(raw) => write!(out, "{raw}")?,
            None => write!(out, "{}", value.raw)?,
        }
        write!(out, ",\"value\":")?;
        json_number(out, value.physical)?;
        write!(out, ",\"unit\":")?;
        json_string(out, &signal.unit)?;
        write!(out, ",\"label\":")?;
        json_string_or_null(out, value.label)?;
        if let Some(channel) = signal.channel {
            write!(out, ",\"role\":")?;
            json_string(out, map.role_of(channel).spec().name)?;
            write!(out, ",\"engineering\":")?;
            json_number(out, map.engineering_value(channel, value.physical))?;
        }
        Ok(write!(out, "}}")?)
    })?;
    Ok(writeln!(out, "}}}}")?)
}

fn json_number(out: &mut impl Write, value: f64) -> Result<()> {
    if value.is_finite() {
        write!(out, "{}", Shortest(value))?
    } else {
        write!(out, "null")?
    }
    Ok(())
}

fn json_string(out: &mut impl Write, text: &str) -> Result<()> {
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
    label: Option<&'a str>,
    codec_length: u16,
}

/// Calls `write` for every signal of `message` present in `frame` (its multiplexer selecting
/// it), with its value.
fn each_signal<'m>(
    map: &'m ChannelMap,
    message: usize,
    frame: &Frame,
    mut write: impl FnMut(&'m Signal, Value<'m>) -> Result<()>,
) -> Result<()> {
    let codecs = map.codecs_of(message);
    let mut physical = [0.0f64; 512];
    decode_message(codecs, frame.padded(), &mut physical);
    let signals = &map.signals[map.messages[message].signals.clone()];
    for (index, ((signal, codec), &value)) in signals.iter().zip(codecs).zip(&physical).enumerate() {
        if !map.is_present(message, index, frame.padded()) {
            continue;
        }
        let layout = &codec.layout;
        let raw = layout.extract(frame.padded());
        let signed_raw = (layout.value_type() == ValueType::Signed).then(|| {
            let unused = 64 - u32::from(layout.length());
            ((raw << unused) as i64) >> unused
        });
        let label = signal.label(layout.number(raw));
        write(signal, Value { raw, signed_raw, physical: value, label, codec_length: layout.length() })?;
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

/// An f64 in shortest round-trip form, `-0` written `0`.
struct Shortest(f64);

impl std::fmt::Display for Shortest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.0 == 0.0 { f.write_str("0") } else { write!(f, "{}", self.0) }
    }
}
