//! The soak: the UTNRS cab's bridge at 1 kHz on the in-process virtual bus for HOURS, a DAQ
//! sweeping every analog input across its whole raw range and toggling every ballast, trim and
//! instructor switch, the session recorded; once a minute a line with the resident memory, the
//! cycles run, the cycle time's p99 and max so far, the overruns and the faults. A fault (an
//! overrun streak when the host stalls the cycle, say) is met as an operator meets it: START is
//! pressed once the rig has parked, and the re-arms are counted. Memory must not grow after the
//! first minute: the last line says by how much it did.
//!
//! Run: `scripts/soak HOURS` (or `cargo run --release --example soak -- HOURS [RECORD_DIR]`).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hilbridge::cycle::Lifecycle;
use hilbridge::frame::Frame;
use hilbridge::profile::{Channel, ChannelMap, Direction};
use hilbridge::rig::{Plan, PlanRequest, RigLink};
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::{VirtualBus, VirtualPort};

const RATE_HZ: f64 = 1000.0;

/// Frames each virtual-bus port may queue, as `demo` gives them: a queue's ring is allocated
/// whole at the start and its pages are touched as it turns, so a larger one (65,536) makes
/// resident memory climb for its first quarter hour without any leak.
const BUS_QUEUE: usize = 8192;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let hours: f64 = args.next().ok_or("usage: soak HOURS [RECORD_DIR]")?.parse()?;
    if !(hours.is_finite() && hours > 0.0 && hours <= 8760.0) {
        return Err("HOURS is a number above 0, at most 8760 (a year)".into());
    }
    let record = args.next().map(std::path::PathBuf::from);
    let request = PlanRequest {
        rate_hz: Some(RATE_HZ),
        arm_on_start: true,
        ..PlanRequest::new("hw-profiles/utnrs-cab.toml", "hw-profiles/vehicles/utnrs.toml")
    };
    let plan = Plan::resolve(&request)?;
    let map = plan.map.clone();
    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(BUS_QUEUE)).collect();
    let names = map.buses.iter().map(|b| b.name.clone()).collect();
    let rig = plan.start(buses.iter().map(VirtualBus::attach).collect(), names, record.as_deref())?;
    let stop = Arc::new(AtomicBool::new(false));
    let daq = {
        let (map, stop, link) = (map.clone(), stop.clone(), rig.link());
        let ports: Vec<VirtualPort> = buses.iter().map(VirtualBus::attach).collect();
        std::thread::spawn(move || sweep(&map, ports, &stop, &link))
    };
    let started = Instant::now();
    let end = started + Duration::from_secs_f64(hours * 3600.0);
    let mut first_minute_kib = None;
    let mut peak_kib = 0;
    println!("minute  rss_kib     cycles  cycle_p99_us  cycle_max_us  overruns  faults  armed");
    let mut minute = 0u64;
    while Instant::now() < end {
        minute += 1;
        let next = started + Duration::from_secs(60 * minute);
        std::thread::sleep(next.min(end).saturating_duration_since(Instant::now()));
        let rss = resident_kib();
        first_minute_kib.get_or_insert(rss);
        peak_kib = peak_kib.max(rss);
        let (stats, counters) = (rig.stats(), rig.snapshot().counters);
        let armed = rig.snapshot().report.lifecycle == Lifecycle::Armed;
        println!(
            "{minute:>6}  {rss:>7}  {:>9}  {:>12}  {:>12}  {:>8}  {:>6}  {armed}",
            stats.cycles.load(Ordering::Relaxed),
            stats.cycle_time.quantile(0.99).as_micros(),
            stats.cycle_time.max().as_micros(),
            counters.overruns,
            counters.faults
        );
    }
    stop.store(true, Ordering::Relaxed);
    daq.join().map_err(|_| "the DAQ panicked")?;
    rig.stop()?;
    let first = first_minute_kib.unwrap_or(0);
    println!(
        "soak: {hours} h at {RATE_HZ} Hz; resident memory after the first minute {first} KiB, peak {peak_kib} KiB, growth {} KiB",
        peak_kib.saturating_sub(first)
    );
    Ok(())
}

/// Every 10 ms, every DAQ message: analog signals swept across their raw range (each at its
/// own period), ballast, trim and instructor switches toggled every few seconds, the console's
/// own buttons at rest but START, pressed for 0.3 s when the rig has faulted.
fn sweep(map: &ChannelMap, mut ports: Vec<VirtualPort>, stop: &AtomicBool, link: &RigLink) {
    let started = Instant::now();
    let mut start_until = None;
    while !stop.load(Ordering::Relaxed) {
        let t = started.elapsed().as_secs_f64();
        let lifecycle = link.snapshot().report.lifecycle;
        if matches!(lifecycle, Lifecycle::Fault(_)) && start_until.is_none() {
            start_until = Some(t + 0.3);
        }
        let pressing = start_until.is_some_and(|until| t < until);
        if start_until.is_some_and(|until| t > until + 0.5) {
            start_until = None;
        }
        for (message, spec) in
            map.messages.iter().enumerate().filter(|(_, m)| m.direction == Direction::FromRig)
        {
            let mut frame = map.encode_message(message, |channel| match channel {
                Channel::Discrete(_) if toggled(map, channel) => f64::from((t / 3.0) as u32 % 2),
                _ if pressing && map.role_of(channel).spec().name == "console.start" => 1.0,
                _ if map.role_of(channel).spec().name == "instructor.altitude" => 3000.0,
                _ => map.resting_value(channel),
            });
            swept(map, message, &mut frame, t);
            let _ = ports[spec.bus].try_send(&frame);
        }
        for port in &mut ports {
            while let Ok(Some(_)) = port.try_recv() {}
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn toggled(map: &ChannelMap, channel: Channel) -> bool {
    let name = map.role_of(channel).spec().name;
    ["ballast.", "trim.", "instructor.fail"].iter().any(|prefix| name.starts_with(prefix))
}

/// Writes each analog signal's raw bits as a sine over its whole range.
fn swept(map: &ChannelMap, message: usize, frame: &mut Frame, t: f64) {
    let range = map.messages[message].signals.clone();
    for (offset, signal) in map.signals[range.clone()].iter().enumerate() {
        if !matches!(signal.channel, Some(Channel::Analog(_))) {
            continue;
        }
        let layout = &signal.codec.layout;
        let top = if layout.length() >= 64 { u64::MAX } else { (1u64 << layout.length()) - 1 };
        let phase = (t / (7.0 + offset as f64)).sin() * 0.5 + 0.5;
        layout.insert(frame.padded_mut(), (phase * top as f64) as u64);
    }
}

/// The process's resident memory, KiB (`VmRSS` in /proc/self/status).
fn resident_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}
