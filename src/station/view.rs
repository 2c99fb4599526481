//! What the station's HTTP API and WebSocket say, as JSON: the session's channels with their
//! units, ranges and markings ([`Channels`], fixed for the session), and a moment of the rig
//! ([`LiveView`], from its snapshot). Both are built on the cold side from what the rig
//! publishes; nothing here reads a bus.

use serde::Serialize;

use crate::cueing::Actuator;
use crate::cycle::bridge::{FaultCause, error_code};
use crate::cycle::pacing::LiveStats;
use crate::cycle::{Lifecycle, commands::Command};
use crate::dynamics::Mode;
use crate::profile::{Channel, ChannelMap, ScaledOutput};
use crate::rig::{RigInfo, Snapshot};
use crate::roles::RoleId;
use crate::transport::BusState;

/// One dial, status field or motion axis the channel map sends.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Dial {
    /// The quantity, e.g. `instrument.depth`.
    pub quantity: &'static str,
    /// What the station calls it: the profile's `label`, else a readable form of the quantity.
    pub label: String,
    /// Its unit (an actuator's: `m` for linear legs, `deg` for cranks).
    pub unit: &'static str,
    /// What it shows.
    pub description: &'static str,
    /// The low end of its scale, engineering units.
    pub low: f64,
    /// The high end.
    pub high: f64,
    /// What it reads while inactive.
    pub neutral: f64,
    /// The values that have a name (a status field's value table), engineering units.
    pub values: Vec<NamedValue>,
}

/// A value with a name, e.g. mode 2, `zero`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NamedValue {
    /// The engineering value.
    pub value: f64,
    /// Its name.
    pub name: String,
}

/// One lamp or indicator.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Lamp {
    /// The quantity, e.g. `lamp.ready_simulate`.
    pub quantity: &'static str,
    /// What the station calls it: the profile's `label`, else a readable form of the quantity.
    pub label: String,
    /// What it shows.
    pub description: &'static str,
}

/// A vehicle reading (what the strip chart can plot).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Reading {
    /// The quantity.
    pub quantity: &'static str,
    /// A readable form of it.
    pub label: String,
    /// Its unit.
    pub unit: &'static str,
    /// What it is.
    pub description: &'static str,
}

/// Everything the station shows, named once for the session (`GET /api/channels`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Channels {
    /// The channel map's name.
    pub profile: String,
    /// The vehicle's kind.
    pub vehicle_kind: &'static str,
    /// Cycles per second.
    pub rate_hz: f64,
    /// The profile lets the station arm and disarm.
    pub station_may_arm: bool,
    /// The instructor failures the vehicle knows, by index.
    pub failures: &'static [&'static str],
    /// The `[[output]]` dials and status fields, in the order of [`LiveView::outputs`].
    pub outputs: Vec<Dial>,
    /// The `[[motion_axis]]` axes with their range, in the order of [`LiveView::axes`].
    pub axes: Vec<Dial>,
    /// The `[[lamp]]` lamps, in the order of [`LiveView::lamps`].
    pub lamps: Vec<Lamp>,
    /// The vehicle's readings, in the order of [`LiveView::readings`].
    pub readings: Vec<Reading>,
    /// The logical buses, in the order of [`LiveView::buses`].
    pub buses: Vec<String>,
    /// Where and how fast the vehicle's profile starts it: its initial condition, what a
    /// reposition to the vehicle's start gives.
    pub start: PositionView,
}

/// A quantity's name as words: its family dropped, underscores as spaces
/// (`instrument.depth_rate` → `depth rate`).
pub fn readable(name: &str) -> String {
    name.split_once('.').map_or(name, |(_, rest)| rest).replace('_', " ")
}

fn label_of(quantity: RoleId, label: Option<&String>) -> String {
    label.cloned().unwrap_or_else(|| readable(quantity.spec().name))
}

/// The dial of `output`, the map's `channel`, in `unit`.
fn dial(map: &ChannelMap, channel: Channel, output: &ScaledOutput, unit: &'static str) -> Dial {
    let spec = output.quantity.spec();
    let (low, high) = output.scaling.curve.x_range();
    let mut values: Vec<NamedValue> = map
        .named_values(channel)
        .into_iter()
        .map(|(value, name)| NamedValue { value, name: name.to_owned() })
        .collect();
    if values.is_empty() && spec.name == "status.error_code" {
        values = error_code_names(low, high);
    }
    Dial {
        quantity: spec.name,
        label: label_of(output.quantity, output.label.as_ref()),
        unit,
        description: spec.description,
        low,
        high,
        neutral: output.neutral,
        values,
    }
}

/// An actuator axis's unit from the platform's legs (`m` linear, `deg` cranks); any other
/// axis's own.
fn axis_unit(map: &ChannelMap, axis: &ScaledOutput) -> &'static str {
    let platform = map.motion.as_ref().and_then(|m| m.platform.as_ref());
    match (axis.actuator(), platform.map(|p| p.actuator)) {
        (Some(_), Some(Actuator::Linear)) => "m",
        (Some(_), Some(Actuator::Rotary(_))) => "deg",
        _ => axis.quantity.spec().unit,
    }
}

/// The bridge's own error codes with their names, for a status field with no value table.
pub(super) fn error_code_names(low: f64, high: f64) -> Vec<NamedValue> {
    (0..=u8::MAX)
        .filter(|code| (low..=high).contains(&f64::from(*code)))
        .filter_map(|code| error_code::name(code).map(|name| (code, name)))
        .map(|(code, name)| NamedValue { value: f64::from(code), name: name.to_owned() })
        .collect()
}

impl Channels {
    /// The channels of a session over `map` (whose rig's names are `info`).
    pub fn of(map: &ChannelMap, info: &RigInfo) -> Channels {
        let outputs = (map.outputs.iter().enumerate())
            .map(|(i, o)| dial(map, Channel::Output(i), o, o.quantity.spec().unit))
            .collect();
        let axes = (map.axes.iter().enumerate())
            .map(|(i, a)| dial(map, Channel::Axis(i), a, axis_unit(map, a)))
            .collect();
        let lamps = map
            .lamps
            .iter()
            .map(|l| Lamp {
                quantity: l.quantity.spec().name,
                label: label_of(l.quantity, l.label.as_ref()),
                description: l.quantity.spec().description,
            })
            .collect();
        let readings = info
            .quantities
            .iter()
            .map(|q| Reading {
                quantity: q.spec().name,
                label: readable(q.spec().name),
                unit: q.spec().unit,
                description: q.spec().description,
            })
            .collect();
        Channels {
            profile: map.name.clone(),
            vehicle_kind: info.vehicle_kind,
            rate_hz: info.rate_hz,
            station_may_arm: map.station_may_arm,
            failures: info.failures,
            outputs,
            axes,
            lamps,
            readings,
            buses: info.buses.clone(),
            start: PositionView {
                north_m: info.start_eta[0],
                east_m: info.start_eta[1],
                depth_m: info.start_eta[2],
                heading_deg: super::history::heading_deg(info.start_eta[5]),
                speed_m_s: info.start_speed_m_s,
            },
        }
    }
}

/// A bus's health as the station shows it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BusView {
    /// `active`, `passive`, `bus_off` or `down`.
    pub state: &'static str,
    /// Frames received.
    pub rx: u64,
    /// Frames sent.
    pub tx: u64,
    /// Error frames.
    pub errors: u64,
    /// Frames dropped either way.
    pub dropped: u64,
}

/// Where the vehicle is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PositionView {
    /// North of the simulation's origin, m.
    pub north_m: f64,
    /// East, m.
    pub east_m: f64,
    /// Depth, m.
    pub depth_m: f64,
    /// Heading, degrees 0..360.
    pub heading_deg: f64,
    /// Speed ahead (surge), m/s.
    pub speed_m_s: f64,
}

/// The ocean current the instructor has set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CurrentView {
    /// Speed, m/s (with the gusts, when turbulence blows).
    pub speed_m_s: f64,
    /// The direction it sets towards, degrees true.
    pub towards_deg: f64,
}

/// A moment of the rig (`GET /api/snapshot`, and each WebSocket message).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LiveView {
    /// The cycle counter.
    pub tick: u64,
    /// Simulated time, s (cycles over the rate).
    pub time_s: f64,
    /// `starting`, `ready`, `armed`, `fault` or `parking`.
    pub lifecycle: &'static str,
    /// `normal`, `freeze` or `zero`.
    pub mode: &'static str,
    /// The fault's status code (0 none).
    pub error_code: u8,
    /// The fault's reason in words, if the rig is in its fault state.
    pub fault: Option<String>,
    /// The instructor's emergency stop is latched: nothing arms until it is reset.
    pub emergency_stop: bool,
    /// READY SIMULATE: simulating in real time.
    pub ready_simulate: bool,
    /// The messages START still waits for.
    pub missing: Vec<String>,
    /// Every `[[output]]` as sent now.
    pub outputs: Vec<f64>,
    /// Every `[[motion_axis]]` as sent now.
    pub axes: Vec<f64>,
    /// Every `[[lamp]]`.
    pub lamps: Vec<bool>,
    /// Every vehicle reading.
    pub readings: Vec<f64>,
    /// Where the vehicle is.
    pub position: PositionView,
    /// Each bus's health.
    pub buses: Vec<BusView>,
    /// Cycle time p50, µs.
    pub cycle_p50_us: u128,
    /// Cycle time p99, µs.
    pub cycle_p99_us: u128,
    /// Cycle time, the longest, µs.
    pub cycle_max_us: u128,
    /// Overruns since start.
    pub overruns: u64,
    /// Faults since start.
    pub faults: u64,
    /// Commands applied and refused since start.
    pub commands: [u64; 2],
    /// The instructor's mode (`None`: the console's).
    pub instructor_mode: Option<&'static str>,
    /// The instructor's current.
    pub current: Option<CurrentView>,
    /// The turbulence blowing: σ m/s, time scale s.
    pub turbulence: Option<[f64; 2]>,
    /// The instructor failures set, by index.
    pub failures: Vec<usize>,
    /// Where the rig records now.
    pub recording: Option<String>,
    /// The DIS exercise, when the rig has joined one.
    pub exercise: Option<crate::attach::dis_gateway::Board>,
    /// The CIGI host's counters and the IG's last Start of Frame, when the rig drives one.
    pub image_generator: Option<crate::attach::cigi_host::HostStats>,
    /// The lesson plan running, if one is.
    pub lesson: Option<super::lesson::LessonView>,
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Normal => "normal",
        Mode::Freeze => "freeze",
        Mode::Zero => "zero",
    }
}

fn lifecycle_name(lifecycle: Lifecycle) -> &'static str {
    match lifecycle {
        Lifecycle::Starting => "starting",
        Lifecycle::Ready => "ready",
        Lifecycle::Armed => "armed",
        Lifecycle::Fault(_) => "fault",
        Lifecycle::Parking => "parking",
    }
}

/// A fault's reason in the instructor's words.
pub fn fault_reason(cause: FaultCause, info: &RigInfo) -> String {
    let message = |m: usize| info.messages.get(m).map_or("?", String::as_str).to_owned();
    let bus = |b: usize| info.buses.get(b).map_or("?", String::as_str).to_owned();
    match cause {
        FaultCause::StaleInput(m) => format!("critical input {} went silent", message(m)),
        FaultCause::BusOff(b) => format!("bus {} went bus-off", bus(b)),
        FaultCause::BusDown(b) => format!("bus {} went down", bus(b)),
        FaultCause::Overruns => "the cycle overran its deadline too often".to_owned(),
        FaultCause::MotionInput => "the motion cueing gave a non-finite pose".to_owned(),
        FaultCause::Simulation => "the vehicle model diverged (its state is no longer finite)".to_owned(),
        FaultCause::Device(fault) => crate::attach::canopen_master::explain(&fault, &info.devices),
        FaultCause::MotionBase(problem) => motion_base_reason(problem, info),
        FaultCause::EmergencyStop => "the instructor's emergency stop".to_owned(),
    }
}

/// The motion base's problem in the instructor's words.
fn motion_base_reason(problem: crate::cycle::feedback::MotionProblem, info: &RigInfo) -> String {
    use crate::cycle::feedback::MotionProblem;
    match problem {
        MotionProblem::Fault => "the motion base reports a fault (motion.fault)".to_owned(),
        MotionProblem::EmergencyStop => {
            "the motion base's emergency stop is pressed (motion.estop)".to_owned()
        }
        MotionProblem::NotReady => {
            "the motion base is no longer ready (motion.ready dropped or went silent)".to_owned()
        }
        MotionProblem::FollowingError { axis } => {
            let name = info.axes.get(usize::from(axis)).map_or("?", |q| q.spec().name);
            format!(
                "{name}: following error (the motion base's actual position strayed from the commanded one too long)"
            )
        }
    }
}

fn bus_view(health: &crate::transport::Health) -> BusView {
    let state = match health.state {
        BusState::Active => "active",
        BusState::Passive => "passive",
        BusState::BusOff => "bus_off",
        BusState::Down => "down",
    };
    BusView {
        state,
        rx: health.rx_frames,
        tx: health.tx_frames,
        errors: health.errors.frames,
        dropped: health.rx_dropped + health.tx_dropped,
    }
}

impl LiveView {
    /// The view of `snapshot` (named by `info`), with the cycle statistics, the recording and
    /// the DIS exercise.
    pub fn of(
        snapshot: &Snapshot,
        info: &RigInfo,
        stats: &LiveStats,
        recording: Option<String>,
        exercise: Option<crate::attach::dis_gateway::Board>,
    ) -> LiveView {
        let report = &snapshot.report;
        let instructor = &snapshot.instructor;
        let fault = match report.lifecycle {
            Lifecycle::Fault(cause) => Some(fault_reason(cause, info)),
            _ => None,
        };
        let live = report.lifecycle.simulates();
        LiveView {
            tick: report.tick,
            time_s: report.tick as f64 / info.rate_hz,
            lifecycle: lifecycle_name(report.lifecycle),
            mode: mode_name(report.mode),
            error_code: snapshot.error_code,
            fault,
            emergency_stop: snapshot.emergency_stop,
            ready_simulate: live,
            missing: (snapshot.missing.iter().filter_map(|m| info.messages.get(*m).cloned()))
                .chain(snapshot.motion_base_waiting.then(|| "the motion base (motion.ready)".to_owned()))
                .collect(),
            outputs: snapshot.outputs.clone(),
            axes: snapshot.axes.clone(),
            lamps: snapshot.lamps.clone(),
            readings: snapshot.readings.clone(),
            position: PositionView {
                north_m: snapshot.state.eta[0],
                east_m: snapshot.state.eta[1],
                depth_m: snapshot.state.eta[2],
                heading_deg: super::history::heading_deg(snapshot.state.eta[5]),
                speed_m_s: snapshot.state.nu[0],
            },
            buses: snapshot.buses.iter().map(bus_view).collect(),
            cycle_p50_us: stats.cycle_time.quantile(0.5).as_micros(),
            cycle_p99_us: stats.cycle_time.quantile(0.99).as_micros(),
            cycle_max_us: stats.cycle_time.max().as_micros(),
            overruns: snapshot.counters.overruns,
            faults: snapshot.counters.faults,
            commands: [snapshot.counters.commands, snapshot.counters.commands_refused],
            instructor_mode: instructor.mode.map(mode_name),
            current: instructor
                .current
                .map(|c| CurrentView { speed_m_s: c.speed_m_s(), towards_deg: c.towards_deg() }),
            turbulence: instructor.turbulence.map(|t| [t.intensity_m_s, t.time_scale_s]),
            failures: (0..32).filter(|i| instructor.failed(*i)).collect(),
            recording,
            exercise,
            image_generator: None,
            lesson: None,
        }
    }
}

/// True for a command that arms or disarms (what only a profile with `station_may_arm` lets the
/// station send).
pub fn arms(command: &Command) -> bool {
    matches!(command, Command::Arm | Command::Disarm)
}

/// True for the commands that stop or hold the rig: they are rate-limited apart from the rest,
/// so a flood of others from the same client never keeps one from the rig.
pub fn stops(command: &Command) -> bool {
    matches!(command, Command::EmergencyStop | Command::Disarm | Command::Freeze | Command::Zero)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cab() -> ChannelMap {
        crate::station::utnrs_cab().0
    }

    fn info(map: &ChannelMap) -> RigInfo {
        RigInfo { outputs: map.outputs.iter().map(|o| o.quantity).collect(), ..crate::station::utnrs_cab().1 }
    }

    fn output<'a>(channels: &'a Channels, quantity: &str) -> &'a Dial {
        channels.outputs.iter().chain(&channels.axes).find(|d| d.quantity == quantity).unwrap()
    }

    fn names(dial: &Dial) -> Vec<(f64, &str)> {
        dial.values.iter().map(|v| (v.value, v.name.as_str())).collect()
    }

    #[test]
    fn status_fields_name_their_values_from_the_profile_or_the_bridge() {
        let map = cab();
        let channels = Channels::of(&map, &info(&map));
        let mode = output(&channels, "status.mode");
        assert_eq!(names(mode), [(0.0, "normal"), (1.0, "sink/freeze"), (2.0, "zero")]);
        assert_eq!(names(output(&channels, "status.realtime")), [(0.0, "timeshared"), (1.0, "real-time")]);
        let errors = names(output(&channels, "status.error_code"));
        assert!(errors.contains(&(0.0, "none")), "{errors:?}");
        assert!(errors.contains(&(20.0, "emergency stop")), "{errors:?}");
        assert!(errors.iter().all(|(code, _)| error_code::name(*code as u8).is_some()));
        assert!(output(&channels, "instrument.depth").values.is_empty());
    }

    #[test]
    fn every_dial_is_labelled_by_the_profile_or_by_its_name_in_words() {
        let map = cab();
        let channels = Channels::of(&map, &info(&map));
        assert_eq!(output(&channels, "instrument.depth_rate").label, "depth rate");
        assert_eq!(output(&channels, "instrument.speed_over_bottom").label, "speed over ground");
        assert_eq!(output(&channels, "motion.actuator_3").label, "leg 3");
        assert_eq!(
            channels.lamps.iter().find(|l| l.quantity == "lamp.ready_simulate").unwrap().label,
            "ready simulate"
        );
        assert_eq!(readable("heading"), "heading");
    }

    #[test]
    fn a_linear_leg_is_in_metres_over_the_profiles_range_and_a_crank_in_degrees() {
        let mut map = cab();
        let leg = output(&Channels::of(&map, &info(&map)), "motion.actuator_1").clone();
        assert_eq!((leg.unit, leg.low, leg.high), ("m", 0.0, 1.9));
        assert_eq!(output(&Channels::of(&map, &info(&map)), "motion.roll").unit, "deg");
        let platform = map.motion.as_mut().unwrap().platform.as_mut().unwrap();
        let crank = crate::cueing::stewart::Crank {
            arm_m: 0.3,
            rod_m: 1.2,
            angle_max_deg: 60.0,
            planes_deg: [0.0; 6],
        };
        platform.actuator = Actuator::Rotary(crank);
        assert_eq!(output(&Channels::of(&map, &info(&map)), "motion.actuator_1").unit, "deg");
        map.motion = None;
        assert_eq!(output(&Channels::of(&map, &info(&map)), "motion.actuator_1").unit, "m or deg");
    }
}
