//! The bridge's CANopen master against simulated nodes on the virtual bus, cycle by cycle
//! (deterministic): a CiA 401 I/O module and six CiA 402 drives (`support/canopen_nodes.rs`)
//! that interpret what the master sends, booting in any order, refusing, rebooting, faulting.

use hilbridge::attach::canopen_master::{Master, explain};
use hilbridge::canopen::NmtState;
use hilbridge::cycle::devices::{DeviceFault, DeviceProblem, DeviceStatus};
use hilbridge::cycle::{FaultCause, Lifecycle};
use hilbridge::sim::{Integrator, Submersible};

use crate::repo_path;
use crate::runtime::Rig;

#[path = "support/canopen_nodes.rs"]
mod canopen_nodes;

use canopen_nodes::{DT_MS, SimNode};

const IO_NODE: u8 = 1;
const DRIVES: [u8; 6] = [11, 12, 13, 14, 15, 16];
/// Counts per metre of leg extension (the profile's raw range over its engineering range).
const COUNTS_PER_M: f64 = 1_000_000.0;

/// The UTNRS cab on CANopen: the bridge with its master, the instructor's frames from the fake
/// DAQ, and the I/O module and six drives simulated.
struct CanopenRig {
    rig: Rig,
    nodes: Vec<SimNode>,
}

impl CanopenRig {
    fn new(arm_on_start: bool) -> CanopenRig {
        CanopenRig::with_boot_delays(arm_on_start, [0; 7])
    }

    /// With each node's boot-up `delays[i]` cycles after its reset (I/O module first).
    fn with_boot_delays(arm_on_start: bool, delays: [u32; 7]) -> CanopenRig {
        let vehicle = hilbridge::vehicle::load(&repo_path("hw-profiles/vehicles/utnrs.toml")).unwrap();
        let submersible = Submersible::new(vehicle, Integrator::Rk4).unwrap();
        let mut rig = Rig::on("hw-profiles/utnrs-canopen.toml", submersible, arm_on_start);
        rig.console.insert("instructor.altitude", 3000.0);
        let map = rig.bridge.map().clone();
        let config = map.canopen.clone().expect("the profile has CANopen nodes");
        rig.bridge.set_devices(Box::new(Master::new(config, &map, f64::from(DT_MS) / 1000.0)));
        rig.muted = vec!["io_digital", "io_analog_a", "io_analog_b"];
        for n in 1..=6 {
            rig.muted.push(
                ["drive_1_tx", "drive_2_tx", "drive_3_tx", "drive_4_tx", "drive_5_tx", "drive_6_tx"][n - 1],
            );
        }
        let nodes = canopen_nodes::nodes_of(&map, &delays, |bus| rig.attach(bus));
        assert_eq!(nodes.iter().map(SimNode::id).collect::<Vec<_>>(), [IO_NODE, 11, 12, 13, 14, 15, 16]);
        CanopenRig { rig, nodes }
    }

    fn cycle(&mut self) -> hilbridge::cycle::CycleReport {
        for node in &mut self.nodes {
            node.poll();
        }
        self.rig.cycle()
    }

    fn run(&mut self, seconds: f64) {
        for _ in 0..(seconds * 100.0).round() as usize {
            self.cycle();
        }
    }

    /// Runs until `done` holds, at most `seconds`; panics naming `what` otherwise.
    fn run_until(&mut self, seconds: f64, what: &str, done: impl Fn(&CanopenRig) -> bool) {
        for _ in 0..(seconds * 100.0).round() as usize {
            self.cycle();
            if done(self) {
                return;
            }
        }
        panic!(
            "{what} within {seconds} s: {:?}, {:?}",
            self.rig.bridge.lifecycle(),
            self.rig.bridge.device_status()
        );
    }

    /// Lets every node take the frames of the bridge's last cycle.
    fn settle(&mut self) {
        for node in &mut self.nodes {
            node.poll();
        }
    }

    fn drive(&self, leg: usize) -> &SimNode {
        &self.nodes[leg]
    }

    fn arm_switch(&mut self, on: bool) {
        let io = &mut self.nodes[0];
        io.set(0x6000, 2, if on { 0x0E } else { 0x1E });
    }

    fn enabled(&self) -> Vec<bool> {
        self.nodes[1..].iter().map(|n| n.statusword() & 0x6F == 0x27).collect()
    }

    /// The target position the bridge sent leg `leg` (1..=6) last, from the frames the drive
    /// received.
    fn targets(&self, leg: usize) -> Vec<(u16, i32)> {
        let id = 0x200 + u32::from(DRIVES[leg - 1]);
        self.nodes[leg]
            .received
            .iter()
            .filter(|f| f.id().raw() == id)
            .map(|f| {
                let d = f.data();
                (u16::from_le_bytes([d[0], d[1]]), i32::from_le_bytes([d[2], d[3], d[4], d[5]]))
            })
            .collect()
    }
}

/// Runs until the bridge faults, at most `seconds`; the device fault it names.
fn device_fault(rig: &mut CanopenRig, seconds: f64) -> DeviceFault {
    rig.run_until(seconds, "a fault", |r| matches!(r.rig.bridge.lifecycle(), Lifecycle::Fault(_)));
    match rig.rig.bridge.lifecycle() {
        Lifecycle::Fault(FaultCause::Device(fault)) => fault,
        other => panic!("not a device's fault: {other:?}"),
    }
}

/// Every frame's step within `velocity` and every second difference within `acceleration`
/// (per second and per second squared, at 100 Hz; the tolerance is the counts' rounding).
fn assert_within_limits(positions: &[f64], velocity: f64, acceleration: f64, what: &str) {
    for w in positions.windows(3) {
        let (v, a) = ((w[2] - w[1]) / 0.01, (w[2] - 2.0 * w[1] + w[0]) / 1e-4);
        assert!(v.abs() <= velocity + 1.0, "{what} at {v} counts/s");
        assert!(a.abs() <= acceleration + 2e4, "{what} at {a} counts/s²");
    }
}

fn ready(rig: &CanopenRig) -> bool {
    rig.rig.bridge.lifecycle() == Lifecycle::Ready
}

#[test]
fn start_configures_every_node_reads_it_back_and_starts_it_whatever_order_they_boot_in() {
    let mut rig = CanopenRig::with_boot_delays(false, [30, 5, 60, 0, 12, 45, 3]);
    rig.run(0.2);
    assert_eq!(rig.rig.bridge.lifecycle(), Lifecycle::Starting);
    assert_eq!(rig.rig.bridge.error_code(), 13);
    assert_ne!(rig.rig.bridge.missing_devices(), 0, "START names the nodes still missing");
    rig.run_until(3.0, "ready", ready);
    let io = &rig.nodes[0];
    assert_eq!(io.nmt(), Some(NmtState::Operational));
    assert_eq!(io.get(0x1017, 0), 100);
    assert_eq!(io.get(0x6423, 0), 0);
    assert_eq!((io.get(0x1800, 1), io.get(0x1801, 1), io.get(0x1802, 1)), (0x181, 0x281, 0x381));
    assert_eq!((io.get(0x1A00, 0), io.get(0x1A00, 1), io.get(0x1A00, 2)), (2, 0x6000_0108, 0x6000_0208));
    assert_eq!((io.get(0x1A01, 0), io.get(0x1A01, 4), io.get(0x1A02, 1)), (4, 0x6401_0410, 0x6401_0510));
    for leg in 1..=6 {
        let drive = rig.drive(leg);
        assert_eq!(drive.nmt(), Some(NmtState::Operational));
        assert_eq!(
            (drive.get(0x1017, 0), drive.get(0x6060, 0), drive.get(0x60C2, 1), drive.get(0x60C2, 2)),
            (50, 8, 10, 0xFD)
        );
        assert_eq!(
            (drive.get(0x1400, 1), drive.get(0x1600, 1), drive.get(0x1600, 2)),
            (0x200 + u32::from(DRIVES[leg - 1]), 0x6040_0010, 0x607A_0020)
        );
        assert_eq!((drive.get(0x1A00, 1), drive.get(0x1A00, 2)), (0x6041_0010, 0x6064_0020));
    }
    assert_eq!(rig.rig.bridge.device_status(), DeviceStatus::Ready);
    assert_eq!(rig.rig.bridge.missing_devices(), 0);
    let sdo_requests = |node: &SimNode| {
        node.received.iter().filter(|f| f.id().raw() == 0x600 + u32::from(node.id())).count()
    };
    let io_writes = 1 + (5 + 2) + (5 + 4) + (5 + 4) + 1;
    assert_eq!(sdo_requests(&rig.nodes[0]), 2 * io_writes, "each write and its read-back, once");
}

#[test]
fn io_module_inputs_reach_the_bridge_calibrated() {
    let mut rig = CanopenRig::new(false);
    rig.run_until(3.0, "ready", ready);
    rig.nodes[0].set(0x6401, 1, 16384);
    rig.nodes[0].set(0x6401, 5, (-14_720i16) as u16 as u32);
    rig.run(0.3);
    let map = rig.rig.bridge.map();
    let analog = |role: &str| map.analogs.iter().position(|a| a.role.spec().name == role).unwrap();
    let throttle = rig.rig.bridge.inputs().analog(analog("throttle.main"));
    let deadband = 0.05;
    assert!(
        (throttle - (16384.0 / 32767.0 - deadband) / (1.0 - deadband)).abs() < 0.01,
        "throttle {throttle}"
    );
    let rudder = rig.rig.bridge.inputs().analog(analog("helm.rudder"));
    let (table, deadband) = (45.0 * 14_720.0 / 15_168.0, 1.0);
    let expected = -(table - deadband) * 90.0 / (90.0 - deadband);
    assert!((rudder - expected).abs() < 0.1, "rudder {rudder} along its measured table, {expected}");
}

#[test]
fn drives_enable_only_when_armed_and_follow_the_legs_within_their_limits() {
    let mut rig = CanopenRig::new(false);
    rig.run_until(3.0, "ready", ready);
    rig.run(1.0);
    assert!(rig.enabled().iter().all(|e| !e), "not armed: no drive enabled");
    rig.arm_switch(false);
    rig.run(0.1);
    rig.arm_switch(true);
    rig.run_until(1.0, "armed", |r| r.rig.bridge.lifecycle() == Lifecycle::Armed);
    rig.run_until(0.5, "every drive enabled", |r| r.enabled().iter().all(|e| *e));
    rig.nodes[0].set(0x6401, 1, 32767);
    rig.run(8.0);
    rig.settle();
    for leg in 1..=6 {
        let targets = rig.targets(leg);
        let enabled_at = targets.iter().position(|(cw, _)| *cw == 0x0F).expect("enable operation sent");
        assert_eq!(targets[..enabled_at].iter().map(|(cw, _)| *cw).filter(|cw| *cw == 0x0F).count(), 0);
        let positions: Vec<f64> = targets.iter().map(|(_, t)| f64::from(*t)).collect();
        assert_within_limits(&positions, COUNTS_PER_M, 15.0 * COUNTS_PER_M, &format!("leg {leg}"));
        let axis = rig
            .rig
            .bridge
            .map()
            .axes
            .iter()
            .position(|a| a.quantity.spec().name == format!("motion.actuator_{leg}"))
            .unwrap();
        let expected = rig.rig.bridge.outputs().axis(axis).position * COUNTS_PER_M;
        let sent = f64::from(targets.last().unwrap().1);
        assert!((sent - expected).abs() <= 1.0, "leg {leg}: sent {sent}, the leg's output {expected}");
    }
    let moved = rig.targets(1).iter().map(|(_, t)| *t).max().unwrap()
        - rig.targets(1).iter().map(|(_, t)| *t).min().unwrap();
    assert!(moved > 1000, "the throttle's onset moves the legs ({moved} µm)");
}

fn armed_and_enabled() -> CanopenRig {
    let mut rig = CanopenRig::new(true);
    rig.run_until(3.0, "armed", |r| r.rig.bridge.lifecycle() == Lifecycle::Armed);
    rig.run_until(0.5, "every drive enabled", |r| r.enabled().iter().all(|e| *e));
    rig.nodes[0].set(0x6401, 1, 32767);
    rig.run(3.0);
    rig
}

/// The cycles from a fault on: every enabled drive is sent quick stop at once, then, halted,
/// walked back to enabled and its target ramps to neutral within the rejoin's limits.
fn assert_quick_stop_then_park(rig: &mut CanopenRig, legs: &[usize], from: usize) {
    rig.run(6.0);
    for &leg in legs {
        let targets = &rig.targets(leg)[from..];
        assert_eq!(targets[0].0, 0x0002, "leg {leg}: quick stop the first frame after the fault");
        let walk: Vec<u16> = targets.iter().map(|(cw, _)| *cw).fold(Vec::new(), |mut v, cw| {
            if v.last() != Some(&cw) {
                v.push(cw);
            }
            v
        });
        assert_eq!(&walk[..5], [0x02, 0x00, 0x06, 0x07, 0x0F], "leg {leg}: quick stop, then enabled again");
        let enabled = targets.iter().position(|(cw, _)| *cw == 0x0F).unwrap();
        let positions: Vec<f64> = targets[enabled..].iter().map(|(_, t)| f64::from(*t)).collect();
        assert_within_limits(&positions, 50_000.0, 500_000.0, &format!("leg {leg} rejoining"));
        let last = positions.last().unwrap();
        assert!((last - 873_998.0).abs() <= 1.0, "leg {leg} parked at neutral, {last}");
    }
}

#[test]
fn a_stopped_heartbeat_faults_the_bridge_and_quick_stops_the_drives() {
    let mut rig = armed_and_enabled();
    rig.nodes[3].node.set_silent(true);
    let fault = device_fault(&mut rig, 0.5);
    let from = rig.targets(2).len();
    assert_eq!(fault, DeviceFault { device: 3, problem: DeviceProblem::Silent });
    let names = rig.rig.bridge.device_names();
    assert_eq!(explain(&fault, &names), "leg_3 (node 13) heartbeat stopped");
    assert_eq!(rig.rig.bridge.error_code(), 17);
    assert_quick_stop_then_park(&mut rig, &[1, 2, 4, 5, 6], from);
}

#[test]
fn an_emergency_of_a_critical_class_faults_the_bridge_naming_its_class() {
    let mut rig = armed_and_enabled();
    rig.nodes[5].emergency(0x2310);
    let fault = device_fault(&mut rig, 0.1);
    assert_eq!(fault, DeviceFault { device: 5, problem: DeviceProblem::Emergency { code: 0x2310 } });
    assert_eq!(
        explain(&fault, &rig.rig.bridge.device_names()),
        "leg_5 (node 15) critical emergency 2310 (current)"
    );
}

/// A drive's fault whose emergency is of a class the profile does not mark critical (device
/// specific): its statusword's fault is what faults the bridge.
const DEVICE_SPECIFIC_FAULT: u16 = 0xFF01;

#[test]
fn a_drive_fault_faults_the_bridge_and_a_rearm_resets_it() {
    let mut rig = armed_and_enabled();
    rig.nodes[1].fault_drive(DEVICE_SPECIFIC_FAULT);
    let fault = device_fault(&mut rig, 0.1);
    assert_eq!(fault.device, 1);
    assert!(matches!(fault.problem, DeviceProblem::DriveFault { statusword } if statusword & 0x4F == 0x08));
    rig.run(6.0);
    assert_eq!(
        rig.drive(1).statusword() & 0x4F,
        0x08,
        "a faulted drive is not reset while the bridge is faulted"
    );
    rig.arm_switch(false);
    rig.run(0.1);
    rig.arm_switch(true);
    rig.run_until(3.0, "armed again", |r| r.rig.bridge.lifecycle() == Lifecycle::Armed);
    rig.run_until(0.5, "every drive enabled", |r| r.enabled().iter().all(|e| *e));
}

#[test]
fn a_drive_held_by_its_load_reports_a_following_error_which_faults_the_bridge() {
    let mut rig = armed_and_enabled();
    rig.nodes[4].stall();
    rig.nodes[0].set(0x6401, 1, 0);
    let fault = device_fault(&mut rig, 10.0);
    assert_eq!(fault.device, 4);
    assert!(
        matches!(fault.problem, DeviceProblem::FollowingError { statusword } if statusword & 0x206F == 0x2027),
        "{:?}",
        fault.problem
    );
    let text = explain(&fault, &rig.rig.bridge.device_names());
    assert!(text.starts_with("leg_4 (node 14) following error (statusword 2"), "{text}");
    let from = rig.targets(1).len();
    assert_quick_stop_then_park(&mut rig, &[1, 2, 3, 5, 6], from);
}

#[test]
fn a_write_the_node_refuses_keeps_start_waiting_and_names_node_object_and_abort() {
    let mut rig = CanopenRig::new(false);
    rig.nodes[0].refuse(Some(((0x6423, 0), 0x0609_0030)));
    rig.run(1.0);
    assert_eq!(rig.rig.bridge.lifecycle(), Lifecycle::Starting);
    assert_eq!(rig.rig.bridge.error_code(), 18);
    let DeviceStatus::Refused(fault) = rig.rig.bridge.device_status() else {
        panic!("{:?}", rig.rig.bridge.device_status())
    };
    assert_eq!(
        fault,
        DeviceFault {
            device: 0,
            problem: DeviceProblem::Refused { index: 0x6423, sub: 0, abort: 0x0609_0030 }
        }
    );
    assert_eq!(
        explain(&fault, &rig.rig.bridge.device_names()),
        "cab_io (node 1) refused 6423:00 (abort 06090030): invalid value for parameter"
    );
    assert_eq!(rig.nodes[0].nmt(), Some(NmtState::PreOperational), "a refused node is not started");
    rig.nodes[0].refuse(None);
    rig.run_until(3.0, "ready once the node takes it", ready);
}

#[test]
fn a_value_that_reads_back_different_refuses_start() {
    let mut rig = CanopenRig::new(false);
    rig.nodes[2].alter(((0x1017, 0), 60));
    rig.run(1.0);
    let DeviceStatus::Refused(fault) = rig.rig.bridge.device_status() else { panic!() };
    assert_eq!(
        fault,
        DeviceFault {
            device: 2,
            problem: DeviceProblem::Mismatch { index: 0x1017, sub: 0, wrote: 50, read: 60 }
        }
    );
    assert_eq!(
        explain(&fault, &rig.rig.bridge.device_names()),
        "leg_2 (node 12) 1017:00 reads back 0x3C after 0x32 was written"
    );
}

#[test]
fn a_node_that_reboots_mid_session_faults_and_is_configured_again_on_rearm() {
    let mut rig = armed_and_enabled();
    rig.nodes[0].node.power_on();
    rig.run_until(0.5, "a fault", |r| matches!(r.rig.bridge.lifecycle(), Lifecycle::Fault(_)));
    let Lifecycle::Fault(cause) = rig.rig.bridge.lifecycle() else { panic!() };
    assert!(
        matches!(
            cause,
            FaultCause::Device(DeviceFault {
                device: 0,
                problem: DeviceProblem::LeftOperational { state: 0 }
            })
        ) || matches!(cause, FaultCause::StaleInput(_)),
        "{cause:?}"
    );
    assert_eq!(rig.nodes[0].get(0x1A01, 0), 0, "its mapping is gone with the reboot");
    rig.run(6.0);
    rig.arm_switch(false);
    rig.run(0.1);
    rig.arm_switch(true);
    rig.run_until(4.0, "armed again", |r| r.rig.bridge.lifecycle() == Lifecycle::Armed);
    assert_eq!(rig.nodes[0].get(0x1A01, 0), 4, "configured again");
}

#[test]
fn a_shutdown_parks_then_disables_operation_then_stops_every_node() {
    let mut rig = armed_and_enabled();
    rig.rig.bridge.begin_shutdown();
    rig.run_until(10.0, "the shutdown complete", |r| r.rig.bridge.shutdown_complete());
    for leg in 1..=6 {
        let targets = rig.targets(leg);
        let (cw, last) = *targets.last().unwrap();
        assert_eq!(cw, 0x07, "leg {leg}: disable operation");
        assert!((f64::from(last) - 873_998.0).abs() <= 1.0, "leg {leg} parked at {last}");
        assert_eq!(rig.drive(leg).statusword() & 0x6F, 0x23, "switched on, not enabled");
    }
    rig.run(0.1);
    for node in &rig.nodes {
        let id = node.id();
        assert_eq!(node.nmt(), Some(NmtState::Stopped), "node {id} stopped");
        let stop = node.received.iter().rposition(|f| f.id().raw() == 0 && f.data() == [0x02, id]);
        let last_enable =
            node.received.iter().rposition(|f| f.id().raw() == 0x200 + u32::from(id) && f.data()[0] == 0x0F);
        assert!(stop.is_some() && stop > last_enable, "node {id}: NMT stop after the last enable");
    }
}

#[test]
fn a_shutdown_cut_short_quick_stops_the_moving_drives_and_stops_every_node() {
    let mut rig = armed_and_enabled();
    rig.rig.bridge.begin_shutdown();
    rig.run(0.2);
    assert!(!rig.rig.bridge.shutdown_complete(), "still ramping out");
    rig.rig.bridge.send_final_frames();
    rig.settle();
    for leg in 1..=6 {
        assert_eq!(rig.targets(leg).last().unwrap().0, 0x0002, "leg {leg}: quick stop where it is");
        assert_eq!(rig.drive(leg).statusword() & 0x6F, 0x07, "leg {leg}: quick stop active");
    }
    for node in &rig.nodes {
        assert_eq!(node.nmt(), Some(NmtState::Stopped), "node {} stopped", node.id());
    }
}

#[test]
fn the_same_nodes_give_the_same_frames_bit_for_bit() {
    let run = || {
        let mut rig = armed_and_enabled();
        rig.run(1.0);
        rig.rig.sent_log.clone()
    };
    assert_eq!(run(), run());
}
