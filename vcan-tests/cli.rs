//! `hilbridge map ...` as a technician runs it: exit codes and output asserted on the shipped
//! profiles, including a decode of what encode produced and candump output on stdin.

use std::io::Write;
use std::process::{Command, Output, Stdio};

use crate::repo_path;

const UTNRS: &str = "hw-profiles/utnrs-cab.toml";

fn hilbridge(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args(args)
        .current_dir(repo_path(""))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the hilbridge binary runs");
    let mut input = child.stdin.take().unwrap();
    input.write_all(stdin.unwrap_or("").as_bytes()).unwrap();
    drop(input);
    child.wait_with_output().unwrap()
}

fn stdout(output: &Output) -> String {
    String::from_utf8(output.stdout.clone()).unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8(output.stderr.clone()).unwrap()
}

#[test]
fn check_accepts_the_shipped_profiles() {
    let out = hilbridge(&["map", "check", UTNRS, "hw-profiles/sub300-console.toml"], None);
    assert!(out.status.success(), "{}", stdout(&out));
    assert_eq!(
        stdout(&out),
        "ok: hw-profiles/utnrs-cab.toml (3 buses, 15 messages, 72 signals, 70 channels)\n\
         ok: hw-profiles/sub300-console.toml (2 buses, 7 messages, 32 signals, 31 channels, a scene of 1 model (544 triangles))\n"
    );
}

#[test]
fn check_lists_every_error_and_exits_1() {
    let broken = "vcan-tests/fixtures/broken-profiles/several-errors.toml";
    let out = hilbridge(&["map", "check", UTNRS, broken], None);
    assert_eq!(out.status.code(), Some(1));
    let text = stdout(&out);
    assert!(text.starts_with("ok: hw-profiles/utnrs-cab.toml"), "{text}");
    assert_eq!(text.matches(&format!("{broken}:")).count(), 3, "{text}");
    assert!(text.ends_with(&format!("3 error(s) in {broken}\n")), "{text}");
}

#[test]
fn show_draws_the_layout_with_msb_and_lsb() {
    let out = hilbridge(&["map", "show", UTNRS], None);
    assert!(out.status.success());
    let text = stdout(&out);
    assert!(
        text.contains("message instructor_analog id 0x130 (standard), dlc 8, from rig, stale after 250 ms")
    );
    assert!(
        text.contains(
            "    c   altitude                39   16 motorola unsigned   39   40        0.1          0  ft"
        ),
        "{text}"
    );
    assert!(text.contains("     byte  4 | C | c | c | c | c | c | c | c |"));
    assert!(text.contains("     byte  5 | c | c | c | c | c | c | c |c. |"));
    assert!(text.contains("→ helm.rudder [deg] analog input: table raw→eng [205→-90, 1100→-45, 2048→0, 2990→45, 3890→90], deadband 1, critical, safe 0"));
    assert!(
        text.contains("→ instrument.depth [ft] output: eng 0..9000 → raw 0..65535, neutral 0, slew 600/s")
    );
}

#[test]
fn show_json_is_machine_readable() {
    let out = hilbridge(&["map", "show", "--json", UTNRS], None);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["name"], "utnrs-cab");
    assert_eq!(json["messages"].as_array().unwrap().len(), 15);
    assert_eq!(json["analogs"][0]["role"], "throttle.main");
    assert_eq!(json["signals"][4]["codec"]["layout"]["start_bit"], 48);
}

#[test]
fn encode_writes_bit_exact_frames() {
    let out = hilbridge(
        &[
            "map",
            "encode",
            UTNRS,
            "helm.rudder=45",
            "throttle.main=-1",
            "console.zero_mode=true",
            "instrument.depth=9000",
            "motion.pitch=-5.5",
        ],
        None,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(stdout(&out), "110#000080000880B80B\n120#001C\n200#FFFF008000000000\n301#0000FDDA0000\n");
}

#[test]
fn decode_reads_what_encode_wrote() {
    let encoded = stdout(&hilbridge(
        &[
            "map",
            "encode",
            UTNRS,
            "helm.bow_angle=30",
            "ballast.drop_weight_2=1",
            "instrument.depth_rate=-30",
        ],
        None,
    ));
    let out = hilbridge(&["map", "decode", UTNRS], Some(&encoded));
    assert!(out.status.success());
    let text = stdout(&out);
    assert!(
        text.contains(
            "bow_angle            raw 0x546  value 1350 counts  → helm.bow_angle = 29.992591677984933 deg"
        ),
        "{text}"
    );
    assert!(
        text.contains("drop_weight_2        raw 0x1  value 1  → ballast.drop_weight_2 = active"),
        "{text}"
    );
    assert!(
        text.contains("depth_rate           raw 0x4000  value 16384  → instrument.depth_rate = -30 ft/min"),
        "{text}"
    );
    assert!(stderr(&out).contains("3 decoded, 0 unknown id, 0 not fitting the map, 0 unreadable line(s)"));
}

#[test]
fn decode_takes_every_candump_style_and_reports_what_does_not_fit() {
    let input = "(1700000000.123456) vcan0 130#00000000177000\n\
                 (1700000000.123456789)  can1 131#05 R\n\
                 \x20 vcan0  120   [2]  FF 1F\n\
                 \x20 vcan0  7FF   [1]  00\n\
                 vcan0 110#00\n\
                 not a frame\n";
    let out = hilbridge(&["map", "decode", UTNRS], Some(input));
    assert!(out.status.success());
    let text = stdout(&out);
    assert!(
        text.contains("(1700000000.123456) vcan0 130#00000000177000  instructor_analog (cab, from rig)"),
        "{text}"
    );
    assert!(text.contains("  length 7 does not fit dlc 8 (counted, not decoded)"), "{text}");
    assert!(
        text.contains(
            "fail_athwartship_thruster raw 0x0  value 0  → instructor.fail_athwartship_thruster = inactive"
        ),
        "{text}"
    );
    assert!(text.contains("arm                  raw 0x1  value 1  → console.arm = inactive"), "{text}");
    assert!(text.contains("vcan0 7FF#00  unknown id 0x7FF (not in the map)"), "{text}");
    assert!(
        text.contains("vcan0 110#00  daq_analog_a (cab, from rig)\n  length 1 does not fit dlc 8"),
        "{text}"
    );
    let errors = stderr(&out);
    assert!(errors.contains("line 6: cannot read frame 'not a frame'"), "{errors}");
    assert!(
        errors.contains("2 decoded, 1 unknown id, 2 not fitting the map, 1 unreadable line(s)"),
        "{errors}"
    );
}

#[test]
fn typos_are_errors_with_hints() {
    let out = hilbridge(&["map", "encode", UTNRS, "helm.rudr=3"], None);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "error: no role or signal 'helm.rudr' in hw-profiles/utnrs-cab.toml (hint: closest: helm.rudder, helm.stern_angle, helm.bow_angle)\n"
    );
    let out = hilbridge(&["map", "decode", "--only-bus", "cabb", UTNRS, "110#00"], None);
    assert_eq!(
        stderr(&out),
        "error: no bus 'cabb' in hw-profiles/utnrs-cab.toml (hint: known buses: cab, panel, motion)\n"
    );
    let old = hilbridge(&["map", "decode", "--bus", "cabb", UTNRS, "110#00"], None);
    assert_eq!(
        stderr(&old),
        "warning: map decode --bus is deprecated, use --only-bus (--bus means NAME=TRANSPORT in run, demo and monitor)\nerror: no bus 'cabb' in hw-profiles/utnrs-cab.toml (hint: known buses: cab, panel, motion)\n"
    );
}

#[test]
fn motion_check_reports_the_workspace_of_the_cab_hexapod() {
    let out = hilbridge(&["motion", "check", UTNRS], None);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("  surge configured -0.24..0.24 m, reachable -1.5288..1.5168 (leg 1 at its maximum, leg 3 at its maximum)"), "{text}");
    assert!(
        text.contains("100000 random combined poses in the configured ranges: 99.868 % reachable"),
        "{text}"
    );
    assert!(!text.contains("NOT all reachable"), "{text}");
    assert!(
        text.contains("  pitch configured -20..20 deg, reachable -32.2..44.4 (leg 1 platform joint angle, leg 4 platform joint angle)"),
        "both ends of every leg are checked: the platform's joints stop its pitch, never upside down: {text}"
    );
    assert!(text.contains("reachable throughout: 78.8 % of each configured range"), "{text}");
}

#[test]
fn motion_response_shows_the_onset_cue_and_the_sustained_tilt() {
    let dir = std::env::temp_dir().join(format!("hilbridge-motion-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("response.svg");
    let out =
        hilbridge(&["motion", "response", UTNRS, "--step", "surge=1.0", "-o", svg.to_str().unwrap()], None);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.starts_with("washout response to a step of surge = 1 m/s² (30 s at 100 Hz):"), "{text}");
    assert!(
        text.contains("  surge peak 0.516364 m at 2.73 s, final 0.016714 m; platform peak 0.189141 m"),
        "{text}"
    );
    assert!(
        text.contains("  pitch peak 6.106815 deg at 3.55 s, final 5.852717 deg; platform peak 6.106654"),
        "{text}"
    );
    let chart = std::fs::read_to_string(&svg).unwrap();
    assert!(chart.contains("motion.surge [m]") && chart.contains("input [m/s²]"));
    assert!(
        chart.contains("motion.surge (platform) [m]"),
        "the platform's pose is charted beside the washout's"
    );
    let two = hilbridge(&["motion", "response", UTNRS, "--step", "surge=2"], None);
    assert!(two.status.success(), "{}", stderr(&two));
    let (text, warning) = (stdout(&two), stderr(&two));
    let platform_peak: f64 = text
        .lines()
        .find(|l| l.starts_with("  surge"))
        .and_then(|l| l.split("platform peak ").nth(1))
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no platform peak in {text}"));
    assert!(platform_peak <= 0.24, "the platform stays inside the ±0.24 m axis: {platform_peak}");
    assert!(
        warning.starts_with(
            "warning: the washout moves surge to 0.935976 m at 2.73 s, beyond the range the platform reaches \
             throughout, -0.189141..0.189141 m (78.8 % of the configured -0.24..0.24): the platform stops at 0.189141 m"
        ),
        "{warning}"
    );
    assert!(!warning.contains("pitch"), "pitch stays inside its range: {warning}");
    std::fs::remove_dir_all(dir).unwrap();
    let bad = hilbridge(&["motion", "response", UTNRS, "--step", "surgee=1"], None);
    assert_eq!(
        stderr(&bad),
        "error: --step surgee: no such axis (hint: surge, sway, heave, roll, pitch, yaw)\n"
    );
}

#[test]
fn decode_shows_only_the_signals_of_the_active_multiplexer_value() {
    let profile = "vcan-tests/fixtures/dbc/daq-profile.toml";
    let out = hilbridge(&["map", "decode", profile, "120#0110270000000000", "121#4004000000000000"], None);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("page                 raw 0x01  value 1 \"trim\""), "{text}");
    assert!(
        text.contains("trim_pitch           raw 0x2710  value 100 deg  → helm.stern_angle = 30 deg"),
        "{text}"
    );
    assert!(!text.contains("ballast_fwd") && !text.contains("lamp_test"), "other pages hidden: {text}");
    assert!(text.contains("sub                  raw 0x4  value 4") && text.contains("knob_b"), "{text}");
    assert!(!text.contains("knob_a"), "extended multiplexing: sub 4 selects knob_b only: {text}");
}

#[test]
fn import_dbc_writes_a_profile_that_checks_and_export_dbc_writes_the_dbc_back() {
    let dir = std::env::temp_dir().join(format!("hilbridge-dbc-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (profile, exported) = (dir.join("daq.toml"), dir.join("daq.dbc"));
    let out = hilbridge(
        &[
            "map",
            "import-dbc",
            "vcan-tests/fixtures/dbc/quirks.dbc.in",
            "--assign-bus",
            "daq",
            "-o",
            profile.to_str().unwrap(),
        ],
        None,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let warnings = stderr(&out);
    assert!(
        warnings.contains("quirks.dbc.in:9: message big_standard_id: id 4660 (0x1234) is above 0x7FF"),
        "{warnings}"
    );
    let check = hilbridge(&["map", "check", profile.to_str().unwrap()], None);
    assert!(stdout(&check).contains("(1 buses, 2 messages, 2 signals, 0 channels)"), "{}", stdout(&check));
    let out =
        hilbridge(&["map", "export-dbc", profile.to_str().unwrap(), "-o", exported.to_str().unwrap()], None);
    assert!(out.status.success(), "{}", stderr(&out));
    let dbc = std::fs::read_to_string(&exported).unwrap();
    assert!(dbc.contains(&format!("BO_ {} big_standard_id: 2 RIG", 0x1234u32 | 1 << 31)), "{dbc}");
    let missing =
        hilbridge(&["map", "import-dbc", "vcan-tests/fixtures/dbc/rig-daq.dbc", "--messages", "nope"], None);
    assert!(!missing.status.success());
    assert!(
        stderr(&missing).contains("no message nope (hint: it has daq_analog, daq_status_ext"),
        "{}",
        stderr(&missing)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn import_eds_writes_a_drives_profile_that_checks_and_names_what_it_did_not_read() {
    let dir = std::env::temp_dir().join(format!("hilbridge-eds-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let profile = dir.join("leg.toml");
    let eds = "vcan-tests/fixtures/canopen/leg-drive.eds";
    let args = ["map", "import-eds", eds, "--node-id", "11", "--assign-bus", "motion", "--name", "leg_1"];
    let out = hilbridge(&[&args[..], &["-o", profile.to_str().unwrap()]].concat(), None);
    assert!(out.status.success(), "{}", stderr(&out));
    let warnings = stderr(&out);
    assert!(!warnings.contains("2000"), "its compact tuning table is read: {warnings}");
    assert!(
        warnings.contains("leg-drive.eds:161: section [M1Tuning] is not one the bridge reads"),
        "{warnings}"
    );
    let text = std::fs::read_to_string(&profile).unwrap();
    for line in [
        "id = 0x18B",
        "id = 0x20B",
        "kind = \"drive\"",
        "rejoin_velocity_counts_per_s = 250000.0",
        "heartbeat_ms = 50",
    ] {
        assert!(text.contains(line), "{line} in\n{text}");
    }
    let check = hilbridge(&["map", "check", profile.to_str().unwrap()], None);
    assert!(stdout(&check).contains("(1 buses, 2 messages, 4 signals, 0 channels)"), "{}", stdout(&check));
    let again = hilbridge(&[&args[..], &["-o", profile.to_str().unwrap()]].concat(), None);
    assert!(!again.status.success(), "an existing output is kept without --force");
    let onto_input = hilbridge(&[&args[..], &["-o", eds]].concat(), None);
    assert!(!onto_input.status.success(), "the EDS is never overwritten");
    assert!(std::fs::read_to_string(eds).unwrap().starts_with("; A CiA 402 servo drive's EDS"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn import_of_a_missing_file_or_of_dev_zero_names_the_file_once_and_reads_no_more_than_a_config() {
    let import = |file: &str, command: &str| match command {
        "import-eds" => hilbridge(&["map", command, file, "--node-id", "3"], None),
        _ => hilbridge(&["map", command, file], None),
    };
    for command in ["import-eds", "import-dbc"] {
        assert_eq!(
            stderr(&import("no-such.file", command)).trim(),
            "error: cannot read no-such.file: no such file or directory (os error 2)",
            "{command}"
        );
        let zero = stderr(&import("/dev/zero", command));
        assert!(
            zero.contains("cannot read /dev/zero: it is larger than 16 MiB: not a config file"),
            "{command}: {zero}"
        );
    }
}

#[test]
fn a_recorded_demo_replays_exactly_plots_its_channels_and_a_tampered_recording_is_refused() {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-record-{}", std::process::id()));
    let record = dir.to_str().unwrap();
    let demo = hilbridge(&["demo", "--duration-s", "4", "--record", record], None);
    assert!(demo.status.success(), "{}", stderr(&demo));
    let replay = hilbridge(&["replay", record], None);
    assert!(replay.status.success(), "{}{}", stdout(&replay), stderr(&replay));
    assert!(stdout(&replay).contains("every cycle row identical to the recording"), "{}", stdout(&replay));
    let text = std::fs::read_to_string(UTNRS).unwrap();
    let slow_legs = text.replace("leg_velocity_max_m_s = 1.0", "leg_velocity_max_m_s = 0.5");
    let bad_deadband = slow_legs.replacen("deadband = 0.05", "deadband = nan", 1);
    for (name, text) in [("slow-legs.toml", &slow_legs), ("two-errors.toml", &bad_deadband)] {
        let profile = dir.join(name);
        std::fs::write(&profile, text).unwrap();
        let refused = hilbridge(&["replay", record, "--profile", profile.to_str().unwrap()], None);
        assert!(!refused.status.success(), "{name}: {}", stdout(&refused));
        assert!(!stdout(&refused).contains("identical"), "{name}: no verdict on a refused profile");
        assert!(
            stderr(&refused).contains("motion.platform.leg_velocity_max_m_s = 0.5: the motion axes' limits can drive an actuator at 0.975 m/s"),
            "{name}: the actuator bound, checked beside the replay: {}",
            stderr(&refused)
        );
    }
    let refused =
        hilbridge(&["replay", record, "--profile", dir.join("two-errors.toml").to_str().unwrap()], None);
    assert!(stderr(&refused).contains("deadband"), "every error of the profile: {}", stderr(&refused));

    let chart = dir.join("chart.svg");
    let plot = hilbridge(
        &[
            "plot",
            record,
            "--channels",
            "output.instrument.depth,axis.motion.pitch,lifecycle",
            "-o",
            chart.to_str().unwrap(),
        ],
        None,
    );
    assert!(plot.status.success(), "{}", stderr(&plot));
    let svg = std::fs::read_to_string(&chart).unwrap();
    for channel in ["output.instrument.depth", "axis.motion.pitch", "lifecycle"] {
        assert!(svg.contains(channel), "the chart names {channel}");
    }
    let log = dir.join("bus.log");
    let plot = hilbridge(
        &[
            "plot",
            log.to_str().unwrap(),
            "--profile",
            UTNRS,
            "--channels",
            "instrument.depth,motion.pitch",
            "-o",
            chart.to_str().unwrap(),
            "--force",
        ],
        None,
    );
    assert!(plot.status.success(), "{}", stderr(&plot));
    assert!(std::fs::read_to_string(&chart).unwrap().contains("instrument.depth"));
    let png = dir.join("chart.png");
    let plot = hilbridge(
        &["plot", record, "--channels", "output.instrument.depth,lifecycle", "-o", png.to_str().unwrap()],
        None,
    );
    assert!(plot.status.success(), "{}", stderr(&plot));
    let image = std::fs::read(&png).unwrap();
    assert_eq!(&image[..8], b"\x89PNG\r\n\x1a\n", "a PNG file");
    assert_eq!(&image[16..24], [0, 0, 4, 76, 0, 0, 1, 44], "1100 x 300 pixels: two strips");
    let bad = hilbridge(&["plot", record, "--channels", "lifecycle", "-o", "chart.jpg"], None);
    assert!(stderr(&bad).contains("charts are written as SVG or PNG, not 'jpg'"), "{}", stderr(&bad));

    let cycles = dir.join("cycles.bin");
    let mut bytes = std::fs::read(&cycles).unwrap();
    let last = bytes.len() - 3;
    bytes[last] ^= 0x10;
    std::fs::write(&cycles, bytes).unwrap();
    let tampered = hilbridge(&["replay", record], None);
    assert_eq!(tampered.status.code(), Some(1), "{}", stdout(&tampered));
    assert!(stdout(&tampered).starts_with("first difference: cycle "), "{}", stdout(&tampered));
    let missing = hilbridge(&["replay", "hw-profiles"], None);
    assert!(
        stderr(&missing).contains(
            "has no cycles.bin (hint: replay checks a directory written by `hilbridge run --record DIR`"
        ),
        "{}",
        stderr(&missing)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_sub300_demo_flies_records_and_replays_exactly_and_a_mismatched_vehicle_is_refused() {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-sub300-{}", std::process::id()));
    let record = dir.to_str().unwrap();
    let demo = hilbridge(&["demo", "--vehicle", "sub300", "--duration-s", "6", "--record", record], None);
    assert!(demo.status.success(), "{}", stderr(&demo));
    let panel = stdout(&demo);
    assert!(panel.starts_with("demo: the SUB 300 console on an in-process bus"), "{panel}");
    let depths: Vec<f64> = panel
        .lines()
        .filter_map(|l| l.split("depth m ").nth(1)?.split_whitespace().next()?.parse().ok())
        .collect();
    assert!(
        depths.iter().any(|d| (d - 50.0).abs() < 0.15),
        "the depth display reaches the 50 m initial condition once armed: {panel}"
    );
    let replay = hilbridge(&["replay", record], None);
    assert!(replay.status.success(), "{}{}", stdout(&replay), stderr(&replay));
    assert!(stdout(&replay).contains("every cycle row identical to the recording"), "{}", stdout(&replay));
    std::fs::remove_dir_all(&dir).unwrap();

    let mixed = hilbridge(
        &[
            "run",
            "--profile",
            "hw-profiles/sub300-console.toml",
            "--vehicle",
            "utnrs",
            "--bus",
            "console=virtual:a",
            "--bus",
            "displays=virtual:b",
        ],
        None,
    );
    assert!(!mixed.status.success());
    let error = stderr(&mixed);
    assert!(
        error.contains("hw-profiles/vehicles/utnrs.toml: the vehicle does not give rov.thruster_rpm_1, rov.thruster_rpm_2"),
        "{error}"
    );
    assert!(error.contains("(hint: a console profile runs with its own vehicle"), "{error}");
}

/// Recordings made by `demo --record` before the rig library (commit bd454bf), kept as fixtures
/// with the console profiles they ran with (before the status frame's real-time flag): every
/// later change to the runtime must still replay them bit for bit.
#[test]
fn recordings_made_before_the_rig_library_replay_bit_for_bit() {
    for (dir, profile, cycles) in
        [("utnrs-demo-v1", "utnrs-cab.toml", 750), ("sub300-demo-v1", "sub300-console.toml", 952)]
    {
        let path = format!("vcan-tests/fixtures/recordings/{dir}");
        let profile = format!("{path}/{profile}");
        let out = hilbridge(&["replay", &path, "--profile", &profile], None);
        let text = stdout(&out);
        assert!(out.status.success(), "{dir}: {text}{}", stderr(&out));
        assert!(text.starts_with(&format!("replayed {cycles} cycles")), "{dir}: {text}");
        assert!(text.contains("every cycle row identical to the recording"), "{dir}: {text}");
    }
}

/// The third vehicle flies from the SUB 300 console through the same CLI, no line of `cli/`
/// or `cycle/` naming it: the demo dives it from its 5 m start on the Z thumbwheel, and its
/// recording replays bit for bit.
#[test]
fn the_bluerov2_demo_flies_from_the_sub300_console_and_replays_exactly() {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-bluerov2-{}", std::process::id()));
    let record = dir.to_str().unwrap();
    let demo = hilbridge(&["demo", "--vehicle", "bluerov2", "--duration-s", "42", "--record", record], None);
    assert!(demo.status.success(), "{}", stderr(&demo));
    let panel = stdout(&demo);
    let reading = |label: &str| -> Vec<f64> {
        panel.lines().filter_map(|l| l.split(label).nth(1)?.split_whitespace().next()?.parse().ok()).collect()
    };
    let depths = reading("depth m ");
    assert!(depths.iter().any(|d| (d - 5.0).abs() < 0.05), "held at its 5 m start: {panel}");
    assert!(depths.iter().any(|d| *d > 8.0), "dived on the Z thumbwheel: {panel}");
    let headings = reading("heading° ");
    assert!(headings.iter().any(|h| (h - 90.0).abs() < 1.0), "turned to 090: {panel}");
    let replay = hilbridge(&["replay", record], None);
    assert!(replay.status.success(), "{}{}", stdout(&replay), stderr(&replay));
    assert!(stdout(&replay).contains("every cycle row identical to the recording"), "{}", stdout(&replay));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A fourth vehicle, of the standard equations, flies from the UTNRS cab through the same CLI:
/// `demo --vehicle npsauv` dives it on the stern planes and turns it to starboard at full
/// rudder, and its recording replays bit for bit.
#[test]
fn the_npsauv_demo_flies_from_the_utnrs_cab_and_replays_exactly() {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-npsauv-{}", std::process::id()));
    let record = dir.to_str().unwrap();
    let demo = hilbridge(&["demo", "--vehicle", "npsauv", "--duration-s", "45", "--record", record], None);
    assert!(demo.status.success(), "{}", stderr(&demo));
    let panel = stdout(&demo);
    let reading = |label: &str| -> Vec<f64> {
        panel.lines().filter_map(|l| l.split(label).nth(1)?.split_whitespace().next()?.parse().ok()).collect()
    };
    let depths = reading("depth ft ");
    assert!(depths.iter().any(|d| (d - 98.4).abs() < 0.3), "at its 30 m start: {panel}");
    assert!(depths.iter().any(|d| *d > 100.0), "dived on the stern planes: {panel}");
    let speeds = reading("speed kn ");
    assert!(speeds.iter().any(|s| (s - 3.7).abs() < 0.15), "self-propelled at 1500 rpm, 3.66 kn: {panel}");
    let headings = reading("heading° ");
    assert!(headings.iter().any(|h| (60.0..120.0).contains(h)), "turned to starboard: {panel}");
    let replay = hilbridge(&["replay", record], None);
    assert!(replay.status.success(), "{}{}", stdout(&replay), stderr(&replay));
    assert!(stdout(&replay).contains("every cycle row identical to the recording"), "{}", stdout(&replay));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `demo | head -1`: the reader goes after the first line; the demo neither panics nor faults,
/// its console plays on to the end, and it exits 0 (a closed stdout is a quiet exit).
#[test]
fn demo_piped_into_head_ends_quietly_without_a_fault() {
    use std::io::BufRead;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args(["demo", "--duration-s", "4"])
        .current_dir(crate::repo_path(""))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
    assert!(first.starts_with("demo: the UTNRS cab"), "{first}");
    let out = child.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{log}");
    assert!(!log.contains("panicked") && !log.contains("fault"), "{log}");
    assert!(log.contains("armed: outputs follow the simulation"), "the console armed it: {log}");
}

/// A full disk under stdout is a clear error, not a panic.
#[test]
fn a_full_stdout_is_a_clear_error() {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args(["map", "check", "hw-profiles/utnrs-cab.toml"])
        .current_dir(crate::repo_path(""))
        .stdout(full)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{log}");
    assert!(log.contains("error: no space left on device") && !log.contains("panicked"), "{log}");
}

/// `--duration-s -1`, `nan`, `inf`, `1e300` and `0` are refused with the reason (they panicked
/// with exit 101), in `demo`, `run` and `monitor`.
#[test]
fn duration_s_minus_one_nan_inf_1e300_and_zero_are_refused() {
    for value in ["-1", "nan", "inf", "1e300", "0"] {
        for command in [
            vec!["demo"],
            vec!["run", "--profile", "hw-profiles/utnrs-cab.toml", "--vehicle", "utnrs"],
            vec!["monitor", "--profile", "hw-profiles/utnrs-cab.toml", "--bus", "cab=virtual:x"],
        ] {
            let flag = format!("--duration-s={value}");
            let args: Vec<&str> = command.iter().copied().chain([flag.as_str()]).collect();
            let out = hilbridge(&args, None);
            let log = stderr(&out);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {log}");
            assert!(log.contains("is not a duration") && !log.contains("panicked"), "{args:?}: {log}");
        }
    }
}

/// A profile path of `/dev/zero` (reading any file given as a profile was unbounded: 4 GB) is
/// refused after at most 16 MiB, as a channel map, a vehicle profile and a scenario.
#[test]
fn a_profile_path_of_dev_zero_is_refused_not_read_for_ever() {
    for args in [
        vec!["map", "check", "/dev/zero"],
        vec!["demo", "--vehicle", "/dev/zero", "--duration-s", "1"],
        vec!["sim", "run", "/dev/zero"],
    ] {
        let out = hilbridge(&args, None);
        let said = format!("{}{}", stdout(&out), stderr(&out));
        assert!(!out.status.success(), "{args:?}: {said}");
        assert!(said.contains("/dev/zero: it is larger than 16 MiB: not a config file"), "{args:?}: {said}");
    }
}

/// A scratch directory holding copies of `files` (repository paths), by their file names.
fn scratch_with(name: &str, files: &[&str]) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for file in files {
        let path = repo_path(file);
        std::fs::copy(&path, dir.join(path.file_name().unwrap())).unwrap();
    }
    dir
}

fn refused_keeping(args: &[&str], kept: &std::path::Path, expected: &str) {
    let before = std::fs::read(kept).unwrap();
    let out = hilbridge(args, None);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    assert!(stderr(&out).contains(expected), "{args:?}: {}", stderr(&out));
    assert_eq!(std::fs::read(kept).unwrap(), before, "{} was changed", kept.display());
}

#[test]
fn import_dbc_x_dbc_o_x_dbc_and_export_dbc_p_toml_o_p_toml_are_refused_and_the_input_kept() {
    let dir = scratch_with("same-file", &["vcan-tests/fixtures/dbc/wild/ids.dbc", UTNRS]);
    let (dbc, toml) = (dir.join("ids.dbc"), dir.join("utnrs-cab.toml"));
    let (dbc_s, toml_s) = (dbc.to_str().unwrap(), toml.to_str().unwrap());
    for force in [None, Some("--force")] {
        let mut import = vec!["map", "import-dbc", dbc_s, "-o", dbc_s];
        import.extend(force);
        refused_keeping(&import, &dbc, "is this command's input");
        let mut export = vec!["map", "export-dbc", toml_s, "-o", toml_s];
        export.extend(force);
        refused_keeping(&export, &toml, "is this command's input");
    }
    let profile = dir.join("imported.toml");
    std::fs::write(&profile, "mine").unwrap();
    let profile_s = profile.to_str().unwrap();
    refused_keeping(
        &["map", "import-dbc", dbc_s, "-o", profile_s],
        &profile,
        "imported.toml exists (hint: --force replaces it",
    );
    let forced = hilbridge(&["map", "import-dbc", dbc_s, "-o", profile_s, "--force"], None);
    assert!(forced.status.success(), "{}", stderr(&forced));
    assert!(std::fs::read_to_string(&profile).unwrap().contains("[[message]]"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sim_run_s_toml_o_s_toml_and_o_a_csv_svg_a_csv_are_refused_and_nothing_is_written() {
    let dir = scratch_with("sim-outputs", &["hw-profiles/scenarios/acceleration.toml"]);
    let scenario = dir.join("acceleration.toml");
    let text = std::fs::read_to_string(&scenario).unwrap();
    std::fs::write(
        &scenario,
        text.replace("../vehicles/", &format!("{}/", repo_path("hw-profiles/vehicles").display())),
    )
    .unwrap();
    let s = scenario.to_str().unwrap();
    refused_keeping(
        &["sim", "run", s, "-o", s],
        &scenario,
        "sim run writes a .csv table and a .svg or .png chart",
    );
    let as_csv = dir.join("same.csv");
    std::fs::copy(&scenario, &as_csv).unwrap();
    let c = as_csv.to_str().unwrap();
    refused_keeping(&["sim", "run", c, "-o", c], &as_csv, "is this command's input");
    let csv = dir.join("a.csv");
    let c = csv.to_str().unwrap();
    let out = hilbridge(&["sim", "run", s, "-o", c, "--svg", c], None);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("warning: sim run --svg and --chart are deprecated"), "{}", stderr(&out));
    assert!(stderr(&out).contains("are both the same kind of output"), "{}", stderr(&out));
    assert!(!csv.exists());
    let out = hilbridge(&["sim", "run", s, "-o", c, "-o", "a.txt"], None);
    assert!(
        stderr(&out).contains("writes a .csv table and a .svg or .png chart, by extension"),
        "{}",
        stderr(&out)
    );
    assert!(!csv.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plot_without_o_does_not_replace_an_existing_chart_svg() {
    let dir = scratch_with("plot-default", &["vcan-tests/fixtures/recordings/utnrs-demo-v1/cycles.bin"]);
    let chart = dir.join("chart.svg");
    std::fs::write(&chart, "<svg>mine</svg>").unwrap();
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_hilbridge"))
            .args(["plot", ".", "--channels", "tick"])
            .args(extra)
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    let refused = run(&[]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(stderr(&refused).contains("chart.svg exists (hint: --force replaces it"), "{}", stderr(&refused));
    assert_eq!(std::fs::read_to_string(&chart).unwrap(), "<svg>mine</svg>");
    let into_input = run(&["-o", "cycles.bin", "--force"]);
    assert!(stderr(&into_input).contains("is this command's input"), "{}", stderr(&into_input));
    let forced = run(&["--force"]);
    assert!(forced.status.success(), "{}", stderr(&forced));
    assert!(std::fs::read_to_string(&chart).unwrap().starts_with("<svg"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The last frames a session sends (every message once, at neutral, after parking) are in its
/// `bus.log` like every other: the log holds exactly rx + tx frames, and the replay checks the
/// final ones too.
#[test]
fn the_final_frames_sent_at_shutdown_are_written_to_bus_log() {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-finals-{}", std::process::id()));
    let record = dir.join("session");
    let demo = hilbridge(&["demo", "--duration-s", "2", "--record", record.to_str().unwrap()], None);
    assert!(demo.status.success(), "{}", stderr(&demo));
    let summary = stdout(&demo).lines().last().unwrap().to_owned();
    let count = |label: &str| -> usize {
        summary.split(label).nth(1).unwrap().split([' ', ',']).next().unwrap().parse().unwrap()
    };
    let log = std::fs::read_to_string(record.join("bus.log")).unwrap();
    assert_eq!(log.lines().count(), count(" rx ") + count(" tx "), "{summary}");
    let map = hilbridge::profile::ChannelMap::load(&repo_path(UTNRS)).unwrap();
    let to_rig = map.messages.iter().filter(|m| m.direction == hilbridge::profile::Direction::ToRig).count();
    let finals: Vec<&str> = log.lines().rev().take(to_rig).collect();
    let mut ids: Vec<&str> =
        finals.iter().map(|l| l.split(' ').nth(2).unwrap().split('#').next().unwrap()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), to_rig, "one final frame of each message: {finals:?}");
    let replay = hilbridge(&["replay", record.to_str().unwrap()], None);
    assert!(stdout(&replay).contains("every cycle row identical to the recording"), "{}", stdout(&replay));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A clean demo recording, made once per test that asks.
fn demo_recording(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-{name}-{}", std::process::id()));
    let record = dir.join("session");
    let demo = hilbridge(&["demo", "--duration-s", "2", "--record", record.to_str().unwrap()], None);
    assert!(demo.status.success(), "{}", stderr(&demo));
    record
}

fn copy_recording(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for file in ["bus.log", "cycles.bin", "commands.log"] {
        std::fs::copy(from.join(file), to.join(file)).unwrap();
    }
}

/// What a kill (SIGKILL, power loss) can leave: either file cut at any byte (`cycles.bin` after
/// its header, which is flushed before the first cycle), the other whole or cut too. Every such prefix replays (exit 0, every row identical) with a warning that it
/// ends early; none is an error or a panic.
#[test]
fn a_recording_cut_at_any_byte_by_a_kill_replays_its_prefix_with_a_warning() {
    let clean = demo_recording("torn");
    let (log_len, rows_len) = (
        std::fs::metadata(clean.join("bus.log")).unwrap().len(),
        std::fs::metadata(clean.join("cycles.bin")).unwrap().len(),
    );
    let cycles = std::fs::read(clean.join("cycles.bin")).unwrap();
    let header_len = cycles.iter().enumerate().filter(|(_, b)| **b == b'\n').nth(1).unwrap().0 as u64 + 1;
    let cut = clean.parent().unwrap().join("cut");
    for step in 1..=12u64 {
        for (file, from, len) in [("bus.log", 0, log_len), ("cycles.bin", header_len, rows_len)] {
            let _ = std::fs::remove_dir_all(&cut);
            copy_recording(&clean, &cut);
            let at = from + (len - from) * step / 13 + step * 7 % 13;
            std::fs::OpenOptions::new().write(true).open(cut.join(file)).unwrap().set_len(at).unwrap();
            let out = hilbridge(&["replay", cut.to_str().unwrap()], None);
            let said = format!("{}{}", stdout(&out), stderr(&out));
            assert!(out.status.success(), "{file} cut at {at}: {said}");
            assert!(
                said.contains("every cycle row identical to the recording"),
                "{file} cut at {at}: {said}"
            );
            assert!(
                said.contains("warning: the recording ends early at cycle") || said.contains("cut off"),
                "{file} cut at {at}: {said}"
            );
        }
    }
    std::fs::remove_dir_all(clean.parent().unwrap()).unwrap();
}

/// A `cycles.bin` whose header says something no session ran with is refused by name, never
/// a panic, a stack overflow or a hang.
#[test]
fn a_corrupted_cycles_bin_header_is_refused_by_name() {
    let clean = demo_recording("header");
    let bytes = std::fs::read(clean.join("cycles.bin")).unwrap();
    let first = bytes.iter().position(|b| *b == b'\n').unwrap() + 1;
    let end = first + bytes[first..].iter().position(|b| *b == b'\n').unwrap();
    let header: serde_json::Value = serde_json::from_slice(&bytes[first..end]).unwrap();
    let bad = clean.parent().unwrap().join("bad");
    for (key, value, expected) in [
        ("rate_hz", serde_json::json!(0.0), "rate_hz 0 is outside 1..=10000"),
        ("rate_hz", serde_json::json!(-1.0), "rate_hz -1 is outside 1..=10000"),
        ("layout", serde_json::json!({ "columns": [] }), "the columns do not start with tick"),
        ("interfaces", serde_json::json!([]), "0 interfaces for 3 bus state columns"),
        ("profile", serde_json::json!("/dev/zero"), "/dev/zero"),
    ] {
        let mut changed = header.clone();
        changed[key] = value;
        if key == "profile" {
            changed.as_object_mut().unwrap().remove("profile_text");
        }
        let _ = std::fs::remove_dir_all(&bad);
        copy_recording(&clean, &bad);
        let mut text = bytes[..first].to_vec();
        text.extend(serde_json::to_vec(&changed).unwrap());
        text.extend(&bytes[end..]);
        std::fs::write(bad.join("cycles.bin"), text).unwrap();
        let out = hilbridge(&["replay", bad.to_str().unwrap()], None);
        assert_eq!(out.status.code(), Some(2), "{key}: {}{}", stdout(&out), stderr(&out));
        assert!(stderr(&out).contains(expected), "{key}: {}", stderr(&out));
    }
    std::fs::write(bad.join("cycles.bin"), b"hilbridge cycles 1\n{\"never ends").unwrap();
    let out = hilbridge(&["replay", bad.to_str().unwrap()], None);
    assert!(stderr(&out).contains("the header line is cut off"), "{}", stderr(&out));
    std::fs::remove_dir_all(clean.parent().unwrap()).unwrap();
}

/// A real SIGKILL in the middle of a recorded session: what it left replays.
#[test]
fn a_session_killed_while_recording_replays_what_it_wrote() {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-killed-{}", std::process::id()));
    let record = dir.join("session");
    let mut child = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args([
            "run",
            "--profile",
            UTNRS,
            "--vehicle",
            "utnrs",
            "--bus",
            "cab=virtual:k1",
            "--bus",
            "panel=virtual:k2",
            "--bus",
            "motion=virtual:k3",
            "--record",
        ])
        .arg(&record)
        .current_dir(repo_path(""))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while std::fs::metadata(record.join("bus.log")).map_or(0, |m| m.len()) < 20_000 {
        assert!(std::time::Instant::now() < deadline, "the recording never grew");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let out = hilbridge(&["replay", record.to_str().unwrap()], None);
    assert!(out.status.success(), "{}{}", stdout(&out), stderr(&out));
    assert!(stdout(&out).contains("every cycle row identical to the recording"), "{}", stdout(&out));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// One bad frame among the arguments is reported by its place and counted; the others are
/// decoded; the exit code says something was unreadable.
#[test]
fn map_decode_with_a_bad_frame_among_its_arguments_decodes_the_others() {
    let out =
        hilbridge(&["map", "decode", UTNRS, "110#0000000000000000", "zz", "110#FFFF000000000000"], None);
    assert_eq!(out.status.code(), Some(1));
    let text = stdout(&out);
    assert_eq!(text.matches("daq_analog_a (cab, from rig)").count(), 2, "{text}");
    let errors = stderr(&out);
    assert!(errors.contains("frame 2: cannot read frame 'zz'"), "{errors}");
    assert!(errors.contains("2 decoded, 0 unknown id, 0 not fitting the map, 1 unreadable"), "{errors}");
}

/// `plot LOG --channels message.signal` draws the signal's physical values with the signal's
/// unit; by role, the engineering values with the role's unit.
#[test]
fn plot_by_message_signal_labels_the_signals_own_unit_not_the_roles() {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-plot-units-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("bus.log");
    std::fs::write(&log, "(1.000000) cab 110#0000000000000000\n(1.010000) cab 110#FFFF000000000000\n")
        .unwrap();
    for (channel, label) in [("daq_analog_a.rudder", "rudder [counts]"), ("helm.rudder", "rudder [deg]")] {
        let chart = dir.join(format!("{channel}.svg"));
        let args = [
            "plot",
            log.to_str().unwrap(),
            "--profile",
            UTNRS,
            "--channels",
            channel,
            "-o",
            chart.to_str().unwrap(),
        ];
        let out = hilbridge(&args, None);
        assert!(out.status.success(), "{}", stderr(&out));
        let svg = std::fs::read_to_string(&chart).unwrap();
        assert!(svg.contains(label), "{channel}: no '{label}' in the chart");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `plot --list` and glob channel patterns, as `cantools plot` takes them.
#[test]
fn plot_lists_channels_and_takes_glob_patterns() {
    let recording = "vcan-tests/fixtures/recordings/utnrs-demo-v1";
    let list = hilbridge(&["plot", recording, "--list"], None);
    let names = stdout(&list);
    assert!(names.lines().any(|l| l == "analog.helm.rudder"), "{names}");
    let dir = scratch_with("plot-glob", &[]);
    let chart = dir.join("helm.svg");
    let out = hilbridge(
        &["plot", recording, "--channels", "analog.helm.*,tick", "-o", chart.to_str().unwrap()],
        None,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("4 channels"), "three helm analogs and the tick: {}", stdout(&out));
    let log = dir.join("cab.log");
    std::fs::write(&log, "(1.000000) cab 110#0000000000000000\n(1.010000) cab 110#FF0F000000000000\n")
        .unwrap();
    let listed =
        stdout(&hilbridge(&["plot", log.to_str().unwrap(), "--profile", "utnrs-cab", "--list"], None));
    assert!(listed.lines().any(|l| l == "daq_analog_a.rudder"), "{listed}");
    let out = hilbridge(
        &[
            "plot",
            log.to_str().unwrap(),
            "--profile",
            "utnrs-cab",
            "--channels",
            "daq_*.rudder",
            "-o",
            chart.to_str().unwrap(),
            "--force",
        ],
        None,
    );
    assert!(stdout(&out).contains("1 channels, 2 samples"), "{}{}", stdout(&out), stderr(&out));
    let none = hilbridge(
        &["plot", recording, "--channels", "nosuch.*", "-o", chart.to_str().unwrap(), "--force"],
        None,
    );
    assert!(stderr(&none).contains("matches no channel (hint: plot --list shows them)"), "{}", stderr(&none));
    std::fs::remove_dir_all(dir).unwrap();
}

/// 64-bit integer signals print exactly, as cantools prints them, not through f64.
#[test]
fn sixty_four_bit_integers_print_exactly() {
    let dir = scratch_with("u64", &[]);
    let dbc = dir.join("big.dbc");
    std::fs::write(
        &dbc,
        "VERSION \"\"\n\nBU_: A\n\nBO_ 256 Big: 8 A\n SG_ count : 0|64@1+ (1,0) [0|0] \"\" A\n\nBO_ 257 Signed: 8 A\n SG_ delta : 0|64@1- (1,0) [0|0] \"\" A\n",
    )
    .unwrap();
    let profile = dir.join("big.toml");
    let import =
        hilbridge(&["map", "import-dbc", dbc.to_str().unwrap(), "-o", profile.to_str().unwrap()], None);
    assert!(import.status.success(), "{}", stderr(&import));
    let p = profile.to_str().unwrap();
    let lines =
        stdout(&hilbridge(&["map", "decode", p, "100#FFFFFFFFFFFFFFFF", "101#0000000000000080"], None));
    assert!(lines.contains("value 18446744073709551615"), "{lines}");
    assert!(lines.contains("value -9223372036854775808"), "{lines}");
    let single = stdout(&hilbridge(&["map", "decode", "--single-line", p, "100#FEFFFFFFFFFFFFFF"], None));
    assert!(single.ends_with(":: Big(count: 18446744073709551614)\n"), "{single}");
    let json = stdout(&hilbridge(&["map", "decode", "--json", p, "100#FFFFFFFFFFFFFFFF"], None));
    assert!(json.contains("\"raw\":18446744073709551615,\"value\":18446744073709551615"), "{json}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_bus_given_twice_and_an_unknown_onto_name_are_errors_that_say_so() {
    for command in ["run", "demo"] {
        let mut args = vec![command, "--bus", "cab=virtual:a", "--bus", "cab=virtual:b"];
        if command == "run" {
            args.extend(["--profile", "utnrs-cab", "--vehicle", "utnrs"]);
        }
        let out = hilbridge(&args, None);
        assert_eq!(out.status.code(), Some(2), "{command}");
        assert!(stderr(&out).contains("--bus cab is given twice"), "{command}: {}", stderr(&out));
    }
    let out = hilbridge(
        &["replay", "vcan-tests/fixtures/recordings/utnrs-demo-v1", "--onto", "nosuch=virtual:x"],
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("no frame of")
            && stderr(&out).contains("its interfaces are cab, motion, panel"),
        "{}",
        stderr(&out)
    );
}

/// `map import-eds` of a vendor drive (`fixtures/canopen/vendor/`), for node 21 on `motion`:
/// the profile it writes and its stderr; the profile is loaded as `map check` loads it.
fn import_vendor_drive(file: &str) -> (Option<hilbridge::profile::ChannelMap>, String, String) {
    let eds = format!("vcan-tests/fixtures/canopen/vendor/{file}");
    let out = hilbridge(
        &["map", "import-eds", &eds, "--node-id", "21", "--assign-bus", "motion", "--name", "axis"],
        None,
    );
    let (text, said) = (stdout(&out), stderr(&out));
    let map = out
        .status
        .success()
        .then(|| hilbridge::profile::parse("imported.toml", &text).unwrap_or_else(|e| panic!("{e}\n{text}")));
    (map, text, said)
}

/// The RPDO and TPDO objects the bridge drives a drive through, as the profile maps them.
fn drive_pdos(text: &str) -> Vec<String> {
    text.lines().filter(|l| l.trim_start().starts_with("objects = ")).map(|l| l.trim().to_owned()).collect()
}

#[test]
fn a_vendor_drive_with_profile_position_and_velocity_defaults_is_driven_through_its_position_pdos() {
    let (map, text, said) = import_vendor_drive("servo-pp-pv.eds");
    let map = map.unwrap_or_else(|| panic!("{said}"));
    assert!(said.contains("servo-pp-pv.eds:12: the file is not UTF-8: read as Latin-1"), "{said}");
    assert!(
        said.contains("RPDO 1 (6040:00/16 (Controlword), 60FF:00/32 (Target velocity)) is left out"),
        "{said}"
    );
    assert!(text.contains("description = \"Servoregler SR-48 für Linearachsen\""), "{text}");
    let pdos = drive_pdos(&text);
    assert!(pdos.contains(&"objects = [\"0x6040:00/16\", \"0x607A:00/32\"]".to_owned()), "{pdos:?}");
    assert!(pdos.contains(&"objects = [\"0x6041:00/16\", \"0x6064:00/32\"]".to_owned()), "{pdos:?}");
    let rpdos: Vec<&str> = text.lines().filter(|l| l.contains("[[canopen_node.rpdo]]")).collect();
    assert_eq!(rpdos.len(), 1, "the velocity RPDO and the mode RPDO are left out");
    let node = &map.canopen.as_ref().unwrap().nodes[0];
    let drive = node.drive.as_ref().expect("a drive");
    assert_eq!(map.messages[drive.rpdo_message].id.raw(), 0x315, "RPDO 2: $NODEID+0x300");
    assert_eq!(
        (drive.rejoin_velocity_counts_per_s, drive.rejoin_acceleration_counts_per_s2),
        (200_000.0, 2_000_000.0)
    );
    assert!(text.contains("object = \"0x60C2:01\""), "the interpolation period is set: {text}");
    let bus_voltage = map.signals.iter().find(|s| s.name == "bus_voltage").expect("the REAL64 vendor object");
    assert_eq!(bus_voltage.codec.layout.value_type(), hilbridge::codec::ValueType::Float);
    let decoded = hilbridge(&["map", "decode", "/dev/stdin", "495#0000000000004840"], Some(&text));
    assert!(
        stdout(&decoded).contains("bus_voltage          raw 0x4048000000000000  value 48\n"),
        "{}",
        stdout(&decoded)
    );
}

#[test]
fn a_vendor_drive_with_velocity_defaults_is_remapped_for_cyclic_synchronous_position() {
    let (map, text, said) = import_vendor_drive("servo-velocity.eds");
    assert!(map.is_some(), "{said}");
    assert!(said.contains("RPDO 1 (its default mapping 6040:00/16 (Controlword), 60FF:00/32 (Target velocity)) is remapped to 6040:00/16 (Controlword), 607A:00/32 (Target position)"), "{said}");
    assert!(said.contains("TPDO 1 (its default mapping 6041:00/16 (Statusword), 606C:00/32 (Velocity actual value)) is remapped"), "{said}");
    assert!(
        text.contains("description = \"RPDO 1 of node 21 (remapped for cyclic synchronous position)\""),
        "{text}"
    );
    assert!(
        text.contains("rejoin_velocity_counts_per_s = 400000.0  # the drive's max profile velocity (607F)"),
        "{text}"
    );
    let pdos = drive_pdos(&text);
    assert_eq!(pdos[0], "objects = [\"0x6041:00/16\", \"0x6064:00/32\"]", "{pdos:?}");
    assert_eq!(pdos.last().unwrap(), "objects = [\"0x6040:00/16\", \"0x607A:00/32\"]", "{pdos:?}");
}

#[test]
fn a_vendor_drive_that_cannot_do_cyclic_synchronous_position_is_refused_naming_why() {
    for (file, why) in [
        ("servo-no-csp.eds", "its supported drive modes (6502:00) are 0x00000025, without bit 7 (CSP)"),
        ("servo-unmappable.eds", "607A:00 is not PDO-mappable in its EDS (PDOMapping=0)"),
        ("servo-fixed-pdos.eds", "no RPDO can carry cyclic synchronous position's objects"),
    ] {
        let (map, text, said) = import_vendor_drive(file);
        assert!(map.is_none() && text.is_empty(), "{file}: nothing is written");
        assert!(said.contains("node 21 cannot be imported as a drive the bridge drives"), "{file}: {said}");
        assert!(said.contains(why), "{file}: {said}");
    }
}

/// Ten nodes on the udp bus that answer their device type but never their identity, and one of
/// them whose device name never ends and whose 0x2000 aborts another object: the scan takes five
/// waits, not forty, and each transfer ends with the protocol error named (issue 41, items
/// 10 to 12).
#[test]
fn hostile_canopen_nodes_neither_hang_a_read_nor_slow_a_scan() {
    use hilbridge::frame::{CanId, Frame};
    use hilbridge::transport::{AnyTransport, CanTransport, TransportSpec};
    let bus = format!("udp:239.74.163.2:{}", 47_000 + (std::process::id() % 400) as u16 * 2);
    let mut port = AnyTransport::open(&TransportSpec::parse(&bus).unwrap()).unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stopping = std::sync::Arc::clone(&stop);
    let nodes = std::thread::spawn(move || {
        while !stopping.load(std::sync::atomic::Ordering::Relaxed) {
            let Ok(Some(received)) = port.try_recv() else {
                std::thread::sleep(std::time::Duration::from_micros(200));
                continue;
            };
            let CanId::Standard(id) = received.frame.id() else { continue };
            let Some(node) = id.checked_sub(0x600).filter(|n| (1..=10).contains(n)) else { continue };
            let request = received.frame.data();
            let answer: Option<[u8; 8]> = match (request[0], request[1], request[2]) {
                (0x40, 0x00, 0x10) => Some([0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00]),
                (0x40, 0x08, 0x10) => Some([0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0]),
                (0x60 | 0x70, _, _) => Some([request[0] & 0x10 | 0x0E, 0, 0, 0, 0, 0, 0, 0]),
                (0x40, 0x00, 0x20) => Some([0x80, 0x00, 0x30, 0x00, 0x00, 0x00, 0x02, 0x06]),
                _ => None,
            };
            if let Some(payload) = answer {
                let frame =
                    Frame::classic(CanId::standard(0x580 + u32::from(node)).unwrap(), &payload).unwrap();
                let _ = port.try_send(&frame);
            }
        }
    });
    let started = std::time::Instant::now();
    let scan = hilbridge(&["canopen", "scan", &bus, "--timeout-ms", "300"], None);
    let took = started.elapsed();
    let listed = stdout(&scan);
    assert!(scan.status.success(), "{listed}{}", stderr(&scan));
    assert_eq!(listed.lines().count(), 11, "ten nodes: {listed}");
    assert!(listed.lines().nth(1).unwrap().contains("00020192 (CiA 402)  -  "), "{listed}");
    assert!(took < std::time::Duration::from_secs(4), "five waits of 300 ms, not 40: {took:?}");
    let name = hilbridge(
        &["canopen", "sdo", &bus, "3", "read", "1008:00", "--type", "string", "--timeout-ms", "300"],
        None,
    );
    assert_eq!(name.status.code(), Some(2));
    assert!(
        stderr(&name).contains("a segment with no data that is not the last: the upload would never end"),
        "{}",
        stderr(&name)
    );
    let other = hilbridge(&["canopen", "sdo", &bus, "3", "read", "2000:00", "--timeout-ms", "300"], None);
    assert!(
        stderr(&other).contains("the node aborted 3000:00, not the object asked for (2000:00)"),
        "{}",
        stderr(&other)
    );
    let tiny = hilbridge(&["canopen", "sdo", &bus, "3", "write", "2000:00", "1e-50", "--type", "f32"], None);
    assert!(stderr(&tiny).contains("too small to be written as a normal number"), "{}", stderr(&tiny));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    nodes.join().unwrap();
}

/// `plot` of a recording: each column with its unit; and damaged sources refused by name, never
/// drawn wrong or spun on (issue 41, items 13, 14, 21): a header whose columns lost their order,
/// a cycle that is infinite, a CSV whose time is infinite.
#[test]
fn plot_gives_every_recorded_column_its_unit_and_refuses_damaged_sources() {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-plot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let record = dir.join("rec");
    let demo = hilbridge(&["demo", "--duration-s", "2", "--record", record.to_str().unwrap()], None);
    assert!(demo.status.success(), "{}", stderr(&demo));
    let chart = dir.join("chart.svg");
    let channels = "output.instrument.depth,state.yaw_rad,analog.helm.rudder,lifecycle";
    let plot = hilbridge(
        &["plot", record.to_str().unwrap(), "--channels", channels, "-o", chart.to_str().unwrap()],
        None,
    );
    assert!(plot.status.success(), "{}", stderr(&plot));
    let svg = std::fs::read_to_string(&chart).unwrap();
    for caption in [
        "output.instrument.depth [ft]",
        "state.yaw_rad [rad]",
        "analog.helm.rudder [deg]",
        "lifecycle [code]",
    ] {
        assert!(svg.contains(caption), "{caption}");
    }
    assert!(!svg.contains(">-0<") && !svg.contains(">-0.0<"), "no negative zero on an axis");

    let cycles = record.join("cycles.bin");
    let original = std::fs::read(&cycles).unwrap();
    let header_end = original.iter().enumerate().filter(|(_, b)| **b == b'\n').nth(1).unwrap().0 + 1;
    let mut swapped = original.clone();
    let text = String::from_utf8(swapped[..header_end].to_vec()).unwrap();
    let swapped_text = text
        .replacen("\"output.instrument.depth\"", "\"output.instrument.@\"", 1)
        .replacen("\"output.instrument.depth_rate\"", "\"output.instrument.depth\"", 1)
        .replacen("\"output.instrument.@\"", "\"output.instrument.depth_rate\"", 1);
    assert_ne!(text, swapped_text);
    swapped.splice(..header_end, swapped_text.into_bytes());
    std::fs::write(&cycles, &swapped).unwrap();
    let refused = hilbridge(
        &[
            "plot",
            record.to_str().unwrap(),
            "--channels",
            "output.instrument.depth",
            "-o",
            chart.to_str().unwrap(),
            "--force",
        ],
        None,
    );
    assert_eq!(refused.status.code(), Some(2));
    assert!(
        stderr(&refused).contains("its header's columns are not those of the profile it kept"),
        "{}",
        stderr(&refused)
    );

    let mut infinite = original.clone();
    infinite[header_end..header_end + 8].copy_from_slice(&f64::INFINITY.to_le_bytes());
    std::fs::write(&cycles, &infinite).unwrap();
    let refused = hilbridge(
        &[
            "plot",
            record.to_str().unwrap(),
            "--channels",
            "lifecycle",
            "-o",
            chart.to_str().unwrap(),
            "--force",
        ],
        None,
    );
    assert_eq!(refused.status.code(), Some(2), "refused, not spun on");
    assert!(stderr(&refused).contains("row 1: its cycle inf is not a number"), "{}", stderr(&refused));

    let csv = dir.join("run.csv");
    std::fs::write(&csv, "time_s,depth_ft\n0,1\n1,2\ninf,3\n").unwrap();
    let refused = hilbridge(
        &["plot", csv.to_str().unwrap(), "--channels", "depth_ft", "-o", chart.to_str().unwrap(), "--force"],
        None,
    );
    assert!(
        stderr(&refused).contains("run.csv:4: its time inf is not a finite time"),
        "{}",
        stderr(&refused)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `replay LOG --onto` skips a gap longer than `--max-gap-s` with a warning instead of sleeping
/// it out (one line 1e12 s after the previous was 31,000 years; issue 41, item 17).
#[test]
fn replay_onto_skips_a_gap_it_would_otherwise_sleep_for_years() {
    let dir = std::env::temp_dir().join(format!("hilbridge-gap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("gap.log");
    std::fs::write(&log, "(1.000000) cab 110#01\n(1.010000) cab 110#02\n(1000000000001.0) cab 110#03\n(1000000000001.02) cab 110#04\n").unwrap();
    let bus = format!("udp:239.74.163.2:{}", 47_900 + (std::process::id() % 50) as u16);
    let started = std::time::Instant::now();
    let played = hilbridge(
        &["replay", log.to_str().unwrap(), "--onto", &format!("cab={bus}"), "--max-gap-s", "5"],
        None,
    );
    assert!(played.status.success(), "{}", stderr(&played));
    assert!(
        started.elapsed() < std::time::Duration::from_secs(10),
        "played at once: {:?}",
        started.elapsed()
    );
    assert!(
        stderr(&played).contains(
            "gap.log:3: 999999999999.990 s after the frame before it, more than --max-gap-s 5; played at once"
        ),
        "{}",
        stderr(&played)
    );
    assert!(stdout(&played).contains("played 4 frames"), "{}", stdout(&played));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// What a newcomer tripped on (issue 41, item 23): an out-of-range value is clamped with a
/// warning (refused with --strict); `--single-line` shows a mapped signal in its role's units
/// (the physical value with --physical, as cantools); `man --all` writes the pages the main one
/// names; completions offer the shipped names; `demo --quiet` prints no panel lines; `run
/// --record-into` records each session in a dated folder of its own.
#[test]
fn the_newcomers_small_trips_are_fixed() {
    let clamped = hilbridge(&["map", "encode", UTNRS, "helm.rudder=500"], None);
    assert!(clamped.status.success());
    assert!(
        stderr(&clamped).contains("warning: helm.rudder=500 is outside its range -90..90 deg: encoded as 90"),
        "{}",
        stderr(&clamped)
    );
    let strict = hilbridge(&["map", "encode", UTNRS, "helm.rudder=500", "--strict"], None);
    assert_eq!(strict.status.code(), Some(2));
    let single = stdout(&hilbridge(&["map", "decode", UTNRS, "--single-line", "110#0008800008804B09"], None));
    assert!(single.contains("throttle_main: 0.0 fraction") && single.contains("rudder: 14.97"), "{single}");
    let physical = stdout(&hilbridge(
        &["map", "decode", UTNRS, "--single-line", "--physical", "110#0008800008804B09"],
        None,
    ));
    assert!(physical.contains("rudder: 2379 counts"), "{physical}");

    let dir = std::env::temp_dir().join(format!("hilbridge-newcomer-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let pages = dir.join("man");
    let man = hilbridge(&["man", "--all", pages.to_str().unwrap()], None);
    assert!(man.status.success(), "{}", stderr(&man));
    let main_page = String::from_utf8(hilbridge(&["man"], None).stdout).unwrap();
    for name in ["map", "bus", "calibrate", "panel"] {
        assert!(main_page.contains(&format!("hilbridge\\-{name}(1)")), "the main page names {name}");
        assert!(pages.join(format!("hilbridge-{name}.1")).is_file(), "and its page exists");
    }
    assert!(pages.join("hilbridge-map-decode.1").is_file());
    assert_eq!(
        hilbridge(&["man", "--all", pages.to_str().unwrap()], None).status.code(),
        Some(2),
        "pages kept"
    );
    let bash = stdout(&hilbridge(&["completions", "bash"], None));
    for name in ["utnrs-cab", "sub300-console", "npsauv", "main-ballast-dive"] {
        assert!(bash.contains(name), "completion offers {name}");
    }

    let quiet = hilbridge(&["demo", "--duration-s", "2", "--quiet"], None);
    assert!(quiet.status.success());
    let said = stdout(&quiet);
    assert!(!said.contains("t=") && said.starts_with("demo: "), "only the summary: {said}");

    let recordings = dir.join("recordings");
    for _ in 0..2 {
        let run = hilbridge(
            &[
                "run",
                "--profile",
                UTNRS,
                "--vehicle",
                "utnrs",
                "--bus",
                "cab=virtual:c",
                "--bus",
                "panel=virtual:p",
                "--bus",
                "motion=virtual:m",
                "--duration-s",
                "0.5",
                "--record-into",
                recordings.to_str().unwrap(),
            ],
            None,
        );
        assert!(run.status.success(), "a second session records beside the first: {}", stderr(&run));
    }
    let sessions: Vec<String> = std::fs::read_dir(&recordings)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(sessions.len(), 2, "{sessions:?}");
    assert!(sessions.iter().all(|s| s.starts_with("utnrs-cab-2")), "{sessions:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn fmu_inputs_writes_a_scenarios_controls_step_by_step_and_refuses_what_no_input_carries() {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-fmu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("stern.csv");
    let out = hilbridge(&["fmu", "inputs", "npsauv-stern-step", "-o", csv.to_str().unwrap()], None);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "time,throttle.main,helm.rudder,helm.stern_angle,helm.bow_angle,console.zero_mode,console.freeze,instructor.fail_main_thruster"
    );
    assert_eq!(lines.len(), 1 + 7500, "150 s of 0.02 s steps");
    assert_eq!(lines[1], "0.0,1.0,-0.0,-0.0,0.0,0,0,0");
    let at_10_s: Vec<f64> = lines[1 + 500].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(at_10_s[0], 10.0);
    assert!((at_10_s[3] + 2.0).abs() < 1e-12, "the stern planes' 2° bow down is the cab's -2°: {at_10_s:?}");
    let again = hilbridge(&["fmu", "inputs", "npsauv-stern-step", "-o", csv.to_str().unwrap()], None);
    assert!(stderr(&again).contains("exists (hint: --force replaces it"), "{}", stderr(&again));
    let wrench =
        hilbridge(&["fmu", "inputs", "heave-wrench", "-o", dir.join("w.csv").to_str().unwrap()], None);
    assert!(stderr(&wrench).contains("from 10 s it holds a body wrench"), "{}", stderr(&wrench));
    assert!(!dir.join("w.csv").exists(), "nothing written for a refused scenario");
    let rov =
        hilbridge(&["fmu", "inputs", "sub300-depth-change", "-o", dir.join("r.csv").to_str().unwrap()], None);
    assert!(stderr(&rov).contains("an ROV scenario's inputs cannot be written"), "{}", stderr(&rov));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn fmu_export_packs_the_description_binary_and_resources_and_names_a_missing_binary() {
    let dir = std::env::temp_dir().join(format!("hilbridge-cli-fmu-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = dir.join("turn.fmu");
    let missing = hilbridge(
        &["fmu", "export", "utnrs", "-o", fmu.to_str().unwrap(), "--library", "/nonexistent.so"],
        None,
    );
    assert!(
        stderr(&missing)
            .contains("cannot read the FMU's binary /nonexistent.so (hint: cargo build -p hilbridge-fmu")
    );
    let library = dir.join("stand-in.so");
    std::fs::write(&library, b"\x7fELF stand-in").unwrap();
    let args = ["fmu", "export", "hw-profiles/scenarios/npsauv-turn.toml", "-o", fmu.to_str().unwrap()];
    let out = hilbridge(&[&args[..], &["--library", library.to_str().unwrap()]].concat(), None);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out)
            .contains("FMI 3.0 co-simulation FMU of standard_equations (9 inputs, 38 outputs, 7 parameters)")
    );
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
    let mut names: Vec<String> = archive.file_names().map(|name| name.unwrap().into_owned()).collect();
    names.sort();
    assert_eq!(
        names,
        [
            "binaries/x86_64-linux/hilbridge_vehicle.so",
            "modelDescription.xml",
            "resources/scenario.toml",
            "resources/vehicle.toml"
        ]
    );
    let mut scenario = String::new();
    std::io::Read::read_to_string(&mut archive.by_name("resources/scenario.toml").unwrap(), &mut scenario)
        .unwrap();
    assert!(scenario.contains("vehicle = \"vehicle.toml\""), "{scenario}");
    let mut xml = String::new();
    std::io::Read::read_to_string(&mut archive.by_name("modelDescription.xml").unwrap(), &mut xml).unwrap();
    assert!(
        xml.contains("<DefaultExperiment startTime=\"0\" stopTime=\"300.0\" stepSize=\"0.02\"/>"),
        "{xml}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
