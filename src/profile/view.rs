//! Stage two of a channel map's `[view]` section: the camera's mount finite, each pair of
//! limits ordered and about zero, the rates and the visibility positive, the colour inside
//! 0..1, the CIGI ids in range and the coordinates by name, each error naming its line and
//! key; what the section leaves out takes [`ViewSettings`]'s defaults.

use toml::Spanned;

use super::compile::Compiler;
use super::raw::{RawView, RawVisibility};
use crate::view::ViewSettings;
use crate::view::settings::{
    COORDINATES, DEFAULT_ZOOM_LIMITS_DEG, FIELD_OF_VIEW_BOUNDS_DEG, MAX_VISIBILITY_M,
};

impl Compiler<'_> {
    /// The `[view]` section, checked.
    pub(super) fn compile_view(&mut self, raw: &RawView) -> ViewSettings {
        let mut view = ViewSettings::default();
        if let Some(mount) = &raw.camera_mount_m {
            view.camera_mount_m = self.finite_vector(mount, "view.camera_mount_m").into();
        }
        self.angles(raw, &mut view);
        let (low, high) = FIELD_OF_VIEW_BOUNDS_DEG;
        let mut zoom_deg = DEFAULT_ZOOM_LIMITS_DEG;
        if let Some(zoom) = &raw.zoom_limits_deg
            && let Some(limits) = self.limits(zoom, "view.zoom_limits_deg", low..=high, false)
        {
            view.zoom_limits_rad = limits;
            zoom_deg = (zoom.get_ref()[0], zoom.get_ref()[1]);
        }
        if let Some(fov) = &raw.field_of_view_deg {
            self.check_within(
                fov,
                "view.field_of_view_deg",
                zoom_deg.0..=zoom_deg.1,
                "inside view.zoom_limits_deg",
            );
            view.field_of_view_rad = fov.get_ref().to_radians();
        }
        let aspect = (view.aspect_ratio, "the monitor's width over its height");
        view.aspect_ratio = self.bounded(&raw.aspect_ratio, "view.aspect_ratio", 0.1..=10.0, aspect);
        if let Some(visibility) = &raw.visibility_m {
            view.visibility_m = self.visibility(visibility);
        }
        if let Some(colour) = &raw.water_colour_rgb {
            if colour.get_ref().iter().any(|c| !(c.is_finite() && (0.0..=1.0).contains(c))) {
                self.report(
                    colour.span(),
                    "view.water_colour_rgb",
                    "must be three numbers from 0 to 1",
                    Some("linear red, green, blue".into()),
                );
            }
            view.water_colour_rgb = *colour.get_ref();
        }
        let floor = (view.floor_depth_m, "m below the surface");
        view.floor_depth_m = self.bounded(&raw.floor_depth_m, "view.floor_depth_m", 0.5..=12_000.0, floor);
        if let Some(wall) = &raw.wall_north_m {
            self.check_within(wall, "view.wall_north_m", -1e5..=1e5, "m north of the origin");
            view.wall_north_m = Some(*wall.get_ref());
        }
        self.cigi(raw, &mut view);
        view.models = self.compile_models(&raw.model);
        view
    }

    fn angles(&mut self, raw: &RawView, view: &mut ViewSettings) {
        if let Some(pan) = &raw.pan_limits_deg {
            view.pan_limits_rad =
                self.limits(pan, "view.pan_limits_deg", -180.0..=180.0, true).unwrap_or(view.pan_limits_rad);
        }
        if let Some(tilt) = &raw.tilt_limits_deg {
            view.tilt_limits_rad =
                self.limits(tilt, "view.tilt_limits_deg", -90.0..=90.0, true).unwrap_or(view.tilt_limits_rad);
        }
        let rate = |this: &mut Self, value: &Option<Spanned<f64>>, key: &str, default: f64| {
            this.bounded(
                value,
                key,
                0.1..=360.0,
                (default.to_degrees(), "degrees a second at full deflection"),
            )
            .to_radians()
        };
        view.pan_rate_rad_s = rate(self, &raw.pan_rate_deg_s, "view.pan_rate_deg_s", view.pan_rate_rad_s);
        view.tilt_rate_rad_s = rate(self, &raw.tilt_rate_deg_s, "view.tilt_rate_deg_s", view.tilt_rate_rad_s);
        view.zoom_rate_rad_s = rate(self, &raw.zoom_rate_deg_s, "view.zoom_rate_deg_s", view.zoom_rate_rad_s);
    }

    /// A `[low, high]` pair of degrees inside `range`, low below high (and, for a head's
    /// limits, `about_zero`: low at or below 0 and high at or above it), in radians; `None`
    /// (reported) otherwise.
    fn limits(
        &mut self,
        value: &Spanned<[f64; 2]>,
        key: &str,
        range: std::ops::RangeInclusive<f64>,
        about_zero: bool,
    ) -> Option<(f64, f64)> {
        let [low, high] = *value.get_ref();
        let inside = |v: f64| v.is_finite() && range.contains(&v);
        if !(inside(low) && inside(high) && low < high) {
            let message = format!(
                "[{low}, {high}] is not two increasing numbers from {} to {}",
                range.start(),
                range.end()
            );
            self.report(value.span(), key, message, Some("[lowest, highest] in degrees".into()));
            return None;
        }
        if about_zero && !(low <= 0.0 && high >= 0.0) {
            let hint = Some("the head's straight-ahead position, 0, must lie between them".into());
            self.report(value.span(), key, format!("[{low}, {high}] does not contain 0"), hint);
            return None;
        }
        Some((low.to_radians(), high.to_radians()))
    }

    fn bounded(
        &mut self,
        value: &Option<Spanned<f64>>,
        key: &str,
        range: std::ops::RangeInclusive<f64>,
        (default, what): (f64, &str),
    ) -> f64 {
        let Some(value) = value else { return default };
        self.check_within(value, key, range, what);
        *value.get_ref()
    }

    fn visibility(&mut self, value: &Spanned<RawVisibility>) -> Option<f64> {
        match value.get_ref() {
            RawVisibility::Metres(m) if m.is_finite() && *m > 0.0 && *m <= MAX_VISIBILITY_M => Some(*m),
            RawVisibility::Word(word) if word == "infinite" => None,
            other => {
                let shown = match other {
                    RawVisibility::Metres(m) => m.to_string(),
                    RawVisibility::Word(word) => format!("'{word}'"),
                };
                let hint = Some(format!(
                    "metres above 0 up to {MAX_VISIBILITY_M}, or \"infinite\"; the seed's was 4.0"
                ));
                self.report(value.span(), "view.visibility_m", format!("{shown} is not a visibility"), hint);
                None
            }
        }
    }

    fn cigi(&mut self, raw: &RawView, view: &mut ViewSettings) {
        let mut id =
            |value: &Option<Spanned<i64>>, key: &str, range: std::ops::RangeInclusive<i64>, hint: &str| {
                let value = value.as_ref()?;
                let v = *value.get_ref();
                if !range.contains(&v) {
                    let message = format!("{v} is not between {} and {}", range.start(), range.end());
                    self.report(value.span(), key, message, Some(hint.to_owned()));
                    return None;
                }
                Some(v)
            };
        let entity =
            id(&raw.cigi_entity_id, "view.cigi_entity_id", 0..=65535, "the IG's id of the vehicle, 16 bits");
        view.cigi_entity_id = entity.map_or(view.cigi_entity_id, |v| v as u16);
        let kind = id(
            &raw.cigi_entity_type,
            "view.cigi_entity_type",
            0..=65535,
            "the IG's model of the vehicle, 16 bits",
        );
        view.cigi_entity_type = kind.map_or(view.cigi_entity_type, |v| v as u16);
        let database = id(
            &raw.cigi_database,
            "view.cigi_database",
            0..=127,
            "a CIGI database number is a positive 8-bit integer",
        );
        view.cigi_database = database.map_or(view.cigi_database, |v| v as i8);
        if let Some(name) = &raw.cigi_coordinates {
            let found = COORDINATES.iter().find(|(known, _)| known == name.get_ref());
            match found {
                Some((_, coordinates)) => view.cigi_coordinates = *coordinates,
                None => {
                    let hint =
                        Some("ned (a flat database in metres) or geodetic (about the [dis] origin)".into());
                    self.report(
                        name.span(),
                        "view.cigi_coordinates",
                        format!("'{}' is not known", name.get_ref()),
                        hint,
                    );
                }
            }
        }
    }
}
