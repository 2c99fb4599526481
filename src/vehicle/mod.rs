//! Vehicle profiles (`hw-profiles/vehicles/*.toml`): the same two-stage loading and error
//! quality as channel maps, producing the SI [`VehicleParams`] the simulation core runs on.
//!
//! Stage one is the serde mirror in [`raw`]; stage two here checks every value (with its file,
//! line, column and key), converts feet and pounds to SI, and derives the hull weight from the
//! buoyancy, the surfaced reserve and the ballast and mercury aboard.

pub mod bluerov2;
pub mod bluerov2_raw;
pub mod fmu;
pub mod fmu_raw;
pub mod fmu_vehicle;
pub mod raw;
pub mod registry;
pub mod rov;
pub mod rov_raw;
pub mod standard;
pub mod standard_raw;

use std::path::Path;

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use toml::Spanned;

use crate::dynamics::{Integrator, VehicleModel};
pub(crate) use crate::profile::check::{Checker, check_with};
use crate::profile::error::{LoadError, ProfileErrors};
use crate::sim::params::{BallastParams, ThrusterParams, Thrusters, TrimParams, VehicleParams};
use crate::sim::{FT, LBF};
use raw::RawVehicle;
pub use registry::{KINDS, VehicleError, VehicleKind};

/// The UTNRS submersible of a `kind = "utnrs"` profile's text, at its initial condition.
fn build_utnrs(
    file: &str,
    text: &str,
    integrator: Integrator,
) -> Result<Box<dyn VehicleModel>, VehicleError> {
    let params = parse(file, text).map_err(LoadError::Invalid)?;
    let model = crate::sim::Submersible::new(params, integrator)
        .map_err(|e| LoadError::Model { file: file.to_owned(), why: e.to_string() })?;
    Ok(Box::new(model))
}

/// Reads and validates an ROV profile (`hw-profiles/vehicles/sub300.toml`).
pub fn load_rov(path: &Path) -> Result<crate::rov::vehicle::RovParams, LoadError> {
    let (file, text) = read(path)?;
    rov::parse(&file, &text).map_err(LoadError::Invalid)
}

/// The shipped SUB 300 profile (`hw-profiles/vehicles/sub300.toml`, built in).
pub fn sub300() -> crate::rov::vehicle::RovParams {
    let text = include_str!("../../hw-profiles/vehicles/sub300.toml");
    rov::parse("hw-profiles/vehicles/sub300.toml", text).expect("the shipped SUB 300 profile is valid")
}

/// Reads and validates a vehicle profile.
pub fn load(path: &Path) -> Result<VehicleParams, LoadError> {
    let (file, text) = read(path)?;
    parse(&file, &text).map_err(LoadError::Invalid)
}

/// A profile file's name (as errors give it) and text.
pub(crate) fn read(path: &Path) -> Result<(String, String), LoadError> {
    let file = path.display().to_string();
    let text = crate::profile::read_config(path)?;
    Ok((file, text))
}

/// Validates a vehicle profile's text; `file` names it in errors.
pub fn parse(file: &str, text: &str) -> Result<VehicleParams, ProfileErrors> {
    check_with(file, text, |checker, raw: &RawVehicle| checker.build(raw))
}

impl Checker<'_> {
    /// Reports a `kind` other than `expected` (or none).
    pub(super) fn kind(&mut self, kind: &Option<Spanned<String>>, expected: &str) {
        if let Some(error) = registry::expect_kind(self.source, kind, expected) {
            self.errors.push(error);
        }
    }

    fn build(&mut self, raw: &RawVehicle) -> VehicleParams {
        self.kind(&raw.kind, "utnrs");
        let m = &raw.mass;
        let buoyancy_lb = self.positive(&m.buoyancy_lb, "mass.buoyancy_lb");
        let reserve_lb = self.non_negative(&m.surfaced_reserve_lb, "mass.surfaced_reserve_lb");
        let cb_above_cg = self.positive(&m.cb_above_cg_ft, "mass.cb_above_cg_ft") * FT;
        let inertia = m.inertia_kg_m2.get_ref();
        if inertia.iter().any(|i| !(i.is_finite() && *i > 0.0)) {
            self.report(
                m.inertia_kg_m2.span(),
                "mass.inertia_kg_m2",
                "moments of inertia must be positive",
                Some("[Ixx, Iyy, Izz] about the CG".into()),
            );
        }
        let gravity = self.positive(&raw.environment.gravity_m_s2, "environment.gravity_m_s2");
        let ballast = self.ballast(raw);
        let trim = self.trim(raw);
        let buoyancy_n = buoyancy_lb * LBF;
        let aboard = ballast.drop_weights_n.iter().sum::<f64>() + trim.pitch_mercury_n + trim.roll_mercury_n;
        let hull_weight_n = buoyancy_n - reserve_lb * LBF - aboard;
        if hull_weight_n <= 0.0 {
            self.report(
                m.surfaced_reserve_lb.span(),
                "mass.surfaced_reserve_lb",
                "the reserve, drop weights and mercury leave no weight for the hull",
                None,
            );
        }
        let hydro = &raw.hydrodynamics;
        let added_mass = self.matrix(&hydro.added_mass, "hydrodynamics.added_mass", true);
        let linear_damping = self.matrix(&hydro.linear_damping, "hydrodynamics.linear_damping", false);
        let quadratic = hydro.quadratic_damping.get_ref();
        if quadratic.iter().any(|d| !(d.is_finite() && *d >= 0.0)) {
            self.report(
                hydro.quadratic_damping.span(),
                "hydrodynamics.quadratic_damping",
                "quadratic damping must be zero or more on every axis",
                None,
            );
        }
        let params = VehicleParams {
            name: raw.vehicle.name.clone(),
            mass_kg: buoyancy_n / gravity,
            inertia: Matrix3::from_diagonal(&Vector3::new(inertia[0], inertia[1], inertia[2])),
            r_b: Vector3::new(0.0, 0.0, -cb_above_cg),
            buoyancy_n,
            hull_weight_n,
            added_mass,
            linear_damping,
            quadratic_damping: Vector6::from_column_slice(quadratic),
            height_m: self.positive(&raw.hull.height_ft, "hull.height_ft") * FT,
            thrusters: self.thrusters(&raw.thrusters),
            ballast,
            trim,
            floor_depth_m: self.positive(&raw.environment.floor_depth_ft, "environment.floor_depth_ft") * FT,
            cab_reference: self.finite_vector(&raw.hull.cab_reference_ft, "hull.cab_reference_ft") * FT,
            gravity,
        };
        if (params.rigid_body_mass() + params.added_mass).try_inverse().is_none() {
            self.report(
                hydro.added_mass.span(),
                "hydrodynamics.added_mass",
                "M_RB + M_A is singular",
                Some("check the inertia and the added mass".into()),
            );
        }
        params
    }

    fn matrix(&mut self, value: &Spanned<[[f64; 6]; 6]>, key: &str, symmetric: bool) -> Matrix6<f64> {
        let rows = value.get_ref();
        let matrix = Matrix6::from_fn(|i, j| rows[i][j]);
        if matrix.iter().any(|x| !x.is_finite()) {
            self.report(value.span(), key, "every entry must be a finite number", None);
        } else if symmetric && (matrix - matrix.transpose()).abs().max() > 1e-9 * matrix.abs().max().max(1.0)
        {
            self.report(value.span(), key, "must be symmetric", Some("M_A[i][j] = M_A[j][i]".into()));
        } else if (0..6).any(|i| matrix[(i, i)] < 0.0) {
            self.report(value.span(), key, "diagonal entries must be zero or more", None);
        }
        matrix
    }

    fn thrusters(&mut self, raw: &raw::RawThrusters) -> Thrusters {
        Thrusters {
            main: self.thruster(&raw.main, "thrusters.main"),
            athwartship: self.thruster(&raw.athwartship, "thrusters.athwartship"),
            aux_left: self.thruster(&raw.aux_left, "thrusters.aux_left"),
            aux_right: self.thruster(&raw.aux_right, "thrusters.aux_right"),
        }
    }

    fn thruster(&mut self, raw: &raw::RawThruster, key: &str) -> ThrusterParams {
        let reverse = *raw.reverse_fraction.get_ref();
        if !(0.0..=1.0).contains(&reverse) {
            self.report(
                raw.reverse_fraction.span(),
                format!("{key}.reverse_fraction"),
                "must be between 0 and 1",
                None,
            );
        }
        ThrusterParams {
            position: self.finite_vector(&raw.position_ft, &format!("{key}.position_ft")) * FT,
            max_thrust_n: self.positive(&raw.max_thrust_n, &format!("{key}.max_thrust_n")),
            reverse_fraction: reverse,
            lag_s: self.positive(&raw.lag_s, &format!("{key}.lag_s")),
            indicated_full_speed_kn: self
                .positive(&raw.indicated_full_speed_kn, &format!("{key}.indicated_full_speed_kn")),
        }
    }

    fn ballast(&mut self, raw: &RawVehicle) -> BallastParams {
        let b = &raw.ballast;
        let drops = b.drop_weights_lb.get_ref();
        if drops.len() > crate::sim::ballast::MAX_DROP_WEIGHTS
            || drops.iter().any(|w| !(w.is_finite() && *w > 0.0))
        {
            self.report(
                b.drop_weights_lb.span(),
                "ballast.drop_weights_lb",
                "up to 8 positive weights",
                None,
            );
        }
        let per_cycle = self.positive(&b.main_flood_lb_per_cycle, "ballast.main_flood_lb_per_cycle");
        let cycle = self.positive(&b.seed_cycle_s, "ballast.seed_cycle_s");
        BallastParams {
            main_capacity_n: self.positive(&b.main_capacity_lb, "ballast.main_capacity_lb") * LBF,
            main_flood_rate_n_per_s: per_cycle / cycle * LBF,
            drop_weights_n: drops.iter().map(|w| w * LBF).collect(),
            variable_max_n: self.non_negative(&b.variable_max_lb, "ballast.variable_max_lb") * LBF,
            variable_rate_n_per_s: self
                .non_negative(&b.variable_rate_lb_per_s, "ballast.variable_rate_lb_per_s")
                * LBF,
        }
    }

    fn trim(&mut self, raw: &RawVehicle) -> TrimParams {
        let t = &raw.trim;
        TrimParams {
            pitch_mercury_n: self.non_negative(&t.pitch_mercury_lb, "trim.pitch_mercury_lb") * LBF,
            pitch_rate_n_per_s: self.non_negative(&t.pitch_rate_lb_per_s, "trim.pitch_rate_lb_per_s") * LBF,
            pitch_arm_m: self.non_negative(&t.pitch_arm_ft, "trim.pitch_arm_ft") * FT,
            roll_mercury_n: self.non_negative(&t.roll_mercury_lb, "trim.roll_mercury_lb") * LBF,
            roll_rate_n_per_s: self.non_negative(&t.roll_rate_lb_per_s, "trim.roll_rate_lb_per_s") * LBF,
            roll_arm_m: self.non_negative(&t.roll_arm_ft, "trim.roll_arm_ft") * FT,
        }
    }
}
