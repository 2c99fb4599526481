//! The motion base's own word (`utnrs-motion-base.toml`), cycle by cycle on the virtual bus: a
//! motion computer played here reports its state and an actual pose that follows the pose sent
//! (transformed through the profile's scaling, not echoed). START waits for ready; its fault,
//! emergency stop, ready dropping or going silent, and a following error past its time each fault
//! the bridge by name, park the axes and latch until the platform is clear and the rig re-armed.

use hilbridge::cycle::feedback::MotionProblem;
use hilbridge::cycle::{FaultCause, Lifecycle};
use hilbridge::sim::{Integrator, Submersible};

use crate::runtime::Rig;

const AXES: [&str; 6] = ["surge", "sway", "heave", "roll", "pitch", "yaw"];

/// The UTNRS vehicle behind the cab on the motion base with its motion computer, armed on start.
fn rig() -> Rig {
    let vehicle = hilbridge::vehicle::load(&crate::repo_path("hw-profiles/vehicles/utnrs.toml")).unwrap();
    let sim = Submersible::new(vehicle, Integrator::Rk4).unwrap();
    Rig::on("hw-profiles/utnrs-motion-base.toml", sim, true)
}

/// The pose axis's commanded position now (what the bridge sent last).
fn commanded(rig: &Rig, axis: &str) -> f64 {
    let map = rig.bridge.map();
    let index = map.axes.iter().position(|a| a.quantity.spec().name == format!("motion.{axis}")).unwrap();
    rig.bridge.outputs().axis(index).position
}

/// One cycle of a platform that holds the pose it was sent, `offset` away on heave.
fn follow(rig: &mut Rig, heave_offset: f64) {
    for axis in AXES {
        let actual = commanded(rig, axis) + if axis == "heave" { heave_offset } else { 0.0 };
        rig.console.insert(actual_role(axis), actual);
    }
    rig.cycle();
}

fn actual_role(axis: &str) -> &'static str {
    match axis {
        "surge" => "motion.actual_surge",
        "sway" => "motion.actual_sway",
        "heave" => "motion.actual_heave",
        "roll" => "motion.actual_roll",
        "pitch" => "motion.actual_pitch",
        _ => "motion.actual_yaw",
    }
}

fn follow_for(rig: &mut Rig, cycles: usize) {
    for _ in 0..cycles {
        follow(rig, 0.0);
    }
}

/// Armed with the platform engaged and following.
fn armed() -> Rig {
    let mut rig = rig();
    rig.console.insert("motion.ready", 1.0);
    follow_for(&mut rig, 20);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed);
    rig
}

fn fault(rig: &Rig) -> Option<MotionProblem> {
    match rig.bridge.lifecycle() {
        Lifecycle::Fault(FaultCause::MotionBase(problem)) => Some(problem),
        _ => None,
    }
}

#[test]
fn start_waits_for_the_motion_base_to_be_ready() {
    let mut rig = rig();
    follow_for(&mut rig, 100);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Starting, "every frame is there, the platform not engaged");
    assert!(rig.bridge.motion_base_waiting());
    assert_eq!(rig.bridge.error_code(), 13);
    rig.console.insert("motion.ready", 1.0);
    rig.console.insert("motion.fault", 1.0);
    follow_for(&mut rig, 50);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Starting, "ready, but its fault still asserted");
    rig.console.insert("motion.fault", 0.0);
    follow_for(&mut rig, 3);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed);
    assert!(!rig.bridge.motion_base_waiting());
}

#[test]
fn a_platform_fault_parks_the_axes_and_latches_until_it_clears_and_the_rig_is_re_armed() {
    let mut rig = armed();
    rig.console.insert("motion.fault", 1.0);
    follow_for(&mut rig, 1);
    assert_eq!(fault(&rig), Some(MotionProblem::Fault));
    assert_eq!(rig.bridge.error_code(), 19);
    follow_for(&mut rig, 600);
    assert!(rig.bridge.outputs().parked(rig.bridge.map()), "the axes parked at neutral");
    rig.console.insert("console.start", 1.0);
    follow_for(&mut rig, 5);
    rig.console.insert("console.start", 0.0);
    follow_for(&mut rig, 5);
    assert_eq!(fault(&rig), Some(MotionProblem::Fault), "START refused while the platform asserts its fault");
    rig.console.insert("motion.fault", 0.0);
    follow_for(&mut rig, 50);
    assert_eq!(fault(&rig), Some(MotionProblem::Fault), "cleared at the platform, latched until re-armed");
    rig.console.insert("console.start", 1.0);
    follow_for(&mut rig, 5);
    rig.console.insert("console.start", 0.0);
    follow_for(&mut rig, 5);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "START re-arms once the platform is clear");
}

#[test]
fn an_emergency_stop_and_ready_dropping_or_going_silent_each_fault_by_name() {
    let mut rig = armed();
    rig.console.insert("motion.estop", 1.0);
    follow_for(&mut rig, 1);
    assert_eq!(fault(&rig), Some(MotionProblem::EmergencyStop));

    let mut rig = armed();
    rig.console.insert("motion.ready", 0.0);
    follow_for(&mut rig, 1);
    assert_eq!(fault(&rig), Some(MotionProblem::NotReady));

    let mut rig = armed();
    rig.muted.push("motion_state");
    follow_for(&mut rig, 4);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "within the state frame's 50 ms timeout");
    follow_for(&mut rig, 3);
    assert_eq!(fault(&rig), Some(MotionProblem::NotReady), "a silent motion computer is not ready");
}

#[test]
fn a_following_error_faults_only_once_it_has_lasted_its_time() {
    let mut rig = armed();
    for _ in 0..10 {
        follow(&mut rig, 0.03);
    }
    follow_for(&mut rig, 5);
    for _ in 0..20 {
        follow(&mut rig, 0.03);
    }
    assert_eq!(
        rig.bridge.lifecycle(),
        Lifecycle::Armed,
        "30 mm off for 10 and then 20 cycles: within 200 ms"
    );
    follow(&mut rig, 0.03);
    let heave = rig.bridge.map().axes.iter().position(|a| a.quantity.spec().name == "motion.heave").unwrap();
    assert_eq!(fault(&rig), Some(MotionProblem::FollowingError { axis: heave as u16 }), "the 21st cycle off");
    for _ in 0..5 {
        follow(&mut rig, 0.015);
    }
    assert!(fault(&rig).is_some(), "the fault latches");
}
