//! `hilbridge bus dump|send`: candump and cansend on the project's own transports, so a
//! technician needs no other tool to poke the rig. Async, on a current-thread tokio runtime.
//! `bus up|down|status` are in [`link`].

#[cfg(target_os = "linux")]
mod link;

use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail};

use super::BusCommand;
use super::decode::{DecodeTally, Input, Style, decode_record};
use hilbridge::candump::{self, LogRecord, Timestamp};
use hilbridge::canopen;
use hilbridge::profile::ChannelMap;
use hilbridge::transport::filter::{Filtered, ReceiveFilter};
use hilbridge::transport::{
    AnyTransport, AsyncCanTransport, BusErrorKind, CanTransport, Received, TransportSpec,
};

pub(super) fn run(command: BusCommand) -> Result<ExitCode> {
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    runtime.block_on(async {
        match command {
            BusCommand::Dump(args) => {
                let map = args.profile.as_deref().map(super::map::load).transpose()?;
                let bus = resolve_bus(map.as_ref(), args.only_bus().as_deref())?;
                let log = args.log.as_deref().map(|path| LogFile::create(path, args.force)).transpose()?;
                let (spec, transport) = open(&args.transport, &args.filters, args.errors)?;
                let options = DumpOptions {
                    canopen: args.canopen,
                    count: args.count,
                    idle_timeout: args.idle_timeout_ms.map(Duration::from_millis),
                    timestamps: args.timestamps,
                    log,
                };
                dump(spec, transport, map.as_ref(), bus, options).await
            }
            BusCommand::Send { transport, frames } => send(&transport, &frames).await,
            #[cfg(target_os = "linux")]
            command => link::run(command),
            #[cfg(not(target_os = "linux"))]
            _ => bail!("bus up, down and status need Linux's CAN stack"),
        }
    })
}

fn resolve_bus(map: Option<&ChannelMap>, bus: Option<&str>) -> Result<Option<usize>> {
    let (Some(map), Some(name)) = (map, bus) else { return Ok(None) };
    let known: Vec<&str> = map.buses.iter().map(|b| b.name.as_str()).collect();
    map.bus_index(name).map(Some).with_context(|| {
        format!("no bus '{name}' in {} (hint: known buses: {})", map.source, known.join(", "))
    })
}

/// Opens a transport named as candump names one, with its filters after a comma
/// (`can0,123:7FF,#FFFFFFFF`); `--filter` items and `-e` add to them.
fn open(text: &str, extra: &[String], all_errors: bool) -> Result<(TransportSpec, Filtered<AnyTransport>)> {
    let (name, items) = text.split_once(',').unwrap_or((text, ""));
    let spec = TransportSpec::parse(name)?;
    let mut filter = ReceiveFilter::parse(items)?;
    for item in extra {
        filter.add(item)?;
    }
    if all_errors {
        filter = filter.with_all_errors();
    }
    let transport = AnyTransport::open(&spec)?;
    Ok((spec, Filtered::new(transport, filter)))
}

/// Options of `bus dump`, as candump's.
#[derive(Debug, clap::Args)]
pub(super) struct DumpArgs {
    /// The transport, with candump's filters after a comma: can0, socketcan:vcan0, virtual:rig,
    /// udp; `can0,123:7FF`, `can0,123~7FF` (inverse), `can0,#FFFFFFFF` (error frames),
    /// `can0,100:700,123~7FF,j` (all must match).
    transport: String,
    /// Decode frames through this profile.
    #[arg(long, value_parser = super::run::CHANNEL_MAPS)]
    profile: Option<PathBuf>,
    /// With --profile, only look ids up on this logical bus.
    #[arg(long)]
    only_bus: Option<String>,
    /// The old name of --only-bus (deprecated: --bus means NAME=TRANSPORT everywhere else).
    #[arg(long = "bus", hide = true)]
    deprecated_bus: Option<String>,
    /// Stop after this many frames.
    #[arg(long, short = 'n')]
    count: Option<u64>,
    /// Stop when no frame arrived for this long, ms (candump's -T).
    #[arg(short = 'T', long)]
    idle_timeout_ms: Option<u64>,
    /// A filter item, as after the comma (repeatable).
    #[arg(long = "filter")]
    filters: Vec<String>,
    /// Show every error frame (candump's -e): with no error mask, none are shown.
    #[arg(short = 'e', long = "errors")]
    errors: bool,
    /// Timestamps: a absolute (the default), d delta from the frame before, z from the first
    /// frame, A absolute as a UTC date and time (candump's -t).
    #[arg(short = 't', long = "timestamp", value_enum, default_value_t = Stamps::Absolute)]
    timestamps: Stamps,
    /// Also write every frame to FILE in candump's log format (-L, absolute timestamps), which
    /// canplayer, `map decode`, `plot` and `replay --onto` read.
    #[arg(short = 'l', long = "log", value_name = "FILE")]
    log: Option<PathBuf>,
    /// Replace the log file if it exists.
    #[arg(long)]
    force: bool,
    /// Name each CANopen frame after it (NMT, SYNC, EMCY, heartbeat and boot-up, SDO requests
    /// and responses with their objects and abort codes, PDOs by number and node).
    #[arg(long)]
    canopen: bool,
}

impl DumpArgs {
    /// --only-bus, or the deprecated --bus with a warning.
    fn only_bus(&self) -> Option<String> {
        super::renamed(
            self.only_bus.clone(),
            self.deprecated_bus.clone().map(Some),
            "bus dump --bus",
            "--only-bus",
        )
    }
}

/// candump's `-t` styles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum Stamps {
    /// `(1797344584.790070)`.
    #[value(name = "a")]
    Absolute,
    /// `(000.000123)` since the frame before.
    #[value(name = "d")]
    Delta,
    /// `(000.123456)` since the first frame.
    #[value(name = "z")]
    Zero,
    /// `(2026-12-15 14:30:00.123456)`, UTC.
    #[value(name = "A")]
    Date,
}

struct DumpOptions {
    canopen: bool,
    count: Option<u64>,
    idle_timeout: Option<Duration>,
    timestamps: Stamps,
    log: Option<LogFile>,
}

/// `-l FILE`: candump log lines, written as they arrive (a dump that is killed keeps what it
/// logged); an existing file is replaced only with --force, never when it is an input.
struct LogFile {
    path: PathBuf,
    out: io::BufWriter<std::fs::File>,
}

impl LogFile {
    fn create(path: &std::path::Path, force: bool) -> Result<LogFile> {
        super::output::check(&[], &[path], force)?;
        let file =
            std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        Ok(LogFile { path: path.to_path_buf(), out: io::BufWriter::new(file) })
    }

    fn write(&mut self, record: &LogRecord) -> Result<()> {
        let stamp = record.timestamp.unwrap_or(Timestamp { secs: 0, nanos: 0 });
        let ns = stamp.secs.saturating_mul(1_000_000_000).saturating_add(u64::from(stamp.nanos));
        hilbridge::record::write_frame(&mut self.out, ns, record.iface.unwrap_or("can"), &record.frame)
            .and_then(|()| self.out.flush())
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}

/// Turns receive times into candump's `-t` text, remembering the first and the last.
struct Stamper {
    style: Stamps,
    first: Option<u64>,
    last: Option<u64>,
}

impl Stamper {
    fn text(&mut self, ns: u64) -> String {
        let since = |from: Option<u64>| {
            let d = ns.saturating_sub(from.unwrap_or(ns));
            format!("({:03}.{:06})", d / 1_000_000_000, d % 1_000_000_000 / 1000)
        };
        let first = *self.first.get_or_insert(ns);
        let text = match self.style {
            Stamps::Absolute => format!("({}.{:06})", ns / 1_000_000_000, ns % 1_000_000_000 / 1000),
            Stamps::Delta => since(self.last),
            Stamps::Zero => since(Some(first)),
            Stamps::Date => {
                let at = UNIX_EPOCH + Duration::from_nanos(ns);
                let text = humantime::format_rfc3339_micros(at).to_string();
                format!("({})", text.trim_end_matches('Z').replace('T', " "))
            }
        };
        self.last = Some(ns);
        text
    }
}

async fn dump(
    spec: TransportSpec,
    mut transport: Filtered<AnyTransport>,
    map: Option<&ChannelMap>,
    bus: Option<usize>,
    mut options: DumpOptions,
) -> Result<ExitCode> {
    let mut out = io::stdout().lock();
    let mut tally = DecodeTally::default();
    let mut stamper = Stamper { style: options.timestamps, first: None, last: None };
    let mut seen = 0u64;
    let interrupted = tokio::signal::ctrl_c();
    tokio::pin!(interrupted);
    while options.count.is_none_or(|limit| seen < limit) {
        let idle = tokio::time::sleep(options.idle_timeout.unwrap_or(Duration::MAX / 4));
        let received = tokio::select! {
            received = transport.recv() => received,
            _ = idle => break,
            _ = &mut interrupted => break,
        };
        match received {
            Ok(received) => {
                seen += 1;
                let record = log_record(&spec, &received);
                if let Some(log) = options.log.as_mut() {
                    log.write(&record)?;
                }
                let stamp = record.timestamp.map_or(0, |t| t.secs * 1_000_000_000 + u64::from(t.nanos));
                let mut head = format!("{} {} {}", stamper.text(stamp), spec.name(), record.frame);
                if let Some(meaning) = options.canopen.then(|| canopen::describe(&record.frame)).flatten() {
                    head = format!("{head}  {meaning}");
                }
                let input = Input { record: &record, text: Some(&head), keys: None };
                decode_record(&mut out, map, bus, input, &mut tally, Style::Lines)?;
                out.flush()?;
            }
            Err(error) if error.kind == BusErrorKind::Down => {
                eprintln!("{spec}: {error}; waiting for it to come back up");
            }
            Err(error) => bail!("{spec}: {error}"),
        }
    }
    let health = transport.health();
    eprintln!(
        "{spec}: {seen} frame(s), {} error frame(s), {} dropped before read; {}",
        health.errors.frames,
        health.rx_dropped,
        tally.summary()
    );
    Ok(ExitCode::SUCCESS)
}

fn log_record<'a>(spec: &'a TransportSpec, received: &Received) -> LogRecord<'a> {
    let nanos = received
        .timestamp_ns
        .unwrap_or_else(|| SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64));
    let timestamp = Timestamp { secs: nanos / 1_000_000_000, nanos: (nanos % 1_000_000_000) as u32 };
    LogRecord { timestamp: Some(timestamp), iface: Some(spec.name()), frame: received.frame, direction: None }
}

async fn send(text: &str, frames: &[String]) -> Result<ExitCode> {
    let parsed: Vec<_> = frames.iter().map(|f| candump::parse_compact(f)).collect::<Result<_, _>>()?;
    let (spec, mut transport) = open(text, &[], false)?;
    for frame in &parsed {
        transport.send(frame).await.with_context(|| format!("{spec}: sending {frame}"))?;
    }
    Ok(ExitCode::SUCCESS)
}
