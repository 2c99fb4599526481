//! `hilbridge demo`: the whole rig in one process, no hardware and no root. A scripted console
//! plays the rig's DAQ on an in-process virtual bus: the UTNRS cab (dive on main ballast, trim,
//! drive, turn, zero mode to surface), the same cab flying a standard-equations vehicle with
//! `--vehicle npsauv` (ahead, dive on the stern planes, turn, zero mode), or, with `--vehicle
//! sub300`, the SUB 300 console (switch on, run with the holds, drive, turn by the setpoint,
//! dive, hold); the bridge runs exactly as
//! `hilbridge run` does; a panel decodes the dial and lamp frames it receives and prints them
//! once a second.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use super::number;
use super::run::Watch;
use hilbridge::dynamics::Integrator;
use hilbridge::profile::{Channel, ChannelMap, Direction};
use hilbridge::rig::{Plan, PlanRequest};
use hilbridge::transport::virtual_bus::VirtualBus;
use hilbridge::transport::{AnyTransport, CanTransport, TransportSpec};
use hilbridge::vehicle::registry;

/// One demo: what the scripted console does, what the panel prints.
struct Demo {
    /// The vehicle kinds it flies.
    kinds: &'static [&'static str],
    /// The line printed before it starts.
    intro: &'static str,
    /// From each time on (s), these roles hold these engineering values.
    script: hilbridge::emulate::script::ConsoleScript,
    /// What the panel prints, in order: quantity and label.
    panel: &'static [(&'static str, &'static str)],
    /// The lamps the panel names when they are lit.
    lamps: &'static [&'static str],
}

/// The dials the panel prints for a vehicle flown from the UTNRS cab.
const CAB_PANEL: &[(&str, &str)] = &[
    ("instrument.depth", "depth ft"),
    ("instrument.depth_rate", "rate ft/min"),
    ("instrument.heading", "heading°"),
    ("instrument.speed_through_water", "speed kn"),
    ("instrument.pitch", "pitch°"),
    ("instrument.roll", "roll°"),
    ("instrument.rudder_angle", "rudder°"),
    ("status.mode", "mode"),
];

/// The UTNRS cab: dive on main ballast, trim, drive, turn, zero mode to surface.
const UTNRS: Demo = Demo {
    kinds: &["utnrs"],
    intro: "demo: the UTNRS cab on an in-process bus. The console arms at 1 s; floods main ballast at 3 s (it sinks slowly: about 11 ft by 40 s); drives ahead from 8 s; trims bow down 14-18 s; holds 30 deg of rudder 22-32 s (the heading swings to about 100 deg); zero mode at 40 s takes it back toward its start, up and round (mode zero). A line a second: the dials, the mode, the lamps lit",
    script: hilbridge::emulate::script::UTNRS_DEMO,
    panel: CAB_PANEL,
    lamps: &[
        "lamp.ready_simulate",
        "lamp.armed",
        "indicator.main_ballast",
        "indicator.variable_ballast",
        "indicator.trim_pitch",
        "lamp.zero_mode",
        "lamp.fault",
    ],
};

/// The SUB 300 console: switch on at INITIAL CONDITION, RUN with the heading and depth holds,
/// drive ahead, turn to 090 by the setpoint selector, dive on the Z thumbwheel, HOLD, RUN on.
const SUB300: Demo = Demo {
    kinds: &["sub300", "bluerov2"],
    intro: "demo: the SUB 300 console on an in-process bus; ON at 1 s (the camera panning 30° right and tilting 20° down), RUN at 3 s with the heading and depth holds, ahead, turn to 090, dive 10 s, HOLD at 45 s, RUN again at 50 s",
    script: hilbridge::emulate::script::SUB300_DEMO,
    panel: &[
        ("rov.depth", "depth m"),
        ("rov.depth_rate", "rate m/min"),
        ("rov.heading_setpoint", "set°"),
        ("rov.heading", "heading°"),
        ("rov.thruster_rpm_1", "rpm 1"),
        ("rov.thruster_rpm_2", "2"),
        ("rov.thruster_rpm_3", "3"),
        ("rov.thruster_rpm_4", "4"),
        ("rov.thruster_rpm_5", "5"),
        ("status.mode", "mode"),
    ],
    lamps: &[],
};

/// A standard-equations vehicle (the NPS AUV II, which starts under way) on the UTNRS cab: arm,
/// full ahead, dive on
/// the stern planes (the cab's stern angle down), level off, turn to starboard at full rudder,
/// straighten, and zero mode returns it to its initial condition.
const STANDARD: Demo = Demo {
    kinds: &["standard_equations"],
    intro: "demo: a standard-equations vehicle on the UTNRS cab on an in-process bus; the console arms at 1 s, holds full ahead from 2 s, dives on the stern planes at 8 s, levels off from 14 s, turns to starboard at 25 s, straightens at 40 s, then zero mode returns it to its start",
    script: hilbridge::emulate::script::STANDARD_DEMO,
    panel: CAB_PANEL,
    lamps: &["lamp.ready_simulate", "lamp.armed", "lamp.zero_mode", "lamp.fault"],
};

/// How a demo session runs.
pub(super) struct Session {
    /// How long, s.
    pub duration_s: f64,
    /// The cycle rate (default: the console profile's, else 100 Hz).
    pub rate_hz: Option<f64>,
    /// The bus monitor instead of the panel lines.
    pub monitor: bool,
    /// No panel lines (a demo in the background of a shell): only the summary at the end.
    pub quiet: bool,
    /// Record into this directory.
    pub record: Option<PathBuf>,
    /// The instructor's station.
    pub station: super::station::StationArgs,
    /// The DIS exercise.
    pub dis: super::dis::DisArgs,
    /// The image generator.
    pub cigi: super::cigi::CigiArgs,
    /// `NAME=TRANSPORT` for each bus put on a real transport instead of an in-process one.
    pub buses: Vec<String>,
}

/// Runs the demo of the vehicle profile at `vehicle` on its kind's shipped console (the SUB 300
/// console's script for a vehicle that flies from it, the UTNRS cab's for the UTNRS, the
/// standard-equations vehicles and an FMU on the cab), or on `profile`.
pub(super) fn run((profile, vehicle): (Option<&Path>, &Path), session: Session) -> Result<ExitCode> {
    let Session { duration_s, rate_hz, monitor, quiet, record, station, dis, cigi, buses } = session;
    let model = registry::load(vehicle, Integrator::Rk4)?;
    let kind = model.kind();
    let console = registry::kind(kind).console;
    let by_console = if console == registry::UTNRS_CAB { &UTNRS } else { &SUB300 };
    let demo =
        [&UTNRS, &SUB300, &STANDARD].into_iter().find(|d| d.kinds.contains(&kind)).unwrap_or(by_console);
    let profile = profile.unwrap_or(Path::new(console));
    let request = PlanRequest { rate_hz, ..PlanRequest::new(profile, vehicle) };
    let plan = Plan::resolve(&request)?;
    let map = plan.map.clone();
    let Ports { bridge: bridge_ports, rig: rig_ports, monitor: monitor_ports, names } =
        Ports::open(&map, &super::run::given_specs(&map, &buses)?, monitor)?;
    let rig = plan.start(bridge_ports, names, record.as_deref())?;
    let gateway = dis.start(rig.link(), &map, vehicle)?;
    let image_generator = cigi.start(rig.link())?;
    let station = station.start(rig.link(), &map, gateway.as_ref(), image_generator.as_ref())?;
    let stop = Arc::new(AtomicBool::new(false));
    let console = {
        let (map, stop) = (map.clone(), stop.clone());
        let print = !monitor && !quiet;
        std::thread::Builder::new()
            .name("demo-rig".into())
            .spawn(move || play_rig(demo, &map, rig_ports, &stop, print))?
    };
    if !monitor && !quiet {
        let _ = out!("{}", demo.intro);
    }
    let bridge = if monitor {
        let board = gateway.as_ref().map(hilbridge::attach::dis_gateway::Gateway::board);
        let contacts = || board.as_ref().map_or_else(Vec::new, |b| b.read().contacts);
        let feed = board.is_some().then_some(&contacts as super::monitor::ExerciseFeed);
        let logging = Arc::new(AtomicBool::new(false));
        let logger = super::run::log_lifecycle(rig.link(), logging.clone())?;
        let watched =
            super::monitor::watch(map, monitor_ports, Some(Duration::from_secs_f64(duration_s)), feed);
        logging.store(true, Ordering::Relaxed);
        logger.join().map_err(|_| anyhow::anyhow!("the lifecycle logger panicked"))?;
        watched?;
        drop(station);
        let bridge = rig.stop()?;
        super::dis::stop(gateway);
        bridge
    } else {
        drop(monitor_ports);
        Watch { duration_s: Some(duration_s), show_status: false }.until_stopped(rig, station, gateway)?
    };
    super::cigi::stop(image_generator);
    stop.store(true, Ordering::Relaxed);
    console.join().map_err(|_| anyhow::anyhow!("the demo rig panicked"))?;
    let c = bridge.counters();
    out!(
        "demo: {} cycles, rx {} tx {}, overruns {}, faults {}",
        bridge.tick(),
        c.rx_frames,
        c.tx_frames,
        c.overruns,
        c.faults
    )?;
    Ok(ExitCode::SUCCESS)
}

/// The demo's ends of each bus: the bridge's, the scripted console's and panel's, the
/// monitor's (if shown), and the names a recording gives them. A bus given as
/// `--bus NAME=TRANSPORT` is opened once per end on that transport (its name is the
/// transport's); every other bus is an in-process one, named after the bus.
struct Ports {
    bridge: Vec<AnyTransport>,
    rig: Vec<AnyTransport>,
    monitor: Vec<Option<AnyTransport>>,
    names: Vec<String>,
}

impl Ports {
    fn open(map: &ChannelMap, given: &[Option<TransportSpec>], monitor: bool) -> Result<Ports> {
        let mut ports = Ports { bridge: Vec::new(), rig: Vec::new(), monitor: Vec::new(), names: Vec::new() };
        for (bus, spec) in map.buses.iter().zip(given) {
            let (name, open): (String, Box<dyn Fn() -> Result<AnyTransport>>) = match spec {
                Some(spec) => {
                    let spec = spec.clone();
                    let name = spec.name().to_owned();
                    (
                        name,
                        Box::new(move || {
                            AnyTransport::open(&spec).with_context(|| format!("opening {spec}"))
                        }),
                    )
                }
                None => {
                    let virtual_bus = VirtualBus::new(8192);
                    (bus.name.clone(), Box::new(move || Ok(AnyTransport::Virtual(virtual_bus.attach()))))
                }
            };
            ports.bridge.push(open()?);
            ports.rig.push(open()?);
            ports.monitor.push(if monitor { Some(open()?) } else { None });
            ports.names.push(name);
        }
        Ok(ports)
    }
}

/// The console (DAQ frames every 20 ms, per the script) and the panel (decode and print).
fn play_rig(demo: &Demo, map: &ChannelMap, mut ports: Vec<AnyTransport>, stop: &AtomicBool, mut print: bool) {
    let started = Instant::now();
    let mut panel: HashMap<&'static str, f64> = HashMap::new();
    let mut next_print = 1.0;
    while !stop.load(Ordering::Relaxed) {
        let t = started.elapsed().as_secs_f64();
        let console = console_at(demo, t);
        for (message, spec) in
            map.messages.iter().enumerate().filter(|(_, m)| m.direction == Direction::FromRig)
        {
            let frame = map.encode_message(message, |channel| console_value(map, &console, channel));
            let _ = ports[spec.bus].try_send(&frame);
        }
        for (bus, port) in ports.iter_mut().enumerate() {
            while let Ok(Some(received)) = port.try_recv() {
                read_panel(map, bus, &received.frame, &mut panel);
            }
        }
        if print && t >= next_print {
            // A reader that went away (`demo | head`) ends the printing, never the console.
            print = print_panel(demo, map, t, &panel).is_ok();
            next_print += 1.0;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn console_at(demo: &Demo, t: f64) -> HashMap<&'static str, f64> {
    let mut values = HashMap::new();
    for (_, settings) in demo.script.iter().filter(|(at, _)| *at <= t) {
        for (role, value) in settings.iter() {
            values.insert(*role, *value);
        }
    }
    values
}

fn console_value(map: &ChannelMap, console: &HashMap<&'static str, f64>, channel: Channel) -> f64 {
    let role = map.role_of(channel).spec().name;
    console.get(role).copied().unwrap_or_else(|| match role {
        "instructor.altitude" => 3000.0,
        _ => map.resting_value(channel),
    })
}

fn read_panel(
    map: &ChannelMap,
    bus: usize,
    frame: &hilbridge::frame::Frame,
    panel: &mut HashMap<&'static str, f64>,
) {
    let Some(message) = map.message_on(bus, frame.id()) else { return };
    for signal in &map.signals[map.messages[message].signals.clone()] {
        if let Some(channel) = signal.channel.filter(|c| matches!(c, Channel::Output(_) | Channel::Lamp(_))) {
            let value = map.engineering_value(channel, signal.codec.decode(frame.padded()));
            panel.insert(map.role_of(channel).spec().name, value);
        }
    }
}

fn print_panel(
    demo: &Demo,
    map: &ChannelMap,
    t: f64,
    panel: &HashMap<&'static str, f64>,
) -> std::io::Result<()> {
    let mut line = format!("t={t:>4.0}s");
    for (quantity, label) in demo.panel {
        let value = match panel.get(quantity) {
            None => "-".to_owned(),
            Some(&mode) if *quantity == "status.mode" => hilbridge::monitor::mode_name(map, mode).to_owned(),
            Some(value) => number((value * 10.0).round() / 10.0),
        };
        line += &format!("  {label} {value}");
    }
    let lamps: Vec<&str> = demo
        .lamps
        .iter()
        .copied()
        .filter(|l| panel.get(l).is_some_and(|v| *v != 0.0))
        .map(|l| l.split_once('.').map_or(l, |(_, n)| n))
        .collect();
    out!("{line}  [{}]", lamps.join(" "))
}
