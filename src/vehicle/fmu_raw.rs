//! Stage one of FMU vehicle profiles (`kind = "fmu"`): a serde mirror of the TOML
//! (`deny_unknown_fields`) naming the FMU, how its variables map onto the bridge's roles,
//! quantities, rigid-body state and motion cues, its parameters' start values and its step.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

use super::raw::RawHeader;

/// A whole FMU vehicle profile.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFmuVehicle {
    /// `kind = "fmu"`.
    pub kind: Option<Spanned<String>>,
    /// `[vehicle]`.
    pub vehicle: RawHeader,
    /// `[fmu]`.
    pub fmu: RawFmu,
}

/// `[fmu]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFmu {
    /// The FMU file, relative to the profile.
    pub file: Spanned<String>,
    /// FMU steps per bridge cycle, each the cycle's period over this.
    pub steps_per_cycle: Option<Spanned<u32>>,
    /// The gravity the washout's tilt coordination takes, m/s².
    pub gravity_m_s2: Option<Spanned<f64>>,
    /// Also map every input variable named as a role to it, and every output named as a
    /// quantity, a state column or a cue to it.
    #[serde(default)]
    pub map_by_name: bool,
    /// `[[fmu.input]]`.
    #[serde(default)]
    pub input: Vec<Spanned<RawInput>>,
    /// `[[fmu.output]]`.
    #[serde(default)]
    pub output: Vec<Spanned<RawOutput>>,
    /// `[fmu.state]`: each state column (`north_m` … `r_rad_s`) by the variable that gives it.
    #[serde(default)]
    pub state: BTreeMap<String, Spanned<String>>,
    /// `[fmu.cues]`: `specific_force_x|y|z` (m/s²) and `p|q|r` (rad/s) by their variables.
    #[serde(default)]
    pub cues: BTreeMap<String, Spanned<String>>,
    /// `[fmu.parameters]`: start values of the FMU's Float64 parameters, by name.
    #[serde(default)]
    pub parameters: BTreeMap<String, Spanned<f64>>,
}

/// `[[fmu.input]]`: a role into an input variable, `variable = role × factor + offset`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInput {
    /// The FMU's input variable.
    pub variable: Spanned<String>,
    /// The role that feeds it.
    pub role: Spanned<String>,
    /// Scale (a Float64 input only).
    pub factor: Option<f64>,
    /// Offset (a Float64 input only).
    pub offset: Option<f64>,
}

/// `[[fmu.output]]`: an output variable as a quantity, `quantity = variable × factor + offset`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    /// The FMU's output variable.
    pub variable: Spanned<String>,
    /// The quantity (or indicator) it gives.
    pub quantity: Spanned<String>,
    /// Scale (a Float64 output only).
    pub factor: Option<f64>,
    /// Offset (a Float64 output only).
    pub offset: Option<f64>,
}
