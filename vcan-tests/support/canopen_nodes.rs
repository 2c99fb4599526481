//! Simulated CANopen nodes for the tests: a CiA 401 I/O module and CiA 402 drives that keep an
//! object dictionary, answer expedited SDO, obey NMT, produce heartbeats, build their TPDOs from
//! the mapping written into them and apply their RPDOs by theirs, and walk the CiA 402 power
//! state machine with a first-order lag in CSP. They interpret what the master sends; nothing is
//! echoed.

use std::collections::BTreeMap;

use hilbridge::frame::{CanId, Frame};
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::VirtualPort;

/// A cycle, ms.
pub const DT_MS: u32 = 10;
/// The first-order lag of a simulated drive's position behind its target, s.
const DRIVE_LAG_S: f64 = 0.02;
/// How far a drive's position may trail its target before it reports a following error
/// (statusword bit 13, CiA 402's following error window), counts.
const FOLLOWING_ERROR_WINDOW: f64 = 5000.0;
/// A drive's position at power-up, counts (the UTNRS legs' neutral, in µm).
pub const DRIVE_HOME_COUNTS: u32 = 873_998;

/// One simulated CANopen node.
pub struct SimNode {
    pub id: u8,
    pub port: VirtualPort,
    pub od: BTreeMap<(u16, u8), (u32, u8)>,
    pub defaults: BTreeMap<(u16, u8), (u32, u8)>,
    pub nmt: u8,
    pub boot_in: Option<u32>,
    pub boot_delay: u32,
    pub since_heartbeat_ms: u32,
    pub silent: bool,
    pub refuse: Option<((u16, u8), u32)>,
    pub alter: Option<((u16, u8), u32)>,
    pub drive: Option<f64>,
    pub fault: bool,
    /// A drive whose load holds it where it is: enabled, it does not move, and once its target
    /// is more than the following error window away it reports a following error.
    pub stalled: bool,
    pub last_controlword: u16,
    pub received: Vec<Frame>,
}

impl SimNode {
    pub fn new(id: u8, port: VirtualPort, drive: bool, boot_delay: u32) -> SimNode {
        let mut od = BTreeMap::new();
        od.insert((0x1000, 0), (if drive { 0x0002_0192 } else { 0x000F_0191 }, 4));
        od.insert((0x1017, 0), (0, 2));
        for pdo in 0..4u16 {
            od.insert((0x1800 + pdo, 1), (0x8000_0000 | (0x180 + 0x100 * u32::from(pdo) + u32::from(id)), 4));
            od.insert((0x1400 + pdo, 1), (0x8000_0000 | (0x200 + 0x100 * u32::from(pdo) + u32::from(id)), 4));
        }
        if drive {
            od.insert((0x6041, 0), (0x0040, 2));
            od.insert((0x6064, 0), (DRIVE_HOME_COUNTS, 4));
            od.insert((0x607A, 0), (DRIVE_HOME_COUNTS, 4));
        } else {
            od.insert((0x6000, 1), (0x00, 1));
            od.insert((0x6000, 2), (0x1E, 1));
            for sub in 1..=8 {
                od.insert((0x6401, sub), (0, 2));
            }
        }
        SimNode {
            id,
            port,
            defaults: od.clone(),
            od,
            nmt: 0,
            boot_in: None,
            boot_delay,
            since_heartbeat_ms: 0,
            silent: false,
            refuse: None,
            alter: None,
            drive: drive.then_some(f64::from(DRIVE_HOME_COUNTS)),
            fault: false,
            stalled: false,
            last_controlword: 0,
            received: Vec::new(),
        }
    }

    pub fn get(&self, index: u16, sub: u8) -> u32 {
        self.od.get(&(index, sub)).map_or(0, |v| v.0)
    }

    pub fn set(&mut self, index: u16, sub: u8, value: u32) {
        let len = self.od.get(&(index, sub)).map_or(4, |v| v.1);
        self.od.insert((index, sub), (value, len));
    }

    pub fn send(&mut self, id: u16, data: &[u8]) {
        let frame = Frame::classic(CanId::Standard(id), data).unwrap();
        self.port.try_send(&frame).unwrap();
    }

    /// One cycle of the node: take what the bus brought, then produce.
    pub fn poll(&mut self) {
        while let Some(received) = self.port.try_recv().unwrap() {
            self.received.push(received.frame);
            self.take(&received.frame);
        }
        if let Some(left) = self.boot_in {
            if left == 0 {
                self.boot_in = None;
                self.nmt = 0x7F;
                self.since_heartbeat_ms = 0;
                self.send(0x700 + u16::from(self.id), &[0x00]);
            } else {
                self.boot_in = Some(left - 1);
            }
        }
        self.follow();
        self.heartbeat();
    }

    fn take(&mut self, frame: &Frame) {
        let id = frame.id().raw() as u16;
        let data = frame.data().to_vec();
        match id {
            0x000 if data.len() == 2 && (data[1] == 0 || data[1] == self.id) => self.nmt_command(data[0]),
            0x080 if self.nmt == 0x05 => self.on_sync(),
            _ if id == 0x600 + u16::from(self.id) && self.nmt != 0 => self.sdo(&data),
            _ if self.nmt == 0x05 => self.on_rpdo(id, &data),
            _ => {}
        }
    }

    pub fn nmt_command(&mut self, command: u8) {
        match command {
            0x01 => self.nmt = 0x05,
            0x02 => self.nmt = 0x04,
            0x80 => self.nmt = 0x7F,
            0x81 | 0x82 => {
                if command == 0x81 {
                    self.od = self.defaults.clone();
                }
                self.nmt = 0;
                self.boot_in = Some(self.boot_delay);
            }
            _ => {}
        }
    }

    fn sdo(&mut self, data: &[u8]) {
        let index = u16::from_le_bytes([data[1], data[2]]);
        let sub = data[3];
        let mut answer = [0u8; 8];
        answer[1..4].copy_from_slice(&data[1..4]);
        let abort = |answer: &mut [u8; 8], code: u32| {
            answer[0] = 0x80;
            answer[4..8].copy_from_slice(&code.to_le_bytes());
        };
        match data[0] {
            0x80 => return,
            command if command & 0xE3 == 0x23 => {
                let len = 4 - usize::from((command >> 2) & 0x03);
                let mut bytes = [0u8; 4];
                bytes[..len].copy_from_slice(&data[4..4 + len]);
                let value = u32::from_le_bytes(bytes);
                match self.refuse {
                    Some((object, code)) if object == (index, sub) => abort(&mut answer, code),
                    _ => {
                        let stored = match self.alter {
                            Some((object, altered)) if object == (index, sub) => altered,
                            _ => value,
                        };
                        self.od.insert((index, sub), (stored, len as u8));
                        answer[0] = 0x60;
                    }
                }
            }
            0x40 => match self.od.get(&(index, sub)) {
                Some(&(value, len)) => {
                    answer[0] = 0x43 | ((4 - len) << 2);
                    answer[4..8].copy_from_slice(&value.to_le_bytes());
                }
                None => abort(&mut answer, 0x0602_0000),
            },
            _ => abort(&mut answer, 0x0504_0001),
        }
        self.send(0x580 + u16::from(self.id), &answer);
    }

    /// The objects PDO `mapping` maps, in order, with their lengths in bits.
    fn mapped(&self, mapping: u16) -> Vec<(u16, u8, u8)> {
        (1..=self.get(mapping, 0) as u8)
            .map(|sub| {
                let entry = self.get(mapping, sub);
                ((entry >> 16) as u16, (entry >> 8) as u8, entry as u8)
            })
            .collect()
    }

    fn on_sync(&mut self) {
        for pdo in 0..4u16 {
            let cob = self.get(0x1800 + pdo, 1);
            if cob & 0x8000_0000 != 0 || self.get(0x1800 + pdo, 2) != 1 {
                continue;
            }
            let mut packed = 0u64;
            let mut at = 0u32;
            for (index, sub, bits) in self.mapped(0x1A00 + pdo) {
                let mask = if bits >= 64 { u64::MAX } else { (1u64 << bits) - 1 };
                packed |= (u64::from(self.get(index, sub)) & mask) << at;
                at += u32::from(bits);
            }
            let bytes = packed.to_le_bytes();
            self.send(cob as u16, &bytes[..at.div_ceil(8) as usize]);
        }
    }

    fn on_rpdo(&mut self, id: u16, data: &[u8]) {
        for pdo in 0..4u16 {
            let cob = self.get(0x1400 + pdo, 1);
            if cob & 0x8000_0000 != 0 || cob as u16 != id {
                continue;
            }
            let mut bytes = [0u8; 8];
            bytes[..data.len()].copy_from_slice(data);
            let packed = u64::from_le_bytes(bytes);
            let mut at = 0u32;
            for (index, sub, bits) in self.mapped(0x1600 + pdo) {
                let mask = if bits >= 64 { u64::MAX } else { (1u64 << bits) - 1 };
                self.set(index, sub, ((packed >> at) & mask) as u32);
                at += u32::from(bits);
            }
        }
    }

    /// A drive: the power state machine on its controlword, CSP with a first-order lag.
    fn follow(&mut self) {
        let Some(position) = self.drive else { return };
        let controlword = self.get(0x6040, 0) as u16;
        let status = self.get(0x6041, 0) as u16;
        let state = status & 0x6F;
        let next = if self.fault {
            if controlword & 0x80 != 0 && self.last_controlword & 0x80 == 0 {
                self.fault = false;
                0x0040
            } else {
                0x0008
            }
        } else {
            match (state, controlword & 0x8F) {
                (_, 0x00) | (_, 0x01) if status & 0x4F != 0x08 => 0x0040,
                (0x40 | 0x60, 0x06) => 0x0021,
                (0x21, 0x07) => 0x0023,
                (0x23, 0x0F) => 0x0027,
                (0x27, 0x07) => 0x0023,
                (0x27 | 0x23, 0x06) => 0x0021,
                (0x27, 0x02 | 0x03 | 0x0B) => 0x0007,
                (0x07, _) => 0x0407,
                (_, _) => status & !0x0400,
            }
        };
        self.last_controlword = controlword;
        let target = self.get(0x607A, 0) as i32 as f64;
        let enabled = next & 0x6F == 0x27;
        let position = if enabled && !self.stalled {
            position + (target - position) * (f64::from(DT_MS) / 1000.0 / DRIVE_LAG_S).min(1.0)
        } else {
            position
        };
        let trailing = enabled && (target - position).abs() > FOLLOWING_ERROR_WINDOW;
        let next = if trailing { next | 0x2000 } else { next & !0x2000 };
        self.drive = Some(position);
        self.set(0x6041, 0, u32::from(next));
        self.set(0x6064, 0, position.round() as i32 as u32);
    }

    fn heartbeat(&mut self) {
        let period = self.get(0x1017, 0);
        if self.nmt == 0 || self.silent || period == 0 {
            return;
        }
        self.since_heartbeat_ms += DT_MS;
        if self.since_heartbeat_ms >= period {
            self.since_heartbeat_ms = 0;
            let state = self.nmt;
            self.send(0x700 + u16::from(self.id), &[state]);
        }
    }

    pub fn statusword(&self) -> u16 {
        self.get(0x6041, 0) as u16
    }
}
