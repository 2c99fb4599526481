//! Stage two of a channel map's `[dis]` section: every id in its range, the entity type, force,
//! marking and algorithm by name, the origin on the globe, the thresholds positive, each error
//! naming its line and key; what the section leaves out takes [`DisProfile`]'s defaults.

use toml::Spanned;

use super::compile::Compiler;
use super::raw::RawDis;
use crate::dis::DisProfile;
use crate::dis::pdu::{MARKING_CHARACTERS, TypeCode};
use crate::dis::settings::{ALGORITHMS, FORCES};

impl Compiler<'_> {
    /// The `[dis]` section, checked.
    pub(super) fn compile_dis(&mut self, raw: &RawDis) -> DisProfile {
        let mut dis = DisProfile::default();
        dis.exercise = self.dis_id(&raw.exercise_id, "dis.exercise_id", 255, dis.exercise.into()) as u8;
        dis.key.site = self.dis_id(&raw.site_id, "dis.site_id", 65534, dis.key.site.into()) as u16;
        let application =
            self.dis_id(&raw.application_id, "dis.application_id", 65534, dis.key.application.into());
        dis.key.application = application as u16;
        dis.key.entity = self.dis_id(&raw.entity_id, "dis.entity_id", 65534, dis.key.entity.into()) as u16;
        dis.entity_type = raw.entity_type.as_ref().and_then(|t| self.entity_type(t));
        if let Some(force) = &raw.force {
            dis.force = self.named(force, "dis.force", &FORCES).unwrap_or(dis.force);
        }
        if let Some(algorithm) = &raw.dead_reckoning {
            dis.algorithm = self.named(algorithm, "dis.dead_reckoning", &ALGORITHMS).unwrap_or(dis.algorithm);
        }
        dis.marking = raw.marking.as_ref().map(|m| self.marking(m));
        self.origin(raw, &mut dis);
        self.thresholds(raw, &mut dis);
        dis
    }

    fn dis_id(&mut self, value: &Option<Spanned<i64>>, key: &str, max: i64, default: i64) -> i64 {
        let Some(value) = value else { return default };
        let v = *value.get_ref();
        if !(1..=max).contains(&v) {
            let hint = Some("0 and 65535 are reserved (\"no\" and \"all\")".to_owned());
            self.report(value.span(), key, format!("{v} is not between 1 and {max}"), hint);
            return default;
        }
        v
    }

    fn entity_type(&mut self, value: &Spanned<String>) -> Option<TypeCode> {
        match value.get_ref().parse::<TypeCode>() {
            Ok(code) => Some(code),
            Err(why) => {
                let hint =
                    Some("1.4.225.8.0.0.0 is a US unmanned underwater vehicle (SISO-REF-010)".to_owned());
                self.report(value.span(), "dis.entity_type", why, hint);
                None
            }
        }
    }

    fn named<T: Copy>(&mut self, value: &Spanned<String>, key: &str, names: &[(&str, T)]) -> Option<T> {
        let text = value.get_ref().as_str();
        let found = names.iter().find(|(name, _)| *name == text).map(|(_, v)| *v);
        if found.is_none() {
            let known: Vec<&str> = names.iter().map(|(name, _)| *name).collect();
            let hint = Some(format!("one of {}", known.join(", ")));
            self.report(value.span(), key, format!("'{text}' is not known"), hint);
        }
        found
    }

    fn marking(&mut self, value: &Spanned<String>) -> String {
        let text = value.get_ref();
        if text.len() > MARKING_CHARACTERS || !text.chars().all(|c| c.is_ascii_graphic() || c == ' ') {
            let message = format!("'{text}' is not at most {MARKING_CHARACTERS} printable ASCII characters");
            self.report(value.span(), "dis.marking", message, None);
        }
        text.clone()
    }

    fn origin(&mut self, raw: &RawDis, dis: &mut DisProfile) {
        let mut coordinate = |value: &Option<Spanned<f64>>, key: &str, limit: f64, what: &str| {
            value.as_ref().map(|v| {
                self.check_within(v, key, -limit..=limit, what);
                *v.get_ref()
            })
        };
        let origin = &mut dis.origin;
        let latitude = coordinate(&raw.origin_latitude_deg, "dis.origin_latitude_deg", 90.0, "degrees north");
        origin.latitude_deg = latitude.unwrap_or(origin.latitude_deg);
        let longitude =
            coordinate(&raw.origin_longitude_deg, "dis.origin_longitude_deg", 180.0, "degrees east");
        origin.longitude_deg = longitude.unwrap_or(origin.longitude_deg);
        let height = coordinate(&raw.origin_height_m, "dis.origin_height_m", 1e4, "m above the ellipsoid");
        origin.height_m = height.unwrap_or(origin.height_m);
    }

    fn thresholds(&mut self, raw: &RawDis, dis: &mut DisProfile) {
        let mut positive = |value: &Option<Spanned<f64>>, key: &str, range: std::ops::RangeInclusive<f64>| {
            value.as_ref().and_then(|v| {
                self.check_within(v, key, range.clone(), "the issuance rule needs a positive value");
                (*v.get_ref() > 0.0).then_some(*v.get_ref())
            })
        };
        let t = &mut dis.thresholds;
        t.position_m = positive(&raw.position_threshold_m, "dis.position_threshold_m", 0.001..=1e4)
            .unwrap_or(t.position_m);
        let orientation =
            positive(&raw.orientation_threshold_deg, "dis.orientation_threshold_deg", 0.01..=180.0);
        t.orientation_rad = orientation.map_or(t.orientation_rad, f64::to_radians);
        t.heartbeat_s = positive(&raw.heartbeat_s, "dis.heartbeat_s", 0.1..=3600.0).unwrap_or(t.heartbeat_s);
        let timeout = positive(&raw.contact_timeout_s, "dis.contact_timeout_s", 0.1..=86400.0);
        dis.contact_timeout_s = timeout.unwrap_or(2.4 * t.heartbeat_s);
    }
}
