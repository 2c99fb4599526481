//! A CANopen node played from its profile, the device's side of CiA 301 and CiA 402 and pure
//! (no clock: the caller ticks it with the milliseconds gone by and hands it every frame it
//! hears): its object dictionary served by SDO ([`sdo_server`]), the NMT state machine with
//! its boot-up after a power-on or a reset, the heartbeat producer at 0x1017's period, EMCY,
//! its TPDOs by their transmission types (every n-th SYNC, or on a change of their data and on
//! their event timer) and its RPDOs (synchronous ones taking effect at the next SYNC, as CiA
//! 301 has it), and a drive's power state machine and axis ([`drive`]). Faults on command: a
//! node gone silent, rebooted, raising an emergency; a drive faulted, lagging, stalled or
//! without power. Nothing is allocated per period; an SDO download of a string is the one
//! allocation, as it is on a real node.

pub mod dictionary;
pub mod drive;
pub mod sdo_server;

use self::dictionary::{Dictionary, MAPPING_ENTRIES, PDO_INVALID, PDOS_PER_DIRECTION};
use self::drive::{AxisDynamics, Drive};
use self::sdo_server::SdoServer;
use super::config::{NodeConfig, objects};
use super::sdo::{AbortCode, Address};
use super::{Emergency, NmtCommand, NmtState, NodeId};
use crate::frame::{CanId, Frame};

/// How an emulated node behaves beyond what its profile says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodeOptions {
    /// From power-on or a reset to its boot-up message, ms.
    pub boot_delay_ms: u32,
    /// A drive's position at power-on, counts.
    pub home_counts: i32,
    /// A drive's axis.
    pub dynamics: AxisDynamics,
}

impl Default for NodeOptions {
    fn default() -> NodeOptions {
        NodeOptions {
            boot_delay_ms: 20,
            home_counts: 0,
            dynamics: AxisDynamics {
                max_velocity: 1.0e6,
                max_acceleration: 2.0e7,
                quick_stop_deceleration: 4.0e7,
            },
        }
    }
}

/// The node's NMT state, `None` while it boots (or is off).
type Nmt = Option<NmtState>;

/// One TPDO's or RPDO's running state.
#[derive(Clone, Copy, Debug, Default)]
struct PdoTrack {
    /// SYNCs counted towards its transmission type (a TPDO).
    syncs: u32,
    /// Milliseconds since it was last sent (a TPDO's event timer).
    since_ms: u32,
    /// What it last sent (a TPDO sent on change).
    last: Option<([u8; 8], usize)>,
    /// The data a synchronous RPDO brought, applied at the next SYNC.
    pending: Option<([u8; 8], usize)>,
}

/// One emulated node.
#[derive(Clone, Debug)]
pub struct EmulatedNode {
    id: NodeId,
    name: String,
    dictionary: Dictionary,
    defaults: Dictionary,
    sdo: SdoServer,
    nmt: Nmt,
    boot_in_ms: Option<u32>,
    heartbeat_ms: u32,
    tpdos: [PdoTrack; PDOS_PER_DIRECTION as usize],
    rpdos: [PdoTrack; PDOS_PER_DIRECTION as usize],
    drive: Option<Drive>,
    options: NodeOptions,
    silent: bool,
    emergencies: u32,
    refusal: Option<(Address, AbortCode)>,
    alteration: Option<(Address, u32)>,
}

impl EmulatedNode {
    /// The node `config` describes, powered off.
    pub fn new(config: &NodeConfig, options: NodeOptions) -> EmulatedNode {
        let dictionary = Dictionary::for_node(config);
        EmulatedNode {
            id: config.id,
            name: config.name.clone(),
            defaults: dictionary.clone(),
            dictionary,
            sdo: SdoServer::default(),
            nmt: None,
            boot_in_ms: None,
            heartbeat_ms: 0,
            tpdos: [PdoTrack::default(); PDOS_PER_DIRECTION as usize],
            rpdos: [PdoTrack::default(); PDOS_PER_DIRECTION as usize],
            drive: config.drive.map(|_| Drive::new(options.home_counts, options.dynamics)),
            options,
            silent: false,
            emergencies: 0,
            refusal: None,
            alteration: None,
        }
    }

    /// Its id.
    pub fn id(&self) -> NodeId {
        self.id
    }

    /// How it behaves beyond its profile.
    pub fn options(&self) -> NodeOptions {
        self.options
    }

    /// Its name in the profile.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its NMT state, `None` while it boots.
    pub fn nmt(&self) -> Nmt {
        self.nmt
    }

    /// Its dictionary.
    pub fn dictionary(&self) -> &Dictionary {
        &self.dictionary
    }

    /// Its dictionary, for a test or a script to set what the node measures (an input).
    pub fn dictionary_mut(&mut self) -> &mut Dictionary {
        &mut self.dictionary
    }

    /// A drive's axis and state, `None` for a node that is not one.
    pub fn drive(&self) -> Option<&Drive> {
        self.drive.as_ref()
    }

    /// A drive, to fault, stall, lag or unpower it.
    pub fn drive_mut(&mut self) -> Option<&mut Drive> {
        self.drive.as_mut()
    }

    /// The emergencies it has raised.
    pub fn emergencies(&self) -> u32 {
        self.emergencies
    }

    /// Powers the node on (or cycles its power): everything at its defaults, its boot-up
    /// after the boot delay. A drive powers on where its axis stands, switch on disabled.
    pub fn power_on(&mut self) {
        self.dictionary = self.defaults.clone();
        self.reset_communication_state();
        if let Some(drive) = &mut self.drive {
            let faults = drive.faults;
            *drive = Drive::new(drive.position(), self.options.dynamics);
            drive.faults = faults;
        }
    }

    /// Sets what object `index:sub` holds at power-on and now (what an input reads before
    /// anyone touches it, a drive's following error window).
    pub fn set_default(&mut self, index: u16, sub: u8, value: u32) {
        self.defaults.set_number(index, sub, value);
        self.dictionary.set_number(index, sub, value);
    }

    /// Refuses every SDO download of `address` with `code` (a node whose firmware rejects a
    /// configuration value), or takes them again (`None`).
    pub fn refuse_writes(&mut self, refusal: Option<(Address, AbortCode)>) {
        self.refusal = refusal;
    }

    /// Keeps `value` in `address` whatever is written to it (a node that clamps or ignores a
    /// configuration value, found by the read-back), or stops (`None`).
    pub fn alter_writes(&mut self, alteration: Option<(Address, u32)>) {
        self.alteration = alteration;
    }

    /// Stops sending anything (a node unplugged) or starts again.
    pub fn set_silent(&mut self, silent: bool) {
        self.silent = silent;
    }

    /// Raises an emergency with `code`.
    pub fn raise_emergency(&mut self, code: u16, send: &mut dyn FnMut(Frame)) {
        self.dictionary.set_number(0x1001, 0, 0x01);
        self.emergencies += 1;
        let emergency = Emergency { code, register: 0x01, manufacturer: [0; 5] };
        self.emit(0x080, &emergency.encode(), send);
    }

    fn reset_communication_state(&mut self) {
        self.nmt = None;
        self.sdo = SdoServer::default();
        self.boot_in_ms = Some(self.options.boot_delay_ms);
        self.heartbeat_ms = 0;
        self.tpdos = [PdoTrack::default(); PDOS_PER_DIRECTION as usize];
        self.rpdos = [PdoTrack::default(); PDOS_PER_DIRECTION as usize];
    }

    fn emit(&self, base: u16, data: &[u8], send: &mut dyn FnMut(Frame)) {
        if self.silent {
            return;
        }
        if let Ok(frame) = Frame::classic(CanId::Standard(base + u16::from(self.id.get())), data) {
            send(frame);
        }
    }

    /// A frame the node hears on its bus.
    pub fn hear(&mut self, frame: &Frame, send: &mut dyn FnMut(Frame)) {
        let CanId::Standard(raw) = frame.id() else { return };
        let data = frame.data();
        let Some(state) = self.nmt else { return };
        match raw {
            0x000 => self.nmt_command(data),
            0x080 if state == NmtState::Operational => self.on_sync(send),
            _ if raw == 0x600 + u16::from(self.id.get()) && state != NmtState::Stopped => {
                self.on_sdo(data, send)
            }
            _ if state == NmtState::Operational => self.on_rpdo(raw, data),
            _ => {}
        }
    }

    fn on_sdo(&mut self, data: &[u8], send: &mut dyn FnMut(Frame)) {
        let address = (data.len() == 8)
            .then(|| Address { index: u16::from_le_bytes([data[1], data[2]]), subindex: data[3] });
        let download = data.first().is_some_and(|command| command >> 5 == 1);
        if let Some((refused, code)) = self.refusal
            && download
            && address == Some(refused)
        {
            self.emit(0x580, &super::sdo::abort(refused, code), send);
            return;
        }
        if let Some(answer) = self.sdo.answer(&mut self.dictionary, data) {
            self.emit(0x580, &answer, send);
        }
        if let Some((altered, value)) = self.alteration
            && download
            && address == Some(altered)
        {
            self.dictionary.set_number(altered.index, altered.subindex, value);
        }
    }

    fn nmt_command(&mut self, data: &[u8]) {
        let [specifier, target] = data else { return };
        if *target != 0 && *target != self.id.get() {
            return;
        }
        let Some(command) = NmtCommand::ALL.into_iter().find(|c| c.specifier() == *specifier) else { return };
        match command {
            NmtCommand::Start => self.nmt = Some(NmtState::Operational),
            NmtCommand::Stop => self.nmt = Some(NmtState::Stopped),
            NmtCommand::PreOperational => self.nmt = Some(NmtState::PreOperational),
            NmtCommand::ResetNode => self.power_on(),
            NmtCommand::ResetCommunication => {
                self.restore_communication_objects();
                self.reset_communication_state();
            }
        }
    }

    /// CiA 301's reset communication: the communication profile's objects (0x1000..0x1FFF)
    /// back to their defaults, the application's kept.
    fn restore_communication_objects(&mut self) {
        self.dictionary.restore(&self.defaults, 0x1000..=0x1FFF);
    }

    /// One period of `elapsed_ms`: the boot-up when it is due, the heartbeat, a drive's axis,
    /// the TPDOs sent on change or on their event timer.
    pub fn tick(&mut self, elapsed_ms: u32, send: &mut dyn FnMut(Frame)) {
        if let Some(left) = self.boot_in_ms {
            if left > elapsed_ms {
                self.boot_in_ms = Some(left - elapsed_ms);
                return;
            }
            self.boot_in_ms = None;
            self.nmt = Some(NmtState::PreOperational);
            self.emit(0x700, &[NmtState::BootUp.heartbeat_byte()], send);
        }
        let Some(state) = self.nmt else { return };
        self.step_drive(elapsed_ms, send);
        self.heartbeat(state, elapsed_ms, send);
        if state == NmtState::Operational {
            self.event_tpdos(elapsed_ms, send);
        }
    }

    fn heartbeat(&mut self, state: NmtState, elapsed_ms: u32, send: &mut dyn FnMut(Frame)) {
        let period = self.dictionary.number(objects::HEARTBEAT_PRODUCER, 0);
        if period == 0 {
            return;
        }
        self.heartbeat_ms += elapsed_ms;
        if self.heartbeat_ms >= period {
            self.heartbeat_ms = 0;
            self.emit(0x700, &[state.heartbeat_byte()], send);
        }
    }

    fn step_drive(&mut self, elapsed_ms: u32, send: &mut dyn FnMut(Frame)) {
        let Some(drive) = &mut self.drive else { return };
        let controlword = self.dictionary.number(objects::CONTROLWORD, 0) as u16;
        let target = self.dictionary.number(objects::TARGET_POSITION, 0) as i32;
        let window = self.dictionary.number(0x6065, 0);
        let window_s = f64::from(self.dictionary.number(0x6066, 0)) / 1000.0;
        let faulted = drive.step(controlword, target, window, window_s, f64::from(elapsed_ms) / 1000.0);
        let (statusword, position) = (drive.statusword(), drive.position());
        self.dictionary.set_number(objects::STATUSWORD, 0, u32::from(statusword));
        self.dictionary.set_number(objects::POSITION_ACTUAL, 0, position as u32);
        let mode = self.dictionary.number(objects::MODE_OF_OPERATION, 0);
        self.dictionary.set_number(0x6061, 0, mode);
        if let Some(code) = faulted {
            self.raise_emergency(code, send);
        }
    }

    /// Faults a drive with `code` (an over-current, its power lost), raising the emergency.
    pub fn fault_drive(&mut self, code: u16, send: &mut dyn FnMut(Frame)) {
        let Some(drive) = &mut self.drive else { return };
        drive.fault(code);
        let statusword = drive.statusword();
        self.dictionary.set_number(objects::STATUSWORD, 0, u32::from(statusword));
        self.raise_emergency(code, send);
    }

    fn on_sync(&mut self, send: &mut dyn FnMut(Frame)) {
        for n in 0..PDOS_PER_DIRECTION {
            if let Some((data, len)) = self.rpdos[usize::from(n)].pending.take() {
                self.dictionary.unpack(0x1600 + n, &data[..len]);
            }
        }
        for n in 0..PDOS_PER_DIRECTION {
            let cob_id = self.dictionary.number(0x1800 + n, 1);
            let transmission = self.dictionary.number(0x1800 + n, 2);
            if cob_id & PDO_INVALID != 0 || !(1..=240).contains(&transmission) {
                continue;
            }
            let track = &mut self.tpdos[usize::from(n)];
            track.syncs += 1;
            if track.syncs >= transmission {
                track.syncs = 0;
                self.send_tpdo(n, cob_id, send);
            }
        }
    }

    fn event_tpdos(&mut self, elapsed_ms: u32, send: &mut dyn FnMut(Frame)) {
        for n in 0..PDOS_PER_DIRECTION {
            let cob_id = self.dictionary.number(0x1800 + n, 1);
            let transmission = self.dictionary.number(0x1800 + n, 2);
            if cob_id & PDO_INVALID != 0 || transmission < 254 {
                continue;
            }
            let timer_ms = self.dictionary.number(0x1800 + n, 5);
            let mut payload = [0u8; 8];
            let len = self.dictionary.pack(0x1A00 + n, &mut payload);
            let track = &mut self.tpdos[usize::from(n)];
            track.since_ms += elapsed_ms;
            let changed = track.last != Some((payload, len));
            if changed || (timer_ms > 0 && track.since_ms >= timer_ms) {
                self.send_tpdo(n, cob_id, send);
            }
        }
    }

    fn send_tpdo(&mut self, n: u16, cob_id: u32, send: &mut dyn FnMut(Frame)) {
        let mut payload = [0u8; 8];
        let len = self.dictionary.pack(0x1A00 + n, &mut payload);
        let track = &mut self.tpdos[usize::from(n)];
        track.last = Some((payload, len));
        track.since_ms = 0;
        if self.silent {
            return;
        }
        if let Ok(frame) = Frame::classic(CanId::Standard((cob_id & 0x7FF) as u16), &payload[..len]) {
            send(frame);
        }
    }

    fn on_rpdo(&mut self, raw: u16, data: &[u8]) {
        for n in 0..PDOS_PER_DIRECTION {
            let cob_id = self.dictionary.number(0x1400 + n, 1);
            if cob_id & PDO_INVALID != 0 || (cob_id & 0x7FF) as u16 != raw {
                continue;
            }
            let mut bytes = [0u8; 8];
            let len = data.len().min(8);
            bytes[..len].copy_from_slice(&data[..len]);
            if self.dictionary.number(0x1400 + n, 2) <= 240 {
                self.rpdos[usize::from(n)].pending = Some((bytes, len));
            } else {
                self.dictionary.unpack(0x1600 + n, &bytes[..len]);
            }
        }
    }

    /// The COB-ID and payload length of TPDO `n` (from 0) when it is valid: where a cab's
    /// inputs go (the channel map's from_rig message of that id).
    pub fn tpdo(&self, n: u16) -> Option<(u16, usize)> {
        let cob_id = self.dictionary.number(0x1800 + n, 1);
        let mut objects = [(0, 0, 0); MAPPING_ENTRIES as usize];
        let count = self.dictionary.mapped(0x1A00 + n, &mut objects);
        let bits: u32 = objects[..count].iter().map(|o| u32::from(o.2)).sum();
        (cob_id & PDO_INVALID == 0).then_some(((cob_id & 0x7FF) as u16, bits.div_ceil(8) as usize))
    }

    /// Sets what TPDO `n`'s objects hold from a payload laid out as the TPDO maps them (a
    /// cab's inputs, encoded by the channel map).
    pub fn set_tpdo_data(&mut self, n: u16, data: &[u8]) {
        self.dictionary.unpack(0x1A00 + n, data);
    }
}

#[cfg(test)]
mod tests;
