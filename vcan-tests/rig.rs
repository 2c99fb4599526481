//! The rig library as a front end uses it: a plan started on virtual buses with a console
//! sending its DAQ frames, watched through its snapshot and commanded through its command box;
//! the session's recording (commands included) replays bit for bit, and without its commands
//! it does not. Every wait is on the snapshot showing the change, never a fixed sleep.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hilbridge::cycle::{Command, CommandError, Lifecycle};
use hilbridge::dynamics::{Current, Mode};
use hilbridge::profile::{Channel, ChannelMap, Direction};
use hilbridge::record;
use hilbridge::rig::recording::read_commands;
use hilbridge::rig::replay::{self, ReplayBus};
use hilbridge::rig::{Plan, PlanRequest, RigHandle, Snapshot};
use hilbridge::roles;
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::{VirtualBus, VirtualPort};

use crate::repo_path;

/// The UTNRS cab's DAQ at rest (altitude 3000 ft, so not in zero mode), every 10 ms.
pub(crate) fn play_console(map: ChannelMap, mut ports: Vec<VirtualPort>, stop: Arc<AtomicBool>) {
    let altitude = roles::find("instructor.altitude").unwrap();
    let value = |channel: Channel| {
        if map.role_of(channel) == altitude { 3000.0 } else { map.resting_value(channel) }
    };
    while !stop.load(Ordering::Relaxed) {
        for (message, spec) in map.messages.iter().enumerate() {
            if spec.direction == Direction::FromRig {
                let _ = ports[spec.bus].try_send(&map.encode_message(message, value));
            }
            for port in ports.iter_mut() {
                while let Ok(Some(_)) = port.try_recv() {}
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The UTNRS cab's request and plan, its buses, and its console playing on them until the flag
/// is set.
pub(crate) fn cab_with_console()
-> (PlanRequest, Plan, Vec<VirtualBus>, Arc<AtomicBool>, std::thread::JoinHandle<()>) {
    let request = PlanRequest::new(
        repo_path("hw-profiles/utnrs-cab.toml"),
        repo_path("hw-profiles/vehicles/utnrs.toml"),
    );
    let plan = Plan::resolve(&request).unwrap();
    let buses: Vec<VirtualBus> = plan.map.buses.iter().map(|_| VirtualBus::new(8192)).collect();
    let stop = Arc::new(AtomicBool::new(false));
    let console = {
        let (map, stop, ports) =
            (plan.map.clone(), stop.clone(), buses.iter().map(VirtualBus::attach).collect());
        std::thread::spawn(move || play_console(map, ports, stop))
    };
    (request, plan, buses, stop, console)
}

/// Waits (up to 20 s) for the rig's snapshot to satisfy `done`.
pub(crate) fn wait_for<T: CanTransport>(
    rig: &RigHandle<T>,
    what: &str,
    done: impl Fn(&Snapshot) -> bool,
) -> Snapshot {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let snapshot = rig.snapshot();
        if done(&snapshot) {
            return snapshot;
        }
        assert!(Instant::now() < deadline, "timed out waiting for {what}: {snapshot:?}");
        std::thread::yield_now();
    }
}

#[test]
fn a_running_rig_is_commanded_through_its_box_and_its_recording_replays_the_commands() {
    let (request, plan, buses, stop, console) = cab_with_console();
    let map = plan.map.clone();
    let rig_ports = buses.iter().map(VirtualBus::attach).collect();
    let dir = std::env::temp_dir().join(format!("hilbridge-rig-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let names = map.buses.iter().map(|b| b.name.clone()).collect();
    let mut rig = plan.start(rig_ports, names, Some(&dir)).unwrap();
    let commands = rig.commands();
    assert_eq!(rig.info().failures, ["main_thruster", "athwartship_thruster", "aux_thrusters", "trim_pump"]);

    wait_for(&rig, "ready", |s| s.report.lifecycle == Lifecycle::Ready);
    commands.send(Command::Arm).unwrap();
    wait_for(&rig, "armed", |s| s.report.lifecycle == Lifecycle::Armed);
    let error = rig.start_recording(&dir).unwrap_err().to_string();
    assert!(error.contains("recording already"), "{error}");
    commands.send(Command::SetCurrent { speed_m_s: 1.0, towards_deg: 90.0 }).unwrap();
    commands.send(Command::SetFailure { index: 0 }).unwrap();
    let set = wait_for(&rig, "the current and the failure", |s| s.instructor.failures == 1);
    let current = set.instructor.current.expect("the current is set");
    assert!((current.speed_m_s() - 1.0).abs() < 1e-12 && (current.towards_deg() - 90.0).abs() < 1e-9);
    assert_eq!(current, Current::towards(1.0, 90.0));
    let gusts = Command::SetTurbulence { intensity_m_s: 0.3, time_scale_s: 5.0, seed: 42 };
    assert!(matches!(
        commands.send(Command::SetTurbulence { intensity_m_s: f64::NAN, time_scale_s: 5.0, seed: 1 }),
        Err(CommandError::OutOfRange { .. })
    ));
    commands.send(gusts).unwrap();
    let gusty = wait_for(&rig, "turbulence", |s| s.instructor.turbulence.is_some());
    assert_eq!(gusty.instructor.turbulence, gusts.turbulence());
    let blown =
        wait_for(&rig, "a gust", |s| s.instructor.current.is_some_and(|c| c != Current::towards(1.0, 90.0)));
    let gust = blown.instructor.current.unwrap();
    assert!((gust.speed_m_s() - 1.0).abs() < 2.0, "gusts about the mean: {gust:?}");
    let depth = roles::find("instrument.depth").unwrap();
    assert!(set.reading(rig.info(), depth).is_some(), "the snapshot carries the vehicle's readings");
    let named: Vec<(&str, &str)> =
        set.named_readings(rig.info()).map(|(name, unit, _)| (name, unit)).collect();
    assert_eq!(named.len(), 19, "the UTNRS's 14 instruments and 5 indicators");
    assert!(named.contains(&("instrument.depth", "ft")) && named.contains(&("indicator.trim_roll", "bool")));
    commands.send(Command::Freeze).unwrap();
    wait_for(&rig, "freeze", |s| s.report.mode == Mode::Freeze);
    let unknown = commands.send(Command::SetFailure { index: 9 });
    assert!(matches!(unknown, Err(CommandError::NoSuchFailure { index: 9, .. })), "{unknown:?}");
    commands.send(Command::ConsoleMode).unwrap();
    wait_for(&rig, "normal again", |s| s.report.mode == Mode::Normal);
    commands.send(Command::Disarm).unwrap();
    wait_for(&rig, "disarmed", |s| s.report.lifecycle == Lifecycle::Ready);

    let bridge = rig.stop().unwrap();
    stop.store(true, Ordering::Relaxed);
    console.join().unwrap();
    assert_eq!(bridge.counters().commands, 7);
    assert_eq!(commands.send(Command::Arm), Err(CommandError::Stopped));

    let record::Recorded { header, rows, .. } = record::read_recording(&dir).unwrap();
    let log = record::read_bus_log(&dir.join("bus.log"), &header.interfaces).unwrap().frames;
    let applied =
        read_commands(&dir, &["main_thruster", "athwartship_thruster", "aux_thrusters", "trim_pump"])
            .unwrap()
            .commands;
    let kinds: Vec<Command> = applied.iter().map(|(_, c)| *c).collect();
    assert_eq!(kinds[0], Command::Arm);
    assert_eq!(kinds.len(), 7, "{kinds:?}");
    let replay_with = |commands: &[(u64, Command)]| {
        let plan = Plan::from_header(&header, None, None).unwrap();
        let mut bridge = plan.bridge((0..header.interfaces.len()).map(|_| ReplayBus::default()).collect());
        replay::replay(&mut bridge, &header.layout, &rows, &log[..], commands)
    };
    let report = replay_with(&applied).unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(report.cycles, rows.len() as u64);
    let without_current: Vec<(u64, Command)> =
        applied.iter().copied().filter(|(_, c)| !matches!(c, Command::SetCurrent { .. })).collect();
    assert!(
        replay_with(&without_current).is_err(),
        "the current changed the session: without it the replay differs"
    );
    let calm: Vec<(u64, Command)> =
        applied.iter().copied().filter(|(_, c)| !matches!(c, Command::SetTurbulence { .. })).collect();
    assert!(replay_with(&calm).is_err(), "the gusts changed the session: without them the replay differs");
    let again = Plan::resolve(&request).unwrap().start(Vec::<ReplayBus>::new(), Vec::new(), None);
    assert!(again.is_err(), "transports must match the buses");
    let ports: Vec<VirtualPort> = buses.iter().map(VirtualBus::attach).collect();
    let refused = Plan::resolve(&request).unwrap().start(ports, vec!["a".into(); 3], Some(&dir)).unwrap_err();
    assert!(refused.to_string().contains("holds a recording already"), "{refused}");
    std::fs::remove_dir_all(&dir).unwrap();
    for planted in ["bus.log", "cycles.bin", "commands.log"] {
        let prepared =
            std::env::temp_dir().join(format!("hilbridge-prepared-{planted}-{}", std::process::id()));
        std::fs::create_dir_all(&prepared).unwrap();
        let precious = prepared.join("precious.txt");
        std::fs::write(&precious, "keep me").unwrap();
        std::os::unix::fs::symlink(&precious, prepared.join(planted)).unwrap();
        let ports: Vec<VirtualPort> = buses.iter().map(VirtualBus::attach).collect();
        let refused =
            Plan::resolve(&request).unwrap().start(ports, vec!["a".into(); 3], Some(&prepared)).unwrap_err();
        assert!(refused.to_string().contains("holds a recording already"), "{planted}: {refused}");
        assert_eq!(
            std::fs::read_to_string(&precious).unwrap(),
            "keep me",
            "{planted}'s link target untouched"
        );
        std::fs::remove_file(prepared.join(planted)).unwrap();
        std::fs::write(prepared.join(planted), "an earlier session").unwrap();
        let ports: Vec<VirtualPort> = buses.iter().map(VirtualBus::attach).collect();
        assert!(Plan::resolve(&request).unwrap().start(ports, vec!["a".into(); 3], Some(&prepared)).is_err());
        assert_eq!(
            std::fs::read_to_string(prepared.join(planted)).unwrap(),
            "an earlier session",
            "never wiped"
        );
        std::fs::remove_dir_all(&prepared).unwrap();
    }
}

/// A rig started without a recording records a stretch of its session on request, and the
/// recording says where it began; a second start or a stop without one is refused.
#[test]
fn a_running_rig_records_a_stretch_of_its_session_on_request() {
    let (_, plan, buses, stop, console) = cab_with_console();
    let map = plan.map.clone();
    let names = map.buses.iter().map(|b| b.name.clone()).collect();
    let mut rig = plan.start(buses.iter().map(VirtualBus::attach).collect(), names, None).unwrap();
    assert_eq!(rig.stop_recording().unwrap_err().to_string(), "the rig is not recording");
    let ready = wait_for(&rig, "ready", |s| s.report.lifecycle == Lifecycle::Ready);
    let dir = std::env::temp_dir().join(format!("hilbridge-rig-stretch-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    rig.start_recording(&dir).unwrap();
    assert!(rig.is_recording());
    assert!(rig.start_recording(&dir).unwrap_err().to_string().contains("recording already"));
    let begun = rig.snapshot().report.tick;
    rig.commands().send(Command::Arm).unwrap();
    wait_for(&rig, "armed, 55 cycles into the recording", |s| {
        s.report.lifecycle == Lifecycle::Armed && s.report.tick > begun + 55
    });
    rig.stop_recording().unwrap();
    assert!(!rig.is_recording());
    let ended = rig.snapshot().report.tick;
    wait_for(&rig, "20 more cycles", |s| s.report.tick > ended + 20);
    rig.stop().unwrap();
    stop.store(true, Ordering::Relaxed);
    console.join().unwrap();

    let record::Recorded { header, rows, .. } = record::read_recording(&dir).unwrap();
    assert!(header.first_tick >= ready.report.tick, "the header says when it began: {}", header.first_tick);
    let ticks: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    assert!(ticks.len() > 50, "{} rows", ticks.len());
    assert!(ticks.windows(2).all(|w| w[1] == w[0] + 1.0), "every cycle of the stretch, in order");
    assert!(ticks[0] >= header.first_tick as f64 && *ticks.last().unwrap() <= ended as f64 + 2.0);
    let commands = read_commands(&dir, &[]).unwrap().commands;
    assert_eq!(commands.iter().map(|(_, c)| *c).collect::<Vec<_>>(), [Command::Arm], "the arm is in it");
    let log = record::read_bus_log(&dir.join("bus.log"), &header.interfaces).unwrap();
    assert!(!log.frames.is_empty());
    let refused = Plan::from_header(&header, None, None).unwrap_err().to_string();
    assert!(refused.contains("starts after cycle"), "{refused}");
    std::fs::remove_dir_all(&dir).unwrap();
}
