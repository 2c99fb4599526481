//! Classical washout (Reid & Nahon's structure): from the simulation's cues at the cab to a
//! motion-platform pose, pure and allocation-free.
//!
//! - Translational: specific force → inertial frame (+ gravity, so zero at rest) → heading
//!   frame → smooth per-axis scaling (L·tanh(k·a/L)) → high-pass with return, integrated twice
//!   (one 3rd-order filter, [`super::filter::translational`]) → surge, sway, heave.
//! - Tilt coordination: body specific force → low-pass → asin(f/g), at most `max_deg` →
//!   limited to `rate_limit_deg_s` (3°/s, the perception threshold) and an acceleration limit →
//!   added to roll and pitch: a sustained acceleration, or the vehicle's own static pitch, is
//!   felt as gravity.
//! - Rotational: body rates → Euler rates → smooth scaling → high-pass, integrated
//!   ([`super::filter::rotational`]) → roll, pitch, yaw.
//!
//! Filters pre-settle on (re)start so nothing jumps, hold while frozen, and follow zero mode
//! home because their input does.

use nalgebra::{Matrix3, Vector3, Vector6};

use super::filter::{self, Filter};
use crate::dynamics::{Cues, rigid_body};

/// Surge, sway, heave (m, NED: heave positive down) and roll, pitch, yaw (degrees).
pub type Pose = [f64; 6];

/// One translational axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TranslationalAxis {
    /// Gain on the specific force.
    pub gain: f64,
    /// Smooth limit of the scaled input, m/s².
    pub limit_m_s2: f64,
    /// High-pass natural frequency, rad/s.
    pub omega_rad_s: f64,
    /// High-pass damping ratio.
    pub zeta: f64,
    /// First-order return-to-zero break frequency, rad/s.
    pub return_rad_s: f64,
}

/// One rotational axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotationalAxis {
    /// Gain on the Euler rate.
    pub gain: f64,
    /// Smooth limit of the scaled rate, deg/s.
    pub limit_deg_s: f64,
    /// High-pass natural frequency, rad/s.
    pub omega_rad_s: f64,
    /// High-pass damping ratio.
    pub zeta: f64,
}

/// Tilt coordination.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tilt {
    /// Low-pass natural frequency, rad/s.
    pub omega_rad_s: f64,
    /// Low-pass damping ratio.
    pub zeta: f64,
    /// Largest tilt, degrees.
    pub max_deg: f64,
    /// Largest tilt rate, deg/s.
    pub rate_limit_deg_s: f64,
    /// Largest tilt acceleration, deg/s².
    pub acceleration_limit_deg_s2: f64,
}

/// All washout parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WashoutParams {
    /// Surge, sway, heave.
    pub translational: [TranslationalAxis; 3],
    /// Roll, pitch, yaw.
    pub rotational: [RotationalAxis; 3],
    /// Tilt coordination in roll and pitch.
    pub tilt: Tilt,
    /// Gravitational acceleration, m/s².
    pub gravity: f64,
}

impl Default for WashoutParams {
    /// The consensus values of the motion notes (flightsim-motion's Reid & Nahon set, the
    /// 3°/s tilt-rate threshold of Groen & Bles).
    fn default() -> Self {
        let translational = TranslationalAxis {
            gain: 1.0,
            limit_m_s2: 3.0,
            omega_rad_s: 1.25,
            zeta: 0.707,
            return_rad_s: 0.125,
        };
        let rotational = RotationalAxis { gain: 1.0, limit_deg_s: 30.0, omega_rad_s: 1.0, zeta: 0.707 };
        WashoutParams {
            translational: [translational; 3],
            rotational: [rotational; 3],
            tilt: Tilt {
                omega_rad_s: 1.25,
                zeta: 0.707,
                max_deg: 15.0,
                rate_limit_deg_s: 3.0,
                acceleration_limit_deg_s2: 5.0,
            },
            gravity: 9.80665,
        }
    }
}

/// The washout state.
#[derive(Clone, Debug)]
pub struct Washout {
    params: WashoutParams,
    translational: [Filter<3>; 3],
    rotational: [Filter<2>; 3],
    tilt_filter: [Filter<2>; 2],
    tilt_deg: [f64; 2],
    tilt_rate: [f64; 2],
    pose: Pose,
    step_s: f64,
}

fn smooth(value: f64, gain: f64, limit: f64) -> f64 {
    if !value.is_finite() {
        return 0.0;
    }
    limit * (gain * value / limit).tanh()
}

/// The inputs of the three channels for one set of cues.
struct Inputs {
    acceleration: [f64; 3],
    tilt_force: [f64; 2],
    euler_rate_deg_s: [f64; 3],
}

impl Washout {
    /// A washout stepping at the nominal cycle `step_s`, at neutral.
    pub fn new(params: WashoutParams, step_s: f64) -> Washout {
        let t = params
            .translational
            .map(|a| filter::translational(a.omega_rad_s, a.zeta, a.return_rad_s, step_s));
        let r = params.rotational.map(|a| filter::rotational(a.omega_rad_s, a.zeta, step_s));
        let lp = filter::low_pass(params.tilt.omega_rad_s, params.tilt.zeta, step_s);
        Washout {
            params,
            translational: t,
            rotational: r,
            tilt_filter: [lp; 2],
            tilt_deg: [0.0; 2],
            tilt_rate: [0.0; 2],
            pose: [0.0; 6],
            step_s,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &WashoutParams {
        &self.params
    }

    /// The last pose.
    pub fn pose(&self) -> Pose {
        self.pose
    }

    fn inputs(&self, cues: &Cues) -> Inputs {
        let [phi, theta, psi] = cues.euler;
        let trig = rigid_body::EulerTrig::of(phi, theta, psi);
        let rot = trig.rotation();
        let force = Vector3::from(cues.specific_force);
        let inertial = rot * force + Vector3::new(0.0, 0.0, self.params.gravity);
        let level = (0.0, 1.0);
        let heading: Matrix3<f64> =
            rigid_body::EulerTrig { roll: level, pitch: level, yaw: trig.yaw }.rotation();
        let acceleration = heading.transpose() * inertial;
        let [p, q, r] = cues.angular_velocity;
        let nu = Vector6::new(0.0, 0.0, 0.0, p, q, r);
        let rates = rigid_body::kinematics(&nu, &rot, &trig);
        Inputs {
            acceleration: [acceleration[0], acceleration[1], acceleration[2]],
            tilt_force: [force[1], force[0]],
            euler_rate_deg_s: [rates[3].to_degrees(), rates[4].to_degrees(), rates[5].to_degrees()],
        }
    }

    /// Pre-settles every filter on these cues (start, re-arm): the pose is then what a long
    /// run with these cues would give, so engaging causes no transient.
    pub fn reset(&mut self, cues: &Cues) {
        let inputs = self.inputs(cues);
        for ((filter, axis), a) in
            self.translational.iter_mut().zip(&self.params.translational).zip(inputs.acceleration)
        {
            filter.settle(smooth(a, axis.gain, axis.limit_m_s2));
        }
        for ((filter, axis), r) in
            self.rotational.iter_mut().zip(&self.params.rotational).zip(inputs.euler_rate_deg_s)
        {
            filter.settle(smooth(r, axis.gain, axis.limit_deg_s));
        }
        for (i, f) in inputs.tilt_force.iter().enumerate() {
            self.tilt_filter[i].settle(*f);
            self.tilt_deg[i] = self.tilt_target(i, *f);
            self.tilt_rate[i] = 0.0;
        }
        self.pose = self.compose();
    }

    fn tilt_target(&self, axis: usize, filtered_force: f64) -> f64 {
        let limit = self.params.tilt.max_deg.to_radians().sin();
        let ratio = (filtered_force / self.params.gravity).clamp(-limit, limit);
        let sign = if axis == 0 { -1.0 } else { 1.0 };
        (sign * ratio).asin().to_degrees()
    }

    /// Advances by `dt` on these cues; `hold` keeps everything as it is (freeze).
    pub fn step(&mut self, cues: &Cues, dt: f64, hold: bool) -> Pose {
        if hold || dt.is_nan() || dt <= 0.0 {
            return self.pose;
        }
        let inputs = self.inputs(cues);
        for ((filter, axis), a) in
            self.translational.iter_mut().zip(&self.params.translational).zip(inputs.acceleration)
        {
            filter.step(smooth(a, axis.gain, axis.limit_m_s2), dt);
        }
        for ((filter, axis), r) in
            self.rotational.iter_mut().zip(&self.params.rotational).zip(inputs.euler_rate_deg_s)
        {
            filter.step(smooth(r, axis.gain, axis.limit_deg_s), dt);
        }
        let h = dt.min(self.step_s * filter::MAX_SUBSTEPS as f64);
        for i in 0..2 {
            let force = if inputs.tilt_force[i].is_finite() { inputs.tilt_force[i] } else { 0.0 };
            let filtered = self.tilt_filter[i].step(force, dt);
            let target = self.tilt_target(i, filtered);
            self.limit_tilt(i, target, h);
        }
        self.pose = self.compose();
        self.pose
    }

    /// Moves a tilt angle towards its target within the rate and acceleration limits and the
    /// largest tilt, braking in time: an axis's motion ([`super::envelope::move_towards`]),
    /// so it neither overshoots its target nor lands on it with a jump against its motion.
    fn limit_tilt(&mut self, i: usize, target: f64, h: f64) {
        let tilt = &self.params.tilt;
        let limits = super::envelope::AxisLimits {
            low: -tilt.max_deg,
            high: tilt.max_deg,
            neutral: 0.0,
            velocity: tilt.rate_limit_deg_s,
            acceleration: tilt.acceleration_limit_deg_s2,
            jerk: f64::INFINITY,
        };
        let mut motion =
            super::envelope::AxisMotion { position: self.tilt_deg[i], velocity: self.tilt_rate[i] };
        super::envelope::move_towards(&mut motion, &limits, target, h);
        (self.tilt_deg[i], self.tilt_rate[i]) = (motion.position, motion.velocity);
    }

    fn compose(&self) -> Pose {
        [
            self.translational[0].output(),
            self.translational[1].output(),
            self.translational[2].output(),
            self.rotational[0].output() + self.tilt_deg[0],
            self.rotational[1].output() + self.tilt_deg[1],
            self.rotational[2].output(),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.80665;
    const H: f64 = 0.01;

    fn at_rest() -> Cues {
        Cues { specific_force: [0.0, 0.0, -G], angular_velocity: [0.0; 3], euler: [0.0; 3] }
    }

    /// A washout with these parameters, pre-settled on a cab at rest.
    fn settled_at_rest(params: WashoutParams) -> Washout {
        let mut washout = Washout::new(params, H);
        washout.reset(&at_rest());
        washout
    }

    /// A hard braking, 9 m/s² aft: its tilt target is past the largest tilt.
    fn braking() -> Cues {
        Cues { specific_force: [-9.0, 0.0, -G], ..at_rest() }
    }

    #[test]
    fn at_rest_the_platform_stays_at_neutral() {
        let mut washout = settled_at_rest(WashoutParams::default());
        for _ in 0..1000 {
            let pose = washout.step(&at_rest(), H, false);
            assert!(pose.iter().all(|v| v.abs() < 1e-12), "{pose:?}");
        }
    }

    #[test]
    fn a_sustained_surge_acceleration_gives_an_onset_cue_then_returns_and_tilts_within_3_deg_per_s() {
        let mut washout = settled_at_rest(WashoutParams::default());
        let accelerating = Cues { specific_force: [0.5, 0.0, -G], ..at_rest() };
        let (mut peak, mut previous_pitch) = (0.0f64, 0.0);
        for k in 0..6000 {
            let pose = washout.step(&accelerating, H, false);
            peak = peak.max(pose[0]);
            let rate = (pose[4] - previous_pitch) / H;
            assert!(rate.abs() <= 3.0 + 1e-9, "tilt rate {rate}°/s at step {k}");
            previous_pitch = pose[4];
        }
        let pose = washout.pose();
        assert!(peak > 0.02, "an onset cue forward: {peak} m");
        assert!(pose[0].abs() < 1e-3, "then back to neutral: {} m", pose[0]);
        let tilt = (0.5f64 / G).asin().to_degrees();
        assert!((pose[4] - tilt).abs() < 1e-3, "sustained as tilt: {}° vs {tilt}°", pose[4]);
    }

    #[test]
    fn the_rotational_step_response_matches_the_analytic_form() {
        let mut params = WashoutParams::default();
        params.rotational[2].limit_deg_s = 1e9;
        let (w, z) = (params.rotational[2].omega_rad_s, params.rotational[2].zeta);
        let mut washout = settled_at_rest(params);
        let turning = Cues { angular_velocity: [0.0, 0.0, 2f64.to_radians()], ..at_rest() };
        let wd = w * (1.0 - z * z).sqrt();
        for k in 1..=800 {
            let yaw = washout.step(&turning, H, false)[5];
            let t = k as f64 * H;
            let exact = 2.0 / wd * (-z * w * t).exp() * (wd * t).sin();
            assert!((yaw - exact).abs() < 1e-9, "t = {t}: {yaw}° vs {exact}°");
        }
    }

    #[test]
    fn pre_settling_starts_a_sustained_cue_without_a_transient_and_freeze_holds() {
        let mut washout = Washout::new(WashoutParams::default(), H);
        let pitched = Cues {
            specific_force: [G * 0.1f64.sin(), 0.0, -G * 0.1f64.cos()],
            euler: [0.0, 0.1, 0.0],
            ..at_rest()
        };
        washout.reset(&pitched);
        let start = washout.pose();
        assert!((start[4] - 0.1f64.to_degrees()).abs() < 1e-9, "static pitch felt as tilt: {start:?}");
        for _ in 0..100 {
            let pose = washout.step(&pitched, H, false);
            assert!(pose.iter().zip(&start).all(|(a, b)| (a - b).abs() < 1e-9), "no transient: {pose:?}");
        }
        let held = washout.pose();
        let jolt = Cues { specific_force: [5.0, -5.0, -G], angular_velocity: [1.0, 1.0, 1.0], ..pitched };
        assert_eq!(washout.step(&jolt, H, true), held);
    }

    #[test]
    fn a_static_roll_is_felt_as_tilt_in_roll_with_its_own_sign() {
        let mut washout = Washout::new(WashoutParams::default(), H);
        let roll = 0.1f64;
        let rolled = Cues {
            specific_force: [0.0, -G * roll.sin(), -G * roll.cos()],
            euler: [roll, 0.0, 0.0],
            ..at_rest()
        };
        washout.reset(&rolled);
        let pose = washout.pose();
        assert!((pose[3] - roll.to_degrees()).abs() < 1e-9, "rolled right, felt right: {pose:?}");
        assert!(pose[4].abs() < 1e-9 && pose[5].abs() < 1e-9, "and nothing else: {pose:?}");
    }

    #[test]
    fn the_tilt_accelerates_within_its_limit_and_stops_at_its_largest_angle() {
        let params = WashoutParams::default();
        let mut washout = settled_at_rest(params);
        let mut pitch = [0.0; 3];
        for k in 0..3000 {
            let pose = washout.step(&braking(), H, false);
            pitch = [pitch[1], pitch[2], pose[4]];
            let acceleration = (pitch[2] - 2.0 * pitch[1] + pitch[0]) / (H * H);
            if k >= 2 {
                let limit = params.tilt.acceleration_limit_deg_s2;
                assert!(acceleration.abs() <= limit * (1.0 + 1e-9), "{acceleration}°/s² at step {k}");
            }
        }
        let tilt = washout.pose()[4];
        assert!((tilt + params.tilt.max_deg).abs() < 1e-6, "held at the largest tilt: {tilt}°");
    }

    #[test]
    fn a_step_of_no_time_or_of_a_nan_or_negative_time_changes_nothing() {
        let accelerating = Cues { specific_force: [1.0, 1.0, -G], ..at_rest() };
        let mut reference = settled_at_rest(WashoutParams::default());
        let mut washout = reference.clone();
        for dt in [0.0, -H, f64::NAN] {
            assert_eq!(washout.step(&accelerating, dt, false), [0.0; 6], "dt {dt}");
        }
        assert_eq!(washout.step(&accelerating, H, false), reference.step(&accelerating, H, false));
    }

    #[test]
    fn a_huge_cue_is_scaled_smoothly_to_its_limit_and_a_non_finite_one_reads_as_none() {
        let mut params = WashoutParams::default();
        params.tilt.max_deg = 0.0;
        let mut huge = Washout::new(params, H);
        let mut limited = Washout::new(params, H);
        let mut blind = Washout::new(params, H);
        for washout in [&mut huge, &mut limited, &mut blind] {
            washout.reset(&at_rest());
        }
        let limit = params.translational[1].limit_m_s2;
        let shove = |sway: f64| Cues { specific_force: [0.0, sway, -G], ..at_rest() };
        let nan =
            Cues { specific_force: [f64::NAN, f64::NAN, -G], angular_velocity: [f64::NAN; 3], ..at_rest() };
        for _ in 0..200 {
            let a = huge.step(&shove(1e6), H, false);
            let b = limited.step(&shove(1e3 * limit), H, false);
            assert!((a[1] - b[1]).abs() < 1e-12, "both at the limit: {} vs {}", a[1], b[1]);
            assert_eq!(blind.step(&nan, H, false), [0.0; 6]);
        }
        let mut exact = filter::translational(
            params.translational[1].omega_rad_s,
            params.translational[1].zeta,
            params.translational[1].return_rad_s,
            H,
        );
        let expected = (0..200).map(|_| exact.step(limit, H)).last().unwrap();
        assert!((huge.pose()[1] - expected).abs() < 1e-12, "{} vs {expected}", huge.pose()[1]);
    }

    #[test]
    fn a_forward_acceleration_heading_east_is_surge_in_the_heading_frame() {
        let mut washout = Washout::new(WashoutParams::default(), H);
        let east = Cues { euler: [0.0, 0.0, std::f64::consts::FRAC_PI_2], ..at_rest() };
        washout.reset(&east);
        let accelerating = Cues { specific_force: [0.5, 0.0, -G], ..east };
        let mut peak = [0.0f64; 3];
        for _ in 0..300 {
            let pose = washout.step(&accelerating, H, false);
            for axis in 0..3 {
                peak[axis] = peak[axis].max(pose[axis].abs());
            }
        }
        assert!(peak[0] > 0.02, "surge: {peak:?}");
        assert!(peak[1] < 1e-12 && peak[2] < 1e-12, "no sway or heave: {peak:?}");
    }

    #[test]
    fn an_upward_acceleration_gives_an_upward_heave_cue_with_gravity_taken_out() {
        let mut washout = settled_at_rest(WashoutParams::default());
        let climbing = Cues { specific_force: [0.0, 0.0, -G - 1.0], ..at_rest() };
        let highest = (0..300).map(|_| washout.step(&climbing, H, false)[2]).fold(0.0, f64::min);
        assert!(highest < -0.01, "heave up (negative down): {highest} m");
    }

    #[test]
    fn the_washout_keeps_the_parameters_it_was_given() {
        let mut params = WashoutParams::default();
        params.tilt.max_deg = 7.5;
        params.translational[2].gain = 0.25;
        assert_eq!(Washout::new(params, H).params(), &params);
    }

    /// A stalled host's long step is taken as four nominal steps at most, the tilt's too: from
    /// rest it accelerates for 4 h, not for the whole stall, and moves a·(4h)².
    #[test]
    fn a_stalled_step_tilts_the_cab_no_further_than_four_nominal_steps_allow() {
        let params = WashoutParams::default();
        let mut washout = settled_at_rest(params);
        let pitch = washout.step(&braking(), 1.0, false)[4];
        let expected = -params.tilt.acceleration_limit_deg_s2 * (4.0 * H).powi(2);
        assert!((pitch - expected).abs() < 1e-12, "{pitch}° vs {expected}°");
    }
}
