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
