//! A team's FMU (FMI 3.0 co-simulation, loaded with `fmi-rs`) as a [`VehicleModel`]: each
//! cycle its mapped roles go into its inputs (× factor + offset), it takes its whole number of
//! `fmi3DoStep`s of the cycle's period, and its outputs come back as the vehicle's quantities,
//! rigid-body state and motion cues.
//!
//! A step that fails, or an output that is not finite, fails the vehicle: it is logged naming
//! the FMU, the call or the variable and the time, its readings and state become NaN, so the
//! bridge faults (a simulation fault) and parks, and no value of it reaches a bus. Nothing is
//! allocated per step on our side.

use std::sync::{Arc, Mutex};

use fmi_rs::fmi3::FMU3;
use fmi_rs::fmi3::log::Logger;
use fmi_rs::fmi3::native::NativeLibrary;
use fmi_rs::fmi3::types::fmi3Status;
use nalgebra::Vector6;

use super::fmu::{Kind, Plan, Target, Unpacked};
use crate::dynamics::{ControlImage, Cues, Mode, RecordedState, VehicleModel};
use crate::roles::RoleId;

/// The FMU's log messages: the last error, for the fault that follows it.
#[derive(Debug, Default)]
struct MessageLog {
    last: Mutex<String>,
}

impl Logger for MessageLog {
    fn log_call(&self, _: fmi3Status, _: &str) {}

    fn log_message(&self, status: fmi3Status, category: &str, message: &str) {
        if matches!(status, fmi3Status::Error | fmi3Status::Fatal | fmi3Status::Discard) {
            let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
            last.clear();
            last.push_str(category);
            last.push_str(": ");
            last.push_str(message.trim_end());
        }
    }
}

/// The FMU as a vehicle.
pub struct FmuVehicle {
    fmu: Arc<FMU3>,
    log: Arc<MessageLog>,
    plan: Plan,
    float_inputs: Vec<u32>,
    float_values: Vec<f64>,
    bool_inputs: Vec<u32>,
    bool_values: Vec<bool>,
    float_outputs: Vec<u32>,
    float_read: Vec<f64>,
    bool_outputs: Vec<u32>,
    bool_read: Vec<bool>,
    quantities: &'static [RoleId],
    controls: &'static [RoleId],
    readings: Vec<f64>,
    state: [f64; 12],
    cues: [Option<f64>; 6],
    time_s: f64,
    failed: bool,
}

impl std::fmt::Debug for FmuVehicle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmuVehicle").field("fmu", &self.plan.fmu).field("time_s", &self.time_s).finish()
    }
}

// SAFETY: the FMU instance (and the `Arc`s fmi-rs keeps of it and of our logger) is owned by
// this vehicle alone; the vehicle is made on one thread and moved to the cycle thread, which
// alone calls it, one call at a time, as FMI 3.0 allows.
unsafe impl Send for FmuVehicle {}

fn ok(status: fmi3Status) -> bool {
    matches!(status, fmi3Status::Ok | fmi3Status::Warning)
}

impl FmuVehicle {
    /// Instantiates the FMU, sets its parameters, initializes it and reads its first outputs.
    pub fn start(plan: Plan) -> Result<FmuVehicle, String> {
        let cs = plan.description.coSimulation.as_ref().ok_or("no co-simulation interface")?;
        let folder: &Unpacked = &plan.unpacked;
        let binary =
            folder.path().join("binaries").join("x86_64-linux").join(format!("{}.so", cs.modelIdentifier));
        let library =
            NativeLibrary::load(&binary).map_err(|e| format!("cannot load {}: {e}", binary.display()))?;
        let log = Arc::new(MessageLog::default());
        let resources = folder.path().join("resources");
        let fmu = FMU3::instantiateCoSimulation(
            Box::new(library),
            resources.is_dir().then_some(resources.as_path()),
            "hilbridge",
            &plan.description.instantiationToken,
            false,
            true,
            false,
            false,
            log.clone(),
            false,
            None,
        )
        .map_err(|e| {
            format!(
                "{}: instantiation failed: {e} ({})",
                plan.fmu,
                log.last.lock().map(|l| l.clone()).unwrap_or_default()
            )
        })?;
        let mut vehicle = FmuVehicle::with(fmu, log, plan);
        vehicle.initialize()?;
        Ok(vehicle)
    }

    fn with(fmu: Arc<FMU3>, log: Arc<MessageLog>, plan: Plan) -> FmuVehicle {
        let b = &plan.bindings;
        let of = |kind: Kind| {
            b.inputs.iter().filter(move |i| i.kind == kind).map(|i| i.reference).collect::<Vec<_>>()
        };
        let outs = |kind: Kind| {
            b.outputs.iter().filter(move |o| o.kind == kind).map(|o| o.reference).collect::<Vec<_>>()
        };
        let (float_inputs, bool_inputs, float_outputs, bool_outputs) =
            (of(Kind::Float), of(Kind::Boolean), outs(Kind::Float), outs(Kind::Boolean));
        let quantities: &'static [RoleId] = Box::leak(b.quantities.clone().into_boxed_slice());
        let controls: &'static [RoleId] =
            Box::leak(b.inputs.iter().map(|i| i.role).collect::<Vec<_>>().into_boxed_slice());
        FmuVehicle {
            float_values: vec![0.0; float_inputs.len()],
            bool_values: vec![false; bool_inputs.len()],
            float_read: vec![0.0; float_outputs.len()],
            bool_read: vec![false; bool_outputs.len()],
            float_inputs,
            bool_inputs,
            float_outputs,
            bool_outputs,
            readings: vec![0.0; quantities.len()],
            quantities,
            controls,
            state: [0.0; 12],
            cues: [None; 6],
            time_s: 0.0,
            failed: false,
            fmu,
            log,
            plan,
        }
    }

    fn initialize(&mut self) -> Result<(), String> {
        let (references, values): (Vec<u32>, Vec<f64>) =
            self.plan.bindings.parameters.iter().copied().unzip();
        if !references.is_empty() && !ok(self.fmu.setFloat64(&references, &values)) {
            return Err(format!("{}: its parameters were refused: {}", self.plan.fmu, self.last_message()));
        }
        if !ok(self.fmu.enterInitializationMode(None, 0.0, None)) || !ok(self.fmu.exitInitializationMode()) {
            return Err(format!("{}: initialization failed: {}", self.plan.fmu, self.last_message()));
        }
        self.read_outputs().map_err(|why| format!("{}: {why}", self.plan.fmu))
    }

    fn last_message(&self) -> String {
        self.log.last.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// The FMU's outputs into the readings, state and cues; the first that is not finite, named.
    fn read_outputs(&mut self) -> Result<(), String> {
        let float_status = self.fmu.getFloat64(&self.float_outputs, &mut self.float_read);
        let bool_status =
            self.bool_outputs.is_empty() || ok(self.fmu.getBoolean(&self.bool_outputs, &mut self.bool_read));
        if !ok(float_status) || !bool_status {
            return Err(format!("reading its outputs failed: {}", self.last_message()));
        }
        let (mut f, mut b) = (0, 0);
        for output in &self.plan.bindings.outputs {
            let value = match output.kind {
                Kind::Float => {
                    f += 1;
                    self.float_read[f - 1] * output.factor + output.offset
                }
                Kind::Boolean => {
                    b += 1;
                    f64::from(u8::from(self.bool_read[b - 1]))
                }
            };
            if !value.is_finite() {
                return Err(format!("output {} is {value} at {} s", output.name, self.time_s));
            }
            match output.target {
                Target::Quantity(i) => self.readings[i] = value,
                Target::State(i) => self.state[i] = value,
                Target::Cue(i) => self.cues[i] = Some(value),
            }
        }
        Ok(())
    }

    /// Fails the vehicle: logged, and every reading and the state NaN, so the bridge faults.
    fn fail(&mut self, why: &str) {
        tracing::error!("FMU {}: {why}; the vehicle has failed (the bridge parks)", self.plan.fmu);
        self.failed = true;
        self.readings.fill(f64::NAN);
        self.state.fill(f64::NAN);
    }

    fn inputs_from(&mut self, image: &ControlImage) {
        let (mut f, mut b) = (0, 0);
        for input in &self.plan.bindings.inputs {
            match input.kind {
                Kind::Float => {
                    self.float_values[f] = image.value(input.role) * input.factor + input.offset;
                    f += 1;
                }
                Kind::Boolean => {
                    self.bool_values[b] = image.on(input.role);
                    b += 1;
                }
            }
        }
    }

    fn advance(&mut self, dt: f64) -> Result<(), String> {
        if let Some(bad) = self.float_values.iter().position(|v| !v.is_finite()) {
            let input = self.plan.bindings.inputs.iter().filter(|i| i.kind == Kind::Float).nth(bad);
            let (name, role) = input.map_or(("?", "?"), |i| (i.name.as_str(), i.role.spec().name));
            return Err(format!(
                "input {name} would be {} at {} s (from {role})",
                self.float_values[bad], self.time_s
            ));
        }
        let set_f =
            self.float_inputs.is_empty() || ok(self.fmu.setFloat64(&self.float_inputs, &self.float_values));
        let set_b =
            self.bool_inputs.is_empty() || ok(self.fmu.setBoolean(&self.bool_inputs, &self.bool_values));
        if !(set_f && set_b) {
            return Err(format!("setting its inputs failed: {}", self.last_message()));
        }
        let steps = self.plan.steps_per_cycle;
        let h = dt / f64::from(steps);
        for _ in 0..steps {
            let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
            let status =
                self.fmu.doStep(self.time_s, h, true, &mut event, &mut terminate, &mut early, &mut last);
            if !ok(status) || terminate {
                return Err(format!(
                    "fmi3DoStep at {} s failed ({status:?}): {}",
                    self.time_s,
                    self.last_message()
                ));
            }
            self.time_s += h;
        }
        self.read_outputs()
    }
}

impl VehicleModel for FmuVehicle {
    fn kind(&self) -> &'static str {
        "fmu"
    }

    fn step(&mut self, controls: &ControlImage, dt: f64) {
        if self.failed {
            return;
        }
        self.inputs_from(controls);
        if let Err(why) = self.advance(dt) {
            self.fail(&why);
        }
    }

    /// An FMU takes no body wrench: it steps under released controls.
    fn step_with_wrench(&mut self, _: &[f64; 6], dt: f64) {
        self.step(&ControlImage::default(), dt);
    }

    /// An FMU starts where its parameters (`[fmu.parameters]`) put it.
    fn set_start(&mut self, _: &[f64; 6], _: f64) {}

    fn mode(&self) -> Mode {
        Mode::Normal
    }

    fn cues(&self) -> Cues {
        let g = self.plan.gravity;
        let pick = |i: usize, otherwise: f64| self.cues[i].unwrap_or(otherwise);
        Cues {
            specific_force: [pick(0, 0.0), pick(1, 0.0), pick(2, -g)],
            angular_velocity: [pick(3, self.state[9]), pick(4, self.state[10]), pick(5, self.state[11])],
            euler: [self.state[3], self.state[4], self.state[5]],
        }
    }

    fn gravity(&self) -> f64 {
        self.plan.gravity
    }

    fn controls(&self) -> &'static [RoleId] {
        self.controls
    }

    fn quantities(&self) -> &'static [RoleId] {
        self.quantities
    }

    fn read(&self, out: &mut [f64]) {
        out[..self.readings.len()].copy_from_slice(&self.readings);
    }

    fn recorded_state(&self) -> RecordedState {
        RecordedState {
            eta: Vector6::from_column_slice(&self.state[..6]),
            nu: Vector6::from_column_slice(&self.state[6..]),
            time_s: self.time_s,
        }
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
