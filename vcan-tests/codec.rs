//! The codec against cantools' decoded vectors, against the bit-at-a-time reference on random
//! layouts and payloads, and encode → decode round trips for every layout and value in range.

use hilbridge::codec::{ByteOrder, Scaling, SignalCodec, SignalLayout, ValueType, reference};
use proptest::prelude::*;

use crate::{payload_from_hex, repo_path};

#[test]
fn decodes_every_cantools_vector_exactly() {
    let text = std::fs::read_to_string(repo_path("vcan-tests/fixtures/cantools-vectors.txt")).unwrap();
    let mut checked = 0;
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split_whitespace().collect();
        let (dlc, start, length): (usize, u16, u16) =
            (f[0].parse().unwrap(), f[1].parse().unwrap(), f[2].parse().unwrap());
        let order = if f[3] == "intel" { ByteOrder::Intel } else { ByteOrder::Motorola };
        let value_type = match f[4] {
            "unsigned" => ValueType::Unsigned,
            "signed" => ValueType::Signed,
            _ => ValueType::Float,
        };
        let layout = SignalLayout::new(start, length, order, value_type, dlc)
            .unwrap_or_else(|e| panic!("{line}: {e}"));
        let payload = payload_from_hex(f[5]);
        let got = layout.number(layout.extract(&payload));
        let want: f64 = f[6].parse().unwrap();
        if value_type == ValueType::Float {
            assert_eq!(got.to_bits(), want.to_bits(), "{line}");
        } else {
            assert_eq!(got, want, "{line}");
        }
        checked += 1;
    }
    assert!(checked > 400, "only {checked} vectors");
}

#[test]
fn every_length_from_1_to_64_reads_all_ones_in_both_orders() {
    let ones = [0xFFu8; 64];
    for length in 1..=64u16 {
        for (order, start) in [(ByteOrder::Intel, 0), (ByteOrder::Motorola, 7)] {
            let layout = SignalLayout::new(start, length, order, ValueType::Unsigned, 8).unwrap();
            assert_eq!(layout.extract(&ones), u64::MAX >> (64 - length), "{order:?} {length}");
            let signed = SignalLayout::new(start, length, order, ValueType::Signed, 8).unwrap();
            assert_eq!(signed.number(signed.extract(&ones)), -1.0, "{order:?} {length}");
        }
    }
}

/// A random layout that fits: (dlc, start bit, length, order, value type).
fn layouts() -> impl Strategy<Value = (usize, u16, u16, ByteOrder, ValueType)> {
    let dlc = prop_oneof![1usize..=8, prop::sample::select(vec![12usize, 16, 20, 24, 32, 48, 64])];
    (dlc, any::<bool>(), any::<u8>(), any::<u16>(), 0u8..3).prop_map(
        |(dlc, motorola, len_seed, pos_seed, ty)| {
            let value_type = match ty {
                0 => ValueType::Unsigned,
                1 => ValueType::Signed,
                _ if dlc >= 4 => ValueType::Float,
                _ => ValueType::Signed,
            };
            let max_len = (dlc * 8).min(64) as u16;
            let length = match value_type {
                ValueType::Float if max_len >= 64 && len_seed % 2 == 0 => 64,
                ValueType::Float => 32,
                _ => 1 + u16::from(len_seed) % max_len,
            };
            let first = pos_seed % (dlc as u16 * 8 - length + 1);
            let (order, start) = if motorola {
                (ByteOrder::Motorola, 8 * (first / 8) + 7 - first % 8)
            } else {
                (ByteOrder::Intel, first)
            };
            (dlc, start, length, order, value_type)
        },
    )
}

fn padded(bytes: &[u8], dlc: usize) -> [u8; 64] {
    let mut out = [0u8; 64];
    out[..dlc].copy_from_slice(&bytes[..dlc]);
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    #[test]
    fn fast_extract_matches_the_bit_walk((dlc, start, length, order, ty) in layouts(), bytes in prop::array::uniform32(any::<u8>()), more in prop::array::uniform32(any::<u8>())) {
        let mut all = [0u8; 64];
        all[..32].copy_from_slice(&bytes);
        all[32..].copy_from_slice(&more);
        let payload = padded(&all, dlc);
        let layout = SignalLayout::new(start, length, order, ty, dlc).unwrap();
        prop_assert_eq!(layout.extract(&payload), reference::extract(start, length, order, &payload));
    }

    #[test]
    fn fast_insert_matches_the_bit_walk_and_leaves_other_bits((dlc, start, length, order, ty) in layouts(), bytes in prop::array::uniform32(any::<u8>()), raw in any::<u64>()) {
        let mut all = [0u8; 64];
        all[..32].copy_from_slice(&bytes);
        let original = padded(&all, dlc);
        let layout = SignalLayout::new(start, length, order, ty, dlc).unwrap();
        let (mut fast, mut slow) = (original, original);
        layout.insert(&mut fast, raw);
        reference::insert(start, length, order, &mut slow, raw);
        prop_assert_eq!(fast, slow);
        prop_assert_eq!(layout.extract(&fast), raw & (u64::MAX >> (64 - length)));
    }

    #[test]
    fn encode_then_decode_round_trips_in_range((dlc, start, length, order, ty) in layouts(), unit in 0.0f64..=1.0, factor in prop::sample::select(vec![1.0, 0.1, 0.25, -0.5, 3.0]), offset in -100.0f64..100.0) {
        let layout = SignalLayout::new(start, length, order, ty, dlc).unwrap();
        let codec = SignalCodec { layout, scaling: Scaling { factor, offset } };
        let number = match ty {
            ValueType::Float => (unit - 0.5) * 1e6,
            _ => {
                let (low, high) = layout.integer_range();
                (low + unit * (high - low)).round().clamp(low, high)
            }
        };
        let physical = number * factor + offset;
        let mut payload = [0u8; 64];
        let saturation = codec.encode(&mut payload, physical);
        prop_assert!(saturation.is_none() || length > 52, "{saturation:?}");
        let decoded = codec.decode(&payload);
        let tolerance = match ty {
            ValueType::Float if length == 32 => physical.abs() * 1e-6 + 1e-6,
            _ => (physical.abs() + offset.abs()) * 1e-12 + factor.abs() * if length > 52 { 2048.0 } else { 1e-9 },
        };
        prop_assert!((decoded - physical).abs() <= tolerance, "{decoded} vs {physical}");
        prop_assert_eq!(reference::decode(&codec, &payload).to_bits(), decoded.to_bits());
        prop_assert!(payload[dlc..].iter().all(|&b| b == 0), "wrote past the dlc");
    }
}
