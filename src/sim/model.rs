//! The UTNRS submersible as a [`VehicleModel`]: the cab's and the instructor's roles bound to
//! its [`Controls`] once, at compile time, and its instruments and indicators as quantities.

use nalgebra::Vector6;

use super::{Controls, KNOT, Submersible};
use crate::dynamics::{ControlImage, Mode, VehicleModel};
use crate::roles::{RoleId, id};

const THROTTLE_MAIN: RoleId = id("throttle.main");
const THROTTLE_ATHWARTSHIP: RoleId = id("throttle.athwartship");
const THROTTLE_AUX_LEFT: RoleId = id("throttle.aux_left");
const THROTTLE_AUX_RIGHT: RoleId = id("throttle.aux_right");
const RUDDER: RoleId = id("helm.rudder");
const STERN: RoleId = id("helm.stern_angle");
const BOW: RoleId = id("helm.bow_angle");
const VARIABLE_BALLAST: RoleId = id("ballast.variable_pump");
const CURRENT_SPEED: RoleId = id("instructor.current_speed");
const CURRENT_DIRECTION: RoleId = id("instructor.current_direction");
const ALTITUDE: RoleId = id("instructor.altitude");
const MAIN_FLOOD: RoleId = id("ballast.main_flood");
const DROP_WEIGHTS: [RoleId; 4] = [
    id("ballast.drop_weight_1"),
    id("ballast.drop_weight_2"),
    id("ballast.drop_weight_3"),
    id("ballast.drop_weight_4"),
];
const TRIM_PITCH_FORWARD: RoleId = id("trim.pitch_forward");
const TRIM_PITCH_AFT: RoleId = id("trim.pitch_aft");
const TRIM_ROLL_PORT: RoleId = id("trim.roll_port");
const TRIM_ROLL_STARBOARD: RoleId = id("trim.roll_starboard");
const ZERO_MODE: RoleId = id("console.zero_mode");
const FREEZE: RoleId = id("console.freeze");
const FAIL_MAIN: RoleId = id("instructor.fail_main_thruster");
const FAIL_ATHWARTSHIP: RoleId = id("instructor.fail_athwartship_thruster");
const FAIL_AUX: RoleId = id("instructor.fail_aux_thrusters");
const FAIL_TRIM: RoleId = id("instructor.fail_trim_pump");

/// Every role the UTNRS reads, in the cab's order.
const CONTROLS: [RoleId; 26] = [
    THROTTLE_MAIN,
    THROTTLE_ATHWARTSHIP,
    THROTTLE_AUX_LEFT,
    THROTTLE_AUX_RIGHT,
    RUDDER,
    STERN,
    BOW,
    VARIABLE_BALLAST,
    CURRENT_SPEED,
    CURRENT_DIRECTION,
    ALTITUDE,
    MAIN_FLOOD,
    DROP_WEIGHTS[0],
    DROP_WEIGHTS[1],
    DROP_WEIGHTS[2],
    DROP_WEIGHTS[3],
    TRIM_PITCH_FORWARD,
    TRIM_PITCH_AFT,
    TRIM_ROLL_PORT,
    TRIM_ROLL_STARBOARD,
    ZERO_MODE,
    FREEZE,
    FAIL_MAIN,
    FAIL_ATHWARTSHIP,
    FAIL_AUX,
    FAIL_TRIM,
];

/// The cab's controls as the control image gives them: trim buttons combined in pairs, the
/// altitude input only where the rig has one.
pub fn controls_from(image: &ControlImage) -> Controls {
    let pair = |plus: RoleId, minus: RoleId| i8::from(image.on(plus)) - i8::from(image.on(minus));
    let mut controls = Controls {
        throttle_main: image.value(THROTTLE_MAIN),
        throttle_athwartship: image.value(THROTTLE_ATHWARTSHIP),
        throttle_aux_left: image.value(THROTTLE_AUX_LEFT),
        throttle_aux_right: image.value(THROTTLE_AUX_RIGHT),
        rudder_deg: image.value(RUDDER),
        stern_deg: image.value(STERN),
        bow_deg: image.value(BOW),
        variable_ballast_pump: image.value(VARIABLE_BALLAST),
        main_ballast_flood: image.on(MAIN_FLOOD),
        drop_weight: DROP_WEIGHTS.map(|role| image.on(role)),
        trim_pitch: pair(TRIM_PITCH_FORWARD, TRIM_PITCH_AFT),
        trim_roll: pair(TRIM_ROLL_STARBOARD, TRIM_ROLL_PORT),
        current_speed_kn: image.value(CURRENT_SPEED),
        current_direction_deg: image.value(CURRENT_DIRECTION),
        altitude_input_ft: image.mapped(ALTITUDE).then(|| image.value(ALTITUDE)),
        zero_mode: image.on(ZERO_MODE),
        freeze: image.on(FREEZE),
        ..Controls::default()
    };
    let instructor = &image.instructor;
    let failures = &mut controls.failures;
    failures.main_thruster = image.on(FAIL_MAIN) || instructor.failed(0);
    failures.athwartship_thruster = image.on(FAIL_ATHWARTSHIP) || instructor.failed(1);
    failures.aux_thrusters = image.on(FAIL_AUX) || instructor.failed(2);
    failures.trim_pump = image.on(FAIL_TRIM) || instructor.failed(3);
    if let Some(current) = instructor.current {
        controls.current_speed_kn = current.speed_m_s() / KNOT;
        controls.current_direction_deg = current.towards_deg();
    }
    match instructor.mode {
        Some(Mode::Normal) => (controls.zero_mode, controls.freeze) = (false, false),
        Some(Mode::Freeze) => (controls.zero_mode, controls.freeze) = (false, true),
        Some(Mode::Zero) => controls.zero_mode = true,
        None => {}
    }
    controls
}

/// The role values that give `controls` through [`controls_from`] (the inverse, as an FMU of
/// the vehicle takes them): every role of [`CONTROLS`] but the altitude input when the controls
/// have none; buttons 1 or 0.
pub fn role_values(controls: &Controls) -> impl Iterator<Item = (RoleId, f64)> {
    let on = |b: bool| f64::from(u8::from(b));
    let f = &controls.failures;
    let values = [
        (THROTTLE_MAIN, controls.throttle_main),
        (THROTTLE_ATHWARTSHIP, controls.throttle_athwartship),
        (THROTTLE_AUX_LEFT, controls.throttle_aux_left),
        (THROTTLE_AUX_RIGHT, controls.throttle_aux_right),
        (RUDDER, controls.rudder_deg),
        (STERN, controls.stern_deg),
        (BOW, controls.bow_deg),
        (VARIABLE_BALLAST, controls.variable_ballast_pump),
        (CURRENT_SPEED, controls.current_speed_kn),
        (CURRENT_DIRECTION, controls.current_direction_deg),
        (ALTITUDE, controls.altitude_input_ft.unwrap_or(f64::NAN)),
        (MAIN_FLOOD, on(controls.main_ballast_flood)),
        (DROP_WEIGHTS[0], on(controls.drop_weight[0])),
        (DROP_WEIGHTS[1], on(controls.drop_weight[1])),
        (DROP_WEIGHTS[2], on(controls.drop_weight[2])),
        (DROP_WEIGHTS[3], on(controls.drop_weight[3])),
        (TRIM_PITCH_FORWARD, on(controls.trim_pitch > 0)),
        (TRIM_PITCH_AFT, on(controls.trim_pitch < 0)),
        (TRIM_ROLL_PORT, on(controls.trim_roll < 0)),
        (TRIM_ROLL_STARBOARD, on(controls.trim_roll > 0)),
        (ZERO_MODE, on(controls.zero_mode)),
        (FREEZE, on(controls.freeze)),
        (FAIL_MAIN, on(f.main_thruster)),
        (FAIL_ATHWARTSHIP, on(f.athwartship_thruster)),
        (FAIL_AUX, on(f.aux_thrusters)),
        (FAIL_TRIM, on(f.trim_pump)),
    ];
    let has_altitude = controls.altitude_input_ft.is_some();
    values.into_iter().filter(move |(role, _)| has_altitude || *role != ALTITUDE)
}

/// The failures the instructor can set (the instructor's station's emergencies, seed 000), in
/// the order of [`crate::dynamics::Instructor::failures`]' bits.
pub const FAILURES: [&str; 4] = ["main_thruster", "athwartship_thruster", "aux_thrusters", "trim_pump"];

/// Implements [`VehicleModel`] for a vehicle flown from the UTNRS cab, once for every such
/// vehicle: its mode, the cab's instruments and indicators as its quantities, and the failures
/// `$failures` names; the methods in braces (its controls and starts) are its own.
macro_rules! cab_vehicle_model {
    ($vehicle:ty, $kind:literal, $failures:path, { $($own:tt)* }) => {
        $crate::dynamics::vehicle_model!($vehicle, $kind, {
            fn mode(&self) -> $crate::dynamics::Mode {
                <$vehicle>::mode(self)
            }

            fn quantities(&self) -> &'static [$crate::roles::RoleId] {
                &$crate::sim::Instruments::QUANTITIES
            }

            fn read(&self, out: &mut [f64]) {
                self.instruments().write(out);
            }

            fn failures(&self) -> &'static [&'static str] {
                &$failures
            }

            $($own)*
        });
    };
}
pub(crate) use cab_vehicle_model;

cab_vehicle_model!(Submersible, "utnrs", FAILURES, {
    fn controls(&self) -> &'static [RoleId] {
        &CONTROLS
    }

    fn step(&mut self, controls: &ControlImage, dt: f64) {
        Submersible::step(self, &controls_from(controls), dt);
    }

    fn step_with_wrench(&mut self, wrench: &[f64; 6], dt: f64) {
        Submersible::step_with_wrench(self, &Controls::default(), &Vector6::from(*wrench), dt);
    }

    fn set_start(&mut self, eta: &[f64; 6], speed_m_s: f64) {
        let nu = Vector6::new(speed_m_s, 0.0, 0.0, 0.0, 0.0, 0.0);
        let state = super::State { eta: Vector6::from(*eta), nu, ..*self.state() };
        self.set_state(state);
    }

    fn floor_depth_m(&self) -> Option<f64> {
        Some(self.params().floor_depth_m)
    }
});

impl From<Submersible> for Box<dyn VehicleModel> {
    fn from(submersible: Submersible) -> Self {
        Box::new(submersible)
    }
}
