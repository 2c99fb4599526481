//! The SUB 300 as a [`VehicleModel`]: its console's roles (joystick, thumbwheels, heading
//! selector, the holds and the simulator mode selector) bound to [`RovControls`] once, at
//! compile time; its displays as quantities; its ON/OFF switch arming the outputs on a console
//! without an arm switch.
//!
//! The mode selector maps onto the runtime's modes by [`RovMode::runtime_mode`]: RUN is normal,
//! HOLD is freeze (everything stops, bit for bit), INITIAL CONDITION and OFF are zero. A stale
//! selector, or one between positions, holds: neither may throw a session back to its start.

use nalgebra::Vector3;

use super::allocation::Sticks;
use super::vehicle::{Rov, RovControls, RovMode};
use crate::dynamics::{ControlImage, Mode, VehicleModel};
use crate::roles::{RoleId, id};

const JOYSTICK_X: RoleId = id("joystick.x");
const JOYSTICK_Y: RoleId = id("joystick.y");
const JOYSTICK_TWIST: RoleId = id("joystick.twist");
const JOYSTICK_Z: RoleId = id("joystick.z");
const TRIM_X: RoleId = id("joystick.trim_x");
const TRIM_Y: RoleId = id("joystick.trim_y");
const TRIM_YAW: RoleId = id("joystick.trim_yaw");
const HEADING_SELECTOR: RoleId = id("heading.setpoint");
const HEADING_AUTO: RoleId = id("heading.auto");
const DEPTH_AUTO: RoleId = id("depth.auto");
/// The simulator's ON/OFF switch.
pub const MODE_ON: RoleId = id("mode.on");
const MODE_INITIAL_CONDITION: RoleId = id("mode.initial_condition");
const MODE_RUN: RoleId = id("mode.run");
const MODE_HOLD: RoleId = id("mode.hold");

/// Every role a vehicle on the SUB 300 console reads.
pub const CONTROLS: [RoleId; 14] = [
    JOYSTICK_X,
    JOYSTICK_Y,
    JOYSTICK_TWIST,
    JOYSTICK_Z,
    TRIM_X,
    TRIM_Y,
    TRIM_YAW,
    HEADING_SELECTOR,
    HEADING_AUTO,
    DEPTH_AUTO,
    MODE_ON,
    MODE_INITIAL_CONDITION,
    MODE_RUN,
    MODE_HOLD,
];

/// The quantities the SUB 300's displays give, in the order of [`display_values`].
pub const QUANTITIES: [RoleId; 9] = [
    id("rov.thruster_rpm_1"),
    id("rov.thruster_rpm_2"),
    id("rov.thruster_rpm_3"),
    id("rov.thruster_rpm_4"),
    id("rov.thruster_rpm_5"),
    id("rov.heading_setpoint"),
    id("rov.heading"),
    id("rov.depth"),
    id("rov.depth_rate"),
];

/// The SUB 300's displays in the order of [`QUANTITIES`].
pub fn display_values(rov: &Rov) -> [f64; 9] {
    let d = rov.displays();
    let [r1, r2, r3, r4, r5] = d.thruster_rpm;
    [r1, r2, r3, r4, r5, d.heading_setpoint_deg, d.heading_deg, d.depth_m, d.depth_rate_m_min]
}

/// The joystick and thumbwheels as the control image gives them.
pub fn sticks_from(image: &ControlImage) -> Sticks {
    Sticks {
        x: image.value(JOYSTICK_X),
        y: image.value(JOYSTICK_Y),
        twist: image.value(JOYSTICK_TWIST),
        z: image.value(JOYSTICK_Z),
        trim_x: image.value(TRIM_X),
        trim_y: image.value(TRIM_Y),
        trim_yaw: image.value(TRIM_YAW),
    }
}

/// The SUB 300 console's controls as the control image gives them.
pub fn controls_from(image: &ControlImage) -> RovControls {
    RovControls {
        sticks: sticks_from(image),
        heading_auto: image.on(HEADING_AUTO),
        heading_selector_deg: image.value(HEADING_SELECTOR),
        depth_auto: image.on(DEPTH_AUTO),
        mode: instructor_mode(selector_mode(image), image.instructor.mode),
        current_ned: image.instructor.current.map(|c| Vector3::from(c.ned_m_s)),
        failed_thrusters: (image.instructor.failures & 0xFF) as u8,
    }
}

/// The selector's mode under the instructor's: RUN, HOLD or INITIAL CONDITION as the
/// instructor sets them, but never out of OFF (the console's ON/OFF switch is the pilot's).
pub fn instructor_mode(selected: RovMode, instructor: Option<Mode>) -> RovMode {
    match (selected, instructor) {
        (RovMode::Off, _) | (_, None) => selected,
        (_, Some(Mode::Normal)) => RovMode::Run,
        (_, Some(Mode::Freeze)) => RovMode::Hold,
        (_, Some(Mode::Zero)) => RovMode::InitialCondition,
    }
}

/// The mode the selector's contacts select. A console without a selector runs; one with only
/// an ON switch runs while it is on.
pub fn selector_mode(image: &ControlImage) -> RovMode {
    let positions = [MODE_INITIAL_CONDITION, MODE_RUN, MODE_HOLD];
    let positions_mapped = positions.iter().any(|&p| image.mapped(p));
    let on_mapped = image.mapped(MODE_ON);
    if !on_mapped && !positions_mapped {
        return RovMode::Run;
    }
    let contacts = positions.iter().chain(on_mapped.then_some(&MODE_ON));
    if contacts.filter(|&&c| image.mapped(c)).any(|&c| !image.fresh(c)) {
        return RovMode::Hold;
    }
    if on_mapped && !image.on(MODE_ON) {
        return RovMode::Off;
    }
    let on = |role| image.mapped(role) && image.on(role);
    match (positions_mapped, on(MODE_HOLD), on(MODE_INITIAL_CONDITION), on(MODE_RUN)) {
        (false, ..) => RovMode::Run,
        (true, true, ..) => RovMode::Hold,
        (true, false, true, _) => RovMode::InitialCondition,
        (true, false, false, true) => RovMode::Run,
        (true, false, false, false) => RovMode::Hold,
    }
}

/// Implements [`VehicleModel`] for a vehicle flown from the SUB 300 console, once for every
/// such vehicle: its controls from [`controls_from`], its mode selector's runtime mode, the
/// ON/OFF switch arming the outputs, the thruster failures of its first `$thrusters(self)`
/// thrusters, and its displays (`$displays(self)`, in the order of `$quantities`).
macro_rules! console_rov_model {
    ($vehicle:ty, $kind:literal, $quantities:path, $displays:path, $thrusters:expr) => {
        $crate::dynamics::vehicle_model!($vehicle, $kind, {
            fn step(&mut self, controls: &$crate::dynamics::ControlImage, dt: f64) {
                <$vehicle>::step(self, &$crate::rov::console::controls_from(controls), dt);
            }

            fn step_with_wrench(&mut self, wrench: &[f64; 6], dt: f64) {
                <$vehicle>::step_with_wrench(self, &::nalgebra::Vector6::from(*wrench), dt);
            }

            fn set_start(&mut self, eta: &[f64; 6], speed_m_s: f64) {
                <$vehicle>::set_start(self, &::nalgebra::Vector6::from(*eta), speed_m_s);
            }

            fn mode(&self) -> $crate::dynamics::Mode {
                <$vehicle>::mode(self).runtime_mode()
            }

            fn controls(&self) -> &'static [$crate::roles::RoleId] {
                &$crate::rov::console::CONTROLS
            }

            fn quantities(&self) -> &'static [$crate::roles::RoleId] {
                &$quantities
            }

            fn read(&self, out: &mut [f64]) {
                let values = $displays(self);
                out[..values.len()].copy_from_slice(&values);
            }

            fn arm_switch(&self) -> Option<$crate::roles::RoleId> {
                Some($crate::rov::console::MODE_ON)
            }

            fn failures(&self) -> &'static [&'static str] {
                let thrusters: fn(&$vehicle) -> usize = $thrusters;
                &$crate::rov::console::THRUSTER_FAILURES[..thrusters(self)]
            }
        });
    };
}
pub(crate) use console_rov_model;

console_rov_model!(Rov, "sub300", QUANTITIES, display_values, |_| crate::rov::allocation::THRUSTERS);

/// The failures an instructor can set on an ROV of the SUB 300 console: a failed thruster
/// stops (the allocation does not know, as a pilot's would not), by thruster number; the SUB 300
/// has the first five, the BlueROV2 all eight.
pub const THRUSTER_FAILURES: [&str; 8] = [
    "thruster_1",
    "thruster_2",
    "thruster_3",
    "thruster_4",
    "thruster_5",
    "thruster_6",
    "thruster_7",
    "thruster_8",
];

impl From<Rov> for Box<dyn VehicleModel> {
    fn from(rov: Rov) -> Self {
        Box::new(rov)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The selector's contacts: (role, fresh, on).
    fn selector(contacts: &[(RoleId, bool, bool)]) -> RovMode {
        let mut image = ControlImage::default();
        for &(role, fresh, on) in contacts {
            image.set(role, f64::from(u8::from(fresh && on)), fresh);
        }
        selector_mode(&image)
    }

    #[test]
    fn the_mode_selector_reads_as_the_seed_names_its_positions_and_holds_when_unsure() {
        let fresh = |role, on| (role, true, on);
        let all = |on: bool, ic: bool, run: bool, hold: bool| {
            selector(&[
                fresh(MODE_ON, on),
                fresh(MODE_INITIAL_CONDITION, ic),
                fresh(MODE_RUN, run),
                fresh(MODE_HOLD, hold),
            ])
        };
        assert_eq!(all(false, false, true, false), RovMode::Off, "OFF whatever the selector says");
        assert_eq!(all(true, true, false, false), RovMode::InitialCondition);
        assert_eq!(all(true, false, true, false), RovMode::Run);
        assert_eq!(all(true, false, false, true), RovMode::Hold);
        assert_eq!(all(true, false, true, true), RovMode::Hold, "two contacts: HOLD wins");
        assert_eq!(all(true, false, false, false), RovMode::Hold, "between positions");
        let stale = selector(&[fresh(MODE_ON, true), (MODE_RUN, false, false)]);
        assert_eq!(stale, RovMode::Hold, "a stale contact holds, never resets");
        assert_eq!(selector(&[]), RovMode::Run, "a console without a selector runs");
        assert_eq!(selector(&[fresh(MODE_ON, true)]), RovMode::Run, "only an ON switch: on runs");
    }
}
