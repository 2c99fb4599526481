//! Stage one of scenario loading: the serde mirror of a scenario file (`deny_unknown_fields`).

use serde::Deserialize;
use toml::Spanned;

/// A whole scenario file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// `[scenario]`.
    pub scenario: RawHeader,
    /// `[initial]`: initial conditions.
    #[serde(default)]
    pub initial: RawInitial,
    /// `[controls]`: control values from the start.
    #[serde(default)]
    pub controls: RawControls,
    /// `[autopilot]`: holds engaged from the start.
    #[serde(default)]
    pub autopilot: RawAutopilot,
    /// `[[event]]`: timed or triggered changes.
    #[serde(default)]
    pub event: Vec<Spanned<RawEvent>>,
}

/// `[scenario]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHeader {
    /// Its name.
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// The vehicle profile, relative to the scenario file.
    pub vehicle: String,
    /// `rk4` (default) or `ab2`.
    pub integrator: Option<Spanned<String>>,
    /// Integration step.
    pub step_s: Spanned<f64>,
    /// How long to run.
    pub duration_s: Spanned<f64>,
    /// How often to write a CSV row (default: every step).
    pub output_interval_s: Option<Spanned<f64>>,
    /// The strip chart's channels (CSV column names), at most 8.
    pub chart: Option<Spanned<Vec<String>>>,
    /// Overrides the vehicle profile's sea-floor depth.
    pub floor_depth_ft: Option<Spanned<f64>>,
}

/// `[initial]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInitial {
    /// Depth of the top of the hull; omitted, the vehicle starts surfaced.
    pub depth_ft: Option<Spanned<f64>>,
    /// Flood the main tanks just enough for neutral buoyancy.
    #[serde(default)]
    pub neutral_buoyancy: bool,
    /// Initial forward speed.
    pub speed_kn: Option<f64>,
    /// Initial heading.
    pub heading_deg: Option<f64>,
    /// Initial mercury in the fore pitch tank, as a fraction of all pitch mercury (0.5 level).
    pub pitch_mercury_forward_fraction: Option<Spanned<f64>>,
}

/// Control values; every key optional, the same names as the sim's controls.
#[derive(Debug, Default, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct RawControls {
    /// −1..1.
    pub throttle_main: Option<f64>,
    /// −1..1.
    pub throttle_athwartship: Option<f64>,
    /// −1..1.
    pub throttle_aux_left: Option<f64>,
    /// −1..1.
    pub throttle_aux_right: Option<f64>,
    /// Degrees.
    pub rudder_deg: Option<f64>,
    /// Degrees.
    pub stern_deg: Option<f64>,
    /// Degrees.
    pub bow_deg: Option<f64>,
    /// −1..1.
    pub variable_ballast_pump: Option<f64>,
    /// Flood valve.
    pub main_ballast_flood: Option<bool>,
    /// Drop weights to release, numbered from 1.
    pub drop_weights: Option<Vec<usize>>,
    /// +1 forward, −1 aft, 0 off.
    pub trim_pitch: Option<i8>,
    /// +1 starboard, −1 port, 0 off.
    pub trim_roll: Option<i8>,
    /// Knots.
    pub current_speed_kn: Option<f64>,
    /// Degrees true.
    pub current_direction_deg: Option<f64>,
    /// The console's zero mode.
    pub zero_mode: Option<bool>,
    /// The console's freeze.
    pub freeze: Option<bool>,
}

/// `[autopilot]` and an event's autopilot changes.
#[derive(Debug, Default, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct RawAutopilot {
    /// Hold this depth with the stern angle.
    pub depth_ft: Option<f64>,
    /// Hold this forward speed with the main and auxiliary throttles.
    pub speed_kn: Option<f64>,
    /// Release these holds: `depth`, `speed`.
    #[serde(default)]
    pub release: Vec<String>,
}

/// A trigger on a recorded column crossing a value.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTrigger {
    /// A CSV column name.
    pub column: Spanned<String>,
    /// Fires when the column falls to or below this.
    pub below: Option<f64>,
    /// Fires when the column rises to or above this.
    pub above: Option<f64>,
}

/// `[[event]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEvent {
    /// Fires at this time.
    pub at_s: Option<f64>,
    /// Or fires once when this trigger first holds.
    pub when: Option<RawTrigger>,
    /// Control values to set.
    #[serde(default)]
    pub controls: RawControls,
    /// Autopilot changes.
    #[serde(default)]
    pub autopilot: RawAutopilot,
    /// A body wrench to apply from now on, N and N m (Fx Fy Fz Mx My Mz).
    pub wrench_n: Option<[f64; 6]>,
}
