//! Commissioning a rig, end to end across processes: `hilbridge calibrate` and `hilbridge panel
//! test` run as a technician runs them (`--json`, answers on stdin), against a cab DAQ and a
//! panel played by this test on a real transport (udp on loopback here; vcan in the VM tier,
//! `vcan.rs`). The test answers each prompt by moving the played control, and waits on the
//! events and on the frames the DAQ has sent, never on time.

#[path = "support/cab_daq.rs"]
mod cab_daq;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

use cab_daq::CabDaq;
use hilbridge::profile::ChannelMap;
use hilbridge::transport::{AnyTransport, TransportSpec};
use serde_json::Value;

/// A directory of its own for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbridge-commission-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A udp bus on loopback of its own for one test.
pub fn udp_bus(offset: u16) -> String {
    format!("udp:239.74.163.2:{}", 46_000 + offset + (std::process::id() % 500) as u16 * 4)
}

fn open(spec: &str) -> AnyTransport {
    AnyTransport::open(&TransportSpec::parse(spec).unwrap()).unwrap()
}

/// A commissioning command run with `--json`: its events as they come, its stdin for answers.
pub struct Scripted {
    child: Child,
    stdin: ChildStdin,
    events: Receiver<Value>,
    pub seen: Vec<Value>,
}

impl Scripted {
    pub fn start<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Scripted {
        let mut child = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stdin = child.stdin.take().unwrap();
        let stdout = BufReader::new(child.stdout.take().unwrap());
        let (send, events) = channel();
        std::thread::spawn(move || {
            for line in stdout.lines() {
                let line = line.unwrap();
                let event = serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line}"));
                if send.send(event).is_err() {
                    break;
                }
            }
        });
        Scripted { child, stdin, events, seen: Vec::new() }
    }

    /// The next event of `kind`, the others on the way kept in `seen`.
    pub fn expect(&mut self, kind: &str) -> Value {
        loop {
            let event = self.events.recv_timeout(Duration::from_secs(30)).unwrap_or_else(|_| {
                let _ = self.child.kill();
                let out = self.child.wait_with_output_now();
                panic!("no {kind} event; seen {:#?}\nstderr: {out}", self.seen)
            });
            self.seen.push(event.clone());
            if event["event"] == kind {
                return event;
            }
            assert_ne!(event["event"], "stopped", "{:#?}", self.seen);
        }
    }

    /// The next prompt, which must be for `step` (of `role`, when given).
    pub fn prompt(&mut self, role: Option<&str>, step: &str) -> Value {
        let prompt = self.expect("prompt");
        assert_eq!(prompt["step"], step, "{prompt}");
        if let Some(role) = role {
            assert_eq!(prompt["role"], role, "{prompt}");
        }
        prompt
    }

    pub fn answer(&mut self, word: &str) {
        writeln!(self.stdin, "{word}").unwrap();
    }

    /// Waits for the command to end; its exit code and stderr.
    pub fn finish(mut self) -> (Option<i32>, String) {
        let status = self.child.wait().unwrap();
        let mut stderr = String::new();
        std::io::Read::read_to_string(&mut self.child.stderr.take().unwrap(), &mut stderr).unwrap();
        (status.code(), stderr)
    }
}

trait WaitNow {
    fn wait_with_output_now(&mut self) -> String;
}

impl WaitNow for Child {
    fn wait_with_output_now(&mut self) -> String {
        let _ = self.wait();
        let mut stderr = String::new();
        if let Some(mut pipe) = self.stderr.take() {
            let _ = std::io::Read::read_to_string(&mut pipe, &mut stderr);
        }
        stderr
    }
}

/// The cab DAQ of `utnrs-cab.toml` on `bus`, every control at rest: the levers at mid-scale,
/// the rudder's centre at 2101 counts, the buttons released (high where they pull to ground).
fn cab_daq(profile: &Path, bus: &str) -> CabDaq {
    let map = ChannelMap::load(profile).unwrap();
    let daq = CabDaq::start(map.clone(), open(bus), Duration::from_millis(10));
    for analog in &map.analogs {
        let signal = &map.signals[analog.signal];
        daq.set(&format!("{}.{}", map.messages[signal.message].name, signal.name), 2048.0);
    }
    daq.set("daq_analog_a.rudder", 2101.0);
    for discrete in map.discretes.iter().filter(|d| d.active_low) {
        let signal = &map.signals[discrete.signal];
        daq.set(&format!("{}.{}", map.messages[signal.message].name, signal.name), 1.0);
    }
    daq
}

/// Sets a control, waits for the DAQ to send it a few times, and goes on.
fn move_to(daq: &CabDaq, session: &mut Scripted, signal: &str, value: f64) {
    daq.set(signal, value);
    daq.settle(4);
    session.answer("next");
}

/// The rudder calibrated with two marks, a reversed bow-angle lever, a bouncing flood button:
/// a control moved instead is named and the step repeated, a silent bus stops a step, the diff
/// shows only the calibration lines, the file is written in place with the old one kept, and a
/// second run on the same hardware finds nothing to change. The cab's message timeouts (how long
/// a silence stops a step) are `timeout_scale` times the shipped ones: the VM's emulated CPUs
/// starve the played DAQ now and then.
pub fn calibrate_session(bus: &str, timeout_scale: u32) {
    let dir = scratch(&format!("calibrate-{}", bus.replace([':', '.'], "-")));
    let profile = dir.join("cab.toml");
    let shipped = std::fs::read_to_string(crate::repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let original = shipped.replace("timeout_ms = 100\n", &format!("timeout_ms = {}\n", 100 * timeout_scale));
    std::fs::write(&profile, &original).unwrap();
    let daq = cab_daq(&profile, bus);
    let path = profile.to_str().unwrap();
    let args = calibrate_args(path, bus, &["helm.rudder", "helm.bow_angle", "ballast.main_flood"]);
    let mut session = Scripted::start(&args);
    session.prompt(None, "quiet");
    daq.settle(3);
    session.answer("next");
    let noise = session.expect("noise");
    assert_eq!((noise["role"].as_str(), noise["peak_to_peak"].as_f64()), (Some("helm.rudder"), Some(2.0)));

    session.prompt(Some("helm.rudder"), "rest");
    move_to(&daq, &mut session, "daq_analog_a.rudder", 2101.0);
    assert_eq!(session.expect("captured")["reading"]["value"], 2101.0);
    session.prompt(Some("helm.rudder"), "high");
    move_to(&daq, &mut session, "daq_analog_b.stern_angle", 3900.0);
    let wrong = session.expect("problem");
    assert_eq!(wrong["instead"], "daq_analog_b.stern_angle", "{wrong}");
    assert!(
        wrong["text"].as_str().unwrap().contains("you moved daq_analog_b.stern_angle (helm.stern_angle)"),
        "{wrong}"
    );
    daq.set("daq_analog_b.stern_angle", 2048.0);
    session.prompt(Some("helm.rudder"), "high");
    daq.silence(true);
    let silent = session.expect("silent");
    assert!(
        silent["text"].as_str().unwrap().starts_with("bus cab went silent: no daq_analog_a (0x110)"),
        "{silent}"
    );
    daq.silence(false);
    session.expect("resumed");
    session.prompt(Some("helm.rudder"), "high");
    move_to(&daq, &mut session, "daq_analog_a.rudder", 3990.0);
    session.expect("captured");
    session.prompt(Some("helm.rudder"), "low");
    move_to(&daq, &mut session, "daq_analog_a.rudder", 150.0);
    session.expect("captured");
    session.prompt(Some("helm.rudder"), "point");
    move_to(&daq, &mut session, "daq_analog_a.rudder", 1100.0);
    session.prompt(Some("helm.rudder"), "point");
    move_to(&daq, &mut session, "daq_analog_a.rudder", 3000.0);
    let rudder = session.expect("result");
    assert_eq!(
        rudder["result"]["calibration"]["table"],
        serde_json::json!([[150.0, -90.0], [1100.0, -45.0], [2101.0, 0.0], [3000.0, 45.0], [3990.0, 90.0]])
    );
    daq.set("daq_analog_a.rudder", 2101.0);

    session.prompt(Some("helm.bow_angle"), "rest");
    move_to(&daq, &mut session, "daq_analog_b.bow_angle", 2000.0);
    session.prompt(Some("helm.bow_angle"), "high");
    move_to(&daq, &mut session, "daq_analog_b.bow_angle", 60.0);
    session.prompt(Some("helm.bow_angle"), "low");
    move_to(&daq, &mut session, "daq_analog_b.bow_angle", 4030.0);
    let bow = session.expect("result");
    assert_eq!(bow["result"]["invert"], true, "{bow}");
    assert_eq!(
        bow["result"]["calibration"]["table"],
        serde_json::json!([[60.0, -90.0], [2000.0, 0.0], [4030.0, 90.0]])
    );
    daq.set("daq_analog_b.bow_angle", 2000.0);

    session.prompt(Some("ballast.main_flood"), "press");
    let bounce = [(1.0, 1), (0.0, 1), (1.0, 1), (0.0, 1), (1.0, 30), (0.0, 1)];
    daq.sequence("daq_buttons.main_ballast_flood", &bounce);
    daq.settle(3);
    session.answer("next");
    let flood = session.expect("result");
    assert_eq!(
        (flood["result"]["active_low"].as_bool(), flood["result"]["bounces"].as_u64()),
        (Some(false), Some(4))
    );
    assert_eq!(flood["result"]["longest_bounce_ms"].as_f64().map(|ms| ms > 20.0), Some(true), "{flood}");

    let diff = session.expect("diff")["text"].as_str().unwrap().to_owned();
    let changed: Vec<&str> = diff
        .lines()
        .filter(|l| l.starts_with(['+', '-']) && !l.starts_with("+++") && !l.starts_with("---"))
        .collect();
    assert_eq!(changed.len(), 7, "{diff}");
    assert!(diff.contains("-table = [[205, -90.0], [1100, -45.0], [2048, 0.0], [2990, 45.0], [3890, 90.0]]\n+table = [[150, -90.0], [1100, -45.0], [2101, 0.0], [3000, 45.0], [3990, 90.0]]\n"), "{diff}");
    assert!(
        diff.contains(
            "-raw = [0, 4095]\n-eng = [-90.0, 90.0]\n+table = [[60, -90.0], [2000, 0.0], [4030, 90.0]]\n"
        ),
        "{diff}"
    );
    assert!(diff.contains("+debounce_ms = "), "{diff}");
    session.expect("confirm");
    session.answer("yes");
    let written = session.expect("written");
    assert_eq!(written["backup"], format!("{path}.bak"));
    let (code, stderr) = session.finish();
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(dir.join("cab.toml.bak")).unwrap(),
        original,
        "the old file kept whole"
    );
    let calibrated = std::fs::read_to_string(&profile).unwrap();
    assert!(calibrated.contains(
        "# The rudder potentiometer does not reach the rails and is not linear: a measured table."
    ));
    let map = ChannelMap::load(&profile).expect("the written profile passes map check");
    let bow = map.analogs.iter().find(|a| a.role.spec().name == "helm.bow_angle").unwrap();
    assert_eq!(bow.conditioning.apply(60.0), 90.0, "the reversed lever's high end reads +90°");
    assert!(bow.conditioning.invert && bow.conditioning.deadband == 1.0, "invert set, the deadband kept");

    let again = calibrate_rudder_again(&daq, path, bus);
    assert_eq!(again["event"], "unchanged", "two runs on the same hardware give the same profile: {again}");
    assert!(!dir.join("cab.toml.bak.1").exists());
    std::fs::remove_dir_all(dir).unwrap();
}

/// `hilbridge calibrate PROFILE` on the cab bus `bus` for a script, with short captures and the
/// rudder's two marks, and `extra` arguments (the roles).
fn calibrate_args(path: &str, bus: &str, extra: &[&str]) -> Vec<String> {
    let fixed = [
        "calibrate",
        path,
        "--bus",
        &format!("cab={bus}"),
        "--json",
        "--capture-s",
        "0.2",
        "--quiet-s",
        "0.3",
    ];
    let marks = ["--points", "helm.rudder=-45,45"];
    fixed.iter().chain(extra).chain(&marks).map(|a| (*a).to_owned()).collect()
}

/// The rudder calibrated once more on the same DAQ: its last event.
fn calibrate_rudder_again(daq: &CabDaq, path: &str, bus: &str) -> Value {
    let args = calibrate_args(path, bus, &["--write", "helm.rudder"]);
    let mut session = Scripted::start(&args);
    session.prompt(None, "quiet");
    session.answer("next");
    for (step, value) in
        [("rest", 2101.0), ("high", 3990.0), ("low", 150.0), ("point", 1100.0), ("point", 3000.0)]
    {
        session.prompt(Some("helm.rudder"), step);
        move_to(daq, &mut session, "daq_analog_a.rudder", value);
    }
    let last = session.expect("unchanged");
    let (code, stderr) = session.finish();
    assert_eq!(code, Some(0), "{stderr}");
    last
}

#[test]
fn calibrate_over_the_udp_bus() {
    calibrate_session(&udp_bus(0), 1);
}

#[test]
fn calibrate_refuses_bad_input_before_it_starts() {
    let dir = scratch("refusals");
    let run = |args: &[&str]| {
        let out =
            Command::new(env!("CARGO_BIN_EXE_hilbridge")).args(args).current_dir(&dir).output().unwrap();
        (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let bus = udp_bus(1);
    let cab = format!("cab={bus}");
    let (code, said) = run(&["calibrate", "utnrs-cab", "--bus", &cab]);
    assert_eq!(code, Some(2));
    assert!(
        said.contains(
            "is a shipped profile built into the binary, not a file to write (hint: -o my-rig.toml"
        ),
        "{said}"
    );
    std::fs::write(
        dir.join("cab.toml"),
        std::fs::read(crate::repo_path("hw-profiles/utnrs-cab.toml")).unwrap(),
    )
    .unwrap();
    let (code, said) = run(&["calibrate", "cab.toml", "--bus", &cab, "helm.ruder"]);
    assert_eq!(code, Some(2));
    assert!(said.contains("helm.ruder is not an input"), "{said}");
    assert!(said.contains("did you mean helm.rudder?"), "{said}");
    assert!(said.contains("the mapped inputs are throttle.main, "), "{said}");
    let (_, said) = run(&["calibrate", "cab.toml", "--bus", "panel=virtual:p", "helm.rudder"]);
    assert!(
        said.contains("helm.rudder is on bus cab (message daq_analog_a), which has no transport"),
        "{said}"
    );
    let (_, said) = run(&["calibrate", "cab.toml", "--bus", &cab, "--points", "helm.rudder=-95"]);
    assert!(said.contains("the marked value -95 is outside its range -90..90"), "{said}");
    std::fs::write(dir.join("broken.toml"), "[profile]\nname = 1\n").unwrap();
    let (code, said) = run(&["calibrate", "broken.toml", "--bus", &cab]);
    assert_eq!(code, Some(2));
    assert!(said.contains("broken.toml:2:8"), "a profile that does not parse is refused first: {said}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// Every frame heard on a transport, with when it arrived, until dropped.
pub struct Listener {
    frames: std::sync::Arc<std::sync::Mutex<Vec<(std::time::Instant, hilbridge::frame::Frame)>>>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// Drains asked for, and the last one answered: the reader found its port empty after it.
    drains: std::sync::Arc<[std::sync::atomic::AtomicU64; 2]>,
}

impl Listener {
    pub fn start(spec: &str) -> Listener {
        use hilbridge::transport::CanTransport;
        use std::sync::atomic::{AtomicU64, Ordering};
        let mut transport = open(spec);
        let frames = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let drains = std::sync::Arc::new([AtomicU64::new(0), AtomicU64::new(0)]);
        let (heard, stopping, drained) =
            (std::sync::Arc::clone(&frames), std::sync::Arc::clone(&stop), std::sync::Arc::clone(&drains));
        std::thread::spawn(move || {
            while !stopping.load(Ordering::Relaxed) {
                let asked = drained[0].load(Ordering::Acquire);
                match transport.try_recv() {
                    Ok(Some(received)) => {
                        heard.lock().unwrap().push((std::time::Instant::now(), received.frame))
                    }
                    _ => {
                        drained[1].store(asked, Ordering::Release);
                        std::thread::sleep(Duration::from_micros(200))
                    }
                }
            }
        });
        Listener { frames, stop, drains }
    }

    /// Every frame heard, up to all that reached the port before the call (the reader has
    /// found its port empty since).
    pub fn frames(&self) -> Vec<(std::time::Instant, hilbridge::frame::Frame)> {
        use std::sync::atomic::Ordering;
        let asked = self.drains[0].fetch_add(1, Ordering::AcqRel) + 1;
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        while self.drains[1].load(Ordering::Acquire) < asked {
            assert!(std::time::Instant::now() < deadline, "the listener never found its port empty");
            std::thread::sleep(Duration::from_micros(200));
        }
        self.frames.lock().unwrap().clone()
    }
}

impl Drop for Listener {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

/// The engineering values of one quantity in every frame of its message, in order.
fn values_of(
    map: &ChannelMap,
    frames: &[(std::time::Instant, hilbridge::frame::Frame)],
    quantity: &str,
) -> Vec<f64> {
    let channel = (0..map.signals.len())
        .find_map(|s| {
            map.signals[s].channel.filter(|c| map.role_of(*c).spec().name == quantity).map(|c| (s, c))
        })
        .unwrap_or_else(|| panic!("{quantity} is not mapped"));
    let (signal, channel) = channel;
    let spec = &map.signals[signal];
    let id = map.messages[spec.message].id;
    frames
        .iter()
        .filter(|(_, f)| f.id() == id)
        .map(|(_, f)| map.engineering_value(channel, spec.codec.decode(f.padded())))
        .collect()
}

/// Consecutive duplicates removed, each value rounded to `resolution` (a signal's step).
fn distinct(values: &[f64], resolution: f64) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for &v in values {
        let v = (v / resolution).round() * resolution;
        if out.last().is_none_or(|l| (l - v).abs() > resolution / 2.0) {
            out.push(v + 0.0);
        }
    }
    out
}

/// The panel test of a dial, a status field and two lamps, judged one by one: each setting on
/// the bus in order, nothing on the motion bus, neutral last, and the report with each verdict.
pub fn panel_test_session(panel: &str, motion: &str) {
    let dir = scratch(&format!("panel-{}", panel.replace([':', '.'], "-")));
    let profile = crate::repo_path("hw-profiles/utnrs-cab.toml");
    let map = ChannelMap::load(&profile).unwrap();
    let (panel_bus, motion_bus) = (Listener::start(panel), Listener::start(motion));
    let args = [
        "panel",
        "test",
        profile.to_str().unwrap(),
        "--bus",
        &format!("panel={panel}"),
        "--bus",
        &format!("motion={motion}"),
        "--json",
        "--hold-ms",
        "60",
        "--report-dir",
        dir.to_str().unwrap(),
        "--operator",
        "J. Tech",
        "instrument.heading",
        "status.mode",
        "lamp.armed",
        "lamp.fault",
    ];
    let mut session = Scripted::start(&args);
    for (item, verdict) in [
        ("instrument.heading", "pass"),
        ("status.mode", "fail the display shows 2 as 5"),
        ("lamp.armed", "pass"),
        ("lamp.fault", "pass"),
        ("all lamps", "pass bright"),
    ] {
        let shown = session.expect("item");
        assert_eq!(shown["item"], item, "{shown}");
        session.expect("verdict");
        session.answer(verdict);
    }
    let report = session.expect("report");
    let (code, stderr) = session.finish();
    assert_eq!(code, Some(1), "one item failed: {stderr}");
    let frames = panel_bus.frames();
    let heading = values_of(&map, &frames, "instrument.heading");
    assert_eq!(distinct(&heading, 0.01), [0.0, 90.0, 180.0, 270.0, 360.0, 0.0], "to a count of its 16 bits");
    assert_eq!(distinct(&values_of(&map, &frames, "status.mode"), 1.0), [0.0, 1.0, 2.0, 0.0]);
    assert_eq!(distinct(&values_of(&map, &frames, "lamp.armed"), 1.0), [0.0, 1.0, 0.0, 1.0, 0.0]);
    let fault = distinct(&values_of(&map, &frames, "lamp.fault"), 1.0);
    assert_eq!(fault, [1.0, 0.0, 1.0, 0.0, 1.0], "on at neutral, off in its own step and with every lamp");
    assert_eq!(heading.last(), Some(&0.0));
    assert!(motion_bus.frames().is_empty(), "the motion bus is never driven without --motion");
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(report["json"].as_str().unwrap()).unwrap()).unwrap();
    assert_eq!(json["operator"], "J. Tech");
    assert_eq!(json["ended"], "complete");
    assert_eq!(json["profile_sha256"].as_str().unwrap().len(), 64);
    assert_eq!(json["items"][1]["verdict"], "fail");
    assert_eq!(json["items"][1]["note"], "the display shows 2 as 5");
    assert_eq!(json["items"][4]["note"], "bright");
    let markdown = std::fs::read_to_string(report["markdown"].as_str().unwrap()).unwrap();
    assert!(markdown.contains("- result: 4 passed, 1 failed, 0 not judged"), "{markdown}");
    assert!(
        markdown.contains("| status.mode | normal (0), sink/freeze (1), zero (2), neutral (0) | FAIL |"),
        "{markdown}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// SIGTERM in the middle of a slewed dial: it ramps back within its slew and the last frame
/// is neutral; the report says how the test ended.
pub fn panel_test_stopped_by_sigterm(panel: &str) {
    let dir = scratch(&format!("panel-term-{}", panel.replace([':', '.'], "-")));
    let profile = crate::repo_path("hw-profiles/utnrs-cab.toml");
    let map = ChannelMap::load(&profile).unwrap();
    let listener = Listener::start(panel);
    let args = [
        "panel",
        "test",
        profile.to_str().unwrap(),
        "--bus",
        &format!("panel={panel}"),
        "--json",
        "--hold-ms",
        "200",
        "--round-robin",
        "--report-dir",
        dir.to_str().unwrap(),
        "instrument.pitch",
    ];
    let mut session = Scripted::start(&args);
    loop {
        let step = session.expect("step");
        if step["step"] == "maximum" {
            break;
        }
    }
    let pitch = || values_of(&map, &listener.frames(), "instrument.pitch");
    while pitch().last().is_none_or(|v| *v < 20.0) {
        std::thread::sleep(Duration::from_millis(5));
    }
    unsafe { libc::kill(session.child.id() as i32, libc::SIGTERM) };
    let report = session.expect("report");
    assert_eq!(report["ended"], "stopped by SIGTERM");
    let (code, _) = session.finish();
    assert_eq!(code, Some(1));
    let values = pitch();
    assert!(values.last().unwrap().abs() < 60.0 / 65535.0, "the last frame is neutral: {values:?}");
    let peak = values.iter().copied().fold(f64::MIN, f64::max);
    assert!((20.0..30.0).contains(&peak), "stopped on the way up: {peak}");
    let pitch_output = map.outputs.iter().find(|o| o.quantity.spec().name == "instrument.pitch").unwrap();
    let period_s =
        f64::from(map.messages[map.signals[pitch_output.signal].message].period_ms.unwrap()) / 1000.0;
    for pair in values.windows(2) {
        assert!((pair[1] - pair[0]).abs() <= 20.0 * period_s + 1e-3, "within 20°/s: {pair:?}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// The motion base, confirmed: heave to ±25 % of its travel and back at a quarter of its speed,
/// the actuators following, neutral last; refused, nothing moves.
pub fn panel_test_motion(motion: &str) {
    let dir = scratch(&format!("panel-motion-{}", motion.replace([':', '.'], "-")));
    let profile = crate::repo_path("hw-profiles/utnrs-cab.toml");
    let map = ChannelMap::load(&profile).unwrap();
    let heave = map.pose_limits()[2];
    let listener = Listener::start(motion);
    let args = [
        "panel",
        "test",
        profile.to_str().unwrap(),
        "--bus",
        &format!("motion={motion}"),
        "--json",
        "--hold-ms",
        "50",
        "--round-robin",
        "--motion",
        "--report-dir",
        dir.to_str().unwrap(),
        "motion.heave",
    ];
    let mut refused = Scripted::start(&args);
    refused.expect("confirm");
    refused.answer("no");
    assert_eq!(refused.finish().0, Some(1));
    assert!(listener.frames().is_empty(), "nothing moves without the confirmation");
    let mut session = Scripted::start(&args);
    session.expect("confirm");
    session.answer("yes");
    session.expect("verdicts");
    session.answer("next");
    let report = session.expect("report");
    assert_eq!((report["passed"].as_u64(), report["ended"].as_str()), (Some(1), Some("complete")));
    assert_eq!(session.finish().0, Some(0));
    let frames = listener.frames();
    let values = values_of(&map, &frames, "motion.heave");
    let (up, down) = (
        heave.neutral + 0.25 * (heave.high - heave.neutral),
        heave.neutral - 0.25 * (heave.neutral - heave.low),
    );
    let top = values.iter().copied().fold(f64::MIN, f64::max);
    let bottom = values.iter().copied().fold(f64::MAX, f64::min);
    assert!((top - up).abs() < 1e-3 && (bottom - down).abs() < 1e-3, "{bottom}..{top} against {down}..{up}");
    assert!((values.last().unwrap() - heave.neutral).abs() < 1e-4, "parked at neutral");
    let heave_axis = map.axes.iter().find(|a| a.pose_axis() == Some(2)).unwrap();
    let period_s =
        f64::from(map.messages[map.signals[heave_axis.signal].message].period_ms.unwrap()) / 1000.0;
    let fastest = values.windows(2).map(|p| (p[1] - p[0]).abs() / period_s).fold(0.0, f64::max);
    let count = 0.17 / 1700.0;
    assert!(
        fastest <= 0.25 * heave.velocity + count / period_s,
        "{fastest} m/s against a quarter of {}",
        heave.velocity
    );
    let leg = distinct(&values_of(&map, &frames, "motion.actuator_1"), 1e-4);
    assert!(leg.len() > 10, "the legs follow the pose: {leg:?}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn panel_test_over_the_udp_bus() {
    panel_test_session(&udp_bus(2), &udp_bus(3));
}

#[test]
fn panel_test_restores_neutral_on_sigterm() {
    panel_test_stopped_by_sigterm(&udp_bus(100));
}

#[test]
fn panel_test_drives_the_motion_base_only_when_confirmed() {
    panel_test_motion(&udp_bus(101));
}
