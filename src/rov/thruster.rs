//! The SUB 300's thrusters as seed 002 models them (its module 6): a four-quadrant table of the
//! thrust and torque coefficients C_T*, C_Q* against the hydrodynamic pitch angle β,
//! tan β = V_a / (0.7 π n D), 0 ≤ β < 360°, and
//!   T = C_T* · ½ρ[V_a² + (0.7 π n D)²] · (π/4) D²,   Q = C_Q* · ½ρ[V_a² + (0.7 π n D)²] · (π/4) D³.
//! The quadrants: 0–90° V_a > 0, n > 0; 90–180° V_a > 0, n < 0; 180–270° V_a < 0, n < 0;
//! 270–360° V_a < 0, n > 0. The rpm is reduced when the power 2π·n·Q passes the motor's limit.
//! The outflow follows actuator-disk momentum theory (the seed's formula is not legible in our
//! copy; the standard form is used): induced velocity at the disk
//! w = −V_a/2 + sign(T)·√(V_a²/4 + |T|/(2ρA)), far-wake velocity V_a + 2w. The vertical thruster
//! in forward flight feels the momentum drag F = ρ·A·v_d·U, v_d = √(|T|/(2ρA)) the velocity
//! through the disk, opposing the forward speed U.

use std::f64::consts::PI;

/// A four-quadrant table that cannot be used.
#[derive(Clone, Debug, PartialEq)]
pub enum TableError {
    /// Fewer than four points.
    TooFew(usize),
    /// β must rise strictly from one point to the next, within [0, 360).
    NotIncreasing {
        /// The point, from 0.
        index: usize,
    },
    /// A β outside [0, 360) or a coefficient that is not finite.
    OutOfRange {
        /// The point, from 0.
        index: usize,
    },
}

impl std::fmt::Display for TableError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TableError::TooFew(n) => write!(f, "a four-quadrant table needs at least 4 points, not {n}"),
            TableError::NotIncreasing { index } => write!(f, "point {index}: beta must rise strictly"),
            TableError::OutOfRange { index } => {
                write!(f, "point {index}: beta must lie in [0, 360) and the coefficients be finite")
            }
        }
    }
}

impl std::error::Error for TableError {}

/// C_T*, C_Q* against β (degrees), linear between points and periodic over 360°.
#[derive(Clone, Debug, PartialEq)]
pub struct FourQuadrant {
    points: Vec<(f64, f64, f64)>,
}

impl FourQuadrant {
    /// A table of (β°, C_T*, C_Q*) points.
    pub fn new(points: Vec<(f64, f64, f64)>) -> Result<FourQuadrant, TableError> {
        if points.len() < 4 {
            return Err(TableError::TooFew(points.len()));
        }
        for (index, &(beta, ct, cq)) in points.iter().enumerate() {
            if !((0.0..360.0).contains(&beta) && ct.is_finite() && cq.is_finite()) {
                return Err(TableError::OutOfRange { index });
            }
            if index > 0 && beta <= points[index - 1].0 {
                return Err(TableError::NotIncreasing { index });
            }
        }
        Ok(FourQuadrant { points })
    }

    /// (C_T*, C_Q*) at β degrees (any value; taken modulo 360).
    pub fn coefficients(&self, beta_deg: f64) -> (f64, f64) {
        let beta = beta_deg.rem_euclid(360.0);
        let points = &self.points;
        let after = points.partition_point(|p| p.0 <= beta);
        let (a, b) = match after {
            0 => (*points.last().expect("four points"), points[0]),
            n if n == points.len() => (points[n - 1], points[0]),
            n => (points[n - 1], points[n]),
        };
        let span = (b.0 - a.0).rem_euclid(360.0);
        let t = if span > 0.0 { (beta - a.0).rem_euclid(360.0) / span } else { 0.0 };
        (a.1 + t * (b.1 - a.1), a.2 + t * (b.2 - a.2))
    }
}

/// One propeller and its motor.
#[derive(Clone, Debug, PartialEq)]
pub struct Propeller {
    /// Diameter D, m.
    pub diameter_m: f64,
    /// Its four-quadrant table.
    pub table: FourQuadrant,
    /// The motor's shaft power limit, W.
    pub power_max_w: f64,
    /// Water density ρ, kg/m³.
    pub density_kg_m3: f64,
}

/// What a propeller does at one operating point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Operating {
    /// Revolutions per second, after the power limit.
    pub rps: f64,
    /// Thrust along the thruster axis, N.
    pub thrust_n: f64,
    /// Shaft torque, N·m.
    pub torque_nm: f64,
    /// Shaft power |2π n Q|, W.
    pub power_w: f64,
    /// The commanded rpm had to be reduced to stay within the power limit.
    pub power_limited: bool,
    /// Far-wake velocity along the axis (actuator disk), m/s.
    pub outflow_m_s: f64,
}

/// Bisection steps of the power limit (a 2⁻⁴⁰ fraction of the commanded rpm).
const POWER_LIMIT_STEPS: u32 = 40;

impl Propeller {
    fn disk_area_m2(&self) -> f64 {
        PI / 4.0 * self.diameter_m * self.diameter_m
    }

    /// β in degrees, [0, 360), for inflow `va` m/s along the axis and `rps`.
    pub fn hydrodynamic_pitch_deg(&self, va: f64, rps: f64) -> f64 {
        va.atan2(0.7 * PI * rps * self.diameter_m).to_degrees().rem_euclid(360.0)
    }

    /// (T, Q) for inflow `va` and `rps`.
    pub fn thrust_torque(&self, va: f64, rps: f64) -> (f64, f64) {
        let tip = 0.7 * PI * rps * self.diameter_m;
        let pressure = 0.5 * self.density_kg_m3 * (va * va + tip * tip);
        let (ct, cq) = self.table.coefficients(self.hydrodynamic_pitch_deg(va, rps));
        (ct * pressure * self.disk_area_m2(), cq * pressure * self.disk_area_m2() * self.diameter_m)
    }

    fn power_w(&self, va: f64, rps: f64) -> f64 {
        (2.0 * PI * rps * self.thrust_torque(va, rps).1).abs()
    }

    /// The propeller at inflow `va` with `rps_command`, the rpm reduced (same sign) to the
    /// largest that stays within the power limit when the command would pass it.
    pub fn operate(&self, va: f64, rps_command: f64) -> Operating {
        let mut rps = rps_command;
        let limited = self.power_w(va, rps) > self.power_max_w;
        if limited {
            let (mut low, mut high) = (0.0, 1.0);
            for _ in 0..POWER_LIMIT_STEPS {
                let middle = 0.5 * (low + high);
                if self.power_w(va, middle * rps_command) > self.power_max_w {
                    high = middle
                } else {
                    low = middle
                }
            }
            rps = low * rps_command;
        }
        let (thrust_n, torque_nm) = self.thrust_torque(va, rps);
        Operating {
            rps,
            thrust_n,
            torque_nm,
            power_w: self.power_w(va, rps),
            power_limited: limited,
            outflow_m_s: va + 2.0 * self.induced_velocity(va, thrust_n),
        }
    }

    /// The induced velocity at the disk, w, for inflow `va` and thrust `thrust_n`.
    pub fn induced_velocity(&self, va: f64, thrust_n: f64) -> f64 {
        let area = self.disk_area_m2();
        -va / 2.0
            + thrust_n.signum() * (va * va / 4.0 + thrust_n.abs() / (2.0 * self.density_kg_m3 * area)).sqrt()
    }

    /// The momentum drag on a thruster pushing `thrust_n` across a flow of `forward_m_s`: the
    /// force, opposing the flow, of turning ρ·A·v_d of water per second through the disk.
    pub fn momentum_drag_n(&self, thrust_n: f64, forward_m_s: f64) -> f64 {
        let area = self.disk_area_m2();
        let through_disk = (thrust_n.abs() / (2.0 * self.density_kg_m3 * area)).sqrt();
        -self.density_kg_m3 * area * through_disk * forward_m_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The SUB 300's table (shaped like seed 002's Figure 6).
    fn table() -> FourQuadrant {
        crate::vehicle::sub300().propeller.table
    }

    fn propeller() -> Propeller {
        Propeller { diameter_m: 0.25, table: table(), power_max_w: 5500.0, density_kg_m3: 1025.0 }
    }

    #[test]
    fn the_table_interpolates_between_points_and_across_360() {
        let t = table();
        assert_eq!(t.coefficients(90.0), (-0.45, -0.060), "a point exactly");
        assert_eq!(t.coefficients(450.0), (-0.45, -0.060), "modulo 360");
        let (ct, _) = t.coefficients(22.5);
        assert!((ct - 0.40).abs() < 1e-12, "half way 0.55 → 0.25: {ct}");
        let (before, _) = t.coefficients(359.999_999);
        let (after, _) = t.coefficients(0.0);
        assert!((before - after).abs() < 1e-6, "continuous across 360°: {before} {after}");
        let (ct, _) = t.coefficients(337.5);
        assert!((ct - 0.70).abs() < 1e-12, "between the last point and 360 = 0: {ct}");
        assert_eq!(FourQuadrant::new(vec![(0.0, 0.0, 0.0); 3]), Err(TableError::TooFew(3)));
        let unordered = vec![(0.0, 0.1, 0.0), (90.0, 0.1, 0.0), (90.0, 0.1, 0.0), (180.0, 0.1, 0.0)];
        assert_eq!(FourQuadrant::new(unordered), Err(TableError::NotIncreasing { index: 2 }));
    }

    #[test]
    fn each_quadrant_of_inflow_and_rpm_gives_its_range_of_beta() {
        let p = propeller();
        let cases = [
            ((1.0, 10.0), 0.0..90.0),
            ((1.0, -10.0), 90.0..180.0),
            ((-1.0, -10.0), 180.0..270.0),
            ((-1.0, 10.0), 270.0..360.0),
        ];
        for ((va, n), range) in cases {
            let beta = p.hydrodynamic_pitch_deg(va, n);
            assert!(range.contains(&beta), "V_a {va}, n {n}: beta {beta}");
        }
        assert_eq!(p.hydrodynamic_pitch_deg(0.0, 10.0), 0.0, "bollard ahead");
        assert_eq!(p.hydrodynamic_pitch_deg(0.0, -10.0), 180.0, "bollard astern");
        assert_eq!(p.hydrodynamic_pitch_deg(2.0, 0.0), 90.0, "windmilling, no rpm");
        let (t, _) = p.thrust_torque(0.0, 20.0);
        let expected = 0.55 * 0.5 * 1025.0 * (0.7 * PI * 20.0 * 0.25f64).powi(2) * PI / 4.0 * 0.0625;
        assert!((t - expected).abs() < 1e-9 * expected, "the seed's thrust formula: {t} vs {expected}");
    }

    #[test]
    fn the_rpm_is_reduced_to_the_power_limit() {
        let p = propeller();
        let easy = p.operate(0.5, 10.0);
        assert!(!easy.power_limited && easy.rps == 10.0 && easy.power_w < 5500.0, "{easy:?}");
        let hard = p.operate(0.5, 60.0);
        assert!(hard.power_limited && hard.rps < 60.0 && hard.rps > 10.0, "{hard:?}");
        assert!((hard.power_w - 5500.0).abs() < 1e-6 * 5500.0, "at the limit: {hard:?}");
        let astern = p.operate(0.5, -60.0);
        assert!(
            astern.power_limited && astern.rps < 0.0 && astern.power_w <= 5500.0 * (1.0 + 1e-9),
            "{astern:?}"
        );
    }

    #[test]
    fn the_outflow_obeys_actuator_disk_momentum_theory() {
        let p = propeller();
        for (va, n) in [(0.0, 20.0), (1.0, 25.0), (-0.5, 15.0)] {
            let o = p.operate(va, n);
            let area = PI / 4.0 * 0.0625;
            let w = p.induced_velocity(va, o.thrust_n);
            let momentum = 1025.0 * area * (va + w) * (o.outflow_m_s - va);
            assert!(
                (momentum - o.thrust_n).abs() < 1e-9 * o.thrust_n.abs().max(1.0),
                "T = ρA(V+w)·2w: {momentum} vs {}",
                o.thrust_n
            );
        }
        let drag = p.momentum_drag_n(400.0, 1.5);
        let expected =
            -1025.0 * (PI / 4.0 * 0.0625) * (400.0f64 / (2.0 * 1025.0 * PI / 4.0 * 0.0625)).sqrt() * 1.5;
        assert!((drag - expected).abs() < 1e-9 * expected.abs() && drag < 0.0, "opposes the flow: {drag}");
        assert_eq!(p.momentum_drag_n(400.0, 0.0), 0.0, "no forward speed, no momentum drag");
    }
}
