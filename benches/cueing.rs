//! Cost of the motion chain per cycle: washout, then the safety envelope with its Stewart
//! inverse-kinematics reachability check and limited axis motion; the washout alone is the
//! baseline measured in the same run. Run: `cargo bench --bench cueing`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hilbridge::cueing::{AxisLimits, Envelope, Platform, Washout, WashoutParams};
use hilbridge::sim::Cues;

fn chain(c: &mut Criterion) {
    let linear = |range: f64| AxisLimits {
        low: -range,
        high: range,
        neutral: 0.0,
        velocity: 0.5,
        acceleration: 4.0,
        jerk: 80.0,
    };
    let angular = AxisLimits {
        low: -20.0,
        high: 20.0,
        neutral: 0.0,
        velocity: 30.0,
        acceleration: 200.0,
        jerk: 4000.0,
    };
    let limits = [linear(0.24), linear(0.24), linear(0.17), angular, angular, angular];
    let platform = Platform::symmetric(1.5, 1.0, 20.0, 1.6, (1.0, 2.9), 70.0);
    let mut washout = Washout::new(WashoutParams::default(), 0.01);
    let mut envelope = Envelope::new(limits, Some(platform), 0.01);
    let mut k = 0u64;
    let mut cues = move || {
        k += 1;
        let t = k as f64 * 0.01;
        Cues {
            specific_force: [0.5 * t.sin(), 0.3 * (0.7 * t).cos(), -9.80665 + 0.2 * (1.3 * t).sin()],
            angular_velocity: [0.05 * t.sin(), 0.04 * t.cos(), 0.1 * (0.3 * t).sin()],
            euler: [0.02, -0.03, 0.5],
        }
    };
    let mut group = c.benchmark_group("motion_chain");
    group.bench_function("washout_only", |b| b.iter(|| black_box(washout.step(&cues(), 0.01, false))));
    group.bench_function("washout_envelope_stewart", |b| {
        b.iter(|| {
            let pose = washout.step(&cues(), 0.01, false);
            black_box(envelope.step(&pose, 0.01, false))
        })
    });
    group.finish();
}

criterion_group!(benches, chain);
criterion_main!(benches);
