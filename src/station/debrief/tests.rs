//! The debrief's reading of a recording written here over the shipped UTNRS cab: the list's
//! names, the channels and columns, the marks of one pass, the commands, and what it refuses.

use super::*;
use crate::record::{write_header, write_row};

const CAB: &str = "hw-profiles/utnrs-cab.toml";
const VEHICLE: &str = "hw-profiles/vehicles/utnrs.toml";

fn text(path: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).unwrap()
}

fn cab() -> ChannelMap {
    crate::profile::parse_with(CAB, &text(CAB), Checks::WithoutActuatorBounds).unwrap()
}

fn header(map: &ChannelMap) -> SessionHeader {
    SessionHeader {
        profile: CAB.into(),
        vehicle: VEHICLE.into(),
        rate_hz: 100.0,
        arm_on_start: false,
        integrator: "rk4".into(),
        overrun_fault_streak: 3,
        interfaces: map.buses.iter().map(|_| "vcan0".to_owned()).collect(),
        layout: CycleLayout::new(map),
        first_tick: 0,
        realtime: false,
        profile_text: Some(text(CAB)),
        vehicle_text: Some(text(VEHICLE)),
    }
}

/// An empty folder of this test's own, under a recordings folder.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbridge-debrief-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// 3000 cycles: ready from 1, armed from 101, a fault (emergency stop) at 2001, ready again
/// at 2501; mode zero from 1501 to 1700; the depth going down a centimetre a cycle; the depth
/// gauge reading the depth in feet.
fn write_session(dir: &Path, map: &ChannelMap) {
    let header = header(map);
    let layout = &header.layout;
    let column = |name: &str| layout.column(name).unwrap();
    let mut bytes = Vec::new();
    write_header(&mut bytes, &header).unwrap();
    for tick in 1..=3000u64 {
        let mut row = vec![0.0; layout.width()];
        row[column("tick")] = tick as f64;
        row[column("lifecycle")] = match tick {
            ..=100 => 1.0,
            101..=2000 => 2.0,
            2001..=2500 => 3.0,
            _ => 1.0,
        };
        row[column("error_code")] = if (2001..=2500).contains(&tick) { 20.0 } else { 0.0 };
        row[column("mode")] = if (1501..=1700).contains(&tick) { 2.0 } else { 0.0 };
        row[column("state.down_m")] = tick as f64 / 100.0;
        row[column("output.instrument.depth")] = tick as f64 / 100.0 / 0.3048;
        write_row(&mut bytes, &row).unwrap();
    }
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("cycles.bin"), bytes).unwrap();
    let commands = [
        r#"{"tick":500,"command":"set_current","speed_m_s":0.5,"towards_deg":90.0}"#,
        r#"{"tick":800,"command":"set_failure","index":1}"#,
        r#"{"tick":900,"command":"clear_contacts"}"#,
        r#"{"tick":2001,"command":"emergency_stop"}"#,
    ];
    std::fs::write(dir.join("commands.log"), commands.join("\n") + "\n").unwrap();
}

#[test]
fn a_recording_opens_with_the_live_stations_channels_its_commands_and_its_changes() {
    let folder = scratch("open");
    let map = cab();
    let dir = folder.join("station-20261224T065003Z");
    write_session(&dir, &map);
    let summary = open(&dir, "station-20261224T065003Z", None).unwrap();
    assert_eq!(summary.entry.started.as_deref(), Some("2026-12-24T06:50:03Z"));
    assert_eq!(
        (summary.entry.profile.as_str(), summary.entry.vehicle.as_str()),
        ("utnrs-cab.toml", "utnrs.toml")
    );
    assert_eq!(
        (summary.entry.vehicle_kind, summary.entry.cycles, summary.entry.duration_s),
        (Some("utnrs"), 3000, 30.0)
    );
    assert_eq!((summary.first_tick, summary.last_tick, summary.torn_bytes), (1, 3000, 0));
    assert_eq!(summary.channels.outputs.len(), map.outputs.len());
    assert_eq!(summary.columns.outputs.len(), map.outputs.len());
    let depth = summary.channels.readings.iter().position(|r| r.quantity == "instrument.depth").unwrap();
    assert_eq!(
        summary.columns.readings[depth],
        header(&map).layout.column("output.instrument.depth").unwrap()
    );
    assert!(summary.channels.readings.iter().all(|r| !r.quantity.starts_with("status.")));
    assert!(
        summary.channels.readings.iter().any(|r| r.label.starts_with("control: ")),
        "the trainee's controls"
    );
    let commands: Vec<u64> = summary.commands.iter().map(|c| c.tick).collect();
    assert_eq!(commands, [500, 800, 2001], "the DIS gateway's contact update left out");
    assert_eq!(summary.commands[1].command, Command::SetFailure { index: 1 });
    let marks: Vec<(u64, &str, &str)> =
        summary.marks.iter().map(|m| (m.tick, m.kind, m.text.as_str())).collect();
    assert_eq!(
        marks,
        [
            (1, "lifecycle", "ready"),
            (101, "lifecycle", "armed"),
            (1501, "mode", "mode zero"),
            (1701, "mode", "mode normal"),
            (2001, "lifecycle", "fault 20: emergency stop"),
            (2501, "lifecycle", "ready"),
        ]
    );
    assert_eq!(summary.overview.tick.len(), 1000, "3000 rows, a point every third");
    assert_eq!((summary.overview.tick[1], summary.overview.depth_m[1]), (4, 0.04));
    assert!(summary.error_codes.iter().any(|e| e.value == 20.0 && e.name == "emergency stop"));
}

#[test]
fn the_list_names_each_by_date_profile_and_vehicle_newest_first_and_says_why_one_cannot_play() {
    let folder = scratch("list");
    let map = cab();
    write_session(&folder.join("station-20261223T170512Z"), &map);
    write_session(&folder.join("station-20261224T065003Z"), &map);
    std::fs::create_dir_all(folder.join("broken")).unwrap();
    std::fs::write(folder.join("broken/cycles.bin"), "not a recording\n").unwrap();
    std::fs::create_dir_all(folder.join("empty")).unwrap();
    let now = folder.join("station-20261224T065003Z");
    let list = entries(&folder, Some(&now));
    let names: Vec<&str> = list.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        ["broken", "station-20261224T065003Z", "station-20261223T170512Z"],
        "by date: the broken one's is its file's, written now"
    );
    assert!(list[1].recording_now && !list[2].recording_now);
    assert_eq!((list[2].profile.as_str(), list[2].vehicle_kind), ("utnrs-cab.toml", Some("utnrs")));
    let broken = list[0].error.as_deref().unwrap();
    assert!(broken.contains("broken/cycles.bin: not a hilbridge cycle record"), "{broken}");
    assert!(list[0].started.is_some());
    assert!(entries(&folder.join("nowhere"), None).is_empty());
}

#[test]
fn only_a_plain_name_of_a_folder_there_is_opened() {
    let folder = scratch("names");
    std::fs::create_dir_all(folder.join("station-1")).unwrap();
    std::fs::write(folder.join("file"), "").unwrap();
    std::os::unix::fs::symlink("/tmp", folder.join("link")).unwrap();
    assert_eq!(folder_of(&folder, "station-1").unwrap(), folder.join("station-1"));
    for name in ["", "..", ".hidden", "../etc", "a/b", "file", "link", "missing", "a\nb"] {
        let error = folder_of(&folder, name).unwrap_err();
        assert!(
            error.starts_with(&format!("no recording {name:?} in ")) && error.contains("GET /api/recordings"),
            "{error}"
        );
    }
}

#[test]
fn a_recording_without_its_profiles_or_with_other_columns_is_refused_with_a_hint() {
    let folder = scratch("refused");
    let map = cab();
    let old = folder.join("old");
    std::fs::create_dir_all(&old).unwrap();
    let mut bytes = Vec::new();
    write_header(&mut bytes, &SessionHeader { profile_text: None, ..header(&map) }).unwrap();
    std::fs::write(old.join("cycles.bin"), &bytes).unwrap();
    let error = open(&old, "old", None).unwrap_err();
    assert!(error.contains("kept no profile texts") && error.contains("hilbridge plot"), "{error}");
    let shifted = folder.join("shifted");
    std::fs::create_dir_all(&shifted).unwrap();
    let mut wrong = header(&map);
    wrong.layout.columns.push("output.extra".into());
    let mut bytes = Vec::new();
    write_header(&mut bytes, &wrong).unwrap();
    std::fs::write(shifted.join("cycles.bin"), &bytes).unwrap();
    let error = open(&shifted, "shifted", None).unwrap_err();
    assert!(error.contains("its columns are not those of the profile it kept"), "{error}");
}

#[test]
fn a_folders_date_is_read_from_the_stations_names_and_run_record_intos() {
    let when = |name: &str| dated_name(name).map(|at| humantime::format_rfc3339_seconds(at).to_string());
    assert_eq!(when("station-20261224T065003Z").as_deref(), Some("2026-12-24T06:50:03Z"));
    assert_eq!(when("utnrs-cab-20261223T175500Z-2").as_deref(), Some("2026-12-23T17:55:00Z"));
    assert_eq!(when("session"), None);
    assert_eq!(when("station-20261399T065003Z"), None, "no 99th day of a 13th month");
}
