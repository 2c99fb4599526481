//! The CANopen nodes of a channel map in their runtime form (stage two of `[canopen]` and
//! `[[canopen_node]]`, built by the profile compiler): every node's bus and id, the heartbeat
//! it produces and how long the bridge waits for it, the SDO writes START makes and reads back
//! (the profile's own, the PDO communication and mapping parameters in CiA 301's
//! disable/re-enable order, the heartbeat producer time, a drive's mode of operation), and for
//! a drive where its controlword, statusword, target and actual position sit in its PDOs.

use std::ops::RangeInclusive;

use super::NodeId;
use super::sdo::Address;

/// The emergency error classes a profile may mark critical, by name, with their codes.
pub const EMCY_CLASSES: [(&str, RangeInclusive<u16>); 11] = [
    ("generic", 0x1000..=0x10FF),
    ("current", 0x2000..=0x2FFF),
    ("voltage", 0x3000..=0x3FFF),
    ("temperature", 0x4000..=0x4FFF),
    ("device_hardware", 0x5000..=0x50FF),
    ("device_software", 0x6000..=0x6FFF),
    ("additional_modules", 0x7000..=0x70FF),
    ("monitoring", 0x8000..=0x8FFF),
    ("external", 0x9000..=0x90FF),
    ("additional_functions", 0xF000..=0xF0FF),
    ("device_specific", 0xFF00..=0xFFFF),
];

/// The CiA 402 mode of operation the bridge runs drives in: cyclic synchronous position.
pub const MODE_CSP: i8 = 8;

/// The CiA 402 objects the bridge drives a drive through.
pub mod objects {
    /// Controlword.
    pub const CONTROLWORD: u16 = 0x6040;
    /// Statusword.
    pub const STATUSWORD: u16 = 0x6041;
    /// Modes of operation.
    pub const MODE_OF_OPERATION: u16 = 0x6060;
    /// Position actual value.
    pub const POSITION_ACTUAL: u16 = 0x6064;
    /// Target position.
    pub const TARGET_POSITION: u16 = 0x607A;
    /// Interpolation time period (sub 1 value, sub 2 index: 10^index s).
    pub const INTERPOLATION_PERIOD: u16 = 0x60C2;
    /// Producer heartbeat time, ms.
    pub const HEARTBEAT_PRODUCER: u16 = 0x1017;
}

/// The CANopen side of a channel map.
#[derive(Clone, Debug, PartialEq)]
pub struct CanopenConfig {
    /// A SYNC goes out on every bus with nodes every this many cycles (0: the bridge produces
    /// no SYNC).
    pub sync_every_cycles: u32,
    /// How long START waits for a node's boot-up before it resets it again, ms.
    pub boot_timeout_ms: u32,
    /// How long an SDO request waits for its answer, ms.
    pub sdo_timeout_ms: u32,
    /// How long a drive may take to reach a state it was commanded to, ms.
    pub state_timeout_ms: u32,
    /// The emergency codes that fault the bridge.
    pub critical_emcy: Vec<RangeInclusive<u16>>,
    /// The nodes, in file order (a device's index in a fault).
    pub nodes: Vec<NodeConfig>,
}

/// One node.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeConfig {
    /// Its name in the profile.
    pub name: String,
    /// Its logical bus.
    pub bus: usize,
    /// Its node id.
    pub id: NodeId,
    /// The heartbeat producer time START gives it, ms.
    pub heartbeat_ms: u16,
    /// Silence after which the bridge faults, ms.
    pub heartbeat_timeout_ms: u32,
    /// START's writes, in order; each is read back.
    pub writes: Vec<ConfigWrite>,
    /// The CiA 402 side of a drive.
    pub drive: Option<DriveConfig>,
}

/// One SDO write START makes (expedited: at most 4 bytes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConfigWrite {
    /// The object.
    pub address: Address,
    /// The value, little-endian in its first `len` bytes.
    pub value: u32,
    /// Its size, 1..=4 bytes.
    pub len: u8,
    /// The bits read back and compared after writing (0: not read back). A COB-ID leaves out
    /// bit 30, which a device may hold set ("no RTR") whatever is written.
    pub compare_mask: u32,
}

/// The bits of a PDO's COB-ID entry a read-back compares: all but bit 30 ("no RTR").
pub const COB_ID_COMPARE_MASK: u32 = !(1 << 30);

impl ConfigWrite {
    /// A write of `len` bytes of `value` to `index:subindex`, read back whole.
    pub fn new(index: u16, subindex: u8, value: u32, len: u8) -> ConfigWrite {
        let compare_mask = if len >= 4 { u32::MAX } else { (1u32 << (8 * u32::from(len))) - 1 };
        ConfigWrite { address: Address { index, subindex }, value, len, compare_mask }
    }

    /// A PDO's COB-ID entry (`value` with bit 31 set: the PDO disabled).
    pub fn cob_id(index: u16, value: u32) -> ConfigWrite {
        ConfigWrite { compare_mask: COB_ID_COMPARE_MASK, ..ConfigWrite::new(index, 1, value, 4) }
    }

    /// The value's bytes.
    pub fn bytes(&self) -> ([u8; 4], usize) {
        (self.value.to_le_bytes(), usize::from(self.len))
    }
}

/// Where a drive's CiA 402 objects sit in its PDOs (byte offsets into the frames).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveConfig {
    /// The channel-map message of its RPDO carrying controlword and target.
    pub rpdo_message: usize,
    /// The controlword's first byte in it (16 bits, little-endian).
    pub controlword_byte: usize,
    /// The target position's first byte in it (32 bits, signed, little-endian).
    pub target_byte: usize,
    /// The channel-map message of its TPDO carrying statusword and actual position.
    pub tpdo_message: usize,
    /// The statusword's first byte in it.
    pub statusword_byte: usize,
    /// The position actual value's first byte in it.
    pub actual_byte: usize,
    /// How fast the bridge brings a drive's target from where it stands back to the cueing's
    /// after it is enabled (the rejoin), counts per second.
    pub rejoin_velocity_counts_per_s: f64,
    /// The rejoin's acceleration, counts per second squared.
    pub rejoin_acceleration_counts_per_s2: f64,
}

impl CanopenConfig {
    /// Is `code` an emergency of a critical class?
    pub fn is_critical(&self, code: u16) -> bool {
        self.critical_emcy.iter().any(|range| range.contains(&code))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_reads_back_the_bytes_it_wrote_and_a_cob_id_all_but_its_rtr_bit() {
        let masks = [1, 2, 3, 4].map(|len| ConfigWrite::new(0x1017, 0, 0x1234_5678, len).compare_mask);
        assert_eq!(masks, [0xFF, 0xFFFF, 0xFF_FFFF, 0xFFFF_FFFF]);
        let heartbeat = ConfigWrite::new(objects::HEARTBEAT_PRODUCER, 0, 100, 2);
        assert_eq!(heartbeat.address, Address { index: 0x1017, subindex: 0 });
        assert_eq!(heartbeat.bytes(), ([100, 0, 0, 0], 2));
        let disabled = ConfigWrite::cob_id(0x1400, 0x8000_0215);
        assert_eq!(disabled.address, Address { index: 0x1400, subindex: 1 });
        assert_eq!((disabled.value, disabled.len, disabled.compare_mask), (0x8000_0215, 4, 0xBFFF_FFFF));
        assert_eq!(disabled.bytes(), ([0x15, 0x02, 0x00, 0x80], 4));
    }

    #[test]
    fn an_emergency_is_critical_when_its_class_is_marked() {
        let class = |name: &str| EMCY_CLASSES.iter().find(|(n, _)| *n == name).unwrap().1.clone();
        let config = CanopenConfig {
            sync_every_cycles: 1,
            boot_timeout_ms: 1000,
            sdo_timeout_ms: 100,
            state_timeout_ms: 500,
            critical_emcy: vec![class("current"), class("device_specific")],
            nodes: Vec::new(),
        };
        assert!(config.is_critical(0x2310), "overcurrent");
        assert!(config.is_critical(0x2000) && config.is_critical(0x2FFF) && config.is_critical(0xFFFF));
        assert!(!config.is_critical(0x4210), "over-temperature is not marked");
        assert!(!config.is_critical(0x1FFF) && !config.is_critical(0x3000) && !config.is_critical(0));
    }
}
