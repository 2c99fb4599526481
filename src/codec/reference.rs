//! A bit-at-a-time codec written for obviousness, not speed.
//!
//! It walks the DBC bit numbering one bit at a time (Intel upward from the LSB; Motorola down
//! from the MSB, jumping from bit 0 of a byte to bit 7 of the next, the "sawtooth"), so it shares
//! no arithmetic with [`super::signal`]. Tests use it as the oracle for the fast codec and the
//! benchmark uses it as the baseline the fast codec is measured against.

use super::signal::{ByteOrder, SignalCodec, ValueType};

fn bit(payload: &[u8; 64], position: u16) -> u64 {
    u64::from(payload[usize::from(position / 8)] >> (position % 8)) & 1
}

fn next_position(order: ByteOrder, position: u16) -> u16 {
    match order {
        ByteOrder::Intel => position + 1,
        ByteOrder::Motorola if position.is_multiple_of(8) => position + 15,
        ByteOrder::Motorola => position - 1,
    }
}

/// The DBC bit positions of a signal in the order the walk visits them (Intel from the LSB,
/// Motorola from the MSB).
pub fn walk(start_bit: u16, length: u16, order: ByteOrder) -> Vec<u16> {
    let mut positions = Vec::with_capacity(usize::from(length));
    let mut position = start_bit;
    for i in 0..length {
        positions.push(position);
        if i + 1 < length {
            position = next_position(order, position);
        }
    }
    positions
}

/// The signal's raw bits, read one bit at a time.
pub fn extract(start_bit: u16, length: u16, order: ByteOrder, payload: &[u8; 64]) -> u64 {
    let positions = walk(start_bit, length, order);
    match order {
        ByteOrder::Intel => positions.iter().enumerate().fold(0, |raw, (i, &p)| raw | (bit(payload, p) << i)),
        ByteOrder::Motorola => positions.iter().fold(0, |raw, &p| (raw << 1) | bit(payload, p)),
    }
}

/// Writes raw bits one bit at a time.
pub fn insert(start_bit: u16, length: u16, order: ByteOrder, payload: &mut [u8; 64], raw: u64) {
    let positions = walk(start_bit, length, order);
    for (i, &p) in positions.iter().enumerate() {
        let weight = match order {
            ByteOrder::Intel => i,
            ByteOrder::Motorola => usize::from(length) - 1 - i,
        };
        let value = ((raw >> weight) & 1) as u8;
        let byte = &mut payload[usize::from(p / 8)];
        *byte = (*byte & !(1 << (p % 8))) | (value << (p % 8));
    }
}

/// The physical value of a signal, computed from the bit walk.
pub fn decode(signal: &SignalCodec, payload: &[u8; 64]) -> f64 {
    let layout = &signal.layout;
    let length = layout.length();
    let raw = extract(layout.start_bit(), length, layout.byte_order(), payload);
    let number = match layout.value_type() {
        ValueType::Unsigned => raw as f64,
        ValueType::Signed if raw >> (length - 1) & 1 == 1 => (i128::from(raw) - (1i128 << length)) as f64,
        ValueType::Signed => raw as f64,
        ValueType::Float if length == 32 => f64::from(f32::from_bits(raw as u32)),
        ValueType::Float => f64::from_bits(raw),
    };
    number * signal.scaling.factor + signal.scaling.offset
}
