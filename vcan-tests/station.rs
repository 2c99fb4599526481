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
        hosts: Vec::new(),
        recordings,
        lessons: crate::repo_path("hw-profiles/lessons"),
        exercise: None,
        image_generator: None,
    }
}

/// A rig on virtual buses with the UTNRS cab's console playing, and its station on a loopback
/// port without a token (recordings into `recordings`).
struct Session {
    rig: hilbridge::rig::RigHandle<hilbridge::transport::virtual_bus::VirtualPort>,
    station: Station,
    console_stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    console: std::thread::JoinHandle<()>,
}

impl Session {
    fn start(recordings: std::path::PathBuf) -> Session {
        let (_, plan, buses, console_stop, console) = cab_with_console();
        let map = plan.map.clone();
        let ports = buses.iter().map(hilbridge::transport::virtual_bus::VirtualBus::attach).collect();
        let rig = plan.start(ports, map.buses.iter().map(|b| b.name.clone()).collect(), None).unwrap();
        let station = Station::start(rig.link(), &map, loopback(None, recordings)).unwrap();
        Session { rig, station, console_stop, console }
    }

    fn address(&self) -> SocketAddr {
        self.station.address()
    }

    fn end(self) {
        self.station.stop();
        self.rig.stop().unwrap();
        self.console_stop.store(true, Ordering::Relaxed);
        self.console.join().unwrap();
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
        hosts: Vec::new(),
        recordings: "r".into(),
        lessons: "l".into(),
        exercise: None,
        image_generator: None,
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

/// The station's doors against the hostile trial (issue 41, items 1 to 4): a page on a rebound
/// name is refused; idle and half-sent connections are closed and never lock the instructor out;
/// a live WebSocket that sends a huge message is closed, and live views are capped; the DIS
/// gateway's internal commands are refused; a client's flood never keeps a stop from the rig.
#[test]
fn the_stations_doors_hold_against_rebinding_idle_floods_huge_frames_and_internal_commands() {
    let (_, plan, buses, stop, console) = cab_with_console();
    let map = plan.map.clone();
    let ports = buses.iter().map(hilbridge::transport::virtual_bus::VirtualBus::attach).collect();
    let rig = plan.start(ports, map.buses.iter().map(|b| b.name.clone()).collect(), None).unwrap();
    let station = Station::start(rig.link(), &map, loopback(None, "r".into())).unwrap();
    let address = station.address();
    wait_for(&rig, "ready", |s| s.report.lifecycle == Lifecycle::Ready);

    let port = address.port();
    let evil_host = format!("evil.example:{port}");
    let evil_origin = format!("http://evil.example:{port}");
    let rebound = raw_request(
        address,
        "POST /api/command",
        &evil_host,
        &[("Origin", &evil_origin)],
        r#"{"command": "freeze"}"#,
    );
    assert_eq!(rebound.0, 403, "a rebound name: {}", rebound.1);
    assert!(rebound.1.contains("a host this station does not answer to"), "{}", rebound.1);
    let live = raw_request(
        address,
        "GET /api/live",
        &evil_host,
        &[
            ("Origin", &evil_origin),
            ("Upgrade", "websocket"),
            ("Connection", "Upgrade"),
            ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="),
            ("Sec-WebSocket-Version", "13"),
        ],
        "",
    );
    assert_eq!(live.0, 403, "no live view for a rebound name");

    for internal in [
        r#"{"command": "set_nearest_contact", "contacts": 4294967295, "range_m": 10, "bearing_deg": 0, "relative_bearing_deg": 0, "depth_m": 0}"#,
        r#"{"command": "clear_contacts"}"#,
    ] {
        let (status, body) = command(address, internal, &[]);
        assert_eq!(status, 400, "{internal}: {body}");
        assert!(body.contains("not a station command"), "{body}");
    }
    assert_eq!(rig.snapshot().counters.commands, 0, "nothing reached the rig");

    let idle: Vec<TcpStream> = (0..300).map(|_| TcpStream::connect(address).unwrap()).collect();
    let mut half = TcpStream::connect(address).unwrap();
    half.write_all(b"GET /api/snapshot HTTP/1.1\r\nHost: ").unwrap();
    let started = std::time::Instant::now();
    let (status, body) = command(address, r#"{"command": "console_mode"}"#, &[]);
    assert_eq!(status, 200, "the instructor is served while 300 idle connections wait: {body}");
    half.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let mut rest = Vec::new();
    let _ = half.read_to_end(&mut rest);
    let closed_after = started.elapsed();
    assert!(
        closed_after < Duration::from_secs(12),
        "a half-sent head is closed after its deadline: {closed_after:?}"
    );
    let open = idle.iter().filter(|s| still_open(s)).count();
    assert_eq!(open, 0, "every idle connection is closed by now");

    let mut sockets: Vec<TcpStream> =
        (0..hilbridge::station::api::MAX_LIVE_SOCKETS).map(|_| upgraded(address)).collect();
    let refused = raw_request(
        address,
        "GET /api/live",
        &address.to_string(),
        &[
            ("Upgrade", "websocket"),
            ("Connection", "Upgrade"),
            ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="),
            ("Sec-WebSocket-Version", "13"),
        ],
        "",
    );
    assert_eq!(refused.0, 503, "live views are capped: {}", refused.1);
    let huge = &mut sockets[0];
    let mut frame = vec![0x82u8, 0xFF];
    frame.extend_from_slice(&(60u64 << 20).to_be_bytes());
    frame.extend_from_slice(&[0; 4]);
    frame.extend_from_slice(&[0; 8192]);
    let _ = huge.write_all(&frame);
    huge.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    assert!(closes(huge), "a 60 MiB message is refused, not buffered");
    drop(sockets);

    let floods: Vec<u16> =
        (0..60).map(|_| command(address, r#"{"command": "console_mode"}"#, &[]).0).collect();
    assert!(floods.contains(&429), "the flood is rate-limited: {floods:?}");
    let (status, body) = command(address, r#"{"command": "freeze"}"#, &[]);
    assert_eq!(status, 200, "a hold still reaches the rig through its own bucket: {body}");
    wait_for(&rig, "frozen", |s| s.report.mode == Mode::Freeze);
    let holds: Vec<u16> = (0..60).map(|_| command(address, r#"{"command": "freeze"}"#, &[]).0).collect();
    assert!(holds.contains(&429), "the holds' own bucket empties too: {holds:?}");
    let stops: Vec<u16> = (0..60).map(|_| http(address, "POST /api/estop", "", &[]).0).collect();
    assert!(!stops.contains(&429) && stops[0] == 200, "an emergency stop is never rate-limited: {stops:?}");
    assert!(
        stops.iter().all(|s| [200, 400].contains(s)),
        "taken, or the command box full of them: {stops:?}"
    );
    let stopped = wait_for(&rig, "the emergency stop", |s| s.emergency_stop);
    assert_eq!(stopped.error_code, 20);
    assert_eq!(json(address, "/api/snapshot")["emergency_stop"], true);

    station.stop();
    rig.stop().unwrap();
    stop.store(true, Ordering::Relaxed);
    console.join().unwrap();
}

/// A request with its own `Host` and headers: the status and the body.
fn raw_request(
    address: SocketAddr,
    request: &str,
    host: &str,
    headers: &[(&str, &str)],
    body: &str,
) -> (u16, String) {
    let mut stream = TcpStream::connect(address).unwrap();
    let extra: String = headers.iter().map(|(k, v)| format!("{k}: {v}\r\n")).collect();
    let connection =
        if headers.iter().any(|(k, _)| *k == "Connection") { "" } else { "Connection: close\r\n" };
    let head = format!(
        "{request} HTTP/1.1\r\nHost: {host}\r\n{connection}Content-Length: {}\r\n{extra}\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).unwrap();
    stream.write_all(body.as_bytes()).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut response = Vec::new();
    let mut chunk = [0u8; 4096];
    while let Ok(n) = stream.read(&mut chunk) {
        if n == 0 {
            break;
        }
        response.extend_from_slice(&chunk[..n]);
        if response.windows(4).any(|w| w == b"\r\n\r\n") && !body_expected(&response) {
            break;
        }
    }
    let text = String::from_utf8_lossy(&response).into_owned();
    let status = text.get(9..12).and_then(|s| s.parse().ok()).unwrap_or(0);
    (status, text.split_once("\r\n\r\n").map_or("", |(_, b)| b).to_owned())
}

/// The response so far announces a body not yet all here.
fn body_expected(response: &[u8]) -> bool {
    let text = String::from_utf8_lossy(response);
    let Some((head, body)) = text.split_once("\r\n\r\n") else { return true };
    let length = head
        .lines()
        .find_map(|l| l.strip_prefix("content-length: ").or_else(|| l.strip_prefix("Content-Length: ")));
    length.and_then(|l| l.trim().parse::<usize>().ok()).is_some_and(|l| body.len() < l)
}

/// The server has not closed this connection (a read would block).
fn still_open(stream: &TcpStream) -> bool {
    stream.set_nonblocking(true).unwrap();
    let mut byte = [0u8; 1];
    let open = matches!((&*stream).read(&mut byte), Err(ref e) if e.kind() == std::io::ErrorKind::WouldBlock);
    stream.set_nonblocking(false).unwrap();
    open
}

/// The server closes the connection (an end or an error) before the read timeout.
fn closes(stream: &mut TcpStream) -> bool {
    let mut chunk = [0u8; 65536];
    loop {
        match stream.read(&mut chunk) {
            Ok(0) => return true,
            Ok(_) => continue,
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock || e.kind() == std::io::ErrorKind::TimedOut =>
            {
                return false;
            }
            Err(_) => return true,
        }
    }
}

/// A live WebSocket upgraded.
fn upgraded(address: SocketAddr) -> TcpStream {
    let mut socket = TcpStream::connect(address).unwrap();
    let upgrade = format!(
        "GET /api/live HTTP/1.1\r\nHost: {address}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
    );
    socket.write_all(upgrade.as_bytes()).unwrap();
    let mut head = [0u8; 12];
    socket.read_exact(&mut head).unwrap();
    assert_eq!(&head, b"HTTP/1.1 101", "upgraded");
    socket
}

/// The station's history is the rig's own track: every sample it keeps (position, heading,
/// readings) is bit for bit the recorded row of its cycle, so the plan view and the strip
/// chart a page draws from it show what the recording holds.
#[test]
fn the_history_the_station_keeps_is_the_recorded_track() {
    let (_, plan, buses, stop, console) = cab_with_console();
    let map = plan.map.clone();
    let ports = buses.iter().map(hilbridge::transport::virtual_bus::VirtualBus::attach).collect();
    let names = map.buses.iter().map(|b| b.name.clone()).collect();
    let rig = plan.start(ports, names, None).unwrap();
    let recordings = std::env::temp_dir().join(format!("hilbridge-station-history-{}", std::process::id()));
    let station = Station::start(rig.link(), &map, loopback(None, recordings.clone())).unwrap();
    let address = station.address();
    assert_eq!(http(address, "POST /api/recording", r#"{"action": "start"}"#, &[]).0, 200);
    wait_for(&rig, "ready", |s| s.report.lifecycle == Lifecycle::Ready);
    assert_eq!(command(address, r#"{"command": "arm"}"#, &[]).0, 200);
    let armed = wait_for(&rig, "armed", |s| s.report.lifecycle == Lifecycle::Armed).report.tick;
    let drift = r#"{"command": "set_current", "speed_m_s": 1.5, "towards_deg": 90}"#;
    assert_eq!(command(address, drift, &[]).0, 200);
    wait_for(&rig, "three seconds armed", |s| s.report.tick > armed + 300);
    let history = json(address, "/api/history");
    let (status, body) = http(address, "GET /api/history?seconds=-1", "", &[]);
    assert!(status == 400 && body.contains("must be a positive number"), "{status} {body}");
    assert_eq!(http(address, "POST /api/recording", r#"{"action": "stop"}"#, &[]).0, 200);
    drop(station);
    rig.stop().unwrap();
    stop.store(true, Ordering::Relaxed);
    console.join().unwrap();

    let folder = std::fs::read_dir(&recordings).unwrap().next().unwrap().unwrap().path();
    let recorded = hilbridge::record::read_recording(&folder).unwrap();
    let column = |name: &str| recorded.header.layout.column(name).unwrap();
    let (tick, north, east, down, yaw) = (
        column("tick"),
        column("state.north_m"),
        column("state.east_m"),
        column("state.down_m"),
        column("state.yaw_rad"),
    );
    let row_of = |t: u64| recorded.rows.iter().find(|r| r[tick] as u64 == t);
    let ticks: Vec<u64> = history["tick"].as_array().unwrap().iter().map(|t| t.as_u64().unwrap()).collect();
    let f = |key: &str, i: usize| history[key][i].as_f64().unwrap();
    let mut compared = 0;
    for (i, t) in ticks.iter().enumerate() {
        let Some(row) = row_of(*t) else { continue };
        assert_eq!(f("north_m", i).to_bits(), row[north].to_bits(), "north at cycle {t}");
        assert_eq!(f("east_m", i).to_bits(), row[east].to_bits(), "east at cycle {t}");
        assert_eq!(f("depth_m", i).to_bits(), row[down].to_bits(), "depth at cycle {t}");
        let heading = row[yaw].to_degrees().rem_euclid(360.0);
        assert_eq!(f("heading_deg", i).to_bits(), heading.to_bits(), "heading at cycle {t}");
        assert_eq!(history["readings"][i].as_array().unwrap().len(), 19);
        compared += 1;
    }
    assert!(compared >= 25, "at least 25 samples in three seconds at 10 Hz, {compared} compared");
    assert!(ticks.windows(2).all(|w| w[0] < w[1]), "oldest first, each cycle once: {ticks:?}");
    let moved = f("east_m", ticks.len() - 1) - f("east_m", 0);
    assert!(moved > 0.1, "the current sets the vehicle east: it moved {moved} m");
    std::fs::remove_dir_all(&recordings).unwrap();
}

/// One text frame from the server (unmasked), its payload.
fn server_text(socket: &mut TcpStream) -> String {
    let mut head = [0u8; 2];
    socket.read_exact(&mut head).unwrap();
    assert_eq!(head[0], 0x81, "a final text frame");
    let length = match head[1] & 0x7f {
        126 => {
            let mut n = [0u8; 2];
            socket.read_exact(&mut n).unwrap();
            usize::from(u16::from_be_bytes(n))
        }
        127 => {
            let mut n = [0u8; 8];
            socket.read_exact(&mut n).unwrap();
            usize::try_from(u64::from_be_bytes(n)).unwrap()
        }
        n => usize::from(n),
    };
    let mut payload = vec![0u8; length];
    socket.read_exact(&mut payload).unwrap();
    String::from_utf8(payload).unwrap()
}

/// The live view comes at its 20 Hz: eleven views span about half a second of the rig's 100 Hz
/// cycles (a slower push, at 1 Hz, would span ten seconds).
#[test]
fn the_live_view_comes_twenty_times_a_second() {
    let session = Session::start("r".into());
    let address = session.address();
    let mut socket = upgraded(address);
    let mut rest_of_head = Vec::new();
    while !rest_of_head.ends_with(b"\r\n\r\n") {
        let mut byte = [0u8; 1];
        socket.read_exact(&mut byte).unwrap();
        rest_of_head.push(byte[0]);
    }
    let ticks: Vec<u64> = (0..11)
        .map(|_| serde_json::from_str::<Value>(&server_text(&mut socket)).unwrap()["tick"].as_u64().unwrap())
        .collect();
    let span = ticks[10] - ticks[0];
    assert!(span < 300, "ten live intervals spanned {span} cycles (expected about 50): {ticks:?}");
    drop(socket);
    session.end();
}

/// Lesson plans over the API: the shipped ones listed (the SUB 300's as not for this rig), one
/// started, a second refused while it runs, names that are not a plan's file refused, a step
/// reaching the rig through the command box at its time, and the stop.
#[test]
fn a_lesson_plan_runs_through_the_api_and_its_doors_hold() {
    let session = Session::start("r".into());
    let (rig, address) = (&session.rig, session.address());
    let listed = json(address, "/api/lessons");
    let files: Vec<&str> = listed.as_array().unwrap().iter().map(|p| p["file"].as_str().unwrap()).collect();
    assert_eq!(files, ["sub300-thruster-failure.toml", "utnrs-emergencies.toml", "utnrs-meander.toml"]);
    assert!(listed[0]["error"].as_str().unwrap().contains("the plan is for a sub300"), "{listed}");
    assert_eq!(listed[1]["error"], Value::Null);
    assert_eq!(listed[1]["steps"], 8);

    let lesson = |body: &str| http(address, "POST /api/lesson", body, &[]);
    for bad in ["../utnrs-cab.toml", "/etc/passwd", "utnrs-emergencies", "lessons/utnrs-meander.toml"] {
        let (status, body) = lesson(&format!(r#"{{"action": "start", "file": "{bad}"}}"#));
        assert_eq!(status, 400, "{bad}: {body}");
        assert!(body.contains("is not a plan's file name"), "{body}");
    }
    let (status, body) = lesson(r#"{"action": "start", "file": "nosuch.toml"}"#);
    assert!(status == 404 && body.contains("no lesson plan nosuch.toml"), "{status} {body}");
    let (status, body) = lesson(r#"{"action": "start", "file": "sub300-thruster-failure.toml"}"#);
    assert!(status == 400 && body.contains("sub300-thruster-failure.toml:"), "{status} {body}");
    assert_eq!(lesson(r#"{"action": "stop"}"#).0, 409, "nothing to stop");

    let (status, body) = lesson(r#"{"action": "start", "file": "utnrs-emergencies.toml"}"#);
    assert!(status == 200 && body.contains("Emergencies on the dive"), "{status} {body}");
    let (status, body) = lesson(r#"{"action": "start", "file": "utnrs-meander.toml"}"#);
    assert!(status == 409 && body.contains("is running"), "{status} {body}");
    let started = json(address, "/api/snapshot")["lesson"]["started_tick"].as_u64().unwrap();
    let failed = wait_for(rig, "the trim pump failed by the plan", |s| s.instructor.failed(3));
    let at = failed.report.tick - started;
    assert!(
        (400..=480).contains(&at),
        "the 4 s step came {at} cycles after the start (the watch looks at 10 Hz)"
    );
    let shown = json(address, "/api/snapshot")["lesson"].clone();
    assert_eq!(shown["next"], 2, "{shown}");
    assert_eq!(
        shown["steps"][1]["text"],
        "at 4 s: fail trim pump: the mercury trim pump fails: the trainee must trim with ballast"
    );
    assert!(lesson(r#"{"action": "stop"}"#).1.contains("Emergencies on the dive"));
    assert_eq!(json(address, "/api/snapshot")["lesson"], Value::Null);
    session.end();
}

/// A reposition from the station: refused (409) while the vehicle moves, taken in freeze (the
/// vehicle at rest at its place and heading, as the snapshot's position says, and held there
/// while frozen); out-of-range places are refused naming the number.
#[test]
fn a_reposition_is_taken_in_freeze_and_refused_while_the_vehicle_moves() {
    let session = Session::start("r".into());
    let (rig, address) = (&session.rig, session.address());
    let there = r#"{"command": "reposition", "north_m": 250, "east_m": -40, "depth_m": 60, "heading_deg": 135, "speed_m_s": 1.5}"#;
    wait_for(rig, "ready", |s| s.report.lifecycle == Lifecycle::Ready && s.report.mode == Mode::Normal);
    let (status, body) = command(address, there, &[]);
    assert!(status == 409 && body.contains("freeze first"), "{status} {body}");
    assert_eq!(command(address, r#"{"command": "freeze"}"#, &[]).0, 200);
    wait_for(rig, "frozen", |s| s.report.mode == Mode::Freeze);
    let deep = r#"{"command": "reposition", "north_m": 0, "east_m": 0, "depth_m": 12000, "heading_deg": 0}"#;
    let (status, body) = command(address, deep, &[]);
    assert!(
        status == 400 && body.contains("reposition depth m 12000 is outside 0..=11000"),
        "{status} {body}"
    );
    assert_eq!(command(address, there, &[]).0, 200);
    let placed = wait_for(rig, "placed", |s| (s.state.eta[0] - 250.0).abs() < 1e-9);
    assert_eq!(placed.state.eta.as_slice(), [250.0, -40.0, 60.0, 0.0, 0.0, 135f64.to_radians()]);
    assert_eq!(placed.state.nu.as_slice(), [1.5, 0.0, 0.0, 0.0, 0.0, 0.0], "ahead at its speed, frozen");
    let position = json(address, "/api/snapshot")["position"].clone();
    assert_eq!(position["heading_deg"].as_f64().map(|h| (h - 135.0).abs() < 1e-9), Some(true), "{position}");
    assert_eq!(position["speed_m_s"].as_f64(), Some(1.5), "{position}");
    let fast = r#"{"command": "reposition", "north_m": 0, "east_m": 0, "depth_m": 10, "heading_deg": 0, "speed_m_s": 25}"#;
    let (status, body) = command(address, fast, &[]);
    assert!(status == 400 && body.contains("reposition speed m/s 25 is outside 0..=20"), "{status} {body}");
    let start = json(address, "/api/channels")["start"].clone();
    let profile = hilbridge::vehicle::registry::load(
        &crate::repo_path("hw-profiles/vehicles/utnrs.toml"),
        hilbridge::dynamics::Integrator::default(),
    )
    .unwrap()
    .recorded_state();
    assert_eq!(start["depth_m"].as_f64(), Some(profile.eta[2]), "the vehicle's start: {start}");
    assert_eq!(start["speed_m_s"].as_f64(), Some(profile.nu[0]), "{start}");
    let later = wait_for(rig, "a second frozen there", |s| s.report.tick > placed.report.tick + 100);
    assert_eq!(later.state.eta, placed.state.eta, "frozen, the vehicle stays where it was put");
    assert_eq!(command(address, r#"{"command": "normal"}"#, &[]).0, 200);
    wait_for(rig, "moving again", |s| s.report.mode == Mode::Normal);
    let (status, _) = command(address, there, &[]);
    assert_eq!(status, 409, "moving again, a reposition is refused");
    session.end();
}

/// One HTTP/1.1 GET (`Connection: close`): the status and the body's bytes.
fn get_bytes(address: SocketAddr, path: &str) -> (u16, Vec<u8>) {
    let mut stream = TcpStream::connect(address).unwrap();
    write!(stream, "GET {path} HTTP/1.1\r\nHost: {address}\r\nConnection: close\r\n\r\n").unwrap();
    let mut response = Vec::new();
    stream.read_to_end(&mut response).unwrap();
    let status = std::str::from_utf8(&response[9..12]).unwrap().parse().unwrap();
    let body = response
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .map_or(Vec::new(), |at| response[at + 4..].to_vec());
    (status, body)
}

/// A session recorded from the station is listed by its date, profile and vehicle and played
/// back from its files: its summary's commands and fault are those the files hold, at their
/// cycles, and any row asked for, alone or in a piece of every tenth, is the recorded row bit
/// for bit. A name outside the folder and a piece out of range are refused.
#[test]
fn a_station_recording_is_debriefed_from_its_files_row_for_row() {
    let recordings = std::env::temp_dir().join(format!("hilbridge-station-debrief-{}", std::process::id()));
    let session = Session::start(recordings.clone());
    let (rig, address) = (&session.rig, session.address());
    assert_eq!(http(address, "POST /api/recording", r#"{"action": "start"}"#, &[]).0, 200);
    wait_for(rig, "ready", |s| s.report.lifecycle == Lifecycle::Ready);
    assert_eq!(command(address, r#"{"command": "arm"}"#, &[]).0, 200);
    let armed = wait_for(rig, "armed", |s| s.report.lifecycle == Lifecycle::Armed).report.tick;
    let drift = r#"{"command": "set_current", "speed_m_s": 1.5, "towards_deg": 90}"#;
    assert_eq!(command(address, drift, &[]).0, 200);
    assert_eq!(command(address, r#"{"command": "set_failure", "index": 1}"#, &[]).0, 200);
    wait_for(rig, "two seconds armed", |s| s.report.tick > armed + 200);
    let listed = json(address, "/api/recordings");
    assert_eq!(listed[0]["recording_now"], true, "{listed}");
    assert_eq!(http(address, "POST /api/estop", r#"{"command": "emergency_stop"}"#, &[]).0, 200);
    let stopped = wait_for(rig, "stopped", |s| matches!(s.report.lifecycle, Lifecycle::Fault(_))).report.tick;
    wait_for(rig, "a second after", |s| s.report.tick > stopped + 100);
    assert_eq!(http(address, "POST /api/recording", r#"{"action": "stop"}"#, &[]).0, 200);

    let folder = std::fs::read_dir(&recordings).unwrap().next().unwrap().unwrap().path();
    let name = folder.file_name().unwrap().to_str().unwrap().to_owned();
    let recorded = hilbridge::record::read_recording(&folder).unwrap();
    let listed = json(address, "/api/recordings");
    let entry = &listed[0];
    assert_eq!(
        (entry["name"].as_str(), entry["recording_now"].as_bool()),
        (Some(name.as_str()), Some(false))
    );
    assert_eq!(
        (entry["profile"].as_str(), entry["vehicle"].as_str()),
        (Some("utnrs-cab.toml"), Some("utnrs.toml"))
    );
    assert_eq!(entry["cycles"].as_u64(), Some(recorded.rows.len() as u64));
    let stamp = name.trim_start_matches("station-");
    let started = entry["started"].as_str().unwrap().replace(['-', ':'], "");
    assert_eq!(started, stamp, "named by the date it started");

    let summary = json(address, &format!("/api/recordings/{name}"));
    let width = summary["columns"]["width"].as_u64().unwrap() as usize;
    assert_eq!(width, recorded.header.layout.width());
    let vehicle = hilbridge::vehicle::registry::build(
        &recorded.header.vehicle,
        recorded.header.vehicle_text.as_deref().unwrap(),
        hilbridge::dynamics::Integrator::default(),
    )
    .unwrap();
    let logged = hilbridge::rig::recording::read_commands(&folder, vehicle.failures()).unwrap();
    let ticks =
        |v: &Value| v.as_array().unwrap().iter().map(|c| c["tick"].as_u64().unwrap()).collect::<Vec<_>>();
    let logged_ticks: Vec<u64> = logged.commands.iter().map(|(t, _)| *t).collect();
    assert_eq!(ticks(&summary["commands"]), logged_ticks);
    let kinds: Vec<&str> =
        summary["commands"].as_array().unwrap().iter().map(|c| c["command"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["arm", "set_current", "set_failure", "emergency_stop"]);
    let lifecycle = recorded.header.layout.column("lifecycle").unwrap();
    let tick = recorded.header.layout.column("tick").unwrap();
    let fault_row = recorded.rows.iter().find(|r| r[lifecycle] == 3.0).unwrap();
    let fault = summary["marks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["text"] == "fault 20: emergency stop")
        .unwrap();
    assert_eq!(fault["tick"].as_f64(), Some(fault_row[tick]), "{}", summary["marks"]);

    let bytes_of = |row: &[f64]| row.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>();
    for row in [
        recorded.rows.first().unwrap(),
        fault_row,
        &recorded.rows[recorded.rows.len() / 2],
        recorded.rows.last().unwrap(),
    ] {
        let (status, body) =
            get_bytes(address, &format!("/api/recordings/{name}/rows?from_tick={}&count=1", row[tick]));
        assert_eq!(status, 200);
        assert_eq!(body, bytes_of(row), "the row of cycle {}", row[tick]);
    }
    let from = recorded.rows[10][tick];
    let (status, body) =
        get_bytes(address, &format!("/api/recordings/{name}/rows?from_tick={from}&count=20&every=10"));
    assert_eq!(status, 200);
    let expected: Vec<u8> =
        recorded.rows[10..].iter().step_by(10).take(20).flat_map(|r| bytes_of(r)).collect();
    assert_eq!(body, expected, "every tenth row from cycle {from}");

    let refused = [
        (format!("/api/recordings/{name}/rows?from_tick=0&count=0"), 400, "count = 0"),
        (format!("/api/recordings/{name}/rows?from_tick=-1&count=1"), 400, "from_tick = -1"),
        ("/api/recordings/%2E%2E/rows?from_tick=0&count=1".to_owned(), 404, r#"no recording \"..\""#),
        ("/api/recordings/elsewhere".to_owned(), 404, r#"no recording \"elsewhere\""#),
    ];
    for (path, status, why) in refused {
        let (got, body) = http(address, &format!("GET {path}"), "", &[]);
        assert!(got == status && body.contains(why), "{path}: {got} {body}");
    }
    session.end();
    std::fs::remove_dir_all(&recordings).unwrap();
}
