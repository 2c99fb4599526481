//! The transport and the CLI against the real kernel CAN stack, cross-checked with can-utils.
//!
//! Needs vcan0..vcan3 up with MTU 72 and can-utils on the PATH: `scripts/vcan-up.sh` natively,
//! or `scripts/vcan-vm` where the host kernel has no CAN. Each test uses its own interface or
//! runs alone (`--test-threads 1`), since they share the kernel's interfaces.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::thread;
use std::time::{Duration, Instant};

use hilbridge::candump;
use hilbridge::frame::{CanId, Frame};
use hilbridge::transport::socketcan::{SocketCanOptions, SocketCanTransport};
use hilbridge::transport::{BusErrorKind, BusState, CanTransport, ErrorClass, OpenError, SendOutcome};

use crate::repo_path;

const MARKER: &str = "7FE#5A5A";

fn open(iface: &str) -> SocketCanTransport {
    SocketCanTransport::open(iface, &SocketCanOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

pub(crate) fn run(program: &str, args: &[&str]) {
    let status = Command::new(program).args(args).status().unwrap_or_else(|e| panic!("{program}: {e}"));
    assert!(status.success(), "{program} {args:?}: {status}");
}

/// The next frame within `timeout`, polling the non-blocking transport.
fn recv_within(transport: &mut SocketCanTransport, timeout: Duration) -> Option<Frame> {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if let Some(received) = transport.try_recv().expect("receive") {
            return Some(received.frame);
        }
        thread::sleep(Duration::from_millis(1));
    }
    None
}

/// `candump -L IFACE` in the background with an 8 MiB receive buffer, its lines read by a thread.
struct Candump {
    child: Child,
    lines: mpsc::Receiver<String>,
    iface: String,
}

impl Candump {
    /// Starts candump and returns once it demonstrably receives (a marker frame came through).
    fn start(iface: &str) -> Candump {
        let mut child = Command::new("candump")
            .args(["-L", "-r", "8388608", iface])
            .stdout(Stdio::piped())
            .spawn()
            .expect("candump runs");
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = mpsc::channel();
        thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let mut candump = Candump { child, lines, iface: iface.to_owned() };
        candump.sync();
        candump
    }

    /// Sends marker frames until candump shows one, then drops everything before it.
    fn sync(&mut self) {
        let deadline = Instant::now() + Duration::from_secs(20);
        while Instant::now() < deadline {
            run("cansend", &[&self.iface, MARKER]);
            if let Ok(line) = self.lines.recv_timeout(Duration::from_millis(200))
                && line.ends_with(MARKER)
            {
                while self.lines.recv_timeout(Duration::from_millis(50)).is_ok() {}
                return;
            }
        }
        panic!("candump on {} never showed the marker frame", self.iface);
    }

    /// Every frame candump saw until the next marker.
    fn frames_until_marker(&mut self) -> Vec<Frame> {
        run("cansend", &[&self.iface, MARKER]);
        let mut frames = Vec::new();
        loop {
            let line = self.lines.recv_timeout(Duration::from_secs(20)).expect("candump line");
            let frame = candump::parse_line(&line).unwrap().unwrap().frame;
            if frame.to_string() == MARKER {
                return frames;
            }
            frames.push(frame);
        }
    }
}

impl Drop for Candump {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn sample_frames() -> Vec<Frame> {
    [
        "123#DEADBEEF",
        "1ABCDEF0#00FF",
        "000#",
        "7FF#0102030405060708",
        "00000001#11",
        "321##1000102030405060708090A0B",
        "1FFFFFFF##300112233445566778899AABBCCDDEEFF00112233445566778899AABBCCDDEEFF00112233445566778899AABBCCDDEEFF00112233445566778899AABBCCDDEEFF",
        "456#R",
    ]
    .iter()
    .map(|t| candump::parse_compact(t).unwrap())
    .collect()
}

/// Equal frame lists, or a failure naming the first difference (not both whole lists).
fn assert_same_frames(got: &[Frame], want: &[Frame]) {
    let first_difference = got.iter().zip(want).position(|(a, b)| a != b);
    if let Some(at) = first_difference {
        panic!("frame {at} differs: got {}, want {}", got[at], want[at]);
    }
    assert_eq!(got.len(), want.len(), "frame counts differ");
}

#[test]
fn frames_sent_through_the_transport_reach_candump_byte_exact() {
    let mut dump = Candump::start("vcan0");
    let mut transport = open("vcan0");
    for frame in sample_frames() {
        assert_eq!(transport.try_send(&frame), Ok(SendOutcome::Sent), "{frame}");
    }
    let seen = dump.frames_until_marker();
    let expected: Vec<String> = sample_frames().iter().map(ToString::to_string).collect();
    let seen: Vec<String> = seen.iter().map(ToString::to_string).collect();
    assert_eq!(seen, expected);
    assert_eq!(transport.health().tx_frames, 8);
}

#[test]
fn frames_from_cansend_arrive_through_the_transport_byte_exact() {
    let mut transport = open("vcan1");
    for frame in sample_frames() {
        run("cansend", &["vcan1", &frame.to_string()]);
        let got = recv_within(&mut transport, Duration::from_secs(5)).expect("a frame within 5 s");
        assert_eq!(got, frame, "{got} vs {frame}");
    }
    assert_eq!(transport.health().rx_frames, 8);
}

#[test]
fn cangen_frames_arrive_exactly_as_candump_saw_them() {
    let mut dump = Candump::start("vcan2");
    let options = SocketCanOptions { receive_buffer_bytes: Some(8 << 20), ..Default::default() };
    let mut transport = SocketCanTransport::open("vcan2", &options).unwrap();
    run("cangen", &["vcan2", "-n", "300", "-g", "0", "-p", "10", "-m", "-e"]);
    run("cangen", &["vcan2", "-n", "100", "-g", "0", "-p", "10", "-f", "-L", "i"]);
    let seen_by_candump = dump.frames_until_marker();
    assert_eq!(seen_by_candump.len(), 400);
    let mut received = Vec::new();
    while let Some(frame) = recv_within(&mut transport, Duration::from_millis(500)) {
        if frame.to_string() != MARKER {
            received.push(frame);
        }
    }
    assert_same_frames(&received, &seen_by_candump);
    assert!(received.iter().any(|f| f.is_fd()) && received.iter().any(|f| f.id().is_extended()));
}

#[test]
fn candump_piped_into_map_decode_reads_what_map_encode_wrote() {
    let hilbridge = env!("CARGO_BIN_EXE_hilbridge");
    let profile = repo_path("hw-profiles/utnrs-cab.toml");
    let profile = profile.to_str().unwrap();
    let encoded = Command::new(hilbridge)
        .args(["map", "encode", profile, "helm.rudder=45", "console.freeze=1", "instrument.depth=4500"])
        .output()
        .unwrap();
    let frames: Vec<String> = String::from_utf8(encoded.stdout).unwrap().lines().map(str::to_owned).collect();
    assert_eq!(frames.len(), 3);
    let mut candump =
        Command::new("candump").args(["-L", "vcan3", "-n", "4"]).stdout(Stdio::piped()).spawn().unwrap();
    let decoder = Command::new(hilbridge)
        .args(["map", "decode", profile])
        .stdin(candump.stdout.take().unwrap())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    thread::sleep(Duration::from_millis(500));
    for frame in frames.iter().chain(std::iter::once(&"7FE#00".to_owned())) {
        run("cansend", &["vcan3", frame]);
    }
    candump.wait().unwrap();
    let out = decoder.wait_with_output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("rudder               raw 0xBB8  value 3000 counts  → helm.rudder = 45 deg"),
        "{text}"
    );
    assert!(text.contains("freeze               raw 0x0  value 0  → console.freeze = active"), "{text}");
    assert!(
        text.contains(
            "depth                raw 0x8000  value 32768  → instrument.depth = 4500.0686655985355 ft"
        ),
        "{text}"
    );
    assert!(text.contains("7FE#00  unknown id 0x7FE (not in the map)"), "{text}");
    let summary = String::from_utf8(out.stderr).unwrap();
    assert!(
        summary.contains("3 decoded, 1 unknown id, 0 not fitting the map, 0 unreadable line(s)"),
        "{summary}"
    );
}

#[test]
fn interface_down_is_reported_and_reading_resumes_when_it_is_up() {
    let mut transport = open("vcan1");
    run("cansend", &["vcan1", "101#01"]);
    assert_eq!(recv_within(&mut transport, Duration::from_secs(5)).unwrap().to_string(), "101#01");
    run("ip", &["link", "set", "vcan1", "down"]);
    let deadline = Instant::now() + Duration::from_secs(5);
    let error = loop {
        match transport.try_recv() {
            Err(error) => break error,
            Ok(_) if Instant::now() < deadline => thread::sleep(Duration::from_millis(1)),
            Ok(_) => panic!("no error reported after the interface went down"),
        }
    };
    assert_eq!(error.kind, BusErrorKind::Down, "{error}");
    assert_eq!(error.to_string(), "the interface is down (network is down (os error 100))");
    assert_eq!(transport.health().state, BusState::Down);
    assert_eq!(
        transport.try_send(&Frame::classic(CanId::Standard(1), &[]).unwrap()).unwrap_err().kind,
        BusErrorKind::Down
    );
    run("ip", &["link", "set", "vcan1", "up"]);
    run("cansend", &["vcan1", "102#02"]);
    assert_eq!(recv_within(&mut transport, Duration::from_secs(5)).unwrap().to_string(), "102#02");
    assert_eq!(transport.health().state, BusState::Active);
}

#[test]
fn error_frames_through_the_kernel_are_decoded_by_cause() {
    let mut receiver = open("vcan2");
    let mut sender = open("vcan2");
    let bus_off_and_counters =
        Frame::error(0x0040 | 0x0004 | 0x0200, &[0, 0x20, 0, 0, 0, 0, 255, 3]).unwrap();
    sender.try_send(&bus_off_and_counters).unwrap();
    let got = recv_within(&mut receiver, Duration::from_secs(5)).unwrap();
    assert_eq!(got, bus_off_and_counters);
    let health = receiver.health();
    assert_eq!(health.state, BusState::BusOff);
    assert_eq!(health.errors.of(ErrorClass::BusOff), 1);
    assert_eq!(health.errors.of(ErrorClass::Controller), 1);
    assert_eq!(health.errors.of(ErrorClass::Counters), 1);
}

#[test]
fn a_missing_interface_is_named_with_a_hint() {
    let error = SocketCanTransport::open("vcan9", &SocketCanOptions::default()).unwrap_err();
    assert!(matches!(error, OpenError::NoSuchInterface(_)));
    assert_eq!(
        error.to_string(),
        "no such CAN interface 'vcan9' (hint: make it: `sudo modprobe vcan && sudo ip link add vcan9 type vcan && sudo ip link set up vcan9`; or the udp transport (`--bus NAME=udp`, `bus dump udp`), which needs no kernel CAN)"
    );
}

#[test]
fn a_cangen_flood_loses_no_frame_and_the_counters_say_so() {
    let options = SocketCanOptions { receive_buffer_bytes: Some(8 << 20), ..Default::default() };
    let mut transport = SocketCanTransport::open("vcan3", &options).unwrap();
    let count = 20_000u64;
    let mut generator = Command::new("cangen")
        .args(["vcan3", "-g", "0", "-n", &count.to_string(), "-I", "42A", "-L", "8", "-D", "i", "-p", "10"])
        .spawn()
        .unwrap();
    let mut received = 0u64;
    let mut last: Option<u8> = None;
    let deadline = Instant::now() + Duration::from_secs(120);
    while received < count && Instant::now() < deadline {
        match transport.try_recv().unwrap() {
            Some(r) => {
                let byte = r.frame.data()[0];
                if let Some(previous) = last {
                    assert_eq!(byte, previous.wrapping_add(1), "frame {received} out of order");
                }
                last = Some(byte);
                received += 1;
            }
            None => thread::yield_now(),
        }
    }
    assert!(generator.wait().unwrap().success());
    assert_eq!(received, count, "frames received");
    let health = transport.health();
    assert_eq!((health.rx_frames, health.rx_dropped), (count, 0));
    let mut stdout = std::io::stdout();
    writeln!(stdout, "flood: {received} of {count} frames received in order").unwrap();
}

#[test]
fn frames_the_kernel_drops_for_a_slow_reader_are_counted_exactly() {
    let options = SocketCanOptions { receive_buffer_bytes: Some(4096), ..Default::default() };
    let mut slow = SocketCanTransport::open("vcan0", &options).unwrap();
    let count = 2_000u64;
    run("cangen", &["vcan0", "-g", "0", "-p", "10", "-n", &count.to_string(), "-I", "555", "-L", "8"]);
    let mut received = 0u64;
    while let Some(frame) = recv_within(&mut slow, Duration::from_millis(300)) {
        assert_eq!(frame.id(), CanId::Standard(0x555));
        received += 1;
    }
    run("cansend", &["vcan0", MARKER]);
    assert_eq!(recv_within(&mut slow, Duration::from_secs(5)).unwrap().to_string(), MARKER);
    let dropped = slow.health().rx_dropped;
    assert!(dropped > 0, "a 4 KiB buffer must overflow under a {count}-frame flood");
    assert_eq!(received + dropped, count, "received {received} + dropped {dropped}");
}

/// `hilbridge monitor` on vcan0 in a pseudo-terminal (util-linux `script`) while a DAQ sends
/// the test DBC's analog frame every 20 ms: the screen shows the message, its measured period
/// near 20 ms, and the rudder decoded through its role.
#[test]
fn the_monitor_watches_a_live_bus() {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let daq = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let mut port = open("vcan0");
            let frame =
                Frame::classic(CanId::Standard(0x110), &[0xFF, 0x0F, 0xC8, 0, 0, 0, 0xE8, 0x03]).unwrap();
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                port.try_send(&frame).unwrap();
                std::thread::sleep(Duration::from_millis(20));
            }
        })
    };
    let screen = std::env::temp_dir().join(format!("hilbridge-monitor-{}.txt", std::process::id()));
    let command = format!(
        "stty rows 50 cols 160; {} monitor --profile vcan-tests/fixtures/dbc/daq-profile.toml --bus cab=socketcan:vcan0 --duration-s 2",
        env!("CARGO_BIN_EXE_hilbridge")
    );
    let status = std::process::Command::new("script")
        .args(["-qec", &command])
        .arg(&screen)
        .current_dir(repo_path(""))
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    daq.join().unwrap();
    assert!(status.success(), "monitor under script: {status}");
    let raw = String::from_utf8_lossy(&std::fs::read(&screen).unwrap()).into_owned();
    std::fs::remove_file(&screen).unwrap();
    // ratatui writes only the cells that change, jumping the cursor over the rest, so the live
    // screen is not text; a timed session ends by printing its last screen as plain text: read
    // that, without the blanks.
    let (_, last_screen) = raw
        .split_once("hilbridge monitor: the last screen")
        .unwrap_or_else(|| panic!("the last screen is printed at the end: {raw}"));
    let text = without_escapes_and_blanks(last_screen);
    assert!(text.contains("hilbridgemonitor:dbc-daq"), "the title");
    assert!(text.contains("helm.rudder=-44.8deg"), "the rudder through its role");
    let periods: Vec<f64> = text
        .match_indices("period")
        .filter_map(|(at, _)| text[at + 6..].split("ms").next()?.parse().ok())
        .collect();
    assert!(periods.iter().any(|p| (15.0..30.0).contains(p)), "a measured period near 20 ms: {periods:?}");
}

/// Terminal output with its CSI escape sequences and all whitespace removed.
fn without_escapes_and_blanks(raw: &str) -> String {
    let mut out = String::new();
    let mut chars = raw.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\x1b' {
            if chars.peek() == Some(&'[') {
                chars.next();
                for k in chars.by_ref() {
                    if k.is_ascii_alphabetic() || k == '~' {
                        break;
                    }
                }
            }
        } else if !c.is_whitespace() {
            out.push(c);
        }
    }
    out
}

/// `hilbridge run` on vcan0 (cab), vcan1 (panel) and vcan2 (motion), with a fake DAQ in this
/// process that encodes console values through the channel map and a panel that keeps the last
/// frame of every id.
pub(crate) mod end_to_end {
    use std::collections::HashMap;
    use std::process::{Child, Command};
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, Mutex};
    use std::thread;
    use std::time::{Duration, Instant};

    use hilbridge::frame::{CanId, Frame};
    use hilbridge::profile::{ChannelMap, Direction};
    use hilbridge::transport::CanTransport;
    use hilbridge::transport::socketcan::{SocketCanOptions, SocketCanTransport};

    use crate::repo_path;

    pub(crate) struct Rig {
        pub(crate) bridge: Child,
        pub(crate) map: ChannelMap,
        console: Arc<Mutex<HashMap<&'static str, f64>>>,
        pub(crate) silent: Arc<AtomicBool>,
        stop: Arc<AtomicBool>,
        seen: Arc<Mutex<HashMap<CanId, Frame>>>,
        pub(crate) motion: Arc<Mutex<Vec<Frame>>>,
        threads: Vec<thread::JoinHandle<()>>,
        record: Option<std::path::PathBuf>,
    }

    impl Drop for Rig {
        /// A failing test must not leave its bridge running on the shared interfaces.
        fn drop(&mut self) {
            let _ = self.bridge.kill();
            let _ = self.bridge.wait();
            self.stop.store(true, Ordering::Relaxed);
        }
    }

    /// What a rig runs: the channel map, the vehicle, each bus's interface, and the console at
    /// the start; the interface the DAQ sends on, and the two the panel listens on (the second
    /// is the motion base's).
    pub(crate) struct Setup {
        pub(crate) profile: &'static str,
        pub(crate) vehicle: &'static str,
        pub(crate) buses: &'static [&'static str],
        pub(crate) arm: bool,
        pub(crate) console: &'static [(&'static str, f64)],
        pub(crate) daq: &'static str,
        pub(crate) listen: [&'static str; 2],
    }

    /// The UTNRS cab: DAQ on vcan0, panel on vcan1, motion base on vcan2, armed by `--arm`.
    pub(crate) const UTNRS_CAB: Setup = Setup {
        profile: "hw-profiles/utnrs-cab.toml",
        vehicle: "hw-profiles/vehicles/utnrs.toml",
        buses: &["cab=socketcan:vcan0", "panel=socketcan:vcan1", "motion=socketcan:vcan2"],
        arm: true,
        console: &[("instructor.altitude", 3000.0)],
        daq: "vcan0",
        listen: ["vcan1", "vcan2"],
    };

    /// The UTNRS cab with its cab and panel buses on the SJA1000 controller can1 (the DAQ and
    /// the panel on can0, across qemu's emulated CAN bus), the motion base on vcan2.
    const UTNRS_CAB_ON_SJA1000: Setup = Setup {
        buses: &["cab=socketcan:can1", "panel=socketcan:can1", "motion=socketcan:vcan2"],
        daq: "can0",
        listen: ["can0", "vcan2"],
        ..UTNRS_CAB
    };

    impl Rig {
        /// Starts the fake DAQ, the panel and `hilbridge run` on the UTNRS cab (recording to a
        /// temp directory when `record` is set).
        fn start(record: bool) -> Rig {
            Rig::launch(&UTNRS_CAB, record)
        }

        fn launch(setup: &Setup, record: bool) -> Rig {
            let record =
                record.then(|| std::env::temp_dir().join(format!("hilbridge-e2e-{}", std::process::id())));
            Rig::launch_with(setup, record, None)
        }

        /// As [`Rig::launch`], recording into `record` when given and writing the bridge's
        /// stderr to `stderr` when given. The DAQ reopens its interface whenever a send fails
        /// (an interface deleted and created again is a new socket).
        pub(crate) fn launch_with(
            setup: &Setup,
            record: Option<std::path::PathBuf>,
            stderr: Option<&std::path::Path>,
        ) -> Rig {
            let map = ChannelMap::load(&repo_path(setup.profile)).unwrap();
            let console = Arc::new(Mutex::new(setup.console.iter().copied().collect::<HashMap<_, _>>()));
            let (silent, stop) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
            let seen = Arc::new(Mutex::new(HashMap::new()));
            let motion = Arc::new(Mutex::new(Vec::new()));
            let daq = {
                let (map, console, silent, stop) =
                    (map.clone(), console.clone(), silent.clone(), stop.clone());
                let iface = setup.daq;
                thread::spawn(move || {
                    let options = SocketCanOptions::default();
                    let mut port = SocketCanTransport::open(iface, &options).unwrap();
                    while !stop.load(Ordering::Relaxed) {
                        if !silent.load(Ordering::Relaxed) {
                            let values = console.lock().unwrap().clone();
                            for (m, _) in map
                                .messages
                                .iter()
                                .enumerate()
                                .filter(|(_, m)| m.direction == Direction::FromRig)
                            {
                                let frame = map.encode_message(m, |c| {
                                    values
                                        .get(map.role_of(c).spec().name)
                                        .copied()
                                        .unwrap_or_else(|| map.resting_value(c))
                                });
                                if port.try_send(&frame).is_err()
                                    && let Ok(reopened) = SocketCanTransport::open(iface, &options)
                                {
                                    port = reopened;
                                }
                            }
                        }
                        thread::sleep(Duration::from_millis(20));
                    }
                })
            };
            let panel = {
                let (seen, motion, stop) = (seen.clone(), motion.clone(), stop.clone());
                let listen = setup.listen;
                thread::spawn(move || {
                    let mut ports: Vec<SocketCanTransport> = listen
                        .iter()
                        .map(|i| SocketCanTransport::open(i, &SocketCanOptions::default()).unwrap())
                        .collect();
                    while !stop.load(Ordering::Relaxed) {
                        for (bus, port) in ports.iter_mut().enumerate() {
                            while let Ok(Some(r)) = port.try_recv() {
                                seen.lock().unwrap().insert(r.frame.id(), r.frame);
                                if bus == 1 {
                                    motion.lock().unwrap().push(r.frame);
                                }
                            }
                        }
                        thread::sleep(Duration::from_millis(2));
                    }
                })
            };
            let mut command = Command::new(env!("CARGO_BIN_EXE_hilbridge"));
            command
                .args([
                    "run",
                    "--profile",
                    setup.profile,
                    "--vehicle",
                    setup.vehicle,
                    // Under qemu's emulated CPUs the host's scheduling stalls the cycle now and
                    // then; the overrun fault is tested on the host, not here.
                    "--overrun-fault-streak",
                    "1000000",
                ])
                .args(setup.buses.iter().flat_map(|bus| ["--bus", bus]))
                .current_dir(repo_path(""));
            if setup.arm {
                command.arg("--arm");
            }
            if let Some(path) = &record {
                command.arg("--record").arg(path);
            }
            if let Some(path) = stderr {
                command.stderr(std::fs::File::create(path).unwrap());
            }
            let bridge = command.spawn().unwrap();
            Rig { bridge, map, console, silent, stop, seen, motion, threads: vec![daq, panel], record }
        }

        pub(crate) fn set(&self, role: &'static str, value: f64) {
            self.console.lock().unwrap().insert(role, value);
        }

        /// The engineering value of a quantity in the last frame the panel saw.
        pub(crate) fn read(&self, quantity: &str) -> Option<f64> {
            let map = &self.map;
            let signal = map
                .signals
                .iter()
                .find(|s| s.channel.is_some_and(|c| map.role_of(c).spec().name == quantity))?;
            let frame = *self.seen.lock().unwrap().get(&map.messages[signal.message].id)?;
            Some(map.engineering_value(signal.channel?, signal.codec.decode(frame.padded())))
        }

        pub(crate) fn raw(&self, quantity: &str) -> u64 {
            let map = &self.map;
            let signal = map
                .signals
                .iter()
                .find(|s| s.channel.is_some_and(|c| map.role_of(c).spec().name == quantity))
                .unwrap();
            let frame = self.seen.lock().unwrap()[&map.messages[signal.message].id];
            signal.codec.layout.extract(frame.padded())
        }

        /// The rudder dial's counts for a helm at `degrees`: the DAQ's counts for it,
        /// calibrated back, on the dial's ±90° over 16 bits.
        pub(crate) fn rudder_dial_counts(&self, degrees: f64) -> u64 {
            let analog = self.map.analogs.iter().position(|a| a.role.spec().name == "helm.rudder").unwrap();
            let channel = hilbridge::profile::Channel::Analog(analog);
            let daq_counts = self.map.physical_value(channel, degrees).round();
            let calibrated = self.map.engineering_value(channel, daq_counts);
            ((calibrated + 90.0) / 180.0 * 65535.0).round() as u64
        }

        pub(crate) fn wait_for(&self, what: &str, timeout: Duration, ok: impl Fn(&Rig) -> bool) {
            let deadline = Instant::now() + timeout;
            while Instant::now() < deadline {
                if ok(self) {
                    return;
                }
                thread::sleep(Duration::from_millis(20));
            }
            let ids: Vec<String> = self.seen.lock().unwrap().keys().map(|id| id.to_string()).collect();
            panic!(
                "timed out waiting for {what}; the panel has seen ids {} (lamp.armed reads {:?})",
                ids.join(" "),
                self.read("lamp.armed")
            );
        }

        /// As [`Rig::wait_for`] on the SUB 300 console, switching it off and on again (the
        /// console's re-arm) whenever the bridge reports a stale input: under qemu's emulated
        /// CPUs this test's own DAQ thread can miss the joystick's 100 ms timeout, and the
        /// bridge rightly faults. Each re-arm is printed; the test goes on from the start.
        fn wait_rearming(&self, what: &str, timeout: Duration, ok: impl Fn(&Rig) -> bool) {
            let deadline = Instant::now() + timeout;
            while Instant::now() < deadline {
                if ok(self) {
                    return;
                }
                if self.read("status.error_code") == Some(10.0) {
                    eprintln!(
                        "stale input while waiting for {what} (a starved DAQ thread): switching off and on"
                    );
                    self.set("mode.on", 0.0);
                    thread::sleep(Duration::from_millis(300));
                    self.set("mode.on", 1.0);
                    thread::sleep(Duration::from_millis(300));
                }
                thread::sleep(Duration::from_millis(20));
            }
            self.wait_for(what, Duration::ZERO, ok);
        }

        /// An interface went down (or was restarted): the bridge shows fault 14, holds it once
        /// `bring_back` has the interface up again, and START re-arms it.
        pub(crate) fn recovers_from_the_interface_fault_by_start(&self, bring_back: impl FnOnce()) {
            self.wait_for("the interface-down fault", Duration::from_secs(10), |r| {
                r.read("status.error_code") == Some(14.0)
            });
            bring_back();
            thread::sleep(Duration::from_millis(500));
            assert_eq!(self.read("lamp.fault"), Some(1.0), "still faulted once the interface is back");
            self.press("console.start");
            self.wait_for("re-armed after the interface came back", Duration::from_secs(10), |r| {
                r.read("lamp.armed") == Some(1.0) && r.read("status.error_code") == Some(0.0)
            });
        }

        pub(crate) fn press(&self, role: &'static str) {
            self.set(role, 1.0);
            thread::sleep(Duration::from_millis(200));
            self.set(role, 0.0);
            thread::sleep(Duration::from_millis(200));
        }

        pub(crate) fn terminate(
            mut self,
        ) -> (std::process::ExitStatus, Duration, Option<std::path::PathBuf>) {
            let started = Instant::now();
            // SAFETY: kill(2) with the pid of a child we spawned and still own.
            unsafe { libc::kill(self.bridge.id() as i32, libc::SIGTERM) };
            let status = self.bridge.wait().unwrap();
            let took = started.elapsed();
            thread::sleep(Duration::from_millis(100));
            self.stop.store(true, Ordering::Relaxed);
            for t in self.threads.drain(..) {
                t.join().unwrap();
            }
            (status, took, self.record.take())
        }
    }

    #[test]
    fn the_bridge_scales_dials_changes_modes_faults_recovers_and_parks_on_sigterm() {
        // Order: arm, bit-exact rudder dial, freeze and back, a cangen flood, a silent DAQ
        // (stale fault, park, START recovers), vcan0 down and up (fault 14, START recovers),
        // SIGTERM.
        let rig = Rig::start(false);
        rig.set("helm.rudder", 20.0);
        rig.set("throttle.main", 0.6);
        rig.wait_for("the bridge to arm", Duration::from_secs(30), |r| {
            r.read("lamp.armed") == Some(1.0) && r.read("instrument.rudder_angle").is_some_and(|v| v > 19.0)
        });
        let expected = rig.rudder_dial_counts(20.0);
        rig.wait_for("the rudder dial to settle", Duration::from_secs(10), |r| {
            r.raw("instrument.rudder_angle") == expected
        });
        assert_eq!(rig.read("lamp.ready_simulate"), Some(1.0));

        rig.press("console.freeze");
        rig.wait_for("freeze in the status frame", Duration::from_secs(10), |r| {
            r.read("status.mode") == Some(1.0)
        });
        rig.press("console.freeze");
        rig.wait_for("normal again", Duration::from_secs(10), |r| r.read("status.mode") == Some(0.0));

        run_cangen_flood_and_check_the_cycle_holds(&rig);

        let parking_from = rig.motion.lock().unwrap().len();
        rig.set("throttle.main", -1.0);
        thread::sleep(Duration::from_millis(1500));
        rig.silent.store(true, Ordering::Relaxed);
        rig.wait_for("the stale-input fault", Duration::from_secs(10), |r| {
            r.read("status.error_code") == Some(10.0)
        });
        assert_eq!((rig.read("lamp.fault"), rig.read("lamp.ready_simulate")), (Some(1.0), Some(0.0)));
        rig.wait_for("the motion base to park", Duration::from_secs(10), |r| {
            ["motion.surge", "motion.sway", "motion.heave", "motion.roll", "motion.pitch", "motion.yaw"]
                .iter()
                .all(|a| r.read(a) == Some(0.0))
        });
        check_every_motion_frame_within_the_axis_limits(&rig, parking_from);
        rig.silent.store(false, Ordering::Relaxed);
        thread::sleep(Duration::from_millis(500));
        assert_eq!(rig.read("lamp.fault"), Some(1.0), "the frames alone do not recover it");
        rig.press("console.start");
        rig.wait_for("re-armed by START", Duration::from_secs(10), |r| {
            r.read("lamp.armed") == Some(1.0) && r.read("lamp.fault") == Some(0.0)
        });

        super::run("ip", &["link", "set", "vcan0", "down"]);
        rig.recovers_from_the_interface_fault_by_start(|| super::run("ip", &["link", "set", "vcan0", "up"]));

        let (status, took, _) = rig.terminate();
        assert!(status.success(), "exit status {status}");
        assert!(took < Duration::from_secs(2), "exited in {took:?}");
    }

    /// The UTNRS cab's DAQ and panel across two SJA1000 controllers: armed, the rudder dial
    /// bit-exact, then can1 restarted under it with `bus up` (down, bit timing, up): the bridge
    /// faults naming the interface (code 14), holds the fault once it is back, and START re-arms.
    #[test]
    fn the_bridge_runs_through_two_sja1000_controllers_and_recovers_when_one_is_restarted() {
        if !super::sja1000::controllers_present() {
            return;
        }
        super::sja1000::both_up();
        let rig = Rig::launch(&UTNRS_CAB_ON_SJA1000, false);
        rig.set("helm.rudder", 20.0);
        rig.wait_for("the bridge to arm through the controllers", Duration::from_secs(30), |r| {
            r.read("lamp.armed") == Some(1.0) && r.read("instrument.rudder_angle").is_some_and(|v| v > 19.0)
        });
        let restart = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
            .args(["bus", "up", "can1", "--bitrate", "500000", "--restart-ms", "100", "--txqueuelen", "1000"])
            .output()
            .unwrap();
        assert!(restart.status.success(), "{}", String::from_utf8_lossy(&restart.stderr));
        rig.recovers_from_the_interface_fault_by_start(|| {});
        let (status, took, _) = rig.terminate();
        assert!(status.success(), "exit status {status}");
        assert!(took < Duration::from_secs(2), "exited in {took:?}");
    }

    /// The SUB 300 console: DAQ on vcan0, displays on vcan1; switched off at the start.
    const SUB300_CONSOLE: Setup = Setup {
        profile: "hw-profiles/sub300-console.toml",
        vehicle: "sub300",
        buses: &["console=socketcan:vcan0", "displays=socketcan:vcan1"],
        arm: false,
        console: &[("mode.on", 0.0), ("heading.auto", 1.0), ("depth.auto", 1.0)],
        daq: "vcan0",
        listen: ["vcan1", "vcan2"],
    };

    #[test]
    fn the_sub300_console_arms_turns_on_the_heading_hold_freezes_in_hold_and_disarms_off() {
        // Order: switched off (displays neutral), ON in RUN arms (the 50 m initial depth ramps
        // in), a 090 setpoint turns the vehicle, HOLD freezes every display frame (candump sees
        // byte-identical frames), OFF ramps the displays out, SIGTERM.
        let rig = Rig::launch(&SUB300_CONSOLE, false);
        rig.wait_for("the displays, neutral while switched off", Duration::from_secs(30), |r| {
            r.read("rov.depth") == Some(0.0) && r.read("status.mode") == Some(2.0)
        });
        rig.set("mode.run", 1.0);
        rig.set("mode.on", 1.0);
        rig.wait_rearming("ON to arm the displays", Duration::from_secs(30), |r| {
            r.read("rov.depth").is_some_and(|depth| (depth - 50.0).abs() < 0.3)
        });
        rig.set("heading.setpoint", 90.0);
        rig.wait_rearming("the heading hold to turn to 090", Duration::from_secs(60), |r| {
            r.read("rov.heading_setpoint").is_some_and(|h| (h - 90.0).abs() < 0.15)
                && r.read("rov.heading").is_some_and(|h| (h - 90.0).abs() < 1.0)
        });
        rig.set("joystick.x", 0.5);
        thread::sleep(Duration::from_secs(2));
        assert!(rig.read("rov.thruster_rpm_1").is_some_and(|rpm| rpm > 100.0), "ahead on the joystick");
        rig.set("mode.run", 0.0);
        rig.set("mode.hold", 1.0);
        thread::sleep(Duration::from_millis(500));
        let mut candump = super::Candump::start("vcan1");
        thread::sleep(Duration::from_secs(1));
        let frames = candump.frames_until_marker();
        for id in [0x200u16, 0x201, 0x202] {
            let sent: Vec<&Frame> = frames.iter().filter(|f| f.id() == CanId::Standard(id)).collect();
            assert!(sent.len() >= 10, "{id:03X}: {} frames in a second at 20 Hz", sent.len());
            assert!(sent.windows(2).all(|w| w[0] == w[1]), "{id:03X} frozen in HOLD: {sent:?}");
        }
        rig.set("mode.on", 0.0);
        rig.wait_for("OFF to ramp the displays out", Duration::from_secs(30), |r| {
            r.read("rov.depth") == Some(0.0) && r.read("rov.thruster_rpm_1") == Some(0.0)
        });
        let (status, took, _) = rig.terminate();
        assert!(status.success(), "exit status {status}");
        assert!(took < Duration::from_secs(2), "exited in {took:?}");
    }

    /// From the throttle reversal through the stale fault to neutral, frame by frame: every pose
    /// axis the motion base was sent moved within its velocity and acceleration limits (one
    /// frame per cycle, 10 ms, with the rounding of the counts) and ended at neutral.
    fn check_every_motion_frame_within_the_axis_limits(rig: &Rig, from: usize) {
        check_motion_frames(&rig.map, &rig.motion.lock().unwrap()[from..], true);
    }

    /// Every motion frame from the `from`th on, axis by axis, within the position range and the
    /// velocity and acceleration limits (and at neutral at the end when `parked`).
    pub(crate) fn check_motion_frames(map: &ChannelMap, frames: &[Frame], parked: bool) {
        let dt = 0.01;
        for (index, spec) in map.axes.iter().enumerate().filter(|(_, a)| a.pose_axis().is_some()) {
            let signal = &map.signals[spec.signal];
            let id = map.messages[signal.message].id;
            let channel = hilbridge::profile::Channel::Axis(index);
            let values: Vec<f64> = frames
                .iter()
                .filter(|f| f.id() == id)
                .map(|f| map.engineering_value(channel, signal.codec.decode(f.padded())))
                .collect();
            let limits = spec.axis_limits();
            let resolution = map.engineering_value(channel, 1.0) - map.engineering_value(channel, 0.0);
            let name = spec.quantity.spec().name;
            assert!(values.len() > 50, "{name}: {} frames from the reversal to neutral", values.len());
            for (i, w) in values.windows(3).enumerate() {
                let inside = limits.low - resolution.abs()..=limits.high + resolution.abs();
                assert!(inside.contains(&w[2]), "{name} frame {i}: {} outside {inside:?}", w[2]);
                let (step, bend) = ((w[2] - w[1]).abs(), (w[2] - 2.0 * w[1] + w[0]).abs());
                assert!(step <= limits.velocity * dt + resolution.abs(), "{name} frame {i}: {w:?}");
                assert!(
                    bend <= limits.acceleration * dt * dt + 2.0 * resolution.abs(),
                    "{name} frame {i}: {w:?}"
                );
            }
            if parked {
                assert_eq!(values.last().copied(), Some(spec.neutral), "{name} parked at neutral");
            }
        }
    }

    #[test]
    fn the_recording_replays_bit_for_bit_and_canplayer_replays_its_frames() {
        let rig = Rig::start(true);
        rig.wait_for("the bridge to arm", Duration::from_secs(30), |r| r.read("lamp.armed") == Some(1.0));
        rig.set("helm.rudder", -15.0);
        rig.set("throttle.main", 0.5);
        thread::sleep(Duration::from_secs(2));
        rig.press("console.freeze");
        thread::sleep(Duration::from_secs(1));
        let (status, _, record) = rig.terminate();
        assert!(status.success(), "exit status {status}");
        let dir = record.expect("recording");
        let replay = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
            .arg("replay")
            .arg(&dir)
            .current_dir(repo_path(""))
            .output()
            .unwrap();
        let report = String::from_utf8_lossy(&replay.stdout);
        assert!(replay.status.success(), "replay: {report}{}", String::from_utf8_lossy(&replay.stderr));
        assert!(report.contains("every cycle row identical to the recording"), "{report}");
        replay_the_recording_with_canplayer(&dir.join("bus.log"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The recording is candump `-l` format: it parses line by line, holds the DAQ's and the
    /// bridge's frames, and can-utils' canplayer replays its panel frames onto another bus.
    fn replay_the_recording_with_canplayer(record: &std::path::Path) {
        let text = std::fs::read_to_string(record).unwrap();
        let records: Vec<_> =
            text.lines().map(|l| hilbridge::candump::parse_line(l).unwrap().unwrap()).collect();
        let count = |iface: &str, id: u16| {
            records.iter().filter(|r| r.iface == Some(iface) && r.frame.id() == CanId::Standard(id)).count()
        };
        assert!(count("vcan0", 0x110) > 100, "DAQ frames recorded");
        assert!(count("vcan1", 0x200) > 20 && count("vcan2", 0x300) > 100, "dial and motion frames recorded");
        let panel_frames = records.iter().filter(|r| r.iface == Some("vcan1")).count();
        let mut listener = SocketCanTransport::open(
            "vcan3",
            &SocketCanOptions { receive_buffer_bytes: Some(8 << 20), ..Default::default() },
        )
        .unwrap();
        let status =
            Command::new("canplayer").args(["-t", "-I"]).arg(record).arg("vcan3=vcan1").status().unwrap();
        assert!(status.success(), "canplayer {status}");
        let mut replayed = 0;
        while let Some(frame) = super::recv_within(&mut listener, Duration::from_millis(500)) {
            assert!(frame.id().raw() >= 0x200 && frame.id().raw() < 0x300, "only panel frames: {frame}");
            replayed += 1;
        }
        assert_eq!(replayed, panel_frames, "canplayer replayed every recorded panel frame");
    }

    fn run_cangen_flood_and_check_the_cycle_holds(rig: &Rig) {
        let before = rig.read("status.cycle_counter").unwrap();
        let started = Instant::now();
        let status = Command::new("cangen")
            .args(["vcan0", "-g", "0.2", "-p", "5", "-n", "10000", "-I", "7F0", "-L", "8"])
            .status()
            .unwrap();
        assert!(status.success());
        thread::sleep(Duration::from_millis(300));
        let cycles = rig.read("status.cycle_counter").unwrap() - before;
        let expected = started.elapsed().as_secs_f64() * 100.0;
        // 10,000 unrelated frames at 5,000 frames/s, 60 % of a 1 Mbit/s bus with 8-byte frames:
        // a physical flood. (At cangen's full speed, which vcan allows but no CAN bus does,
        // qemu's two emulated vCPUs once starved the DAQ thread into a stale-input fault.)
        // Under emulation this checks that the cycle keeps running and stays armed, not its
        // timing; the host test on the virtual bus floods without limit and loses no cycle.
        assert!(cycles > 0.5 * expected, "{cycles} cycles in a flood, {expected} expected");
        assert_eq!(rig.read("lamp.armed"), Some(1.0), "still armed after the flood");
    }
}

/// Two real CAN controllers: qemu's emulated Kvaser PCI cards (SJA1000) as can0 and can1 on one
/// emulated bus, driven by the kernel's sja1000 and kvaser_pci drivers (`scripts/vcan-vm`).
/// `bus up`, `bus status`, `bus send` and `bus dump` against them, with `ip` and candump as the
/// independent judges. Skipped (loudly) outside the VM when the host has no such controllers.
mod sja1000 {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Output, Stdio};
    use std::sync::mpsc;
    use std::thread;
    use std::time::Duration;

    use serde_json::Value;

    use crate::repo_path;

    /// Whether can0 and can1 exist; in the VM they must.
    pub(super) fn controllers_present() -> bool {
        let present = std::path::Path::new("/sys/class/net/can0").exists()
            && std::path::Path::new("/sys/class/net/can1").exists();
        assert!(present || std::env::var_os("HILBRIDGE_IN_VM").is_none(), "the VM has no can0/can1");
        if !present {
            eprintln!("skipped: no SJA1000 controllers can0 and can1 (scripts/vcan-vm has them)");
        }
        present
    }

    fn hilbridge(args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_hilbridge")).args(args).current_dir(repo_path("")).output().unwrap()
    }

    fn ok(args: &[&str]) -> String {
        let out = hilbridge(args);
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(out.status.success(), "{args:?}: {text}{}", String::from_utf8_lossy(&out.stderr));
        text
    }

    /// Both controllers up at 500 kbit/s, restarting 100 ms after a bus-off, with room for a
    /// cycle's frames in the transmit queue (an SJA1000 has one transmit buffer).
    pub(super) fn both_up() {
        for iface in ["can0", "can1"] {
            up_at_500k(iface, "1000");
        }
    }

    /// `bus up IFACE` at 500 kbit/s, sample point 0.875, restart-ms 100, with `txqueuelen`;
    /// what it printed.
    fn up_at_500k(iface: &str, txqueuelen: &str) -> String {
        let rate = ["--bitrate", "500000", "--sample-point", "0.875", "--restart-ms", "100"];
        ok(&[&["bus", "up", iface][..], &rate, &["--txqueuelen", txqueuelen]].concat())
    }

    fn ip_json(iface: &str) -> Value {
        let out = Command::new("ip")
            .args(["-details", "-statistics", "-json", "link", "show", iface])
            .output()
            .unwrap();
        let all: Value = serde_json::from_slice(&out.stdout).unwrap();
        all[0].clone()
    }

    fn status_json(iface: &str) -> Value {
        serde_json::from_str(&ok(&["bus", "status", iface, "--json"])).unwrap()
    }

    #[test]
    fn bus_up_sets_the_bit_rate_and_bus_status_reports_what_the_kernel_reports() {
        if !controllers_present() {
            return;
        }
        let shown = up_at_500k("can0", "64");
        assert!(shown.contains("can0: can UP mtu 16 qlen 64"), "{shown}");
        assert!(shown.contains("can state ERROR-ACTIVE (berr-counter tx 0 rx 0) restart-ms 100"), "{shown}");
        assert!(shown.contains("bitrate 500000 sample-point 0.875"), "{shown}");
        assert!(shown.contains("controller sja1000 clock 8000000"), "{shown}");
        let ours = status_json("can0");
        let kernel = ip_json("can0");
        let data = &kernel["linkinfo"]["info_data"];
        let timing = &data["bittiming"];
        assert_eq!(ours["kind"], kernel["linkinfo"]["info_kind"]);
        assert_eq!(ours["txqueuelen"], kernel["txqlen"]);
        assert_eq!(ours["mtu"], kernel["mtu"]);
        assert_eq!(ours["state"], data["state"]);
        assert_eq!(ours["restart_ms"], data["restart_ms"]);
        assert_eq!(ours["clock_hz"], data["clock"]);
        assert_eq!(ours["controller"], data["bittiming_const"]["name"]);
        assert_eq!(ours["berr"], serde_json::json!([data["berr_counter"]["tx"], data["berr_counter"]["rx"]]));
        let sample_point: f64 = timing["sample_point"].as_str().unwrap().parse().unwrap();
        assert_eq!(ours["bit_timing"]["sample_point"].as_f64(), Some(sample_point));
        for (mine, theirs) in [
            ("bitrate", "bitrate"),
            ("tq_ns", "tq"),
            ("prop_seg", "prop_seg"),
            ("phase_seg1", "phase_seg1"),
            ("phase_seg2", "phase_seg2"),
            ("sjw", "sjw"),
            ("brp", "brp"),
        ] {
            assert_eq!(ours["bit_timing"][mine], timing[theirs], "{mine}");
        }
        let xstats = &kernel["linkinfo"]["info_xstats"];
        for field in
            ["restarts", "bus_error", "arbitration_lost", "error_warning", "error_passive", "bus_off"]
        {
            assert_eq!(ours["controller_stats"][field], xstats[field], "{field}");
        }
        for (direction, stats) in [("rx", &kernel["stats64"]["rx"]), ("tx", &kernel["stats64"]["tx"])] {
            for field in ["packets", "bytes", "errors", "dropped"] {
                assert_eq!(
                    ours["traffic"][format!("{direction}_{field}")],
                    stats[field],
                    "{direction} {field}"
                );
            }
        }
        ok(&["bus", "up", "can1", "--bitrate", "500000"]);
    }

    /// `bus dump IFACE` in the background, its lines read by a thread.
    fn dump(iface: &str) -> (std::process::Child, mpsc::Receiver<String>) {
        let mut child = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
            .args(["bus", "dump", iface, "--idle-timeout-ms", "20000"])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = mpsc::channel();
        thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        (child, lines)
    }

    fn counter(iface: &str, field: &str) -> u64 {
        status_json(iface)["traffic"][field].as_u64().unwrap()
    }

    #[test]
    fn frames_cross_from_can0_to_can1_through_bus_send_and_bus_dump_as_candump_sees_them() {
        if !controllers_present() {
            return;
        }
        both_up();
        let (mut child, lines) = dump("can1");
        let mut candump = super::Candump::start("can1");
        let synced = (0..100).any(|_| {
            ok(&["bus", "send", "can0", "7FD#A5"]);
            lines.recv_timeout(Duration::from_millis(200)).is_ok_and(|l| l.ends_with("7FD#A5"))
        });
        assert!(synced, "bus dump on can1 never saw a frame sent on can0");
        while lines.recv_timeout(Duration::from_millis(100)).is_ok() {}
        let (sent_before, received_before) = (counter("can0", "tx_packets"), counter("can1", "rx_packets"));
        let frames = ["123#DEADBEEF", "1ABCDEF0#00FF", "7FF#0102030405060708", "000#", "456#R"];
        let mut args = vec!["bus", "send", "can0"];
        args.extend(frames);
        ok(&args);
        let got: Vec<String> =
            (0..frames.len()).map(|_| lines.recv_timeout(Duration::from_secs(10)).unwrap()).collect();
        for (line, frame) in got.iter().zip(frames) {
            assert!(line.ends_with(&format!(" can1 {frame}")), "{line} for {frame}");
        }
        let seen: Vec<String> = candump.frames_until_marker().iter().map(|f| f.to_string()).collect();
        assert_eq!(seen.iter().filter(|f| !f.starts_with("7FD#")).cloned().collect::<Vec<_>>(), frames);
        assert_eq!(counter("can0", "tx_packets") - sent_before, frames.len() as u64);
        assert!(counter("can1", "rx_packets") - received_before >= frames.len() as u64);
        let _ = child.kill();
        let _ = child.wait();
    }

    /// What qemu's CAN bus does not model: an acknowledgement and bit timing. A controller
    /// alone on the bus (its peer down) sends as if heard: no bus error, no error counter, no
    /// state change, where on a real bus the same frames would take it to error-passive; and a
    /// peer at another bit rate hears it. Asserted so that a qemu that starts modelling either is
    /// noticed (and the README's list updated).
    #[test]
    fn the_emulated_bus_models_no_acknowledgement_and_no_bit_timing_which_a_real_bus_does() {
        if !controllers_present() {
            return;
        }
        both_up();
        ok(&["bus", "down", "can1"]);
        let before = status_json("can0");
        for _ in 0..4 {
            ok(&["bus", "send", "can0", "321#11", "321#22", "321#33", "321#44", "321#55"]);
        }
        thread::sleep(Duration::from_millis(300));
        let after = status_json("can0");
        assert_eq!(after["state"], "ERROR-ACTIVE");
        assert_eq!(after["berr"], serde_json::json!([0, 0]));
        let sent = after["traffic"]["tx_packets"].as_u64().unwrap()
            - before["traffic"]["tx_packets"].as_u64().unwrap();
        assert_eq!(sent, 20);
        assert_eq!(after["controller_stats"]["bus_error"], before["controller_stats"]["bus_error"]);
        assert_eq!(after["traffic"]["tx_errors"], 0);
        let down = status_json("can1");
        assert_eq!((down["up"].as_bool(), down["state"].as_str()), (Some(false), Some("STOPPED")));
        ok(&["bus", "up", "can1", "--bitrate", "250000"]);
        let (mut child, lines) = dump("can1");
        let heard = (0..100).any(|_| {
            ok(&["bus", "send", "can0", "7FC#C3"]);
            lines.recv_timeout(Duration::from_millis(200)).is_ok_and(|l| l.ends_with("7FC#C3"))
        });
        assert!(heard, "can1 at 250 kbit/s hears can0 at 500 kbit/s on qemu's bus (no bit timing)");
        let _ = child.kill();
        let _ = child.wait();
        both_up();
    }

    #[test]
    fn bus_up_refuses_what_the_interface_cannot_do_by_name() {
        if !controllers_present() {
            return;
        }
        for (args, expected) in [
            (
                vec!["bus", "up", "vcan3", "--bitrate", "500000"],
                "vcan3 is a virtual CAN interface (vcan): it has no bit rate or controller",
            ),
            (vec!["bus", "up", "can0"], "can0 is a CAN controller: it needs --bitrate"),
            (
                vec!["bus", "up", "can0", "--bitrate", "500000", "--fd", "--dbitrate", "2000000"],
                "can0 refused CAN FD on: the controller is a classic CAN controller, without CAN FD",
            ),
            (
                vec!["bus", "up", "can0", "--bitrate", "2000000"],
                "--bitrate 2000000 is outside 1..=1000000 bit/s",
            ),
            (
                vec!["bus", "up", "can0", "--bitrate", "500000", "--sample-point", "1.5"],
                "--sample-point 1.5 is not a fraction of the bit",
            ),
            (vec!["bus", "status", "can9"], "no interface 'can9'"),
            (vec!["bus", "status", "lo"], "lo is not a CAN interface (link kind none)"),
        ] {
            let out = hilbridge(&args);
            let text = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{args:?}");
            assert!(text.contains(expected), "{args:?}: {text}");
        }
        let out = hilbridge(&["bus", "up", "can0", "--bitrate", "123457"]);
        assert!(out.status.success());
        let warning = String::from_utf8_lossy(&out.stderr);
        assert!(
            warning.contains(
                "warning: --bitrate 123457: the controller's clock gives 123076 bit/s, -0.31 % from it"
            ),
            "{warning}"
        );
        let copy = std::env::temp_dir().join(format!("hilbridge-nobody-{}", std::process::id()));
        std::fs::copy(env!("CARGO_BIN_EXE_hilbridge"), &copy).unwrap();
        let out = Command::new("setpriv")
            .args([
                "--reuid=nobody",
                "--regid=nogroup",
                "--clear-groups",
                "--inh-caps=-all",
                "--bounding-set=-all",
            ])
            .arg(&copy)
            .args(["bus", "up", "can0", "--bitrate", "500000"])
            .output()
            .unwrap();
        std::fs::remove_file(&copy).unwrap();
        let text = String::from_utf8_lossy(&out.stderr);
        assert!(
            text.contains(
                "cannot configure can0: operation not permitted (hint: run as root or with CAP_NET_ADMIN"
            ),
            "{text}"
        );
        both_up();
    }
}

/// candump's filter syntax: each filter string through `candump -L IFACE,FILTER` and through
/// `hilbridge bus dump IFACE,FILTER`, the same frames sent, the same frames shown.
mod candump_filters {
    use super::*;

    /// A line reader started on a command, with the marker sync of [`Candump`].
    struct Reader {
        child: Child,
        lines: mpsc::Receiver<String>,
    }

    impl Reader {
        fn start(program: &str, args: &[&str]) -> Reader {
            let mut child = Command::new(program).args(args).stdout(Stdio::piped()).spawn().unwrap();
            let stdout = child.stdout.take().unwrap();
            let (tx, lines) = mpsc::channel();
            thread::spawn(move || {
                for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                    let _ = tx.send(line);
                }
            });
            Reader { child, lines }
        }

        /// The frame of the next line (its third field, as both print it), within 200 ms.
        fn next(&self) -> Option<String> {
            let line = self.lines.recv_timeout(Duration::from_millis(200)).ok()?;
            line.split_whitespace().nth(2).map(str::to_owned)
        }

        fn until_marker(&self) -> Vec<String> {
            let deadline = Instant::now() + Duration::from_secs(20);
            let mut frames = Vec::new();
            while Instant::now() < deadline {
                match self.next() {
                    Some(frame) if frame == MARKER => return frames,
                    Some(frame) => frames.push(frame),
                    None => {}
                }
            }
            panic!("no marker; so far {frames:?}");
        }
    }

    impl Drop for Reader {
        fn drop(&mut self) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }

    /// Sends markers until both readers show one, then drains them.
    fn sync(readers: &[&Reader]) {
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut seen = vec![false; readers.len()];
        while !seen.iter().all(|s| *s) {
            assert!(Instant::now() < deadline, "the readers never both showed the marker");
            run("cansend", &["vcan0", MARKER]);
            for (reader, seen) in readers.iter().zip(&mut seen) {
                while let Some(frame) = reader.next() {
                    *seen |= frame == MARKER;
                }
            }
        }
    }

    /// Every filter accepts the marker, a standard data frame 0x7FE, so both readers can be
    /// synchronised on it.
    const FILTERS: &[&str] = &[
        "123:7FF,7FE:7FF",
        "123~7FF",
        "100:700,7FE:7FF",
        "400:400,7F0~7FF,j",
        "00000123:9FFFFFFF,7FE:7FF",
        "123:C00007FF,7FE:7FF",
        "#FFFFFFFF",
        "#40",
        "7FE:7FF,#4",
    ];

    const FRAMES: &[&str] = &[
        "123#11",
        "124#22",
        "456#33",
        "7F0#44",
        "00000123#55",
        "10000456#66",
        "123#R",
        "20000004#0002000000000000",
        "20000040#0000000000000000",
    ];

    #[test]
    fn every_filter_shows_what_candump_shows() {
        let mut shown_somewhere = 0;
        for filter in FILTERS.iter().chain(std::iter::once(&"")) {
            let target = if filter.is_empty() { "vcan0".to_owned() } else { format!("vcan0,{filter}") };
            let candump = Reader::start("candump", &["-L", &target]);
            let ours = Reader::start(env!("CARGO_BIN_EXE_hilbridge"), &["bus", "dump", &target]);
            sync(&[&candump, &ours]);
            for frame in FRAMES {
                run("cansend", &["vcan0", frame]);
            }
            run("cansend", &["vcan0", MARKER]);
            let (theirs, mine) = (candump.until_marker(), ours.until_marker());
            assert_eq!(mine, theirs, "filter '{filter}'");
            shown_somewhere += theirs.len();
        }
        assert!(shown_somewhere > 20, "the filters let frames through: {shown_somewhere}");
    }
}

/// Commissioning on real kernel CAN: calibrate against a DAQ and the panel test against a panel
/// played on vcan (the same sessions as the host tier's over udp), the motion base's feedback
/// through a running bridge, and a vendor's drive imported from its EDS and brought up against
/// python-canopen's node.
mod commissioning_on_vcan {
    use std::time::Duration;

    use super::end_to_end::{Rig, Setup};
    use crate::commissioning;

    #[test]
    fn calibrate_against_a_daq_played_on_vcan() {
        commissioning::calibrate_session("socketcan:vcan0", 10);
    }

    #[test]
    fn the_panel_test_against_a_panel_on_vcan() {
        commissioning::panel_test_session("socketcan:vcan1", "socketcan:vcan2");
        commissioning::panel_test_stopped_by_sigterm("socketcan:vcan1");
        commissioning::panel_test_motion("socketcan:vcan2");
    }

    /// `utnrs-motion-base.toml` with its timeouts ten times longer (the VM starves the test's
    /// own DAQ thread now and then), written where a Setup can name it.
    fn relaxed_motion_base() -> &'static str {
        let text = std::fs::read_to_string(crate::repo_path("hw-profiles/utnrs-motion-base.toml")).unwrap();
        let text = text
            .replace("timeout_ms = 100\n", "timeout_ms = 1000\n")
            .replace("timeout_ms = 50\n", "timeout_ms = 500\n");
        let path = std::env::temp_dir().join(format!("hilbridge-motion-base-{}.toml", std::process::id()));
        std::fs::write(&path, text).unwrap();
        Box::leak(path.display().to_string().into_boxed_str())
    }

    #[test]
    fn the_bridge_waits_for_the_motion_base_and_faults_on_its_fault_and_its_following_error() {
        let setup = Setup {
            profile: relaxed_motion_base(),
            vehicle: "hw-profiles/vehicles/utnrs.toml",
            // The played DAQ sends every from_rig message on one interface: the motion
            // computer's state and pose too, so the motion bus shares the cab's.
            buses: &["cab=socketcan:vcan0", "panel=socketcan:vcan1", "motion=socketcan:vcan0"],
            arm: true,
            console: &[("motion.ready", 0.0)],
            daq: "vcan0",
            listen: ["vcan1", "vcan0"],
        };
        let rig = Rig::launch_with(&setup, None, None);
        let long = Duration::from_secs(20);
        rig.wait_for("START waiting (error code 13)", long, |r| r.read("status.error_code") == Some(13.0));
        std::thread::sleep(Duration::from_secs(1));
        assert_eq!(rig.read("lamp.armed"), Some(0.0), "not armed while the motion base is not ready");
        rig.set("motion.ready", 1.0);
        rig.wait_for("armed once ready", long, |r| r.read("lamp.armed") == Some(1.0));
        rig.set("motion.fault", 1.0);
        rig.wait_for("the motion base's fault (code 19)", long, |r| {
            r.read("status.error_code") == Some(19.0)
        });
        rig.set("motion.fault", 0.0);
        rig.press("console.start");
        rig.wait_for("re-armed by START", long, |r| r.read("lamp.armed") == Some(1.0));
        rig.set("motion.actual_heave", 0.1);
        rig.wait_for("the following error (code 19)", long, |r| r.read("status.error_code") == Some(19.0));
        let (status, _, _) = rig.terminate();
        assert!(status.success(), "{status:?}");
    }

    #[test]
    fn a_vendor_drive_imported_from_its_eds_is_brought_up_against_python_canopen() {
        let import =
            std::process::Command::new("python3").args(["-c", "import canopen, can"]).status().unwrap();
        assert!(
            import.success(),
            "python-canopen and python-can are installed (scripts/test-python-can installs them)"
        );
        let out = std::process::Command::new("python3")
            .args([
                "scripts/python-canopen-vendor-drive.py",
                env!("CARGO_BIN_EXE_hilbridge"),
                "--socketcan",
                "vcan3",
                "--patience",
                "5",
            ])
            .current_dir(crate::repo_path(""))
            .output()
            .unwrap();
        let said = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{said}{}", String::from_utf8_lossy(&out.stderr));
        assert_eq!(said.matches("test result: ok.").count(), 2, "{said}");
    }
}

/// `hilbridge emulate` opposite `hilbridge run` in another process on the kernel's CAN
/// (`vcan-tests/emulate.rs`'s sessions, on vcan0..vcan2 instead of udp), the profiles' timeouts
/// ten times longer: the VM's emulated CPUs starve a process now and then.
mod emulate_on_vcan {
    use crate::emulate::{Session, canopen_session, motion_base_session, sub300_session};

    const BUSES: [&str; 3] = ["cab=socketcan:vcan0", "panel=socketcan:vcan1", "motion=socketcan:vcan2"];
    /// The cycle at 25 Hz, and overruns never a fault: the VM's emulated CPUs run the bridge,
    /// its recorder and the emulation ten times slower than a rig's host.
    const SLOW_CYCLE: &[&str] = &["--rate-hz", "25", "--overrun-fault-streak", "100000"];

    /// `profile` with every timeout ten times longer, written where both processes read it.
    fn relaxed(profile: &str) -> &'static str {
        let text = std::fs::read_to_string(crate::repo_path(&format!("hw-profiles/{profile}.toml"))).unwrap();
        let mut relaxed = String::new();
        let folder = crate::repo_path("hw-profiles");
        for line in text.lines() {
            match line.split_once("timeout_ms = ") {
                Some((key, value)) if value.trim().parse::<u32>().is_ok() => {
                    relaxed += &format!("{key}timeout_ms = {}\n", value.trim().parse::<u32>().unwrap() * 10);
                }
                // A scene model's path is relative to the profile's folder, which the copy leaves.
                _ if line.starts_with("file = \"") => {
                    let file = line.trim_start_matches("file = \"").split('"').next().unwrap_or("");
                    relaxed += &format!("file = \"{}\"\n", folder.join(file).display());
                }
                _ => relaxed += &format!("{line}\n"),
            }
        }
        let path =
            std::env::temp_dir().join(format!("hilbridge-{profile}-relaxed-{}.toml", std::process::id()));
        std::fs::write(&path, relaxed).unwrap();
        Box::leak(path.display().to_string().into_boxed_str())
    }

    #[test]
    fn the_motion_base_rig_against_its_emulation_on_vcan() {
        let buses = BUSES.iter().map(|b| b.to_string()).collect();
        let session =
            Session { profile: relaxed("utnrs-motion-base"), buses, patience: 4, run_options: SLOW_CYCLE };
        motion_base_session(&session);
    }

    #[test]
    fn the_sub300_console_against_its_emulation_on_vcan() {
        let buses = ["console=socketcan:vcan0", "displays=socketcan:vcan1"].map(String::from).to_vec();
        let session =
            Session { profile: relaxed("sub300-console"), buses, patience: 4, run_options: SLOW_CYCLE };
        sub300_session(&session);
    }

    #[test]
    fn the_canopen_rig_against_its_emulation_on_vcan() {
        let buses = BUSES.iter().map(|b| b.to_string()).collect();
        let session =
            Session { profile: relaxed("utnrs-canopen"), buses, patience: 4, run_options: SLOW_CYCLE };
        canopen_session(&session);
    }
}
