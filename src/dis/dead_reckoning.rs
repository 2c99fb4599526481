//! Dead reckoning (IEEE 1278.1 Annex E): where an entity is a time after its last Entity State
//! PDU, by the algorithm that PDU names. The bridge reckons its own vehicle with the algorithm it
//! publishes to decide when the exercise needs a new PDU, and reckons every other entity between
//! their PDUs. Pure: no clock, no I/O, no allocation.
//!
//! World-axis algorithms (2..5) are closed forms; body-axis ones (6..9) integrate the body
//! velocity through the rotating body (Simpson's rule, 32 panels: far below a millimetre for the
//! rates and intervals of an exercise) rather than transcribing Annex E's R1/R2 matrices.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// A dead-reckoning algorithm, by its DIS number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Algorithm {
    /// 1: static, not moving.
    Static,
    /// 2: constant velocity, fixed orientation, world axes.
    Fpw,
    /// 3: constant velocity, rotating, world axes.
    Rpw,
    /// 4: constant acceleration, rotating, world axes.
    Rvw,
    /// 5: constant acceleration, fixed orientation, world axes.
    Fvw,
    /// 6: constant velocity, fixed orientation, body axes.
    Fpb,
    /// 7: constant velocity, rotating, body axes.
    Rpb,
    /// 8: constant acceleration, rotating, body axes.
    Rvb,
    /// 9: constant acceleration, fixed orientation, body axes.
    Fvb,
}

impl Algorithm {
    /// The algorithm of a DIS number; 0 ("other") and unknown numbers are `None`.
    pub fn from_number(number: u8) -> Option<Algorithm> {
        use Algorithm::*;
        [Static, Fpw, Rpw, Rvw, Fvw, Fpb, Rpb, Rvb, Fvb].get(usize::from(number).checked_sub(1)?).copied()
    }

    /// Its DIS number.
    pub fn number(self) -> u8 {
        self as u8 + 1
    }

    fn rotates(self) -> bool {
        matches!(self, Algorithm::Rpw | Algorithm::Rvw | Algorithm::Rpb | Algorithm::Rvb)
    }

    fn accelerates(self) -> bool {
        matches!(self, Algorithm::Rvw | Algorithm::Fvw | Algorithm::Rvb | Algorithm::Fvb)
    }

    fn body_axes(self) -> bool {
        matches!(self, Algorithm::Fpb | Algorithm::Rpb | Algorithm::Rvb | Algorithm::Fvb)
    }
}

/// What an Entity State PDU says of an entity's motion, in the exercise's frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics {
    /// Position, ECEF, m.
    pub position: Vector3<f64>,
    /// Orientation: the rotation from body axes to ECEF axes.
    pub orientation: Matrix3<f64>,
    /// Linear velocity, ECEF axes, m/s.
    pub velocity: Vector3<f64>,
    /// Linear acceleration, m/s²: ECEF axes for the world-axis algorithms, body axes for the
    /// body-axis ones.
    pub acceleration: Vector3<f64>,
    /// Angular velocity, body axes, rad/s.
    pub angular_velocity: Vector3<f64>,
}

impl Kinematics {
    /// At rest at `position` with `orientation`.
    pub fn at_rest(position: Vector3<f64>, orientation: Matrix3<f64>) -> Kinematics {
        Kinematics {
            position,
            orientation,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
        }
    }

    /// The position and orientation `dt` seconds on by `algorithm` (a negative or non-finite
    /// `dt` reckons nothing).
    pub fn reckon(&self, algorithm: Algorithm, dt: f64) -> (Vector3<f64>, Matrix3<f64>) {
        if !(dt.is_finite() && dt > 0.0) || algorithm == Algorithm::Static {
            return (self.position, self.orientation);
        }
        let orientation =
            if algorithm.rotates() { self.orientation * self.turn(dt) } else { self.orientation };
        let position = if algorithm.body_axes() {
            self.position + self.body_displacement(algorithm, dt)
        } else if algorithm.accelerates() {
            self.position + self.velocity * dt + self.acceleration * (0.5 * dt * dt)
        } else {
            self.position + self.velocity * dt
        };
        (position, orientation)
    }

    /// The body's rotation over `dt` at its constant body rate.
    fn turn(&self, dt: f64) -> Matrix3<f64> {
        Rotation3::from_scaled_axis(self.angular_velocity * dt).into_inner()
    }

    /// ∫₀^dt C(s) (v_b + a_b s) ds, the body velocity carried through the (perhaps rotating)
    /// body: Simpson's rule over 32 panels.
    fn body_displacement(&self, algorithm: Algorithm, dt: f64) -> Vector3<f64> {
        const PANELS: usize = 32;
        let body_velocity = self.orientation.transpose() * self.velocity;
        let acceleration = if algorithm.accelerates() { self.acceleration } else { Vector3::zeros() };
        let rotating = algorithm.rotates();
        let integrand = |s: f64| {
            let turned = if rotating { self.orientation * self.turn(s) } else { self.orientation };
            turned * (body_velocity + acceleration * s)
        };
        let h = dt / PANELS as f64;
        let mut sum = integrand(0.0) + integrand(dt);
        for panel in 1..PANELS {
            let weight = if panel % 2 == 1 { 4.0 } else { 2.0 };
            sum += integrand(panel as f64 * h) * weight;
        }
        sum * (h / 3.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn turning() -> Kinematics {
        Kinematics {
            position: Vector3::new(100.0, 200.0, 300.0),
            orientation: Matrix3::identity(),
            velocity: Vector3::new(2.0, 0.0, 0.0),
            acceleration: Vector3::new(0.0, 0.1, 0.0),
            angular_velocity: Vector3::new(0.0, 0.0, 0.2),
        }
    }

    #[test]
    fn numbers_round_trip_and_zero_is_other() {
        for number in 1..=9 {
            assert_eq!(Algorithm::from_number(number).unwrap().number(), number);
        }
        assert_eq!(Algorithm::from_number(0), None);
        assert_eq!(Algorithm::from_number(10), None);
    }

    #[test]
    fn world_algorithms_follow_their_closed_forms() {
        let k = turning();
        let (p, o) = k.reckon(Algorithm::Fpw, 5.0);
        assert_eq!((p, o), (Vector3::new(110.0, 200.0, 300.0), Matrix3::identity()));
        let (p, o) = k.reckon(Algorithm::Rvw, 5.0);
        assert!((p - Vector3::new(110.0, 201.25, 300.0)).norm() < 1e-12);
        assert!((o[(1, 0)] - 1.0f64.sin()).abs() < 1e-12, "yawed by 0.2 rad/s × 5 s");
        assert_eq!(k.reckon(Algorithm::Static, 5.0).0, k.position);
        assert_eq!(k.reckon(Algorithm::Rvw, f64::NAN).0, k.position);
    }

    #[test]
    fn a_body_axis_turn_runs_on_the_circle_it_describes() {
        // 2 m/s at 0.2 rad/s: a circle of radius 10 m; after half a turn the body is 20 m across.
        let k = Kinematics { acceleration: Vector3::zeros(), ..turning() };
        let (p, o) = k.reckon(Algorithm::Rpb, std::f64::consts::PI / 0.2);
        assert!((p - Vector3::new(100.0, 220.0, 300.0)).norm() < 1e-4, "{p}");
        assert!((o[(0, 0)] + 1.0).abs() < 1e-12);
        let (straight, _) = k.reckon(Algorithm::Fpb, 5.0);
        assert!((straight - k.reckon(Algorithm::Fpw, 5.0).0).norm() < 1e-9);
    }
}
