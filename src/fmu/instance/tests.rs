//! The instance against the vehicle stepped natively, and every refusal.

use super::*;
use crate::dynamics::{Integrator, Mode};
use crate::roles::id;

fn utnrs() -> Result<Box<dyn VehicleModel>, String> {
    let text = include_str!("../../../hw-profiles/vehicles/utnrs.toml");
    crate::vehicle::registry::build("utnrs.toml", text, Integrator::default()).map_err(|e| e.to_string())
}

fn running(build: Build) -> Instance {
    let mut instance = Instance::new(build).unwrap();
    instance.enter_initialization(0.0).unwrap();
    instance.exit_initialization().unwrap();
    instance
}

fn reference(instance: &Instance, name: &str) -> u32 {
    instance.interface().named(name).unwrap().value_reference
}

fn float(instance: &Instance, name: &str) -> f64 {
    let mut out = [0.0];
    instance.get_float64(&[reference(instance, name)], &mut out).unwrap();
    out[0]
}

#[test]
fn the_fmu_steps_the_vehicle_bit_for_bit_as_the_cycle_does() {
    let mut instance = running(Box::new(utnrs));
    let surfaced = float(&instance, "down_m");
    let mut native = utnrs().unwrap();
    let mut image = ControlImage::default();
    image.set(id("throttle.main"), 0.8, true);
    image.set(id("helm.rudder"), 20.0, true);
    image.set(id("ballast.main_flood"), 1.0, true);
    let inputs = [reference(&instance, "throttle.main"), reference(&instance, "helm.rudder")];
    instance.set_float64(&inputs, &[0.8, 20.0]).unwrap();
    instance.set_boolean(&[reference(&instance, "ballast.main_flood")], &[true]).unwrap();
    for step in 0..400 {
        native.step(&image, 0.25);
        instance.do_step(f64::from(step) * 0.25, 0.25).unwrap();
    }
    let mut depth = [0.0; 20];
    native.read(&mut depth);
    assert_eq!(float(&instance, "instrument.depth").to_bits(), depth[0].to_bits());
    let state = native.recorded_state();
    assert_eq!(float(&instance, "north_m").to_bits(), state.eta[0].to_bits());
    assert_eq!(float(&instance, "r_rad_s").to_bits(), state.nu[5].to_bits());
    assert_eq!(float(&instance, "cue.specific_force_z").to_bits(), native.cues().specific_force[2].to_bits());
    assert!(float(&instance, "down_m") > surfaced, "it dives on main ballast");
    assert!(float(&instance, "u_m_s") > 0.3, "it goes ahead: {}", float(&instance, "u_m_s"));
    let mut lamp = [false];
    instance.get_boolean(&[reference(&instance, "indicator.main_ballast")], &mut lamp).unwrap();
    assert!(lamp[0]);
}

#[test]
fn the_start_parameters_put_the_vehicle_where_they_say() {
    let mut instance = Instance::new(Box::new(utnrs)).unwrap();
    let surfaced = float_after_init(&mut instance, "down_m");
    let mut instance = Instance::new(Box::new(utnrs)).unwrap();
    let starts = [reference(&instance, "start.down_m"), reference(&instance, "start.heading_deg")];
    instance.set_float64(&starts, &[150.0, 90.0]).unwrap();
    instance.enter_initialization(0.0).unwrap();
    instance.exit_initialization().unwrap();
    assert_eq!(float(&instance, "down_m"), 150.0);
    assert!((float(&instance, "yaw_rad") - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    assert!(surfaced < 5.0);
}

fn float_after_init(instance: &mut Instance, name: &str) -> f64 {
    instance.enter_initialization(0.0).unwrap();
    instance.exit_initialization().unwrap();
    float(instance, name)
}

#[test]
fn bad_values_and_bad_calls_are_refused_by_name() {
    let mut instance = running(Box::new(utnrs));
    let rudder = reference(&instance, "helm.rudder");
    let error = instance.set_float64(&[rudder], &[f64::NAN]).unwrap_err();
    assert_eq!(
        error.to_string(),
        "helm.rudder = NaN is not a finite number (hint: the vehicle takes finite values only)"
    );
    let start = reference(&instance, "start.down_m");
    assert!(matches!(instance.set_float64(&[start], &[1.0]), Err(FmuError::NotSettable { .. })));
    let depth = reference(&instance, "instrument.depth");
    assert!(matches!(instance.set_float64(&[depth], &[1.0]), Err(FmuError::NotSettable { .. })));
    assert!(matches!(instance.set_boolean(&[rudder], &[true]), Err(FmuError::WrongType { .. })));
    assert_eq!(instance.set_float64(&[9999], &[1.0]), Err(FmuError::UnknownReference(9999)));
    assert!(matches!(instance.set_float64(&[rudder, rudder], &[1.0]), Err(FmuError::Count { .. })));
    assert!(matches!(instance.do_step(1.0, 0.25), Err(FmuError::Step { .. })), "it is at 0 s");
    assert!(matches!(instance.do_step(0.0, 0.0), Err(FmuError::Step { .. })));
    assert!(matches!(instance.do_step(0.0, f64::INFINITY), Err(FmuError::Step { .. })));
    assert!(matches!(instance.enter_initialization(0.0), Err(FmuError::Phase { .. })));
    instance.do_step(0.0, 0.25).unwrap();
    instance.terminate().unwrap();
    assert!(matches!(instance.do_step(0.25, 0.25), Err(FmuError::Phase { .. })));
}

#[test]
fn reset_starts_the_vehicle_afresh() {
    let mut instance = running(Box::new(utnrs));
    instance.set_boolean(&[reference(&instance, "ballast.main_flood")], &[true]).unwrap();
    for step in 0..100 {
        instance.do_step(f64::from(step) * 0.25, 0.25).unwrap();
    }
    let dived = float(&instance, "down_m");
    instance.reset().unwrap();
    assert_eq!(instance.phase(), Phase::Instantiated);
    let again = float_after_init(&mut instance, "down_m");
    assert!(again < dived, "{again} after reset, {dived} before");
    let mut flood = [true];
    instance.get_boolean(&[reference(&instance, "ballast.main_flood")], &mut flood).unwrap();
    assert!(!flood[0]);
}

/// A vehicle whose one quantity is the square root of its throttle: a negative throttle gives
/// NaN, as a model that diverges would.
#[derive(Debug, Default)]
struct RootOfThrottle {
    throttle: f64,
    time_s: f64,
}

const ROOT_CONTROLS: [RoleId; 1] = [id("throttle.main")];
const ROOT_QUANTITIES: [RoleId; 1] = [id("instrument.depth")];
use crate::roles::RoleId;

impl VehicleModel for RootOfThrottle {
    fn kind(&self) -> &'static str {
        "root"
    }
    fn step(&mut self, controls: &ControlImage, dt: f64) {
        self.throttle = controls.value(id("throttle.main"));
        self.time_s += dt;
    }
    fn step_with_wrench(&mut self, _: &[f64; 6], dt: f64) {
        self.time_s += dt;
    }
    fn set_start(&mut self, _: &[f64; 6], _: f64) {}
    fn mode(&self) -> Mode {
        Mode::Normal
    }
    fn cues(&self) -> crate::dynamics::Cues {
        crate::dynamics::Cues {
            specific_force: [0.0, 0.0, -9.81],
            angular_velocity: [0.0; 3],
            euler: [0.0; 3],
        }
    }
    fn gravity(&self) -> f64 {
        9.81
    }
    fn controls(&self) -> &'static [RoleId] {
        &ROOT_CONTROLS
    }
    fn quantities(&self) -> &'static [RoleId] {
        &ROOT_QUANTITIES
    }
    fn read(&self, out: &mut [f64]) {
        out[0] = self.throttle.sqrt();
    }
    fn recorded_state(&self) -> crate::dynamics::RecordedState {
        let zero = nalgebra::Vector6::zeros();
        crate::dynamics::RecordedState { eta: zero, nu: zero, time_s: self.time_s }
    }
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

#[test]
fn a_step_that_gives_nan_fails_the_instance_naming_the_output() {
    let build: Build = Box::new(|| Ok(Box::new(RootOfThrottle::default()) as Box<dyn VehicleModel>));
    let mut instance = running(build);
    let throttle = reference(&instance, "throttle.main");
    instance.set_float64(&[throttle], &[0.25]).unwrap();
    instance.do_step(0.0, 0.1).unwrap();
    assert_eq!(float(&instance, "instrument.depth"), 0.5);
    instance.set_float64(&[throttle], &[-1.0]).unwrap();
    let error = instance.do_step(0.1, 0.1).unwrap_err();
    assert_eq!(error, FmuError::OutputNotFinite { name: "instrument.depth".into(), time_s: 0.2 });
    assert_eq!(instance.phase(), Phase::Failed);
    assert!(matches!(instance.do_step(0.2, 0.1), Err(FmuError::Phase { .. })));
    instance.reset().unwrap();
    assert_eq!(instance.phase(), Phase::Instantiated);
}
