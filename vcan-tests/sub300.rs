//! The SUB 300 console (`hw-profiles/sub300-console.toml`) driving the SUB 300 model through
//! the bridge on the virtual bus, cycle by cycle: the mode selector onto the runtime's modes
//! (ON/OFF arming the displays), HOLD freezing every frame, a stale or half-turned selector
//! holding instead of resetting, the heading hold turning to the selector's setpoint with the
//! twist's trim, the displays scaled bit for bit, and the camera joystick turning the pilot's
//! view inside the `[view]` section's limits.

use hilbridge::cycle::Lifecycle;
use hilbridge::rov::vehicle::Rov;
use hilbridge::sim::Mode;

use crate::runtime::Rig;

fn console() -> Rig {
    Rig::on("hw-profiles/sub300-console.toml", Rov::new(hilbridge::vehicle::sub300()).unwrap(), false)
}

fn rov(rig: &Rig) -> &Rov {
    rig.bridge.vehicle().downcast::<Rov>().expect("the SUB 300 runs")
}

/// Switched off, then ON at INITIAL CONDITION (arming), then RUN with both holds on.
fn switched_on_and_running() -> Rig {
    let mut rig = console();
    rig.console.insert("mode.on", 0.0);
    rig.run(1.0);
    rig.console.insert("mode.on", 1.0);
    rig.console.insert("mode.initial_condition", 1.0);
    rig.run(3.0);
    rig.console.insert("mode.initial_condition", 0.0);
    rig.console.insert("mode.run", 1.0);
    rig.console.insert("heading.auto", 1.0);
    rig.console.insert("depth.auto", 1.0);
    rig.run(0.5);
    rig
}

#[test]
fn the_on_switch_arms_and_the_selector_positions_are_the_runtime_modes() {
    let mut rig = console();
    rig.console.insert("mode.on", 0.0);
    rig.run(1.0);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Ready, "OFF: simulating, displays neutral");
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Zero, "OFF waits at the initial condition");
    assert_eq!(rig.panel("rov.depth"), 0.0, "neutral until armed");
    rig.console.insert("mode.on", 1.0);
    rig.console.insert("mode.initial_condition", 1.0);
    rig.run(3.0);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "ON's rising edge arms");
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Zero);
    assert!(
        (rig.panel("rov.depth") - 50.0).abs() < 1e-9,
        "the initial 50 m, ramped in: {}",
        rig.panel("rov.depth")
    );
    rig.console.insert("mode.initial_condition", 0.0);
    rig.console.insert("mode.run", 1.0);
    rig.console.insert("joystick.x", 0.8);
    rig.run(5.0);
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Normal, "RUN");
    assert_eq!(rig.panel("status.mode"), 0.0);
    assert!(rov(&rig).state().nu[0] > 0.3, "ahead: u = {}", rov(&rig).state().nu[0]);
    for thruster in 1..=4 {
        let rpm = rig.panel(&format!("rov.thruster_rpm_{thruster}"));
        assert!(rpm > 300.0, "thruster {thruster} pushes ahead: {rpm} rpm");
    }
    rig.console.insert("mode.on", 0.0);
    rig.run(0.2);
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Ready, "OFF disarms");
    assert_eq!(rov(&rig).state().nu[0], 0.0, "and puts the vehicle back at rest");
}

#[test]
fn hold_freezes_the_vehicle_and_every_display_frame_exactly() {
    let mut rig = switched_on_and_running();
    rig.console.insert("joystick.x", 0.5);
    rig.console.insert("heading.setpoint", 45.0);
    rig.run(6.0);
    rig.console.insert("mode.run", 0.0);
    rig.console.insert("mode.hold", 1.0);
    rig.run(0.1);
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Freeze);
    rig.run(0.1);
    assert_eq!(rig.panel("status.mode"), 1.0, "the status frame says hold (freeze)");
    let frozen = *rov(&rig).state();
    let before: Vec<u64> = ["rov.depth", "rov.heading", "rov.thruster_rpm_1", "rov.thruster_rpm_5"]
        .iter()
        .map(|q| rig.raw(q))
        .collect();
    rig.console.insert("joystick.x", -1.0);
    rig.run(5.0);
    assert_eq!(*rov(&rig).state(), frozen, "HOLD: the state bit for bit, whatever the sticks do");
    let after: Vec<u64> = ["rov.depth", "rov.heading", "rov.thruster_rpm_1", "rov.thruster_rpm_5"]
        .iter()
        .map(|q| rig.raw(q))
        .collect();
    assert_eq!(after, before, "and the displays' raw counts");
    let vehicle = rig.bridge.vehicle();
    for (quantity, factor) in
        [("rov.depth", 0.1), ("rov.heading", 0.1), ("rov.depth_rate", 0.1), ("rov.thruster_rpm_2", 1.0)]
    {
        let expected =
            (vehicle.quantity(hilbridge::roles::find(quantity).unwrap()).unwrap() / factor).round() as i64;
        let raw = rig.raw(quantity) as i64;
        let raw = if quantity == "rov.depth_rate" || quantity.contains("rpm") {
            i64::from(raw as u16 as i16)
        } else {
            raw
        };
        assert_eq!(raw, expected, "{quantity}: raw {raw}, the vehicle's value scaled {expected}");
    }
}

#[test]
fn a_stale_or_half_turned_selector_holds_instead_of_resetting() {
    let mut rig = switched_on_and_running();
    rig.console.insert("joystick.x", 0.5);
    rig.run(4.0);
    rig.muted.push("mode_selector");
    rig.run(0.5);
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Freeze, "a stale selector holds");
    assert!(rov(&rig).state().nu[0] > 0.1, "the session is not thrown back to its start");
    assert_eq!(rig.bridge.lifecycle(), Lifecycle::Armed, "the mode selector is not a critical input");
    rig.muted.clear();
    rig.run(0.2);
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Normal, "back in RUN with its frames");
    rig.console.insert("mode.run", 0.0);
    rig.run(0.2);
    assert_eq!(rig.bridge.vehicle().mode(), Mode::Freeze, "between positions: HOLD");
}

#[test]
fn the_heading_hold_turns_to_the_selector_and_the_twist_trims_it_thirty_degrees() {
    let mut rig = switched_on_and_running();
    rig.console.insert("heading.setpoint", 90.0);
    rig.run(20.0);
    let heading = rig.panel("rov.heading");
    assert!((heading - 90.0).abs() < 1.0, "turned to 090: display {heading}");
    assert!((rig.panel("rov.heading_setpoint") - 90.0).abs() < 0.1);
    let depth = rig.panel("rov.depth");
    assert!((depth - 50.0).abs() < 0.3, "the depth hold kept 50 m: {depth}");
    rig.console.insert("joystick.twist", 1.0);
    rig.run(20.0);
    let setpoint = rig.panel("rov.heading_setpoint");
    assert!((setpoint - 120.0).abs() < 0.2, "full twist trims +30°: {setpoint}");
    assert!(
        (rig.panel("rov.heading") - 120.0).abs() < 1.0,
        "and the vehicle follows: {}",
        rig.panel("rov.heading")
    );
}

#[test]
fn the_same_console_gives_the_same_display_frames_bit_for_bit() {
    let session = || {
        let mut rig = switched_on_and_running();
        rig.console.insert("joystick.x", 0.7);
        rig.console.insert("joystick.y", -0.4);
        rig.run(5.0);
        rig.console.insert("heading.setpoint", 200.0);
        rig.console.insert("depth.auto", 0.0);
        rig.console.insert("joystick.z", 0.3);
        rig.run(10.0);
        rig.sent_log
    };
    let (a, b) = (session(), session());
    assert!(a.len() > 500, "{} frames", a.len());
    assert_eq!(a, b);
}

mod scenarios {
    //! The shipped SUB 300 scenarios (`hw-profiles/scenarios/sub300-*.toml`) for `sim run`.

    use hilbridge::scenario::rov::{self, RovSample, column};

    use crate::repo_path;

    fn rows_of(name: &str) -> Vec<RovSample> {
        let scenario = rov::load(&repo_path(&format!("hw-profiles/scenarios/{name}.toml")))
            .unwrap_or_else(|e| panic!("{e}"));
        let mut rows = Vec::new();
        rov::run(&scenario, |s| rows.push(*s), |_| {}).unwrap();
        rows
    }

    fn at(rows: &[RovSample], time_s: f64, name: &str) -> f64 {
        let row = rows.iter().min_by(|a, b| (a[0] - time_s).abs().total_cmp(&(b[0] - time_s).abs())).unwrap();
        row[column(name).unwrap()]
    }

    fn over(rows: &[RovSample], (from_s, to_s): (f64, f64), name: &str, pick: fn(f64, f64) -> f64) -> f64 {
        let c = column(name).unwrap();
        rows.iter().filter(|r| r[0] >= from_s && r[0] <= to_s).map(|r| r[c]).reduce(pick).unwrap()
    }

    /// The first time from which `name` stays within `band` of `target` until `to_s`.
    fn settled_from(rows: &[RovSample], to_s: f64, name: &str, target: f64, band: f64) -> f64 {
        let c = column(name).unwrap();
        let last_out = rows.iter().filter(|r| r[0] <= to_s && (r[c] - target).abs() > band).map(|r| r[0]);
        last_out.reduce(f64::max).unwrap_or(0.0)
    }

    #[test]
    /// Measured: within 1° of 090 from 20.5 s (10.5 s after the change), 0.16° overshoot; the
    /// twist's trim to 120 settles the same way; depth held within 4 cm.
    fn the_heading_change_settles_within_eleven_seconds_and_the_twist_trims_thirty_degrees() {
        let rows = rows_of("sub300-heading-change");
        let settled = settled_from(&rows, 60.0, "heading_deg", 90.0, 1.0);
        assert!(settled > 10.0 && settled < 21.0, "within 1° of 090 from {settled} s");
        let overshoot = over(&rows, (10.0, 60.0), "heading_deg", f64::max) - 90.0;
        assert!(overshoot < 0.5, "overshoot {overshoot}°");
        assert_eq!(at(&rows, 70.0, "heading_setpoint_deg"), 120.0, "full twist: +30°");
        let trimmed = settled_from(&rows, 100.0, "heading_deg", 120.0, 1.0);
        assert!(trimmed < 71.0, "within 1° of 120 from {trimmed} s");
        let depth_error = over(&rows, (0.0, 100.0), "depth_m", f64::max) - 50.0;
        assert!(depth_error.abs() < 0.1, "depth hold: {depth_error} m");
    }

    #[test]
    /// Measured: 54 m/min on half Z; the hold catches the depth at 70.0 m with 0.27 m of
    /// overshoot and holds it within 1 cm; the heading stays at 000.
    fn the_depth_change_dives_on_the_thumbwheel_and_the_hold_catches_it() {
        let rows = rows_of("sub300-depth-change");
        let rate = at(&rows, 25.0, "depth_rate_m_min");
        assert!(rate > 45.0 && rate < 65.0, "half Z dives at {rate} m/min");
        let deepest = over(&rows, (0.0, 90.0), "depth_m", f64::max);
        assert!(deepest > 70.0 && deepest < 70.5, "the hold catches it: deepest {deepest} m");
        assert!((at(&rows, 90.0, "depth_m") - 70.0).abs() < 0.1, "held: {}", at(&rows, 90.0, "depth_m"));
        let heading =
            over(
                &rows,
                (0.0, 90.0),
                "heading_deg",
                |a, b| if a.min(360.0 - a) > b.min(360.0 - b) { a } else { b },
            );
        assert!(heading.min(360.0 - heading) < 0.5, "the heading hold kept 000: worst {heading}°");
    }

    #[test]
    /// Measured: 3.8 m of drift in the 20 s hands-off, back within 0.3 m by 40 s and within
    /// 1.2 cm from 60 s, the two thrusters working against the current at about 140 rpm.
    fn station_keeping_flies_back_and_holds_against_the_current() {
        let rows = rows_of("sub300-station-keeping");
        let drift = at(&rows, 20.0, "station_error_m");
        assert!(drift > 3.0, "the current sets it off station: {drift} m");
        assert!(at(&rows, 20.0, "east_m") > 3.0, "to the east, with the current");
        assert!(at(&rows, 40.0, "station_error_m") < 0.5);
        let worst = over(&rows, (60.0, 150.0), "station_error_m", f64::max);
        assert!(worst < 0.05, "held within {worst} m");
        assert!(at(&rows, 150.0, "rpm_1").abs() > 50.0, "the thrusters hold it against the current");
    }

    #[test]
    fn sim_run_runs_an_rov_scenario_into_csv_and_chart() {
        let (summary, text, chart) = crate::scenarios::sim_run("sub300-heading-change");
        assert!(summary.starts_with("sub300-heading-change: 100 s simulated in "), "{summary}");
        let mut lines = text.lines();
        assert!(
            lines.next().unwrap().starts_with("time_s,north_m,east_m,depth_m,roll_deg,pitch_deg,heading_deg")
        );
        assert_eq!(lines.count(), 401, "a row every 0.25 s plus the initial one");
        assert!(chart.contains("heading_setpoint_deg [deg]") && chart.contains("rpm_4 [rpm]"));
        let (kept, _, png) = crate::scenarios::sim_run_png("sub300-station-keeping");
        assert!(kept.contains("heading 0° (setpoint 0°)"), "a heading just under 360 prints as 0: {kept}");
        assert_eq!(&png[..4], b"\x89PNG", "--chart FILE.png draws a PNG");
    }

    #[test]
    fn an_rov_scenario_error_names_the_line_key_and_the_modes() {
        let dir = std::env::temp_dir().join(format!("hilbridge-bad-rov-scenario-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("bad.toml");
        let vehicle = repo_path("hw-profiles/vehicles/sub300.toml");
        let text = format!(
            "[rov_scenario]\nname = \"bad\"\nvehicle = \"{}\"\nstep_s = 0.05\nduration_s = 10\n\n[console]\nmode = \"running\"\n",
            vehicle.display()
        );
        std::fs::write(&file, text).unwrap();
        let error = rov::load(&file).unwrap_err().to_string();
        let expected = format!(
            "{}:8:8: console.mode = \"running\": unknown mode 'running' (hint: off, initial_condition, run or hold)",
            file.display()
        );
        assert!(error.contains(&expected), "{error}");
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// The BlueROV2 in the same runner, behind the vehicle trait: a constant wrench gives the
    /// surge speed the paper's damping balances, in the common SI columns.
    #[test]
    fn a_bluerov2_under_a_constant_wrench_reaches_the_speed_of_its_published_damping() {
        let rows = rows_of("bluerov2-surge-wrench");
        let expected = (-13.7 + (13.7f64.powi(2) + 4.0 * 141.0 * 50.0).sqrt()) / (2.0 * 141.0);
        let u = at(&rows, 60.0, "u_m_s");
        assert!((u - expected).abs() < 1e-6, "u {u} against {expected}");
        assert!(at(&rows, 60.0, "pitch_rad").abs() < 1e-6 && at(&rows, 60.0, "w_m_s").abs() < 1e-6);
        assert!((at(&rows, 60.0, "down_m") - 5.0).abs() < 1e-6, "neither sinks nor rises");
        assert_eq!(over(&rows, (0.0, 60.0), "rpm_1", f64::max), 0.0, "thrusters idle");
    }

    #[test]
    fn the_bluerov2_turns_the_short_way_and_its_yaw_column_runs_on_through_north() {
        let rows = rows_of("bluerov2-heading-change");
        assert!(settled_from(&rows, 40.0, "heading_deg", 90.0, 1.0) < 18.0, "within 1° of 090 by 18 s");
        assert!(settled_from(&rows, 70.0, "heading_deg", 300.0, 1.0) < 50.0, "within 1° of 300 by 50 s");
        let yaw = at(&rows, 70.0, "yaw_rad");
        assert!((yaw - (-60f64).to_radians()).abs() < 0.02, "turned to port through north: yaw_rad {yaw}");
        assert!(over(&rows, (5.0, 70.0), "depth_m", f64::max) - 5.0 < 0.05, "the depth hold keeps 5 m");
    }
}

/// The instructor's thruster failures (the station's emergencies for an ROV): a failed
/// thruster stops and the vehicle flies on, worse, on the others.
#[test]
fn an_instructor_failed_thruster_stops_and_the_others_fly_on() {
    use hilbridge::dynamics::ControlImage;
    use hilbridge::roles::find;
    for (kind, thrusters) in [("sub300", 5), ("bluerov2", 8)] {
        let path = crate::repo_path(&format!("hw-profiles/vehicles/{kind}.toml"));
        let mut vehicle = hilbridge::vehicle::registry::load(&path, Default::default()).unwrap();
        assert_eq!(vehicle.failures().len(), thrusters, "{kind}");
        assert_eq!(vehicle.failures()[0], "thruster_1");
        let mut image = ControlImage::default();
        for role in ["mode.on", "mode.run"] {
            image.set(find(role).unwrap(), 1.0, true);
        }
        image.set(find("joystick.x").unwrap(), 0.8, true);
        image.instructor.failures = 1;
        for _ in 0..300 {
            vehicle.step(&image, 0.02);
        }
        let rpm = |n: usize| vehicle.quantity(find(&format!("rov.thruster_rpm_{n}")).unwrap()).unwrap();
        assert_eq!(rpm(1), 0.0, "{kind}: thruster 1 failed");
        assert!(rpm(2).abs() > 100.0, "{kind}: thruster 2 runs: {} rpm", rpm(2));
        assert!(vehicle.recorded_state().nu[0] > 0.05, "{kind}: it still makes way ahead");
    }
}

#[test]
fn the_camera_joystick_pans_and_tilts_the_head_at_the_profiles_rates_into_its_limits() {
    let mut rig = switched_on_and_running();
    let start = rig.bridge.view();
    assert_eq!((start.pan_rad, start.tilt_rad), (0.0, 0.0), "the head looks ahead at start");
    assert_eq!(start.visibility_m, Some(4.0), "the console profile's [view] visibility");
    rig.console.insert("camera.pan", 0.5);
    rig.console.insert("camera.tilt", -1.0);
    rig.run(2.0);
    let turned = rig.bridge.view();
    // Half the 30 °/s pan for 2 s, full 20 °/s down for 2 s (one cycle of the input's latency).
    assert!((turned.pan_rad.to_degrees() - 30.0).abs() < 0.7, "pan {}", turned.pan_rad.to_degrees());
    assert!((turned.tilt_rad.to_degrees() + 40.0).abs() < 0.9, "tilt {}", turned.tilt_rad.to_degrees());
    rig.run(5.0);
    let stopped = rig.bridge.view();
    assert!((stopped.tilt_rad.to_degrees() + 90.0).abs() < 1e-9, "down to the -90° limit");
    rig.console.insert("camera.pan", 0.0);
    rig.console.insert("camera.tilt", 0.0);
    rig.run(1.0);
    let held = rig.bridge.view().pan_rad;
    rig.run(1.0);
    assert_eq!(rig.bridge.view().pan_rad, held, "centred joystick: the head holds");
}

#[test]
fn the_instructor_sets_the_visibility_and_the_zoom_inside_the_profiles_limits() {
    use hilbridge::cycle::Command;
    let mut rig = switched_on_and_running();
    rig.bridge.apply(Command::SetVisibility { visibility_m: Some(12.5) });
    rig.bridge.apply(Command::SetFieldOfView { field_of_view_deg: 120.0 });
    let view = rig.bridge.view();
    assert_eq!(view.visibility_m, Some(12.5));
    assert!((view.field_of_view_rad.to_degrees() - 80.0).abs() < 1e-9, "held at the widest, 80°");
    rig.bridge.apply(Command::SetVisibility { visibility_m: None });
    assert_eq!(rig.bridge.view().visibility_m, None, "infinite");
    let refused = rig.bridge.counters().commands_refused;
    rig.bridge.apply(Command::SetVisibility { visibility_m: Some(f64::NAN) });
    rig.bridge.apply(Command::SetFieldOfView { field_of_view_deg: 0.0 });
    assert_eq!(rig.bridge.counters().commands_refused, refused + 2, "nonsense is refused and counted");
    assert_eq!(rig.bridge.view().visibility_m, None);
}
