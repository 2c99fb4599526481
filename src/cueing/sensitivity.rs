//! How fast each Stewart actuator moves with the pose: the first and second derivatives of
//! the actuator positions with respect to the six pose axes, in closed form, and the speed and
//! acceleration bounds a profile's axis limits are checked against.
//!
//! Leg i is qᵢ = T + R pᵢ − bᵢ. Its derivatives are Qⱼ = ∂qᵢ/∂poseⱼ (the unit vector of a
//! translation; ∂R/∂angle · pᵢ for a rotation) and Qⱼₖ = ∂²R/∂angleⱼ∂angleₖ · pᵢ (zero when
//! either axis is a translation), with R = Rz(ψ)Ry(θ)Rx(φ) and each factor differentiated by
//! Rodrigues' form, R(a) = P + cos a (I − P) + sin a [e]× (P the projection on the axis e,
//! [e]× its cross-product matrix), whose derivatives swap cos and sin and drop P. An actuator position a(q) has a
//! gradient g and Hessian H in q, so ∂a/∂poseⱼ = g·Qⱼ and ∂²a/∂poseⱼ∂poseₖ = Qⱼᵀ H Qₖ + g·Qⱼₖ.
//!
//! - a linear leg, a = |q| − l_min: g = q̂, H = (I − q̂q̂ᵀ)/|q|.
//! - a crank, α = asin(L/ρ) − atan2(N, M) with ρ = √(M² + N²) (see [`super::stewart`]): L, M and
//!   N are linear or quadratic in q (∇L = 2q, ∇²L = 2I; M and N linear), so g and H follow by
//!   the chain rule through (L, M, N).
//!
//! Angles are in degrees, as in a pose, so derivatives are per metre and per degree. No
//! allocation; one sine and cosine per pose axis and one asin and atan2 per crank. The bounds
//! over the envelope take each pose's sines, cosines and leg vectors once, for the reachability
//! test and the derivatives both, and bound the motion block by block (translations,
//! rotations) without assembling the 6×6 Hessian.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::envelope::{AxisLimits, box_corners, box_samples};
use super::stewart::{Actuator, Crank, Platform, pose_trig};
use super::washout::Pose;
use crate::dynamics::rigid_body::EulerTrig;

/// One actuator's rate of change at a pose: ∂a/∂poseⱼ and ∂²a/∂poseⱼ∂poseₖ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensitivity {
    /// ∂a/∂poseⱼ (m or degrees, per m or per degree).
    pub gradient: Vector6<f64>,
    /// ∂²a/∂poseⱼ∂poseₖ, symmetric.
    pub hessian: Matrix6<f64>,
}

/// The largest actuator speed and acceleration found, in the actuator's units.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorMotion {
    /// m/s for linear legs, deg/s for cranks.
    pub speed: f64,
    /// m/s² for linear legs, deg/s² for cranks.
    pub acceleration: f64,
}

/// The derivatives of R = Rz(ψ)Ry(θ)Rx(φ) with respect to roll, pitch and yaw, per degree.
struct RotationDerivatives {
    first: [Matrix3<f64>; 3],
    second: [[Matrix3<f64>; 3]; 3],
}

/// R_axis(a), ∂R/∂a and ∂²R/∂a² for a rotation about body axis `axis` by the angle whose sine
/// and cosine are `(s, c)`.
fn elementary(axis: usize, (s, c): (f64, f64)) -> [Matrix3<f64>; 3] {
    [about(axis, 1.0, c, s), about(axis, 0.0, -s, c), about(axis, 0.0, -c, -s)]
}

/// A matrix of the form P·`fixed` + (I − P)·`c` + [e]×·`s` for body axis e.
fn about(axis: usize, fixed: f64, c: f64, s: f64) -> Matrix3<f64> {
    match axis {
        0 => Matrix3::new(fixed, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
        1 => Matrix3::new(c, 0.0, s, 0.0, fixed, 0.0, -s, 0.0, c),
        _ => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, fixed),
    }
}

/// R's derivatives at the attitude whose sines and cosines are `trig`: each a product of the
/// three elementary rotations with the axes differentiated once or twice.
fn rotation_derivatives(trig: &EulerTrig) -> RotationDerivatives {
    let [x, dx, ddx] = elementary(0, trig.roll);
    let [y, dy, ddy] = elementary(1, trig.pitch);
    let [z, dz, ddz] = elementary(2, trig.yaw);
    let (zy, z_dy, dz_y) = (z * y, z * dy, dz * y);
    let per_degree = PI / 180.0;
    let squared = per_degree * per_degree;
    let roll_pitch = z_dy * dx * squared;
    let roll_yaw = dz_y * dx * squared;
    let pitch_yaw = dz * dy * x * squared;
    RotationDerivatives {
        first: [zy * dx * per_degree, z_dy * x * per_degree, dz_y * x * per_degree],
        second: [
            [zy * ddx * squared, roll_pitch, roll_yaw],
            [roll_pitch, z * ddy * x * squared, pitch_yaw],
            [roll_yaw, pitch_yaw, ddz * y * x * squared],
        ],
    }
}

/// A position's gradient and Hessian with respect to its leg vector q.
struct LegSpace {
    gradient: Vector3<f64>,
    hessian: Matrix3<f64>,
}

fn linear_leg(q: &Vector3<f64>) -> LegSpace {
    let inverse_length = q.norm().recip();
    let unit = q * inverse_length;
    LegSpace { gradient: unit, hessian: (Matrix3::identity() - unit * unit.transpose()) * inverse_length }
}

/// The crank angle's derivatives (degrees) in q; `None` where no angle reaches q.
fn crank_leg(crank: &Crank, leg: usize, q: &Vector3<f64>) -> Option<LegSpace> {
    let (sb, cb) = crank.planes_deg[leg].to_radians().sin_cos();
    let a = crank.arm_m;
    let [l, m, n] = crank.terms(leg, q);
    let rho2 = m * m + n * n;
    let rho = rho2.sqrt();
    let r = l / rho;
    if r.is_nan() || r.abs() >= 1.0 {
        return None;
    }
    let w = 1.0 / (1.0 - r * r).sqrt();
    let (rho3, rho5) = (rho2 * rho, rho2 * rho2 * rho);
    let r_first = Vector3::new(1.0 / rho, -l * m / rho3, -l * n / rho3);
    let r_second = Matrix3::new(
        0.0,
        -m / rho3,
        -n / rho3,
        -m / rho3,
        -l * (rho2 - 3.0 * m * m) / rho5,
        3.0 * l * m * n / rho5,
        -n / rho3,
        3.0 * l * m * n / rho5,
        -l * (rho2 - 3.0 * n * n) / rho5,
    );
    let rho4 = rho2 * rho2;
    let phi_first = Vector3::new(0.0, -n / rho2, m / rho2);
    let phi_second = Matrix3::new(
        0.0,
        0.0,
        0.0,
        0.0,
        2.0 * m * n / rho4,
        (n * n - m * m) / rho4,
        0.0,
        (n * n - m * m) / rho4,
        -2.0 * m * n / rho4,
    );
    let f_first = r_first * w - phi_first;
    let f_second = r_first * r_first.transpose() * (r * w * w * w) + r_second * w - phi_second;
    let lmn = Matrix3::from_columns(&[
        q * 2.0,
        Vector3::new(0.0, 0.0, -2.0 * a),
        Vector3::new(cb, sb, 0.0) * (2.0 * a),
    ]);
    let degrees = 180.0 / PI;
    Some(LegSpace {
        gradient: lmn * f_first * degrees,
        hessian: (lmn * f_second * lmn.transpose() + Matrix3::identity() * (2.0 * f_first[0])) * degrees,
    })
}

/// One leg's derivatives in pose space by blocks, translations (t) and rotations (r): with
/// Q = [I | Qr], the gradient (g, Qrᵀg) and the Hessian [[H, H Qr], [Qrᵀ H, Qrᵀ H Qr + g·Qⱼₖ]].
struct LegBlocks {
    gradient_t: Vector3<f64>,
    gradient_r: Vector3<f64>,
    hessian_tt: Matrix3<f64>,
    hessian_tr: Matrix3<f64>,
    hessian_rr: Matrix3<f64>,
}

impl LegBlocks {
    fn sensitivity(&self) -> Sensitivity {
        let mut hessian = Matrix6::zeros();
        hessian.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.hessian_tt);
        hessian.fixed_view_mut::<3, 3>(0, 3).copy_from(&self.hessian_tr);
        hessian.fixed_view_mut::<3, 3>(3, 0).copy_from(&self.hessian_tr.transpose());
        hessian.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.hessian_rr);
        let mut gradient = Vector6::zeros();
        gradient.fixed_rows_mut::<3>(0).copy_from(&self.gradient_t);
        gradient.fixed_rows_mut::<3>(3).copy_from(&self.gradient_r);
        Sensitivity { gradient, hessian }
    }

    /// ȧ ≤ Σⱼ |∂a/∂poseⱼ|·ṗⱼ and ä ≤ Σⱼ |∂a/∂poseⱼ|·p̈ⱼ + Σⱼₖ |∂²a/∂poseⱼ∂poseₖ|·ṗⱼṗₖ, block by block.
    fn motion(&self, speed: &[Vector3<f64>; 2], acceleration: &[Vector3<f64>; 2]) -> ActuatorMotion {
        let [vt, vr] = speed;
        let (gt, gr) = (self.gradient_t.abs(), self.gradient_r.abs());
        let quadratic = vt.dot(&(self.hessian_tt.abs() * vt))
            + 2.0 * vt.dot(&(self.hessian_tr.abs() * vr))
            + vr.dot(&(self.hessian_rr.abs() * vr));
        ActuatorMotion {
            speed: gt.dot(vt) + gr.dot(vr),
            acceleration: gt.dot(&acceleration[0]) + gr.dot(&acceleration[1]) + quadratic,
        }
    }
}

/// A pose's six axis rates split into translations and rotations.
fn split(axes: &[f64; 6]) -> [Vector3<f64>; 2] {
    [Vector3::new(axes[0], axes[1], axes[2]), Vector3::new(axes[3], axes[4], axes[5])]
}

impl Platform {
    /// Each actuator's derivatives at `pose`; `None` for a crank that cannot reach its joint.
    pub fn sensitivities(&self, pose: &Pose) -> [Option<Sensitivity>; 6] {
        let trig = pose_trig(pose);
        let mut all = [None; 6];
        self.each_leg(&trig, &self.legs_at(pose, &trig.rotation()), |leg, blocks| {
            all[leg] = Some(blocks.sensitivity())
        });
        all
    }

    /// Hands each reachable actuator's derivatives, at the attitude `trig` with leg vectors
    /// `legs`, to `visit`, in leg order.
    fn each_leg(&self, trig: &EulerTrig, legs: &[Vector3<f64>; 6], mut visit: impl FnMut(usize, &LegBlocks)) {
        let rotation = rotation_derivatives(trig);
        for (leg, q) in legs.iter().enumerate() {
            let local = match &self.actuator {
                Actuator::Linear => Some(linear_leg(q)),
                Actuator::Rotary(crank) => crank_leg(crank, leg, q),
            };
            if let Some(local) = local {
                visit(leg, &self.leg_blocks(&rotation, leg, &local));
            }
        }
    }

    /// ∂lᵢ/∂poseⱼ, the leg lengths' Jacobian (m per m, m per degree), whatever drives the legs.
    pub fn jacobian(&self, pose: &Pose) -> Matrix6<f64> {
        let trig = pose_trig(pose);
        let rotation = rotation_derivatives(&trig);
        let legs = self.legs_at(pose, &trig.rotation());
        let mut jacobian = Matrix6::zeros();
        for (leg, q) in legs.iter().enumerate() {
            let unit = q.normalize();
            let turning = self.rotational_columns(&rotation, leg).transpose() * unit;
            jacobian.fixed_view_mut::<1, 3>(leg, 0).copy_from(&unit.transpose());
            jacobian.fixed_view_mut::<1, 3>(leg, 3).copy_from(&turning.transpose());
        }
        jacobian
    }

    /// How fast and how hard any actuator moves at `pose` (m/s and m/s², or deg/s and deg/s²
    /// for cranks) when each axis moves at most `axis_speed` and accelerates at most
    /// `axis_acceleration` (per s, per s²): ȧᵢ = Σⱼ ∂aᵢ/∂poseⱼ·ṗⱼ and
    /// äᵢ = Σⱼ ∂aᵢ/∂poseⱼ·p̈ⱼ + Σⱼₖ ∂²aᵢ/∂poseⱼ∂poseₖ·ṗⱼṗₖ, each bounded term by term, the
    /// worst actuator taken.
    pub fn actuator_motion(
        &self,
        pose: &Pose,
        axis_speed: &[f64; 6],
        axis_acceleration: &[f64; 6],
    ) -> ActuatorMotion {
        let trig = pose_trig(pose);
        let legs = self.legs_at(pose, &trig.rotation());
        self.motion_at(&trig, &legs, &split(axis_speed), &split(axis_acceleration))
    }

    /// [`Platform::actuator_motion`] at the attitude `trig` with leg vectors `legs`.
    fn motion_at(
        &self,
        trig: &EulerTrig,
        legs: &[Vector3<f64>; 6],
        speed: &[Vector3<f64>; 2],
        acceleration: &[Vector3<f64>; 2],
    ) -> ActuatorMotion {
        let mut worst = ActuatorMotion::default();
        self.each_leg(trig, legs, |_, blocks| worst = worst.or(blocks.motion(speed, acceleration)));
        worst
    }

    /// The worst [`Platform::actuator_motion`] anywhere the axes' limits let the envelope go:
    /// over those of the box's 64 corners, its neutral pose and 4,096 poses spread inside it
    /// that the platform can reach (the envelope never commands the others).
    pub fn worst_actuator_motion(&self, limits: &[AxisLimits; 6]) -> ActuatorMotion {
        let (speed, acceleration) =
            (split(&limits.map(|l| l.velocity)), split(&limits.map(|l| l.acceleration)));
        box_corners(limits)
            .chain(box_samples(limits, 4096, 0x2545_F491_4F6C_DD1D))
            .chain(std::iter::once(limits.map(|l| l.neutral)))
            .filter(|pose| pose.iter().all(|v| v.is_finite()))
            .filter_map(|pose| {
                let trig = pose_trig(&pose);
                let rotation = trig.rotation();
                let legs = self.legs_at(&pose, &rotation);
                self.check_legs(&legs, &rotation)
                    .is_none()
                    .then(|| self.motion_at(&trig, &legs, &speed, &acceleration))
            })
            .fold(ActuatorMotion::default(), ActuatorMotion::or)
    }

    /// ∂qᵢ/∂poseⱼ for the three rotations, as the columns of a 3×3 matrix (the translations'
    /// are the identity).
    fn rotational_columns(&self, rotation: &RotationDerivatives, leg: usize) -> Matrix3<f64> {
        let p = self.platform[leg];
        Matrix3::from_columns(&rotation.first.map(|derivative| derivative * p))
    }

    /// The pose-space derivatives of leg `leg`, from its derivatives in its leg vector.
    fn leg_blocks(&self, rotation: &RotationDerivatives, leg: usize, local: &LegSpace) -> LegBlocks {
        let rotational = self.rotational_columns(rotation, leg);
        let hessian_tr = local.hessian * rotational;
        let mut hessian_rr = rotational.transpose() * hessian_tr;
        let p = self.platform[leg];
        for a in 0..3 {
            for b in a..3 {
                let curvature = local.gradient.dot(&(rotation.second[a][b] * p));
                hessian_rr[(a, b)] += curvature;
                if a != b {
                    hessian_rr[(b, a)] += curvature;
                }
            }
        }
        LegBlocks {
            gradient_t: local.gradient,
            gradient_r: rotational.transpose() * local.gradient,
            hessian_tt: local.hessian,
            hessian_tr,
            hessian_rr,
        }
    }
}

impl ActuatorMotion {
    /// The larger speed and the larger acceleration of the two.
    fn or(self, other: ActuatorMotion) -> ActuatorMotion {
        ActuatorMotion {
            speed: self.speed.max(other.speed),
            acceleration: self.acceleration.max(other.acceleration),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∂f/∂poseⱼ by central differences, the reference the closed forms are checked against.
    fn differences(pose: &Pose, f: &impl Fn(&Pose) -> [f64; 6], step_m: f64, step_deg: f64) -> Matrix6<f64> {
        let mut jacobian = Matrix6::zeros();
        for j in 0..6 {
            let step = if j < 3 { step_m } else { step_deg };
            let (mut plus, mut minus) = (*pose, *pose);
            plus[j] += step;
            minus[j] -= step;
            let (fp, fm) = (f(&plus), f(&minus));
            for i in 0..6 {
                jacobian[(i, j)] = (fp[i] - fm[i]) / (2.0 * step);
            }
        }
        jacobian
    }

    fn poses() -> [Pose; 4] {
        [
            [0.0; 6],
            [0.03, -0.02, 0.02, 4.0, -3.0, 6.0],
            [-0.04, 0.03, -0.03, -5.0, 5.0, -8.0],
            [0.01, 0.04, -0.01, 9.0, 7.0, -3.0],
        ]
    }

    /// A linear hexapod, a crank-driven one, and a linear one whose joints sit off their
    /// plates' planes (joints under the platform's top plate, on brackets above the base).
    fn platforms() -> [Platform; 3] {
        let linear = Platform::symmetric(1.5, 1.0, 20.0, 1.6, (1.3, 2.2), 60.0);
        let rotary = Platform::symmetric(0.4, 0.35, 20.0, 0.55, (0.0, 1.0), 70.0).with_cranks(0.1, 0.6, 80.0);
        let mut off_plane = linear;
        for (i, (platform, base)) in off_plane.platform.iter_mut().zip(&mut off_plane.base).enumerate() {
            platform.z = -0.12 + 0.01 * i as f64;
            base.z = 0.05 - 0.02 * i as f64;
        }
        [linear, rotary, off_plane]
    }

    fn close(analytic: f64, numeric: f64, scale: f64) -> bool {
        (analytic - numeric).abs() <= 1e-6 * scale.max(1.0)
    }

    #[test]
    fn gradients_match_central_differences_for_legs_and_cranks() {
        for platform in platforms() {
            for pose in poses() {
                let numeric = differences(&pose, &|p| platform.actuator_positions(p), 1e-6, 1e-5);
                for (i, s) in platform.sensitivities(&pose).iter().enumerate() {
                    let s = s.expect("reachable");
                    let scale = s.gradient.amax();
                    for j in 0..6 {
                        assert!(close(s.gradient[j], numeric[(i, j)], scale), "{pose:?} leg {i} axis {j}");
                    }
                }
            }
        }
    }

    #[test]
    fn hessians_match_differences_of_the_gradients() {
        for platform in platforms() {
            for pose in poses() {
                let analytic = platform.sensitivities(&pose).map(|s| s.expect("reachable"));
                for k in 0..6 {
                    let gradient = |p: &Pose| {
                        let s = platform.sensitivities(p);
                        std::array::from_fn(|i| s[i].expect("reachable").gradient[k])
                    };
                    let numeric = differences(&pose, &gradient, 1e-6, 1e-5);
                    for (i, s) in analytic.iter().enumerate() {
                        let scale = s.hessian.amax();
                        for j in 0..6 {
                            let (a, n) = (s.hessian[(j, k)], numeric[(i, j)]);
                            assert!(close(a, n, scale), "{pose:?} leg {i} ∂²/∂{j}∂{k}: {a} against {n}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_leg_length_jacobian_is_the_linear_gradient_whatever_drives_the_legs() {
        for platform in platforms() {
            for pose in poses() {
                let numeric = differences(&pose, &|p| platform.leg_lengths(p), 1e-6, 1e-5);
                let analytic = platform.jacobian(&pose);
                assert!((analytic - numeric).amax() < 1e-7, "{pose:?}: {analytic} against {numeric}");
            }
        }
    }

    #[test]
    fn the_bounds_sum_each_actuator_terms_and_take_the_worst() {
        let [linear, ..] = platforms();
        let pose = poses()[1];
        let speed = [0.1, 0.2, 0.3, 4.0, 5.0, 6.0];
        let acceleration = [1.0, 2.0, 3.0, 40.0, 50.0, 60.0];
        let sensitivities = linear.sensitivities(&pose).map(|s| s.expect("reachable"));
        let by_hand = |s: &Sensitivity| {
            let linear: f64 = (0..6).map(|j| s.gradient[j].abs() * acceleration[j]).sum();
            let quadratic: f64 =
                (0..36).map(|jk| s.hessian[(jk / 6, jk % 6)].abs() * speed[jk / 6] * speed[jk % 6]).sum();
            linear + quadratic
        };
        let hardest = sensitivities.iter().map(by_hand).fold(0.0, f64::max);
        let fastest = sensitivities
            .iter()
            .map(|s| (0..6).map(|j| s.gradient[j].abs() * speed[j]).sum::<f64>())
            .fold(0.0, f64::max);
        let motion = linear.actuator_motion(&pose, &speed, &acceleration);
        assert!((motion.acceleration - hardest).abs() < 1e-12, "{motion:?} against {hardest}");
        assert!((motion.speed - fastest).abs() < 1e-12, "{motion:?} against {fastest}");
        assert!(hardest > 0.0 && fastest > 0.0);
    }

    #[test]
    fn the_worst_over_the_box_is_no_less_than_at_any_reachable_corner_or_neutral() {
        let [linear, ..] = platforms();
        let limits: [AxisLimits; 6] = std::array::from_fn(|axis| {
            let range = if axis < 3 { 0.05 } else { 4.0 };
            AxisLimits {
                low: -range,
                high: range,
                velocity: range,
                acceleration: 10.0 * range,
                ..AxisLimits::PINNED
            }
        });
        let worst = linear.worst_actuator_motion(&limits);
        let (speed, acceleration) = (limits.map(|l| l.velocity), limits.map(|l| l.acceleration));
        for pose in box_corners(&limits).chain(std::iter::once([0.0; 6])) {
            assert_eq!(linear.check(&pose), None, "{pose:?} reachable");
            let at = linear.actuator_motion(&pose, &speed, &acceleration);
            assert!(at.speed <= worst.speed && at.acceleration <= worst.acceleration, "{pose:?}");
        }
        assert!(worst.speed > linear.actuator_motion(&[0.0; 6], &speed, &acceleration).speed);
    }

    #[test]
    fn a_crank_out_of_reach_has_no_sensitivity() {
        let [_, rotary, _] = platforms();
        let far = [0.0, 0.0, -0.3, 0.0, 0.0, 0.0];
        assert!(rotary.sensitivities(&far).iter().all(Option::is_none));
        assert_eq!(rotary.actuator_motion(&far, &[1.0; 6], &[1.0; 6]), ActuatorMotion::default());
    }
}
