//! The CANopen master's cost and timing, in one run on the in-process virtual bus:
//! - the cycle's cost (time in `Bridge::step`) of the UTNRS cab on CANopen, master of an I/O
//!   module and six armed drives in CSP (simulated, answered between steps, their time not
//!   counted), against the same cab on raw frames (utnrs-cab.toml), alternating blocks;
//! - the SYNC period's jitter as a node sees it (a probe thread spinning on the motion bus,
//!   timestamping each SYNC) against the cycle's own wake-up lateness, measured in the same
//!   session: the rig started through the plan at 100 Hz, its nodes answering each SYNC.
//!
//! Run: `cargo bench --bench canopen`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hilbridge::cycle::Bridge;
use hilbridge::frame::Frame;
use hilbridge::profile::Direction;
use hilbridge::rig::{Plan, PlanRequest};
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::{VirtualBus, VirtualPort};

/// The nodes the integration tests test the master against; the bench uses only their polling.
#[path = "../vcan-tests/support/canopen_nodes.rs"]
#[allow(dead_code)]
mod canopen_nodes;

use canopen_nodes::SimNode;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn repo(path: &str) -> PathBuf {
    PathBuf::from(ROOT).join(path)
}

fn plan(profile: &str) -> Plan {
    let request = PlanRequest {
        arm_on_start: true,
        ..PlanRequest::new(repo(profile), repo("hw-profiles/vehicles/utnrs.toml"))
    };
    Plan::resolve(&request).unwrap()
}

/// A bridge on virtual buses and what the rig side sends it each cycle: the from_rig frames the
/// fake DAQ sends (all of the raw cab's; the instructor's alone on CANopen), and the nodes.
struct Bench {
    bridge: Bridge<VirtualPort>,
    daq: Vec<(usize, Frame)>,
    rig_ports: Vec<VirtualPort>,
    nodes: Vec<SimNode>,
}

impl Bench {
    fn new(profile: &str, canopen: bool) -> Bench {
        let plan = plan(profile);
        let map = plan.map.clone();
        let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(4096)).collect();
        let bridge = plan.bridge(buses.iter().map(VirtualBus::attach).collect());
        let node_messages = |name: &str| name.starts_with("io_") || name.starts_with("drive_");
        let altitude = |c| {
            if map.role_of(c).spec().name == "instructor.altitude" { 3000.0 } else { map.resting_value(c) }
        };
        let daq = (0..map.messages.len())
            .filter(|&m| {
                map.messages[m].direction == Direction::FromRig && !node_messages(&map.messages[m].name)
            })
            .map(|m| (map.messages[m].bus, map.encode_message(m, altitude)))
            .collect();
        let mut nodes = Vec::new();
        if canopen {
            nodes = canopen_nodes::nodes_of(&map, &[], |bus| buses[bus].attach());
            nodes[0].set(0x6401, 1, 32767);
        }
        let rig_ports = buses.iter().map(VirtualBus::attach).collect();
        Bench { bridge, daq, rig_ports, nodes }
    }

    /// One cycle; the time in `step`.
    fn cycle(&mut self) -> Duration {
        for node in &mut self.nodes {
            node.poll();
            node.received.clear();
        }
        for (bus, frame) in &self.daq {
            self.rig_ports[*bus].try_send(frame).unwrap();
        }
        for port in &mut self.rig_ports {
            while let Ok(Some(received)) = port.try_recv() {
                std::hint::black_box(received);
            }
        }
        let start = Instant::now();
        std::hint::black_box(self.bridge.step(false));
        start.elapsed()
    }
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// Nanoseconds per step of each bench, median of blocks of 1,000 cycles taken in turn.
fn cycle_cost() {
    let mut raw = Bench::new("hw-profiles/utnrs-cab.toml", false);
    let mut canopen = Bench::new("hw-profiles/utnrs-canopen.toml", true);
    for _ in 0..600 {
        raw.cycle();
        canopen.cycle();
    }
    assert!(canopen.nodes[1..].iter().all(|n| n.statusword() & 0x6F == 0x27), "every drive enabled");
    let block = |bench: &mut Bench| {
        let total: Duration = (0..1000).map(|_| bench.cycle()).sum();
        total.as_nanos() as f64 / 1000.0
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..21 {
        a.push(block(&mut raw));
        b.push(block(&mut canopen));
    }
    let (a, b) = (median(a), median(b));
    println!(
        "cycle cost, median of 21 blocks of 1,000 steps: raw-frame cab {a:.0} ns, CANopen cab (7 nodes) {b:.0} ns, ratio {:.2}",
        b / a
    );
}

/// The SYNC period as the nodes see it, against the cycle's wake-up lateness, one session.
fn sync_jitter(seconds: f64) {
    let plan = plan("hw-profiles/utnrs-canopen.toml");
    let map = plan.map.clone();
    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(65_536)).collect();
    let bus = |name: &str| map.buses.iter().position(|b| b.name == name).unwrap();
    let mut probe = buses[bus("motion")].attach();
    let mut nodes = canopen_nodes::nodes_of(&map, &[], |bus| buses[bus].attach());
    let instructor: Vec<Frame> = ["instructor_analog", "instructor_switches"]
        .iter()
        .map(|name| map.messages.iter().position(|m| m.name == *name).unwrap())
        .map(|m| {
            map.encode_message(m, |c| {
                if map.role_of(c).spec().name == "instructor.altitude" {
                    3000.0
                } else {
                    map.resting_value(c)
                }
            })
        })
        .collect();
    let mut station = buses[bus("cab")].attach();
    let interfaces = map.buses.iter().map(|b| b.name.clone()).collect();
    let rig = plan.start(buses.iter().map(VirtualBus::attach).collect(), interfaces, None).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let probe_done = done.clone();
    let listener = std::thread::spawn(move || {
        let mut arrivals = Vec::with_capacity(200_000);
        while !probe_done.load(Ordering::Relaxed) {
            match probe.try_recv() {
                Ok(Some(received)) if received.frame.id().raw() == 0x080 => {
                    arrivals.push(Instant::now());
                    for frame in &instructor {
                        station.try_send(frame).unwrap();
                    }
                    for node in &mut nodes {
                        node.poll();
                        node.received.clear();
                    }
                }
                _ => std::hint::spin_loop(),
            }
        }
        arrivals
    });
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let lateness = &rig.stats().lateness;
    let wake = [0.5, 0.99, 0.999].map(|q| lateness.quantile(q).as_micros());
    let wake_max = lateness.max().as_micros();
    let armed = rig.snapshot().report.lifecycle;
    done.store(true, Ordering::Relaxed);
    let arrivals = listener.join().unwrap();
    rig.stop().unwrap();
    let period = Duration::from_millis(10);
    let mut deviation: Vec<f64> = arrivals
        .windows(2)
        .map(|w| (w[1] - w[0]).as_secs_f64() - period.as_secs_f64())
        .map(|d| d.abs() * 1e6)
        .collect();
    deviation.sort_by(f64::total_cmp);
    let q = |f: f64| deviation[((deviation.len() - 1) as f64 * f) as usize];
    println!(
        "SYNC period jitter at 100 Hz over {} periods ({armed:?}): |period − 10 ms| p50 {:.0} µs, p99 {:.0} µs, p99.9 {:.0} µs, max {:.0} µs",
        deviation.len(),
        q(0.5),
        q(0.99),
        q(0.999),
        deviation.last().unwrap()
    );
    println!(
        "cycle wake-up lateness, same session: p50 {} µs, p99 {} µs, p99.9 {} µs, max {wake_max} µs",
        wake[0], wake[1], wake[2]
    );
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    for run in 1..=3 {
        println!("run {run}");
        cycle_cost();
        sync_jitter(10.0);
    }
}
