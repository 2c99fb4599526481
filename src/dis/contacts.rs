//! The other entities of the exercise: the last report of each, reckoned on to the present,
//! dropped when it says it is deactivated or falls silent for the timeout (IEEE 1278.1's
//! 2.4 heartbeats, 12 s at the default 5 s), and the nearest of them as a panel shows it: range,
//! true and relative bearing, depth. Pure: times come in as seconds; the table is bounded.

use nalgebra::Vector3;

use super::dead_reckoning::Algorithm;
use super::geodesy::{Geodetic, TangentPlane, ecef_to_geodetic, frame_angles};
use super::pdu::{EntityKey, EntityReport};

/// Most entities the table holds; reports of more are counted and dropped.
pub const MAX_CONTACTS: usize = 512;

/// The distances from the Earth's centre a report may place an entity at, m: from the deepest
/// trench (about 11 km below the surface at the equator's radius, 6,356 km at the poles less
/// 12 km) to 1,000 km above the equator. Anything else is not an entity of the exercise.
pub const PLAUSIBLE_RADIUS_M: std::ops::RangeInclusive<f64> = 6_344_000.0..=7_379_000.0;

/// The fastest an entity may move, m/s (a re-entering body, well above any exercise's).
pub const PLAUSIBLE_SPEED_M_S: f64 = 12_000.0;

/// One other entity: its last report and when it came.
#[derive(Clone, Debug, PartialEq)]
struct Contact {
    report: EntityReport,
    received_s: f64,
}

/// What the table did with a report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Update {
    /// A new entity.
    Joined,
    /// A known entity's new state.
    Updated,
    /// The entity left (deactivated).
    Left,
    /// Not ours to keep: the own vehicle, or another exercise.
    Ignored,
    /// The table is full.
    Full,
    /// Not an entity that can be: a position off the Earth (at its centre, beyond orbit, not
    /// finite), an impossible speed, or motion that is not finite. A known entity is dropped.
    Implausible,
}

/// Why a report cannot be an entity of the exercise, if it cannot.
pub fn implausible(report: &EntityReport) -> Option<String> {
    let k = &report.kinematics;
    let finite = |v: &nalgebra::Vector3<f64>| v.iter().all(|x| x.is_finite());
    if !finite(&k.position) || !(k.position.norm().is_finite()) {
        return Some("its position is not a number".into());
    }
    let radius = k.position.norm();
    if !PLAUSIBLE_RADIUS_M.contains(&radius) {
        return Some(format!(
            "it is {:.0} km from the Earth's centre (the surface is about 6371 km)",
            radius / 1000.0
        ));
    }
    if !finite(&k.velocity) || k.velocity.norm() > PLAUSIBLE_SPEED_M_S {
        return Some(format!("its speed {:.0} m/s is not one an entity moves at", k.velocity.norm()));
    }
    let rest = [k.acceleration, k.angular_velocity];
    if !rest.iter().all(finite) || !k.orientation.iter().all(|x| x.is_finite()) {
        return Some("its acceleration, rotation or orientation is not a number".into());
    }
    None
}

/// Another entity as a panel or a list shows it, reckoned to the present.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ContactView {
    /// `site:application:entity`.
    pub id: String,
    /// Its marking.
    pub marking: String,
    /// Its entity type.
    pub entity_type: String,
    /// Its force.
    pub force: u8,
    /// Where it is now.
    pub position: Geodetic,
    /// North, east, down from the simulation's origin, m.
    pub ned_m: [f64; 3],
    /// Horizontal range from the own vehicle, m.
    pub range_m: f64,
    /// True bearing from the own vehicle, degrees 0..360.
    pub bearing_deg: f64,
    /// Its heading, degrees 0..360.
    pub heading_deg: f64,
    /// Its speed, m/s.
    pub speed_m_s: f64,
    /// Seconds since its last report.
    pub age_s: f64,
    /// It says it is frozen.
    pub frozen: bool,
}

/// The nearest other entity, as the `exercise.*` quantities carry it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Nearest {
    /// Entities in the table.
    pub contacts: u32,
    /// Horizontal range to the nearest, m.
    pub range_m: f64,
    /// Its true bearing, degrees 0..360.
    pub bearing_deg: f64,
    /// Its bearing relative to the own heading, degrees −180..180 (positive to starboard).
    pub relative_bearing_deg: f64,
    /// Its depth below the origin's surface, m (negative above it).
    pub depth_m: f64,
}

/// The exercise's other entities.
#[derive(Clone, Debug)]
pub struct ContactTable {
    own: EntityKey,
    exercise: u8,
    timeout_s: f64,
    contacts: Vec<Contact>,
}

impl ContactTable {
    /// An empty table for exercise `exercise`, whose own vehicle is `own`.
    pub fn new(own: EntityKey, exercise: u8, timeout_s: f64) -> ContactTable {
        ContactTable { own, exercise, timeout_s, contacts: Vec::with_capacity(MAX_CONTACTS) }
    }

    /// Takes a report received at `now_s`; an implausible one is refused, and drops the entity
    /// if it was held (its last good report is no longer where it is).
    pub fn update(&mut self, report: EntityReport, now_s: f64) -> Update {
        if report.key == self.own || report.exercise != self.exercise {
            return Update::Ignored;
        }
        let known = self.contacts.iter().position(|c| c.report.key == report.key);
        if implausible(&report).is_some() {
            if let Some(index) = known {
                self.contacts.swap_remove(index);
            }
            return Update::Implausible;
        }
        match (known, report.appearance.deactivated) {
            (Some(index), true) => {
                self.contacts.swap_remove(index);
                Update::Left
            }
            (None, true) => Update::Ignored,
            (Some(index), false) => {
                self.contacts[index] = Contact { report, received_s: now_s };
                Update::Updated
            }
            (None, false) if self.contacts.len() >= MAX_CONTACTS => Update::Full,
            (None, false) => {
                self.contacts.push(Contact { report, received_s: now_s });
                self.contacts.sort_by_key(|c| c.report.key);
                Update::Joined
            }
        }
    }

    /// Drops every entity silent for longer than the timeout at `now_s`; returns how many.
    pub fn expire(&mut self, now_s: f64) -> usize {
        let before = self.contacts.len();
        self.contacts.retain(|c| now_s - c.received_s <= self.timeout_s);
        before - self.contacts.len()
    }

    /// Entities held.
    pub fn len(&self) -> usize {
        self.contacts.len()
    }

    /// No entity held.
    pub fn is_empty(&self) -> bool {
        self.contacts.is_empty()
    }

    /// Every entity reckoned to `now_s`, seen from the own vehicle at `own_ned` (m from the
    /// origin of `plane`), by id.
    pub fn views(&self, plane: &TangentPlane, own_ned: &Vector3<f64>, now_s: f64) -> Vec<ContactView> {
        self.contacts.iter().map(|c| view(c, plane, own_ned, now_s)).collect()
    }

    /// The nearest entity at `now_s` to the own vehicle at `own_ned` heading `own_heading_deg`.
    pub fn nearest(
        &self,
        plane: &TangentPlane,
        own_ned: &Vector3<f64>,
        own_heading_deg: f64,
        now_s: f64,
    ) -> Option<Nearest> {
        let views = self.views(plane, own_ned, now_s);
        let nearest = views.iter().min_by(|a, b| a.range_m.total_cmp(&b.range_m))?;
        Some(Nearest {
            contacts: views.len() as u32,
            range_m: nearest.range_m,
            bearing_deg: nearest.bearing_deg,
            relative_bearing_deg: (nearest.bearing_deg - own_heading_deg + 180.0).rem_euclid(360.0) - 180.0,
            depth_m: nearest.ned_m[2],
        })
    }
}

/// An angle (rad) as a compass reads it, degrees in [0, 360): a hair west of north is 0, not 360.
fn compass_deg(angle_rad: f64) -> f64 {
    let degrees = angle_rad.to_degrees().rem_euclid(360.0);
    if degrees >= 360.0 { 0.0 } else { degrees }
}

fn view(contact: &Contact, plane: &TangentPlane, own_ned: &Vector3<f64>, now_s: f64) -> ContactView {
    let report = &contact.report;
    let age_s = (now_s - contact.received_s).max(0.0);
    let algorithm = if report.appearance.frozen { Some(Algorithm::Static) } else { report.algorithm };
    let (position, orientation) = match algorithm {
        Some(algorithm) => report.kinematics.reckon(algorithm, age_s),
        None => (report.kinematics.position, report.kinematics.orientation),
    };
    let ned = plane.position_to_ned(&position);
    let offset = ned - own_ned;
    let heading = frame_angles(&(plane.ned_to_ecef().transpose() * orientation))[0];
    let speed = if report.appearance.frozen { 0.0 } else { report.kinematics.velocity.norm() };
    ContactView {
        id: report.key.to_string(),
        marking: report.marking.clone(),
        entity_type: report.entity_type.to_string(),
        force: report.force,
        position: ecef_to_geodetic(&position),
        ned_m: [ned.x, ned.y, ned.z],
        range_m: offset.x.hypot(offset.y),
        bearing_deg: compass_deg(offset.y.atan2(offset.x)),
        heading_deg: compass_deg(heading),
        speed_m_s: speed,
        age_s,
        frozen: report.appearance.frozen,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dis::dead_reckoning::Kinematics;
    use crate::dis::publish::Appearance;

    fn plane() -> TangentPlane {
        TangentPlane::at(Geodetic { latitude_deg: 32.7, longitude_deg: -117.2, height_m: 0.0 })
    }

    fn ship(entity: u16, ned: [f64; 3], velocity_ned: [f64; 3]) -> EntityReport {
        let plane = plane();
        let heading = velocity_ned[1].atan2(velocity_ned[0]);
        EntityReport {
            exercise: 1,
            key: EntityKey { site: 2, application: 3, entity },
            entity_type: "1.3.225.6.0.0.0".parse().unwrap(),
            force: 1,
            marking: format!("SHIP{entity}"),
            kinematics: Kinematics {
                velocity: plane.vector_to_ecef(&Vector3::from(velocity_ned)),
                ..Kinematics::at_rest(
                    plane.position_to_ecef(&Vector3::from(ned)),
                    plane.ned_to_ecef() * crate::dis::geodesy::body_to_frame(&[heading, 0.0, 0.0]),
                )
            },
            algorithm: Some(Algorithm::Fpw),
            appearance: Appearance::default(),
            timestamp_s: 0.0,
        }
    }

    #[test]
    fn the_nearest_ship_is_reckoned_on_and_bearings_are_true_and_relative() {
        let own = EntityKey { site: 1, application: 1, entity: 1 };
        let mut table = ContactTable::new(own, 1, 12.0);
        assert_eq!(table.update(ship(1, [1000.0, 0.0, 0.0], [0.0, 5.0, 0.0]), 0.0), Update::Joined);
        assert_eq!(table.update(ship(2, [0.0, -3000.0, 0.0], [0.0, 0.0, 0.0]), 0.0), Update::Joined);
        let nearest = table.nearest(&plane(), &Vector3::zeros(), 90.0, 200.0).unwrap();
        // Ship 1 ran 1000 m east in 200 s: now at (1000, 1000), range √2 km, bearing 045.
        assert_eq!(nearest.contacts, 2);
        assert!((nearest.range_m - 1000.0 * 2f64.sqrt()).abs() < 1e-3, "{nearest:?}");
        assert!(
            (nearest.bearing_deg - 45.0).abs() < 1e-6 && (nearest.relative_bearing_deg + 45.0).abs() < 1e-6
        );
        let views = table.views(&plane(), &Vector3::zeros(), 200.0);
        assert!((views[0].heading_deg - 90.0).abs() < 1e-6 && (views[0].speed_m_s - 5.0).abs() < 1e-6);
    }

    #[test]
    fn a_report_off_the_earth_is_refused_and_drops_the_entity_it_names() {
        let own = EntityKey { site: 1, application: 1, entity: 1 };
        let mut table = ContactTable::new(own, 1, 12.0);
        let overhead = ship(1, [0.0, 0.0, -2.0e8], [0.0; 3]);
        assert_eq!(table.update(overhead, 0.0), Update::Implausible, "200,000 km overhead");
        assert!(table.is_empty());
        assert_eq!(table.update(ship(2, [500.0, 0.0, 0.0], [0.0; 3]), 0.0), Update::Joined);
        let mut centre = ship(2, [0.0; 3], [0.0; 3]);
        centre.kinematics.position = Vector3::zeros();
        assert_eq!(table.update(centre, 1.0), Update::Implausible, "at the Earth's centre");
        assert!(table.is_empty(), "the entity it names is dropped: no departed ship stays on the panel");
        let mut far = ship(3, [0.0; 3], [0.0; 3]);
        far.kinematics.position = Vector3::new(1e300, 0.0, 0.0);
        assert_eq!(table.update(far, 1.0), Update::Implausible);
        let mut nan = ship(4, [0.0; 3], [0.0; 3]);
        nan.kinematics.position.x = f64::NAN;
        assert_eq!(implausible(&nan).as_deref(), Some("its position is not a number"));
        let fast = ship(5, [0.0; 3], [20_000.0, 0.0, 0.0]);
        assert!(implausible(&fast).unwrap().contains("20000 m/s"));
        let deep = ship(6, [0.0, 0.0, 10_900.0], [0.0; 3]);
        assert_eq!(implausible(&deep), None, "the Challenger Deep is a place an entity can be");
        assert_eq!(table.nearest(&plane(), &Vector3::zeros(), 0.0, 1.0), None);
    }

    #[test]
    fn own_reports_other_exercises_deactivation_and_silence_are_handled() {
        let own = EntityKey { site: 2, application: 3, entity: 9 };
        let mut table = ContactTable::new(own, 1, 12.0);
        assert_eq!(table.update(ship(9, [0.0; 3], [0.0; 3]), 0.0), Update::Ignored);
        assert_eq!(
            table.update(EntityReport { exercise: 2, ..ship(1, [0.0; 3], [0.0; 3]) }, 0.0),
            Update::Ignored
        );
        table.update(ship(1, [0.0; 3], [0.0; 3]), 0.0);
        table.update(ship(2, [0.0; 3], [0.0; 3]), 5.0);
        assert_eq!(table.expire(12.0), 0);
        assert_eq!(table.expire(12.5), 1, "ship 1 silent for 12.5 s");
        let mut leaving = ship(2, [0.0; 3], [0.0; 3]);
        leaving.appearance.deactivated = true;
        assert_eq!(table.update(leaving, 6.0), Update::Left);
        assert!(table.is_empty());
    }
}
