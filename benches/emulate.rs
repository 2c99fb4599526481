//! `hilbridge emulate`'s timing, in one run on the in-process virtual bus: the shipped UTNRS cab
//! on CANopen started through the plan (its cycle thread at 100 Hz, absolute deadlines), and
//! opposite it every device of the profile emulated at 1 kHz by the same absolute-deadline loop
//! `hilbridge emulate` runs (the DAQ's instructor frames, the I/O module and six drives answering
//! each SYNC, the panel decoding). A probe thread spinning on the cab's bus timestamps the DAQ's
//! instructor frames; their period's deviation is set against the cycle's own wake-up lateness,
//! measured in the same session, and the emulation loop's lateness beside both.
//!
//! Run: `cargo bench --bench emulate` (three sessions of 10 s).

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hilbridge::cycle::realtime::AbsoluteSleeper;
use hilbridge::emulate::{Devices, Emulation, EmulationOptions, script};
use hilbridge::frame::Frame;
use hilbridge::rig::{Plan, PlanRequest};
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::VirtualBus;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const SESSION_S: f64 = 10.0;

fn repo(path: &str) -> PathBuf {
    PathBuf::from(ROOT).join(path)
}

/// p50, p99 and the largest of `values`, µs.
fn quantiles(mut values: Vec<f64>) -> [f64; 3] {
    values.sort_by(f64::total_cmp);
    let q = |f: f64| values[((values.len() - 1) as f64 * f) as usize];
    [q(0.5), q(0.99), *values.last().unwrap()]
}

fn session() {
    let request =
        PlanRequest::new(repo("hw-profiles/utnrs-canopen.toml"), repo("hw-profiles/vehicles/utnrs.toml"));
    let plan = Plan::resolve(&request).unwrap();
    let map = plan.map.clone();
    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(65_536)).collect();
    let cab = map.bus_index("cab").unwrap();
    let daq_id = map.messages.iter().find(|m| m.name == "instructor_analog").unwrap().id;
    let daq_period_s = f64::from(
        map.messages.iter().find(|m| m.name == "instructor_analog").unwrap().timeout_ms.unwrap() / 4,
    ) / 1000.0;
    let mut probe = buses[cab].attach();
    let interfaces = map.buses.iter().map(|b| b.name.clone()).collect();
    let rig = plan.start(buses.iter().map(VirtualBus::attach).collect(), interfaces, None).unwrap();
    let steps = script::parse("bench", "2 console.arm=1\n3 throttle.main=1 helm.rudder=20\n", &map).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let (probe_done, emulation_done) = (done.clone(), done.clone());
    let listener = std::thread::spawn(move || {
        let mut arrivals = Vec::with_capacity(100_000);
        while !probe_done.load(Ordering::Relaxed) {
            match probe.try_recv() {
                Ok(Some(received)) if received.frame.id() == daq_id => arrivals.push(Instant::now()),
                _ => std::hint::spin_loop(),
            }
        }
        arrivals
    });
    let mut ports: Vec<_> = buses.iter().map(VirtualBus::attach).collect();
    let emulator = std::thread::spawn(move || {
        let mut emulation = Emulation::new(&map, Devices::ALL, steps, EmulationOptions::default());
        let mut outbox: Vec<(usize, Frame)> = Vec::with_capacity(4096);
        let mut lateness = Vec::with_capacity(20_000);
        let sleeper = AbsoluteSleeper::new();
        let start = Instant::now();
        for period in 1u32.. {
            if emulation_done.load(Ordering::Relaxed) {
                break;
            }
            for (bus, port) in ports.iter_mut().enumerate() {
                while let Ok(Some(received)) = port.try_recv() {
                    emulation.hear(bus, &received.frame, &mut |b, f| outbox.push((b, *f)));
                }
            }
            emulation.tick(1, &mut |b, f| outbox.push((b, *f)));
            for (bus, frame) in outbox.drain(..) {
                let _ = ports[bus].try_send(&frame);
            }
            let deadline = start + Duration::from_millis(u64::from(period));
            sleeper.sleep_until(deadline);
            lateness.push(Instant::now().saturating_duration_since(deadline).as_secs_f64() * 1e6);
        }
        lateness
    });
    std::thread::sleep(Duration::from_secs_f64(SESSION_S));
    let cycle = &rig.stats().lateness;
    let cycle_wake = [cycle.quantile(0.5), cycle.quantile(0.99), cycle.max()].map(|d| d.as_secs_f64() * 1e6);
    let lifecycle = rig.snapshot().report.lifecycle;
    done.store(true, Ordering::Relaxed);
    let arrivals = listener.join().unwrap();
    let emulation_wake = quantiles(emulator.join().unwrap());
    rig.stop().unwrap();
    let deviation = quantiles(
        arrivals.windows(2).map(|w| ((w[1] - w[0]).as_secs_f64() - daq_period_s).abs() * 1e6).collect(),
    );
    println!(
        "emulate, {SESSION_S} s, the rig {lifecycle:?}: the DAQ's {:.0} ms period deviates p50 {:.0} p99 {:.0} max {:.0} µs ({} frames); the cycle's wake-up lateness p50 {:.0} p99 {:.0} max {:.0} µs; the emulation loop's (1 kHz) p50 {:.0} p99 {:.0} max {:.0} µs; DAQ p99 / cycle p99 = {:.2}",
        daq_period_s * 1000.0,
        deviation[0],
        deviation[1],
        deviation[2],
        arrivals.len(),
        cycle_wake[0],
        cycle_wake[1],
        cycle_wake[2],
        emulation_wake[0],
        emulation_wake[1],
        emulation_wake[2],
        deviation[1] / cycle_wake[1].max(1.0),
    );
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    for _ in 0..3 {
        session();
    }
}
