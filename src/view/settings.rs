//! A channel map's `[view]` section, compiled: where the camera sits on the vehicle, how fast and
//! how far it pans, tilts and zooms, how far the pilot sees and in what water, where the bottom
//! and the wall are, what models stand in the scene, and who the vehicle is to a CIGI image generator. Every key has a default,
//! so a map without the section still has a view (seed 002's: a 4 m visibility).

use super::model::SceneModel;

/// The visibility the seed's SUB 300 simulator mostly ran with, m.
pub const SEED_VISIBILITY_M: f64 = 4.0;
/// The longest visibility a profile or the instructor may set, m ("infinite" is its own
/// setting).
pub const MAX_VISIBILITY_M: f64 = 10_000.0;
/// The narrowest and widest vertical field of view, degrees.
pub const FIELD_OF_VIEW_BOUNDS_DEG: (f64, f64) = (1.0, 150.0);
/// The fields of view the zoom reaches when a profile sets none, degrees.
pub const DEFAULT_ZOOM_LIMITS_DEG: (f64, f64) = (15.0, 90.0);

/// Where an image generator is told the vehicle is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Coordinates {
    /// North, east and height (up) in metres from the simulation's origin, in Entity Control's
    /// latitude, longitude and altitude fields (a flat-earth database).
    Ned,
    /// Geodetic latitude and longitude in degrees and height above the ellipsoid in metres,
    /// about the `[dis]` section's origin.
    Geodetic,
}

/// The compiled `[view]` section.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ViewSettings {
    /// The camera's place on the vehicle, body frame (forward, starboard, down) from the
    /// vehicle's reference point, m.
    pub camera_mount_m: [f64; 3],
    /// How far the head pans each way, radians (left negative, right positive).
    pub pan_limits_rad: (f64, f64),
    /// How far it tilts, radians (down negative, up positive).
    pub tilt_limits_rad: (f64, f64),
    /// The pan rate at full joystick, rad/s.
    pub pan_rate_rad_s: f64,
    /// The tilt rate at full joystick, rad/s.
    pub tilt_rate_rad_s: f64,
    /// The vertical field of view at start, radians.
    pub field_of_view_rad: f64,
    /// The narrowest and widest field of view the zoom reaches, radians.
    pub zoom_limits_rad: (f64, f64),
    /// The zoom's rate at full `camera.zoom`, rad/s of field of view.
    pub zoom_rate_rad_s: f64,
    /// Width over height of the pilot's monitor.
    pub aspect_ratio: f64,
    /// How far the pilot sees at start, m (`None`: infinite).
    pub visibility_m: Option<f64>,
    /// The water's colour beyond the visibility, linear RGB 0..1.
    pub water_colour_rgb: [f64; 3],
    /// The bottom's depth where the vehicle's profile gives none, m.
    pub floor_depth_m: f64,
    /// The wall's north coordinate: a vertical plane running east–west, m (`None`: no wall).
    pub wall_north_m: Option<f64>,
    /// The vehicle's entity id to a CIGI image generator.
    pub cigi_entity_id: u16,
    /// Its entity type (the IG's model of it).
    pub cigi_entity_type: u16,
    /// The IG's database number.
    pub cigi_database: i8,
    /// How the IG is told where it is.
    pub cigi_coordinates: Coordinates,
    /// The glTF models standing in the scene (a jacket, a wreck), placed and read.
    pub models: Vec<SceneModel>,
}

impl Default for ViewSettings {
    fn default() -> Self {
        ViewSettings {
            camera_mount_m: [0.0; 3],
            pan_limits_rad: (-90f64.to_radians(), 90f64.to_radians()),
            tilt_limits_rad: (-60f64.to_radians(), 30f64.to_radians()),
            pan_rate_rad_s: 30f64.to_radians(),
            tilt_rate_rad_s: 20f64.to_radians(),
            field_of_view_rad: 50f64.to_radians(),
            zoom_limits_rad: (DEFAULT_ZOOM_LIMITS_DEG.0.to_radians(), DEFAULT_ZOOM_LIMITS_DEG.1.to_radians()),
            zoom_rate_rad_s: 20f64.to_radians(),
            aspect_ratio: 16.0 / 9.0,
            visibility_m: Some(SEED_VISIBILITY_M),
            water_colour_rgb: [0.05, 0.22, 0.27],
            floor_depth_m: 60.0,
            wall_north_m: None,
            cigi_entity_id: 0,
            cigi_entity_type: 0,
            cigi_database: 0,
            cigi_coordinates: Coordinates::Ned,
            models: Vec::new(),
        }
    }
}

/// The `cigi_coordinates` names.
pub const COORDINATES: [(&str, Coordinates); 2] =
    [("ned", Coordinates::Ned), ("geodetic", Coordinates::Geodetic)];
