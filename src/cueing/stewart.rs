//! Stewart-platform kinematics: leg lengths and actuator positions from a pose (inverse, closed
//! form) and a pose from leg lengths (forward, Newton's method), with the stroke, joint-angle
//! and crank checks. Actuators are linear legs or rotary cranks.
//!
//! Frames follow the simulation's body axes (x forward, y starboard, z down). The base joints
//! lie in the base frame, the platform joints in the platform frame; at neutral the platform
//! origin is `home_height_m` above the base origin. A pose is surge, sway, heave (m; heave
//! positive down) and roll, pitch, yaw (degrees), rotation R = Rz(ψ)Ry(θ)Rx(φ). Leg i is
//! qᵢ = T + R pᵢ − bᵢ, its length |qᵢ|.
//!
//! A rotary actuator is a crank of length a at bᵢ turning in the vertical plane at angle βᵢ
//! (from x towards y), joined to pᵢ by a rod of length s. With the crank at angle α above the
//! horizontal its tip is hᵢ = a(cos α cos βᵢ, cos α sin βᵢ, −sin α) (z down), and |qᵢ − hᵢ| = s
//! gives M sin α + N cos α = L with L = |qᵢ|² + a² − s², M = 2a·(−q_z), N = 2a(cos βᵢ q_x +
//! sin βᵢ q_y): α = asin(L / √(M² + N²)) − atan2(N, M) (Eisele's closed form, derived again
//! here); no solution when |L| > √(M² + N²).

use nalgebra::{Matrix3, Vector3, Vector6};

use super::washout::Pose;
use crate::dynamics::rigid_body::EulerTrig;

/// The sines and cosines of a pose's roll, pitch and yaw (degrees).
pub(super) fn pose_trig(pose: &Pose) -> EulerTrig {
    EulerTrig::of(pose[3].to_radians(), pose[4].to_radians(), pose[5].to_radians())
}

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
    /// Largest angle between a leg (a rod, for cranks) and the base normal, degrees.
    pub joint_angle_max_deg: f64,
    /// What drives the legs.
    pub actuator: Actuator,
    /// Largest actuator speed, when the actuators have one: m/s for linear legs, deg/s for cranks.
    pub actuator_speed_max: Option<f64>,
}

/// What drives a leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Actuator {
    /// A linear actuator; its position is the leg's extension beyond `leg_min_m`, m.
    Linear,
    /// A rotary crank with a rod; its position is the crank angle above horizontal, degrees.
    Rotary(Crank),
}

/// A rotary actuator's geometry and travel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crank {
    /// Crank (horn) length a, m.
    pub arm_m: f64,
    /// Rod length s, m.
    pub rod_m: f64,
    /// Largest crank angle either way from horizontal, degrees.
    pub angle_max_deg: f64,
    /// Each crank's plane βᵢ, degrees from x towards y.
    pub planes_deg: [f64; 6],
}

impl Crank {
    /// Crank planes tangent to the base circle, the two cranks of a pair turning away from
    /// each other: βᵢ = θᵢ ∓ 90° for the first and second joint of a pair.
    pub fn tangent_planes(base: &[Vector3<f64>; 6]) -> [f64; 6] {
        std::array::from_fn(|i| {
            let theta = base[i][1].atan2(base[i][0]).to_degrees();
            if i % 2 == 0 { theta - 90.0 } else { theta + 90.0 }
        })
    }

    /// L, M and N of M sin α + N cos α = L for crank `leg` reaching `q`.
    pub(super) fn terms(&self, leg: usize, q: &Vector3<f64>) -> [f64; 3] {
        let (sin, cos) = self.planes_deg[leg].to_radians().sin_cos();
        let a = self.arm_m;
        [
            q.norm_squared() + a * a - self.rod_m * self.rod_m,
            -2.0 * a * q[2],
            2.0 * a * (cos * q[0] + sin * q[1]),
        ]
    }

    /// The crank angle (radians) that puts the rod's end on `q`, and the rod vector; `None`
    /// when no angle does.
    fn solve(&self, leg: usize, q: &Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
        let beta = self.planes_deg[leg].to_radians();
        let [l, m, n] = self.terms(leg, q);
        let reach = m.hypot(n);
        if l.abs() > reach || l.is_nan() {
            return None;
        }
        let alpha = (l / reach).asin() - n.atan2(m);
        let tip = self.arm_m * Vector3::new(alpha.cos() * beta.cos(), alpha.cos() * beta.sin(), -alpha.sin());
        Some((alpha, q - tip))
    }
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
    /// Leg `leg` would lean beyond its base joint's angle (from the base's normal).
    JointAngle {
        /// The leg, 0..6.
        leg: usize,
    },
    /// Leg `leg` would lean beyond its platform joint's angle (from the platform's normal, which
    /// tilts with the pose): a real platform's top joints stop it there too.
    PlatformJointAngle {
        /// The leg, 0..6.
        leg: usize,
    },
    /// Crank `leg`'s rod cannot reach its platform joint at any angle.
    CrankReach {
        /// The leg, 0..6.
        leg: usize,
    },
    /// Crank `leg` would turn beyond its angle limit.
    CrankAngle {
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
            actuator: Actuator::Linear,
            actuator_speed_max: None,
        }
    }

    /// The same platform driven by cranks in planes tangent to the base circle.
    pub fn with_cranks(self, arm_m: f64, rod_m: f64, angle_max_deg: f64) -> Platform {
        let planes_deg = Crank::tangent_planes(&self.base);
        Platform { actuator: Actuator::Rotary(Crank { arm_m, rod_m, angle_max_deg, planes_deg }), ..self }
    }

    /// The leg vectors qᵢ = T + R pᵢ − bᵢ, base frame, m.
    pub fn leg_vectors(&self, pose: &Pose) -> [Vector3<f64>; 6] {
        self.legs_at(pose, &pose_trig(pose).rotation())
    }

    /// The leg vectors for `pose`, whose rotation R is `rotation`.
    pub(super) fn legs_at(&self, pose: &Pose, rotation: &Matrix3<f64>) -> [Vector3<f64>; 6] {
        let t = Vector3::new(pose[0], pose[1], pose[2] - self.home_height_m);
        std::array::from_fn(|i| t + rotation * self.platform[i] - self.base[i])
    }

    /// Leg lengths for a pose (inverse kinematics).
    pub fn leg_lengths(&self, pose: &Pose) -> [f64; 6] {
        self.leg_vectors(pose).map(|q| q.norm())
    }

    /// Actuator positions for a pose: leg extension beyond `leg_min_m` (m) or crank angle (deg).
    /// A crank that cannot reach reads the nearest angle it has (the pose fails [`Platform::check`]).
    pub fn actuator_positions(&self, pose: &Pose) -> [f64; 6] {
        let legs = self.leg_vectors(pose);
        std::array::from_fn(|leg| match &self.actuator {
            Actuator::Linear => legs[leg].norm() - self.leg_min_m,
            Actuator::Rotary(crank) => crank.solve(leg, &legs[leg]).map_or_else(
                || if legs[leg].norm() > crank.rod_m { 0.0 } else { -crank.angle_max_deg },
                |(alpha, _)| alpha.to_degrees(),
            ),
        })
    }

    /// The first limit a pose breaks, if any.
    pub fn check(&self, pose: &Pose) -> Option<Limit> {
        if pose.iter().any(|v| !v.is_finite()) {
            return Some(Limit::NotFinite);
        }
        let rotation = pose_trig(pose).rotation();
        self.check_legs(&self.legs_at(pose, &rotation), &rotation)
    }

    /// The first limit these leg vectors (of a finite pose whose rotation is `rotation`) break,
    /// if any: stroke, crank, and the joint angle at both ends of every leg (the base's normal is
    /// the base frame's z, the platform's is R's third column).
    pub(super) fn check_legs(&self, legs: &[Vector3<f64>; 6], rotation: &Matrix3<f64>) -> Option<Limit> {
        let cos_max = self.joint_angle_max_deg.to_radians().cos();
        let platform_normal = rotation.column(2).into_owned();
        for (leg, q) in legs.iter().enumerate() {
            let length = q.norm();
            if length < self.leg_min_m {
                return Some(Limit::TooShort { leg });
            }
            if length > self.leg_max_m {
                return Some(Limit::TooLong { leg });
            }
            let strut = match &self.actuator {
                Actuator::Linear => *q,
                Actuator::Rotary(crank) => {
                    let Some((alpha, rod)) = crank.solve(leg, q) else {
                        return Some(Limit::CrankReach { leg });
                    };
                    if alpha.to_degrees().abs() > crank.angle_max_deg {
                        return Some(Limit::CrankAngle { leg });
                    }
                    rod
                }
            };
            if strut[2].abs() / strut.norm() < cos_max {
                return Some(Limit::JointAngle { leg });
            }
            if strut.dot(&platform_normal).abs() / strut.norm() < cos_max {
                return Some(Limit::PlatformJointAngle { leg });
            }
        }
        None
    }

    /// The pose with these leg lengths nearest `guess` (forward kinematics), by Newton's method
    /// on the leg lengths' Jacobian; `None` if it does not converge.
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

    /// A rotary platform: 0.1 m cranks and 0.6 m rods, crank planes tangent to the base circle.
    fn rotary() -> (Platform, Crank) {
        let platform =
            Platform::symmetric(0.4, 0.35, 20.0, 0.55, (0.0, 1.0), 70.0).with_cranks(0.1, 0.6, 80.0);
        let Actuator::Rotary(crank) = platform.actuator else { unreachable!("with_cranks gives cranks") };
        (platform, crank)
    }

    #[test]
    fn crank_angles_put_every_rod_end_on_its_platform_joint() {
        let (platform, crank) = rotary();
        let poses = [[0.0; 6], [0.03, -0.02, 0.02, 4.0, -3.0, 6.0], [-0.04, 0.03, -0.03, -5.0, 5.0, -8.0]];
        for pose in poses {
            assert_eq!(platform.check(&pose), None, "{pose:?} reachable");
            let angles = platform.actuator_positions(&pose);
            for (leg, q) in platform.leg_vectors(&pose).iter().enumerate() {
                let (alpha, beta) = (angles[leg].to_radians(), crank.planes_deg[leg].to_radians());
                let tip = crank.arm_m
                    * Vector3::new(alpha.cos() * beta.cos(), alpha.cos() * beta.sin(), -alpha.sin());
                let rod = (q - tip).norm();
                assert!((rod - crank.rod_m).abs() < 1e-12, "leg {leg} of {pose:?}: rod {rod}");
                assert!(angles[leg].abs() < 45.0, "the near solution: {angles:?}");
            }
        }
    }

    #[test]
    fn cranks_refuse_poses_out_of_reach_or_past_their_angle() {
        let (platform, _) = rotary();
        assert!(matches!(platform.check(&[0.0, 0.0, -0.3, 0.0, 0.0, 0.0]), Some(Limit::CrankReach { .. })));
        let steep = Platform {
            actuator: match platform.actuator {
                Actuator::Rotary(crank) => Actuator::Rotary(Crank { angle_max_deg: 5.0, ..crank }),
                Actuator::Linear => unreachable!("rotary"),
            },
            ..platform
        };
        assert!(matches!(steep.check(&[0.0, 0.0, -0.05, 0.0, 0.0, 0.0]), Some(Limit::CrankAngle { .. })));
    }

    #[test]
    fn out_of_stroke_poses_are_refused_with_the_leg() {
        let p = platform();
        assert!(matches!(p.check(&[0.0, 0.0, -1.0, 0.0, 0.0, 0.0]), Some(Limit::TooLong { .. })));
        assert!(matches!(p.check(&[0.0, 0.0, 0.9, 0.0, 0.0, 0.0]), Some(Limit::TooShort { .. })));
        assert_eq!(p.check(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]), Some(Limit::NotFinite));
    }

    fn angle_deg(v: &Vector3<f64>) -> f64 {
        v[1].atan2(v[0]).to_degrees().rem_euclid(360.0)
    }

    /// Base pairs centred at 0°, 120°, 240°, platform pairs at 60°, 180°, 300°, each base joint's
    /// leg to the nearest joint of the neighbouring platform pair: with 20° within a pair, base
    /// joints at −10°, 10°, 110°, 130°, 230°, 250° and their platform joints at 310°, 50°, 70°,
    /// 170°, 190°, 290°.
    #[test]
    fn the_symmetric_joints_sit_in_pairs_at_their_documented_angles() {
        let p = platform();
        let base = [350.0, 10.0, 110.0, 130.0, 230.0, 250.0];
        let top = [310.0, 50.0, 70.0, 170.0, 190.0, 290.0];
        for leg in 0..6 {
            let (b, t) = (&p.base[leg], &p.platform[leg]);
            assert!((angle_deg(b) - base[leg]).abs() < 1e-9, "base {leg}: {b:?}");
            assert!((angle_deg(t) - top[leg]).abs() < 1e-9, "platform {leg}: {t:?}");
            assert!((b.norm() - 1.5).abs() < 1e-12 && b[2] == 0.0, "base {leg} on its circle: {b:?}");
            assert!((t.norm() - 1.0).abs() < 1e-12 && t[2] == 0.0, "platform {leg} on its circle: {t:?}");
        }
    }

    #[test]
    fn a_leg_exactly_at_its_stroke_ends_is_within_them_and_its_position_is_its_extension() {
        let legs = platform().leg_lengths(&[0.0; 6]);
        let shortest = legs.iter().copied().fold(f64::INFINITY, f64::min);
        let longest = legs.iter().copied().fold(0.0, f64::max);
        let exact = Platform { leg_min_m: shortest, leg_max_m: longest, ..platform() };
        assert_eq!(exact.check(&[0.0; 6]), None);
        let positions = platform().actuator_positions(&[0.0; 6]);
        assert!(positions.iter().zip(legs).all(|(x, l)| *x == l - 1.3), "{positions:?}");
    }

    /// At neutral every leg leans from the base normal by the same angle; a joint that allows a
    /// hundredth of a degree less refuses neutral, one that allows a hundredth more accepts it.
    #[test]
    fn a_leg_leaning_past_its_joint_angle_is_refused() {
        let q = platform().leg_vectors(&[0.0; 6])[0];
        let lean = (q[2].abs() / q.norm()).acos().to_degrees();
        assert!((20.0..60.0).contains(&lean), "a leaning leg: {lean}°");
        let tight = Platform { joint_angle_max_deg: lean - 0.01, ..platform() };
        let loose = Platform { joint_angle_max_deg: lean + 0.01, ..platform() };
        assert!(matches!(tight.check(&[0.0; 6]), Some(Limit::JointAngle { leg: 0 })));
        assert_eq!(loose.check(&[0.0; 6]), None);
    }

    /// A platform tilted far enough leans its legs past the joint angle at the platform's end
    /// before the base's: the top joint is checked against the tilted platform's normal.
    #[test]
    fn a_leg_leaning_past_its_platform_joint_is_refused_where_its_base_joint_is_not() {
        let platform = Platform::symmetric(1.5, 1.0, 20.0, 1.6, (1.0, 2.9), 50.0);
        let pitched = [0.0, 0.0, 0.0, 0.0, 25.0, 0.0];
        let Some(Limit::PlatformJointAngle { leg }) = platform.check(&pitched) else {
            panic!("{:?}", platform.check(&pitched))
        };
        let rotation = pose_trig(&pitched).rotation();
        let legs = platform.legs_at(&pitched, &rotation);
        let lean =
            |q: &Vector3<f64>, normal: &Vector3<f64>| (q.dot(normal).abs() / q.norm()).acos().to_degrees();
        assert!(lean(&legs[leg], &Vector3::z()) < platform.joint_angle_max_deg, "fine at the base");
        assert!(
            lean(&legs[leg], &rotation.column(2).into_owned()) > platform.joint_angle_max_deg,
            "past it on top"
        );
    }

    /// The rod a crank solution gives runs from the crank's tip to the platform joint: the tip
    /// it leaves is an arm's length from the base joint, in the crank's plane, at the crank's
    /// angle, and the rod is a rod's length. The joint-angle check of cranks is made on it.
    #[test]
    fn a_crank_solution_gives_the_rod_from_the_crank_tip_to_the_joint() {
        let (platform, crank) = rotary();
        let pose = [0.03, -0.02, 0.02, 4.0, -3.0, 6.0];
        for (leg, q) in platform.leg_vectors(&pose).iter().enumerate() {
            let (alpha, rod) = crank.solve(leg, q).expect("reachable");
            let tip = q - rod;
            let beta = crank.planes_deg[leg].to_radians();
            let plane_normal = Vector3::new(-beta.sin(), beta.cos(), 0.0);
            assert!((tip.norm() - crank.arm_m).abs() < 1e-12, "leg {leg}: arm {}", tip.norm());
            assert!(tip.dot(&plane_normal).abs() < 1e-12, "leg {leg}: tip {tip:?} off its plane");
            assert!((-tip[2] / crank.arm_m - alpha.sin()).abs() < 1e-12, "leg {leg}: tip {tip:?} at {alpha}");
            assert!((rod.norm() - crank.rod_m).abs() < 1e-12, "leg {leg}: rod {}", rod.norm());
        }
    }

    /// A crank that cannot reach its joint reads the nearest angle it has: horizontal (0°, its
    /// farthest reach) when the joint is beyond it, its lowest angle when the joint is too near.
    #[test]
    fn a_crank_out_of_reach_reads_its_nearest_angle() {
        let (platform, crank) = rotary();
        let far = [0.0, 0.0, -0.3, 0.0, 0.0, 0.0];
        let near = [0.0, 0.0, 0.45, 0.0, 0.0, 0.0];
        let out_of_reach = |pose: &Pose| {
            platform.leg_vectors(pose).iter().enumerate().all(|(leg, q)| crank.solve(leg, q).is_none())
        };
        assert!(out_of_reach(&far) && platform.leg_lengths(&far).iter().all(|l| *l > crank.rod_m));
        assert!(out_of_reach(&near) && platform.leg_lengths(&near).iter().all(|l| *l < crank.rod_m));
        assert_eq!(platform.actuator_positions(&far), [0.0; 6]);
        assert_eq!(platform.actuator_positions(&near), [-crank.angle_max_deg; 6]);
    }
}
