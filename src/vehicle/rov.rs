//! ROV vehicle profiles (`[rov]`, `[propeller]`, `[[thruster]]`, `[heading]`, `[depth]`,
//! optional `[tether]` and `[environment]`): stage two, the checks of the serde mirror in
//! [`super::rov_raw`], producing the [`RovParams`] of the SUB 300 model. Same two stages and
//! error quality as the other profiles.

use nalgebra::{Vector3, Vector6};
use toml::Spanned;

use super::{Checker, VehicleError, check_with};
use crate::dynamics::rigid_body::{BodyParams, Diagonals};
use crate::dynamics::{Integrator, VehicleModel};
use std::f64::consts::TAU;

use super::rov_raw::{RawGains, RawInitialCondition, RawPropeller, RawRovProfile, RawTether, RawThruster};
use crate::profile::error::{LoadError, ProfileErrors};
use crate::rov::allocation::{Allocation, Mount, THRUSTERS};
use crate::rov::heading::Gains;
use crate::rov::tether::Tether;
use crate::rov::thruster::{FourQuadrant, Propeller};
use crate::rov::vehicle::{Rov, RovParams};

/// The SUB 300 of a `kind = "sub300"` profile's text, at its initial condition (it always runs
/// RK4).
pub fn build(file: &str, text: &str, _: Integrator) -> Result<Box<dyn VehicleModel>, VehicleError> {
    let params = parse(file, text).map_err(LoadError::Invalid)?;
    let model =
        Rov::new(params).map_err(|e| LoadError::Model { file: file.to_owned(), why: e.to_string() })?;
    Ok(Box::new(model))
}

/// Validates an ROV profile's text; `file` names it in errors.
pub fn parse(file: &str, text: &str) -> Result<RovParams, ProfileErrors> {
    check_with(file, text, |checker, raw: &RawRovProfile| checker.build_rov(raw))
}

impl Checker<'_> {
    pub(super) fn positive_each<const N: usize>(
        &mut self,
        value: &Spanned<[f64; N]>,
        key: &str,
        zero_allowed: bool,
    ) -> [f64; N] {
        let v = *value.get_ref();
        if v.iter().any(|x| !x.is_finite() || *x < 0.0 || (!zero_allowed && *x == 0.0)) {
            let what = if zero_allowed { "must all be zero or more" } else { "must all be positive" };
            self.report(value.span(), key, what, None);
        }
        v
    }

    fn build_rov(&mut self, raw: &RawRovProfile) -> RovParams {
        self.kind(&raw.kind, "sub300");
        let r = &raw.rov;
        let mass_kg = self.positive(&r.mass_kg, "rov.mass_kg");
        let inertia = self.positive_each(&r.inertia_kg_m2, "rov.inertia_kg_m2", false);
        let added = self.positive_each(&r.added_mass, "rov.added_mass", true);
        let linear = self.positive_each(&r.linear_damping, "rov.linear_damping", true);
        let quadratic = self.positive_each(&r.quadratic_damping, "rov.quadratic_damping", true);
        let full_scale = self.positive_each(&r.full_scale, "rov.full_scale", false);
        let gravity = self.positive(&r.gravity_m_s2, "rov.gravity_m_s2");
        let density = self.positive(&r.water_density_kg_m3, "rov.water_density_kg_m3");
        let cb_above = self.non_negative(&r.cb_above_cg_m, "rov.cb_above_cg_m");
        let positive = *r.positive_buoyancy_kgf.get_ref();
        if !positive.is_finite() {
            self.report(
                r.positive_buoyancy_kgf.span(),
                "rov.positive_buoyancy_kgf",
                "must be a finite number",
                None,
            );
        }
        let diagonals =
            Diagonals { inertia, added_mass: added, linear_damping: linear, quadratic_damping: quadratic };
        let r_b = Vector3::new(0.0, 0.0, -cb_above);
        RovParams {
            body: BodyParams::diagonal(
                mass_kg,
                diagonals,
                r_b,
                mass_kg * gravity,
                (mass_kg + positive) * gravity,
            ),
            mounts: self.mounts(&raw.thruster),
            propeller: self.propeller(&raw.propeller, density),
            full_scale,
            heading_gains: self.gains(&raw.heading, "heading"),
            depth_gains: self.gains(&raw.depth, "depth"),
            tether: raw.tether.as_ref().map(|t| self.tether(t, density)),
            current_ned: raw.environment.as_ref().map_or_else(Vector3::zeros, |e| {
                self.finite_vector(&e.current_ned_m_s, "environment.current_ned_m_s")
            }),
            gravity,
            initial_eta: raw.initial_condition.as_ref().map_or_else(Vector6::zeros, |i| self.initial_eta(i)),
        }
    }

    pub(super) fn initial_eta(&mut self, raw: &RawInitialCondition) -> Vector6<f64> {
        let position = self.finite_vector(&raw.position_ned_m, "initial_condition.position_ned_m");
        let heading = *raw.heading_deg.get_ref();
        if !heading.is_finite() {
            let key = "initial_condition.heading_deg";
            self.report(raw.heading_deg.span(), key, "must be a finite number", Some("0 .. 360".into()));
        }
        Vector6::new(position[0], position[1], position[2], 0.0, 0.0, heading.to_radians().rem_euclid(TAU))
    }

    fn mounts(&mut self, raw: &Spanned<Vec<RawThruster>>) -> [Mount; THRUSTERS] {
        let thrusters = raw.get_ref();
        if thrusters.len() != THRUSTERS {
            self.report(
                raw.span(),
                "thruster",
                format!("the SUB 300 model has {THRUSTERS} thrusters, not {}", thrusters.len()),
                Some("four horizontal [[thruster]] entries, then the vertical one".into()),
            );
        }
        let idle = Mount { position_m: Vector3::zeros(), direction: Vector3::z(), thrust_max_n: 1.0 };
        let mounts: [Mount; THRUSTERS] = std::array::from_fn(|i| {
            let Some(t) = thrusters.get(i) else { return idle };
            let key = |k: &str| format!("thruster[{i}].{k}");
            let direction = self.finite_vector(&t.direction, &key("direction"));
            if direction.norm() < 1e-9 {
                self.report(
                    t.direction.span(),
                    key("direction"),
                    "must not be zero",
                    Some("a unit vector, e.g. [0.0, 0.0, 1.0]".into()),
                );
            }
            Mount {
                position_m: self.finite_vector(&t.position_m, &key("position_m")),
                direction: direction.try_normalize(1e-9).unwrap_or_else(Vector3::z),
                thrust_max_n: self.positive(&t.thrust_max_n, &key("thrust_max_n")),
            }
        });
        if thrusters.len() == THRUSTERS && Allocation::new(&mounts).is_err() {
            self.report(
                raw.span(),
                "thruster",
                "these thrusters cannot give every surge, sway, heave and yaw command",
                Some("four horizontal thrusters in X-Y configuration and one vertical".into()),
            );
        }
        mounts
    }

    fn propeller(&mut self, raw: &RawPropeller, density: f64) -> Propeller {
        let points = raw.four_quadrant.get_ref().iter().map(|&[b, ct, cq]| (b, ct, cq)).collect();
        let table = FourQuadrant::new(points).unwrap_or_else(|error| {
            self.report(
                raw.four_quadrant.span(),
                "propeller.four_quadrant",
                error.to_string(),
                Some("[beta°, C_T*, C_Q*] rows, beta rising from 0 to below 360".into()),
            );
            FourQuadrant::new(vec![(0.0, 0.0, 0.0), (90.0, 0.0, 0.0), (180.0, 0.0, 0.0), (270.0, 0.0, 0.0)])
                .expect("a valid table")
        });
        Propeller {
            diameter_m: self.positive(&raw.diameter_m, "propeller.diameter_m"),
            table,
            power_max_w: self.positive(&raw.power_max_w, "propeller.power_max_w"),
            density_kg_m3: density,
        }
    }

    pub(super) fn gains(&mut self, raw: &RawGains, table: &str) -> Gains {
        let mut check = |v: &Spanned<f64>, k: &str| self.non_negative(v, &format!("{table}.{k}"));
        Gains {
            kp: check(&raw.kp, "kp"),
            kd: check(&raw.kd, "kd"),
            ki: check(&raw.ki, "ki"),
            integral_limit: check(&raw.integral_limit, "integral_limit"),
            setpoint_rate_limit: self
                .positive(&raw.setpoint_rate_limit_per_s, &format!("{table}.setpoint_rate_limit_per_s")),
        }
    }

    fn tether(&mut self, raw: &RawTether, density: f64) -> (Tether, Vector3<f64>) {
        let tether = Tether {
            length_m: self.positive(&raw.length_m, "tether.length_m"),
            diameter_m: self.positive(&raw.diameter_m, "tether.diameter_m"),
            drag_coefficient: self.non_negative(&raw.drag_coefficient, "tether.drag_coefficient"),
            weight_in_water_n_m: *raw.weight_in_water_n_m.get_ref(),
            stiffness_n_m: self.positive(&raw.stiffness_n_m, "tether.stiffness_n_m"),
            density_kg_m3: density,
        };
        (tether, self.finite_vector(&raw.garage_ned_m, "tether.garage_ned_m"))
    }
}
