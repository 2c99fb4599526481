//! The bridge's CANopen master, sans-I/O and allocation-free after it is built: it attaches to
//! the cycle through [`DeviceLayer`] and runs, from the cycle's ticks alone:
//!
//! - START, per node: NMT reset communication, its boot-up awaited (the reset repeated every
//!   `boot_timeout_ms`), every configuration write made by expedited SDO and read back (an abort,
//!   a timeout or a value that reads back different refuses START, naming node, object and
//!   code, and the node is tried again after `boot_timeout_ms`), NMT start, its heartbeat in
//!   OPERATIONAL awaited.
//! - Running: a SYNC on every bus with nodes every `sync_every_cycles` (before the channel map's
//!   frames, so a cycle's RPDOs follow its SYNC); the heartbeat consumer (silence for its
//!   timeout, or any state but OPERATIONAL, faults the bridge naming the node; so does a boot-up,
//!   a node that rebooted, which a re-arm configures again); the EMCY consumer (a code of a
//!   class the profile marks critical faults the bridge).
//! - CiA 402 drives ([`crate::canopen::cia402`]): enabled only while the bridge is armed or its outputs
//!   are still ramping out; quick-stopped on any fault, then, once halted, enabled again to
//!   follow the park ramp; a drive's own fault or following error faults the bridge. A drive
//!   enabled where it stands rejoins the cueing's target within its rejoin velocity and
//!   acceleration, so its target never jumps. A shutdown ramps out, disables operation, then
//!   stops every node by NMT.

use crate::canopen::cia402::{Goal, PowerState, next_controlword, status};
use crate::canopen::config::{CanopenConfig, ConfigWrite, DriveConfig};
use crate::canopen::sdo::{self, AbortCode, ExpeditedAnswer};
use crate::canopen::{NmtCommand, NmtState, Service};
use crate::cueing::{AxisLimits, AxisMotion, move_towards};
use crate::cycle::Lifecycle;
use crate::cycle::devices::{DeviceFault, DeviceLayer, DeviceMask, DeviceProblem, DeviceStatus, RigState};
use crate::frame::{CanId, Frame};
use crate::profile::ChannelMap;

/// The SYNC object's identifier.
const SYNC_ID: u16 = 0x080;

/// The master over a channel map's CANopen nodes.
#[derive(Debug)]
pub struct Master {
    config: CanopenConfig,
    nodes: Vec<NodeTrack>,
    sync_buses: Vec<usize>,
    outbox: Vec<(usize, Frame)>,
    ticks: Ticks,
    tick: u64,
    started: bool,
    stopped: bool,
}

/// The configuration's times in cycles.
#[derive(Clone, Copy, Debug)]
struct Ticks {
    boot: u64,
    sdo: u64,
    state: u64,
}

/// Where a node stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Reset communication sent; its boot-up awaited.
    Resetting,
    /// Configuration step `step` (two per write: the write, then its read-back).
    Configuring { step: usize },
    /// NMT start sent; its heartbeat in OPERATIONAL awaited.
    Starting,
    /// Configured and running.
    Operational,
    /// START refused: it is tried again after the boot timeout.
    Refused(DeviceProblem),
    /// Failed while running: a restart (the rig starting again) configures it again.
    Failed(DeviceProblem),
    /// Stopped by the shutdown.
    Stopped,
}

/// One node's protocol state.
#[derive(Clone, Debug)]
struct NodeTrack {
    phase: Phase,
    since: u64,
    heard: u64,
    /// Its heartbeat timeout, in cycles.
    silent_ticks: u64,
    pending: Option<u64>,
    drive: Option<DriveTrack>,
}

/// A drive's CiA 402 state as the master sees it.
#[derive(Clone, Copy, Debug)]
struct DriveTrack {
    config: DriveConfig,
    tpdo_id: CanId,
    statusword: Option<u16>,
    actual: i32,
    controlword: u16,
    goal: Goal,
    progress: u64,
    quick_stopped: bool,
    rejoin: Option<AxisMotion>,
    last_target: Option<i32>,
    last_rpdo: Option<Frame>,
    last_state: Option<PowerState>,
    period_s: f64,
}

impl Master {
    /// The master of `config` for `map`'s bridge at cycles of `dt_s`.
    pub fn new(config: CanopenConfig, map: &ChannelMap, dt_s: f64) -> Master {
        let ticks = Ticks {
            boot: ticks_of(config.boot_timeout_ms, dt_s),
            sdo: ticks_of(config.sdo_timeout_ms, dt_s),
            state: ticks_of(config.state_timeout_ms, dt_s),
        };
        let period_s = |message: usize| {
            map.messages[message].period_ms.map_or(dt_s, |ms| (f64::from(ms) / 1000.0).max(dt_s))
        };
        let nodes = config
            .nodes
            .iter()
            .map(|node| NodeTrack {
                phase: Phase::Resetting,
                since: 0,
                heard: 0,
                silent_ticks: ticks_of(node.heartbeat_timeout_ms, dt_s),
                pending: None,
                drive: node.drive.map(|config| {
                    let tpdo_id = map.messages[config.tpdo_message].id;
                    DriveTrack::new(config, period_s(config.rpdo_message), tpdo_id)
                }),
            })
            .collect();
        let mut sync_buses: Vec<usize> = config.nodes.iter().map(|n| n.bus).collect();
        sync_buses.sort_unstable();
        sync_buses.dedup();
        let outbox = Vec::with_capacity(4 * config.nodes.len() + 4);
        Master { config, nodes, sync_buses, outbox, ticks, tick: 0, started: false, stopped: false }
    }

    /// Queues `frame` for this cycle's send, within the outbox sized at start.
    fn push(&mut self, bus: usize, frame: Frame) {
        if self.outbox.len() < self.outbox.capacity() {
            self.outbox.push((bus, frame));
        }
    }

    /// Queues an SDO request to `node` (on 0x600 + its id).
    fn sdo_request(&mut self, node: usize, request: &[u8; 8]) {
        let config = &self.config.nodes[node];
        let id = CanId::Standard(sdo::REQUEST_BASE + u16::from(config.id.get()));
        let frame = Frame::classic(id, request).expect("an 8-byte classic frame");
        self.push(config.bus, frame);
    }

    fn nmt(&mut self, node: usize, command: NmtCommand) {
        let config = &self.config.nodes[node];
        self.push(config.bus, command.frame(Some(config.id)));
    }

    fn enter(&mut self, node: usize, phase: Phase) {
        let track = &mut self.nodes[node];
        track.phase = phase;
        track.since = self.tick;
        track.pending = None;
        match phase {
            Phase::Resetting => self.nmt(node, NmtCommand::ResetCommunication),
            Phase::Starting => self.nmt(node, NmtCommand::Start),
            Phase::Operational => {
                if let Some(drive) = &mut self.nodes[node].drive {
                    drive.progress = self.tick;
                }
            }
            _ => {}
        }
    }

    /// The write behind configuration step `step` of `node`, and whether the step reads it back.
    fn step_write(&self, node: usize, step: usize) -> Option<(ConfigWrite, bool)> {
        let write = *self.config.nodes[node].writes.get(step / 2)?;
        Some((write, step % 2 == 1))
    }

    fn advance_configuration(&mut self, node: usize, step: usize) {
        let mut step = step;
        while let Some((write, reading)) = self.step_write(node, step) {
            if reading && write.compare_mask == 0 {
                step += 1;
                continue;
            }
            self.nodes[node].phase = Phase::Configuring { step };
            self.nodes[node].pending = Some(self.tick);
            let request = if reading {
                sdo::upload_request(write.address)
            } else {
                let (bytes, len) = write.bytes();
                sdo::expedited_download(write.address, bytes, len)
            };
            self.sdo_request(node, &request);
            return;
        }
        self.enter(node, Phase::Starting);
    }

    fn on_sdo_answer(&mut self, node: usize, payload: &[u8]) {
        let Phase::Configuring { step } = self.nodes[node].phase else { return };
        if self.nodes[node].pending.is_none() {
            return;
        }
        let Some((write, reading)) = self.step_write(node, step) else { return };
        let address = write.address;
        let refused = |abort: AbortCode| DeviceProblem::Refused {
            index: address.index,
            sub: address.subindex,
            abort: abort.0,
        };
        let problem = match (sdo::expedited_answer(address, payload), reading) {
            (ExpeditedAnswer::Downloaded, false) => None,
            (ExpeditedAnswer::Uploaded { value, len }, true) => {
                let read = if len == usize::from(write.len) { value } else { u32::MAX };
                (read & write.compare_mask != write.value & write.compare_mask).then_some(
                    DeviceProblem::Mismatch {
                        index: address.index,
                        sub: address.subindex,
                        wrote: write.value,
                        read,
                    },
                )
            }
            (ExpeditedAnswer::Aborted(code), _) => Some(refused(code)),
            (ExpeditedAnswer::Unexpected(code), _) => {
                self.abort_transfer(node, write, code);
                Some(refused(code))
            }
            (ExpeditedAnswer::Downloaded, true) | (ExpeditedAnswer::Uploaded { .. }, false) => {
                self.abort_transfer(node, write, AbortCode::BAD_COMMAND);
                Some(refused(AbortCode::BAD_COMMAND))
            }
        };
        match problem {
            Some(problem) => self.enter(node, Phase::Refused(problem)),
            None => self.advance_configuration(node, step + 1),
        }
    }

    fn abort_transfer(&mut self, node: usize, write: ConfigWrite, code: AbortCode) {
        self.sdo_request(node, &sdo::abort(write.address, code));
    }

    fn on_heartbeat(&mut self, node: usize, byte: u8) {
        let track = &mut self.nodes[node];
        track.heard = self.tick;
        let state = NmtState::of_heartbeat(byte);
        match (track.phase, state) {
            (Phase::Resetting, Some(NmtState::BootUp)) => {
                track.since = self.tick;
                self.advance_configuration(node, 0);
            }
            (Phase::Starting, Some(NmtState::Operational)) => self.enter(node, Phase::Operational),
            (Phase::Operational, Some(NmtState::Operational)) => {}
            (Phase::Operational, _) => {
                self.enter(node, Phase::Failed(DeviceProblem::LeftOperational { state: byte }))
            }
            (Phase::Configuring { .. } | Phase::Starting, Some(NmtState::BootUp)) => {
                self.advance_configuration(node, 0)
            }
            _ => {}
        }
    }

    fn on_emergency(&mut self, node: usize, data: &[u8]) {
        let Some(emergency) = crate::canopen::Emergency::decode(data) else { return };
        if self.nodes[node].phase == Phase::Operational
            && emergency.code != 0
            && self.config.is_critical(emergency.code)
        {
            self.enter(node, Phase::Failed(DeviceProblem::Emergency { code: emergency.code }));
        }
    }

    fn node_at(&self, bus: usize, id: u8) -> Option<usize> {
        self.config.nodes.iter().position(|n| n.bus == bus && n.id.get() == id)
    }

    fn on_tpdo(&mut self, bus: usize, frame: &Frame) {
        for (track, config) in self.nodes.iter_mut().zip(&self.config.nodes) {
            if let Some(drive) = &mut track.drive
                && config.bus == bus
                && drive.tpdo_id == frame.id()
            {
                drive.read_tpdo(frame.data());
            }
        }
    }

    /// Advances every node's timers and drive one cycle.
    fn advance(&mut self, rig: RigState) {
        for node in 0..self.nodes.len() {
            let (phase, since, pending) = {
                let track = &self.nodes[node];
                (track.phase, track.since, track.pending)
            };
            let age = self.tick.saturating_sub(since);
            match phase {
                Phase::Resetting | Phase::Starting if age >= self.ticks.boot => {
                    self.enter(node, Phase::Resetting)
                }
                Phase::Refused(_) if age >= self.ticks.boot => self.enter(node, Phase::Resetting),
                Phase::Configuring { .. }
                    if pending.is_some_and(|sent| self.tick - sent >= self.ticks.sdo) =>
                {
                    self.time_out_sdo(node)
                }
                Phase::Failed(problem) if restarts(problem, rig.lifecycle) => {
                    self.enter(node, Phase::Resetting)
                }
                Phase::Operational => self.watch_running(node, rig),
                _ => {}
            }
        }
    }

    fn time_out_sdo(&mut self, node: usize) {
        let Phase::Configuring { step } = self.nodes[node].phase else { return };
        let Some((write, _)) = self.step_write(node, step) else { return };
        self.abort_transfer(node, write, AbortCode::TIMED_OUT);
        let address = write.address;
        let problem = DeviceProblem::Refused {
            index: address.index,
            sub: address.subindex,
            abort: AbortCode::TIMED_OUT.0,
        };
        self.enter(node, Phase::Refused(problem));
    }

    fn watch_running(&mut self, node: usize, rig: RigState) {
        let track = &self.nodes[node];
        if self.tick.saturating_sub(track.heard) > track.silent_ticks {
            self.enter(node, Phase::Failed(DeviceProblem::Silent));
            return;
        }
        let Some(drive) = &self.nodes[node].drive else { return };
        if let Some(problem) = drive.check(rig, self.tick, self.ticks.state) {
            self.enter(node, Phase::Failed(problem));
        }
    }

    fn shut_down(&mut self, rig: RigState) {
        if self.stopped || rig.lifecycle != Lifecycle::Parking || !rig.at_rest {
            return;
        }
        let enabled = self.nodes.iter().any(|n| {
            n.drive.is_some_and(|d| {
                d.statusword.is_some_and(|s| PowerState::of(s) == PowerState::OperationEnabled)
            }) && n.phase == Phase::Operational
        });
        if enabled {
            return;
        }
        for node in 0..self.nodes.len() {
            if !matches!(self.nodes[node].phase, Phase::Stopped) {
                self.nmt(node, NmtCommand::Stop);
                self.nodes[node].phase = Phase::Stopped;
            }
        }
        self.stopped = true;
    }

    fn status(&self) -> DeviceStatus {
        if self.stopped {
            return DeviceStatus::Stopped;
        }
        let fault = |device: usize, problem| DeviceFault { device: device as u16, problem };
        if let Some((device, problem)) = self.nodes.iter().enumerate().find_map(|(i, n)| match n.phase {
            Phase::Failed(problem) => Some((i, problem)),
            _ => None,
        }) {
            return DeviceStatus::Fault(fault(device, problem));
        }
        if let Some((device, problem)) = self.nodes.iter().enumerate().find_map(|(i, n)| match n.phase {
            Phase::Refused(problem) => Some((i, problem)),
            _ => None,
        }) {
            return DeviceStatus::Refused(fault(device, problem));
        }
        if self.missing() == 0 { DeviceStatus::Ready } else { DeviceStatus::Starting }
    }
}

/// `ms` in cycles of `dt_s`, rounded up, at least one.
fn ticks_of(ms: u32, dt_s: f64) -> u64 {
    ((f64::from(ms) / 1000.0 / dt_s).ceil() as u64).max(1)
}

/// The SYNC object's frame (no counter).
fn sync_frame() -> Frame {
    Frame::classic(CanId::Standard(SYNC_ID), &[]).expect("an empty frame")
}

/// Is a node failed with `problem` brought up again now? Whatever failed, when the rig starts
/// again; a node that went silent or rebooted already once the rig has taken the fault (the
/// console's own arm switch may be on it). A drive's own fault waits for the restart, which
/// resets it.
fn restarts(problem: DeviceProblem, lifecycle: Lifecycle) -> bool {
    match lifecycle {
        Lifecycle::Starting => true,
        Lifecycle::Fault(_) => {
            matches!(problem, DeviceProblem::Silent | DeviceProblem::LeftOperational { .. })
        }
        _ => false,
    }
}

impl DriveTrack {
    fn new(config: DriveConfig, period_s: f64, tpdo_id: CanId) -> DriveTrack {
        DriveTrack {
            config,
            tpdo_id,
            statusword: None,
            actual: 0,
            controlword: crate::canopen::cia402::command::DISABLE_VOLTAGE,
            goal: Goal::Disabled,
            progress: 0,
            quick_stopped: false,
            rejoin: None,
            last_target: None,
            last_rpdo: None,
            last_state: None,
            period_s,
        }
    }

    fn read_tpdo(&mut self, data: &[u8]) {
        let word = |at: usize| data.get(at..at + 2).map(|b| u16::from_le_bytes([b[0], b[1]]));
        let long = |at: usize| data.get(at..at + 4).map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        if let (Some(statusword), Some(actual)) =
            (word(self.config.statusword_byte), long(self.config.actual_byte))
        {
            let was_enabled = self.enabled();
            self.statusword = Some(statusword);
            self.actual = actual;
            if self.enabled() && !was_enabled {
                self.rejoin = Some(AxisMotion { position: f64::from(actual), velocity: 0.0 });
            }
        }
    }

    /// Heard, and not in a fault.
    fn ready(&self) -> bool {
        self.statusword.is_some_and(|s| !PowerState::of(s).is_fault())
    }

    fn enabled(&self) -> bool {
        self.statusword.is_some_and(|s| PowerState::of(s) == PowerState::OperationEnabled)
    }

    /// Where the bridge wants this drive now.
    fn goal(&mut self, rig: RigState) -> Goal {
        let enabled = self.enabled();
        match rig.lifecycle {
            Lifecycle::Armed => Goal::Enabled,
            Lifecycle::Fault(_) if !self.quick_stopped => {
                self.quick_stopped = !enabled;
                if enabled { Goal::QuickStop } else { Goal::Disabled }
            }
            Lifecycle::Fault(_) if !rig.at_rest => Goal::Enabled,
            _ if enabled && !rig.at_rest => Goal::Enabled,
            _ => Goal::Disabled,
        }
    }

    /// A problem of the drive's own, if it reports one: a fault (but while the rig starts
    /// again, when it is reset), a following error, no step towards its commanded state in
    /// `state_ticks`.
    fn check(&self, rig: RigState, tick: u64, state_ticks: u64) -> Option<DeviceProblem> {
        let statusword = self.statusword?;
        let state = PowerState::of(statusword);
        if state.is_fault() && rig.lifecycle != Lifecycle::Starting {
            return Some(DeviceProblem::DriveFault { statusword });
        }
        if state == PowerState::OperationEnabled && statusword & status::FOLLOWING_ERROR != 0 {
            return Some(DeviceProblem::FollowingError { statusword });
        }
        let stuck = tick.saturating_sub(self.progress) > state_ticks
            && !self.goal.reached(state)
            && state != PowerState::QuickStopActive;
        stuck.then_some(DeviceProblem::DriveStuck { statusword })
    }

    /// The controlword of this cycle, for the rig as this cycle leaves it.
    fn command(&mut self, rig: RigState, tick: u64) {
        let Some(statusword) = self.statusword else { return self.hold() };
        let state = PowerState::of(statusword);
        if !matches!(rig.lifecycle, Lifecycle::Fault(_)) {
            self.quick_stopped = false;
        }
        let goal = self.goal(rig);
        if goal == Goal::QuickStop && state != PowerState::OperationEnabled {
            self.quick_stopped = true;
        }
        if goal != self.goal || goal.reached(state) || self.last_state != Some(state) {
            self.goal = goal;
            self.progress = tick;
        }
        self.last_state = Some(state);
        let resetting = rig.lifecycle == Lifecycle::Starting;
        self.controlword = next_controlword(statusword, goal, self.controlword, resetting);
    }

    /// A drive whose node is not running as it should (silent, rebooted, being brought up), or
    /// whose statusword is not heard yet: quick-stopped if it may be moving (whatever it was
    /// doing, it stops under its own deceleration), else kept from switching on.
    fn hold(&mut self) {
        use crate::canopen::cia402::command::{DISABLE_VOLTAGE, QUICK_STOP};
        let moving = self.statusword.is_none_or(|s| {
            matches!(PowerState::of(s), PowerState::OperationEnabled | PowerState::QuickStopActive)
        });
        self.controlword = if moving { QUICK_STOP } else { DISABLE_VOLTAGE };
        self.rejoin = Some(AxisMotion { position: f64::from(self.actual), velocity: 0.0 });
    }

    /// Writes the controlword and, while the drive follows, its target into its RPDO.
    fn complete(&mut self, frame: &mut Frame) {
        let data = frame.padded_mut();
        let (cw, at) = (self.config.controlword_byte, self.config.target_byte);
        data[cw..cw + 2].copy_from_slice(&self.controlword.to_le_bytes());
        let wanted = i32::from_le_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]]);
        let target = match self.statusword {
            None => wanted,
            Some(_) if self.enabled() => self.rejoined(wanted),
            Some(_) => self.actual,
        };
        self.last_target = Some(wanted);
        data[at..at + 4].copy_from_slice(&target.to_le_bytes());
    }

    /// Its last RPDO once more with a quick stop, if it may still be moving.
    fn stop_where_it_is(&mut self) -> Option<Frame> {
        let moving = self.statusword.is_some_and(|s| {
            matches!(PowerState::of(s), PowerState::OperationEnabled | PowerState::QuickStopActive)
        });
        let mut frame = self.last_rpdo.filter(|_| moving)?;
        let cw = self.config.controlword_byte;
        frame.padded_mut()[cw..cw + 2]
            .copy_from_slice(&crate::canopen::cia402::command::QUICK_STOP.to_le_bytes());
        Some(frame)
    }

    /// The target to send while the bridge wants `wanted`: `wanted` itself once the drive has
    /// rejoined it, else one step of the rejoin from where the drive was enabled.
    fn rejoined(&mut self, wanted: i32) -> i32 {
        let Some(mut motion) = self.rejoin else { return wanted };
        let limits = AxisLimits {
            low: f64::from(i32::MIN),
            high: f64::from(i32::MAX),
            neutral: 0.0,
            velocity: self.config.rejoin_velocity_counts_per_s,
            acceleration: self.config.rejoin_acceleration_counts_per_s2,
            jerk: f64::INFINITY,
        };
        let dt = self.period_s;
        let goal = f64::from(wanted);
        let goal_velocity = self.last_target.map_or(0.0, |last| (goal - f64::from(last)) / dt);
        move_towards(&mut motion, &limits, goal, dt);
        let caught = (motion.position - goal).abs() < 1.0
            && (motion.velocity - goal_velocity).abs() <= limits.acceleration * dt;
        self.rejoin = (!caught).then_some(motion);
        if caught { wanted } else { motion.position.round() as i32 }
    }
}

impl DeviceLayer for Master {
    fn hear(&mut self, bus: usize, frame: &Frame, tick: u64) {
        self.tick = tick;
        let Some(service) = Service::of(frame.id()) else {
            return;
        };
        let data = frame.data();
        match service {
            Service::Heartbeat(id) => {
                if let (Some(node), [byte]) = (self.node_at(bus, id.get()), data) {
                    self.on_heartbeat(node, *byte);
                }
            }
            Service::Emcy(id) => {
                if let Some(node) = self.node_at(bus, id.get()) {
                    self.on_emergency(node, data);
                }
            }
            Service::SdoResponse(id) => {
                if let Some(node) = self.node_at(bus, id.get()) {
                    self.on_sdo_answer(node, data);
                }
            }
            Service::Tpdo(..) => self.on_tpdo(bus, frame),
            _ => {}
        }
    }

    fn update(&mut self, rig: RigState) -> DeviceStatus {
        self.tick = rig.tick;
        if !std::mem::replace(&mut self.started, true) {
            for node in 0..self.nodes.len() {
                self.enter(node, Phase::Resetting);
            }
        }
        self.advance(rig);
        self.shut_down(rig);
        self.status()
    }

    fn send(&mut self, rig: RigState, send: &mut dyn FnMut(usize, &Frame)) {
        for track in &mut self.nodes {
            let Some(drive) = &mut track.drive else { continue };
            match track.phase {
                Phase::Operational => drive.command(rig, rig.tick),
                _ => drive.hold(),
            }
        }
        let every = u64::from(self.config.sync_every_cycles);
        if every > 0 && self.tick.is_multiple_of(every) && !self.stopped {
            for bus in &self.sync_buses {
                send(*bus, &sync_frame());
            }
        }
        for (bus, frame) in self.outbox.drain(..) {
            send(bus, &frame);
        }
    }

    fn complete(&mut self, message: usize, frame: &mut Frame) {
        for track in &mut self.nodes {
            if let Some(drive) = &mut track.drive
                && drive.config.rpdo_message == message
            {
                drive.complete(frame);
                drive.last_rpdo = Some(*frame);
            }
        }
    }

    fn finish(&mut self, send: &mut dyn FnMut(usize, &Frame)) {
        if self.stopped {
            return;
        }
        for (track, config) in self.nodes.iter_mut().zip(&self.config.nodes) {
            if let Some(frame) = track.drive.as_mut().and_then(DriveTrack::stop_where_it_is) {
                send(config.bus, &frame);
            }
        }
        if self.config.sync_every_cycles > 0 {
            for bus in &self.sync_buses {
                send(*bus, &sync_frame());
            }
        }
        for config in &self.config.nodes {
            send(config.bus, &NmtCommand::Stop.frame(Some(config.id)));
        }
        for track in &mut self.nodes {
            track.phase = Phase::Stopped;
        }
        self.stopped = true;
    }

    fn device_names(&self) -> Vec<String> {
        self.config.nodes.iter().map(|n| format!("{} (node {})", n.name, n.id)).collect()
    }

    fn missing(&self) -> DeviceMask {
        self.nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| n.phase != Phase::Operational || n.drive.is_some_and(|d| !d.ready()))
            .fold(0, |mask, (i, _)| mask | 1u64.checked_shl(i as u32).unwrap_or(0))
    }
}

/// A device fault in a technician's words: the node named, an abort code with its CiA 301
/// meaning, an emergency with its class.
pub fn explain(fault: &DeviceFault, names: &[String]) -> String {
    let name = names.get(usize::from(fault.device)).map_or("a CANopen node", String::as_str);
    let detail = match fault.problem {
        DeviceProblem::Refused { abort, .. } => {
            AbortCode(abort).meaning().map_or_else(String::new, |meaning| format!(": {meaning}"))
        }
        DeviceProblem::Emergency { code } => format!(" ({})", crate::canopen::error_class(code)),
        _ => String::new(),
    };
    format!("{name} {}{detail}", fault.problem)
}

#[cfg(test)]
mod tests;
