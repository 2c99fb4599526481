//! A long recording for measuring the debrief: `cargo run --release --example long_recording --
//! DIR HOURS` writes `DIR/cycles.bin` and `DIR/commands.log` of a UTNRS cab session of HOURS
//! at 100 Hz (a slow dive and climb, a heading that turns, the dials following them, armed
//! throughout, a current set and cleared every ten minutes), with the profile texts kept, as
//! the station's debrief reads them. It writes a new folder only, never over one.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use hilbridge::profile::{ChannelMap, Checks};
use hilbridge::record::{CycleLayout, SessionHeader, write_header, write_row};

const CAB: &str = "hw-profiles/utnrs-cab.toml";
const VEHICLE: &str = "hw-profiles/vehicles/utnrs.toml";
const RATE_HZ: f64 = 100.0;

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [dir, hours] = args.as_slice() else {
        return Err("usage: long_recording DIR HOURS".into());
    };
    let hours: f64 = hours.parse().map_err(|e| format!("hours {hours:?}: {e}"))?;
    if !(hours.is_finite() && hours > 0.0 && hours <= 24.0) {
        return Err(format!("hours {hours}: must be more than 0 and at most 24"));
    }
    let dir = PathBuf::from(dir);
    if dir.exists() {
        return Err(format!("{} exists already: a recording is never written over", dir.display()));
    }
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    write(&dir, (hours * 3600.0 * RATE_HZ) as u64).map_err(|e| format!("{}: {e}", dir.display()))
}

fn text(path: &str) -> std::io::Result<String> {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(path))
}

fn write(dir: &Path, cycles: u64) -> std::io::Result<()> {
    let (profile, vehicle) = (text(CAB)?, text(VEHICLE)?);
    let map: ChannelMap = hilbridge::profile::parse_with(CAB, &profile, Checks::WithoutActuatorBounds)
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    let header = SessionHeader {
        profile: CAB.into(),
        vehicle: VEHICLE.into(),
        rate_hz: RATE_HZ,
        arm_on_start: true,
        integrator: "rk4".into(),
        overrun_fault_streak: 3,
        interfaces: map.buses.iter().map(|b| format!("vcan-{}", b.name)).collect(),
        layout: CycleLayout::new(&map),
        first_tick: 0,
        realtime: false,
        profile_text: Some(profile),
        vehicle_text: Some(vehicle),
    };
    let mut out = BufWriter::with_capacity(1 << 20, std::fs::File::create_new(dir.join("cycles.bin"))?);
    write_header(&mut out, &header)?;
    let columns = &header.layout.columns;
    let mut row = vec![0.0; columns.len()];
    for tick in 1..=cycles {
        fill(&mut row, columns, tick);
        write_row(&mut out, &row)?;
    }
    out.flush()?;
    let mut commands = BufWriter::new(std::fs::File::create_new(dir.join("commands.log"))?);
    for minutes in (5..).step_by(10).take_while(|m| (*m as f64) * 60.0 * RATE_HZ < cycles as f64) {
        let tick = minutes * 60 * RATE_HZ as u64;
        writeln!(
            commands,
            r#"{{"tick":{tick},"command":"set_current","speed_m_s":0.5,"towards_deg":90.0}}"#
        )?;
        writeln!(commands, r#"{{"tick":{},"command":"clear_current"}}"#, tick + 120 * RATE_HZ as u64)?;
    }
    commands.flush()
}

/// One cycle's row: armed, the dive, the heading, the dials following them.
fn fill(row: &mut [f64], columns: &[String], tick: u64) {
    let t = tick as f64 / RATE_HZ;
    let depth_m = 200.0 + 150.0 * (t / 1800.0).sin();
    let heading_rad = (t / 600.0) % std::f64::consts::TAU;
    for (value, column) in row.iter_mut().zip(columns) {
        *value = match column.as_str() {
            "tick" => tick as f64,
            "lifecycle" => 2.0,
            "level" => 1.0,
            "state.north_m" => 2.0 * t * heading_rad.cos(),
            "state.east_m" => 2.0 * t * heading_rad.sin(),
            "state.down_m" => depth_m,
            "state.yaw_rad" => heading_rad,
            "state.u_m_s" => 2.0,
            "state.time_s" => t,
            "output.instrument.depth" => depth_m / 0.3048,
            "output.instrument.heading" => heading_rad.to_degrees(),
            "output.instrument.speed_through_water" => 2.0 * 3600.0 / 1852.0,
            "output.status.cycle_counter" => (tick % 65536) as f64,
            "lamp.armed" | "lamp.ready_simulate" => 1.0,
            _ => 0.0,
        };
    }
}
