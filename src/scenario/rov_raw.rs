//! Stage one of SUB 300 scenario loading: the serde mirror of an ROV scenario file
//! (`[rov_scenario]`, `deny_unknown_fields`), SI units in the keys.

use serde::Deserialize;
use toml::Spanned;

use super::raw::RawTrigger;

/// A whole ROV scenario file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRovScenarioFile {
    /// `[rov_scenario]`.
    pub rov_scenario: RawRunHeader,
    /// `[console]`: the console from the start.
    #[serde(default)]
    pub console: RawConsole,
    /// `[start]`: where the vehicle starts, instead of the profile's initial condition.
    pub start: Option<RawStart>,
    /// `[pilot]`: the scenario's pilot from the start.
    #[serde(default)]
    pub pilot: RawPilot,
    /// `[[event]]`: timed or triggered changes.
    #[serde(default)]
    pub event: Vec<Spanned<RawRovEvent>>,
}

/// `[rov_scenario]` and `[auv_scenario]`: a scenario of a vehicle behind the trait.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRunHeader {
    /// Its name.
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// The vehicle profile, relative to the scenario file.
    pub vehicle: String,
    /// Integration step.
    pub step_s: Spanned<f64>,
    /// How long to run.
    pub duration_s: Spanned<f64>,
    /// How often to write a CSV row (default: every step).
    pub output_interval_s: Option<Spanned<f64>>,
    /// The strip chart's channels (CSV column names), at most 8.
    pub chart: Option<Spanned<Vec<String>>>,
    /// Overrides the profile's current, NED, m/s.
    pub current_ned_m_s: Option<Spanned<[f64; 3]>>,
}

/// `[console]` and an event's `console`: the keys given are set, the others kept.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConsole {
    /// `off`, `initial_condition`, `run` or `hold`.
    pub mode: Option<Spanned<String>>,
    /// Joystick fore/aft, −1..1.
    pub joystick_x: Option<f64>,
    /// Joystick left/right, −1..1.
    pub joystick_y: Option<f64>,
    /// Joystick twist, −1..1.
    pub joystick_twist: Option<f64>,
    /// Z thumbwheel, −1 up..1 down.
    pub joystick_z: Option<f64>,
    /// Surge trim thumbwheel.
    pub trim_x: Option<f64>,
    /// Sway trim thumbwheel.
    pub trim_y: Option<f64>,
    /// Yaw trim thumbwheel.
    pub trim_yaw: Option<f64>,
    /// Heading setpoint selector, degrees.
    pub heading_selector_deg: Option<f64>,
    /// The automatic heading control.
    pub heading_auto: Option<bool>,
    /// The depth hold.
    pub depth_auto: Option<bool>,
}

/// `[start]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStart {
    /// Position, NED, m.
    pub position_ned_m: Spanned<[f64; 3]>,
    /// Heading, degrees.
    #[serde(default)]
    pub heading_deg: f64,
}

/// `[pilot]` and an event's `pilot`.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPilot {
    /// Fly back to and hold the start position, with the joystick's X and Y.
    pub station_keeping: Option<bool>,
}

/// `[[event]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRovEvent {
    /// Fires at this time.
    pub at_s: Option<f64>,
    /// Or fires once when this trigger first holds.
    pub when: Option<RawTrigger>,
    /// Console changes.
    #[serde(default)]
    pub console: RawConsole,
    /// Pilot changes.
    #[serde(default)]
    pub pilot: RawPilot,
    /// A body wrench [X, Y, Z, K, M, N] (N, N·m) held from then on, the thrusters idle.
    pub wrench_n: Option<Spanned<[f64; 6]>>,
}
