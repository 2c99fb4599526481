//! An emulated node's object dictionary (CiA 301 7.4): every object's bytes, access and whether
//! it may be mapped, built from what a profile says of the node, and the rules a real node
//! holds a master to when it writes: a read-only object, a length that does not match, a PDO's
//! COB-ID changed while the PDO is valid, a mapping changed while it is enabled or its PDO
//! valid, and a mapping enabled with an object that does not exist, cannot be mapped or
//! overflows the frame are each refused with CiA 301's abort code.

use std::collections::BTreeMap;

use crate::canopen::config::{NodeConfig, objects};
use crate::canopen::sdo::{AbortCode, Address};

/// How an object may be accessed by SDO.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Read only (the node changes it itself).
    ReadOnly,
    /// Read and write.
    ReadWrite,
    /// A constant.
    Const,
}

/// One object or sub-object.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// Its value, little-endian, at its type's size (a visible string: its characters).
    pub value: Vec<u8>,
    /// How it may be accessed.
    pub access: Access,
    /// It may be mapped into a PDO.
    pub mappable: bool,
}

/// The node's objects.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Dictionary {
    entries: BTreeMap<(u16, u8), Entry>,
}

/// CiA 301's abort codes a node answers a bad write with.
pub mod abort {
    use crate::canopen::sdo::AbortCode;

    /// The object does not exist.
    pub const NO_OBJECT: AbortCode = AbortCode(0x0602_0000);
    /// The sub-index does not exist.
    pub const NO_SUBINDEX: AbortCode = AbortCode(0x0609_0011);
    /// A write to a read-only object.
    pub const READ_ONLY: AbortCode = AbortCode(0x0601_0002);
    /// The length does not match.
    pub const LENGTH: AbortCode = AbortCode(0x0607_0010);
    /// The length is too high.
    pub const TOO_LONG: AbortCode = AbortCode(0x0607_0012);
    /// The length is too low.
    pub const TOO_SHORT: AbortCode = AbortCode(0x0607_0013);
    /// An object that cannot be mapped.
    pub const NOT_MAPPABLE: AbortCode = AbortCode(0x0604_0041);
    /// The mapping would exceed the PDO's length.
    pub const MAPPING_TOO_LONG: AbortCode = AbortCode(0x0604_0042);
    /// An invalid value (a valid PDO's COB-ID changed).
    pub const INVALID_VALUE: AbortCode = AbortCode(0x0609_0030);
    /// Not in the present device state (a mapping changed while enabled or its PDO valid).
    pub const DEVICE_STATE: AbortCode = AbortCode(0x0800_0022);
}

/// The PDO communication and mapping parameters a node has, per direction.
pub const PDOS_PER_DIRECTION: u16 = 4;
/// The entries a PDO mapping holds.
pub const MAPPING_ENTRIES: u8 = 8;
/// A PDO's COB-ID bit 31: the PDO is not valid.
pub const PDO_INVALID: u32 = 1 << 31;

/// CiA 301's device type of a CiA 402 drive (servo) and of a CiA 401 I/O module (analog and
/// digital inputs and outputs).
pub const DEVICE_TYPE_DRIVE: u32 = 0x0002_0192;
/// See [`DEVICE_TYPE_DRIVE`].
pub const DEVICE_TYPE_IO: u32 = 0x000F_0191;

/// The identity the emulated nodes give (0x1018): a vendor id no vendor holds.
const VENDOR_ID: u32 = 0x0000_0000;

impl Dictionary {
    /// The dictionary of `node` as its profile describes it: the communication objects, four
    /// RPDOs and TPDOs (their predefined COB-IDs, invalid, nothing mapped), every object the
    /// profile's START writes or maps, and a drive's CiA 402 objects.
    pub fn for_node(node: &NodeConfig) -> Dictionary {
        let mut dictionary = Dictionary::default();
        let id = u32::from(node.id.get());
        let device_type = if node.drive.is_some() { DEVICE_TYPE_DRIVE } else { DEVICE_TYPE_IO };
        dictionary.insert(0x1000, 0, device_type, 4, Access::ReadOnly);
        dictionary.insert(0x1001, 0, 0, 1, Access::ReadOnly);
        dictionary.entries.insert(
            (0x1008, 0),
            Entry { value: node.name.as_bytes().to_vec(), access: Access::Const, mappable: false },
        );
        dictionary.insert(objects::HEARTBEAT_PRODUCER, 0, 0, 2, Access::ReadWrite);
        for (sub, value) in [4, VENDOR_ID, 0x4849_4C42, 1, id].into_iter().enumerate() {
            dictionary.insert(0x1018, sub as u8, value, if sub == 0 { 1 } else { 4 }, Access::ReadOnly);
        }
        for n in 0..PDOS_PER_DIRECTION {
            dictionary.pdo(0x1400 + n, 0x1600 + n, 0x200 + 0x100 * u32::from(n) + id);
            dictionary.pdo(0x1800 + n, 0x1A00 + n, 0x180 + 0x100 * u32::from(n) + id);
        }
        if node.drive.is_some() {
            dictionary.drive_objects();
        }
        for write in &node.writes {
            dictionary.profile_object(write.address, write.len, write.value);
        }
        dictionary
    }

    fn insert(&mut self, index: u16, sub: u8, value: u32, len: u8, access: Access) {
        let value = value.to_le_bytes()[..usize::from(len)].to_vec();
        self.entries.insert((index, sub), Entry { value, access, mappable: false });
    }

    fn insert_mappable(&mut self, index: u16, sub: u8, value: u32, len: u8, access: Access) {
        self.insert(index, sub, value, len, access);
        if let Some(entry) = self.entries.get_mut(&(index, sub)) {
            entry.mappable = true;
        }
    }

    /// A PDO's communication parameter (COB-ID invalid, transmission type 255, event timer
    /// 0) and its empty mapping.
    fn pdo(&mut self, comm: u16, mapping: u16, cob_id: u32) {
        self.insert(comm, 0, 5, 1, Access::ReadOnly);
        self.insert(comm, 1, cob_id | PDO_INVALID, 4, Access::ReadWrite);
        self.insert(comm, 2, 255, 1, Access::ReadWrite);
        self.insert(comm, 3, 0, 2, Access::ReadWrite);
        self.insert(comm, 5, 0, 2, Access::ReadWrite);
        self.insert(mapping, 0, 0, 1, Access::ReadWrite);
        for sub in 1..=MAPPING_ENTRIES {
            self.insert(mapping, sub, 0, 4, Access::ReadWrite);
        }
    }

    /// The CiA 402 objects of a drive in cyclic synchronous position.
    fn drive_objects(&mut self) {
        self.insert_mappable(objects::CONTROLWORD, 0, 0, 2, Access::ReadWrite);
        self.insert_mappable(objects::STATUSWORD, 0, 0, 2, Access::ReadOnly);
        self.insert_mappable(objects::MODE_OF_OPERATION, 0, 0, 1, Access::ReadWrite);
        self.insert_mappable(0x6061, 0, 0, 1, Access::ReadOnly);
        self.insert_mappable(objects::POSITION_ACTUAL, 0, 0, 4, Access::ReadOnly);
        self.insert(0x6065, 0, 10_000, 4, Access::ReadWrite);
        self.insert(0x6066, 0, 10, 2, Access::ReadWrite);
        self.insert_mappable(objects::TARGET_POSITION, 0, 0, 4, Access::ReadWrite);
        self.insert(objects::INTERPOLATION_PERIOD, 0, 2, 1, Access::ReadOnly);
        self.insert(objects::INTERPOLATION_PERIOD, 1, 1, 1, Access::ReadWrite);
        self.insert(objects::INTERPOLATION_PERIOD, 2, 0xFD, 1, Access::ReadWrite);
        self.insert(0x6502, 0, 1 << 7, 4, Access::ReadOnly);
    }

    /// An object the profile writes (its size) or maps (an entry's object, mappable, its size
    /// from the entry's bits), made where the node has none yet.
    fn profile_object(&mut self, address: Address, len: u8, value: u32) {
        let key = (address.index, address.subindex);
        if !self.entries.contains_key(&key) {
            self.insert(address.index, address.subindex, 0, len.clamp(1, 4), Access::ReadWrite);
        }
        let is_mapping_entry =
            matches!(address.index, 0x1600..=0x17FF | 0x1A00..=0x1BFF) && address.subindex > 0;
        if is_mapping_entry && value != 0 {
            let (index, sub, bits) = mapping_entry(value);
            let len = (bits / 8).clamp(1, 4);
            if !self.entries.contains_key(&(index, sub)) {
                let access = if address.index < 0x1A00 { Access::ReadWrite } else { Access::ReadOnly };
                self.insert(index, sub, 0, len, access);
            }
            if let Some(entry) = self.entries.get_mut(&(index, sub)) {
                entry.mappable = true;
            }
        }
    }

    /// The objects of the indices in `indices` back to their values in `defaults`.
    pub fn restore(&mut self, defaults: &Dictionary, indices: std::ops::RangeInclusive<u16>) {
        let (first, last) = (*indices.start(), *indices.end());
        for (key, entry) in defaults.entries.range((first, 0)..=(last, u8::MAX)) {
            self.entries.insert(*key, entry.clone());
        }
    }

    /// The object at `address`.
    pub fn entry(&self, address: Address) -> Option<&Entry> {
        self.entries.get(&(address.index, address.subindex))
    }

    /// The object's value as a little-endian number (its first 4 bytes), 0 when it is missing.
    pub fn number(&self, index: u16, sub: u8) -> u32 {
        let Some(entry) = self.entries.get(&(index, sub)) else { return 0 };
        let mut bytes = [0; 4];
        let len = entry.value.len().min(4);
        bytes[..len].copy_from_slice(&entry.value[..len]);
        u32::from_le_bytes(bytes)
    }

    /// Sets an object the node changes itself (a statusword, an input), at its own size,
    /// whatever its access; nothing when it is missing.
    pub fn set_number(&mut self, index: u16, sub: u8, value: u32) {
        if let Some(entry) = self.entries.get_mut(&(index, sub)) {
            let bytes = value.to_le_bytes();
            let len = entry.value.len().min(4);
            entry.value[..len].copy_from_slice(&bytes[..len]);
        }
    }

    /// Reads an object for an SDO upload.
    pub fn read(&self, address: Address) -> Result<&[u8], AbortCode> {
        self.located(address).map(|entry| entry.value.as_slice())
    }

    fn located(&self, address: Address) -> Result<&Entry, AbortCode> {
        match self.entries.get(&(address.index, address.subindex)) {
            Some(entry) => Ok(entry),
            None if self.entries.range((address.index, 0)..=(address.index, u8::MAX)).next().is_some() => {
                Err(abort::NO_SUBINDEX)
            }
            None => Err(abort::NO_OBJECT),
        }
    }

    /// Writes an object for an SDO download, by CiA 301's rules.
    pub fn write(&mut self, address: Address, bytes: &[u8]) -> Result<(), AbortCode> {
        let entry = self.located(address)?;
        if entry.access != Access::ReadWrite {
            return Err(abort::READ_ONLY);
        }
        let fixed = !is_string(address);
        match bytes.len().cmp(&entry.value.len()) {
            std::cmp::Ordering::Greater if fixed => return Err(abort::TOO_LONG),
            std::cmp::Ordering::Less if fixed => return Err(abort::TOO_SHORT),
            _ => {}
        }
        self.check_pdo_write(address, bytes)?;
        if let Some(entry) = self.entries.get_mut(&(address.index, address.subindex)) {
            entry.value.clear();
            entry.value.extend_from_slice(bytes);
        }
        Ok(())
    }

    /// CiA 301 7.5.2.35 and 36: a valid PDO's COB-ID keeps its identifier; a mapping changes
    /// only while its PDO is invalid and its count 0, and is enabled only with objects that
    /// exist, may be mapped and fit a frame.
    fn check_pdo_write(&self, address: Address, bytes: &[u8]) -> Result<(), AbortCode> {
        let mut raw = [0; 4];
        raw[..bytes.len().min(4)].copy_from_slice(&bytes[..bytes.len().min(4)]);
        let value = u32::from_le_bytes(raw);
        let (index, sub) = (address.index, address.subindex);
        match index {
            0x1400..=0x15FF | 0x1800..=0x19FF if sub == 1 => {
                let now = self.number(index, 1);
                let both_valid = now & PDO_INVALID == 0 && value & PDO_INVALID == 0;
                if both_valid && (now & 0x1FFF_FFFF) != (value & 0x1FFF_FFFF) {
                    return Err(abort::INVALID_VALUE);
                }
                Ok(())
            }
            0x1600..=0x17FF | 0x1A00..=0x1BFF => {
                let comm = index - 0x200;
                if self.number(comm, 1) & PDO_INVALID == 0 {
                    return Err(abort::DEVICE_STATE);
                }
                match sub {
                    0 => self.check_mapping(index, value),
                    _ if self.number(index, 0) != 0 => Err(abort::DEVICE_STATE),
                    _ => Ok(()),
                }
            }
            _ => Ok(()),
        }
    }

    fn check_mapping(&self, mapping: u16, count: u32) -> Result<(), AbortCode> {
        if count > u32::from(MAPPING_ENTRIES) {
            return Err(abort::MAPPING_TOO_LONG);
        }
        let mut bits = 0u32;
        for sub in 1..=count as u8 {
            let (index, object_sub, length) = mapping_entry(self.number(mapping, sub));
            let entry = self.entries.get(&(index, object_sub)).ok_or(abort::NO_OBJECT)?;
            if !entry.mappable || usize::from(length) != 8 * entry.value.len() {
                return Err(abort::NOT_MAPPABLE);
            }
            bits += u32::from(length);
        }
        if bits > 64 {
            return Err(abort::MAPPING_TOO_LONG);
        }
        Ok(())
    }

    /// The objects PDO mapping `mapping` maps, in frame order, into `out`; how many.
    pub fn mapped(&self, mapping: u16, out: &mut [(u16, u8, u8); MAPPING_ENTRIES as usize]) -> usize {
        let count = (self.number(mapping, 0) as usize).min(out.len());
        for (sub, slot) in out.iter_mut().enumerate().take(count) {
            *slot = mapping_entry(self.number(mapping, sub as u8 + 1));
        }
        count
    }

    /// The values of the objects a mapping maps, packed into a PDO's payload; its length.
    pub fn pack(&self, mapping: u16, payload: &mut [u8; 8]) -> usize {
        let mut objects = [(0, 0, 0); MAPPING_ENTRIES as usize];
        let count = self.mapped(mapping, &mut objects);
        let mut packed = 0u64;
        let mut at = 0u32;
        for &(index, sub, bits) in &objects[..count] {
            packed |= (u64::from(self.number(index, sub)) & mask(bits)) << at;
            at += u32::from(bits);
        }
        *payload = packed.to_le_bytes();
        at.div_ceil(8) as usize
    }

    /// A PDO's payload unpacked into the objects its mapping maps.
    pub fn unpack(&mut self, mapping: u16, data: &[u8]) {
        let mut objects = [(0, 0, 0); MAPPING_ENTRIES as usize];
        let count = self.mapped(mapping, &mut objects);
        let mut bytes = [0u8; 8];
        let len = data.len().min(8);
        bytes[..len].copy_from_slice(&data[..len]);
        let packed = u64::from_le_bytes(bytes);
        let mut at = 0u32;
        for &(index, sub, bits) in &objects[..count] {
            if at + u32::from(bits) <= 8 * len as u32 {
                self.set_number(index, sub, ((packed >> at) & mask(bits)) as u32);
            }
            at += u32::from(bits);
        }
    }
}

/// A mapping entry's object: index, subindex, length in bits.
pub fn mapping_entry(entry: u32) -> (u16, u8, u8) {
    ((entry >> 16) as u16, (entry >> 8) as u8, entry as u8)
}

fn mask(bits: u8) -> u64 {
    if bits >= 64 { u64::MAX } else { (1u64 << bits) - 1 }
}

/// The objects of variable length (visible strings: the device name and versions).
fn is_string(address: Address) -> bool {
    matches!(address.index, 0x1008..=0x100A)
}
