//! A servo drive's process data for cyclic synchronous position, chosen from its EDS (pure).
//!
//! Most drives ship with default PDOs for profile position or profile velocity (the controlword
//! with a target velocity, the statusword with a velocity actual value), not the controlword
//! with the target position (0x6040, 0x607A) and the statusword with the position actual value
//! (0x6041, 0x6064) the bridge drives them through. A master remaps them by SDO at start-up
//! (CiA 301's disable, map, enable order), which the bridge's START does from the profile; this
//! chooses the PDOs to remap: one whose mapping object the EDS lets be written, with room for
//! the two objects, preferring the one whose default already maps the controlword or
//! statusword, and only objects the EDS marks PDO-mappable. A drive that cannot be driven so is
//! refused with the reason.

use std::fmt;

use super::config::objects;
use super::eds::{Eds, EdsWarning};

/// A PDO of the node: its number, direction, COB-ID, transmission type and mapped objects
/// (index, subindex, bits), with the EDS line it was read from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pdo {
    /// Its number, from 1.
    pub number: u16,
    /// An RPDO (the bridge sends it) rather than a TPDO.
    pub receive: bool,
    /// Its COB-ID as the EDS gives it (bit 31: disabled).
    pub cob_id: u32,
    /// Its transmission type.
    pub transmission: u64,
    /// The objects mapped, in frame order.
    pub mapped: Vec<(u16, u8, u8)>,
    /// The EDS line of its mapping.
    pub line: usize,
    /// Its mapping is not the EDS's default but the one chosen for CSP.
    pub remapped: bool,
}

/// What an RPDO must carry for the bridge to drive a drive in CSP.
pub const RPDO_OBJECTS: [(u16, u8, u8); 2] =
    [(objects::CONTROLWORD, 0, 16), (objects::TARGET_POSITION, 0, 32)];
/// What a TPDO must carry.
pub const TPDO_OBJECTS: [(u16, u8, u8); 2] =
    [(objects::STATUSWORD, 0, 16), (objects::POSITION_ACTUAL, 0, 32)];

/// Supported drive modes (CiA 402), and its bit for cyclic synchronous position.
const SUPPORTED_MODES: u16 = 0x6502;
const CSP_MODE_BIT: u64 = 1 << 7;

/// Why a drive cannot be driven in cyclic synchronous position.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// An object the bridge must map is missing from the EDS or not PDO-mappable.
    NotMappable {
        /// The object.
        index: u16,
        /// Its subindex.
        sub: u8,
        /// In the EDS at all.
        described: bool,
    },
    /// No PDO of that direction can be remapped (none described, or none writable with room
    /// for two objects).
    NoPdo {
        /// An RPDO.
        receive: bool,
    },
    /// 0x6502 says the drive has no cyclic synchronous position.
    NoCsp {
        /// Its supported drive modes.
        modes: u64,
    },
    /// The EDS gives no speed or acceleration to rejoin the axis with.
    NoRejoin {
        /// `velocity` or `acceleration`.
        what: &'static str,
    },
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::NotMappable { index, sub, described: true } => write!(
                f,
                "the drive cannot be driven in cyclic synchronous position: {index:04X}:{sub:02X} is not PDO-mappable in its EDS (PDOMapping=0)"
            ),
            Refusal::NotMappable { index, sub, described: false } => write!(
                f,
                "the drive cannot be driven in cyclic synchronous position: its EDS does not describe {index:04X}:{sub:02X}"
            ),
            Refusal::NoPdo { receive } => {
                let (kind, comm, map) =
                    if *receive { ("RPDO", 0x1400, 0x1600) } else { ("TPDO", 0x1800, 0x1A00) };
                write!(
                    f,
                    "no {kind} can carry cyclic synchronous position's objects: the EDS describes none whose mapping ({map:04X}..) is writable with room for two objects (and its {comm:04X}.. communication parameter)"
                )
            }
            Refusal::NoCsp { modes } => write!(
                f,
                "the drive has no cyclic synchronous position: its supported drive modes (6502:00) are {modes:#010X}, without bit 7 (CSP), and the bridge drives CSP only"
            ),
            Refusal::NoRejoin { what } => write!(
                f,
                "the EDS gives no profile {what} (6081/6083) nor maximum (607F/60C5) to rejoin the axis with (hint: import, then set rejoin_{what}_counts_per_s{} in the profile by hand)",
                if *what == "velocity" { "" } else { "2" }
            ),
        }
    }
}

impl std::error::Error for Refusal {}

/// The bit at which `object` sits in a PDO's frame, if it is mapped there.
fn offset_of(pdo: &Pdo, object: (u16, u8, u8)) -> Option<usize> {
    let mut at = 0usize;
    for &mapped in &pdo.mapped {
        if mapped == object {
            return Some(at);
        }
        at += usize::from(mapped.2);
    }
    None
}

/// The PDO carries every one of `objects`, each at a byte boundary.
fn carries(pdo: &Pdo, objects: &[(u16, u8, u8)]) -> bool {
    objects.iter().all(|&o| offset_of(pdo, o).is_some_and(|bit| bit % 8 == 0))
}

/// A drive's PDOs for CSP: its default ones where they carry the objects; otherwise the PDO
/// chosen for them, remapped, each change a warning. A drive's other RPDOs are left out (the
/// bridge sends only the one it completes: another mapping the controlword would fight it).
pub fn for_csp(
    eds: &Eds,
    node_id: u8,
    pdos: Vec<Pdo>,
    warnings: &mut Vec<EdsWarning>,
) -> Result<Vec<Pdo>, Refusal> {
    let rpdo = pdos.iter().find(|p| p.receive && carries(p, &RPDO_OBJECTS)).cloned();
    let tpdo = pdos.iter().find(|p| !p.receive && carries(p, &TPDO_OBJECTS)).cloned();
    if rpdo.is_none() || tpdo.is_none() {
        check_csp(eds, node_id, warnings)?;
    }
    let rpdo = match rpdo {
        Some(pdo) => pdo,
        None => remapped(eds, node_id, &pdos, true, warnings)?,
    };
    let tpdo = match tpdo {
        Some(pdo) => pdo,
        None => remapped(eds, node_id, &pdos, false, warnings)?,
    };
    let (rpdos, tpdos): (Vec<Pdo>, Vec<Pdo>) = pdos.into_iter().partition(|p| p.receive);
    for left in rpdos.iter().filter(|p| p.number != rpdo.number) {
        let mapping: Vec<String> = left.mapped.iter().map(|m| describe(eds, *m)).collect();
        let message = format!(
            "RPDO {} ({}) is left out: the bridge sends only the RPDO it completes, and another mapping the controlword would fight it",
            left.number,
            mapping.join(", ")
        );
        warnings.push(EdsWarning { line: left.line, message });
    }
    let mut chosen: Vec<Pdo> = tpdos.into_iter().filter(|p| p.number != tpdo.number).collect();
    chosen.push(tpdo);
    chosen.push(rpdo);
    chosen.sort_by_key(|p| (p.receive, p.number));
    Ok(chosen)
}

/// The drive's supported modes, when its EDS gives them, must include CSP.
fn check_csp(eds: &Eds, node_id: u8, warnings: &mut Vec<EdsWarning>) -> Result<(), Refusal> {
    match eds.default_of(SUPPORTED_MODES, 0, node_id) {
        Some(modes) if modes & CSP_MODE_BIT == 0 => Err(Refusal::NoCsp { modes }),
        Some(_) => Ok(()),
        None => {
            let line = eds.objects.get(&(0x1000, 0)).map_or(0, |e| e.line);
            let message =
                "6502:00 (supported drive modes) has no default: cyclic synchronous position is assumed"
                    .into();
            warnings.push(EdsWarning { line, message });
            Ok(())
        }
    }
}

/// The PDO of one direction chosen and remapped to carry the objects CSP needs.
fn remapped(
    eds: &Eds,
    node_id: u8,
    defaults: &[Pdo],
    receive: bool,
    warnings: &mut Vec<EdsWarning>,
) -> Result<Pdo, Refusal> {
    let objects = if receive { RPDO_OBJECTS } else { TPDO_OBJECTS };
    for (index, sub, _) in objects {
        match eds.objects.get(&(index, sub)) {
            Some(entry) if entry.pdo_mapping => {}
            Some(_) => return Err(Refusal::NotMappable { index, sub, described: true }),
            None => return Err(Refusal::NotMappable { index, sub, described: false }),
        }
    }
    let (comm_base, map_base, cob_base) =
        if receive { (0x1400u16, 0x1600u16, 0x200u32) } else { (0x1800, 0x1A00, 0x180) };
    let usable = |n: u16| {
        let writable = |sub: u8| eds.objects.get(&(map_base + n, sub)).is_some_and(|e| e.writable());
        eds.objects.contains_key(&(comm_base + n, 1)) && writable(0) && writable(1) && writable(2)
    };
    let default_of = |n: u16| defaults.iter().find(|p| p.receive == receive && p.number == n + 1);
    let mut candidates: Vec<u16> = (0..512).filter(|&n| usable(n)).collect();
    let maps_first =
        |n: u16| default_of(n).is_some_and(|p| p.mapped.first().map(|m| m.0) == Some(objects[0].0));
    candidates.sort_by_key(|&n| (!maps_first(n), n));
    let n = *candidates.first().ok_or(Refusal::NoPdo { receive })?;
    let predefined = u64::from(cob_base + 0x100 * u32::from(n.min(3)) + u32::from(node_id));
    let cob_id = eds.default_of(comm_base + n, 1, node_id).unwrap_or(predefined) as u32;
    let line = eds.objects[&(map_base + n, 0)].line;
    let kind = if receive { "RPDO" } else { "TPDO" };
    let was = default_of(n).map_or_else(
        || "no default mapping".to_owned(),
        |p| {
            format!(
                "its default mapping {}",
                p.mapped.iter().map(|m| describe(eds, *m)).collect::<Vec<_>>().join(", ")
            )
        },
    );
    let now = objects.iter().map(|m| describe(eds, *m)).collect::<Vec<_>>().join(", ");
    let message = format!(
        "{kind} {} ({was}) is remapped to {now} for cyclic synchronous position, every SYNC; START writes the mapping by SDO",
        n + 1
    );
    warnings.push(EdsWarning { line, message });
    Ok(Pdo {
        number: n + 1,
        receive,
        cob_id,
        transmission: 1,
        mapped: objects.to_vec(),
        line,
        remapped: true,
    })
}

/// `6040:00/16 (Controlword)`.
fn describe(eds: &Eds, (index, sub, bits): (u16, u8, u8)) -> String {
    let name = eds.objects.get(&(index, sub)).map(|e| e.name.as_str()).filter(|n| !n.is_empty());
    match name {
        Some(name) => format!("{index:04X}:{sub:02X}/{bits} ({name})"),
        None => format!("{index:04X}:{sub:02X}/{bits}"),
    }
}

#[cfg(test)]
mod tests {
    use super::super::eds;
    use super::*;

    const NODE: u8 = 21;
    const VELOCITY: (u16, u8, u8) = (0x60FF, 0, 32);
    const VELOCITY_ACTUAL: (u16, u8, u8) = (0x606C, 0, 32);

    /// An object's section: its name, access, default and whether it may be mapped.
    fn object(section: &str, name: &str, access: &str, default: Option<&str>, mappable: bool) -> String {
        let default = default.map_or_else(String::new, |d| format!("DefaultValue={d}\n"));
        format!(
            "[{section}]\nParameterName={name}\nAccessType={access}\n{default}PDOMapping={}\n",
            u8::from(mappable)
        )
    }

    /// The CiA 402 objects the bridge maps, each mappable unless `unmappable` names it, with
    /// 0x6502 (supported modes) when `modes` gives it.
    fn drive_objects(modes: Option<&str>, unmappable: Option<u16>) -> String {
        let mut text = object("1000", "Device type", "ro", Some("0x00020192"), false);
        for (index, name) in [
            (0x6040, "Controlword"),
            (0x6041, "Statusword"),
            (0x6064, "Position actual value"),
            (0x607A, "Target position"),
            (0x60FF, "Target velocity"),
        ] {
            text += &object(&format!("{index:04X}"), name, "rw", None, unmappable != Some(index));
        }
        if let Some(modes) = modes {
            text += &object("6502", "Supported drive modes", "ro", Some(modes), false);
        }
        text
    }

    /// PDO `n` (from 1) of a direction: its communication parameter (when `comm`) and its
    /// mapping's count and first two entries of `access`.
    fn pdo_objects(receive: bool, n: u16, comm: bool, access: &str) -> String {
        let (comm_base, map_base) = if receive { (0x1400, 0x1600) } else { (0x1800, 0x1A00) };
        let mut text = String::new();
        if comm {
            text += &object(&format!("{:04X}sub1", comm_base + n - 1), "COB-ID", "rw", None, false);
        }
        for sub in 0..=2 {
            text += &object(&format!("{:04X}sub{sub}", map_base + n - 1), "Mapping", access, None, false);
        }
        text
    }

    fn pdo(receive: bool, number: u16, mapped: &[(u16, u8, u8)], line: usize) -> Pdo {
        let cob_id = u32::from(if receive { 0x100 + 0x100 * number } else { 0x80 + 0x100 * number }) + 21;
        Pdo { number, receive, cob_id, transmission: 255, mapped: mapped.to_vec(), line, remapped: false }
    }

    fn line_of(text: &str, section: &str) -> usize {
        1 + text.lines().position(|l| l == section).unwrap_or_else(|| panic!("{section} in\n{text}"))
    }

    #[test]
    fn defaults_that_carry_the_objects_are_kept_and_the_drives_other_rpdos_are_left_out() {
        let eds = eds::read(&drive_objects(None, None));
        let defaults = vec![
            pdo(true, 1, &[RPDO_OBJECTS[0], VELOCITY], 30),
            pdo(true, 2, &[(0x2000, 0, 8), RPDO_OBJECTS[0], RPDO_OBJECTS[1]], 40),
            pdo(false, 1, &TPDO_OBJECTS, 50),
            pdo(false, 2, &[VELOCITY_ACTUAL], 60),
        ];
        let mut warnings = Vec::new();
        let chosen = for_csp(&eds, NODE, defaults.clone(), &mut warnings).expect("driven as it is");
        assert_eq!(chosen, vec![defaults[2].clone(), defaults[3].clone(), defaults[1].clone()]);
        assert_eq!(
            warnings,
            vec![EdsWarning {
                line: 30,
                message: "RPDO 1 (6040:00/16 (Controlword), 60FF:00/32 (Target velocity)) is left out: the bridge sends only the RPDO it completes, and another mapping the controlword would fight it".into()
            }],
            "no word of 0x6502: defaults that carry the objects need no CSP check"
        );
    }

    #[test]
    fn an_object_off_a_byte_boundary_or_missing_is_not_carried() {
        let at_byte_one = pdo(true, 1, &[(0x2000, 0, 8), RPDO_OBJECTS[0], RPDO_OBJECTS[1]], 1);
        assert_eq!(offset_of(&at_byte_one, RPDO_OBJECTS[1]), Some(24));
        assert!(carries(&at_byte_one, &RPDO_OBJECTS));
        let at_bit_four = pdo(true, 1, &[(0x2000, 0, 4), RPDO_OBJECTS[0], RPDO_OBJECTS[1]], 1);
        assert_eq!(offset_of(&at_bit_four, RPDO_OBJECTS[0]), Some(4));
        assert!(!carries(&at_bit_four, &RPDO_OBJECTS));
        let without_target = pdo(true, 1, &[RPDO_OBJECTS[0], VELOCITY], 1);
        assert_eq!(offset_of(&without_target, RPDO_OBJECTS[1]), None);
        assert!(!carries(&without_target, &RPDO_OBJECTS));
        let eight_bit_target = pdo(true, 1, &[RPDO_OBJECTS[0], (0x607A, 0, 8)], 1);
        assert!(!carries(&eight_bit_target, &RPDO_OBJECTS), "the object's size is part of it");
    }

    #[test]
    fn the_remapped_pdo_is_the_first_usable_one_preferring_a_default_that_maps_the_controlword() {
        let mut text = drive_objects(Some("0x000000A5"), None);
        text += &pdo_objects(true, 1, true, "ro");
        text += &pdo_objects(true, 2, false, "rw");
        text += &pdo_objects(true, 3, true, "rw");
        text += &pdo_objects(true, 5, true, "rw");
        text += &pdo_objects(false, 1, true, "rw");
        let eds = eds::read(&text);
        let tpdo = pdo(false, 1, &TPDO_OBJECTS, 9);
        let mut warnings = Vec::new();
        let chosen = for_csp(&eds, NODE, vec![tpdo.clone()], &mut warnings).expect("remapped");
        let rpdo = Pdo {
            number: 3,
            receive: true,
            cob_id: 0x200 + 0x200 + 21,
            transmission: 1,
            mapped: RPDO_OBJECTS.to_vec(),
            line: line_of(&text, "[1602sub0]"),
            remapped: true,
        };
        assert_eq!(chosen, vec![tpdo.clone(), rpdo], "RPDO 1's mapping is read-only, RPDO 2 has no 1401");
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert_eq!(
            warnings[0].message,
            "RPDO 3 (no default mapping) is remapped to 6040:00/16 (Controlword), 607A:00/32 (Target position) for cyclic synchronous position, every SYNC; START writes the mapping by SDO"
        );
        let velocity_rpdo_5 = pdo(true, 5, &[RPDO_OBJECTS[0], VELOCITY], 70);
        let mut warnings = Vec::new();
        let chosen = for_csp(&eds, NODE, vec![tpdo, velocity_rpdo_5], &mut warnings).expect("remapped");
        assert_eq!(
            (chosen[1].number, chosen[1].cob_id),
            (5, 0x200 + 0x300 + 21),
            "the default mapping the controlword is preferred; past the fourth, the fourth's COB-ID base"
        );
        assert!(warnings[0].message.starts_with("RPDO 5 (its default mapping 6040:00/16 (Controlword), 60FF:00/32 (Target velocity)) is remapped to"), "{warnings:?}");
        assert_eq!(warnings.len(), 1, "the remapped RPDO is not also left out: {warnings:?}");
    }

    #[test]
    fn a_tpdo_is_remapped_with_the_cob_id_its_eds_gives() {
        let mut text = drive_objects(Some("0x80"), None);
        text += &object("1801sub1", "COB-ID used by TPDO2", "rw", Some("$NODEID+0x4280"), false);
        text += &pdo_objects(false, 2, false, "rw");
        text += &pdo_objects(true, 1, true, "rw");
        let eds = eds::read(&text);
        let rpdo = pdo(true, 1, &RPDO_OBJECTS, 3);
        let velocity_tpdo = pdo(false, 1, &[RPDO_OBJECTS[0], VELOCITY_ACTUAL], 4);
        let mut warnings = Vec::new();
        let chosen = for_csp(&eds, NODE, vec![velocity_tpdo.clone(), rpdo.clone()], &mut warnings).unwrap();
        let tpdo = &chosen[1];
        assert_eq!((tpdo.number, tpdo.receive, tpdo.cob_id), (2, false, 0x4280 + 21));
        assert_eq!(tpdo.mapped, TPDO_OBJECTS.to_vec());
        assert_eq!(chosen, vec![velocity_tpdo, tpdo.clone(), rpdo], "the drive's other TPDOs are kept");
        assert!(warnings[0].message.starts_with("TPDO 2 (no default mapping) is remapped to 6041:00/16 (Statusword), 6064:00/32 (Position actual value)"), "{warnings:?}");
    }

    #[test]
    fn a_drive_is_refused_for_csp_naming_why() {
        let refusal = |text: String, pdos: Vec<Pdo>| for_csp(&eds::read(&text), NODE, pdos, &mut Vec::new());
        let velocity_only =
            || vec![pdo(true, 1, &[RPDO_OBJECTS[0], VELOCITY], 1), pdo(false, 1, &TPDO_OBJECTS, 2)];
        assert_eq!(
            refusal(drive_objects(Some("0x25"), None), velocity_only()),
            Err(Refusal::NoCsp { modes: 0x25 })
        );
        assert_eq!(
            refusal(drive_objects(None, Some(0x607A)), velocity_only()),
            Err(Refusal::NotMappable { index: 0x607A, sub: 0, described: true })
        );
        let without_target = drive_objects(None, None).replace("[607A]", "[2F7A]");
        assert_eq!(
            refusal(without_target, velocity_only()),
            Err(Refusal::NotMappable { index: 0x607A, sub: 0, described: false })
        );
        let read_only = drive_objects(None, None) + &pdo_objects(true, 1, true, "ro");
        assert_eq!(refusal(read_only, velocity_only()), Err(Refusal::NoPdo { receive: true }));
        for read_only_sub in 0..=2 {
            let usable = pdo_objects(true, 1, true, "rw");
            let section = format!("[1600sub{read_only_sub}]\nParameterName=Mapping\nAccessType=");
            let text =
                drive_objects(None, None) + &usable.replace(&format!("{section}rw"), &format!("{section}ro"));
            assert_eq!(
                refusal(text, velocity_only()),
                Err(Refusal::NoPdo { receive: true }),
                "1600:{read_only_sub:02X} ro"
            );
        }
    }

    #[test]
    fn a_drive_without_supported_modes_is_assumed_to_do_csp_with_a_warning_on_its_device_type() {
        let text = drive_objects(None, None) + &pdo_objects(true, 1, true, "rw");
        let eds = eds::read(&text);
        let mut warnings = Vec::new();
        let defaults = vec![pdo(true, 1, &[RPDO_OBJECTS[0], VELOCITY], 1), pdo(false, 1, &TPDO_OBJECTS, 2)];
        for_csp(&eds, NODE, defaults.clone(), &mut warnings).expect("assumed");
        assert_eq!(
            warnings[0],
            EdsWarning {
                line: line_of(&text, "[1000]"),
                message:
                    "6502:00 (supported drive modes) has no default: cyclic synchronous position is assumed"
                        .into()
            }
        );
        let with_csp = eds::read(&(drive_objects(Some("0x80"), None) + &pdo_objects(true, 1, true, "rw")));
        let mut warnings = Vec::new();
        for_csp(&with_csp, NODE, defaults, &mut warnings).expect("CSP");
        assert!(warnings.iter().all(|w| !w.message.contains("6502")), "{warnings:?}");
    }

    #[test]
    fn every_refusal_says_what_to_do_in_words() {
        let said = [
            Refusal::NotMappable { index: 0x607A, sub: 0, described: true },
            Refusal::NotMappable { index: 0x6064, sub: 0, described: false },
            Refusal::NoPdo { receive: true },
            Refusal::NoPdo { receive: false },
            Refusal::NoCsp { modes: 0x25 },
            Refusal::NoRejoin { what: "velocity" },
            Refusal::NoRejoin { what: "acceleration" },
        ]
        .map(|r| r.to_string());
        assert!(said[0].ends_with("607A:00 is not PDO-mappable in its EDS (PDOMapping=0)"), "{}", said[0]);
        assert!(said[1].ends_with("its EDS does not describe 6064:00"), "{}", said[1]);
        assert!(
            said[2].starts_with("no RPDO can") && said[2].contains("(1600..)") && said[2].contains("1400.."),
            "{}",
            said[2]
        );
        assert!(
            said[3].starts_with("no TPDO can") && said[3].contains("(1A00..)") && said[3].contains("1800.."),
            "{}",
            said[3]
        );
        assert!(said[4].contains("are 0x00000025, without bit 7"), "{}", said[4]);
        assert!(said[5].contains("set rejoin_velocity_counts_per_s in the profile"), "{}", said[5]);
        assert!(said[6].contains("set rejoin_acceleration_counts_per_s2 in the profile"), "{}", said[6]);
    }

    #[test]
    fn an_object_is_described_by_its_name_when_the_eds_gives_one() {
        let eds = eds::read(&(drive_objects(None, None) + "[2000]\nAccessType=rw\n"));
        assert_eq!(describe(&eds, RPDO_OBJECTS[0]), "6040:00/16 (Controlword)");
        assert_eq!(describe(&eds, (0x2000, 0, 8)), "2000:00/8");
        assert_eq!(describe(&eds, (0x3000, 1, 8)), "3000:01/8");
    }
}
