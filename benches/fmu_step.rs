//! Cost of one step of a vehicle exported as an FMU against the same vehicle's native step, in
//! one run: the UTNRS (RK4) and the NPS AUV II, each stepped natively through `VehicleModel::step`
//! and through the FMU's instance as an importer drives it each communication step (set the
//! inputs, `fmi3DoStep`, get every output), with the allocations per step counted by this
//! binary's own counting allocator. The C functions of `fmu/` add a pointer check and a
//! `catch_unwind` to this (no allocation).
//! Run: `cargo bench --bench fmu_step`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hilbridge::dynamics::{ControlImage, Integrator, VehicleModel};
use hilbridge::fmu::{Causality, Instance, ValueType};
use hilbridge::roles::id;

#[path = "../vcan-tests/support/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::{Counting, allocations_during};

#[global_allocator]
static GLOBAL: Counting = Counting;

const STEP_S: f64 = 0.02;

fn build(profile: &'static str) -> impl FnMut() -> Result<Box<dyn VehicleModel>, String> + Send {
    move || {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(profile);
        hilbridge::vehicle::registry::load(&path, Integrator::Rk4).map_err(|e| e.to_string())
    }
}

/// An importer's one communication step: inputs set, one step, every Float64 output read.
struct Importer {
    instance: Instance,
    inputs: [u32; 2],
    outputs: Vec<u32>,
    values: Vec<f64>,
    time_s: f64,
}

impl Importer {
    fn new(profile: &'static str) -> Importer {
        let mut instance = Instance::new(Box::new(build(profile))).unwrap();
        instance.enter_initialization(0.0).unwrap();
        instance.exit_initialization().unwrap();
        let reference = |name: &str| instance.interface().named(name).unwrap().value_reference;
        let inputs = [reference("throttle.main"), reference("helm.rudder")];
        let outputs: Vec<u32> = instance
            .interface()
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output && v.value_type == ValueType::Float64)
            .map(|v| v.value_reference)
            .collect();
        let values = vec![0.0; outputs.len()];
        Importer { instance, inputs, outputs, values, time_s: 0.0 }
    }

    fn step(&mut self) {
        self.instance.set_float64(&self.inputs, black_box(&[0.8, 20.0])).unwrap();
        self.instance.do_step(self.time_s, STEP_S).unwrap();
        self.time_s += STEP_S;
        self.instance.get_float64(&self.outputs, &mut self.values).unwrap();
    }
}

fn steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("fmu_step");
    for (name, profile) in
        [("utnrs", "hw-profiles/vehicles/utnrs.toml"), ("npsauv", "hw-profiles/vehicles/npsauv.toml")]
    {
        let mut native = build(profile)().unwrap();
        let mut image = ControlImage::default();
        image.set(id("throttle.main"), 0.8, true);
        image.set(id("helm.rudder"), 20.0, true);
        let mut out = vec![0.0; native.quantities().len()];
        group.bench_function(format!("{name}/native"), |b| {
            b.iter(|| {
                native.step(black_box(&image), STEP_S);
                native.read(&mut out);
            })
        });
        let mut importer = Importer::new(profile);
        group.bench_function(format!("{name}/fmu"), |b| b.iter(|| importer.step()));
        let count = allocations_during(|| (0..100_000).for_each(|_| importer.step()));
        eprintln!(
            "{name} through the FMU: {} allocations per step over 100,000 steps",
            count as f64 / 100_000.0
        );
    }
    group.finish();
}

criterion_group!(benches, steps);
criterion_main!(benches);
