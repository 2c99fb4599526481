//! `hilbridge emulate` opposite `hilbridge run` in another process, on the udp bus (python-can's
//! udp_multicast, on loopback): the UTNRS cab with its motion base and the UTNRS cab on CANopen
//! come up against the emulated devices, arm from the emulated console, and each fault the
//! emulation is told to do is one the bridge names, parks on, and recovers from on a re-arm;
//! the bridge's recording of the session replays bit for bit.
//! Every step waits on a line one of the processes prints, never on a sleep.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// How long one step may take before the test fails, naming what it waited for (times the
/// session's patience: the VM's emulated CPUs are ten times slower).
const STEP_LIMIT: Duration = Duration::from_secs(30);

/// A process with every line it prints (stdout and stderr) arriving on a channel.
struct Process {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    seen: Vec<String>,
    limit: Duration,
}

impl Process {
    fn spawn(args: &[&str], patience: u32) -> Process {
        let mut child = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("hilbridge runs");
        let (send, lines) = std::sync::mpsc::channel();
        let out = BufReader::new(child.stdout.take().unwrap());
        let err = BufReader::new(child.stderr.take().unwrap());
        let send_err = send.clone();
        std::thread::spawn(move || out.lines().map_while(Result::ok).for_each(|l| drop(send.send(l))));
        std::thread::spawn(move || err.lines().map_while(Result::ok).for_each(|l| drop(send_err.send(l))));
        Process { stdin: child.stdin.take(), child, lines, seen: Vec::new(), limit: STEP_LIMIT * patience }
    }

    /// Waits for a line containing `wanted`; the line.
    fn wait_for(&mut self, wanted: &str) -> String {
        self.wait_until(wanted, |line| line.contains(wanted))
    }

    /// Waits for a line `wanted` (described by `what`) holds for; the line.
    fn wait_until(&mut self, what: &str, wanted: impl Fn(&str) -> bool) -> String {
        let limit = self.limit;
        self.within(limit, &wanted).unwrap_or_else(|| {
            let tail = self.seen.len().saturating_sub(40);
            panic!(
                "no line with '{what}' within {limit:?}; the last lines:\n{}",
                self.seen[tail..].join("\n")
            )
        })
    }

    /// The first line `wanted` holds for within `limit`, `None` if none came.
    fn within(&mut self, limit: Duration, wanted: &impl Fn(&str) -> bool) -> Option<String> {
        let deadline = Instant::now() + limit;
        loop {
            match self.lines.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok(line) if wanted(&line) => {
                    self.seen.push(line.clone());
                    return Some(line);
                }
                Ok(line) => self.seen.push(line),
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => return None,
            }
        }
    }

    /// Sends an emulation command.
    fn send(&mut self, line: &str) {
        writeln!(self.stdin.as_mut().expect("stdin"), "{line}").expect("the emulation reads its stdin");
    }

    /// Sends an emulation command and waits until every message carrying it has gone out.
    fn command(&mut self, line: &str) {
        self.send(line);
        self.wait_for(&format!("sent: {line}"));
    }

    fn stop(mut self) -> Vec<String> {
        // SAFETY: sending SIGTERM to our own child, whose pid is live until it is waited for.
        unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM) };
        let _ = self.child.wait();
        // Every line it printed, to the end of its output: the readers deliver the last lines
        // after it has exited (on a loaded machine, well after), then close the channel.
        let deadline = Instant::now() + Duration::from_secs(30);
        while let Ok(line) = self.lines.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
            self.seen.push(line);
        }
        self.seen
    }
}

/// `NAME=udp:GROUP:PORT` for each of the buses, on ports of this test alone.
fn udp_buses(names: &[&str], test: u16) -> Vec<String> {
    // 51,000 and up: clear of the ports the other udp tests of this binary take (46,000–48,000).
    let base = 51_000 + (std::process::id() % 400) as u16 * 8 + test * 4;
    names.iter().enumerate().map(|(n, name)| format!("{name}=udp:239.74.163.2:{}", base + n as u16)).collect()
}

/// Where and how a session runs: the profile, `NAME=TRANSPORT` for each bus, and how many
/// times the step limit the machine needs.
pub(crate) struct Session<'a> {
    pub profile: &'a str,
    pub buses: Vec<String>,
    pub patience: u32,
    /// More of `hilbridge run`'s options (the VM's slower cycle).
    pub run_options: &'a [&'a str],
}

/// A new directory for the bridge's recording of a session.
fn recording_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbridge-emulate-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The bridge on the session's profile against the emulation of its devices, the bridge up and
/// waiting first; both processes.
fn bridge_and_emulation(session: &Session, record: &std::path::Path) -> (Process, Process) {
    bridge_and_emulation_of(session, "utnrs", record)
}

/// [`bridge_and_emulation`] flying `vehicle`.
fn bridge_and_emulation_of(session: &Session, vehicle: &str, record: &std::path::Path) -> (Process, Process) {
    let buses: Vec<&str> = session.buses.iter().flat_map(|b| ["--bus", b.as_str()]).collect();
    let record = record.to_str().expect("a UTF-8 temporary path");
    let mut run_args = vec![
        "run",
        "--profile",
        session.profile,
        "--vehicle",
        vehicle,
        "--duration-s",
        "600",
        "--record",
        record,
    ];
    run_args.extend(&buses);
    run_args.extend(session.run_options);
    let mut bridge = Process::spawn(&run_args, session.patience);
    bridge.wait_for("starting: waiting for every expected frame");
    let mut emulate_args = vec!["emulate", session.profile, "--stdin", "--quiet"];
    emulate_args.extend(&buses);
    let emulation = Process::spawn(&emulate_args, session.patience);
    bridge.wait_for("ready: simulating");
    (bridge, emulation)
}

/// Arms from the emulated console: the switch seen off, then on. An operator whose first press
/// came while the bridge still saw the fault (the device's good word not yet read on a loaded
/// machine) presses again: up to five presses, each given a fifth of the step limit.
fn arm(bridge: &mut Process, emulation: &mut Process) {
    arm_by("console.arm", bridge, emulation);
}

/// [`arm`] by the role `switch` (the SUB 300 console's ON/OFF switch arms its displays).
fn arm_by(switch: &str, bridge: &mut Process, emulation: &mut Process) {
    let press = bridge.limit / 5;
    for _ in 0..5 {
        emulation.command(&format!("{switch}=0"));
        emulation.command(&format!("{switch}=1"));
        if bridge.within(press, &|l: &str| l.contains("armed: outputs follow the simulation")).is_some() {
            return;
        }
    }
    bridge.wait_for("armed: outputs follow the simulation");
}

/// The motion-base rig: armed from the emulation, then each fault done, named, parked on and
/// recovered from by `back` and a re-arm.
pub(crate) fn motion_base_session(session: &Session) {
    let record = recording_dir("motion-base");
    let (mut bridge, mut emulation) = bridge_and_emulation(session, &record);
    arm(&mut bridge, &mut emulation);
    // A flood on the cab's bus (5,000 frames a second on the host, a sixteenth of that in the
    // VM): the bridge stays armed and counts them.
    let rate = 5000 / session.patience.pow(2);
    emulation.command(&format!("fault cab flood {rate}"));
    let unknown = |line: &str| {
        line.split("unknown ").nth(1).and_then(|r| r.split_whitespace().next()?.parse::<u32>().ok())
    };
    let flooded = bridge.wait_until("armed with a second's flood counted", |l| {
        l.starts_with("FAULT") || l.starts_with("armed |") && unknown(l).is_some_and(|n| n > rate)
    });
    assert!(flooded.starts_with("armed |"), "the flood faulted the bridge: {flooded}");
    emulation.command("fault cab back");
    // Every bit of the DAQ's frames set: the arm switch (active low) reads released, so the
    // bridge disarms, and nothing it sends is out of its range.
    emulation.command("fault cab garbage");
    let line = bridge
        .wait_until("disarmed by the garbage", |l| l.contains("fault:") || l.contains("ready: simulating"));
    assert!(line.contains("ready: simulating, outputs neutral"), "{line}");
    emulation.command("fault cab back");
    arm(&mut bridge, &mut emulation);
    for (fault, named) in [
        ("fault motion estop", "the motion base's emergency stop is pressed (motion.estop)"),
        ("fault motion drive_fault", "the motion base reports a fault (motion.fault)"),
        ("fault motion power_loss", "the motion base is no longer ready"),
        ("fault cab silent", "critical input daq_analog_a went silent"),
    ] {
        emulation.command(fault);
        let line = bridge.wait_for("fault:");
        assert!(line.contains(named), "{fault}: {line}");
        let device = fault.split_whitespace().nth(1).unwrap();
        emulation.command(&format!("fault {device} back"));
        arm(&mut bridge, &mut emulation);
    }
    emulation.stop();
    let said = bridge.stop();
    assert!(said.iter().any(|l| l.starts_with("stopped after")), "{said:?}");
    assert_replays(&record);
}

/// The bridge's recording of the session replays bit for bit.
fn assert_replays(record: &std::path::Path) {
    let replay = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args(["replay", record.to_str().unwrap()])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("replay runs");
    let said = String::from_utf8_lossy(&replay.stdout);
    assert!(replay.status.success(), "{said}{}", String::from_utf8_lossy(&replay.stderr));
    assert!(said.contains("every cycle row identical to the recording"), "{said}");
    std::fs::remove_dir_all(record).unwrap();
}

/// The CANopen rig: every node configured by the bridge's START, armed from the emulated
/// console (its arm switch an input of the emulated I/O module), then each node fault done,
/// named, parked on and recovered from.
pub(crate) fn canopen_session(session: &Session) {
    let record = recording_dir("canopen");
    let (mut bridge, mut emulation) = bridge_and_emulation(session, &record);
    arm(&mut bridge, &mut emulation);
    for (fault, named, back) in [
        ("fault leg_3 silent", &["leg_3 (node 13) heartbeat stopped"][..], "fault leg_3 back"),
        (
            "fault leg_5 emcy 0x2310",
            &["leg_5 (node 15) critical emergency 2310 (current)"],
            "fault leg_5 back",
        ),
        ("fault leg_2 drive_fault", &["leg_2 (node 12) critical emergency 2310"], "fault leg_2 back"),
        // A rebooting module stops its TPDOs at once and says boot-up 50 ms later: whichever
        // the bridge sees first names it.
        ("fault cab_io reboot", &["cab_io (node 1)", "went silent"], "fault cab_io back"),
    ] {
        emulation.send(fault);
        let line = bridge.wait_for("fault:");
        assert!(named.iter().any(|n| line.contains(n)), "{fault}: {line}");
        if fault.ends_with("reboot") {
            // The bridge brings the console's module up again while it is faulted (the arm
            // switch is on it): reset, configured, started.
            emulation.wait_for("node 1 cab_io: booting");
            emulation.wait_for("node 1 cab_io: operational");
        }
        emulation.command(back);
        arm(&mut bridge, &mut emulation);
    }
    emulation.stop();
    bridge.stop();
    assert_replays(&record);
}

/// The SUB 300 console flying the SUB 300: its ON switch arms the displays, RUN with the holds
/// and the joystick ahead drive it (its thruster dials turn on the emulated panel), the console
/// going silent parks it, and ON again after `back` re-arms.
pub(crate) fn sub300_session(session: &Session) {
    let record = recording_dir("sub300");
    let (mut bridge, mut emulation) = bridge_and_emulation_of(session, "sub300", &record);
    arm_by("mode.on", &mut bridge, &mut emulation);
    emulation.command("mode.run=1 heading.auto=1 depth.auto=1 joystick.x=0.6");
    emulation.command("fault cab silent");
    let line = bridge.wait_for("fault:");
    assert!(line.contains("went silent"), "{line}");
    emulation.command("fault cab back");
    arm_by("mode.on", &mut bridge, &mut emulation);
    emulation.stop();
    bridge.stop();
    assert_replays(&record);
}

#[test]
fn the_sub300_console_flies_the_sub300_from_the_emulation_and_parks_when_it_goes_silent() {
    let buses = udp_buses(&["console", "displays"], 2);
    sub300_session(&Session { profile: "sub300-console", buses, patience: 1, run_options: &[] });
}

#[test]
fn the_cab_with_its_motion_base_arms_from_the_emulation_and_parks_on_each_of_its_faults() {
    let buses = udp_buses(&["cab", "panel", "motion"], 0);
    motion_base_session(&Session { profile: "utnrs-motion-base", buses, patience: 1, run_options: &[] });
}

#[test]
fn the_canopen_rig_is_configured_by_the_bridge_and_each_node_fault_is_named() {
    let buses = udp_buses(&["cab", "panel", "motion"], 1);
    canopen_session(&Session { profile: "utnrs-canopen", buses, patience: 1, run_options: &[] });
}
