//! `hilbridge replay DIR`: a recorded session re-run offline as fast as it goes, every frame and
//! cycle row checked bit for bit against the recording; `--onto NAME=TRANSPORT` instead plays
//! the rig's recorded frames (a recording directory or any candump log) onto buses in real time.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

use hilbridge::candump;
use hilbridge::profile::Checks;
use hilbridge::record;
use hilbridge::rig::Plan;
use hilbridge::rig::recording::read_commands;
use hilbridge::rig::replay::{self, ReplayBus, StreamedFrames};
use hilbridge::transport::{AnyTransport, CanTransport, TransportSpec};

/// Options of `hilbridge replay`.
#[derive(Debug, clap::Args)]
pub(super) struct ReplayOptions {
    /// The recording directory (`run --record DIR`), or with --onto any candump log.
    pub source: PathBuf,
    /// The channel map (default: the one recorded in the header).
    #[arg(long, value_parser = super::run::CHANNEL_MAPS)]
    pub profile: Option<PathBuf>,
    /// The vehicle profile (default: the one recorded in the header): a path, or `utnrs` or
    /// `sub300`.
    #[arg(long, value_parser = super::run::VEHICLES)]
    pub vehicle: Option<PathBuf>,
    /// Play the recorded rig frames of interface NAME onto TRANSPORT in real time, NAME=TRANSPORT
    /// (repeatable), instead of checking the recording.
    #[arg(long)]
    pub onto: Vec<String>,
    /// With --onto: a gap between two frames longer than this is not waited out but skipped,
    /// with a warning (a log joined from two sessions, or a damaged timestamp), s.
    #[arg(long, default_value_t = 10.0, requires = "onto", value_parser = super::seconds)]
    pub max_gap_s: f64,
}

pub(super) fn run(options: ReplayOptions) -> Result<ExitCode> {
    if !options.onto.is_empty() {
        return play_onto(&options.source, &options.onto, options.max_gap_s);
    }
    let dir = &options.source;
    let cycles = dir.join("cycles.bin");
    if !cycles.is_file() {
        bail!(
            "{} has no cycles.bin (hint: replay checks a directory written by `hilbridge run --record DIR`; to play a candump log onto a bus use --onto NAME=TRANSPORT)",
            dir.display()
        );
    }
    // The profile compiles without its slowest check, the Stewart platform's actuator bounds,
    // so the replay starts at once. One helper thread reads `bus.log` while the replay takes its
    // frames, then runs the complete check (a profile that fails it is refused as before): one
    // thread, not two, so that the replay keeps a core to itself on a two-core machine. The
    // rows of `cycles.bin` are read as the replay takes them.
    let (header, pending_rows) = record::open_recording(dir).map_err(anyhow::Error::msg)?;
    let (profile, vehicle) = (options.profile.as_deref(), options.vehicle.as_deref());
    let complete = || Plan::from_header(&header, profile, vehicle);
    let bus_log = dir.join("bus.log");
    std::thread::scope(|scope| {
        let (chunks, frames) = std::sync::mpsc::channel();
        let (bus_log, interfaces) = (&bus_log, &header.interfaces);
        let helper =
            std::thread::Builder::new().name("hilbridge-reader".into()).spawn_scoped(scope, move || {
                let torn_line =
                    record::read_bus_log_in_chunks(bus_log, interfaces, LOG_CHUNK_FRAMES, |chunk| {
                        chunks.send(chunk).is_ok()
                    });
                drop(chunks);
                (torn_line, complete())
            })?;
        let plan = match Plan::from_header_with(&header, profile, vehicle, Checks::WithoutActuatorBounds) {
            Ok(plan) => plan,
            Err(error) => return Err(complete().err().unwrap_or(error).into()),
        };
        let log = read_commands(dir, plan.vehicle.failures()).map_err(anyhow::Error::msg)?;
        if let Some(line) = log.torn_line {
            eprintln!(
                "warning: {}:{line}: cut off before its end (the session was killed or lost power); left out",
                dir.join(hilbridge::rig::recording::COMMANDS_FILE).display()
            );
        }
        let commands = log.commands;
        let buses = plan.map.buses.len();
        let mut bridge = plan.bridge((0..buses).map(|_| ReplayBus::default()).collect());
        let started = Instant::now();
        let mut rows = pending_rows.rows(&header);
        let outcome =
            replay::replay(&mut bridge, &header.layout, &mut rows, StreamedFrames::new(frames), &commands);
        let wall = started.elapsed().as_secs_f64();
        let torn_bytes = rows.finish().map_err(anyhow::Error::msg)?;
        let (torn_line, checked) =
            helper.join().map_err(|_| anyhow::anyhow!("reading bus.log or checking the profile panicked"))?;
        warn_of_torn_ends(dir, torn_line.map_err(anyhow::Error::msg)?, torn_bytes);
        checked?;
        report(outcome, header.rate_hz, wall)
    })
}

/// Frames of `bus.log` handed to the replay at a time: a few cycles' worth, so that it starts
/// on the first lines read.
const LOG_CHUNK_FRAMES: usize = 256;

/// Says which file of a recording was cut off by a kill, and where.
fn warn_of_torn_ends(dir: &Path, torn_line: Option<usize>, torn_bytes: usize) {
    if let Some(line) = torn_line {
        eprintln!(
            "warning: {}:{line}: cut off before its end (the session was killed or lost power); left out",
            dir.join("bus.log").display()
        );
    }
    if torn_bytes > 0 {
        eprintln!(
            "warning: {}: its last row is cut off after {torn_bytes} bytes (the session was killed or lost power); left out",
            dir.join("cycles.bin").display()
        );
    }
}

/// Prints the replay's result: its speed and counts, or the first difference (exit 1).
fn report(
    outcome: Result<replay::ReplayReport, Box<replay::Difference>>,
    rate_hz: f64,
    wall: f64,
) -> Result<ExitCode> {
    match outcome {
        Ok(report) => {
            if let Some(tick) = report.ends_early_at {
                eprintln!(
                    "warning: the recording ends early at cycle {tick} (the session was killed or lost power before it was written out); the {} cycles before it are replayed",
                    report.cycles
                );
            }
            let simulated = report.cycles as f64 / rate_hz;
            out!(
                "replayed {} cycles ({simulated:.1} s simulated) in {wall:.2} s, {:.0}× real time: {} frames read, {} frames written and every cycle row identical to the recording",
                report.cycles,
                simulated / wall.max(1e-9),
                report.frames_read,
                report.frames_written
            )?;
            Ok(ExitCode::SUCCESS)
        }
        Err(difference) => {
            out!("first difference: {difference}")?;
            Ok(ExitCode::from(1))
        }
    }
}

/// Plays the frames of a log onto transports at the pace of their timestamps. From a recording
/// directory only the rig's frames go out (what the bridge wrote is left out); from a plain
/// candump log every frame of the named interfaces. Lines that do not parse are reported with
/// their number and skipped.
fn play_onto(source: &Path, onto: &[String], max_gap_s: f64) -> Result<ExitCode> {
    let mut targets = Vec::new();
    for pair in onto {
        let (name, spec) = pair.split_once('=').with_context(|| {
            format!("--onto '{pair}' is not NAME=TRANSPORT (hint: vcan0=socketcan:vcan1)")
        })?;
        let spec = TransportSpec::parse(spec)?;
        targets
            .push((name.to_owned(), AnyTransport::open(&spec).with_context(|| format!("opening {spec}"))?));
    }
    let (log_path, rig_only) =
        if source.is_dir() { (source.join("bus.log"), true) } else { (source.to_path_buf(), false) };
    let rows = rig_only
        .then(|| record::read_recording(source).map(|r| (r.header, r.rows)))
        .transpose()
        .map_err(anyhow::Error::msg)?;
    let text =
        std::fs::read_to_string(&log_path).with_context(|| format!("cannot read {}", log_path.display()))?;
    let heard: std::collections::BTreeSet<&str> =
        candump::readable_lines(&text, |_, _| {}).filter_map(|(_, parsed)| parsed.iface).collect();
    if let Some((name, _)) = targets.iter().find(|(name, _)| !heard.contains(name.as_str())) {
        let known: Vec<&str> = heard.iter().copied().collect();
        bail!(
            "--onto {name}=...: no frame of {} is on an interface named '{name}' (hint: its interfaces are {})",
            log_path.display(),
            if known.is_empty() { "none".to_owned() } else { known.join(", ") }
        );
    }
    let rig_lines =
        rows.as_ref().and_then(|(header, rows)| record::rig_lines(header, rows, text.lines().count()));
    let (mut first, started, mut sent, mut skipped) = (None::<f64>, Instant::now(), 0u64, 0u64);
    let (mut previous, mut skipped_s) = (None::<f64>, 0.0);
    let lines = candump::readable_lines(&text, |number, error| {
        eprintln!("{}:{number}: {error}; skipped", log_path.display());
        skipped += 1;
    });
    for (index, parsed) in lines {
        if !rig_lines.as_ref().is_none_or(|rig| rig[index]) {
            continue;
        }
        let Some((_, transport)) = targets.iter_mut().find(|(name, _)| Some(name.as_str()) == parsed.iface)
        else {
            continue;
        };
        if let Some(at) = parsed.timestamp.map(|t| t.as_secs_f64()) {
            let gap = previous.map_or(0.0, |p| at - p);
            if gap > max_gap_s {
                eprintln!(
                    "warning: {}:{}: {gap:.3} s after the frame before it, more than --max-gap-s {max_gap_s}; played at once",
                    log_path.display(),
                    index + 1
                );
                skipped_s += gap;
            }
            previous = Some(at);
            let offset = at - *first.get_or_insert(at) - skipped_s;
            let due = started + Duration::from_secs_f64(offset.max(0.0));
            std::thread::sleep(due.saturating_duration_since(Instant::now()));
        }
        transport.try_send(&parsed.frame)?;
        sent += 1;
    }
    out!(
        "played {sent} frames in {:.2} s ({skipped} unreadable lines skipped)",
        started.elapsed().as_secs_f64()
    )?;
    Ok(ExitCode::SUCCESS)
}
