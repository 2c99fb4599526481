//! The monitor's screen, rendered on ratatui's TestBackend from known frames: decoded values
//! with units and roles, bars, measured against expected periods, a stale message, the mode
//! from the status frame, error frames by cause, and the filter.

use hilbridge::frame::Frame;
use hilbridge::monitor::Monitor;
use hilbridge::profile::ChannelMap;
use hilbridge::transport::Health;
use ratatui::Terminal;
use ratatui::backend::TestBackend;

use crate::repo_path;

fn screen(monitor: &Monitor, now_s: f64) -> Vec<String> {
    screen_of(monitor, now_s, (140, 120))
}

fn screen_of(monitor: &Monitor, now_s: f64, (width, height): (u16, u16)) -> Vec<String> {
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    terminal.draw(|f| monitor.draw(f, now_s)).unwrap();
    let buffer = terminal.backend().buffer();
    (0..buffer.area.height)
        .map(|y| (0..buffer.area.width).map(|x| buffer[(x, y)].symbol().to_owned()).collect::<String>())
        .collect()
}

fn line_with<'a>(lines: &'a [String], text: &str) -> &'a str {
    lines
        .iter()
        .find(|l| l.contains(text))
        .unwrap_or_else(|| panic!("no line with {text:?}:\n{}", lines.join("\n")))
}

#[test]
fn the_monitor_shows_values_periods_a_stale_message_the_mode_and_error_causes() {
    let map = ChannelMap::load(&repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let rudder = map.analogs.iter().position(|a| a.role.spec().name == "helm.rudder").unwrap();
    let counts = map.physical_value(hilbridge::profile::Channel::Analog(rudder), 45.0) as u64;
    let analog_a = map.messages.iter().find(|m| m.name == "daq_analog_a").unwrap();
    let mut payload = [0u8; 8];
    payload[6] = (counts & 0xFF) as u8;
    payload[7] = (counts >> 8) as u8;
    let daq = Frame::data_frame(analog_a.id, &payload).unwrap();
    let status = map.messages.iter().find(|m| m.name == "bridge_status").unwrap();
    let mode_frame = map.encode_message(map.messages.iter().position(|m| m.id == status.id).unwrap(), |c| {
        if map.role_of(c).spec().name == "status.mode" { 1.0 } else { 0.0 }
    });
    let mut monitor = Monitor::new(map.clone());
    for k in 0..20 {
        monitor.ingest(analog_a.bus, &daq, f64::from(k) * 0.02);
    }
    monitor.ingest(status.bus, &mode_frame, 0.38);
    let mut health = Health::default();
    let error = Frame::error(0x0000_0008, &[0, 0, 0x10, 0, 0, 0, 0, 0]).unwrap();
    health.count_received(&error);
    monitor.set_health(0, health);

    let lines = screen(&monitor, 0.40);
    let header = line_with(&lines, "daq_analog_a");
    assert!(
        header.contains("20 frames") && header.contains("period 20.0 ms (stale after 100 ms)"),
        "{header}"
    );
    let dials = line_with(&lines, "panel_dials_a");
    assert!(
        dials.contains("(expected 50 ms)") || dials.contains("(expected 100 ms)"),
        "a to_rig message's period: {dials}"
    );
    assert!(!header.contains("STALE"), "fresh: {header}");
    let rudder_line = line_with(&lines, "  rudder");
    assert!(rudder_line.contains("helm.rudder = 45 deg"), "{rudder_line}");
    assert!(rudder_line.contains('█') && rudder_line.contains('░'), "a bar: {rudder_line}");
    assert!(line_with(&lines, "daq_buttons").contains("STALE"), "never seen: stale");
    assert!(lines[0].contains("mode: sink/freeze"), "{}", lines[0]);
    let errors = line_with(&lines, "  cab: ");
    assert!(errors.contains("1 error frames") && errors.contains("protocol violation 1"), "{errors}");
    assert!(
        line_with(&lines, "  motion: ").contains("not watched (no --bus motion=...)"),
        "a bus without a transport is not shown as Active"
    );

    let later = screen(&monitor, 0.60);
    assert!(line_with(&later, "daq_analog_a").contains("STALE"), "220 ms without it: stale");

    monitor.filter = "rudder".into();
    monitor.paused = true;
    let filtered = screen(&monitor, 0.40);
    assert!(filtered.iter().any(|l| l.contains("  rudder")), "the rudder is kept");
    assert!(!filtered.iter().any(|l| l.contains("throttle_main")), "other signals are filtered out");
    assert!(filtered[0].contains("PAUSED") && filtered[0].contains("filter: rudder"), "{}", filtered[0]);
}

/// The table is longer than the screen: it scrolls, says which rows it shows, and the motion
/// bus's messages at its end are reached without the filter (issue 41, item 22).
#[test]
fn a_table_longer_than_the_screen_scrolls_to_its_end() {
    let map = ChannelMap::load(&repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let mut monitor = Monitor::new(map);
    let top = screen_of(&monitor, 0.0, (200, 50));
    assert!(!top.iter().any(|l| l.contains("motion_angular")), "off the screen at first");
    assert!(top.iter().any(|l| l.contains("rows 1–")), "the rows shown are named");
    monitor.scroll_by(isize::MAX / 2, 0.0);
    let end = screen_of(&monitor, 0.0, (200, 50));
    assert!(end.iter().any(|l| l.contains("motion_angular")), "the end is reached:\n{}", end.join("\n"));
    monitor.scroll_by(-1_000_000, 0.0);
    assert_eq!(monitor.scroll, 0);
}

#[test]
fn the_monitor_names_the_mode_as_the_sub300_console_does() {
    let map = ChannelMap::load(&repo_path("hw-profiles/sub300-console.toml")).unwrap();
    let status = map.messages.iter().position(|m| m.name == "bridge_status").unwrap();
    let mut monitor = Monitor::new(map.clone());
    for (mode, name) in [(1.0, "mode: hold"), (0.0, "mode: run"), (2.0, "mode: initial condition or off")] {
        let frame = map
            .encode_message(status, |c| if map.role_of(c).spec().name == "status.mode" { mode } else { 0.0 });
        monitor.ingest(map.messages[status].bus, &frame, 1.0);
        let lines = screen(&monitor, 1.0);
        assert!(lines[0].contains(name), "{}", lines[0]);
    }
}

#[test]
fn the_monitor_lists_the_dis_exercise_nearest_first() {
    let map = ChannelMap::load(&repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let mut monitor = Monitor::new(map);
    let contact = |id: &str, marking: &str, range_m: f64| hilbridge::dis::contacts::ContactView {
        id: id.into(),
        marking: marking.into(),
        entity_type: "1.3.225.6.0.0.0".into(),
        force: 2,
        position: hilbridge::dis::geodesy::Geodetic {
            latitude_deg: 32.66,
            longitude_deg: -117.3,
            height_m: 0.0,
        },
        ned_m: [range_m, 0.0, 12.5],
        range_m,
        bearing_deg: 0.0,
        heading_deg: 90.0,
        speed_m_s: 5.0,
        age_s: 0.4,
        frozen: id == "2:3:5",
    };
    monitor.set_exercise(vec![contact("2:3:4", "FAR", 3000.0), contact("2:3:5", "NEAR", 800.0)]);
    let lines = screen(&monitor, 1.0);
    assert!(line_with(&lines, "DIS exercise").contains("2 entities heard"));
    let near = lines.iter().position(|l| l.contains("NEAR")).unwrap();
    let far = lines.iter().position(|l| l.contains("FAR")).unwrap();
    assert!(near < far, "nearest first");
    let row = line_with(&lines, "NEAR");
    for text in [
        "2:3:5",
        "1.3.225.6.0.0.0",
        "range     800 m",
        "depth   12.5 m",
        "heading  90.0°",
        "5.0 m/s",
        "frozen",
    ] {
        assert!(row.contains(text), "{text:?} in {row:?}");
    }
    monitor.set_exercise(Vec::new());
    assert!(line_with(&screen(&monitor, 1.0), "no other entity heard").trim_start().starts_with("no other"));
}

/// `hilbridge` run as a user runs it, stdin closed and stdout a pipe.
fn piped(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_hilbridge"))
        .args(args)
        .current_dir(repo_path(""))
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap()
}

#[test]
fn without_a_terminal_the_timed_monitor_prints_its_screen_and_without_a_duration_says_why() {
    let timed =
        piped(&["monitor", "--profile", "utnrs-cab", "--bus", "cab=virtual:alone", "--duration-s", "0.5"]);
    let text = String::from_utf8_lossy(&timed.stdout);
    assert!(timed.status.success(), "{}", String::from_utf8_lossy(&timed.stderr));
    assert!(text.starts_with("hilbridge monitor: the last screen, at "), "{text}");
    assert!(text.contains("hilbridge monitor: utnrs-cab  mode: no status frame"), "not paused: {text}");
    assert!(!text.contains("PAUSED"), "stdin at EOF does not pause it: {text}");
    let untimed = piped(&["monitor", "--profile", "utnrs-cab", "--bus", "cab=virtual:alone"]);
    assert_eq!(untimed.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&untimed.stderr)
            .contains("without a terminal the monitor needs --duration-s"),
        "{}",
        String::from_utf8_lossy(&untimed.stderr)
    );
}

/// A tmux server of the test's own (`tmux -L NAME`), killed when dropped.
struct Tmux(String);

impl Tmux {
    fn run(&self, args: &[&str]) -> String {
        let out = std::process::Command::new("tmux")
            .args(["-L", &self.0])
            .args(args)
            .output()
            .expect("tmux is installed (scripts/test installs it)");
        assert!(out.status.success(), "tmux {args:?}: {}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = std::process::Command::new("tmux").args(["-L", &self.0, "kill-server"]).status();
    }
}

/// `demo --monitor` in a 160×50 pseudo-terminal under tmux, read back as a person sees it:
/// the log lines (starting, ready, armed) are in the log pane at the bottom, never written
/// under the screen, and every signal row shows its own role.
#[test]
fn demo_monitor_in_a_terminal_keeps_its_screen_whole_and_its_log_in_a_pane() {
    let tmux = Tmux(format!("hilbridge-test-{}", std::process::id()));
    let command = format!(
        "cd {} && {} demo --monitor --duration-s 60",
        repo_path("").display(),
        env!("CARGO_BIN_EXE_hilbridge")
    );
    tmux.run(&["new-session", "-d", "-x", "160", "-y", "50", "-s", "demo", &command]);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    let screen = loop {
        let screen = tmux.run(&["capture-pane", "-p", "-t", "demo"]);
        if screen.contains("INFO armed: outputs follow the simulation") {
            break screen;
        }
        assert!(std::time::Instant::now() < deadline, "the log pane never showed the arming:\n{screen}");
        std::thread::sleep(std::time::Duration::from_millis(200));
    };
    let lines: Vec<&str> = screen.lines().collect();
    assert!(lines[0].starts_with("hilbridge monitor: utnrs-cab  mode: normal"), "{screen}");
    let pane = lines.iter().position(|l| l.starts_with("log─")).expect("a log pane");
    for (row, line) in lines.iter().enumerate() {
        if line.contains(" INFO ") {
            assert!(row > pane, "a log line under the screen at row {row}:\n{screen}");
        }
    }
    let map = ChannelMap::load(&repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let role_of = |name: &str| {
        let roles: Vec<&str> = map
            .signals
            .iter()
            .filter(|s| s.name == name)
            .filter_map(|s| s.channel.map(|c| map.role_of(c).spec().name))
            .collect();
        (roles.len() == 1).then(|| roles[0])
    };
    let mut checked = 0;
    for line in &lines[..pane] {
        let words: Vec<&str> = line.split_whitespace().collect();
        let Some(equals) = words.iter().position(|w| *w == "=") else { continue };
        if let Some(expected) = role_of(words[0]) {
            assert_eq!(words[equals - 1], expected, "row of {}:\n{screen}", words[0]);
            checked += 1;
        }
    }
    assert!(checked > 20, "{checked} rows checked:\n{screen}");
}

#[test]
fn the_monitor_lists_the_canopen_nodes_heard_with_their_state_and_last_emergency() {
    let map = ChannelMap::load(&repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let mut monitor = Monitor::new(map);
    let frame = |text: &str| hilbridge::candump::parse_compact(text).unwrap();
    monitor.ingest(0, &frame("705#00"), 1.0);
    monitor.ingest(0, &frame("705#7F"), 1.5);
    monitor.ingest(0, &frame("706#05"), 2.0);
    monitor.ingest(0, &frame("085#1023110000000000"), 2.5);
    monitor.ingest(0, &frame("586#4300100091010F00"), 2.6);
    monitor.ingest(0, &frame("7F0#05"), 2.7);
    let lines = screen(&monitor, 3.0);
    assert!(line_with(&lines, "CANopen nodes heard: 2").contains("CANopen"));
    assert!(
        line_with(&lines, "node 5:")
            .contains("node 5: pre-operational, heartbeat 1.5 s ago; EMCY 2310 (current) 0.5 s ago"),
        "{}",
        line_with(&lines, "node 5:")
    );
    assert!(
        line_with(&lines, "node 6:").contains("node 6: operational, heartbeat 1.0 s ago; 1 SDO responses"),
        "{}",
        line_with(&lines, "node 6:")
    );
    assert!(line_with(&lines, "hilbridge monitor").contains("unknown ids: 6"));
}
