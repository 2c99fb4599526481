//! The BlueROV2 as a [`VehicleModel`]: flown from the SUB 300 console's roles (bound once in
//! [`crate::rov::console`]), its displays the SUB 300's and three more thruster rpm.

use super::BlueRov2;
use crate::roles::{RoleId, id};
use crate::rov::console::console_rov_model;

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

console_rov_model!(BlueRov2, "bluerov2", QUANTITIES, display_values, |rov| rov.params().thrusters.len());
