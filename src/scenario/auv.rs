//! Standard-equations scenarios for `hilbridge sim run` (`[auv_scenario]` files): the classic
//! open-loop manoeuvres (a turn at full rudder, a stern-plane step) flown on a
//! `kind = "standard_equations"` vehicle, its commands in the standard equations' own signs
//! from the start and changed by timed or triggered events, recorded as samples of named SI
//! columns for CSV and strip charts, the common rigid-body columns among them.
//!
//! Same two stages as the other scenario kinds (the serde mirror in [`super::auv_raw`], then
//! checks with located errors); running is pure: [`run`] steps the vehicle and hands each
//! sample on.

use std::path::Path;

use nalgebra::{Vector3, Vector6};

use super::auv_raw::{RawAuvEvent, RawAuvScenarioFile, RawCommands};
use super::common::{COMMON_COLUMNS, YawUnwrap, common_values, with_common};
use super::{Checker, Trigger, beside, fires, load_with, read};
use crate::dynamics::Mode;
use crate::profile::error::LoadError;
use crate::standard::{Commands, StandardParams, StandardVehicle, Start};

/// Every recorded column: name and unit, in CSV order.
pub const COLUMNS: [(&str, &str); 15 + COMMON_COLUMNS.len()] = with_common([
    ("time_s", "s"),
    ("depth_m", "m"),
    ("heading_deg", "deg"),
    ("pitch_deg", "deg"),
    ("roll_deg", "deg"),
    ("speed_m_s", "m/s"),
    ("sideslip_deg", "deg"),
    ("r_deg_s", "deg/s"),
    ("q_deg_s", "deg/s"),
    ("delta_r_deg", "deg"),
    ("delta_s_deg", "deg"),
    ("delta_bp_deg", "deg"),
    ("delta_bs_deg", "deg"),
    ("rpm", "rpm"),
    ("mode", "code"),
]);

/// One row of recorded values, in [`COLUMNS`] order.
pub type AuvSample = [f64; COLUMNS.len()];

/// The chart's channels when the scenario names none.
pub const DEFAULT_CHART: [&str; 8] =
    ["heading_deg", "r_deg_s", "speed_m_s", "depth_m", "pitch_deg", "roll_deg", "delta_r_deg", "delta_s_deg"];

/// The index of a column by name.
pub fn column(name: &str) -> Option<usize> {
    COLUMNS.iter().position(|(n, _)| *n == name)
}

/// A change during the run.
#[derive(Clone, Copy, Debug)]
pub struct AuvEvent {
    /// When it fires (once).
    pub trigger: Trigger,
    /// The commands it sets.
    pub commands: RawCommands,
}

/// A validated standard-equations scenario.
#[derive(Clone, Debug)]
pub struct AuvScenario {
    /// Its name.
    pub name: String,
    /// What it shows.
    pub description: String,
    /// The vehicle, with the scenario's initial condition.
    pub vehicle: StandardParams,
    /// Step, s.
    pub step_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Row interval, s.
    pub output_interval_s: f64,
    /// The chart's columns.
    pub chart: Vec<usize>,
    /// The ocean current, NED, m/s (over the profile's).
    pub current_ned: Option<Vector3<f64>>,
    /// The commands at the start.
    pub commands: Commands,
    /// Events, in file order.
    pub events: Vec<AuvEvent>,
}

/// Reads a standard-equations scenario and the profile it names (relative to the file).
pub fn load(path: &Path) -> Result<AuvScenario, LoadError> {
    from_text(path, &read(path)?)
}

/// The scenario whose file at `path` holds `text`.
pub(super) fn from_text(path: &Path, text: &str) -> Result<AuvScenario, LoadError> {
    load_with(path, text, &COLUMNS, |checker, raw: &RawAuvScenarioFile| {
        let vehicle_path = beside(path, &raw.auv_scenario.vehicle);
        let (file, text) = crate::vehicle::read(&vehicle_path)?;
        let vehicle = crate::vehicle::standard::parse(&file, &text).map_err(LoadError::Invalid)?;
        Ok(checker.build_auv(raw, vehicle))
    })
}

impl Checker<'_> {
    fn build_auv(&mut self, raw: &RawAuvScenarioFile, mut vehicle: StandardParams) -> AuvScenario {
        let header = &raw.auv_scenario;
        let (step_s, duration_s) = self.step_and_duration(&header.step_s, &header.duration_s, "auv_scenario");
        let output_interval_s = header
            .output_interval_s
            .as_ref()
            .map_or(step_s, |o| self.positive(o, "auv_scenario.output_interval_s"));
        let chart = header.chart.as_ref().map_or_else(Vec::new, |chart| self.chart(chart));
        let current_ned =
            header.current_ned_m_s.as_ref().map(|c| self.finite_vector(c, "auv_scenario.current_ned_m_s"));
        if let Some(start) = &raw.start {
            vehicle.start = self.auv_start(start, &vehicle);
        }
        self.finite_commands(&raw.commands, "commands");
        let mut commands = Commands { rpm: vehicle.start.rpm, ..Commands::default() };
        apply_commands(&mut commands, &raw.commands);
        let events = raw.event.iter().enumerate().filter_map(|(i, e)| self.auv_event(e, i)).collect();
        AuvScenario {
            name: header.name.clone(),
            description: header.description.clone(),
            vehicle,
            step_s,
            duration_s,
            output_interval_s,
            chart,
            current_ned,
            commands,
            events,
        }
    }

    fn auv_start(&mut self, raw: &super::auv_raw::RawAuvStart, vehicle: &StandardParams) -> Start {
        let depth = *raw.depth_m.get_ref();
        if !(depth.is_finite() && (0.0..vehicle.floor_depth_m).contains(&depth)) {
            self.report(
                raw.depth_m.span(),
                "start.depth_m",
                "must be between the surface and the floor",
                None,
            );
        }
        let speed_m_s = raw.speed_m_s.unwrap_or_else(|| vehicle.propeller.advance_speed(raw.rpm));
        let finite = [raw.heading_deg, speed_m_s, raw.rpm].iter().all(|v| v.is_finite());
        if !finite || raw.rpm.abs() > vehicle.propeller.max_rpm {
            let message = "heading_deg, speed_m_s and rpm must be finite, rpm within propeller.max_rpm";
            self.report(raw.depth_m.span(), "start", message, None);
        }
        let yaw = raw.heading_deg.to_radians().rem_euclid(std::f64::consts::TAU);
        Start { eta: Vector6::new(0.0, 0.0, depth, 0.0, 0.0, yaw), speed_m_s, rpm: raw.rpm }
    }

    fn finite_commands(&mut self, commands: &RawCommands, key: &str) {
        let values = [commands.rudder_deg, commands.stern_planes_deg, commands.bow_planes_deg, commands.rpm];
        if values.iter().flatten().any(|v| !v.is_finite()) {
            self.report(0..0, key, "commands must be finite numbers", None);
        }
    }

    fn auv_event(&mut self, spanned: &toml::Spanned<RawAuvEvent>, index: usize) -> Option<AuvEvent> {
        let raw = spanned.get_ref();
        let key = format!("event[{index}]");
        let trigger = self.trigger(raw.at_s, raw.when.as_ref(), spanned.span(), &key)?;
        self.finite_commands(&raw.commands, &format!("{key}.commands"));
        Some(AuvEvent { trigger, commands: raw.commands })
    }
}

/// Applies the set keys of a command patch.
pub fn apply_commands(commands: &mut Commands, patch: &RawCommands) {
    let deflections = &mut commands.deflections_rad;
    let planes = [(patch.rudder_deg, 0..1), (patch.stern_planes_deg, 1..2), (patch.bow_planes_deg, 2..4)];
    for (value, surfaces) in planes {
        if let Some(degrees) = value {
            deflections[surfaces].fill(degrees.to_radians());
        }
    }
    commands.rpm = patch.rpm.unwrap_or(commands.rpm);
}

/// The recorded values of the vehicle's state (its yaw unwrapped by `unwrap`).
pub fn sample(vehicle: &StandardVehicle, unwrap: &mut YawUnwrap) -> AuvSample {
    let s = vehicle.state();
    let recorded = crate::dynamics::VehicleModel::recorded_state(vehicle);
    let common = common_values(&recorded, unwrap);
    let [dr, ds, dbp, dbs] = s.deflections_rad.map(f64::to_degrees);
    let mut out = [0.0; COLUMNS.len()];
    let own = [
        s.time_s,
        s.eta[2],
        s.eta[5].to_degrees().rem_euclid(360.0),
        s.eta[4].to_degrees(),
        s.eta[3].to_degrees(),
        vehicle.speed_through_water(),
        s.nu[1].atan2(s.nu[0]).to_degrees(),
        s.nu[5].to_degrees(),
        s.nu[4].to_degrees(),
        dr,
        ds,
        dbp,
        dbs,
        s.rpm,
        f64::from(vehicle.mode().value()),
    ];
    out[..own.len()].copy_from_slice(&own);
    out[own.len()..].copy_from_slice(&common);
    out
}

/// Runs the scenario: `on_row` gets the first sample and one per output interval,
/// `on_progress` the fraction done after each step. Returns the last sample.
pub fn run(
    scenario: &AuvScenario,
    on_row: impl FnMut(&AuvSample),
    on_progress: impl FnMut(f64),
) -> Result<AuvSample, crate::standard::SingularMass> {
    run_observed(scenario, on_row, on_progress, |_, _| {})
}

/// [`run`], and `on_step` gets each step's start time and the commands it applies (what an
/// FMU of the vehicle takes as its inputs).
pub fn run_observed(
    scenario: &AuvScenario,
    mut on_row: impl FnMut(&AuvSample),
    mut on_progress: impl FnMut(f64),
    mut on_step: impl FnMut(f64, &Commands),
) -> Result<AuvSample, crate::standard::SingularMass> {
    let mut vehicle = StandardVehicle::new(scenario.vehicle.clone())?;
    let mut unwrap = YawUnwrap::default();
    let mut commands = scenario.commands;
    let mut fired = vec![false; scenario.events.len()];
    let steps = (scenario.duration_s / scenario.step_s).round() as u64;
    let rows_every = (scenario.output_interval_s / scenario.step_s).round().max(1.0) as u64;
    let mut latest = sample(&vehicle, &mut unwrap);
    on_row(&latest);
    for step in 1..=steps {
        for (event, done) in scenario.events.iter().zip(fired.iter_mut()) {
            if !*done && fires(&event.trigger, &latest) {
                *done = true;
                apply_commands(&mut commands, &event.commands);
            }
        }
        on_step((step - 1) as f64 * scenario.step_s, &commands);
        vehicle.step(&commands, scenario.current_ned, Mode::Normal, scenario.step_s);
        latest = sample(&vehicle, &mut unwrap);
        if step % rows_every == 0 {
            on_row(&latest);
        }
        on_progress(step as f64 / steps as f64);
    }
    Ok(latest)
}
