//! Kernel CAN error frames decoded into every cause they carry (`linux/can/error.h`).
//!
//! One error frame often reports several classes at once (a controller problem together with a
//! bus error, say); socketcan 3.x decoded only exact single-class words. This decoder keeps the
//! class bits and the detail bytes in a `Copy` report and lists every cause, so counting them on
//! the real-time path allocates nothing.

use std::fmt;

use crate::frame::{Frame, FrameKind};

/// One error class bit of the error frame id.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorClass {
    /// TX timeout (by netdevice driver).
    TxTimeout,
    /// Lost arbitration; detail byte 0 is the bit.
    LostArbitration,
    /// Controller problems; detail byte 1 says which.
    Controller,
    /// Protocol violation; detail bytes 2 and 3 give the type and location.
    Protocol,
    /// Transceiver status; detail byte 4.
    Transceiver,
    /// No acknowledgement on transmission.
    NoAck,
    /// Bus off.
    BusOff,
    /// Bus error (may flood).
    BusError,
    /// The controller restarted.
    Restarted,
    /// Error counters are in detail bytes 6 and 7.
    Counters,
}

impl ErrorClass {
    /// Every class, in bit order.
    pub const ALL: [ErrorClass; 10] = [
        ErrorClass::TxTimeout,
        ErrorClass::LostArbitration,
        ErrorClass::Controller,
        ErrorClass::Protocol,
        ErrorClass::Transceiver,
        ErrorClass::NoAck,
        ErrorClass::BusOff,
        ErrorClass::BusError,
        ErrorClass::Restarted,
        ErrorClass::Counters,
    ];

    /// The class's bit in the error frame id.
    pub fn bit(self) -> u32 {
        1 << (self as u32)
    }

    /// A short lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            ErrorClass::TxTimeout => "tx timeout",
            ErrorClass::LostArbitration => "lost arbitration",
            ErrorClass::Controller => "controller problem",
            ErrorClass::Protocol => "protocol violation",
            ErrorClass::Transceiver => "transceiver",
            ErrorClass::NoAck => "no ack",
            ErrorClass::BusOff => "bus-off",
            ErrorClass::BusError => "bus error",
            ErrorClass::Restarted => "restarted",
            ErrorClass::Counters => "error counters",
        }
    }
}

/// Controller status bits of detail byte 1.
const CONTROLLER_BITS: [(u8, &str); 7] = [
    (0x01, "rx overflow"),
    (0x02, "tx overflow"),
    (0x04, "rx warning"),
    (0x08, "tx warning"),
    (0x10, "rx passive"),
    (0x20, "tx passive"),
    (0x40, "back to error active"),
];

/// Everything one error frame says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ErrorReport {
    /// The class bits of the id.
    pub classes: u32,
    /// The eight detail bytes.
    pub detail: [u8; 8],
}

impl ErrorReport {
    /// The report of an error frame, or `None` for any other frame.
    pub fn from_frame(frame: &Frame) -> Option<ErrorReport> {
        if frame.kind() != FrameKind::Error {
            return None;
        }
        let mut detail = [0u8; 8];
        detail[..frame.len()].copy_from_slice(frame.data());
        Some(ErrorReport { classes: frame.id().raw(), detail })
    }

    /// The classes present, in bit order.
    pub fn classes(&self) -> impl Iterator<Item = ErrorClass> + '_ {
        ErrorClass::ALL.into_iter().filter(|c| self.classes & c.bit() != 0)
    }

    /// True when the class is present.
    pub fn has(&self, class: ErrorClass) -> bool {
        self.classes & class.bit() != 0
    }

    /// The controller is error-passive on receive or transmit.
    pub fn is_error_passive(&self) -> bool {
        self.has(ErrorClass::Controller) && self.detail[1] & 0x30 != 0
    }

    /// The controller reports it is back to error-active.
    pub fn is_back_to_active(&self) -> bool {
        self.has(ErrorClass::Controller) && self.detail[1] & 0x40 != 0
    }

    /// Transmit and receive error counters, when the frame carries them.
    pub fn counters(&self) -> Option<(u8, u8)> {
        self.has(ErrorClass::Counters).then_some((self.detail[6], self.detail[7]))
    }
}

impl fmt::Display for ErrorReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = true;
        for class in self.classes() {
            if !first {
                write!(f, ", ")?;
            }
            first = false;
            write!(f, "{}", class.name())?;
            match class {
                ErrorClass::LostArbitration => write!(f, " at bit {}", self.detail[0])?,
                ErrorClass::Controller => {
                    let states: Vec<&str> = CONTROLLER_BITS
                        .iter()
                        .filter(|(bit, _)| self.detail[1] & bit != 0)
                        .map(|(_, n)| *n)
                        .collect();
                    if !states.is_empty() {
                        write!(f, " ({})", states.join(", "))?;
                    }
                }
                ErrorClass::Protocol => {
                    write!(f, " (type 0x{:02X}, location 0x{:02X})", self.detail[2], self.detail[3])?
                }
                ErrorClass::Counters => write!(f, " tx {} rx {}", self.detail[6], self.detail[7])?,
                _ => {}
            }
        }
        if first {
            write!(f, "no error class")?;
        }
        Ok(())
    }
}

/// Error frames counted by class, for the health report and the status frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ErrorCounts {
    /// Error frames seen.
    pub frames: u64,
    /// Per class, in [`ErrorClass::ALL`] order.
    pub by_class: [u64; 10],
}

impl ErrorCounts {
    /// Counts every class of one report.
    pub fn count(&mut self, report: &ErrorReport) {
        self.frames += 1;
        for (slot, class) in self.by_class.iter_mut().zip(ErrorClass::ALL) {
            *slot += u64::from(report.has(class));
        }
    }

    /// The count for one class.
    pub fn of(&self, class: ErrorClass) -> u64 {
        self.by_class[class as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_several_causes_in_one_frame() {
        let frame = Frame::error(0x0084 | 0x0200, &[0, 0x30, 0, 0, 0, 0, 130, 7]).unwrap();
        let report = ErrorReport::from_frame(&frame).unwrap();
        let classes: Vec<ErrorClass> = report.classes().collect();
        assert_eq!(classes, [ErrorClass::Controller, ErrorClass::BusError, ErrorClass::Counters]);
        assert!(report.is_error_passive());
        assert_eq!(report.counters(), Some((130, 7)));
        assert_eq!(
            report.to_string(),
            "controller problem (rx passive, tx passive), bus error, error counters tx 130 rx 7"
        );
        let mut counts = ErrorCounts::default();
        counts.count(&report);
        counts.count(&ErrorReport::from_frame(&Frame::error(0x40, &[0; 8]).unwrap()).unwrap());
        assert_eq!(
            (counts.frames, counts.of(ErrorClass::BusOff), counts.of(ErrorClass::BusError)),
            (2, 1, 1)
        );
    }

    #[test]
    fn data_frames_are_not_error_reports() {
        let frame = Frame::classic(crate::frame::CanId::Standard(0x40), &[1]).unwrap();
        assert_eq!(ErrorReport::from_frame(&frame), None);
    }
}
