//! The debrief's reading of the station's recordings: the folder's list (each by its date, its
//! profile and its vehicle), and one recording opened for playing back: its channels named as
//! the live station names them (from the profile the session kept), where each widget's value
//! lies in a row, the instructor's commands and the lifecycle's and mode's changes to mark on
//! a timeline, and a depth overview of the whole dive. The rows themselves are read in pieces
//! ([`crate::record::pieces::RowFile`]) as the page asks for them; nothing re-runs the rig.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::view::{Channels, NamedValue, Reading, error_code_names, readable};
use crate::cycle::Command;
use crate::profile::{ChannelMap, Checks};
use crate::record::pieces::RowFile;
use crate::record::{CycleLayout, SessionHeader};
use crate::rig::RigInfo;

/// The most recordings the list holds.
pub const MAX_LISTED: usize = 500;

/// The most marks of the lifecycle and the mode a summary holds (the commands are all kept).
pub const MAX_MARKS: usize = 5000;

/// The most points of the depth overview.
pub const OVERVIEW_POINTS: u64 = 1200;

/// One recording of the folder, as the list shows it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Entry {
    /// Its folder's name, what the other routes take.
    pub name: String,
    /// When it started, UTC (RFC 3339), if that can be told.
    pub started: Option<String>,
    /// The channel map's file name.
    pub profile: String,
    /// The vehicle profile's file name.
    pub vehicle: String,
    /// The vehicle's kind, if the recording kept its profile.
    pub vehicle_kind: Option<&'static str>,
    /// Cycles per second.
    pub rate_hz: f64,
    /// Whole rows.
    pub cycles: u64,
    /// Its length, s.
    pub duration_s: f64,
    /// The rig records into it now.
    pub recording_now: bool,
    /// Why it cannot be played, if it cannot.
    pub error: Option<String>,
}

/// Where each thing the page shows lies in a row.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Columns {
    /// Values per row.
    pub width: usize,
    /// The cycle.
    pub tick: usize,
    /// The lifecycle's code (starting 0, ready 1, armed 2, fault 3, parking 4).
    pub lifecycle: usize,
    /// The mode's value (normal 0, freeze 1, zero 2).
    pub mode: usize,
    /// The status frame's error code.
    pub error_code: usize,
    /// North, east and down, m; yaw, rad.
    pub north: usize,
    /// East, m.
    pub east: usize,
    /// Down, m.
    pub down: usize,
    /// Yaw, rad.
    pub yaw: usize,
    /// Each `[[output]]`, in the channels' order.
    pub outputs: Vec<usize>,
    /// Each `[[motion_axis]]`.
    pub axes: Vec<usize>,
    /// Each `[[lamp]]`.
    pub lamps: Vec<usize>,
    /// Each of the channels' readings (what the strip chart plots).
    pub readings: Vec<usize>,
    /// Each bus's state code (active 0, passive 1, bus-off 2, down 3).
    pub buses: Vec<usize>,
}

/// A change of the lifecycle or the mode, for the timeline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Mark {
    /// The first cycle of the change.
    pub tick: u64,
    /// `lifecycle` or `mode`.
    pub kind: &'static str,
    /// What it changed to, in words (a fault with its code's name).
    pub text: String,
}

/// An instructor's command, with the cycle it was applied at.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RecordedCommand {
    /// The cycle.
    pub tick: u64,
    /// The command, as `POST /api/command` takes it.
    #[serde(flatten)]
    pub command: Command,
}

/// The dive's depth over its whole length, a point every few cycles.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Overview {
    /// Each point's cycle.
    pub tick: Vec<u64>,
    /// Depth, m.
    pub depth_m: Vec<f64>,
}

/// One recording opened for the debrief (`GET /api/recordings/NAME`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// What the list says of it.
    pub entry: Entry,
    /// The first row's cycle.
    pub first_tick: u64,
    /// The last row's cycle.
    pub last_tick: u64,
    /// Bytes of a row cut off at its end.
    pub torn_bytes: u64,
    /// Its channels, as the live station names them; the readings are the recorded dials,
    /// motion axes and control inputs.
    pub channels: Channels,
    /// Where they lie in a row.
    pub columns: Columns,
    /// The instructor's commands (the DIS gateway's contact updates left out).
    pub commands: Vec<RecordedCommand>,
    /// The lifecycle's and the mode's changes, oldest first.
    pub marks: Vec<Mark>,
    /// Changes beyond [`MAX_MARKS`], not listed.
    pub marks_left_off: u64,
    /// The depth over the whole dive.
    pub overview: Overview,
    /// The bridge's error codes by name, for a fault's code.
    pub error_codes: Vec<NamedValue>,
}

/// The folder of recording `name` under `recordings`: a plain name (no separator, not hidden,
/// no control character) of a folder there, never a link to elsewhere.
pub fn folder_of(recordings: &Path, name: &str) -> Result<PathBuf, String> {
    let plain = !name.is_empty()
        && name.len() <= 255
        && !name.starts_with('.')
        && !name.chars().any(|c| c == '/' || c == '\\' || c.is_control());
    let dir = recordings.join(name);
    let is_folder = plain && std::fs::symlink_metadata(&dir).is_ok_and(|m| m.is_dir());
    if !is_folder {
        return Err(format!(
            "no recording {name:?} in {} (hint: GET /api/recordings lists them)",
            recordings.display()
        ));
    }
    Ok(dir)
}

/// The recordings of `folder` (its folders holding a `cycles.bin`), newest first; `now` is
/// where the rig records at present.
pub fn entries(folder: &Path, now: Option<&Path>) -> Vec<Entry> {
    let Ok(listing) = std::fs::read_dir(folder) else { return Vec::new() };
    let mut entries: Vec<Entry> = listing
        .filter_map(Result::ok)
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .filter(|e| e.path().join("cycles.bin").is_file())
        .take(MAX_LISTED)
        .filter_map(|e| Some(entry(&e.path(), e.file_name().to_str()?, now)))
        .collect();
    entries.sort_by(|a, b| b.started.cmp(&a.started).then_with(|| b.name.cmp(&a.name)));
    entries
}

/// What the list says of the recording in `dir`.
fn entry(dir: &Path, name: &str, now: Option<&Path>) -> Entry {
    let recording_now = now.is_some_and(|now| now == dir);
    match RowFile::open(dir) {
        Ok(file) => described(dir, name, &file, recording_now),
        Err(error) => Entry {
            name: name.to_owned(),
            started: started(dir, name, None),
            profile: String::new(),
            vehicle: String::new(),
            vehicle_kind: None,
            rate_hz: 0.0,
            cycles: 0,
            duration_s: 0.0,
            recording_now,
            error: Some(error),
        },
    }
}

fn described(dir: &Path, name: &str, file: &RowFile, recording_now: bool) -> Entry {
    let header = file.header();
    let file_name =
        |path: &str| Path::new(path).file_name().map_or(path.into(), |n| n.to_string_lossy().into_owned());
    let kind = header
        .vehicle_text
        .as_deref()
        .and_then(|text| crate::vehicle::registry::kind_of(&header.vehicle, text).ok())
        .map(|k| k.name);
    Entry {
        name: name.to_owned(),
        started: started(dir, name, Some(file.rows() as f64 / header.rate_hz)),
        profile: file_name(&header.profile),
        vehicle: file_name(&header.vehicle),
        vehicle_kind: kind,
        rate_hz: header.rate_hz,
        cycles: file.rows(),
        duration_s: file.rows() as f64 / header.rate_hz,
        recording_now,
        error: None,
    }
}

/// When a recording started: the date of its folder's name (`station-20261224T065003Z`, as
/// the station and `run --record-into` name them), else its first frame's time in `bus.log`,
/// else its `cycles.bin`'s last change less its length.
fn started(dir: &Path, name: &str, duration_s: Option<f64>) -> Option<String> {
    let rfc3339 = |at: std::time::SystemTime| humantime::format_rfc3339_seconds(at).to_string();
    if let Some(at) = dated_name(name) {
        return Some(rfc3339(at));
    }
    if let Some(at) = first_frame_time(&dir.join("bus.log")) {
        return Some(rfc3339(at));
    }
    let changed = std::fs::metadata(dir.join("cycles.bin")).and_then(|m| m.modified()).ok()?;
    let length = std::time::Duration::try_from_secs_f64(duration_s.unwrap_or(0.0)).unwrap_or_default();
    Some(rfc3339(changed.checked_sub(length).unwrap_or(changed)))
}

/// The time in a folder name `PREFIX-YYYYMMDDTHHMMSSZ` (or with `-N` after it).
fn dated_name(name: &str) -> Option<std::time::SystemTime> {
    let stamp =
        name.split('-').find(|part| part.len() == 16 && part.ends_with('Z') && part.as_bytes()[8] == b'T')?;
    let (d, t) = (&stamp[..8], &stamp[9..15]);
    let text = format!("{}-{}-{}T{}:{}:{}Z", &d[..4], &d[4..6], &d[6..], &t[..2], &t[2..4], &t[4..]);
    humantime::parse_rfc3339(&text).ok()
}

/// The time of the first line of a candump log, `(SECONDS.MICROS) IFACE FRAME`.
fn first_frame_time(bus_log: &Path) -> Option<std::time::SystemTime> {
    use std::io::BufRead;
    let file = std::fs::File::open(bus_log).ok()?;
    let mut line = String::new();
    std::io::Read::take(std::io::BufReader::new(file), 256).read_line(&mut line).ok()?;
    let seconds: f64 = line.strip_prefix('(')?.split(')').next()?.parse().ok()?;
    let since = std::time::Duration::try_from_secs_f64(seconds).ok()?;
    std::time::UNIX_EPOCH.checked_add(since)
}

/// Opens recording `name` in `dir` for the debrief: its channels from the profile it kept,
/// its commands, and one pass over its rows for the marks and the overview.
pub fn open(dir: &Path, name: &str, now: Option<&Path>) -> Result<Summary, String> {
    let file = RowFile::open(dir)?;
    let header = file.header();
    let (map, vehicle) = kept_profiles(dir, header)?;
    let mut channels = Channels::of(&map, &RigInfo::of_session(&map, vehicle.as_ref(), header.rate_hz));
    let (readings, reading_columns) = readings(&map, &header.layout);
    channels.readings = readings;
    let columns = columns(&header.layout, reading_columns);
    let commands = crate::rig::recording::read_commands(dir, vehicle.failures())?
        .commands
        .into_iter()
        .filter(|(_, command)| !command.is_internal())
        .map(|(tick, command)| RecordedCommand { tick, command })
        .collect();
    let pass = pass(&file, &columns, &channels)?;
    Ok(Summary {
        entry: described(dir, name, &file, now.is_some_and(|now| now == dir)),
        first_tick: pass.first_tick,
        last_tick: pass.last_tick,
        torn_bytes: file.torn_bytes(),
        channels,
        columns,
        commands,
        marks: pass.marks,
        marks_left_off: pass.marks_left_off,
        overview: pass.overview,
        error_codes: error_code_names(0.0, 255.0),
    })
}

/// The channel map and the vehicle the session kept in its header, checked to give the
/// recorded columns.
fn kept_profiles(
    dir: &Path,
    header: &SessionHeader,
) -> Result<(ChannelMap, Box<dyn crate::dynamics::VehicleModel>), String> {
    let at = dir.join("cycles.bin");
    let hint = "(hint: a recording made before recordings kept their profiles; `hilbridge plot` draws it)";
    let (Some(profile), Some(vehicle)) = (&header.profile_text, &header.vehicle_text) else {
        return Err(format!("{}: it kept no profile texts {hint}", at.display()));
    };
    let map = crate::profile::parse_with(&header.profile, profile, Checks::WithoutActuatorBounds)
        .map_err(|errors| format!("{}: the profile it kept does not load: {errors}", at.display()))?;
    if CycleLayout::new(&map) != header.layout {
        return Err(format!(
            "{}: its columns are not those of the profile it kept (hint: a damaged recording)",
            at.display()
        ));
    }
    let vehicle =
        crate::vehicle::registry::build(&header.vehicle, vehicle, crate::dynamics::Integrator::default())
            .map_err(|error| format!("{}: the vehicle it kept does not load: {error}", at.display()))?;
    Ok((map, vehicle))
}

/// What the strip chart can plot of a recording: each dial as sent (not the status fields),
/// each motion axis, each control input after calibration; and their columns.
fn readings(map: &ChannelMap, layout: &CycleLayout) -> (Vec<Reading>, Vec<usize>) {
    let column = |name: String| layout.column(&name).expect("the layout is the map's");
    let dials = (map.outputs.iter())
        .filter(|o| !o.quantity.spec().name.starts_with("status."))
        .map(|o| (o.quantity.spec(), o.label.clone(), format!("output.{}", o.quantity.spec().name)));
    let axes = map
        .axes
        .iter()
        .map(|a| (a.quantity.spec(), a.label.clone(), format!("axis.{}", a.quantity.spec().name)));
    let controls = (map.analogs.iter()).map(|a| {
        let spec = a.role.spec();
        (spec, Some(format!("control: {}", readable(spec.name))), format!("analog.{}", spec.name))
    });
    dials
        .chain(axes)
        .chain(controls)
        .map(|(spec, label, name)| {
            let reading = Reading {
                quantity: spec.name,
                label: label.unwrap_or_else(|| readable(spec.name)),
                unit: spec.unit,
                description: spec.description,
            };
            (reading, column(name))
        })
        .unzip()
}

fn columns(layout: &CycleLayout, readings: Vec<usize>) -> Columns {
    let fixed = |name: &str| layout.column(name).expect("a checked header has the fixed and state columns");
    let family = |prefix: &str| {
        (layout.columns.iter().enumerate()).filter(|(_, c)| c.starts_with(prefix)).map(|(i, _)| i).collect()
    };
    Columns {
        width: layout.width(),
        tick: fixed("tick"),
        lifecycle: fixed("lifecycle"),
        mode: fixed("mode"),
        error_code: fixed("error_code"),
        north: fixed("state.north_m"),
        east: fixed("state.east_m"),
        down: fixed("state.down_m"),
        yaw: fixed("state.yaw_rad"),
        outputs: family("output."),
        axes: family("axis."),
        lamps: family("lamp."),
        readings,
        buses: family("bus_state."),
    }
}

/// What one pass over the rows finds.
struct Pass {
    first_tick: u64,
    last_tick: u64,
    marks: Vec<Mark>,
    marks_left_off: u64,
    overview: Overview,
}

/// One pass over every row: the first and last cycle, each change of the lifecycle and the
/// mode, and the overview's depths.
fn pass(file: &RowFile, columns: &Columns, channels: &Channels) -> Result<Pass, String> {
    let stride = file.rows().div_ceil(OVERVIEW_POINTS).max(1);
    let mode_names = channels.outputs.iter().find(|d| d.quantity == "status.mode").map(|d| d.values.clone());
    let mut found = Pass {
        first_tick: 0,
        last_tick: 0,
        marks: Vec::new(),
        marks_left_off: 0,
        overview: Overview::default(),
    };
    let mut before: Option<(f64, f64)> = None;
    file.pass(|index, row| {
        let tick = row[columns.tick] as u64;
        if index == 0 {
            found.first_tick = tick;
        }
        found.last_tick = tick;
        if index % stride == 0 {
            found.overview.tick.push(tick);
            found.overview.depth_m.push(row[columns.down]);
        }
        let now = (row[columns.lifecycle], row[columns.mode]);
        let changes = [
            (before.is_none_or(|b| b.0 != now.0), "lifecycle"),
            (before.is_some_and(|b| b.1 != now.1), "mode"),
        ];
        for (_, kind) in changes.into_iter().filter(|(changed, _)| *changed) {
            if found.marks.len() >= MAX_MARKS {
                found.marks_left_off += 1;
                continue;
            }
            let text = match kind {
                "lifecycle" => lifecycle_words(now.0, row[columns.error_code]),
                _ => mode_words(now.1, mode_names.as_deref()),
            };
            found.marks.push(Mark { tick, kind, text });
        }
        before = Some(now);
    })?;
    Ok(found)
}

/// A lifecycle code in words; a fault with its error code's number and name.
fn lifecycle_words(code: f64, error_code: f64) -> String {
    match code as u8 {
        0 => "starting".into(),
        1 => "ready".into(),
        2 => "armed".into(),
        3 => {
            let name = crate::cycle::bridge::error_code::name(error_code as u8).unwrap_or("unknown");
            format!("fault {error_code}: {name}")
        }
        4 => "parking".into(),
        _ => format!("lifecycle {code}"),
    }
}

/// A mode in the profile's words (its `status.mode` value table), else the bridge's.
fn mode_words(value: f64, names: Option<&[NamedValue]>) -> String {
    let named = names.and_then(|names| names.iter().find(|n| n.value == value)).map(|n| n.name.clone());
    let own = match value as u8 {
        0 => "normal",
        1 => "freeze",
        2 => "zero",
        _ => "unknown",
    };
    format!("mode {}", named.unwrap_or_else(|| own.to_owned()))
}

#[cfg(test)]
mod tests;
