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
    let mut terminal = Terminal::new(TestBackend::new(140, 120)).unwrap();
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
    assert!(header.contains("20 frames") && header.contains("period 20.0 ms (expected 100 ms)"), "{header}");
    assert!(!header.contains("STALE"), "fresh: {header}");
    let rudder_line = line_with(&lines, "  rudder");
    assert!(rudder_line.contains("helm.rudder = 45 deg"), "{rudder_line}");
    assert!(rudder_line.contains('█') && rudder_line.contains('░'), "a bar: {rudder_line}");
    assert!(line_with(&lines, "daq_buttons").contains("STALE"), "never seen: stale");
    assert!(lines[0].contains("mode: sink/freeze"), "{}", lines[0]);
    let errors = line_with(&lines, "  cab: ");
    assert!(errors.contains("1 error frames") && errors.contains("protocol violation 1"), "{errors}");

    let later = screen(&monitor, 0.60);
    assert!(line_with(&later, "daq_analog_a").contains("STALE"), "220 ms without it: stale");

    monitor.filter = "rudder".into();
    monitor.paused = true;
    let filtered = screen(&monitor, 0.40);
    assert!(filtered.iter().any(|l| l.contains("  rudder")), "the rudder is kept");
    assert!(!filtered.iter().any(|l| l.contains("throttle_main")), "other signals are filtered out");
    assert!(filtered[0].contains("PAUSED") && filtered[0].contains("filter: rudder"), "{}", filtered[0]);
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
