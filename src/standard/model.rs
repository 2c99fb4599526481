//! A standard-equations vehicle as a [`VehicleModel`], flown from the UTNRS cab's roles: the
//! main throttle sets the shaft speed (full ahead is the propeller's largest rpm), the helm's
//! rudder, stern and bow angle controls command the rudder, the stern planes and both bow planes.
//! The cab keeps its own senses, as the UTNRS flies: a positive rudder turns the vehicle to
//! starboard and a positive stern or bow angle pitches its bow up; the standard equations' δr
//! (positive to port) and δs (positive bow down) are their negatives. The dials show the cab's
//! angles. It gives the cab's 14 instruments and 5 indicators: those of equipment it does not
//! have (side and auxiliary thrusters, ballast, mercury trim) read 0 and stay dark.

use nalgebra::Vector3;

use super::propulsion::Propeller;
use super::{Commands, StandardVehicle};
use crate::dynamics::{ControlImage, Mode};
use crate::roles::{RoleId, id};
use crate::sim::model::cab_vehicle_model;
use crate::sim::{FT, Instruments, KNOT};

const THROTTLE_MAIN: RoleId = id("throttle.main");
const RUDDER: RoleId = id("helm.rudder");
const STERN: RoleId = id("helm.stern_angle");
const BOW: RoleId = id("helm.bow_angle");
const CURRENT_SPEED: RoleId = id("instructor.current_speed");
const CURRENT_DIRECTION: RoleId = id("instructor.current_direction");
const ZERO_MODE: RoleId = id("console.zero_mode");
const FREEZE: RoleId = id("console.freeze");
const FAIL_MAIN: RoleId = id("instructor.fail_main_thruster");

/// Every role a standard-equations vehicle reads.
const CONTROLS: [RoleId; 9] =
    [THROTTLE_MAIN, RUDDER, STERN, BOW, CURRENT_SPEED, CURRENT_DIRECTION, ZERO_MODE, FREEZE, FAIL_MAIN];

/// The failures an instructor can set, in the order of the failure bits: the propeller stops;
/// the rudder or the stern planes jam where they are.
pub const FAILURES: [&str; 3] = ["propeller", "rudder_jammed", "stern_planes_jammed"];

/// The commands the cab's controls give.
pub fn commands_from(image: &ControlImage, propeller: &Propeller) -> Commands {
    let angle = |role: RoleId| image.value(role).to_radians();
    let instructor = &image.instructor;
    let propeller_failed = image.on(FAIL_MAIN) || instructor.failed(0);
    let throttle = image.value(THROTTLE_MAIN);
    Commands {
        deflections_rad: [-angle(RUDDER), -angle(STERN), angle(BOW), angle(BOW)],
        rpm: if propeller_failed || !throttle.is_finite() {
            0.0
        } else {
            throttle.clamp(-1.0, 1.0) * propeller.max_rpm
        },
        jammed: [instructor.failed(1), instructor.failed(2), false, false],
    }
}

/// The role values that give `commands` through [`commands_from`] (the inverse, as an FMU of
/// the vehicle takes them): the angles and the throttle, the buttons released, and no current
/// (the vehicle's own). Both bow planes take the port one's angle.
pub fn role_values(commands: &Commands, propeller: &Propeller) -> [(RoleId, f64); 7] {
    let [rudder, stern, bow, _] = commands.deflections_rad;
    [
        (THROTTLE_MAIN, commands.rpm / propeller.max_rpm),
        (RUDDER, -rudder.to_degrees()),
        (STERN, -stern.to_degrees()),
        (BOW, bow.to_degrees()),
        (ZERO_MODE, 0.0),
        (FREEZE, 0.0),
        (FAIL_MAIN, 0.0),
    ]
}

/// The mode the cab's buttons and the instructor select: zero over freeze over normal.
pub fn mode_from(image: &ControlImage) -> Mode {
    match image.instructor.mode {
        Some(mode) => mode,
        None if image.on(ZERO_MODE) => Mode::Zero,
        None if image.on(FREEZE) => Mode::Freeze,
        None => Mode::Normal,
    }
}

/// The current the instructor sets (the station's, else the cab's speed and direction inputs
/// where the cab maps them; else the profile's), NED, m/s.
pub fn current_from(image: &ControlImage) -> Option<Vector3<f64>> {
    if let Some(current) = image.instructor.current {
        return Some(Vector3::from(current.ned_m_s));
    }
    if !image.mapped(CURRENT_SPEED) {
        return None;
    }
    let speed = image.value(CURRENT_SPEED).max(0.0) * KNOT;
    let (sin, cos) = image.value(CURRENT_DIRECTION).to_radians().sin_cos();
    Some(Vector3::new(speed * cos, speed * sin, 0.0))
}

impl StandardVehicle {
    /// The cab's instruments and indicators.
    pub fn instruments(&self) -> Instruments {
        let p = self.params();
        let s = self.state();
        let velocity = self.velocity_ned();
        let [rudder, stern, bow_port, bow_starboard] = s.deflections_rad;
        Instruments {
            depth_ft: (s.eta[2] / FT).max(0.0),
            depth_rate_ft_min: velocity[2] / FT * 60.0,
            fathometer_ft: ((p.floor_depth_m - s.eta[2]) / FT).max(0.0),
            heading_deg: s.eta[5].to_degrees().rem_euclid(360.0),
            speed_over_bottom_kn: velocity.fixed_rows::<2>(0).norm() / KNOT,
            speed_through_water_kn: (velocity - self.current_ned()).norm() / KNOT,
            main_thruster_speed_kn: p.propeller.advance_speed(s.rpm).abs() / KNOT,
            side_thruster_speed_kn: 0.0,
            aux_thruster_speed_kn: 0.0,
            rudder_angle_deg: -rudder.to_degrees(),
            stern_angle_deg: -stern.to_degrees(),
            bow_angle_deg: ((bow_port + bow_starboard) / 2.0).to_degrees(),
            pitch_deg: s.eta[4].to_degrees(),
            roll_deg: s.eta[3].to_degrees(),
            indicators: [false; 5],
        }
    }
}

cab_vehicle_model!(StandardVehicle, "standard_equations", FAILURES, {
    fn controls(&self) -> &'static [RoleId] {
        &CONTROLS
    }

    fn step(&mut self, controls: &ControlImage, dt: f64) {
        let commands = commands_from(controls, &self.params().propeller);
        StandardVehicle::step(self, &commands, current_from(controls), mode_from(controls), dt);
    }

    fn step_with_wrench(&mut self, wrench: &[f64; 6], dt: f64) {
        StandardVehicle::step_with_wrench(self, &(*wrench).into(), dt);
    }

    fn set_start(&mut self, eta: &[f64; 6], speed_m_s: f64) {
        StandardVehicle::set_start(self, &(*eta).into(), speed_m_s);
    }

    fn floor_depth_m(&self) -> Option<f64> {
        Some(self.params().floor_depth_m)
    }
});
