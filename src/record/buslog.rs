//! `bus.log`, a recording's frames: one writer and one reader. Each frame the cycle read or wrote
//! is a `candump -l` line (`(seconds.micros) IFACE ID#DATA`) in the order the cycle handled it, so
//! can-utils' `canplayer` replays the file and `hilbridge replay` feeds it back cycle by cycle.

use std::io::{self, Write};
use std::path::Path;

use crate::candump;
use crate::frame::Frame;

/// One frame of `bus.log`: its logical bus and the frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoggedFrame {
    /// Logical bus index.
    pub bus: usize,
    /// The frame.
    pub frame: Frame,
}

/// Writes one frame as a `candump -l` line: its time in ns since the epoch, its interface.
pub fn write_frame(out: &mut impl Write, time_ns: u64, iface: &str, frame: &Frame) -> io::Result<()> {
    let (secs, micros) = (time_ns / 1_000_000_000, (time_ns % 1_000_000_000) / 1000);
    writeln!(out, "({secs}.{micros:06}) {iface} {frame}")
}

/// A recording's `bus.log` as read.
#[derive(Debug, Clone, PartialEq)]
pub struct BusLog {
    /// Every whole frame, in order.
    pub frames: Vec<LoggedFrame>,
    /// The number of a last line cut off before its newline (the session was killed while
    /// writing it), which is left out.
    pub torn_line: Option<usize>,
}

/// Reads every frame of the `bus.log` at `path`, each with its logical bus (its interface's
/// index in `interfaces`, the names the session ran on). A line that does not parse, or names
/// another interface, is an error naming the file and line: a replay would not be exact. The
/// recorder ends every line with its newline, so what follows the last one was cut off by a
/// kill and is left out, as torn.
pub fn read_bus_log(path: &Path, interfaces: &[String]) -> Result<BusLog, String> {
    let mut frames = Vec::new();
    let torn_line = read_bus_log_in_chunks(path, interfaces, usize::MAX, |chunk| {
        frames.extend(chunk);
        true
    })?;
    Ok(BusLog { frames, torn_line })
}

/// Reads `bus.log` as [`read_bus_log`] does, handing its frames to `deliver` as they are read,
/// `chunk_frames` at a time (the last chunk may be shorter), so that a replay can start on the
/// first; `deliver` returns false when it wants no more (the reading stops). Returns the torn
/// last line's number, if any; an error ends the delivery where it is.
pub fn read_bus_log_in_chunks(
    path: &Path,
    interfaces: &[String],
    chunk_frames: usize,
    mut deliver: impl FnMut(Vec<LoggedFrame>) -> bool,
) -> Result<Option<usize>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let whole = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |at| at + 1);
    let (complete, rest) = bytes.split_at(whole);
    let text = std::str::from_utf8(complete).map_err(|e| format!("{}: not text: {e}", path.display()))?;
    let lines = memchr::memchr_iter(b'\n', complete).count();
    let mut chunk = Vec::with_capacity(lines.min(chunk_frames));
    let mut start = 0;
    for (index, end) in memchr::memchr_iter(b'\n', complete).enumerate() {
        let line = &text[start..end];
        start = end + 1;
        let at = || format!("{}:{}", path.display(), index + 1);
        let Some(parsed) = candump::parse_line(line).map_err(|e| format!("{}: {e}", at()))? else { continue };
        let bus =
            interfaces.iter().position(|name| Some(name.as_str()) == parsed.iface).ok_or_else(|| {
                format!(
                    "{}: interface {:?} is not one the session ran on ({})",
                    at(),
                    parsed.iface,
                    interfaces.join(", ")
                )
            })?;
        chunk.push(LoggedFrame { bus, frame: parsed.frame });
        if chunk.len() == chunk_frames
            && !deliver(std::mem::replace(&mut chunk, Vec::with_capacity(chunk_frames)))
        {
            break;
        }
    }
    if !chunk.is_empty() {
        deliver(chunk);
    }
    Ok((!rest.is_empty()).then_some(lines + 1))
}

/// Which lines of a recording's `bus.log` (of `lines` lines) hold frames the rig sent: each
/// cycle logs the frames it read (its row's `rx_count`) before those it wrote (`tx_count`).
/// `None` when the layout has no such columns.
pub fn rig_lines(header: &super::SessionHeader, rows: &[Vec<f64>], lines: usize) -> Option<Vec<bool>> {
    let (rx, tx) = (header.layout.column("rx_count")?, header.layout.column("tx_count")?);
    let mut rig = Vec::with_capacity(lines);
    for row in rows {
        rig.extend(std::iter::repeat_n(true, row[rx] as usize));
        rig.extend(std::iter::repeat_n(false, row[tx] as usize));
    }
    rig.resize(lines, false);
    Some(rig)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_frame_reads_back_on_its_bus() {
        let frame = candump::parse_compact("123#DEADBEEF").unwrap();
        let mut out = Vec::new();
        write_frame(&mut out, 1_700_000_000_123_456_789, "panel", &frame).unwrap();
        assert_eq!(String::from_utf8(out.clone()).unwrap(), "(1700000000.123456) panel 123#DEADBEEF\n");
        let dir = std::env::temp_dir().join(format!("hilbridge-buslog-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bus.log");
        std::fs::write(&path, &out).unwrap();
        let names = ["cab".to_owned(), "panel".to_owned()];
        assert_eq!(read_bus_log(&path, &names).unwrap().frames, vec![LoggedFrame { bus: 1, frame }]);
        let error = read_bus_log(&path, &names[..1]).unwrap_err();
        assert!(
            error.ends_with("bus.log:1: interface Some(\"panel\") is not one the session ran on (cab)"),
            "{error}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
