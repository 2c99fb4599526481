//! The fault campaign on vcan: `hilbridge run` on the UTNRS cab, armed (its motion base
//! moving), recording, while one fault is done to it: the DAQ's interface taken down and up,
//! deleted and created again; floods at the bus's full rate of unknown ids and of the DAQ's own
//! ids with wrong lengths; an error-frame storm; the DAQ silent, then back; the recorder's disk
//! full; SIGSTOP for 2 s; SIGTERM while arming. For each: every motion frame on vcan2 within the
//! axes' position, velocity and acceleration limits, the fault (or none) the README documents,
//! recovery by START where there is a fault, a SIGTERM exit within 2 s parked at neutral, and
//! the recording replaying bit for bit (every frame read and written is in it).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::thread;
use std::time::{Duration, Instant};

use hilbridge::frame::{CanId, Frame};
use hilbridge::transport::CanTransport;
use hilbridge::transport::socketcan::{SocketCanOptions, SocketCanTransport};

use crate::repo_path;
use crate::vcan::end_to_end::{Rig, UTNRS_CAB, check_motion_frames};

const ARMING: Duration = Duration::from_secs(40);
const FAULT: Duration = Duration::from_secs(10);

fn ip(args: &[&str]) {
    crate::vcan::run("ip", args);
}

fn record_dir(fault: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbridge-campaign-{fault}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The rig armed with the rudder at 20° and the main throttle ahead, recording into `dir`.
fn armed(dir: PathBuf, stderr: Option<&Path>) -> Rig {
    let rig = Rig::launch_with(&UTNRS_CAB, Some(dir), stderr);
    rig.set("helm.rudder", 20.0);
    rig.set("throttle.main", 0.8);
    rig.wait_for("the bridge to arm", ARMING, |r| {
        r.read("lamp.armed") == Some(1.0) && r.read("instrument.rudder_angle").is_some_and(|v| v > 19.0)
    });
    rig
}

/// The throttle reversed: a surge cue, so the motion base is moving while the fault comes.
fn stir(rig: &Rig) {
    rig.set("throttle.main", -1.0);
    thread::sleep(Duration::from_millis(500));
}

fn error_code(rig: &Rig) -> Option<f64> {
    rig.read("status.error_code")
}

/// START pressed until the rig is armed with no fault (a reopened interface may take the
/// reconnect's backoff, up to 5 s, to come back).
fn rearm_by_start(rig: &Rig, within: Duration) {
    let deadline = Instant::now() + within;
    while Instant::now() < deadline {
        rig.press("console.start");
        if rig.read("lamp.armed") == Some(1.0) && error_code(rig) == Some(0.0) {
            return;
        }
        thread::sleep(Duration::from_millis(300));
    }
    panic!("START did not re-arm within {within:?}: error code {:?}", error_code(rig));
}

/// SIGTERM: exit 0 within 2 s, every motion frame of the session within the limits and the
/// last at neutral; then the recording replays bit for bit. Returns replay's report.
fn terminate_and_replay(rig: Rig) -> String {
    let (map, motion) = (rig.map.clone(), rig.motion.clone());
    let (status, took, record) = rig.terminate();
    assert!(status.success(), "exit status {status}");
    assert!(took < Duration::from_secs(2), "exited in {took:?}");
    check_motion_frames(&map, &motion.lock().unwrap(), true);
    let dir = record.expect("recording");
    let report = replay(&dir);
    std::fs::remove_dir_all(&dir).unwrap();
    report
}

/// The bridge's closing summary (`stopped after N cycles: ...`) in its stderr, and the count
/// it gives for `what` ("faults", "unknown", "malformed").
fn summary_count(stderr: &Path, what: &str) -> u64 {
    let text = std::fs::read_to_string(stderr).unwrap();
    let line = text.lines().find(|l| l.starts_with("stopped after")).expect("the closing summary");
    let after = line.split(&format!(", {what} ")).nth(1).unwrap_or_else(|| panic!("{what} in {line}"));
    after.split(|c: char| !c.is_ascii_digit()).next().unwrap().parse().unwrap()
}

fn stderr_file(fault: &str) -> PathBuf {
    std::env::temp_dir().join(format!("hilbridge-campaign-{fault}-{}.stderr", std::process::id()))
}

fn replay(dir: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .arg("replay")
        .arg(dir)
        .current_dir(repo_path(""))
        .output()
        .unwrap();
    let report = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "replay of {}: {report}", dir.display());
    assert!(report.contains("every cycle row identical to the recording"), "{report}");
    report
}

#[test]
fn the_daq_interface_down_and_up_faults_by_name_and_start_rearms() {
    let rig = armed(record_dir("down"), None);
    stir(&rig);
    ip(&["link", "set", "vcan0", "down"]);
    rig.recovers_from_the_interface_fault_by_start(|| ip(&["link", "set", "vcan0", "up"]));
    terminate_and_replay(rig);
}

#[test]
fn the_daq_interface_deleted_and_created_again_is_reopened_and_start_rearms() {
    let rig = armed(record_dir("deleted"), None);
    stir(&rig);
    ip(&["link", "delete", "vcan0"]);
    rig.wait_for("the interface fault", FAULT, |r| error_code(r) == Some(14.0));
    ip(&["link", "add", "dev", "vcan0", "type", "vcan"]);
    ip(&["link", "set", "vcan0", "up"]);
    thread::sleep(Duration::from_millis(500));
    assert_eq!(rig.read("lamp.fault"), Some(1.0), "held once the interface is back");
    rearm_by_start(&rig, Duration::from_secs(20));
    terminate_and_replay(rig);
}

/// cangen at full speed (`-g 0`) on the DAQ's interface: 20,000 frames of an id no message
/// has, then 20,000 of the DAQ's own first id (0x110, 8 bytes) with 3 bytes. The wrong-length
/// frames are not decoded (the rudder dial stays bit-exact); a flood that starves the test's DAQ
/// thread (qemu's emulated CPUs) may fault the rig on a stale input, which START recovers.
#[test]
fn full_rate_floods_of_unknown_ids_and_of_wrong_length_daq_frames_change_no_dial() {
    let stderr = stderr_file("flood");
    let rig = armed(record_dir("flood"), Some(&stderr));
    let dial = rig.rudder_dial_counts(20.0);
    rig.wait_for("the rudder dial to settle", FAULT, |r| r.raw("instrument.rudder_angle") == dial);
    for (id, length) in [("7F0", "8"), ("110", "3")] {
        let status = Command::new("cangen")
            .args(["vcan0", "-g", "0", "-n", "20000", "-I", id, "-L", length])
            .status()
            .unwrap();
        assert!(status.success(), "cangen {status}");
    }
    thread::sleep(Duration::from_millis(500));
    if error_code(&rig) != Some(0.0) {
        assert_eq!(error_code(&rig), Some(10.0), "only a stale input may fault it");
        eprintln!("the flood starved the DAQ thread: stale input, re-armed by START");
        rearm_by_start(&rig, FAULT);
    }
    rig.wait_for("the rudder dial as before", FAULT, |r| r.raw("instrument.rudder_angle") == dial);
    terminate_and_replay(rig);
    let (unknown, malformed) = (summary_count(&stderr, "unknown"), summary_count(&stderr, "malformed"));
    assert!(unknown > 1000 && malformed > 1000, "counted: {unknown} unknown, {malformed} malformed");
}

/// 20,000 error frames on the DAQ's interface (controller warnings and passive states,
/// protocol violations, error counters), as a failing transceiver floods them: read through,
/// never a fault (only bus-off is one), and the dials go on.
#[test]
fn an_error_frame_storm_is_read_through_without_a_fault() {
    let stderr = stderr_file("errors");
    let rig = armed(record_dir("errors"), Some(&stderr));
    stir(&rig);
    let mut port = SocketCanTransport::open("vcan0", &SocketCanOptions::default()).unwrap();
    let warning = Frame::error(0x0004 | 0x0008 | 0x0200, &[0, 0x3C, 0x02, 0, 0, 0, 130, 96]).unwrap();
    let mut sent = 0;
    while sent < 20_000 {
        if port.try_send(&warning).is_ok() {
            sent += 1;
        } else {
            thread::sleep(Duration::from_micros(200));
        }
    }
    assert_eq!(warning.id(), CanId::Extended(0x020C));
    rig.set("helm.rudder", -10.0);
    rig.wait_for("the rudder dial to follow after the storm", FAULT, |r| {
        r.read("instrument.rudder_angle").is_some_and(|v| (v + 10.0).abs() < 0.1)
    });
    assert_eq!((rig.read("lamp.armed"), error_code(&rig)), (Some(1.0), Some(0.0)));
    terminate_and_replay(rig);
    assert_eq!(summary_count(&stderr, "faults"), 0);
}

#[test]
fn the_daq_silent_faults_stale_parks_and_start_rearms_once_it_is_back() {
    let rig = armed(record_dir("silent"), None);
    stir(&rig);
    rig.silent.store(true, std::sync::atomic::Ordering::Relaxed);
    rig.wait_for("the stale-input fault", FAULT, |r| error_code(r) == Some(10.0));
    rig.wait_for("the motion base parked", FAULT, |r| r.read("motion.surge") == Some(0.0));
    rig.silent.store(false, std::sync::atomic::Ordering::Relaxed);
    thread::sleep(Duration::from_millis(500));
    assert_eq!(rig.read("lamp.fault"), Some(1.0), "the frames alone do not recover it");
    rearm_by_start(&rig, FAULT);
    terminate_and_replay(rig);
}

/// The recording on a 256 KiB tmpfs: the recorder says at once which file it could not write,
/// the session runs on (armed, the dials following) and exits 2 at the end for it, and what
/// was written replays.
#[test]
fn a_full_recording_disk_is_named_at_once_and_the_session_runs_on() {
    let mount = std::env::temp_dir().join(format!("hilbridge-full-{}", std::process::id()));
    std::fs::create_dir_all(&mount).unwrap();
    crate::vcan::run("mount", &["-t", "tmpfs", "-o", "size=256k", "tmpfs", mount.to_str().unwrap()]);
    let stderr = std::env::temp_dir().join(format!("hilbridge-full-{}.stderr", std::process::id()));
    let rig = armed(mount.join("session"), Some(&stderr));
    let said = || std::fs::read_to_string(&stderr).unwrap_or_default();
    rig.wait_for("the recorder to say the disk is full", Duration::from_secs(60), |_| {
        said().contains("no space left on device")
    });
    let line = said().lines().find(|l| l.contains("no space left")).unwrap().to_owned();
    assert!(line.contains("bus.log") || line.contains("cycles.bin"), "names its file: {line}");
    assert!(line.contains("the session runs on"), "{line}");
    rig.set("helm.rudder", -10.0);
    rig.wait_for("the rudder dial to follow on a full disk", FAULT, |r| {
        r.read("instrument.rudder_angle").is_some_and(|v| (v + 10.0).abs() < 0.1)
    });
    assert_eq!(rig.read("lamp.armed"), Some(1.0));
    let (map, motion) = (rig.map.clone(), rig.motion.clone());
    let (status, took, record) = rig.terminate();
    assert!(took < Duration::from_secs(2), "exited in {took:?}");
    assert_eq!(status.code(), Some(2), "the recorder's error is the exit status, at the end");
    check_motion_frames(&map, &motion.lock().unwrap(), true);
    let out = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .arg("replay")
        .arg(record.unwrap())
        .current_dir(repo_path(""))
        .output()
        .unwrap();
    let report = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    crate::vcan::run("umount", &[mount.to_str().unwrap()]);
    assert!(out.status.success(), "the prefix replays: {report}");
}

/// SIGSTOP for 2 s, then SIGCONT: the cycle skips the slots it missed (never catches up in a
/// burst), reads the DAQ frames queued meanwhile, and goes on armed; no motion frame jumps.
#[test]
fn sigstop_for_two_seconds_resumes_without_a_jump() {
    let rig = armed(record_dir("sigstop"), None);
    stir(&rig);
    let pid = rig.bridge.id() as i32;
    // SAFETY: kill(2) with the pid of a child we spawned and still own.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    thread::sleep(Duration::from_secs(2));
    // SAFETY: as above.
    unsafe { libc::kill(pid, libc::SIGCONT) };
    let before = rig.read("status.cycle_counter").unwrap();
    rig.wait_for("cycles again", FAULT, |r| {
        r.read("status.cycle_counter").is_some_and(|c| c > before + 50.0)
    });
    if error_code(&rig) != Some(0.0) {
        assert_eq!(error_code(&rig), Some(10.0), "only a stale input may fault it");
        eprintln!("the stop starved an input past its timeout: stale input, re-armed by START");
        rearm_by_start(&rig, FAULT);
    }
    rig.set("throttle.main", 0.8);
    thread::sleep(Duration::from_secs(1));
    terminate_and_replay(rig);
}

/// SIGTERM one second into the 5 s arming ramp: the ramp turns back to neutral within the
/// shutdown limit, the final frames go out and into the recording.
#[test]
fn sigterm_while_arming_ramps_back_and_exits_parked() {
    let rig = Rig::launch_with(&UTNRS_CAB, Some(record_dir("arming")), None);
    rig.set("throttle.main", 1.0);
    rig.wait_for("the arming ramp to begin", ARMING, |r| r.read("lamp.armed") == Some(1.0));
    thread::sleep(Duration::from_secs(1));
    terminate_and_replay(rig);
}
