//! `hilbridge run`: the bridge on real transports, started through the rig library
//! ([`hilbridge::rig`]); this (tokio) side waits for SIGINT or SIGTERM and prints the live status
//! line from the rig's snapshot.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result, bail};

use hilbridge::cycle::devices::{DeviceFault, DeviceStatus};
use hilbridge::cycle::pacing::LiveStats;
use hilbridge::cycle::realtime::RealtimeRequest;
use hilbridge::cycle::{Bridge, Lifecycle};
use hilbridge::dynamics::Integrator;
use hilbridge::profile::ChannelMap;
use hilbridge::rig::{Plan, PlanRequest, RigHandle, RigInfo, Snapshot};
use hilbridge::station::view::fault_reason;
use hilbridge::transport::reconnect::Reconnecting;
use hilbridge::transport::{AnyTransport, CanTransport, TransportSpec};

/// Options of `hilbridge run`.
#[derive(Debug, clap::Args)]
pub(super) struct RunOptions {
    /// The channel map.
    #[arg(long, value_parser = CHANNEL_MAPS)]
    pub profile: PathBuf,
    /// The vehicle profile: a path, or a shipped one by name (utnrs, sub300, bluerov2, npsauv).
    #[arg(long, value_parser = VEHICLES)]
    pub vehicle: PathBuf,
    /// The transport of a logical bus, NAME=TRANSPORT (repeat for each bus).
    #[arg(long = "bus")]
    pub buses: Vec<String>,
    /// Cycle rate; default the profile's rate_hz, else 100.
    #[arg(long)]
    pub rate_hz: Option<f64>,
    /// Arm once the I/O check passes (for rigs without an arm switch).
    #[arg(long)]
    pub arm: bool,
    /// Record the session into this directory: bus.log (every frame read and written, candump
    /// -l format) and cycles.bin (a row per cycle); `hilbridge replay DIR` re-runs it exactly.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Record the session into a new folder inside this one, named by the profile and the date
    /// (`utnrs-cab-20261223T175500Z`): a service restarted after a failure records beside its
    /// last session instead of refusing to start.
    #[arg(long, value_name = "DIR", conflicts_with = "record")]
    pub record_into: Option<PathBuf>,
    /// The integrator: rk4 or ab2.
    #[arg(long, default_value = "rk4")]
    pub integrator: Integrator,
    /// Stop (parking first) after this many seconds.
    #[arg(long, value_parser = super::seconds)]
    pub duration_s: Option<f64>,
    /// Overruns in a row that fault the bridge.
    #[arg(long, default_value_t = 5)]
    pub overrun_fault_streak: u32,
    /// Run the cycle thread (only it) under SCHED_FIFO with all memory locked; refuse to start
    /// if the kernel does not allow it (needs CAP_SYS_NICE and CAP_IPC_LOCK, or the limits).
    #[arg(long)]
    pub realtime: bool,
    /// The cycle thread's SCHED_FIFO priority under --realtime, 1..=99.
    #[arg(long, requires = "realtime", default_value_t = hilbridge::cycle::realtime::DEFAULT_PRIORITY)]
    pub priority: i32,
    /// Pin the cycle thread to this CPU under --realtime.
    #[arg(long, requires = "realtime")]
    pub cpu: Option<usize>,
    /// The instructor's station.
    #[command(flatten)]
    pub station: super::station::StationArgs,
    /// The DIS exercise.
    #[command(flatten)]
    pub dis: super::dis::DisArgs,
    /// The image generator.
    #[command(flatten)]
    pub cigi: super::cigi::CigiArgs,
}

/// A profile argument: a path, or a shipped profile's name, which shell completion offers.
#[derive(Clone, Copy, Debug)]
pub(super) struct Shipped {
    resolve: fn(&str) -> Result<PathBuf, String>,
    folders: &'static [&'static str],
}

impl clap::builder::TypedValueParser for Shipped {
    type Value = PathBuf;

    fn parse_ref(
        &self,
        command: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<PathBuf, clap::Error> {
        let text = value.to_str().ok_or_else(|| {
            clap::Error::raw(clap::error::ErrorKind::InvalidUtf8, "the path is not UTF-8\n").with_cmd(command)
        })?;
        (self.resolve)(text).map_err(|why| {
            let name = arg.map_or_else(String::new, |a| format!("{}: ", a.get_id()));
            clap::Error::raw(clap::error::ErrorKind::ValueValidation, format!("{name}{why}\n"))
                .with_cmd(command)
        })
    }

    /// The shipped names, for completion scripts (a path is taken as well).
    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = clap::builder::PossibleValue> + '_>> {
        let names = self.folders.iter().flat_map(|f| hilbridge::shipped::names_in(f));
        Some(Box::new(names.map(clap::builder::PossibleValue::new)))
    }
}

/// A channel map: a path, or a shipped console (or a vehicle whose console it is) by name.
pub(super) const CHANNEL_MAPS: Shipped = Shipped { resolve: channel_map_path, folders: &["", "vehicles"] };
/// A vehicle profile: a path, or a shipped vehicle by name.
pub(super) const VEHICLES: Shipped = Shipped { resolve: vehicle_path, folders: &["vehicles"] };
/// A scenario: a path, or a shipped one by name.
pub(super) const SCENARIOS: Shipped = Shipped { resolve: scenario_path, folders: &["scenarios"] };

/// A shipped vehicle's profile by its name (`utnrs`, `sub300`, `bluerov2`, `npsauv`), or the path given.
pub(super) fn vehicle_path(text: &str) -> Result<PathBuf, String> {
    shipped_or_path(text, hilbridge::vehicle::registry::profile_path(text), "vehicle", "vehicles")
}

/// A channel map: a path, or a shipped console by name (`utnrs-cab`, `sub300-console`, or the
/// name of a vehicle that flies from it).
pub(super) fn channel_map_path(text: &str) -> Result<PathBuf, String> {
    shipped_or_path(text, hilbridge::shipped::channel_map_path(text), "channel map", "")
}

/// A scenario: a path, or a shipped one by name (`main-ballast-dive`).
pub(super) fn scenario_path(text: &str) -> Result<PathBuf, String> {
    shipped_or_path(text, hilbridge::shipped::scenario_path(text), "scenario", "scenarios")
}

/// `resolved` when `text` is a path, a file on disk or a shipped name; a bare name that is
/// neither is an error listing the shipped names of `folder`.
fn shipped_or_path(text: &str, resolved: PathBuf, what: &str, folder: &str) -> Result<PathBuf, String> {
    let bare = hilbridge::shipped::is_bare_name(text);
    if !bare || resolved.exists() || hilbridge::shipped::text(&resolved).is_some() {
        return Ok(resolved);
    }
    let names = hilbridge::shipped::names_in(folder).join(", ");
    let also = if folder.is_empty() { ", or a vehicle's name for the console it flies from" } else { "" };
    Err(format!(
        "no shipped {what} is named '{text}' (hint: the shipped ones are {names}{also}; a file is named by its path, e.g. ./{text}.toml)"
    ))
}

pub(super) fn run(options: RunOptions) -> Result<ExitCode> {
    let request = PlanRequest {
        profile: options.profile.clone(),
        vehicle: options.vehicle.clone(),
        rate_hz: options.rate_hz,
        integrator: options.integrator,
        arm_on_start: options.arm,
        overrun_fault_streak: options.overrun_fault_streak,
        realtime: options
            .realtime
            .then_some(RealtimeRequest { priority: options.priority, cpu: options.cpu }),
    };
    if let Some(request) = &request.realtime {
        hilbridge::cycle::realtime::check(request)?;
    }
    let plan = Plan::resolve(&request)?;
    let specs = bus_specs(&plan.map, &options.buses)?;
    let mut transports = Vec::new();
    for spec in &specs {
        let transport = AnyTransport::open(spec).with_context(|| format!("opening {spec}"))?;
        transports.push(Reconnecting::new(spec.clone(), transport));
    }
    let names: Vec<String> = specs.iter().map(|s| s.name().to_owned()).collect();
    let map = plan.map.clone();
    let record = options.record.clone().or_else(|| {
        let parent = options.record_into.as_deref()?;
        Some(hilbridge::rig::recording::dated_dir(parent, &plan.map.name, std::time::SystemTime::now()))
    });
    let rig = plan.start(transports, names, record.as_deref())?;
    tracing::info!("cycle at {} Hz, {}", rig.info().rate_hz, scheduling(rig.info()));
    let gateway = options.dis.start(rig.link(), &map, &options.vehicle)?;
    let image_generator = options.cigi.start(rig.link())?;
    let station = options.station.start(rig.link(), &map, gateway.as_ref(), image_generator.as_ref())?;
    let watch = Watch { duration_s: options.duration_s, show_status: true };
    let bridge = watch.until_stopped(rig, station, gateway)?;
    super::cigi::stop(image_generator);
    print_summary(&bridge);
    Ok(ExitCode::SUCCESS)
}

/// The transport of every logical bus, from `--bus NAME=TRANSPORT`; every bus needs one.
pub(super) fn bus_specs(map: &ChannelMap, given: &[String]) -> Result<Vec<TransportSpec>> {
    let specs = given_specs(map, given)?;
    let missing: Vec<&str> =
        map.buses.iter().zip(&specs).filter(|(_, s)| s.is_none()).map(|(b, _)| b.name.as_str()).collect();
    if !missing.is_empty() {
        bail!(
            "no transport for bus {} (hint: --bus {}=socketcan:vcan0, or virtual:NAME)",
            missing.join(", "),
            missing[0]
        );
    }
    Ok(specs.into_iter().map(|s| s.expect("checked")).collect())
}

/// The transports `--bus NAME=TRANSPORT` names, in bus order (`None` for a bus not named).
pub(super) fn given_specs(map: &ChannelMap, given: &[String]) -> Result<Vec<Option<TransportSpec>>> {
    let mut specs: Vec<Option<TransportSpec>> = vec![None; map.buses.len()];
    for pair in given {
        let (name, transport) = pair
            .split_once('=')
            .with_context(|| format!("--bus '{pair}' is not NAME=TRANSPORT (hint: cab=socketcan:vcan0)"))?;
        let index = map.bus_index(name).with_context(|| {
            let known: Vec<&str> = map.buses.iter().map(|b| b.name.as_str()).collect();
            format!(
                "--bus {name}: no bus '{name}' in {} (hint: known buses: {})",
                map.source,
                known.join(", ")
            )
        })?;
        if specs[index].is_some() {
            bail!(
                "--bus {name} is given twice (hint: one transport per bus; the buses of {} are {})",
                map.source,
                map.buses.iter().map(|b| b.name.as_str()).collect::<Vec<_>>().join(", ")
            );
        }
        specs[index] = Some(TransportSpec::parse(transport)?);
    }
    Ok(specs)
}

/// How the binary watches a running rig: until SIGINT, SIGTERM or the duration, with the live
/// status line (or not), logging lifecycle changes.
pub(super) struct Watch {
    pub duration_s: Option<f64>,
    pub show_status: bool,
}

impl Watch {
    /// Watches `rig` until it should stop, then stops its station (if any), the rig (parking
    /// first) and its DIS gateway (if any: the vehicle leaves the exercise where it parked);
    /// returns the bridge.
    pub fn until_stopped<T: CanTransport>(
        self,
        rig: RigHandle<T>,
        station: Option<hilbridge::station::Station>,
        gateway: Option<hilbridge::attach::dis_gateway::Gateway>,
    ) -> Result<Bridge<T>> {
        self.wait(&rig)?;
        if let Some(station) = station {
            station.stop();
        }
        let bridge = rig.stop()?;
        super::dis::stop(gateway);
        Ok(bridge)
    }

    fn wait<T: CanTransport>(&self, rig: &RigHandle<T>) -> Result<()> {
        let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
        runtime.block_on(async {
            let mut terminate = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
            let duration = self.duration_s.map_or(Duration::MAX / 4, Duration::from_secs_f64);
            let end = tokio::time::sleep(duration);
            tokio::pin!(end);
            let mut tick = tokio::time::interval(Duration::from_millis(100));
            let terminal = std::io::stderr().is_terminal();
            let mut last: Logged = None;
            let mut ticks = 0u64;
            loop {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => break,
                    _ = terminate.recv() => break,
                    _ = &mut end => break,
                    _ = tick.tick() => {
                        if !rig.is_running() {
                            break;
                        }
                        let current = rig.snapshot();
                        log_transition(&mut last, &current, rig.info());
                        ticks += 1;
                        if self.show_status && ticks.is_multiple_of(10) {
                            let line = status_line(rig.stats(), &current, rig.info());
                            if terminal { eprint!("\r{line}\x1b[K") } else { eprintln!("{line}") }
                        }
                    },
                }
            }
            tracing::info!("stopping: ramping every output to neutral, parking any motion base, then sending the final frames");
            if terminal && self.show_status {
                eprintln!();
            }
            anyhow::Ok(())
        })
    }
}

/// Logs the rig's lifecycle changes from a thread of its own until `stop` is set (for a front
/// end, such as the demo's monitor, that holds the main thread).
pub(super) fn log_lifecycle(
    link: hilbridge::rig::RigLink,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new().name("lifecycle-log".into()).spawn(move || {
        let mut last = None;
        while !stop.load(std::sync::atomic::Ordering::Relaxed) {
            log_transition(&mut last, &link.snapshot(), link.info());
            std::thread::sleep(Duration::from_millis(100));
        }
    })
}

/// What the log last said: the lifecycle, and a device's refusal of START.
type Logged = Option<(Lifecycle, Option<DeviceFault>)>;

/// Logs lifecycle changes, and a device refusing START (from the cold side: the cycle itself
/// never formats or logs).
fn log_transition(last: &mut Logged, current: &Snapshot, info: &RigInfo) {
    let now = current.report.lifecycle;
    let refusal = match current.devices {
        DeviceStatus::Refused(fault) if now == Lifecycle::Starting => Some(fault),
        _ => None,
    };
    if *last == Some((now, refusal)) {
        return;
    }
    if let Some(fault) = refusal {
        let reason = hilbridge::attach::canopen_master::explain(&fault, &info.devices);
        tracing::warn!("start refused: {reason}; the node is tried again");
    }
    if last.is_none_or(|(then, _)| then != now) {
        match now {
            Lifecycle::Fault(cause) => tracing::warn!(
                "fault: {}: simulation frozen, dials held, motion parking; re-arm to recover",
                fault_reason(cause, info)
            ),
            Lifecycle::Armed => tracing::info!("armed: outputs follow the simulation"),
            Lifecycle::Ready => tracing::info!("ready: simulating, outputs neutral until armed"),
            Lifecycle::Starting => tracing::info!("starting: waiting for every expected frame and device"),
            Lifecycle::Parking => tracing::info!("parking"),
        }
    }
    *last = Some((now, refusal));
}

/// How the cycle thread is scheduled, in the status line's words.
fn scheduling(info: &RigInfo) -> String {
    info.realtime.map_or_else(|| "timeshared".to_owned(), |r| format!("real-time {r}"))
}

fn status_line(stats: &LiveStats, s: &Snapshot, info: &RigInfo) -> String {
    let us = |d: Duration| d.as_micros();
    let timing = format!(
        "cycle p50 {}µs p99 {}µs max {}µs wake p99 {}µs",
        us(stats.cycle_time.quantile(0.5)),
        us(stats.cycle_time.quantile(0.99)),
        us(stats.cycle_time.max()),
        us(stats.lateness.quantile(0.99))
    );
    let lifecycle = match s.report.lifecycle {
        Lifecycle::Starting => {
            let messages = s.missing.iter().take(8).map(|&m| info.messages[m].as_str());
            let devices = info.devices.iter().enumerate().filter(|(i, _)| s.missing_devices >> i & 1 == 1);
            let motion = s.motion_base_waiting.then_some("the motion base (motion.ready)");
            let missing: Vec<&str> =
                messages.chain(devices.map(|(_, name)| name.as_str()).take(8)).chain(motion).collect();
            format!("starting: waiting for {}", missing.join(", "))
        }
        Lifecycle::Ready => "ready (not armed)".to_owned(),
        Lifecycle::Armed => "armed".to_owned(),
        Lifecycle::Fault(cause) => format!("FAULT {} (code {})", fault_reason(cause, info), s.error_code),
        Lifecycle::Parking => "parking".to_owned(),
    };
    let c = s.counters;
    let scheduling = scheduling(info);
    format!(
        "{lifecycle} | mode {:?} | {scheduling} | {timing} | overruns {} | rx {} tx {} err {} unknown {} | stale {}",
        s.report.mode,
        c.overruns,
        c.rx_frames,
        c.tx_frames,
        c.bus_errors,
        c.inputs.unknown,
        s.report.stale_messages
    )
}

fn print_summary<T: CanTransport>(bridge: &Bridge<T>) {
    let c = bridge.counters();
    eprintln!(
        "stopped after {} cycles: rx {} tx {} (parked {}), overruns {}, faults {}, bus errors {}, unknown {}, malformed {}, records dropped {}",
        bridge.tick(),
        c.rx_frames,
        c.tx_frames,
        c.tx_parked,
        c.overruns,
        c.faults,
        c.bus_errors,
        c.inputs.unknown,
        c.inputs.malformed,
        c.records_dropped
    );
}
