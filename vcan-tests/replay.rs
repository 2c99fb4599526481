//! Record and replay: a 10-minute session of the UTNRS cab on the virtual bus (a DAQ whose
//! console moves all the time, mode buttons, a stale-input fault and its START recovery) is
//! recorded through the same bounded hand-offs `run --record` uses, written as `bus.log` and
//! `cycles.bin`, read back, and replayed through a fresh bridge: every frame written and every
//! value of every cycle row equal the recording bit for bit. A recording with one DAQ frame
//! changed is caught at the right cycle, message and signal.

use std::sync::mpsc::sync_channel;

use hilbridge::cycle::{Bridge, BridgeConfig, TapDirection, TapRecord};
use hilbridge::profile::{ChannelMap, Direction};
use hilbridge::record::LoggedFrame;
use hilbridge::record::{self as record, CycleLayout, SessionHeader};
use hilbridge::rig::replay::{self, Difference, ReplayBus};
use hilbridge::sim::{Integrator, Submersible};
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::{VirtualBus, VirtualPort};

use crate::repo_path;

const RATE_HZ: f64 = 100.0;

fn map() -> ChannelMap {
    ChannelMap::load(&repo_path("hw-profiles/utnrs-cab.toml")).unwrap()
}

fn bridge_on<T: CanTransport>(transports: Vec<T>) -> Bridge<T> {
    let vehicle = hilbridge::vehicle::load(&repo_path("hw-profiles/vehicles/utnrs.toml")).unwrap();
    let sim = Submersible::new(vehicle, Integrator::Rk4).unwrap();
    let config = BridgeConfig { rate_hz: RATE_HZ, arm_on_start: true, ..BridgeConfig::default() };
    Bridge::new(map(), sim, transports, config)
}

/// The console at cycle `tick`: levers swept slowly, freeze pressed at 2 min and released at
/// 2.5 min, zero mode pressed at 4 min; the DAQ is silent from 6 min for 2 s (stale fault),
/// START pressed at 6.5 min.
fn console(tick: u64, role: &str) -> Option<f64> {
    let t = tick as f64 / RATE_HZ;
    let pressed = |at: f64| f64::from(u8::from((at..at + 0.3).contains(&t)));
    match role {
        "throttle.main" => Some(0.8 * (t / 40.0).sin()),
        "helm.rudder" => Some(25.0 * (t / 17.0).sin()),
        "helm.stern_angle" => Some(10.0 * (t / 23.0).cos()),
        "ballast.variable_pump" => Some(0.5 * (t / 60.0).sin()),
        "instructor.altitude" => Some(3000.0),
        "console.freeze" => Some(pressed(120.0) + pressed(150.0)),
        "console.zero_mode" => Some(pressed(240.0)),
        "console.start" => Some(pressed(390.0)),
        _ => None,
    }
}

/// A recorded session: its frames in the order the cycle handled them, and its rows.
struct Recording {
    frames: Vec<(TapRecord, String)>,
    rows: Vec<Vec<f64>>,
    layout: CycleLayout,
}

fn record_session(cycles: u64) -> Recording {
    let map = map();
    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(8192)).collect();
    let mut bridge = bridge_on(buses.iter().map(VirtualBus::attach).collect::<Vec<VirtualPort>>());
    let mut rig: Vec<VirtualPort> = buses.iter().map(VirtualBus::attach).collect();
    let layout = CycleLayout::new(&map);
    let (tap, taps) = sync_channel(65_536);
    bridge.set_tap(tap);
    let (recorder, sink) = record::cycle_pool(layout.width(), 8);
    bridge.set_cycle_recorder(recorder);
    let names: Vec<String> = map.buses.iter().map(|b| format!("v{}", b.name)).collect();
    let mut recording = Recording { frames: Vec::new(), rows: Vec::new(), layout };
    for tick in 1..=cycles {
        let silent = (360.0..362.0).contains(&(tick as f64 / RATE_HZ));
        for (message, spec) in
            map.messages.iter().enumerate().filter(|(_, m)| m.direction == Direction::FromRig)
        {
            let frame = map.encode_message(message, |channel| {
                console(tick, map.role_of(channel).spec().name).unwrap_or_else(|| map.resting_value(channel))
            });
            if !silent {
                rig[spec.bus].try_send(&frame).unwrap();
            }
        }
        bridge.step(false);
        for port in &mut rig {
            while port.try_recv().unwrap().is_some() {}
        }
        recording.frames.extend(taps.try_iter().map(|t| (t, names[t.bus].clone())));
        while let Ok(row) = sink.rows.try_recv() {
            recording.rows.push(row.clone());
            sink.free.send(row).unwrap();
        }
    }
    recording
}

/// Writes the recording as a recording directory, reads it back, and replays it.
fn replay_from_files(
    recording: &Recording,
    dir: &std::path::Path,
) -> Result<replay::ReplayReport, Box<Difference>> {
    let map = map();
    let header = SessionHeader {
        profile: "hw-profiles/utnrs-cab.toml".into(),
        vehicle: "hw-profiles/vehicles/utnrs.toml".into(),
        rate_hz: RATE_HZ,
        arm_on_start: true,
        integrator: "rk4".into(),
        overrun_fault_streak: BridgeConfig::default().overrun_fault_streak,
        interfaces: map.buses.iter().map(|b| format!("v{}", b.name)).collect(),
        layout: recording.layout.clone(),
        first_tick: 0,
        realtime: false,
        profile_text: None,
        vehicle_text: None,
    };
    std::fs::create_dir_all(dir).unwrap();
    let mut cycles = std::io::BufWriter::new(std::fs::File::create(dir.join("cycles.bin")).unwrap());
    record::write_header(&mut cycles, &header).unwrap();
    for row in &recording.rows {
        record::write_row(&mut cycles, row).unwrap();
    }
    drop(cycles);
    let log: String = recording
        .frames
        .iter()
        .map(|(t, iface)| format!("({}.{:06}) {iface} {}\n", t.tick / 100, (t.tick % 100) * 10_000, t.frame))
        .collect();
    std::fs::write(dir.join("bus.log"), log).unwrap();

    let record::Recorded { header: header_back, rows, .. } = record::read_recording(dir).unwrap();
    assert_eq!(header_back, header, "the header reads back");
    let text = std::fs::read_to_string(dir.join("bus.log")).unwrap();
    let frames: Vec<LoggedFrame> = text
        .lines()
        .map(|line| {
            let r = hilbridge::candump::parse_line(line).unwrap().unwrap();
            let bus = header.interfaces.iter().position(|i| Some(i.as_str()) == r.iface).unwrap();
            LoggedFrame { bus, frame: r.frame }
        })
        .collect();
    let mut bridge = bridge_on((0..map.buses.len()).map(|_| ReplayBus::default()).collect());
    replay::replay(&mut bridge, &header.layout, &rows, &frames[..], &[])
}

#[test]
fn a_ten_minute_session_replays_bit_for_bit_and_a_changed_frame_is_caught() {
    let cycles = 60_000;
    let recording = record_session(cycles);
    assert_eq!(recording.rows.len() as u64, cycles, "a row per cycle, none dropped");
    let lifecycle = recording.layout.column("lifecycle").unwrap();
    let error = recording.layout.column("error_code").unwrap();
    assert!(recording.rows.iter().any(|r| r[error] == 10.0), "the stale-input fault happened");
    assert_eq!(recording.rows.last().unwrap()[lifecycle], 2.0, "armed again at the end");
    let mode = recording.layout.column("mode").unwrap();
    assert!(recording.rows.iter().any(|r| r[mode] == 1.0) && recording.rows.iter().any(|r| r[mode] == 2.0));

    let dir = std::env::temp_dir().join(format!("hilbridge-replay-{}", std::process::id()));
    let report = replay_from_files(&recording, &dir).unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(report.cycles, cycles);
    let written = recording.frames.iter().filter(|(t, _)| t.direction == TapDirection::Tx).count() as u64;
    assert_eq!(report.frames_written, written, "every written frame compared");

    let mut changed = Recording {
        frames: recording.frames.clone(),
        rows: recording.rows.clone(),
        layout: recording.layout.clone(),
    };
    let rudder_frame = changed
        .frames
        .iter()
        .position(|(t, _)| t.tick == 30_000 && t.direction == TapDirection::Rx && t.frame.id().raw() == 0x110)
        .expect("the DAQ frame of cycle 30,000");
    let mut bytes = changed.frames[rudder_frame].0.frame.data().to_vec();
    bytes[6] ^= 0x40; // the rudder channel, 64 counts: about 3°
    changed.frames[rudder_frame].0.frame =
        hilbridge::frame::Frame::data_frame(changed.frames[rudder_frame].0.frame.id(), &bytes).unwrap();
    let difference = replay_from_files(&changed, &dir).unwrap_err();
    assert!(
        matches!(difference.as_ref(), Difference::Column { tick: 30_000, column, .. } if column == "analog.helm.rudder"),
        "{difference}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `hilbridge demo --record` killed with SIGKILL after two station commands: both are in
/// `commands.log` (each line flushed as written), and the recording replays up to where the kill
/// cut it, with a warning (issue 41, item 6).
#[test]
fn a_session_killed_after_two_commands_keeps_them_and_replays() {
    use std::io::{BufRead, Read, Write};
    let dir = std::env::temp_dir().join(format!("hilbridge-killed-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut demo = std::process::Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args(["demo", "--duration-s", "120", "--station", "127.0.0.1:0", "--record"])
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = std::io::BufReader::new(demo.stderr.take().unwrap());
    let address = loop {
        let mut line = String::new();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "the demo printed its station");
        if let Some(rest) = line.trim().strip_prefix("instructor station: http://") {
            break rest.trim_end_matches('/').to_owned();
        }
    };
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    let post = |body: &str| {
        let mut stream = std::net::TcpStream::connect(&address).unwrap();
        let head = format!(
            "POST /api/command HTTP/1.1\r\nHost: {address}\r\nConnection: close\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        );
        stream.write_all(head.as_bytes()).unwrap();
        let mut response = String::new();
        stream.read_to_string(&mut response).unwrap();
        assert!(response.starts_with("HTTP/1.1 200"), "{response}");
    };
    post(r#"{"command": "freeze"}"#);
    post(r#"{"command": "normal"}"#);
    let log = dir.join("commands.log");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while std::fs::read_to_string(&log).map_or(0, |t| t.lines().count()) < 2 {
        assert!(std::time::Instant::now() < deadline, "both commands on disk before any end of the session");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    demo.kill().unwrap();
    demo.wait().unwrap();
    let replay =
        std::process::Command::new(env!("CARGO_BIN_EXE_hilbridge")).arg("replay").arg(&dir).output().unwrap();
    let said =
        format!("{}{}", String::from_utf8_lossy(&replay.stdout), String::from_utf8_lossy(&replay.stderr));
    assert!(replay.status.success(), "the killed session replays: {said}");
    assert!(said.contains("every cycle row identical to the recording"), "{said}");
    std::fs::remove_dir_all(&dir).unwrap();
}
