//! The bridge runtime on the in-process virtual bus, stepped cycle by cycle (deterministic):
//! START's I/O check, arming ramps, dial scaling bit for bit, mode buttons, stale input faults
//! and recovery, determinism, and a flood of unrelated frames.

use std::collections::HashMap;

use hilbridge::cycle::{Bridge, BridgeConfig, FaultCause, Lifecycle, TapDirection};
use hilbridge::frame::{CanId, Frame};
use hilbridge::profile::{ChannelMap, Direction};
use hilbridge::sim::{Integrator, Mode, Submersible};
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::{VirtualBus, VirtualPort};

use crate::repo_path;

const RATE_HZ: f64 = 100.0;

/// The bridge on virtual buses, and the rig's end of each bus: a fake DAQ that turns
/// engineering values into raw counts through the map's calibration (it transforms, it does
/// not echo), and a panel that keeps the last frame of every id it receives.
pub(crate) struct Rig {
    pub(crate) bridge: Bridge<VirtualPort>,
    buses: Vec<VirtualBus>,
    ports: Vec<VirtualPort>,
    pub(crate) console: HashMap<&'static str, f64>,
    pub(crate) daq_silent: bool,
    /// Messages the DAQ does not send (by name), while the others go on.
    pub(crate) muted: Vec<&'static str>,
    received: HashMap<CanId, Frame>,
    pub(crate) sent_log: Vec<Frame>,
}

impl Rig {
    /// The UTNRS cab and vehicle at 100 Hz.
    fn new(arm_on_start: bool) -> Rig {
        Rig::utnrs(ChannelMap::load(&repo_path("hw-profiles/utnrs-cab.toml")).unwrap(), arm_on_start)
    }

    /// `map` (a variant of the UTNRS cab's) driving the UTNRS vehicle at 100 Hz.
    fn utnrs(map: ChannelMap, arm_on_start: bool) -> Rig {
        let vehicle = hilbridge::vehicle::load(&repo_path("hw-profiles/vehicles/utnrs.toml")).unwrap();
        let mut rig = Rig::with_map(map, Submersible::new(vehicle, Integrator::Rk4).unwrap(), arm_on_start);
        rig.console.insert("instructor.altitude", 3000.0);
        rig
    }

    /// The channel map at `profile` (repository path) driving `vehicle`, at 100 Hz.
    pub(crate) fn on(
        profile: &str,
        vehicle: impl Into<Box<dyn hilbridge::dynamics::VehicleModel>>,
        arm_on_start: bool,
    ) -> Rig {
        Rig::with_map(ChannelMap::load(&repo_path(profile)).unwrap(), vehicle, arm_on_start)
    }

    /// `map` driving `vehicle`, at 100 Hz.
    pub(crate) fn with_map(
        map: ChannelMap,
        vehicle: impl Into<Box<dyn hilbridge::dynamics::VehicleModel>>,
        arm_on_start: bool,
    ) -> Rig {
        let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(8192)).collect();
        let bridge_ports = buses.iter().map(VirtualBus::attach).collect();
        let ports = buses.iter().map(VirtualBus::attach).collect();
        let config = BridgeConfig { rate_hz: RATE_HZ, arm_on_start, ..BridgeConfig::default() };
        let bridge = Bridge::new(map, vehicle, bridge_ports, config);
        Rig {
            bridge,
            buses,
            ports,
            console: HashMap::new(),
            daq_silent: false,
            muted: Vec::new(),
            received: HashMap::new(),
            sent_log: Vec::new(),
        }
    }

    fn map(&self) -> &ChannelMap {
        self.bridge.map()
    }

    /// Another port on bus `bus` (a device of the rig's own).
    pub(crate) fn attach(&self, bus: usize) -> VirtualPort {
        self.buses[bus].attach()
    }

    /// One cycle: the DAQ sends every from_rig message, the bridge steps, the panel reads.
    pub(crate) fn cycle(&mut self) -> hilbridge::cycle::CycleReport {
        if !self.daq_silent {
            let map = self.bridge.map().clone();
            for (message, spec) in
                map.messages.iter().enumerate().filter(|(_, m)| m.direction == Direction::FromRig)
            {
                if self.muted.contains(&spec.name.as_str()) {
                    continue;
                }
                let console = &self.console;
                let frame = map.encode_message(message, |channel| {
                    let role = map.role_of(channel).spec().name;
                    console.get(role).copied().unwrap_or_else(|| map.resting_value(channel))
                });
                self.ports[spec.bus].try_send(&frame).unwrap();
            }
        }
        let report = self.bridge.step(false);
        self.collect();
        report
    }

    /// The panel's side: takes in every frame the bridge has sent on any bus.
    pub(crate) fn collect(&mut self) {
        for port in &mut self.ports {
            while let Some(r) = port.try_recv().unwrap() {
                self.received.insert(r.frame.id(), r.frame);
                self.sent_log.push(r.frame);
            }
        }
    }

    pub(crate) fn run(&mut self, seconds: f64) {
        for _ in 0..(seconds * RATE_HZ).round() as usize {
            self.cycle();
        }
    }

    /// The engineering value a panel-side decoder reads for a quantity from the last frame.
    pub(crate) fn panel(&self, quantity: &str) -> f64 {
        let map = self.map();
        let signal = map
            .signals
            .iter()
            .find(|s| s.channel.is_some_and(|c| map.role_of(c).spec().name == quantity))
            .unwrap_or_else(|| panic!("{quantity} not in the map"));
        let frame = self.received[&map.messages[signal.message].id];
        map.engineering_value(signal.channel.unwrap(), signal.codec.decode(frame.padded()))
    }

    /// Cycles until every pose axis reads neutral on the motion bus (at most 10 s), no axis
    /// frame stepping further than its velocity limit allows in a cycle (a count of slack).
    fn park_frame_by_frame(&mut self) {
        let limits = self.map().pose_limits();
        let mut previous: Vec<f64> = hilbridge::profile::POSE_AXES.iter().map(|a| self.panel(a)).collect();
        for _ in 0..1000 {
            self.cycle();
            let now: Vec<f64> = hilbridge::profile::POSE_AXES.iter().map(|a| self.panel(a)).collect();
            for (axis, (a, b)) in previous.iter().zip(&now).enumerate() {
                let quantum = (limits[axis].high - limits[axis].low) / 4800.0 + 1e-9;
                assert!(
                    (a - b).abs() <= limits[axis].velocity * 0.01 + quantum,
                    "axis {axis} jumped {a} → {b}"
                );
            }
            previous = now;
            if previous.iter().all(|v| *v == 0.0) {
                return;
            }
        }
        panic!("not parked within 10 s: {previous:?}")
    }

    pub(crate) fn raw(&self, quantity: &str) -> u64 {
        let map = self.map();
        let signal = map
            .signals
            .iter()
            .find(|s| s.channel.is_some_and(|c| map.role_of(c).spec().name == quantity))
            .unwrap();
        signal.codec.layout.extract(self.received[&map.messages[signal.message].id].padded())
    }

    fn press(&mut self, role: &'static str, seconds: f64) {
        self.console.insert(role, 1.0);
        self.run(seconds);
        self.console.insert(role, 0.0);
        self.run(0.2);
    }
}

#[test]
fn start_waits_for_every_expected_frame_and_names_the_missing_ones() {
    let mut rig = Rig::new(true);
    rig.daq_silent = true;
    rig.run(0.5);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Starting);
    assert_eq!(rig.bridge.error_code(), 13);
    let missing: Vec<&str> = rig.bridge.missing_inputs().collect();
    assert_eq!(
        missing,
        ["daq_analog_a", "daq_analog_b", "daq_buttons", "instructor_analog", "instructor_switches"]
    );
    assert_eq!(rig.panel("status.error_code"), 13.0);
    assert_eq!(rig.panel("lamp.ready_simulate"), 0.0);
    rig.daq_silent = false;
    rig.run(0.1);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "--arm arms once the I/O check passes");
    assert_eq!(rig.panel("status.error_code"), 0.0);
}

#[test]
fn start_waits_for_a_missing_input_that_is_not_critical_as_well() {
    let mut rig = Rig::new(true);
    rig.muted.push("instructor_analog");
    rig.run(1.0);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Starting, "no fault, but an expected frame is missing");
    assert_eq!(rig.bridge.error_code(), 13);
    assert_eq!(rig.bridge.missing_inputs().collect::<Vec<_>>(), ["instructor_analog"]);
    rig.muted.clear();
    rig.run(0.1);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed);
}

#[test]
fn outputs_stay_neutral_until_armed_then_ramp_without_jumping() {
    let mut rig = Rig::new(false);
    rig.console.insert("throttle.main", 1.0);
    rig.console.insert("throttle.aux_left", 1.0);
    rig.console.insert("throttle.aux_right", 1.0);
    rig.run(20.0);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Ready);
    assert!(
        rig.bridge.vehicle().downcast::<Submersible>().unwrap().instruments().speed_through_water_kn > 1.0,
        "the sim runs while not armed"
    );
    assert_eq!(rig.raw("instrument.speed_through_water"), 0, "but the dial stays neutral");
    assert_eq!(rig.panel("lamp.armed"), 0.0);
    rig.console.insert("console.arm", 1.0);
    let mut previous = 0.0;
    for _ in 0..600 {
        rig.cycle();
        let speed = rig.panel("instrument.speed_through_water");
        let per_frame = 2.0 * 0.050;
        assert!(
            speed - previous <= per_frame + 1e-3,
            "the dial moves at most its slew per 50 ms frame, {previous} → {speed}"
        );
        previous = speed;
    }
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed);
    assert_eq!(rig.panel("lamp.armed"), 1.0);
    let target = rig.bridge.vehicle().downcast::<Submersible>().unwrap().instruments().speed_through_water_kn;
    assert!(
        (rig.panel("instrument.speed_through_water") - target).abs() < 1e-3,
        "ramped in: {previous} vs {target}"
    );
}

#[test]
fn dial_frames_carry_the_instruments_scaled_bit_for_bit() {
    let mut rig = Rig::new(true);
    rig.console.insert("throttle.main", 0.8);
    rig.console.insert("helm.rudder", 20.0);
    rig.console.insert("ballast.variable_pump", 1.0);
    rig.run(90.0);
    let i = rig.bridge.vehicle().downcast::<Submersible>().unwrap().instruments();
    let counts = |value: f64, low: f64, high: f64| {
        ((value - low) / (high - low) * 65535.0).round().clamp(0.0, 65535.0) as u64
    };
    assert_eq!(rig.raw("instrument.heading"), counts(i.heading_deg, 0.0, 360.0), "heading {}", i.heading_deg);
    assert!((i.rudder_angle_deg - 20.0).abs() < 0.1, "the DAQ's 12-bit rudder reads {}", i.rudder_angle_deg);
    assert_eq!(rig.raw("instrument.rudder_angle"), counts(i.rudder_angle_deg, -90.0, 90.0));
    assert_eq!(rig.raw("instrument.main_thruster_speed"), counts(i.main_thruster_speed_kn, 0.0, 6.0));
    assert_eq!(rig.raw("instrument.depth"), counts(i.depth_ft, 0.0, 9000.0), "depth {}", i.depth_ft);
    assert!(i.depth_ft > 1.0 && i.speed_through_water_kn > 1.0, "it dived and moved: {i:?}");
    assert_eq!(rig.panel("indicator.variable_ballast"), 1.0);
    assert_eq!(rig.panel("status.mode"), 0.0);
    assert!(rig.panel("status.cycle_counter") >= 8990.0);
}

#[test]
fn freeze_and_zero_buttons_change_the_mode_as_the_seeds_order_them() {
    let mut rig = Rig::new(true);
    rig.console.insert("throttle.main", 0.5);
    rig.run(10.0);
    rig.press("console.freeze", 0.1);
    assert_eq!(rig.bridge.vehicle().downcast::<Submersible>().unwrap().mode(), Mode::Freeze);
    let held = *rig.bridge.vehicle().downcast::<Submersible>().unwrap().state();
    rig.run(2.0);
    assert_eq!(*rig.bridge.vehicle().downcast::<Submersible>().unwrap().state(), held, "freeze holds");
    assert_eq!((rig.panel("status.mode"), rig.panel("lamp.freeze")), (1.0, 1.0));
    rig.press("console.zero_mode", 0.1);
    assert_eq!(
        rig.bridge.vehicle().downcast::<Submersible>().unwrap().mode(),
        Mode::Zero,
        "zero overrides freeze"
    );
    assert_eq!((rig.panel("status.mode"), rig.panel("lamp.zero_mode")), (2.0, 1.0));
    rig.press("console.zero_mode", 0.1);
    assert_eq!(
        rig.bridge.vehicle().downcast::<Submersible>().unwrap().mode(),
        Mode::Freeze,
        "zero off: still frozen"
    );
    rig.press("console.freeze", 0.1);
    assert_eq!(rig.bridge.vehicle().downcast::<Submersible>().unwrap().mode(), Mode::Normal);
    rig.console.insert("console.freeze", 1.0);
    rig.run(0.02);
    assert_eq!(
        rig.bridge.vehicle().downcast::<Submersible>().unwrap().mode(),
        Mode::Normal,
        "a 20 ms blip is debounced away (30 ms)"
    );
}

#[test]
fn a_stale_critical_input_faults_holds_the_dials_and_needs_a_rearm() {
    let mut rig = Rig::new(false);
    rig.console.insert("console.arm", 1.0);
    rig.console.insert("throttle.main", 1.0);
    rig.run(30.0);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed);
    let speed = rig.panel("instrument.speed_through_water");
    rig.daq_silent = true;
    rig.run(0.09);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "not yet past the 100 ms timeout");
    rig.run(0.05);
    assert!(
        matches!(rig.bridge.lifecycle(), Lifecycle::Fault(FaultCause::StaleInput(_))),
        "{:?}",
        rig.bridge.lifecycle()
    );
    rig.run(1.0);
    assert_eq!(rig.panel("status.error_code"), 10.0);
    assert_eq!((rig.panel("lamp.fault"), rig.panel("lamp.ready_simulate")), (1.0, 0.0));
    assert!((rig.panel("instrument.speed_through_water") - speed).abs() < 0.05, "dials hold");
    let frozen = *rig.bridge.vehicle().downcast::<Submersible>().unwrap().state();
    rig.daq_silent = false;
    rig.run(1.0);
    assert_eq!(
        *rig.bridge.vehicle().downcast::<Submersible>().unwrap().state(),
        frozen,
        "still frozen with the frames back: a re-arm is needed"
    );
    rig.console.insert("console.arm", 0.0);
    rig.run(0.2);
    rig.console.insert("console.arm", 1.0);
    rig.run(0.2);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "re-armed");
    assert_eq!(rig.panel("status.fault_count"), 1.0);
}

#[test]
fn the_arm_switch_alone_and_the_disarm_command_alone_each_disarm() {
    let mut rig = Rig::new(false);
    rig.console.insert("console.arm", 0.0);
    rig.run(1.0);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Ready);
    rig.console.insert("console.arm", 1.0);
    rig.run(0.2);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "the switch's rising edge arms");
    rig.console.insert("console.arm", 0.0);
    rig.run(0.2);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Ready, "its falling edge alone disarms");
    rig.console.insert("console.arm", 1.0);
    rig.run(0.2);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed);
    rig.bridge.apply(hilbridge::cycle::Command::Disarm);
    rig.run(0.2);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Ready, "the command alone disarms, the switch still on");
}

#[test]
fn an_arm_during_a_fault_that_persists_keeps_the_fault_and_never_arms_by_itself_later() {
    let mut rig = Rig::new(false);
    rig.console.insert("console.arm", 0.0);
    rig.run(1.0);
    rig.console.insert("console.arm", 1.0);
    rig.run(0.2);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed);
    rig.daq_silent = true;
    rig.run(0.3);
    assert!(matches!(rig.bridge.lifecycle(), Lifecycle::Fault(FaultCause::StaleInput(_))));
    rig.bridge.apply(hilbridge::cycle::Command::Arm);
    rig.run(0.2);
    assert!(
        matches!(rig.bridge.lifecycle(), Lifecycle::Fault(FaultCause::StaleInput(_))),
        "re-arming while the input is still stale is refused: {:?}",
        rig.bridge.lifecycle()
    );
    assert_eq!(rig.bridge.error_code(), 10, "and the fault keeps its code");
    rig.daq_silent = false;
    rig.run(1.0);
    assert!(
        matches!(rig.bridge.lifecycle(), Lifecycle::Fault(_)),
        "the refused arm is not remembered: the frames coming back do not arm it ({:?})",
        rig.bridge.lifecycle()
    );
}

#[test]
fn a_bus_off_faults_the_bridge() {
    let mut rig = Rig::new(true);
    rig.run(1.0);
    let bus_off = Frame::error(0x40, &[0; 8]).unwrap();
    rig.ports[0].try_send(&bus_off).unwrap();
    rig.run(0.2);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Fault(FaultCause::BusOff(0)));
    assert_eq!(rig.panel("status.error_code"), 11.0);
}

#[test]
fn the_same_console_gives_the_same_frames_bit_for_bit() {
    let session = || {
        let mut rig = Rig::new(true);
        rig.console.insert("throttle.main", 0.6);
        rig.run(5.0);
        rig.console.insert("helm.rudder", -25.0);
        rig.console.insert("trim.pitch_aft", 1.0);
        rig.run(5.0);
        rig.sent_log
    };
    let (a, b) = (session(), session());
    assert!(a.len() > 1000);
    assert_eq!(a, b);
}

#[test]
fn a_flood_of_unrelated_frames_is_counted_and_costs_no_cycle() {
    let mut rig = Rig::new(true);
    rig.run(1.0);
    let mut flood = rig.buses[0].attach();
    for cycle in 0..200 {
        for n in 0..80u16 {
            flood
                .try_send(&Frame::classic(CanId::Standard(0x700 + (n % 0x80)), &[cycle as u8]).unwrap())
                .unwrap();
        }
        let report = rig.cycle();
        assert_eq!(report.lifecycle, Lifecycle::Armed);
    }
    let counters = rig.bridge.counters();
    assert_eq!(counters.inputs.unknown, 16_000);
    assert_eq!(counters.faults, 0);
}

#[test]
fn the_washout_cues_the_platform_and_a_stale_input_parks_it_along_the_ramp_frame_by_frame() {
    let mut rig = Rig::new(true);
    rig.run(2.5);
    rig.console.insert("throttle.main", 1.0);
    rig.console.insert("throttle.aux_left", 1.0);
    rig.console.insert("throttle.aux_right", 1.0);
    rig.console.insert("helm.rudder", 40.0);
    rig.run(6.0);
    let cued: Vec<f64> =
        ["motion.surge", "motion.yaw", "motion.pitch"].iter().map(|a| rig.panel(a)).collect();
    assert!(cued.iter().any(|v| v.abs() > 0.01), "acceleration and turn give motion cues: {cued:?}");
    rig.daq_silent = true;
    rig.park_frame_by_frame();
    assert!(matches!(rig.bridge.lifecycle(), Lifecycle::Fault(FaultCause::StaleInput(_))));
}

/// The instructor's emergency stop while armed, cueing and with dials away from neutral: the
/// motion base parks along its fault ramp frame by frame (never the arming blend), every dial and
/// lamp goes to neutral within its slew (a fault otherwise holds them), and the stop latches: no
/// arm, START or arm switch re-arms until it is reset, and the reset alone arms nothing.
#[test]
fn an_emergency_stop_parks_along_the_fault_ramp_sends_every_output_to_neutral_and_latches() {
    use hilbridge::cycle::Command;
    let mut rig = Rig::new(true);
    rig.run(2.5);
    rig.console.insert("throttle.main", 1.0);
    rig.console.insert("helm.rudder", 40.0);
    rig.run(6.0);
    let dials: Vec<(String, f64)> = rig
        .map()
        .outputs
        .iter()
        .filter(|o| !hilbridge::roles::is_bridge_own(o.quantity))
        .map(|o| (o.quantity.spec().name.to_owned(), o.neutral))
        .collect();
    let away = dials.iter().filter(|(name, neutral)| (rig.panel(name) - neutral).abs() > 1.0).count();
    assert!(away >= 3, "the rudder, the thruster and more dials read away from neutral: {away}");
    let cued: Vec<f64> = hilbridge::profile::POSE_AXES.iter().map(|a| rig.panel(a)).collect();
    assert!(cued.iter().any(|v| v.abs() > 0.01), "cueing: {cued:?}");

    rig.bridge.apply(Command::EmergencyStop);
    rig.park_frame_by_frame();
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Fault(FaultCause::EmergencyStop));
    assert_eq!((rig.bridge.error_code(), rig.panel("status.error_code")), (20, 20.0));
    assert!(rig.bridge.emergency_stop(), "latched");
    rig.run(10.0);
    for (name, neutral) in &dials {
        assert!(
            (rig.panel(name) - neutral).abs() < 0.05,
            "{name} at {} for neutral {neutral}",
            rig.panel(name)
        );
    }

    rig.bridge.apply(Command::Arm);
    rig.run(1.0);
    rig.console.insert("console.arm", 0.0);
    rig.run(0.2);
    rig.console.insert("console.arm", 1.0);
    rig.run(1.0);
    assert_eq!(
        rig.bridge.lifecycle(),
        Lifecycle::Fault(FaultCause::EmergencyStop),
        "latched: nothing re-arms"
    );
    rig.bridge.apply(Command::ResetEmergencyStop);
    rig.run(1.0);
    assert!(!rig.bridge.emergency_stop());
    assert_eq!(
        rig.bridge.lifecycle(),
        Lifecycle::Fault(FaultCause::EmergencyStop),
        "the reset alone arms nothing"
    );
    rig.bridge.apply(Command::Arm);
    rig.run(1.0);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "reset, then armed again");
    assert_eq!(rig.bridge.counters().faults, 1, "one fault, however long it was latched");
}

/// A shutdown (what SIGTERM starts) while armed and cueing: the blend ramps out over the
/// arming time and the motion base parks; the shutdown is complete only then, and its last act
/// is one more frame of every to_rig message, each counted and handed to the recorder.
#[test]
fn a_shutdown_ramps_out_parks_and_ends_with_one_recorded_frame_of_every_to_rig_message() {
    let mut rig = Rig::new(true);
    rig.run(2.5);
    rig.console.insert("throttle.main", 1.0);
    rig.console.insert("helm.rudder", 40.0);
    rig.run(6.0);
    let axes = hilbridge::profile::POSE_AXES;
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed);
    assert!(axes.iter().any(|a| rig.panel(a).abs() > 0.01), "cueing before the shutdown");
    assert!(!rig.bridge.shutdown_complete(), "an armed rig is not shut down");
    assert_eq!(rig.panel("lamp.ready_simulate"), 1.0, "armed and on time");
    rig.bridge.begin_shutdown();
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Parking);
    assert!(!rig.bridge.shutdown_complete(), "nothing has ramped out yet");
    let arm_time_s = rig.map().motion.as_ref().unwrap().arm_time_s;
    let ramp_cycles = (arm_time_s * RATE_HZ).round() as usize;
    let (mut cycles, mut level) = (0, 1.0);
    while !rig.bridge.shutdown_complete() {
        let report = rig.cycle();
        assert_eq!(report.lifecycle, Lifecycle::Parking, "a shutdown is never undone");
        let expected = (level - 1.0 / (arm_time_s * RATE_HZ)).max(0.0);
        assert!((report.level - expected).abs() < 1e-12, "the blend ramps out: {level} → {}", report.level);
        level = report.level;
        cycles += 1;
        assert!(cycles < 2000, "not parked in 20 s: {:?}", axes.map(|a| rig.panel(a)));
    }
    assert!(cycles >= ramp_cycles, "complete after {cycles} cycles, within the {ramp_cycles}-cycle ramp");
    assert_eq!(axes.map(|a| rig.panel(a)), [0.0; 6], "parked at neutral");
    assert_eq!((rig.panel("lamp.armed"), rig.panel("lamp.ready_simulate")), (0.0, 0.0));
    let (tap, taps) = std::sync::mpsc::sync_channel(1024);
    rig.bridge.set_tap(tap);
    let (sent_before, tx_before) = (rig.sent_log.len(), rig.bridge.counters().tx_frames);
    rig.bridge.send_final_frames();
    rig.collect();
    let map = rig.map().clone();
    let to_rig: Vec<CanId> =
        map.messages.iter().filter(|m| m.direction == Direction::ToRig).map(|m| m.id).collect();
    let recorded: Vec<_> = taps.try_iter().collect();
    assert!(recorded.iter().all(|r| r.direction == TapDirection::Tx));
    assert_eq!(recorded.iter().map(|r| r.frame.id()).collect::<Vec<_>>(), to_rig, "in the map's order");
    let mut on_the_bus: Vec<Frame> = rig.sent_log[sent_before..].to_vec();
    let mut in_the_recording: Vec<Frame> = recorded.iter().map(|r| r.frame).collect();
    on_the_bus.sort_by_key(|f| (f.id(), f.data().to_vec()));
    in_the_recording.sort_by_key(|f| (f.id(), f.data().to_vec()));
    assert_eq!(on_the_bus, in_the_recording, "each frame sent is the frame recorded");
    assert_eq!(rig.bridge.counters().tx_frames - tx_before, to_rig.len() as u64, "and each is counted");
}

/// A profile whose motion base is not cued (`washout = false`) keeps every axis, pose and
/// actuator, at neutral while armed and manoeuvring.
#[test]
fn without_the_washout_the_motion_base_stays_at_neutral_while_armed() {
    let text = std::fs::read_to_string(repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let uncued = text.replace("washout = true\n", "washout = false\n");
    assert_ne!(uncued, text);
    let mut rig = Rig::utnrs(hilbridge::profile::parse("uncued.toml", &uncued).unwrap(), true);
    rig.run(2.5);
    rig.console.insert("throttle.main", 1.0);
    rig.console.insert("helm.rudder", 40.0);
    let axes: Vec<(String, f64)> =
        (rig.map().axes.iter()).map(|a| (a.quantity.spec().name.to_owned(), a.neutral)).collect();
    for _ in 0..600 {
        rig.cycle();
        for (axis, neutral) in &axes {
            assert!((rig.panel(axis) - neutral).abs() < 1e-4, "{axis} at {} of {neutral}", rig.panel(axis));
        }
    }
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed);
    assert!(rig.panel("instrument.speed_through_water") > 0.1, "under way");
}

/// The washout runs on while armed: a throttle step's onset shows as surge and is washed back
/// out, and a disarm and re-arm settles it again on the cues of the moment (no transient).
#[test]
fn an_armed_platform_shows_a_throttle_steps_onset_in_surge_and_washes_it_out() {
    let mut rig = Rig::new(true);
    rig.run(3.0);
    assert_eq!(rig.panel("motion.surge"), 0.0, "at rest, armed and ramped in");
    rig.console.insert("throttle.main", 1.0);
    let mut peak = 0.0f64;
    for _ in 0..300 {
        rig.cycle();
        peak = peak.max(rig.panel("motion.surge").abs());
    }
    rig.run(30.0);
    let washed = rig.panel("motion.surge").abs();
    assert!(peak > 0.005, "the onset of the acceleration is cued in surge: peak {peak} m");
    assert!(washed < peak / 4.0, "and washed out: {washed} m of a {peak} m peak");
}

#[test]
fn a_streak_of_overruns_faults_the_bridge_but_a_single_one_does_not() {
    let mut rig = Rig::new(true);
    rig.run(1.0);
    for _ in 0..4 {
        assert_eq!(rig.bridge.step(true).lifecycle, Lifecycle::Armed, "fewer than 5 overruns in a row");
    }
    rig.cycle();
    for _ in 0..4 {
        rig.bridge.step(true);
    }
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "the streak was broken");
    rig.bridge.step(true);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Fault(FaultCause::Overruns));
    rig.run(0.2);
    assert_eq!(rig.panel("status.error_code"), 12.0);
    assert_eq!(rig.panel("status.overrun_count"), 9.0);
}

/// A vehicle whose model diverges (an NPS AUV II given a wildly destabilising yaw coefficient,
/// N'r = +5, flown from the UTNRS cab): once its state is no longer finite the bridge faults
/// (code 16), the dials hold their last finite values and nothing non-finite reaches the bus.
#[test]
fn a_diverging_vehicle_model_faults_the_bridge_and_never_reaches_a_dial() {
    let text = std::fs::read_to_string(repo_path("hw-profiles/vehicles/npsauv.toml")).unwrap();
    let unstable = text.replace("r = -1.6e-2\n", "r = 5.0\n");
    assert_ne!(unstable, text);
    let params = hilbridge::vehicle::standard::parse("unstable.toml", &unstable).unwrap();
    let vehicle = hilbridge::standard::StandardVehicle::new(params).unwrap();
    let boxed: Box<dyn hilbridge::dynamics::VehicleModel> = Box::new(vehicle);
    let mut rig = Rig::on("hw-profiles/utnrs-cab.toml", boxed, true);
    rig.console.insert("throttle.main", 1.0);
    rig.console.insert("helm.rudder", 5.0);
    for _ in 0..3000 {
        rig.cycle();
        if matches!(rig.bridge.lifecycle(), Lifecycle::Fault(_)) {
            break;
        }
    }
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Fault(FaultCause::Simulation));
    rig.run(1.0);
    assert_eq!(rig.panel("status.error_code"), 16.0);
    assert_eq!(rig.panel("lamp.fault"), 1.0);
    for quantity in ["instrument.heading", "instrument.depth", "instrument.pitch", "instrument.roll"] {
        assert!(rig.panel(quantity).is_finite(), "{quantity} holds a finite value");
    }
    let map = rig.bridge.map().clone();
    for frame in &rig.sent_log {
        let Some(message) = map.message_on(1, frame.id()).or_else(|| map.message_on(2, frame.id())) else {
            continue;
        };
        for signal in &map.signals[map.messages[message].signals.clone()] {
            if let Some(channel) = signal.channel {
                let value = map.engineering_value(channel, signal.codec.decode(frame.padded()));
                assert!(value.is_finite(), "{}: {value}", signal.name);
            }
        }
    }
}
