//! Replay: the recorded session fed back through a fresh bridge, cycle by cycle, offline and as
//! fast as it runs. Each cycle gets exactly the frames it read then (and the same down buses,
//! bus states, overrun and shutdown request); what it writes and computes must equal the
//! recording bit for bit. The first difference is reported by cycle, then by message and
//! signal (a frame) or by column (the cycle row). Instructor commands the session applied
//! (`commands.log`) are applied again at the same cycles.

use std::collections::VecDeque;
use std::sync::mpsc::Receiver;

use crate::cycle::{Bridge, Command};
use crate::frame::Frame;
use crate::record::{CycleLayout, FIXED_COLUMNS, LoggedFrame, cycle_pool};
use crate::transport::{BusError, BusErrorKind, BusState, CanTransport, Health, Received, SendOutcome};

/// One logical bus during a replay: the frames of the current cycle, then `Down` if the
/// recorded cycle saw the bus down; what the bridge sends is kept to be compared.
#[derive(Debug, Default)]
pub struct ReplayBus {
    frames: VecDeque<Frame>,
    down: bool,
    health: Health,
    sent: Vec<Frame>,
}

impl CanTransport for ReplayBus {
    fn try_recv(&mut self) -> Result<Option<Received>, BusError> {
        match self.frames.pop_front() {
            Some(frame) => Ok(Some(Received { frame, timestamp_ns: None })),
            None if std::mem::take(&mut self.down) => Err(BusError::of(BusErrorKind::Down)),
            None => Ok(None),
        }
    }

    fn try_send(&mut self, frame: &Frame) -> Result<SendOutcome, BusError> {
        self.sent.push(*frame);
        Ok(SendOutcome::Sent)
    }

    fn health(&self) -> Health {
        self.health
    }
}

/// A recording's frames as a replay takes them: each cycle's in turn, then what is left.
pub trait FrameSource {
    /// The next `count` frames, or `None` when the log holds fewer.
    fn take(&mut self, count: usize) -> Option<&[LoggedFrame]>;
    /// Every frame left.
    fn rest(&mut self) -> &[LoggedFrame];
}

impl FrameSource for &[LoggedFrame] {
    fn take(&mut self, count: usize) -> Option<&[LoggedFrame]> {
        let (taken, rest) = self.split_at_checked(count)?;
        *self = rest;
        Some(taken)
    }

    fn rest(&mut self) -> &[LoggedFrame] {
        std::mem::take(self)
    }
}

/// Frames that arrive in chunks while `bus.log` is still being read on another thread, so that
/// the replay starts before the log is read. The log ends when the sender goes away. A cycle's
/// frames are taken from the chunk in hand; only a cycle that spans chunks is copied.
#[derive(Debug)]
pub struct StreamedFrames {
    chunks: Receiver<Vec<LoggedFrame>>,
    chunk: Vec<LoggedFrame>,
    next: usize,
    spanning: Vec<LoggedFrame>,
}

impl StreamedFrames {
    /// Frames as `chunks` delivers them, in order.
    pub fn new(chunks: Receiver<Vec<LoggedFrame>>) -> Self {
        StreamedFrames { chunks, chunk: Vec::new(), next: 0, spanning: Vec::new() }
    }

    /// The next `count` frames gathered across chunks; at the end of the log, `None`, with every
    /// frame gathered left to take.
    fn gather(&mut self, count: usize) -> Option<&[LoggedFrame]> {
        let mut gathered = std::mem::take(&mut self.spanning);
        gathered.clear();
        gathered.extend_from_slice(&self.chunk[self.next..]);
        loop {
            let Ok(chunk) = self.chunks.recv() else {
                (self.chunk, self.next) = (gathered, 0);
                return None;
            };
            let wanted = count - gathered.len();
            if chunk.len() >= wanted {
                gathered.extend_from_slice(&chunk[..wanted]);
                (self.chunk, self.next, self.spanning) = (chunk, wanted, gathered);
                return Some(&self.spanning);
            }
            gathered.extend_from_slice(&chunk);
        }
    }
}

impl FrameSource for StreamedFrames {
    fn take(&mut self, count: usize) -> Option<&[LoggedFrame]> {
        if self.chunk.len() - self.next < count {
            return self.gather(count);
        }
        self.next += count;
        Some(&self.chunk[self.next - count..self.next])
    }

    fn rest(&mut self) -> &[LoggedFrame] {
        let mut rest = self.chunk.split_off(self.next);
        rest.extend(self.chunks.iter().flatten());
        self.next = rest.len();
        self.chunk = rest;
        &self.chunk
    }
}

/// Where a replay first differs from its recording.
#[derive(Clone, Debug, PartialEq)]
pub enum Difference {
    /// The recording cannot be replayed exactly (frames or rows were dropped, or the log ends).
    Incomplete {
        /// The cycle.
        tick: u64,
        /// Why.
        why: String,
    },
    /// A frame the bridge wrote differs.
    Frame {
        /// The cycle.
        tick: u64,
        /// The message.
        message: String,
        /// The first signal that differs, with both values (physical), if one does.
        signal: Option<(String, f64, f64)>,
        /// What the recording holds (nothing: the replay wrote a frame it did not).
        recorded: Option<Frame>,
        /// What the replay wrote.
        replayed: Option<Frame>,
    },
    /// A value of the cycle row differs.
    Column {
        /// The cycle.
        tick: u64,
        /// The column.
        column: String,
        /// Recorded.
        recorded: f64,
        /// Replayed.
        replayed: f64,
    },
}

impl std::fmt::Display for Difference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Difference::Incomplete { tick, why } => {
                write!(f, "cycle {tick}: the recording is incomplete: {why}")
            }
            Difference::Frame { tick, message, signal, recorded, replayed } => {
                let text = |frame: &Option<Frame>| frame.map_or("nothing".to_owned(), |f| f.to_string());
                write!(
                    f,
                    "cycle {tick}: message {message}: recorded {}, replayed {}",
                    text(recorded),
                    text(replayed)
                )?;
                if let Some((name, a, b)) = signal {
                    write!(f, " (signal {name}: recorded {a}, replayed {b})")?;
                }
                Ok(())
            }
            Difference::Column { tick, column, recorded, replayed } => {
                write!(f, "cycle {tick}: {column}: recorded {recorded}, replayed {replayed}")
            }
        }
    }
}

/// The outcome of a replay that matched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayReport {
    /// Cycles replayed.
    pub cycles: u64,
    /// Frames fed in.
    pub frames_read: u64,
    /// Frames written and matched.
    pub frames_written: u64,
    /// The first cycle whose frames `bus.log` does not hold (the session was killed or lost
    /// power before they were written): the replay ends before it.
    pub ends_early_at: Option<u64>,
}

/// Replays `rows` (a recording's cycle rows, in order), `log` (its frames, in order, from a
/// slice or [`StreamedFrames`]) and
/// `commands` (the commands applied, by cycle, in order) through `bridge`, whose transports are
/// fresh [`ReplayBus`]es. The frames after the last row are the final frames of a clean stop
/// when there are as many as the bridge sends at its end (and must then equal them); otherwise
/// the session was killed with its rows behind its frames, and the replay ends there. A row
/// whose frames the log does not hold ends it too ([`ReplayReport::ends_early_at`]).
pub fn replay(
    bridge: &mut Bridge<ReplayBus>,
    layout: &CycleLayout,
    rows: impl IntoIterator<Item = impl AsRef<[f64]>>,
    mut log: impl FrameSource,
    commands: &[(u64, Command)],
) -> Result<ReplayReport, Box<Difference>> {
    let mut commands = commands.iter().peekable();
    let column = |name: &str| layout.column(name).expect("a fixed column");
    let (c_tick, c_overran, c_parking, c_down, c_rx, c_tx, c_dropped) = (
        column("tick"),
        column("overran"),
        column("parking_requested"),
        column("down_mask"),
        column("rx_count"),
        column("tx_count"),
        column("records_dropped"),
    );
    let (recorder, sink) = cycle_pool(layout.width(), 2);
    bridge.set_cycle_recorder(recorder);
    let mut report = ReplayReport { cycles: 0, frames_read: 0, frames_written: 0, ends_early_at: None };
    let mut last = 0;
    for row in rows {
        let row = row.as_ref();
        let tick = row[c_tick] as u64;
        last = tick;
        if row[c_dropped] != 0.0 {
            return Err(Box::new(Difference::Incomplete {
                tick,
                why: format!("{} records were dropped while recording", row[c_dropped]),
            }));
        }
        let (Some(rx), Some(tx)) = (frame_count(row[c_rx]), frame_count(row[c_tx])) else {
            return Err(Box::new(Difference::Incomplete {
                tick,
                why: format!("the row's frame counts {} and {} are not counts", row[c_rx], row[c_tx]),
            }));
        };
        let Some(cycle) = log.take(rx.saturating_add(tx)) else {
            report.ends_early_at = Some(tick);
            return Ok(report);
        };
        let down_mask = row[c_down] as u64;
        for (bus, transport) in bridge.transports_mut().iter_mut().enumerate() {
            transport.frames.extend(cycle[..rx].iter().filter(|f| f.bus == bus).map(|f| f.frame));
            transport.down = down_mask >> bus & 1 == 1;
            transport.health.state = BusState::from_code(row[FIXED_COLUMNS.len() + bus]);
        }
        if row[c_parking] != 0.0 {
            bridge.begin_shutdown();
        }
        while let Some((_, command)) = commands.next_if(|(at, _)| *at == tick) {
            bridge.apply(*command);
        }
        bridge.step(row[c_overran] != 0.0);
        compare_frames(bridge, tick, &cycle[rx..])?;
        let replayed = sink.rows.try_recv().expect("the replay's own row");
        compare_row(layout, tick, row, &replayed)?;
        let _ = sink.free.try_send(replayed);
        report.cycles += 1;
        report.frames_read += rx as u64;
        report.frames_written += tx as u64;
    }
    let rest = log.rest();
    if !rest.is_empty() {
        bridge.send_final_frames();
        let finals: usize = bridge.transports_mut().iter().map(|t| t.sent.len()).sum();
        if finals == rest.len() {
            compare_frames(bridge, last, rest)?;
            report.frames_written += rest.len() as u64;
        } else {
            report.ends_early_at = Some(last + 1);
        }
    }
    Ok(report)
}

/// A row's frame count: a whole number of frames no log could exceed, or `None`.
fn frame_count(value: f64) -> Option<usize> {
    (value.is_finite() && value >= 0.0 && value.fract() == 0.0 && value < 1e15).then_some(value as usize)
}

fn compare_frames(
    bridge: &mut Bridge<ReplayBus>,
    tick: u64,
    recorded: &[LoggedFrame],
) -> Result<(), Box<Difference>> {
    for want in recorded {
        let sent = bridge.transports_mut().get_mut(want.bus).map(|transport| &mut transport.sent);
        let got = sent.and_then(|sent| {
            let at = sent.iter().position(|got| got.id() == want.frame.id())?;
            Some(sent.remove(at))
        });
        if got == Some(want.frame) {
            continue;
        }
        let map = bridge.map();
        let message = map.message_on(want.bus, want.frame.id());
        let name =
            message.map_or_else(|| format!("id {}", want.frame.id()), |m| map.messages[m].name.clone());
        let signal = message.zip(got).and_then(|(m, got)| {
            map.signals[map.messages[m].signals.clone()].iter().find_map(|s| {
                let (a, b) = (s.codec.decode(want.frame.padded()), s.codec.decode(got.padded()));
                (a.to_bits() != b.to_bits()).then(|| (s.name.clone(), a, b))
            })
        });
        return Err(Box::new(Difference::Frame {
            tick,
            message: name,
            signal,
            recorded: Some(want.frame),
            replayed: got,
        }));
    }
    let transports = bridge.transports_mut();
    let extra =
        transports.iter().enumerate().find_map(|(bus, t)| Some(LoggedFrame { bus, frame: *t.sent.first()? }));
    let map = bridge.map();
    match extra {
        Some(extra) => Err(Box::new(Difference::Frame {
            tick,
            message: map
                .message_on(extra.bus, extra.frame.id())
                .map_or("?".into(), |m| map.messages[m].name.clone()),
            signal: None,
            recorded: None,
            replayed: Some(extra.frame),
        })),
        None => Ok(()),
    }
}

fn compare_row(
    layout: &CycleLayout,
    tick: u64,
    recorded: &[f64],
    replayed: &[f64],
) -> Result<(), Box<Difference>> {
    let differing_bits =
        recorded.iter().zip(replayed).fold(0, |bits, (a, b)| bits | (a.to_bits() ^ b.to_bits()));
    if recorded.len() == replayed.len() && differing_bits == 0 {
        return Ok(());
    }
    for ((name, a), b) in layout.columns.iter().zip(recorded).zip(replayed) {
        if a.to_bits() != b.to_bits() && name != "records_dropped" {
            return Err(Box::new(Difference::Column {
                tick,
                column: name.clone(),
                recorded: *a,
                replayed: *b,
            }));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(ids: std::ops::Range<u16>) -> Vec<LoggedFrame> {
        let frame = |id| {
            Frame::data_frame(crate::frame::CanId::standard(u32::from(id)).unwrap(), &[id as u8]).unwrap()
        };
        ids.map(|id| LoggedFrame { bus: usize::from(id % 2), frame: frame(id) }).collect()
    }

    #[test]
    fn streamed_frames_are_taken_across_chunks_in_order_and_end_with_the_sender() {
        let (chunks, receiver) = std::sync::mpsc::channel();
        chunks.send(frames(0..3)).unwrap();
        chunks.send(frames(3..5)).unwrap();
        chunks.send(frames(5..9)).unwrap();
        drop(chunks);
        let mut streamed = StreamedFrames::new(receiver);
        assert_eq!(streamed.take(2).unwrap(), &frames(0..2)[..]);
        assert_eq!(streamed.take(4).unwrap(), &frames(2..6)[..], "a cycle that spans two chunks");
        assert_eq!(streamed.take(0).unwrap(), &[][..]);
        assert_eq!(streamed.take(4), None, "three frames are left, not four");
        assert_eq!(streamed.rest(), &frames(6..9)[..]);
        assert_eq!(streamed.rest(), &[][..]);
    }

    #[test]
    fn a_slice_is_taken_the_same_way() {
        let all = frames(0..9);
        let mut slice = &all[..];
        assert_eq!(slice.take(6).unwrap(), &all[..6]);
        assert_eq!(slice.take(4), None);
        assert_eq!(slice.rest(), &all[6..]);
    }
}
