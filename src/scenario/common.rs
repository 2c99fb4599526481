//! What every scenario kind records besides its own columns: the rigid body's state in SI and
//! radians, in full precision (the CSV writes the shortest text that reads back to the same
//! number), so any vehicle's trajectory can be checked against a published one. Yaw is
//! unwrapped: it runs on past ±180° as the vehicle keeps turning.

use crate::dynamics::RecordedState;

/// The common columns (after `time_s`, which every kind has first): name and unit.
pub const COMMON_COLUMNS: [(&str, &str); 12] = [
    ("north_m", "m"),
    ("east_m", "m"),
    ("down_m", "m"),
    ("roll_rad", "rad"),
    ("pitch_rad", "rad"),
    ("yaw_rad", "rad"),
    ("u_m_s", "m/s"),
    ("v_m_s", "m/s"),
    ("w_m_s", "m/s"),
    ("p_rad_s", "rad/s"),
    ("q_rad_s", "rad/s"),
    ("r_rad_s", "rad/s"),
];

/// A scenario kind's columns: its `own` (with `time_s` first), then the common ones.
pub const fn with_common<const OWN: usize, const ALL: usize>(
    own: [(&'static str, &'static str); OWN],
) -> [(&'static str, &'static str); ALL] {
    assert!(OWN + COMMON_COLUMNS.len() == ALL, "ALL is OWN + the common columns");
    let mut out = [("", ""); ALL];
    let mut i = 0;
    while i < OWN {
        out[i] = own[i];
        i += 1;
    }
    let mut j = 0;
    while j < COMMON_COLUMNS.len() {
        out[OWN + j] = COMMON_COLUMNS[j];
        j += 1;
    }
    out
}

/// Unwraps a yaw kept in [0, 2π) into a continuous angle, step by step.
#[derive(Clone, Copy, Debug, Default)]
pub struct YawUnwrap {
    last: Option<f64>,
    turns: f64,
}

impl YawUnwrap {
    /// The continuous yaw for the wrapped `yaw` that follows the last one given.
    pub fn unwrap(&mut self, yaw: f64) -> f64 {
        use std::f64::consts::{PI, TAU};
        if let Some(last) = self.last {
            let jump = yaw - last;
            if jump > PI {
                self.turns -= 1.0;
            } else if jump < -PI {
                self.turns += 1.0;
            }
        }
        self.last = Some(yaw);
        yaw + self.turns * TAU
    }
}

/// The common columns' values of `state`, with its yaw unwrapped by `unwrap`.
pub fn common_values(state: &RecordedState, unwrap: &mut YawUnwrap) -> [f64; 12] {
    let (eta, nu) = (&state.eta, &state.nu);
    [eta[0], eta[1], eta[2], eta[3], eta[4], unwrap.unwrap(eta[5]), nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_runs_on_through_north_both_ways() {
        let mut unwrap = YawUnwrap::default();
        let tau = std::f64::consts::TAU;
        let turning: Vec<f64> = [6.0, 6.2, 0.1, 0.3, 6.25, 6.1].iter().map(|y| unwrap.unwrap(*y)).collect();
        assert_eq!(turning, [6.0, 6.2, 0.1 + tau, 0.3 + tau, 6.25, 6.1]);
    }
}
