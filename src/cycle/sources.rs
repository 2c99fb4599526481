//! What each output, motion axis and lamp of a channel map carries, resolved once when the
//! bridge is built: a vehicle quantity by its index in the vehicle's readings, a status field or
//! a lamp of the bridge itself, or a pose axis of the motion cueing. The cycle then reads every
//! output by index and never compares a name.

use crate::dynamics::{Mode, VehicleModel};
use crate::profile::{ChannelMap, POSE_AXES};
use crate::roles::RoleId;

/// A field of the bridge's status frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatusField {
    /// The runtime mode (the seeds' MODE value).
    Mode,
    /// Cycles since start.
    CycleCounter,
    /// The status error code.
    ErrorCode,
    /// Overruns since start.
    OverrunCount,
    /// Faults since start.
    FaultCount,
    /// 1 while the cycle runs real-time (SCHED_FIFO, memory locked), else 0.
    Realtime,
}

/// A lamp the bridge itself lights.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BridgeLamp {
    /// Simulating in real time.
    ReadySimulate,
    /// Outputs follow the simulation.
    Armed,
    /// In the fault state.
    Fault,
    /// Zero mode.
    ZeroMode,
    /// Freeze mode.
    Freeze,
}

/// A quantity of the exercise network: the nearest other entity the DIS gateway holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExerciseField {
    /// Entities held.
    Contacts,
    /// Horizontal range to the nearest, m.
    Range,
    /// Its true bearing, deg.
    Bearing,
    /// Its bearing from the own heading, deg.
    RelativeBearing,
    /// Its depth, m.
    Depth,
}

/// Where an output's value comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The vehicle's reading at this index of its quantities.
    Vehicle(usize),
    /// A status field of the bridge.
    Status(StatusField),
    /// A lamp of the bridge.
    Lamp(BridgeLamp),
    /// A pose axis (0..6, surge to yaw) of the motion cueing.
    Pose(usize),
    /// A quantity of the exercise network.
    Exercise(ExerciseField),
    /// The exercise network holds another entity.
    ExerciseContact,
    /// Nothing gives it: it stays at neutral.
    Neutral,
}

/// The bridge's own quantities by name: resolved here, once.
fn bridge_source(name: &str) -> Option<Source> {
    let source = match name {
        "status.mode" => Source::Status(StatusField::Mode),
        "status.cycle_counter" => Source::Status(StatusField::CycleCounter),
        "status.error_code" => Source::Status(StatusField::ErrorCode),
        "status.overrun_count" => Source::Status(StatusField::OverrunCount),
        "status.fault_count" => Source::Status(StatusField::FaultCount),
        "status.realtime" => Source::Status(StatusField::Realtime),
        "lamp.ready_simulate" => Source::Lamp(BridgeLamp::ReadySimulate),
        "lamp.armed" => Source::Lamp(BridgeLamp::Armed),
        "lamp.fault" => Source::Lamp(BridgeLamp::Fault),
        "lamp.zero_mode" => Source::Lamp(BridgeLamp::ZeroMode),
        "lamp.freeze" => Source::Lamp(BridgeLamp::Freeze),
        "exercise.contacts" => Source::Exercise(ExerciseField::Contacts),
        "exercise.nearest_range" => Source::Exercise(ExerciseField::Range),
        "exercise.nearest_bearing" => Source::Exercise(ExerciseField::Bearing),
        "exercise.nearest_relative_bearing" => Source::Exercise(ExerciseField::RelativeBearing),
        "exercise.nearest_depth" => Source::Exercise(ExerciseField::Depth),
        "exercise.contact" => Source::ExerciseContact,
        name => return POSE_AXES.iter().position(|axis| *axis == name).map(Source::Pose),
    };
    Some(source)
}

/// The source of `quantity` for a bridge simulating `vehicle`.
pub fn source_of(quantity: RoleId, vehicle: &dyn VehicleModel) -> Source {
    bridge_source(quantity.spec().name)
        .or_else(|| vehicle.quantities().iter().position(|q| *q == quantity).map(Source::Vehicle))
        .unwrap_or(Source::Neutral)
}

/// The sources of every output, motion axis and lamp of a map, in the map's order.
#[derive(Clone, Debug, PartialEq)]
pub struct Sources {
    /// One per `[[output]]`.
    pub outputs: Vec<Source>,
    /// One per `[[motion_axis]]`.
    pub axes: Vec<Source>,
    /// One per `[[lamp]]`.
    pub lamps: Vec<Source>,
}

impl Sources {
    /// Resolves every output of `map` against `vehicle`.
    pub fn new(map: &ChannelMap, vehicle: &dyn VehicleModel) -> Sources {
        let resolve = |q: RoleId| source_of(q, vehicle);
        Sources {
            outputs: map.outputs.iter().map(|o| resolve(o.quantity)).collect(),
            axes: map.axes.iter().map(|a| resolve(a.quantity)).collect(),
            lamps: map.lamps.iter().map(|l| resolve(l.quantity)).collect(),
        }
    }

    /// The sources of `map` with no vehicle: only the pose axes carry anything.
    pub fn pose_only(map: &ChannelMap) -> Sources {
        Sources {
            outputs: vec![Source::Neutral; map.outputs.len()],
            axes: map.axes.iter().map(|a| a.pose_axis().map_or(Source::Neutral, Source::Pose)).collect(),
            lamps: vec![Source::Neutral; map.lamps.len()],
        }
    }
}

/// The output and lamp quantities `map` sends that neither `vehicle` nor the bridge itself
/// gives: a console run with another vehicle would leave those dials at neutral.
pub fn missing_quantities(map: &ChannelMap, vehicle: &dyn VehicleModel) -> Vec<&'static str> {
    let outputs = map.outputs.iter().map(|o| o.quantity);
    outputs
        .chain(map.lamps.iter().map(|l| l.quantity))
        .filter(|q| source_of(*q, vehicle) == Source::Neutral)
        .map(|q| q.spec().name)
        .collect()
}

/// What the bridge itself reports this cycle, for its status fields and lamps.
#[derive(Clone, Copy, Debug)]
pub struct BridgeFacts {
    /// The runtime mode.
    pub mode: Mode,
    /// The cycle counter.
    pub tick: u64,
    /// The status error code.
    pub error_code: u8,
    /// Overruns since start.
    pub overruns: u64,
    /// Faults since start.
    pub faults: u64,
    /// The cycle runs real-time.
    pub realtime: bool,
    /// Simulating in real time (ready or armed, and the last cycle kept its deadline).
    pub live: bool,
    /// Armed.
    pub armed: bool,
    /// In the fault state.
    pub faulted: bool,
    /// The nearest other entity of the exercise, if the gateway holds one.
    pub nearest: Option<crate::dis::contacts::Nearest>,
}

impl BridgeFacts {
    /// A status field's value.
    pub fn status(&self, field: StatusField) -> f64 {
        match field {
            StatusField::Mode => f64::from(self.mode.value()),
            StatusField::CycleCounter => self.tick as f64,
            StatusField::ErrorCode => f64::from(self.error_code),
            StatusField::OverrunCount => self.overruns as f64,
            StatusField::FaultCount => self.faults as f64,
            StatusField::Realtime => f64::from(u8::from(self.realtime)),
        }
    }

    /// An exercise quantity's value: the count always, the others while an entity is held.
    pub fn exercise(&self, field: ExerciseField) -> Option<f64> {
        let Some(nearest) = self.nearest else {
            return (field == ExerciseField::Contacts).then_some(0.0);
        };
        Some(match field {
            ExerciseField::Contacts => f64::from(nearest.contacts),
            ExerciseField::Range => nearest.range_m,
            ExerciseField::Bearing => nearest.bearing_deg,
            ExerciseField::RelativeBearing => nearest.relative_bearing_deg,
            ExerciseField::Depth => nearest.depth_m,
        })
    }

    /// A bridge lamp's state.
    pub fn lamp(&self, lamp: BridgeLamp) -> bool {
        match lamp {
            BridgeLamp::ReadySimulate => self.live,
            BridgeLamp::Armed => self.armed,
            BridgeLamp::Fault => self.faulted,
            BridgeLamp::ZeroMode => self.mode == Mode::Zero,
            BridgeLamp::Freeze => self.mode == Mode::Freeze,
        }
    }
}
