//! The command line: clap definitions and dispatch to one module per command group.
//!
//! Commands return `anyhow::Result<ExitCode>`; an error is printed once, lowercase, as
//! `error: ...` with its causes, and exits 2. A command that ran but found problems (an invalid
//! profile in `map check`) returns exit code 1 itself.

/// `println!` that reports a closed or full stdout as an error instead of panicking, so
/// `hilbridge ... | head` ends quietly (a broken pipe is a quiet exit, see [`run`]).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

mod bus;
mod calibrate;
mod canopen;
mod cigi;
mod decode;
mod demo;
mod dis;
mod emulate;
mod emulate_screen;
mod fmu;
mod log_pane;
mod map;
mod monitor;
mod motion;
mod operator;
mod output;
mod panel;
mod plot;
mod replay;
mod rig_buses;
mod run;
mod show;
mod signals;
mod sim;
mod station;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// The version `--version` prints: the crate's, and the commit built from (`-dirty` when the
/// tree had uncommitted changes).
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("HILBRIDGE_COMMIT"), ")");

/// Hardware-in-the-loop bridge for underwater-vehicle training rigs on SocketCAN.
#[derive(Debug, Parser)]
#[command(name = "hilbridge", version = VERSION, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Inspect channel-map profiles and decode or encode frames by hand.
    #[command(subcommand)]
    Map(MapCommand),
    /// Watch and poke a bus: candump- and cansend-style tools on the project's transports.
    #[command(subcommand)]
    Bus(BusCommand),
    /// CANopen devices: find the nodes, read and write their objects by SDO, NMT control.
    #[command(subcommand)]
    Canopen(canopen::CanopenCommand),
    /// Run the simulation core offline.
    #[command(subcommand)]
    Sim(SimCommand),
    /// FMI: a vehicle exported as an FMU, and a scenario's inputs for it.
    #[command(subcommand)]
    Fmu(fmu::FmuCommand),
    /// The motion platform: workspace check and washout response.
    #[command(subcommand)]
    Motion(MotionCommand),
    /// The whole rig on an in-process bus, no hardware: a scripted console, the bridge, and a
    /// panel printing the dials it receives.
    Demo {
        /// The channel map (default: the shipped console of the vehicle's kind: utnrs-cab.toml
        /// for the UTNRS and the standard-equations vehicles, sub300-console.toml for the ROVs).
        #[arg(long, value_parser = run::CHANNEL_MAPS)]
        profile: Option<PathBuf>,
        /// The vehicle profile: a path, or a shipped one by name (utnrs, sub300, bluerov2, npsauv).
        #[arg(long, default_value = "utnrs", value_parser = run::VEHICLES)]
        vehicle: PathBuf,
        /// How long to run, s.
        #[arg(long, default_value_t = 60.0, value_parser = seconds)]
        duration_s: f64,
        /// Cycle rate, Hz (default: the console profile's rate_hz, else 100).
        #[arg(long)]
        rate_hz: Option<f64>,
        /// Show the bus monitor instead of the panel lines (q quits the demo).
        #[arg(long)]
        monitor: bool,
        /// Print no panel lines (for a demo run in the background): only its summary at the end.
        #[arg(long, short, conflicts_with = "monitor")]
        quiet: bool,
        /// Record the session into this directory, as `run --record` does.
        #[arg(long)]
        record: Option<PathBuf>,
        /// Put a bus on a real transport instead of an in-process one, NAME=TRANSPORT
        /// (repeatable): `--bus panel=udp` lets `hilbridge monitor`, `bus dump` or a python-can
        /// script in another terminal watch it.
        #[arg(long = "bus")]
        buses: Vec<String>,
        /// The instructor's station.
        #[command(flatten)]
        station: station::StationArgs,
        /// The DIS exercise.
        #[command(flatten)]
        dis: dis::DisArgs,
        /// The image generator.
        #[command(flatten)]
        cigi: cigi::CigiArgs,
    },
    /// Run the bridge: DAQ frames in, simulation, dial and motion frames out.
    Run(run::RunOptions),
    /// Play the rig's devices from its profile on real buses, opposite a bridge in another
    /// process: the cab's DAQ driven by a script, the panel shown, the motion base following,
    /// every CANopen node served; faults on command.
    Emulate(emulate::EmulateOptions),
    /// Calibrate the rig's inputs on the live buses, step by step, and write the result into
    /// the profile in place (shown as a diff first; the old file kept as PROFILE.bak).
    Calibrate(calibrate::CalibrateOptions),
    /// The panel's dials, lamps and status fields (and the motion base) tested in turn.
    #[command(subcommand)]
    Panel(panel::PanelCommand),
    /// Re-run a recorded session (`run --record DIR`) offline and check it bit for bit, or
    /// play its rig frames onto buses in real time (--onto).
    Replay(replay::ReplayOptions),
    /// A strip chart of chosen channels from a recording, a sim CSV or a decoded candump log.
    Plot(plot::PlotOptions),
    /// Print a shell completion script: `hilbridge completions bash >
    /// ~/.local/share/bash-completion/completions/hilbridge` (zsh: into a directory of
    /// $fpath as `_hilbridge`; fish: ~/.config/fish/completions/hilbridge.fish).
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff): `hilbridge man > hilbridge.1; man ./hilbridge.1`; with
    /// --all DIR, a page for every command (`hilbridge-map-decode.1`...) into DIR.
    Man {
        /// Write every command's page into this folder instead of printing the main one.
        #[arg(long, value_name = "DIR")]
        all: Option<PathBuf>,
        /// With --all: replace pages that exist.
        #[arg(long, requires = "all")]
        force: bool,
    },
    /// Watch live buses in the terminal: every channel decoded, periods, stale flags, errors.
    Monitor {
        /// The channel map.
        #[arg(long, value_parser = run::CHANNEL_MAPS)]
        profile: PathBuf,
        /// The transport of a logical bus, NAME=TRANSPORT (repeat for each bus).
        #[arg(long = "bus", required = true)]
        buses: Vec<String>,
        /// Quit after this many seconds (for scripted checks).
        #[arg(long, value_parser = seconds)]
        duration_s: Option<f64>,
        /// Also show the DIS exercise heard on ADDR:PORT (bare --dis: 127.0.0.1:3000, where
        /// `run --dis` sends by default); positions about the profile's [dis] origin.
        #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, default_missing_value = "127.0.0.1:3000", value_parser = dis::address)]
        dis: Option<std::net::SocketAddr>,
    },
}

#[derive(Debug, Subcommand)]
enum MotionCommand {
    /// Sweep each axis to the platform's limit, then check 100,000 random combined poses.
    Check {
        /// The channel map with [motion.platform].
        #[arg(value_parser = run::CHANNEL_MAPS)]
        profile: PathBuf,
    },
    /// The washout's response to a step or pulse of specific force or angular rate.
    Response {
        /// The channel map (its [motion] washout parameters, or the defaults).
        #[arg(value_parser = run::CHANNEL_MAPS)]
        profile: PathBuf,
        /// AXIS=VALUE: surge, sway, heave in m/s²; roll, pitch, yaw in deg/s.
        #[arg(long)]
        step: String,
        /// Make it a pulse of this length, s.
        #[arg(long)]
        pulse_s: Option<f64>,
        /// How long to run, s.
        #[arg(long, default_value_t = 30.0, value_parser = seconds)]
        duration_s: f64,
        /// Plot input and the six axes here: .svg or .png by extension.
        #[arg(short = 'o', long = "output")]
        output: Option<PathBuf>,
        /// The old chart flag (deprecated: -o chart.svg).
        #[arg(long = "svg", hide = true)]
        deprecated_svg: Option<PathBuf>,
        /// Replace the chart file if it exists.
        #[arg(long)]
        force: bool,
    },
}

#[derive(Debug, Subcommand)]
enum SimCommand {
    /// Run a scenario as fast as possible; write CSV and an 8-channel strip chart.
    Run {
        /// The scenario (hw-profiles/scenarios/*.toml).
        #[arg(value_parser = run::SCENARIOS)]
        scenario: PathBuf,
        /// Write here, by extension: every output row as .csv, the strip chart as .svg or .png
        /// (repeat: -o dive.csv -o dive.svg).
        #[arg(short = 'o', long = "output")]
        outputs: Vec<PathBuf>,
        /// The old chart flags (deprecated: -o chart.svg).
        #[arg(long = "svg", alias = "chart", hide = true)]
        deprecated_chart: Option<PathBuf>,
        /// Replace the output files if they exist.
        #[arg(long)]
        force: bool,
    },
}

#[derive(Debug, Subcommand)]
enum BusCommand {
    /// Print every frame as a candump -L line, decoded with a profile when given; candump's
    /// filters, -t, -l, -T, -n and -e.
    Dump(bus::DumpArgs),
    /// Send frames in cansend syntax (123#DEADBEEF, 1ABCDEF0#00FF, 123##1AABB, 123#R4).
    Send {
        /// socketcan:IFACE, virtual:NAME, or an interface name.
        transport: String,
        /// The frames, sent in order.
        #[arg(required = true)]
        frames: Vec<String>,
    },
    /// Bring a CAN interface up at a bit rate (through rtnetlink, as `ip link set ... type can`).
    Up {
        /// The interface (can0, or socketcan:can0); a vcan takes no bit rate.
        iface: String,
        /// Nominal bit rate, bit/s (125000, 250000, 500000, 1000000).
        #[arg(long)]
        bitrate: Option<u32>,
        /// Sample point as a fraction of the bit (default: the driver's, 0.875 at most rates).
        #[arg(long)]
        sample_point: Option<f64>,
        /// CAN FD (needs --dbitrate).
        #[arg(long, requires = "dbitrate")]
        fd: bool,
        /// CAN FD data-phase bit rate, bit/s.
        #[arg(long, requires = "fd")]
        dbitrate: Option<u32>,
        /// CAN FD data-phase sample point.
        #[arg(long, requires = "fd")]
        dsample_point: Option<f64>,
        /// Restart the controller this long after bus-off, ms (0: never by itself).
        #[arg(long)]
        restart_ms: Option<u32>,
        /// Transmit queue length, frames.
        #[arg(long)]
        txqueuelen: Option<u32>,
    },
    /// Bring a CAN interface down.
    Down {
        /// The interface.
        iface: String,
    },
    /// Show a CAN interface's state, error counters, bit timing and statistics.
    Status {
        /// The interface.
        iface: String,
        /// Print it as one JSON object.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Subcommand)]
enum MapCommand {
    /// Show every bus, message, signal and channel, with a bit-layout drawing per message.
    Show {
        /// The profile (hw-profiles/*.toml).
        #[arg(value_parser = run::CHANNEL_MAPS)]
        profile: PathBuf,
        /// Print the compiled map as JSON instead.
        #[arg(long)]
        json: bool,
    },
    /// List every role and quantity a profile can name, with its table, unit and meaning.
    Roles,
    /// Validate profiles; lists every error of each file and exits 1 if any is invalid.
    Check {
        /// The profiles.
        #[arg(required = true, value_parser = run::CHANNEL_MAPS)]
        profiles: Vec<PathBuf>,
    },
    /// Decode frames (cansend syntax or candump lines); with no FRAME, reads candump output
    /// from stdin, e.g. `candump -L can0 | hilbridge map decode P`.
    Decode {
        /// The profile.
        #[arg(value_parser = run::CHANNEL_MAPS)]
        profile: PathBuf,
        /// Frames such as 123#DEADBEEF or a candump -L line.
        frames: Vec<String>,
        /// Only look ids up on this logical bus.
        #[arg(long)]
        only_bus: Option<String>,
        /// The old name of --only-bus (deprecated: --bus means NAME=TRANSPORT elsewhere).
        #[arg(long = "bus", hide = true)]
        deprecated_bus: Option<String>,
        /// One line per frame: `message(signal: value unit, ...)`, as cantools' --single-line,
        /// a signal mapped to a role in the role's engineering units.
        #[arg(long, conflicts_with = "json")]
        single_line: bool,
        /// With --single-line: every signal's physical value (raw × factor + offset, the signal's
        /// unit), exactly as cantools prints it.
        #[arg(long, requires = "single_line")]
        physical: bool,
        /// One JSON object per frame: t, iface, id, extended, dlc, bus, message, and each
        /// signal's raw, value, unit, label, role and engineering value.
        #[arg(long)]
        json: bool,
    },
    /// Encode ROLE=VALUE (engineering units) or MESSAGE.SIGNAL=VALUE (physical) into frames,
    /// printed in cansend syntax; other signals of those messages take their resting values.
    Encode {
        /// The profile.
        #[arg(value_parser = run::CHANNEL_MAPS)]
        profile: PathBuf,
        /// Assignments such as helm.rudder=15 or daq_buttons.zero_mode=1.
        #[arg(required = true)]
        assignments: Vec<String>,
        /// Refuse a value outside its role's range (otherwise it is clamped, with a warning).
        #[arg(long)]
        strict: bool,
    },
    /// Convert a DBC file's messages and signals into profile TOML, ready for roles to be added;
    /// warnings (each naming its DBC line) go to stderr and into the TOML as comments.
    ImportDbc {
        /// The DBC file.
        dbc: PathBuf,
        /// The logical bus the messages travel on.
        #[arg(long, default_value = "cab")]
        assign_bus: String,
        /// The old name of --assign-bus (deprecated: --bus means NAME=TRANSPORT elsewhere).
        #[arg(long = "bus", hide = true)]
        deprecated_bus: Option<String>,
        /// Only these messages (comma-separated names).
        #[arg(long, value_delimiter = ',')]
        messages: Vec<String>,
        /// The DBC node that is the bridge: the messages it transmits become to_rig.
        #[arg(long)]
        bridge_node: Option<String>,
        /// Write the profile here instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Replace the output file if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Write a CANopen node's profile from its EDS (CiA 306): a message per PDO it maps by
    /// default, with a signal per mapped object, and its [[canopen_node]] table; what is not read
    /// is a warning naming its line (on stderr and as comments in the TOML).
    ImportEds {
        /// The EDS (or DCF) file.
        eds: PathBuf,
        /// The node's id, 1..=127.
        #[arg(long, value_parser = clap::value_parser!(u8).range(1..=127))]
        node_id: u8,
        /// The logical bus the node is on.
        #[arg(long, default_value = "cab")]
        assign_bus: String,
        /// The node's name in the profile (default: node_N).
        #[arg(long)]
        name: Option<String>,
        /// Write the profile here instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Replace the output file if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Write a profile's messages and signals as a DBC file (cantools and other tools load it).
    ExportDbc {
        /// The profile.
        #[arg(value_parser = run::CHANNEL_MAPS)]
        profile: PathBuf,
        /// Write the DBC here instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Replace the output file if it exists.
        #[arg(long)]
        force: bool,
    },
}

/// A writer for one log event (the `tracing` subscriber's `MakeWriter`): stderr, or the
/// monitor's log pane while it is on screen.
pub(crate) fn log_writer() -> log_pane::EventWriter {
    log_pane::EventWriter::default()
}

/// Parses the command line, runs the command, and turns its outcome into an exit code.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Command::Map(command) => map::run(command),
        Command::Bus(command) => bus::run(command),
        Command::Canopen(command) => canopen::run(command),
        Command::Fmu(command) => fmu::run(command),
        Command::Sim(SimCommand::Run { scenario, outputs, deprecated_chart, force }) => {
            sim::sort_outputs(&outputs, deprecated_chart.as_ref()).and_then(|(csv, svg)| {
                sim::run(&scenario, sim::Files { csv: csv.as_deref(), svg: svg.as_deref(), force })
            })
        }
        Command::Motion(MotionCommand::Check { profile }) => motion::check(&profile),
        Command::Motion(MotionCommand::Response {
            profile,
            step,
            pulse_s,
            duration_s,
            output,
            deprecated_svg,
            force,
        }) => {
            let chart = renamed(output, deprecated_svg.map(Some), "motion response --svg", "-o");
            motion::response(&profile, &step, pulse_s, duration_s, chart.as_deref(), force)
        }
        Command::Demo {
            profile,
            vehicle,
            duration_s,
            rate_hz,
            monitor,
            quiet,
            record,
            buses,
            station,
            dis,
            cigi,
        } => {
            let session =
                demo::Session { duration_s, rate_hz, monitor, quiet, record, station, dis, cigi, buses };
            demo::run((profile.as_deref(), &vehicle), session)
        }
        Command::Run(options) => run::run(options),
        Command::Emulate(options) => emulate::run(options),
        Command::Calibrate(options) => calibrate::run(options),
        Command::Panel(command) => panel::run(command),
        Command::Replay(options) => replay::run(options),
        Command::Plot(options) => plot::run(options),
        Command::Completions { shell } => completions(shell),
        Command::Man { all: None, .. } => manual(),
        Command::Man { all: Some(dir), force } => manual_pages(&dir, force),
        Command::Monitor { profile, buses, duration_s, dis } => {
            monitor::run(&profile, &buses, duration_s, dis)
        }
    };
    match outcome {
        Ok(code) => code,
        Err(error) if is_broken_pipe(&error) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {}", hilbridge::text::error_chain(error.as_ref()));
            ExitCode::from(2)
        }
    }
}

/// Writes the completion script for `shell` to stdout (made in memory first: clap_complete
/// panics on a write error, and a full or closed stdout must be an error or a quiet exit).
fn completions(shell: clap_complete::Shell) -> anyhow::Result<ExitCode> {
    let mut script = Vec::new();
    clap_complete::generate(shell, &mut <Cli as clap::CommandFactory>::command(), "hilbridge", &mut script);
    let mut out = std::io::stdout().lock();
    std::io::Write::write_all(&mut out, &script)?;
    std::io::Write::flush(&mut out)?;
    Ok(ExitCode::SUCCESS)
}

/// Writes the manual page (roff) to stdout: every subcommand with what it does.
fn manual() -> anyhow::Result<ExitCode> {
    let mut out = std::io::stdout().lock();
    clap_mangen::Man::new(<Cli as clap::CommandFactory>::command()).render(&mut out)?;
    Ok(ExitCode::SUCCESS)
}

/// Writes a manual page for the program and every command below it into `dir` (the pages the
/// main one refers to, `hilbridge-map.1`, `hilbridge-map-decode.1`...); a page that exists is
/// kept unless `force`.
fn manual_pages(dir: &std::path::Path, force: bool) -> anyhow::Result<ExitCode> {
    fn pages(command: clap::Command, into: &mut Vec<clap_mangen::Man>) {
        for sub in command.get_subcommands().filter(|s| !s.is_hide_set()).cloned() {
            pages(sub, into);
        }
        into.push(clap_mangen::Man::new(command));
    }
    let mut command = <Cli as clap::CommandFactory>::command().disable_help_subcommand(true);
    command.build();
    let mut all = Vec::new();
    pages(command, &mut all);
    anyhow::Context::with_context(std::fs::create_dir_all(dir), || {
        format!("cannot create {}", dir.display())
    })?;
    let paths: Vec<PathBuf> = all.iter().map(|page| dir.join(page.get_filename())).collect();
    if let Some(existing) = paths.iter().find(|p| !force && std::fs::symlink_metadata(p).is_ok()) {
        anyhow::bail!(
            "{} exists (hint: --force replaces the pages, or choose another folder)",
            existing.display()
        );
    }
    for (page, path) in all.iter().zip(&paths) {
        let mut bytes = Vec::new();
        page.render(&mut bytes)?;
        output::write_file(path, &bytes)?;
    }
    out!("{} manual pages in {} (man -l {}/hilbridge.1)", paths.len(), dir.display(), dir.display())?;
    Ok(ExitCode::SUCCESS)
}

/// True when the reader of our output went away (`hilbridge ... | head`): not an error.
fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// A flag's value under its new name, or under its deprecated old one with a warning.
fn renamed<T>(new: T, old: Option<T>, old_flag: &str, new_flag: &str) -> T {
    match old {
        Some(value) => {
            eprintln!(
                "warning: {old_flag} is deprecated, use {new_flag} (--bus means NAME=TRANSPORT in run, demo and monitor)"
            );
            value
        }
        None => new,
    }
}

/// The longest `--duration-s` taken, s (a year).
const MAX_DURATION_S: f64 = 365.0 * 86_400.0;

/// A `--duration-s` value: a finite number of seconds above zero, at most a year.
fn seconds(text: &str) -> Result<f64, String> {
    let value: f64 = text.parse().map_err(|_| format!("'{text}' is not a number of seconds"))?;
    if value.is_finite() && value > 0.0 && value <= MAX_DURATION_S {
        Ok(value)
    } else {
        Err(format!(
            "{text} s is not a duration (hint: a number of seconds above 0, at most {MAX_DURATION_S})"
        ))
    }
}

/// Formats a number with up to six decimals and no trailing zeros.
fn number(value: f64) -> String {
    if value.is_nan() || value.is_infinite() {
        return value.to_string();
    }
    let text = format!("{value:.6}");
    let trimmed = text.trim_end_matches('0').trim_end_matches('.');
    if trimmed == "-0" { "0".into() } else { trimmed.into() }
}
