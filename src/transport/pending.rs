//! The transmit policy when the kernel queue is full (ENOBUFS): keep the newest frame per id.
//!
//! Dial and motion setpoints are states, not events: when the interface cannot take a frame,
//! sending an older setpoint later is worse than sending the newest one. So a refused frame is
//! parked here, replacing any parked frame with the same id (counted as dropped), and parked
//! frames go out first, oldest first, on the next send attempt. The table has a fixed capacity
//! chosen at start-up; a frame that finds it full is dropped and counted. No allocation after
//! construction.

use super::{Health, SendOutcome};
use crate::frame::{CanId, Frame};

/// Frames waiting for room in the transmit queue, at most one per id.
#[derive(Debug)]
pub struct PendingFrames {
    slots: Vec<Frame>,
    capacity: usize,
    /// Frames replaced by a newer frame of the same id, or refused with the table full.
    pub dropped: u64,
}

impl PendingFrames {
    /// A table for up to `capacity` ids.
    pub fn new(capacity: usize) -> PendingFrames {
        PendingFrames { slots: Vec::with_capacity(capacity), capacity, dropped: 0 }
    }

    /// Parks a frame the interface refused; replaces an older frame of the same id.
    pub fn park(&mut self, frame: Frame) {
        if let Some(at) = self.position(frame.id()) {
            self.slots.remove(at);
            self.dropped += 1;
        } else if self.slots.len() == self.capacity {
            self.dropped += 1;
            return;
        }
        self.slots.push(frame);
    }

    /// The oldest parked frame, if any.
    pub fn oldest(&self) -> Option<&Frame> {
        self.slots.first()
    }

    /// Removes the oldest parked frame after it was sent.
    pub fn pop_oldest(&mut self) {
        if !self.slots.is_empty() {
            self.slots.remove(0);
        }
    }

    /// How many frames are parked.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// True when nothing is parked.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// The send policy of a transport with a kernel queue: frames parked earlier go out first,
    /// oldest first; a frame the queue refuses (`is_full`), or one behind parked frames, is
    /// parked. `sent` counts every frame that went out.
    pub fn send<E>(
        &mut self,
        frame: &Frame,
        sent: &mut u64,
        mut write: impl FnMut(&Frame) -> Result<(), E>,
        is_full: impl Fn(&E) -> bool,
    ) -> Result<SendOutcome, E> {
        self.flush(sent, &mut write, &is_full)?;
        if !self.is_empty() {
            self.park(*frame);
            return Ok(SendOutcome::Parked);
        }
        match write(frame) {
            Ok(()) => {
                *sent += 1;
                Ok(SendOutcome::Sent)
            }
            Err(error) if is_full(&error) => {
                self.park(*frame);
                Ok(SendOutcome::Parked)
            }
            Err(error) => Err(error),
        }
    }

    /// Writes parked frames, oldest first, until the queue refuses one again.
    pub fn flush<E>(
        &mut self,
        sent: &mut u64,
        mut write: impl FnMut(&Frame) -> Result<(), E>,
        is_full: impl Fn(&E) -> bool,
    ) -> Result<(), E> {
        while let Some(frame) = self.oldest().copied() {
            match write(&frame) {
                Ok(()) => {
                    self.pop_oldest();
                    *sent += 1;
                }
                Err(error) if is_full(&error) => return Ok(()),
                Err(error) => return Err(error),
            }
        }
        Ok(())
    }

    /// `health` with this table's counts: the frames dropped and those parked now.
    pub fn counted(&self, mut health: Health) -> Health {
        health.tx_dropped = self.dropped;
        health.tx_pending = self.len() as u64;
        health
    }

    fn position(&self, id: CanId) -> Option<usize> {
        self.slots.iter().position(|f| f.id() == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(id: u16, byte: u8) -> Frame {
        Frame::classic(CanId::Standard(id), &[byte]).unwrap()
    }

    #[test]
    fn keeps_the_newest_frame_per_id_oldest_id_first() {
        let mut pending = PendingFrames::new(2);
        pending.park(frame(0x200, 1));
        pending.park(frame(0x300, 1));
        pending.park(frame(0x200, 2));
        assert_eq!(pending.dropped, 1);
        assert_eq!(pending.oldest(), Some(&frame(0x300, 1)));
        pending.park(frame(0x400, 1));
        assert_eq!((pending.len(), pending.dropped), (2, 2));
        pending.pop_oldest();
        assert_eq!(pending.oldest(), Some(&frame(0x200, 2)));
    }
}
