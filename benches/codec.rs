//! Decode throughput of the signal codec on a realistic mix of frames: every message of the
//! UTNRS cab profile (12-bit ADC frames, button bitfields, 16-bit dial setpoints, big-endian
//! motion setpoints), random payloads, looked up by (bus, id) as the real-time path does.
//!
//! Two measurements in one run: the codec, and the bit-at-a-time reference decoder as the
//! baseline. Criterion reports both in signals per second; their ratio is the figure that
//! survives a noisy shared machine. Run: `cargo bench --bench codec`.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hilbridge::codec::{decode_message, reference};
use hilbridge::frame::Frame;
use hilbridge::profile::ChannelMap;

/// (bus, frame) pairs covering every message of the profile, in a shuffled order.
fn traffic(map: &ChannelMap, count: usize) -> Vec<(usize, Frame)> {
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    (0..count)
        .map(|_| {
            let message = &map.messages[(next() as usize) % map.messages.len()];
            let bytes: Vec<u8> = (0..message.dlc).map(|_| next() as u8).collect();
            (message.bus, Frame::data_frame(message.id, &bytes).expect("profile dlc fits"))
        })
        .collect()
}

fn signal_count(map: &ChannelMap, traffic: &[(usize, Frame)]) -> u64 {
    traffic
        .iter()
        .map(|(bus, frame)| map.messages[map.message_on(*bus, frame.id()).unwrap()].signals.len() as u64)
        .sum()
}

fn decode_mix(c: &mut Criterion) {
    let map = ChannelMap::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/hw-profiles/utnrs-cab.toml")))
        .unwrap();
    let frames = traffic(&map, 4096);
    let signals = signal_count(&map, &frames);
    let mut group = c.benchmark_group("decode_utnrs_mix");
    group.throughput(Throughput::Elements(signals));
    let mut values = [0.0f64; 512];
    group.bench_function("codec", |b| {
        b.iter(|| {
            for (bus, frame) in &frames {
                let message = map.message_on(*bus, frame.id()).unwrap();
                decode_message(map.codecs_of(message), frame.padded(), &mut values);
                black_box(&values);
            }
        })
    });
    group.bench_function("reference_bit_walk", |b| {
        b.iter(|| {
            for (bus, frame) in &frames {
                let message = map.message_on(*bus, frame.id()).unwrap();
                for (slot, codec) in values.iter_mut().zip(map.codecs_of(message)) {
                    *slot = reference::decode(codec, frame.padded());
                }
                black_box(&values);
            }
        })
    });
    group.finish();
    eprintln!("mix: {} frames, {signals} signals per iteration", frames.len());
}

criterion_group!(benches, decode_mix);
criterion_main!(benches);
