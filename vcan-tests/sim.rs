//! The simulation core against the seeds: static trim, neutral buoyancy, the zero-mode law,
//! freeze, determinism, RK4's order, long random runs, surface and bottom.

use hilbridge::sim::{Controls, FT, Integrator, KNOT, LBF, Mode, State, Submersible, VehicleParams};
use hilbridge::vehicle;

use crate::repo_path;

fn utnrs() -> VehicleParams {
    vehicle::load(&repo_path("hw-profiles/vehicles/utnrs.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn sim(integrator: Integrator) -> Submersible {
    Submersible::new(utnrs(), integrator).unwrap()
}

/// Submerged at `depth_ft` (top of hull), at rest, with the main tanks holding just enough water
/// to make it neutrally buoyant.
fn neutral_at(sim: &mut Submersible, depth_ft: f64) {
    let p = sim.params().clone();
    let mut state: State = *sim.state();
    state.eta[2] = depth_ft * FT + p.height_m / 2.0;
    state.ballast.main_water_n = p.buoyancy_n - p.surfaced_weight_n();
    sim.set_state(state);
}

fn run(sim: &mut Submersible, controls: &Controls, h: f64, seconds: f64) {
    let steps = (seconds / h).round() as usize;
    for _ in 0..steps {
        sim.step(controls, h);
    }
}

#[test]
fn all_mercury_forward_gives_the_seeds_30_degree_static_pitch() {
    let mut sub = sim(Integrator::Rk4);
    neutral_at(&mut sub, 600.0);
    let mut state = *sub.state();
    state.ballast.pitch_fore_n = sub.params().trim.pitch_mercury_n;
    sub.set_state(state);
    run(&mut sub, &Controls::default(), 0.25, 900.0);
    let pitch = sub.instruments().pitch_deg;
    assert!((pitch + 30.0).abs() < 0.01, "static pitch {pitch}° (nose down), want -30°");
    assert!(sub.state().nu.norm() < 1e-4, "settled: {}", sub.state().nu);
}

#[test]
fn neutral_buoyancy_holds_depth_for_an_hour() {
    let mut sub = sim(Integrator::Rk4);
    neutral_at(&mut sub, 600.0);
    run(&mut sub, &Controls::default(), 0.25, 3600.0);
    let i = sub.instruments();
    assert!((i.depth_ft - 600.0).abs() < 1e-6, "depth {}", i.depth_ft);
    assert!(i.depth_rate_ft_min.abs() < 1e-6 && i.pitch_deg.abs() < 1e-9 && i.roll_deg.abs() < 1e-9);
}

#[test]
fn main_ballast_floods_at_the_seed_rate_whatever_the_step() {
    let flood = Controls { main_ballast_flood: true, ..Controls::default() };
    let expected = 0.0142 / 0.25 * 100.0 * LBF;
    for h in [0.25, 0.01, 0.04] {
        let mut sub = sim(Integrator::Rk4);
        run(&mut sub, &flood, h, 100.0);
        let water = sub.state().ballast.main_water_n;
        assert!((water - expected).abs() < 1e-9 * expected, "h = {h}: {water} N, want {expected}");
    }
}

#[test]
fn zero_mode_reduces_by_one_sixtieth_per_quarter_second_then_surfaces() {
    let mut moving = sim(Integrator::Rk4);
    neutral_at(&mut moving, 600.0);
    let ahead = Controls { throttle_main: 1.0, rudder_deg: 20.0, ..Controls::default() };
    run(&mut moving, &ahead, 0.25, 120.0);
    let before = moving.instruments();
    let zero = Controls { zero_mode: true, ..Controls::default() };
    for (h, steps) in [(0.25, 1), (0.05, 5), (0.01, 25)] {
        let mut sub = moving.clone();
        run(&mut sub, &zero, h, h * steps as f64);
        assert_eq!(sub.mode(), Mode::Zero);
        let after = sub.instruments();
        let k = 59.0 / 60.0;
        for (name, was, now) in [
            ("depth", before.depth_ft, after.depth_ft),
            ("heading", before.heading_deg, after.heading_deg),
            ("speed", before.speed_through_water_kn, after.speed_through_water_kn),
            ("main thruster", before.main_thruster_speed_kn, after.main_thruster_speed_kn),
            ("rudder", before.rudder_angle_deg, after.rudder_angle_deg),
        ] {
            assert!((now - was * k).abs() <= 1e-9 * was.abs().max(1.0), "h = {h}, {name}: {was} → {now}");
        }
    }
    let mut sub = moving.clone();
    let cycles = (0..20_000).position(|_| {
        sub.step(&zero, 0.25);
        sub.state().ballast.main_water_n == 0.0
    });
    let cycles = cycles.expect("re-initialised within 20,000 cycles");
    assert!(cycles > 300, "decays gradually, re-initialised after {cycles} cycles");
    let i = sub.instruments();
    assert_eq!(
        (i.depth_ft, i.heading_deg, i.speed_through_water_kn, i.rudder_angle_deg),
        (0.0, 0.0, 0.0, 0.0)
    );
    assert_eq!(sub.state().nu.norm(), 0.0);
}

#[test]
fn the_altitude_input_at_zero_starts_zero_mode() {
    let mut sub = sim(Integrator::Rk4);
    sub.step(&Controls { altitude_input_ft: Some(0.0), ..Controls::default() }, 0.25);
    assert_eq!(sub.mode(), Mode::Zero);
    sub.step(&Controls { altitude_input_ft: Some(40.0), freeze: true, ..Controls::default() }, 0.25);
    assert_eq!(sub.mode(), Mode::Freeze);
}

#[test]
fn freeze_holds_every_state_bit_for_bit() {
    let mut sub = sim(Integrator::AdamsBashforth2);
    neutral_at(&mut sub, 300.0);
    let busy = Controls {
        throttle_main: 0.7,
        rudder_deg: -30.0,
        trim_pitch: 1,
        main_ballast_flood: true,
        current_speed_kn: 1.0,
        ..Controls::default()
    };
    run(&mut sub, &busy, 0.25, 60.0);
    let held = *sub.state();
    let frozen = Controls { freeze: true, ..busy };
    run(&mut sub, &frozen, 0.25, 600.0);
    assert_eq!(sub.mode(), Mode::Freeze);
    assert_eq!(*sub.state(), held);
}

/// A deterministic pseudo-random control schedule: new controls every `hold_s` seconds.
struct RandomPilot {
    seed: u64,
}

impl RandomPilot {
    fn next(&mut self) -> f64 {
        self.seed ^= self.seed << 13;
        self.seed ^= self.seed >> 7;
        self.seed ^= self.seed << 17;
        (self.seed >> 11) as f64 / (1u64 << 53) as f64
    }

    fn controls(&mut self, allow_modes: bool) -> Controls {
        let mut c = Controls {
            throttle_main: self.next() * 2.0 - 1.0,
            throttle_athwartship: self.next() * 2.0 - 1.0,
            throttle_aux_left: self.next() * 2.0 - 1.0,
            throttle_aux_right: self.next() * 2.0 - 1.0,
            rudder_deg: self.next() * 180.0 - 90.0,
            stern_deg: self.next() * 80.0 - 40.0,
            bow_deg: self.next() * 180.0 - 90.0,
            variable_ballast_pump: self.next() * 2.0 - 1.0,
            main_ballast_flood: self.next() < 0.3,
            trim_pitch: (self.next() * 3.0) as i8 - 1,
            trim_roll: (self.next() * 3.0) as i8 - 1,
            current_speed_kn: self.next() * 3.0,
            current_direction_deg: self.next() * 360.0,
            ..Controls::default()
        };
        c.drop_weight[(self.next() * 4.0) as usize] = self.next() < 0.02;
        if allow_modes {
            c.freeze = self.next() < 0.02;
            c.zero_mode = self.next() < 0.01;
        }
        c
    }
}

fn random_session(integrator: Integrator, h: f64, seconds: f64, seed: u64) -> Submersible {
    let mut sub = sim(integrator);
    let mut pilot = RandomPilot { seed };
    let mut controls = Controls::default();
    let steps = (seconds / h).round() as u64;
    let hold = (10.0 / h).round() as u64;
    for step in 0..steps {
        if step % hold == 0 {
            controls = pilot.controls(true);
        }
        sub.step(&controls, h);
        let s = sub.state();
        assert!(s.eta.iter().chain(s.nu.iter()).all(|v| v.is_finite()), "not finite at step {step}: {s:?}");
        assert!(
            s.nu.fixed_rows::<3>(0).norm() < 20.0 && s.nu.fixed_rows::<3>(3).norm() < 5.0,
            "blew up at step {step}: {s:?}"
        );
        assert!(s.eta[2] >= -sub.params().height_m / 2.0, "left the water at step {step}");
        assert!(sub.altitude_m() >= -1e-9, "below the sea floor at step {step}");
    }
    sub
}

#[test]
fn twenty_four_hours_of_random_inputs_stay_finite_and_bounded() {
    let day = 24.0 * 3600.0;
    random_session(Integrator::Rk4, 0.25, day, 1);
    random_session(Integrator::AdamsBashforth2, 0.25, day, 2);
    random_session(Integrator::Rk4, 0.01, day, 3);
}

#[test]
fn the_same_inputs_give_bit_identical_states() {
    let a = random_session(Integrator::Rk4, 0.1, 3600.0, 42);
    let b = random_session(Integrator::Rk4, 0.1, 3600.0, 42);
    assert_eq!(a.state(), b.state());
    assert_eq!(a.instruments(), b.instruments());
    let c = random_session(Integrator::Rk4, 0.1, 3600.0, 43);
    assert_ne!(a.state(), c.state());
}

/// The state after a smooth submerged manoeuvre, for convergence checks.
fn manoeuvre(integrator: Integrator, h: f64, command_step: bool) -> State {
    let mut sub = sim(integrator);
    neutral_at(&mut sub, 600.0);
    let turn = Controls {
        throttle_main: 0.8,
        rudder_deg: 25.0,
        stern_deg: 10.0,
        throttle_aux_left: 0.5,
        bow_deg: 30.0,
        ..Controls::default()
    };
    let other = Controls { rudder_deg: -15.0, ..turn };
    let steps = (40.0 / h).round() as usize;
    for step in 0..steps {
        let controls = if command_step && step * 2 >= steps { &other } else { &turn };
        sub.step(controls, h);
    }
    *sub.state()
}

fn error(a: &State, b: &State) -> f64 {
    (a.eta - b.eta).norm() + (a.nu - b.nu).norm()
}

#[test]
fn rk4_error_falls_sixteen_fold_when_the_step_halves() {
    let reference = manoeuvre(Integrator::Rk4, 0.00625, false);
    let errors: Vec<f64> =
        [0.4, 0.2, 0.1].iter().map(|&h| error(&manoeuvre(Integrator::Rk4, h, false), &reference)).collect();
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!((13.0..19.0).contains(&ratio), "errors {errors:?}, ratio {ratio}");
    }
}

#[test]
fn ab2_stays_second_order_across_a_command_step() {
    let reference = manoeuvre(Integrator::Rk4, 0.00625, true);
    let errors: Vec<f64> = [0.1, 0.05, 0.025]
        .iter()
        .map(|&h| error(&manoeuvre(Integrator::AdamsBashforth2, h, true), &reference))
        .collect();
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!((3.3..4.8).contains(&ratio), "errors {errors:?}, ratio {ratio}");
    }
}

#[test]
fn a_surfaced_vehicle_floats_at_rest_and_never_leaves_the_water() {
    let mut sub = sim(Integrator::Rk4);
    run(&mut sub, &Controls::default(), 0.25, 600.0);
    let i = sub.instruments();
    assert_eq!(i.depth_ft, 0.0);
    assert!(i.depth_rate_ft_min.abs() < 1e-9 && sub.state().nu.norm() < 1e-9);
    let climb = Controls {
        throttle_aux_left: 1.0,
        throttle_aux_right: 1.0,
        bow_deg: 90.0,
        variable_ballast_pump: -1.0,
        ..Controls::default()
    };
    for _ in 0..2400 {
        sub.step(&climb, 0.25);
        assert!(sub.state().eta[2] > -sub.params().height_m / 2.0, "left the water");
    }
}

#[test]
fn a_heavy_vehicle_settles_on_the_bottom_without_penetrating_it() {
    let mut params = utnrs();
    params.floor_depth_m = 200.0 * FT;
    let mut sub = Submersible::new(params, Integrator::Rk4).unwrap();
    neutral_at(&mut sub, 100.0);
    let heavy = Controls { variable_ballast_pump: 1.0, ..Controls::default() };
    let mut touched = false;
    for _ in 0..(1800.0 / 0.25) as usize {
        sub.step(&heavy, 0.25);
        assert!(sub.altitude_m() >= -1e-9, "altitude {}", sub.altitude_m());
        touched |= sub.altitude_m() <= 1e-9;
    }
    assert!(touched, "reached the bottom");
    let i = sub.instruments();
    assert_eq!(i.fathometer_ft, 0.0);
    assert!(i.depth_rate_ft_min.abs() < 1e-9, "resting: {}", i.depth_rate_ft_min);
    assert!(i.speed_over_bottom_kn < 1e-6, "bottom friction holds it: {} kn", i.speed_over_bottom_kn);
}

#[test]
fn full_ahead_reaches_about_four_knots() {
    let mut sub = sim(Integrator::Rk4);
    neutral_at(&mut sub, 600.0);
    let ahead = Controls {
        throttle_main: 1.0,
        throttle_aux_left: 1.0,
        throttle_aux_right: 1.0,
        ..Controls::default()
    };
    run(&mut sub, &ahead, 0.25, 600.0);
    let speed = sub.state().nu[0] / KNOT;
    assert!((3.8..4.2).contains(&speed), "top speed {speed} kn");
}
