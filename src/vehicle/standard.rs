//! Standard-equations profiles (`kind = "standard_equations"`): stage two, the checks that turn
//! the serde mirror of [`super::standard_raw`] into the [`StandardParams`] of
//! [`crate::standard`]: every number finite and in range where it enters, every coefficient's
//! name parsed into its term (an unknown one is an error with the closest standard names), the
//! prime values scaled by ½ρL^k once, and the mass matrix checked invertible.

use std::collections::BTreeMap;

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use toml::Spanned;

use super::standard_raw::{RawCoefficients, RawCrossFlow, RawHull, RawStandard, RawStart, RawTable};
use super::{Checker, VehicleError, check_with};
use crate::dynamics::{Integrator, VehicleModel};
use crate::profile::error::{LoadError, ProfileErrors};
use crate::roles::closest_names;
use crate::standard::terms::{self, Coefficient, EQUATIONS, STANDARD_NAMES, Term};
use crate::standard::{CrossFlow, Propeller, StandardParams, StandardVehicle, Start, Station, Surfaces};

/// The vehicle of a `kind = "standard_equations"` profile's text, at its initial condition (RK4).
pub fn build(file: &str, text: &str, _: Integrator) -> Result<Box<dyn VehicleModel>, VehicleError> {
    let params = parse(file, text).map_err(LoadError::Invalid)?;
    let model = StandardVehicle::new(params)
        .map_err(|e| LoadError::Model { file: file.to_owned(), why: e.to_string() })?;
    Ok(Box::new(model))
}

/// Validates a standard-equations profile's text; `file` names it in errors.
pub fn parse(file: &str, text: &str) -> Result<StandardParams, ProfileErrors> {
    check_with(file, text, |checker, raw: &RawStandard| checker.build_standard(raw))
}

/// The hull's mass properties, checked.
struct MassProperties {
    length_m: f64,
    rho: f64,
    gravity: f64,
    weight_n: f64,
    buoyancy_n: f64,
    inertia: Matrix3<f64>,
    r_g: Vector3<f64>,
    r_b: Vector3<f64>,
}

impl Checker<'_> {
    fn build_standard(&mut self, raw: &RawStandard) -> StandardParams {
        self.kind(&raw.kind, "standard_equations");
        let hull = self.hull(&raw.hull);
        let half_rho_l = |k: i32| hull.rho / 2.0 * hull.length_m.powi(k);
        let (terms, added_mass) = self.coefficients(&raw.coefficients, &half_rho_l);
        let propeller = self.standard_propeller(raw);
        let surfaces = Surfaces {
            max_rad: self.angle_limit(&raw.surfaces.max_deg).to_radians(),
            lag_s: self.positive(&raw.surfaces.lag_s, "surfaces.lag_s"),
        };
        let floor_depth_m = self.positive(&raw.environment.floor_depth_m, "environment.floor_depth_m");
        let start = self.start(&raw.start, &propeller, floor_depth_m);
        let motion_reference_m = raw
            .hull
            .motion_reference_m
            .as_ref()
            .map_or_else(Vector3::zeros, |r| self.finite_vector(r, "hull.motion_reference_m"));
        let current_ned = raw
            .environment
            .current_ned_m_s
            .as_ref()
            .map_or_else(Vector3::zeros, |c| self.finite_vector(c, "environment.current_ned_m_s"));
        let params = StandardParams {
            name: raw.vehicle.name.clone(),
            length_m: hull.length_m,
            rho_kg_m3: hull.rho,
            gravity: hull.gravity,
            mass_kg: hull.weight_n / hull.gravity,
            inertia: hull.inertia,
            r_g: hull.r_g,
            r_b: hull.r_b,
            weight_n: hull.weight_n,
            buoyancy_n: hull.buoyancy_n,
            terms,
            added_mass,
            crossflow: self.crossflow(&raw.crossflow),
            propeller,
            surfaces,
            start,
            floor_depth_m,
            motion_reference_m,
            current_ned,
        };
        if self.errors.is_empty() && (params.rigid_body_mass() + params.added_mass).try_inverse().is_none() {
            let hint = Some("check the inertia and the udot .. rdot coefficients".into());
            self.report(raw.hull.weight_n.span(), "hull", "M_RB + M_A is singular", hint);
        }
        params
    }

    fn hull(&mut self, raw: &RawHull) -> MassProperties {
        let inertia = self.positive_each(&raw.inertia_kg_m2, "hull.inertia_kg_m2", false);
        let [ixy, iyz, ixz] = match &raw.products_of_inertia_kg_m2 {
            Some(products) => self.finite_vector(products, "hull.products_of_inertia_kg_m2").into(),
            None => [0.0; 3],
        };
        #[rustfmt::skip]
        let tensor = Matrix3::new(
            inertia[0], -ixy, -ixz,
            -ixy, inertia[1], -iyz,
            -ixz, -iyz, inertia[2],
        );
        if tensor.iter().all(|v| v.is_finite()) && tensor.cholesky().is_none() {
            let span = raw.products_of_inertia_kg_m2.as_ref().map_or(raw.inertia_kg_m2.span(), |p| p.span());
            let message = "the inertia tensor is not positive definite";
            let hint = Some("each product of inertia must be small beside the moments it couples".into());
            self.report(span, "hull.products_of_inertia_kg_m2", message, hint);
        }
        MassProperties {
            length_m: self.positive(&raw.length_m, "hull.length_m"),
            rho: self.positive(&raw.water_density_kg_m3, "hull.water_density_kg_m3"),
            gravity: self.positive(&raw.gravity_m_s2, "hull.gravity_m_s2"),
            weight_n: self.positive(&raw.weight_n, "hull.weight_n"),
            buoyancy_n: self.positive(&raw.buoyancy_n, "hull.buoyancy_n"),
            inertia: tensor,
            r_g: self.finite_vector(&raw.cg_m, "hull.cg_m"),
            r_b: self.finite_vector(&raw.cb_m, "hull.cb_m"),
        }
    }

    fn coefficients(
        &mut self,
        raw: &RawCoefficients,
        half_rho_l: &dyn Fn(i32) -> f64,
    ) -> (Vec<Term>, Matrix6<f64>) {
        let tables: [&RawTable; 6] = [&raw.X, &raw.Y, &raw.Z, &raw.K, &raw.M, &raw.N];
        let mut terms = Vec::new();
        let mut added_mass = Matrix6::zeros();
        for (equation, table) in tables.iter().enumerate() {
            let mut seen: BTreeMap<([u8; 16], bool), &str> = BTreeMap::new();
            for (name, value) in table.iter().flatten() {
                let key = format!("coefficients.{}.{name}", EQUATIONS[equation]);
                let prime = *value.get_ref();
                if !prime.is_finite() {
                    self.report(value.span(), &key, "must be a finite number", None);
                    continue;
                }
                match terms::parse(equation, name) {
                    Ok(Coefficient::Term(term, power)) => {
                        if let Some(first) = seen.insert(term.product(), name) {
                            let message = format!("the same term as `{first}`");
                            self.report(value.span(), &key, message, Some("give each term once".into()));
                        }
                        terms.push(term.scaled(prime, half_rho_l(power)));
                    }
                    Ok(Coefficient::Acceleration(entry)) => {
                        added_mass[(entry.row, entry.column)] = -prime * half_rho_l(entry.length_power);
                    }
                    Err(why) => self.unknown_coefficient(value, &key, equation, name, &why.to_string()),
                }
            }
        }
        (terms, added_mass)
    }

    fn unknown_coefficient(
        &mut self,
        value: &Spanned<f64>,
        key: &str,
        equation: usize,
        name: &str,
        why: &str,
    ) {
        let closest = closest_names(name, STANDARD_NAMES[equation].iter().copied());
        let factors: Vec<&str> = terms::factor_names().collect();
        let hint = format!(
            "closest: {}; a name is a product of {} (see hw-profiles/README.md)",
            closest.join(", "),
            factors.join(" ")
        );
        self.report(value.span(), key, format!("unknown coefficient: {why}"), Some(hint));
    }

    fn crossflow(&mut self, raw: &RawCrossFlow) -> CrossFlow {
        let rows = raw.stations.get_ref();
        let finite = rows.iter().flatten().all(|v| v.is_finite());
        let sized = rows.iter().all(|r| r[1] >= 0.0 && r[2] >= 0.0);
        let ordered = rows.windows(2).all(|p| p[1][0] > p[0][0]);
        if !(finite && sized && ordered && rows.len() >= 2) {
            let message =
                "at least two stations, x rising from aft to forward, breadth and height zero or more";
            let hint = Some("[[x_m, breadth_m, height_m], ...]".to_owned());
            self.report(raw.stations.span(), "crossflow.stations", message, hint);
        }
        CrossFlow {
            stations: rows.iter().map(|r| Station { x_m: r[0], breadth_m: r[1], height_m: r[2] }).collect(),
            cdy: self.non_negative(&raw.cdy, "crossflow.cdy"),
            cdz: self.non_negative(&raw.cdz, "crossflow.cdz"),
        }
    }

    fn standard_propeller(&mut self, raw: &RawStandard) -> Propeller {
        let p = &raw.propeller;
        Propeller {
            resistance_cd0: self.non_negative(&p.resistance_cd0, "propeller.resistance_cd0"),
            advance_m_per_rad: self.positive(&p.advance_m_per_rad, "propeller.advance_m_per_rad"),
            thrust_loading: self.positive(&p.thrust_loading, "propeller.thrust_loading"),
            max_rpm: self.positive(&p.max_rpm, "propeller.max_rpm"),
            lag_s: self.positive(&p.lag_s, "propeller.lag_s"),
        }
    }

    fn angle_limit(&mut self, raw: &Spanned<f64>) -> f64 {
        let degrees = *raw.get_ref();
        if !(degrees.is_finite() && degrees > 0.0 && degrees <= 90.0) {
            self.report(raw.span(), "surfaces.max_deg", "must be above 0 and at most 90", None);
        }
        degrees
    }

    fn start(&mut self, raw: &RawStart, propeller: &Propeller, floor_depth_m: f64) -> Start {
        let depth = *raw.depth_m.get_ref();
        if !(depth.is_finite() && (0.0..floor_depth_m).contains(&depth)) {
            let hint = Some(format!("0 up to the floor at {floor_depth_m} m"));
            self.report(
                raw.depth_m.span(),
                "start.depth_m",
                "must be between the surface and the floor",
                hint,
            );
        }
        let mut finite = |value: &Option<Spanned<f64>>, key: &str| {
            value.as_ref().map_or(0.0, |v| {
                if !v.get_ref().is_finite() {
                    self.report(v.span(), key, "must be a finite number", None);
                }
                *v.get_ref()
            })
        };
        let heading = finite(&raw.heading_deg, "start.heading_deg");
        let rpm = finite(&raw.rpm, "start.rpm");
        let speed_m_s = match &raw.speed_m_s {
            Some(_) => finite(&raw.speed_m_s, "start.speed_m_s"),
            None => propeller.advance_speed(rpm),
        };
        if rpm.abs() > propeller.max_rpm {
            let span = raw.rpm.as_ref().map_or(0..0, |r| r.span());
            self.report(span, "start.rpm", "exceeds propeller.max_rpm", None);
        }
        let yaw = heading.to_radians().rem_euclid(std::f64::consts::TAU);
        Start { eta: Vector6::new(0.0, 0.0, depth, 0.0, 0.0, yaw), speed_m_s, rpm }
    }
}
