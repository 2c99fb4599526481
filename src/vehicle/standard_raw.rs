//! Stage one of standard-equations profiles (`kind = "standard_equations"`): a serde mirror of
//! the TOML (`deny_unknown_fields`), SI units in the keys, the prime coefficients as one table
//! per equation keyed by the term's name.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

use super::raw::RawHeader;

/// A whole standard-equations profile.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStandard {
    /// `kind = "standard_equations"`.
    pub kind: Option<Spanned<String>>,
    /// `[vehicle]`.
    pub vehicle: RawHeader,
    /// `[hull]`.
    pub hull: RawHull,
    /// `[coefficients]`.
    pub coefficients: RawCoefficients,
    /// `[crossflow]`.
    pub crossflow: RawCrossFlow,
    /// `[propeller]`.
    pub propeller: RawPropeller,
    /// `[surfaces]`.
    pub surfaces: RawSurfaces,
    /// `[start]`.
    pub start: RawStart,
    /// `[environment]`.
    pub environment: RawEnvironment,
}

/// A table of the profile.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHull {
    /// Reference length L, m.
    pub length_m: Spanned<f64>,
    /// Water density ρ, kg/m³.
    pub water_density_kg_m3: Spanned<f64>,
    /// Gravity, m/s².
    pub gravity_m_s2: Spanned<f64>,
    /// Weight W, N.
    pub weight_n: Spanned<f64>,
    /// Buoyancy B, N.
    pub buoyancy_n: Spanned<f64>,
    /// Ix, Iy, Iz about the origin, kg·m².
    pub inertia_kg_m2: Spanned<[f64; 3]>,
    /// Ixy, Iyz, Ixz, kg·m².
    #[serde(default)]
    pub products_of_inertia_kg_m2: Option<Spanned<[f64; 3]>>,
    /// r_G, body axes from the origin, m.
    pub cg_m: Spanned<[f64; 3]>,
    /// r_B, body axes from the origin, m.
    pub cb_m: Spanned<[f64; 3]>,
    /// The motion base's reference point, m from the origin.
    #[serde(default)]
    pub motion_reference_m: Option<Spanned<[f64; 3]>>,
}

/// One equation's prime coefficients by term name.
pub type RawTable = Option<BTreeMap<String, Spanned<f64>>>;

/// `[coefficients.X]` .. `[coefficients.N]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct RawCoefficients {
    /// Surge force.
    pub X: RawTable,
    /// Sway force.
    pub Y: RawTable,
    /// Heave force.
    pub Z: RawTable,
    /// Roll moment.
    pub K: RawTable,
    /// Pitch moment.
    pub M: RawTable,
    /// Yaw moment.
    pub N: RawTable,
}

/// A table of the profile.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCrossFlow {
    /// C_Dy.
    pub cdy: Spanned<f64>,
    /// C_Dz.
    pub cdz: Spanned<f64>,
    /// Rows of [x m, breadth m, height m], aft to forward.
    pub stations: Spanned<Vec<[f64; 3]>>,
}

/// A table of the profile.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPropeller {
    /// C_d0.
    pub resistance_cd0: Spanned<f64>,
    /// k, m per rad/s.
    pub advance_m_per_rad: Spanned<f64>,
    /// c_t.
    pub thrust_loading: Spanned<f64>,
    /// rpm.
    pub max_rpm: Spanned<f64>,
    /// s.
    pub lag_s: Spanned<f64>,
}

/// A table of the profile.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSurfaces {
    /// Largest deflection, degrees.
    pub max_deg: Spanned<f64>,
    /// s.
    pub lag_s: Spanned<f64>,
}

/// A table of the profile.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStart {
    /// Depth of the origin, m.
    pub depth_m: Spanned<f64>,
    /// Heading, degrees.
    #[serde(default)]
    pub heading_deg: Option<Spanned<f64>>,
    /// Surge velocity, m/s (default: the self-propelled speed at `rpm`).
    #[serde(default)]
    pub speed_m_s: Option<Spanned<f64>>,
    /// Shaft speed, rpm.
    #[serde(default)]
    pub rpm: Option<Spanned<f64>>,
}

/// A table of the profile.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEnvironment {
    /// Sea floor depth, m.
    pub floor_depth_m: Spanned<f64>,
    /// Current, NED, m/s.
    #[serde(default)]
    pub current_ned_m_s: Option<Spanned<[f64; 3]>>,
}
