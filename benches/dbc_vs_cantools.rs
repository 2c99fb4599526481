//! DBC decode throughput, hilbridge against cantools, on the same DBC and the same frames:
//! the 217-message `vehicle.dbc` of cantools' test set imported as a profile, and its 4,340
//! payloads from `vcan-tests/fixtures/dbc/vectors.txt`. Each frame is looked up by id and only
//! the signals present (multiplexing applied) are decoded, as `db.decode_message(...,
//! decode_choices=False)` does. cantools is timed first, in the same run, by
//! `scripts/cantools-decode-rate.py`; the ratio is printed. Run: `cargo bench --bench dbc_vs_cantools`.

use std::hint::black_box;
use std::process::Command;
use std::time::{Duration, Instant};

use hilbridge::dbc::{self, ImportOptions};
use hilbridge::frame::{CanId, Frame};
use hilbridge::profile::ChannelMap;

const DBC: &str = "cantools/vehicle.dbc";

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("vcan-tests/fixtures/dbc")
}

fn profile() -> ChannelMap {
    let file = dbc::read_bytes(DBC, &std::fs::read(root().join(DBC)).unwrap()).unwrap();
    let options = ImportOptions { bus: "cab", source: DBC, ..Default::default() };
    hilbridge::profile::parse("vehicle.toml", &dbc::to_profile(&file, &options).unwrap()).unwrap()
}

fn frames() -> Vec<Frame> {
    let vectors = std::fs::read_to_string(root().join("vectors.txt")).unwrap();
    vectors
        .lines()
        .filter_map(|line| {
            let mut fields = line.split(' ');
            (fields.next()? == DBC).then_some(())?;
            let id = fields.next()?;
            let id = match id.strip_suffix('x') {
                Some(x) => CanId::Extended(u32::from_str_radix(x, 16).ok()?),
                None => CanId::Standard(u16::from_str_radix(id, 16).ok()?),
            };
            let hex = fields.next()?;
            let bytes: Vec<u8> =
                (0..hex.len()).step_by(2).map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap()).collect();
            Frame::data_frame(id, &bytes).ok()
        })
        .collect()
}

/// Decodes every present signal of every frame once; returns how many signals that was.
fn decode_all(map: &ChannelMap, frames: &[Frame]) -> u64 {
    let mut signals = 0;
    for frame in frames {
        let Some(message) = map.message_on(0, frame.id()) else { continue };
        let payload = frame.padded();
        let described = &map.signals[map.messages[message].signals.clone()];
        for (index, (codec, signal)) in map.codecs_of(message).iter().zip(described).enumerate() {
            if signal.multiplexed.is_none() || map.is_present(message, index, payload) {
                black_box(codec.decode(payload));
                signals += 1;
            }
        }
    }
    signals
}

fn main() {
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/cantools-decode-rate.py");
    let output = Command::new("python3").arg(script).arg(DBC).output().expect("python3 with cantools");
    let report = String::from_utf8_lossy(&output.stdout);
    let cantools: f64 = report
        .split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("cantools timing failed: {}", String::from_utf8_lossy(&output.stderr)));
    let (map, frames) = (profile(), frames());
    let per_pass = decode_all(&map, &frames);
    let mut rates = Vec::new();
    for _ in 0..5 {
        let (started, mut passes) = (Instant::now(), 0u64);
        while started.elapsed() < Duration::from_millis(400) {
            black_box(decode_all(&map, &frames));
            passes += 1;
        }
        rates.push((passes * per_pass) as f64 / started.elapsed().as_secs_f64());
    }
    rates.sort_by(f64::total_cmp);
    let ours = rates[2];
    println!("dbc decode, {DBC}: {} frames, {per_pass} signals per pass", frames.len());
    println!("  cantools 45.1.0 decode_message: {:>8.2} M signals/s", cantools / 1e6);
    println!("  hilbridge (median of 5):        {:>8.2} M signals/s", ours / 1e6);
    println!("  ratio: {:.1}x (goal >= 30x)", ours / cantools);
}
