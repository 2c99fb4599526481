//! The BlueROV2 Heavy, a third vehicle on the same seam: the public benchmark model of von
//! Benzon et al. (2022, "An Open-Source Benchmark Simulator: Control of a BlueROV2 Underwater
//! Robot", J. Mar. Sci. Eng. 10(12):1898): Fossen's equations with diagonal rigid-body inertia,
//! added mass and linear plus quadratic damping, weight and buoyancy with the centre of buoyancy
//! above the CG, and eight T200 thrusters (four vectored horizontal at 45°, four vertical) whose
//! thrust follows the manufacturer's published curve of thrust against command, through a
//! first-order lag. It flies from the SUB 300 console's roles (joystick, thumbwheels, heading
//! selector, the holds and the mode selector; [`crate::rov::console`]), with its own allocation:
//! the demanded surge, sway, heave force and yaw moment through the pseudo-inverse of its 6 × 8
//! thrust configuration matrix (roll and pitch moments demanded zero), scaled back as a whole
//! when a thruster would exceed its curve. Pure: no I/O, no clock, no allocation per step.

pub mod model;

use nalgebra::{SMatrix, Vector3, Vector6};

use crate::dynamics::integrate::{self, pack, unpack};
use crate::dynamics::rigid_body::{Body, BodyParams};
use crate::dynamics::{Cues, rigid_body};
use crate::rov::allocation::{FullScale, Sticks};
use crate::rov::heading::{ConsoleHolds, Gains};
use crate::rov::vehicle::{RovControls, RovMode, wrap_display_deg};

/// The most thrusters a profile may give.
pub const MAX_THRUSTERS: usize = 8;

/// One thruster: where it sits and which way positive thrust pushes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thruster {
    /// Position in body axes (x forward, y starboard, z down) from the CG, m.
    pub position_m: Vector3<f64>,
    /// Unit vector of positive thrust, body axes.
    pub direction: Vector3<f64>,
}

/// Thrust against command, and the rpm that goes with it: rows of (command −1..1, thrust N, rpm)
/// with commands increasing from −1 to 1 and thrust non-decreasing; linear between rows.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrustCurve {
    /// The rows.
    pub rows: Vec<[f64; 3]>,
}

impl ThrustCurve {
    /// The largest thrust ahead (at command 1), N.
    pub fn max_forward_n(&self) -> f64 {
        self.rows.last().map_or(0.0, |r| r[1])
    }

    /// The largest thrust astern (at command −1, as a positive number), N.
    pub fn max_reverse_n(&self) -> f64 {
        self.rows.first().map_or(0.0, |r| -r[1])
    }

    /// The thrust a command gives, N.
    pub fn thrust_n(&self, command: f64) -> f64 {
        interpolate(&self.rows, 0, 1, command.clamp(-1.0, 1.0))
    }

    /// The rpm that gives `thrust_n` (negative astern).
    pub fn rpm(&self, thrust_n: f64) -> f64 {
        interpolate(&self.rows, 1, 2, thrust_n)
    }
}

/// Column `to` at `x` of column `from`, linear between rows, held at the ends; rows with equal
/// `from` (the dead band, where thrust is flat) give the first.
fn interpolate(rows: &[[f64; 3]], from: usize, to: usize, x: f64) -> f64 {
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else { return 0.0 };
    if x <= first[from] {
        return first[to];
    }
    for pair in rows.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if x <= b[from] {
            let span = b[from] - a[from];
            return if span > 0.0 { a[to] + (b[to] - a[to]) * (x - a[from]) / span } else { a[to] };
        }
    }
    last[to]
}

/// The attitude hold that keeps roll and pitch level (ArduSub's "stabilize", which a BlueROV2
/// pilot flies in): a moment of −k_p·angle − k_d·rate on each axis, through the allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeHold {
    /// N·m per rad.
    pub kp_n_m_per_rad: f64,
    /// N·m per rad/s.
    pub kd_n_m_s_per_rad: f64,
}

/// The BlueROV2's parameters, SI.
#[derive(Clone, Debug, PartialEq)]
pub struct BlueRov2Params {
    /// Its name.
    pub name: String,
    /// The rigid body: mass, inertia, added mass, damping, weight and buoyancy, SI.
    pub body: BodyParams,
    /// Gravity, m/s².
    pub gravity: f64,
    /// The thrusters (at most [`MAX_THRUSTERS`]).
    pub thrusters: Vec<Thruster>,
    /// Every thruster's curve.
    pub curve: ThrustCurve,
    /// The thrusters' first-order time constant, s.
    pub thrust_lag_s: f64,
    /// Surge, sway, heave force (N) and yaw moment (N·m) at full stick.
    pub full_scale: FullScale,
    /// The roll and pitch hold.
    pub attitude: AttitudeHold,
    /// The heading hold.
    pub heading_gains: Gains,
    /// The depth hold.
    pub depth_gains: Gains,
    /// Where INITIAL CONDITION puts it, at rest.
    pub initial_eta: Vector6<f64>,
    /// The ocean current, NED, m/s.
    pub current_ned: Vector3<f64>,
}

/// Thrusters that cannot give every force and moment independently.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Uncontrollable;

impl std::fmt::Display for Uncontrollable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("the thrusters cannot give every force and moment independently (hint: check their positions and directions)")
    }
}

impl std::error::Error for Uncontrollable {}

/// Position, velocity, the thrusters' thrust and the simulated time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlueRov2State {
    /// η: north, east, down (m), roll, pitch, yaw (rad).
    pub eta: Vector6<f64>,
    /// ν: u, v, w (m/s), p, q, r (rad/s).
    pub nu: Vector6<f64>,
    /// Each thruster's thrust, N (after its lag).
    pub thrust_n: [f64; MAX_THRUSTERS],
    /// Simulated time, s.
    pub time_s: f64,
}

/// The BlueROV2 under simulation.
#[derive(Clone, Debug)]
pub struct BlueRov2 {
    params: BlueRov2Params,
    body: Body,
    /// The pseudo-inverse of the thrust configuration matrix, zero rows past the thrusters.
    allocation: SMatrix<f64, MAX_THRUSTERS, 6>,
    initial: BlueRov2State,
    state: BlueRov2State,
    holds: ConsoleHolds,
    mode: RovMode,
    current_ned: Vector3<f64>,
}

impl BlueRov2 {
    /// The vehicle at rest at its initial condition.
    pub fn new(params: BlueRov2Params) -> Result<BlueRov2, Uncontrollable> {
        let body = Body::new(params.body).ok_or(Uncontrollable)?;
        let allocation = allocation_matrix(&params.thrusters)?;
        let initial = BlueRov2State {
            eta: params.initial_eta,
            nu: Vector6::zeros(),
            thrust_n: [0.0; MAX_THRUSTERS],
            time_s: 0.0,
        };
        Ok(BlueRov2 {
            body,
            allocation,
            initial,
            state: initial,
            holds: ConsoleHolds::new(
                params.heading_gains,
                params.depth_gains,
                params.initial_eta[5].to_degrees(),
            ),
            mode: RovMode::Off,
            current_ned: params.current_ned,
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &BlueRov2Params {
        &self.params
    }

    /// The state.
    pub fn state(&self) -> &BlueRov2State {
        &self.state
    }

    /// The mode of the last step.
    pub fn mode(&self) -> RovMode {
        self.mode
    }

    /// Heading, degrees [0, 360).
    pub fn heading_deg(&self) -> f64 {
        wrap_display_deg(self.state.eta[5].to_degrees())
    }

    /// The heading setpoint the display shows, degrees [0, 360).
    pub fn heading_setpoint_deg(&self) -> f64 {
        wrap_display_deg(self.holds.display_deg())
    }

    /// Depth rate, m/s, positive down.
    pub fn depth_rate_m_s(&self) -> f64 {
        rigid_body::depth_rate(&self.state.eta, &self.state.nu)
    }

    /// Each thruster's rpm now (by its curve; 0 past the profile's thrusters).
    pub fn thruster_rpm(&self) -> [f64; MAX_THRUSTERS] {
        let count = self.params.thrusters.len();
        std::array::from_fn(|i| if i < count { self.params.curve.rpm(self.state.thrust_n[i]) } else { 0.0 })
    }

    /// Puts the vehicle at `eta` moving ahead at `speed_m_s` (its thrusters still) and makes
    /// that its initial condition.
    pub fn set_start(&mut self, eta: &Vector6<f64>, speed_m_s: f64) {
        let nu = Vector6::new(speed_m_s, 0.0, 0.0, 0.0, 0.0, 0.0);
        self.initial = BlueRov2State { eta: *eta, nu, thrust_n: [0.0; MAX_THRUSTERS], ..self.state };
        self.state = self.initial;
        self.holds.show(eta[5].to_degrees());
    }

    /// One step of `dt` under the console's controls, in the mode its selector gives.
    pub fn step(&mut self, controls: &RovControls, dt: f64) {
        self.mode = controls.mode;
        self.current_ned = controls.current_ned.unwrap_or(self.params.current_ned);
        match controls.mode {
            RovMode::Hold => {}
            RovMode::Off | RovMode::InitialCondition => {
                self.state = self.initial;
                self.holds.reset(controls.heading_selector_deg);
            }
            RovMode::Run => self.run(controls, dt),
        }
    }

    /// One normal step with the body wrench [X, Y, Z, K, M, N] (N, N·m) in place of the
    /// thrusters, which idle: the rigid body by itself, for model checks.
    pub fn step_with_wrench(&mut self, wrench: &Vector6<f64>, dt: f64) {
        self.mode = RovMode::Run;
        self.state.thrust_n = [0.0; MAX_THRUSTERS];
        self.integrate(wrench, dt);
    }

    fn run(&mut self, controls: &RovControls, dt: f64) {
        let mut sticks = controls.sticks;
        let (heading, rate) = (self.heading_deg(), self.state.nu[5].to_degrees());
        let yaw = self.holds.heading_command(controls, heading, rate, dt);
        let (depth, sinking) = (self.state.eta[2], self.depth_rate_m_s());
        if let Some(z) = self.holds.depth_command(controls, depth, sinking, dt) {
            sticks.z = z;
        }
        let demand = self.allocate(&sticks, yaw, self.attitude_moments());
        let follow = 1.0 - (-dt / self.params.thrust_lag_s).exp();
        for (index, (thrust, wanted)) in self.state.thrust_n.iter_mut().zip(demand).enumerate() {
            let wanted = if controls.thruster_failed(index) { 0.0 } else { wanted };
            *thrust += (wanted - *thrust) * follow;
        }
        let tau = self.thrust_wrench();
        self.integrate(&tau, dt);
    }

    /// The roll and pitch moments (N·m) the attitude hold asks for now.
    fn attitude_moments(&self) -> [f64; 2] {
        let AttitudeHold { kp_n_m_per_rad: kp, kd_n_m_s_per_rad: kd } = self.params.attitude;
        let (eta, nu) = (&self.state.eta, &self.state.nu);
        [-kp * eta[3] - kd * nu[3], -kp * eta[4] - kd * nu[4]]
    }

    /// Each thruster's demanded thrust for the sticks (with the heading hold's yaw command and
    /// the attitude hold's roll and pitch moments): the pseudo-inverse's thrusts, scaled back
    /// together so none exceeds its curve.
    pub fn allocate(
        &self,
        sticks: &Sticks,
        yaw_command: Option<f64>,
        attitude: [f64; 2],
    ) -> [f64; MAX_THRUSTERS] {
        let wrench4 = crate::rov::allocation::command(sticks, &self.params.full_scale, yaw_command);
        let wrench = Vector6::new(wrench4[0], wrench4[1], wrench4[2], attitude[0], attitude[1], wrench4[3]);
        let thrust = self.allocation * wrench;
        let curve = &self.params.curve;
        let limit = |t: f64| if t >= 0.0 { curve.max_forward_n() } else { curve.max_reverse_n() };
        let over = thrust.iter().map(|t| t.abs() / limit(*t).max(1e-9)).fold(1.0, f64::max);
        std::array::from_fn(|i| thrust[i] / over)
    }

    /// The thrusters' wrench at their present thrust.
    fn thrust_wrench(&self) -> Vector6<f64> {
        let mut tau = Vector6::zeros();
        for (thruster, thrust) in self.params.thrusters.iter().zip(self.state.thrust_n) {
            tau += thruster_column(thruster) * thrust;
        }
        tau
    }

    /// One RK4 step of `dt` under the body wrench `tau`, held over the step.
    fn integrate(&mut self, tau: &Vector6<f64>, dt: f64) {
        let start = self.state;
        let x = pack(&start.eta, &start.nu);
        let next = integrate::rk4(&x, dt, |_, x| {
            let (eta, nu) = unpack(x);
            let (eta_dot, nu_dot) = self.derivative(&eta, &nu, tau);
            pack(&eta_dot, &nu_dot)
        });
        let (mut eta, nu) = unpack(&next);
        eta[5] = eta[5].rem_euclid(std::f64::consts::TAU);
        self.state = BlueRov2State { eta, nu, time_s: start.time_s + dt, ..start };
    }

    /// (η̇, ν̇) under the body wrench `tau`: M ν̇ = τ − C_RB(ν)ν − C_A(ν_r)ν_r − D(ν_r)ν_r − g(η).
    fn derivative(
        &self,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        tau: &Vector6<f64>,
    ) -> (Vector6<f64>, Vector6<f64>) {
        let trig = rigid_body::EulerTrig::of_pose(eta);
        let rot = trig.rotation();
        let nu_r = rigid_body::relative_velocity(&rot, nu, &self.current_ned);
        self.body.derivative((&trig, nu), &rot, &nu_r, tau)
    }

    /// The motion cues at the CG.
    pub fn cues(&self) -> Cues {
        let s = &self.state;
        let (_, nu_dot) = self.derivative(&s.eta, &s.nu, &self.thrust_wrench());
        Cues::at_point(&s.eta, &s.nu, &nu_dot, &Vector3::zeros(), self.params.gravity)
    }
}

/// A thruster's column of the thrust configuration matrix: its force and moment per newton.
fn thruster_column(thruster: &Thruster) -> Vector6<f64> {
    let d = thruster.direction;
    let moment = thruster.position_m.cross(&d);
    Vector6::new(d[0], d[1], d[2], moment[0], moment[1], moment[2])
}

/// The pseudo-inverse of the thrust configuration matrix, checked to give all six degrees of
/// freedom independently (the rows past the thrusters zero).
fn allocation_matrix(thrusters: &[Thruster]) -> Result<SMatrix<f64, MAX_THRUSTERS, 6>, Uncontrollable> {
    if thrusters.is_empty() || thrusters.len() > MAX_THRUSTERS {
        return Err(Uncontrollable);
    }
    let config =
        nalgebra::DMatrix::from_fn(6, thrusters.len(), |row, col| thruster_column(&thrusters[col])[row]);
    let inverse = config.clone().pseudo_inverse(1e-9).map_err(|_| Uncontrollable)?;
    let reproduced = &config * &inverse;
    for axis in 0..6 {
        let unit = nalgebra::DVector::from_fn(6, |row, _| f64::from(u8::from(row == axis)));
        if (&reproduced * &unit - &unit).norm() > 1e-6 {
            return Err(Uncontrollable);
        }
    }
    let mut padded = SMatrix::<f64, MAX_THRUSTERS, 6>::zeros();
    padded.view_mut((0, 0), (thrusters.len(), 6)).copy_from(&inverse);
    Ok(padded)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> BlueRov2 {
        let text = include_str!("../../hw-profiles/vehicles/bluerov2.toml");
        let params = crate::vehicle::bluerov2::parse("bluerov2.toml", text).unwrap();
        BlueRov2::new(params).unwrap()
    }

    fn run(sticks: Sticks, heading: Option<f64>, depth_auto: bool) -> RovControls {
        RovControls {
            sticks,
            heading_auto: heading.is_some(),
            heading_selector_deg: heading.unwrap_or(0.0),
            depth_auto,
            mode: RovMode::Run,
            current_ned: None,
            failed_thrusters: 0,
        }
    }

    #[test]
    fn the_allocated_thrusts_give_the_demanded_wrench_and_keep_its_direction_when_saturated() {
        let rov = shipped();
        let config: Vec<Vector6<f64>> = rov.params.thrusters.iter().map(thruster_column).collect();
        let wrench_of = |thrust: &[f64; MAX_THRUSTERS]| -> Vector6<f64> {
            config.iter().zip(thrust).map(|(c, t)| c * *t).sum()
        };
        let gentle = Sticks { x: 0.3, y: -0.2, z: 0.25, twist: 0.1, ..Sticks::default() };
        let got = wrench_of(&rov.allocate(&gentle, None, [0.4, -0.3]));
        let want = Vector6::new(24.0, -16.0, 25.0, 0.4, -0.3, 2.0);
        assert!((got - want).norm() < 1e-9, "{got:?}");
        let full = Sticks { x: 1.0, y: 1.0, z: 1.0, twist: 1.0, ..Sticks::default() };
        let thrust = rov.allocate(&full, None, [0.0, 0.0]);
        let curve = &rov.params.curve;
        assert!(
            thrust.iter().all(|t| *t <= curve.max_forward_n() + 1e-9 && -*t <= curve.max_reverse_n() + 1e-9)
        );
        assert!(
            thrust.iter().any(|t| (t.abs() - curve.max_reverse_n()).abs() < 1e-9
                || (t - curve.max_forward_n()).abs() < 1e-9)
        );
        let got = wrench_of(&thrust);
        let scale = got[0] / 80.0;
        assert!(scale < 1.0 && scale > 0.3, "scaled back: {scale}");
        let want = Vector6::new(80.0, 80.0, 100.0, 0.0, 0.0, 20.0) * scale;
        assert!((got - want).norm() < 1e-9, "same direction: {got:?} vs {want:?}");
    }

    #[test]
    fn the_thrust_curve_reads_the_t200_chart_with_its_dead_band() {
        let curve = shipped().params.curve.clone();
        assert_eq!(curve.thrust_n(1.0), 51.5);
        assert_eq!(curve.thrust_n(-1.0), -40.2);
        assert_eq!(curve.thrust_n(0.03), 0.0, "inside the dead band");
        assert!((curve.thrust_n(0.375) - (4.6 + 15.5) / 2.0).abs() < 1e-12, "linear between rows");
        assert_eq!(curve.thrust_n(f64::INFINITY), 51.5, "held at the end");
        assert_eq!(curve.rpm(0.0), 0.0);
        assert!((curve.rpm(51.5) - 3600.0).abs() < 1e-9);
    }

    #[test]
    fn a_constant_surge_force_reaches_the_speed_its_damping_gives() {
        let mut rov = shipped();
        let p = rov.params.clone();
        let surge = 50.0;
        let wrench = Vector6::new(surge, 0.0, p.body.buoyancy_n - p.body.weight_n, 0.0, 0.0, 0.0);
        for _ in 0..3000 {
            rov.step_with_wrench(&wrench, 0.02);
        }
        let (d_l, d_q) = (p.body.linear_damping[(0, 0)], p.body.quadratic_damping[0]);
        let expected = (-d_l + (d_l * d_l + 4.0 * d_q * surge).sqrt()) / (2.0 * d_q);
        let s = rov.state();
        assert!((s.nu[0] - expected).abs() < 1e-9, "{} vs {expected}", s.nu[0]);
        assert!(s.nu[2].abs() < 1e-9 && s.eta[4].abs() < 1e-9, "level, neither sinking nor pitching");
        assert!((s.eta[0] - 60.0 * expected).abs() < 0.5, "it went {} m", s.eta[0]);
    }

    #[test]
    fn the_holds_turn_to_a_new_heading_and_keep_the_depth_and_hold_freezes_it_bit_for_bit() {
        let mut rov = shipped();
        let ahead = |heading| run(Sticks { x: 0.6, ..Sticks::default() }, Some(heading), true);
        for _ in 0..500 {
            rov.step(&ahead(0.0), 0.02);
        }
        let mut worst_depth: f64 = 0.0;
        let mut settled_at = None;
        for i in 0..1500 {
            rov.step(&ahead(90.0), 0.02);
            worst_depth = worst_depth.max((rov.state().eta[2] - 5.0).abs());
            let error = (rov.heading_deg() - 90.0).abs();
            if error > 1.0 {
                settled_at = None;
            } else if settled_at.is_none() {
                settled_at = Some(f64::from(i) * 0.02);
            }
        }
        let settled = settled_at.expect("within 1° of 090");
        assert!(settled < 8.0, "settled within 1° after {settled} s");
        assert!(worst_depth < 0.05, "depth held within {worst_depth} m");
        assert!(rov.state().eta[3].abs() < 0.01 && rov.state().eta[4].abs() < 0.01, "level");
        let frozen = *rov.state();
        let hold = RovControls { mode: RovMode::Hold, ..ahead(180.0) };
        for _ in 0..100 {
            rov.step(&hold, 0.02);
        }
        assert_eq!(*rov.state(), frozen, "HOLD: bit for bit");
        rov.step(&RovControls { mode: RovMode::InitialCondition, ..hold }, 0.02);
        assert_eq!(rov.state().eta, rov.params.initial_eta, "INITIAL CONDITION: back where it started");
    }
}
