//! A vehicle driven by the standard submarine equations (Gertler & Hagen, NSRDC Report 2510,
//! 1967; Feldman, DTNSRDC 1979), the model form seed 001 says the UTNRS program used and
//! recommends as "a universal mathematical model for deep submersibles": the hydrodynamic forces
//! as polynomials in non-dimensional prime coefficients, fed by whatever a captive-model test
//! measured. A profile gives the hull and the coefficients; this module knows no vehicle.
//!
//!   (M_RB + M_A) ν̇ = −C_RB(ν)ν + Σ terms(ν_r, δ, ε) + τ_cross-flow(ν_r) + X_prop + τ_wrench
//!                    − g(η) + M_A ν̇_c,                    η̇ = J(η)ν,
//!
//! with the body origin where the coefficients were measured (r_G and r_B from it), M_RB with
//! the CG offset and the products of inertia, M_A from the acceleration coefficients, the
//! rigid-body Coriolis terms C_RB(ν)ν written out by the parametrisation that gives the standard
//! equations' own left-hand side, ν_r = ν − ν_c for a current constant in NED (ν̇_c = −ω × ν_c),
//! every other hydrodynamic effect (the added mass's Coriolis terms among them) in the velocity
//! and rate coefficients, as the standard equations keep them ([`terms`]), the cross-flow drag
//! integral ([`crossflow`]) and the propeller ([`propulsion`]). Rudder, stern planes, the two
//! bow planes and the shaft speed follow their commands through first-order lags, evaluated
//! exactly inside the step, and saturate at their limits. Pure: no I/O, no clock, no allocation
//! per step; RK4 (the terms are summed from a list built when the profile was read).

pub mod crossflow;
pub mod model;
pub mod propulsion;
pub mod terms;

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::dynamics::integrate::{self, pack, unpack};
use crate::dynamics::{Cues, Mode, rigid_body};
pub use crossflow::{CrossFlow, Station};
pub use propulsion::Propeller;
pub use terms::Term;

/// The deflections, in the order of the terms' `dr ds dbp dbs`.
pub const SURFACES: [&str; 4] = ["rudder", "stern_planes", "bow_plane_port", "bow_plane_starboard"];

/// The control surfaces' limits and lag.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surfaces {
    /// The largest deflection either way, rad.
    pub max_rad: f64,
    /// First-order time constant, s.
    pub lag_s: f64,
}

/// Where the vehicle starts: its initial condition, which zero mode returns it to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// η: north, east, down (m), roll, pitch, yaw (rad).
    pub eta: Vector6<f64>,
    /// Surge velocity, m/s.
    pub speed_m_s: f64,
    /// Shaft speed, rpm.
    pub rpm: f64,
}

/// A standard-equations vehicle's parameters, SI, as its profile gives them.
#[derive(Clone, Debug, PartialEq)]
pub struct StandardParams {
    /// Its name.
    pub name: String,
    /// The reference length L of the prime system, m.
    pub length_m: f64,
    /// Water density ρ, kg/m³.
    pub rho_kg_m3: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// The inertia tensor about the body origin, kg·m².
    pub inertia: Matrix3<f64>,
    /// The CG from the origin, body axes, m.
    pub r_g: Vector3<f64>,
    /// The centre of buoyancy from the origin, body axes, m.
    pub r_b: Vector3<f64>,
    /// Weight W, N.
    pub weight_n: f64,
    /// Buoyancy B, N.
    pub buoyancy_n: f64,
    /// The force and moment terms, with their dimensional constants.
    pub terms: Vec<Term>,
    /// M_A from the acceleration coefficients, dimensional.
    pub added_mass: Matrix6<f64>,
    /// The hull's cross-flow drag.
    pub crossflow: CrossFlow,
    /// The propeller.
    pub propeller: Propeller,
    /// The rudder, stern planes and bow planes.
    pub surfaces: Surfaces,
    /// The initial condition.
    pub start: Start,
    /// Depth of the sea floor, m.
    pub floor_depth_m: f64,
    /// The point whose motion the motion base gives, from the origin, body axes, m.
    pub motion_reference_m: Vector3<f64>,
    /// The profile's ocean current, NED, m/s.
    pub current_ned: Vector3<f64>,
}

impl StandardParams {
    /// ½ρL^k.
    pub fn half_rho_l(&self, k: i32) -> f64 {
        self.rho_kg_m3 / 2.0 * self.length_m.powi(k)
    }

    /// M_RB about the body origin.
    pub fn rigid_body_mass(&self) -> Matrix6<f64> {
        rigid_body::mass_matrix_about(self.mass_kg, &self.inertia, &self.r_g)
    }
}

/// What the vehicle is commanded to, in the standard equations' signs: a positive rudder turns
/// it to port, positive stern planes pitch the bow down, positive bow planes pitch it up.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Commands {
    /// Rudder, stern planes, port bow plane, starboard bow plane, rad.
    pub deflections_rad: [f64; 4],
    /// Shaft speed, rpm.
    pub rpm: f64,
    /// Surfaces that stay where they are, whatever they are commanded (a jammed plane).
    pub jammed: [bool; 4],
}

/// Everything that evolves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// η: north, east, down (m) of the origin, then roll, pitch, yaw (rad; yaw in [0, 2π)).
    pub eta: Vector6<f64>,
    /// ν: u, v, w (m/s), p, q, r (rad/s), body axes.
    pub nu: Vector6<f64>,
    /// The surfaces' deflections, rad.
    pub deflections_rad: [f64; 4],
    /// Shaft speed, rpm.
    pub rpm: f64,
    /// Simulated time, s.
    pub time_s: f64,
}

/// What stays fixed over one step: where the actuators start and what they are driven to.
#[derive(Clone, Copy, Debug, PartialEq)]
struct StepPlan {
    deflections_from: [f64; 4],
    deflections_to: [f64; 4],
    rpm_from: f64,
    rpm_to: f64,
    current_ned: Vector3<f64>,
    wrench: Vector6<f64>,
}

/// A mass matrix M_RB + M_A that cannot be inverted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SingularMass;

impl std::fmt::Display for SingularMass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(
            "M_RB + M_A is singular (hint: check the mass, the inertia and the udot .. rdot coefficients)",
        )
    }
}

impl std::error::Error for SingularMass {}

/// A vehicle of the standard equations: parameters, state, mode.
#[derive(Clone, Debug)]
pub struct StandardVehicle {
    params: StandardParams,
    rigid_body_mass: Matrix6<f64>,
    mass_inverse: Matrix6<f64>,
    state: State,
    plan: StepPlan,
    mode: Mode,
    /// The profile's start speed, m/s, and its shaft speed, rpm: what a reposition at a speed
    /// scales the shaft by.
    cruise: (f64, f64),
}

/// Zero mode shrinks every departure from the initial condition by this much per 0.25 s (the
/// seeds' 1/60 per program cycle).
const ZERO_SHRINK_PER_CYCLE: f64 = 59.0 / 60.0;
/// The seeds' program cycle, s.
const SEED_CYCLE_S: f64 = 0.25;
/// Bottom friction time constant while resting on the floor, s.
const BOTTOM_FRICTION_S: f64 = 2.0;

impl StandardVehicle {
    /// The vehicle at its initial condition.
    pub fn new(params: StandardParams) -> Result<StandardVehicle, SingularMass> {
        let rigid_body_mass = params.rigid_body_mass();
        let mass_inverse = (rigid_body_mass + params.added_mass).try_inverse().ok_or(SingularMass)?;
        let state = initial_state(&params.start, 0.0);
        let plan = idle_plan(&state, params.current_ned);
        let cruise = (params.start.speed_m_s, params.start.rpm);
        Ok(StandardVehicle { params, rigid_body_mass, mass_inverse, state, plan, mode: Mode::Normal, cruise })
    }

    /// The parameters.
    pub fn params(&self) -> &StandardParams {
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

    /// The current of the last step, NED, m/s.
    pub fn current_ned(&self) -> Vector3<f64> {
        self.plan.current_ned
    }

    /// Replaces the state (a scenario's initial condition).
    pub fn set_state(&mut self, state: State) {
        self.state = state;
        self.plan = idle_plan(&state, self.plan.current_ned);
    }

    /// Puts the vehicle at `eta` moving ahead at `speed_m_s` and makes that its initial
    /// condition, the shaft at the rpm that holds that speed by the profile's own start (its
    /// rpm scaled by the speeds; still where the profile starts without way on).
    pub fn set_start(&mut self, eta: &Vector6<f64>, speed_m_s: f64) {
        let (cruise_m_s, cruise_rpm) = self.cruise;
        let rpm = if cruise_m_s > 0.0 { cruise_rpm * speed_m_s / cruise_m_s } else { 0.0 };
        self.params.start = Start { eta: *eta, speed_m_s, rpm };
        self.set_state(initial_state(&self.params.start, self.state.time_s));
    }

    /// One step of `h` seconds in `mode` under `commands`, in the ocean current `current_ned`
    /// (NED, m/s; `None`: the profile's).
    pub fn step(&mut self, commands: &Commands, current_ned: Option<Vector3<f64>>, mode: Mode, h: f64) {
        self.mode = mode;
        let current =
            current_ned.filter(|c| c.iter().all(|v| v.is_finite())).unwrap_or(self.params.current_ned);
        match mode {
            Mode::Freeze => self.plan.current_ned = current,
            Mode::Zero => self.zero_step(h),
            Mode::Normal => self.normal_step(self.plan_for(commands, current, Vector6::zeros()), h),
        }
    }

    /// One normal step with the body wrench [X, Y, Z, K, M, N] (N, N·m) applied at the CG, the
    /// propeller stopped and the surfaces centred.
    pub fn step_with_wrench(&mut self, wrench: &Vector6<f64>, h: f64) {
        self.mode = Mode::Normal;
        let force: Vector3<f64> = wrench.fixed_rows::<3>(0).into();
        let moment = Vector3::new(wrench[3], wrench[4], wrench[5]) + self.params.r_g.cross(&force);
        let at_origin = Vector6::new(force[0], force[1], force[2], moment[0], moment[1], moment[2]);
        let plan = self.plan_for(&Commands::default(), self.plan.current_ned, at_origin);
        self.normal_step(plan, h);
    }

    fn plan_for(&self, commands: &Commands, current_ned: Vector3<f64>, wrench: Vector6<f64>) -> StepPlan {
        let limit = self.params.surfaces.max_rad;
        let mut deflections_to = [0.0; 4];
        for (i, target) in deflections_to.iter_mut().enumerate() {
            let command = commands.deflections_rad[i];
            *target = if commands.jammed[i] {
                self.state.deflections_rad[i]
            } else if command.is_finite() {
                command.clamp(-limit, limit)
            } else {
                0.0
            };
        }
        let max_rpm = self.params.propeller.max_rpm;
        let rpm_to = if commands.rpm.is_finite() { commands.rpm.clamp(-max_rpm, max_rpm) } else { 0.0 };
        StepPlan {
            deflections_from: self.state.deflections_rad,
            deflections_to,
            rpm_from: self.state.rpm,
            rpm_to,
            current_ned,
            wrench,
        }
    }

    fn normal_step(&mut self, plan: StepPlan, h: f64) {
        let x = pack(&self.state.eta, &self.state.nu);
        let next = integrate::rk4(&x, h, |s, y| self.derivative(&plan, s, y));
        (self.state.eta, self.state.nu) = unpack(&next);
        self.state.deflections_rad = self.deflections_at(&plan, h);
        self.state.rpm = self.rpm_at(&plan, h);
        self.state.time_s += h;
        self.state.eta[5] = self.state.eta[5].rem_euclid(std::f64::consts::TAU);
        self.resolve_bottom_contact(h);
        self.plan = StepPlan {
            deflections_from: self.state.deflections_rad,
            rpm_from: self.state.rpm,
            wrench: Vector6::zeros(),
            ..plan
        };
    }

    fn deflections_at(&self, plan: &StepPlan, s: f64) -> [f64; 4] {
        let decay = (-s / self.params.surfaces.lag_s).exp();
        std::array::from_fn(|i| {
            plan.deflections_to[i] + (plan.deflections_from[i] - plan.deflections_to[i]) * decay
        })
    }

    fn rpm_at(&self, plan: &StepPlan, s: f64) -> f64 {
        plan.rpm_to + (plan.rpm_from - plan.rpm_to) * (-s / self.params.propeller.lag_s).exp()
    }

    /// ẋ at `s` seconds into the step described by `plan`.
    fn derivative(&self, plan: &StepPlan, s: f64, x: &integrate::StateVector) -> integrate::StateVector {
        let (eta, nu) = unpack(x);
        let trig = rigid_body::EulerTrig::of_pose(&eta);
        let rot = trig.rotation();
        let nu_r = rigid_body::relative_velocity(&rot, &nu, &plan.current_ned);
        let current_body: Vector3<f64> = rot.transpose() * plan.current_ned;
        let omega: Vector3<f64> = nu.fixed_rows::<3>(3).into();
        let current_rate = -omega.cross(&current_body);
        let current_rate = Vector6::new(current_rate[0], current_rate[1], current_rate[2], 0.0, 0.0, 0.0);
        let forces = self.hydrodynamics(&nu_r, &self.deflections_at(plan, s), self.rpm_at(plan, s))
            + plan.wrench
            - rigid_body::coriolis(&self.rigid_body_mass, &nu)
            - self.restoring(&rot)
            + self.params.added_mass * current_rate;
        pack(&rigid_body::kinematics(&nu, &rot, &trig), &(self.mass_inverse * forces))
    }

    /// Every hydrodynamic force and moment at velocities through the water `nu_r`, deflections
    /// `deflections` (rad) and shaft speed `rpm`: the coefficient terms, the cross-flow drag and
    /// the propeller.
    pub fn hydrodynamics(&self, nu_r: &Vector6<f64>, deflections: &[f64; 4], rpm: f64) -> Vector6<f64> {
        let p = &self.params;
        let velocities: [f64; 6] = (*nu_r).into();
        let u_epsilon = p.propeller.u_epsilon(rpm, nu_r[0], p.length_m);
        let mut tau = Vector6::zeros();
        for term in &p.terms {
            tau[term.equation] += term.value(&velocities, deflections, u_epsilon);
        }
        let [y, z, m, n] = p.crossflow.forces(&velocities, p.rho_kg_m3);
        tau += Vector6::new(p.propeller.surge_force(rpm, nu_r[0], p.half_rho_l(2)), y, z, 0.0, m, n);
        tau
    }

    /// g(η) at attitude `rot`: weight at r_G, buoyancy at r_B.
    fn restoring(&self, rot: &Matrix3<f64>) -> Vector6<f64> {
        let p = &self.params;
        let down = rot.transpose() * Vector3::z();
        rigid_body::restoring(p.weight_n, &(p.r_g * p.weight_n), p.buoyancy_n, &p.r_b, &down)
    }

    /// Keeps the origin off the sea floor: a vehicle that reached it stops sinking and its
    /// horizontal motion dies away by bottom friction.
    fn resolve_bottom_contact(&mut self, h: f64) {
        let s = &mut self.state;
        rigid_body::rest_on_floor(&mut s.eta, &mut s.nu, self.params.floor_depth_m, h, BOTTOM_FRICTION_S);
    }

    /// Zero mode: the dynamics are bypassed and every departure from the initial condition
    /// (depth, attitude, velocities, deflections, shaft speed) shrinks by 1/60 per 0.25 s; once
    /// all are small the vehicle is put back at its initial condition where it is.
    fn zero_step(&mut self, h: f64) {
        let k = ZERO_SHRINK_PER_CYCLE.powf(h / SEED_CYCLE_S);
        let start = self.params.start;
        let target = initial_state(&start, 0.0);
        let s = &mut self.state;
        for i in 2..5 {
            s.eta[i] = start.eta[i] + (s.eta[i] - start.eta[i]) * k;
        }
        s.eta[5] = (start.eta[5] + yaw_offset(start.eta[5], s.eta[5]) * k).rem_euclid(std::f64::consts::TAU);
        s.nu = target.nu + (s.nu - target.nu) * k;
        s.deflections_rad.iter_mut().for_each(|d| *d *= k);
        s.rpm = start.rpm + (s.rpm - start.rpm) * k;
        s.time_s += h;
        if self.near_initial_condition(&target) {
            let (north, east, time) = (self.state.eta[0], self.state.eta[1], self.state.time_s);
            self.state = initial_state(&start, time);
            self.state.eta[0] = north;
            self.state.eta[1] = east;
        }
        self.plan = idle_plan(&self.state, self.plan.current_ned);
    }

    fn near_initial_condition(&self, target: &State) -> bool {
        let s = &self.state;
        let angle = 0.05f64.to_radians();
        let yaw_error = yaw_offset(target.eta[5], s.eta[5]);
        (s.eta[2] - target.eta[2]).abs() < 0.03
            && (3..5).all(|i| (s.eta[i] - target.eta[i]).abs() < angle)
            && yaw_error.abs() < angle
            && (s.nu - target.nu).iter().all(|v| v.abs() < 0.005)
            && s.deflections_rad.iter().all(|d| d.abs() < angle)
            && (s.rpm - target.rpm).abs() < 1.0
    }

    /// Specific force and angular velocity at the motion reference point.
    pub fn cues(&self) -> Cues {
        let x = pack(&self.state.eta, &self.state.nu);
        let (_, nu_dot) = unpack(&self.derivative(&self.plan, 0.0, &x));
        let s = &self.state;
        Cues::at_point(&s.eta, &s.nu, &nu_dot, &self.params.motion_reference_m, self.params.gravity)
    }

    /// The velocity over the ground, NED, m/s.
    pub fn velocity_ned(&self) -> Vector3<f64> {
        let s = &self.state;
        rigid_body::rotation(s.eta[3], s.eta[4], s.eta[5]) * s.nu.fixed_rows::<3>(0)
    }

    /// Speed through the water, m/s.
    pub fn speed_through_water(&self) -> f64 {
        (self.velocity_ned() - self.plan.current_ned).norm()
    }
}

/// The yaw `to` less the yaw `from`, the short way round: in [−π, π), rad.
fn yaw_offset(from: f64, to: f64) -> f64 {
    (to - from + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// The state of initial condition `start` at time `time_s`.
fn initial_state(start: &Start, time_s: f64) -> State {
    State {
        eta: start.eta,
        nu: Vector6::new(start.speed_m_s, 0.0, 0.0, 0.0, 0.0, 0.0),
        deflections_rad: [0.0; 4],
        rpm: start.rpm,
        time_s,
    }
}

fn idle_plan(state: &State, current_ned: Vector3<f64>) -> StepPlan {
    StepPlan {
        deflections_from: state.deflections_rad,
        deflections_to: state.deflections_rad,
        rpm_from: state.rpm,
        rpm_to: state.rpm,
        current_ned,
        wrench: Vector6::zeros(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reposition at a speed sets the shaft at the profile's cruise rpm scaled by the speeds,
    /// however often the vehicle is repositioned, at rest or not.
    #[test]
    fn a_reposition_at_a_speed_turns_the_shaft_at_the_scaled_cruise_rpm() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("hw-profiles/vehicles/npsauv.toml");
        let (file, text) = crate::vehicle::read(&path).unwrap();
        let params = crate::vehicle::standard::parse(&file, &text).unwrap();
        let (cruise_m_s, cruise_rpm) = (params.start.speed_m_s, params.start.rpm);
        assert!(cruise_m_s > 0.0 && cruise_rpm > 0.0, "the NPS AUV II starts under way");
        let mut vehicle = StandardVehicle::new(params).unwrap();
        let eta = Vector6::new(10.0, 20.0, 30.0, 0.0, 0.0, 0.5);
        vehicle.set_start(&eta, 0.0);
        assert_eq!((vehicle.state().nu[0], vehicle.state().rpm), (0.0, 0.0));
        vehicle.set_start(&eta, 2.0 * cruise_m_s);
        assert_eq!(vehicle.state().nu[0], 2.0 * cruise_m_s);
        assert!((vehicle.state().rpm - 2.0 * cruise_rpm).abs() < 1e-9, "{}", vehicle.state().rpm);
    }
}
