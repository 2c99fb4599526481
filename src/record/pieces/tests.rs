//! The row file's reads against a recording written here, rows dropped in it.

use super::*;
use crate::record::{CycleLayout, FIXED_COLUMNS, write_header, write_row};

/// A header of the fixed columns, one bus and one more column.
fn header() -> SessionHeader {
    let mut columns: Vec<String> = FIXED_COLUMNS.iter().map(|c| (*c).to_owned()).collect();
    columns.extend(["bus_state.cab".to_owned(), "state.north_m".to_owned()]);
    SessionHeader {
        profile: "cab.toml".into(),
        vehicle: "utnrs.toml".into(),
        rate_hz: 100.0,
        arm_on_start: false,
        integrator: "rk4".into(),
        overrun_fault_streak: 3,
        interfaces: vec!["vcan0".into()],
        layout: CycleLayout { columns },
        first_tick: 0,
        realtime: false,
        profile_text: None,
        vehicle_text: None,
    }
}

/// A row for `tick`: its tick first, its north last (tick / 10).
fn row(tick: u64) -> Vec<f64> {
    let mut row = vec![0.0; FIXED_COLUMNS.len() + 2];
    row[0] = tick as f64;
    row[FIXED_COLUMNS.len() + 1] = tick as f64 / 10.0;
    row
}

/// A recording of cycles 1..=1000 but 501..=600 (dropped), and half a row torn off its end.
fn recording(name: &str) -> (std::path::PathBuf, Vec<u64>) {
    let dir = scratch(name);
    let mut bytes = Vec::new();
    write_header(&mut bytes, &header()).unwrap();
    let ticks: Vec<u64> = (1..=1000).filter(|t| !(501..=600).contains(t)).collect();
    for tick in &ticks {
        write_row(&mut bytes, &row(*tick)).unwrap();
    }
    bytes.extend_from_slice(&[0; 20]);
    std::fs::write(dir.join("cycles.bin"), bytes).unwrap();
    (dir, ticks)
}

/// An empty folder of this test's own.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbridge-pieces-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn any_row_is_read_by_its_index_and_a_torn_end_is_not_a_row() {
    let (dir, ticks) = recording("index");
    let file = RowFile::open(&dir).unwrap();
    assert_eq!((file.rows(), file.torn_bytes(), file.width()), (900, 20, 13));
    let mut values = vec![0.0; 13];
    file.read_row(899, &mut values).unwrap();
    assert_eq!(values, row(1000));
    file.read_row(0, &mut values).unwrap();
    assert_eq!(values, row(ticks[0]));
    assert!(file.read_row(900, &mut values).unwrap_err().ends_with("cycles.bin: no row 901 of 900"));
}

#[test]
fn a_run_of_rows_takes_every_kth_and_stops_at_the_end() {
    let (dir, ticks) = recording("run");
    let file = RowFile::open(&dir).unwrap();
    let mut out = Vec::new();
    assert_eq!(file.read_rows(10, 3, 1, &mut out).unwrap(), 3);
    assert_eq!(out.chunks(13).map(|r| r[0] as u64).collect::<Vec<_>>(), ticks[10..13]);
    out.clear();
    assert_eq!(file.read_rows(880, 100, 7, &mut out).unwrap(), 3, "rows 880, 887 and 894 of 900");
    assert_eq!(out.chunks(13).map(|r| r[0] as u64).collect::<Vec<_>>(), [ticks[880], ticks[887], ticks[894]]);
    assert_eq!(file.read_rows(900, 10, 1, &mut out).unwrap(), 0);
    assert_eq!(out.len(), 3 * 13, "appended, never cleared");
}

#[test]
fn a_cycle_is_found_across_the_rows_a_full_pool_dropped() {
    let (dir, _) = recording("tick");
    let file = RowFile::open(&dir).unwrap();
    assert_eq!(file.row_at_tick(1.0).unwrap(), 0);
    assert_eq!(file.row_at_tick(0.0).unwrap(), 0, "before the first: the first");
    assert_eq!(file.row_at_tick(500.0).unwrap(), 499);
    assert_eq!(file.row_at_tick(550.0).unwrap(), 500, "a dropped cycle: the next one recorded, 601");
    assert_eq!(file.row_at_tick(601.0).unwrap(), 500);
    assert_eq!(file.row_at_tick(1000.0).unwrap(), 899);
    assert_eq!(file.row_at_tick(1000.5).unwrap(), 900, "after the last: none");
}

#[test]
fn a_pass_visits_every_row_in_order_a_piece_at_a_time() {
    let (dir, ticks) = recording("pass");
    let file = RowFile::open(&dir).unwrap();
    let mut seen = Vec::new();
    file.pass(|index, row| seen.push((index, row[0] as u64, row[12]))).unwrap();
    assert_eq!(seen.len(), 900);
    assert!(seen.iter().enumerate().all(|(i, (index, tick, north))| *index == i as u64
        && *tick == ticks[i]
        && *north == ticks[i] as f64 / 10.0));
}

#[test]
fn a_file_that_is_not_a_recording_is_refused_naming_it() {
    let dir = scratch("refused");
    std::fs::write(dir.join("cycles.bin"), "hello\n").unwrap();
    let error = RowFile::open(&dir).unwrap_err();
    assert!(error.contains("cycles.bin: not a hilbridge cycle record"), "{error}");
    let missing = RowFile::open(&dir.join("nowhere")).unwrap_err();
    assert!(missing.starts_with("cannot open "), "{missing}");
}
