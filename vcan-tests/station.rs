//! The instructor's station over HTTP, as a script or the page uses it: a rig on virtual buses
//! with the UTNRS cab's console playing, its station on a loopback port; the API's JSON, the
//! command box behind it, the access checks (token, origin, rate, arming), recording from the
//! station, and a WebSocket client that stops reading while the cycle keeps its time.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::Ordering;
use std::time::Duration;

use hilbridge::cycle::Lifecycle;
use hilbridge::dynamics::Mode;
use hilbridge::station::{Station, StationConfig};
use serde_json::Value;

use crate::rig::{cab_with_console, wait_for};

/// One HTTP/1.1 request (`Connection: close`): the status and the body.
fn http(address: SocketAddr, request: &str, body: &str, headers: &[(&str, &str)]) -> (u16, String) {
    let mut stream = TcpStream::connect(address).unwrap();
    let extra: String = headers.iter().map(|(k, v)| format!("{k}: {v}\r\n")).collect();
    let head = format!(
        "{request} HTTP/1.1\r\nHost: {address}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n{extra}\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).unwrap();
    stream.write_all(body.as_bytes()).unwrap();
    let mut response = String::new();
    stream.read_to_string(&mut response).unwrap();
    let status = response[9..12].parse().unwrap();
    let body = response.split_once("\r\n\r\n").map_or("", |(_, b)| b).to_owned();
    (status, body)
}

fn json(address: SocketAddr, path: &str) -> Value {
    let (status, body) = http(address, &format!("GET {path}"), "", &[]);
    assert_eq!(status, 200, "{path}: {body}");
    serde_json::from_str(&body).unwrap()
}

fn command(address: SocketAddr, body: &str, headers: &[(&str, &str)]) -> (u16, String) {
    http(address, "POST /api/command", body, headers)
}

fn loopback(token: Option<&str>, recordings: std::path::PathBuf) -> StationConfig {
    StationConfig {
        bind: "127.0.0.1:0".parse().unwrap(),
        token: token.map(str::to_owned),
        recordings,
        exercise: None,
    }
}

#[test]
fn a_script_drives_the_rig_through_the_station_api() {
    let (_, plan, buses, stop, console) = cab_with_console();
    let map = plan.map.clone();
    let ports = buses.iter().map(hilbridge::transport::virtual_bus::VirtualBus::attach).collect();
    let names = map.buses.iter().map(|b| b.name.clone()).collect();
    let rig = plan.start(ports, names, None).unwrap();
    let recordings = std::env::temp_dir().join(format!("hilbridge-station-{}", std::process::id()));
    let station = Station::start(rig.link(), &map, loopback(None, recordings.clone())).unwrap();
    let address = station.address();

    let (status, page) = http(address, "GET /", "", &[]);
    assert_eq!(status, 200);
    assert!(
        page.contains("<title>hilbridge · instructor station</title>") && page.contains("new WebSocket"),
        "the script is inlined"
    );
    let channels = json(address, "/api/channels");
    assert_eq!(channels["vehicle_kind"], "utnrs");
    assert_eq!(channels["station_may_arm"], true);
    let depth = &channels["outputs"][0];
    assert_eq!((depth["quantity"].as_str(), depth["unit"].as_str()), (Some("instrument.depth"), Some("ft")));
    assert_eq!(
        (depth["low"].as_f64(), depth["high"].as_f64()),
        (Some(0.0), Some(9000.0)),
        "the dial's real range"
    );
    assert_eq!(channels["failures"][0], "main_thruster");
    assert_eq!(channels["readings"].as_array().unwrap().len(), 19);

    wait_for(&rig, "ready", |s| s.report.lifecycle == Lifecycle::Ready);
    assert_eq!(command(address, r#"{"command": "arm"}"#, &[]).0, 200);
    wait_for(&rig, "armed", |s| s.report.lifecycle == Lifecycle::Armed);
    assert_eq!(command(address, r#"{"command": "freeze"}"#, &[]).0, 200);
    wait_for(&rig, "freeze", |s| s.report.mode == Mode::Freeze);
    let live = json(address, "/api/snapshot");
    assert_eq!((live["lifecycle"].as_str(), live["mode"].as_str()), (Some("armed"), Some("freeze")));
    assert_eq!(live["instructor_mode"], "freeze");
    assert_eq!(live["outputs"].as_array().unwrap().len(), channels["outputs"].as_array().unwrap().len());
    let (status, body) =
        command(address, r#"{"command": "set_current", "speed_m_s": 99, "towards_deg": 0}"#, &[]);
    assert_eq!(status, 400, "{body}");
    assert!(body.contains("current speed m/s 99 is outside 0..=10"), "{body}");
    let (status, body) = command(address, r#"{"command": "fly"}"#, &[]);
    assert_eq!(status, 400);
    assert!(body.contains("not a command") && body.contains("hint"), "{body}");
    let gusts = r#"{"command": "set_turbulence", "intensity_m_s": 0.2, "time_scale_s": 8, "seed": 3}"#;
    assert_eq!(command(address, gusts, &[]).0, 200);
    assert_eq!(command(address, r#"{"command": "set_failure", "index": 0}"#, &[]).0, 200);
    wait_for(&rig, "failure and gusts", |s| s.instructor.failures == 1 && s.instructor.turbulence.is_some());
    let live = json(address, "/api/snapshot");
    assert_eq!(live["failures"], serde_json::json!([0]));
    assert_eq!(live["turbulence"], serde_json::json!([0.2, 8.0]));

    let (status, body) = http(address, "POST /api/recording", r#"{"action": "start"}"#, &[]);
    assert_eq!(status, 200, "{body}");
    let (status, body) = http(address, "POST /api/recording", r#"{"action": "start"}"#, &[]);
    assert_eq!(status, 409, "a second start is refused: {body}");
    assert!(json(address, "/api/snapshot")["recording"].as_str().is_some_and(|d| d.contains("station-")));
    let (status, body) = http(address, "POST /api/recording", r#"{"action": "stop"}"#, &[]);
    assert_eq!(status, 200, "{body}");
    let made: Vec<_> = std::fs::read_dir(&recordings).unwrap().collect();
    assert_eq!(made.len(), 1, "one recording folder");
    let folder = made[0].as_ref().unwrap().path();
    assert!(folder.join("bus.log").is_file() && folder.join("cycles.bin").is_file());

    let (status, body) =
        command(address, r#"{"command": "zero"}"#, &[("Origin", "http://elsewhere.example")]);
    assert_eq!(status, 403, "another page's origin: {body}");
    let own_origin = format!("http://{address}");
    assert_eq!(command(address, r#"{"command": "console_mode"}"#, &[("Origin", &own_origin)]).0, 200);
    let statuses: Vec<u16> =
        (0..60).map(|_| command(address, r#"{"command": "console_mode"}"#, &[]).0).collect();
    assert!(statuses.contains(&429), "a burst past 40 is rate-limited: {statuses:?}");

    drop(station);
    assert!(rig.is_running(), "a station that goes changes nothing on the rig");
    let before = rig.snapshot().report.tick;
    wait_for(&rig, "cycling on", |s| s.report.tick > before + 10);
    rig.stop().unwrap();
    stop.store(true, Ordering::Relaxed);
    console.join().unwrap();
    std::fs::remove_dir_all(&recordings).unwrap();
}

#[test]
fn off_loopback_a_token_is_required_and_a_wrong_one_refused() {
    let (_, plan, buses, stop, console) = cab_with_console();
    let map = plan.map.clone();
    let ports = buses.iter().map(hilbridge::transport::virtual_bus::VirtualBus::attach).collect();
    let rig = plan.start(ports, map.buses.iter().map(|b| b.name.clone()).collect(), None).unwrap();
    let open = StationConfig {
        bind: "0.0.0.0:0".parse().unwrap(),
        token: None,
        recordings: "r".into(),
        exercise: None,
    };
    let error = Station::start(rig.link(), &map, open).unwrap_err().to_string();
    assert!(error.contains("without a token") && error.contains("--station-token-file"), "{error}");
    let station = Station::start(rig.link(), &map, loopback(Some("s3cret"), "r".into())).unwrap();
    let address = station.address();
    assert_eq!(http(address, "GET /api/channels", "", &[]).0, 401);
    assert_eq!(http(address, "GET /api/channels?token=wrong", "", &[]).0, 401);
    assert_eq!(http(address, "GET /api/channels", "", &[("Authorization", "Bearer wrong")]).0, 401);
    assert_eq!(http(address, "GET /api/channels?token=s3cret", "", &[]).0, 200);
    assert_eq!(http(address, "GET /api/snapshot", "", &[("Authorization", "Bearer s3cret")]).0, 200);
    assert_eq!(command(address, r#"{"command": "freeze"}"#, &[]).0, 401);
    assert_eq!(rig.snapshot().counters.commands, 0, "nothing reached the rig");
    station.stop();
    rig.stop().unwrap();
    stop.store(true, Ordering::Relaxed);
    console.join().unwrap();
}

#[test]
fn a_browser_that_stops_reading_the_websocket_never_delays_a_cycle() {
    let (_, plan, buses, stop, console) = cab_with_console();
    let map = plan.map.clone();
    let ports = buses.iter().map(hilbridge::transport::virtual_bus::VirtualBus::attach).collect();
    let rig = plan.start(ports, map.buses.iter().map(|b| b.name.clone()).collect(), None).unwrap();
    let station = Station::start(rig.link(), &map, loopback(None, "r".into())).unwrap();
    let address = station.address();
    let mut stalled = Vec::new();
    for _ in 0..4 {
        let mut socket = TcpStream::connect(address).unwrap();
        let upgrade = format!(
            "GET /api/live HTTP/1.1\r\nHost: {address}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
        );
        socket.write_all(upgrade.as_bytes()).unwrap();
        let mut head = [0u8; 12];
        socket.read_exact(&mut head).unwrap();
        assert_eq!(&head, b"HTTP/1.1 101", "upgraded");
        socket.set_read_timeout(Some(Duration::from_millis(1))).unwrap();
        stalled.push(socket);
    }
    let start = rig.snapshot().report.tick;
    let overruns = rig.snapshot().counters.overruns;
    let skipped_before = rig.stats().skipped_slots.load(Ordering::Relaxed);
    wait_for(&rig, "six seconds of cycles", |s| s.report.tick >= start + 600);
    // A cycle that waited on a stalled socket would stall them all: the 600 cycles above would
    // never come, and a cycle merely slowed by one would overrun nearly every time. What a
    // shared 2-core host adds on its own under the other tests running in parallel is a few
    // overruns in 600 (CI has seen one to five), not the station's doing: at most 5 % is
    // allowed. A stall skips as many deadline slots as it lasts, so the slots are bounded per
    // overrun (one more for a stall in the last cycle, whose overrun the bridge counts on the
    // next).
    let after = rig.snapshot();
    let overran = after.counters.overruns - overruns;
    let skipped = rig.stats().skipped_slots.load(Ordering::Relaxed) - skipped_before;
    assert!(overran <= 30, "{overran} of 600 cycles overran while four sockets sat unread");
    assert!(skipped <= 25 * (overran + 1), "{skipped} deadline slots skipped in {overran} overruns");
    let (status, _) = http(address, "GET /api/snapshot", "", &[]);
    assert_eq!(status, 200, "and the station still answers others");
    drop(stalled);
    station.stop();
    rig.stop().unwrap();
    stop.store(true, Ordering::Relaxed);
    console.join().unwrap();
}
