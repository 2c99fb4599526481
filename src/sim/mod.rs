//! The simulation core: the seeds' deep submersible, deterministic and pure.
//!
//! No I/O, no clock, no tokio, no allocation per step; `f64` and nalgebra's fixed-size types.
//! Time is what the caller passes to [`Submersible::step`]. The equations are Fossen's matrix
//! form in NED with ZYX Euler angles,
//!   (M_RB + M_A) ν̇ = τ − C_RB(ν)ν − C_A(ν_r)ν_r − D(ν_r)ν_r − g(η) + M_A ν̇_c,   η̇ = J(η)ν,
//! with ν_r = ν − ν_c for a current constant in NED (whose body-frame rate ν̇_c = −ω × ν_c is
//! what the last term accounts for). The rigid-body mass is constant; ballast and trim change the
//! weight and its moment in g(η), which is how the seeds model them.
//!
//! One step runs the seeds' mode-and-cycle order: mode (MCC) → hydrodynamics (EC780) →
//! submarine systems (SMS); the instruments (SMI) and cues (CCM) are read from the result.
//! - [`params`]: the vehicle in SI units. [`controls`]: inputs and the mode priority.
//! - [`rigid_body`]: J(η), C(ν)ν, D, g(η). [`actuators`]: thrusters and their exact lags.
//! - [`ballast`]: ballast and mercury trim. [`integrate`]: RK4 and AB2. [`instruments`]: SMI.

pub mod actuators;
pub mod ballast;
pub mod controls;
pub mod instruments;
pub mod model;
pub mod params;

use nalgebra::{Matrix6, Vector3, Vector6};

pub use crate::dynamics::integrate::{self, Integrator, StateVector};
pub use crate::dynamics::{Cues, Mode, rigid_body};
pub use controls::{Controls, Failures};
pub use instruments::Instruments;
pub use params::VehicleParams;

use actuators::{Directions, ThrustState};
use ballast::{BallastRates, BallastState};

/// Metres per foot.
pub const FT: f64 = 0.3048;
/// Metres per second per knot.
pub const KNOT: f64 = 1852.0 / 3600.0;
/// Newtons per pound-force.
pub const LBF: f64 = 4.448_221_615_260_5;

/// The seeds' program cycle, s: zero mode reduces by 1/60 per cycle of this length.
pub const SEED_CYCLE_S: f64 = 0.25;
/// Bottom friction time constant while resting on the floor, s.
const BOTTOM_FRICTION_S: f64 = 2.0;

/// Everything that evolves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// η: north, east, down (m) of the CG, then roll, pitch, yaw (rad; yaw kept in [0, 2π)).
    pub eta: Vector6<f64>,
    /// ν: u, v, w (m/s), p, q, r (rad/s), body axes.
    pub nu: Vector6<f64>,
    /// Thrust of main, athwartship, port aux, starboard aux, N.
    pub thrust: ThrustState,
    /// Ballast and trim.
    pub ballast: BallastState,
    /// Rudder, stern and bow angle as the dials show them, degrees.
    pub helm_deg: [f64; 3],
    /// Simulated time, s.
    pub time_s: f64,
}

/// What stays fixed over one step: commands, helm, current, starting values of the exact parts.
#[derive(Clone, Copy, Debug)]
struct StepPlan {
    thrust_start: ThrustState,
    thrust_command: ThrustState,
    directions: Directions,
    ballast_start: BallastState,
    ballast_rates: BallastRates,
    current_ned: Vector3<f64>,
}

/// AB2's memory: the previous state and derivative, under the plan it was taken with.
#[derive(Clone, Copy, Debug)]
struct History {
    x: StateVector,
    derivative: StateVector,
    plan: StepPlan,
}

/// The deep submersible: parameters, state and integrator.
#[derive(Clone, Debug)]
pub struct Submersible {
    params: VehicleParams,
    mass_inverse: Matrix6<f64>,
    rigid_body_mass: Matrix6<f64>,
    integrator: Integrator,
    state: State,
    plan: StepPlan,
    history: Option<History>,
    last_controls: Option<Controls>,
    mode: Mode,
}

/// A vehicle whose mass matrix cannot be inverted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SingularMass;

impl std::fmt::Display for SingularMass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the mass matrix M_RB + M_A is singular (hint: check mass, inertia and added mass)")
    }
}

impl std::error::Error for SingularMass {}

impl Submersible {
    /// A vehicle surfaced and at rest, ready to dive.
    pub fn new(params: VehicleParams, integrator: Integrator) -> Result<Submersible, SingularMass> {
        let rigid_body_mass = params.rigid_body_mass();
        let mass_inverse = (rigid_body_mass + params.added_mass).try_inverse().ok_or(SingularMass)?;
        let state = surfaced_state(&params, Vector3::zeros());
        let plan = idle_plan(&state, Vector3::zeros());
        Ok(Submersible {
            params,
            mass_inverse,
            rigid_body_mass,
            integrator,
            state,
            plan,
            history: None,
            last_controls: None,
            mode: Mode::Normal,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// The state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The mode of the last step.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Replaces the state (initial conditions for a scenario); AB2 restarts.
    pub fn set_state(&mut self, state: State) {
        self.state = state;
        self.plan = idle_plan(&state, Vector3::zeros());
        self.history = None;
    }

    /// Advances one step of `h` seconds under `controls`, in the mode they select.
    pub fn step(&mut self, controls: &Controls, h: f64) {
        self.mode = controls.mode();
        match self.mode {
            Mode::Freeze => self.history = None,
            Mode::Zero => self.zero_step(h),
            Mode::Normal => self.normal_step(controls, None, h),
        }
        self.last_controls = Some(*controls);
    }

    /// Advances one normal step with an extra body wrench (N, N m) added to the thrusters'
    /// (for model checks: a direct τ).
    pub fn step_with_wrench(&mut self, controls: &Controls, wrench: &Vector6<f64>, h: f64) {
        self.mode = Mode::Normal;
        self.normal_step(controls, Some(wrench), h);
        self.last_controls = Some(*controls);
    }

    fn normal_step(&mut self, controls: &Controls, extra: Option<&Vector6<f64>>, h: f64) {
        let dropped_before = self.state.ballast.dropped;
        ballast::release(&mut self.state.ballast, &self.params.ballast, controls);
        if dropped_before != self.state.ballast.dropped {
            self.history = None;
        }
        let plan = self.plan_for(controls);
        let extra = extra.copied().unwrap_or_else(Vector6::zeros);
        let x = pack(&self.state);
        let decay = actuators::StepDecay::new(&self.params.thrusters, h);
        let next = self.integrate(&x, (&plan, &decay), &extra, h, controls);
        self.state.eta = next.fixed_rows::<6>(0).into();
        self.state.nu = next.fixed_rows::<6>(6).into();
        self.state.thrust =
            actuators::lagged(&plan.thrust_start, &plan.thrust_command, &decay.at(&self.params.thrusters, h));
        self.state.ballast = ballast::advanced(
            &self.params.ballast,
            &self.params.trim,
            &plan.ballast_start,
            &plan.ballast_rates,
            h,
        );
        self.state.helm_deg = [
            controls.rudder_deg.clamp(-90.0, 90.0),
            controls.stern_deg.clamp(-40.0, 40.0),
            controls.bow_deg.clamp(-90.0, 90.0),
        ];
        self.state.helm_deg.iter_mut().for_each(|a| {
            if !a.is_finite() {
                *a = 0.0
            }
        });
        self.state.time_s += h;
        self.state.eta[5] = self.state.eta[5].rem_euclid(std::f64::consts::TAU);
        if self.resolve_bottom_contact(h) {
            self.history = None;
        }
        self.plan = StepPlan { thrust_start: self.state.thrust, ballast_start: self.state.ballast, ..plan };
    }

    fn integrate(
        &mut self,
        x: &StateVector,
        (plan, decay): (&StepPlan, &actuators::StepDecay),
        extra: &Vector6<f64>,
        h: f64,
        controls: &Controls,
    ) -> StateVector {
        let thrusters = &self.params.thrusters;
        let f = |s: f64, y: &StateVector| self.derivative(plan, extra, (s, &decay.at(thrusters, s)), y);
        match self.integrator {
            Integrator::Rk4 => integrate::rk4(x, h, f),
            Integrator::AdamsBashforth2 => {
                let current = f(0.0, x);
                let next = match self.history {
                    Some(history) if self.last_controls == Some(*controls) => {
                        integrate::adams_bashforth2(x, h, &current, &history.derivative)
                    }
                    Some(history) => {
                        let replanned = StepPlan {
                            thrust_start: history.plan.thrust_start,
                            ballast_start: history.plan.ballast_start,
                            ..*plan
                        };
                        let previous =
                            self.derivative(&replanned, extra, (0.0, &actuators::UNDECAYED), &history.x);
                        integrate::adams_bashforth2(x, h, &current, &previous)
                    }
                    None => integrate::heun(x, h, &current, f),
                };
                self.history = Some(History { x: *x, derivative: current, plan: *plan });
                next
            }
        }
    }

    fn plan_for(&self, controls: &Controls) -> StepPlan {
        let p = &self.params;
        let speed = if controls.current_speed_kn.is_finite() {
            controls.current_speed_kn.max(0.0) * KNOT
        } else {
            0.0
        };
        let direction = if controls.current_direction_deg.is_finite() {
            controls.current_direction_deg.to_radians()
        } else {
            0.0
        };
        StepPlan {
            thrust_start: self.state.thrust,
            thrust_command: actuators::commanded_thrust(&p.thrusters, controls),
            directions: actuators::directions(controls),
            ballast_start: self.state.ballast,
            ballast_rates: ballast::rates(&p.ballast, &p.trim, controls),
            current_ned: Vector3::new(speed * direction.cos(), speed * direction.sin(), 0.0),
        }
    }

    /// ẋ at `s` seconds into the step of `plan`, when its thrusters' lags have decayed by
    /// `decay` (their [`actuators::decay`] at `s`).
    fn derivative(
        &self,
        plan: &StepPlan,
        extra: &Vector6<f64>,
        (s, decay): (f64, &actuators::ThrustState),
        x: &StateVector,
    ) -> StateVector {
        let p = &self.params;
        let eta: Vector6<f64> = x.fixed_rows::<6>(0).into();
        let nu: Vector6<f64> = x.fixed_rows::<6>(6).into();
        let trig = rigid_body::EulerTrig::of_pose(&eta);
        let rot = trig.rotation();
        let down: Vector3<f64> = rot.row(2).transpose();
        let thrust = actuators::lagged(&plan.thrust_start, &plan.thrust_command, decay);
        let ballast = ballast::advanced(&p.ballast, &p.trim, &plan.ballast_start, &plan.ballast_rates, s);
        let (added, moment) = ballast::weight_and_moment(&p.ballast, &p.trim, &ballast);
        let weight = p.hull_weight_n + added;
        let buoyancy = buoyancy_at(p, eta[2]);
        let current_body: Vector3<f64> = rot.transpose() * plan.current_ned;
        let current = Vector6::new(current_body[0], current_body[1], current_body[2], 0.0, 0.0, 0.0);
        let nu_r = nu - current;
        let omega: Vector3<f64> = nu.fixed_rows::<3>(3).into();
        let current_rate = -omega.cross(&current_body);
        let current_rate = Vector6::new(current_rate[0], current_rate[1], current_rate[2], 0.0, 0.0, 0.0);
        let tau = actuators::wrench(&p.thrusters, &plan.directions, &thrust) + extra;
        let forces = tau
            - rigid_body::coriolis(&self.rigid_body_mass, &nu)
            - rigid_body::coriolis(&p.added_mass, &nu_r)
            - rigid_body::damping(&p.linear_damping, &p.quadratic_damping, &nu_r)
            - rigid_body::restoring(weight, &moment, buoyancy, &p.r_b, &down)
            + p.added_mass * current_rate;
        let nu_dot = self.mass_inverse * forces;
        let eta_dot = rigid_body::kinematics(&nu, &rot, &trig);
        let mut out = StateVector::zeros();
        out.fixed_rows_mut::<6>(0).copy_from(&eta_dot);
        out.fixed_rows_mut::<6>(6).copy_from(&nu_dot);
        out
    }

    /// Keeps the keel out of the sea floor: a vehicle that reached it stops sinking and its
    /// horizontal motion dies away by bottom friction. True when it is in contact.
    fn resolve_bottom_contact(&mut self, h: f64) -> bool {
        let floor_cg_depth = self.params.floor_depth_m - self.params.height_m / 2.0;
        let s = &mut self.state;
        rigid_body::rest_on_floor(&mut s.eta, &mut s.nu, floor_cg_depth, h, BOTTOM_FRICTION_S)
    }

    /// Zero mode: the dynamics and ship systems are bypassed and every instrument and motion
    /// quantity shrinks by 1/60 of its value per 0.25 s cycle, i.e. by k = (59/60)^(h/0.25) per
    /// step of h; when all are near zero the vehicle is re-initialised surfaced and at rest.
    /// Thrust shrinks by k² because its dial reads its square root.
    fn zero_step(&mut self, h: f64) {
        self.history = None;
        let k = (59.0f64 / 60.0).powf(h / SEED_CYCLE_S);
        let half_height = self.params.height_m / 2.0;
        let s = &mut self.state;
        s.eta[2] = half_height + (s.eta[2] - half_height) * k;
        for i in 3..6 {
            s.eta[i] *= k;
        }
        s.nu *= k;
        s.thrust.iter_mut().for_each(|t| *t *= k * k);
        s.helm_deg.iter_mut().for_each(|a| *a *= k);
        s.time_s += h;
        if self.near_zero() {
            let position = Vector3::new(self.state.eta[0], self.state.eta[1], 0.0);
            let time = self.state.time_s;
            self.state = surfaced_state(&self.params, position);
            self.state.time_s = time;
        }
        self.plan = idle_plan(&self.state, Vector3::zeros());
    }

    fn near_zero(&self) -> bool {
        let s = &self.state;
        let angle = 0.05f64.to_radians();
        let top_depth = s.eta[2] - self.params.height_m / 2.0;
        let thrust_scale = self.params.thrusters.main.max_thrust_n * 1e-3;
        top_depth < 0.1 * FT
            && s.eta.fixed_rows::<3>(3).iter().all(|a| a.abs() < angle)
            && s.nu.iter().all(|v| v.abs() < 0.005)
            && s.thrust.iter().all(|t| t.abs() < thrust_scale)
            && s.helm_deg.iter().all(|a| a.abs() < 0.05)
    }

    /// The 14 maneuvering instruments and 5 indicators (SMI).
    pub fn instruments(&self) -> Instruments {
        let p = &self.params;
        let s = &self.state;
        let rot = rigid_body::rotation(s.eta[3], s.eta[4], s.eta[5]);
        let velocity_ned = rot * s.nu.fixed_rows::<3>(0);
        let relative = velocity_ned - self.plan.current_ned;
        let [main, side, left, right] = s.thrust;
        let t = &p.thrusters;
        Instruments {
            depth_ft: ((s.eta[2] - p.height_m / 2.0) / FT).max(0.0),
            depth_rate_ft_min: velocity_ned[2] / FT * 60.0,
            fathometer_ft: (self.altitude_m() / FT).max(0.0),
            heading_deg: s.eta[5].to_degrees().rem_euclid(360.0),
            speed_over_bottom_kn: velocity_ned.fixed_rows::<2>(0).norm() / KNOT,
            speed_through_water_kn: relative.norm() / KNOT,
            main_thruster_speed_kn: actuators::indicated_speed_kn(&t.main, main),
            side_thruster_speed_kn: actuators::indicated_speed_kn(&t.athwartship, side),
            aux_thruster_speed_kn: actuators::indicated_speed_kn(&t.aux_left, left)
                .max(actuators::indicated_speed_kn(&t.aux_right, right)),
            rudder_angle_deg: s.helm_deg[0],
            stern_angle_deg: s.helm_deg[1],
            bow_angle_deg: s.helm_deg[2],
            pitch_deg: s.eta[4].to_degrees(),
            roll_deg: s.eta[3].to_degrees(),
            indicators: ballast::indicators(&p.ballast, &p.trim, &s.ballast, &self.plan.ballast_rates),
        }
    }

    /// Altitude of the keel above the sea floor, m.
    pub fn altitude_m(&self) -> f64 {
        self.params.floor_depth_m - (self.state.eta[2] + self.params.height_m / 2.0)
    }

    /// Specific force and angular velocity at the cab reference point (the motion cues).
    pub fn cues(&self) -> Cues {
        let x = pack(&self.state);
        let accel = self.derivative(&self.plan, &Vector6::zeros(), (0.0, &actuators::UNDECAYED), &x);
        let nu_dot: Vector6<f64> = accel.fixed_rows::<6>(6).into();
        let s = &self.state;
        Cues::at_point(&s.eta, &s.nu, &nu_dot, &self.params.cab_reference, self.params.gravity)
    }
}

fn pack(state: &State) -> StateVector {
    let mut x = StateVector::zeros();
    x.fixed_rows_mut::<6>(0).copy_from(&state.eta);
    x.fixed_rows_mut::<6>(6).copy_from(&state.nu);
    x
}

/// Buoyancy at CG depth `d`: full when the hull is under, falling linearly as it emerges,
/// zero when it would be clear of the water (so it never leaves it).
fn buoyancy_at(p: &VehicleParams, d: f64) -> f64 {
    p.buoyancy_n * ((d + p.height_m / 2.0) / p.height_m).clamp(0.0, 1.0)
}

/// Floating at rest on the surface with the surfaced weight, at `position` (north, east).
pub fn surfaced_state(p: &VehicleParams, position: Vector3<f64>) -> State {
    let floating_fraction = (p.surfaced_weight_n() / p.buoyancy_n).clamp(0.0, 1.0);
    let depth = floating_fraction * p.height_m - p.height_m / 2.0;
    State {
        eta: Vector6::new(position[0], position[1], depth, 0.0, 0.0, 0.0),
        nu: Vector6::zeros(),
        thrust: [0.0; 4],
        ballast: BallastState::surfaced(&p.trim),
        helm_deg: [0.0; 3],
        time_s: 0.0,
    }
}

fn idle_plan(state: &State, current_ned: Vector3<f64>) -> StepPlan {
    StepPlan {
        thrust_start: state.thrust,
        thrust_command: state.thrust,
        directions: actuators::directions(&Controls::default()),
        ballast_start: state.ballast,
        ballast_rates: BallastRates::default(),
        current_ned,
    }
}
