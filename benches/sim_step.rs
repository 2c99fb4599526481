//! Cost of one simulation step of the UTNRS submersible: RK4 (four derivative evaluations) and
//! AB2 (one), in a steady submerged turn with the trim pump and flooding running; and of the
//! SUB 300 (RK4, allocation, five four-quadrant thrusters with their power limit, heading and
//! depth holds) and the BlueROV2 (RK4, eight T200 thrusters through its 6 × 8 pseudo-inverse, the
//! attitude, heading and depth holds) flying ahead and sideways under automatic heading; and of
//! the NPS AUV II of the standard equations (RK4, 86 coefficient terms, the 11-station cross-flow
//! integral, the propeller) turning at 1500 rpm; with the allocations per step counted by this
//! binary's own counting allocator.
//! Run: `cargo bench --bench sim_step`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hilbridge::rov::allocation::Sticks;
use hilbridge::rov::vehicle::{RovControls, RovMode};
use hilbridge::sim::{Controls, Integrator, Submersible};

#[path = "../vcan-tests/support/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::{Counting, allocations_during};

#[global_allocator]
static GLOBAL: Counting = Counting;

fn vehicle() -> Submersible {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/hw-profiles/vehicles/utnrs.toml");
    let params = hilbridge::vehicle::load(std::path::Path::new(path)).unwrap();
    Submersible::new(params, Integrator::Rk4).unwrap()
}

fn steps(c: &mut Criterion) {
    let controls = Controls {
        throttle_main: 0.8,
        rudder_deg: 20.0,
        trim_pitch: 1,
        main_ballast_flood: true,
        ..Controls::default()
    };
    let mut group = c.benchmark_group("sim_step");
    for (name, integrator) in [("rk4", Integrator::Rk4), ("ab2", Integrator::AdamsBashforth2)] {
        let params = vehicle().params().clone();
        let mut sub = Submersible::new(params, integrator).unwrap();
        group.bench_function(name, |b| b.iter(|| sub.step(black_box(&controls), 0.01)));
        let count = allocations_during(|| {
            for _ in 0..100_000 {
                sub.step(&controls, 0.01);
            }
        });
        let per_step = count as f64 / 100_000.0;
        eprintln!("{name}: {per_step} allocations per step over 100,000 steps");
    }
    let mut rov = hilbridge::rov::vehicle::Rov::new(hilbridge::vehicle::sub300()).unwrap();
    let flying = RovControls {
        sticks: Sticks { x: 0.9, y: 0.5, ..Sticks::default() },
        heading_auto: true,
        heading_selector_deg: 135.0,
        depth_auto: true,
        mode: RovMode::Run,
        current_ned: None,
        failed_thrusters: 0,
    };
    group.bench_function("sub300", |b| b.iter(|| rov.step(black_box(&flying), 0.02)));
    let count = allocations_during(|| {
        for _ in 0..100_000 {
            rov.step(&flying, 0.02);
        }
    });
    eprintln!("sub300: {} allocations per step over 100,000 steps", count as f64 / 100_000.0);
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/hw-profiles/vehicles/bluerov2.toml");
    let loaded = hilbridge::vehicle::registry::load(std::path::Path::new(path), Integrator::Rk4).unwrap();
    let mut bluerov2 = loaded.downcast::<hilbridge::bluerov2::BlueRov2>().unwrap().clone();
    group.bench_function("bluerov2", |b| b.iter(|| bluerov2.step(black_box(&flying), 0.02)));
    let count = allocations_during(|| {
        for _ in 0..100_000 {
            bluerov2.step(&flying, 0.02);
        }
    });
    eprintln!("bluerov2: {} allocations per step over 100,000 steps", count as f64 / 100_000.0);
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/hw-profiles/vehicles/npsauv.toml");
    let loaded = hilbridge::vehicle::registry::load(std::path::Path::new(path), Integrator::Rk4).unwrap();
    let mut npsauv = loaded.downcast::<hilbridge::standard::StandardVehicle>().unwrap().clone();
    let turning = hilbridge::standard::Commands {
        deflections_rad: [0.2, 0.05, -0.02, -0.02],
        rpm: 1500.0,
        ..Default::default()
    };
    let normal = hilbridge::dynamics::Mode::Normal;
    group.bench_function("npsauv", |b| b.iter(|| npsauv.step(black_box(&turning), None, normal, 0.01)));
    let count = allocations_during(|| {
        for _ in 0..100_000 {
            npsauv.step(&turning, None, normal, 0.01);
        }
    });
    eprintln!("npsauv: {} allocations per step over 100,000 steps", count as f64 / 100_000.0);
    group.finish();
}

criterion_group!(benches, steps);
criterion_main!(benches);
