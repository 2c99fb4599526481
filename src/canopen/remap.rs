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
