//! Stewart-platform kinematics: leg lengths from a pose (inverse, closed form) and a pose from
//! leg lengths (forward, Newton's method), with the stroke and joint-angle checks.
//!
//! Frames follow the simulation's body axes (x forward, y starboard, z down). The base joints
//! lie in the base frame, the platform joints in the platform frame; at neutral the platform
//! origin is `home_height_m` above the base origin. A pose is surge, sway, heave (m; heave
//! positive down) and roll, pitch, yaw (degrees), rotation R = Rz(ψ)Ry(θ)Rx(φ). Leg i is
//! qᵢ = T + R pᵢ − bᵢ, its length |qᵢ|.

use nalgebra::{Matrix6, Vector3, Vector6};

use super::washout::Pose;
use crate::sim::rigid_body;

/// A hexapod's geometry and limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Platform {
    /// Base joint positions, base frame, m.
    pub base: [Vector3<f64>; 6],
    /// Platform joint positions, platform frame, m.
    pub platform: [Vector3<f64>; 6],
    /// Height of the platform origin above the base origin at neutral, m.
    pub home_height_m: f64,
    /// Shortest leg, m.
    pub leg_min_m: f64,
    /// Longest leg, m.
    pub leg_max_m: f64,
    /// Largest angle between a leg and the base normal, degrees (universal-joint limit).
    pub joint_angle_max_deg: f64,
    /// Largest leg (actuator) speed, m/s, when the actuators have one.
    pub leg_velocity_max_m_s: Option<f64>,
}

/// Why a pose cannot be reached.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Limit {
    /// Leg `leg` would be shorter than its minimum.
    TooShort {
        /// The leg, 0..6.
        leg: usize,
    },
    /// Leg `leg` would be longer than its maximum.
    TooLong {
        /// The leg, 0..6.
        leg: usize,
    },
    /// Leg `leg` would lean beyond its joint's angle.
    JointAngle {
        /// The leg, 0..6.
        leg: usize,
    },
    /// The pose is not finite.
    NotFinite,
}

impl Platform {
    /// A symmetric hexapod: joints in pairs on circles, `separation_deg` apart within a pair,
    /// the base pairs centred at 0°, 120°, 240° and the platform pairs at 60°, 180°, 300°; each
    /// base joint's leg goes to the nearest joint of the neighbouring platform pair.
    pub fn symmetric(
        base_radius_m: f64,
        platform_radius_m: f64,
        separation_deg: f64,
        home_height_m: f64,
        stroke: (f64, f64),
        joint_angle_max_deg: f64,
    ) -> Platform {
        let circle = |radius: f64, centre_deg: f64, offset_deg: f64| {
            let a = (centre_deg + offset_deg).to_radians();
            Vector3::new(radius * a.cos(), radius * a.sin(), 0.0)
        };
        let half = separation_deg / 2.0;
        let pair = |i: usize| 120.0 * (i / 2) as f64;
        let base =
            std::array::from_fn(|i| circle(base_radius_m, pair(i), if i % 2 == 0 { -half } else { half }));
        let platform = std::array::from_fn(|i| {
            circle(platform_radius_m, pair(i), if i % 2 == 0 { half - 60.0 } else { 60.0 - half })
        });
        Platform {
            base,
            platform,
            home_height_m,
            leg_min_m: stroke.0,
            leg_max_m: stroke.1,
            joint_angle_max_deg,
            leg_velocity_max_m_s: None,
        }
    }

    fn legs(&self, pose: &Pose) -> [Vector3<f64>; 6] {
        let rot = rigid_body::rotation(pose[3].to_radians(), pose[4].to_radians(), pose[5].to_radians());
        let t = Vector3::new(pose[0], pose[1], pose[2] - self.home_height_m);
        std::array::from_fn(|i| t + rot * self.platform[i] - self.base[i])
    }

    /// Leg lengths for a pose (inverse kinematics).
    pub fn leg_lengths(&self, pose: &Pose) -> [f64; 6] {
        self.legs(pose).map(|q| q.norm())
    }

    /// The first limit a pose breaks, if any.
    pub fn check(&self, pose: &Pose) -> Option<Limit> {
        if pose.iter().any(|v| !v.is_finite()) {
            return Some(Limit::NotFinite);
        }
        let cos_max = self.joint_angle_max_deg.to_radians().cos();
        for (leg, q) in self.legs(pose).iter().enumerate() {
            let length = q.norm();
            if length < self.leg_min_m {
                return Some(Limit::TooShort { leg });
            }
            if length > self.leg_max_m {
                return Some(Limit::TooLong { leg });
            }
            if q[2].abs() / length < cos_max {
                return Some(Limit::JointAngle { leg });
            }
        }
        None
    }

    /// ∂lᵢ/∂poseⱼ (m per m, m per degree) by central differences.
    pub fn jacobian(&self, pose: &Pose) -> Matrix6<f64> {
        let mut jacobian = Matrix6::zeros();
        for j in 0..6 {
            let step = if j < 3 { 1e-6 } else { 1e-4 };
            let (mut plus, mut minus) = (*pose, *pose);
            plus[j] += step;
            minus[j] -= step;
            let (lp, lm) = (self.leg_lengths(&plus), self.leg_lengths(&minus));
            for i in 0..6 {
                jacobian[(i, j)] = (lp[i] - lm[i]) / (2.0 * step);
            }
        }
        jacobian
    }

    /// The fastest any leg can move at `pose` when each axis moves at most `axis_speed`
    /// (m/s, deg/s): maxᵢ Σⱼ |∂lᵢ/∂poseⱼ|·vⱼ.
    pub fn leg_speed_bound(&self, pose: &Pose, axis_speed: &[f64; 6]) -> f64 {
        let jacobian = self.jacobian(pose);
        (0..6)
            .map(|i| (0..6).map(|j| jacobian[(i, j)].abs() * axis_speed[j]).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// The pose with these leg lengths nearest `guess` (forward kinematics), by Newton's method
    /// on a finite-difference Jacobian; `None` if it does not converge.
    pub fn pose_for(&self, lengths: &[f64; 6], guess: &Pose) -> Option<Pose> {
        let mut pose = *guess;
        for _ in 0..50 {
            let residual =
                Vector6::from_iterator(self.leg_lengths(&pose).iter().zip(lengths).map(|(l, want)| l - want));
            if residual.norm() < 1e-13 {
                return Some(pose);
            }
            let jacobian = self.jacobian(&pose);
            let delta = jacobian.lu().solve(&residual)?;
            for j in 0..6 {
                pose[j] -= delta[j];
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn platform() -> Platform {
        Platform::symmetric(1.5, 1.0, 20.0, 1.6, (1.3, 2.2), 60.0)
    }

    #[test]
    fn neutral_legs_are_equal_and_within_stroke() {
        let p = platform();
        let legs = p.leg_lengths(&[0.0; 6]);
        assert!(legs.iter().all(|l| (l - legs[0]).abs() < 1e-12), "{legs:?}");
        assert_eq!(p.check(&[0.0; 6]), None);
    }

    #[test]
    fn inverse_then_forward_kinematics_round_trips_within_a_nanometre() {
        let p = platform();
        let poses = [
            [0.1, -0.05, 0.03, 5.0, -4.0, 8.0],
            [-0.15, 0.1, -0.08, -10.0, 7.0, -12.0],
            [0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
        ];
        for pose in poses {
            assert_eq!(p.check(&pose), None, "{pose:?} reachable");
            let back = p.pose_for(&p.leg_lengths(&pose), &[0.0; 6]).unwrap();
            for j in 0..3 {
                assert!((back[j] - pose[j]).abs() < 1e-9, "{pose:?} → {back:?}");
            }
            for j in 3..6 {
                assert!((back[j] - pose[j]).to_radians().abs() * 1.6 < 1e-9, "{pose:?} → {back:?}");
            }
        }
    }

    #[test]
    fn out_of_stroke_poses_are_refused_with_the_leg() {
        let p = platform();
        assert!(matches!(p.check(&[0.0, 0.0, -1.0, 0.0, 0.0, 0.0]), Some(Limit::TooLong { .. })));
        assert!(matches!(p.check(&[0.0, 0.0, 0.9, 0.0, 0.0, 0.0]), Some(Limit::TooShort { .. })));
        assert_eq!(p.check(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]), Some(Limit::NotFinite));
    }
}
