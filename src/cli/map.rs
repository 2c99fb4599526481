//! `hilbridge map ...`: check, show, decode and encode through a channel map.
//!
//! Decoding and encoding go through the library's codec and channel conversions, the same code
//! the real-time cycle runs, so what a technician sees here is what the bridge does.

use std::io::{self, BufRead, Write};
use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};

use super::decode::{DecodeTally, Input, JsonKeys, Style, decode_record};
use super::{MapCommand, number, show};
use hilbridge::candump;
use hilbridge::frame::Frame;
use hilbridge::profile::{ChannelMap, LoadError, roles};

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
        MapCommand::Check { profiles } => check(&profiles),
        MapCommand::Decode { profile, frames, only_bus, deprecated_bus, single_line, physical, json } => {
            let bus = super::renamed(only_bus, deprecated_bus.map(Some), "map decode --bus", "--only-bus");
            let style = match (single_line, physical, json) {
                (_, _, true) => Style::Json,
                (true, true, _) => Style::SingleLinePhysical,
                (true, false, _) => Style::SingleLine,
                _ => Style::Lines,
            };
            decode(&load(&profile)?, &frames, bus.as_deref(), style)
        }
        MapCommand::Encode { profile, assignments, strict } => encode(&load(&profile)?, &assignments, strict),
        MapCommand::ImportDbc { dbc, assign_bus, deprecated_bus, messages, bridge_node, output, force } => {
            let bus = super::renamed(assign_bus, deprecated_bus, "map import-dbc --bus", "--assign-bus");
            let output = Output { path: output.as_deref(), force };
            import_dbc(&dbc, &bus, &messages, bridge_node.as_deref(), output)
        }
        MapCommand::ImportEds { eds, node_id, assign_bus, name, output, force } => {
            let output = Output { path: output.as_deref(), force };
            let name = name.unwrap_or_else(|| format!("node_{node_id}"));
            import_eds(&eds, node_id, &assign_bus, &name, output)
        }
        MapCommand::ExportDbc { profile, output, force } => {
            let output = Output { path: output.as_deref(), force };
            output.check(&profile)?;
            output.write(&hilbridge::profile::dbc_export::write(&load(&profile)?))?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn import_dbc(
    path: &Path,
    bus: &str,
    messages: &[String],
    bridge_node: Option<&str>,
    output: Output,
) -> Result<ExitCode> {
    output.check(path)?;
    let source = path.display().to_string();
    let bytes = hilbridge::profile::read_bounded(path).with_context(|| format!("cannot read {source}"))?;
    let dbc = hilbridge::dbc::read_bytes(&source, &bytes)?;
    for warning in &dbc.warnings {
        eprintln!("warning: {source}:{}: {}", warning.line, warning.message);
    }
    let options = hilbridge::dbc::ImportOptions { bus, messages, bridge_node, source: &source };
    let profile = hilbridge::dbc::to_profile(&dbc, &options).map_err(|missing| {
        let known: Vec<&str> = dbc.messages.iter().map(|m| m.name.as_str()).collect();
        anyhow::anyhow!("{source}: no message {} (hint: it has {})", missing.join(", "), known.join(", "))
    })?;
    output.write(&profile)?;
    Ok(ExitCode::SUCCESS)
}

fn import_eds(path: &Path, node_id: u8, bus: &str, name: &str, output: Output) -> Result<ExitCode> {
    output.check(path)?;
    let source = path.display().to_string();
    let bytes = hilbridge::profile::read_bounded(path).with_context(|| format!("cannot read {source}"))?;
    let eds = hilbridge::canopen::eds::read_bytes(&bytes);
    let options = hilbridge::canopen::eds::ImportOptions { node_id, bus, name, source: &source };
    let (profile, warnings) = hilbridge::canopen::eds::to_profile(&eds, &options).with_context(|| {
        format!("{source}: node {node_id} cannot be imported as a drive the bridge drives")
    })?;
    for warning in &warnings {
        eprintln!("warning: {source}:{}: {}", warning.line, warning.message);
    }
    let written = output.path.map_or_else(|| "imported.toml".to_owned(), |p| p.display().to_string());
    if let Err(errors) = hilbridge::profile::parse(&written, &profile) {
        bail!(
            "{source}: the profile imported from it would not pass map check, so nothing was written:\n{errors}"
        );
    }
    output.write(&profile)?;
    Ok(ExitCode::SUCCESS)
}

/// `-o FILE [--force]`, or stdout.
struct Output<'a> {
    path: Option<&'a Path>,
    force: bool,
}

impl Output<'_> {
    /// Refuses an output that is `input`, or that exists without `--force`.
    fn check(&self, input: &Path) -> Result<()> {
        let outputs: Vec<&Path> = self.path.into_iter().collect();
        super::output::check(&[input], &outputs, self.force)
    }

    fn write(&self, text: &str) -> Result<()> {
        match self.path {
            Some(path) => super::output::write_file(path, text.as_bytes()),
            None => Ok(io::stdout().lock().write_all(text.as_bytes())?),
        }
    }
}

pub(super) fn load(path: &Path) -> Result<ChannelMap> {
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

/// `, a scene of 1 model (544 triangles)`, or nothing for a map without models.
fn scene_summary(models: &[hilbridge::view::model::SceneModel]) -> String {
    if models.is_empty() {
        return String::new();
    }
    let triangles: usize = models.iter().map(|m| m.triangles()).sum();
    let plural = if models.len() == 1 { "" } else { "s" };
    format!(", a scene of {} model{plural} ({triangles} triangles)", models.len())
}

fn check(profiles: &[std::path::PathBuf]) -> Result<ExitCode> {
    let mut failed = 0;
    for path in profiles {
        match ChannelMap::load(path) {
            Ok(map) => {
                for warning in &map.warnings {
                    out!("warning: {warning}")?;
                }
                out!(
                    "ok: {} ({} buses, {} messages, {} signals, {} channels{})",
                    path.display(),
                    map.buses.len(),
                    map.messages.len(),
                    map.signals.len(),
                    map.signals.iter().filter(|s| s.channel.is_some()).count(),
                    scene_summary(&map.view.models)
                )?;
            }
            Err(LoadError::Invalid(errors)) => {
                failed += 1;
                out!("{errors}")?;
                out!("{} error(s) in {}", errors.0.len(), path.display())?;
            }
            Err(io) => {
                failed += 1;
                out!("error: {io}")?;
            }
        }
    }
    Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// Decodes the frames given, or candump lines from stdin: written through a large buffer that
/// is flushed whenever the input has nothing more waiting (so a live `candump | map decode`
/// shows each frame at once, and a log file decodes at full speed).
fn decode(map: &ChannelMap, frames: &[String], bus: Option<&str>, style: Style) -> Result<ExitCode> {
    let bus = match bus {
        Some(name) => Some(map.bus_index(name).with_context(|| {
            let known: Vec<&str> = map.buses.iter().map(|b| b.name.as_str()).collect();
            format!("no bus '{name}' in {} (hint: known buses: {})", map.source, known.join(", "))
        })?),
        None => None,
    };
    let mut out = io::BufWriter::with_capacity(1 << 18, io::stdout().lock());
    let mut tally = DecodeTally::default();
    if !frames.is_empty() {
        for (number, text) in frames.iter().enumerate() {
            let record = match candump::parse_line(text) {
                Ok(Some(record)) => record,
                Ok(None) => continue,
                Err(error) => {
                    tally.unreadable += 1;
                    eprintln!("frame {}: {error}", number + 1);
                    continue;
                }
            };
            let input = Input { record: &record, text: None, keys: None };
            decode_record(&mut out, Some(map), bus, input, &mut tally, style)?;
        }
        out.flush()?;
        if tally.unreadable > 0 {
            eprintln!("{}", tally.summary());
            return Ok(ExitCode::from(1));
        }
        return Ok(ExitCode::SUCCESS);
    }
    let keys = (style == Style::Json).then(|| JsonKeys::of(map));
    let mut input = io::BufReader::with_capacity(1 << 16, io::stdin().lock());
    each_line(&mut input, |number, line, idle| {
        let decoded = match std::str::from_utf8(line).map(|text| (text, candump::parse_line(text))) {
            Ok((text, Ok(Some(record)))) => {
                // A line already in cansend/-L form is echoed as it came; columns are rewritten.
                let echo = (style != Style::Json && text.contains('#')).then(|| text.trim());
                let input = Input { record: &record, text: echo, keys: keys.as_ref() };
                decode_record(&mut out, Some(map), bus, input, &mut tally, style)
            }
            Ok((_, Ok(None))) => Ok(()),
            Ok((_, Err(error))) => {
                tally.unreadable += 1;
                eprintln!("line {number}: {error}");
                Ok(())
            }
            Err(_) => {
                tally.unreadable += 1;
                eprintln!("line {number}: not UTF-8 text (counted, not decoded)");
                Ok(())
            }
        };
        decoded?;
        if idle {
            out.flush()?;
        }
        Ok(())
    })?;
    out.flush()?;
    eprintln!("{}", tally.summary());
    Ok(ExitCode::SUCCESS)
}

/// Calls `each` for every line of `input` (without its `\n` or `\r\n`), with its number and
/// whether nothing more is waiting after it; lines are read in place from the reader's buffer,
/// only one that straddles two reads is copied.
fn each_line(input: &mut impl BufRead, mut each: impl FnMut(usize, &[u8], bool) -> Result<()>) -> Result<()> {
    let mut straddling = Vec::new();
    let mut number = 0usize;
    loop {
        let buffer = input.fill_buf().context("reading stdin")?;
        if buffer.is_empty() {
            if !straddling.is_empty() {
                number += 1;
                each(number, trim_newline(&straddling), true)?;
            }
            return Ok(());
        }
        let Some(end) = buffer.iter().position(|&b| b == b'\n') else {
            straddling.extend_from_slice(buffer);
            let taken = buffer.len();
            input.consume(taken);
            continue;
        };
        number += 1;
        let idle = end + 1 == buffer.len();
        if straddling.is_empty() {
            each(number, trim_newline(&buffer[..end]), idle)?;
        } else {
            straddling.extend_from_slice(&buffer[..end]);
            each(number, trim_newline(&straddling), idle)?;
            straddling.clear();
        }
        input.consume(end + 1);
    }
}

fn trim_newline(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\r").unwrap_or(line)
}

fn encode(map: &ChannelMap, assignments: &[String], strict: bool) -> Result<ExitCode> {
    let mut payloads: Vec<Option<[u8; 64]>> = vec![None; map.messages.len()];
    for assignment in assignments {
        let (target, value) = assignment
            .split_once('=')
            .with_context(|| format!("'{assignment}' is not NAME=VALUE (hint: helm.rudder=15)"))?;
        let value = parse_value(value).with_context(|| {
            format!("'{value}' in '{assignment}' is not a number (hint: 12.5, true, false)")
        })?;
        let (signal, physical) = resolve_target(map, target, value, strict)?;
        let message = map.signals[signal].message;
        if map.messages[message].decode_only {
            bail!(
                "message {} is decode-only (overlapping_signals): its signals share bits, so no frame of it can be encoded (hint: decode it with `map decode`)",
                map.messages[message].name
            );
        }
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
fn resolve_target(map: &ChannelMap, target: &str, value: f64, strict: bool) -> Result<(usize, f64)> {
    if let Some(signal) =
        map.signals.iter().position(|s| s.channel.is_some_and(|c| map.role_of(c).spec().name == target))
    {
        let channel = map.signals[signal].channel.expect("matched on a channel");
        let (low, high) = map.engineering_range(channel);
        let clamped = value.clamp(low, high);
        if clamped != value {
            let unit = map.role_of(channel).spec().unit;
            let range = format!("{}..{} {unit}", number(low), number(high));
            if strict {
                bail!(
                    "{target}={} is outside its range {range} (hint: without --strict it is clamped to the range)",
                    number(value)
                );
            }
            eprintln!(
                "warning: {target}={} is outside its range {range}: encoded as {}",
                number(value),
                number(clamped)
            );
        }
        return Ok((signal, map.physical_value(channel, clamped)));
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
