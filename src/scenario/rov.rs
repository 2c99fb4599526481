//! ROV scenarios for `hilbridge sim run` (`[rov_scenario]` files): any vehicle that flies from
//! the SUB 300 console (the SUB 300, the BlueROV2), behind the vehicle trait. The console's
//! sticks, holds and mode selector from the start and changed by timed or triggered events, a
//! station-keeping pilot (the joystick's X and Y, flown as a pilot flies against a current), and
//! a body wrench held from an event on (thrusters idle), recorded as samples of named SI columns
//! for CSV and strip charts, the common rigid-body columns among them.
//!
//! Same two stages as the UTNRS scenarios (the serde mirror in [`super::rov_raw`], then checks
//! with located errors); running is pure: [`run`] steps the model and hands each sample on.

use std::path::Path;

use super::common::{YawUnwrap, common_values};
use super::rov_raw::{RawConsole, RawPilot, RawRovScenarioFile};
use super::{Checker, Trigger, beside, fires, load_with, read};
use crate::dynamics::{ControlImage, Current, Integrator, VehicleModel};
use crate::profile::error::{LoadError, ProfileErrors, Source};
use crate::roles::{self, RoleId, id};
use crate::rov::vehicle::{RovControls, RovMode};
use crate::sim::KNOT;
use crate::vehicle::{VehicleError, VehicleKind, registry};

/// Every recorded column: name and unit, in CSV order.
pub const COLUMNS: [(&str, &str); 24 + 7] = [
    ("time_s", "s"),
    ("north_m", "m"),
    ("east_m", "m"),
    ("depth_m", "m"),
    ("roll_deg", "deg"),
    ("pitch_deg", "deg"),
    ("heading_deg", "deg"),
    ("heading_setpoint_deg", "deg"),
    ("u_m_s", "m/s"),
    ("v_m_s", "m/s"),
    ("w_m_s", "m/s"),
    ("r_deg_s", "deg/s"),
    ("depth_rate_m_min", "m/min"),
    ("speed_through_water_kn", "kn"),
    ("station_error_m", "m"),
    ("rpm_1", "rpm"),
    ("rpm_2", "rpm"),
    ("rpm_3", "rpm"),
    ("rpm_4", "rpm"),
    ("rpm_5", "rpm"),
    ("mode", "code"),
    ("rpm_6", "rpm"),
    ("rpm_7", "rpm"),
    ("rpm_8", "rpm"),
    ("down_m", "m"),
    ("roll_rad", "rad"),
    ("pitch_rad", "rad"),
    ("yaw_rad", "rad"),
    ("p_rad_s", "rad/s"),
    ("q_rad_s", "rad/s"),
    ("r_rad_s", "rad/s"),
];

/// One row of recorded values, in [`COLUMNS`] order.
pub type RovSample = [f64; COLUMNS.len()];

/// The chart's channels when the scenario names none.
pub const DEFAULT_CHART: [&str; 8] = [
    "heading_deg",
    "heading_setpoint_deg",
    "depth_m",
    "depth_rate_m_min",
    "u_m_s",
    "station_error_m",
    "rpm_1",
    "rpm_5",
];

/// The index of a column by name.
pub fn column(name: &str) -> Option<usize> {
    COLUMNS.iter().position(|(n, _)| *n == name)
}

/// A console change: the keys given, and the mode they name.
#[derive(Clone, Debug, Default)]
pub struct ConsolePatch {
    raw: RawConsole,
    mode: Option<RovMode>,
}

/// A change during the run.
#[derive(Clone, Debug)]
pub struct RovEvent {
    /// When it fires (once).
    pub trigger: Trigger,
    /// What it changes on the console.
    pub console: ConsolePatch,
    /// What it changes of the pilot.
    pub pilot: RawPilot,
    /// A body wrench [X, Y, Z, K, M, N] (N, N·m) held from then on, thrusters idle.
    pub wrench: Option<[f64; 6]>,
}

/// The vehicle profile a scenario flies: its text, read once, and its kind.
#[derive(Clone, Debug)]
pub struct ScenarioVehicle {
    /// The file, as errors name it.
    pub file: String,
    /// Its text.
    pub text: String,
    /// Its kind.
    pub kind: &'static VehicleKind,
}

impl ScenarioVehicle {
    /// A fresh model of the profile.
    pub fn build(&self) -> Result<Box<dyn VehicleModel>, VehicleError> {
        (self.kind.build)(&self.file, &self.text, Integrator::Rk4)
    }
}

/// A validated SUB 300 scenario.
#[derive(Clone, Debug)]
pub struct RovScenario {
    /// Its name.
    pub name: String,
    /// What it shows.
    pub description: String,
    /// The vehicle profile.
    pub vehicle: ScenarioVehicle,
    /// Where it starts, at rest (η), if the scenario says (else the profile's initial condition).
    pub start: Option<[f64; 6]>,
    /// The scenario's ocean current (over the profile's).
    pub current: Option<Current>,
    /// The start position (north, east): the station the pilot keeps and the station error is
    /// measured from.
    pub station: [f64; 2],
    /// Step, s.
    pub step_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Row interval, s.
    pub output_interval_s: f64,
    /// The chart's columns.
    pub chart: Vec<usize>,
    /// The console at the start.
    pub console: RovControls,
    /// The pilot at the start.
    pub pilot: RawPilot,
    /// Events, in file order.
    pub events: Vec<RovEvent>,
}

/// Reads an ROV scenario and the ROV profile it names (relative to the scenario file).
pub fn load(path: &Path) -> Result<RovScenario, LoadError> {
    from_text(path, &read(path)?)
}

/// The ROV scenario whose file at `path` holds `text`.
pub(super) fn from_text(path: &Path, text: &str) -> Result<RovScenario, LoadError> {
    load_with(path, text, &COLUMNS, |checker, raw: &RawRovScenarioFile| {
        let vehicle = console_vehicle(&beside(path, &raw.rov_scenario.vehicle))?;
        let mut scenario = checker.build_rov(raw, vehicle);
        let mut model = scenario.vehicle.build()?;
        if let Some(start) = &scenario.start {
            model.set_start(start, 0.0);
        }
        let eta = model.recorded_state().eta;
        scenario.station = [eta[0], eta[1]];
        Ok(scenario)
    })
}

/// The vehicle profile at `path`, refused unless its kind flies from the SUB 300 console.
fn console_vehicle(path: &Path) -> Result<ScenarioVehicle, LoadError> {
    let file = path.display().to_string();
    let text = read(path)?;
    let kind = registry::kind_of(&file, &text).map_err(LoadError::Invalid)?;
    if !registry::flies_from_sub300_console(kind) {
        let source = Source { file: &file, text: &text };
        let fliers: Vec<&str> = registry::KINDS
            .iter()
            .filter(|k| registry::flies_from_sub300_console(k))
            .map(|k| k.name)
            .collect();
        let hint =
            format!("an [rov_scenario] flies {}; a [scenario] file flies the UTNRS", fliers.join(", "));
        let message = format!("a `{}` vehicle does not fly from the SUB 300 console", kind.name);
        return Err(LoadError::Invalid(ProfileErrors(vec![source.error(
            &(0..0),
            "kind".into(),
            message,
            Some(hint),
        )])));
    }
    Ok(ScenarioVehicle { file, text, kind })
}

impl Checker<'_> {
    fn build_rov(&mut self, raw: &RawRovScenarioFile, vehicle: ScenarioVehicle) -> RovScenario {
        let header = &raw.rov_scenario;
        let (step_s, duration_s) = self.step_and_duration(&header.step_s, &header.duration_s, "rov_scenario");
        let output_interval_s = header
            .output_interval_s
            .as_ref()
            .map_or(step_s, |o| self.positive(o, "rov_scenario.output_interval_s"));
        let chart = header.chart.as_ref().map_or_else(Vec::new, |chart| self.chart(chart));
        let current = header
            .current_ned_m_s
            .as_ref()
            .map(|current| Current { ned_m_s: self.finite_triple(current, "rov_scenario.current_ned_m_s") });
        let start = raw.start.as_ref().map(|start| {
            let [n, e, d] = self.finite_triple(&start.position_ned_m, "start.position_ned_m");
            let heading = start.heading_deg.to_radians().rem_euclid(std::f64::consts::TAU);
            [n, e, d, 0.0, 0.0, heading]
        });
        let mut console = RovControls::default();
        let patch = self.console_patch(&raw.console, "console");
        apply_console(&mut console, &patch);
        let events = raw.event.iter().enumerate().filter_map(|(i, e)| self.rov_event(e, i)).collect();
        RovScenario {
            name: header.name.clone(),
            description: header.description.clone(),
            vehicle,
            start,
            current,
            station: [0.0; 2],
            step_s,
            duration_s,
            output_interval_s,
            chart,
            console,
            pilot: raw.pilot,
            events,
        }
    }

    fn finite_wrench(&mut self, value: &toml::Spanned<[f64; 6]>, key: &str) -> [f64; 6] {
        let v = *value.get_ref();
        if v.iter().any(|x| !x.is_finite()) {
            self.report(
                value.span(),
                key,
                "must be six finite numbers",
                Some("[X, Y, Z, K, M, N] in N and N m".into()),
            );
        }
        v
    }

    fn finite_triple(&mut self, value: &toml::Spanned<[f64; 3]>, key: &str) -> [f64; 3] {
        let v = *value.get_ref();
        if v.iter().any(|x| !x.is_finite()) {
            self.report(value.span(), key, "must be three finite numbers", None);
        }
        v
    }

    fn console_patch(&mut self, raw: &RawConsole, key: &str) -> ConsolePatch {
        let mode = raw.mode.as_ref().and_then(|mode| match mode.get_ref().as_str() {
            "off" => Some(RovMode::Off),
            "initial_condition" => Some(RovMode::InitialCondition),
            "run" => Some(RovMode::Run),
            "hold" => Some(RovMode::Hold),
            other => {
                self.report(
                    mode.span(),
                    format!("{key}.mode"),
                    format!("unknown mode '{other}'"),
                    Some("off, initial_condition, run or hold".into()),
                );
                None
            }
        });
        ConsolePatch { raw: raw.clone(), mode }
    }

    fn rov_event(
        &mut self,
        spanned: &toml::Spanned<super::rov_raw::RawRovEvent>,
        index: usize,
    ) -> Option<RovEvent> {
        let raw = spanned.get_ref();
        let key = format!("event[{index}]");
        let trigger = self.trigger(raw.at_s, raw.when.as_ref(), spanned.span(), &key)?;
        let console = self.console_patch(&raw.console, &format!("{key}.console"));
        let wrench = raw.wrench_n.as_ref().map(|w| self.finite_wrench(w, &format!("{key}.wrench_n")));
        Some(RovEvent { trigger, console, pilot: raw.pilot, wrench })
    }
}

/// Applies the set keys of a console patch.
pub fn apply_console(controls: &mut RovControls, patch: &ConsolePatch) {
    let raw = &patch.raw;
    let sticks = &mut controls.sticks;
    for (target, value) in [
        (&mut sticks.x, raw.joystick_x),
        (&mut sticks.y, raw.joystick_y),
        (&mut sticks.twist, raw.joystick_twist),
        (&mut sticks.z, raw.joystick_z),
        (&mut sticks.trim_x, raw.trim_x),
        (&mut sticks.trim_y, raw.trim_y),
        (&mut sticks.trim_yaw, raw.trim_yaw),
        (&mut controls.heading_selector_deg, raw.heading_selector_deg),
    ] {
        if let Some(value) = value {
            *target = value;
        }
    }
    controls.heading_auto = raw.heading_auto.unwrap_or(controls.heading_auto);
    controls.depth_auto = raw.depth_auto.unwrap_or(controls.depth_auto);
    controls.mode = patch.mode.unwrap_or(controls.mode);
}

/// The scenario's station-keeping pilot: a PID on the horizontal error from the start position
/// in body axes, flown on the joystick's X and Y (the heading hold keeps the bow where it is).
#[derive(Clone, Copy, Debug, Default)]
pub struct StationKeeper {
    station: Option<[f64; 2]>,
    integral: [f64; 2],
}

/// Joystick deflection per metre of error, per m/s of speed, per metre-second.
const STATION_GAINS: (f64, f64, f64) = (0.3, 0.6, 0.03);
/// The integral's largest share of the stick.
const STATION_INTEGRAL_LIMIT: f64 = 0.3;

impl StationKeeper {
    /// Switches on (holding `station`, north and east) or off, as `change` says.
    pub fn apply(&mut self, change: &RawPilot, station: [f64; 2]) {
        match change.station_keeping {
            Some(true) if self.station.is_none() => {
                self.station = Some(station);
                self.integral = [0.0; 2];
            }
            Some(false) => self.station = None,
            _ => {}
        }
    }

    /// Flies the joystick's X and Y toward the station.
    pub fn control(&mut self, sample: &RovSample, controls: &mut RovControls, h: f64) {
        let Some([north, east]) = self.station else { return };
        let (dn, de) = (north - sample[1], east - sample[2]);
        let (sin, cos) = sample[6].to_radians().sin_cos();
        let error = [cos * dn + sin * de, -sin * dn + cos * de];
        let speed = [sample[8], sample[9]];
        let (kp, kd, ki) = STATION_GAINS;
        let mut stick = [0.0; 2];
        for axis in 0..2 {
            let limit = STATION_INTEGRAL_LIMIT / ki;
            self.integral[axis] = (self.integral[axis] + error[axis] * h).clamp(-limit, limit);
            stick[axis] = (kp * error[axis] - kd * speed[axis] + ki * self.integral[axis]).clamp(-1.0, 1.0);
        }
        controls.sticks.x = stick[0];
        controls.sticks.y = stick[1];
    }
}

/// The console's roles a scenario drives, bound once.
const JOYSTICK: [RoleId; 7] = [
    id("joystick.x"),
    id("joystick.y"),
    id("joystick.twist"),
    id("joystick.z"),
    id("joystick.trim_x"),
    id("joystick.trim_y"),
    id("joystick.trim_yaw"),
];
const HEADING_SELECTOR: RoleId = id("heading.setpoint");
const HEADING_AUTO: RoleId = id("heading.auto");
const DEPTH_AUTO: RoleId = id("depth.auto");
const SELECTOR: [RoleId; 4] = [id("mode.on"), id("mode.initial_condition"), id("mode.run"), id("mode.hold")];

/// The console as the control image gives it to the vehicle (the selector's contacts for the
/// mode, every role fresh), with the scenario's current.
fn console_image(image: &mut ControlImage, controls: &RovControls, current: Option<Current>) {
    let s = &controls.sticks;
    for (role, value) in JOYSTICK.iter().zip([s.x, s.y, s.twist, s.z, s.trim_x, s.trim_y, s.trim_yaw]) {
        image.set(*role, value, true);
    }
    image.set(HEADING_SELECTOR, controls.heading_selector_deg, true);
    let on = |flag: bool| f64::from(u8::from(flag));
    image.set(HEADING_AUTO, on(controls.heading_auto), true);
    image.set(DEPTH_AUTO, on(controls.depth_auto), true);
    let contacts = match controls.mode {
        RovMode::Off => [false; 4],
        RovMode::InitialCondition => [true, true, false, false],
        RovMode::Run => [true, false, true, false],
        RovMode::Hold => [true, false, false, true],
    };
    for (role, closed) in SELECTOR.iter().zip(contacts) {
        image.set(*role, on(closed), true);
    }
    image.instructor.current = current;
}

/// Where each display column's value sits in the vehicle's readings.
struct DisplayIndex {
    heading: Option<usize>,
    setpoint: Option<usize>,
    depth_rate: Option<usize>,
    rpm: [Option<usize>; 8],
}

impl DisplayIndex {
    fn of(vehicle: &dyn VehicleModel) -> DisplayIndex {
        let at = |name: &str| {
            let role = roles::find(name).expect("a display quantity");
            vehicle.quantities().iter().position(|q| *q == role)
        };
        DisplayIndex {
            heading: at("rov.heading"),
            setpoint: at("rov.heading_setpoint"),
            depth_rate: at("rov.depth_rate"),
            rpm: std::array::from_fn(|i| at(&format!("rov.thruster_rpm_{}", i + 1))),
        }
    }
}

/// The recorder of a run's samples: the vehicle's displays by index, the unwrapped yaw.
struct Sampler {
    index: DisplayIndex,
    readings: [f64; roles::COUNT],
    unwrap: YawUnwrap,
    station: [f64; 2],
    current_ned: [f64; 3],
}

impl Sampler {
    /// The recorded values of the vehicle's state; the station error is measured from the
    /// station (north, east), the speed through the water against the scenario's current.
    fn sample(&mut self, vehicle: &dyn VehicleModel) -> RovSample {
        let state = vehicle.recorded_state();
        vehicle.read(&mut self.readings);
        let display = |index: Option<usize>| index.map_or(0.0, |i| self.readings[i]);
        let rpm = self.index.rpm.map(display);
        let (eta, nu) = (&state.eta, &state.nu);
        let rot = crate::dynamics::rigid_body::rotation(eta[3], eta[4], eta[5]);
        let through_water = rot * nu.fixed_rows::<3>(0) - nalgebra::Vector3::from(self.current_ned);
        let common = common_values(&state, &mut self.unwrap);
        [
            state.time_s,
            eta[0],
            eta[1],
            eta[2],
            eta[3].to_degrees(),
            eta[4].to_degrees(),
            display(self.index.heading),
            display(self.index.setpoint),
            nu[0],
            nu[1],
            nu[2],
            nu[5].to_degrees(),
            display(self.index.depth_rate),
            through_water.norm() / KNOT,
            (eta[0] - self.station[0]).hypot(eta[1] - self.station[1]),
            rpm[0],
            rpm[1],
            rpm[2],
            rpm[3],
            rpm[4],
            f64::from(vehicle.mode().value()),
            rpm[5],
            rpm[6],
            rpm[7],
            common[2],
            common[3],
            common[4],
            common[5],
            common[9],
            common[10],
            common[11],
        ]
    }
}

/// Runs the scenario: `on_row` gets the first sample and one per output interval,
/// `on_progress` the fraction done after each step. Returns the last sample.
pub fn run(
    scenario: &RovScenario,
    mut on_row: impl FnMut(&RovSample),
    mut on_progress: impl FnMut(f64),
) -> Result<RovSample, VehicleError> {
    let mut vehicle = scenario.vehicle.build()?;
    if let Some(start) = &scenario.start {
        vehicle.set_start(start, 0.0);
    }
    let start = scenario.station;
    let current_ned = scenario.current.map_or([0.0; 3], |c| c.ned_m_s);
    let mut sampler = Sampler {
        index: DisplayIndex::of(vehicle.as_ref()),
        readings: [0.0; roles::COUNT],
        unwrap: YawUnwrap::default(),
        station: start,
        current_ned,
    };
    let mut image = ControlImage::default();
    let mut controls = scenario.console;
    let mut pilot = StationKeeper::default();
    let mut wrench: Option<[f64; 6]> = None;
    let mut latest = sampler.sample(vehicle.as_ref());
    pilot.apply(&scenario.pilot, start);
    let mut fired = vec![false; scenario.events.len()];
    let steps = (scenario.duration_s / scenario.step_s).round() as u64;
    let rows_every = (scenario.output_interval_s / scenario.step_s).round().max(1.0) as u64;
    on_row(&latest);
    for step in 1..=steps {
        for (event, done) in scenario.events.iter().zip(fired.iter_mut()) {
            if !*done && fires(&event.trigger, &latest) {
                *done = true;
                apply_console(&mut controls, &event.console);
                pilot.apply(&event.pilot, start);
                wrench = event.wrench.or(wrench);
            }
        }
        pilot.control(&latest, &mut controls, scenario.step_s);
        match &wrench {
            Some(w) => vehicle.step_with_wrench(w, scenario.step_s),
            None => {
                console_image(&mut image, &controls, scenario.current);
                vehicle.step(&image, scenario.step_s);
            }
        }
        latest = sampler.sample(vehicle.as_ref());
        if step % rows_every == 0 {
            on_row(&latest);
        }
        on_progress(step as f64 / steps as f64);
    }
    Ok(latest)
}
