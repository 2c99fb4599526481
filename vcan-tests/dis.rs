//! The DIS gateway on a running rig, on 127.0.0.1 only: another entity heard on the exercise
//! reaches a sonar dial on the bus (range, bearing, count, lamp) and leaves it when it says it is
//! deactivated; the own vehicle goes out as its PDUs say; a flood of foreign PDUs and a socket
//! that cannot send never delay a cycle. Interoperability with an independent implementation
//! (Open-DIS) is `scripts/dis-interop.py`'s.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use bytes::BytesMut;
use nalgebra::{Matrix3, Vector3};

use hilbridge::attach::dis_gateway::{Gateway, GatewayConfig};
use hilbridge::cycle::{Command, Lifecycle};
use hilbridge::dis::ExerciseSettings;
use hilbridge::dis::dead_reckoning::{Algorithm, Kinematics};
use hilbridge::dis::geodesy::TangentPlane;
use hilbridge::dis::pdu::{self, EntityKey, Identity};
use hilbridge::dis::publish::Appearance;
use hilbridge::profile::ChannelMap;
use hilbridge::rig::{Plan, PlanRequest};
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::{VirtualBus, VirtualPort};

use crate::repo_path;
use crate::rig::{cab_with_console, wait_for};

/// A sonar repeater on the cab's panel bus: the nearest contact's range and bearing, the count,
/// and a contact lamp.
const SONAR: &str = r#"
[[message]]
name = "sonar"
bus = "panel"
id = 0x2F0
dlc = 8
direction = "to_rig"
period_ms = 50

  [[message.signal]]
  name = "range"
  start_bit = 0
  length = 16

  [[message.signal]]
  name = "bearing"
  start_bit = 16
  length = 16

  [[message.signal]]
  name = "contacts"
  start_bit = 32
  length = 8

  [[message.signal]]
  name = "held"
  start_bit = 40
  length = 1

[[output]]
quantity = "exercise.nearest_range"
signal = "sonar.range"
eng = [0.0, 10000.0]
raw = [0, 65535]
slew_per_s = 1000000.0
neutral = 0.0

[[output]]
quantity = "exercise.nearest_bearing"
signal = "sonar.bearing"
eng = [0.0, 360.0]
raw = [0, 65535]
slew_per_s = 1000000.0
neutral = 0.0

[[output]]
quantity = "exercise.contacts"
signal = "sonar.contacts"
eng = [0.0, 255.0]
raw = [0, 255]
slew_per_s = 1000000.0
neutral = 0.0

[[lamp]]
quantity = "exercise.contact"
signal = "sonar.held"
"#;

fn exercise_settings(map: &ChannelMap) -> ExerciseSettings {
    ExerciseSettings::new(map.dis.as_ref().expect("the cab's [dis] section"), "utnrs", "utnrs")
}

/// A ship of the exercise at `ned` (m from the cab's origin), at rest, or leaving it.
fn ship(map: &ChannelMap, ned: [f64; 3], deactivated: bool) -> Vec<u8> {
    let plane = TangentPlane::at(map.dis.as_ref().unwrap().origin);
    let identity = Identity {
        exercise: 1,
        key: EntityKey { site: 5, application: 5, entity: 5 },
        entity_type: "1.3.225.6.0.0.0".parse().unwrap(),
        force: 2,
        marking: "SHIP".into(),
    };
    let kinematics = Kinematics::at_rest(plane.position_to_ecef(&Vector3::from(ned)), *plane.ned_to_ecef());
    let appearance = Appearance { frozen: false, deactivated };
    let pdu = pdu::entity_state(&identity, &kinematics, Algorithm::Fpw, appearance, 1.0);
    pdu::encode(&pdu, &mut BytesMut::new()).to_vec()
}

/// The latest sonar frame on the panel bus, decoded: range m, bearing deg, contacts, lamp.
fn sonar(map: &ChannelMap, panel: &mut VirtualPort) -> Option<[f64; 4]> {
    let message = map.messages.iter().position(|m| m.name == "sonar").unwrap();
    let mut latest = None;
    while let Ok(Some(received)) = panel.try_recv() {
        if received.frame.id() == map.messages[message].id {
            let values: Vec<f64> = map.signals[map.messages[message].signals.clone()]
                .iter()
                .map(|s| map.engineering_value(s.channel.unwrap(), s.codec.decode(received.frame.padded())))
                .collect();
            latest = Some([values[0], values[1], values[2], values[3]]);
        }
    }
    latest
}

fn wait_sonar(
    map: &ChannelMap,
    panel: &mut VirtualPort,
    what: &str,
    done: impl Fn(&[f64; 4]) -> bool,
) -> [f64; 4] {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        if let Some(values) = sonar(map, panel).filter(|v| done(v)) {
            return values;
        }
        assert!(Instant::now() < deadline, "timed out waiting for the sonar to show {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_ship_heard_on_the_exercise_reaches_the_sonar_dial_and_leaves_it() {
    let cab = std::fs::read_to_string(repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let dir = std::env::temp_dir().join(format!("hilbridge-dis-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let profile = dir.join("sonar-cab.toml");
    std::fs::write(&profile, cab + SONAR).unwrap();
    let plan =
        Plan::resolve(&PlanRequest::new(&profile, repo_path("hw-profiles/vehicles/utnrs.toml"))).unwrap();
    let map = plan.map.clone();
    let stop = Arc::new(AtomicBool::new(false));
    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(8192)).collect();
    let console_ports: Vec<VirtualPort> = buses.iter().map(VirtualBus::attach).collect();
    let panel_bus = map.bus_index("panel").unwrap();
    let mut panel = buses[panel_bus].attach();
    let rig_ports = buses.iter().map(VirtualBus::attach).collect();
    let record = dir.join("session");
    let rig =
        plan.start(rig_ports, map.buses.iter().map(|b| b.name.clone()).collect(), Some(&record)).unwrap();
    let feeder = {
        let map = map.clone();
        let stop = stop.clone();
        std::thread::spawn(move || crate::rig::play_console(map, console_ports, stop))
    };
    let exercise = UdpSocket::bind("127.0.0.1:0").unwrap();
    exercise.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let config = GatewayConfig {
        settings: exercise_settings(&map),
        target: exercise.local_addr().unwrap(),
        listen: "127.0.0.1:0".parse().unwrap(),
    };
    let gateway = Gateway::start(rig.link(), config).unwrap();
    wait_for(&rig, "ready", |s| s.report.lifecycle == Lifecycle::Ready);
    rig.commands().send(Command::Arm).unwrap();
    wait_for(&rig, "armed", |s| s.report.lifecycle == Lifecycle::Armed);
    let quiet = wait_sonar(&map, &mut panel, "no contact", |v| v[3] == 0.0);
    assert_eq!(quiet, [0.0, 0.0, 0.0, 0.0], "without a contact: count 0, the rest at neutral");

    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    sender.send_to(&ship(&map, [1000.0, 1000.0, 0.0], false), gateway.listening()).unwrap();
    // The dial ramps to the ship's range and bearing from the vehicle within its rate limits.
    let geometry = || {
        let own = rig.snapshot().state.eta;
        let (north, east) = (1000.0 - own[0], 1000.0 - own[1]);
        (north.hypot(east), east.atan2(north).to_degrees())
    };
    let shown = wait_sonar(&map, &mut panel, "the ship's range and bearing", |v| {
        let (range, bearing) = geometry();
        v[3] == 1.0 && v[2] == 1.0 && (v[0] - range).abs() < 0.5 && (v[1] - bearing).abs() < 0.05
    });
    assert!((shown[0] - 2f64.sqrt() * 1000.0).abs() < 20.0, "about 1.4 km off: {shown:?}");

    sender.send_to(&ship(&map, [1000.0, 1000.0, 0.0], true), gateway.listening()).unwrap();
    let gone = wait_sonar(&map, &mut panel, "the ship gone", |v| v[3] == 0.0);
    assert_eq!(gone[2], 0.0);

    let mut datagram = [0u8; 8192];
    let (length, _) = exercise.recv_from(&mut datagram).unwrap();
    let reports = pdu::decode(&datagram[..length]).unwrap();
    assert_eq!(reports[0].key, EntityKey { site: 1, application: 1, entity: 1 });
    assert_eq!(
        (reports[0].marking.as_str(), reports[0].entity_type.to_string()),
        ("UTNRS", "1.4.225.7.0.0.0".into())
    );
    let stats = gateway.stop();
    assert!(stats.reports >= 2 && stats.send_errors == 0, "{stats:?}");
    rig.stop().unwrap();
    stop.store(true, Ordering::Relaxed);
    feeder.join().unwrap();
    let commands = std::fs::read_to_string(record.join("commands.log")).unwrap();
    assert!(commands.contains("set_nearest_contact"), "the gateway's contacts are recorded: {commands}");
    let replay = std::process::Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .arg("replay")
        .arg(&record)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&replay.stdout);
    assert!(
        replay.status.success(),
        "a DIS session replays bit for bit: {said}{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    assert!(said.contains("every cycle row identical to the recording"), "{said}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_flood_of_foreign_pdus_and_a_socket_that_cannot_send_never_delay_a_cycle() {
    let (_, plan, buses, stop, console) = cab_with_console();
    let map = plan.map.clone();
    let ports = buses.iter().map(VirtualBus::attach).collect();
    let rig = plan.start(ports, map.buses.iter().map(|b| b.name.clone()).collect(), None).unwrap();
    wait_for(&rig, "ready", |s| s.report.lifecycle == Lifecycle::Ready);
    // Port 0 takes nothing: every send fails (EINVAL) and is counted.
    let nowhere: SocketAddr = "127.0.0.1:0".parse().unwrap();
    let config = GatewayConfig {
        settings: exercise_settings(&map),
        target: nowhere,
        listen: "127.0.0.1:0".parse().unwrap(),
    };
    let gateway = Gateway::start(rig.link(), config).unwrap();
    let start = rig.snapshot();
    let skipped_before = rig.stats().skipped_slots.load(Ordering::Relaxed);
    let plane = TangentPlane::at(map.dis.as_ref().unwrap().origin);
    let flood = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut sent = 0u64;
    let mut buffer = BytesMut::new();
    let until = Instant::now() + Duration::from_secs(4);
    while Instant::now() < until {
        for burst in 0..100u16 {
            let identity = Identity {
                exercise: 1,
                key: EntityKey { site: 9, application: (sent % 60_000) as u16 + 1, entity: burst + 1 },
                entity_type: "1.1.225.1.0.0.0".parse().unwrap(),
                force: 2,
                marking: "FLOOD".into(),
            };
            let kinematics =
                Kinematics::at_rest(plane.position_to_ecef(&Vector3::zeros()), Matrix3::identity());
            let pdu = pdu::entity_state(&identity, &kinematics, Algorithm::Fpw, Appearance::default(), 0.0);
            let wire = if burst % 10 == 0 {
                b"garbage, not a PDU".to_vec()
            } else {
                pdu::encode(&pdu, &mut buffer).to_vec()
            };
            let _ = flood.send_to(&wire, gateway.listening());
            sent += 1;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let after = wait_for(&rig, "a cycle after the flood", |s| s.report.tick > start.report.tick + 400);
    // A cycle that waited on the gateway would stop with it, and one slowed by it would overrun
    // nearly every time; a few overruns in 400 (at most 5 %) is what this shared 2-core host
    // does on its own while the other tests run in parallel (each skipping as many deadline
    // slots as its stall lasted).
    let overran = after.counters.overruns - start.counters.overruns;
    let skipped = rig.stats().skipped_slots.load(Ordering::Relaxed) - skipped_before;
    assert!(overran <= 20, "{overran} of 400 cycles overran during {sent} datagrams");
    assert!(skipped <= 25 * (overran + 1), "{skipped} deadline slots skipped in {overran} overruns");
    let stats = gateway.stop();
    assert!(stats.datagrams > sent / 2, "the receiver kept up with most of {sent}: {stats:?}");
    assert!(
        stats.table_full > 0 && stats.malformed > 0,
        "the table stayed bounded, garbage counted: {stats:?}"
    );
    assert!(stats.sent == 0 && stats.send_errors >= 2, "every send failed and was counted: {stats:?}");
    assert!(stats.last_send_error.as_deref().is_some_and(|e| e.contains("127.0.0.1:0")), "{stats:?}");
    rig.stop().unwrap();
    stop.store(true, Ordering::Relaxed);
    console.join().unwrap();
}
