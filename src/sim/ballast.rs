//! The seeds' ballast and trim systems (SMS): main ballast flooding, drop weights, variable
//! ballast, mercury trim in pitch and roll. Every quantity changes at a constant rate within a
//! step and stops at its limit, so its value at any instant of the step is exact and
//! independent of the step size: the seeds' 0.0142 lb per 0.25 s cycle is a rate in N/s here.

use nalgebra::Vector3;

use super::controls::Controls;
use super::params::{BallastParams, TrimParams};

/// The most drop weights a vehicle carries.
pub const MAX_DROP_WEIGHTS: usize = 8;

/// Where the ballast and trim systems stand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallastState {
    /// Water in the main ballast tanks, N.
    pub main_water_n: f64,
    /// Variable ballast, N (positive heavier).
    pub variable_n: f64,
    /// Drop weights released.
    pub dropped: [bool; MAX_DROP_WEIGHTS],
    /// Mercury in the fore pitch tank, N (the aft tank holds the rest).
    pub pitch_fore_n: f64,
    /// Mercury in the starboard roll tank, N (the port tank holds the rest).
    pub roll_starboard_n: f64,
}

impl BallastState {
    /// Surfaced and ready to dive: tanks empty, weights on, mercury balanced.
    pub fn surfaced(trim: &TrimParams) -> BallastState {
        BallastState {
            main_water_n: 0.0,
            variable_n: 0.0,
            dropped: [false; MAX_DROP_WEIGHTS],
            pitch_fore_n: trim.pitch_mercury_n / 2.0,
            roll_starboard_n: trim.roll_mercury_n / 2.0,
        }
    }
}

/// Rates of change over one step, N/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BallastRates {
    main: f64,
    variable: f64,
    pitch: f64,
    roll: f64,
}

/// The rates the controls ask for.
pub fn rates(ballast: &BallastParams, trim: &TrimParams, controls: &Controls) -> BallastRates {
    let pump = if controls.variable_ballast_pump.is_finite() {
        controls.variable_ballast_pump.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let trim_running = !controls.failures.trim_pump;
    let direction = |command: i8| if trim_running { f64::from(command.signum()) } else { 0.0 };
    BallastRates {
        main: if controls.main_ballast_flood { ballast.main_flood_rate_n_per_s } else { 0.0 },
        variable: pump * ballast.variable_rate_n_per_s,
        pitch: direction(controls.trim_pitch) * trim.pitch_rate_n_per_s,
        roll: direction(controls.trim_roll) * trim.roll_rate_n_per_s,
    }
}

/// Releases the drop weights the controls ask for (they stay released).
pub fn release(state: &mut BallastState, ballast: &BallastParams, controls: &Controls) {
    let count = ballast.drop_weights_n.len().min(MAX_DROP_WEIGHTS);
    for (dropped, asked) in state.dropped[..count].iter_mut().zip(controls.drop_weight) {
        *dropped |= asked;
    }
}

/// The state `s` seconds after `start` at constant `rates`, each quantity stopped at its limit.
pub fn advanced(
    ballast: &BallastParams,
    trim: &TrimParams,
    start: &BallastState,
    rates: &BallastRates,
    s: f64,
) -> BallastState {
    BallastState {
        main_water_n: (start.main_water_n + rates.main * s).clamp(0.0, ballast.main_capacity_n),
        variable_n: (start.variable_n + rates.variable * s)
            .clamp(-ballast.variable_max_n, ballast.variable_max_n),
        dropped: start.dropped,
        pitch_fore_n: (start.pitch_fore_n + rates.pitch * s).clamp(0.0, trim.pitch_mercury_n),
        roll_starboard_n: (start.roll_starboard_n + rates.roll * s).clamp(0.0, trim.roll_mercury_n),
    }
}

/// The weight these systems add, N, and its moment Σ Wᵢ rᵢ about the CG, N m.
pub fn weight_and_moment(
    ballast: &BallastParams,
    trim: &TrimParams,
    state: &BallastState,
) -> (f64, Vector3<f64>) {
    let drops: f64 = ballast
        .drop_weights_n
        .iter()
        .zip(&state.dropped)
        .filter(|(_, dropped)| !**dropped)
        .map(|(w, _)| w)
        .sum();
    let weight = state.main_water_n + state.variable_n + drops + trim.pitch_mercury_n + trim.roll_mercury_n;
    let pitch_aft = trim.pitch_mercury_n - state.pitch_fore_n;
    let roll_port = trim.roll_mercury_n - state.roll_starboard_n;
    let moment = Vector3::new(
        (state.pitch_fore_n - pitch_aft) * trim.pitch_arm_m,
        (state.roll_starboard_n - roll_port) * trim.roll_arm_m,
        0.0,
    );
    (weight, moment)
}

/// The five ballast/trim indicators of the seeds, in their order: main ballast, variable
/// ballast, drop weight, mercury trim pitch, mercury trim roll.
pub fn indicators(
    ballast: &BallastParams,
    trim: &TrimParams,
    state: &BallastState,
    rates: &BallastRates,
) -> [bool; 5] {
    let moving = |rate: f64, value: f64, low: f64, high: f64| {
        (rate > 0.0 && value < high) || (rate < 0.0 && value > low)
    };
    [
        state.main_water_n > 0.0,
        moving(rates.variable, state.variable_n, -ballast.variable_max_n, ballast.variable_max_n),
        state.dropped.iter().any(|d| *d),
        moving(rates.pitch, state.pitch_fore_n, 0.0, trim.pitch_mercury_n),
        moving(rates.roll, state.roll_starboard_n, 0.0, trim.roll_mercury_n),
    ]
}
