//! Stage one of standard-equations scenario loading: the serde mirror of an `[auv_scenario]`
//! file (`deny_unknown_fields`), SI units and degrees in the keys.

use serde::Deserialize;
use toml::Spanned;

use super::raw::RawTrigger;
use super::rov_raw::RawRunHeader;

/// A whole standard-equations scenario file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAuvScenarioFile {
    /// `[auv_scenario]`.
    pub auv_scenario: RawRunHeader,
    /// `[start]`: the initial condition, over the profile's.
    pub start: Option<RawAuvStart>,
    /// `[commands]`: the commands from the start.
    #[serde(default)]
    pub commands: RawCommands,
    /// `[[event]]`: timed or triggered changes.
    #[serde(default)]
    pub event: Vec<Spanned<RawAuvEvent>>,
}

/// `[start]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAuvStart {
    /// Depth, m.
    pub depth_m: Spanned<f64>,
    /// Heading, degrees.
    #[serde(default)]
    pub heading_deg: f64,
    /// Surge velocity, m/s (default: the self-propelled speed at `rpm`).
    pub speed_m_s: Option<f64>,
    /// Shaft speed, rpm.
    #[serde(default)]
    pub rpm: f64,
}

/// `[commands]` and an event's `commands`, in the standard equations' signs: the keys given
/// are set, the others kept.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCommands {
    /// Rudder, degrees (positive turns to port).
    pub rudder_deg: Option<f64>,
    /// Stern planes, degrees (positive pitches the bow down).
    pub stern_planes_deg: Option<f64>,
    /// Both bow planes, degrees (positive pitches the bow up).
    pub bow_planes_deg: Option<f64>,
    /// Shaft speed, rpm.
    pub rpm: Option<f64>,
}

/// `[[event]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAuvEvent {
    /// Fires at this time.
    pub at_s: Option<f64>,
    /// Or fires once when this trigger first holds.
    pub when: Option<RawTrigger>,
    /// Command changes.
    #[serde(default)]
    pub commands: RawCommands,
}
