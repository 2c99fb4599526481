//! The bridge: one plain synchronous [`Bridge::step`] per cycle, read → update → write, and the
//! lifecycle around it (the seeds' START, MCC and error routine).
//!
//! - Read (RTIO in): drain every bus into the input image; condition it (CIV).
//! - Update: lifecycle and faults; the simulation in the mode the console selects; the
//!   instruments (SMI); motion cues (CCM: axes hold neutral until cueing is configured).
//! - Write (RTIO out): the output image moves within its limits; the messages due are encoded
//!   and sent.
//!
//! Lifecycle: `Starting` (outputs neutral; every expected frame must be seen within its
//! timeout, the missing ones are named) → `Ready` (simulating, outputs neutral) → `Armed`
//! (outputs follow, ramped in) ↔ `Ready` (ramped out) on the arm switch's edges, or armed once
//! by `--arm`. A stale critical input, a bus-off or
//! vanished interface, or a streak of overruns puts it in `Fault`: the simulation freezes, the
//! dials hold, the motion base parks within its limits, the ready-simulate light goes off.
//! Recovery needs a re-arm. `Parking` is the shutdown: everything ramps to neutral.

use std::sync::mpsc::{Receiver, SyncSender};

use super::commands::{Command, MAX_COMMANDS_PER_CYCLE};
use super::devices::{DeviceFault, DeviceLayer, DeviceMask, DeviceStatus, RigState};
use super::feedback::{MotionFeedback, MotionProblem};

use super::inputs::{InputCounters, InputImage, Staleness};
use super::ocean::Ocean;
use super::outputs::{Drive, OutputImage};
use super::sources::{BridgeFacts, Source, Sources};
use crate::cueing::{Envelope, Pose, Washout, WashoutParams};
use crate::dis::contacts::Nearest;
use crate::dynamics::{ControlImage, Mode, VehicleModel};
use crate::frame::Frame;
use crate::profile::ChannelMap;
use crate::record::CycleRecorder;
use crate::roles;
use crate::transport::{BusErrorKind, BusState, CanTransport, Received, SendOutcome};
use crate::view::camera::CameraDemand;
use crate::view::{Camera, ViewState};

/// Frames read from one bus in one cycle at most; the rest wait for the next cycle.
pub const MAX_RX_PER_BUS_PER_CYCLE: usize = 4096;

/// Error codes in the status frame (after the seeds' trap codes 1..7).
pub mod error_code {
    /// No error.
    pub const NONE: u8 = 0;
    /// A critical input went stale.
    pub const STALE_INPUT: u8 = 10;
    /// A bus went bus-off.
    pub const BUS_OFF: u8 = 11;
    /// The cycle overran its deadline too many times in a row.
    pub const OVERRUNS: u8 = 12;
    /// START: not every expected frame has been seen yet.
    pub const IO_INCOMPLETE: u8 = 13;
    /// An interface went down or vanished.
    pub const BUS_DOWN: u8 = 14;
    /// The motion cueing produced a non-finite pose.
    pub const MOTION_INPUT: u8 = 15;
    /// The vehicle's state or a reading became non-finite (the model diverged).
    pub const SIMULATION: u8 = 16;
    /// A device on a bus (a CANopen node) failed.
    pub const DEVICE: u8 = 17;
    /// START: a device refused its configuration.
    pub const DEVICE_REFUSED: u8 = 18;
    /// The motion base reported a fault, an emergency stop, lost ready, or did not follow.
    pub const MOTION_BASE: u8 = 19;
    /// The instructor's emergency stop (the station's button, key or `POST /api/estop`).
    pub const EMERGENCY_STOP: u8 = 20;

    /// A code's name in the instructor's words (`None` for a code the bridge never sends).
    pub fn name(code: u8) -> Option<&'static str> {
        Some(match code {
            NONE => "none",
            STALE_INPUT => "critical input stale",
            BUS_OFF => "bus-off",
            OVERRUNS => "overruns",
            IO_INCOMPLETE => "waiting for inputs",
            BUS_DOWN => "bus down",
            MOTION_INPUT => "motion cueing not finite",
            SIMULATION => "model diverged",
            DEVICE => "device fault",
            DEVICE_REFUSED => "device refused its configuration",
            MOTION_BASE => "motion base fault",
            EMERGENCY_STOP => "emergency stop",
            _ => return None,
        })
    }
}

/// Why the bridge faulted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultCause {
    /// A critical input's message (index) went stale.
    StaleInput(usize),
    /// A bus (index) went bus-off.
    BusOff(usize),
    /// A bus (index) went down or vanished.
    BusDown(usize),
    /// Too many overruns in a row.
    Overruns,
    /// The motion cueing produced a non-finite pose; the envelope held the last good one.
    MotionInput,
    /// The vehicle's state or one of its readings is no longer finite: the model diverged, and
    /// nothing it gives may reach a dial or the motion base.
    Simulation,
    /// A device on a bus failed (its heartbeat stopped, it left OPERATIONAL, a critical
    /// emergency, a drive's fault).
    Device(DeviceFault),
    /// The motion base's controller reported a problem through its feedback inputs.
    MotionBase(MotionProblem),
    /// The instructor's emergency stop, latched until it is reset.
    EmergencyStop,
}

impl FaultCause {
    /// The status frame's error code for this cause.
    pub fn code(self) -> u8 {
        match self {
            FaultCause::StaleInput(_) => error_code::STALE_INPUT,
            FaultCause::BusOff(_) => error_code::BUS_OFF,
            FaultCause::BusDown(_) => error_code::BUS_DOWN,
            FaultCause::Overruns => error_code::OVERRUNS,
            FaultCause::MotionInput => error_code::MOTION_INPUT,
            FaultCause::Simulation => error_code::SIMULATION,
            FaultCause::Device(_) => error_code::DEVICE,
            FaultCause::MotionBase(_) => error_code::MOTION_BASE,
            FaultCause::EmergencyStop => error_code::EMERGENCY_STOP,
        }
    }
}

/// Where the bridge stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lifecycle {
    /// Checking the I/O configuration; outputs neutral.
    Starting,
    /// Simulating, outputs neutral: waiting to be armed.
    Ready,
    /// Outputs follow the simulation.
    Armed,
    /// Frozen, dials held, motion parked; needs a re-arm.
    Fault(FaultCause),
    /// Shutting down: everything ramps to neutral.
    Parking,
}

/// Settings of the runtime.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BridgeConfig {
    /// Cycles per second.
    pub rate_hz: f64,
    /// Arm the first time the I/O check passes, switch or no switch (`--arm`). After a fault,
    /// re-arming needs the arm switch turned on again or START.
    pub arm_on_start: bool,
    /// Time for outputs to ramp between neutral and following, s (a profile's
    /// `[motion] arm_time_s` takes precedence).
    pub arm_ramp_s: f64,
    /// Overruns in a row that fault the bridge.
    pub overrun_fault_streak: u32,
    /// The cycle runs real-time (`run --realtime`): `status.realtime` says so on the bus.
    pub realtime: bool,
}

impl Default for BridgeConfig {
    fn default() -> Self {
        BridgeConfig {
            rate_hz: 100.0,
            arm_on_start: false,
            arm_ramp_s: 2.0,
            overrun_fault_streak: 5,
            realtime: false,
        }
    }
}

/// Counters since start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct BridgeCounters {
    /// Frames received, all buses.
    pub rx_frames: u64,
    /// Frames sent, all buses.
    pub tx_frames: u64,
    /// Frames parked because a transmit queue was full.
    pub tx_parked: u64,
    /// Send or receive errors.
    pub bus_errors: u64,
    /// Cycles that overran their deadline.
    pub overruns: u64,
    /// Faults entered.
    pub faults: u64,
    /// Records the cold side could not take (bounded hand-off full).
    pub records_dropped: u64,
    /// Commands applied.
    pub commands: u64,
    /// Commands the vehicle could not take.
    pub commands_refused: u64,
    /// The input image's frame counters.
    pub inputs: InputCounters,
}
/// The vehicle is being simulated, not frozen, in `lifecycle` and `mode`: a reposition would
/// make it jump (the bridge refuses one then, and the station before it).
pub fn vehicle_moves(lifecycle: Lifecycle, mode: Mode) -> bool {
    lifecycle.simulates() && mode != Mode::Freeze
}

/// What one cycle did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleReport {
    /// The cycle counter.
    pub tick: u64,
    /// The lifecycle after the cycle.
    pub lifecycle: Lifecycle,
    /// The simulation mode.
    pub mode: Mode,
    /// The output blend level.
    pub level: f64,
    /// Expected messages not seen within their timeout.
    pub stale_messages: usize,
}

/// The arming blend's shape: 6t⁵ − 15t⁴ + 10t³, whose first and second derivatives vanish at
/// both ends, so arming and disarming start and finish with zero rate and zero acceleration.
fn smootherstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (t * (6.0 * t - 15.0) + 10.0)
}

/// Which way a recorded frame went.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TapDirection {
    /// Received from the rig.
    Rx,
    /// Sent to the rig.
    Tx,
}

/// One frame handed to the cold side for recording.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TapRecord {
    /// Cycle it was read or written in.
    pub tick: u64,
    /// Logical bus index.
    pub bus: usize,
    /// The frame.
    pub frame: Frame,
    /// The kernel timestamp of a received frame.
    pub timestamp_ns: Option<u64>,
    /// Direction.
    pub direction: TapDirection,
}

/// The washout and the safety envelope between the simulation's cues and the motion axes.
#[derive(Debug)]
struct Cueing {
    washout: Washout,
    envelope: Envelope,
    cue: bool,
}

/// The bridge over one transport per logical bus of the map.
#[derive(Debug)]
pub struct Bridge<T: CanTransport> {
    map: ChannelMap,
    sim: Box<dyn VehicleModel>,
    transports: Vec<T>,
    inputs: InputImage,
    controls: ControlImage,
    readings: [f64; roles::COUNT],
    sources: Sources,
    outputs: OutputImage,
    config: BridgeConfig,
    lifecycle: Lifecycle,
    tick: u64,
    dt_s: f64,
    level: f64,
    error_code: u8,
    overrun_streak: u32,
    last_arm: Option<bool>,
    arm_when_ready: bool,
    overran: bool,
    counters: BridgeCounters,
    tap: Option<SyncSender<TapRecord>>,
    commands: Option<Receiver<Command>>,
    command_tap: Option<SyncSender<(u64, Command)>>,
    arm_request: Option<bool>,
    /// The instructor's emergency stop is latched.
    emergency_stop: bool,
    cueing: Option<Cueing>,
    ocean: Ocean,
    camera: Camera,
    nearest: Option<Nearest>,
    recorder: Option<CycleRecorder>,
    this_cycle: CycleFacts,
    devices: Option<Box<dyn DeviceLayer>>,
    device_status: DeviceStatus,
    feedback: Option<MotionFeedback>,
    motion_problem: Option<MotionProblem>,
}

/// What a cycle record needs to replay the cycle: what came in and how.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct CycleFacts {
    parking_requested: bool,
    down_mask: u64,
    rx_count: u32,
    tx_count: u32,
}

impl Lifecycle {
    /// The simulation runs: ready (outputs neutral) or armed.
    pub fn simulates(self) -> bool {
        matches!(self, Lifecycle::Ready | Lifecycle::Armed)
    }

    /// Its number in a cycle record: starting 0, ready 1, armed 2, fault 3, parking 4.
    pub fn code(self) -> u8 {
        match self {
            Lifecycle::Starting => 0,
            Lifecycle::Ready => 1,
            Lifecycle::Armed => 2,
            Lifecycle::Fault(_) => 3,
            Lifecycle::Parking => 4,
        }
    }
}

impl<T: CanTransport> Bridge<T> {
    /// A bridge in `Starting`, outputs neutral; `transports[i]` carries the map's bus `i`.
    pub fn new(
        map: ChannelMap,
        sim: impl Into<Box<dyn VehicleModel>>,
        transports: Vec<T>,
        config: BridgeConfig,
    ) -> Bridge<T> {
        let sim = sim.into();
        assert_eq!(transports.len(), map.buses.len(), "one transport per logical bus");
        let dt_s = 1.0 / config.rate_hz;
        let cueing = map.motion.as_ref().map(|motion| {
            let params = WashoutParams { gravity: sim.gravity(), ..motion.washout };
            Cueing {
                washout: Washout::new(params, dt_s),
                envelope: Envelope::new(motion.envelope_limits, motion.platform, dt_s),
                cue: motion.cue,
            }
        });
        Bridge {
            cueing,
            ocean: Ocean::default(),
            camera: Camera::new(map.view.clone()),
            nearest: None,
            inputs: InputImage::new(&map, dt_s),
            controls: InputImage::control_image(&map),
            readings: [0.0; roles::COUNT],
            sources: Sources::new(&map, sim.as_ref()),
            outputs: OutputImage::new(&map, dt_s),
            feedback: MotionFeedback::new(&map, dt_s),
            map,
            sim,
            transports,
            config,
            lifecycle: Lifecycle::Starting,
            tick: 0,
            dt_s,
            level: 0.0,
            error_code: error_code::IO_INCOMPLETE,
            overrun_streak: 0,
            last_arm: None,
            arm_when_ready: config.arm_on_start,
            overran: false,
            counters: BridgeCounters::default(),
            tap: None,
            commands: None,
            command_tap: None,
            arm_request: None,
            emergency_stop: false,
            recorder: None,
            this_cycle: CycleFacts::default(),
            devices: None,
            device_status: DeviceStatus::Ready,
            motion_problem: None,
        }
    }

    /// Attaches a device protocol (see [`super::devices`]): from the next step on it hears every
    /// frame, START waits for its devices, their faults fault the bridge, and it sends its own
    /// frames and completes the channel map's before they go out.
    pub fn set_devices(&mut self, devices: Box<dyn DeviceLayer>) {
        self.devices = Some(devices);
        self.device_status = DeviceStatus::Starting;
    }

    /// The names of the attached devices, by index (none without a device layer).
    pub fn device_names(&self) -> Vec<String> {
        self.devices.as_ref().map_or_else(Vec::new, |d| d.device_names())
    }

    /// Where the attached devices stand.
    pub fn device_status(&self) -> DeviceStatus {
        self.device_status
    }

    /// The devices START still waits for, by index.
    pub fn missing_devices(&self) -> DeviceMask {
        self.devices.as_ref().map_or(0, |d| d.missing())
    }

    /// Records every cycle from now on (see [`crate::record`]); rows the cold side cannot
    /// take in time are dropped and counted in the next row.
    pub fn set_cycle_recorder(&mut self, recorder: CycleRecorder) {
        self.recorder = Some(recorder);
    }

    /// Stops recording cycles (the cold side's receiver ends).
    pub fn close_cycle_recorder(&mut self) {
        self.recorder = None;
    }

    /// Hands every frame read and written to `tap` (bounded; full means dropped and counted).
    pub fn set_tap(&mut self, tap: SyncSender<TapRecord>) {
        self.tap = Some(tap);
    }

    /// Stops handing records to the cold side (dropping the sender ends its receiver).
    pub fn close_tap(&mut self) {
        self.tap = None;
        self.command_tap = None;
    }

    /// Drains `commands` at the start of every step from now on (see [`super::commands`]).
    pub fn set_command_box(&mut self, commands: Receiver<Command>) {
        self.commands = Some(commands);
    }

    /// Stops draining the command box (its senders then see the bridge stopped).
    pub fn close_command_box(&mut self) {
        self.commands = None;
    }

    /// Hands every command applied, with its cycle, to `tap` (bounded; full means dropped and
    /// counted), so a recording can replay them.
    pub fn set_command_tap(&mut self, tap: SyncSender<(u64, Command)>) {
        self.command_tap = Some(tap);
    }

    /// Applies one command now, at the start of the next step's cycle (what draining the box
    /// does; a replay calls it with the recorded commands). A command the vehicle cannot take
    /// (a failure it does not have, a reposition while it moves) is ignored and counted.
    pub fn apply(&mut self, command: Command) {
        let repositions_moving = matches!(command, Command::Reposition { .. }) && self.vehicle_moves();
        if command.check(self.sim.failures()).is_err() || repositions_moving {
            self.counters.commands_refused += 1;
            return;
        }
        let instructor = &mut self.controls.instructor;
        match command {
            Command::Arm => self.arm_request = Some(true),
            Command::Disarm => self.arm_request = Some(false),
            Command::EmergencyStop => self.emergency_stop = true,
            Command::ResetEmergencyStop => self.emergency_stop = false,
            Command::SetCurrent { .. } | Command::ClearCurrent => {
                self.ocean.set_current(command.current());
                instructor.current = command.current();
            }
            Command::SetTurbulence { .. } | Command::ClearTurbulence => {
                self.ocean.set_turbulence(command.turbulence());
                instructor.turbulence = command.turbulence();
            }
            Command::SetVisibility { visibility_m } => {
                self.camera.set_visibility_m(visibility_m);
            }
            Command::SetFieldOfView { field_of_view_deg } => {
                self.camera.set_field_of_view_deg(field_of_view_deg);
            }
            Command::SetNearestContact(nearest) => self.nearest = Some(nearest),
            Command::ClearContacts => self.nearest = None,
            Command::Reposition { north_m, east_m, depth_m, heading_deg, speed_m_s } => {
                self.sim.set_start(&[north_m, east_m, depth_m, 0.0, 0.0, heading_deg.to_radians()], speed_m_s)
            }
            Command::SetFailure { index } => instructor.failures |= 1 << index,
            Command::ClearFailure { index } => instructor.failures &= !(1 << index),
            Command::Normal | Command::Freeze | Command::Zero | Command::ConsoleMode => {
                instructor.mode = command.mode(instructor.mode)
            }
        }
        self.counters.commands += 1;
        if let Some(tap) = &self.command_tap
            && tap.try_send((self.tick + 1, command)).is_err()
        {
            self.counters.records_dropped += 1;
        }
    }

    fn vehicle_moves(&self) -> bool {
        vehicle_moves(self.lifecycle, self.sim.mode())
    }

    fn drain_commands(&mut self) {
        for _ in 0..MAX_COMMANDS_PER_CYCLE {
            let Some(command) = self.commands.as_ref().and_then(|box_| box_.try_recv().ok()) else { break };
            self.apply(command);
        }
    }

    /// The instructor's emergency stop is latched (nothing arms until it is reset).
    pub fn emergency_stop(&self) -> bool {
        self.emergency_stop
    }

    /// Cycles run so far.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The channel map.
    pub fn map(&self) -> &ChannelMap {
        &self.map
    }

    /// The vehicle under simulation.
    pub fn vehicle(&self) -> &dyn VehicleModel {
        self.sim.as_ref()
    }

    /// The vehicle's readings of the last cycle, in the order of its quantities.
    pub fn readings(&self) -> &[f64] {
        &self.readings[..self.sim.quantities().len()]
    }

    /// The input image (each analog and discrete as conditioned this cycle).
    pub fn inputs(&self) -> &InputImage {
        &self.inputs
    }

    /// The output image.
    pub fn outputs(&self) -> &OutputImage {
        &self.outputs
    }

    /// The transports.
    pub fn transports(&self) -> &[T] {
        &self.transports
    }

    /// The transports, mutably (for tests that inject traffic).
    pub fn transports_mut(&mut self) -> &mut [T] {
        &mut self.transports
    }

    /// The counters so far.
    pub fn counters(&self) -> BridgeCounters {
        BridgeCounters { inputs: self.inputs.counters, ..self.counters }
    }

    /// The lifecycle.
    pub fn lifecycle(&self) -> Lifecycle {
        self.lifecycle
    }

    /// Cycles per second.
    pub fn rate_hz(&self) -> f64 {
        self.config.rate_hz
    }

    /// The nearest other entity of the exercise, as the DIS gateway last told it.
    pub fn nearest_contact(&self) -> Option<Nearest> {
        self.nearest
    }

    /// Where the pilot's camera looks and how far the pilot sees.
    pub fn view(&self) -> ViewState {
        self.camera.state()
    }

    /// What the instructor has set (through [`Bridge::apply`]).
    pub fn instructor(&self) -> crate::dynamics::Instructor {
        self.controls.instructor
    }

    /// The status frame's error code.
    pub fn error_code(&self) -> u8 {
        self.error_code
    }

    /// The messages START is still waiting for, by name.
    pub fn missing_inputs(&self) -> impl Iterator<Item = &str> + '_ {
        self.missing_messages().map(|m| self.map.messages[m].name.as_str())
    }

    /// The messages START is still waiting for, by index (allocation-free, for the hot side).
    pub fn missing_messages(&self) -> impl Iterator<Item = usize> + '_ {
        self.inputs.missing_messages(&self.map, self.tick)
    }

    /// Starts the shutdown: outputs ramp out and the motion base parks.
    pub fn begin_shutdown(&mut self) {
        self.lifecycle = Lifecycle::Parking;
    }

    /// True once a shutdown has ramped every output out and parked the motion base.
    pub fn shutdown_complete(&self) -> bool {
        self.lifecycle == Lifecycle::Parking
            && at_rest(self.level, &self.outputs, &self.map)
            && (self.devices.is_none() || self.device_status == DeviceStatus::Stopped)
    }

    /// Sends every to_rig message once more, now (the final neutral frames of a shutdown), then
    /// the device layer's last frames.
    pub fn send_final_frames(&mut self) {
        let Bridge { outputs, map, transports, counters, tap, tick, devices, .. } = self;
        let mut send = |bus: usize, frame: &Frame| {
            if transports[bus].try_send(frame).is_ok() {
                counters.tx_frames += 1;
            }
            tap_tx(tap.as_ref(), counters, *tick, bus, frame);
        };
        outputs.encode_all(map, |bus, message, frame| {
            let mut frame = *frame;
            if let Some(devices) = devices.as_mut() {
                devices.complete(message, &mut frame);
            }
            send(bus, &frame);
        });
        if let Some(devices) = devices {
            devices.finish(&mut send);
        }
    }

    /// One cycle: read → update → write. `overran` says the previous cycle missed its deadline.
    pub fn step(&mut self, overran: bool) -> CycleReport {
        self.drain_commands();
        self.tick += 1;
        self.overran = overran;
        self.this_cycle =
            CycleFacts { parking_requested: self.lifecycle == Lifecycle::Parking, ..CycleFacts::default() };
        let down = self.read();
        let staleness = self.inputs.condition(&self.map, self.tick);
        let requests = self.inputs.controls(&self.map, &mut self.controls, self.sim.arm_switch());
        self.update_devices();
        self.update_feedback();
        self.update_lifecycle(&staleness, down, requests);
        match self.lifecycle {
            Lifecycle::Ready | Lifecycle::Armed => {
                self.controls.instructor.current = self.ocean.current_for_step(self.dt_s);
                self.sim.step(&self.controls, self.dt_s);
                self.camera.step(&camera_demand(&self.controls), self.dt_s);
            }
            Lifecycle::Starting | Lifecycle::Fault(_) | Lifecycle::Parking => {}
        }
        self.update_outputs();
        self.write();
        self.record_cycle();
        CycleReport {
            tick: self.tick,
            lifecycle: self.lifecycle,
            mode: self.sim.mode(),
            level: self.level,
            stale_messages: staleness.stale_messages,
        }
    }

    /// Drains every bus; returns the first bus that is down or gone.
    fn read(&mut self) -> Option<usize> {
        let mut down = None;
        for bus in 0..self.transports.len() {
            for _ in 0..MAX_RX_PER_BUS_PER_CYCLE {
                match self.transports[bus].try_recv() {
                    Ok(Some(received)) => self.ingest(bus, &received),
                    Ok(None) => break,
                    Err(error) => {
                        self.counters.bus_errors += 1;
                        if matches!(error.kind, BusErrorKind::Down | BusErrorKind::Gone) {
                            down.get_or_insert(bus);
                            self.this_cycle.down_mask |= 1u64.checked_shl(bus as u32).unwrap_or(0);
                        }
                        break;
                    }
                }
            }
        }
        down
    }

    fn ingest(&mut self, bus: usize, received: &Received) {
        self.counters.rx_frames += 1;
        self.this_cycle.rx_count += 1;
        self.inputs.ingest(&self.map, bus, &received.frame, self.tick);
        if let Some(devices) = &mut self.devices {
            devices.hear(bus, &received.frame, self.tick);
        }
        self.record(bus, &received.frame, received.timestamp_ns, TapDirection::Rx);
    }

    fn record(&mut self, bus: usize, frame: &Frame, timestamp_ns: Option<u64>, direction: TapDirection) {
        let record = TapRecord { tick: self.tick, bus, frame: *frame, timestamp_ns, direction };
        tap_record(self.tap.as_ref(), &mut self.counters, record);
    }

    /// Tells the device layer where the rig stands (as the last cycle left it) and takes its word.
    fn update_devices(&mut self) {
        let Some(devices) = &mut self.devices else { return };
        let at_rest = at_rest(self.level, &self.outputs, &self.map);
        let rig = RigState { tick: self.tick, lifecycle: self.lifecycle, at_rest };
        self.device_status = devices.update(rig);
    }

    /// Hears the motion base's feedback (against what the outputs sent last cycle).
    fn update_feedback(&mut self) {
        let Some(feedback) = &mut self.feedback else { return };
        let running = self.lifecycle.simulates();
        self.motion_problem = feedback.check(&self.inputs, &self.outputs, self.tick, running);
    }

    /// START's wait for the motion base: true while starting and its feedback says it is not
    /// ready.
    pub fn motion_base_waiting(&self) -> bool {
        self.lifecycle == Lifecycle::Starting
            && self.feedback.as_ref().is_some_and(|f| !f.ready(&self.inputs))
    }

    fn detect_fault(&self, staleness: &Staleness, down: Option<usize>) -> Option<FaultCause> {
        if let Some(problem) = self.motion_problem {
            return Some(FaultCause::MotionBase(problem));
        }
        if let DeviceStatus::Fault(fault) = self.device_status {
            return Some(FaultCause::Device(fault));
        }
        if let Some(bus) = down {
            return Some(FaultCause::BusDown(bus));
        }
        if let Some(bus) = self.transports.iter().position(|t| t.health().state == BusState::BusOff) {
            return Some(FaultCause::BusOff(bus));
        }
        if let Some(message) = staleness.critical_message {
            return Some(FaultCause::StaleInput(message));
        }
        if self.cueing.as_ref().is_some_and(|c| c.envelope.fault()) {
            return Some(FaultCause::MotionInput);
        }
        if !self.vehicle_finite() {
            return Some(FaultCause::Simulation);
        }
        (self.overrun_streak >= self.config.overrun_fault_streak).then_some(FaultCause::Overruns)
    }

    /// The vehicle's state and every reading it gives are finite numbers.
    fn vehicle_finite(&self) -> bool {
        let state = self.sim.recorded_state();
        let readings = &self.readings[..self.sim.quantities().len()];
        state.eta.iter().chain(state.nu.iter()).chain(readings).all(|v| v.is_finite())
    }

    fn update_lifecycle(
        &mut self,
        staleness: &Staleness,
        down: Option<usize>,
        requests: super::inputs::ConsoleRequests,
    ) {
        if self.overran {
            self.counters.overruns += 1;
            self.overrun_streak += 1;
        } else {
            self.overrun_streak = 0;
        }
        let arm_switch = requests.arm;
        let commanded = self.arm_request.take();
        let rising = arm_switch == Some(true) && self.last_arm == Some(false) || commanded == Some(true);
        let falling = arm_switch == Some(false) && self.last_arm == Some(true) || commanded == Some(false);
        if arm_switch.is_some() {
            self.last_arm = arm_switch;
        }
        let fault = self.detect_fault(staleness, down);
        let previous = self.lifecycle;
        self.lifecycle = match self.lifecycle {
            Lifecycle::Parking => Lifecycle::Parking,
            Lifecycle::Fault(FaultCause::EmergencyStop) if self.emergency_stop => {
                Lifecycle::Fault(FaultCause::EmergencyStop)
            }
            _ if self.emergency_stop => {
                self.counters.faults += 1;
                Lifecycle::Fault(FaultCause::EmergencyStop)
            }
            Lifecycle::Fault(cause) if (rising || requests.start) && fault.is_some_and(blocks_restart) => {
                Lifecycle::Fault(cause)
            }
            Lifecycle::Fault(_) if rising || requests.start => {
                self.arm_when_ready = true;
                Lifecycle::Starting
            }
            Lifecycle::Fault(cause) => Lifecycle::Fault(cause),
            Lifecycle::Ready | Lifecycle::Armed if fault.is_some() => {
                self.counters.faults += 1;
                Lifecycle::Fault(fault.expect("checked"))
            }
            Lifecycle::Starting
                if staleness.stale_messages == 0
                    && fault.is_none()
                    && self.device_status == DeviceStatus::Ready
                    && !self.motion_base_waiting() =>
            {
                let arm = rising || std::mem::take(&mut self.arm_when_ready);
                if arm { Lifecycle::Armed } else { Lifecycle::Ready }
            }
            Lifecycle::Starting => Lifecycle::Starting,
            Lifecycle::Ready if rising => Lifecycle::Armed,
            Lifecycle::Armed if falling => Lifecycle::Ready,
            other => other,
        };
        if self.lifecycle == Lifecycle::Armed && previous != Lifecycle::Armed {
            let cues = self.sim.cues();
            if let Some(cueing) = &mut self.cueing {
                cueing.washout.reset(&cues);
                cueing.envelope.clear_fault();
            }
        }
        self.error_code = match self.lifecycle {
            Lifecycle::Fault(cause) => cause.code(),
            Lifecycle::Starting if matches!(self.device_status, DeviceStatus::Refused(_)) => {
                error_code::DEVICE_REFUSED
            }
            Lifecycle::Starting => error_code::IO_INCOMPLETE,
            _ => error_code::NONE,
        };
    }

    fn update_outputs(&mut self) {
        let following = self.lifecycle == Lifecycle::Armed;
        let ramp_s = self.map.motion.as_ref().map_or(self.config.arm_ramp_s, |m| m.arm_time_s);
        let step = self.dt_s / ramp_s;
        self.level = if following { (self.level + step).min(1.0) } else { (self.level - step).max(0.0) };
        let stopped = self.lifecycle == Lifecycle::Fault(FaultCause::EmergencyStop);
        if stopped {
            self.level = 0.0;
        }
        let faulted = matches!(self.lifecycle, Lifecycle::Fault(_));
        let drive = Drive {
            level: smootherstep(self.level),
            hold: faulted && !stopped,
            park: faulted || self.lifecycle == Lifecycle::Parking,
        };
        let pose = self.motion_targets();
        self.sim.read(&mut self.readings);
        let lifecycle = self.lifecycle;
        let facts = BridgeFacts {
            mode: self.sim.mode(),
            tick: self.tick,
            error_code: self.error_code,
            overruns: self.counters.overruns,
            faults: self.counters.faults,
            realtime: self.config.realtime,
            live: lifecycle.simulates() && !self.overran,
            armed: lifecycle == Lifecycle::Armed,
            faulted,
            nearest: self.nearest,
        };
        let readings = &self.readings;
        let target = |source: Source| match source {
            Source::Vehicle(index) => Some(readings[index]),
            Source::Status(field) => Some(facts.status(field)),
            Source::Pose(axis) => pose.map(|p| p[axis]),
            Source::Exercise(field) => facts.exercise(field),
            Source::Lamp(_) | Source::ExerciseContact | Source::Neutral => None,
        };
        let lamp = |source: Source| match source {
            Source::Vehicle(index) => Some(readings[index] != 0.0),
            Source::Lamp(lamp) => Some(facts.lamp(lamp)),
            Source::ExerciseContact => Some(facts.nearest.is_some()),
            Source::Status(_) | Source::Pose(_) | Source::Exercise(_) | Source::Neutral => None,
        };
        self.outputs.update(&self.map, self.dt_s, drive, &self.sources, target, lamp);
    }

    /// The pose the envelope allows for the washout of this cycle's cues, while simulating.
    fn motion_targets(&mut self) -> Option<Pose> {
        let simulating = self.lifecycle.simulates();
        let cueing = self.cueing.as_mut().filter(|c| c.cue && simulating)?;
        let cues = self.sim.cues();
        let pose = cueing.washout.step(&cues, self.dt_s, self.sim.mode() == Mode::Freeze);
        Some(cueing.envelope.target(&pose))
    }

    fn write(&mut self) {
        let mut sent = [0usize; 2];
        let mut written = 0u32;
        let Bridge { outputs, map, transports, tick, tap, counters, devices, level, lifecycle, .. } = self;
        let mut send = |bus: usize, frame: &Frame| {
            written += 1;
            match transports[bus].try_send(frame) {
                Ok(SendOutcome::Sent) => sent[0] += 1,
                Ok(SendOutcome::Parked) => sent[1] += 1,
                Err(_) => counters.bus_errors += 1,
            }
            tap_tx(tap.as_ref(), counters, *tick, bus, frame);
        };
        match devices {
            Some(devices) => {
                let rig =
                    RigState { tick: *tick, lifecycle: *lifecycle, at_rest: at_rest(*level, outputs, map) };
                devices.send(rig, &mut send);
                outputs.encode_due(map, *tick, |bus, message, frame| {
                    let mut frame = *frame;
                    devices.complete(message, &mut frame);
                    send(bus, &frame);
                });
            }
            None => outputs.encode_due(map, *tick, |bus, _, frame| send(bus, frame)),
        }
        self.counters.tx_frames += sent[0] as u64;
        self.counters.tx_parked += sent[1] as u64;
        self.this_cycle.tx_count = written;
    }

    /// Hands this cycle's row to the cycle recorder, in [`crate::record::CycleLayout`] order.
    fn record_cycle(&mut self) {
        let Some(mut recorder) = self.recorder.take() else { return };
        let Bridge { map, sim, transports, inputs, outputs, this_cycle: facts, .. } = &*self;
        let mut fixed = [
            self.tick as f64,
            f64::from(u8::from(self.overran)),
            f64::from(u8::from(facts.parking_requested)),
            facts.down_mask as f64,
            f64::from(facts.rx_count),
            f64::from(facts.tx_count),
            (self.counters.records_dropped) as f64,
            f64::from(self.lifecycle.code()),
            f64::from(self.error_code),
            f64::from(sim.mode().value()),
            self.level,
        ];
        let state = sim.recorded_state();
        recorder.record(|row, rows_dropped| {
            fixed[6] += rows_dropped as f64;
            let mut values = row.iter_mut();
            let mut put = |value: f64| {
                if let Some(slot) = values.next() {
                    *slot = value;
                }
            };
            for value in fixed {
                put(value);
            }
            for transport in transports {
                put(f64::from(transport.health().state.code()));
            }
            for index in 0..map.analogs.len() {
                put(inputs.analog(index));
            }
            for (index, spec) in map.discretes.iter().enumerate() {
                put(f64::from(u8::from(inputs.discrete(index, spec.kind))));
            }
            for value in state.eta.iter().chain(state.nu.iter()) {
                put(*value);
            }
            put(state.time_s);
            for index in 0..map.outputs.len() {
                put(outputs.output(index));
            }
            for index in 0..map.axes.len() {
                put(outputs.axis(index).position);
            }
            for index in 0..map.lamps.len() {
                put(f64::from(u8::from(outputs.lamp(index))));
            }
        });
        self.recorder = Some(recorder);
    }
}

/// The camera joystick's roles.
const CAMERA_ROLES: [roles::RoleId; 3] =
    [roles::id("camera.pan"), roles::id("camera.tilt"), roles::id("camera.zoom")];

/// The camera joystick's deflections (a role the map leaves out is 0).
fn camera_demand(controls: &ControlImage) -> CameraDemand {
    let [pan, tilt, zoom] = CAMERA_ROLES.map(|role| controls.value(role));
    CameraDemand { pan, tilt, zoom }
}

/// Every output at neutral with the arming blend out: nothing moves.
fn at_rest(level: f64, outputs: &OutputImage, map: &ChannelMap) -> bool {
    level == 0.0 && outputs.parked(map)
}

/// A fault that keeps a re-arm from restarting the rig. A device's fault does not: START brings
/// the device up again and waits for it. The motion base's does while its controller still
/// asserts it (a fault or an emergency stop not yet cleared at the platform).
fn blocks_restart(fault: FaultCause) -> bool {
    !matches!(fault, FaultCause::Device(_))
}

/// Hands a record to the bus tap, if one is attached (a full tap counts a dropped record).
fn tap_record(tap: Option<&SyncSender<TapRecord>>, counters: &mut BridgeCounters, record: TapRecord) {
    if let Some(tap) = tap
        && tap.try_send(record).is_err()
    {
        counters.records_dropped += 1;
    }
}

/// Hands a frame the bridge wrote to the bus tap (see [`tap_record`]).
fn tap_tx(
    tap: Option<&SyncSender<TapRecord>>,
    counters: &mut BridgeCounters,
    tick: u64,
    bus: usize,
    frame: &Frame,
) {
    let record = TapRecord { tick, bus, frame: *frame, timestamp_ns: None, direction: TapDirection::Tx };
    tap_record(tap, counters, record);
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};

    use super::super::devices::DeviceProblem;
    use super::*;
    use crate::dynamics::turbulence::TurbulenceSettings;
    use crate::dynamics::{Current, Instructor};
    use crate::profile::Direction;
    use crate::record::{CycleLayout, CycleSink};
    use crate::sim::{Integrator, Submersible};
    use crate::transport::BusError;

    /// A bus end that hears one unknown frame a cycle on bus 1, takes every frame sent (or
    /// parks it, as a full queue does, if it `parks`), and reports its interface down, reading
    /// or sending, while its flag is set (what a SocketCAN socket reports for `ip link set down`).
    struct Interface {
        bus: usize,
        down: Arc<AtomicBool>,
        parks: bool,
        heard_this_cycle: bool,
    }

    /// What a SocketCAN socket reports, reading or sending, after `ip link set down`.
    fn interface_down() -> BusError {
        BusError { kind: BusErrorKind::Down, errno: Some(libc::ENETDOWN) }
    }

    impl CanTransport for Interface {
        fn try_recv(&mut self) -> Result<Option<Received>, BusError> {
            if self.down.load(Ordering::Relaxed) {
                return Err(interface_down());
            }
            self.heard_this_cycle = !self.heard_this_cycle;
            let frame = Frame::data_frame(crate::frame::CanId::Standard(0x7AB), &[1, 2, 3]).unwrap();
            let heard = self.bus == 1 && self.heard_this_cycle;
            Ok(heard.then_some(Received { frame, timestamp_ns: None }))
        }

        fn try_send(&mut self, _: &Frame) -> Result<SendOutcome, BusError> {
            match (self.down.load(Ordering::Relaxed), self.parks) {
                (true, _) => Err(interface_down()),
                (false, true) => Ok(SendOutcome::Parked),
                (false, false) => Ok(SendOutcome::Sent),
            }
        }

        fn health(&self) -> crate::transport::Health {
            crate::transport::Health::default()
        }
    }

    /// The UTNRS cab's bridge on [`Interface`]s (the motion bus's parking if `motion_parks`),
    /// the flags that take each bus down, and its cycle recorder's rows (a pool of `slots`).
    fn utnrs_bridge(
        motion_parks: bool,
        slots: usize,
    ) -> (Bridge<Interface>, Vec<Arc<AtomicBool>>, CycleSink) {
        let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let map = ChannelMap::load(&repo.join("hw-profiles/utnrs-cab.toml")).unwrap();
        let vehicle = crate::vehicle::load(&repo.join("hw-profiles/vehicles/utnrs.toml")).unwrap();
        let flags: Vec<Arc<AtomicBool>> = map.buses.iter().map(|_| Arc::default()).collect();
        let transports = (flags.iter().enumerate())
            .map(|(bus, down)| Interface {
                bus,
                down: Arc::clone(down),
                parks: motion_parks && map.buses[bus].name == "motion",
                heard_this_cycle: false,
            })
            .collect();
        let width = CycleLayout::new(&map).width();
        let sim = Submersible::new(vehicle, Integrator::Rk4).unwrap();
        let mut bridge = Bridge::new(map, sim, transports, BridgeConfig::default());
        let (recorder, sink) = crate::record::cycle_pool(width, slots);
        bridge.set_cycle_recorder(recorder);
        (bridge, flags, sink)
    }

    fn column(bridge: &Bridge<Interface>, name: &str) -> usize {
        CycleLayout::new(bridge.map()).column(name).unwrap()
    }

    /// The UTNRS cab's buses: cab (0) from the rig; panel (1) six messages every 5 or 10
    /// cycles; motion (2) four every cycle.
    #[test]
    fn each_frame_heard_and_each_bus_down_is_counted_and_marked_in_the_cycle_row() {
        let (mut bridge, flags, sink) = utnrs_bridge(false, 4);
        let (down_mask, rx_count) = (column(&bridge, "down_mask"), column(&bridge, "rx_count"));
        let mut step = |down: &[usize]| {
            for (bus, flag) in flags.iter().enumerate() {
                flag.store(down.contains(&bus), Ordering::Relaxed);
            }
            bridge.step(false);
            let row = sink.rows.try_recv().unwrap();
            let marks = (row[down_mask], row[rx_count]);
            sink.free.send(row).unwrap();
            let counters = bridge.counters();
            (marks, counters.bus_errors, counters.rx_frames)
        };
        assert_eq!(step(&[]), ((0.0, 1.0), 0, 1), "one frame heard on bus 1");
        assert_eq!(
            step(&[0, 2]),
            ((5.0, 1.0), 6, 2),
            "bits 0 and 2; a read error each, 4 motion frames refused"
        );
        assert_eq!(step(&[1, 2]), ((6.0, 0.0), 12, 2), "bus 1 down: nothing heard (no panel frame due)");
        assert_eq!(step(&[]), ((0.0, 1.0), 12, 3), "back up: nothing marked, nothing more counted");
    }

    #[test]
    fn each_frame_written_is_counted_by_what_became_of_it_and_marked_in_the_cycle_row() {
        let (mut bridge, flags, sink) = utnrs_bridge(true, 4);
        let tx_count = column(&bridge, "tx_count");
        let map = bridge.map().clone();
        let (mut sent, mut parked, mut refused) = (0, 0, 0);
        for tick in 1..=20_u64 {
            let panel_down = tick > 10;
            flags[1].store(panel_down, Ordering::Relaxed);
            bridge.step(false);
            let due = |bus: usize| {
                (map.messages.iter())
                    .filter(|m| m.bus == bus && m.direction == Direction::ToRig)
                    .filter(|m| tick.is_multiple_of(u64::from(m.period_ms.unwrap() / 10)))
                    .count() as u64
            };
            match panel_down {
                true => refused += due(1) + 1,
                false => sent += due(1),
            }
            parked += due(2);
            let row = sink.rows.try_recv().unwrap();
            assert_eq!(row[tx_count], (due(1) + due(2)) as f64, "every frame written, at tick {tick}");
            sink.free.send(row).unwrap();
            let counters = bridge.counters();
            let outcomes = (counters.tx_frames, counters.tx_parked, counters.bus_errors);
            assert_eq!(outcomes, (sent, parked, refused), "sent, parked and refused, at tick {tick}");
        }
        assert_eq!((sent, parked, refused), (10, 80, 20), "each outcome seen");
    }

    #[test]
    fn a_cycle_row_the_recorder_had_no_room_for_is_counted_in_the_next_row() {
        let (mut bridge, _, sink) = utnrs_bridge(false, 1);
        let dropped = column(&bridge, "records_dropped");
        bridge.step(false);
        let first = sink.rows.try_recv().unwrap();
        bridge.step(false);
        bridge.step(false);
        assert!(sink.rows.try_recv().is_err(), "no room: both rows dropped");
        sink.free.send(first).unwrap();
        bridge.step(false);
        assert_eq!(sink.rows.try_recv().unwrap()[dropped], 2.0);
    }

    #[test]
    fn a_frame_the_bus_tap_has_no_room_for_is_counted_as_a_dropped_record() {
        let (mut bridge, _, sink) = utnrs_bridge(false, 4);
        let (tap, taps) = std::sync::mpsc::sync_channel(1);
        bridge.set_tap(tap);
        bridge.step(false);
        let kept = taps.try_recv().unwrap();
        assert_eq!((kept.direction, kept.bus), (TapDirection::Rx, 1), "the frame heard comes first");
        assert_eq!(bridge.counters().records_dropped, 4, "the 4 motion frames written found no room");
        let row = sink.rows.try_recv().unwrap();
        assert_eq!(row[column(&bridge, "records_dropped")], 4.0);
    }

    /// The UTNRS cab's bridge with a command tap of `capacity`, the tap's receiving end, and
    /// the cycle rows (kept, so the recorder stays attached).
    fn bridge_with_command_tap(capacity: usize) -> (Bridge<Interface>, Receiver<(u64, Command)>, CycleSink) {
        let (mut bridge, _, sink) = utnrs_bridge(false, 4);
        let (tap, taps) = std::sync::mpsc::sync_channel(capacity);
        bridge.set_command_tap(tap);
        (bridge, taps, sink)
    }

    fn a_contact() -> Nearest {
        Nearest {
            contacts: 3,
            range_m: 1200.0,
            bearing_deg: 45.0,
            relative_bearing_deg: -30.0,
            depth_m: 150.0,
        }
    }

    #[test]
    fn each_command_applied_sets_what_the_instructor_asked_and_is_tapped_for_the_next_cycle() {
        let (mut bridge, taps, _sink) = bridge_with_command_tap(16);
        bridge.step(false);
        bridge.step(false);
        let turbulence = TurbulenceSettings { intensity_m_s: 0.2, time_scale_s: 30.0, seed: 7 };
        let commands = [
            Command::SetFailure { index: 3 },
            Command::SetFailure { index: 1 },
            Command::ClearFailure { index: 3 },
            Command::SetCurrent { speed_m_s: 0.5, towards_deg: 90.0 },
            Command::SetTurbulence { intensity_m_s: 0.2, time_scale_s: 30.0, seed: 7 },
            Command::Freeze,
            Command::SetNearestContact(a_contact()),
        ];
        commands.into_iter().for_each(|command| bridge.apply(command));
        let instructor = bridge.instructor();
        assert_eq!(instructor.failures, 0b10, "failure 1 set; 3 set, then cleared");
        assert_eq!(instructor.current, Some(Current::towards(0.5, 90.0)));
        assert_eq!((instructor.turbulence, instructor.mode), (Some(turbulence), Some(Mode::Freeze)));
        assert_eq!(bridge.nearest_contact(), Some(a_contact()));
        assert_eq!(bridge.counters().commands, 7);
        let tapped: Vec<(u64, Command)> = taps.try_iter().collect();
        assert_eq!(tapped, commands.map(|command| (3, command)), "each with the cycle it takes effect in");
        let clearing = [
            Command::ClearCurrent,
            Command::ClearTurbulence,
            Command::ConsoleMode,
            Command::ClearContacts,
            Command::ClearFailure { index: 1 },
        ];
        clearing.into_iter().for_each(|command| bridge.apply(command));
        assert_eq!(bridge.instructor(), Instructor::default(), "everything given back");
        assert_eq!((bridge.nearest_contact(), bridge.counters().commands), (None, 12));
    }

    /// Before the rig is ready the vehicle does not move, so a reposition is taken: the vehicle
    /// at its place and heading, level, moving ahead at its speed and nothing else, recorded
    /// for the next cycle. (Refused while the vehicle moves:
    /// `station::a_reposition_is_taken_in_freeze_and_refused_while_the_vehicle_moves`.)
    #[test]
    fn a_reposition_before_the_rig_is_ready_puts_the_vehicle_there_at_its_speed() {
        let (mut bridge, taps, _sink) = bridge_with_command_tap(16);
        bridge.step(false);
        assert_eq!(bridge.lifecycle(), Lifecycle::Starting);
        let there = Command::Reposition {
            north_m: 100.0,
            east_m: -50.0,
            depth_m: 30.0,
            heading_deg: 90.0,
            speed_m_s: 1.5,
        };
        bridge.apply(there);
        bridge.step(false);
        let state = bridge.vehicle().recorded_state();
        let expected = [100.0, -50.0, 30.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2];
        assert!(state.eta.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-9), "{:?}", state.eta);
        assert_eq!(state.nu.as_slice(), [1.5, 0.0, 0.0, 0.0, 0.0, 0.0], "ahead at 1.5 m/s, nothing else");
        assert_eq!(taps.try_iter().collect::<Vec<_>>(), [(2, there)]);
        let place = |depth_m: f64, speed_m_s: f64| Command::Reposition {
            north_m: 0.0,
            east_m: 0.0,
            depth_m,
            heading_deg: 0.0,
            speed_m_s,
        };
        bridge.apply(place(-1.0, 0.0));
        bridge.apply(place(10.0, 21.0));
        bridge.apply(place(10.0, f64::NAN));
        assert_eq!(bridge.counters().commands_refused, 3, "above the surface, too fast, not a number");
    }

    #[test]
    fn a_command_the_vehicle_cannot_take_is_refused_counted_and_not_tapped() {
        let (mut bridge, taps, _sink) = bridge_with_command_tap(16);
        bridge.apply(Command::SetFailure { index: 4 });
        bridge.apply(Command::SetCurrent { speed_m_s: 11.0, towards_deg: 0.0 });
        let counters = bridge.counters();
        assert_eq!((counters.commands, counters.commands_refused), (0, 2), "the UTNRS has 4 failures");
        assert_eq!(bridge.instructor(), Instructor::default());
        assert!(taps.try_recv().is_err(), "nothing tapped");
    }

    #[test]
    fn a_command_the_tap_has_no_room_for_is_applied_and_counted_as_a_dropped_record() {
        let (mut bridge, taps, _sink) = bridge_with_command_tap(1);
        [Command::Freeze, Command::Normal, Command::Zero].into_iter().for_each(|c| bridge.apply(c));
        let counters = bridge.counters();
        assert_eq!((counters.commands, counters.records_dropped), (3, 2));
        assert_eq!(bridge.instructor().mode, Some(Mode::Zero), "the last one applied");
        assert_eq!(taps.try_recv(), Ok((1, Command::Freeze)), "the first one kept");
    }

    #[test]
    fn the_command_box_is_drained_in_order_at_most_a_cycle_s_share_per_step_until_closed() {
        let (mut bridge, _, _sink) = utnrs_bridge(false, 4);
        let (commands, box_) = std::sync::mpsc::sync_channel(64);
        bridge.set_command_box(box_);
        let total = MAX_COMMANDS_PER_CYCLE + 4;
        for index in 0..total {
            let mode = if index + 1 == total { Command::Zero } else { Command::Freeze };
            commands.send(mode).unwrap();
        }
        bridge.step(false);
        assert_eq!(bridge.counters().commands, MAX_COMMANDS_PER_CYCLE as u64);
        assert_eq!(bridge.instructor().mode, Some(Mode::Freeze), "the last one not yet applied");
        bridge.step(false);
        assert_eq!(bridge.counters().commands, total as u64);
        assert_eq!(bridge.instructor().mode, Some(Mode::Zero));
        bridge.close_command_box();
        assert!(commands.send(Command::Normal).is_err(), "a closed box tells its senders");
    }

    #[test]
    fn closing_the_taps_and_the_recorder_ends_their_receivers() {
        let (mut bridge, _, sink) = utnrs_bridge(false, 4);
        let (tap, taps) = std::sync::mpsc::sync_channel(16);
        let (command_tap, command_taps) = std::sync::mpsc::sync_channel(16);
        bridge.set_tap(tap);
        bridge.set_command_tap(command_tap);
        bridge.close_tap();
        bridge.close_cycle_recorder();
        let ended = std::sync::mpsc::TryRecvError::Disconnected;
        assert_eq!(taps.try_recv().unwrap_err(), ended);
        assert_eq!(command_taps.try_recv().unwrap_err(), ended);
        assert_eq!(sink.rows.try_recv().unwrap_err(), ended);
    }

    #[test]
    fn the_readings_are_the_vehicle_s_quantities_of_the_last_cycle() {
        let (mut bridge, _, _sink) = utnrs_bridge(false, 4);
        for _ in 0..3 {
            bridge.step(false);
        }
        let mut read = vec![f64::NAN; bridge.vehicle().quantities().len()];
        bridge.vehicle().read(&mut read);
        assert!(read.len() > 1 && read.iter().any(|v| *v != 0.0), "a vehicle with readings");
        assert_eq!(bridge.readings(), read.as_slice());
        assert_eq!((bridge.tick(), bridge.rate_hz()), (3, 100.0));
    }

    #[test]
    fn the_transports_are_the_map_s_buses_in_its_order() {
        let (bridge, _, _sink) = utnrs_bridge(false, 4);
        let buses: Vec<usize> = bridge.transports().iter().map(|transport| transport.bus).collect();
        assert_eq!(buses, (0..bridge.map().buses.len()).collect::<Vec<_>>());
        assert_eq!(buses.len(), 3, "cab, panel and motion");
    }

    #[test]
    fn start_waits_for_every_message_from_the_cab_by_name_and_index() {
        let (mut bridge, _, _sink) = utnrs_bridge(false, 4);
        bridge.step(false);
        let map = bridge.map();
        let from_cab: Vec<usize> =
            (0..map.messages.len()).filter(|&m| map.messages[m].direction == Direction::FromRig).collect();
        assert!(from_cab.len() > 1, "the cab sends {from_cab:?}");
        assert_eq!(bridge.missing_messages().collect::<Vec<_>>(), from_cab);
        let names: Vec<&str> = from_cab.iter().map(|&m| map.messages[m].name.as_str()).collect();
        assert_eq!(bridge.missing_inputs().collect::<Vec<_>>(), names);
        assert_eq!(bridge.error_code(), error_code::IO_INCOMPLETE);
        assert_eq!(bridge.counters().inputs.unknown, 1, "the frame bus 1 heard, unknown to the map");
    }

    #[test]
    fn the_arming_blend_is_the_smootherstep_clamped_to_its_ends() {
        for t in [0.1_f64, 0.25, 0.5, 0.75, 0.9] {
            let by_hand = 6.0 * t.powi(5) - 15.0 * t.powi(4) + 10.0 * t.powi(3);
            assert!(
                (smootherstep(t) - by_hand).abs() < 1e-14,
                "at {t}: {} against {by_hand}",
                smootherstep(t)
            );
        }
        assert_eq!(smootherstep(0.5), 0.5);
        assert_eq!([smootherstep(-0.5), smootherstep(0.0)], [0.0, 0.0]);
        assert_eq!([smootherstep(1.0), smootherstep(1.5)], [1.0, 1.0]);
    }

    #[test]
    fn the_arming_blend_starts_and_ends_with_no_rate_and_no_acceleration() {
        let h = 1e-3;
        let rate = |t: f64| (smootherstep(t + h) - smootherstep(t - h)) / (2.0 * h);
        let acceleration =
            |t: f64| (smootherstep(t + h) - 2.0 * smootherstep(t) + smootherstep(t - h)) / (h * h);
        for end in [0.0, 1.0] {
            assert!(rate(end).abs() < 1e-5 && acceleration(end).abs() < 0.05, "at {end}");
        }
        assert!((rate(0.5) - 1.875).abs() < 1e-5, "the steepest rate is 15/8: {}", rate(0.5));
    }

    fn every_cause() -> [FaultCause; 7] {
        let device = DeviceFault { device: 1, problem: DeviceProblem::NoBootUp };
        [
            FaultCause::StaleInput(2),
            FaultCause::BusOff(1),
            FaultCause::BusDown(0),
            FaultCause::Overruns,
            FaultCause::MotionInput,
            FaultCause::Simulation,
            FaultCause::Device(device),
        ]
    }

    #[test]
    fn each_fault_sends_its_documented_error_code() {
        let codes = every_cause().map(FaultCause::code);
        assert_eq!(codes, [10, 11, 14, 12, 15, 16, 17]);
    }

    #[test]
    fn only_a_device_fault_lets_a_re_arm_restart_the_rig() {
        let blocking = every_cause().map(blocks_restart);
        assert_eq!(blocking, [true, true, true, true, true, true, false]);
    }

    #[test]
    fn each_lifecycle_records_its_documented_number() {
        let fault = Lifecycle::Fault(FaultCause::Overruns);
        let lifecycles = [Lifecycle::Starting, Lifecycle::Ready, Lifecycle::Armed, fault, Lifecycle::Parking];
        assert_eq!(lifecycles.map(Lifecycle::code), [0, 1, 2, 3, 4]);
    }
}
