//! The CANopen nodes of the tests: the library's emulated nodes ([`hilbridge::canopen::device`],
//! what `hilbridge emulate` plays) on a port of the virtual bus, a CiA 401 I/O module and CiA 402
//! drives built from the profile's `[[canopen_node]]` tables, each ticked once a cycle, each
//! keeping every frame it heard. They interpret what the master sends; nothing is echoed.

use hilbridge::canopen::NmtState;
use hilbridge::canopen::config::NodeConfig;
use hilbridge::canopen::device::{EmulatedNode, NodeOptions};
use hilbridge::canopen::sdo::{AbortCode, Address};
use hilbridge::frame::Frame;
use hilbridge::profile::ChannelMap;
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::VirtualPort;

/// A cycle, ms.
pub const DT_MS: u32 = 10;
/// How far a drive's position may trail its target before it reports a following error
/// (statusword bit 13, CiA 402's following error window, 0x6065), counts.
const FOLLOWING_ERROR_WINDOW: u32 = 5000;
/// A drive's position at power-up, counts (the UTNRS legs' neutral, in µm).
pub const DRIVE_HOME_COUNTS: i32 = 873_998;
/// The I/O module's digital inputs at power-on (0x6000:02): the console's arm switch off.
const IO_DIGITAL_AT_REST: u32 = 0x1E;

/// Every node of `map`'s `[[canopen_node]]` tables, each on a port `attach` gives for its bus,
/// the n-th booting `boot_delays[n]` cycles after power-on (at once beyond the slice).
pub fn nodes_of(
    map: &ChannelMap,
    boot_delays: &[u32],
    mut attach: impl FnMut(usize) -> VirtualPort,
) -> Vec<SimNode> {
    let config = map.canopen.as_ref().expect("the profile has CANopen nodes");
    let delay = |n: usize| boot_delays.get(n).copied().unwrap_or(0);
    config.nodes.iter().enumerate().map(|(n, node)| SimNode::new(node, attach(node.bus), delay(n))).collect()
}

/// One emulated node on its port.
pub struct SimNode {
    pub node: EmulatedNode,
    pub port: VirtualPort,
    pub received: Vec<Frame>,
}

impl SimNode {
    /// The node `config` describes, powered on, its boot-up `boot_delay` cycles later.
    pub fn new(config: &NodeConfig, port: VirtualPort, boot_delay: u32) -> SimNode {
        let options = NodeOptions {
            boot_delay_ms: boot_delay * DT_MS,
            home_counts: DRIVE_HOME_COUNTS,
            ..NodeOptions::default()
        };
        let mut node = EmulatedNode::new(config, options);
        if config.drive.is_some() {
            node.set_default(0x6065, 0, FOLLOWING_ERROR_WINDOW);
        } else {
            node.set_default(0x6000, 2, IO_DIGITAL_AT_REST);
        }
        node.power_on();
        SimNode { node, port, received: Vec::new() }
    }

    pub fn id(&self) -> u8 {
        self.node.id().get()
    }

    pub fn nmt(&self) -> Option<NmtState> {
        self.node.nmt()
    }

    pub fn get(&self, index: u16, sub: u8) -> u32 {
        self.node.dictionary().number(index, sub)
    }

    pub fn set(&mut self, index: u16, sub: u8, value: u32) {
        self.node.dictionary_mut().set_number(index, sub, value);
    }

    pub fn statusword(&self) -> u16 {
        self.get(0x6041, 0) as u16
    }

    /// One cycle of the node: take what the bus brought, then a period of [`DT_MS`].
    pub fn poll(&mut self) {
        let mut outbox = Vec::new();
        while let Some(received) = self.port.try_recv().expect("the virtual bus") {
            self.received.push(received.frame);
            self.node.hear(&received.frame, &mut |frame| outbox.push(frame));
        }
        self.node.tick(DT_MS, &mut |frame| outbox.push(frame));
        self.send_all(outbox);
    }

    fn send_all(&mut self, frames: Vec<Frame>) {
        for frame in frames {
            self.port.try_send(&frame).expect("the virtual bus takes it");
        }
    }

    /// Raises an emergency with `code`.
    pub fn emergency(&mut self, code: u16) {
        let mut outbox = Vec::new();
        self.node.raise_emergency(code, &mut |frame| outbox.push(frame));
        self.send_all(outbox);
    }

    /// Faults a drive, raising the emergency `code`.
    pub fn fault_drive(&mut self, code: u16) {
        let mut outbox = Vec::new();
        self.node.fault_drive(code, &mut |frame| outbox.push(frame));
        self.send_all(outbox);
    }

    /// A drive held by its load: enabled, it does not move.
    pub fn stall(&mut self) {
        self.node.drive_mut().expect("a drive").faults.stalled = true;
    }

    /// Refuses downloads of `index:sub` with `code`, or takes them again.
    pub fn refuse(&mut self, object: Option<((u16, u8), u32)>) {
        let refusal = object.map(|((index, subindex), code)| (Address { index, subindex }, AbortCode(code)));
        self.node.refuse_writes(refusal);
    }

    /// Keeps `value` in `index:sub` whatever is written.
    pub fn alter(&mut self, object: ((u16, u8), u32)) {
        let ((index, subindex), value) = object;
        self.node.alter_writes(Some((Address { index, subindex }, value)));
    }
}
