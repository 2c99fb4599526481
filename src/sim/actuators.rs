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

/// The lagged thrust of a step that started at `start` with `command` held, where each lag has
/// decayed to `decay` (its [`decay`] at that time into the step).
pub fn lagged(start: &ThrustState, command: &ThrustState, decay: &ThrustState) -> ThrustState {
    std::array::from_fn(|i| command[i] + (start[i] - command[i]) * decay[i])
}

/// The decay of every lag at the start of a step: none.
pub const UNDECAYED: ThrustState = [1.0; 4];

/// How far each thruster's first-order lag has decayed `s` seconds into a step, e^(−s/τ).
pub fn decay(thrusters: &Thrusters, s: f64) -> ThrustState {
    let lags = [&thrusters.main, &thrusters.athwartship, &thrusters.aux_left, &thrusters.aux_right];
    std::array::from_fn(|i| (-s / lags[i].lag_s).exp())
}

/// The lags' decay at the times into a step of `h` that its integrators evaluate, 0, h/2 and h,
/// each taken once a step rather than at each of RK4's four stages; any other time is computed.
#[derive(Clone, Copy, Debug)]
pub struct StepDecay {
    half_step_s: f64,
    half: ThrustState,
    step_s: f64,
    whole: ThrustState,
}

impl StepDecay {
    /// The decay of `thrusters`' lags over a step of `h` seconds.
    pub fn new(thrusters: &Thrusters, h: f64) -> StepDecay {
        StepDecay {
            half_step_s: h / 2.0,
            half: decay(thrusters, h / 2.0),
            step_s: h,
            whole: decay(thrusters, h),
        }
    }

    /// The decay `s` seconds into the step, exactly as [`decay`] gives it.
    pub fn at(&self, thrusters: &Thrusters, s: f64) -> ThrustState {
        match s {
            0.0 => UNDECAYED,
            _ if s == self.half_step_s => self.half,
            _ if s == self.step_s => self.whole,
            _ => decay(thrusters, s),
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::params::ThrusterParams;

    fn thruster(lag_s: f64) -> ThrusterParams {
        let position = nalgebra::Vector3::zeros();
        ThrusterParams {
            position,
            max_thrust_n: 1.0,
            reverse_fraction: 1.0,
            lag_s,
            indicated_full_speed_kn: 1.0,
        }
    }

    #[test]
    fn a_steps_decay_is_bit_for_bit_the_decay_at_every_time_into_it() {
        let thrusters = Thrusters {
            main: thruster(2.0),
            athwartship: thruster(1.5),
            aux_left: thruster(0.7),
            aux_right: thruster(0.3),
        };
        let h = 0.01;
        let step = StepDecay::new(&thrusters, h);
        for s in [0.0, h / 2.0, h, 0.003, 2.0 * h] {
            let (cached, computed) = (step.at(&thrusters, s), decay(&thrusters, s));
            assert_eq!(cached.map(f64::to_bits), computed.map(f64::to_bits), "{s} s into the step");
        }
        let lagged_thrust =
            lagged(&[100.0, 0.0, -50.0, 10.0], &[0.0, 80.0, -50.0, 20.0], &step.at(&thrusters, h));
        assert!((lagged_thrust[0] - 100.0 * (-h / 2.0f64).exp()).abs() < 1e-12);
        assert!((lagged_thrust[1] - 80.0 * (1.0 - (-h / 1.5f64).exp())).abs() < 1e-12);
        assert_eq!(lagged_thrust[2], -50.0, "a thruster at its command stays there");
    }
}
