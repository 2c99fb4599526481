//! Record and replay costs, in one run on the in-process virtual bus with the UTNRS cab at
//! 100 Hz:
//! - replay speed: a recorded 5-minute session re-run and checked bit for bit, in simulated
//!   seconds per wall second (goal ≥ 1000×);
//! - the recorder's cost per cycle on the real-time side: the same cycles stepped with and
//!   without the frame tap and the cycle-row pool, alternating blocks, the median difference
//!   (goal ≤ 1 µs).
//!
//! Run: `cargo bench --bench replay`.

use std::path::Path;
use std::sync::mpsc::sync_channel;
use std::time::Instant;

use hilbridge::cycle::{Bridge, BridgeConfig, TapDirection};
use hilbridge::profile::{ChannelMap, Direction};
use hilbridge::record::LoggedFrame;
use hilbridge::record::{self as record, CycleLayout};
use hilbridge::rig::replay::{self, ReplayBus};
use hilbridge::sim::{Integrator, Submersible};
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::{VirtualBus, VirtualPort};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const RATE_HZ: f64 = 100.0;

fn map() -> ChannelMap {
    ChannelMap::load(&Path::new(ROOT).join("hw-profiles/utnrs-cab.toml")).unwrap()
}

fn bridge_on<T: CanTransport>(transports: Vec<T>) -> Bridge<T> {
    let vehicle = hilbridge::vehicle::load(&Path::new(ROOT).join("hw-profiles/vehicles/utnrs.toml")).unwrap();
    let config = BridgeConfig { rate_hz: RATE_HZ, arm_on_start: true, ..BridgeConfig::default() };
    Bridge::new(map(), Submersible::new(vehicle, Integrator::Rk4).unwrap(), transports, config)
}

/// The DAQ's frames for cycle `tick`: levers swept slowly.
fn daq(map: &ChannelMap, rig: &mut [VirtualPort], tick: u64) {
    let t = tick as f64 / RATE_HZ;
    for (message, spec) in map.messages.iter().enumerate().filter(|(_, m)| m.direction == Direction::FromRig)
    {
        let frame = map.encode_message(message, |channel| match map.role_of(channel).spec().name {
            "throttle.main" => 0.8 * (t / 40.0).sin(),
            "helm.rudder" => 25.0 * (t / 17.0).sin(),
            "instructor.altitude" => 3000.0,
            _ => map.resting_value(channel),
        });
        rig[spec.bus].try_send(&frame).unwrap();
    }
}

fn virtual_rig(map: &ChannelMap) -> (Bridge<VirtualPort>, Vec<VirtualPort>, Vec<VirtualBus>) {
    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(8192)).collect();
    let bridge = bridge_on(buses.iter().map(VirtualBus::attach).collect());
    let rig = buses.iter().map(VirtualBus::attach).collect();
    (bridge, rig, buses)
}

fn drain(rig: &mut [VirtualPort]) {
    for port in rig {
        while port.try_recv().unwrap().is_some() {}
    }
}

fn replay_speed(cycles: u64) -> f64 {
    let map = map();
    let (mut bridge, mut rig, _buses) = virtual_rig(&map);
    let layout = CycleLayout::new(&map);
    let (tap, taps) = sync_channel(65_536);
    bridge.set_tap(tap);
    let (recorder, sink) = record::cycle_pool(layout.width(), 8);
    bridge.set_cycle_recorder(recorder);
    let (mut log, mut rows) = (Vec::new(), Vec::new());
    for tick in 1..=cycles {
        daq(&map, &mut rig, tick);
        bridge.step(false);
        drain(&mut rig);
        log.extend(taps.try_iter().map(|t| LoggedFrame { bus: t.bus, frame: t.frame }));
        while let Ok(row) = sink.rows.try_recv() {
            rows.push(row.clone());
            sink.free.send(row).unwrap();
        }
    }
    let mut fresh = bridge_on((0..map.buses.len()).map(|_| ReplayBus::default()).collect());
    let started = Instant::now();
    let report = replay::replay(&mut fresh, &layout, &rows, &log[..], &[]).unwrap_or_else(|d| panic!("{d}"));
    let wall = started.elapsed().as_secs_f64();
    assert_eq!(report.cycles, cycles);
    cycles as f64 / RATE_HZ / wall
}

/// Median over alternating blocks of (ns per cycle with recording) − (ns per cycle without).
fn recorder_cost(blocks: usize, cycles_per_block: u64) -> (f64, f64) {
    let map = map();
    let layout = CycleLayout::new(&map);
    let (mut with, mut with_rig, _a) = virtual_rig(&map);
    let (mut without, mut without_rig, _b) = virtual_rig(&map);
    let (tap, taps) = sync_channel(65_536);
    with.set_tap(tap);
    let (recorder, sink) = record::cycle_pool(layout.width(), 64);
    with.set_cycle_recorder(recorder);
    let (mut differences, mut bases, mut tick) = (Vec::new(), Vec::new(), 0u64);
    for _ in 0..blocks {
        let time = |bridge: &mut Bridge<VirtualPort>, rig: &mut [VirtualPort], start: u64| {
            let mut spent = 0.0;
            for t in start..start + cycles_per_block {
                daq(&map, rig, t);
                let began = Instant::now();
                bridge.step(false);
                spent += began.elapsed().as_secs_f64();
                drain(rig);
            }
            spent * 1e9 / cycles_per_block as f64
        };
        let recorded = time(&mut with, &mut with_rig, tick);
        let plain = time(&mut without, &mut without_rig, tick);
        tick += cycles_per_block;
        for record in taps.try_iter() {
            assert!(matches!(record.direction, TapDirection::Rx | TapDirection::Tx));
        }
        while let Ok(row) = sink.rows.try_recv() {
            sink.free.send(row).unwrap();
        }
        differences.push(recorded - plain);
        bases.push(plain);
    }
    differences.sort_by(f64::total_cmp);
    bases.sort_by(f64::total_cmp);
    (differences[blocks / 2], bases[blocks / 2])
}

fn main() {
    let speed = replay_speed(30_000);
    println!(
        "replay of a 300 s session at 100 Hz (checked bit for bit): {speed:.0}× real time (goal ≥ 1000×)"
    );
    let (cost, base) = recorder_cost(41, 500);
    println!(
        "recorder on the real-time side: {cost:.0} ns per cycle (median of 41 block pairs) on a {base:.0} ns cycle without it (goal ≤ 1000 ns)"
    );
}
