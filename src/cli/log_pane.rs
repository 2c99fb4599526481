//! Where the binary's log lines go: to stderr, or, while a full-screen monitor is drawn, into a
//! ring of the latest lines that the monitor shows in a pane of its own. A line written to the
//! terminal under ratatui would scroll the screen behind its back and corrupt what it draws;
//! the captured lines are written to stderr when the screen is given back, so none is lost.

use std::collections::VecDeque;
use std::io::{self, Write};
use std::sync::Mutex;

/// Lines kept while capturing.
const KEPT: usize = 1000;

/// The captured lines while a screen is drawn; `None` while logging goes to stderr.
static CAPTURED: Mutex<Option<VecDeque<String>>> = Mutex::new(None);

/// One log event's bytes; routed when the event is written out (dropped).
#[derive(Default)]
pub(crate) struct EventWriter(Vec<u8>);

impl Write for EventWriter {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        self.0.extend_from_slice(bytes);
        Ok(bytes.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Drop for EventWriter {
    fn drop(&mut self) {
        let mut captured = CAPTURED.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        match captured.as_mut() {
            Some(lines) => {
                for line in String::from_utf8_lossy(&self.0).lines() {
                    if lines.len() == KEPT {
                        lines.pop_front();
                    }
                    lines.push_back(without_ansi(line));
                }
            }
            None => {
                let _ = io::stderr().lock().write_all(&self.0);
            }
        }
    }
}

/// Captures log lines until the guard is dropped, which writes them to stderr.
pub(super) struct Capture;

impl Capture {
    pub(super) fn start() -> Capture {
        *CAPTURED.lock().unwrap_or_else(|poisoned| poisoned.into_inner()) = Some(VecDeque::new());
        Capture
    }

    /// The latest `count` lines, oldest first.
    pub(super) fn latest(&self, count: usize) -> Vec<String> {
        let captured = CAPTURED.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let lines = captured.as_ref().expect("capturing while the guard lives");
        lines.iter().skip(lines.len().saturating_sub(count)).cloned().collect()
    }
}

impl Drop for Capture {
    fn drop(&mut self) {
        let lines = CAPTURED.lock().unwrap_or_else(|poisoned| poisoned.into_inner()).take();
        let mut err = io::stderr().lock();
        for line in lines.into_iter().flatten() {
            let _ = writeln!(err, "{line}");
        }
    }
}

/// The text of a line without its terminal colour codes (`ESC [ ... m`).
fn without_ansi(line: &str) -> String {
    let mut text = String::with_capacity(line.len());
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for end in chars.by_ref() {
                if end.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            text.push(c);
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_codes_are_taken_out() {
        assert_eq!(without_ansi("\u{1b}[32m INFO\u{1b}[0m armed"), " INFO armed");
    }
}
