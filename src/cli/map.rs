//! `hilbridge map ...`: check, show, decode and encode through a channel map.
//!
//! Decoding and encoding go through the library's codec and channel conversions, the same code
//! the real-time cycle runs, so what a technician sees here is what the bridge does.

use std::io::{self, BufRead, Write};
use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};

use super::{MapCommand, number, show};
use hilbridge::candump::{self, LogRecord};
use hilbridge::codec::decode_message;
use hilbridge::frame::{Frame, FrameKind};
use hilbridge::profile::{Channel, ChannelMap, LoadError, Lookup, roles};

pub(super) fn run(command: MapCommand) -> Result<ExitCode> {
    match command {
        MapCommand::Show { profile, json } => {
            let map = load(&profile)?;
            let mut out = io::stdout().lock();
            if json {
                serde_json::to_writer_pretty(&mut out, &map)?;
                writeln!(out)?;
            } else {
                show::write_map(&mut out, &map)?;
            }
            Ok(ExitCode::SUCCESS)
        }
        MapCommand::Roles => {
            let mut out = io::stdout().lock();
            for role in roles::ROLES {
                writeln!(
                    out,
                    "{:<40} [[{}]] {:<9} {}",
                    role.name,
                    role.kind.table(),
                    role.unit,
                    role.description
                )?;
            }
            Ok(ExitCode::SUCCESS)
        }
        MapCommand::Check { profiles } => Ok(check(&profiles)),
        MapCommand::Decode { profile, frames, bus } => decode(&load(&profile)?, &frames, bus.as_deref()),
        MapCommand::Encode { profile, assignments } => encode(&load(&profile)?, &assignments),
    }
}

fn load(path: &Path) -> Result<ChannelMap> {
    ChannelMap::load(path).map_err(|error| match error {
        LoadError::Invalid(errors) => {
            anyhow::anyhow!(
                "{errors}\n{} error(s) in {} (hint: hilbridge map check lists them all)",
                errors.0.len(),
                path.display()
            )
        }
        io => anyhow::Error::new(io),
    })
}

fn check(profiles: &[std::path::PathBuf]) -> ExitCode {
    let mut failed = 0;
    for path in profiles {
        match ChannelMap::load(path) {
            Ok(map) => println!(
                "ok: {} ({} buses, {} messages, {} signals, {} channels)",
                path.display(),
                map.buses.len(),
                map.messages.len(),
                map.signals.len(),
                map.signals.iter().filter(|s| s.channel.is_some()).count()
            ),
            Err(LoadError::Invalid(errors)) => {
                failed += 1;
                println!("{errors}");
                println!("{} error(s) in {}", errors.0.len(), path.display());
            }
            Err(io) => {
                failed += 1;
                println!("error: {io}");
            }
        }
    }
    if failed == 0 { ExitCode::SUCCESS } else { ExitCode::from(1) }
}

/// Counts of what a decode run saw, printed at the end of a stdin run.
#[derive(Default)]
struct DecodeTally {
    decoded: usize,
    unknown: usize,
    malformed: usize,
    unreadable: usize,
}

fn decode(map: &ChannelMap, frames: &[String], bus: Option<&str>) -> Result<ExitCode> {
    let bus = match bus {
        Some(name) => Some(map.bus_index(name).with_context(|| {
            let known: Vec<&str> = map.buses.iter().map(|b| b.name.as_str()).collect();
            format!("no bus '{name}' in {} (hint: known buses: {})", map.source, known.join(", "))
        })?),
        None => None,
    };
    let mut out = io::stdout().lock();
    let mut tally = DecodeTally::default();
    if !frames.is_empty() {
        for text in frames {
            let record = candump::parse_line(text)?.with_context(|| "an empty frame argument")?;
            decode_record(&mut out, map, bus, &record, &mut tally)?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    for (number, line) in io::stdin().lock().lines().enumerate() {
        let line = line.context("reading stdin")?;
        match candump::parse_line(&line) {
            Ok(Some(record)) => decode_record(&mut out, map, bus, &record, &mut tally)?,
            Ok(None) => {}
            Err(error) => {
                tally.unreadable += 1;
                eprintln!("line {}: {error}", number + 1);
            }
        }
        out.flush()?;
    }
    eprintln!(
        "{} decoded, {} unknown id, {} not fitting the map, {} unreadable line(s)",
        tally.decoded, tally.unknown, tally.malformed, tally.unreadable
    );
    Ok(ExitCode::SUCCESS)
}

fn decode_record(
    out: &mut impl Write,
    map: &ChannelMap,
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
    write!(out, "{frame}  ")?;
    if frame.kind() == FrameKind::Error {
        tally.decoded += 1;
        return Ok(writeln!(out, "error frame, class bits 0x{:08X}", frame.id().raw())?);
    }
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
        hilbridge::profile::Direction::FromRig => "from rig",
        hilbridge::profile::Direction::ToRig => "to rig",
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

fn write_signals(out: &mut impl Write, map: &ChannelMap, message: usize, frame: &Frame) -> Result<()> {
    let codecs = map.codecs_of(message);
    let mut physical = [0.0f64; 512];
    decode_message(codecs, frame.padded(), &mut physical);
    let signals = &map.signals[map.messages[message].signals.clone()];
    for ((signal, codec), &value) in signals.iter().zip(codecs).zip(&physical) {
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

fn encode(map: &ChannelMap, assignments: &[String]) -> Result<ExitCode> {
    let mut payloads: Vec<Option<[u8; 64]>> = vec![None; map.messages.len()];
    for assignment in assignments {
        let (target, value) = assignment
            .split_once('=')
            .with_context(|| format!("'{assignment}' is not NAME=VALUE (hint: helm.rudder=15)"))?;
        let value = parse_value(value).with_context(|| {
            format!("'{value}' in '{assignment}' is not a number (hint: 12.5, true, false)")
        })?;
        let (signal, physical) = resolve_target(map, target, value)?;
        let message = map.signals[signal].message;
        let payload = payloads[message].get_or_insert_with(|| resting_payload(map, message));
        if let Some(saturation) = map.signals[signal].codec.encode(payload, physical) {
            eprintln!(
                "warning: {assignment} does not fit signal '{}'; sent {} instead of {}",
                map.signals[signal].name,
                number(saturation.encoded),
                number(saturation.requested)
            );
        }
    }
    let mut out = io::stdout().lock();
    for (message, payload) in payloads.iter().enumerate() {
        let Some(payload) = payload else { continue };
        let spec = &map.messages[message];
        let frame = Frame::data_frame(spec.id, &payload[..usize::from(spec.dlc)])?;
        writeln!(out, "{frame}")?;
    }
    Ok(ExitCode::SUCCESS)
}

fn parse_value(text: &str) -> Option<f64> {
    match text {
        "true" | "on" => Some(1.0),
        "false" | "off" => Some(0.0),
        _ => text.parse().ok().filter(|v: &f64| v.is_finite()),
    }
}

/// The signal an assignment writes and the physical value it writes there.
fn resolve_target(map: &ChannelMap, target: &str, value: f64) -> Result<(usize, f64)> {
    if let Some(signal) =
        map.signals.iter().position(|s| s.channel.is_some_and(|c| map.role_of(c).spec().name == target))
    {
        let channel = map.signals[signal].channel.expect("matched on a channel");
        return Ok((signal, map.physical_value(channel, value)));
    }
    let by_path =
        map.signals.iter().position(|s| format!("{}.{}", map.messages[s.message].name, s.name) == target);
    if let Some(signal) = by_path {
        return Ok((signal, value));
    }
    let mut names: Vec<String> =
        map.signals.iter().filter_map(|s| s.channel.map(|c| map.role_of(c).spec().name.to_owned())).collect();
    names.extend(map.signals.iter().map(|s| format!("{}.{}", map.messages[s.message].name, s.name)));
    let closest = roles::closest_names(target, names.iter().map(String::as_str));
    bail!("no role or signal '{target}' in {} (hint: closest: {})", map.source, closest.join(", "))
}

/// A message's payload with every signal at its channel's resting value (raw 0 when unmapped).
fn resting_payload(map: &ChannelMap, message: usize) -> [u8; 64] {
    let mut payload = [0u8; 64];
    for signal in &map.signals[map.messages[message].signals.clone()] {
        if let Some(channel) = signal.channel {
            let physical = map.physical_value(channel, map.resting_value(channel));
            signal.codec.encode(&mut payload, physical);
        }
    }
    payload
}
