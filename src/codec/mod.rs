//! The signal codec: bits of a payload ⇄ numbers ⇄ engineering values. Pure and allocation-free.
//!
//! - [`signal`] places a signal in a payload with DBC semantics (Intel/Motorola, signed, IEEE
//!   float) and precomputes one shift and mask per signal, so a decode is a word load, a shift
//!   and a mask.
//! - [`scale`] maps values through calibration curves (two-point linear or a monotonic table),
//!   with invert, clamp and a continuous deadband.
//! - [`reference`](mod@reference) is a bit-at-a-time codec written for obviousness, not speed: the oracle the
//!   tests compare against and the baseline the benchmark measures against.
//!
//! The CLI and the real-time cycle share this one implementation; nothing here does I/O, reads a
//! clock or allocates per frame.

pub mod reference;
pub mod scale;
pub mod signal;

pub use scale::{Curve, CurveError};
pub use signal::{ByteOrder, LayoutError, Saturation, Scaling, SignalCodec, SignalLayout, ValueType};

/// Decodes every signal of one message into `out` (physical values, factor and offset applied).
/// `out` must be at least as long as `signals`.
pub fn decode_message(signals: &[SignalCodec], payload: &[u8; 64], out: &mut [f64]) {
    for (slot, signal) in out.iter_mut().zip(signals) {
        *slot = signal.decode(payload);
    }
}
