//! candump's receive filters (`can0,123:7FF,1F000000~1F000000,#FFFFFFFF,j`), with the kernel's
//! meaning, applied in user space so every transport (SocketCAN, virtual, udp) reads the same.
//!
//! As `af_can` matches them: a frame's `can_id` carries its flags (EFF `0x80000000`, RTR
//! `0x40000000`); `ID:MASK` accepts a data or remote frame when `can_id & MASK == ID & MASK`,
//! `ID~MASK` when it does not; an id written with eight digits is extended (candump sets EFF on
//! it). Several filters accept a frame that any one accepts, or, after `j`, that all do. No
//! filter accepts every data frame. Error frames never meet the data filters: they pass when
//! their class bits meet the error mask (`#MASK`, or `-e` for all), and by default none do.
//! The [`Filtered`] transport wraps any other with a filter.

use std::fmt;

use super::{AsyncCanTransport, BusError, CanTransport, Health, Received, SendOutcome};
use crate::frame::{Frame, FrameKind};

const EFF_FLAG: u32 = 0x8000_0000;
const RTR_FLAG: u32 = 0x4000_0000;
const ERR_FLAG: u32 = 0x2000_0000;

/// Every error class bit (`CAN_ERR_MASK`).
pub const ALL_ERRORS: u32 = 0x1FFF_FFFF;

/// One `ID:MASK` or `ID~MASK`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Rule {
    id: u32,
    mask: u32,
    inverted: bool,
}

/// A reader's filters: data rules, how they combine, and the error mask.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ReceiveFilter {
    rules: Vec<Rule>,
    join: bool,
    error_mask: u32,
}

/// A filter item that does not parse.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FilterError(pub String);

impl fmt::Display for FilterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "filter '{}' is not understood (hint: as candump's: ID:MASK, ID~MASK (inverse), #ERRMASK, j (join); hex, an 8-digit id is extended: can0,123:7FF,#FFFFFFFF)",
            self.0
        )
    }
}

impl std::error::Error for FilterError {}

impl ReceiveFilter {
    /// Parses candump's comma-separated filter items.
    pub fn parse(items: &str) -> Result<ReceiveFilter, FilterError> {
        let mut filter = ReceiveFilter::default();
        for item in items.split(',').filter(|i| !i.is_empty()) {
            filter.add(item)?;
        }
        Ok(filter)
    }

    /// Adds one item: `ID:MASK`, `ID~MASK` (also `~ID:MASK`), `#ERRMASK`, or `j`/`J`.
    pub fn add(&mut self, item: &str) -> Result<(), FilterError> {
        let bad = || FilterError(item.to_owned());
        let hex = |text: &str| u32::from_str_radix(text, 16).map_err(|_| bad());
        if item.eq_ignore_ascii_case("j") {
            self.join = true;
        } else if let Some(mask) = item.strip_prefix('#') {
            self.error_mask |= hex(mask)? & ALL_ERRORS;
        } else if let Some(rule) = item.strip_prefix('~').and_then(|r| r.split_once(':')) {
            self.rules.push(Rule::new(rule, true, hex)?);
        } else if let Some(rule) = item.split_once(':') {
            self.rules.push(Rule::new(rule, false, hex)?);
        } else if let Some(rule) = item.split_once('~') {
            self.rules.push(Rule::new(rule, true, hex)?);
        } else {
            return Err(bad());
        }
        Ok(())
    }

    /// Lets every error frame through (candump's `-e`).
    pub fn with_all_errors(mut self) -> ReceiveFilter {
        self.error_mask = ALL_ERRORS;
        self
    }

    /// True when a reader with these filters receives `frame`.
    pub fn accepts(&self, frame: &Frame) -> bool {
        let raw = frame.id().raw();
        if frame.kind() == FrameKind::Error {
            return raw & self.error_mask != 0;
        }
        let can_id = raw
            | if frame.id().is_extended() { EFF_FLAG } else { 0 }
            | if frame.kind() == FrameKind::Remote { RTR_FLAG } else { 0 };
        if self.rules.is_empty() {
            return true;
        }
        let matches = |rule: &Rule| ((can_id & rule.mask) == (rule.id & rule.mask)) != rule.inverted;
        if self.join { self.rules.iter().all(matches) } else { self.rules.iter().any(matches) }
    }

    /// True when it lets everything through but error frames (no item given).
    pub fn is_empty(&self) -> bool {
        self.rules.is_empty() && self.error_mask == 0
    }
}

impl Rule {
    fn new(
        (id_text, mask_text): (&str, &str),
        inverted: bool,
        hex: impl Fn(&str) -> Result<u32, FilterError>,
    ) -> Result<Rule, FilterError> {
        let extended = if id_text.len() == 8 { EFF_FLAG } else { 0 };
        Ok(Rule { id: hex(id_text)? | extended, mask: hex(mask_text)? & !ERR_FLAG, inverted })
    }
}

/// A transport whose received frames pass a [`ReceiveFilter`] first; sending is untouched.
#[derive(Debug)]
pub struct Filtered<T> {
    inner: T,
    filter: ReceiveFilter,
}

impl<T> Filtered<T> {
    /// `inner`, read through `filter`.
    pub fn new(inner: T, filter: ReceiveFilter) -> Filtered<T> {
        Filtered { inner, filter }
    }
}

impl<T: CanTransport> CanTransport for Filtered<T> {
    fn try_recv(&mut self) -> Result<Option<Received>, BusError> {
        while let Some(received) = self.inner.try_recv()? {
            if self.filter.accepts(&received.frame) {
                return Ok(Some(received));
            }
        }
        Ok(None)
    }

    fn try_send(&mut self, frame: &Frame) -> Result<SendOutcome, BusError> {
        self.inner.try_send(frame)
    }

    fn health(&self) -> Health {
        self.inner.health()
    }
}

impl<T: AsyncCanTransport + Send> AsyncCanTransport for Filtered<T> {
    async fn recv(&mut self) -> Result<Received, BusError> {
        loop {
            let received = self.inner.recv().await?;
            if self.filter.accepts(&received.frame) {
                return Ok(received);
            }
        }
    }

    async fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        self.inner.send(frame).await
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::CanId;

    fn standard(id: u32) -> Frame {
        Frame::classic(CanId::standard(id).unwrap(), &[1]).unwrap()
    }

    fn extended(id: u32) -> Frame {
        Frame::classic(CanId::extended(id).unwrap(), &[1]).unwrap()
    }

    fn accepted(filter: &str, frames: &[Frame]) -> Vec<bool> {
        let filter = ReceiveFilter::parse(filter).unwrap();
        frames.iter().map(|f| filter.accepts(f)).collect()
    }

    #[test]
    fn id_and_mask_as_the_kernel_compares_them() {
        let frames = [standard(0x123), standard(0x124), extended(0x123), extended(0x1000_0123)];
        assert_eq!(
            accepted("123:7FF", &frames),
            [true, false, true, true],
            "the mask leaves the EFF flag out"
        );
        assert_eq!(accepted("123:C00007FF", &frames), [true, false, false, false]);
        assert_eq!(accepted("00000123:9FFFFFFF", &frames), [false, false, true, false]);
        assert_eq!(accepted("120:7F0", &frames), [true, true, true, true]);
        assert_eq!(accepted("", &frames), [true; 4]);
    }

    #[test]
    fn inverse_join_and_the_remote_flag() {
        let frames =
            [standard(0x123), standard(0x200), Frame::remote(CanId::standard(0x123).unwrap(), 2).unwrap()];
        assert_eq!(accepted("123~7FF", &frames), [false, true, false]);
        assert_eq!(accepted("~123:7FF", &frames), [false, true, false]);
        assert_eq!(accepted("123:7FF,200:7FF", &frames), [true, true, true]);
        assert_eq!(accepted("100:700,123~7FF,j", &frames), [false, false, false]);
        assert_eq!(accepted("123:400007FF", &frames), [true, false, false], "RTR compared when masked");
    }

    #[test]
    fn error_frames_pass_only_through_the_error_mask() {
        let bus_off = Frame::error(0x40, &[0; 8]).unwrap();
        let controller = Frame::error(0x04, &[0; 8]).unwrap();
        assert_eq!(accepted("", &[bus_off]), [false], "none by default, as candump");
        assert_eq!(accepted("0:0", &[bus_off]), [false], "data filters never pass them");
        assert_eq!(accepted("#40", &[bus_off, controller]), [true, false]);
        assert!(ReceiveFilter::default().with_all_errors().accepts(&controller));
    }

    #[test]
    fn what_does_not_parse_is_named() {
        for bad in ["123", "12G:7FF", "#xyz", "1:2:3"] {
            assert!(ReceiveFilter::parse(bad).unwrap_err().to_string().contains(bad), "{bad}");
        }
    }
}
