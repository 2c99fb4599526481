//! The shipped scenarios run and show what the seeds' test manoeuvres show; `sim run` writes the
//! CSV and the eight-channel strip chart.

use std::process::Command;

use hilbridge::scenario::{self, Sample, column};

use crate::repo_path;

fn rows_of(name: &str) -> Vec<Sample> {
    let scenario = scenario::load(&repo_path(&format!("hw-profiles/scenarios/{name}.toml")))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut rows = Vec::new();
    scenario::run(&scenario, |s| rows.push(*s), |_| {}).unwrap();
    rows
}

fn at(rows: &[Sample], time_s: f64, name: &str) -> f64 {
    let row = rows.iter().min_by(|a, b| (a[0] - time_s).abs().total_cmp(&(b[0] - time_s).abs())).unwrap();
    row[column(name).unwrap()]
}

fn extreme(rows: &[Sample], from_s: f64, name: &str, pick: fn(f64, f64) -> f64) -> f64 {
    let c = column(name).unwrap();
    rows.iter().filter(|r| r[0] >= from_s).map(|r| r[c]).reduce(pick).unwrap()
}

#[test]
fn the_meander_dives_to_minus_ten_degrees_and_recovers_level() {
    let rows = rows_of("meander");
    assert!(extreme(&rows, 300.0, "pitch_deg", f64::min) < -10.0);
    assert!(extreme(&rows, 300.0, "pitch_deg", f64::min) > -12.0, "planes neutral at -10°, little overshoot");
    assert!(
        at(&rows, 900.0, "pitch_deg").abs() < 3.0 && at(&rows, 900.0, "q_deg_s").abs() < 1e-3,
        "steady again"
    );
    assert!((at(&rows, 900.0, "u_kn") - 2.0).abs() < 0.05);
}

#[test]
fn the_acceleration_test_steps_speed_at_constant_depth() {
    let rows = rows_of("acceleration");
    for (time, speed) in
        [(350.0, 1.0), (530.0, 2.0), (710.0, 3.0), (890.0, 4.0), (1070.0, 3.0), (1610.0, 0.0)]
    {
        assert!(
            (at(&rows, time, "u_kn") - speed).abs() < 0.1,
            "at {time} s: {} kn, want {speed}",
            at(&rows, time, "u_kn")
        );
    }
    let depth_error = extreme(&rows, 0.0, "depth_ft", f64::max)
        .max(600.0 - extreme(&rows, 0.0, "depth_ft", f64::min))
        - 600.0;
    assert!(depth_error.abs() < 15.0, "depth held within 15 ft, worst {depth_error}");
}

#[test]
fn the_steady_turn_loses_speed_and_turns_at_a_steady_rate() {
    let rows = rows_of("steady-turn");
    let rate = at(&rows, 800.0, "r_deg_s");
    assert!(rate > 1.0 && (at(&rows, 600.0, "r_deg_s") - rate).abs() < 1e-6, "steady turn rate {rate}°/s");
    assert!(at(&rows, 800.0, "u_kn") < 2.9, "loss of speed in the turn");
    assert!((at(&rows, 800.0, "depth_ft") - 600.0).abs() < 15.0);
}

#[test]
fn the_main_ballast_dive_leaves_the_surface_and_settles_on_the_bottom() {
    let rows = rows_of("main-ballast-dive");
    assert_eq!(at(&rows, 1500.0, "depth_ft"), 0.0, "still afloat before the tanks hold the 100 lb reserve");
    assert!(at(&rows, 4000.0, "depth_rate_ft_min") > 20.0);
    assert_eq!(at(&rows, 10800.0, "fathometer_ft"), 0.0);
    assert!(
        (at(&rows, 10800.0, "depth_ft") - 1990.0).abs() < 1e-6,
        "on the 2,000 ft floor with its 10 ft hull"
    );
    assert!((at(&rows, 10800.0, "main_ballast_lb") - 400.0).abs() < 1e-9, "tanks full");
}

#[test]
fn dropping_the_weights_brings_it_to_the_surface() {
    let rows = rows_of("drop-weight-ascent");
    assert_eq!(at(&rows, 120.0, "drop_weights_aboard"), 0.0);
    assert!(at(&rows, 300.0, "depth_rate_ft_min") < -50.0, "rising");
    assert_eq!(at(&rows, 1800.0, "depth_ft"), 0.0);
}

#[test]
fn mercury_forward_pitches_the_nose_down_and_holds() {
    let rows = rows_of("mercury-trim-pitch");
    let pitch = at(&rows, 400.0, "pitch_deg");
    let moved_lb: f64 = 8.16 * 30.0;
    let expected = -(2.0 * moved_lb * 6.4814 / (50160.0 * 0.22)).atan().to_degrees();
    assert!((pitch - expected).abs() < 0.01, "static pitch {pitch}°, tan θ = ΔM / BY gives {expected}°");
}

#[test]
fn a_steady_body_force_gives_the_analytic_terminal_heave_velocity() {
    let rows = rows_of("heave-wrench");
    let (linear, quadratic, force): (f64, f64, f64) = (2000.0, 9533.0, 1000.0);
    let terminal = (-linear + (linear * linear + 4.0 * quadratic * force).sqrt()) / (2.0 * quadratic);
    let w = at(&rows, 600.0, "w_ft_min") * 0.3048 / 60.0;
    assert!((w + terminal).abs() < 1e-9, "heave {w} m/s, analytic -{terminal}");
}

/// `hilbridge sim run hw-profiles/scenarios/NAME.toml -o CSV -o SVG` as a user runs it:
/// its summary line, the CSV and the chart.
pub(crate) fn sim_run(name: &str) -> (String, String, String) {
    let (summary, csv, chart) = sim_run_into(name, "svg");
    (summary, csv, String::from_utf8(chart).unwrap())
}

/// The same with `-o run.png`: the summary, the CSV and the PNG's bytes.
pub(crate) fn sim_run_png(name: &str) -> (String, String, Vec<u8>) {
    sim_run_into(name, "png")
}

fn sim_run_into(name: &str, chart_kind: &str) -> (String, String, Vec<u8>) {
    let dir =
        std::env::temp_dir().join(format!("hilbridge-sim-run-{name}-{chart_kind}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (csv, chart) = (dir.join("run.csv"), dir.join(format!("run.{chart_kind}")));
    let out = Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args(["sim", "run", &format!("hw-profiles/scenarios/{name}.toml"), "-o"])
        .arg(&csv)
        .arg("-o")
        .arg(&chart)
        .current_dir(repo_path(""))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let written = (std::fs::read_to_string(&csv).unwrap(), std::fs::read(&chart).unwrap());
    std::fs::remove_dir_all(dir).unwrap();
    (String::from_utf8(out.stdout).unwrap(), written.0, written.1)
}

#[test]
fn sim_run_writes_csv_and_an_eight_channel_chart() {
    let (summary, text, chart) = sim_run("meander");
    assert!(summary.starts_with("meander: 900 s simulated in "), "{summary}");
    let mut lines = text.lines();
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("time_s,north_ft,east_ft,depth_ft,roll_deg,pitch_deg,heading_deg,u_kn")
    );
    assert_eq!(lines.count(), 1801, "a row every 0.5 s plus the initial one");
    for channel in ["pitch_deg [deg]", "depth_ft [ft]", "stern_angle_deg [deg]", "w_ft_min [ft/min]"] {
        assert!(chart.contains(channel), "{channel}");
    }
    assert_eq!(chart.matches("stroke=\"#0000FF\"").count(), 8, "eight traces");
}

#[test]
fn a_scenario_error_names_the_file_line_and_key() {
    let dir = std::env::temp_dir().join(format!("hilbridge-bad-scenario-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    let vehicle = repo_path("hw-profiles/vehicles/utnrs.toml");
    let text = format!(
        "[scenario]\nname = \"bad\"\nvehicle = \"{}\"\nstep_s = -1\nduration_s = 10\nchart = [\"depht_ft\"]\n",
        vehicle.display()
    );
    std::fs::write(&file, text).unwrap();
    let error = scenario::load(&file).unwrap_err().to_string();
    let name = file.display();
    assert!(
        error.contains(&format!("{name}:4:10: scenario.step_s = -1: must be a positive number")),
        "{error}"
    );
    assert!(
        error.contains(&format!(
            "{name}:6:9: scenario.chart = [\"depht_ft\"]: no column 'depht_ft' (hint: closest: depth_ft,"
        )),
        "{error}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// Scenario inputs that used to pass: `at_s = nan` or negative, `below = nan`, `throttle_main = 2`,
/// `stern_deg = nan`, `trim_pitch = 5`, `drop_weights = [0, 9]`, `step_s = 1e-300`: each is
/// refused with its key.
#[test]
fn scenario_at_s_nan_throttle_2_trim_5_drop_weight_9_and_step_1e_300_are_refused() {
    let dir = std::env::temp_dir().join(format!("hilbridge-bad-inputs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let vehicle = repo_path("hw-profiles/vehicles/utnrs.toml");
    let text = format!(
        r#"[scenario]
name = "bad"
vehicle = "{}"
step_s = 1e-300
duration_s = 10

[controls]
throttle_main = 2.0
trim_pitch = 5

[[event]]
at_s = nan
controls = {{ stern_deg = nan }}

[[event]]
at_s = -1

[[event]]
when = {{ column = "depth_ft", below = nan }}

[[event]]
at_s = 1
controls = {{ drop_weights = [0, 9] }}
"#,
        vehicle.display()
    );
    let file = dir.join("bad.toml");
    std::fs::write(&file, text).unwrap();
    let errors = scenario::load(&file).unwrap_err().to_string();
    for expected in [
        "scenario.step_s = 1e-300: not a usable step",
        "controls.throttle_main: 2 is outside -1..1",
        "controls.trim_pitch: 5 is not +1, 0 or -1",
        "event[0].at_s: NaN is not a time",
        "event[0].controls.stern_deg: NaN is not a finite number",
        "event[1].at_s: -1 is not a time",
        "event[2].when = \"depth_ft\": the value a trigger compares with must be a finite number",
        "event[3].controls.drop_weights: there is no drop weight 0",
        "event[3].controls.drop_weights: there is no drop weight 9",
    ] {
        assert!(errors.contains(expected), "{expected}\n{errors}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
