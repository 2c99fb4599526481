//! The camera's pan-and-tilt head and zoom. The console's camera joystick commands rates (full
//! deflection: the profile's rate); the head integrates them and stops at its limits, as a real
//! pan-and-tilt unit does. The instructor may set the field of view and the visibility outright.
//! Nothing here allocates; a command that is not a number moves nothing.

use super::settings::{FIELD_OF_VIEW_BOUNDS_DEG, MAX_VISIBILITY_M, ViewSettings};

/// Where the camera looks and how far the pilot sees: what an image generator needs beside
/// the vehicle's pose.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ViewState {
    /// Pan from the vehicle's bow, radians (starboard positive).
    pub pan_rad: f64,
    /// Tilt from the vehicle's deck plane, radians (up positive).
    pub tilt_rad: f64,
    /// The vertical field of view, radians.
    pub field_of_view_rad: f64,
    /// How far the pilot sees, m (`None`: infinite).
    pub visibility_m: Option<f64>,
}

/// The joystick's deflections for one step, each -1 .. +1 (beyond is taken as full).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CameraDemand {
    /// Pan: right positive.
    pub pan: f64,
    /// Tilt: up positive.
    pub tilt: f64,
    /// Zoom: in (narrower) positive.
    pub zoom: f64,
}

/// The head and its settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    settings: ViewSettings,
    state: ViewState,
}

impl Camera {
    /// A head looking ahead at the profile's field of view and visibility.
    pub fn new(settings: ViewSettings) -> Camera {
        let state = ViewState {
            pan_rad: 0f64.clamp(settings.pan_limits_rad.0, settings.pan_limits_rad.1),
            tilt_rad: 0f64.clamp(settings.tilt_limits_rad.0, settings.tilt_limits_rad.1),
            field_of_view_rad: settings.field_of_view_rad,
            visibility_m: settings.visibility_m,
        };
        Camera { settings, state }
    }

    /// The settings it runs on.
    pub fn settings(&self) -> &ViewSettings {
        &self.settings
    }

    /// Where it looks now.
    pub fn state(&self) -> ViewState {
        self.state
    }

    /// One step of `dt_s` seconds under the joystick's `demand`.
    pub fn step(&mut self, demand: &CameraDemand, dt_s: f64) {
        let s = &self.settings;
        let state = &mut self.state;
        state.pan_rad = integrate(state.pan_rad, demand.pan, s.pan_rate_rad_s, dt_s, s.pan_limits_rad);
        state.tilt_rad = integrate(state.tilt_rad, demand.tilt, s.tilt_rate_rad_s, dt_s, s.tilt_limits_rad);
        state.field_of_view_rad =
            integrate(state.field_of_view_rad, -demand.zoom, s.zoom_rate_rad_s, dt_s, s.zoom_limits_rad);
    }

    /// The instructor's field of view, degrees: taken inside the zoom's limits; `None` outside
    /// [`FIELD_OF_VIEW_BOUNDS_DEG`] or not a number.
    pub fn set_field_of_view_deg(&mut self, degrees: f64) -> Option<f64> {
        let (low, high) = FIELD_OF_VIEW_BOUNDS_DEG;
        if !(degrees.is_finite() && (low..=high).contains(&degrees)) {
            return None;
        }
        let (narrowest, widest) = self.settings.zoom_limits_rad;
        self.state.field_of_view_rad = degrees.to_radians().clamp(narrowest, widest);
        Some(self.state.field_of_view_rad.to_degrees())
    }

    /// The instructor's visibility, m (`None`: infinite); a distance that is not a positive
    /// number up to [`MAX_VISIBILITY_M`] is refused.
    pub fn set_visibility_m(&mut self, visibility_m: Option<f64>) -> bool {
        if let Some(v) = visibility_m
            && !(v.is_finite() && v > 0.0 && v <= MAX_VISIBILITY_M)
        {
            return false;
        }
        self.state.visibility_m = visibility_m;
        true
    }

    /// Back to looking ahead (the vehicle's initial condition), keeping the field of view and
    /// the visibility.
    pub fn look_ahead(&mut self) {
        let s = &self.settings;
        self.state.pan_rad = 0f64.clamp(s.pan_limits_rad.0, s.pan_limits_rad.1);
        self.state.tilt_rad = 0f64.clamp(s.tilt_limits_rad.0, s.tilt_limits_rad.1);
    }
}

/// `angle` moved by `deflection` (clamped to ±1; not a number: none) of `rate` for `dt_s`,
/// held inside `limits`.
fn integrate(angle: f64, deflection: f64, rate: f64, dt_s: f64, limits: (f64, f64)) -> f64 {
    let deflection = if deflection.is_nan() { 0.0 } else { deflection.clamp(-1.0, 1.0) };
    (angle + deflection * rate * dt_s).clamp(limits.0, limits.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera::new(ViewSettings::default())
    }

    #[test]
    fn full_pan_turns_at_the_profiles_rate_and_stops_at_its_limit() {
        let mut camera = camera();
        let right = CameraDemand { pan: 1.0, ..CameraDemand::default() };
        for _ in 0..100 {
            camera.step(&right, 0.01);
        }
        assert!((camera.state().pan_rad.to_degrees() - 30.0).abs() < 1e-9);
        for _ in 0..1000 {
            camera.step(&right, 0.01);
        }
        assert!((camera.state().pan_rad.to_degrees() - 90.0).abs() < 1e-9);
    }

    #[test]
    fn half_tilt_down_is_half_the_rate_and_beyond_full_is_full() {
        let mut camera = camera();
        camera.step(&CameraDemand { tilt: -0.5, ..CameraDemand::default() }, 1.0);
        assert!((camera.state().tilt_rad.to_degrees() + 10.0).abs() < 1e-9);
        camera.step(&CameraDemand { tilt: -7.0, ..CameraDemand::default() }, 1.0);
        assert!((camera.state().tilt_rad.to_degrees() + 30.0).abs() < 1e-9);
    }

    #[test]
    fn zooming_in_narrows_the_field_down_to_the_narrowest() {
        let mut camera = camera();
        camera.step(&CameraDemand { zoom: 1.0, ..CameraDemand::default() }, 1.0);
        assert!((camera.state().field_of_view_rad.to_degrees() - 30.0).abs() < 1e-9);
        camera.step(&CameraDemand { zoom: 1.0, ..CameraDemand::default() }, 10.0);
        assert!((camera.state().field_of_view_rad.to_degrees() - 15.0).abs() < 1e-9);
    }

    #[test]
    fn a_demand_that_is_not_a_number_moves_nothing() {
        let mut camera = camera();
        let before = camera.state();
        camera.step(&CameraDemand { pan: f64::NAN, tilt: f64::NAN, zoom: f64::NAN }, 0.01);
        assert_eq!(camera.state(), before);
    }

    #[test]
    fn the_instructor_sets_the_field_of_view_inside_the_zoom_and_refuses_nonsense() {
        let mut camera = camera();
        assert_eq!(camera.set_field_of_view_deg(120.0).map(f64::round), Some(90.0));
        assert_eq!(camera.set_field_of_view_deg(f64::INFINITY), None);
        assert_eq!(camera.set_field_of_view_deg(0.0), None);
        assert!((camera.state().field_of_view_rad.to_degrees() - 90.0).abs() < 1e-9);
    }

    #[test]
    fn the_visibility_is_positive_and_bounded_or_infinite() {
        let mut camera = camera();
        assert_eq!(camera.state().visibility_m, Some(4.0));
        assert!(!camera.set_visibility_m(Some(0.0)));
        assert!(!camera.set_visibility_m(Some(f64::NAN)));
        assert!(!camera.set_visibility_m(Some(1e9)));
        assert!(camera.set_visibility_m(None));
        assert_eq!(camera.state().visibility_m, None);
        assert!(camera.set_visibility_m(Some(12.5)));
        assert_eq!(camera.state().visibility_m, Some(12.5));
    }

    #[test]
    fn looking_ahead_recentres_the_head_and_keeps_the_zoom() {
        let mut camera = camera();
        camera.step(&CameraDemand { pan: 1.0, tilt: 1.0, zoom: 1.0 }, 1.0);
        camera.look_ahead();
        let state = camera.state();
        assert_eq!((state.pan_rad, state.tilt_rad), (0.0, 0.0));
        assert!((state.field_of_view_rad.to_degrees() - 30.0).abs() < 1e-9);
    }
}
