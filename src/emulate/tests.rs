//! The emulation against the shipped profiles: scripts read and refused by line, the DAQ's
//! frames at their periods with the console's values, garbage, silence, reboots and floods,
//! the motion base following within its limits and reporting its word, and the instructions.

use super::script::{self, Action, Device, Fault};
use super::*;

fn map(profile: &str) -> ChannelMap {
    ChannelMap::load(std::path::Path::new(&format!("hw-profiles/{profile}.toml"))).unwrap()
}

/// Every frame the emulation sends in `ms` milliseconds, with the time it was sent.
fn run(emulation: &mut Emulation, ms: u32) -> Vec<(u64, usize, Frame)> {
    let mut sent = Vec::new();
    for _ in 0..ms {
        let mut now = Vec::new();
        emulation.tick(1, &mut |bus, frame| now.push((bus, *frame)));
        sent.extend(now.into_iter().map(|(bus, frame)| (emulation.time_ms(), bus, frame)));
    }
    sent
}

fn message(map: &ChannelMap, name: &str) -> usize {
    map.messages.iter().position(|m| m.name == name).unwrap()
}

#[test]
fn a_script_is_read_in_time_order_and_each_bad_line_is_named() {
    let map = map("utnrs-canopen");
    let text = "# a dive\n3.0 throttle.main=0.7 helm.rudder=-10\n1 console.arm=1  # arm first\n\n2.5 fault leg_3 emcy 0x8130\n";
    let steps = script::parse("dive.txt", text, &map).unwrap();
    let throttle = script::input_channel(&map, "throttle.main").unwrap();
    assert_eq!(steps.iter().map(|s| s.at_ms).collect::<Vec<_>>(), [1000, 2500, 3000, 3000]);
    assert_eq!(steps[1].action, Action::Fault(Device::Node(3), Fault::Emergency(0x8130)));
    assert_eq!(steps[2].action, Action::Set(throttle, 0.7));
    let refused = |text: &str| script::parse("s.txt", text, &map).unwrap_err().to_string();
    assert!(refused("1 throttle.main=0.5\nsoon console.arm=1").starts_with("s.txt:2: 'soon' is not a time"));
    assert!(
        refused("1 pedal.brake=1")
            .contains("'pedal.brake' is not an input hw-profiles/utnrs-canopen.toml maps")
    );
    assert!(refused("1 helm.rudder=NaN").contains("helm.rudder: 'NaN' is not a finite number"));
    assert!(refused("1 helm.rudder=91").contains("helm.rudder=91 is outside its range"));
    assert!(refused("1 throttle.main").contains("is not role=value"));
    assert!(refused("-1 console.arm=1").contains("is not a time in seconds"));
    assert!(refused("1").contains("nothing to do"));
    assert!(refused("1 fault leg_9 silent").contains("no device 'leg_9'"));
    assert!(refused("1 fault leg_3 explode").contains("'explode' is not a fault"));
    assert!(
        refused("1 fault cab_io stall").contains("cab_io cannot have 'stall'"),
        "an I/O module is no drive"
    );
    assert!(refused("1 fault cab emcy 5").contains("cab cannot have 'emcy'"));
    assert!(refused("1 fault leg_1 lag 2").contains("lag 2: a fraction of 0..=1"));
    assert!(refused("1 fault cab flood 0").contains("a rate of 1..=20000"));
    assert!(refused("1 fault leg_1 emcy 70000").contains("a code of 0..=0xFFFF"));
    assert!(refused("1 fault leg_1 emcy").contains("emcy needs a number"));
}

#[test]
fn the_demo_scripts_keep_only_the_roles_a_profile_maps() {
    let cab = map("utnrs-cab");
    let steps = script::from_console(script::UTNRS_DEMO, &cab);
    assert_eq!(steps.len(), 16, "every role of the UTNRS script is on the cab");
    let console = map("sub300-console");
    assert!(script::from_console(script::UTNRS_DEMO, &console).is_empty(), "none on the SUB 300 console");
    assert_eq!(script::DEMO_SCRIPTS.map(|(name, _)| name), ["utnrs", "sub300", "standard"]);
}

#[test]
fn the_daq_sends_each_message_at_its_period_with_the_consoles_values() {
    let map = map("utnrs-cab");
    let throttle = script::input_channel(&map, "throttle.main").unwrap();
    let steps = vec![script::Step { at_ms: 100, action: Action::Set(throttle, 0.5) }];
    let mut emulation = Emulation::new(&map, Devices::ALL, steps, EmulationOptions::default());
    let sent = run(&mut emulation, 1000);
    let analog_a = message(&map, "daq_analog_a");
    let spec = &map.messages[analog_a];
    let times: Vec<u64> =
        sent.iter().filter(|(_, b, f)| *b == spec.bus && f.id() == spec.id).map(|(t, _, _)| *t).collect();
    let period = u64::from(spec.timeout_ms.unwrap() / 4);
    assert_eq!(times.len() as u64, 1000 / period, "{times:?}");
    assert!(times.windows(2).all(|w| w[1] - w[0] == period), "{times:?}");
    let last = sent.iter().rev().find(|(_, _, f)| f.id() == spec.id).unwrap().2;
    let signal = map.analogs[match throttle {
        Channel::Analog(i) => i,
        _ => unreachable!(),
    }]
    .signal;
    let read = map.engineering_value(throttle, map.signals[signal].codec.decode(last.padded()));
    assert!((read - 0.5).abs() < 1e-3, "the DAQ's frame reads {read} through the profile");
    let emulation = Emulation::new(
        &map,
        Devices::ALL,
        Vec::new(),
        EmulationOptions { daq_period_ms: Some(7), ..Default::default() },
    );
    assert!(emulation.instructions()[0].contains("every 7 ms"), "{:?}", emulation.instructions());
}

#[test]
fn garbage_silence_a_reboot_and_a_flood_change_what_the_daq_sends() {
    let map = map("utnrs-cab");
    let cab = map.bus_index("cab").unwrap();
    let mut emulation = Emulation::new(&map, Devices::ALL, Vec::new(), EmulationOptions::default());
    let apply =
        |emulation: &mut Emulation, fault| emulation.apply(Action::Fault(Device::Cab, fault), &mut |_, _| {});
    apply(&mut emulation, Fault::Garbage);
    let sent = run(&mut emulation, 100);
    assert!(
        !sent.is_empty() && sent.iter().all(|(_, _, f)| f.data().iter().all(|b| *b == 0xFF)),
        "every bit set"
    );
    apply(&mut emulation, Fault::Silent);
    assert!(run(&mut emulation, 200).is_empty(), "silent");
    apply(&mut emulation, Fault::Back);
    assert!(!run(&mut emulation, 100).is_empty());
    apply(&mut emulation, Fault::Reboot);
    let rebooted_at = emulation.time_ms();
    let sent = run(&mut emulation, 1000);
    let first = sent.first().unwrap().0 - rebooted_at;
    assert!((500..=530).contains(&first), "down for half a second: first frame {first} ms after the reboot");
    apply(&mut emulation, Fault::Flood(2000));
    let flood: Vec<_> =
        run(&mut emulation, 1000).into_iter().filter(|(_, _, f)| f.id() == CanId::Standard(0x001)).collect();
    assert_eq!(flood.len(), 2000, "2,000 frames in a second");
    assert!(flood.iter().all(|(_, bus, _)| *bus == cab), "on the cab's bus only");
    apply(&mut emulation, Fault::Back);
    assert!(
        run(&mut emulation, 100).iter().all(|(_, _, f)| f.id() != CanId::Standard(0x001)),
        "the flood ends with back"
    );
}

#[test]
fn the_motion_base_follows_its_setpoints_within_its_limits_and_reports_its_word() {
    let map = map("utnrs-motion-base");
    let mut emulation = Emulation::new(&map, Devices::ALL, Vec::new(), EmulationOptions::default());
    let heave = map.axes.iter().position(|a| a.quantity.spec().name == "motion.heave").unwrap();
    let limits = map.axes[heave].axis_limits();
    let setpoints = map
        .messages
        .iter()
        .position(|m| {
            m.direction == Direction::ToRig
                && map.signals[m.signals.clone()].iter().any(|s| s.channel == Some(Channel::Axis(heave)))
        })
        .unwrap();
    let goal = limits.neutral + 0.5 * (limits.high - limits.neutral);
    let frame = map
        .encode_message(setpoints, |c| if c == Channel::Axis(heave) { goal } else { map.resting_value(c) });
    emulation.hear(map.messages[setpoints].bus, &frame, &mut |_, _| {});
    let mut positions = Vec::new();
    for _ in 0..20_000 {
        emulation.tick(1, &mut |_, _| {});
        positions.push(emulation.motion_base().unwrap().position(heave).unwrap());
    }
    assert!((positions.last().unwrap() - goal).abs() < 1e-3, "it arrives: {}", positions.last().unwrap());
    for w in positions.windows(3) {
        let (v, a) = ((w[2] - w[1]) / 1e-3, (w[2] - 2.0 * w[1] + w[0]) / 1e-6);
        assert!(
            v.abs() <= limits.velocity * (1.0 + 1e-9) && a.abs() <= limits.acceleration * (1.0 + 1e-6),
            "{v} {a}"
        );
    }
    let ready = script::input_channel(&map, "motion.ready").unwrap();
    let estop = script::input_channel(&map, "motion.estop").unwrap();
    let actual = script::input_channel(&map, "motion.actual_heave").unwrap();
    let base = emulation.motion_base().unwrap();
    assert_eq!((base.read(ready), base.read(estop)), (Some(1.0), Some(0.0)));
    assert!((base.read(actual).unwrap() - goal).abs() < 1e-3);
    assert_eq!(
        base.read(script::input_channel(&map, "throttle.main").unwrap()),
        None,
        "the console's, not the base's"
    );
    emulation.apply(Action::Fault(Device::Motion, Fault::EmergencyStop), &mut |_, _| {});
    let base = emulation.motion_base().unwrap();
    assert_eq!((base.read(ready), base.read(estop)), (Some(0.0), Some(1.0)));
    let state = message(&map, "motion_state");
    let frames = run(&mut emulation, 100);
    let sent =
        frames.iter().rev().find(|(_, _, f)| f.id() == map.messages[state].id).expect("the base's word").2;
    let estop_signal = map.discretes[match estop {
        Channel::Discrete(i) => i,
        _ => unreachable!(),
    }]
    .signal;
    assert_eq!(
        map.engineering_value(estop, map.signals[estop_signal].codec.decode(sent.padded())),
        1.0,
        "estop pressed on the bus"
    );
}

#[test]
fn only_the_devices_asked_for_are_played_and_the_instructions_say_what_each_expects() {
    let map = map("utnrs-canopen");
    let only_nodes = Devices { cab: false, panel: false, motion: false, canopen: true };
    let emulation = Emulation::new(&map, only_nodes, Vec::new(), EmulationOptions::default());
    let panel = map.bus_index("panel").unwrap();
    assert!(!emulation.uses_bus(panel), "the panel bus carries no node");
    assert!(emulation.uses_bus(map.bus_index("motion").unwrap()));
    assert_eq!(emulation.nodes().len(), 7);
    let all = Emulation::new(&map, Devices::ALL, Vec::new(), EmulationOptions::default());
    let text = all.instructions().join("\n");
    assert!(text.contains("the cab's DAQ sends instructor_analog (id 0x130, 8 bytes) on cab every 62 ms; the bridge calls it stale after 250 ms"), "{text}");
    assert!(
        text.contains("node 11 leg_1 reads drive_1_rx (id 0x20B, 6 bytes) on motion every 10 ms"),
        "{text}"
    );
    assert!(text.contains("the panel reads panel_lamps (id 0x210, 2 bytes) on panel every 100 ms"), "{text}");
    assert!(text.contains("node 1 cab_io (CiA 401 I/O module) on cab: boots up 50 ms after power-on or a reset; waits for NMT reset communication, 27 SDO writes (each read back), NMT start; its heartbeat every 100 ms once 0x1017 is written (the bridge waits 300 ms)"), "{text}");
    assert!(!text.contains("sends io_digital"), "a node's TPDO is the node's, not the DAQ's: {text}");
}
