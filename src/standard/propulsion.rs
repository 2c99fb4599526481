//! The propeller of a standard-equations vehicle, in Healey & Lienard's (1993) form: a thrust
//! less hull resistance, and the factor ε by which the propeller's slipstream changes the
//! stern's control and damping terms (the coefficients whose names end in `n`).
//!
//! Healey & Lienard write the surge term as ½ρL² u² C_d0 (η|η| − 1) with the propeller ratio
//! η = k·n/u (n the shaft speed in rad/s, k the advance per radian), and ε = −1 + (√(C_t + 1) − 1)
//! / (√(C_t1 + 1) − 1) with C_t = a·η|η|, C_t1 = a, a = c_t L²/2. Both divide by u. Here they are
//! written without the division, so that they stay finite at rest and astern:
//! - X_prop = ½ρL² C_d0 ((kn)|kn| − u|u|), equal to theirs for u > 0;
//! - u·ε = −u + sgn(n) (√(u² + a (kn)²) − |u|) / (√(a + 1) − 1), equal to u·ε for u > 0 and
//!   n ≥ 0, zero at η = 1 (the self-propelled speed, where the slipstream adds nothing), and
//!   continuous through u = 0. With n < 0 it uses η² for η|η| (their square root of a negative
//!   C_t + 1 has no real value), so a reversed propeller strengthens the stern terms' sign
//!   reversal smoothly.

/// The propeller's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Propeller {
    /// Resistance coefficient C_d0 (prime, on ½ρL²).
    pub resistance_cd0: f64,
    /// k: the speed the vehicle makes per rad/s of shaft speed when self-propelled (η = 1), m.
    pub advance_m_per_rad: f64,
    /// c_t, the thrust-loading coefficient of ε.
    pub thrust_loading: f64,
    /// The largest shaft speed either way, rpm.
    pub max_rpm: f64,
    /// First-order time constant of the shaft speed, s.
    pub lag_s: f64,
}

/// rad/s per rpm.
pub const RAD_S_PER_RPM: f64 = std::f64::consts::TAU / 60.0;

impl Propeller {
    /// The surge force of propeller and resistance, N, at shaft speed `rpm` and surge velocity
    /// through the water `u` (m/s); `half_rho_l2` is ½ρL².
    pub fn surge_force(&self, rpm: f64, u: f64, half_rho_l2: f64) -> f64 {
        let advance = self.advance_m_per_rad * rpm * RAD_S_PER_RPM;
        half_rho_l2 * self.resistance_cd0 * (advance * advance.abs() - u * u.abs())
    }

    /// u·ε at shaft speed `rpm` and surge velocity `u` (m/s) for a hull of length `length_m`.
    pub fn u_epsilon(&self, rpm: f64, u: f64, length_m: f64) -> f64 {
        let a = self.thrust_loading * length_m * length_m / 2.0;
        let advance = self.advance_m_per_rad * rpm * RAD_S_PER_RPM;
        let slip = (u * u + a * advance * advance).sqrt() - u.abs();
        -u + rpm.signum() * slip / ((a + 1.0).sqrt() - 1.0)
    }

    /// The surge velocity at which the propeller at `rpm` drives the vehicle self-propelled
    /// (η = 1), m/s: what the main thruster speed dial shows.
    pub fn advance_speed(&self, rpm: f64) -> f64 {
        self.advance_m_per_rad * rpm * RAD_S_PER_RPM
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NPS: Propeller = Propeller {
        resistance_cd0: 0.00385,
        advance_m_per_rad: 0.012,
        thrust_loading: 0.008,
        max_rpm: 1500.0,
        lag_s: 0.1,
    };

    /// Healey & Lienard's forms, which divide by u (valid for u > 0, n ≥ 0).
    fn healey(rpm: f64, u: f64) -> (f64, f64) {
        let eta = 0.012 * rpm * RAD_S_PER_RPM / u;
        let x = u * u * 0.00385 * (eta * eta.abs() - 1.0);
        let a = 0.008 * 5.3 * 5.3 / 2.0;
        let epsilon = -1.0 + ((a * eta * eta.abs() + 1.0).sqrt() - 1.0) / ((a + 1.0).sqrt() - 1.0);
        (x, epsilon)
    }

    #[test]
    fn it_equals_healey_and_lienard_ahead_and_stays_finite_at_rest() {
        for (rpm, u) in [(1500.0, 1.9), (1500.0, 1.0), (500.0, 2.0), (0.0, 1.5), (1000.0, 0.2)] {
            let (x, epsilon) = healey(rpm, u);
            assert!((NPS.surge_force(rpm, u, 1.0) - x).abs() < 1e-12 * x.abs().max(1.0));
            assert!((NPS.u_epsilon(rpm, u, 5.3) - u * epsilon).abs() < 1e-9 * (u * epsilon).abs().max(1.0));
        }
        assert!(NPS.u_epsilon(1500.0, 0.0, 5.3).is_finite());
        assert!(NPS.surge_force(1500.0, 0.0, 1.0) > 0.0);
        assert_eq!(NPS.u_epsilon(0.0, 0.0, 5.3), 0.0);
    }

    #[test]
    fn self_propelled_the_slipstream_adds_nothing() {
        let u = NPS.advance_speed(1500.0);
        assert!((u - 1.885).abs() < 1e-3, "1500 rpm drives it at {u} m/s");
        assert!(NPS.u_epsilon(1500.0, u, 5.3).abs() < 1e-12);
        assert!(NPS.surge_force(1500.0, u, 1.0).abs() < 1e-12);
    }
}
