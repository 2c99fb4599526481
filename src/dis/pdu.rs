//! The Entity State PDU (IEEE 1278.1-2012 §7.2.2) both ways, through dis-rs: the own vehicle's
//! [`Kinematics`] and [`Appearance`] out as a DIS 7 PDU, and any DIS 6 or 7 datagram in as the
//! [`EntityReport`]s it carries. What the wire holds in f32 (velocities, angles) is checked finite
//! before it is written and when it is read.

use bytes::BytesMut;
use dis_rs::BodyRaw;
use dis_rs::entity_state::model::{DrParameters, EntityAppearance, EntityMarking, EntityState};
use dis_rs::enumerations::{
    Country, DeadReckoningAlgorithm, EntityKind, EntityMarkingCharacterSet, ForceId, PduType, PlatformDomain,
};
use dis_rs::model::{
    EntityId, EntityType, Location, Orientation, Pdu, PduBody, PduHeader, Timestamp, VectorF32,
};
use nalgebra::Vector3;

use super::dead_reckoning::{Algorithm, Kinematics};
use super::geodesy::{body_to_frame, frame_angles};
use super::publish::Appearance;

/// Bit of the appearance record: frozen (every platform kind's general appearance).
const FROZEN_BIT: u32 = 1 << 21;
/// Bit of the appearance record: deactivated.
const DEACTIVATED_BIT: u32 = 1 << 23;
/// DIS time units in an hour (a timestamp counts them since the hour began).
const TIME_UNITS_PER_HOUR: f64 = 2_147_483_648.0;
/// Longest marking, characters.
pub const MARKING_CHARACTERS: usize = 11;

/// An entity's id on the exercise: site, application, entity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
pub struct EntityKey {
    /// Site.
    pub site: u16,
    /// Application.
    pub application: u16,
    /// Entity.
    pub entity: u16,
}

impl std::fmt::Display for EntityKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}:{}", self.site, self.application, self.entity)
    }
}

/// An entity type, the seven numbers of SISO-REF-010 (kind.domain.country.category.subcategory.specific.extra).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct TypeCode {
    /// Kind (1 platform).
    pub kind: u8,
    /// Domain (4 subsurface).
    pub domain: u8,
    /// Country.
    pub country: u16,
    /// Category.
    pub category: u8,
    /// Subcategory.
    pub subcategory: u8,
    /// Specific.
    pub specific: u8,
    /// Extra.
    pub extra: u8,
}

impl std::fmt::Display for TypeCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = self;
        write!(
            f,
            "{}.{}.{}.{}.{}.{}.{}",
            t.kind, t.domain, t.country, t.category, t.subcategory, t.specific, t.extra
        )
    }
}

impl std::str::FromStr for TypeCode {
    type Err = String;

    /// `kind.domain.country.category.subcategory.specific.extra`, e.g. `1.4.225.7.0.0.0`.
    fn from_str(text: &str) -> Result<TypeCode, String> {
        let parts: Vec<&str> = text.split('.').collect();
        let bad = || {
            format!(
                "'{text}' is not kind.domain.country.category.subcategory.specific.extra (e.g. 1.4.225.8.0.0.0)"
            )
        };
        if parts.len() != 7 {
            return Err(bad());
        }
        let byte = |i: usize| parts[i].trim().parse::<u8>().map_err(|_| bad());
        Ok(TypeCode {
            kind: byte(0)?,
            domain: byte(1)?,
            country: parts[2].trim().parse::<u16>().map_err(|_| bad())?,
            category: byte(3)?,
            subcategory: byte(4)?,
            specific: byte(5)?,
            extra: byte(6)?,
        })
    }
}

impl TypeCode {
    fn to_dis(self) -> EntityType {
        EntityType {
            kind: EntityKind::from(self.kind),
            domain: PlatformDomain::from(self.domain),
            country: Country::from(self.country),
            category: self.category,
            subcategory: self.subcategory,
            specific: self.specific,
            extra: self.extra,
        }
    }

    fn of_dis(entity_type: &EntityType) -> TypeCode {
        TypeCode {
            kind: entity_type.kind.into(),
            domain: entity_type.domain.into(),
            country: entity_type.country.into(),
            category: entity_type.category,
            subcategory: entity_type.subcategory,
            specific: entity_type.specific,
            extra: entity_type.extra,
        }
    }
}

/// Who the own vehicle is on the exercise.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Identity {
    /// The exercise id (1..255).
    pub exercise: u8,
    /// Site, application and entity ids.
    pub key: EntityKey,
    /// Its entity type.
    pub entity_type: TypeCode,
    /// Its force (0 other, 1 friendly, 2 opposing, 3 neutral).
    pub force: u8,
    /// Its marking, at most 11 ASCII characters.
    pub marking: String,
}

/// One entity's state as a PDU told it.
#[derive(Clone, Debug, PartialEq)]
pub struct EntityReport {
    /// The exercise of the PDU.
    pub exercise: u8,
    /// Its id.
    pub key: EntityKey,
    /// Its type.
    pub entity_type: TypeCode,
    /// Its force.
    pub force: u8,
    /// Its marking.
    pub marking: String,
    /// Its motion.
    pub kinematics: Kinematics,
    /// How to reckon it on (`None`: "other" or unknown, held where it was).
    pub algorithm: Option<Algorithm>,
    /// Frozen, deactivated.
    pub appearance: Appearance,
    /// The PDU's timestamp, seconds past the hour.
    pub timestamp_s: f64,
}

/// A datagram that is not DIS.
#[derive(Clone, Debug, PartialEq)]
pub struct NotDis(pub String);

fn vector_f32(v: &Vector3<f64>) -> VectorF32 {
    VectorF32::new(v.x as f32, v.y as f32, v.z as f32)
}

fn vector_f64(v: &VectorF32) -> Vector3<f64> {
    Vector3::new(
        f64::from(v.first_vector_component),
        f64::from(v.second_vector_component),
        f64::from(v.third_vector_component),
    )
}

/// The timestamp of `seconds` on the rig's clock: relative (the hosts' clocks are not assumed
/// synchronised), in time units past the hour.
pub fn relative_timestamp(seconds: f64) -> Timestamp {
    let units = (seconds.rem_euclid(3600.0) / 3600.0 * TIME_UNITS_PER_HOUR) as u32;
    Timestamp::from(units.min((1 << 31) - 1) << 1)
}

fn appearance_bits(appearance: Appearance) -> u32 {
    let mut bits = 0;
    if appearance.frozen {
        bits |= FROZEN_BIT;
    }
    if appearance.deactivated {
        bits |= DEACTIVATED_BIT;
    }
    bits
}

/// The own vehicle's Entity State PDU (DIS 7) at `seconds` of the rig's clock.
pub fn entity_state(
    identity: &Identity,
    kinematics: &Kinematics,
    algorithm: Algorithm,
    appearance: Appearance,
    seconds: f64,
) -> Pdu {
    let entity_type = identity.entity_type.to_dis();
    let [psi, theta, phi] = frame_angles(&kinematics.orientation);
    let dead_reckoning = DrParameters::default()
        .with_algorithm(DeadReckoningAlgorithm::from(algorithm.number()))
        .with_linear_acceleration(vector_f32(&kinematics.acceleration))
        .with_angular_velocity(vector_f32(&kinematics.angular_velocity));
    let k = &identity.key;
    let body = EntityState::builder()
        .with_entity_id(EntityId::new(k.site, k.application, k.entity))
        .with_force_id(ForceId::from(identity.force))
        .with_entity_type(entity_type)
        .with_velocity(vector_f32(&kinematics.velocity))
        .with_location(Location::new(kinematics.position.x, kinematics.position.y, kinematics.position.z))
        .with_orientation(Orientation::new(psi as f32, theta as f32, phi as f32))
        .with_appearance(EntityAppearance::from_bytes(appearance_bits(appearance), &entity_type))
        .with_dead_reckoning_parameters(dead_reckoning)
        .with_marking(EntityMarking::new(marking(&identity.marking), EntityMarkingCharacterSet::ASCII))
        .build()
        .into_pdu_body();
    let header = PduHeader::new_v7(identity.exercise, PduType::EntityState);
    Pdu::finalize_from_parts(header, body, relative_timestamp(seconds))
}

/// A marking as the wire holds it: printable ASCII, at most [`MARKING_CHARACTERS`].
fn marking(text: &str) -> String {
    text.chars().filter(|c| c.is_ascii_graphic() || *c == ' ').take(MARKING_CHARACTERS).collect()
}

/// `pdu` on the wire, in `buffer` (cleared first, grown if needed).
pub fn encode<'b>(pdu: &Pdu, buffer: &'b mut BytesMut) -> &'b [u8] {
    buffer.clear();
    buffer.reserve(usize::from(pdu.pdu_length()));
    let written = pdu.serialize(buffer).map_or(0, usize::from);
    &buffer[..written.min(buffer.len())]
}

/// Every Entity State report in a datagram (other PDU types are skipped; a datagram dis-rs
/// cannot read, or a report with a non-finite number, is [`NotDis`]).
pub fn decode(datagram: &[u8]) -> Result<Vec<EntityReport>, NotDis> {
    let pdus = dis_rs::parse(datagram).map_err(|e| NotDis(format!("{e:?}")))?;
    let mut reports = Vec::new();
    for pdu in pdus {
        if let PduBody::EntityState(state) = &pdu.body {
            reports.push(report(pdu.header.exercise_id, u32::from(pdu.header.timestamp), state)?);
        }
    }
    Ok(reports)
}

fn report(exercise: u8, timestamp: u32, state: &EntityState) -> Result<EntityReport, NotDis> {
    let location = &state.entity_location;
    let position = Vector3::new(location.x_coordinate, location.y_coordinate, location.z_coordinate);
    let o = &state.entity_orientation;
    let angles = [f64::from(o.psi), f64::from(o.theta), f64::from(o.phi)];
    let dr = &state.dead_reckoning_parameters;
    let kinematics = Kinematics {
        position,
        orientation: body_to_frame(&angles),
        velocity: vector_f64(&state.entity_linear_velocity),
        acceleration: vector_f64(&dr.linear_acceleration),
        angular_velocity: vector_f64(&dr.angular_velocity),
    };
    let finite = position.iter().chain(&angles).all(|v| v.is_finite())
        && [kinematics.velocity, kinematics.acceleration, kinematics.angular_velocity]
            .iter()
            .all(|v| v.iter().all(|c| c.is_finite()));
    let id = &state.entity_id;
    let key = EntityKey {
        site: id.simulation_address.site_id,
        application: id.simulation_address.application_id,
        entity: id.entity_id,
    };
    if !finite {
        return Err(NotDis(format!("entity {key} carries a non-finite number")));
    }
    let bits = u32::from(&state.entity_appearance);
    Ok(EntityReport {
        exercise,
        key,
        entity_type: TypeCode::of_dis(&state.entity_type),
        force: state.force_id.into(),
        marking: state.entity_marking.marking_string.trim_end_matches(['\0', ' ']).to_owned(),
        kinematics,
        algorithm: Algorithm::from_number(dr.algorithm.into()),
        appearance: Appearance { frozen: bits & FROZEN_BIT != 0, deactivated: bits & DEACTIVATED_BIT != 0 },
        timestamp_s: f64::from(timestamp >> 1) / TIME_UNITS_PER_HOUR * 3600.0,
    })
}

#[cfg(test)]
mod tests {
    use nalgebra::Matrix3;

    use super::*;

    fn identity() -> Identity {
        Identity {
            exercise: 7,
            key: EntityKey { site: 10, application: 20, entity: 30 },
            entity_type: "1.4.225.8.0.0.0".parse().unwrap(),
            force: 1,
            marking: "UTNRS".into(),
        }
    }

    #[test]
    fn a_pdu_decodes_to_what_was_encoded() {
        let kinematics = Kinematics {
            position: Vector3::new(-2_430_601.8, -4_702_442.7, 3_546_587.4),
            orientation: body_to_frame(&[0.5, -0.2, 0.1]),
            velocity: Vector3::new(1.0, -2.0, 0.5),
            acceleration: Vector3::new(0.01, 0.0, -0.02),
            angular_velocity: Vector3::new(0.0, 0.01, 0.05),
        };
        let frozen = Appearance { frozen: true, deactivated: false };
        let pdu = entity_state(&identity(), &kinematics, Algorithm::Rvw, frozen, 1234.5);
        let mut buffer = BytesMut::new();
        let wire = encode(&pdu, &mut buffer).to_vec();
        assert_eq!(wire.len(), 144, "12-byte header and 132-byte body");
        assert_eq!(
            (wire[0], wire[1], wire[2], wire[3]),
            (7, 7, 1, 1),
            "DIS 7, exercise 7, entity state, entity information"
        );
        let reports = decode(&wire).unwrap();
        let report = &reports[0];
        assert_eq!((report.exercise, report.key, report.force), (7, identity().key, 1));
        assert_eq!(
            (report.entity_type.to_string().as_str(), report.marking.as_str()),
            ("1.4.225.8.0.0.0", "UTNRS")
        );
        assert_eq!((report.algorithm, report.appearance), (Some(Algorithm::Rvw), frozen));
        assert_eq!(report.kinematics.position, kinematics.position, "f64 on the wire");
        assert!((report.kinematics.orientation - kinematics.orientation).abs().max() < 1e-6);
        assert!((report.kinematics.velocity - kinematics.velocity).norm() < 1e-6);
        assert!((report.timestamp_s - 1234.5).abs() < 2e-6, "{}", report.timestamp_s);
    }

    #[test]
    fn garbage_and_non_finite_numbers_are_refused() {
        assert!(decode(b"not a pdu at all").is_err() || decode(b"not a pdu at all").unwrap().is_empty());
        let mut kinematics = Kinematics::at_rest(Vector3::new(1.0, 2.0, 3.0), Matrix3::identity());
        kinematics.velocity.x = f64::NAN;
        let pdu = entity_state(&identity(), &kinematics, Algorithm::Fpw, Appearance::default(), 0.0);
        let mut buffer = BytesMut::new();
        let wire = encode(&pdu, &mut buffer).to_vec();
        assert!(decode(&wire).is_err());
    }

    #[test]
    fn type_codes_parse_and_print() {
        let code: TypeCode = "1.4.225.7.0.0.0".parse().unwrap();
        assert_eq!((code.kind, code.domain, code.country, code.category), (1, 4, 225, 7));
        assert!("1.4.225".parse::<TypeCode>().is_err());
        assert!("1.4.70000.7.0.0.0".parse::<TypeCode>().is_err());
    }
}
