//! The runtime's timing, side by side in one run on the in-process virtual bus:
//! - wake-up lateness p50/p99/p99.9/max of the bridge's cycle against a bare absolute-deadline
//!   loop (`clock_nanosleep(TIMER_ABSTIME)`, 1 ns timer slack) under the same scheduler, at
//!   100 Hz and 1 kHz, timeshared and real-time (SCHED_FIFO 50, memory locked: what
//!   `run --realtime` does), with the ratio of the p99s;
//! - latency from a DAQ frame to the first dial frame that reflects it, the same quantiles,
//!   with every output message sent every cycle;
//! - time in the cycle per received frame, for the cost of a full 1 Mbit/s bus (8,000 frames/s).
//!
//! Run: `cargo bench --bench cycle` (the real-time rows need root or CAP_SYS_NICE and
//! CAP_IPC_LOCK; without them they say why and are left out); `-- --vcan` runs the bridge on
//! the kernel's vcan0..vcan2 instead (`scripts/bench-vcan cycle` does that in the VM).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use hilbridge::cycle::pacing::{Histogram, LiveStats, run_paced};
use hilbridge::cycle::realtime::{AbsoluteSleeper, RealtimeRequest, prepare_cycle_thread};
use hilbridge::cycle::{Bridge, BridgeConfig};
use hilbridge::profile::{ChannelMap, Direction};
use hilbridge::sim::{Integrator, Submersible};
use hilbridge::transport::CanTransport;
use hilbridge::transport::socketcan::{SocketCanOptions, SocketCanTransport};
use hilbridge::transport::virtual_bus::{VirtualBus, VirtualPort};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The UTNRS cab profile with every output message due every cycle at `rate_hz`, and an arming
/// ramp of 0.1 s (not the cab's 5 s), so that the dials follow the DAQ within the first second.
fn profile(rate_hz: f64) -> ChannelMap {
    let text = std::fs::read_to_string(Path::new(ROOT).join("hw-profiles/utnrs-cab.toml")).unwrap();
    let period = (1000.0 / rate_hz).round().max(1.0);
    let text: String = text
        .lines()
        .map(|l| {
            if l.starts_with("period_ms") {
                format!("period_ms = {period}\n")
            } else if l.starts_with("arm_time_s") {
                "arm_time_s = 0.1\n".to_owned()
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    hilbridge::profile::parse("bench profile", &text).unwrap()
}

/// The bare loop: on a thread of its own, prepared as the cycle thread is, sleeping to each
/// absolute deadline and recording how late it woke.
fn bare_loop(rate_hz: f64, cycles: u32, scheduling: Option<RealtimeRequest>) -> Histogram {
    thread::spawn(move || {
        prepare_cycle_thread(scheduling.as_ref()).expect("checked by the caller");
        let lateness = Histogram::default();
        let period = Duration::from_secs_f64(1.0 / rate_hz);
        let sleeper = AbsoluteSleeper::new();
        let start = Instant::now();
        for slot in 1..=cycles {
            let deadline = start + period * slot;
            sleeper.sleep_until(deadline);
            lateness.record(Instant::now().saturating_duration_since(deadline));
        }
        lateness
    })
    .join()
    .unwrap()
}

struct Measured {
    stats: Arc<LiveStats>,
    /// Every input-to-output latency, sorted: exact quantiles (the histogram's 9 % buckets
    /// cannot tell a p99 of 10.05 ms from one of 10.6 ms).
    latency: Vec<Duration>,
}

/// The bridge at `rate_hz` for `seconds` with a DAQ flipping the rudder every 20 ms and a panel
/// timing each flip's first dial frame.
fn bridge_run(rate_hz: f64, seconds: f64, scheduling: Option<RealtimeRequest>, on: Buses) -> Measured {
    let map = profile(rate_hz);
    match on {
        Buses::Virtual => {
            let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(65_536)).collect();
            let ports: Vec<VirtualPort> = buses.iter().map(VirtualBus::attach).collect();
            measure(map, ports, buses[0].attach(), buses[1].attach(), rate_hz, seconds, scheduling)
        }
        Buses::Vcan => {
            let open = |iface: &str| SocketCanTransport::open(iface, &SocketCanOptions::default()).unwrap();
            let ports = vec![open("vcan0"), open("vcan1"), open("vcan2")];
            measure(map, ports, open("vcan0"), open("vcan1"), rate_hz, seconds, scheduling)
        }
    }
}

/// Where the bridge runs: the in-process virtual bus, or vcan0..vcan2 of the kernel.
#[derive(Clone, Copy)]
enum Buses {
    Virtual,
    Vcan,
}

fn measure<T: CanTransport + Send + 'static, D: CanTransport + Send + 'static>(
    map: ChannelMap,
    ports: Vec<T>,
    mut daq: D,
    mut panel: impl CanTransport,
    rate_hz: f64,
    seconds: f64,
    scheduling: Option<RealtimeRequest>,
) -> Measured {
    let vehicle = hilbridge::vehicle::load(&Path::new(ROOT).join("hw-profiles/vehicles/utnrs.toml")).unwrap();
    let sim = Submersible::new(vehicle, Integrator::Rk4).unwrap();
    let mut bridge = Bridge::new(
        map.clone(),
        sim,
        ports,
        BridgeConfig { rate_hz, arm_on_start: true, ..BridgeConfig::default() },
    );
    let stop = Arc::new(AtomicBool::new(false));
    let stats = Arc::new(LiveStats::default());
    let flip_sent: Arc<Mutex<Option<(Instant, bool)>>> = Arc::new(Mutex::new(None));
    let cycle = {
        let (stop, stats) = (stop.clone(), stats.clone());
        thread::spawn(move || {
            prepare_cycle_thread(scheduling.as_ref()).expect("checked by the caller");
            run_paced(&mut bridge, rate_hz, &stop, &stats, |_| {}, |_, _| {})
        })
    };
    let daq_thread = {
        let (map, stop, flip_sent) = (map.clone(), stop.clone(), flip_sent.clone());
        thread::spawn(move || {
            let mut right = false;
            while !stop.load(Ordering::Relaxed) {
                right = !right;
                let rudder = if right { 30.0 } else { -30.0 };
                for (m, _) in
                    map.messages.iter().enumerate().filter(|(_, m)| m.direction == Direction::FromRig)
                {
                    let frame = map.encode_message(m, |c| match map.role_of(c).spec().name {
                        "helm.rudder" => rudder,
                        "instructor.altitude" => 3000.0,
                        _ => map.resting_value(c),
                    });
                    daq.try_send(&frame).unwrap();
                }
                *flip_sent.lock().unwrap() = Some((Instant::now(), right));
                thread::sleep(Duration::from_millis(20));
            }
        })
    };
    let mut latency = Vec::new();
    let rudder_signal = map
        .signals
        .iter()
        .find(|s| s.channel.is_some_and(|c| map.role_of(c).spec().name == "instrument.rudder_angle"))
        .unwrap();
    let dial_id = map.messages[rudder_signal.message].id;
    let mut timed: Option<bool> = None;
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    while Instant::now() < end {
        while let Some(r) = panel.try_recv().unwrap() {
            if r.frame.id() != dial_id {
                continue;
            }
            let now = Instant::now();
            let value = map.engineering_value(
                rudder_signal.channel.unwrap(),
                rudder_signal.codec.decode(r.frame.padded()),
            );
            let Some((sent, right)) = *flip_sent.lock().unwrap() else { continue };
            if timed != Some(right) && ((right && value > 29.0) || (!right && value < -29.0)) {
                latency.push(now - sent);
                timed = Some(right);
            }
        }
        thread::yield_now();
    }
    stop.store(true, Ordering::Relaxed);
    cycle.join().unwrap();
    daq_thread.join().unwrap();
    latency.sort_unstable();
    Measured { stats, latency }
}

fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

fn quantiles(h: &Histogram) -> String {
    format!(
        "p50 {:.0} p99 {:.0} p99.9 {:.0} max {:.0} µs",
        us(h.quantile(0.5)),
        us(h.quantile(0.99)),
        us(h.quantile(0.999)),
        us(h.max())
    )
}

/// p50/p99/p99.9/max of sorted durations, by rank.
fn exact_quantiles(sorted: &[Duration]) -> String {
    let at = |q: f64| {
        sorted.get(((q * sorted.len() as f64).ceil() as usize).saturating_sub(1)).copied().unwrap_or_default()
    };
    format!(
        "p50 {:.0} p99 {:.0} p99.9 {:.0} max {:.0} µs",
        us(at(0.5)),
        us(at(0.99)),
        us(at(0.999)),
        us(sorted.last().copied().unwrap_or_default())
    )
}

/// Whether this process may run a thread real-time; the reason if not.
fn realtime_allowed(request: &RealtimeRequest) -> Result<(), String> {
    thread::spawn({
        let request = *request;
        move || prepare_cycle_thread(Some(&request)).map_err(|e| e.to_string())
    })
    .join()
    .unwrap()
}

/// The rows of one scheduler, at 100 Hz and 1 kHz (timeshared ones first: locking the memory
/// for the real-time ones is for the whole process).
fn rows(name: &str, scheduling: Option<RealtimeRequest>, on: Buses) {
    for (rate, seconds) in [(100.0, 10.0), (1000.0, 5.0)] {
        let baseline = bare_loop(rate, (rate * seconds) as u32, scheduling);
        let run = bridge_run(rate, seconds, scheduling, on);
        let (base_p99, bridge_p99) = (us(baseline.quantile(0.99)), us(run.stats.lateness.quantile(0.99)));
        println!("{rate} Hz {name}: wake-up lateness, bridge {}", quantiles(&run.stats.lateness));
        println!("{rate} Hz {name}: wake-up lateness, bare loop {}", quantiles(&baseline));
        println!(
            "{rate} Hz {name}: p99 ratio bridge / bare loop {:.2}; cycle time p50 {:.0} µs p99 {:.0} µs; overrun slots skipped {}",
            bridge_p99 / base_p99.max(1.0),
            us(run.stats.cycle_time.quantile(0.5)),
            us(run.stats.cycle_time.quantile(0.99)),
            run.stats.skipped_slots.load(Ordering::Relaxed),
        );
        println!(
            "{rate} Hz {name}: input-to-output latency {} over {} rudder flips (period {:.0} µs, goal p99 ≤ {:.0} µs)",
            exact_quantiles(&run.latency),
            run.latency.len(),
            1e6 / rate,
            1e6 / rate + 100.0
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let on = if std::env::args().any(|a| a == "--vcan") { Buses::Vcan } else { Buses::Virtual };
    rows("timeshared", None, on);
    let fifo = RealtimeRequest { priority: 50, cpu: None };
    match realtime_allowed(&fifo) {
        Ok(()) => rows("real-time", Some(fifo), on),
        Err(why) => println!("real-time rows left out: {why}"),
    }
    if matches!(on, Buses::Virtual) {
        per_frame_cost();
    }
}

/// Time in `step` per received frame: one cycle draining 4,000 queued DAQ frames (half a
/// second of a full 1 Mbit/s bus) against the same cycle with none, median of 60 pairs.
fn per_frame_cost() {
    const FRAMES: usize = 4000;
    let map = profile(100.0);
    let vehicle = hilbridge::vehicle::load(&Path::new(ROOT).join("hw-profiles/vehicles/utnrs.toml")).unwrap();
    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(65_536)).collect();
    let ports: Vec<VirtualPort> = buses.iter().map(VirtualBus::attach).collect();
    let sim = Submersible::new(vehicle, Integrator::Rk4).unwrap();
    let mut bridge =
        Bridge::new(map.clone(), sim, ports, BridgeConfig { arm_on_start: true, ..BridgeConfig::default() });
    let mut daq = buses[0].attach();
    let frames: Vec<_> = map
        .messages
        .iter()
        .enumerate()
        .filter(|(_, m)| m.direction == Direction::FromRig)
        .map(|(m, _)| map.encode_message(m, |c| map.resting_value(c)))
        .collect();
    let mut pairs = Vec::new();
    for _ in 0..60 {
        for frame in frames.iter().cycle().take(FRAMES) {
            daq.try_send(frame).unwrap();
        }
        let started = Instant::now();
        bridge.step(false);
        let loaded = started.elapsed();
        for frame in &frames {
            daq.try_send(frame).unwrap();
        }
        let started = Instant::now();
        bridge.step(false);
        let quiet = started.elapsed();
        pairs.push((loaded.as_secs_f64() - quiet.as_secs_f64()) / (FRAMES - frames.len()) as f64);
    }
    pairs.sort_by(f64::total_cmp);
    println!(
        "time in the cycle per received frame: {:.0} ns (median of 60; {FRAMES} frames per loaded cycle); at 8,000 frames/s that is {:.2} % of one core",
        pairs[30] * 1e9,
        pairs[30] * 8000.0 * 100.0
    );
}
