//! CANopen (CiA 301), the subset a rig's bridge and its technician need, pure: the predefined
//! connection set's identifiers ([`Service::of`]), NMT commands and states, heartbeat and
//! boot-up, SYNC and EMCY, each frame named and decoded ([`describe`]), and the SDO client in
//! [`sdo`] with the basic data types in [`value`]; and the device's side, a node played from
//! its profile in [`device`] (what `hilbridge emulate` and the tests put opposite the master).
//! No socket, no clock: the caller sends the frames and feeds back what it receives.
//!
//! Written here rather than taken from `canopen-rs` (0.6.1, evaluated; README "CANopen"): its
//! SDO client accepts a response for another object than the one asked for, reports its own
//! protocol errors as if the server had aborted, bounds segmented transfers to 32 bytes and
//! names 11 of CiA 301's 31 abort codes.

pub mod cia402;
pub mod config;
pub mod device;
pub mod eds;
pub mod remap;
pub mod sdo;
pub mod value;

use std::fmt;

use crate::frame::{CanId, Frame};

/// The highest node id (1..=127).
pub const MAX_NODE_ID: u8 = 127;

/// A node id, 1..=127.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId(u8);

impl NodeId {
    /// The node id, or `None` outside 1..=127.
    pub fn new(id: u8) -> Option<NodeId> {
        (1..=MAX_NODE_ID).contains(&id).then_some(NodeId(id))
    }

    /// The number.
    pub fn get(self) -> u8 {
        self.0
    }

    /// Every node id, 1 to 127.
    pub fn all() -> impl Iterator<Item = NodeId> {
        (1..=MAX_NODE_ID).map(NodeId)
    }
}

impl fmt::Display for NodeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// What a frame of the predefined connection set is, from its 11-bit identifier.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Service {
    /// 0x000: network management, master to nodes.
    Nmt,
    /// 0x080: the SYNC object.
    Sync,
    /// 0x081 + node: an emergency.
    Emcy(NodeId),
    /// 0x100: the TIME object.
    Time,
    /// 0x180/0x280/0x380/0x480 + node: transmit PDO 1..=4 of the node.
    Tpdo(u8, NodeId),
    /// 0x200/0x300/0x400/0x500 + node: receive PDO 1..=4 of the node.
    Rpdo(u8, NodeId),
    /// 0x580 + node: an SDO response from the node's server.
    SdoResponse(NodeId),
    /// 0x600 + node: an SDO request to the node's server.
    SdoRequest(NodeId),
    /// 0x700 + node: heartbeat, boot-up or node guarding.
    Heartbeat(NodeId),
    /// 0x7E4/0x7E5: layer setting services.
    Lss,
}

impl Service {
    /// The service of a standard identifier, `None` for one outside the predefined set (and
    /// for every extended id).
    pub fn of(id: CanId) -> Option<Service> {
        let CanId::Standard(raw) = id else { return None };
        let node = NodeId::new((raw & 0x7F) as u8);
        Some(match (raw & 0x780, raw) {
            (_, 0x000) => Service::Nmt,
            (_, 0x080) => Service::Sync,
            (_, 0x100) => Service::Time,
            (_, 0x7E4 | 0x7E5) => Service::Lss,
            (0x080, _) => Service::Emcy(node?),
            (0x180 | 0x280 | 0x380 | 0x480, _) => Service::Tpdo((raw >> 8) as u8, node?),
            (0x200 | 0x300 | 0x400 | 0x500, _) => Service::Rpdo(((raw >> 8) - 1) as u8, node?),
            (0x580, _) => Service::SdoResponse(node?),
            (0x600, _) => Service::SdoRequest(node?),
            (0x700, _) => Service::Heartbeat(node?),
            _ => return None,
        })
    }
}

/// The identifier of a node's service.
pub fn cob_id(base: u16, node: NodeId) -> CanId {
    CanId::Standard(base + u16::from(node.get()))
}

/// An NMT node-control command (CiA 301 7.2.8.3.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NmtCommand {
    /// Start remote node: to OPERATIONAL.
    Start,
    /// Stop remote node: to STOPPED.
    Stop,
    /// Enter PRE-OPERATIONAL.
    PreOperational,
    /// Reset node (application and communication).
    ResetNode,
    /// Reset communication.
    ResetCommunication,
}

impl NmtCommand {
    /// Every command.
    pub const ALL: [NmtCommand; 5] = [
        NmtCommand::Start,
        NmtCommand::Stop,
        NmtCommand::PreOperational,
        NmtCommand::ResetNode,
        NmtCommand::ResetCommunication,
    ];

    /// The command specifier byte.
    pub fn specifier(self) -> u8 {
        match self {
            NmtCommand::Start => 0x01,
            NmtCommand::Stop => 0x02,
            NmtCommand::PreOperational => 0x80,
            NmtCommand::ResetNode => 0x81,
            NmtCommand::ResetCommunication => 0x82,
        }
    }

    fn from_specifier(byte: u8) -> Option<NmtCommand> {
        NmtCommand::ALL.into_iter().find(|c| c.specifier() == byte)
    }

    /// The frame that commands `node` (`None`: every node).
    pub fn frame(self, node: Option<NodeId>) -> Frame {
        let target = node.map_or(0, NodeId::get);
        Frame::classic(CanId::Standard(0x000), &[self.specifier(), target]).expect("two bytes")
    }

    /// The command's name, as the `nmt` subcommand takes it.
    pub fn name(self) -> &'static str {
        match self {
            NmtCommand::Start => "start",
            NmtCommand::Stop => "stop",
            NmtCommand::PreOperational => "preop",
            NmtCommand::ResetNode => "reset",
            NmtCommand::ResetCommunication => "reset-comm",
        }
    }
}

/// A node's NMT state, as its heartbeat gives it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NmtState {
    /// The boot-up message (after a reset, before PRE-OPERATIONAL).
    BootUp,
    /// STOPPED.
    Stopped,
    /// OPERATIONAL.
    Operational,
    /// PRE-OPERATIONAL.
    PreOperational,
}

impl NmtState {
    /// The state of a heartbeat's byte (the node-guarding toggle, bit 7, left out).
    pub fn of_heartbeat(byte: u8) -> Option<NmtState> {
        match byte & 0x7F {
            0x00 => Some(NmtState::BootUp),
            0x04 => Some(NmtState::Stopped),
            0x05 => Some(NmtState::Operational),
            0x7F => Some(NmtState::PreOperational),
            _ => None,
        }
    }

    /// The heartbeat byte of the state.
    pub fn heartbeat_byte(self) -> u8 {
        match self {
            NmtState::BootUp => 0x00,
            NmtState::Stopped => 0x04,
            NmtState::Operational => 0x05,
            NmtState::PreOperational => 0x7F,
        }
    }
}

impl fmt::Display for NmtState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            NmtState::BootUp => "boot-up",
            NmtState::Stopped => "stopped",
            NmtState::Operational => "operational",
            NmtState::PreOperational => "pre-operational",
        })
    }
}

/// An emergency message (CiA 301 7.2.7.3.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Emergency {
    /// The emergency error code (0x0000: error reset or no error).
    pub code: u16,
    /// The error register (object 0x1001).
    pub register: u8,
    /// The manufacturer-specific error field.
    pub manufacturer: [u8; 5],
}

impl Emergency {
    /// The emergency in an EMCY frame's data, `None` unless it holds the 8 bytes.
    pub fn decode(data: &[u8]) -> Option<Emergency> {
        let data: &[u8; 8] = data.try_into().ok()?;
        let mut manufacturer = [0; 5];
        manufacturer.copy_from_slice(&data[3..]);
        Some(Emergency { code: u16::from_le_bytes([data[0], data[1]]), register: data[2], manufacturer })
    }

    /// The frame's data.
    pub fn encode(&self) -> [u8; 8] {
        let [low, high] = self.code.to_le_bytes();
        let m = self.manufacturer;
        [low, high, self.register, m[0], m[1], m[2], m[3], m[4]]
    }

    /// The class of the error code, CiA 301 table 21 (the code's high byte, or its high nibble).
    pub fn class(&self) -> &'static str {
        error_class(self.code)
    }
}

/// CiA 301's name for the class of an emergency error code.
pub fn error_class(code: u16) -> &'static str {
    match code {
        0x0000..=0x00FF => "error reset or no error",
        0x8110 => "communication: CAN overrun (objects lost)",
        0x8120 => "communication: CAN in error passive mode",
        0x8130 => "communication: life guard or heartbeat error",
        0x8140 => "communication: recovered from bus off",
        0x8150 => "communication: CAN-ID collision",
        0x8210 => "protocol: PDO not processed due to length error",
        0x8220 => "protocol: PDO length exceeded",
        0x8240 => "protocol: unexpected SYNC data length",
        0x8250 => "protocol: RPDO timeout",
        _ => match code >> 8 {
            0x10 => "generic error",
            0x20..=0x2F => "current",
            0x30..=0x3F => "voltage",
            0x40..=0x4F => "temperature",
            0x50 => "device hardware",
            0x60..=0x6F => "device software",
            0x70 => "additional modules",
            0x80 | 0x83..=0x8F => "monitoring",
            0x81 => "monitoring: communication",
            0x82 => "monitoring: protocol error",
            0x90 => "external error",
            0xF0 => "additional functions",
            0xFF => "device specific",
            _ => "reserved",
        },
    }
}

/// A frame named and decoded as CANopen, `None` for an id outside the predefined connection set
/// (PDOs are named; their contents are the channel map's to decode).
pub fn describe(frame: &Frame) -> Option<String> {
    let data = frame.data();
    Some(match Service::of(frame.id())? {
        Service::Nmt => match (data, data.first().copied().and_then(NmtCommand::from_specifier)) {
            ([_, 0], Some(command)) => format!("NMT {} all nodes", command.name()),
            ([_, node], Some(command)) => format!("NMT {} node {node}", command.name()),
            _ => "NMT (malformed)".to_owned(),
        },
        Service::Sync => match data {
            [] => "SYNC".to_owned(),
            [counter] => format!("SYNC counter {counter}"),
            _ => "SYNC (malformed)".to_owned(),
        },
        Service::Emcy(node) => match Emergency::decode(data) {
            Some(e) => {
                format!("EMCY node {node}: error {:04X} ({}), register {:02X}", e.code, e.class(), e.register)
            }
            None => format!("EMCY node {node} (malformed)"),
        },
        Service::Time => "TIME".to_owned(),
        Service::Tpdo(n, node) => format!("TPDO{n} node {node}"),
        Service::Rpdo(n, node) => format!("RPDO{n} node {node}"),
        Service::SdoRequest(node) => format!("SDO request to node {node}: {}", sdo::describe_request(data)),
        Service::SdoResponse(node) => {
            format!("SDO response from node {node}: {}", sdo::describe_response(data))
        }
        Service::Heartbeat(node) => match data {
            [byte] => match NmtState::of_heartbeat(*byte) {
                Some(NmtState::BootUp) => format!("boot-up node {node}"),
                Some(state) => format!("heartbeat node {node}: {state}"),
                None => format!("heartbeat node {node}: state {byte:02X} (unknown)"),
            },
            [] => format!("node guarding request node {node}"),
            _ => format!("heartbeat node {node} (malformed)"),
        },
        Service::Lss => "LSS".to_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(text: &str) -> Frame {
        crate::candump::parse_compact(text).unwrap()
    }

    #[test]
    fn the_predefined_connection_set_names_every_service() {
        let node = |n| NodeId::new(n).unwrap();
        let cases = [
            (0x000, Some(Service::Nmt)),
            (0x080, Some(Service::Sync)),
            (0x085, Some(Service::Emcy(node(5)))),
            (0x100, Some(Service::Time)),
            (0x185, Some(Service::Tpdo(1, node(5)))),
            (0x205, Some(Service::Rpdo(1, node(5)))),
            (0x285, Some(Service::Tpdo(2, node(5)))),
            (0x305, Some(Service::Rpdo(2, node(5)))),
            (0x4FF, Some(Service::Tpdo(4, node(127)))),
            (0x501, Some(Service::Rpdo(4, node(1)))),
            (0x585, Some(Service::SdoResponse(node(5)))),
            (0x605, Some(Service::SdoRequest(node(5)))),
            (0x77F, Some(Service::Heartbeat(node(127)))),
            (0x7E5, Some(Service::Lss)),
            (0x700, None),
            (0x180, None),
            (0x680, None),
            (0x7F0, None),
        ];
        for (id, service) in cases {
            assert_eq!(Service::of(CanId::Standard(id)), service, "{id:03X}");
        }
        assert_eq!(Service::of(CanId::Extended(0x605)), None);
    }

    #[test]
    fn nmt_heartbeat_sync_and_emcy_frames_are_named() {
        assert_eq!(NmtCommand::Start.frame(NodeId::new(5)).to_string(), "000#0105");
        assert_eq!(NmtCommand::ResetCommunication.frame(None).to_string(), "000#8200");
        assert_eq!(describe(&frame("000#0105")).unwrap(), "NMT start node 5");
        assert_eq!(describe(&frame("000#8100")).unwrap(), "NMT reset all nodes");
        assert_eq!(describe(&frame("000#0905")).unwrap(), "NMT (malformed)");
        assert_eq!(describe(&frame("080#")).unwrap(), "SYNC");
        assert_eq!(describe(&frame("080#07")).unwrap(), "SYNC counter 7");
        assert_eq!(describe(&frame("705#00")).unwrap(), "boot-up node 5");
        assert_eq!(describe(&frame("705#05")).unwrap(), "heartbeat node 5: operational");
        assert_eq!(describe(&frame("705#FF")).unwrap(), "heartbeat node 5: pre-operational");
        assert_eq!(describe(&frame("705#04")).unwrap(), "heartbeat node 5: stopped");
        assert_eq!(
            describe(&frame("085#1023110000000000")).unwrap(),
            "EMCY node 5: error 2310 (current), register 11"
        );
        assert_eq!(
            describe(&frame("085#3081110000000000")).unwrap(),
            "EMCY node 5: error 8130 (communication: life guard or heartbeat error), register 11"
        );
        assert_eq!(describe(&frame("085#0000")).unwrap(), "EMCY node 5 (malformed)");
        assert_eq!(describe(&frame("185#0102")).unwrap(), "TPDO1 node 5");
        assert_eq!(describe(&frame("7F0#00")), None);
    }

    #[test]
    fn an_emergency_encodes_back_to_its_frame() {
        let data = [0x10, 0x42, 0x09, 1, 2, 3, 4, 5];
        let emergency = Emergency::decode(&data).unwrap();
        assert_eq!((emergency.code, emergency.register, emergency.class()), (0x4210, 0x09, "temperature"));
        assert_eq!(emergency.encode(), data);
        assert_eq!(error_class(0x0000), "error reset or no error");
        assert_eq!(error_class(0xFF01), "device specific");
    }

    #[test]
    fn node_ids_nmt_commands_and_states_round_trip_through_their_bytes() {
        assert_eq!(
            [0, 1, 127, 128].map(|n| NodeId::new(n).map(NodeId::get)),
            [None, Some(1), Some(127), None]
        );
        let all: Vec<u8> = NodeId::all().map(NodeId::get).collect();
        assert_eq!((all.len(), all[0], all[126]), (127, 1, 127));
        assert_eq!(NodeId::new(42).unwrap().to_string(), "42");
        assert_eq!(cob_id(0x600, NodeId::new(5).unwrap()), CanId::Standard(0x605));
        assert_eq!(NmtCommand::ALL.map(NmtCommand::specifier), [0x01, 0x02, 0x80, 0x81, 0x82]);
        assert_eq!(NmtCommand::ALL.map(NmtCommand::name), ["start", "stop", "preop", "reset", "reset-comm"]);
        for command in NmtCommand::ALL {
            assert_eq!(NmtCommand::from_specifier(command.specifier()), Some(command));
        }
        assert_eq!(NmtCommand::from_specifier(0x03), None);
        let states = [NmtState::BootUp, NmtState::Stopped, NmtState::Operational, NmtState::PreOperational];
        assert_eq!(states.map(NmtState::heartbeat_byte), [0x00, 0x04, 0x05, 0x7F]);
        for state in states {
            assert_eq!(NmtState::of_heartbeat(state.heartbeat_byte()), Some(state));
            assert_eq!(NmtState::of_heartbeat(state.heartbeat_byte() | 0x80), Some(state), "the toggle bit");
        }
        assert_eq!([0x01, 0x06, 0x7E].map(NmtState::of_heartbeat), [None, None, None]);
        assert_eq!(states.map(|s| s.to_string()), ["boot-up", "stopped", "operational", "pre-operational"]);
    }

    #[test]
    fn every_emergency_class_of_cia_301_is_named() {
        let classes = [
            (0x00FF, "error reset or no error"),
            (0x1000, "generic error"),
            (0x2310, "current"),
            (0x2F00, "current"),
            (0x3210, "voltage"),
            (0x4310, "temperature"),
            (0x5000, "device hardware"),
            (0x6100, "device software"),
            (0x7000, "additional modules"),
            (0x8000, "monitoring"),
            (0x8110, "communication: CAN overrun (objects lost)"),
            (0x8120, "communication: CAN in error passive mode"),
            (0x8140, "communication: recovered from bus off"),
            (0x8150, "communication: CAN-ID collision"),
            (0x8100, "monitoring: communication"),
            (0x8210, "protocol: PDO not processed due to length error"),
            (0x8220, "protocol: PDO length exceeded"),
            (0x8240, "protocol: unexpected SYNC data length"),
            (0x8250, "protocol: RPDO timeout"),
            (0x8200, "monitoring: protocol error"),
            (0x8311, "monitoring"),
            (0x8F00, "monitoring"),
            (0x9000, "external error"),
            (0xF001, "additional functions"),
            (0xFF00, "device specific"),
            (0x0100, "reserved"),
            (0x5100, "reserved"),
            (0xA000, "reserved"),
        ];
        for (code, class) in classes {
            assert_eq!(error_class(code), class, "{code:04X}");
        }
    }

    #[test]
    fn every_other_service_is_named_and_a_malformed_frame_says_so() {
        let named = [
            ("100#", "TIME"),
            ("7E4#", "LSS"),
            ("305#0102", "RPDO2 node 5"),
            ("605#40181001", "SDO request to node 5: (malformed)"),
            ("605#4018100100000000", "SDO request to node 5: initiate upload 1018:01"),
            ("585#6017100000000000", "SDO response from node 5: download 1017:00 acknowledged"),
            ("705#", "node guarding request node 5"),
            ("705#85", "heartbeat node 5: operational"),
            ("705#03", "heartbeat node 5: state 03 (unknown)"),
            ("705#0505", "heartbeat node 5 (malformed)"),
            ("080#0102", "SYNC (malformed)"),
            ("000#01", "NMT (malformed)"),
        ];
        for (text, said) in named {
            assert_eq!(describe(&frame(text)).as_deref(), Some(said), "{text}");
        }
        assert_eq!(describe(&Frame::classic(CanId::Extended(0x605), &[]).unwrap()), None);
    }
}
