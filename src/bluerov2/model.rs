//! The BlueROV2 as a [`VehicleModel`]: flown from the SUB 300 console's roles (bound once in
//! [`crate::rov::console`]), its displays the SUB 300's and three more thruster rpm.

use nalgebra::Vector6;

use super::BlueRov2;
use crate::dynamics::{ControlImage, Cues, Mode, RecordedState, VehicleModel};
use crate::roles::{RoleId, id};
use crate::rov::console::{self, MODE_ON};

/// The quantities the BlueROV2 gives, in the order of [`display_values`].
pub const QUANTITIES: [RoleId; 12] = [
    id("rov.thruster_rpm_1"),
    id("rov.thruster_rpm_2"),
    id("rov.thruster_rpm_3"),
    id("rov.thruster_rpm_4"),
    id("rov.thruster_rpm_5"),
    id("rov.thruster_rpm_6"),
    id("rov.thruster_rpm_7"),
    id("rov.thruster_rpm_8"),
    id("rov.heading_setpoint"),
    id("rov.heading"),
    id("rov.depth"),
    id("rov.depth_rate"),
];

/// The displays in the order of [`QUANTITIES`].
pub fn display_values(rov: &BlueRov2) -> [f64; 12] {
    let [r1, r2, r3, r4, r5, r6, r7, r8] = rov.thruster_rpm();
    let depth_rate_m_min = rov.depth_rate_m_s() * 60.0;
    let (setpoint, heading, depth) = (rov.heading_setpoint_deg(), rov.heading_deg(), rov.state().eta[2]);
    [r1, r2, r3, r4, r5, r6, r7, r8, setpoint, heading, depth, depth_rate_m_min]
}

impl VehicleModel for BlueRov2 {
    fn kind(&self) -> &'static str {
        "bluerov2"
    }

    fn step(&mut self, controls: &ControlImage, dt: f64) {
        BlueRov2::step(self, &console::controls_from(controls), dt);
    }

    fn step_with_wrench(&mut self, wrench: &[f64; 6], dt: f64) {
        BlueRov2::step_with_wrench(self, &Vector6::from(*wrench), dt);
    }

    fn set_start(&mut self, eta: &[f64; 6]) {
        BlueRov2::set_start(self, &Vector6::from(*eta));
    }

    fn mode(&self) -> Mode {
        BlueRov2::mode(self).runtime_mode()
    }

    fn cues(&self) -> Cues {
        BlueRov2::cues(self)
    }

    fn gravity(&self) -> f64 {
        self.params().gravity
    }

    fn quantities(&self) -> &'static [RoleId] {
        &QUANTITIES
    }

    fn read(&self, out: &mut [f64]) {
        let values = display_values(self);
        out[..values.len()].copy_from_slice(&values);
    }

    fn recorded_state(&self) -> RecordedState {
        let state = self.state();
        RecordedState { eta: state.eta, nu: state.nu, time_s: state.time_s }
    }

    fn arm_switch(&self) -> Option<RoleId> {
        Some(MODE_ON)
    }

    fn failures(&self) -> &'static [&'static str] {
        &console::THRUSTER_FAILURES[..self.params().thrusters.len()]
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
