//! When the own vehicle needs a new Entity State PDU (IEEE 1278.1 §5.3.2.2.2, "Issuance"): the
//! exercise reckons it from the last PDU, so one is due when that reckoning strays past the
//! position or orientation threshold, when the appearance changes (frozen, deactivated), and at
//! least every heartbeat. Pure: times come in as seconds of the rig's own clock.

use super::dead_reckoning::{Algorithm, Kinematics};
use super::geodesy::angle_between;

/// The issuance thresholds (IEEE 1278.1's defaults: 1 m, 3°, 5 s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thresholds {
    /// Largest error of the reckoned position, m.
    pub position_m: f64,
    /// Largest error of the reckoned orientation, rad.
    pub orientation_rad: f64,
    /// Longest time between two PDUs, s.
    pub heartbeat_s: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds { position_m: 1.0, orientation_rad: 3f64.to_radians(), heartbeat_s: 5.0 }
    }
}

/// What the appearance record tells the exercise beyond the motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Appearance {
    /// Frozen: the simulation holds it; receivers must not reckon it on.
    pub frozen: bool,
    /// Deactivated: it leaves the exercise.
    pub deactivated: bool,
}

/// Why a PDU goes out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reason {
    /// The first of the session.
    First,
    /// The heartbeat interval passed.
    Heartbeat,
    /// The reckoned position strayed past its threshold.
    Position,
    /// The reckoned orientation strayed past its threshold.
    Orientation,
    /// The appearance changed.
    Appearance,
}

impl Reason {
    /// Every reason, in the order of [`Publisher::counts`].
    pub const ALL: [Reason; 5] =
        [Reason::First, Reason::Heartbeat, Reason::Position, Reason::Orientation, Reason::Appearance];
}

/// The last PDU sent, as the exercise holds it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sent {
    kinematics: Kinematics,
    algorithm: Algorithm,
    appearance: Appearance,
    at_s: f64,
}

/// Decides, from the truth and the last PDU sent, when the next one is due.
#[derive(Clone, Debug, PartialEq)]
pub struct Publisher {
    thresholds: Thresholds,
    last: Option<Sent>,
    counts: [u64; 5],
}

impl Publisher {
    /// A publisher that has sent nothing yet.
    pub fn new(thresholds: Thresholds) -> Publisher {
        Publisher { thresholds, last: None, counts: [0; 5] }
    }

    /// Why a PDU is due at `now_s` for the vehicle's true `kinematics` and `appearance`, if one is.
    pub fn due(&self, now_s: f64, kinematics: &Kinematics, appearance: Appearance) -> Option<Reason> {
        let Some(last) = &self.last else { return Some(Reason::First) };
        if appearance != last.appearance {
            return Some(Reason::Appearance);
        }
        let elapsed = now_s - last.at_s;
        let (position, orientation) = last.kinematics.reckon(last.algorithm, elapsed);
        if (position - kinematics.position).norm() > self.thresholds.position_m {
            return Some(Reason::Position);
        }
        if angle_between(&orientation, &kinematics.orientation) > self.thresholds.orientation_rad {
            return Some(Reason::Orientation);
        }
        (elapsed >= self.thresholds.heartbeat_s).then_some(Reason::Heartbeat)
    }

    /// Notes that a PDU went out at `now_s` for `reason`, saying `kinematics` by `algorithm`.
    pub fn sent(
        &mut self,
        now_s: f64,
        reason: Reason,
        kinematics: Kinematics,
        algorithm: Algorithm,
        appearance: Appearance,
    ) {
        self.last = Some(Sent { kinematics, algorithm, appearance, at_s: now_s });
        let index = Reason::ALL.iter().position(|r| *r == reason).unwrap_or(0);
        self.counts[index] += 1;
    }

    /// PDUs sent for each reason, in the order of [`Reason::ALL`].
    pub fn counts(&self) -> [u64; 5] {
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Matrix3, Rotation3, Vector3};

    use super::*;

    fn moving(x: f64, yaw: f64) -> Kinematics {
        Kinematics {
            position: Vector3::new(x, 0.0, 0.0),
            orientation: Rotation3::from_euler_angles(0.0, 0.0, yaw).into_inner(),
            velocity: Vector3::new(2.0, 0.0, 0.0),
            ..Kinematics::at_rest(Vector3::zeros(), Matrix3::identity())
        }
    }

    #[test]
    fn a_steady_vehicle_goes_out_at_the_heartbeat_only() {
        let mut publisher = Publisher::new(Thresholds::default());
        let mut sent = Vec::new();
        for step in 0..=1200 {
            let t = f64::from(step) * 0.01;
            let truth = moving(2.0 * t, 0.0);
            if let Some(reason) = publisher.due(t, &truth, Appearance::default()) {
                publisher.sent(t, reason, truth, Algorithm::Rvw, Appearance::default());
                sent.push((step, reason));
            }
        }
        assert_eq!(sent, [(0, Reason::First), (500, Reason::Heartbeat), (1000, Reason::Heartbeat)]);
    }

    #[test]
    fn a_change_the_reckoning_misses_goes_out_at_its_threshold() {
        let mut publisher = Publisher::new(Thresholds::default());
        let start = moving(0.0, 0.0);
        publisher.sent(0.0, Reason::First, start, Algorithm::Rvw, Appearance::default());
        // Stopped dead: the reckoning runs on at 2 m/s and is 1 m out after half a second.
        let stopped = Kinematics { velocity: Vector3::zeros(), ..start };
        assert_eq!(publisher.due(0.5, &stopped, Appearance::default()), None);
        assert_eq!(publisher.due(0.51, &stopped, Appearance::default()), Some(Reason::Position));
        let turned = moving(0.2, 3.1f64.to_radians());
        assert_eq!(publisher.due(0.1, &turned, Appearance::default()), Some(Reason::Orientation));
        let frozen = Appearance { frozen: true, ..Appearance::default() };
        assert_eq!(publisher.due(0.1, &moving(0.2, 0.0), frozen), Some(Reason::Appearance));
    }
}
