//! The rig's devices played from its profile, opposite a bridge in another process or on
//! another machine (`hilbridge emulate`), sans-I/O: the caller ticks [`Emulation`] with the
//! milliseconds gone by, hands it every frame it hears, and puts on each bus what it sends.
//!
//! - **the cab (DAQ)**: every from_rig message that is neither a CANopen node's nor the motion
//!   base's, at its period, each input at the engineering value the console holds (its resting
//!   value until a [`script`] step sets it), encoded through the profile's calibration;
//! - **the panel**: every to_rig dial, lamp and axis decoded to its engineering value;
//! - **the motion base** ([`motion_base`]): its axes following the bridge's setpoints, its
//!   ready, fault, emergency-stop and actual-position words in their from_rig messages;
//! - **every `[[canopen_node]]`** ([`crate::canopen::device`]): an I/O module's TPDOs carrying
//!   the console's inputs as the channel map lays them out, a drive following its targets;
//! - **faults on command** ([`script::Fault`]): a device silent, sending garbage, rebooting,
//!   raising an emergency; a drive or the base faulted, lagging, stalled, without power; an
//!   emergency stop; a bus flooded at a given rate.
//!
//! Nothing is allocated per period: messages encode on the stack, the steps were resolved to
//! channel and device indices when the script was read.

pub mod motion_base;
pub mod script;

use crate::canopen::device::dictionary::PDO_INVALID;
use crate::canopen::device::drive::emcy;
use crate::canopen::device::{EmulatedNode, NodeOptions};
use crate::frame::{CanId, Frame};
use crate::profile::{Channel, ChannelMap, Direction};
use motion_base::MotionBase;
use script::{Action, Device, Fault, Step};

/// The devices to play.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Devices {
    /// The cab's DAQ.
    pub cab: bool,
    /// The instrument panel.
    pub panel: bool,
    /// The motion base's controller.
    pub motion: bool,
    /// The CANopen nodes.
    pub canopen: bool,
}

impl Devices {
    /// Every device.
    pub const ALL: Devices = Devices { cab: true, panel: true, motion: true, canopen: true };
}

/// How the emulation runs beyond what the profile says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmulationOptions {
    /// The DAQ's period for every from_rig message, ms (`None`: a quarter of each message's
    /// timeout).
    pub daq_period_ms: Option<u32>,
    /// The CANopen nodes'.
    pub node: NodeOptions,
}

impl Default for EmulationOptions {
    fn default() -> EmulationOptions {
        EmulationOptions {
            daq_period_ms: None,
            node: NodeOptions { boot_delay_ms: 50, ..NodeOptions::default() },
        }
    }
}

/// Who sends a from_rig message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Owner {
    Cab,
    Motion,
}

/// A from_rig message the emulation sends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Sender {
    message: usize,
    owner: Owner,
    period_ms: u32,
    due_ms: u64,
}

/// A device's faults that the emulation itself holds (a node's are its own).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Held {
    silent: bool,
    garbage: bool,
    /// Down (rebooting) until this time, ms.
    down_until_ms: u64,
}

/// A bus flooded.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Flood {
    per_s: f64,
    owed: f64,
}

/// The most flood frames one period sends (a burst is capped, never a period's work unbounded).
const MAX_FLOOD_PER_TICK: u32 = 64;
/// The flood's identifier: the highest priority that is no CANopen service's.
const FLOOD_ID: u16 = 0x001;
/// How long a rebooting DAQ or motion controller stays down, ms.
const REBOOT_MS: u64 = 500;

/// What the panel shows: the last value of each dial, lamp and axis setpoint, `None` before
/// its first frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PanelReadings {
    /// By output index.
    pub outputs: Vec<Option<f64>>,
    /// By lamp index.
    pub lamps: Vec<Option<f64>>,
    /// By axis index.
    pub axes: Vec<Option<f64>>,
}

/// The devices of one profile.
#[derive(Debug)]
pub struct Emulation {
    map: ChannelMap,
    devices: Devices,
    analogs: Vec<f64>,
    discretes: Vec<f64>,
    panel: PanelReadings,
    motion: Option<MotionBase>,
    nodes: Vec<EmulatedNode>,
    node_buses: Vec<usize>,
    senders: Vec<Sender>,
    cab: Held,
    base: Held,
    floods: Vec<Flood>,
    steps: Vec<Step>,
    next_step: usize,
    time_ms: u64,
}

impl Emulation {
    /// The `devices` of `map`, each powered on, playing `steps`.
    pub fn new(map: &ChannelMap, devices: Devices, steps: Vec<Step>, options: EmulationOptions) -> Emulation {
        let motion = MotionBase::of(map).filter(|_| devices.motion);
        let nodes_config = map.canopen.as_ref().map_or(&[][..], |c| c.nodes.as_slice());
        let mut nodes = Vec::new();
        let mut node_buses = Vec::new();
        if devices.canopen {
            for config in nodes_config {
                let mut node = EmulatedNode::new(config, options.node);
                node.power_on();
                nodes.push(node);
                node_buses.push(config.bus);
            }
        }
        let tpdo_ids = pdo_ids(nodes_config, 0x1800..=0x19FF);
        let senders = senders(map, &tpdo_ids, motion.as_ref(), devices, options.daq_period_ms);
        Emulation {
            analogs: (0..map.analogs.len()).map(|i| map.resting_value(Channel::Analog(i))).collect(),
            discretes: vec![0.0; map.discretes.len()],
            panel: PanelReadings {
                outputs: vec![None; map.outputs.len()],
                lamps: vec![None; map.lamps.len()],
                axes: vec![None; map.axes.len()],
            },
            map: map.clone(),
            devices,
            motion,
            nodes,
            node_buses,
            senders,
            cab: Held::default(),
            base: Held::default(),
            floods: vec![Flood::default(); map.buses.len()],
            steps,
            next_step: 0,
            time_ms: 0,
        }
    }

    /// The profile.
    pub fn map(&self) -> &ChannelMap {
        &self.map
    }

    /// The time since the start, ms.
    pub fn time_ms(&self) -> u64 {
        self.time_ms
    }

    /// What the panel shows.
    pub fn panel(&self) -> &PanelReadings {
        &self.panel
    }

    /// The emulated motion base, when the profile has one and it is played.
    pub fn motion_base(&self) -> Option<&MotionBase> {
        self.motion.as_ref()
    }

    /// The longest period of a from_rig message the emulation sends, ms (0 when it sends none):
    /// a change of the console has gone out in every message that carries it once this has
    /// passed.
    pub fn longest_period_ms(&self) -> u32 {
        self.senders.iter().map(|s| s.period_ms).max().unwrap_or(0)
    }

    /// Whether an emulated device sends or reads on `bus`.
    pub fn uses_bus(&self, bus: usize) -> bool {
        let reads = |m: &crate::profile::Message| {
            m.bus == bus
                && m.direction == Direction::ToRig
                && self.map.signals[m.signals.clone()].iter().filter_map(|s| s.channel).any(|c| match c {
                    Channel::Axis(_) => self.motion.is_some(),
                    Channel::Output(_) | Channel::Lamp(_) => self.devices.panel,
                    _ => false,
                })
        };
        self.senders.iter().any(|s| self.map.messages[s.message].bus == bus)
            || self.node_buses.contains(&bus)
            || self.map.messages.iter().any(reads)
    }

    /// The emulated CANopen nodes, in profile order.
    pub fn nodes(&self) -> &[EmulatedNode] {
        &self.nodes
    }

    /// The engineering value the console holds on an input channel.
    pub fn console(&self, channel: Channel) -> f64 {
        match channel {
            Channel::Analog(i) => self.analogs[i],
            Channel::Discrete(i) => self.discretes[i],
            other => self.map.resting_value(other),
        }
    }

    /// Sets the console's control on an input channel (a step, a key, a test).
    pub fn set(&mut self, channel: Channel, value: f64) {
        match channel {
            Channel::Analog(i) => self.analogs[i] = value,
            Channel::Discrete(i) => self.discretes[i] = value,
            _ => {}
        }
    }

    /// A frame heard on `bus`: a to_rig dial, lamp or setpoint for the panel and the motion
    /// base; anything for the nodes on that bus.
    pub fn hear(&mut self, bus: usize, frame: &Frame, send: &mut dyn FnMut(usize, &Frame)) {
        self.read_to_rig(bus, frame);
        for (node, node_bus) in self.nodes.iter_mut().zip(&self.node_buses) {
            if *node_bus == bus {
                node.hear(frame, &mut |f| send(bus, &f));
            }
        }
    }

    fn read_to_rig(&mut self, bus: usize, frame: &Frame) {
        let Some(message) = self.map.message_on(bus, frame.id()) else { return };
        if self.map.messages[message].direction != Direction::ToRig {
            return;
        }
        for signal in &self.map.signals[self.map.messages[message].signals.clone()] {
            let Some(channel) = signal.channel else { continue };
            let value = self.map.engineering_value(channel, signal.codec.decode(frame.padded()));
            match channel {
                Channel::Output(i) if self.devices.panel => self.panel.outputs[i] = Some(value),
                Channel::Lamp(i) if self.devices.panel => self.panel.lamps[i] = Some(value),
                Channel::Axis(i) => {
                    self.panel.axes[i] = Some(value);
                    if let Some(base) = &mut self.motion {
                        base.command(i, value);
                    }
                }
                _ => {}
            }
        }
    }

    /// One period of `elapsed_ms`: the script's steps now due, every from_rig message due,
    /// the motion base's axes, the nodes, the floods.
    pub fn tick(&mut self, elapsed_ms: u32, send: &mut dyn FnMut(usize, &Frame)) {
        self.time_ms += u64::from(elapsed_ms);
        while let Some(step) = self.steps.get(self.next_step).copied().filter(|s| s.at_ms <= self.time_ms) {
            self.next_step += 1;
            self.apply(step.action, send);
        }
        if let Some(base) = &mut self.motion {
            base.step(f64::from(elapsed_ms) / 1000.0);
        }
        self.send_due(send);
        self.feed_io_nodes();
        for (node, bus) in self.nodes.iter_mut().zip(&self.node_buses) {
            node.tick(elapsed_ms, &mut |f| send(*bus, &f));
        }
        self.flood(elapsed_ms, send);
    }

    fn send_due(&mut self, send: &mut dyn FnMut(usize, &Frame)) {
        for at in 0..self.senders.len() {
            let sender = self.senders[at];
            if sender.due_ms > self.time_ms {
                continue;
            }
            self.senders[at].due_ms = self.time_ms + u64::from(sender.period_ms);
            let held = if sender.owner == Owner::Cab { self.cab } else { self.base };
            if held.silent || held.down_until_ms > self.time_ms {
                continue;
            }
            let spec = &self.map.messages[sender.message];
            let frame = if held.garbage {
                Frame::data_frame(spec.id, &[0xFF; 64][..usize::from(spec.dlc)]).ok()
            } else {
                Some(self.map.encode_message(sender.message, |c| self.value_of(c)))
            };
            if let Some(frame) = frame {
                send(spec.bus, &frame);
            }
        }
    }

    /// What an input channel's signal carries: the motion base's word for its feedback, the
    /// console's control otherwise.
    fn value_of(&self, channel: Channel) -> f64 {
        self.motion.as_ref().and_then(|b| b.read(channel)).unwrap_or_else(|| self.console(channel))
    }

    /// The console's inputs into each I/O module's TPDOs, laid out as the channel map's
    /// message of the TPDO's identifier.
    fn feed_io_nodes(&mut self) {
        for at in 0..self.nodes.len() {
            if self.nodes[at].drive().is_some() {
                continue;
            }
            for n in 0..crate::canopen::device::dictionary::PDOS_PER_DIRECTION {
                let Some((cob_id, len)) = self.nodes[at].tpdo(n) else { continue };
                let bus = self.node_buses[at];
                let Some(message) = self.map.message_on(bus, CanId::Standard(cob_id)) else { continue };
                let frame = if self.cab.garbage {
                    Frame::data_frame(CanId::Standard(cob_id), &[0xFF; 8][..len.min(8)]).ok()
                } else {
                    Some(self.map.encode_message(message, |c| self.value_of(c)))
                };
                if let Some(frame) = frame {
                    self.nodes[at].set_tpdo_data(n, frame.data());
                }
            }
        }
    }

    fn flood(&mut self, elapsed_ms: u32, send: &mut dyn FnMut(usize, &Frame)) {
        let Ok(frame) = Frame::classic(CanId::Standard(FLOOD_ID), &[0x55; 8]) else { return };
        for (bus, flood) in self.floods.iter_mut().enumerate() {
            if flood.per_s <= 0.0 {
                continue;
            }
            flood.owed += flood.per_s * f64::from(elapsed_ms) / 1000.0;
            let mut sent = 0;
            while flood.owed >= 1.0 && sent < MAX_FLOOD_PER_TICK {
                send(bus, &frame);
                flood.owed -= 1.0;
                sent += 1;
            }
            flood.owed = flood.owed.min(f64::from(MAX_FLOOD_PER_TICK));
        }
    }

    /// Does `action` now.
    pub fn apply(&mut self, action: Action, send: &mut dyn FnMut(usize, &Frame)) {
        match action {
            Action::Set(channel, value) => self.set(channel, value),
            Action::Fault(device, fault) => self.fault(device, fault, send),
        }
    }

    fn fault(&mut self, device: Device, fault: Fault, send: &mut dyn FnMut(usize, &Frame)) {
        if let Fault::Flood(rate) = fault {
            return self.set_flood(device, f64::from(rate));
        }
        match device {
            Device::Cab => self.cab_fault(fault),
            Device::Motion => self.base_fault(fault),
            Device::Node(at) => self.node_fault(at, fault, send),
        }
    }

    fn set_flood(&mut self, device: Device, per_s: f64) {
        for bus in 0..self.floods.len() {
            if self.device_on(device, bus) {
                self.floods[bus] = Flood { per_s, owed: 0.0 };
            }
        }
    }

    /// Whether `device` sends on `bus` (the cab also through its I/O modules).
    fn device_on(&self, device: Device, bus: usize) -> bool {
        let sends = |owner: Owner| {
            self.senders.iter().any(|s| s.owner == owner && self.map.messages[s.message].bus == bus)
        };
        match device {
            Device::Node(at) => self.node_buses.get(at) == Some(&bus),
            Device::Motion => sends(Owner::Motion),
            Device::Cab => {
                let io_module =
                    self.nodes.iter().zip(&self.node_buses).any(|(n, b)| *b == bus && n.drive().is_none());
                sends(Owner::Cab) || io_module
            }
        }
    }

    fn cab_fault(&mut self, fault: Fault) {
        match fault {
            Fault::Silent => self.cab.silent = true,
            Fault::Garbage => self.cab.garbage = true,
            Fault::Reboot => self.cab.down_until_ms = self.time_ms + REBOOT_MS,
            Fault::Back => {
                self.cab = Held::default();
                self.set_flood(Device::Cab, 0.0);
            }
            _ => {}
        }
    }

    fn base_fault(&mut self, fault: Fault) {
        let Some(base) = &mut self.motion else { return };
        match fault {
            Fault::Silent => self.base.silent = true,
            Fault::Garbage => self.base.garbage = true,
            Fault::Reboot => {
                self.base.down_until_ms = self.time_ms + REBOOT_MS;
                base.set_powered(false);
            }
            Fault::DriveFault => base.set_faulted(true),
            Fault::EmergencyStop => base.set_emergency_stop(true),
            Fault::PowerLoss => base.set_powered(false),
            Fault::Lag(fraction) => base.set_lag(fraction),
            Fault::Stall => base.set_lag(0.0),
            Fault::Back => {
                self.base = Held::default();
                base.set_faulted(false);
                base.set_emergency_stop(false);
                base.set_powered(true);
                base.set_lag(1.0);
                self.set_flood(Device::Motion, 0.0);
            }
            Fault::Emergency(_) | Fault::Flood(_) => {}
        }
    }

    fn node_fault(&mut self, at: usize, fault: Fault, send: &mut dyn FnMut(usize, &Frame)) {
        let (Some(node), Some(&bus)) = (self.nodes.get_mut(at), self.node_buses.get(at)) else { return };
        let mut on_bus = |f: Frame| send(bus, &f);
        match fault {
            Fault::Silent => node.set_silent(true),
            Fault::Reboot => node.power_on(),
            Fault::Emergency(code) => node.raise_emergency(code, &mut on_bus),
            Fault::DriveFault => node.fault_drive(emcy::OVERCURRENT, &mut on_bus),
            Fault::PowerLoss => {
                if let Some(drive) = node.drive_mut() {
                    drive.faults.unpowered = true;
                }
                node.fault_drive(emcy::UNDERVOLTAGE, &mut on_bus);
            }
            Fault::Stall | Fault::Lag(_) => {
                if let Some(drive) = node.drive_mut() {
                    drive.faults.stalled = fault == Fault::Stall;
                    drive.faults.lag = if let Fault::Lag(f) = fault { Some(f) } else { None };
                }
            }
            Fault::Back => {
                node.set_silent(false);
                if let Some(drive) = node.drive_mut() {
                    drive.faults = Default::default();
                }
                self.set_flood(Device::Node(at), 0.0);
            }
            Fault::Garbage | Fault::EmergencyStop | Fault::Flood(_) => {}
        }
    }

    /// What the emulated devices expect of the bridge, a line each: who sends what, how
    /// often, and what they wait for.
    pub fn instructions(&self) -> Vec<String> {
        instructions(self)
    }
}

/// The (bus, COB-ID) of every PDO the nodes' START makes valid whose communication parameter
/// is in `indices` (0x1800.. TPDOs, 0x1400.. RPDOs), with the node's index.
fn pdo_ids(
    nodes: &[crate::canopen::config::NodeConfig],
    indices: std::ops::RangeInclusive<u16>,
) -> Vec<(usize, u16)> {
    nodes
        .iter()
        .flat_map(|n| n.writes.iter().map(move |w| (n.bus, w)))
        .filter(|(_, w)| indices.contains(&w.address.index) && w.address.subindex == 1)
        .filter(|(_, w)| w.value & PDO_INVALID == 0)
        .map(|(bus, w)| (bus, (w.value & 0x7FF) as u16))
        .collect()
}

/// The from_rig messages the emulation sends, each with its owner and period.
fn senders(
    map: &ChannelMap,
    tpdo_ids: &[(usize, u16)],
    motion: Option<&MotionBase>,
    devices: Devices,
    daq_period_ms: Option<u32>,
) -> Vec<Sender> {
    let mut senders = Vec::new();
    for (message, spec) in map.messages.iter().enumerate() {
        if spec.direction != Direction::FromRig || tpdo_ids.contains(&(spec.bus, spec.id.raw() as u16)) {
            continue;
        }
        let channels: Vec<Channel> =
            map.signals[spec.signals.clone()].iter().filter_map(|s| s.channel).collect();
        let owner = match motion {
            Some(base) if !channels.is_empty() && channels.iter().all(|c| base.reports(*c)) => Owner::Motion,
            _ => Owner::Cab,
        };
        let played = if owner == Owner::Cab { devices.cab } else { devices.motion };
        if !played {
            continue;
        }
        let period_ms = daq_period_ms.unwrap_or_else(|| spec.timeout_ms.map_or(20, |t| t / 4)).max(1);
        senders.push(Sender { message, owner, period_ms, due_ms: 0 });
    }
    senders
}

fn instructions(emulation: &Emulation) -> Vec<String> {
    let map = &emulation.map;
    let mut lines = Vec::new();
    for sender in &emulation.senders {
        let spec = &map.messages[sender.message];
        let who = if sender.owner == Owner::Cab { "the cab's DAQ" } else { "the motion base" };
        let timeout =
            spec.timeout_ms.map_or_else(String::new, |t| format!("; the bridge calls it stale after {t} ms"));
        lines.push(format!(
            "{who} sends {} (id 0x{}, {}) on {} every {} ms{timeout}",
            spec.name,
            spec.id,
            bytes(spec.dlc),
            map.buses[spec.bus].name,
            sender.period_ms
        ));
    }
    let nodes = map.canopen.as_ref().map_or(&[][..], |c| c.nodes.as_slice());
    let rpdo_ids = pdo_ids(nodes, 0x1400..=0x15FF);
    for spec in map.messages.iter().filter(|m| m.direction == Direction::ToRig) {
        let channels: Vec<Channel> =
            map.signals[spec.signals.clone()].iter().filter_map(|s| s.channel).collect();
        let key = (spec.bus, spec.id.raw() as u16);
        let who = if rpdo_ids.contains(&key) {
            let node = nodes
                .iter()
                .find(|n| n.bus == spec.bus && n.writes.iter().any(|w| w.value & 0x7FF == u32::from(key.1)));
            node.map_or_else(|| "a node".to_owned(), |n| format!("node {} {}", n.id, n.name))
        } else if channels.iter().any(|c| matches!(c, Channel::Axis(_))) && emulation.motion.is_some() {
            "the motion base".to_owned()
        } else if channels.iter().any(|c| matches!(c, Channel::Output(_) | Channel::Lamp(_)))
            && emulation.devices.panel
        {
            "the panel".to_owned()
        } else {
            continue;
        };
        let period = spec.period_ms.map_or_else(String::new, |p| format!(" every {p} ms"));
        lines.push(format!(
            "{who} reads {} (id 0x{}, {}) on {}{period}",
            spec.name,
            spec.id,
            bytes(spec.dlc),
            map.buses[spec.bus].name
        ));
    }
    if let Some(config) = &map.canopen {
        for (node, node_config) in emulation.nodes.iter().zip(&config.nodes) {
            let kind = if node.drive().is_some() { "CiA 402 drive" } else { "CiA 401 I/O module" };
            lines.push(format!(
                "node {} {} ({kind}) on {}: boots up {} ms after power-on or a reset; waits for NMT reset communication, {} SDO writes (each read back), NMT start; its heartbeat every {} ms once 0x1017 is written (the bridge waits {} ms); its TPDOs on SYNC",
                node.id(),
                node.name(),
                map.buses[node_config.bus].name,
                node.options().boot_delay_ms,
                node_config.writes.len(),
                node_config.heartbeat_ms,
                node_config.heartbeat_timeout_ms,
            ));
        }
    }
    lines
}

fn bytes(dlc: u8) -> String {
    if dlc == 1 { "1 byte".to_owned() } else { format!("{dlc} bytes") }
}

#[cfg(test)]
mod tests;
