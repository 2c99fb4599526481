//! Session records: what the bridge did, cycle by cycle, in a form that can be replayed exactly.
//!
//! A recording directory holds `bus.log` (every frame read and written, candump `-l` lines,
//! in the order the cycle handled them, so can-utils' `canplayer` replays it) and `cycles.bin`:
//! a text header (the columns and the session's settings, one JSON line) followed by one
//! fixed-width row of little-endian f64 per cycle. A row holds what a replay needs to feed the
//! bridge the same cycle again (how many frames it read and wrote, which buses were down or
//! bus-off, whether it overran or was told to park) and what it computed (lifecycle, mode,
//! inputs after calibration, the simulation state, every output), so a replay can check it.
//!
//! The real-time side never allocates or writes a file: [`CycleRecorder`] takes a row buffer
//! from a pool that the cold side refills, and a full pool costs a counted, dropped row.

pub mod buslog;
pub mod pieces;

use std::io::{self, BufRead, Read, Write};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};

use crate::profile::ChannelMap;
pub use buslog::{LoggedFrame, read_bus_log, read_bus_log_in_chunks, rig_lines, write_frame};

/// The first line of `cycles.bin`.
pub const MAGIC: &str = "hilbridge cycles 1";

/// The sim-state columns: η (north, east, down m; roll, pitch, yaw rad) and ν (u, v, w m/s;
/// p, q, r rad/s), then the simulated time.
const STATE_COLUMNS: [&str; 13] = [
    "state.north_m",
    "state.east_m",
    "state.down_m",
    "state.roll_rad",
    "state.pitch_rad",
    "state.yaw_rad",
    "state.u_m_s",
    "state.v_m_s",
    "state.w_m_s",
    "state.p_rad_s",
    "state.q_rad_s",
    "state.r_rad_s",
    "state.time_s",
];

/// The columns of one cycle's row, in order, for a channel map.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CycleLayout {
    /// Column names.
    pub columns: Vec<String>,
}

/// The fixed columns every row starts with, before the per-bus and per-channel ones.
pub const FIXED_COLUMNS: [&str; 11] = [
    "tick",
    "overran",
    "parking_requested",
    "down_mask",
    "rx_count",
    "tx_count",
    "records_dropped",
    "lifecycle",
    "error_code",
    "mode",
    "level",
];

impl CycleLayout {
    /// The columns for `map`: the fixed ones, each bus's state, each analog and discrete input,
    /// the sim state, each output, axis and lamp.
    pub fn new(map: &ChannelMap) -> CycleLayout {
        let mut columns: Vec<String> = FIXED_COLUMNS.iter().map(|c| (*c).to_owned()).collect();
        columns.extend(map.buses.iter().map(|b| format!("bus_state.{}", b.name)));
        columns.extend(map.analogs.iter().map(|a| format!("analog.{}", a.role.spec().name)));
        columns.extend(map.discretes.iter().map(|d| format!("discrete.{}", d.role.spec().name)));
        columns.extend(STATE_COLUMNS.iter().map(|c| (*c).to_owned()));
        columns.extend(map.outputs.iter().map(|o| format!("output.{}", o.quantity.spec().name)));
        columns.extend(map.axes.iter().map(|a| format!("axis.{}", a.quantity.spec().name)));
        columns.extend(map.lamps.iter().map(|l| format!("lamp.{}", l.quantity.spec().name)));
        CycleLayout { columns }
    }

    /// Values per row.
    pub fn width(&self) -> usize {
        self.columns.len()
    }

    /// The index of a column.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}

/// What the session ran with, so a replay can run the same.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SessionHeader {
    /// The profile file.
    pub profile: String,
    /// The vehicle file.
    pub vehicle: String,
    /// Cycles per second.
    pub rate_hz: f64,
    /// `--arm`.
    pub arm_on_start: bool,
    /// The integrator's name (`rk4`, `ab2`).
    pub integrator: String,
    /// `--overrun-fault-streak`.
    pub overrun_fault_streak: u32,
    /// The interface each logical bus ran on, in bus order (the names in `bus.log`).
    pub interfaces: Vec<String>,
    /// The row layout.
    pub layout: CycleLayout,
    /// The cycle the recording starts after: 0 for a recording from the session's start; a
    /// recording started later (through the rig's handle) cannot be replayed from a fresh
    /// bridge, but plots and plays like any other.
    #[serde(default)]
    pub first_tick: u64,
    /// The cycle ran real-time (`run --realtime`), as its status frames said; a replay says
    /// the same.
    #[serde(default)]
    pub realtime: bool,
    /// The channel map's text the session ran with, so the recording replays wherever it is
    /// (absent in recordings made before texts were kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile_text: Option<String>,
    /// The vehicle profile's text the session ran with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle_text: Option<String>,
}

/// The real-time side of the cycle record: a pool of row buffers, taken and handed back
/// without blocking or allocating.
#[derive(Debug)]
pub struct CycleRecorder {
    free: Receiver<Vec<f64>>,
    full: SyncSender<Vec<f64>>,
    dropped: u64,
}

/// The cold side: rows to write, and where to return their buffers.
#[derive(Debug)]
pub struct CycleSink {
    /// Filled rows, in cycle order.
    pub rows: Receiver<Vec<f64>>,
    /// Where written rows go back to be filled again.
    pub free: SyncSender<Vec<f64>>,
}

/// A pool of `slots` rows of `width` values, both ends.
pub fn cycle_pool(width: usize, slots: usize) -> (CycleRecorder, CycleSink) {
    let (free_tx, free_rx) = sync_channel(slots);
    let (full_tx, full_rx) = sync_channel(slots);
    for _ in 0..slots {
        free_tx.send(vec![0.0; width]).expect("the pool has room for every slot");
    }
    (CycleRecorder { free: free_rx, full: full_tx, dropped: 0 }, CycleSink { rows: full_rx, free: free_tx })
}

impl CycleRecorder {
    /// Fills a free row with `fill` and hands it on; with no free row, counts it dropped.
    pub fn record(&mut self, fill: impl FnOnce(&mut [f64], u64)) {
        let Ok(mut row) = self.free.try_recv() else {
            self.dropped += 1;
            return;
        };
        fill(&mut row, self.dropped);
        if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) = self.full.try_send(row) {
            self.dropped += 1;
        }
    }

    /// Rows dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

/// Writes the header of `cycles.bin`.
pub fn write_header(out: &mut impl Write, header: &SessionHeader) -> io::Result<()> {
    writeln!(out, "{MAGIC}")?;
    serde_json::to_writer(&mut *out, header)?;
    writeln!(out)
}

/// Writes one row.
pub fn write_row(out: &mut impl Write, row: &[f64]) -> io::Result<()> {
    for value in row {
        out.write_all(&value.to_le_bytes())?;
    }
    Ok(())
}

/// A `cycles.bin` that cannot be read.
#[derive(Debug)]
pub enum RecordError {
    /// Reading failed.
    Io(io::Error),
    /// The file is not a cycle record, or its header is broken.
    Format(String),
}

impl std::fmt::Display for RecordError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RecordError::Io(error) => write!(f, "cannot read the cycle record: {error}"),
            RecordError::Format(what) => write!(f, "not a hilbridge cycle record: {what}"),
        }
    }
}

impl std::error::Error for RecordError {}

impl From<io::Error> for RecordError {
    fn from(error: io::Error) -> Self {
        RecordError::Io(error)
    }
}

/// What a header must hold before its rows can be read or replayed: the fixed columns first,
/// one bus state column per interface, a cycle rate a session can run at.
fn check_header(header: &SessionHeader) -> Result<(), String> {
    let columns = &header.layout.columns;
    if columns.len() < FIXED_COLUMNS.len() || columns[..FIXED_COLUMNS.len()] != FIXED_COLUMNS {
        return Err(format!(
            "header: the columns do not start with {} (hint: not a recording this version wrote, or a damaged one)",
            FIXED_COLUMNS.join(", ")
        ));
    }
    let buses = columns.iter().filter(|c| c.starts_with("bus_state.")).count();
    if header.interfaces.is_empty() || buses != header.interfaces.len() {
        return Err(format!(
            "header: {} interfaces for {buses} bus state columns (hint: a damaged recording)",
            header.interfaces.len()
        ));
    }
    if !(header.rate_hz.is_finite() && crate::profile::RATE_RANGE_HZ.contains(&header.rate_hz)) {
        return Err(format!(
            "header: rate_hz {} is outside 1..=10000 (hint: a damaged recording)",
            header.rate_hz
        ));
    }
    Ok(())
}

/// A recording's `cycles.bin` as read.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// What the session ran with.
    pub header: SessionHeader,
    /// Every whole row, in cycle order.
    pub rows: Vec<Vec<f64>>,
    /// Bytes of a last row cut off by a kill, left out (0 for a recording that ended cleanly).
    pub torn_bytes: usize,
}

/// The header and rows of the `cycles.bin` in recording directory `dir`; an error names the file.
pub fn read_recording(dir: &std::path::Path) -> Result<Recorded, String> {
    let (header, rows) = open_recording(dir)?;
    let (rows, torn_bytes) = rows.read(&header)?;
    Ok(Recorded { header, rows, torn_bytes })
}

/// The rows of an opened `cycles.bin`, still to be read: all at once, or one at a time as a
/// replay takes them.
#[derive(Debug)]
pub struct PendingRows {
    input: io::BufReader<std::fs::File>,
    path: std::path::PathBuf,
}

impl PendingRows {
    /// Every whole row, and the bytes of a torn last row left out.
    pub fn read(self, header: &SessionHeader) -> Result<(Vec<Vec<f64>>, usize), String> {
        let mut rows = self.rows(header);
        let read = rows.by_ref().collect();
        Ok((read, rows.finish()?))
    }

    /// The rows one at a time; [`RowReader::finish`] then says how they ended.
    pub fn rows(self, header: &SessionHeader) -> RowReader<io::BufReader<std::fs::File>> {
        RowReader::new(self.input, header.layout.width(), self.path.display().to_string())
    }
}

/// Reads a `cycles.bin`'s rows one at a time, after its header: an iterator of whole rows that
/// ends at the end of the file, at a torn last row (its bytes kept for
/// [`RowReader::finish`]) or at a read error (kept likewise).
#[derive(Debug)]
pub struct RowReader<R> {
    input: R,
    file: String,
    bytes: Vec<u8>,
    torn_bytes: usize,
    error: Option<io::Error>,
}

impl<R: Read> RowReader<R> {
    /// Rows of `width` values from `input` (positioned after the header), of `file`.
    pub fn new(input: R, width: usize, file: String) -> Self {
        RowReader { input, file, bytes: vec![0; width * 8], torn_bytes: 0, error: None }
    }

    /// The bytes of a torn last row left out (0 when the file ended cleanly), or the read error
    /// that ended the rows, naming the file.
    pub fn finish(self) -> Result<usize, String> {
        match self.error {
            Some(error) => Err(format!("{}: {}", self.file, RecordError::Io(error))),
            None => Ok(self.torn_bytes),
        }
    }

    /// Fills the row buffer; the bytes read (fewer than a row only at the end of the file).
    fn fill(&mut self) -> io::Result<usize> {
        let mut filled = 0;
        while filled < self.bytes.len() {
            match self.input.read(&mut self.bytes[filled..]) {
                Ok(0) => break,
                Ok(read) => filled += read,
                Err(error) if error.kind() == io::ErrorKind::Interrupted => {}
                Err(error) => return Err(error),
            }
        }
        Ok(filled)
    }
}

impl<R: Read> Iterator for RowReader<R> {
    type Item = Vec<f64>;

    fn next(&mut self) -> Option<Vec<f64>> {
        if self.torn_bytes > 0 || self.error.is_some() || self.bytes.is_empty() {
            return None;
        }
        match self.fill() {
            Ok(filled) if filled == self.bytes.len() => Some(
                self.bytes
                    .chunks_exact(8)
                    .map(|v| f64::from_le_bytes(v.try_into().expect("8 bytes")))
                    .collect(),
            ),
            Ok(filled) => {
                self.torn_bytes = filled;
                None
            }
            Err(error) => {
                self.error = Some(error);
                None
            }
        }
    }
}

/// How much of `cycles.bin` one read takes: a few hundred rows (seconds of a 100 Hz session)
/// rather than the default buffer's ten or so, so that a replay makes few system calls.
const ROW_READ_BYTES: usize = 256 * 1024;

/// The header of the `cycles.bin` in recording directory `dir`, and its rows to read.
pub fn open_recording(dir: &std::path::Path) -> Result<(SessionHeader, PendingRows), String> {
    let path = dir.join("cycles.bin");
    let file = std::fs::File::open(&path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    let mut input = io::BufReader::with_capacity(ROW_READ_BYTES, file);
    let header = read_header(&mut input).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((header, PendingRows { input, path }))
}

/// Reads a whole `cycles.bin`: its header and rows (a torn last row is left out, and counted).
pub fn read_cycles(input: &mut impl BufRead) -> Result<Recorded, RecordError> {
    let header = read_header(input)?;
    let mut reader = RowReader::new(input, header.layout.width(), String::new());
    let rows = reader.by_ref().collect();
    match reader.error {
        Some(error) => Err(RecordError::Io(error)),
        None => Ok(Recorded { header, rows, torn_bytes: reader.torn_bytes }),
    }
}

fn read_header(input: &mut impl BufRead) -> Result<SessionHeader, RecordError> {
    read_header_counted(input).map(|(header, _)| header)
}

/// Reads the header, and says how many bytes it took (where the first row starts).
fn read_header_counted(input: &mut impl BufRead) -> Result<(SessionHeader, u64), RecordError> {
    let mut magic = String::new();
    Read::take(&mut *input, MAGIC.len() as u64 + 2).read_line(&mut magic)?;
    if magic.trim_end() != MAGIC {
        return Err(RecordError::Format(format!("first line is {:?}, not {MAGIC:?}", magic.trim_end())));
    }
    let mut json = String::new();
    Read::take(&mut *input, 3 * crate::profile::MAX_CONFIG_BYTES).read_line(&mut json)?;
    if !json.ends_with('\n') {
        return Err(RecordError::Format("the header line is cut off or longer than 16 MiB".into()));
    }
    let header: SessionHeader =
        serde_json::from_str(&json).map_err(|e| RecordError::Format(format!("header: {e}")))?;
    check_header(&header).map_err(RecordError::Format)?;
    Ok((header, (magic.len() + json.len()) as u64))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes_of(values: &[f64]) -> Vec<u8> {
        values.iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    #[test]
    fn rows_are_read_one_at_a_time_and_a_torn_last_row_is_counted_not_read() {
        let mut bytes = bytes_of(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        bytes.extend_from_slice(&7.0f64.to_le_bytes()[..5]);
        let mut rows = RowReader::new(&bytes[..], 3, "cycles.bin".into());
        assert_eq!(rows.next(), Some(vec![1.0, 2.0, 3.0]));
        assert_eq!(rows.next(), Some(vec![4.0, 5.0, 6.0]));
        assert_eq!(rows.next(), None);
        assert_eq!(rows.next(), None, "and stays ended");
        assert_eq!(rows.finish(), Ok(5));
        let clean = bytes_of(&[1.0, 2.0]);
        let mut rows = RowReader::new(&clean[..], 2, "cycles.bin".into());
        assert_eq!(rows.by_ref().count(), 1);
        assert_eq!(rows.finish(), Ok(0));
    }

    #[test]
    fn a_read_error_ends_the_rows_and_is_named_with_the_file() {
        struct Failing;
        impl Read for Failing {
            fn read(&mut self, _: &mut [u8]) -> io::Result<usize> {
                Err(io::Error::other("device gone"))
            }
        }
        let mut rows = RowReader::new(Failing, 4, "rec/cycles.bin".into());
        assert_eq!(rows.next(), None);
        assert_eq!(rows.finish(), Err("rec/cycles.bin: cannot read the cycle record: device gone".into()));
    }
}
