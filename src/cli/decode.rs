//! Printing decoded frames, shared by `map decode` and `bus dump`: each signal's raw and
//! physical value and, for mapped signals, the role it feeds in engineering units.

use std::io::Write;

use anyhow::{Result, bail};

use super::number;
use hilbridge::candump::LogRecord;
use hilbridge::codec::decode_message;
use hilbridge::frame::{Frame, FrameKind};
use hilbridge::profile::{Channel, ChannelMap, Direction, Lookup};
use hilbridge::transport::ErrorReport;

/// Counts of what a decode run saw, printed at the end of a stream.
#[derive(Default)]
pub(super) struct DecodeTally {
    pub(super) decoded: usize,
    pub(super) unknown: usize,
    pub(super) malformed: usize,
    pub(super) unreadable: usize,
}

/// Prints one frame as a candump `-L` line, then what the map makes of it (when a map is given).
pub(super) fn decode_record(
    out: &mut impl Write,
    map: Option<&ChannelMap>,
    bus: Option<usize>,
    record: &LogRecord,
    tally: &mut DecodeTally,
) -> Result<()> {
    let frame = &record.frame;
    if let Some(stamp) = record.timestamp {
        write!(out, "({}.{:06}) ", stamp.secs, stamp.nanos / 1000)?;
    }
    if let Some(iface) = record.iface {
        write!(out, "{iface} ")?;
    }
    write!(out, "{frame}")?;
    if let Some(report) = ErrorReport::from_frame(frame) {
        tally.decoded += 1;
        return Ok(writeln!(out, "  error frame: {report}")?);
    }
    let Some(map) = map else {
        tally.decoded += 1;
        return Ok(writeln!(out)?);
    };
    write!(out, "  ")?;
    let message = match map.find(bus, frame.id()) {
        Lookup::Found(message) => message,
        Lookup::Unknown => {
            tally.unknown += 1;
            return Ok(writeln!(out, "unknown id 0x{:X} (not in the map)", frame.id().raw())?);
        }
        Lookup::Ambiguous => {
            bail!("id 0x{:X} is on several buses of {} (hint: --bus NAME)", frame.id().raw(), map.source)
        }
    };
    let spec = &map.messages[message];
    let direction = match spec.direction {
        Direction::FromRig => "from rig",
        Direction::ToRig => "to rig",
    };
    writeln!(out, "{} ({}, {direction})", spec.name, map.buses[spec.bus].name)?;
    if frame.kind() == FrameKind::Remote {
        tally.decoded += 1;
        return Ok(writeln!(out, "  remote request")?);
    }
    if frame.len() != usize::from(spec.dlc) {
        tally.malformed += 1;
        return Ok(writeln!(
            out,
            "  length {} does not fit dlc {} (counted, not decoded)",
            frame.len(),
            spec.dlc
        )?);
    }
    tally.decoded += 1;
    write_signals(out, map, message, frame)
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

fn write_signals(out: &mut impl Write, map: &ChannelMap, message: usize, frame: &Frame) -> Result<()> {
    let codecs = map.codecs_of(message);
    let mut physical = [0.0f64; 512];
    decode_message(codecs, frame.padded(), &mut physical);
    let signals = &map.signals[map.messages[message].signals.clone()];
    let present = |i: &usize| map.is_present(message, *i, frame.padded());
    for (_, ((signal, codec), &value)) in
        signals.iter().zip(codecs).zip(&physical).enumerate().filter(|(i, _)| present(i))
    {
        let raw = codec.layout.extract(frame.padded());
        let digits = usize::from(codec.layout.length()).div_ceil(4);
        let mut line = format!("  {:<20} raw 0x{raw:0digits$X}  value {}", signal.name, number(value));
        if !signal.unit.is_empty() {
            line += &format!(" {}", signal.unit);
        }
        if let Some(label) = signal.label(codec.layout.number(raw)) {
            line += &format!(" \"{label}\"");
        }
        if let Some(channel) = signal.channel {
            line += &format!("  → {}", channel_reading(map, channel, value));
        }
        writeln!(out, "{line}")?;
    }
    Ok(())
}

fn channel_reading(map: &ChannelMap, channel: Channel, physical: f64) -> String {
    let role = map.role_of(channel).spec();
    let value = map.engineering_value(channel, physical);
    match channel {
        Channel::Discrete(_) | Channel::Lamp(_) => {
            format!("{} = {}", role.name, if value != 0.0 { "active" } else { "inactive" })
        }
        _ => format!("{} = {} {}", role.name, number(value), role.unit),
    }
}
