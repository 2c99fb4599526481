//! BlueROV2 profiles (`kind = "bluerov2"`): the serde mirror (`deny_unknown_fields`, SI units in
//! the keys) and stage two, the checks that give the [`BlueRov2Params`] of
//! [`crate::bluerov2`]. The holds, the initial condition and the current take the SUB 300
//! profile's tables and keys.

use nalgebra::{Vector3, Vector6};
use toml::Spanned;

use super::bluerov2_raw::{RawBlueRov2, RawThruster};
use super::{Checker, VehicleError, check_with};
use crate::bluerov2::{AttitudeHold, BlueRov2, BlueRov2Params, MAX_THRUSTERS, ThrustCurve, Thruster};
use crate::dynamics::rigid_body::{BodyParams, Diagonals};
use crate::dynamics::{Integrator, VehicleModel};
use crate::profile::error::{LoadError, ProfileErrors};

/// The BlueROV2 of a `kind = "bluerov2"` profile's text, at its initial condition (RK4).
pub fn build(file: &str, text: &str, _: Integrator) -> Result<Box<dyn VehicleModel>, VehicleError> {
    let params = parse(file, text).map_err(LoadError::Invalid)?;
    let model =
        BlueRov2::new(params).map_err(|e| LoadError::Model { file: file.to_owned(), why: e.to_string() })?;
    Ok(Box::new(model))
}

/// Validates a BlueROV2 profile's text; `file` names it in errors.
pub fn parse(file: &str, text: &str) -> Result<BlueRov2Params, ProfileErrors> {
    check_with(file, text, |checker, raw: &RawBlueRov2| checker.build_bluerov2(raw))
}

impl Checker<'_> {
    fn build_bluerov2(&mut self, raw: &RawBlueRov2) -> BlueRov2Params {
        self.kind(&raw.kind, "bluerov2");
        let body = &raw.rigid_body;
        let mass_kg = self.positive(&body.mass_kg, "rigid_body.mass_kg");
        let inertia = self.positive_each(&body.inertia_kg_m2, "rigid_body.inertia_kg_m2", false);
        let gravity = self.positive(&body.gravity_m_s2, "rigid_body.gravity_m_s2");
        let density = self.positive(&body.water_density_kg_m3, "rigid_body.water_density_kg_m3");
        let volume = self.positive(&body.displaced_volume_m3, "rigid_body.displaced_volume_m3");
        let hydro = &raw.hydrodynamics;
        let added = self.positive_each(&hydro.added_mass, "hydrodynamics.added_mass", true);
        let linear = self.positive_each(&hydro.linear_damping, "hydrodynamics.linear_damping", true);
        let quadratic = self.positive_each(&hydro.quadratic_damping, "hydrodynamics.quadratic_damping", true);
        let diagonals =
            Diagonals { inertia, added_mass: added, linear_damping: linear, quadratic_damping: quadratic };
        let r_b = self.finite_vector(&body.cb_from_cg_m, "rigid_body.cb_from_cg_m");
        BlueRov2Params {
            name: raw.vehicle.name.clone(),
            body: BodyParams::diagonal(
                mass_kg,
                diagonals,
                r_b,
                mass_kg * gravity,
                density * volume * gravity,
            ),
            gravity,
            thrusters: self.bluerov2_thrusters(&raw.thruster),
            curve: self.thrust_curve(&raw.thrust_curve.rows),
            thrust_lag_s: self.positive(&raw.thrust_curve.lag_s, "thrust_curve.lag_s"),
            full_scale: self.positive_each(&raw.control.full_scale, "control.full_scale", false),
            attitude: AttitudeHold {
                kp_n_m_per_rad: self.non_negative(&raw.attitude.kp_n_m_per_rad, "attitude.kp_n_m_per_rad"),
                kd_n_m_s_per_rad: self
                    .non_negative(&raw.attitude.kd_n_m_s_per_rad, "attitude.kd_n_m_s_per_rad"),
            },
            heading_gains: self.gains(&raw.heading, "heading"),
            depth_gains: self.gains(&raw.depth, "depth"),
            initial_eta: raw.initial_condition.as_ref().map_or_else(Vector6::zeros, |i| self.initial_eta(i)),
            current_ned: raw.environment.as_ref().map_or_else(Vector3::zeros, |e| {
                self.finite_vector(&e.current_ned_m_s, "environment.current_ned_m_s")
            }),
        }
    }

    fn bluerov2_thrusters(&mut self, raw: &Spanned<Vec<RawThruster>>) -> Vec<Thruster> {
        let count = raw.get_ref().len();
        if !(1..=MAX_THRUSTERS).contains(&count) {
            let message = format!("{count} thrusters: the model takes 1 to {MAX_THRUSTERS}");
            self.report(raw.span(), "thruster", &message, Some("one [[thruster]] table per thruster".into()));
        }
        let mut thrusters = Vec::with_capacity(count);
        for (i, t) in raw.get_ref().iter().enumerate() {
            let position_m = self.finite_vector(&t.position_m, &format!("thruster[{i}].position_m"));
            let direction = self.finite_vector(&t.direction, &format!("thruster[{i}].direction"));
            if direction.norm() < 1e-9 {
                let key = format!("thruster[{i}].direction");
                self.report(
                    t.direction.span(),
                    &key,
                    "must not be zero",
                    Some("a unit vector, body axes".into()),
                );
            }
            thrusters.push(Thruster { position_m, direction: direction.normalize() });
        }
        thrusters
    }

    fn thrust_curve(&mut self, raw: &Spanned<Vec<[f64; 3]>>) -> ThrustCurve {
        let rows = raw.get_ref().clone();
        let key = "thrust_curve.rows";
        let hint = Some("[[command, thrust_n, rpm], ...] from command -1 to 1".to_owned());
        let finite = rows.iter().flatten().all(|v| v.is_finite());
        let ordered = rows.windows(2).all(|p| p[1][0] > p[0][0] && p[1][1] >= p[0][1] && p[1][2] >= p[0][2]);
        let spans = rows.first().is_some_and(|r| r[0] == -1.0) && rows.last().is_some_and(|r| r[0] == 1.0);
        let thrusts = rows.first().is_some_and(|r| r[1] < 0.0) && rows.last().is_some_and(|r| r[1] > 0.0);
        if !(finite && ordered && spans && thrusts && rows.len() >= 2) {
            let message = "rows must be finite, commands rising from -1 to 1, thrust and rpm never falling, thrust negative at -1 and positive at 1";
            self.report(raw.span(), key, message, hint);
        }
        ThrustCurve { rows }
    }
}
