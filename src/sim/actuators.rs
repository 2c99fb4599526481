//! The seeds' thrusters: commanded thrust from the throttles, first-order lags integrated
//! exactly, and the body wrench they produce at any instant inside a step.
//!
//! A lag T' = (T_c − T)/τ with T_c held over a step has the exact solution
//! T(s) = T_c + (T₀ − T_c)·e^(−s/τ); the integrator evaluates it at its stage times, so the lag
//! costs no accuracy and no stability limit on the step size.

use nalgebra::{Vector3, Vector6};

use super::controls::Controls;
use super::params::{ThrusterParams, Thrusters};

/// Thrust of the four thrusters, N: main, athwartship, port aux, starboard aux.
pub type ThrustState = [f64; 4];

fn commanded(params: &ThrusterParams, throttle: f64, failed: bool) -> f64 {
    if failed || !throttle.is_finite() {
        return 0.0;
    }
    let throttle = throttle.clamp(-1.0, 1.0);
    let reverse = if throttle < 0.0 { params.reverse_fraction } else { 1.0 };
    throttle * params.max_thrust_n * reverse
}

/// The thrust each thruster is commanded to, N.
pub fn commanded_thrust(thrusters: &Thrusters, controls: &Controls) -> ThrustState {
    let f = &controls.failures;
    [
        commanded(&thrusters.main, controls.throttle_main, f.main_thruster),
        commanded(&thrusters.athwartship, controls.throttle_athwartship, f.athwartship_thruster),
        commanded(&thrusters.aux_left, controls.throttle_aux_left, f.aux_thrusters),
        commanded(&thrusters.aux_right, controls.throttle_aux_right, f.aux_thrusters),
    ]
}

/// The lagged thrust `s` seconds into a step that started at `start` with `command` held.
pub fn lagged(thrusters: &Thrusters, start: &ThrustState, command: &ThrustState, s: f64) -> ThrustState {
    let lags = [&thrusters.main, &thrusters.athwartship, &thrusters.aux_left, &thrusters.aux_right];
    let mut out = [0.0; 4];
    for i in 0..4 {
        out[i] = command[i] + (start[i] - command[i]) * (-s / lags[i].lag_s).exp();
    }
    out
}

/// Thruster directions for the current helm, unit vectors in body axes.
#[derive(Clone, Copy, Debug)]
pub struct Directions {
    main: Vector3<f64>,
    aux: Vector3<f64>,
}

/// Helm angles in radians, clamped to the seeds' ranges.
pub fn directions(controls: &Controls) -> Directions {
    let angle =
        |deg: f64, limit: f64| if deg.is_finite() { deg.clamp(-limit, limit).to_radians() } else { 0.0 };
    let (rudder, stern, bow) =
        (angle(controls.rudder_deg, 90.0), angle(controls.stern_deg, 40.0), angle(controls.bow_deg, 90.0));
    let (sr, cr) = rudder.sin_cos();
    let (ss, cs) = stern.sin_cos();
    let (sb, cb) = bow.sin_cos();
    Directions { main: Vector3::new(cs * cr, -cs * sr, ss), aux: Vector3::new(cb, 0.0, -sb) }
}

/// The body wrench τ of the thrusters at thrust `thrust`.
pub fn wrench(thrusters: &Thrusters, directions: &Directions, thrust: &ThrustState) -> Vector6<f64> {
    let parts = [
        (&thrusters.main, directions.main),
        (&thrusters.athwartship, Vector3::y()),
        (&thrusters.aux_left, directions.aux),
        (&thrusters.aux_right, directions.aux),
    ];
    let mut tau = Vector6::zeros();
    for ((params, direction), t) in parts.iter().zip(thrust) {
        let force = direction * *t;
        let moment = params.position.cross(&force);
        tau += Vector6::new(force[0], force[1], force[2], moment[0], moment[1], moment[2]);
    }
    tau
}

/// What a thruster-speed dial reads, kn: full-scale speed × √(|T| / T_max).
pub fn indicated_speed_kn(params: &ThrusterParams, thrust: f64) -> f64 {
    params.indicated_full_speed_kn * (thrust.abs() / params.max_thrust_n).sqrt()
}
