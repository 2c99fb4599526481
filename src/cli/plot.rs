//! `hilbridge plot SOURCE --channels a,b,c [-o chart.svg]`: a strip chart like the seeds'
//! eight-channel recorder, from a recording directory (`cycles.bin` columns), a `sim run` CSV,
//! or a candump log decoded through a profile (roles, quantities or `message.signal`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};

use hilbridge::candump;
use hilbridge::chart::{self, Channel};
use hilbridge::profile::{ChannelMap, Lookup};
use hilbridge::record;

/// Options of `hilbridge plot`.
#[derive(Debug, clap::Args)]
pub(super) struct PlotOptions {
    /// A recording directory, a `sim run` CSV, or a candump log (with --profile).
    pub source: PathBuf,
    /// The channels, comma-separated: column names (directory, CSV) or roles, quantities and
    /// message.signal names (log); `*`, `?` and `[...]` match several, as in
    /// `'analog.helm.*'` or `'daq_*.rudder'`.
    #[arg(long, value_delimiter = ',', required_unless_present = "list")]
    pub channels: Vec<String>,
    /// List the channels the source has (and --profile gives a log), one per line, and draw
    /// nothing.
    #[arg(long)]
    pub list: bool,
    /// The profile that decodes a candump log.
    #[arg(long, value_parser = super::run::CHANNEL_MAPS)]
    pub profile: Option<PathBuf>,
    /// The chart: SVG, or PNG by its extension.
    #[arg(short, long, default_value = "chart.svg")]
    pub output: PathBuf,
    /// Replace the chart file if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Samples on a shared time axis, one series per channel.
struct Series {
    time_s: Vec<f64>,
    values: Vec<Vec<f64>>,
    units: Vec<String>,
}

pub(super) fn run(options: PlotOptions) -> Result<ExitCode> {
    let map = options.profile.as_deref().map(super::map::load).transpose()?;
    let available = available_channels(&options.source, map.as_ref())?;
    if options.list {
        for name in &available {
            out!("{name}")?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    let names = expand(&options.channels, &available)?;
    let recording = ["cycles.bin", "bus.log", "commands.log"].map(|f| options.source.join(f));
    let mut inputs: Vec<&Path> = vec![&options.source];
    inputs.extend(recording.iter().map(PathBuf::as_path));
    inputs.extend(options.profile.as_deref());
    super::output::check(&inputs, &[&options.output], options.force)?;
    let Some(format) = chart::Format::of(&options.output) else {
        let extension = options.output.extension().unwrap_or_default().to_string_lossy();
        bail!(
            "{}: charts are written as SVG or PNG, not '{extension}' (hint: -o chart.svg or -o chart.png)",
            options.output.display()
        )
    };
    let series = if options.source.join("cycles.bin").is_file() {
        from_recording(&options.source, &names)?
    } else if options.source.extension().is_some_and(|e| e == "csv") {
        from_csv(&options.source, &names)?
    } else {
        from_log(&options.source, map.as_ref().expect("a log's channels need the map"), &names)?
    };
    let channels: Vec<Channel> = names
        .iter()
        .zip(&series.values)
        .zip(&series.units)
        .map(|((name, samples), unit)| Channel { name, unit, samples })
        .collect();
    let title = options.source.display().to_string();
    let bytes = chart::strip_chart(format, &title, &series.time_s, &channels)?;
    super::output::write_file(&options.output, &bytes)?;
    out!("{}: {} channels, {} samples", options.output.display(), channels.len(), series.time_s.len())?;
    Ok(ExitCode::SUCCESS)
}

/// Every channel name a source offers, in its order: a recording's columns, a CSV's header,
/// or for a candump log each signal's `message.signal` and the role it feeds.
fn available_channels(source: &Path, map: Option<&ChannelMap>) -> Result<Vec<String>> {
    if source.join("cycles.bin").is_file() {
        let recorded = record::read_recording(source).map_err(anyhow::Error::msg)?;
        return Ok(recorded.header.layout.columns);
    }
    if source.extension().is_some_and(|e| e == "csv") {
        let text =
            std::fs::read_to_string(source).with_context(|| format!("cannot read {}", source.display()))?;
        return Ok(text.lines().next().unwrap_or_default().split(',').map(str::to_owned).collect());
    }
    let map = map.with_context(|| {
        format!(
            "{} is a candump log: it needs --profile to decode it (hint: --profile utnrs-cab)",
            source.display()
        )
    })?;
    let mut names = Vec::new();
    for signal in &map.signals {
        names.push(format!("{}.{}", map.messages[signal.message].name, signal.name));
        names.extend(signal.channel.map(|c| map.role_of(c).spec().name.to_owned()));
    }
    Ok(names)
}

/// The channels asked for, each glob pattern replaced by every available name it matches.
fn expand(patterns: &[String], available: &[String]) -> Result<Vec<String>> {
    let mut names = Vec::new();
    for pattern in patterns {
        if !pattern.contains(['*', '?', '[']) {
            names.push(pattern.clone());
            continue;
        }
        let glob = glob::Pattern::new(pattern)
            .with_context(|| format!("--channels '{pattern}' is not a pattern"))?;
        let matched: Vec<&String> = available.iter().filter(|name| glob.matches(name)).collect();
        if matched.is_empty() {
            bail!("--channels '{pattern}' matches no channel (hint: plot --list shows them)");
        }
        names.extend(matched.into_iter().filter(|m| !names.contains(m)).cloned().collect::<Vec<_>>());
    }
    Ok(names)
}

fn unknown(name: &str, known: &[String]) -> anyhow::Error {
    let near: Vec<&str> = known
        .iter()
        .filter(|k| k.contains(name) || name.contains(k.as_str()))
        .map(String::as_str)
        .take(6)
        .collect();
    let hint = if near.is_empty() {
        known.iter().take(12).map(String::as_str).collect::<Vec<_>>().join(", ")
    } else {
        near.join(", ")
    };
    anyhow::anyhow!("no channel '{name}' (hint: {hint})")
}

fn from_recording(dir: &Path, names: &[String]) -> Result<Series> {
    let record::Recorded { header, rows, .. } = record::read_recording(dir).map_err(anyhow::Error::msg)?;
    check_recorded_layout(dir, &header)?;
    let columns = &header.layout.columns;
    let at: Vec<usize> = names
        .iter()
        .map(|n| columns.iter().position(|c| c == n).ok_or_else(|| unknown(n, columns)))
        .collect::<Result<_>>()?;
    let tick = header.layout.column("tick").expect("a fixed column");
    if let Some(row) = rows.iter().position(|r| !r[tick].is_finite()) {
        bail!(
            "{}: row {}: its cycle {} is not a number (a damaged recording)",
            dir.join("cycles.bin").display(),
            row + 1,
            rows[row][tick]
        );
    }
    let units: Vec<String> = names.iter().map(|n| column_unit(n)).collect();
    let values = at
        .iter()
        .zip(&units)
        .map(|(&c, unit)| unwrapped(rows.iter().map(|r| r[c]).collect(), unit))
        .collect();
    Ok(Series { time_s: rows.iter().map(|r| r[tick] / header.rate_hz).collect(), values, units })
}

/// Checks that the profile the recording kept gives the recorded columns (a header that lost or
/// gained a column would shift every value under the next column's name); a recording that kept
/// no profile text is taken as it is.
fn check_recorded_layout(dir: &Path, header: &record::SessionHeader) -> Result<()> {
    let Some(text) = &header.profile_text else { return Ok(()) };
    let map = hilbridge::profile::parse_with(
        &header.profile,
        text,
        hilbridge::profile::Checks::WithoutActuatorBounds,
    )
    .map_err(|errors| anyhow::anyhow!("{}: the profile it kept does not load:\n{errors}", dir.display()))?;
    if record::CycleLayout::new(&map) != header.layout {
        bail!(
            "{}: its header's columns are not those of the profile it kept (a damaged recording: values would be drawn under other columns' names)",
            dir.join("cycles.bin").display()
        );
    }
    Ok(())
}

/// The unit of a recording's column: the role's or quantity's for a channel, the fixed columns'
/// own (η and ν in m, rad, m/s, rad/s; counts, codes, flags).
fn column_unit(column: &str) -> String {
    let state = [("_rad_s", "rad/s"), ("_m_s", "m/s"), ("_rad", "rad"), ("_m", "m"), ("_s", "s")];
    if let Some(name) = column.strip_prefix("state.") {
        return state.iter().find(|(suffix, _)| name.ends_with(suffix)).map_or("", |(_, u)| u).to_owned();
    }
    let fixed = match column {
        "tick" => Some("cycle"),
        "level" => Some("fraction"),
        "rx_count" | "tx_count" | "records_dropped" => Some("count"),
        "lifecycle" | "error_code" | "mode" | "down_mask" => Some("code"),
        "overran" | "parking_requested" => Some("flag"),
        _ if column.starts_with("bus_state.") => Some("code"),
        _ => None,
    };
    if let Some(unit) = fixed {
        return unit.to_owned();
    }
    let role = column.split_once('.').map(|(_, role)| role).and_then(hilbridge::roles::find);
    role.map_or("", |r| r.spec().unit).to_owned()
}

/// An angle that wraps (a heading through north, 359° → 1°) unwrapped into a continuous trace,
/// so it draws as a line, not as a block between the axis's ends.
fn unwrapped(mut samples: Vec<f64>, unit: &str) -> Vec<f64> {
    let turn = match unit {
        "deg" => 360.0,
        "rad" => std::f64::consts::TAU,
        _ => return samples,
    };
    let mut offset = 0.0;
    let mut previous: Option<f64> = None;
    for sample in samples.iter_mut().filter(|s| s.is_finite()) {
        let raw = *sample;
        if let Some(last) = previous {
            let jump = raw - last;
            if jump > 0.75 * turn {
                offset -= turn;
            } else if jump < -0.75 * turn {
                offset += turn;
            }
        }
        previous = Some(raw);
        *sample = raw + offset;
    }
    samples
}

/// The unit of a `sim run` CSV column of either scenario kind ("" for another CSV's column).
fn scenario_unit(column: &str) -> &'static str {
    let tables: [&[(&str, &str)]; 2] = [&hilbridge::scenario::COLUMNS, &hilbridge::scenario::rov::COLUMNS];
    tables.iter().flat_map(|t| t.iter()).find(|(name, _)| *name == column).map_or("", |(_, unit)| unit)
}

fn from_csv(path: &Path, names: &[String]) -> Result<Series> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    let columns: Vec<String> = lines.next().unwrap_or_default().split(',').map(str::to_owned).collect();
    let at: Vec<usize> = names
        .iter()
        .map(|n| columns.iter().position(|c| c == n).ok_or_else(|| unknown(n, &columns)))
        .collect::<Result<_>>()?;
    let mut series = Series {
        time_s: Vec::new(),
        values: vec![Vec::new(); at.len()],
        units: names.iter().map(|n| scenario_unit(n).to_owned()).collect(),
    };
    for (index, line) in lines.enumerate() {
        let fields: Vec<f64> = line.split(',').map(|f| f.trim().parse().unwrap_or(f64::NAN)).collect();
        let Some(&time) = fields.first() else { continue };
        if !time.is_finite() {
            bail!("{}:{}: its time {time} is not a finite time (a damaged file)", path.display(), index + 2);
        }
        if fields.len() != columns.len() {
            eprintln!(
                "{}:{}: {} fields, not {}; skipped",
                path.display(),
                index + 2,
                fields.len(),
                columns.len()
            );
            continue;
        }
        series.time_s.push(time);
        for (values, &c) in series.values.iter_mut().zip(&at) {
            values.push(fields[c]);
        }
    }
    series.values =
        series.values.into_iter().zip(&series.units).map(|(v, unit)| unwrapped(v, unit)).collect();
    Ok(series)
}

/// A channel of a log: which message and signal carries it, and how to read it.
struct LogChannel {
    message: usize,
    signal: usize,
    channel: Option<hilbridge::profile::Channel>,
    unit: String,
}

/// A log channel by role or quantity (engineering values in the role's unit) or by
/// `message.signal` (physical values in the signal's own unit).
fn log_channel(map: &ChannelMap, name: &str) -> Result<LogChannel> {
    for (index, signal) in map.signals.iter().enumerate() {
        let full = format!("{}.{}", map.messages[signal.message].name, signal.name);
        let role = signal.channel.map(|c| map.role_of(c).spec());
        if full == name || role.is_some_and(|r| r.name == name) {
            let by_signal = full == name;
            let unit = match role {
                Some(role) if !by_signal => role.unit.to_owned(),
                _ => signal.unit.clone(),
            };
            let channel = if by_signal { None } else { signal.channel };
            return Ok(LogChannel { message: signal.message, signal: index, channel, unit });
        }
    }
    let known: Vec<String> =
        map.signals.iter().filter_map(|s| s.channel.map(|c| map.role_of(c).spec().name.to_owned())).collect();
    Err(unknown(name, &known))
}

fn from_log(path: &Path, map: &ChannelMap, names: &[String]) -> Result<Series> {
    let channels: Vec<LogChannel> = names.iter().map(|n| log_channel(map, n)).collect::<Result<_>>()?;
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut series = Series {
        time_s: Vec::new(),
        values: vec![Vec::new(); channels.len()],
        units: channels.iter().map(|c| c.unit.clone()).collect(),
    };
    let mut current: Vec<f64> = channels.iter().map(|_| f64::NAN).collect();
    let mut first = None::<f64>;
    let mut unreadable = 0;
    let lines = candump::readable_lines(&text, |number, error| {
        eprintln!("{}:{number}: {error}; skipped", path.display());
        unreadable += 1;
    });
    for (_, record) in lines {
        let Lookup::Found(message) = map.find(None, record.frame.id()) else { continue };
        let mut touched = false;
        for (value, channel) in current.iter_mut().zip(&channels).filter(|(_, c)| c.message == message) {
            let physical = map.signals[channel.signal].codec.decode(record.frame.padded());
            *value = channel.channel.map_or(physical, |c| map.engineering_value(c, physical));
            touched = true;
        }
        if touched {
            let at = record.timestamp.map_or(series.time_s.len() as f64, |t| t.as_secs_f64());
            series.time_s.push(at - *first.get_or_insert(at));
            for (values, value) in series.values.iter_mut().zip(&current) {
                values.push(*value);
            }
        }
    }
    if unreadable > 0 {
        eprintln!("{unreadable} unreadable line(s) skipped");
    }
    series.values =
        series.values.into_iter().zip(&series.units).map(|(v, unit)| unwrapped(v, unit)).collect();
    Ok(series)
}
