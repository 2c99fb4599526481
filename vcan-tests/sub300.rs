//! The SUB 300 console (`hw-profiles/sub300-console.toml`) driving the SUB 300 model through
//! the bridge on the virtual bus, cycle by cycle: the mode selector onto the runtime's modes
//! (ON/OFF arming the displays), HOLD freezing every frame, a stale or half-turned selector
//! holding instead of resetting, the heading hold turning to the selector's setpoint with the
//! twist's trim, and the displays scaled bit for bit.

use hilbridge::cycle::Lifecycle;
use hilbridge::rov::vehicle::Rov;
use hilbridge::sim::Mode;

use crate::runtime::Rig;

fn console() -> Rig {
    Rig::on("hw-profiles/sub300-console.toml", Rov::new(hilbridge::vehicle::sub300()).unwrap(), false)
}

fn rov(rig: &Rig) -> &Rov {
    rig.bridge.vehicle().rov().expect("the SUB 300 runs")
}

/// Switched off, then ON at INITIAL CONDITION (arming), then RUN with both holds on.
fn switched_on_and_running() -> Rig {
    let mut rig = console();
    rig.console.insert("mode.on", 0.0);
    rig.run(1.0);
    rig.console.insert("mode.on", 1.0);
    rig.console.insert("mode.initial_condition", 1.0);
    rig.run(3.0);
    rig.console.insert("mode.initial_condition", 0.0);
    rig.console.insert("mode.run", 1.0);
    rig.console.insert("heading.auto", 1.0);
    rig.console.insert("depth.auto", 1.0);
    rig.run(0.5);
    rig
}

#[test]
fn the_on_switch_arms_and_the_selector_positions_are_the_runtime_modes() {
    let mut rig = console();
    rig.console.insert("mode.on", 0.0);
    rig.run(1.0);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Ready, "OFF: simulating, displays neutral");
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Zero, "OFF waits at the initial condition");
    assert_eq!(rig.panel("rov.depth"), 0.0, "neutral until armed");
    rig.console.insert("mode.on", 1.0);
    rig.console.insert("mode.initial_condition", 1.0);
    rig.run(3.0);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "ON's rising edge arms");
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Zero);
    assert!(
        (rig.panel("rov.depth") - 50.0).abs() < 1e-9,
        "the initial 50 m, ramped in: {}",
        rig.panel("rov.depth")
    );
    rig.console.insert("mode.initial_condition", 0.0);
    rig.console.insert("mode.run", 1.0);
    rig.console.insert("joystick.x", 0.8);
    rig.run(5.0);
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Normal, "RUN");
    assert!(rov(&rig).state().nu[0] > 0.3, "ahead: u = {}", rov(&rig).state().nu[0]);
    for thruster in 1..=4 {
        let rpm = rig.panel(&format!("rov.thruster_rpm_{thruster}"));
        assert!(rpm > 300.0, "thruster {thruster} pushes ahead: {rpm} rpm");
    }
    rig.console.insert("mode.on", 0.0);
    rig.run(0.2);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Ready, "OFF disarms");
    assert_eq!(rov(&rig).state().nu[0], 0.0, "and puts the vehicle back at rest");
}

#[test]
fn hold_freezes_the_vehicle_and_every_display_frame_exactly() {
    let mut rig = switched_on_and_running();
    rig.console.insert("joystick.x", 0.5);
    rig.console.insert("heading.setpoint", 45.0);
    rig.run(6.0);
    rig.console.insert("mode.run", 0.0);
    rig.console.insert("mode.hold", 1.0);
    rig.run(0.1);
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Freeze);
    let frozen = *rov(&rig).state();
    let before: Vec<u64> = ["rov.depth", "rov.heading", "rov.thruster_rpm_1", "rov.thruster_rpm_5"]
        .iter()
        .map(|q| rig.raw(q))
        .collect();
    rig.console.insert("joystick.x", -1.0);
    rig.run(5.0);
    assert_eq!(*rov(&rig).state(), frozen, "HOLD: the state bit for bit, whatever the sticks do");
    let after: Vec<u64> = ["rov.depth", "rov.heading", "rov.thruster_rpm_1", "rov.thruster_rpm_5"]
        .iter()
        .map(|q| rig.raw(q))
        .collect();
    assert_eq!(after, before, "and the displays' raw counts");
    let vehicle = rig.bridge.vehicle();
    for (quantity, factor) in
        [("rov.depth", 0.1), ("rov.heading", 0.1), ("rov.depth_rate", 0.1), ("rov.thruster_rpm_2", 1.0)]
    {
        let expected = (vehicle.quantity(quantity).unwrap() / factor).round() as i64;
        let raw = rig.raw(quantity) as i64;
        let raw = if quantity == "rov.depth_rate" || quantity.contains("rpm") {
            i64::from(raw as u16 as i16)
        } else {
            raw
        };
        assert_eq!(raw, expected, "{quantity}: raw {raw}, the vehicle's value scaled {expected}");
    }
}

#[test]
fn a_stale_or_half_turned_selector_holds_instead_of_resetting() {
    let mut rig = switched_on_and_running();
    rig.console.insert("joystick.x", 0.5);
    rig.run(4.0);
    rig.muted.push("mode_selector");
    rig.run(0.5);
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Freeze, "a stale selector holds");
    assert!(rov(&rig).state().nu[0] > 0.1, "the session is not thrown back to its start");
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "the mode selector is not a critical input");
    rig.muted.clear();
    rig.run(0.2);
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Normal, "back in RUN with its frames");
    rig.console.insert("mode.run", 0.0);
    rig.run(0.2);
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Freeze, "between positions: HOLD");
}

#[test]
fn the_heading_hold_turns_to_the_selector_and_the_twist_trims_it_thirty_degrees() {
    let mut rig = switched_on_and_running();
    rig.console.insert("heading.setpoint", 90.0);
    rig.run(20.0);
    let heading = rig.panel("rov.heading");
    assert!((heading - 90.0).abs() < 1.0, "turned to 090: display {heading}");
    assert!((rig.panel("rov.heading_setpoint") - 90.0).abs() < 0.1);
    let depth = rig.panel("rov.depth");
    assert!((depth - 50.0).abs() < 0.3, "the depth hold kept 50 m: {depth}");
    rig.console.insert("joystick.twist", 1.0);
    rig.run(20.0);
    let setpoint = rig.panel("rov.heading_setpoint");
    assert!((setpoint - 120.0).abs() < 0.2, "full twist trims +30°: {setpoint}");
    assert!(
        (rig.panel("rov.heading") - 120.0).abs() < 1.0,
        "and the vehicle follows: {}",
        rig.panel("rov.heading")
    );
}
