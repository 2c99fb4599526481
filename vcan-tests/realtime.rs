//! `run --realtime`: the cycle thread alone under SCHED_FIFO (read back from /proc while the
//! bridge runs), the status frame's real-time flag on the bus and in a replay, and the clear
//! refusals when the kernel does not allow it (as a user without the limits, as root without
//! CAP_SYS_NICE), which leave no recording behind.

use std::io::{BufRead, BufReader};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use super::repo_path;

const UTNRS_BUSES: [&str; 6] =
    ["--bus", "cab=virtual:rt-cab", "--bus", "panel=virtual:rt-panel", "--bus", "motion=virtual:rt-motion"];

fn run_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["run", "--profile", "hw-profiles/utnrs-cab.toml", "--vehicle", "utnrs"];
    args.extend(UTNRS_BUSES);
    args.extend(extra);
    args
}

fn hilbridge_as(prefix: &[&str], args: &[&str]) -> Output {
    let binary = env!("CARGO_BIN_EXE_hilbridge");
    let (program, rest) = match prefix.split_first() {
        Some((first, rest)) => (*first, [rest, &[binary], args].concat()),
        None => (binary, args.to_vec()),
    };
    Command::new(program)
        .args(rest)
        .current_dir(repo_path(""))
        .stdin(Stdio::null())
        .output()
        .expect("the hilbridge binary runs")
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

fn is_root() -> bool {
    // SAFETY: geteuid takes no arguments and cannot fail.
    unsafe { libc::geteuid() == 0 }
}

/// The scheduling policy (field 41 of /proc/PID/task/TID/stat) of every thread of `pid`, by name.
fn thread_policies(pid: u32) -> Vec<(String, u32)> {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else { return Vec::new() };
    tasks
        .filter_map(|task| {
            let dir = task.ok()?.path();
            let name = std::fs::read_to_string(dir.join("comm")).ok()?.trim().to_owned();
            let stat = std::fs::read_to_string(dir.join("stat")).ok()?;
            let after_name = &stat[stat.rfind(')')? + 2..];
            let policy = after_name.split(' ').nth(41 - 3)?.parse().ok()?;
            Some((name, policy))
        })
        .collect()
}

#[test]
fn only_the_cycle_thread_runs_fifo_and_the_status_frame_says_so_in_the_recording_and_its_replay() {
    if !is_root() {
        eprintln!("skipped: SCHED_FIFO needs root or CAP_SYS_NICE");
        return;
    }
    let dir = std::env::temp_dir().join(format!("hilbridge-realtime-{}", std::process::id()));
    let record = dir.join("session");
    let args = run_args(&["--realtime", "--priority", "40", "--cpu", "0", "--duration-s", "3", "--record"]);
    let mut child = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args(args)
        .arg(&record)
        .current_dir(repo_path(""))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = BufReader::new(child.stderr.take().unwrap());
    let mut lines = stderr.lines();
    let first = lines
        .by_ref()
        .map_while(Result::ok)
        .find(|l| l.contains("INFO cycle at "))
        .expect("the cycle's line");
    assert!(first.ends_with("cycle at 100 Hz, real-time SCHED_FIFO 40 on cpu 0"), "{first}");
    let policies = thread_policies(child.id());
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    assert!(child.wait().unwrap().success(), "{first}\n{}", rest.join("\n"));
    let fifo: Vec<&str> = policies.iter().filter(|(_, p)| *p == 1).map(|(n, _)| n.as_str()).collect();
    assert_eq!(fifo, ["hilbridge-cycle"], "every thread's policy: {policies:?}");
    assert!(policies.len() > 2, "{policies:?}");
    let log = std::fs::read_to_string(record.join("bus.log")).unwrap();
    let status: Vec<&str> = log.lines().filter(|l| l.contains(" rt-panel 220#")).collect();
    assert!(status.len() > 20, "{} status frames", status.len());
    for line in &status {
        let mode_byte = u8::from_str_radix(&line.split('#').nth(1).unwrap()[..2], 16).unwrap();
        assert_eq!(mode_byte & 0x80, 0x80, "the real-time flag in {line}");
        assert_eq!(mode_byte & 0x7F, 0, "mode normal in {line}");
    }
    let replay = hilbridge_as(&[], &["replay", record.to_str().unwrap()]);
    assert!(text(&replay).contains("every cycle row identical to the recording"), "{}", text(&replay));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn without_realtime_the_status_frame_says_timeshared() {
    let dir = std::env::temp_dir().join(format!("hilbridge-timeshared-{}", std::process::id()));
    let record = dir.join("session");
    let out = hilbridge_as(
        &[],
        &[run_args(&["--duration-s", "0.5", "--record"]), vec![record.to_str().unwrap()]].concat(),
    );
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("INFO cycle at 100 Hz, timeshared"), "{}", text(&out));
    let log = std::fs::read_to_string(record.join("bus.log")).unwrap();
    let status: Vec<&str> = log.lines().filter(|l| l.contains(" rt-panel 220#")).collect();
    assert!(!status.is_empty());
    for line in status {
        let mode_byte = u8::from_str_radix(&line.split('#').nth(1).unwrap()[..2], 16).unwrap();
        assert_eq!(mode_byte, 0, "timeshared, mode normal in {line}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_user_with_a_64_kib_memlock_limit_is_refused_by_name_and_leaves_no_recording() {
    if !is_root() {
        eprintln!("skipped: needs root to become another user");
        return;
    }
    let sandbox = readable_sandbox();
    let record = sandbox.join("session");
    let binary = sandbox.join("hilbridge");
    let started = Instant::now();
    let out = Command::new("prlimit")
        .args(["--memlock=65536:65536", "setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups"])
        .arg(&binary)
        .args(run_args(&["--realtime", "--record"]))
        .arg(&record)
        .current_dir(&sandbox)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let message = text(&out);
    assert!(message.contains("error: cannot lock the bridge's memory (mlockall)"), "{message}");
    assert!(message.contains("RLIMIT_MEMLOCK is 65536 bytes, CAP_IPC_LOCK not held"), "{message}");
    assert!(message.contains("hint: LimitMEMLOCK=infinity"), "{message}");
    assert!(!record.exists(), "a refused start made {}", record.display());
    std::fs::remove_dir_all(&sandbox).unwrap();
    assert!(started.elapsed() < Duration::from_secs(10));
}

/// A directory anyone may read, holding the binary and the UTNRS profiles (the checkout may sit
/// where another user cannot look).
fn readable_sandbox() -> std::path::PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let sandbox = std::env::temp_dir().join(format!("hilbridge-sandbox-{}", std::process::id()));
    std::fs::create_dir_all(sandbox.join("hw-profiles/vehicles")).unwrap();
    for file in ["hw-profiles/utnrs-cab.toml", "hw-profiles/vehicles/utnrs.toml"] {
        std::fs::copy(repo_path(file), sandbox.join(file)).unwrap();
    }
    std::fs::copy(env!("CARGO_BIN_EXE_hilbridge"), sandbox.join("hilbridge")).unwrap();
    for dir in [sandbox.clone(), sandbox.join("hw-profiles"), sandbox.join("hw-profiles/vehicles")] {
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o777)).unwrap();
    }
    sandbox
}

#[test]
fn root_without_cap_sys_nice_is_refused_with_the_rtprio_limit_and_the_fix() {
    if !is_root() {
        eprintln!("skipped: needs root to drop a capability");
        return;
    }
    let without_nice =
        ["prlimit", "--rtprio=0:0", "setpriv", "--bounding-set=-sys_nice", "--inh-caps=-sys_nice"];
    let out = hilbridge_as(&without_nice, &run_args(&["--realtime", "--duration-s", "1"]));
    assert!(!out.status.success());
    let message = text(&out);
    assert!(
        message.contains("error: cannot run the cycle under SCHED_FIFO priority 50: operation not permitted"),
        "{message}"
    );
    assert!(message.contains("RLIMIT_RTPRIO is 0, CAP_SYS_NICE not held"), "{message}");
    assert!(message.contains("AmbientCapabilities=CAP_SYS_NICE"), "{message}");
}

#[test]
fn a_bad_priority_or_cpu_or_a_priority_without_realtime_is_refused_before_anything_starts() {
    for (extra, expected) in [
        (vec!["--realtime", "--priority", "0"], "--priority 0 is outside 1..=99"),
        (vec!["--realtime", "--priority", "100"], "--priority 100 is outside 1..=99"),
        (vec!["--realtime", "--cpu", "4096"], "--cpu 4096: this process may run on cpus"),
        (vec!["--priority", "20"], "the following required arguments were not provided"),
    ] {
        let out = hilbridge_as(&[], &run_args(&extra));
        assert!(!out.status.success(), "{extra:?}");
        assert!(text(&out).contains(expected), "{extra:?}: {}", text(&out));
    }
}

/// `deploy/hilbridge.env` as systemd reads it: KEY=VALUE lines, `#` comments.
fn deploy_env() -> Vec<(String, String)> {
    std::fs::read_to_string(repo_path("deploy/hilbridge.env"))
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| (k.trim().to_owned(), v.trim().to_owned()))
        .collect()
}

/// A unit line's command with `${KEY}` (one word) and `$KEY` (split on spaces) expanded.
fn expand(command: &str, env: &[(String, String)]) -> Vec<String> {
    let value = |key: &str| env.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone()).unwrap_or_default();
    command
        .split_whitespace()
        .flat_map(|word| {
            if let Some(key) = word.strip_prefix("${").and_then(|w| w.strip_suffix('}')) {
                vec![value(key)]
            } else if let Some(key) = word.strip_prefix('$') {
                value(key).split_whitespace().map(str::to_owned).collect()
            } else {
                vec![word.to_owned()]
            }
        })
        .collect()
}

fn unit_line(key: &str) -> String {
    let unit = std::fs::read_to_string(repo_path("deploy/hilbridge.service")).unwrap();
    unit.lines()
        .find_map(|l| l.strip_prefix(key))
        .unwrap_or_else(|| panic!("no {key} in the unit"))
        .to_owned()
}

#[test]
fn the_systemd_unit_verifies_and_its_command_line_runs_the_bridge_real_time() {
    let env = deploy_env();
    let run = expand(&unit_line("ExecStart="), &env);
    assert_eq!(run[0], "/usr/local/bin/hilbridge");
    let profile = run.iter().position(|a| a == "--profile").unwrap() + 1;
    assert_eq!(run[profile], "/etc/hilbridge/utnrs-cab.toml");
    let mut args: Vec<String> = run[1..].to_vec();
    args[profile - 1] = "hw-profiles/utnrs-cab.toml".into();
    let buses: Vec<usize> =
        args.iter().enumerate().filter(|(_, a)| *a == "--bus").map(|(i, _)| i + 1).collect();
    assert_eq!(buses.len(), 3, "{args:?}");
    for (n, at) in buses.into_iter().enumerate() {
        let name = args[at].split('=').next().unwrap().to_owned();
        args[at] = format!("{name}=virtual:unit-{n}");
    }
    args.extend(["--duration-s".into(), "0.5".into()]);
    let arg_refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = hilbridge_as(&[], &arg_refs);
    if is_root() {
        assert!(out.status.success(), "{args:?}: {}", text(&out));
        assert!(text(&out).contains("cycle at 100 Hz, real-time SCHED_FIFO 49"), "{}", text(&out));
    }
    let up = expand(&unit_line("ExecStartPre=+"), &env);
    assert_eq!(up[1..6], ["bus", "up", "can0", "--bitrate", "500000"], "{up:?}");
    let Ok(verify) = Command::new("systemd-analyze").arg("--version").output() else {
        eprintln!("systemd-analyze not installed: the unit's syntax is not verified");
        return;
    };
    assert!(verify.status.success());
    let dir = std::env::temp_dir().join(format!("hilbridge-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let unit = std::fs::read_to_string(repo_path("deploy/hilbridge.service"))
        .unwrap()
        .replace("/usr/local/bin/hilbridge", env!("CARGO_BIN_EXE_hilbridge"))
        .replace("/etc/hilbridge/hilbridge.env", repo_path("deploy/hilbridge.env").to_str().unwrap());
    std::fs::write(dir.join("hilbridge.service"), unit).unwrap();
    let verified = Command::new("systemd-analyze")
        .args(["verify", "--man=no"])
        .arg(dir.join("hilbridge.service"))
        .output()
        .unwrap();
    let said = text(&verified);
    assert!(verified.status.success() && said.trim().is_empty(), "systemd-analyze verify: {said}");
    std::fs::remove_dir_all(&dir).unwrap();
}
