//! One FMU instance: a vehicle stepped through FMI 3.0's co-simulation states (instantiated,
//! initialization, step mode, terminated), its variables set and read by value reference.
//!
//! Every number is checked where it enters: a non-finite input or step is refused with the
//! variable's name, and a step whose outputs are not finite fails the instance (an importer
//! then sees `fmi3Error` and the variable that went bad, never a NaN it could pass on).
//! Nothing is allocated per step.

use std::fmt;

use super::description::TIME_REFERENCE;
use super::variables::{Binding, Causality, Interface, STARTS, ValueType, Variable, start_values};
use crate::dynamics::{ControlImage, VehicleModel};
use crate::scenario::common::{YawUnwrap, common_values};

/// Builds the vehicle afresh (at instantiation and on `fmi3Reset`).
pub type Build = Box<dyn FnMut() -> Result<Box<dyn VehicleModel>, String> + Send>;

/// Where the instance is in the standard's state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Instantiated: parameters and inputs may be set.
    Instantiated,
    /// Initialization mode.
    Initialization,
    /// Step mode: `fmi3DoStep` advances it.
    Step,
    /// Terminated.
    Terminated,
    /// A call failed; only reading, reset and freeing are allowed.
    Failed,
}

/// Why a call was refused.
#[derive(Clone, Debug, PartialEq)]
pub enum FmuError {
    /// No variable has this value reference.
    UnknownReference(u32),
    /// The variable is of the other type.
    WrongType {
        /// The variable.
        name: String,
        /// The type the call handles.
        called: ValueType,
    },
    /// The variable cannot be set now (an output, or a parameter after initialization).
    NotSettable {
        /// The variable.
        name: String,
        /// The phase the instance is in.
        phase: Phase,
    },
    /// A value that is not a finite number.
    NotFinite {
        /// The variable.
        name: String,
        /// The value.
        value: f64,
    },
    /// A step's output went non-finite; the instance has failed.
    OutputNotFinite {
        /// The output.
        name: String,
        /// The time the step ended at, s.
        time_s: f64,
    },
    /// The call is not allowed in this phase.
    Phase {
        /// The call.
        call: &'static str,
        /// The phase the instance is in.
        phase: Phase,
    },
    /// A step that does not start where the last one ended, or is not a positive finite size.
    Step {
        /// Where the importer says the step starts, s.
        current_s: f64,
        /// Where the instance is, s.
        time_s: f64,
        /// The step size, s.
        size_s: f64,
    },
    /// The counts of value references and values differ.
    Count {
        /// Value references.
        references: usize,
        /// Values.
        values: usize,
    },
    /// The vehicle could not be built again (reset).
    Build(String),
}

impl fmt::Display for FmuError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FmuError::UnknownReference(vr) => write!(f, "no variable has value reference {vr}"),
            FmuError::WrongType { name, called } => {
                write!(f, "{name} is not a {} variable (hint: see modelDescription.xml)", type_name(*called))
            }
            FmuError::NotSettable { name, phase } => write!(f, "{name} cannot be set in the {phase:?} phase"),
            FmuError::NotFinite { name, value } => {
                write!(
                    f,
                    "{name} = {value} is not a finite number (hint: the vehicle takes finite values only)"
                )
            }
            FmuError::OutputNotFinite { name, time_s } => write!(
                f,
                "output {name} is not finite after the step ending at {time_s} s; the instance has failed (hint: reset it)"
            ),
            FmuError::Phase { call, phase } => write!(f, "{call} is not allowed in the {phase:?} phase"),
            FmuError::Step { current_s, time_s, size_s } => write!(
                f,
                "a step of {size_s} s from {current_s} s: the instance is at {time_s} s and takes positive finite steps from there"
            ),
            FmuError::Count { references, values } => {
                write!(f, "{references} value references but {values} values")
            }
            FmuError::Build(why) => write!(f, "the vehicle cannot be built again: {why}"),
        }
    }
}

impl std::error::Error for FmuError {}

fn type_name(value_type: ValueType) -> &'static str {
    match value_type {
        ValueType::Float64 => "Float64",
        ValueType::Boolean => "Boolean",
    }
}

/// A vehicle as an FMU instance.
pub struct Instance {
    interface: Interface,
    build: Build,
    model: Box<dyn VehicleModel>,
    image: ControlImage,
    values: Vec<f64>,
    quantities: Vec<f64>,
    defaults: [f64; STARTS.len()],
    unwrap: YawUnwrap,
    phase: Phase,
    time_s: f64,
}

impl fmt::Debug for Instance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Instance").field("kind", &self.interface.kind).field("phase", &self.phase).finish()
    }
}

impl Instance {
    /// An instance of the vehicle `build` makes, in the instantiated phase.
    pub fn new(mut build: Build) -> Result<Instance, FmuError> {
        let model = build().map_err(FmuError::Build)?;
        let interface = Interface::of(model.as_ref());
        let values = interface.variables.iter().map(|v| v.start).collect();
        let quantities = vec![0.0; model.quantities().len()];
        let defaults = start_values(model.as_ref());
        Ok(Instance {
            interface,
            build,
            model,
            image: ControlImage::default(),
            values,
            quantities,
            defaults,
            unwrap: YawUnwrap::default(),
            phase: Phase::Instantiated,
            time_s: 0.0,
        })
    }

    /// Its variables.
    pub fn interface(&self) -> &Interface {
        &self.interface
    }

    /// Its phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The vehicle.
    pub fn model(&self) -> &dyn VehicleModel {
        self.model.as_ref()
    }

    /// Enters initialization mode at `start_s`.
    pub fn enter_initialization(&mut self, start_s: f64) -> Result<(), FmuError> {
        self.expect("fmi3EnterInitializationMode", &[Phase::Instantiated])?;
        if !start_s.is_finite() {
            return Err(FmuError::NotFinite { name: "startTime".into(), value: start_s });
        }
        self.time_s = start_s;
        self.phase = Phase::Initialization;
        self.refresh();
        Ok(())
    }

    /// Leaves initialization mode: the vehicle is put where the start parameters say, if they
    /// were changed, and step mode begins.
    pub fn exit_initialization(&mut self) -> Result<(), FmuError> {
        self.expect("fmi3ExitInitializationMode", &[Phase::Initialization])?;
        let starts = self.starts();
        if starts != self.defaults {
            let [north, east, down, roll, pitch, heading, speed] = starts;
            let eta = [north, east, down, roll.to_radians(), pitch.to_radians(), heading.to_radians()];
            self.model.set_start(&eta, speed);
        }
        self.unwrap = YawUnwrap::default();
        self.phase = Phase::Step;
        self.refresh();
        Ok(())
    }

    /// One communication step from `current_s` of `size_s`: one step of the vehicle.
    pub fn do_step(&mut self, current_s: f64, size_s: f64) -> Result<(), FmuError> {
        self.expect("fmi3DoStep", &[Phase::Step])?;
        let on_time = (current_s - self.time_s).abs() <= 1e-6 * size_s.abs();
        if !(size_s.is_finite() && size_s > 0.0 && current_s.is_finite() && on_time) {
            return Err(FmuError::Step { current_s, time_s: self.time_s, size_s });
        }
        self.model.step(&self.image, size_s);
        self.time_s = current_s + size_s;
        self.refresh();
        if let Some(name) = self.first_non_finite_output().map(|v| v.name.clone()) {
            self.phase = Phase::Failed;
            return Err(FmuError::OutputNotFinite { name, time_s: self.time_s });
        }
        Ok(())
    }

    /// Terminates the run.
    pub fn terminate(&mut self) -> Result<(), FmuError> {
        self.expect("fmi3Terminate", &[Phase::Initialization, Phase::Step])?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// Back to the instantiated phase with the vehicle built afresh and every variable at its
    /// start value.
    pub fn reset(&mut self) -> Result<(), FmuError> {
        let model = (self.build)().map_err(|why| {
            self.phase = Phase::Failed;
            FmuError::Build(why)
        })?;
        self.model = model;
        self.image = ControlImage::default();
        self.values.iter_mut().zip(&self.interface.variables).for_each(|(value, v)| *value = v.start);
        self.unwrap = YawUnwrap::default();
        self.phase = Phase::Instantiated;
        self.time_s = 0.0;
        Ok(())
    }

    /// Sets Float64 variables.
    pub fn set_float64(&mut self, references: &[u32], values: &[f64]) -> Result<(), FmuError> {
        self.set(references, values, ValueType::Float64)
    }

    /// Sets Boolean variables.
    pub fn set_boolean(&mut self, references: &[u32], values: &[bool]) -> Result<(), FmuError> {
        count(references.len(), values.len())?;
        let mut numbers = [0.0; 64];
        for (chunk_refs, chunk) in references.chunks(64).zip(values.chunks(64)) {
            for (number, value) in numbers.iter_mut().zip(chunk) {
                *number = f64::from(u8::from(*value));
            }
            self.set(chunk_refs, &numbers[..chunk.len()], ValueType::Boolean)?;
        }
        Ok(())
    }

    /// Reads Float64 variables.
    pub fn get_float64(&self, references: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        count(references.len(), out.len())?;
        for (reference, slot) in references.iter().zip(out) {
            *slot = self.value(*reference, ValueType::Float64)?;
        }
        Ok(())
    }

    /// Reads Boolean variables.
    pub fn get_boolean(&self, references: &[u32], out: &mut [bool]) -> Result<(), FmuError> {
        count(references.len(), out.len())?;
        for (reference, slot) in references.iter().zip(out) {
            *slot = self.value(*reference, ValueType::Boolean)? != 0.0;
        }
        Ok(())
    }

    fn set(&mut self, references: &[u32], values: &[f64], value_type: ValueType) -> Result<(), FmuError> {
        count(references.len(), values.len())?;
        for (&reference, &value) in references.iter().zip(values) {
            let variable = self.variable(reference, value_type)?;
            let settable = match variable.causality {
                Causality::Input => self.phase != Phase::Failed && self.phase != Phase::Terminated,
                Causality::Parameter => matches!(self.phase, Phase::Instantiated | Phase::Initialization),
                Causality::Output => false,
            };
            if !settable {
                return Err(FmuError::NotSettable { name: variable.name.clone(), phase: self.phase });
            }
            if !value.is_finite() {
                return Err(FmuError::NotFinite { name: variable.name.clone(), value });
            }
            if let Binding::Control(role) = variable.binding {
                self.image.set(role, value, true);
            }
            self.values[reference as usize - 1] = value;
        }
        Ok(())
    }

    fn value(&self, reference: u32, value_type: ValueType) -> Result<f64, FmuError> {
        if reference == TIME_REFERENCE && value_type == ValueType::Float64 {
            return Ok(self.time_s);
        }
        self.variable(reference, value_type)?;
        Ok(self.values[reference as usize - 1])
    }

    fn variable(&self, reference: u32, value_type: ValueType) -> Result<&Variable, FmuError> {
        let variable = self.interface.get(reference).ok_or(FmuError::UnknownReference(reference))?;
        if variable.value_type != value_type {
            return Err(FmuError::WrongType { name: variable.name.clone(), called: value_type });
        }
        Ok(variable)
    }

    fn expect(&self, call: &'static str, allowed: &[Phase]) -> Result<(), FmuError> {
        if allowed.contains(&self.phase) { Ok(()) } else { Err(FmuError::Phase { call, phase: self.phase }) }
    }

    fn starts(&self) -> [f64; STARTS.len()] {
        let mut starts = self.defaults;
        for (variable, value) in self.interface.variables.iter().zip(&self.values) {
            if let Binding::Start(index) = variable.binding {
                starts[index] = *value;
            }
        }
        starts
    }

    /// Computes every output from the vehicle as it stands.
    fn refresh(&mut self) {
        self.model.read(&mut self.quantities);
        let state = common_values(&self.model.recorded_state(), &mut self.unwrap);
        let cues = self.model.cues();
        let mode = f64::from(self.model.mode().value());
        for (variable, value) in self.interface.variables.iter().zip(self.values.iter_mut()) {
            *value = match variable.binding {
                Binding::Quantity(index) => self.quantities[index],
                Binding::State(index) => state[index],
                Binding::Cue(index @ 0..3) => cues.specific_force[index],
                Binding::Cue(index) => cues.angular_velocity[index - 3],
                Binding::Mode => mode,
                Binding::Control(_) | Binding::Start(_) => continue,
            };
        }
    }

    fn first_non_finite_output(&self) -> Option<&Variable> {
        let outputs = self.interface.variables.iter().zip(&self.values);
        outputs
            .filter(|(v, _)| v.causality == Causality::Output)
            .find(|(_, x)| !x.is_finite())
            .map(|(v, _)| v)
    }
}

fn count(references: usize, values: usize) -> Result<(), FmuError> {
    if references == values { Ok(()) } else { Err(FmuError::Count { references, values }) }
}

#[cfg(test)]
mod tests;
