//! `hilbridge emulate`: the devices a profile describes played on real buses, opposite a
//! bridge in another process or on another machine; the edge of [`hilbridge::emulate`]. Each
//! bus a device uses is opened on the transport `--bus NAME=TRANSPORT` gives it; one loop at
//! absolute 1 ms deadlines hands the emulation every frame heard and puts on each bus what it
//! sends; the script is read and checked before anything is sent; the panel's dials and lamps
//! are printed once a second and can be recorded (CSV, a new file); `--instructions` prints
//! what the devices expect of the bridge. SIGINT, SIGTERM or the duration ends it.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

use hilbridge::canopen::NmtState;
use hilbridge::cycle::realtime::AbsoluteSleeper;
use hilbridge::emulate::script::{self, DEMO_SCRIPTS, Step};
use hilbridge::emulate::{Devices, Emulation, EmulationOptions};
use hilbridge::frame::Frame;
use hilbridge::profile::ChannelMap;
use hilbridge::transport::{AnyTransport, CanTransport, SendOutcome};

use super::emulate_screen::{ConsoleScreen, KeyOutcome};
use super::number;
use super::signals::{catch_stop_signals, stop_signal};

/// One period of the devices.
const PERIOD: Duration = Duration::from_millis(1);
/// Frames read from one bus in one period at most (a flood cannot stall the loop).
const MAX_FRAMES_PER_PERIOD: usize = 1024;

/// A device `--devices` names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum DeviceName {
    /// The cab's DAQ: every from_rig message that is no node's and not the motion base's.
    Cab,
    /// The instrument panel: the dials and lamps decoded and shown.
    Panel,
    /// The motion base's controller: follows the setpoints, reports ready, fault and actuals.
    Motion,
    /// Every `[[canopen_node]]`.
    Canopen,
}

/// `hilbridge emulate`'s options.
#[derive(clap::Args, Debug)]
pub(super) struct EmulateOptions {
    /// The channel map whose devices to play: a path, or a shipped one by name.
    #[arg(value_parser = super::run::CHANNEL_MAPS)]
    profile: PathBuf,
    /// Each bus a device is on, NAME=TRANSPORT (repeatable): `--bus cab=socketcan:vcan0`,
    /// `--bus cab=udp`.
    #[arg(long = "bus")]
    buses: Vec<String>,
    /// The devices to play (default: every one the profile describes).
    #[arg(long, value_delimiter = ',')]
    devices: Vec<DeviceName>,
    /// What the console does and which faults happen when: a file of `SECONDS role=value ...`
    /// and `SECONDS fault DEVICE WHAT` lines, or a demo's console script, `demo:utnrs`,
    /// `demo:sub300` or `demo:standard`.
    #[arg(long)]
    script: Option<String>,
    /// How long to play, s (default: until SIGINT or SIGTERM).
    #[arg(long, value_parser = super::seconds)]
    duration_s: Option<f64>,
    /// The DAQ's period for every from_rig message, ms (default: a quarter of each one's
    /// timeout_ms).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    daq_period_ms: Option<u32>,
    /// Take commands from stdin as well, one a line, a script line without its time
    /// (`console.arm=1`, `fault leg_3 silent`): each is acknowledged on stdout as `applied:
    /// LINE`, then `sent: LINE` once every from_rig message has gone out with it.
    #[arg(long)]
    stdin: bool,
    /// The console on the terminal: keys move each analog control and toggle each button, `:`
    /// takes a command; the panel's dials and lamps and every device's state shown.
    #[arg(long, conflicts_with_all = ["quiet", "stdin"])]
    tui: bool,
    /// Print what the emulated devices expect of the bridge (ids, periods, heartbeats) and exit.
    #[arg(long)]
    instructions: bool,
    /// Record the panel's dials and lamps, ten rows a second, into this new CSV file.
    #[arg(long)]
    record_panel: Option<PathBuf>,
    /// No panel lines: only the summary at the end.
    #[arg(long, short)]
    quiet: bool,
}

pub(super) fn run(options: EmulateOptions) -> Result<ExitCode> {
    let map = super::map::load(&options.profile)?;
    let steps = steps(&map, options.script.as_deref())?;
    let devices = devices(&options.devices);
    let emulation_options =
        EmulationOptions { daq_period_ms: options.daq_period_ms, ..EmulationOptions::default() };
    let mut emulation = Emulation::new(&map, devices, steps, emulation_options);
    if options.instructions {
        for line in emulation.instructions() {
            out!("{line}")?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut buses = open_buses(&map, &emulation, &options.buses)?;
    let mut record =
        options.record_panel.as_deref().map(|path| PanelRecord::create(path, &map)).transpose()?;
    catch_stop_signals();
    let summary = play(&mut emulation, &mut buses, &mut record, &options)?;
    if let Some(record) = record {
        record.finish()?;
    }
    let ended = stop_signal().map_or_else(|| "its duration".to_owned(), |s| s.to_owned());
    out!(
        "emulate: {:.1} s ({ended}), {} frames sent, {} heard, {} parked on a full queue, {} the bus refused",
        emulation.time_ms() as f64 / 1000.0,
        summary.sent,
        summary.heard,
        summary.parked,
        summary.refused
    )?;
    Ok(ExitCode::SUCCESS)
}

/// The steps of `--script`.
fn steps(map: &ChannelMap, given: Option<&str>) -> Result<Vec<Step>> {
    let Some(given) = given else { return Ok(Vec::new()) };
    if let Some(name) = given.strip_prefix("demo:") {
        let known: Vec<&str> = DEMO_SCRIPTS.iter().map(|(n, _)| *n).collect();
        let Some((_, console)) = DEMO_SCRIPTS.iter().find(|(n, _)| *n == name) else {
            bail!("--script demo:{name}: no such demo (hint: demo:{})", known.join(", demo:"));
        };
        return Ok(script::from_console(console, map));
    }
    let bytes = hilbridge::profile::read_bounded(&PathBuf::from(given)).with_context(|| {
        format!("cannot read the script {given} (hint: a file of SECONDS role=value lines, or demo:utnrs)")
    })?;
    let text =
        String::from_utf8(bytes).map_err(|_| anyhow::anyhow!("{given}: the script is not UTF-8 text"))?;
    Ok(script::parse(given, &text, map)?)
}

fn devices(named: &[DeviceName]) -> Devices {
    if named.is_empty() {
        return Devices::ALL;
    }
    let has = |d: DeviceName| named.contains(&d);
    Devices {
        cab: has(DeviceName::Cab),
        panel: has(DeviceName::Panel),
        motion: has(DeviceName::Motion),
        canopen: has(DeviceName::Canopen),
    }
}

/// The transport of every bus an emulated device uses; each such bus must be given.
fn open_buses(
    map: &ChannelMap,
    emulation: &Emulation,
    given: &[String],
) -> Result<Vec<Option<AnyTransport>>> {
    let specs = super::run::given_specs(map, given)?;
    let mut buses = Vec::new();
    for (bus, spec) in specs.into_iter().enumerate() {
        let used = emulation.uses_bus(bus);
        let name = &map.buses[bus].name;
        buses.push(match (spec, used) {
            (Some(spec), true) => Some(AnyTransport::open(&spec).with_context(|| format!("opening {spec} for bus {name}"))?),
            (None, true) => bail!(
                "bus {name} carries emulated devices but has no transport (hint: --bus {name}=udp, or --bus {name}=socketcan:vcan0)"
            ),
            (_, false) => None,
        });
    }
    Ok(buses)
}

/// What a session did.
#[derive(Clone, Copy, Debug, Default)]
struct Summary {
    sent: u64,
    heard: u64,
    parked: u64,
    refused: u64,
}

/// Plays the devices until a stop signal or the duration.
fn play(
    emulation: &mut Emulation,
    buses: &mut [Option<AnyTransport>],
    record: &mut Option<PanelRecord>,
    options: &EmulateOptions,
) -> Result<Summary> {
    let sleeper = AbsoluteSleeper::new();
    let start = Instant::now();
    let periods = options.duration_s.map_or(u64::MAX, |s| (s * 1000.0).round() as u64);
    let mut outbox: Vec<(usize, Frame)> = Vec::with_capacity(4096);
    let mut summary = Summary::default();
    let mut print = !options.quiet && !options.tui;
    let commands = options.stdin.then(read_commands);
    let mut screen = options.tui.then(|| Tui::start(emulation)).transpose()?;
    let mut acknowledgements: Vec<(u64, String)> = Vec::new();
    let mut node_states: Vec<Option<NmtState>> = emulation.nodes().iter().map(|n| n.nmt()).collect();
    for period in 1..=periods {
        if stop_signal().is_some() {
            break;
        }
        if let Some(commands) = &commands {
            take_commands(emulation, commands, &mut acknowledgements, &mut outbox)?;
        }
        for (bus, transport) in buses.iter_mut().enumerate() {
            let Some(transport) = transport else { continue };
            for _ in 0..MAX_FRAMES_PER_PERIOD {
                let Ok(Some(received)) = transport.try_recv() else { break };
                summary.heard += 1;
                emulation.hear(bus, &received.frame, &mut |b, f| outbox.push((b, *f)));
            }
        }
        emulation.tick(1, &mut |b, f| outbox.push((b, *f)));
        for (bus, frame) in outbox.drain(..) {
            let Some(transport) = buses[bus].as_mut() else { continue };
            match transport.try_send(&frame) {
                Ok(SendOutcome::Sent) => summary.sent += 1,
                Ok(SendOutcome::Parked) => summary.parked += 1,
                Err(_) => summary.refused += 1,
            }
        }
        if period.is_multiple_of(100)
            && let Some(record) = record
        {
            record.row(emulation)?;
        }
        report_node_states(emulation, &mut node_states)?;
        while let Some((due, _)) = acknowledgements.first()
            && *due <= emulation.time_ms()
        {
            let (_, line) = acknowledgements.remove(0);
            out!("sent: {line}")?;
        }
        if let Some(tui) = &mut screen
            && period.is_multiple_of(50)
            && !tui.refresh(emulation, &mut outbox)?
        {
            break;
        }
        if print && period.is_multiple_of(1000) {
            print = out!("{}", panel_line(emulation)).is_ok();
        }
        sleeper.sleep_until(start + PERIOD * (period as u32));
    }
    drop(screen);
    Ok(summary)
}

/// The console screen on the terminal, restored when dropped.
struct Tui {
    terminal: ratatui::DefaultTerminal,
    screen: ConsoleScreen,
}

impl Tui {
    fn start(emulation: &Emulation) -> Result<Tui> {
        use std::io::IsTerminal as _;
        if !(std::io::stdout().is_terminal() && std::io::stdin().is_terminal()) {
            bail!("--tui needs a terminal (hint: --stdin takes the same commands from a pipe)");
        }
        Ok(Tui { terminal: ratatui::try_init()?, screen: ConsoleScreen::new(emulation) })
    }

    /// Draws the screen and takes the keys pressed since; false once q is.
    fn refresh(&mut self, emulation: &mut Emulation, outbox: &mut Vec<(usize, Frame)>) -> Result<bool> {
        use ratatui::crossterm::event::{self, Event, KeyEventKind};
        self.terminal.draw(|s| self.screen.draw(s, emulation))?;
        while event::poll(Duration::ZERO)? {
            let Event::Key(key) = event::read()? else { continue };
            if key.kind != KeyEventKind::Press {
                continue;
            }
            match self.screen.key(key, emulation) {
                KeyOutcome::Quit => return Ok(false),
                KeyOutcome::Apply(actions) => {
                    for action in actions {
                        emulation.apply(action, &mut |b, f| outbox.push((b, *f)));
                    }
                }
                KeyOutcome::Nothing => {}
            }
        }
        Ok(true)
    }
}

impl Drop for Tui {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

/// A line for each node whose NMT state changed (`node 1 cab_io: operational`), quiet or not:
/// what a technician watches a bridge's START by.
fn report_node_states(emulation: &Emulation, last: &mut [Option<NmtState>]) -> Result<()> {
    for (node, last) in emulation.nodes().iter().zip(last.iter_mut()) {
        if node.nmt() != *last {
            *last = node.nmt();
            let state = last.map_or_else(|| "booting".to_owned(), |s| s.to_string());
            out!("node {} {}: {state}", node.id(), node.name())?;
        }
    }
    Ok(())
}

/// Lines from stdin, read on a thread of their own (the loop never waits on them).
fn read_commands() -> std::sync::mpsc::Receiver<String> {
    let (send, receive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::stdin().lines() {
            let Ok(line) = line else { return };
            if send.send(line).is_err() {
                return;
            }
        }
    });
    receive
}

/// Applies every command waiting on stdin; each is acknowledged now (`applied:`) and once the
/// DAQ has had two of its longest periods to send it (`sent:`). A command that cannot be taken
/// is named on stderr and changes nothing.
fn take_commands(
    emulation: &mut Emulation,
    commands: &std::sync::mpsc::Receiver<String>,
    acknowledgements: &mut Vec<(u64, String)>,
    outbox: &mut Vec<(usize, Frame)>,
) -> Result<()> {
    while let Ok(line) = commands.try_recv() {
        let content = line.split('#').next().unwrap_or("").trim().to_owned();
        if content.is_empty() {
            continue;
        }
        let words: Vec<&str> = content.split_whitespace().collect();
        match script::parse_command(&words, emulation.map()) {
            Ok(actions) => {
                for action in actions {
                    emulation.apply(action, &mut |b, f| outbox.push((b, *f)));
                }
                out!("applied: {content}")?;
                let due = emulation.time_ms() + 2 * u64::from(emulation.longest_period_ms().max(10));
                acknowledgements.push((due, content));
            }
            Err(error) => eprintln!("error: stdin: {content}: {error}"),
        }
    }
    Ok(())
}

/// The panel's dials and lit lamps, and where the motion base and the drives stand.
fn panel_line(emulation: &Emulation) -> String {
    let map = emulation.map();
    let panel = emulation.panel();
    let mut line = format!("t={:>5.1}s", emulation.time_ms() as f64 / 1000.0);
    for (i, output) in map.outputs.iter().enumerate() {
        let value = panel.outputs[i].map_or_else(|| "-".to_owned(), |v| number((v * 10.0).round() / 10.0));
        line += &format!("  {} {value}", output.quantity.spec().name.split_once('.').map_or("", |(_, n)| n));
    }
    let lit: Vec<&str> = map
        .lamps
        .iter()
        .enumerate()
        .filter(|(i, _)| panel.lamps[*i].is_some_and(|v| v != 0.0))
        .map(|(_, l)| l.quantity.spec().name.split_once('.').map_or("", |(_, n)| n))
        .collect();
    line += &format!("  [{}]", lit.join(" "));
    if let Some(base) = emulation.motion_base() {
        line += if base.ready() { "  base ready" } else { "  base NOT READY" };
    }
    for node in emulation.nodes() {
        if let Some(drive) = node.drive() {
            line += &format!("  {} {:?}", node.name(), drive.state());
        }
    }
    line
}

/// The panel recorded as CSV, a row every 100 ms: time, then each dial and lamp by its
/// quantity (empty before its first frame).
struct PanelRecord {
    file: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
}

impl PanelRecord {
    fn create(path: &std::path::Path, map: &ChannelMap) -> Result<PanelRecord> {
        let file = std::fs::File::create_new(path).with_context(|| {
            format!(
                "creating {} (hint: the panel record is never written over; choose a new name)",
                path.display()
            )
        })?;
        let mut record = PanelRecord { file: std::io::BufWriter::new(file), path: path.to_owned() };
        let names: Vec<&str> = map
            .outputs
            .iter()
            .map(|o| o.quantity.spec().name)
            .chain(map.lamps.iter().map(|l| l.quantity.spec().name))
            .collect();
        writeln!(record.file, "time_s,{}", names.join(","))?;
        Ok(record)
    }

    fn row(&mut self, emulation: &Emulation) -> Result<()> {
        let panel = emulation.panel();
        let cell = |v: &Option<f64>| v.map_or_else(String::new, |v| format!("{v}"));
        let cells: Vec<String> = panel.outputs.iter().chain(&panel.lamps).map(cell).collect();
        writeln!(self.file, "{},{}", emulation.time_ms() as f64 / 1000.0, cells.join(","))
            .with_context(|| format!("writing {}", self.path.display()))?;
        self.file.flush().with_context(|| format!("writing {}", self.path.display()))
    }

    fn finish(mut self) -> Result<()> {
        self.file.flush().with_context(|| format!("writing {}", self.path.display()))
    }
}
