//! The hot paths allocate nothing once running: a counting global allocator (this test binary's
//! own) watches the simulation step under both integrators, the instruments and cues, the codec
//! decoding a frame, the whole bridge cycle (read → update → write) once started, with and
//! without the frame tap and the cycle recorder, with instructor commands (turbulence included)
//! and the rig's snapshot, with a station's reader taking that snapshot as fast as it can,
//! the SUB 300 and BlueROV2 models' steps and the bridge flying each from the SUB 300 console,
//! the NPS AUV II's step (standard equations) and the bridge flying it from the UTNRS cab, the
//! bridge as CANopen master of an I/O module and six armed drives (SYNC, PDOs, heartbeats, the
//! CiA 402 state machine), the virtual bus passing frames, and `hilbridge emulate`'s devices
//! (the DAQ, the panel, the motion base, the CANopen nodes) opposite a bridge.

use std::path::PathBuf;

use hilbridge::codec::decode_message;
use hilbridge::cycle::Command;
use hilbridge::frame::{CanId, Frame};
use hilbridge::profile::ChannelMap;
use hilbridge::sim::{Controls, Integrator, Submersible};
use hilbridge::transport::CanTransport;
use hilbridge::transport::virtual_bus::VirtualBus;

/// The nodes `canopen.rs` tests the master against; this test uses only their polling.
#[path = "support/canopen_nodes.rs"]
#[allow(dead_code)]
mod canopen_nodes;
#[path = "support/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::{Counting, allocations_during};

#[global_allocator]
static GLOBAL: Counting = Counting;

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// The SUB 300 console's settings while it flies: on, run, both holds, ahead, turn to 090.
const SUB300_FLYING: &[(&str, f64)] = &[
    ("mode.on", 1.0),
    ("mode.run", 1.0),
    ("heading.auto", 1.0),
    ("depth.auto", 1.0),
    ("joystick.x", 0.5),
    ("heading.setpoint", 90.0),
];

/// The UTNRS cab's settings while it flies: armed, full ahead, rudder and stern angle over.
const CAB_FLYING: &[(&str, f64)] =
    &[("console.arm", 1.0), ("throttle.main", 1.0), ("helm.rudder", 10.0), ("helm.stern_angle", -2.0)];

/// The bridge over `console` flying `vehicle` (through the rig's plan, as `run` builds it) with
/// the console's roles at `settings`: allocations in 2,000 cycles once armed and running.
fn console_bridge_allocations(console: &str, vehicle: &str, settings: &[(&str, f64)]) -> u64 {
    let request = hilbridge::rig::PlanRequest {
        arm_on_start: true,
        ..hilbridge::rig::PlanRequest::new(
            repo(console),
            repo(&format!("hw-profiles/vehicles/{vehicle}.toml")),
        )
    };
    let plan = hilbridge::rig::Plan::resolve(&request).unwrap();
    let map = plan.map.clone();
    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(256)).collect();
    let mut bridge = plan.bridge(buses.iter().map(VirtualBus::attach).collect());
    let mut consoles: Vec<_> = buses.iter().map(VirtualBus::attach).collect();
    let on = |channel| {
        let role = map.role_of(channel).spec().name;
        settings
            .iter()
            .find(|(name, _)| *name == role)
            .map_or_else(|| map.resting_value(channel), |(_, v)| *v)
    };
    let frames: Vec<(usize, Frame)> = (0..map.messages.len())
        .filter(|&m| map.messages[m].direction == hilbridge::profile::Direction::FromRig)
        .map(|m| (map.messages[m].bus, map.encode_message(m, on)))
        .collect();
    let mut cycle = || {
        for (bus, frame) in &frames {
            consoles[*bus].try_send(frame).unwrap();
        }
        for console in &mut consoles {
            while let Ok(Some(received)) = console.try_recv() {
                std::hint::black_box(received);
            }
        }
        std::hint::black_box(bridge.step(false));
    };
    for _ in 0..300 {
        cycle();
    }
    let count = allocations_during(|| {
        for _ in 0..2000 {
            cycle();
        }
    });
    assert_eq!(bridge.lifecycle(), hilbridge::cycle::Lifecycle::Armed, "{vehicle}: armed and flying");
    count
}

/// The UTNRS cab on CANopen (through the plan, which attaches the master), its I/O module and
/// six drives simulated: allocations in the bridge's 2,000 steps once armed with every drive
/// enabled and the legs moving (the nodes' own work is not counted).
fn canopen_bridge_allocations() -> u64 {
    let request = hilbridge::rig::PlanRequest {
        arm_on_start: true,
        ..hilbridge::rig::PlanRequest::new(
            repo("hw-profiles/utnrs-canopen.toml"),
            repo("hw-profiles/vehicles/utnrs.toml"),
        )
    };
    let plan = hilbridge::rig::Plan::resolve(&request).unwrap();
    let map = plan.map.clone();
    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(1024)).collect();
    let mut bridge = plan.bridge(buses.iter().map(VirtualBus::attach).collect());
    let bus = |name: &str| map.buses.iter().position(|b| b.name == name).unwrap();
    let mut nodes = canopen_nodes::nodes_of(&map, &[], |bus| buses[bus].attach());
    nodes[0].set(0x6401, 1, 32767);
    let instructor: Vec<(usize, Frame)> = ["instructor_analog", "instructor_switches"]
        .iter()
        .map(|name| map.messages.iter().position(|m| m.name == *name).unwrap())
        .map(|m| {
            let altitude = |c| {
                if map.role_of(c).spec().name == "instructor.altitude" {
                    3000.0
                } else {
                    map.resting_value(c)
                }
            };
            (map.messages[m].bus, map.encode_message(m, altitude))
        })
        .collect();
    let mut station = buses[bus("cab")].attach();
    let mut panel: Vec<_> = buses.iter().map(VirtualBus::attach).collect();
    let mut steps = 0;
    let mut cycle = |bridge: &mut hilbridge::cycle::Bridge<_>, counted: bool| {
        for node in &mut nodes {
            node.poll();
            node.received.clear();
        }
        for (_, frame) in &instructor {
            station.try_send(frame).unwrap();
        }
        for port in &mut panel {
            while let Ok(Some(received)) = port.try_recv() {
                std::hint::black_box(received);
            }
        }
        if counted {
            steps += allocations_during(|| {
                std::hint::black_box(bridge.step(false));
            });
        } else {
            bridge.step(false);
        }
    };
    for _ in 0..400 {
        cycle(&mut bridge, false);
    }
    assert_eq!(bridge.lifecycle(), hilbridge::cycle::Lifecycle::Armed, "armed on CANopen");
    for _ in 0..2000 {
        cycle(&mut bridge, true);
    }
    assert_eq!(bridge.lifecycle(), hilbridge::cycle::Lifecycle::Armed, "still armed");
    assert!(nodes[1..].iter().all(|n| n.statusword() & 0x6F == 0x27), "every drive enabled");
    steps
}

#[test]
fn hot_paths_allocate_nothing() {
    let seen = allocations_during(|| drop(std::hint::black_box(vec![1u8; 16])));
    assert_eq!(seen, 1, "the counter must see an allocation made on this thread");
    let params = hilbridge::vehicle::load(&repo("hw-profiles/vehicles/utnrs.toml")).unwrap();
    let busy = Controls {
        throttle_main: 0.8,
        rudder_deg: 20.0,
        trim_pitch: 1,
        main_ballast_flood: true,
        current_speed_kn: 1.0,
        ..Controls::default()
    };
    let turn = Controls { rudder_deg: -20.0, ..busy };
    for integrator in [Integrator::Rk4, Integrator::AdamsBashforth2] {
        let mut sub = Submersible::new(params.clone(), integrator).unwrap();
        sub.step(&busy, 0.01);
        let count = allocations_during(|| {
            for i in 0..10_000 {
                sub.step(if i % 500 < 250 { &busy } else { &turn }, 0.01);
                std::hint::black_box(sub.instruments());
                std::hint::black_box(sub.cues());
            }
            sub.step(&Controls { zero_mode: true, ..busy }, 0.01);
            sub.step(&Controls { freeze: true, ..busy }, 0.01);
        });
        assert_eq!(count, 0, "{integrator:?}: {count} allocations in 10,000 steps");
    }

    let map = ChannelMap::load(&repo("hw-profiles/utnrs-cab.toml")).unwrap();
    let frame = Frame::classic(CanId::Standard(0x110), &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
    let mut values = [0.0f64; 512];
    let count = allocations_during(|| {
        for _ in 0..1000 {
            let message = map.message_on(0, frame.id()).unwrap();
            decode_message(map.codecs_of(message), frame.padded(), &mut values);
            std::hint::black_box(&values);
        }
    });
    assert_eq!(count, 0, "codec: {count} allocations");

    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(256)).collect();
    let ports = buses.iter().map(VirtualBus::attach).collect();
    let sub = Submersible::new(params.clone(), Integrator::Rk4).unwrap();
    let config = hilbridge::cycle::BridgeConfig { arm_on_start: true, ..Default::default() };
    let mut bridge = hilbridge::cycle::Bridge::new(map.clone(), sub, ports, config);
    let mut daq = buses[0].attach();
    let daq_frames: Vec<Frame> = (0..map.messages.len())
        .filter(|&m| map.messages[m].direction == hilbridge::profile::Direction::FromRig)
        .map(|m| map.encode_message(m, |c| map.resting_value(c)))
        .collect();
    let cycle = |bridge: &mut hilbridge::cycle::Bridge<_>,
                 daq: &mut hilbridge::transport::virtual_bus::VirtualPort| {
        for frame in &daq_frames {
            daq.try_send(frame).unwrap();
        }
        std::hint::black_box(bridge.step(false));
    };
    for _ in 0..500 {
        cycle(&mut bridge, &mut daq);
    }
    assert_eq!(bridge.lifecycle(), hilbridge::cycle::Lifecycle::Armed);
    let count = allocations_during(|| {
        for _ in 0..2000 {
            cycle(&mut bridge, &mut daq);
        }
    });
    assert_eq!(count, 0, "bridge cycle: {count} allocations in 2,000 cycles");

    let layout = hilbridge::record::CycleLayout::new(&map);
    let (tap, taps) = std::sync::mpsc::sync_channel(4096);
    bridge.set_tap(tap);
    let (recorder, sink) = hilbridge::record::cycle_pool(layout.width(), 16);
    bridge.set_cycle_recorder(recorder);
    let count = allocations_during(|| {
        for _ in 0..2000 {
            cycle(&mut bridge, &mut daq);
            for record in taps.try_iter() {
                std::hint::black_box(record);
            }
            while let Ok(row) = sink.rows.try_recv() {
                sink.free.send(row).unwrap();
            }
        }
    });
    assert_eq!(count, 0, "bridge cycle while recording: {count} allocations in 2,000 cycles");

    let (commands, command_box) = hilbridge::cycle::commands::command_box(bridge.vehicle().failures());
    bridge.set_command_box(command_box);
    let mut snapshot = hilbridge::rig::Snapshot::of(&bridge);
    let instructor = [
        Command::SetCurrent { speed_m_s: 0.5, towards_deg: 45.0 },
        Command::SetFailure { index: 0 },
        Command::SetTurbulence { intensity_m_s: 0.2, time_scale_s: 10.0, seed: 5 },
        Command::Freeze,
        Command::ConsoleMode,
        Command::ClearFailure { index: 0 },
        Command::ClearTurbulence,
        Command::ClearCurrent,
        Command::SetNearestContact(hilbridge::dis::contacts::Nearest {
            contacts: 2,
            range_m: 1500.0,
            bearing_deg: 45.0,
            relative_bearing_deg: -30.0,
            depth_m: 20.0,
        }),
        Command::ClearContacts,
    ];
    let count = allocations_during(|| {
        for i in 0..2000 {
            commands.send(instructor[i % instructor.len()]).unwrap();
            cycle(&mut bridge, &mut daq);
            snapshot.fill(&bridge.step(false), &bridge);
        }
    });
    assert_eq!(count, 0, "bridge cycle with commands and snapshots: {count} allocations in 2,000 cycles");
    assert_eq!(bridge.counters().commands, 2000, "the DIS gateway's nearest contact among them");

    // With a station attached: its thread takes the published snapshot as fast as it can (lock
    // and clone, what the station's HTTP and WebSocket handlers do) while the cycle publishes
    // with try_lock, as the rig's cycle thread does: a busy reader makes the cycle skip a
    // publication, never wait or allocate.
    commands.send(Command::SetTurbulence { intensity_m_s: 0.3, time_scale_s: 5.0, seed: 9 }).unwrap();
    let published = std::sync::Arc::new(std::sync::Mutex::new(snapshot.clone()));
    let reading = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let station = {
        let (published, reading) = (published.clone(), reading.clone());
        std::thread::spawn(move || {
            let mut taken = 0u64;
            while reading.load(std::sync::atomic::Ordering::Relaxed) {
                std::hint::black_box(published.lock().unwrap().clone());
                taken += 1;
            }
            taken
        })
    };
    let mut skipped = 0u64;
    let count = allocations_during(|| {
        for _ in 0..5000 {
            cycle(&mut bridge, &mut daq);
            let report = bridge.step(false);
            match published.try_lock() {
                Ok(mut slot) => slot.fill(&report, &bridge),
                Err(_) => skipped += 1,
            }
        }
    });
    reading.store(false, std::sync::atomic::Ordering::Relaxed);
    let taken = station.join().unwrap();
    assert_eq!(
        count, 0,
        "bridge cycle with a station reading its snapshot: {count} allocations in 5,000 cycles"
    );
    assert!(
        taken > 100,
        "the station's reader ran alongside: {taken} snapshots taken, {skipped} publications skipped"
    );

    let mut rov = hilbridge::rov::vehicle::Rov::new(hilbridge::vehicle::sub300()).unwrap();
    let flying = hilbridge::rov::vehicle::RovControls {
        sticks: hilbridge::rov::allocation::Sticks { x: 0.7, y: -0.3, twist: 0.2, ..Default::default() },
        heading_auto: true,
        heading_selector_deg: 90.0,
        depth_auto: true,
        mode: hilbridge::rov::vehicle::RovMode::Run,
        current_ned: None,
        failed_thrusters: 0,
    };
    rov.step(&flying, 0.05);
    let count = allocations_during(|| {
        for _ in 0..2000 {
            rov.step(&flying, 0.05);
        }
    });
    assert_eq!(count, 0, "SUB 300 step: {count} allocations in 2,000 steps");

    let bluerov2 =
        hilbridge::vehicle::registry::load(&repo("hw-profiles/vehicles/bluerov2.toml"), Integrator::Rk4)
            .unwrap()
            .as_any()
            .downcast_ref::<hilbridge::bluerov2::BlueRov2>()
            .cloned()
            .unwrap();
    let mut bluerov2 = bluerov2;
    bluerov2.step(&flying, 0.02);
    let count = allocations_during(|| {
        for _ in 0..2000 {
            bluerov2.step(&flying, 0.02);
            std::hint::black_box(bluerov2.cues());
        }
    });
    assert_eq!(count, 0, "BlueROV2 step: {count} allocations in 2,000 steps");

    for vehicle in ["sub300", "bluerov2"] {
        let count = console_bridge_allocations("hw-profiles/sub300-console.toml", vehicle, SUB300_FLYING);
        assert_eq!(count, 0, "bridge cycle with the {vehicle} on the SUB 300 console: {count} allocations");
    }

    let mut npsauv =
        hilbridge::vehicle::registry::load(&repo("hw-profiles/vehicles/npsauv.toml"), Integrator::Rk4)
            .unwrap();
    let mut helm = hilbridge::dynamics::ControlImage::default();
    for (role, value) in CAB_FLYING {
        helm.set(hilbridge::roles::find(role).unwrap(), *value, true);
    }
    let mut readings = [0.0; hilbridge::roles::COUNT];
    npsauv.step(&helm, 0.01);
    let count = allocations_during(|| {
        for _ in 0..2000 {
            npsauv.step(&helm, 0.01);
            npsauv.read(&mut readings);
            std::hint::black_box(npsauv.cues());
        }
    });
    assert_eq!(count, 0, "NPS AUV II step: {count} allocations in 2,000 steps");
    let count = console_bridge_allocations("hw-profiles/utnrs-cab.toml", "npsauv", CAB_FLYING);
    assert_eq!(count, 0, "bridge cycle with the NPS AUV II on the UTNRS cab: {count} allocations");

    let count = canopen_bridge_allocations();
    assert_eq!(
        count, 0,
        "bridge cycle as CANopen master of an I/O module and six drives: {count} allocations"
    );

    let bus = VirtualBus::new(64);
    let (mut a, mut b) = (bus.attach(), bus.attach());
    let count = allocations_during(|| {
        for _ in 0..1000 {
            a.try_send(&frame).unwrap();
            std::hint::black_box(b.try_recv().unwrap());
        }
    });
    assert_eq!(count, 0, "virtual bus: {count} allocations");
}

/// `hilbridge emulate`'s devices of `profile` (every one: the DAQ, the panel, the motion base,
/// the CANopen nodes) opposite the bridge on the virtual bus, the console arming at 2 s (once
/// START has configured the nodes) and going full ahead at 2.5 s, ticked every millisecond: allocations in the emulation's hearing and
/// ticking over 10 s once the rig is armed (the bridge's own work is not counted here).
fn emulation_allocations(profile: &str) -> u64 {
    use hilbridge::emulate::{Devices, Emulation, EmulationOptions, script};
    let request = hilbridge::rig::PlanRequest::new(repo(profile), repo("hw-profiles/vehicles/utnrs.toml"));
    let plan = hilbridge::rig::Plan::resolve(&request).unwrap();
    let map = plan.map.clone();
    let buses: Vec<VirtualBus> = map.buses.iter().map(|_| VirtualBus::new(4096)).collect();
    let mut bridge = plan.bridge(buses.iter().map(VirtualBus::attach).collect());
    let script = "2.0 console.arm=1\n2.5 throttle.main=1 helm.rudder=10\n";
    let steps = script::parse("script", script, &map).unwrap();
    let mut emulation = Emulation::new(&map, Devices::ALL, steps, EmulationOptions::default());
    let mut ports: Vec<_> = buses.iter().map(VirtualBus::attach).collect();
    let mut outbox: Vec<(usize, Frame)> = Vec::with_capacity(4096);
    let mut millisecond = |emulation: &mut Emulation, outbox: &mut Vec<(usize, Frame)>, counted: bool| {
        let mut count = 0;
        for (bus, port) in ports.iter_mut().enumerate() {
            while let Some(received) = port.try_recv().unwrap() {
                count += allocations_during(|| {
                    emulation.hear(bus, &received.frame, &mut |b, f| outbox.push((b, *f)))
                });
            }
        }
        count += allocations_during(|| emulation.tick(1, &mut |b, f| outbox.push((b, *f))));
        for (bus, frame) in outbox.drain(..) {
            ports[bus].try_send(&frame).unwrap();
        }
        if counted { count } else { 0 }
    };
    let mut run =
        |ms: u64, counted: bool, bridge: &mut hilbridge::cycle::Bridge<_>, emulation: &mut Emulation| {
            let mut count = 0;
            for ms in 0..ms {
                count += millisecond(emulation, &mut outbox, counted);
                if ms % 10 == 9 {
                    std::hint::black_box(bridge.step(false));
                }
            }
            count
        };
    run(4000, false, &mut bridge, &mut emulation);
    assert_eq!(
        bridge.lifecycle(),
        hilbridge::cycle::Lifecycle::Armed,
        "{profile}: armed by the emulated console"
    );
    let count = run(10_000, true, &mut bridge, &mut emulation);
    assert_eq!(bridge.lifecycle(), hilbridge::cycle::Lifecycle::Armed, "{profile}: still armed");
    count
}

#[test]
fn the_emulated_devices_allocate_nothing_per_period() {
    for profile in
        ["hw-profiles/utnrs-canopen.toml", "hw-profiles/utnrs-motion-base.toml", "hw-profiles/utnrs-cab.toml"]
    {
        let count = emulation_allocations(profile);
        assert_eq!(count, 0, "{profile}: {count} allocations in 10,000 periods of the emulation");
    }
}
