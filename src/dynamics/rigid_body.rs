//! Fossen's rigid-body terms in NED with ZYX Euler angles: kinematics J(η), Coriolis and
//! centripetal forces C(ν)ν for any mass matrix, damping D(ν_r)ν_r and restoring forces g(η).
//!
//! The Euler-rate kinematics are the standard form
//!   φ̇ = p + (q sin φ + r cos φ) tan θ,  θ̇ = q cos φ − r sin φ,  ψ̇ = (q sin φ + r cos φ) / cos θ.
//! Seed 000's equations (4) and (5) read `q cos φ − v sin φ` and `(q sin φ + v cos φ)/cos θ`:
//! a typo, v (sway velocity) where r (yaw rate) belongs. Its equation (1) for Ż also differs in
//! the sign of the `u sin θ` term from the NED form used here (ḋ = −u sin θ + ...).

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Cosine of pitch never goes below this in the Euler rates (the ±90° singularity).
const MIN_COS_PITCH: f64 = 1e-6;

/// The sines and cosines of roll φ, pitch θ and yaw ψ, each `(sin, cos)`, taken once for both
/// R(Θ) and J(η): a vehicle's derivative needs both, four times a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EulerTrig {
    /// (sin φ, cos φ).
    pub roll: (f64, f64),
    /// (sin θ, cos θ).
    pub pitch: (f64, f64),
    /// (sin ψ, cos ψ).
    pub yaw: (f64, f64),
}

impl EulerTrig {
    /// The sines and cosines of roll `phi`, pitch `theta` and yaw `psi`, rad.
    pub fn of(phi: f64, theta: f64, psi: f64) -> EulerTrig {
        EulerTrig { roll: phi.sin_cos(), pitch: theta.sin_cos(), yaw: psi.sin_cos() }
    }

    /// The sines and cosines of `eta`'s Euler angles (its last three).
    pub fn of_pose(eta: &Vector6<f64>) -> EulerTrig {
        EulerTrig::of(eta[3], eta[4], eta[5])
    }

    /// The rotation from body to NED, R(Θ).
    pub fn rotation(&self) -> Matrix3<f64> {
        let ((sf, cf), (st, ct), (sp, cp)) = (self.roll, self.pitch, self.yaw);
        Matrix3::new(
            cp * ct,
            -sp * cf + cp * st * sf,
            sp * sf + cp * cf * st,
            sp * ct,
            cp * cf + sf * st * sp,
            -cp * sf + st * sp * cf,
            -st,
            ct * sf,
            ct * cf,
        )
    }
}

/// The rate of descent at pose `eta` and body velocity `nu`, m/s, positive down: the down
/// component of R(Θ) times (u, v, w).
pub fn depth_rate(eta: &Vector6<f64>, nu: &Vector6<f64>) -> f64 {
    (rotation(eta[3], eta[4], eta[5]) * nu.fixed_rows::<3>(0))[2]
}

/// The rotation from body to NED for roll φ, pitch θ, yaw ψ.
pub fn rotation(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    EulerTrig::of(phi, theta, psi).rotation()
}

/// η̇ = J(η)ν: NED position rates and Euler-angle rates, for the attitude whose sines and
/// cosines are `trig` and whose rotation is `rot` (`trig.rotation()`).
pub fn kinematics(nu: &Vector6<f64>, rot: &Matrix3<f64>, trig: &EulerTrig) -> Vector6<f64> {
    let position_rate = rot * nu.fixed_rows::<3>(0);
    let ((sf, cf), (st, ct)) = (trig.roll, trig.pitch);
    let ct = if ct.abs() < MIN_COS_PITCH { MIN_COS_PITCH.copysign(ct) } else { ct };
    let tt = st / ct;
    let (p, q, r) = (nu[3], nu[4], nu[5]);
    let yaw_part = q * sf + r * cf;
    Vector6::new(
        position_rate[0],
        position_rate[1],
        position_rate[2],
        p + yaw_part * tt,
        q * cf - r * sf,
        yaw_part / ct,
    )
}

/// M_RB of a body of `mass_kg` with `inertia` about its CG, the body origin at the CG.
pub fn mass_matrix(mass_kg: f64, inertia: &Matrix3<f64>) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    for i in 0..3 {
        m[(i, i)] = mass_kg;
    }
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(inertia);
    m
}

/// M_RB of a body of `mass_kg` whose CG is at `r_g` from the body origin, with `inertia` about
/// the origin: [m I, −m S(r_g); m S(r_g), I_o] (Fossen 2011, eq. 3.44).
pub fn mass_matrix_about(mass_kg: f64, inertia: &Matrix3<f64>, r_g: &Vector3<f64>) -> Matrix6<f64> {
    let mut m = mass_matrix(mass_kg, inertia);
    let coupling = r_g.cross_matrix() * mass_kg;
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&-coupling);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&coupling);
    m
}

/// ν_r = ν − ν_c: the body velocities relative to the water, for a current `current_ned`
/// (m/s) constant in NED, the body at attitude `rot`.
pub fn relative_velocity(rot: &Matrix3<f64>, nu: &Vector6<f64>, current_ned: &Vector3<f64>) -> Vector6<f64> {
    let current_body = rot.transpose() * current_ned;
    let mut nu_r = *nu;
    for axis in 0..3 {
        nu_r[axis] -= current_body[axis];
    }
    nu_r
}

/// What the rigid body of a vehicle with its body origin at the CG is made of: its mass and
/// inertia, added mass, damping, weight and buoyancy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyParams {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Inertia about the CG, kg·m².
    pub inertia: Matrix3<f64>,
    /// M_A.
    pub added_mass: Matrix6<f64>,
    /// D_L.
    pub linear_damping: Matrix6<f64>,
    /// The diagonal of D_Q.
    pub quadratic_damping: Vector6<f64>,
    /// Weight, N.
    pub weight_n: f64,
    /// Buoyancy, N.
    pub buoyancy_n: f64,
    /// The centre of buoyancy from the CG, body axes, m.
    pub r_b: Vector3<f64>,
}

/// The diagonals of a body whose inertia, added mass and damping are diagonal (as the ROV
/// profiles give them), SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagonals {
    /// Ix, Iy, Iz about the CG, kg·m².
    pub inertia: [f64; 3],
    /// The diagonal of M_A.
    pub added_mass: [f64; 6],
    /// The diagonal of D_L.
    pub linear_damping: [f64; 6],
    /// The diagonal of D_Q.
    pub quadratic_damping: [f64; 6],
}

impl BodyParams {
    /// A body of mass `mass_kg` with the diagonal terms `diagonals`, the centre of buoyancy at
    /// `r_b` from the CG, weighing `weight_n` and buoyed by `buoyancy_n`.
    pub fn diagonal(
        mass_kg: f64,
        diagonals: Diagonals,
        r_b: Vector3<f64>,
        weight_n: f64,
        buoyancy_n: f64,
    ) -> Self {
        BodyParams {
            mass_kg,
            inertia: Matrix3::from_diagonal(&Vector3::from(diagonals.inertia)),
            added_mass: Matrix6::from_diagonal(&Vector6::from(diagonals.added_mass)),
            linear_damping: Matrix6::from_diagonal(&Vector6::from(diagonals.linear_damping)),
            quadratic_damping: Vector6::from(diagonals.quadratic_damping),
            weight_n,
            buoyancy_n,
            r_b,
        }
    }
}

/// A vehicle's rigid body with its mass matrix inverted once: Fossen's
/// (M_RB + M_A) ν̇ = τ − C_RB(ν)ν − C_A(ν_r)ν_r − D(ν_r)ν_r − g(η), η̇ = J(η)ν.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    params: BodyParams,
    rigid_body_mass: Matrix6<f64>,
    mass_inverse: Matrix6<f64>,
}

impl Body {
    /// The body of `params`; `None` when M_RB + M_A is singular.
    pub fn new(params: BodyParams) -> Option<Body> {
        let rigid_body_mass = mass_matrix(params.mass_kg, &params.inertia);
        let mass_inverse = (rigid_body_mass + params.added_mass).try_inverse()?;
        Some(Body { params, rigid_body_mass, mass_inverse })
    }

    /// (η̇, ν̇) at the attitude of sines and cosines `trig` and rotation `rot`, `nu_r` the
    /// velocity through the water, under the body wrench `tau`.
    pub fn derivative(
        &self,
        (trig, nu): (&EulerTrig, &Vector6<f64>),
        rot: &Matrix3<f64>,
        nu_r: &Vector6<f64>,
        tau: &Vector6<f64>,
    ) -> (Vector6<f64>, Vector6<f64>) {
        let p = &self.params;
        let down = rot.transpose() * Vector3::z();
        let restoring = restoring(p.weight_n, &Vector3::zeros(), p.buoyancy_n, &p.r_b, &down);
        let acceleration = self.mass_inverse
            * (tau
                - coriolis(&self.rigid_body_mass, nu)
                - coriolis(&p.added_mass, nu_r)
                - damping(&p.linear_damping, &p.quadratic_damping, nu_r)
                - restoring);
        (kinematics(nu, rot, trig), acceleration)
    }
}

/// Keeps a body whose reference point is at depth `eta[2]` off a sea floor at `floor_depth_m`:
/// once it reaches it, it stops there, stops sinking, and its horizontal motion dies away by
/// bottom friction of time constant `friction_s` over a step of `h` seconds. True when it is in
/// contact.
pub fn rest_on_floor(
    eta: &mut Vector6<f64>,
    nu: &mut Vector6<f64>,
    floor_depth_m: f64,
    h: f64,
    friction_s: f64,
) -> bool {
    if eta[2] < floor_depth_m {
        return false;
    }
    eta[2] = floor_depth_m;
    let rot = rotation(eta[3], eta[4], eta[5]);
    let mut velocity_ned = rot * nu.fixed_rows::<3>(0);
    velocity_ned[2] = velocity_ned[2].min(0.0);
    let friction = (-h / friction_s).exp();
    velocity_ned[0] *= friction;
    velocity_ned[1] *= friction;
    let body = rot.transpose() * velocity_ned;
    nu.fixed_rows_mut::<3>(0).copy_from(&body);
    true
}

/// C(ν)ν for the skew-symmetric parametrisation of a symmetric mass matrix M:
/// with a = M11 ν1 + M12 ν2 and b = M21 ν1 + M22 ν2, the force is ν2 × a and the moment
/// ν1 × a + ν2 × b (Fossen 2011, Theorem 3.2). Used for C_RB(ν) and C_A(ν_r) alike.
pub fn coriolis(mass: &Matrix6<f64>, nu: &Vector6<f64>) -> Vector6<f64> {
    let momentum = mass * nu;
    let a: Vector3<f64> = momentum.fixed_rows::<3>(0).into();
    let b: Vector3<f64> = momentum.fixed_rows::<3>(3).into();
    let linear: Vector3<f64> = nu.fixed_rows::<3>(0).into();
    let angular: Vector3<f64> = nu.fixed_rows::<3>(3).into();
    let force = angular.cross(&a);
    let moment = linear.cross(&a) + angular.cross(&b);
    Vector6::new(force[0], force[1], force[2], moment[0], moment[1], moment[2])
}

/// D(ν_r)ν_r = D_L ν_r + D_Q |ν_r| ν_r.
pub fn damping(linear: &Matrix6<f64>, quadratic: &Vector6<f64>, nu_r: &Vector6<f64>) -> Vector6<f64> {
    linear * nu_r + quadratic.component_mul(&nu_r.map(|v| v.abs() * v))
}

/// g(η) for a weight W whose moment about the origin is `weight_moment` (Σ Wᵢ rᵢ) and a
/// buoyancy B acting at r_b, with `down` the NED down axis in body coordinates (Rᵀ e₃).
pub fn restoring(
    weight: f64,
    weight_moment: &Vector3<f64>,
    buoyancy: f64,
    r_b: &Vector3<f64>,
    down: &Vector3<f64>,
) -> Vector6<f64> {
    let force = down * (weight - buoyancy);
    let moment = weight_moment.cross(down) - (r_b * buoyancy).cross(down);
    -Vector6::new(force[0], force[1], force[2], moment[0], moment[1], moment[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_is_orthonormal_and_yaw_turns_north_to_east() {
        let rot = rotation(0.3, -0.2, 1.1);
        assert!((rot * rot.transpose() - Matrix3::identity()).norm() < 1e-12);
        let east = rotation(0.0, 0.0, std::f64::consts::FRAC_PI_2) * Vector3::x();
        assert!((east - Vector3::y()).norm() < 1e-12);
    }

    #[test]
    fn the_shared_sines_and_cosines_give_the_rotation_bit_for_bit() {
        for (phi, theta, psi) in [(0.3, -0.2, 1.1), (-3.0, 1.5, 6.2), (0.0, 0.0, 0.0)] {
            let trig = EulerTrig::of(phi, theta, psi);
            assert_eq!((trig.roll, trig.pitch), ((phi.sin(), phi.cos()), (theta.sin(), theta.cos())));
            let own = rotation(phi, theta, psi);
            assert_eq!(trig.rotation().map(f64::to_bits), own.map(f64::to_bits));
        }
    }

    #[test]
    fn euler_rates_use_the_yaw_rate_not_the_sway_velocity() {
        let eta = Vector6::new(0.0, 0.0, 0.0, 0.2, 0.1, 0.0);
        let sway_only = Vector6::new(0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
        let trig = EulerTrig::of_pose(&eta);
        let rates = kinematics(&sway_only, &trig.rotation(), &trig);
        assert_eq!((rates[4], rates[5]), (0.0, 0.0));
        let yaw_only = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let rates = kinematics(&yaw_only, &trig.rotation(), &trig);
        assert!((rates[4] + 0.2f64.sin()).abs() < 1e-12);
        assert!((rates[5] - 0.2f64.cos() / 0.1f64.cos()).abs() < 1e-12);
    }

    #[test]
    fn coriolis_does_no_work() {
        let mut mass = Matrix6::from_diagonal(&Vector6::new(10.0, 12.0, 14.0, 3.0, 4.0, 5.0));
        mass[(1, 5)] = 0.7;
        mass[(5, 1)] = 0.7;
        let nu = Vector6::new(1.0, -0.5, 0.3, 0.2, -0.1, 0.4);
        assert!(coriolis(&mass, &nu).dot(&nu).abs() < 1e-12);
    }

    #[test]
    fn restoring_rights_a_heeled_vehicle() {
        let down = rotation(0.1, 0.0, 0.0).transpose() * Vector3::z();
        let g = restoring(100.0, &Vector3::zeros(), 100.0, &Vector3::new(0.0, 0.0, -0.5), &down);
        assert!(
            g[3] > 0.0,
            "g is on the left-hand side, so a positive roll moment in g rights a starboard heel"
        );
        assert!(g.fixed_rows::<3>(0).norm() < 1e-12);
    }
}
