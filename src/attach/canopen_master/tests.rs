//! The master against the library's emulated nodes (what `hilbridge emulate` plays), in
//! process: the shipped CANopen rig's I/O module and six CiA 402 drives, each ticked once a
//! cycle, each answering what the master sends by its own dictionary and state machines. The
//! tests drive the rig's lifecycle by hand and read what the master sent and what it says.

use super::*;
use crate::canopen::cia402::command;
use crate::canopen::config::NodeConfig;
use crate::canopen::device::{EmulatedNode, NodeOptions};
use crate::canopen::sdo::Address;
use crate::cycle::FaultCause;

/// A cycle, ms and s.
const DT_MS: u32 = 10;
const DT_S: f64 = 0.01;
/// The drives' position at power-on, counts.
const HOME: i32 = 873_998;
/// Their following error window (0x6065), counts.
const FOLLOWING_WINDOW: u32 = 5000;
const PROFILE: &str = "hw-profiles/utnrs-canopen.toml";

fn map() -> ChannelMap {
    let text = crate::shipped::text(std::path::Path::new(PROFILE)).expect("shipped");
    crate::profile::parse(PROFILE, text).expect("the shipped CANopen rig is valid")
}

/// The master, its nodes and what went between them.
struct Bench {
    master: Master,
    map: ChannelMap,
    nodes: Vec<EmulatedNode>,
    /// What the nodes sent, heard by the master in the next cycle.
    to_master: Vec<(usize, Frame)>,
    /// Everything the master heard: its tick and frame.
    heard: Vec<(u64, Frame)>,
    /// Everything the master sent: its tick, bus and frame.
    sent: Vec<(u64, usize, Frame)>,
    tick: u64,
    /// The target the cueing puts in every drive's RPDO, counts.
    wanted: i32,
}

impl Bench {
    fn new() -> Bench {
        Bench::with(|_| {})
    }

    /// The bench with its CANopen configuration changed by `change`.
    fn with(change: impl FnOnce(&mut CanopenConfig)) -> Bench {
        let map = map();
        let mut config = map.canopen.clone().expect("CANopen nodes");
        change(&mut config);
        let nodes = config.nodes.iter().map(node_of).collect();
        let master = Master::new(config, &map, DT_S);
        Bench {
            master,
            map,
            nodes,
            to_master: Vec::new(),
            heard: Vec::new(),
            sent: Vec::new(),
            tick: 0,
            wanted: HOME,
        }
    }

    fn config(&self) -> &CanopenConfig {
        &self.master.config
    }

    /// The node named `name`, by index.
    fn index(&self, name: &str) -> usize {
        self.config().nodes.iter().position(|n| n.name == name).expect("a node of the profile")
    }

    fn node(&mut self, name: &str) -> &mut EmulatedNode {
        let index = self.index(name);
        &mut self.nodes[index]
    }

    fn id(&self, name: &str) -> u8 {
        self.config().nodes[self.index(name)].id.get()
    }

    /// One cycle: the master hears what the nodes sent, advances, sends its frames and each
    /// drive's RPDO (the cueing's target, completed by the master); then every node hears what
    /// came on its bus and runs for a cycle.
    fn cycle(&mut self, lifecycle: Lifecycle, at_rest: bool) -> DeviceStatus {
        self.tick += 1;
        let rig = RigState { tick: self.tick, lifecycle, at_rest };
        for (bus, frame) in std::mem::take(&mut self.to_master) {
            self.master.hear(bus, &frame, self.tick);
            self.heard.push((self.tick, frame));
        }
        let status = self.master.update(rig);
        let mut out = Vec::new();
        self.master.send(rig, &mut |bus, frame| out.push((bus, *frame)));
        for (message, bus) in self.rpdo_messages() {
            let mut frame = self.rpdo(message);
            self.master.complete(message, &mut frame);
            out.push((bus, frame));
        }
        self.deliver(out);
        for (node, config) in self.nodes.iter_mut().zip(&self.master.config.nodes) {
            node.tick(DT_MS, &mut |frame| self.to_master.push((config.bus, frame)));
        }
        status
    }

    /// Runs cycles in `lifecycle` until `done` holds of the status, at most `limit`.
    fn until(
        &mut self,
        lifecycle: Lifecycle,
        at_rest: bool,
        limit: usize,
        done: impl Fn(&DeviceStatus) -> bool,
    ) -> DeviceStatus {
        for _ in 0..limit {
            let status = self.cycle(lifecycle, at_rest);
            if done(&status) {
                return status;
            }
        }
        panic!("not reached in {limit} cycles: {:?}", self.master.status())
    }

    /// START to its end: every node configured and running.
    fn started(mut self) -> Bench {
        self.until(Lifecycle::Starting, true, 400, |s| *s == DeviceStatus::Ready);
        self
    }

    fn deliver(&mut self, frames: Vec<(usize, Frame)>) {
        for (bus, frame) in frames {
            self.sent.push((self.tick, bus, frame));
            for (node, config) in self.nodes.iter_mut().zip(&self.master.config.nodes) {
                if config.bus == bus {
                    node.hear(&frame, &mut |answer| self.to_master.push((bus, answer)));
                }
            }
        }
    }

    fn rpdo_messages(&self) -> Vec<(usize, usize)> {
        let config = &self.master.config;
        config.nodes.iter().filter_map(|n| n.drive.map(|d| (d.rpdo_message, n.bus))).collect()
    }

    fn drive_of(&self, name: &str) -> DriveConfig {
        self.config().nodes[self.index(name)].drive.expect("a drive")
    }

    /// A drive's RPDO as the channel map encodes it: the cueing's target, no controlword yet.
    fn rpdo(&self, message: usize) -> Frame {
        let drive =
            self.master.config.nodes.iter().find_map(|n| n.drive.filter(|d| d.rpdo_message == message));
        let at = drive.expect("a drive's RPDO").target_byte;
        let message = &self.map.messages[message];
        let mut data = [0u8; 8];
        data[at..at + 4].copy_from_slice(&self.wanted.to_le_bytes());
        Frame::classic(message.id, &data[..usize::from(message.dlc)]).expect("a classic frame")
    }

    /// What the master sent with identifier `id`, from tick `from` on: tick and data.
    fn sent_on(&self, id: u16, from: u64) -> Vec<(u64, Vec<u8>)> {
        self.sent
            .iter()
            .filter(|(tick, _, frame)| *tick >= from && frame.id() == CanId::Standard(id))
            .map(|(tick, _, frame)| (*tick, frame.data().to_vec()))
            .collect()
    }

    /// The NMT commands the master sent to node `id` from tick `from` on.
    fn nmt_to(&self, id: u8, from: u64) -> Vec<(u64, u8)> {
        self.sent_on(0x000, from).into_iter().filter(|(_, d)| d[1] == id).map(|(t, d)| (t, d[0])).collect()
    }

    /// The SDO requests the master sent to node `id`.
    fn sdo_to(&self, id: u8) -> Vec<Vec<u8>> {
        self.sent_on(0x600 + u16::from(id), 0).into_iter().map(|(_, d)| d).collect()
    }

    /// A drive's RPDOs from tick `from` on: its controlword and target.
    fn rpdos_of(&self, name: &str, from: u64) -> Vec<(u16, i32)> {
        let drive = self.drive_of(name);
        let id = self.map.messages[drive.rpdo_message].id;
        let (cw, at) = (drive.controlword_byte, drive.target_byte);
        self.sent
            .iter()
            .filter(|(tick, _, frame)| *tick >= from && frame.id() == id)
            .map(|(_, _, f)| {
                let d = f.data();
                (
                    u16::from_le_bytes([d[cw], d[cw + 1]]),
                    i32::from_le_bytes([d[at], d[at + 1], d[at + 2], d[at + 3]]),
                )
            })
            .collect()
    }

    /// Node `name` raises an emergency with `code` (a drive's fault too, with `drive`).
    fn emergency(&mut self, name: &str, code: u16, drive: bool) {
        let index = self.index(name);
        let bus = self.config().nodes[index].bus;
        let mut sent = Vec::new();
        if drive {
            self.nodes[index].fault_drive(code, &mut |f| sent.push(f));
        } else {
            self.nodes[index].raise_emergency(code, &mut |f| sent.push(f));
        }
        self.to_master.extend(sent.into_iter().map(|f| (bus, f)));
    }

    fn drive_state(&mut self, name: &str) -> PowerState {
        self.node(name).drive().expect("a drive").state()
    }

    fn drives(&self) -> Vec<String> {
        self.config().nodes.iter().filter(|n| n.drive.is_some()).map(|n| n.name.clone()).collect()
    }

    fn fault(&self, name: &str, problem: DeviceProblem) -> DeviceFault {
        DeviceFault { device: self.index(name) as u16, problem }
    }
}

/// The node `config` describes as the rig has it: powered on, a drive at its home position
/// with a following error window.
fn node_of(config: &NodeConfig) -> EmulatedNode {
    let options = NodeOptions { boot_delay_ms: 30, home_counts: HOME, ..NodeOptions::default() };
    let mut node = EmulatedNode::new(config, options);
    if config.drive.is_some() {
        node.set_default(0x6065, 0, FOLLOWING_WINDOW);
    }
    node.power_on();
    node
}

const RESET_COMMUNICATION: u8 = 0x82;
const START: u8 = 0x01;
const STOP: u8 = 0x02;
const SYNC: u16 = 0x080;
const A_FAULT: Lifecycle = Lifecycle::Fault(FaultCause::Overruns);

#[test]
fn start_resets_configures_and_reads_back_then_starts_every_node() {
    let mut bench = Bench::new();
    assert_eq!(bench.cycle(Lifecycle::Starting, true), DeviceStatus::Starting);
    assert_eq!(bench.master.missing(), (1 << bench.nodes.len()) - 1, "every node still awaited");
    let bench = bench.started();
    for (n, config) in bench.config().nodes.iter().enumerate() {
        let id = config.id.get();
        assert_eq!(
            bench.nmt_to(id, 0),
            [(1, RESET_COMMUNICATION), (bench.nmt_to(id, 0)[1].0, START)],
            "{}",
            config.name
        );
        let mut expected = Vec::new();
        for write in &config.writes {
            let (bytes, len) = write.bytes();
            expected.push(sdo::expedited_download(write.address, bytes, len).to_vec());
            if write.compare_mask != 0 {
                expected.push(sdo::upload_request(write.address).to_vec());
            }
        }
        for (k, write) in config.writes.iter().enumerate() {
            if config.writes[k + 1..].iter().any(|later| later.address == write.address) {
                continue;
            }
            let held = bench.nodes[n].dictionary().number(write.address.index, write.address.subindex);
            let mask = u32::MAX >> (32 - 8 * u32::from(write.len));
            assert_eq!(
                held & mask,
                write.value & mask,
                "{}: the last write of {:?} holds",
                config.name,
                write.address
            );
        }
        assert_eq!(bench.sdo_to(id), expected, "{}: every write, then its read-back", config.name);
        assert_eq!(bench.nodes[n].nmt(), Some(NmtState::Operational), "{}", config.name);
    }
    assert_eq!(bench.master.missing(), 0);
    assert!(bench.drives().len() == 6 && bench.config().nodes.iter().any(|n| n.writes.len() >= 2));
}

#[test]
fn a_write_that_compares_nothing_is_not_read_back() {
    let mut bench = Bench::with(|config| {
        for write in &mut config.nodes[1].writes {
            write.compare_mask = 0;
        }
    });
    bench.until(Lifecycle::Starting, true, 400, |s| *s == DeviceStatus::Ready);
    let config = bench.config().nodes[1].clone();
    let downloads: Vec<Vec<u8>> = config
        .writes
        .iter()
        .map(|w| {
            let (bytes, len) = w.bytes();
            sdo::expedited_download(w.address, bytes, len).to_vec()
        })
        .collect();
    assert_eq!(bench.sdo_to(config.id.get()), downloads, "{}: the writes alone", config.name);
}

#[test]
fn a_node_that_reboots_while_it_is_configured_is_configured_again_from_its_first_write() {
    let mut bench = Bench::new();
    let id = bench.id("leg_2");
    while bench.sdo_to(id).len() < 2 {
        bench.cycle(Lifecycle::Starting, true);
    }
    bench.node("leg_2").power_on();
    let rebooted = bench.tick;
    let bit = 1 << bench.index("leg_2");
    for _ in 0..60 {
        bench.cycle(Lifecycle::Starting, true);
    }
    assert_eq!(bench.master.missing() & bit, 0, "configured again well inside the boot timeout");
    let write = bench.config().nodes[bench.index("leg_2")].writes[0];
    let (bytes, len) = write.bytes();
    let first = sdo::expedited_download(write.address, bytes, len).to_vec();
    let boot_up = Frame::classic(CanId::Standard(0x700 + u16::from(id)), &[0x00]).unwrap();
    let (booted, _) = *bench.heard.iter().find(|(t, f)| *t > rebooted && *f == boot_up).expect("its boot-up");
    let again: Vec<(u64, Vec<u8>)> = bench.sent_on(0x600 + u16::from(id), booted);
    assert_eq!(again.first(), Some(&(booted, first)), "from its first write, at once: {again:02X?}");
    assert!(bench.nmt_to(id, rebooted + 1).iter().all(|(_, c)| *c == START), "no reset needed");
}

#[test]
fn the_outbox_never_grows_past_the_room_it_was_given() {
    let mut bench = Bench::new();
    let room = bench.master.outbox.capacity();
    assert_eq!(room, 4 * bench.nodes.len() + 4);
    for _ in 0..room + 5 {
        bench.master.push(0, sync_frame());
    }
    assert_eq!((bench.master.outbox.len(), bench.master.outbox.capacity()), (room, room));
}

#[test]
fn a_sync_goes_out_on_each_bus_with_nodes_every_sync_period() {
    let mut bench = Bench::with(|config| config.sync_every_cycles = 3).started();
    let from = bench.tick + 1;
    for _ in 0..9 {
        bench.cycle(Lifecycle::Ready, true);
    }
    let mut buses: Vec<usize> = bench.config().nodes.iter().map(|n| n.bus).collect();
    buses.dedup();
    assert_eq!(buses.len(), 2, "the cab's bus and the motion base's");
    let syncs: Vec<(u64, usize)> = bench
        .sent
        .iter()
        .filter(|(tick, _, frame)| *tick >= from && frame.id() == CanId::Standard(SYNC))
        .map(|(tick, bus, frame)| {
            assert!(frame.data().is_empty(), "a SYNC without a counter");
            (*tick, *bus)
        })
        .collect();
    let expected: Vec<(u64, usize)> =
        (from..from + 9).filter(|t| t % 3 == 0).flat_map(|t| buses.iter().map(move |b| (t, *b))).collect();
    assert_eq!(syncs, expected);

    let mut silent = Bench::with(|config| config.sync_every_cycles = 0);
    for _ in 0..20 {
        silent.cycle(Lifecycle::Starting, true);
    }
    assert!(silent.sent_on(SYNC, 0).is_empty(), "a configuration of no SYNC sends none");
}

#[test]
fn a_refused_write_refuses_start_naming_node_object_and_code_until_it_is_taken() {
    let mut bench = Bench::new();
    let refusal = (Address { index: 0x60C2, subindex: 1 }, AbortCode(0x0609_0030));
    bench.node("leg_3").refuse_writes(Some(refusal));
    let status = bench.until(Lifecycle::Starting, true, 100, |s| matches!(s, DeviceStatus::Refused(_)));
    let problem = DeviceProblem::Refused { index: 0x60C2, sub: 1, abort: 0x0609_0030 };
    assert_eq!(status, DeviceStatus::Refused(bench.fault("leg_3", problem)));
    let DeviceStatus::Refused(fault) = status else { unreachable!() };
    let told = explain(&fault, &bench.master.device_names());
    assert!(told.starts_with("leg_3 (node 13) refused 60C2:01 (abort 06090030): "), "{told}");
    assert!(
        told.len() > "leg_3 (node 13) refused 60C2:01 (abort 06090030): ".len(),
        "the code's meaning: {told}"
    );

    let refused_at = bench.tick;
    bench.node("leg_3").refuse_writes(None);
    bench.until(Lifecycle::Starting, true, 400, |s| *s == DeviceStatus::Ready);
    let resets = bench.nmt_to(13, refused_at);
    let boot = bench.master.ticks.boot;
    assert_eq!(
        resets.first(),
        Some(&(refused_at + boot, RESET_COMMUNICATION)),
        "tried again after the boot timeout"
    );
}

#[test]
fn a_value_that_reads_back_different_refuses_start() {
    let mut bench = Bench::new();
    bench.node("leg_2").alter_writes(Some((Address { index: 0x60C2, subindex: 1 }, 20)));
    let status = bench.until(Lifecycle::Starting, true, 100, |s| matches!(s, DeviceStatus::Refused(_)));
    let problem = DeviceProblem::Mismatch { index: 0x60C2, sub: 1, wrote: 10, read: 20 };
    assert_eq!(status, DeviceStatus::Refused(bench.fault("leg_2", problem)));
}

#[test]
fn an_unanswered_configuration_request_times_out_with_an_abort_sent() {
    let mut bench = Bench::new();
    let id = bench.id("leg_4");
    while bench.sdo_to(id).is_empty() {
        bench.cycle(Lifecycle::Starting, true);
    }
    bench.node("leg_4").set_silent(true);
    let status = bench.until(Lifecycle::Starting, true, 100, |s| matches!(s, DeviceStatus::Refused(_)));
    let requests = bench.sent_on(0x600 + u16::from(id), 0);
    let [.., (asked, _), (aborted, abort)] = requests.as_slice() else { panic!("{requests:02X?}") };
    assert_eq!(
        (aborted - asked, *aborted),
        (bench.master.ticks.sdo, bench.tick),
        "the SDO timeout, in cycles"
    );
    let address = Address { index: 0x60C2, subindex: 1 };
    assert_eq!(abort.as_slice(), sdo::abort(address, AbortCode::TIMED_OUT));
    let problem = DeviceProblem::Refused { index: 0x60C2, sub: 1, abort: AbortCode::TIMED_OUT.0 };
    assert_eq!(status, DeviceStatus::Refused(bench.fault("leg_4", problem)));
}

#[test]
fn a_node_that_never_boots_is_reset_again_every_boot_timeout() {
    let mut bench = Bench::new();
    bench.node("leg_6").set_silent(true);
    for _ in 0..450 {
        assert_eq!(bench.cycle(Lifecycle::Starting, true), DeviceStatus::Starting);
    }
    let boot = bench.master.ticks.boot;
    assert_eq!(boot, 200, "2,000 ms of 10 ms cycles");
    let resets: Vec<u64> = bench
        .nmt_to(16, 0)
        .into_iter()
        .map(|(t, c)| {
            assert_eq!(c, RESET_COMMUNICATION);
            t
        })
        .collect();
    assert_eq!(resets, [1, 1 + boot, 1 + 2 * boot]);
    assert_eq!(bench.master.missing(), 1 << bench.index("leg_6"), "only it awaited");
}

#[test]
fn silence_while_running_faults_once_the_heartbeat_timeout_has_passed() {
    let mut bench = Bench::new().started();
    bench.node("cab_io").set_silent(true);
    let timeout = bench.master.nodes[bench.index("cab_io")].silent_ticks;
    assert_eq!(timeout, 30, "300 ms");
    let status = bench.until(Lifecycle::Ready, true, 100, |s| *s != DeviceStatus::Ready);
    assert_eq!(status, DeviceStatus::Fault(bench.fault("cab_io", DeviceProblem::Silent)));
    let last_heard =
        bench.heard.iter().rev().find(|(_, f)| f.id() == CanId::Standard(0x701)).expect("a heartbeat").0;
    assert_eq!(bench.tick, last_heard + timeout + 1, "the first cycle past the timeout");
}

#[test]
fn a_node_that_reboots_while_running_faults_and_is_brought_up_again_after_the_fault() {
    let mut bench = armed();
    bench.node("leg_1").power_on();
    let rebooted = bench.tick;
    let status = bench.until(Lifecycle::Armed, false, 50, |s| *s != DeviceStatus::Ready);
    let problem = DeviceProblem::LeftOperational { state: 0 };
    assert_eq!(status, DeviceStatus::Fault(bench.fault("leg_1", problem)));
    assert!(bench.nmt_to(11, rebooted).is_empty(), "not reset while the rig has not taken the fault");
    let taken = bench.tick + 1;
    let fault = Lifecycle::Fault(FaultCause::Device(bench.fault("leg_1", problem)));
    for _ in 0..100 {
        bench.cycle(fault, false);
    }
    let status = bench.until(fault, true, 200, |s| *s != DeviceStatus::Starting);
    assert_eq!(status, DeviceStatus::Ready, "its drive, enabled before the reboot, is not taken as stuck");
    assert_eq!(bench.nmt_to(11, rebooted).first(), Some(&(taken, RESET_COMMUNICATION)));
    assert_eq!(bench.node("leg_1").nmt(), Some(NmtState::Operational));
}

#[test]
fn only_a_critical_emergency_faults_a_running_node() {
    let mut bench = Bench::new().started();
    for code in [0x0000, 0x7000, 0xFF00] {
        assert!(!bench.config().is_critical(code), "{code:04X}");
        bench.emergency("cab_io", code, false);
        for _ in 0..3 {
            assert_eq!(bench.cycle(Lifecycle::Ready, true), DeviceStatus::Ready, "{code:04X}");
        }
    }
    bench.emergency("cab_io", 0x3210, false);
    let status = bench.cycle(Lifecycle::Ready, true);
    let fault = bench.fault("cab_io", DeviceProblem::Emergency { code: 0x3210 });
    assert_eq!(status, DeviceStatus::Fault(fault));
    assert_eq!(
        explain(&fault, &bench.master.device_names()),
        "cab_io (node 1) critical emergency 3210 (voltage)"
    );
}

#[test]
fn a_frame_from_another_bus_is_not_a_node_of_this_one() {
    let mut bench = Bench::new().started();
    let cab = bench.config().nodes[bench.index("cab_io")].bus;
    assert_ne!(cab, bench.config().nodes[bench.index("leg_1")].bus);
    let boot_up = Frame::classic(CanId::Standard(0x700 + 11), &[0x00]).unwrap();
    bench.master.hear(cab, &boot_up, bench.tick);
    for _ in 0..3 {
        assert_eq!(bench.cycle(Lifecycle::Ready, true), DeviceStatus::Ready);
    }
}

#[test]
fn drives_are_enabled_only_while_armed_and_rejoin_the_cueing_within_their_limits() {
    let mut bench = Bench::new().started();
    bench.wanted = HOME + 20_000;
    for _ in 0..50 {
        bench.cycle(Lifecycle::Ready, true);
    }
    for name in bench.drives() {
        assert_eq!(bench.drive_state(&name), PowerState::SwitchOnDisabled, "{name} is kept off until armed");
    }
    let armed = bench.tick + 1;
    for _ in 0..300 {
        assert_eq!(bench.cycle(Lifecycle::Armed, false), DeviceStatus::Ready);
    }
    let drive = bench.drive_of("leg_1");
    let step_limit = drive.rejoin_velocity_counts_per_s * DT_S;
    let change_limit = drive.rejoin_acceleration_counts_per_s2 * DT_S * DT_S;
    for name in bench.drives() {
        assert_eq!(bench.drive_state(&name), PowerState::OperationEnabled, "{name}");
        let rpdos = bench.rpdos_of(&name, armed);
        assert_eq!(rpdos.last(), Some(&(command::ENABLE_OPERATION, HOME + 20_000)), "{name} has rejoined");
        assert!(rpdos.iter().take(2).all(|(_, target)| *target == HOME), "{name} starts where it stands");
        let targets: Vec<f64> = rpdos.iter().map(|(_, t)| f64::from(*t)).collect();
        for pair in targets.windows(2) {
            assert!((pair[1] - pair[0]).abs() <= step_limit + 1.0, "{name}: a step of {}", pair[1] - pair[0]);
        }
        for three in targets.windows(3) {
            let change = (three[2] - 2.0 * three[1] + three[0]).abs();
            assert!(change <= change_limit + 2.0, "{name}: a change of step of {change}");
        }
        let position = bench.node(&name).drive().unwrap().position();
        assert!((position - (HOME + 20_000)).abs() <= 1, "{name} at {position}");
    }
}

/// The rig armed with every drive enabled and following `HOME`.
fn armed() -> Bench {
    let mut bench = Bench::new().started();
    for _ in 0..50 {
        bench.cycle(Lifecycle::Armed, false);
    }
    for name in bench.drives() {
        assert_eq!(bench.drive_state(&name), PowerState::OperationEnabled, "{name}");
    }
    bench
}

#[test]
fn a_fault_quick_stops_the_drives_which_then_follow_the_park_ramp_and_are_disabled_at_rest() {
    let mut bench = armed();
    let faulted = bench.tick + 1;
    bench.cycle(A_FAULT, false);
    for name in bench.drives() {
        assert_eq!(bench.rpdos_of(&name, faulted)[0].0, command::QUICK_STOP, "{name} quick-stopped at once");
    }
    for _ in 0..100 {
        bench.cycle(A_FAULT, false);
    }
    for name in bench.drives() {
        assert_eq!(bench.drive_state(&name), PowerState::OperationEnabled, "{name} follows the park ramp");
        let words: Vec<u16> = bench.rpdos_of(&name, faulted).into_iter().map(|(cw, _)| cw).collect();
        assert!(
            words.contains(&command::SHUTDOWN) && words.ends_with(&[command::ENABLE_OPERATION]),
            "{name}: {words:04X?}"
        );
    }
    let at_rest = bench.tick + 1;
    for _ in 0..100 {
        bench.cycle(A_FAULT, true);
    }
    for name in bench.drives() {
        assert_ne!(bench.drive_state(&name), PowerState::OperationEnabled, "{name} disabled at rest");
        let last = bench.rpdos_of(&name, at_rest).last().map(|r| r.0);
        assert_eq!(last, Some(command::SWITCH_ON), "{name}: operation disabled");
    }
    assert!(bench.nmt_to(11, faulted).is_empty(), "nothing stopped by NMT while the rig is up");
}

#[test]
fn a_drive_fault_and_a_following_error_each_fault_the_bridge() {
    let mut bench = armed();
    assert!(!bench.config().is_critical(0x7300), "the drive's own state faults, not its emergency");
    bench.emergency("leg_4", 0x7300, true);
    let status = bench.until(Lifecycle::Armed, false, 20, |s| *s != DeviceStatus::Ready);
    let DeviceStatus::Fault(DeviceFault { device, problem: DeviceProblem::DriveFault { statusword } }) =
        status
    else {
        panic!("{status:?}")
    };
    assert_eq!((usize::from(device), PowerState::of(statusword)), (bench.index("leg_4"), PowerState::Fault));

    let mut bench = armed();
    bench.node("leg_2").drive_mut().unwrap().faults.stalled = true;
    let mut status = DeviceStatus::Ready;
    for _ in 0..100 {
        bench.wanted += 200;
        status = bench.cycle(Lifecycle::Armed, false);
        if status != DeviceStatus::Ready {
            break;
        }
    }
    let moved = bench.wanted - HOME;
    assert!((5000..=7000).contains(&moved), "the window passed, a few cycles late at most: {moved} counts");
    let DeviceStatus::Fault(DeviceFault { device, problem: DeviceProblem::FollowingError { statusword } }) =
        status
    else {
        panic!("{status:?}")
    };
    assert_eq!(usize::from(device), bench.index("leg_2"));
    assert_ne!(statusword & status::FOLLOWING_ERROR, 0);
}

#[test]
fn a_drive_that_cannot_reach_its_commanded_state_is_stuck_after_the_state_timeout() {
    let mut bench = Bench::new().started();
    bench.node("leg_5").drive_mut().unwrap().faults.unpowered = true;
    let armed = bench.tick + 1;
    let status = bench.until(Lifecycle::Armed, false, 200, |s| *s != DeviceStatus::Ready);
    let DeviceStatus::Fault(DeviceFault { device, problem: DeviceProblem::DriveStuck { statusword } }) =
        status
    else {
        panic!("{status:?}")
    };
    assert_eq!(usize::from(device), bench.index("leg_5"));
    assert_ne!(PowerState::of(statusword), PowerState::OperationEnabled);
    let state = bench.master.ticks.state;
    assert_eq!(state, 50, "500 ms");
    assert!(
        (armed + state..armed + state + 5).contains(&bench.tick),
        "at {} for an arm at {armed}",
        bench.tick
    );
}

#[test]
fn a_shutdown_waits_for_the_drives_to_be_disabled_then_stops_every_node() {
    let mut bench = armed();
    let parking = bench.tick + 1;
    let status = bench.cycle(Lifecycle::Parking, true);
    assert_eq!(status, DeviceStatus::Ready, "drives still enabled: not yet");
    assert!(bench.sent_on(0x000, parking).is_empty());
    let status = bench.until(Lifecycle::Parking, true, 100, |s| *s == DeviceStatus::Stopped);
    let stopped = bench.tick;
    for config in bench.config().nodes.clone() {
        assert_eq!(bench.nmt_to(config.id.get(), parking), [(stopped, STOP)], "{}", config.name);
    }
    assert_eq!(status, DeviceStatus::Stopped);
    for name in bench.drives() {
        assert_ne!(bench.drive_state(&name), PowerState::OperationEnabled, "{name}");
    }
    for _ in 0..5 {
        assert_eq!(bench.cycle(Lifecycle::Parking, true), DeviceStatus::Stopped);
    }
    assert!(bench.sent_on(SYNC, stopped + 1).is_empty(), "no SYNC after the stop");
    let mut last = Vec::new();
    bench.master.finish(&mut |bus, frame| last.push((bus, *frame)));
    assert!(last.is_empty(), "a finished shutdown has nothing more to send");
}

#[test]
fn finish_stops_a_moving_drive_where_it_is_then_syncs_and_stops_every_node() {
    let mut bench = armed();
    let mut last = Vec::new();
    bench.master.finish(&mut |bus, frame| last.push((bus, *frame)));
    let drives = bench.drives().len();
    let nodes = bench.nodes.len();
    assert_eq!(last.len(), drives + 2 + nodes, "a quick stop a drive, a SYNC a bus, a stop a node");
    for (n, name) in bench.drives().iter().enumerate() {
        let drive = bench.drive_of(name);
        let (bus, frame) = last[n];
        assert_eq!(frame.id(), bench.map.messages[drive.rpdo_message].id, "{name}");
        assert_eq!(bus, bench.config().nodes[bench.index(name)].bus);
        let cw = drive.controlword_byte;
        assert_eq!(
            u16::from_le_bytes([frame.data()[cw], frame.data()[cw + 1]]),
            command::QUICK_STOP,
            "{name}"
        );
    }
    assert!(last[drives..drives + 2].iter().all(|(_, f)| f.id() == CanId::Standard(SYNC)));
    let stops: Vec<u8> = last[drives + 2..]
        .iter()
        .map(|(_, f)| {
            assert_eq!(f.data()[0], STOP);
            f.data()[1]
        })
        .collect();
    let ids: Vec<u8> = bench.config().nodes.iter().map(|n| n.id.get()).collect();
    assert_eq!(stops, ids);
    let mut again = Vec::new();
    bench.master.finish(&mut |bus, frame| again.push((bus, *frame)));
    assert!(again.is_empty());
}

#[test]
fn the_nodes_are_named_with_their_ids_and_times_are_whole_cycles_rounded_up() {
    let bench = Bench::new();
    assert_eq!(bench.master.device_names()[0], "cab_io (node 1)");
    assert_eq!(bench.master.device_names()[6], "leg_6 (node 16)");
    assert_eq!(
        (ticks_of(150, DT_S), ticks_of(155, DT_S), ticks_of(1, DT_S), ticks_of(0, DT_S)),
        (15, 16, 1, 1)
    );
}

#[test]
fn a_faulted_drive_waits_for_the_rig_to_start_again_which_resets_it_before_start_is_ready() {
    let mut bench = armed();
    bench.emergency("leg_4", 0x7300, true);
    bench.until(Lifecycle::Armed, false, 20, |s| *s != DeviceStatus::Ready);
    let faulted = bench.tick;
    let fault = Lifecycle::Fault(FaultCause::Device(bench.fault("leg_4", DeviceProblem::Silent)));
    for _ in 0..300 {
        assert!(
            matches!(bench.cycle(fault, true), DeviceStatus::Fault(_)),
            "a drive's own fault waits for START"
        );
    }
    assert!(bench.nmt_to(14, faulted).is_empty(), "not reset while the rig is in its fault");
    loop {
        let status = bench.cycle(Lifecycle::Starting, true);
        if status == DeviceStatus::Ready {
            break;
        }
        assert!(bench.tick < faulted + 1000, "never ready: {status:?}");
    }
    assert_eq!(bench.nmt_to(14, faulted).first().map(|n| n.1), Some(RESET_COMMUNICATION));
    assert_ne!(bench.drive_state("leg_4"), PowerState::Fault, "START is ready only once the fault is reset");
    let words: Vec<u16> = bench.rpdos_of("leg_4", faulted + 300).into_iter().map(|(cw, _)| cw).collect();
    assert!(words.contains(&command::FAULT_RESET), "{words:04X?}");
}

#[test]
fn after_a_disarm_the_drives_follow_the_ramp_out_until_the_rig_is_at_rest() {
    let mut bench = armed();
    let disarmed = bench.tick + 1;
    for _ in 0..50 {
        bench.cycle(Lifecycle::Ready, false);
    }
    for name in bench.drives() {
        assert_eq!(bench.drive_state(&name), PowerState::OperationEnabled, "{name} follows the ramp out");
        assert!(
            bench.rpdos_of(&name, disarmed).iter().all(|(cw, _)| *cw == command::ENABLE_OPERATION),
            "{name}"
        );
    }
    for _ in 0..20 {
        bench.cycle(Lifecycle::Ready, true);
    }
    for name in bench.drives() {
        assert_ne!(bench.drive_state(&name), PowerState::OperationEnabled, "{name} is off at rest");
    }
}

#[test]
fn a_drive_is_stuck_the_first_cycle_past_the_state_timeout_after_its_last_progress() {
    let mut bench = Bench::new().started();
    bench.node("leg_5").drive_mut().unwrap().faults.unpowered = true;
    let leg_5 = bench.index("leg_5");
    let mut progress = 0;
    let status = loop {
        let status = bench.cycle(Lifecycle::Armed, false);
        if status != DeviceStatus::Ready {
            break status;
        }
        progress = bench.master.nodes[leg_5].drive.unwrap().progress;
        assert!(bench.tick < 500);
    };
    assert!(matches!(
        status,
        DeviceStatus::Fault(DeviceFault { problem: DeviceProblem::DriveStuck { .. }, .. })
    ));
    assert_eq!(bench.tick, progress + bench.master.ticks.state + 1);
}

#[test]
fn a_drive_whose_node_falls_silent_while_enabled_is_quick_stopped() {
    let mut bench = armed();
    bench.node("leg_3").set_silent(true);
    let silent = bench.tick + 1;
    bench.until(Lifecycle::Armed, false, 100, |s| *s != DeviceStatus::Ready);
    let failed = bench.tick;
    let fault = Lifecycle::Fault(FaultCause::Device(bench.fault("leg_3", DeviceProblem::Silent)));
    bench.cycle(fault, false);
    let words: Vec<u16> = bench.rpdos_of("leg_3", failed).into_iter().map(|(cw, _)| cw).collect();
    assert!(!words.is_empty() && words.iter().all(|cw| *cw == command::QUICK_STOP), "{words:04X?}");
    assert!(bench.rpdos_of("leg_3", silent).iter().take(2).all(|(cw, _)| *cw == command::ENABLE_OPERATION));
}

/// A drive enabled while the cueing moves: it trails the moving target within its rejoin
/// limits by a steady lag (the rejoin aims at the target's position, not its motion, so it
/// never catches a target that keeps moving), then, once the target holds, catches it and
/// passes it through exactly.
#[test]
fn a_drive_rejoins_a_moving_target_within_its_limits_and_passes_it_through_once_it_holds() {
    let mut bench = Bench::new().started();
    let armed = bench.tick + 1;
    let per_cycle = 150;
    bench.wanted = HOME + 10_000;
    let mut wanted = Vec::new();
    for n in 0..500 {
        if n < 300 {
            bench.wanted += per_cycle;
        }
        wanted.push(bench.wanted);
        bench.cycle(Lifecycle::Armed, false);
    }
    let drive = bench.drive_of("leg_1");
    let step_limit = (drive.rejoin_velocity_counts_per_s * DT_S) as i32 + 1;
    let change_limit = (drive.rejoin_acceleration_counts_per_s2 * DT_S * DT_S) as i32 + 2;
    for name in bench.drives() {
        let targets: Vec<i32> = bench.rpdos_of(&name, armed).into_iter().map(|(_, t)| t).collect();
        let steps: Vec<i32> = targets.windows(2).map(|p| p[1] - p[0]).collect();
        assert!(steps.iter().all(|s| s.abs() <= step_limit), "{name}: {steps:?}");
        assert!(steps.windows(2).all(|p| (p[1] - p[0]).abs() <= change_limit), "{name}: {steps:?}");
        let lag: Vec<i32> = (250..300).map(|n| wanted[n] - targets[n]).collect();
        assert!(
            lag.iter().all(|l| *l == lag[0] && (0..2 * per_cycle).contains(l)),
            "{name}: a steady lag {lag:?}"
        );
        let caught = (300..500).find(|n| targets[*n] == wanted[*n]).expect("caught once it holds");
        assert!(targets[caught..] == wanted[caught..], "{name} passes the target through once caught");
    }
    let from = bench.tick + 1;
    let mut after = Vec::new();
    for _ in 0..10 {
        bench.wanted += 4 * step_limit;
        after.push(bench.wanted);
        bench.cycle(Lifecycle::Armed, false);
    }
    for name in bench.drives() {
        let targets: Vec<i32> = bench.rpdos_of(&name, from).into_iter().map(|(_, t)| t).collect();
        assert_eq!(targets, after, "{name}: once rejoined, the cueing's own motion is the drive's");
    }
}

#[test]
fn a_drive_s_target_is_read_and_written_as_a_signed_32_bit_number() {
    let bench = Bench::new();
    let config = DriveConfig { target_byte: 4, ..bench.drive_of("leg_1") };
    let id = bench.map.messages[config.tpdo_message].id;
    let mut drive = DriveTrack::new(config, DT_S, id);
    let mut enabled = [0u8; 8];
    enabled[config.statusword_byte..config.statusword_byte + 2].copy_from_slice(&0x0237u16.to_le_bytes());
    enabled[config.actual_byte..config.actual_byte + 4].copy_from_slice(&(-5i32).to_le_bytes());
    drive.read_tpdo(&enabled);
    assert_eq!((drive.enabled(), drive.actual), (true, -5));
    drive.rejoin = None;
    let mut data = [0u8; 8];
    data[4..8].copy_from_slice(&(-70_000i32).to_le_bytes());
    let mut frame = Frame::classic(CanId::Standard(0x20C), &data).unwrap();
    drive.complete(&mut frame);
    let d = frame.data();
    assert_eq!(i32::from_le_bytes([d[4], d[5], d[6], d[7]]), -70_000);
    assert_eq!(u16::from_le_bytes([d[0], d[1]]), drive.controlword);
    assert_eq!(drive.last_target, Some(-70_000));
}

#[test]
fn finish_sends_no_sync_where_the_configuration_produces_none() {
    let mut bench = Bench::with(|config| config.sync_every_cycles = 0);
    for _ in 0..100 {
        bench.cycle(Lifecycle::Starting, true);
    }
    let mut last = Vec::new();
    bench.master.finish(&mut |bus, frame| last.push((bus, *frame)));
    let ids: Vec<CanId> = last.iter().map(|(_, f)| f.id()).collect();
    assert_eq!(ids, vec![CanId::Standard(0x000); bench.nodes.len()], "an NMT stop a node, and nothing else");
}
