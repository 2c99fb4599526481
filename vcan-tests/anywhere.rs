//! The binary away from its checkout: shipped profiles by name from any directory, and a
//! recording that replays wherever it is, with the texts it ran with.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::repo_path;

fn hilbridge_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hilbridge")).args(args).current_dir(dir).output().expect("runs")
}

fn said(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

/// An empty directory of its own, outside the checkout.
fn empty_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbridge-anywhere-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn demo_map_show_sim_run_and_replay_work_from_an_unrelated_directory() {
    let here = empty_dir("quickstart");
    let demo =
        hilbridge_in(&here, &["demo", "--vehicle", "sub300", "--duration-s", "2", "--record", "session"]);
    assert!(demo.status.success(), "{}", said(&demo));
    assert!(said(&demo).contains("demo: "), "{}", said(&demo));
    let show = hilbridge_in(&here, &["map", "show", "sub300"]);
    assert!(show.status.success(), "{}", said(&show));
    assert!(
        said(&show).starts_with("profile sub300-console (hw-profiles/sub300-console.toml)"),
        "{}",
        said(&show)
    );
    let sim = hilbridge_in(&here, &["sim", "run", "main-ballast-dive", "-o", "dive.csv"]);
    assert!(sim.status.success(), "{}", said(&sim));
    assert!(here.join("dive.csv").is_file());
    let elsewhere = empty_dir("elsewhere");
    let session = here.join("session");
    let replay = hilbridge_in(&elsewhere, &["replay", session.to_str().unwrap()]);
    assert!(replay.status.success(), "{}", said(&replay));
    assert!(said(&replay).contains("every cycle row identical to the recording"), "{}", said(&replay));
    for dir in [here, elsewhere] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn an_unknown_shipped_name_says_which_names_there_are() {
    let here = empty_dir("unknown");
    let out = hilbridge_in(&here, &["map", "show", "nosuch"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(said(&out).contains("utnrs-cab, sub300-console"), "{}", said(&out));
    let out = hilbridge_in(&here, &["demo", "--vehicle", "nosuch"]);
    assert!(said(&out).contains("utnrs, sub300, bluerov2, npsauv"), "{}", said(&out));
    std::fs::remove_dir_all(here).unwrap();
}

/// The recording keeps the profile and vehicle texts it ran with: the profile edited (or
/// deleted) afterwards does not change what replays.
#[test]
fn a_recording_replays_with_the_texts_it_ran_with_after_its_profile_is_edited_or_gone() {
    let here = empty_dir("kept");
    let profile = here.join("cab.toml");
    std::fs::copy(repo_path("hw-profiles/utnrs-cab.toml"), &profile).unwrap();
    let demo =
        hilbridge_in(&here, &["demo", "--profile", "cab.toml", "--duration-s", "2", "--record", "session"]);
    assert!(demo.status.success(), "{}", said(&demo));
    let edited = std::fs::read_to_string(&profile).unwrap().replace("rate_hz = 100", "rate_hz = 50");
    std::fs::write(&profile, edited).unwrap();
    let replay = hilbridge_in(&here, &["replay", "session"]);
    assert!(said(&replay).contains("every cycle row identical to the recording"), "{}", said(&replay));
    std::fs::remove_file(&profile).unwrap();
    let replay = hilbridge_in(&here, &["replay", "session"]);
    assert!(said(&replay).contains("every cycle row identical to the recording"), "{}", said(&replay));
    let given = hilbridge_in(&here, &["replay", "session", "--profile", "sub300-console"]);
    assert!(!given.status.success(), "a profile given replaces the kept one: {}", said(&given));
    std::fs::remove_dir_all(here).unwrap();
}

#[test]
fn completions_and_the_manual_page_name_every_command() {
    let here = empty_dir("completions");
    for shell in ["bash", "zsh", "fish"] {
        let out = hilbridge_in(&here, &["completions", shell]);
        assert!(out.status.success(), "{shell}: {}", said(&out));
        let script = String::from_utf8(out.stdout).unwrap();
        for command in ["demo", "replay", "monitor", "import-dbc", "completions"] {
            assert!(script.contains(command), "{shell} completes {command}");
        }
    }
    let bash = hilbridge_in(&here, &["completions", "bash"]);
    std::fs::write(here.join("hilbridge.bash"), &bash.stdout).unwrap();
    let syntax = Command::new("bash").arg("-n").arg(here.join("hilbridge.bash")).status().unwrap();
    assert!(syntax.success(), "the bash script parses");
    let full = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args(["completions", "zsh"])
        .stdout(std::fs::File::create("/dev/full").unwrap())
        .output()
        .unwrap();
    assert_eq!(full.status.code(), Some(2), "a full stdout is an error, not a panic: {}", said(&full));
    assert!(said(&full).contains("error: no space left on device"), "{}", said(&full));
    let man = hilbridge_in(&here, &["man"]);
    let page = String::from_utf8(man.stdout).unwrap();
    assert!(page.contains(".TH hilbridge 1"), "{page}");
    for command in ["map", "bus", "demo", "run", "replay", "plot", "monitor"] {
        assert!(page.contains(&format!("hilbridge\\-{command}")), "the page names {command}");
    }
    std::fs::remove_dir_all(here).unwrap();
}

/// `bus dump` with candump's idioms on the cross-process bus (pinned to `lo`): a filter after
/// the comma, `-t z`, `-l FILE` in candump's log format, `-n`.
#[test]
fn bus_dump_filters_stamps_from_zero_and_logs_as_candump_does() {
    let here = empty_dir("dump");
    let port = 45_000 + (std::process::id() % 1000) as u16;
    let bus = format!("udp:239.74.163.2:{port}");
    let mut dump = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args(["bus", "dump", &format!("{bus},123:7FF,7FE:7FF"), "-t", "z", "-l", "dump.log", "-T", "1500"])
        .current_dir(&here)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(dump.stdout.take().unwrap()));
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        while let Some(Ok(line)) = lines.next() {
            let _ = tx.send(line);
        }
    });
    let first = (0..100).find_map(|_| {
        hilbridge_in(&here, &["bus", "send", &bus, "7FE#01"]);
        rx.recv_timeout(std::time::Duration::from_millis(100)).ok()
    });
    let first = first.expect("bus dump heard the marker");
    assert_eq!(first, format!("(000.000000) udp{port} 7FE#01"));
    let send = hilbridge_in(&here, &["bus", "send", &bus, "124#02", "123#03", "00000123#04"]);
    assert!(send.status.success(), "{}", said(&send));
    assert!(dump.wait().unwrap().success(), "ends 1.5 s after the last frame");
    let rest: Vec<String> = rx.try_iter().filter(|l| !l.ends_with("7FE#01")).collect();
    let frames: Vec<&str> = rest.iter().map(|l| l.split_whitespace().nth(2).unwrap()).collect();
    assert_eq!(frames, ["123#03", "00000123#04"], "124 filtered out");
    assert!(rest.iter().all(|l| l.starts_with("(000.")), "{rest:?}");
    let log = std::fs::read_to_string(here.join("dump.log")).unwrap();
    let logged: Vec<String> = log
        .lines()
        .map(|line| hilbridge::candump::parse_line(line).unwrap().unwrap())
        .inspect(|parsed| assert!(parsed.timestamp.unwrap().secs > 1_700_000_000, "absolute"))
        .map(|parsed| parsed.frame.to_string())
        .filter(|frame| frame != "7FE#01")
        .collect();
    assert_eq!(logged, ["123#03", "00000123#04"]);
    let again = hilbridge_in(&here, &["bus", "dump", &bus, "-l", "dump.log", "-n", "1"]);
    assert_eq!(again.status.code(), Some(2), "an existing log is kept: {}", said(&again));
    std::fs::remove_dir_all(here).unwrap();
}

/// On a machine without kernel CAN (or without the interface) the error says what to do:
/// load the modules and make a vcan, or use the udp transport (issue 41, item 20).
#[test]
fn a_box_without_can_is_told_how_to_get_a_bus() {
    let here = empty_dir("nocan");
    for args in [&["bus", "dump", "vcan7", "-n", "1"][..], &["bus", "send", "vcan7", "123#01"]] {
        let out = hilbridge_in(&here, args);
        let said = said(&out);
        assert_eq!(out.status.code(), Some(2), "{said}");
        assert!(!said.contains("scripts/"), "no pointer into a checkout the user may not have: {said}");
        if said.contains("this kernel has no CAN support") {
            assert!(
                said.contains("sudo modprobe can can-raw vcan") && said.contains("`--bus NAME=udp`"),
                "{said}"
            );
        } else {
            assert!(said.contains("sudo ip link add vcan7 type vcan"), "{said}");
        }
    }
    std::fs::remove_dir_all(here).unwrap();
}
