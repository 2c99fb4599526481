//! Where a signal sits in a payload and how its bits become a number, with DBC semantics.
//!
//! Bit numbering follows DBC: bit `8k + i` is bit `i` (0 = least significant) of byte `k`.
//! An Intel (little-endian, `@1`) signal's start bit is its LSB and it runs upward. A Motorola
//! (big-endian, `@0`) signal's start bit is its MSB in the "sawtooth" numbering and it runs down
//! through the byte and on into bit 7 of the next byte; cantools and dbc-codegen map it to the
//! MSB-first linear index `8*(s/8) + 7 - s%8`, and so does this module.
//!
//! [`SignalLayout::new`] checks the signal once and precomputes a word, shift and mask: for a
//! payload of at most 8 bytes every signal is read from one 64-bit word; for CAN FD from a 128-bit
//! window that starts at or before the signal's first byte.

use std::fmt;

/// The byte order of a signal, as DBC's `@1` (Intel) and `@0` (Motorola).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ByteOrder {
    /// Little endian; the start bit is the LSB.
    Intel,
    /// Big endian; the start bit is the MSB in sawtooth numbering.
    Motorola,
}

/// How a signal's bits are read as a number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ValueType {
    /// An unsigned integer.
    Unsigned,
    /// A two's-complement integer.
    Signed,
    /// An IEEE 754 float: 32 bits is `f32`, 64 bits is `f64` (DBC `SIG_VALTYPE_` 1 and 2).
    Float,
}

/// Why a signal cannot be placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayoutError {
    /// Length 0 or above 64.
    BadLength(u16),
    /// A float that is not 32 or 64 bits long.
    BadFloatLength(u16),
    /// The start bit is beyond the payload.
    StartPastEnd {
        /// The start bit.
        start_bit: u16,
        /// The payload length in bytes.
        payload_len: usize,
    },
    /// The signal runs past the payload (or, Motorola, past byte 63).
    EndPastEnd {
        /// The last byte the signal needs.
        last_byte: usize,
        /// The payload length in bytes.
        payload_len: usize,
    },
}

impl fmt::Display for LayoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            LayoutError::BadLength(len) => write!(f, "length {len} is outside 1..=64"),
            LayoutError::BadFloatLength(len) => {
                write!(f, "a float signal is 32 or 64 bits long, not {len}")
            }
            LayoutError::StartPastEnd { start_bit, payload_len: 0 } => {
                write!(f, "start bit {start_bit} is past the payload: the message has no bytes (dlc 0)")
            }
            LayoutError::StartPastEnd { start_bit, payload_len } => write!(
                f,
                "start bit {start_bit} is past the {payload_len}-byte payload (bits 0..={})",
                payload_len * 8 - 1
            ),
            LayoutError::EndPastEnd { last_byte, payload_len } => {
                write!(f, "the signal needs byte {last_byte}, past the dlc of {payload_len} bytes")
            }
        }
    }
}

impl std::error::Error for LayoutError {}

/// A value that did not fit a signal's bits and was clamped to the nearest one that does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Saturation {
    /// The value asked for (in the signal's number space, before factor and offset).
    pub requested: f64,
    /// The value that was encoded.
    pub encoded: f64,
}

/// The placement of one signal, checked and with its access precomputed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SignalLayout {
    start_bit: u16,
    length: u8,
    byte_order: ByteOrder,
    value_type: ValueType,
    #[serde(skip)]
    access: Access,
}

/// Which word the signal is read from and how far it is shifted.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Access {
    /// From the 64-bit word of bytes 0..8, little-endian (Intel) or big-endian (Motorola).
    Word64 { shift: u32, mask: u64, big_endian: bool },
    /// From the 128-bit window of bytes `window..window + 16`.
    Word128 { window: usize, shift: u32, mask: u64, big_endian: bool },
}

impl SignalLayout {
    /// Places a signal in a payload of `payload_len` bytes, or says why it does not fit.
    pub fn new(
        start_bit: u16,
        length: u16,
        byte_order: ByteOrder,
        value_type: ValueType,
        payload_len: usize,
    ) -> Result<SignalLayout, LayoutError> {
        if length == 0 || length > 64 {
            return Err(LayoutError::BadLength(length));
        }
        if value_type == ValueType::Float && length != 32 && length != 64 {
            return Err(LayoutError::BadFloatLength(length));
        }
        if usize::from(start_bit) >= payload_len * 8 {
            return Err(LayoutError::StartPastEnd { start_bit, payload_len });
        }
        let first = first_linear_bit(start_bit, byte_order);
        let last_byte = (first + usize::from(length) - 1) / 8;
        if last_byte >= payload_len {
            return Err(LayoutError::EndPastEnd { last_byte, payload_len });
        }
        let access = access_for(first, length, byte_order, payload_len);
        Ok(SignalLayout { start_bit, length: length as u8, byte_order, value_type, access })
    }

    /// The DBC start bit.
    pub fn start_bit(&self) -> u16 {
        self.start_bit
    }

    /// The length in bits.
    pub fn length(&self) -> u16 {
        u16::from(self.length)
    }

    /// The byte order.
    pub fn byte_order(&self) -> ByteOrder {
        self.byte_order
    }

    /// The value type.
    pub fn value_type(&self) -> ValueType {
        self.value_type
    }

    /// The DBC bit number of the most significant bit.
    pub fn msb_bit(&self) -> u16 {
        match self.byte_order {
            ByteOrder::Intel => self.start_bit + self.length() - 1,
            ByteOrder::Motorola => self.start_bit,
        }
    }

    /// The DBC bit number of the least significant bit.
    pub fn lsb_bit(&self) -> u16 {
        match self.byte_order {
            ByteOrder::Intel => self.start_bit,
            ByteOrder::Motorola => {
                let last = first_linear_bit(self.start_bit, self.byte_order) + self.length as usize - 1;
                (8 * (last / 8) + 7 - last % 8) as u16
            }
        }
    }

    /// The DBC bit numbers the signal occupies, from MSB to LSB.
    pub fn bits(&self) -> impl Iterator<Item = u16> + '_ {
        let first = first_linear_bit(self.start_bit, self.byte_order);
        (0..self.length()).map(move |i| match self.byte_order {
            ByteOrder::Intel => self.start_bit + self.length() - 1 - i,
            ByteOrder::Motorola => {
                let linear = first + usize::from(i);
                (8 * (linear / 8) + 7 - linear % 8) as u16
            }
        })
    }

    /// The signal's bits as an unsigned integer.
    #[inline]
    pub fn extract(&self, payload: &[u8; 64]) -> u64 {
        match self.access {
            Access::Word64 { shift, mask, big_endian } => {
                let word: [u8; 8] = payload[..8].try_into().expect("8 of 64 bytes");
                let word = if big_endian { u64::from_be_bytes(word) } else { u64::from_le_bytes(word) };
                (word >> shift) & mask
            }
            Access::Word128 { window, shift, mask, big_endian } => {
                let word = load128(payload, window, big_endian);
                (word >> shift) as u64 & mask
            }
        }
    }

    /// Writes the low `length` bits of `raw` into the signal's place, leaving other bits alone.
    pub fn insert(&self, payload: &mut [u8; 64], raw: u64) {
        match self.access {
            Access::Word64 { shift, mask, big_endian } => {
                let word: [u8; 8] = payload[..8].try_into().expect("8 of 64 bytes");
                let word = if big_endian { u64::from_be_bytes(word) } else { u64::from_le_bytes(word) };
                let word = (word & !(mask << shift)) | ((raw & mask) << shift);
                let bytes = if big_endian { word.to_be_bytes() } else { word.to_le_bytes() };
                payload[..8].copy_from_slice(&bytes);
            }
            Access::Word128 { window, shift, mask, big_endian } => {
                let word = load128(payload, window, big_endian);
                let field = u128::from(mask) << shift;
                let word = (word & !field) | (u128::from(raw & mask) << shift);
                let bytes = if big_endian { word.to_be_bytes() } else { word.to_le_bytes() };
                payload[window..window + 16].copy_from_slice(&bytes);
            }
        }
    }

    /// The number the raw bits stand for: unsigned, sign-extended, or an IEEE float.
    #[inline]
    pub fn number(&self, raw: u64) -> f64 {
        match self.value_type {
            ValueType::Unsigned => raw as f64,
            ValueType::Signed => {
                let unused = 64 - u32::from(self.length);
                (((raw << unused) as i64) >> unused) as f64
            }
            ValueType::Float if self.length == 32 => f64::from(f32::from_bits(raw as u32)),
            ValueType::Float => f64::from_bits(raw),
        }
    }

    /// The raw bits for a number, rounded to an integer and clamped to the signal's range when
    /// the type is an integer. A clamp is reported as a [`Saturation`] beside the bits.
    pub fn raw_for(&self, number: f64) -> (u64, Option<Saturation>) {
        let (low, high) = self.integer_range();
        match self.value_type {
            ValueType::Float if self.length == 32 => (u64::from((number as f32).to_bits()), None),
            ValueType::Float => (number.to_bits(), None),
            ValueType::Unsigned | ValueType::Signed => {
                let rounded = if number.is_nan() { 0.0 } else { number.round() };
                let clamped = rounded.clamp(low, high);
                let saturation = (clamped != rounded || number.is_nan())
                    .then_some(Saturation { requested: number, encoded: clamped });
                let raw = if self.value_type == ValueType::Signed {
                    (clamped as i64) as u64 & self.mask()
                } else {
                    clamped as u64
                };
                (raw, saturation)
            }
        }
    }

    /// The smallest and largest integers the signal holds (for floats, the f64 range).
    pub fn integer_range(&self) -> (f64, f64) {
        let top = 1u64 << (self.length - 1);
        match self.value_type {
            ValueType::Unsigned => (0.0, (top - 1 + top) as f64),
            ValueType::Signed => (-(top as f64), (top - 1) as f64),
            ValueType::Float => (f64::MIN, f64::MAX),
        }
    }

    fn mask(&self) -> u64 {
        u64::MAX >> (64 - u32::from(self.length))
    }
}

/// The MSB-first linear index of the signal's first bit (Intel: its LSB in DBC numbering).
fn first_linear_bit(start_bit: u16, order: ByteOrder) -> usize {
    let start = usize::from(start_bit);
    match order {
        ByteOrder::Intel => start,
        ByteOrder::Motorola => 8 * (start / 8) + 7 - start % 8,
    }
}

fn access_for(first: usize, length: u16, order: ByteOrder, payload_len: usize) -> Access {
    let len = usize::from(length);
    let mask = u64::MAX >> (64 - len);
    let big_endian = order == ByteOrder::Motorola;
    if payload_len <= 8 {
        let shift = match order {
            ByteOrder::Intel => first,
            ByteOrder::Motorola => 64 - (first + len),
        };
        return Access::Word64 { shift: shift as u32, mask, big_endian };
    }
    let window = (first / 8).min(48);
    let shift = match order {
        ByteOrder::Intel => first - 8 * window,
        ByteOrder::Motorola => 128 - (first + len - 8 * window),
    };
    Access::Word128 { window, shift: shift as u32, mask, big_endian }
}

fn load128(payload: &[u8; 64], window: usize, big_endian: bool) -> u128 {
    let word: [u8; 16] = payload[window..window + 16].try_into().expect("window inside 64 bytes");
    if big_endian { u128::from_be_bytes(word) } else { u128::from_le_bytes(word) }
}

/// DBC scaling: physical = number × factor + offset.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Scaling {
    /// The factor; never zero.
    pub factor: f64,
    /// The offset.
    pub offset: f64,
}

/// A placed signal with its scaling: everything the hot path needs to decode or encode it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SignalCodec {
    /// Where the signal sits.
    pub layout: SignalLayout,
    /// How its number becomes a physical value.
    pub scaling: Scaling,
}

impl SignalCodec {
    /// The physical value of the signal in a payload.
    #[inline]
    pub fn decode(&self, payload: &[u8; 64]) -> f64 {
        let number = self.layout.number(self.layout.extract(payload));
        number * self.scaling.factor + self.scaling.offset
    }

    /// Writes a physical value into a payload; reports when it had to be clamped to fit.
    pub fn encode(&self, payload: &mut [u8; 64], physical: f64) -> Option<Saturation> {
        let number = (physical - self.scaling.offset) / self.scaling.factor;
        let (raw, saturation) = self.layout.raw_for(number);
        self.layout.insert(payload, raw);
        saturation
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(start: u16, len: u16, order: ByteOrder, ty: ValueType, dlc: usize) -> SignalLayout {
        SignalLayout::new(start, len, order, ty, dlc).unwrap()
    }

    #[test]
    fn the_integer_range_of_every_length_is_the_powers_of_two_rounded_as_floats() {
        for len in 1..=64u16 {
            let bits = i32::from(len);
            let unsigned = layout(0, len, ByteOrder::Intel, ValueType::Unsigned, 8).integer_range();
            assert_eq!(unsigned, (0.0, 2f64.powi(bits) - 1.0), "{len} bits");
            let signed = layout(0, len, ByteOrder::Intel, ValueType::Signed, 8).integer_range();
            assert_eq!(signed, (-(2f64.powi(bits - 1)), 2f64.powi(bits - 1) - 1.0), "{len} bits");
        }
    }

    fn payload(bytes: &[u8]) -> [u8; 64] {
        let mut out = [0u8; 64];
        out[..bytes.len()].copy_from_slice(bytes);
        out
    }

    #[test]
    fn intel_vectors_at_odd_offsets() {
        let data = payload(&[0xDE, 0xAD, 0xBE, 0xEF, 0x01, 0x23, 0x45, 0x67]);
        let s = |start, len| layout(start, len, ByteOrder::Intel, ValueType::Unsigned, 8);
        assert_eq!(s(0, 8).extract(&data), 0xDE);
        assert_eq!(s(0, 16).extract(&data), 0xADDE);
        assert_eq!(s(4, 12).extract(&data), 0xADD);
        assert_eq!(s(3, 1).extract(&data), 1);
        assert_eq!(s(13, 7).extract(&data), 0x75);
        assert_eq!(s(0, 64).extract(&data), 0x6745_2301_EFBE_ADDE);
        assert_eq!(s(63, 1).extract(&data), 0);
        assert_eq!(s(62, 1).extract(&data), 1);
    }

    #[test]
    fn motorola_vectors_with_sawtooth_start() {
        let data = payload(&[0xDE, 0xAD, 0xBE, 0xEF, 0x01, 0x23, 0x45, 0x67]);
        let s = |start, len| layout(start, len, ByteOrder::Motorola, ValueType::Unsigned, 8);
        assert_eq!(s(7, 8).extract(&data), 0xDE);
        assert_eq!(s(7, 16).extract(&data), 0xDEAD);
        assert_eq!(s(3, 12).extract(&data), 0xEAD);
        assert_eq!(s(7, 64).extract(&data), 0xDEAD_BEEF_0123_4567);
        assert_eq!(s(12, 5).extract(&data), 0x0D);
        let m = s(3, 12);
        assert_eq!((m.msb_bit(), m.lsb_bit()), (3, 8));
        assert_eq!(m.bits().collect::<Vec<_>>(), [3, 2, 1, 0, 15, 14, 13, 12, 11, 10, 9, 8]);
    }

    #[test]
    fn signed_and_float_numbers() {
        let signed = layout(0, 12, ByteOrder::Intel, ValueType::Signed, 8);
        assert_eq!(signed.number(0xFFF), -1.0);
        assert_eq!(signed.number(0x800), -2048.0);
        assert_eq!(signed.number(0x7FF), 2047.0);
        let f32_sig = layout(7, 32, ByteOrder::Motorola, ValueType::Float, 8);
        let data = payload(&1.5f32.to_be_bytes());
        assert_eq!(f32_sig.number(f32_sig.extract(&data)), 1.5);
        let f64_sig = layout(0, 64, ByteOrder::Intel, ValueType::Float, 8);
        let data = payload(&(-2.25f64).to_le_bytes());
        assert_eq!(f64_sig.number(f64_sig.extract(&data)), -2.25);
    }

    #[test]
    fn fd_signals_deep_in_the_payload() {
        let mut data = [0u8; 64];
        let deep = layout(500, 12, ByteOrder::Intel, ValueType::Unsigned, 64);
        deep.insert(&mut data, 0xABC);
        assert_eq!(deep.extract(&data), 0xABC);
        assert_eq!(data[62], 0xC0);
        assert_eq!(data[63], 0xAB);
        let mut data = [0u8; 64];
        let moto = layout(455, 64, ByteOrder::Motorola, ValueType::Unsigned, 64);
        moto.insert(&mut data, 0x0123_4567_89AB_CDEF);
        assert_eq!(&data[56..64], &0x0123_4567_89AB_CDEFu64.to_be_bytes());
        assert_eq!(moto.extract(&data), 0x0123_4567_89AB_CDEF);
    }

    #[test]
    fn encode_saturates_and_reports() {
        let codec = SignalCodec {
            layout: layout(0, 8, ByteOrder::Intel, ValueType::Signed, 1),
            scaling: Scaling { factor: 0.5, offset: 0.0 },
        };
        let mut data = [0u8; 64];
        assert_eq!(codec.encode(&mut data, -10.0), None);
        assert_eq!(data[0], 0xEC);
        assert_eq!(codec.decode(&data), -10.0);
        let sat = codec.encode(&mut data, 100.0).unwrap();
        assert_eq!((sat.requested, sat.encoded), (200.0, 127.0));
        assert_eq!(codec.decode(&data), 63.5);
    }

    #[test]
    fn rejects_what_does_not_fit() {
        let place = |s, l, o, t, d| SignalLayout::new(s, l, o, t, d);
        assert_eq!(place(0, 0, ByteOrder::Intel, ValueType::Unsigned, 8), Err(LayoutError::BadLength(0)));
        assert_eq!(place(0, 16, ByteOrder::Intel, ValueType::Float, 8), Err(LayoutError::BadFloatLength(16)));
        assert!(matches!(
            place(60, 8, ByteOrder::Intel, ValueType::Unsigned, 8),
            Err(LayoutError::EndPastEnd { .. })
        ));
        assert!(matches!(
            place(64, 1, ByteOrder::Intel, ValueType::Unsigned, 8),
            Err(LayoutError::StartPastEnd { .. })
        ));
        assert!(matches!(
            place(7, 16, ByteOrder::Motorola, ValueType::Unsigned, 1),
            Err(LayoutError::EndPastEnd { .. })
        ));
    }
}
