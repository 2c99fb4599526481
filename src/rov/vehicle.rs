//! The SUB 300 as a vehicle: the rigid-body core of [`crate::dynamics::rigid_body`] (M_RB + M_A,
//! Coriolis, damping, restoring forces, current) driven by five four-quadrant thrusters whose
//! commanded rpm comes from the allocation of the pilot's sticks and the heading and depth
//! holds, with the momentum drag of the vertical thruster and, optionally, the tether. The
//! simulator modes of seed 002's console: OFF and INITIAL CONDITION put the vehicle back to its
//! initial state at rest, RUN simulates, HOLD freezes everything exactly.
//!
//! A thruster meets its own motion through the water plus its neighbours' outflow
//! ([`super::interaction`]), taken at the step's start and held over it, as its rpm is.
//!
//! Not modelled: the angle-of-incidence side force of the seed's Figure 7, whose data our copy
//! of the seed does not show.

use nalgebra::{Vector3, Vector6};

use super::allocation::{self, Allocation, FullScale, Mount, Sticks, THRUSTERS, Uncontrollable};
use super::heading::{ConsoleHolds, Gains};
use super::interaction::Interaction;
use super::tether::Tether;
use super::thruster::Propeller;
use crate::dynamics::integrate::{self, pack, unpack};
use crate::dynamics::rigid_body::{Body, BodyParams};
use crate::dynamics::{Cues, Mode, rigid_body};

/// What stays fixed about the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct RovParams {
    /// The rigid body: mass, inertia, added mass, damping, weight and buoyancy, SI.
    pub body: BodyParams,
    /// Where the thrusters sit; the fifth is the vertical one.
    pub mounts: [Mount; THRUSTERS],
    /// The propeller every thruster has.
    pub propeller: Propeller,
    /// The command at full deflection: X, Y, Z (N), yaw (N·m).
    pub full_scale: FullScale,
    /// The heading hold.
    pub heading_gains: Gains,
    /// The depth hold.
    pub depth_gains: Gains,
    /// The tether and where its garage is (NED, m), when modelled.
    pub tether: Option<(Tether, Vector3<f64>)>,
    /// The current, NED, m/s.
    pub current_ned: Vector3<f64>,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Where INITIAL CONDITION (and OFF) put the vehicle: η, NED (m) and Euler angles (rad).
    pub initial_eta: Vector6<f64>,
}

/// The simulator mode selector.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RovMode {
    /// The simulator is off: the vehicle waits at its initial condition.
    #[default]
    Off,
    /// Back to the initial condition.
    InitialCondition,
    /// Simulating.
    Run,
    /// Everything frozen.
    Hold,
}

impl RovMode {
    /// The runtime mode this selector position is: RUN normal, HOLD freeze, INITIAL CONDITION
    /// and OFF zero (the vehicle waits at its initial condition, the motion cueing goes home).
    pub fn runtime_mode(self) -> Mode {
        match self {
            RovMode::Run => Mode::Normal,
            RovMode::Hold => Mode::Freeze,
            RovMode::InitialCondition | RovMode::Off => Mode::Zero,
        }
    }
}

/// What the SUB 300 console's displays show.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RovDisplays {
    /// Each thruster's rpm, in the profile's order.
    pub thruster_rpm: [f64; THRUSTERS],
    /// Heading, degrees [0, 360).
    pub heading_deg: f64,
    /// The heading setpoint shown, degrees [0, 360).
    pub heading_setpoint_deg: f64,
    /// Depth, m.
    pub depth_m: f64,
    /// Depth rate, m/min, positive descending.
    pub depth_rate_m_min: f64,
}

/// An angle in degrees as a display shows it, in [0, 360) (a rounding that lands on 360 is 0).
pub fn wrap_display_deg(angle_deg: f64) -> f64 {
    let wrapped = angle_deg.rem_euclid(360.0);
    if wrapped < 360.0 { wrapped } else { 0.0 }
}

/// One step's commands.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RovControls {
    /// The joystick and thumbwheels.
    pub sticks: Sticks,
    /// The automatic heading control is on.
    pub heading_auto: bool,
    /// The heading setpoint selector, degrees.
    pub heading_selector_deg: f64,
    /// The depth hold is on (the Z thumbwheel then does nothing).
    pub depth_auto: bool,
    /// The mode selector.
    pub mode: RovMode,
    /// The instructor's ocean current, NED m/s, over the profile's.
    pub current_ned: Option<Vector3<f64>>,
    /// Thrusters the instructor has failed, one bit each (bit 0: thruster 1): they stop.
    pub failed_thrusters: u8,
}

impl RovControls {
    /// Thruster `index` (from 0) has been failed.
    pub fn thruster_failed(&self, index: usize) -> bool {
        index < 8 && self.failed_thrusters & (1 << index) != 0
    }
}

/// What drives the vehicle over a step: its thrusters at fixed rates (rev/s, limited to their
/// power at the step's start and held over it, as the motors' rpm is), or a body wrench.
#[derive(Clone, Copy, Debug)]
enum Propulsion {
    Thrusters([f64; THRUSTERS]),
    Wrench(Vector6<f64>),
}

/// The vehicle's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RovState {
    /// η: north, east, down (m), roll, pitch, yaw (rad).
    pub eta: Vector6<f64>,
    /// ν: u, v, w (m/s), p, q, r (rad/s).
    pub nu: Vector6<f64>,
    /// Each thruster's revolutions per second.
    pub rps: [f64; THRUSTERS],
    /// Simulated time, s.
    pub time_s: f64,
}

/// The SUB 300 under simulation.
#[derive(Clone, Debug)]
pub struct Rov {
    params: RovParams,
    allocation: Allocation,
    body: Body,
    initial: RovState,
    state: RovState,
    holds: ConsoleHolds,
    mode: RovMode,
    interaction: Interaction,
    /// Each thruster's advance velocity from its neighbours' outflow, held over a step.
    jet_inflow: [f64; THRUSTERS],
    /// The ocean current now, NED m/s: the profile's, or the instructor's.
    current_ned: Vector3<f64>,
}

impl Rov {
    /// The vehicle at rest at its initial condition.
    pub fn new(params: RovParams) -> Result<Rov, Uncontrollable> {
        let initial_eta = params.initial_eta;
        let allocation = Allocation::new(&params.mounts)?;
        let body = Body::new(params.body).ok_or(Uncontrollable)?;
        let initial = RovState { eta: initial_eta, nu: Vector6::zeros(), rps: [0.0; THRUSTERS], time_s: 0.0 };
        Ok(Rov {
            interaction: Interaction::new(&params.mounts, params.propeller.diameter_m),
            jet_inflow: [0.0; THRUSTERS],
            current_ned: params.current_ned,
            holds: ConsoleHolds::new(params.heading_gains, params.depth_gains, initial_eta[5].to_degrees()),
            params,
            allocation,
            body,
            initial,
            state: initial,
            mode: RovMode::Off,
        })
    }

    /// The vehicle's parameters.
    pub fn params(&self) -> &RovParams {
        &self.params
    }

    /// The state.
    pub fn state(&self) -> &RovState {
        &self.state
    }

    /// The heading the hold follows now, degrees (the ramped setpoint).
    pub fn heading_setpoint_deg(&self) -> f64 {
        self.holds.following_deg()
    }

    /// The mode of the last step.
    pub fn mode(&self) -> RovMode {
        self.mode
    }

    /// The console displays' values: thruster rpm, heading setpoint (the one the hold follows;
    /// the selector's while the hold is off) and heading, depth and depth rate.
    pub fn displays(&self) -> RovDisplays {
        RovDisplays {
            thruster_rpm: self.state.rps.map(|rps| rps * 60.0),
            heading_deg: self.heading_deg(),
            heading_setpoint_deg: wrap_display_deg(self.holds.display_deg()),
            depth_m: self.state.eta[2],
            depth_rate_m_min: self.depth_rate_m_s() * 60.0,
        }
    }

    /// The motion cues at the centre of gravity (as [`crate::sim::Submersible::cues`] gives
    /// them at the cab): specific force, body rates and Euler angles.
    pub fn cues(&self) -> Cues {
        let RovState { eta, nu, rps, .. } = &self.state;
        let (_, nu_dot) = self.derivative(&(*eta, *nu), &Propulsion::Thrusters(*rps));
        Cues::at_point(eta, nu, &nu_dot, &Vector3::zeros(), self.params.gravity)
    }

    /// Heading, degrees [0, 360).
    pub fn heading_deg(&self) -> f64 {
        wrap_display_deg(self.state.eta[5].to_degrees())
    }

    /// Depth rate, m/s, positive down.
    pub fn depth_rate_m_s(&self) -> f64 {
        rigid_body::depth_rate(&self.state.eta, &self.state.nu)
    }

    /// Puts the vehicle at `eta` moving ahead at `speed_m_s` (its thrusters still) and makes
    /// that its initial condition.
    pub fn set_start(&mut self, eta: &Vector6<f64>, speed_m_s: f64) {
        let nu = Vector6::new(speed_m_s, 0.0, 0.0, 0.0, 0.0, 0.0);
        self.initial = RovState { eta: *eta, nu, rps: [0.0; THRUSTERS], time_s: self.state.time_s };
        self.state = self.initial;
        self.jet_inflow = [0.0; THRUSTERS];
        self.holds.show(eta[5].to_degrees());
    }

    /// One step of `dt` in the selected mode.
    pub fn step(&mut self, controls: &RovControls, dt: f64) {
        self.mode = controls.mode;
        self.current_ned = controls.current_ned.unwrap_or(self.params.current_ned);
        match controls.mode {
            RovMode::Hold => {}
            RovMode::Off | RovMode::InitialCondition => {
                self.state = self.initial;
                self.jet_inflow = [0.0; THRUSTERS];
                self.holds.reset(controls.heading_selector_deg);
            }
            RovMode::Run => self.run(controls, dt),
        }
    }

    fn run(&mut self, controls: &RovControls, dt: f64) {
        let yaw = self.heading_command(controls, dt);
        let mut sticks = controls.sticks;
        if let Some(z) = self.depth_command(controls, dt) {
            sticks.z = z;
        }
        let wrench = allocation::command(&sticks, &self.params.full_scale, yaw);
        let thrust = self.allocation.allocate(&wrench).thrust_n;
        let start = self.state;
        let nu_r = self.relative_velocity(&start.eta, &start.nu);
        self.jet_inflow = self.neighbours_outflow(&nu_r, &start.rps);
        let rps: [f64; THRUSTERS] = std::array::from_fn(|i| {
            let wanted = if controls.thruster_failed(i) { 0.0 } else { self.rps_for(thrust[i]) };
            self.params.propeller.operate(self.local_inflow(&nu_r, i), wanted).rps
        });
        self.integrate(&Propulsion::Thrusters(rps), dt);
    }

    /// One normal step with the body wrench [X, Y, Z, K, M, N] (N, N·m) in place of the
    /// thrusters, which idle and give nothing: the rigid body by itself, for model checks.
    pub fn step_with_wrench(&mut self, wrench: &Vector6<f64>, dt: f64) {
        self.mode = RovMode::Run;
        self.jet_inflow = [0.0; THRUSTERS];
        self.integrate(&Propulsion::Wrench(*wrench), dt);
    }

    /// One RK4 step of `dt` from the current state under `propulsion`, held over the step.
    fn integrate(&mut self, propulsion: &Propulsion, dt: f64) {
        let start = self.state;
        let x = pack(&start.eta, &start.nu);
        let next = integrate::rk4(&x, dt, |_, x| {
            let (eta_dot, nu_dot) = self.derivative(&unpack(x), propulsion);
            pack(&eta_dot, &nu_dot)
        });
        let (mut eta, nu) = unpack(&next);
        eta[5] = eta[5].rem_euclid(std::f64::consts::TAU);
        let rps = match propulsion {
            Propulsion::Thrusters(rps) => *rps,
            Propulsion::Wrench(_) => [0.0; THRUSTERS],
        };
        self.state = RovState { eta, nu, rps, time_s: start.time_s + dt };
    }

    fn heading_command(&mut self, controls: &RovControls, dt: f64) -> Option<f64> {
        let (heading, rate) = (self.heading_deg(), self.state.nu[5].to_degrees());
        self.holds.heading_command(controls, heading, rate, dt)
    }

    fn depth_command(&mut self, controls: &RovControls, dt: f64) -> Option<f64> {
        let (depth, rate) = (self.state.eta[2], self.depth_rate_m_s());
        self.holds.depth_command(controls, depth, rate, dt)
    }

    /// The rpm that gives `thrust_n` at bollard (β = 0° ahead, 180° astern).
    fn rps_for(&self, thrust_n: f64) -> f64 {
        let p = &self.params.propeller;
        let beta = if thrust_n >= 0.0 { 0.0 } else { 180.0 };
        let ct = p.table.coefficients(beta).0;
        let per_rps2 = ct
            * 0.5
            * p.density_kg_m3
            * (0.7 * std::f64::consts::PI * p.diameter_m).powi(2)
            * std::f64::consts::FRAC_PI_4
            * p.diameter_m
            * p.diameter_m;
        if per_rps2 == 0.0 { 0.0 } else { (thrust_n / per_rps2).abs().sqrt().copysign(thrust_n) }
    }

    /// What each thruster's advance velocity gains from its neighbours' outflow, with the
    /// thrusters turning at `rps` (the outflow is twice the induced velocity at the disk).
    fn neighbours_outflow(&self, nu_r: &Vector6<f64>, rps: &[f64; THRUSTERS]) -> [f64; THRUSTERS] {
        let propeller = &self.params.propeller;
        let outflow = std::array::from_fn(|i| {
            let va = self.inflow(nu_r, i);
            2.0 * propeller.induced_velocity(va, propeller.thrust_torque(va, rps[i]).0)
        });
        self.interaction.inflow_changes(&outflow)
    }

    /// The advance velocity the thruster meets: its own motion through the water and its
    /// neighbours' outflow.
    fn local_inflow(&self, nu_r: &Vector6<f64>, thruster: usize) -> f64 {
        self.inflow(nu_r, thruster) + self.jet_inflow[thruster]
    }

    /// The thruster's advance velocity through the water along its axis.
    fn inflow(&self, nu: &Vector6<f64>, thruster: usize) -> f64 {
        let mount = &self.params.mounts[thruster];
        let linear: Vector3<f64> = nu.fixed_rows::<3>(0).into();
        let angular: Vector3<f64> = nu.fixed_rows::<3>(3).into();
        (linear + angular.cross(&mount.position_m)).dot(&mount.direction)
    }

    /// ν relative to the water (the current taken out of the linear part).
    fn relative_velocity(&self, eta: &Vector6<f64>, nu: &Vector6<f64>) -> Vector6<f64> {
        let rot = rigid_body::rotation(eta[3], eta[4], eta[5]);
        rigid_body::relative_velocity(&rot, nu, &self.current_ned)
    }

    /// (η̇, ν̇) with the thrusters turning at `rps` (limited to their power at the step's start
    /// and held over it, as the motors' rpm is).
    fn derivative(
        &self,
        (eta, nu): &(Vector6<f64>, Vector6<f64>),
        propulsion: &Propulsion,
    ) -> (Vector6<f64>, Vector6<f64>) {
        let p = &self.params;
        let trig = rigid_body::EulerTrig::of_pose(eta);
        let rot = trig.rotation();
        let nu_r = rigid_body::relative_velocity(&rot, nu, &self.current_ned);
        let mut tau = match propulsion {
            Propulsion::Thrusters(rps) => self.thrust_wrench(&nu_r, rps),
            Propulsion::Wrench(wrench) => *wrench,
        };
        if let Some((tether, garage)) = &p.tether {
            let position: Vector3<f64> = eta.fixed_rows::<3>(0).into();
            let tether_velocity = rot * nu.fixed_rows::<3>(0) * 0.5;
            let force = rot.transpose()
                * tether.force_on_rov(garage, &position, &(self.current_ned - tether_velocity));
            tau += Vector6::new(force[0], force[1], force[2], 0.0, 0.0, 0.0);
        }
        self.body.derivative((&trig, nu), &rot, &nu_r, &tau)
    }

    /// The thrusters' wrench at `rps` in the relative flow `nu_r`, with the vertical
    /// thruster's momentum drag.
    fn thrust_wrench(&self, nu_r: &Vector6<f64>, rps: &[f64; THRUSTERS]) -> Vector6<f64> {
        let mut tau = Vector6::zeros();
        for (i, mount) in self.params.mounts.iter().enumerate() {
            let thrust = self.params.propeller.thrust_torque(self.local_inflow(nu_r, i), rps[i]).0;
            let moment = mount.position_m.cross(&(mount.direction * thrust));
            tau += Vector6::new(
                mount.direction[0] * thrust,
                mount.direction[1] * thrust,
                mount.direction[2] * thrust,
                moment[0],
                moment[1],
                moment[2],
            );
            if i == THRUSTERS - 1 {
                tau += self.momentum_drag(thrust, nu_r);
            }
        }
        tau
    }

    /// The vertical thruster's momentum drag, opposing the horizontal flow through it.
    fn momentum_drag(&self, thrust: f64, nu_r: &Vector6<f64>) -> Vector6<f64> {
        let speed = nu_r[0].hypot(nu_r[1]);
        if speed < 1e-9 {
            return Vector6::zeros();
        }
        let drag = self.params.propeller.momentum_drag_n(thrust, speed);
        Vector6::new(drag * nu_r[0] / speed, drag * nu_r[1] / speed, 0.0, 0.0, 0.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rov::allocation::Mount;

    const H: f64 = 0.05;

    fn rov() -> Rov {
        Rov::new(crate::vehicle::sub300()).unwrap()
    }

    fn run(rov: &mut Rov, controls: &RovControls, seconds: f64) {
        for _ in 0..(seconds / H).round() as usize {
            rov.step(controls, H);
        }
    }

    #[test]
    fn full_ahead_reaches_a_steady_speed_of_about_three_and_a_half_knots() {
        let mut rov = rov();
        let ahead = RovControls {
            sticks: Sticks { x: 1.0, ..Sticks::default() },
            mode: RovMode::Run,
            ..RovControls::default()
        };
        run(&mut rov, &ahead, 60.0);
        let u = rov.state().nu[0];
        let knots = u / 0.514_444;
        assert!(knots > 3.0 && knots < 4.0, "full ahead (2 kN): {knots:.2} kn (measured 3.41)");
        assert!(rov.state().nu.iter().all(|v| v.is_finite()));
        assert!(
            rov.state().rps[0] > 0.0 && rov.state().rps[1] > 0.0,
            "both forward thrusters push: {:?}",
            rov.state().rps
        );
    }

    /// The SUB 300 with surge thrusters 1 and 2 on the centreline, 2 astern of 1 by `gap_y`
    /// metres sideways (0: in 1's slipstream), a sway and a yaw thruster, the vertical one.
    fn tandem(gap_y: f64) -> Rov {
        let mut params = crate::vehicle::sub300();
        let mount = |x: f64, y: f64, d: [f64; 3]| Mount {
            position_m: Vector3::new(x, y, 0.1),
            direction: Vector3::from(d),
            thrust_max_n: 1400.0,
        };
        params.mounts[0] = mount(0.45, 0.0, [1.0, 0.0, 0.0]);
        params.mounts[1] = mount(-0.15, gap_y, [1.0, 0.0, 0.0]);
        params.mounts[2] = mount(0.0, 0.6, [0.0, 1.0, 0.0]);
        params.mounts[3] = mount(0.5, -0.6, [0.0, 1.0, 0.0]);
        Rov::new(params).unwrap()
    }

    #[test]
    /// Measured: after 1 s the aft thruster meets 3.7 m/s of its neighbour's outflow, and the
    /// vehicle makes 1.055 m/s in line against 1.086 m/s with that thruster out of the jet.
    fn a_thruster_in_its_neighbours_outflow_gives_less_thrust() {
        let ahead = RovControls {
            sticks: Sticks { x: 0.6, ..Sticks::default() },
            mode: RovMode::Run,
            ..RovControls::default()
        };
        let speed = |mut rov: Rov| {
            run(&mut rov, &ahead, 1.0);
            assert!(rov.jet_inflow.iter().all(|v| v.is_finite()));
            (rov.state().nu[0], rov.jet_inflow[1])
        };
        let (in_line, jet) = speed(tandem(0.0));
        let (apart, no_jet) = speed(tandem(0.6));
        assert!(
            jet > 1.0 && no_jet == 0.0,
            "the aft thruster meets {jet} m/s of outflow in line, {no_jet} apart"
        );
        assert!(in_line < 0.98 * apart, "in line {in_line} m/s after 1 s, apart {apart} m/s");
    }

    #[test]
    fn at_rest_the_cue_is_gravity_and_the_slight_positive_buoyancy() {
        let rov = rov();
        let p = rov.params();
        let heave_mass = p.body.mass_kg + p.body.added_mass[(2, 2)];
        let rising = -(p.body.buoyancy_n - p.body.weight_n) / heave_mass;
        let cues = rov.cues();
        assert!((cues.specific_force[2] - (rising - p.gravity)).abs() < 1e-9, "{:?}", cues.specific_force);
        assert!(cues.specific_force[0].abs() < 1e-12 && cues.specific_force[1].abs() < 1e-12);
        assert_eq!(cues.angular_velocity, [0.0; 3]);
    }

    #[test]
    /// Measured: hands off in a 0.5 m/s current for 120 s, the free ROV drifts 57.8 m; on 20 m
    /// of tether from a garage 10 m above, it stops taut 20.01 m from the garage, 17.3 m
    /// down-current, the depth hold keeping 50 m (within 2 cm).
    fn the_tether_holds_a_drifting_rov_within_its_length_of_the_garage() {
        let drift = |tethered: bool| {
            let mut params = crate::vehicle::sub300();
            params.current_ned = Vector3::new(0.0, 0.5, 0.0);
            let garage = Vector3::new(0.0, 0.0, 40.0);
            let tether = Tether {
                length_m: 20.0,
                diameter_m: 0.02,
                drag_coefficient: 1.2,
                weight_in_water_n_m: 1.0,
                stiffness_n_m: 20_000.0,
                density_kg_m3: 1025.0,
            };
            params.tether = tethered.then_some((tether, garage));
            let mut rov = Rov::new(params).unwrap();
            let hands_off = RovControls {
                heading_auto: true,
                depth_auto: true,
                mode: RovMode::Run,
                ..RovControls::default()
            };
            run(&mut rov, &hands_off, 120.0);
            let position: Vector3<f64> = rov.state().eta.fixed_rows::<3>(0).into();
            (position, (position - garage).norm())
        };
        let (free, _) = drift(false);
        let (held, from_garage) = drift(true);
        assert!(free[1] > 40.0, "the free ROV drifts with the current: {free:?}");
        assert!(from_garage < 20.5, "{from_garage} m from the garage on 20 m of tether: {held:?}");
        assert!(held[1] > 15.0 && held[1] < 20.0, "it hangs down-current at the tether's reach: {held:?}");
        assert!((held[2] - 50.0).abs() < 0.1, "the depth hold keeps 50 m: {held:?}");
        assert!(held.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn hold_freezes_exactly_and_initial_condition_resets() {
        let mut rov = rov();
        let turning = RovControls {
            sticks: Sticks { x: 0.6, twist: 0.4, z: 0.2, ..Sticks::default() },
            mode: RovMode::Run,
            ..RovControls::default()
        };
        run(&mut rov, &turning, 10.0);
        let frozen = *rov.state();
        run(&mut rov, &RovControls { mode: RovMode::Hold, ..turning }, 20.0);
        assert_eq!(*rov.state(), frozen, "HOLD changes nothing, bit for bit");
        run(&mut rov, &turning, 1.0);
        assert_ne!(*rov.state(), frozen, "RUN goes on from where it was");
        rov.step(&RovControls { mode: RovMode::InitialCondition, ..turning }, H);
        assert_eq!(rov.state().eta, Vector6::new(0.0, 0.0, 50.0, 0.0, 0.0, 0.0));
        assert_eq!(rov.state().nu, Vector6::zeros());
    }

    #[test]
    /// Measured: settles within 1° after 10.3 s, 0.16° of overshoot, depth held within 4 cm.
    fn the_heading_hold_turns_ninety_degrees_and_settles() {
        let mut rov = rov();
        let auto = |selector: f64| RovControls {
            heading_auto: true,
            heading_selector_deg: selector,
            depth_auto: true,
            mode: RovMode::Run,
            ..RovControls::default()
        };
        run(&mut rov, &auto(0.0), 5.0);
        let (mut overshoot, mut settled_at, mut t) = (0.0f64, None, 0.0);
        let depth = rov.state().eta[2];
        while t < 90.0 {
            rov.step(&auto(90.0), H);
            t += H;
            let error = 90.0 - rov.heading_deg();
            overshoot = overshoot.max(-error);
            if error.abs() > 1.0 {
                settled_at = None;
            } else if settled_at.is_none() {
                settled_at = Some(t);
            }
        }
        let settled = settled_at.expect("settles within 1°");
        assert!(settled < 15.0, "settled after {settled:.1} s (the 15°/s setpoint ramp takes 6 s)");
        assert!(overshoot < 2.0, "overshoot {overshoot:.2}°");
        assert!(
            (rov.state().eta[2] - depth).abs() < 0.2,
            "the depth hold kept the depth: {} vs {depth}",
            rov.state().eta[2]
        );
    }
}
