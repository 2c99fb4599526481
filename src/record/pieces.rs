//! A recording's `cycles.bin` read in pieces: one row by its index or by its cycle, a run of
//! rows (every k-th of them), or one pass over all rows a piece at a time, never the whole file
//! in memory. A 2-hour, 100 Hz recording is hundreds of megabytes; the station's debrief plays
//! it from here. Rows are fixed-width, so a row's place in the file is its index times the
//! row's bytes after the header.

use std::fs::File;
use std::io::BufReader;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use super::SessionHeader;

/// How many bytes one read of a pass takes.
const PASS_BYTES: usize = 256 * 1024;

/// The `cycles.bin` of a recording, open for reading rows anywhere.
#[derive(Debug)]
pub struct RowFile {
    file: File,
    path: PathBuf,
    header: SessionHeader,
    start: u64,
    rows: u64,
    torn_bytes: u64,
}

impl RowFile {
    /// Opens the `cycles.bin` in recording directory `dir` and reads its header; the rows are
    /// those whole at this moment (a recording still being written has more later).
    pub fn open(dir: &Path) -> Result<RowFile, String> {
        let path = dir.join("cycles.bin");
        let named = |what: String| format!("{}: {what}", path.display());
        let file = File::open(&path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        let mut input = BufReader::with_capacity(64 * 1024, &file);
        let (header, start) = super::read_header_counted(&mut input).map_err(|e| named(e.to_string()))?;
        let length = file.metadata().map_err(|e| named(format!("cannot read its size: {e}")))?.len();
        let row_bytes = (header.layout.width() * 8) as u64;
        let data = length.saturating_sub(start);
        Ok(RowFile { rows: data / row_bytes, torn_bytes: data % row_bytes, file, path, header, start })
    }

    /// What the session ran with.
    pub fn header(&self) -> &SessionHeader {
        &self.header
    }

    /// Whole rows.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Bytes of a row cut off at the end (a kill, or a row being written now).
    pub fn torn_bytes(&self) -> u64 {
        self.torn_bytes
    }

    /// Values per row.
    pub fn width(&self) -> usize {
        self.header.layout.width()
    }

    fn row_bytes(&self) -> usize {
        self.width() * 8
    }

    fn read_at(&self, bytes: &mut [u8], row: u64) -> Result<(), String> {
        let at = self.start + row * self.row_bytes() as u64;
        self.file
            .read_exact_at(bytes, at)
            .map_err(|e| format!("{}: row {}: {e}", self.path.display(), row + 1))
    }

    /// Row `index` (from 0) into `row`, which holds [`RowFile::width`] values.
    pub fn read_row(&self, index: u64, row: &mut [f64]) -> Result<(), String> {
        if index >= self.rows {
            return Err(format!("{}: no row {} of {}", self.path.display(), index + 1, self.rows));
        }
        let mut bytes = vec![0; self.row_bytes()];
        self.read_at(&mut bytes, index)?;
        decode(&bytes, row);
        Ok(())
    }

    /// Appends to `out` up to `count` rows from row `first`, every `every`-th (at least every
    /// one), stopping at the last row; says how many it appended.
    pub fn read_rows(
        &self,
        first: u64,
        count: usize,
        every: u64,
        out: &mut Vec<f64>,
    ) -> Result<usize, String> {
        let mut bytes = Vec::new();
        let count = self.read_row_bytes(first, count, every, &mut bytes)?;
        let start = out.len();
        out.resize(start + count * self.width(), 0.0);
        decode(&bytes, &mut out[start..]);
        Ok(count)
    }

    /// As [`RowFile::read_rows`], the rows as the file holds them (little-endian f64s), for a
    /// reader that passes them on undecoded.
    pub fn read_row_bytes(
        &self,
        first: u64,
        count: usize,
        every: u64,
        out: &mut Vec<u8>,
    ) -> Result<usize, String> {
        let every = every.max(1);
        let available = self.rows.saturating_sub(first).div_ceil(every);
        let count = count.min(usize::try_from(available).unwrap_or(usize::MAX));
        let start = out.len();
        out.resize(start + count * self.row_bytes(), 0);
        if every == 1 {
            self.read_at(&mut out[start..], first)?;
            return Ok(count);
        }
        for (k, row) in out[start..].chunks_exact_mut(self.row_bytes()).enumerate() {
            self.read_at(row, first + k as u64 * every)?;
        }
        Ok(count)
    }

    /// The value of column `column` in row `index`.
    fn value(&self, index: u64, column: usize) -> Result<f64, String> {
        let mut bytes = [0; 8];
        let at = self.start + index * self.row_bytes() as u64 + column as u64 * 8;
        self.file
            .read_exact_at(&mut bytes, at)
            .map_err(|e| format!("{}: row {}: {e}", self.path.display(), index + 1))?;
        Ok(f64::from_le_bytes(bytes))
    }

    /// The first row whose cycle (the `tick` column, which only ever grows along the file) is
    /// at or after `tick`; [`RowFile::rows`] when none is. Found by halving, a few reads of one
    /// value each, so a recording with rows dropped in a full pool is still found by cycle.
    pub fn row_at_tick(&self, tick: f64) -> Result<u64, String> {
        let column = self.header.layout.column("tick").expect("a checked header has a tick column");
        let (mut low, mut high) = (0, self.rows);
        while low < high {
            let middle = low + (high - low) / 2;
            if self.value(middle, column)? < tick {
                low = middle + 1;
            } else {
                high = middle;
            }
        }
        Ok(low)
    }

    /// Visits every row in order, `visit(index, row)`, reading a piece of the file at a time.
    pub fn pass(&self, mut visit: impl FnMut(u64, &[f64])) -> Result<(), String> {
        let width = self.width();
        let piece_rows = (PASS_BYTES / self.row_bytes()).max(1) as u64;
        let mut bytes = Vec::new();
        let mut values = vec![0.0; piece_rows as usize * width];
        let mut first = 0;
        while first < self.rows {
            let rows = piece_rows.min(self.rows - first);
            bytes.resize(rows as usize * self.row_bytes(), 0);
            self.read_at(&mut bytes, first)?;
            let values = &mut values[..rows as usize * width];
            decode(&bytes, values);
            for (k, row) in values.chunks_exact(width).enumerate() {
                visit(first + k as u64, row);
            }
            first += rows;
        }
        Ok(())
    }
}

/// Little-endian f64s from `bytes` into `values` (as many as both hold).
fn decode(bytes: &[u8], values: &mut [f64]) {
    for (value, chunk) in values.iter_mut().zip(bytes.chunks_exact(8)) {
        *value = f64::from_le_bytes(chunk.try_into().expect("8 bytes"));
    }
}

#[cfg(test)]
mod tests;
