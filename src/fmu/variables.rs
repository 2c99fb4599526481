//! The variables a vehicle shows as an FMU, numbered by value reference: its controls as
//! inputs, its quantities, its rigid-body state (named as `hilbridge sim run`'s common columns)
//! and the motion cues at the cab as outputs, and where it starts as parameters.

use crate::dynamics::VehicleModel;
use crate::roles::{RoleId, RoleKind};
use crate::scenario::common::COMMON_COLUMNS;

/// What an importer does with a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// The importer sets it before each step.
    Input,
    /// The FMU computes it.
    Output,
    /// Set once, before the run starts.
    Parameter,
}

/// The FMI type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValueType {
    /// `fmi3Float64`.
    Float64,
    /// `fmi3Boolean`.
    Boolean,
}

/// Where a variable's value lives in the vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Binding {
    /// A control role the vehicle reads.
    Control(RoleId),
    /// The vehicle's quantity at this index of [`VehicleModel::quantities`].
    Quantity(usize),
    /// The rigid-body state's column at this index of [`COMMON_COLUMNS`].
    State(usize),
    /// The motion cue at this index of [`CUES`].
    Cue(usize),
    /// The runtime mode's code (0 normal, 1 freeze, 2 zero).
    Mode,
    /// The start parameter at this index of [`STARTS`].
    Start(usize),
}

/// One variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Its name (a role's or quantity's name, or a state column's).
    pub name: String,
    /// Its value reference, from 1.
    pub value_reference: u32,
    /// Input, output or parameter.
    pub causality: Causality,
    /// Float64 or Boolean.
    pub value_type: ValueType,
    /// Its engineering unit (empty for a Boolean).
    pub unit: &'static str,
    /// What it means.
    pub description: String,
    /// Its start value (inputs and parameters).
    pub start: f64,
    /// Where its value lives.
    pub binding: Binding,
}

/// The motion cues at the cab: name, unit, meaning.
pub const CUES: [(&str, &str, &str); 6] = [
    ("cue.specific_force_x", "m/s2", "specific force at the cab, body x (forward)"),
    ("cue.specific_force_y", "m/s2", "specific force at the cab, body y (starboard)"),
    ("cue.specific_force_z", "m/s2", "specific force at the cab, body z (down); -g at rest"),
    ("cue.p", "rad/s", "roll rate"),
    ("cue.q", "rad/s", "pitch rate"),
    ("cue.r", "rad/s", "yaw rate"),
];

/// The start parameters: name, unit, meaning. Left at their start values, the vehicle starts
/// where its profile (or the scenario the FMU was exported from) starts it.
pub const STARTS: [(&str, &str, &str); 7] = [
    ("start.north_m", "m", "where the vehicle starts: north"),
    ("start.east_m", "m", "where the vehicle starts: east"),
    ("start.down_m", "m", "where the vehicle starts: down (depth of the CG)"),
    ("start.roll_deg", "deg", "the attitude it starts at: roll"),
    ("start.pitch_deg", "deg", "the attitude it starts at: pitch"),
    ("start.heading_deg", "deg", "the attitude it starts at: heading"),
    ("start.speed_m_s", "m/s", "the speed ahead it starts at (surge)"),
];

/// Every variable of one vehicle, in value-reference order.
#[derive(Clone, Debug, PartialEq)]
pub struct Interface {
    /// The vehicle's kind.
    pub kind: &'static str,
    /// The variables, value reference `i + 1` at index `i`.
    pub variables: Vec<Variable>,
}

impl Interface {
    /// The variables of `model` as it stands (its start parameters' start values are where it
    /// is now).
    pub fn of(model: &dyn VehicleModel) -> Interface {
        let mut variables = Vec::new();
        let mut push = |name: &str, causality, value_type, unit, description: &str, start, binding| {
            let value_reference = variables.len() as u32 + 1;
            variables.push(Variable {
                name: name.to_owned(),
                value_reference,
                causality,
                value_type,
                unit,
                description: description.to_owned(),
                start,
                binding,
            });
        };
        for &role in model.controls() {
            let spec = role.spec();
            push(
                spec.name,
                Causality::Input,
                value_type(spec.kind),
                unit(spec.unit),
                spec.description,
                0.0,
                Binding::Control(role),
            );
        }
        for (index, &role) in model.quantities().iter().enumerate() {
            let spec = role.spec();
            push(
                spec.name,
                Causality::Output,
                value_type(spec.kind),
                unit(spec.unit),
                spec.description,
                0.0,
                Binding::Quantity(index),
            );
        }
        for (index, (name, unit)) in COMMON_COLUMNS.iter().enumerate() {
            let description = format!("rigid-body state, as `hilbridge sim run` records {name}");
            push(name, Causality::Output, ValueType::Float64, unit, &description, 0.0, Binding::State(index));
        }
        for (index, (name, unit, description)) in CUES.iter().enumerate() {
            push(name, Causality::Output, ValueType::Float64, unit, description, 0.0, Binding::Cue(index));
        }
        push(
            "mode",
            Causality::Output,
            ValueType::Float64,
            "code",
            "runtime mode: 0 normal, 1 freeze, 2 zero",
            0.0,
            Binding::Mode,
        );
        let starts = start_values(model);
        for (index, (name, unit, description)) in STARTS.iter().enumerate() {
            push(
                name,
                Causality::Parameter,
                ValueType::Float64,
                unit,
                description,
                starts[index],
                Binding::Start(index),
            );
        }
        Interface { kind: model.kind(), variables }
    }

    /// The variable of a value reference.
    pub fn get(&self, value_reference: u32) -> Option<&Variable> {
        let index = usize::try_from(value_reference).ok()?.checked_sub(1)?;
        self.variables.get(index)
    }

    /// The variable of a name.
    pub fn named(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

/// Where `model` is now, in the start parameters' units.
pub fn start_values(model: &dyn VehicleModel) -> [f64; 7] {
    let state = model.recorded_state();
    let eta = state.eta;
    [eta[0], eta[1], eta[2], eta[3].to_degrees(), eta[4].to_degrees(), eta[5].to_degrees(), state.nu[0]]
}

fn value_type(kind: RoleKind) -> ValueType {
    match kind {
        RoleKind::DiscreteInput | RoleKind::Indicator => ValueType::Boolean,
        RoleKind::AnalogInput | RoleKind::Quantity | RoleKind::MotionAxis => ValueType::Float64,
    }
}

/// A role's unit as an FMU's variable carries it (a Boolean has none).
fn unit(unit: &'static str) -> &'static str {
    if unit == "bool" { "" } else { unit }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Integrator;

    fn utnrs() -> Box<dyn VehicleModel> {
        let text = include_str!("../../hw-profiles/vehicles/utnrs.toml");
        crate::vehicle::registry::build("utnrs.toml", text, Integrator::default()).unwrap()
    }

    #[test]
    fn the_utnrs_shows_its_cab_as_inputs_its_instruments_and_state_as_outputs() {
        let interface = Interface::of(utnrs().as_ref());
        let rudder = interface.named("helm.rudder").unwrap();
        assert_eq!(
            (rudder.causality, rudder.value_type, rudder.unit),
            (Causality::Input, ValueType::Float64, "deg")
        );
        let flood = interface.named("ballast.main_flood").unwrap();
        assert_eq!(
            (flood.causality, flood.value_type, flood.unit),
            (Causality::Input, ValueType::Boolean, "")
        );
        let depth = interface.named("instrument.depth").unwrap();
        assert_eq!((depth.causality, depth.unit), (Causality::Output, "ft"));
        let lamp = interface.named("indicator.main_ballast").unwrap();
        assert_eq!(lamp.value_type, ValueType::Boolean);
        assert_eq!(interface.named("yaw_rad").unwrap().binding, Binding::State(5));
        let start = interface.named("start.speed_m_s").unwrap();
        assert_eq!((start.causality, start.start), (Causality::Parameter, 0.0));
        let references: Vec<u32> = interface.variables.iter().map(|v| v.value_reference).collect();
        assert_eq!(references, (1..=interface.variables.len() as u32).collect::<Vec<_>>());
        assert_eq!(interface.get(rudder.value_reference), Some(rudder));
        assert_eq!(interface.get(0), None);
    }
}
