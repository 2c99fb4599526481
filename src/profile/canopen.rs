//! Stage two of a channel map's `[canopen]` and `[[canopen_node]]` sections: every node on a
//! bus of the map with a unique id, its heartbeat, its SDO writes typed and in range, each PDO a
//! message of the map (its id the PDO's COB-ID, its direction the PDO's, its mapping fitting its
//! length), a drive's CiA 402 objects where the bridge can find them; then START's writes in
//! CiA 301's order (each PDO disabled, mapped, enabled), into [`CanopenConfig`].

use toml::Spanned;

use super::ChannelMap;
use super::compile::Compiler;
use super::raw::{Direction, RawCanopen, RawCanopenNode, RawPdo, RawSdoWrite};
use crate::canopen::config::{
    CanopenConfig, ConfigWrite, DriveConfig, EMCY_CLASSES, MODE_CSP, NodeConfig, objects,
};
use crate::canopen::value::DataType;
use crate::canopen::{NodeId, sdo::Address};
use crate::frame::CanId;

/// The most nodes one profile runs (a device layer's fault names one of 64).
const MAX_NODES: usize = 64;

/// Whether a PDO is the node's transmit (its inputs) or receive (the bridge's outputs) PDO.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PdoKind {
    Transmit,
    Receive,
}

impl PdoKind {
    fn key(self) -> &'static str {
        match self {
            PdoKind::Transmit => "tpdo",
            PdoKind::Receive => "rpdo",
        }
    }

    /// The communication and mapping parameters' first index, and the default COB-ID base of
    /// PDO 1 (PDOs 1..=4 of the predefined connection set).
    fn indices(self) -> (u16, u16, u16) {
        match self {
            PdoKind::Transmit => (0x1800, 0x1A00, 0x180),
            PdoKind::Receive => (0x1400, 0x1600, 0x200),
        }
    }

    fn direction(self) -> Direction {
        match self {
            PdoKind::Transmit => Direction::FromRig,
            PdoKind::Receive => Direction::ToRig,
        }
    }
}

/// One mapped object of a PDO.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Mapped {
    address: Address,
    bits: u8,
}

impl Mapped {
    fn entry(self) -> u32 {
        (u32::from(self.address.index) << 16) | (u32::from(self.address.subindex) << 8) | u32::from(self.bits)
    }
}

/// A PDO as compiled: its message and where each object sits.
struct CompiledPdo {
    message: usize,
    mapped: Vec<Mapped>,
}

impl CompiledPdo {
    /// The first byte of `index:00`, if it is mapped with `bits` bits at a byte boundary.
    fn byte_of(&self, index: u16, bits: u8) -> Option<usize> {
        let mut at = 0usize;
        for mapped in &self.mapped {
            if mapped.address.index == index && mapped.address.subindex == 0 && mapped.bits == bits {
                return at.is_multiple_of(8).then_some(at / 8);
            }
            at += usize::from(mapped.bits);
        }
        None
    }
}

impl Compiler<'_> {
    /// The `[canopen]` section and every `[[canopen_node]]`, checked against `map`.
    pub(super) fn compile_canopen(
        &mut self,
        section: Option<&Spanned<RawCanopen>>,
        nodes: &[Spanned<RawCanopenNode>],
        map: &ChannelMap,
    ) -> Option<CanopenConfig> {
        if nodes.is_empty() {
            if let Some(section) = section {
                let hint = Some("describe the devices with [[canopen_node]] tables".to_owned());
                self.report(
                    section.span(),
                    "canopen",
                    "a [canopen] section without any [[canopen_node]]",
                    hint,
                );
            }
            return None;
        }
        let default = RawCanopen::default();
        let raw = section.map_or(&default, |s| s.get_ref());
        let mut config = CanopenConfig {
            sync_every_cycles: self.whole(&raw.sync_every_cycles, "canopen.sync_every_cycles", 0..=10_000, 1),
            boot_timeout_ms: self.whole(&raw.boot_timeout_ms, "canopen.boot_timeout_ms", 10..=600_000, 2000),
            sdo_timeout_ms: self.whole(&raw.sdo_timeout_ms, "canopen.sdo_timeout_ms", 1..=60_000, 100),
            state_timeout_ms: self.whole(&raw.state_timeout_ms, "canopen.state_timeout_ms", 1..=60_000, 500),
            critical_emcy: self.critical_classes(raw.critical_emcy.as_deref()),
            nodes: Vec::new(),
        };
        if nodes.len() > MAX_NODES {
            let message = format!("{} nodes, more than the {MAX_NODES} a profile runs", nodes.len());
            self.report(nodes[MAX_NODES].span(), "canopen_node", message, None);
        }
        self.refuse_repeated_nodes(nodes);
        for node in nodes.iter().take(MAX_NODES) {
            if let Some(node) = self.compile_node(node, map) {
                config.nodes.push(node);
            }
        }
        Some(config)
    }

    /// Two nodes with one name, or with one id on one bus.
    fn refuse_repeated_nodes(&mut self, nodes: &[Spanned<RawCanopenNode>]) {
        for (n, node) in nodes.iter().enumerate() {
            let node = node.get_ref();
            let path = format!("canopen_node[{}]", node.name.get_ref());
            let earlier = nodes[..n].iter().map(|e| e.get_ref());
            if let Some(other) = earlier.clone().find(|e| e.name.get_ref() == node.name.get_ref()) {
                let message = format!("a second node named '{}'", other.name.get_ref());
                self.report(node.name.span(), format!("{path}.name"), message, None);
            }
            let same_place = |e: &&RawCanopenNode| {
                e.bus.get_ref() == node.bus.get_ref() && e.node_id.get_ref() == node.node_id.get_ref()
            };
            if let Some(other) = earlier.clone().find(same_place) {
                let message = format!(
                    "node id {} is node '{}' already on this bus",
                    node.node_id.get_ref(),
                    other.name.get_ref()
                );
                self.report(node.node_id.span(), format!("{path}.node_id"), message, None);
            }
        }
    }

    /// A whole number within `range`, `default` when absent.
    fn whole(
        &mut self,
        value: &Option<Spanned<i64>>,
        key: &str,
        range: std::ops::RangeInclusive<u32>,
        default: u32,
    ) -> u32 {
        let Some(value) = value else { return default };
        let v = *value.get_ref();
        match u32::try_from(v).ok().filter(|v| range.contains(v)) {
            Some(v) => v,
            None => {
                let message = format!("{v} is not between {} and {}", range.start(), range.end());
                self.report(value.span(), key, message, None);
                default
            }
        }
    }

    fn critical_classes(&mut self, names: Option<&[Spanned<String>]>) -> Vec<std::ops::RangeInclusive<u16>> {
        let Some(names) = names else { return EMCY_CLASSES.iter().map(|(_, r)| r.clone()).collect() };
        let mut ranges = Vec::new();
        for name in names {
            match EMCY_CLASSES.iter().find(|(n, _)| n == name.get_ref()) {
                Some((_, range)) => ranges.push(range.clone()),
                None => {
                    let known: Vec<&str> = EMCY_CLASSES.iter().map(|(n, _)| *n).collect();
                    let message = format!("'{}' is not an emergency error class", name.get_ref());
                    self.report(
                        name.span(),
                        "canopen.critical_emcy",
                        message,
                        Some(format!("one of {}", known.join(", "))),
                    );
                }
            }
        }
        ranges
    }

    fn compile_node(&mut self, spanned: &Spanned<RawCanopenNode>, map: &ChannelMap) -> Option<NodeConfig> {
        let raw = spanned.get_ref();
        let name = raw.name.get_ref().clone();
        let path = format!("canopen_node[{name}]");
        let bus = map.buses.iter().position(|b| &b.name == raw.bus.get_ref());
        if bus.is_none() {
            let known: Vec<&str> = map.buses.iter().map(|b| b.name.as_str()).collect();
            let message = format!("no bus named '{}'", raw.bus.get_ref());
            self.report(
                raw.bus.span(),
                format!("{path}.bus"),
                message,
                Some(format!("one of {}", known.join(", "))),
            );
        }
        let id = self.node_id(&raw.node_id, &path);
        let drive = self.node_kind(raw, &path)?;
        let heartbeat_ms =
            self.whole(&Some(raw.heartbeat_ms.clone()), &format!("{path}.heartbeat_ms"), 1..=65_535, 100);
        let timeout_default = 3 * heartbeat_ms;
        let timeout_key = format!("{path}.heartbeat_timeout_ms");
        let heartbeat_timeout_ms =
            self.whole(&raw.heartbeat_timeout_ms, &timeout_key, 1..=600_000, timeout_default);
        if heartbeat_timeout_ms <= heartbeat_ms
            && let Some(value) = &raw.heartbeat_timeout_ms
        {
            let hint = Some(format!("give the node more than its {heartbeat_ms} ms period, 2 to 3 times it"));
            self.report(
                value.span(),
                timeout_key,
                format!("{heartbeat_timeout_ms} ms is not longer than heartbeat_ms"),
                hint,
            );
        }
        let mut writes = self.sdo_writes(&raw.sdo, &path);
        let (bus, id) = (bus?, id?);
        let tpdos = self.pdos(&raw.tpdo, PdoKind::Transmit, map, bus, id, &path, &mut writes);
        let rpdos = self.pdos(&raw.rpdo, PdoKind::Receive, map, bus, id, &path, &mut writes);
        writes.push(ConfigWrite::new(objects::HEARTBEAT_PRODUCER, 0, heartbeat_ms, 2));
        let every_pdo = tpdos.len() == raw.tpdo.len() && rpdos.len() == raw.rpdo.len();
        let drive = match drive {
            true if !every_pdo => return None,
            true => {
                writes.push(ConfigWrite::new(objects::MODE_OF_OPERATION, 0, MODE_CSP as u32, 1));
                Some(self.drive(spanned, &tpdos, &rpdos, &path)?)
            }
            false => None,
        };
        Some(NodeConfig {
            name,
            bus,
            id,
            heartbeat_ms: heartbeat_ms as u16,
            heartbeat_timeout_ms,
            writes,
            drive,
        })
    }

    fn node_id(&mut self, value: &Spanned<i64>, path: &str) -> Option<NodeId> {
        let id = u8::try_from(*value.get_ref()).ok().and_then(NodeId::new);
        if id.is_none() {
            let message = format!("{} is not a node id", value.get_ref());
            self.report(value.span(), format!("{path}.node_id"), message, Some("1 to 127".into()));
        }
        id
    }

    /// True for a drive, false for an I/O module; `None` (reported) for anything else, or a
    /// drive's keys on an I/O module.
    fn node_kind(&mut self, raw: &RawCanopenNode, path: &str) -> Option<bool> {
        match raw.kind.get_ref().as_str() {
            "drive" => Some(true),
            "io" => {
                for (key, value) in [
                    ("rejoin_velocity_counts_per_s", &raw.rejoin_velocity_counts_per_s),
                    ("rejoin_acceleration_counts_per_s2", &raw.rejoin_acceleration_counts_per_s2),
                ] {
                    if let Some(value) = value {
                        let hint = Some("only a drive (kind = \"drive\") rejoins".to_owned());
                        self.report(
                            value.span(),
                            format!("{path}.{key}"),
                            "an I/O module takes no rejoin",
                            hint,
                        );
                    }
                }
                Some(false)
            }
            other => {
                let message = format!("'{other}' is not a device kind");
                let hint = Some("\"io\" (CiA 401) or \"drive\" (CiA 402)".to_owned());
                self.report(raw.kind.span(), format!("{path}.kind"), message, hint);
                None
            }
        }
    }

    fn sdo_writes(&mut self, raw: &[Spanned<RawSdoWrite>], path: &str) -> Vec<ConfigWrite> {
        let mut writes = Vec::new();
        for (n, spanned) in raw.iter().enumerate() {
            let write = spanned.get_ref();
            let key = format!("{path}.sdo[{n}]");
            let Some(address) = self.address(&write.object, &format!("{key}.object")) else { continue };
            let data_type = match DataType::from_name(write.data_type.get_ref()) {
                Ok(t) if t.size().is_some_and(|size| size <= 4) => t,
                Ok(t) => {
                    let hint = Some(
                        "START writes expedited (at most 4 bytes): u8, i8, u16, i16, u32, i32, f32, bool"
                            .into(),
                    );
                    self.report(
                        write.data_type.span(),
                        format!("{key}.data_type"),
                        format!("{} is larger than 4 bytes", t.name()),
                        hint,
                    );
                    continue;
                }
                Err(why) => {
                    self.report(write.data_type.span(), format!("{key}.data_type"), why.0, None);
                    continue;
                }
            };
            let text = match write.value.get_ref() {
                toml::Value::Integer(v) => v.to_string(),
                toml::Value::Float(v) => v.to_string(),
                toml::Value::Boolean(v) => u8::from(*v).to_string(),
                toml::Value::String(v) => v.clone(),
                other => other.to_string(),
            };
            match data_type.encode(&text) {
                Ok(bytes) => {
                    let mut value = [0u8; 4];
                    value[..bytes.len()].copy_from_slice(&bytes);
                    let write = ConfigWrite::new(
                        address.index,
                        address.subindex,
                        u32::from_le_bytes(value),
                        bytes.len() as u8,
                    );
                    writes.push(write);
                }
                Err(why) => self.report(write.value.span(), format!("{key}.value"), why.0, None),
            }
        }
        writes
    }

    /// `0xINDEX:SUB` (hexadecimal, the `0x` optional).
    fn address(&mut self, text: &Spanned<String>, key: &str) -> Option<Address> {
        let parsed = parse_address(text.get_ref());
        if parsed.is_none() {
            let message = format!("'{}' is not an object address", text.get_ref());
            self.report(text.span(), key, message, Some("0xINDEX:SUB in hexadecimal, as 0x6040:00".into()));
        }
        parsed
    }

    #[allow(clippy::too_many_arguments)]
    fn pdos(
        &mut self,
        raw: &[Spanned<RawPdo>],
        kind: PdoKind,
        map: &ChannelMap,
        bus: usize,
        node: NodeId,
        path: &str,
        writes: &mut Vec<ConfigWrite>,
    ) -> Vec<CompiledPdo> {
        let mut compiled = Vec::new();
        for spanned in raw {
            let pdo = spanned.get_ref();
            let key = format!("{path}.{}[{}]", kind.key(), pdo.number.get_ref());
            let Some(number) = u16::try_from(*pdo.number.get_ref()).ok().filter(|n| (1..=512).contains(n))
            else {
                self.report(pdo.number.span(), format!("{key}.number"), "must be between 1 and 512", None);
                continue;
            };
            let Some(message) = self.pdo_message(pdo, kind, map, bus, node, number, &key) else { continue };
            let mapped = self.mapping(&pdo.objects, map.messages[message].dlc, &key);
            let transmission =
                self.whole(&pdo.transmission_type, &format!("{key}.transmission_type"), 0..=255, 1);
            let (comm, mapping, _) = kind.indices();
            let (comm, mapping) = (comm + number - 1, mapping + number - 1);
            let cob = map.messages[message].id.raw();
            writes.push(ConfigWrite::cob_id(comm, cob | 1 << 31));
            writes.push(ConfigWrite::new(comm, 2, transmission, 1));
            writes.push(ConfigWrite::new(mapping, 0, 0, 1));
            for (sub, object) in mapped.iter().enumerate() {
                writes.push(ConfigWrite::new(mapping, sub as u8 + 1, object.entry(), 4));
            }
            writes.push(ConfigWrite::new(mapping, 0, mapped.len() as u32, 1));
            writes.push(ConfigWrite::cob_id(comm, cob));
            compiled.push(CompiledPdo { message, mapped });
        }
        compiled
    }

    /// The message a PDO is: named, on the node's bus, in the PDO's direction, its id the
    /// PDO's COB-ID (PDOs 1..=4 default to the predefined connection set's).
    #[allow(clippy::too_many_arguments)]
    fn pdo_message(
        &mut self,
        pdo: &RawPdo,
        kind: PdoKind,
        map: &ChannelMap,
        bus: usize,
        node: NodeId,
        number: u16,
        key: &str,
    ) -> Option<usize> {
        let name = pdo.message.get_ref();
        let span = pdo.message.span();
        let key = format!("{key}.message");
        let Some(index) = map.messages.iter().position(|m| &m.name == name) else {
            self.report(span, key, format!("no message named '{name}'"), None);
            return None;
        };
        let message = &map.messages[index];
        let (_, _, base) = kind.indices();
        let expected = (number <= 4).then(|| base + 0x100 * (number - 1) + u16::from(node.get()));
        let problem = if message.bus != bus {
            Some((
                format!("message '{name}' is on bus {}, not the node's", map.buses[message.bus].name),
                None,
            ))
        } else if message.direction != kind.direction() {
            let hint = match kind {
                PdoKind::Transmit => "a TPDO is the node's input to the bridge: direction = \"from_rig\"",
                PdoKind::Receive => "an RPDO is the bridge's output to the node: direction = \"to_rig\"",
            };
            Some((format!("message '{name}' travels the other way"), Some(hint.to_owned())))
        } else if message.id.is_extended() {
            Some((
                format!("message '{name}' has a 29-bit id"),
                Some("a PDO here has an 11-bit COB-ID".into()),
            ))
        } else if kind == PdoKind::Receive && message.period_ms.is_none() {
            let hint = "give it period_ms, the cycle's period, so that it follows each SYNC";
            Some((format!("message '{name}' has no period_ms"), Some(hint.to_owned())))
        } else {
            expected.filter(|id| CanId::Standard(*id) != message.id).map(|id| {
                let message = format!(
                    "message '{name}' has id {:#05X}, not the PDO's COB-ID {id:#05X}",
                    message.id.raw()
                );
                (message, Some(format!("{} {number} of node {node} is {id:#05X}", kind.key().to_uppercase())))
            })
        };
        match problem {
            Some((message, hint)) => {
                self.report(span, key, message, hint);
                None
            }
            None => Some(index),
        }
    }

    fn mapping(&mut self, objects: &Spanned<Vec<String>>, dlc: u8, key: &str) -> Vec<Mapped> {
        let key = format!("{key}.objects");
        let mut mapped = Vec::new();
        for text in objects.get_ref() {
            match parse_mapped(text) {
                Some(object) => mapped.push(object),
                None => {
                    let message = format!("'{text}' is not a mapped object");
                    let hint = Some("0xINDEX:SUB/BITS, as 0x6401:01/16".to_owned());
                    self.report(objects.span(), key.clone(), message, hint);
                }
            }
        }
        let bits: usize = mapped.iter().map(|m| usize::from(m.bits)).sum();
        if mapped.is_empty() || mapped.len() > 64 || bits > 8 * usize::from(dlc) {
            let message =
                format!("{} objects of {bits} bits in all, for a message of {dlc} bytes", mapped.len());
            let hint = Some("a PDO maps 1 to 64 objects that fit its message's length".to_owned());
            self.report(objects.span(), key, message, hint);
        }
        mapped
    }

    /// A drive's CiA 402 objects in its PDOs, and its rejoin limits.
    fn drive(
        &mut self,
        spanned: &Spanned<RawCanopenNode>,
        tpdos: &[CompiledPdo],
        rpdos: &[CompiledPdo],
        path: &str,
    ) -> Option<DriveConfig> {
        let raw = spanned.get_ref();
        let find = |pdos: &[CompiledPdo], index: u16, bits: u8, partner: (u16, u8)| {
            let in_pdo = |p: &CompiledPdo| p.byte_of(index, bits).map(|at| (p.message, at));
            let together = pdos.iter().find(|p| p.byte_of(partner.0, partner.1).is_some()).and_then(in_pdo);
            together.or_else(|| pdos.iter().find_map(in_pdo))
        };
        let (cw, target) = ((objects::CONTROLWORD, 16), (objects::TARGET_POSITION, 32));
        let (status, actual) = ((objects::STATUSWORD, 16), (objects::POSITION_ACTUAL, 32));
        let needed = [
            (find(rpdos, cw.0, cw.1, target), "an RPDO mapping the controlword 0x6040:00/16"),
            (find(rpdos, target.0, target.1, cw), "an RPDO mapping the target position 0x607A:00/32"),
            (find(tpdos, status.0, status.1, actual), "a TPDO mapping the statusword 0x6041:00/16"),
            (
                find(tpdos, actual.0, actual.1, status),
                "a TPDO mapping the position actual value 0x6064:00/32",
            ),
        ];
        for (found, what) in &needed {
            if found.is_none() {
                let hint = Some("at a byte boundary; the bridge drives the drive through these".to_owned());
                self.report(spanned.span(), format!("{path}.kind"), format!("a drive needs {what}"), hint);
            }
        }
        let [(cw, _), (target, _), (status, _), (actual, _)] = needed;
        let (cw, target, status, actual) = (cw?, target?, status?, actual?);
        if cw.0 != target.0 || status.0 != actual.0 {
            let hint = Some("the bridge completes one RPDO and reads one TPDO per drive".to_owned());
            self.report(
                spanned.span(),
                format!("{path}.kind"),
                "controlword and target (statusword and actual position) must share a PDO",
                hint,
            );
            return None;
        }
        let velocity = self.rejoin(
            &raw.rejoin_velocity_counts_per_s,
            spanned,
            &format!("{path}.rejoin_velocity_counts_per_s"),
        )?;
        let acceleration = self.rejoin(
            &raw.rejoin_acceleration_counts_per_s2,
            spanned,
            &format!("{path}.rejoin_acceleration_counts_per_s2"),
        )?;
        Some(DriveConfig {
            rpdo_message: cw.0,
            controlword_byte: cw.1,
            target_byte: target.1,
            tpdo_message: status.0,
            statusword_byte: status.1,
            actual_byte: actual.1,
            rejoin_velocity_counts_per_s: velocity,
            rejoin_acceleration_counts_per_s2: acceleration,
        })
    }

    fn rejoin(
        &mut self,
        value: &Option<Spanned<f64>>,
        node: &Spanned<RawCanopenNode>,
        key: &str,
    ) -> Option<f64> {
        let Some(value) = value else {
            let hint = Some("how fast the bridge may bring the drive from where it stands to the cueing's target, in the drive's counts".to_owned());
            self.report(node.span(), key, "a drive needs this key", hint);
            return None;
        };
        self.check_within(value, key, 1.0..=1e12, "counts: the drive's position units");
        Some(*value.get_ref()).filter(|v| v.is_finite() && *v >= 1.0)
    }
}

/// `0xINDEX:SUB` or `INDEX:SUB`, hexadecimal.
pub fn parse_address(text: &str) -> Option<Address> {
    let (index, sub) = text.trim().split_once(':')?;
    let hex = |s: &str| s.trim_start_matches("0x").trim_start_matches("0X").to_owned();
    let (index, sub) = (hex(index), hex(sub));
    if index.is_empty() || index.len() > 4 || sub.is_empty() || sub.len() > 2 {
        return None;
    }
    Some(Address {
        index: u16::from_str_radix(&index, 16).ok()?,
        subindex: u8::from_str_radix(&sub, 16).ok()?,
    })
}

/// `0xINDEX:SUB/BITS`, bits 1..=64.
fn parse_mapped(text: &str) -> Option<Mapped> {
    let (address, bits) = text.split_once('/')?;
    let bits: u8 = bits.trim().parse().ok().filter(|b| (1..=64).contains(b))?;
    Some(Mapped { address: parse_address(address)?, bits })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn object_addresses_and_mapped_objects_are_read_in_hexadecimal() {
        assert_eq!(parse_address("0x6040:00"), Some(Address { index: 0x6040, subindex: 0 }));
        assert_eq!(parse_address("1A00:1f"), Some(Address { index: 0x1A00, subindex: 0x1F }));
        for bad in ["6040", "0x16040:00", "0x6040:100", "x:1", ":", "0x6040:"] {
            assert_eq!(parse_address(bad), None, "{bad}");
        }
        let mapped = parse_mapped("0x6401:02/16").unwrap();
        assert_eq!(mapped.entry(), 0x6401_0210);
        assert_eq!(parse_mapped("0x6401:02/0"), None);
        assert_eq!(parse_mapped("0x6401:02/65"), None);
    }
}
