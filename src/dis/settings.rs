//! Who the own vehicle is on a DIS exercise and how it is published: the `[dis]` section of a
//! channel map as compiled ([`DisProfile`]), with the defaults IEEE 1278.1 recommends, and the
//! settings a gateway runs on once the vehicle is known ([`ExerciseSettings`]).

use super::dead_reckoning::Algorithm;
use super::geodesy::Geodetic;
use super::pdu::{EntityKey, Identity, MARKING_CHARACTERS, TypeCode};
use super::publish::Thresholds;

/// The `[dis]` section of a channel map, checked; what it leaves out takes the defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct DisProfile {
    /// The exercise id.
    pub exercise: u8,
    /// Site, application and entity ids.
    pub key: EntityKey,
    /// The entity type (default: by vehicle kind, [`default_entity_type`]).
    pub entity_type: Option<TypeCode>,
    /// The force.
    pub force: u8,
    /// The marking (default: the vehicle profile's file name in capitals).
    pub marking: Option<String>,
    /// The geodetic origin of the simulation's north, east, down.
    pub origin: Geodetic,
    /// The issuance thresholds.
    pub thresholds: Thresholds,
    /// The dead-reckoning algorithm the own vehicle is published with.
    pub algorithm: Algorithm,
    /// Silence after which another entity is dropped, s.
    pub contact_timeout_s: f64,
}

impl Default for DisProfile {
    fn default() -> Self {
        let thresholds = Thresholds::default();
        DisProfile {
            exercise: 1,
            key: EntityKey { site: 1, application: 1, entity: 1 },
            entity_type: None,
            force: FORCES[1].1,
            marking: None,
            origin: Geodetic { latitude_deg: 0.0, longitude_deg: 0.0, height_m: 0.0 },
            thresholds,
            algorithm: Algorithm::Rvw,
            contact_timeout_s: 2.4 * thresholds.heartbeat_s,
        }
    }
}

/// The forces a profile may name, with their DIS numbers.
pub const FORCES: [(&str, u8); 4] = [("other", 0), ("friendly", 1), ("opposing", 2), ("neutral", 3)];

/// The dead-reckoning algorithms a profile may name.
pub const ALGORITHMS: [(&str, Algorithm); 9] = [
    ("static", Algorithm::Static),
    ("fpw", Algorithm::Fpw),
    ("rpw", Algorithm::Rpw),
    ("rvw", Algorithm::Rvw),
    ("fvw", Algorithm::Fvw),
    ("fpb", Algorithm::Fpb),
    ("rpb", Algorithm::Rpb),
    ("rvb", Algorithm::Rvb),
    ("fvb", Algorithm::Fvb),
];

/// The entity type of a vehicle kind: platform, subsurface, USA; the UTNRS a conventional
/// auxiliary (the Navy classes its deep-submergence vehicles as auxiliaries), the ROVs and the
/// AUV unmanned underwater vehicles.
pub fn default_entity_type(vehicle_kind: &str) -> TypeCode {
    let category = if vehicle_kind == "utnrs" { 7 } else { 8 };
    TypeCode { kind: 1, domain: 4, country: 225, category, subcategory: 0, specific: 0, extra: 0 }
}

/// A marking from a name: ASCII letters, digits and spaces, at most 11.
pub fn marking_of(name: &str) -> String {
    name.chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == ' ')
        .map(|c| c.to_ascii_uppercase())
        .take(MARKING_CHARACTERS)
        .collect()
}

/// What a gateway publishes and how.
#[derive(Clone, Debug, PartialEq)]
pub struct ExerciseSettings {
    /// Who the own vehicle is.
    pub identity: Identity,
    /// The geodetic origin of the simulation's north, east, down.
    pub origin: Geodetic,
    /// The issuance thresholds.
    pub thresholds: Thresholds,
    /// The algorithm the own vehicle is published with.
    pub algorithm: Algorithm,
    /// Silence after which another entity is dropped, s.
    pub contact_timeout_s: f64,
}

impl ExerciseSettings {
    /// The settings of `profile` (the map's `[dis]`, or the defaults) for a vehicle of `kind`
    /// called `name` (the default marking).
    pub fn new(profile: &DisProfile, kind: &str, name: &str) -> ExerciseSettings {
        ExerciseSettings {
            identity: Identity {
                exercise: profile.exercise,
                key: profile.key,
                entity_type: profile.entity_type.unwrap_or_else(|| default_entity_type(kind)),
                force: profile.force,
                marking: profile.marking.clone().unwrap_or_else(|| marking_of(name)),
            },
            origin: profile.origin,
            thresholds: profile.thresholds,
            algorithm: profile.algorithm,
            contact_timeout_s: profile.contact_timeout_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_the_standard_and_the_vehicle() {
        let settings = ExerciseSettings::new(&DisProfile::default(), "standard_equations", "npsauv");
        assert_eq!(settings.identity.entity_type.to_string(), "1.4.225.8.0.0.0");
        assert_eq!(settings.identity.marking, "NPSAUV");
        assert_eq!(settings.contact_timeout_s, 12.0);
        assert_eq!(
            ExerciseSettings::new(&DisProfile::default(), "utnrs", "utnrs").identity.entity_type.category,
            7
        );
        assert_eq!(marking_of("Deep sub-1 trainer!"), "DEEP SUB1 T");
    }
}
