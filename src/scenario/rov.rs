//! SUB 300 scenarios for `hilbridge sim run` (`[rov_scenario]` files): the console's sticks,
//! holds and mode selector from the start and changed by timed or triggered events, and a
//! station-keeping pilot (the joystick's X and Y, flown as a pilot flies against a current),
//! recorded as samples of named SI columns for CSV and strip charts.
//!
//! Same two stages as the UTNRS scenarios (the serde mirror in [`super::rov_raw`], then checks
//! with located errors); running is pure: [`run`] steps the model and hands each sample on.

use std::path::Path;

use nalgebra::Vector6;

use super::rov_raw::{RawConsole, RawPilot, RawRovScenarioFile};
use super::{Checker, Trigger, beside, fires, load_with, read};
use crate::profile::error::LoadError;
use crate::rov::allocation::Uncontrollable;
use crate::rov::vehicle::{Rov, RovControls, RovMode, RovParams};
use crate::sim::KNOT;

/// Every recorded column: name and unit, in CSV order.
pub const COLUMNS: [(&str, &str); 21] = [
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
}

/// A validated SUB 300 scenario.
#[derive(Clone, Debug)]
pub struct RovScenario {
    /// Its name.
    pub name: String,
    /// What it shows.
    pub description: String,
    /// The vehicle, with the scenario's current and start.
    pub params: RovParams,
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

impl RovScenario {
    /// The start position (north, east): the station the pilot keeps and the station error
    /// is measured from.
    pub fn station(&self) -> [f64; 2] {
        [self.params.initial_eta[0], self.params.initial_eta[1]]
    }
}

/// Reads an ROV scenario and the ROV profile it names (relative to the scenario file).
pub fn load(path: &Path) -> Result<RovScenario, LoadError> {
    from_text(path, &read(path)?)
}

/// The ROV scenario whose file at `path` holds `text`.
pub(super) fn from_text(path: &Path, text: &str) -> Result<RovScenario, LoadError> {
    load_with(path, text, &COLUMNS, |checker, raw: &RawRovScenarioFile| {
        let params = crate::vehicle::load_rov(&beside(path, &raw.rov_scenario.vehicle))?;
        Ok(checker.build_rov(raw, params))
    })
}

impl Checker<'_> {
    fn build_rov(&mut self, raw: &RawRovScenarioFile, mut params: RovParams) -> RovScenario {
        let header = &raw.rov_scenario;
        let step_s = self.positive(&header.step_s, "rov_scenario.step_s");
        let duration_s = self.positive(&header.duration_s, "rov_scenario.duration_s");
        let output_interval_s = header
            .output_interval_s
            .as_ref()
            .map_or(step_s, |o| self.positive(o, "rov_scenario.output_interval_s"));
        let chart = header.chart.as_ref().map_or_else(Vec::new, |chart| self.chart(chart));
        if let Some(current) = &header.current_ned_m_s {
            params.current_ned = self.finite_triple(current, "rov_scenario.current_ned_m_s").into();
        }
        if let Some(start) = &raw.start {
            let [n, e, d] = self.finite_triple(&start.position_ned_m, "start.position_ned_m");
            let heading = start.heading_deg.to_radians().rem_euclid(std::f64::consts::TAU);
            params.initial_eta = Vector6::new(n, e, d, 0.0, 0.0, heading);
        }
        let mut console = RovControls::default();
        let patch = self.console_patch(&raw.console, "console");
        apply_console(&mut console, &patch);
        let events = raw.event.iter().enumerate().filter_map(|(i, e)| self.rov_event(e, i)).collect();
        RovScenario {
            name: header.name.clone(),
            description: header.description.clone(),
            params,
            step_s,
            duration_s,
            output_interval_s,
            chart,
            console,
            pilot: raw.pilot,
            events,
        }
    }

    fn finite_triple(&mut self, value: &toml::Spanned<[f64; 3]>, key: &str) -> [f64; 3] {
        let v = *value.get_ref();
        if v.iter().any(|x| !x.is_finite()) {
            self.report(value.span(), key, "must be three finite numbers".into(), None);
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
                    &format!("{key}.mode"),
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
        Some(RovEvent { trigger, console, pilot: raw.pilot })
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

/// The recorded values of the vehicle's state; the station error is measured from `station`
/// (north, east: the start position).
pub fn sample(rov: &Rov, station: [f64; 2]) -> RovSample {
    let s = rov.state();
    let displays = rov.displays();
    let current = rov.params().current_ned;
    let rot = crate::sim::rigid_body::rotation(s.eta[3], s.eta[4], s.eta[5]);
    let through_water = rot * s.nu.fixed_rows::<3>(0) - current;
    [
        s.time_s,
        s.eta[0],
        s.eta[1],
        s.eta[2],
        s.eta[3].to_degrees(),
        s.eta[4].to_degrees(),
        displays.heading_deg,
        displays.heading_setpoint_deg,
        s.nu[0],
        s.nu[1],
        s.nu[2],
        s.nu[5].to_degrees(),
        displays.depth_rate_m_min,
        through_water.norm() / KNOT,
        (s.eta[0] - station[0]).hypot(s.eta[1] - station[1]),
        displays.thruster_rpm[0],
        displays.thruster_rpm[1],
        displays.thruster_rpm[2],
        displays.thruster_rpm[3],
        displays.thruster_rpm[4],
        f64::from(rov.mode().runtime_mode().value()),
    ]
}

/// Runs the scenario: `on_row` gets the first sample and one per output interval,
/// `on_progress` the fraction done after each step. Returns the vehicle at the end.
pub fn run(
    scenario: &RovScenario,
    mut on_row: impl FnMut(&RovSample),
    mut on_progress: impl FnMut(f64),
) -> Result<Rov, Uncontrollable> {
    let mut rov = Rov::new(scenario.params.clone())?;
    let start = scenario.station();
    let mut controls = scenario.console;
    let mut pilot = StationKeeper::default();
    let mut latest = sample(&rov, start);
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
            }
        }
        pilot.control(&latest, &mut controls, scenario.step_s);
        rov.step(&controls, scenario.step_s);
        latest = sample(&rov, start);
        if step % rows_every == 0 {
            on_row(&latest);
        }
        on_progress(step as f64 / steps as f64);
    }
    Ok(rov)
}
