//! The offline scenario runner behind `hilbridge sim run`: timed or triggered control inputs
//! (or a direct body wrench, for model checks), simple depth and speed holds like the seeds'
//! test-manoeuvre autopilot, recorded as samples of named columns for CSV and strip charts.
//!
//! Loading is two-stage like the profiles ([`raw`], then checks with located errors); running is
//! pure: [`run`] steps the simulation and hands each sample to the caller.

pub mod auv;
pub mod auv_raw;
pub mod common;
pub mod raw;
pub mod rov;
pub mod rov_raw;

use std::ops::Range;
use std::path::Path;

use nalgebra::Vector6;

use crate::dynamics::VehicleModel;
use crate::profile::check::{self, parse_mirror};
use crate::profile::error::{LoadError, Source};
use crate::profile::roles::closest_names;
use crate::sim::{Controls, FT, Integrator, KNOT, LBF, SingularMass, State, Submersible, VehicleParams};
use common::{COMMON_COLUMNS, YawUnwrap, common_values, with_common};
use raw::{RawAutopilot, RawControls, RawScenario};

/// Every recorded column: name and unit, in CSV order.
pub const COLUMNS: [(&str, &str); 27 + COMMON_COLUMNS.len()] = with_common([
    ("time_s", "s"),
    ("north_ft", "ft"),
    ("east_ft", "ft"),
    ("depth_ft", "ft"),
    ("roll_deg", "deg"),
    ("pitch_deg", "deg"),
    ("heading_deg", "deg"),
    ("u_kn", "kn"),
    ("v_kn", "kn"),
    ("w_ft_min", "ft/min"),
    ("p_deg_s", "deg/s"),
    ("q_deg_s", "deg/s"),
    ("r_deg_s", "deg/s"),
    ("depth_rate_ft_min", "ft/min"),
    ("fathometer_ft", "ft"),
    ("speed_over_bottom_kn", "kn"),
    ("speed_through_water_kn", "kn"),
    ("main_thruster_speed_kn", "kn"),
    ("side_thruster_speed_kn", "kn"),
    ("aux_thruster_speed_kn", "kn"),
    ("rudder_angle_deg", "deg"),
    ("stern_angle_deg", "deg"),
    ("bow_angle_deg", "deg"),
    ("main_ballast_lb", "lb"),
    ("variable_ballast_lb", "lb"),
    ("drop_weights_aboard", "count"),
    ("mode", "code"),
]);

/// One row of recorded values, in [`COLUMNS`] order.
pub type Sample = [f64; COLUMNS.len()];

/// The index of a column by name.
pub fn column(name: &str) -> Option<usize> {
    COLUMNS.iter().position(|(n, _)| *n == name)
}

/// When an event fires.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Trigger {
    /// At this simulated time, s.
    At(f64),
    /// Once the column is at or below the value.
    Below(usize, f64),
    /// Once the column is at or above the value.
    Above(usize, f64),
}

/// A change during the run.
#[derive(Clone, Debug)]
pub struct Event {
    /// When it fires (once).
    pub trigger: Trigger,
    /// Control values it sets.
    pub controls: RawControls,
    /// Autopilot changes.
    pub autopilot: RawAutopilot,
    /// A body wrench held from now on.
    pub wrench: Option<Vector6<f64>>,
}

/// A validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Its name.
    pub name: String,
    /// What it shows.
    pub description: String,
    /// The vehicle.
    pub vehicle: VehicleParams,
    /// The integrator.
    pub integrator: Integrator,
    /// Step, s.
    pub step_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Row interval, s.
    pub output_interval_s: f64,
    /// The chart's columns.
    pub chart: Vec<usize>,
    /// Initial state.
    pub initial: State,
    /// Controls at the start.
    pub controls: Controls,
    /// Holds engaged at the start.
    pub autopilot: RawAutopilot,
    /// Events, in file order.
    pub events: Vec<Event>,
}

/// A scenario of either kind.
#[derive(Clone, Debug)]
pub enum AnyScenario {
    /// A `[scenario]` file: the UTNRS submersible.
    Submersible(Box<Scenario>),
    /// An `[rov_scenario]` file: the SUB 300.
    Rov(Box<rov::RovScenario>),
    /// An `[auv_scenario]` file: a standard-equations vehicle.
    Auv(Box<auv::AuvScenario>),
}

impl AnyScenario {
    /// The scenario's vehicle at its start, as the cab would fly it (what an FMU exported from
    /// the scenario begins with): the UTNRS with the scenario's initial state, a
    /// standard-equations vehicle at its start in the scenario's current, an ROV at its start.
    pub fn vehicle_at_start(&self) -> Result<Box<dyn VehicleModel>, String> {
        match self {
            AnyScenario::Submersible(s) => {
                let mut sub = Submersible::new(s.vehicle.clone(), s.integrator).map_err(|e| e.to_string())?;
                sub.set_state(s.initial);
                Ok(Box::new(sub))
            }
            AnyScenario::Auv(s) => {
                let mut params = s.vehicle.clone();
                params.current_ned = s.current_ned.unwrap_or(params.current_ned);
                let vehicle = crate::standard::StandardVehicle::new(params).map_err(|e| e.to_string())?;
                Ok(Box::new(vehicle))
            }
            AnyScenario::Rov(s) => {
                let mut vehicle = s.vehicle.build().map_err(|e| e.to_string())?;
                if let Some(start) = &s.start {
                    vehicle.set_start(start, 0.0);
                }
                Ok(vehicle)
            }
        }
    }

    /// Its name, integration step and duration, s.
    pub fn timing(&self) -> (&str, f64, f64) {
        match self {
            AnyScenario::Submersible(s) => (&s.name, s.step_s, s.duration_s),
            AnyScenario::Auv(s) => (&s.name, s.step_s, s.duration_s),
            AnyScenario::Rov(s) => (&s.name, s.step_s, s.duration_s),
        }
    }
}

/// Reads a scenario file of any kind (an `[rov_scenario]` table makes it a SUB 300 one, an
/// `[auv_scenario]` table a standard-equations one), and the vehicle profile it names.
pub fn load_any(path: &Path) -> Result<AnyScenario, LoadError> {
    parse_any(path, &read(path)?)
}

/// A scenario of any kind from its text, as if read from `path` (its vehicle is found beside
/// it).
pub fn parse_any(path: &Path, text: &str) -> Result<AnyScenario, LoadError> {
    let table = text.parse::<toml::Table>().unwrap_or_default();
    if table.contains_key("rov_scenario") {
        rov::from_text(path, text).map(|s| AnyScenario::Rov(Box::new(s)))
    } else if table.contains_key("auv_scenario") {
        auv::from_text(path, text).map(|s| AnyScenario::Auv(Box::new(s)))
    } else {
        from_text(path, text).map(|s| AnyScenario::Submersible(Box::new(s)))
    }
}

/// Reads a scenario and the vehicle profile it names (relative to the scenario file).
pub fn load(path: &Path) -> Result<Scenario, LoadError> {
    from_text(path, &read(path)?)
}

fn from_text(path: &Path, text: &str) -> Result<Scenario, LoadError> {
    load_with(path, text, &COLUMNS, |checker, raw: &RawScenario| {
        let mut vehicle = crate::vehicle::load(&beside(path, &raw.scenario.vehicle))?;
        if let Some(floor) = &raw.scenario.floor_depth_ft {
            vehicle.floor_depth_m = checker.positive(floor, "scenario.floor_depth_ft") * FT;
        }
        Ok(checker.build(raw, vehicle))
    })
}

/// A scenario file's text.
fn read(path: &Path) -> Result<String, LoadError> {
    crate::profile::read_config(path)
}

/// A path named in the scenario file at `scenario`, relative to that file.
fn beside(scenario: &Path, named: &str) -> std::path::PathBuf {
    scenario.parent().unwrap_or(Path::new(".")).join(named)
}

/// Reads the `text` of the scenario file at `path`, of either kind, into its serde mirror `R`,
/// then `build` checks it (reporting every error with its line) into the scenario; all errors
/// found are returned.
fn load_with<R: serde::de::DeserializeOwned, S>(
    path: &Path,
    text: &str,
    columns: &'static [(&'static str, &'static str)],
    build: impl FnOnce(&mut Checker<'_>, &R) -> Result<S, LoadError>,
) -> Result<S, LoadError> {
    let file = path.display().to_string();
    let source = Source { file: &file, text };
    let raw: R = parse_mirror(&source).map_err(LoadError::Invalid)?;
    let mut checker = Checker { base: check::Checker::new(&source), columns };
    let scenario = build(&mut checker, &raw)?;
    checker.base.finish(scenario).map_err(LoadError::Invalid)
}

/// The shared stage-two checker, with the columns a scenario's triggers and chart may name.
struct Checker<'a> {
    base: check::Checker<'a>,
    /// The columns a trigger or the chart may name.
    columns: &'static [(&'static str, &'static str)],
}

impl<'a> std::ops::Deref for Checker<'a> {
    type Target = check::Checker<'a>;

    fn deref(&self) -> &Self::Target {
        &self.base
    }
}

impl std::ops::DerefMut for Checker<'_> {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.base
    }
}

impl Checker<'_> {
    fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|(n, _)| *n == name)
    }

    fn closest_columns(&self, name: &str) -> String {
        format!("closest: {}", closest_names(name, self.columns.iter().map(|(n, _)| *n)).join(", "))
    }

    /// The integration step and the duration: a step of at least a microsecond and at most the
    /// duration, a duration of at most a simulated year.
    fn step_and_duration(
        &mut self,
        step: &toml::Spanned<f64>,
        duration: &toml::Spanned<f64>,
        table: &str,
    ) -> (f64, f64) {
        let step_s = self.positive(step, &format!("{table}.step_s"));
        let duration_s = self.positive(duration, &format!("{table}.duration_s"));
        if duration_s.is_finite() && duration_s > 365.0 * 86_400.0 {
            let hint = Some("at most a simulated year".to_owned());
            self.report(duration.span(), format!("{table}.duration_s"), "too long a run", hint);
        }
        if step_s.is_finite() && (step_s < 1e-6 || (duration_s.is_finite() && step_s > duration_s)) {
            let hint = Some("between 1e-6 s and the duration".to_owned());
            self.report(step.span(), format!("{table}.step_s"), "not a usable step", hint);
        }
        (step_s, duration_s)
    }

    /// A control patch's numbers: throttles and the ballast pump in −1..=1, angles and the current
    /// finite, trims +1, 0 or −1, drop weights numbered from 1 to the vehicle's `weights`.
    fn check_controls(&mut self, patch: &RawControls, span: Range<usize>, key: &str, weights: usize) {
        let unit = [
            ("throttle_main", patch.throttle_main),
            ("throttle_athwartship", patch.throttle_athwartship),
            ("throttle_aux_left", patch.throttle_aux_left),
            ("throttle_aux_right", patch.throttle_aux_right),
            ("variable_ballast_pump", patch.variable_ballast_pump),
        ];
        for (name, value) in unit {
            if let Some(v) = value.filter(|v| !(v.is_finite() && (-1.0..=1.0).contains(v))) {
                self.report(span.clone(), format!("{key}.{name}"), format!("{v} is outside -1..1"), None);
            }
        }
        let finite = [
            ("rudder_deg", patch.rudder_deg),
            ("stern_deg", patch.stern_deg),
            ("bow_deg", patch.bow_deg),
            ("current_speed_kn", patch.current_speed_kn),
            ("current_direction_deg", patch.current_direction_deg),
        ];
        for (name, value) in finite {
            if let Some(v) = value.filter(|v| !v.is_finite()) {
                self.report(
                    span.clone(),
                    format!("{key}.{name}"),
                    format!("{v} is not a finite number"),
                    None,
                );
            }
        }
        for (name, trim) in [("trim_pitch", patch.trim_pitch), ("trim_roll", patch.trim_roll)] {
            if let Some(t) = trim.filter(|t| !(-1..=1).contains(t)) {
                self.report(span.clone(), format!("{key}.{name}"), format!("{t} is not +1, 0 or -1"), None);
            }
        }
        for n in patch.drop_weights.iter().flatten().filter(|n| !(1..=weights).contains(*n)) {
            let message = format!("there is no drop weight {n}");
            let hint = Some(format!("the vehicle carries weights 1 to {weights}"));
            self.report(span.clone(), format!("{key}.drop_weights"), message, hint);
        }
    }

    fn column(&mut self, name: &toml::Spanned<String>, key: &str) -> usize {
        self.column_index(name.get_ref()).unwrap_or_else(|| {
            let hint = self.closest_columns(name.get_ref());
            self.report(name.span(), key, "no such column", Some(hint));
            0
        })
    }

    /// An event's trigger: `at_s`, or `when` a column falls `below` or rises `above` a value.
    fn trigger(
        &mut self,
        at_s: Option<f64>,
        when: Option<&raw::RawTrigger>,
        span: Range<usize>,
        key: &str,
    ) -> Option<Trigger> {
        match (at_s, when) {
            (Some(at), None) if !(at.is_finite() && at >= 0.0) => {
                let hint = Some("seconds from the start, 0 or more".to_owned());
                self.report(span, format!("{key}.at_s"), format!("{at} is not a time"), hint);
                None
            }
            (Some(at), None) => Some(Trigger::At(at)),
            (None, Some(when)) if when.below.or(when.above).is_some_and(|v| !v.is_finite()) => {
                let message = "the value a trigger compares with must be a finite number";
                self.report(when.column.span(), format!("{key}.when"), message, None);
                None
            }
            (None, Some(when)) => {
                let column = self.column(&when.column, &format!("{key}.when.column"));
                match (when.below, when.above) {
                    (Some(v), None) => Some(Trigger::Below(column, v)),
                    (None, Some(v)) => Some(Trigger::Above(column, v)),
                    _ => {
                        let message = "give exactly one of below or above";
                        self.report(when.column.span(), format!("{key}.when"), message, None);
                        None
                    }
                }
            }
            _ => {
                self.report(
                    span,
                    format!("{key}.at_s"),
                    "an event needs at_s or when, not both",
                    Some("at_s = 60.0, or when = { column = \"depth_m\", above = 60.0 }".into()),
                );
                None
            }
        }
    }

    fn build(&mut self, raw: &RawScenario, vehicle: VehicleParams) -> Scenario {
        let header = &raw.scenario;
        let integrator = match header.integrator.as_ref().map(|i| i.get_ref().as_str()) {
            None | Some("rk4") => Integrator::Rk4,
            Some("ab2") => Integrator::AdamsBashforth2,
            Some(_) => {
                let span = header.integrator.as_ref().map_or(0..0, |i| i.span());
                self.report(span, "scenario.integrator", "unknown integrator", Some("rk4 or ab2".into()));
                Integrator::Rk4
            }
        };
        let (step_s, duration_s) = self.step_and_duration(&header.step_s, &header.duration_s, "scenario");
        let output_interval_s = header
            .output_interval_s
            .as_ref()
            .map_or(step_s, |o| self.positive(o, "scenario.output_interval_s"));
        let chart = header.chart.as_ref().map_or_else(Vec::new, |chart| self.chart(chart));
        let initial = self.initial(raw, &vehicle);
        let weights = vehicle.ballast.drop_weights_n.len();
        self.check_controls(&raw.controls, 0..0, "controls", weights);
        for (index, event) in raw.event.iter().enumerate() {
            self.check_controls(
                &event.get_ref().controls,
                event.span(),
                &format!("event[{index}].controls"),
                weights,
            );
        }
        let mut controls = Controls::default();
        apply_controls(&mut controls, &raw.controls);
        let events = raw.event.iter().enumerate().filter_map(|(i, e)| self.event(e, i)).collect();
        Scenario {
            name: header.name.clone(),
            description: header.description.clone(),
            vehicle,
            integrator,
            step_s,
            duration_s,
            output_interval_s,
            chart,
            initial,
            controls,
            autopilot: raw.autopilot.clone(),
            events,
        }
    }

    fn chart(&mut self, chart: &toml::Spanned<Vec<String>>) -> Vec<usize> {
        if chart.get_ref().len() > 8 {
            self.report(
                chart.span(),
                "scenario.chart",
                "the strip chart has 8 channels",
                Some("name at most 8 columns".into()),
            );
        }
        let mut columns = Vec::new();
        for name in chart.get_ref() {
            match self.column_index(name) {
                Some(index) => columns.push(index),
                None => {
                    let hint = self.closest_columns(name);
                    self.report(chart.span(), "scenario.chart", format!("no column '{name}'"), Some(hint));
                }
            }
        }
        columns
    }

    fn initial(&mut self, raw: &RawScenario, vehicle: &VehicleParams) -> State {
        let mut state = crate::sim::surfaced_state(vehicle, nalgebra::Vector3::zeros());
        let init = &raw.initial;
        if let Some(depth) = &init.depth_ft {
            state.eta[2] = depth.get_ref() * FT + vehicle.height_m / 2.0;
            if *depth.get_ref() < 0.0 {
                self.report(depth.span(), "initial.depth_ft", "depth must be zero or more", None);
            }
        }
        if init.neutral_buoyancy {
            state.ballast.main_water_n = (vehicle.buoyancy_n - vehicle.surfaced_weight_n())
                .clamp(0.0, vehicle.ballast.main_capacity_n);
        }
        if let Some(fraction) = &init.pitch_mercury_forward_fraction {
            let f = *fraction.get_ref();
            if !(0.0..=1.0).contains(&f) {
                self.report(
                    fraction.span(),
                    "initial.pitch_mercury_forward_fraction",
                    "must be between 0 and 1",
                    None,
                );
            }
            state.ballast.pitch_fore_n = f.clamp(0.0, 1.0) * vehicle.trim.pitch_mercury_n;
        }
        state.nu[0] = init.speed_kn.unwrap_or(0.0) * KNOT;
        state.eta[5] = init.heading_deg.unwrap_or(0.0).to_radians().rem_euclid(std::f64::consts::TAU);
        state
    }

    fn event(&mut self, spanned: &toml::Spanned<raw::RawEvent>, index: usize) -> Option<Event> {
        let raw = spanned.get_ref();
        let key = format!("event[{index}]");
        let trigger = self.trigger(raw.at_s, raw.when.as_ref(), spanned.span(), &key)?;
        for hold in &raw.autopilot.release {
            if hold != "depth" && hold != "speed" {
                self.report(
                    spanned.span(),
                    format!("{key}.autopilot.release"),
                    format!("unknown hold '{hold}'"),
                    Some("depth or speed".into()),
                );
            }
        }
        let wrench = raw.wrench_n.map(|w| Vector6::from_column_slice(&w));
        Some(Event { trigger, controls: raw.controls.clone(), autopilot: raw.autopilot.clone(), wrench })
    }
}

/// Applies the set keys of a patch to the controls.
pub fn apply_controls(controls: &mut Controls, patch: &RawControls) {
    let set = |target: &mut f64, value: Option<f64>| {
        if let Some(v) = value {
            *target = v;
        }
    };
    set(&mut controls.throttle_main, patch.throttle_main);
    set(&mut controls.throttle_athwartship, patch.throttle_athwartship);
    set(&mut controls.throttle_aux_left, patch.throttle_aux_left);
    set(&mut controls.throttle_aux_right, patch.throttle_aux_right);
    set(&mut controls.rudder_deg, patch.rudder_deg);
    set(&mut controls.stern_deg, patch.stern_deg);
    set(&mut controls.bow_deg, patch.bow_deg);
    set(&mut controls.variable_ballast_pump, patch.variable_ballast_pump);
    set(&mut controls.current_speed_kn, patch.current_speed_kn);
    set(&mut controls.current_direction_deg, patch.current_direction_deg);
    if let Some(flood) = patch.main_ballast_flood {
        controls.main_ballast_flood = flood;
    }
    for n in patch.drop_weights.iter().flatten() {
        if let Some(slot) = n.checked_sub(1).and_then(|i| controls.drop_weight.get_mut(i)) {
            *slot = true;
        }
    }
    if let Some(t) = patch.trim_pitch {
        controls.trim_pitch = t;
    }
    if let Some(t) = patch.trim_roll {
        controls.trim_roll = t;
    }
    if let Some(z) = patch.zero_mode {
        controls.zero_mode = z;
    }
    if let Some(f) = patch.freeze {
        controls.freeze = f;
    }
}

/// The depth and speed holds of the seeds' test manoeuvres ("an autopilot in the computer
/// program maintains depth as constant as possible").
/// - Speed: a PI on the main and both auxiliary throttles (the auxiliaries add forward thrust).
/// - Depth, three loops on three time scales, as a pilot flies it: the stern angle through a
///   depth → pitch → stern cascade with pitch-rate damping (fast, needs way on, and holds the
///   vehicle above the 3 kn where it is unstable in pitch); mercury pitch trim that unloads the
///   stern whenever it works beyond 3° (the seeds' way to keep level flight at speed); and the
///   variable ballast, which trims out a weight error slowly at any speed, even stopped.
#[derive(Clone, Copy, Debug, Default)]
pub struct Autopilot {
    depth_ft: Option<f64>,
    speed_kn: Option<f64>,
    speed_integral: f64,
}

impl Autopilot {
    /// Engages, retargets or releases holds.
    pub fn apply(&mut self, change: &RawAutopilot) {
        if change.depth_ft.is_some() {
            self.depth_ft = change.depth_ft;
        }
        if change.speed_kn.is_some() {
            self.speed_kn = change.speed_kn;
        }
        for hold in &change.release {
            match hold.as_str() {
                "depth" => self.depth_ft = None,
                _ => self.speed_kn = None,
            }
        }
    }

    /// Overrides the held controls from the latest sample.
    pub fn control(&mut self, sample: &Sample, controls: &mut Controls, h: f64) {
        let value = |name: &str| sample[column(name).expect("a known column")];
        if let Some(target) = self.speed_kn {
            let error = target - value("u_kn");
            self.speed_integral = (self.speed_integral + error * h).clamp(-40.0, 40.0);
            let throttle = (0.6 * error + 0.05 * self.speed_integral + 0.25 * target).clamp(-1.0, 1.0);
            controls.throttle_main = throttle;
            controls.throttle_aux_left = throttle;
            controls.throttle_aux_right = throttle;
        }
        if let Some(target) = self.depth_ft {
            let error_ft = value("depth_ft") - target;
            let pitch_wanted = (0.2 * error_ft).clamp(-10.0, 10.0);
            let stern =
                (2.0 * (pitch_wanted - value("pitch_deg")) - 8.0 * value("q_deg_s")).clamp(-30.0, 30.0);
            controls.stern_deg = stern;
            controls.trim_pitch = if stern > 3.0 {
                -1
            } else if stern < -3.0 {
                1
            } else {
                0
            };
            let rate_m_s = value("depth_rate_ft_min") * FT / 60.0;
            let weight_wanted_n = -(75.0 * error_ft * FT + 2500.0 * rate_m_s);
            let weight_now_n = value("variable_ballast_lb") * LBF;
            controls.variable_ballast_pump = ((weight_wanted_n - weight_now_n) / 90.0).clamp(-1.0, 1.0);
        }
    }
}

/// The recorded values of the simulation's current state (its yaw unwrapped by `unwrap`).
pub fn sample(sub: &Submersible, unwrap: &mut YawUnwrap) -> Sample {
    let s = sub.state();
    let common = common_values(&VehicleModel::recorded_state(sub), unwrap);
    let i = sub.instruments();
    let p = sub.params();
    let aboard = s.ballast.dropped.iter().take(p.ballast.drop_weights_n.len()).filter(|d| !**d).count();
    [
        s.time_s,
        s.eta[0] / FT,
        s.eta[1] / FT,
        i.depth_ft,
        i.roll_deg,
        i.pitch_deg,
        i.heading_deg,
        s.nu[0] / KNOT,
        s.nu[1] / KNOT,
        s.nu[2] / FT * 60.0,
        s.nu[3].to_degrees(),
        s.nu[4].to_degrees(),
        s.nu[5].to_degrees(),
        i.depth_rate_ft_min,
        i.fathometer_ft,
        i.speed_over_bottom_kn,
        i.speed_through_water_kn,
        i.main_thruster_speed_kn,
        i.side_thruster_speed_kn,
        i.aux_thruster_speed_kn,
        i.rudder_angle_deg,
        i.stern_angle_deg,
        i.bow_angle_deg,
        s.ballast.main_water_n / LBF,
        s.ballast.variable_n / LBF,
        aboard as f64,
        f64::from(sub.mode().value()),
        common[0],
        common[1],
        common[2],
        common[3],
        common[4],
        common[5],
        common[6],
        common[7],
        common[8],
        common[9],
        common[10],
        common[11],
    ]
}

/// Runs the scenario: `on_row` gets the first sample and one per output interval, `on_progress`
/// the fraction done after each step. Returns the last sample.
pub fn run(
    scenario: &Scenario,
    on_row: impl FnMut(&Sample),
    on_progress: impl FnMut(f64),
) -> Result<Sample, SingularMass> {
    run_observed(scenario, on_row, on_progress, |_, _, _| {})
}

/// [`run`], and `on_step` gets each step's start time, the controls it applies and the body
/// wrench it holds, if any (what an FMU of the vehicle takes as its inputs).
pub fn run_observed(
    scenario: &Scenario,
    mut on_row: impl FnMut(&Sample),
    mut on_progress: impl FnMut(f64),
    mut on_step: impl FnMut(f64, &Controls, Option<&Vector6<f64>>),
) -> Result<Sample, SingularMass> {
    let mut unwrap = YawUnwrap::default();
    let mut sub = Submersible::new(scenario.vehicle.clone(), scenario.integrator)?;
    sub.set_state(scenario.initial);
    let mut controls = scenario.controls;
    let mut autopilot = Autopilot::default();
    autopilot.apply(&scenario.autopilot);
    let mut wrench: Option<Vector6<f64>> = None;
    let mut fired = vec![false; scenario.events.len()];
    let steps = (scenario.duration_s / scenario.step_s).round() as u64;
    let rows_every = (scenario.output_interval_s / scenario.step_s).round().max(1.0) as u64;
    let mut latest = sample(&sub, &mut unwrap);
    on_row(&latest);
    for step in 1..=steps {
        for (event, done) in scenario.events.iter().zip(fired.iter_mut()) {
            if !*done && fires(&event.trigger, &latest) {
                *done = true;
                apply_controls(&mut controls, &event.controls);
                autopilot.apply(&event.autopilot);
                wrench = event.wrench.or(wrench);
            }
        }
        autopilot.control(&latest, &mut controls, scenario.step_s);
        on_step((step - 1) as f64 * scenario.step_s, &controls, wrench.as_ref());
        match &wrench {
            Some(w) => sub.step_with_wrench(&controls, w, scenario.step_s),
            None => sub.step(&controls, scenario.step_s),
        }
        latest = sample(&sub, &mut unwrap);
        if step % rows_every == 0 {
            on_row(&latest);
        }
        on_progress(step as f64 / steps as f64);
    }
    Ok(latest)
}

fn fires(trigger: &Trigger, sample: &[f64]) -> bool {
    match *trigger {
        Trigger::At(t) => sample[0] + 1e-9 >= t,
        Trigger::Below(column, v) => sample[column] <= v,
        Trigger::Above(column, v) => sample[column] >= v,
    }
}
