//! Electronic data sheets (CiA 306): an EDS or DCF read into the objects a profile needs (name,
//! data type, access, PDO mapping, default value, each with its line; compact sub-objects with
//! their `[INDEXName]` and `[INDEXValue]` sections expanded), and a node's profile written from
//! it (`hilbridge map import-eds`): every PDO the device maps by default as a channel-map message
//! with a signal per mapped object, and its `[[canopen_node]]` table with those PDOs, its kind
//! from the device type, its heartbeat from 0x1017.
//!
//! A servo drive whose default PDOs do not carry cyclic synchronous position's objects (most
//! ship mapping profile position or profile velocity) is given the PDOs the bridge drives it
//! through, from objects its EDS marks PDO-mappable: an RPDO with the controlword and target
//! position, a TPDO with the statusword and position actual value, which START writes by SDO;
//! or the import is refused naming why (not mappable, no PDO to use, no CSP in 0x6502). What the
//! reader does not take (an unknown section or key, a value it cannot evaluate, a mapped object
//! the file does not describe) is a warning naming its line.
//!
//! Read by hand rather than with an INI crate (`rust-ini`, `configparser`): none keeps the line
//! of a key, which every warning here names, and EDS files in the wild have duplicate keys and
//! sections that those crates merge silently.

use std::collections::BTreeMap;
use std::fmt::Write;

use super::remap::{self, Pdo, Refusal};

/// One object or sub-object of the file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EdsEntry {
    /// `ParameterName`.
    pub name: String,
    /// `DataType` (CiA 301's data type index: 0x0007 UNSIGNED32, ...).
    pub data_type: Option<u16>,
    /// `DefaultValue` (or a DCF's `ParameterValue`), as written.
    pub default: Option<String>,
    /// `AccessType`, lowercase (`ro`, `rw`, `const`...).
    pub access: Option<String>,
    /// `PDOMapping=1`: the object may be mapped into a PDO.
    pub pdo_mapping: bool,
    /// The line of its section.
    pub line: usize,
}

impl EdsEntry {
    fn new(line: usize) -> EdsEntry {
        EdsEntry {
            name: String::new(),
            data_type: None,
            default: None,
            access: None,
            pdo_mapping: false,
            line,
        }
    }

    /// The object can be written (its access type is not `ro` or `const`).
    pub fn writable(&self) -> bool {
        !matches!(self.access.as_deref(), Some("ro" | "const"))
    }
}

/// Something of the file the reader did not take.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EdsWarning {
    /// Its line, from 1.
    pub line: usize,
    /// What it is.
    pub message: String,
}

/// An EDS as the bridge reads it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Eds {
    /// Every object and sub-object, by index and subindex (a variable is subindex 0).
    pub objects: BTreeMap<(u16, u8), EdsEntry>,
    /// `[DeviceInfo] ProductName`.
    pub product: Option<String>,
    /// What was not taken.
    pub warnings: Vec<EdsWarning>,
}

/// Sections that describe the file rather than objects.
const INFO_SECTIONS: [&str; 10] = [
    "fileinfo",
    "deviceinfo",
    "comments",
    "dummyusage",
    "mandatoryobjects",
    "optionalobjects",
    "manufacturerobjects",
    "devicecomissioning",
    "devicecommissioning",
    "tools",
];

/// The keys of an object's section the reader knows (those it takes and those it has no use for).
const OBJECT_KEYS: [&str; 14] = [
    "parametername",
    "objecttype",
    "datatype",
    "accesstype",
    "defaultvalue",
    "parametervalue",
    "pdomapping",
    "subnumber",
    "lowlimit",
    "highlimit",
    "objflags",
    "denotation",
    "uploadfile",
    "downloadfile",
];

/// Where the reader is.
enum Section {
    Info(bool),
    Object(u16, u8),
    /// `[INDEXName]` or `[INDEXValue]`: the names or default values of a compact object's
    /// sub-objects, by subindex.
    Compact(u16, CompactPart),
    Skipped,
}

/// Which part of a compact object a section gives.
#[derive(Clone, Copy, PartialEq, Eq)]
enum CompactPart {
    Names,
    Values,
}

/// A compact object (`CompactSubObj=N`): its count, and the names and values given for its
/// sub-objects.
#[derive(Default)]
struct Compact {
    count: Option<(u8, usize)>,
    names: BTreeMap<u8, String>,
    values: BTreeMap<u8, String>,
}

/// Reads an EDS or DCF file's bytes: UTF-8 (plain ASCII, as CiA 306 asks) or, as vendor tools
/// often write, Latin-1, read as such with a warning on the first line that is not UTF-8.
pub fn read_bytes(bytes: &[u8]) -> Eds {
    match std::str::from_utf8(bytes) {
        Ok(text) => read(text),
        Err(error) => {
            let line = 1 + bytes[..error.valid_up_to()].iter().filter(|&&byte| byte == b'\n').count();
            let text: String = bytes.iter().map(|&byte| char::from(byte)).collect();
            let mut eds = read(&text);
            let message = "the file is not UTF-8: read as Latin-1 (ISO 8859-1)".to_owned();
            eds.warnings.insert(0, EdsWarning { line, message });
            eds
        }
    }
}

/// Reads an EDS or DCF's text.
pub fn read(text: &str) -> Eds {
    let mut eds = Eds::default();
    let mut headers = std::collections::BTreeSet::new();
    let mut compact: BTreeMap<u16, Compact> = BTreeMap::new();
    let mut section = Section::Skipped;
    for (number, raw) in text.lines().enumerate() {
        let line = number + 1;
        let content = raw.trim().trim_start_matches('\u{feff}');
        if content.is_empty() || content.starts_with(';') || content.starts_with('#') {
            continue;
        }
        if let Some(name) = content.strip_prefix('[').and_then(|c| c.strip_suffix(']')) {
            section = eds.open_section(name.trim(), line, &mut headers);
            continue;
        }
        let Some((key, value)) = content.split_once('=') else {
            eds.warn(line, format!("'{content}' is not KEY=VALUE"));
            continue;
        };
        let (key, value) = (key.trim(), value.trim());
        match section {
            Section::Compact(index, part) => {
                eds.take_compact(compact.entry(index).or_default(), part, key, value, line)
            }
            Section::Object(index, 0) if key.eq_ignore_ascii_case("compactsubobj") => {
                match evaluate(value, 0).and_then(|n| u8::try_from(n).ok()).filter(|n| *n > 0) {
                    Some(count) => compact.entry(index).or_default().count = Some((count, line)),
                    None => eds
                        .warn(line, format!("{index:04X}: CompactSubObj={value} is not a count of 1..=255")),
                }
            }
            _ => eds.take_key(&section, key, value, line),
        }
    }
    for (index, compact) in compact {
        eds.expand_compact(index, compact);
    }
    eds
}

impl Eds {
    fn warn(&mut self, line: usize, message: String) {
        self.warnings.push(EdsWarning { line, message });
    }

    /// Opens `[name]`; `headers` holds the objects whose `[INDEX]` section was read, which a
    /// record's or array's `[INDEXsub0]` then takes the place of.
    fn open_section(
        &mut self,
        name: &str,
        line: usize,
        headers: &mut std::collections::BTreeSet<u16>,
    ) -> Section {
        let lower = name.to_ascii_lowercase();
        if INFO_SECTIONS.contains(&lower.as_str()) {
            return Section::Info(lower == "deviceinfo");
        }
        if let Some(section) = compact_section(&lower) {
            return section;
        }
        let Some((index, sub)) = object_section(&lower) else {
            self.warn(line, format!("section [{name}] is not one the bridge reads; skipped"));
            return Section::Skipped;
        };
        let is_sub = lower.contains("sub");
        let header_of_record = is_sub && sub == 0 && headers.remove(&index);
        if !is_sub && !headers.insert(index) || self.objects.contains_key(&(index, sub)) && !header_of_record
        {
            self.warn(
                line,
                format!("section [{name}] is a second one for {index:04X}:{sub:02X}; the first is kept"),
            );
            return Section::Skipped;
        }
        self.objects.insert((index, sub), EdsEntry::new(line));
        Section::Object(index, sub)
    }

    /// A line of `[INDEXName]` or `[INDEXValue]`: `NrOfEntries=N`, then `SUB=text` (decimal).
    fn take_compact(
        &mut self,
        compact: &mut Compact,
        part: CompactPart,
        key: &str,
        value: &str,
        line: usize,
    ) {
        if key.eq_ignore_ascii_case("nrofentries") {
            return;
        }
        let Some(sub) = key.parse::<u8>().ok().filter(|s| *s > 0) else {
            self.warn(line, format!("'{key}' is not a sub-index of 1..=255"));
            return;
        };
        let into = if part == CompactPart::Names { &mut compact.names } else { &mut compact.values };
        into.insert(sub, value.to_owned());
    }

    /// A compact object's sub-objects, as CiA 306 describes them: subindex 0 the count
    /// (UNSIGNED8, of the object's access: a PDO mapping's count is written), 1..=N each of the object's type, access and mapping, named by its
    /// `[INDEXName]` line (else the object's name and the subindex), its default from
    /// `[INDEXValue]` (else the object's). A sub-object its own section describes is kept.
    fn expand_compact(&mut self, index: u16, compact: Compact) {
        let Some(template) = self.objects.get(&(index, 0)).cloned() else { return };
        let Some((count, line)) = compact.count else {
            self.warn(
                template.line,
                format!("[{index:04X}Name] or [{index:04X}Value] for an object without CompactSubObj"),
            );
            return;
        };
        let mapping = matches!(index, 0x1600..=0x17FF | 0x1A00..=0x1BFF);
        let entries = if mapping { compact.values.len() } else { usize::from(count) };
        let header = EdsEntry {
            name: "Number of entries".into(),
            data_type: Some(0x0005),
            default: Some(entries.to_string()),
            access: template.access.clone(),
            pdo_mapping: false,
            line,
        };
        for sub in 1..=count {
            let name = compact.names.get(&sub).cloned().unwrap_or_else(|| format!("{} {sub}", template.name));
            let default = compact.values.get(&sub).cloned().or_else(|| template.default.clone());
            self.objects.entry((index, sub)).or_insert(EdsEntry { name, default, ..template.clone() });
        }
        self.objects.insert((index, 0), EdsEntry { name: template.name, ..header });
    }

    fn take_key(&mut self, section: &Section, key: &str, value: &str, line: usize) {
        let lower = key.to_ascii_lowercase();
        match section {
            Section::Info(true) if lower == "productname" => self.product = Some(value.to_owned()),
            Section::Info(_) | Section::Skipped | Section::Compact(..) => {}
            Section::Object(index, sub) => {
                if lower == "compactsubobj" {
                    self.warn(
                        line,
                        format!("{index:04X}:{sub:02X}: CompactSubObj is only for an object's own section"),
                    );
                    return;
                }
                if !OBJECT_KEYS.contains(&lower.as_str()) {
                    self.warn(
                        line,
                        format!("key {key} of {index:04X}:{sub:02X} is not one the bridge reads"),
                    );
                    return;
                }
                let entry = self.objects.get_mut(&(*index, *sub)).expect("opened with its section");
                match lower.as_str() {
                    "parametername" => entry.name = value.to_owned(),
                    "datatype" => entry.data_type = evaluate(value, 0).and_then(|v| u16::try_from(v).ok()),
                    "defaultvalue" if entry.default.is_none() => entry.default = Some(value.to_owned()),
                    "parametervalue" => entry.default = Some(value.to_owned()),
                    "accesstype" => entry.access = Some(value.to_ascii_lowercase()),
                    "pdomapping" => entry.pdo_mapping = evaluate(value, 0) == Some(1),
                    _ => {}
                }
            }
        }
    }

    /// The default value of `index:sub` for node `node_id`, if the file gives one it can evaluate.
    pub fn default_of(&self, index: u16, sub: u8, node_id: u8) -> Option<u64> {
        self.objects.get(&(index, sub))?.default.as_deref().and_then(|v| evaluate(v, node_id))
    }
}

/// `[6401Name]` or `[6401Value]` (lowercased): the sub-objects' names or values of a compact object.
fn compact_section(lower: &str) -> Option<Section> {
    let (index, part) = match lower.len() {
        8 if lower.ends_with("name") => (&lower[..4], CompactPart::Names),
        9 if lower.ends_with("value") => (&lower[..4], CompactPart::Values),
        _ => return None,
    };
    u16::from_str_radix(index, 16).ok().map(|index| Section::Compact(index, part))
}

/// `1000`, `1000sub0`, `1A00sub1F` (hexadecimal), `None` for anything else.
fn object_section(name: &str) -> Option<(u16, u8)> {
    let (index, sub) = match name.split_once("sub") {
        Some((index, sub)) => (index, u8::from_str_radix(sub, 16).ok()?),
        None => (name, 0),
    };
    (index.len() == 4).then(|| u16::from_str_radix(index, 16).ok()).flatten().map(|i| (i, sub))
}

/// An EDS number: decimal, `0x` hexadecimal or `0`-led octal, optionally with `$NODEID+` in
/// front of it or `+$NODEID` after it (CiA 306).
pub fn evaluate(text: &str, node_id: u8) -> Option<u64> {
    let compact: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    let upper = compact.to_ascii_uppercase();
    let (number, offset) = if let Some(rest) = upper.strip_prefix("$NODEID+") {
        (rest.to_owned(), u64::from(node_id))
    } else if let Some(rest) = upper.strip_suffix("+$NODEID") {
        (rest.to_owned(), u64::from(node_id))
    } else if upper == "$NODEID" {
        ("0".to_owned(), u64::from(node_id))
    } else {
        (upper, 0)
    };
    let value = if let Some(hex) = number.strip_prefix("0X") {
        u64::from_str_radix(hex, 16).ok()?
    } else if number.len() > 1 && number.starts_with('0') {
        u64::from_str_radix(&number[1..], 8).ok()?
    } else if let Some(negative) = number.strip_prefix('-') {
        (negative.parse::<i64>().ok()?).wrapping_neg() as u64
    } else {
        number.parse().ok()?
    };
    value.checked_add(offset)
}

/// What `map import-eds` is told.
#[derive(Clone, Copy, Debug)]
pub struct ImportOptions<'a> {
    /// The node's id on its bus.
    pub node_id: u8,
    /// The logical bus it is on.
    pub bus: &'a str,
    /// The node's name in the profile.
    pub name: &'a str,
    /// The file, for the header and the warnings.
    pub source: &'a str,
}

/// The node's profile from `eds`: `[profile]`, its `[[bus]]`, a message per PDO, its
/// `[[canopen_node]]`; every warning (the reader's and the import's) as a comment at the top,
/// also returned for stderr. A drive gets the PDOs cyclic synchronous position needs (its
/// defaults where they carry them, else remapped, [`remap::for_csp`]), or is refused.
pub fn to_profile(eds: &Eds, options: &ImportOptions) -> Result<(String, Vec<EdsWarning>), Refusal> {
    let mut warnings = eds.warnings.clone();
    let mut pdos = default_pdos(eds, options.node_id, &mut warnings);
    let device_type = eds.default_of(0x1000, 0, options.node_id).unwrap_or(0) & 0xFFFF;
    let kind = match device_type {
        402 => "drive",
        401 => "io",
        other => {
            let line = eds.objects.get(&(0x1000, 0)).map_or(0, |e| e.line);
            let message =
                format!("device profile {other} is neither CiA 401 nor CiA 402: imported as kind = \"io\"");
            warnings.push(EdsWarning { line, message });
            "io"
        }
    };
    let rejoin = if kind == "drive" {
        pdos = remap::for_csp(eds, options.node_id, pdos, &mut warnings)?;
        Some(rejoin_limits(eds, options.node_id)?)
    } else {
        None
    };
    let mut body = String::new();
    for pdo in &pdos {
        write_message(&mut body, eds, pdo, options, &mut warnings);
    }
    write_node(&mut body, eds, &pdos, kind, rejoin, options, &mut warnings);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Imported from {} by hilbridge map import-eds (node {}); add [[analog]], [[discrete]], [[output]] and [[motion_axis]] entries for the roles.",
        commented(options.source),
        options.node_id
    );
    for warning in &warnings {
        let _ = writeln!(
            out,
            "# warning: {}:{}: {}",
            commented(options.source),
            warning.line,
            commented(&warning.message)
        );
    }
    let _ = write!(
        out,
        "[profile]\nname = {}\n\n[[bus]]\nname = {}\n",
        quoted(options.name),
        quoted(options.bus)
    );
    out.push_str(&body);
    Ok((out, warnings))
}

fn default_pdos(eds: &Eds, node_id: u8, warnings: &mut Vec<EdsWarning>) -> Vec<Pdo> {
    let mut pdos = Vec::new();
    for (receive, comm_base, map_base) in [(false, 0x1800u16, 0x1A00u16), (true, 0x1400, 0x1600)] {
        for n in 0..512u16 {
            let Some(count) = eds.default_of(map_base + n, 0, node_id).filter(|c| *c > 0) else { continue };
            let line = eds.objects[&(map_base + n, 0)].line;
            let mut mapped = Vec::new();
            for sub in 1..=count.min(64) as u8 {
                match eds.default_of(map_base + n, sub, node_id) {
                    Some(entry) => mapped.push(((entry >> 16) as u16, (entry >> 8) as u8, entry as u8)),
                    None => warnings.push(EdsWarning {
                        line,
                        message: format!(
                            "{:04X}:{sub:02X}: no default mapping entry; the PDO is left out",
                            map_base + n
                        ),
                    }),
                }
            }
            if mapped.len() != count.min(64) as usize {
                continue;
            }
            let bits: usize = mapped.iter().map(|m| usize::from(m.2)).sum();
            if bits > 64 {
                let message = format!(
                    "{:04X}: its default mapping holds {bits} bits, more than a CAN frame's 64; the PDO is left out",
                    map_base + n
                );
                warnings.push(EdsWarning { line, message });
                continue;
            }
            let base = if receive { 0x200 } else { 0x180 };
            let predefined = u64::from(base + 0x100 * n.min(3) + u16::from(node_id));
            let cob_id = eds.default_of(comm_base + n, 1, node_id).unwrap_or(predefined);
            let transmission = eds.default_of(comm_base + n, 2, node_id).unwrap_or(1);
            pdos.push(Pdo {
                number: n + 1,
                receive,
                cob_id: cob_id as u32,
                transmission,
                mapped,
                line,
                remapped: false,
            });
        }
    }
    pdos
}

fn write_message(
    out: &mut String,
    eds: &Eds,
    pdo: &Pdo,
    options: &ImportOptions,
    warnings: &mut Vec<EdsWarning>,
) {
    let kind = if pdo.receive { "rpdo" } else { "tpdo" };
    let bits: usize = pdo.mapped.iter().map(|m| usize::from(m.2)).sum();
    let timing = if pdo.receive { "period_ms = 10" } else { "timeout_ms = 100" };
    let direction = if pdo.receive { "to_rig" } else { "from_rig" };
    let origin =
        if pdo.remapped { "remapped for cyclic synchronous position" } else { "the EDS's default mapping" };
    let _ = write!(
        out,
        "\n[[message]]\nname = {}\nbus = {}\nid = {:#05X}\ndlc = {}\ndirection = \"{direction}\"\n{timing}\ndescription = \"{} {} of node {} ({origin})\"\n",
        quoted(&format!("{}_{kind}{}", options.name, pdo.number)),
        quoted(options.bus),
        pdo.cob_id & 0x7FF,
        bits.div_ceil(8).max(1),
        kind.to_uppercase(),
        pdo.number,
        options.node_id
    );
    let mut names: Vec<String> = Vec::new();
    let mut at = 0usize;
    for &(index, sub, length) in &pdo.mapped {
        let entry = eds.objects.get(&(index, sub));
        let mut name = snake_case(entry.map_or("", |e| e.name.as_str()));
        if name.is_empty() {
            name = format!("object_{index:04x}_{sub:02x}");
        }
        if names.contains(&name) {
            name = format!("{name}_{index:04x}_{sub:02x}");
        }
        let value_type = match signal_type(entry.and_then(|e| e.data_type), length) {
            Ok(value_type) => value_type,
            Err(why) => {
                warnings.push(EdsWarning {
                    line: entry.map_or(pdo.line, |e| e.line),
                    message: format!("{index:04X}:{sub:02X}: {why}"),
                });
                ""
            }
        };
        let described = entry.map_or_else(String::new, |e| format!(" {}", e.name));
        let description = quoted(&format!("{index:04X}:{sub:02X}{described}"));
        let _ = write!(
            out,
            "\n  [[message.signal]]\n  name = \"{name}\"\n  start_bit = {at}\n  length = {length}{value_type}\n  description = {description}\n"
        );
        names.push(name);
        at += usize::from(length);
    }
}

fn write_node(
    out: &mut String,
    eds: &Eds,
    pdos: &[Pdo],
    kind: &str,
    rejoin: Option<[Rejoin; 2]>,
    options: &ImportOptions,
    warnings: &mut Vec<EdsWarning>,
) {
    let heartbeat =
        eds.default_of(0x1017, 0, options.node_id).filter(|h| (1..=65535).contains(h)).unwrap_or(100);
    let description = quoted(eds.product.as_deref().unwrap_or(""));
    let _ = write!(
        out,
        "\n[[canopen_node]]\nname = {}\ndescription = {description}\nbus = {}\nnode_id = {}\nkind = \"{kind}\"\nheartbeat_ms = {heartbeat}\n",
        quoted(options.name),
        quoted(options.bus),
        options.node_id
    );
    for limit in rejoin.iter().flatten() {
        let _ = writeln!(
            out,
            "{} = {}.0  # the drive's {} ({:04X}), in its units",
            limit.key, limit.value, limit.what, limit.index
        );
    }
    if kind == "drive" {
        write_interpolation_period(out, eds, warnings);
    }
    for pdo in pdos {
        let key = if pdo.receive { "rpdo" } else { "tpdo" };
        let objects: Vec<String> =
            pdo.mapped.iter().map(|(i, s, b)| format!("\"0x{i:04X}:{s:02X}/{b}\"")).collect();
        let transmission = if pdo.transmission == 1 {
            String::new()
        } else {
            format!(
                "  # the EDS's transmission type {} (1: every SYNC, what the bridge expects)\n",
                pdo.transmission
            )
        };
        if pdo.cob_id & 0x8000_0000 != 0 {
            let message = format!(
                "{} {}: disabled by default (COB-ID bit 31); START enables it",
                key.to_uppercase(),
                pdo.number
            );
            warnings.push(EdsWarning { line: pdo.line, message });
        }
        let _ = write!(
            out,
            "\n  [[canopen_node.{key}]]\n{transmission}  number = {}\n  message = {}\n  objects = [{}]\n",
            pdo.number,
            quoted(&format!("{}_{key}{}", options.name, pdo.number)),
            objects.join(", ")
        );
    }
}

/// A drive's interpolation time period (0x60C2) set to the cycle's 10 ms, when its EDS lets it
/// be written: in CSP it interpolates between SYNCs over this time.
fn write_interpolation_period(out: &mut String, eds: &Eds, warnings: &mut Vec<EdsWarning>) {
    let (value, index) = (eds.objects.get(&(0x60C2, 1)), eds.objects.get(&(0x60C2, 2)));
    match (value, index) {
        (Some(v), Some(i)) if v.writable() && i.writable() => {
            let _ = write!(
                out,
                "\n  # Interpolation time period: 10 × 10⁻³ s, the cycle's at 100 Hz (change it with the profile's rate_hz).\n  [[canopen_node.sdo]]\n  object = \"0x60C2:01\"\n  data_type = \"u8\"\n  value = 10\n\n  [[canopen_node.sdo]]\n  object = \"0x60C2:02\"\n  data_type = \"i8\"\n  value = -3\n"
            );
        }
        (Some(v), _) => {
            let message = "60C2 (interpolation time period) cannot be written: set the drive's own to the cycle's period".into();
            warnings.push(EdsWarning { line: v.line, message });
        }
        _ => {}
    }
}

/// One of a drive's rejoin limits, and where it came from.
#[derive(Clone, Copy, Debug)]
struct Rejoin {
    key: &'static str,
    value: u64,
    what: &'static str,
    index: u16,
}

/// A drive's rejoin limits: its profile velocity and acceleration (0x6081, 0x6083), else its
/// maximum profile velocity and maximum acceleration (0x607F, 0x60C5).
fn rejoin_limits(eds: &Eds, node_id: u8) -> Result<[Rejoin; 2], Refusal> {
    let first = |key, what: &'static str, candidates: [(u16, &'static str); 2]| {
        candidates
            .into_iter()
            .find_map(|(index, name)| {
                let value =
                    eds.default_of(index, 0, node_id).filter(|v| *v > 0 && *v <= 1_000_000_000_000)?;
                Some(Rejoin { key, value, what: name, index })
            })
            .ok_or(Refusal::NoRejoin { what })
    };
    Ok([
        first(
            "rejoin_velocity_counts_per_s",
            "velocity",
            [(0x6081, "profile velocity"), (0x607F, "max profile velocity")],
        )?,
        first(
            "rejoin_acceleration_counts_per_s2",
            "acceleration",
            [(0x6083, "profile acceleration"), (0x60C5, "max acceleration")],
        )?,
    ])
}

/// The signal's `value_type` line for a mapped object of CiA 301 basic type `data_type` and
/// `length` bits: the signed integers signed, REAL32 and REAL64 as floats of their width, the
/// unsigned and BOOLEAN as the default; anything else (a string, a domain) is an error.
fn signal_type(data_type: Option<u16>, length: u8) -> Result<&'static str, String> {
    match (data_type, length) {
        (Some(0x02..=0x04 | 0x10 | 0x12..=0x15), _) => Ok("\n  value_type = \"signed\""),
        (Some(0x08), 32) | (Some(0x11), 64) => Ok("\n  value_type = \"float\""),
        (Some(real @ (0x08 | 0x11)), bits) => Err(format!(
            "a REAL{} mapped in {bits} bits is read as raw unsigned bits",
            if real == 0x08 { 32 } else { 64 }
        )),
        (None | Some(0x01 | 0x05..=0x07 | 0x16 | 0x18..=0x1B), _) => Ok(""),
        (Some(other), _) => {
            Err(format!("data type {other:#06X} is not a number: its bits are read as an unsigned number"))
        }
    }
}

/// `text` as a TOML string, escaped whatever it holds.
fn quoted(text: &str) -> String {
    toml::Value::String(text.to_owned()).to_string()
}

/// `text` fit for a TOML comment: control characters, which a comment may not hold, shown as `?`.
fn commented(text: &str) -> String {
    text.chars().map(|c| if c.is_control() && c != '\t' { '?' } else { c }).collect()
}

/// `Analog input 1` → `analog_input_1`.
fn snake_case(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('_') && !out.is_empty() {
            out.push('_');
        }
    }
    out.trim_end_matches('_').to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_name_is_snake_cased_without_leading_trailing_or_doubled_underscores() {
        assert_eq!(snake_case("  Analog  input 1 "), "analog_input_1");
        assert_eq!(snake_case("-- Speed (rpm) --"), "speed_rpm");
        assert_eq!(snake_case("Température"), "temp_rature");
        assert_eq!(snake_case(" / "), "");
    }

    #[test]
    fn a_comment_keeps_tabs_and_shows_every_other_control_character_as_a_question_mark() {
        assert_eq!(commented("a\tb\u{7}c\nd\u{9b}e"), "a\tb?c?d?e");
    }

    const MODULE: &str = "\
[FileInfo]
FileName=io.eds
[DeviceInfo]
ProductName=Cab I/O 8AI 16DI
; a comment
[1000]
ParameterName=Device type
DataType=0x0007
DefaultValue=0x000F0191
[1017]
ParameterName=Producer heartbeat time
DataType=0x0006
DefaultValue=100
[1800]
ParameterName=TPDO1 communication
SubNumber=3
[1800sub1]
ParameterName=COB-ID used by TPDO1
DataType=0x0007
DefaultValue=$NODEID+0x180
[1800sub2]
ParameterName=Transmission type
DataType=0x0005
DefaultValue=1
[1A00]
SubNumber=3
[1A00sub0]
DefaultValue=2
[1A00sub1]
DefaultValue=0x64010110
[1A00sub2]
DefaultValue=0x64010210
[6401]
ParameterName=Read analog input 16-bit
CompactSubObj=8
[6401sub1]
ParameterName=Analog input 1
DataType=0x0003
[6401sub2]
ParameterName=Analog input 1
DataType=0x0003
[Vendor]
Key=1
this line is junk
[1000]
DefaultValue=0
";

    proptest::proptest! {
        /// Any text, and any text made of EDS-like lines, is read and imported without a panic.
        #[test]
        fn any_text_is_read_and_imported(
            lines in proptest::collection::vec("(\\[[0-9A-Fa-f]{4}(sub[0-9A-Fa-f]{1,2})?\\]|[A-Za-z]{1,12}=(\\$NODEID\\+)?(0x)?[0-9A-Fa-f]{0,9}|[ -~]{0,20})", 0..60),
            node_id in 1u8..=127,
        ) {
            let eds = read(&lines.join("\n"));
            let options = ImportOptions { node_id, bus: "cab", name: "n", source: "f.eds" };
            if let Ok((profile, _)) = to_profile(&eds, &options) {
                proptest::prop_assert!(profile.starts_with("# Imported from f.eds"));
            }
        }
    }

    /// A compact object (CiA 306's `CompactSubObj`) names its sub-objects from `[INDEXName]` and
    /// gives their defaults from `[INDEXValue]` (the object's own name and default otherwise);
    /// a PDO mapping's count is the values given. A sub-index of 0 or one that is no number, a
    /// count of 0 and a second section for a sub-object are each warned of at their line.
    #[test]
    fn a_compact_objects_names_and_values_come_from_its_own_sections() {
        let text = "\
[6401]
ParameterName=Read analog input 16-bit
DataType=0x0003
AccessType=ro
PDOMapping=1
CompactSubObj=3
[6401Name]
NrOfEntries=2
1=Helm
3=Stern planes
0=not a sub
x=junk
[6401Value]
NrOfEntries=1
2=0x7F
[1A00]
ParameterName=TPDO1 mapping
DataType=0x0007
AccessType=rw
CompactSubObj=8
[1A00Value]
NrOfEntries=2
1=0x64010110
2=0x64010210
[1000]
ParameterName=Device type
CompactSubObj=0
[1800]
ParameterName=TPDO1 communication
[1800sub1]
DefaultValue=0x181
[1800sub1]
DefaultValue=0x999
";
        let eds = read(text);
        let entry = |index: u16, sub: u8| eds.objects.get(&(index, sub)).unwrap();
        let named: Vec<&str> = (1..=3).map(|sub| entry(0x6401, sub).name.as_str()).collect();
        assert_eq!(named, ["Helm", "Read analog input 16-bit 2", "Stern planes"]);
        assert_eq!(entry(0x6401, 2).default.as_deref(), Some("0x7F"));
        assert_eq!(entry(0x6401, 1).default, None, "none given, the object's none");
        assert!(entry(0x6401, 3).pdo_mapping && entry(0x6401, 3).data_type == Some(0x0003));
        assert_eq!(
            (entry(0x6401, 0).default.as_deref(), entry(0x6401, 0).data_type),
            (Some("3"), Some(0x0005))
        );
        assert_eq!(entry(0x6401, 0).name, "Read analog input 16-bit", "the count keeps the object's name");
        assert_eq!(entry(0x1A00, 0).default.as_deref(), Some("2"), "a mapping counts the values given");
        assert_eq!(entry(0x1A00, 2).default.as_deref(), Some("0x64010210"));
        assert!(eds.objects.contains_key(&(0x1A00, 8)) && !eds.objects.contains_key(&(0x1A00, 9)));
        assert_eq!(entry(0x1800, 1).default.as_deref(), Some("0x181"), "the first section kept");
        let warnings: Vec<(usize, &str)> =
            eds.warnings.iter().map(|w| (w.line, w.message.as_str())).collect();
        assert_eq!(
            warnings,
            [
                (11, "'0' is not a sub-index of 1..=255"),
                (12, "'x' is not a sub-index of 1..=255"),
                (27, "1000: CompactSubObj=0 is not a count of 1..=255"),
                (32, "section [1800sub1] is a second one for 1800:01; the first is kept"),
            ]
        );
    }

    /// A DCF's `ParameterValue` is the object's value whether it comes before or after its
    /// `DefaultValue`; only `[DeviceInfo]`'s `ProductName` names the product; a sub-object of
    /// two hex digits is a sub-object, not a compact object's values.
    #[test]
    fn a_dcfs_parameter_value_wins_and_only_product_name_names_the_product() {
        let text = "\
[DeviceInfo]
ProductName=Cab I/O
VendorName=Acme
[1017]
ParameterName=Producer heartbeat time
DataType=0x0006
ParameterValue=250
DefaultValue=100
[1018]
ParameterName=Identity
DataType=0x0007
DefaultValue=1
ParameterValue=7
[1800]
ParameterName=TPDO1 communication
[1800sub1F]
ParameterName=Far sub
DefaultValue=5
";
        let eds = read(text);
        assert_eq!(eds.product.as_deref(), Some("Cab I/O"));
        assert_eq!((eds.default_of(0x1017, 0, 1), eds.default_of(0x1018, 0, 1)), (Some(250), Some(7)));
        assert_eq!(eds.objects.get(&(0x1800, 0x1F)).map(|e| e.name.as_str()), Some("Far sub"));
        assert_eq!(eds.default_of(0x1800, 0x1F, 1), Some(5));
        assert!(eds.warnings.is_empty(), "{:?}", eds.warnings);
    }

    #[test]
    fn every_cia_301_basic_type_is_read_as_its_own_kind_of_number() {
        let signed = "\n  value_type = \"signed\"";
        let float = "\n  value_type = \"float\"";
        let cases: [(u16, u8, Result<&str, ()>); 20] = [
            (0x01, 1, Ok("")),
            (0x02, 8, Ok(signed)),
            (0x03, 16, Ok(signed)),
            (0x04, 32, Ok(signed)),
            (0x05, 8, Ok("")),
            (0x06, 16, Ok("")),
            (0x07, 32, Ok("")),
            (0x08, 32, Ok(float)),
            (0x08, 16, Err(())),
            (0x10, 24, Ok(signed)),
            (0x11, 64, Ok(float)),
            (0x11, 32, Err(())),
            (0x12, 40, Ok(signed)),
            (0x13, 48, Ok(signed)),
            (0x14, 56, Ok(signed)),
            (0x15, 64, Ok(signed)),
            (0x16, 24, Ok("")),
            (0x1B, 64, Ok("")),
            (0x09, 32, Err(())),
            (0x0F, 32, Err(())),
        ];
        for (data_type, bits, expected) in cases {
            assert_eq!(
                signal_type(Some(data_type), bits).map_err(|_| ()),
                expected,
                "{data_type:#06X} in {bits} bits"
            );
        }
        assert_eq!(signal_type(None, 16), Ok(""), "no data type: unsigned");
        let eds = read(
            "[1A00]\n[1A00sub0]\nDefaultValue=1\n[1A00sub1]\nDefaultValue=0x60000040\n[1800sub1]\nDefaultValue=0x181\n[6000]\nParameterName=Reading\nDataType=0x0011\n",
        );
        let options = ImportOptions { node_id: 1, bus: "cab", name: "n", source: "f.eds" };
        let (profile, _) = to_profile(&eds, &options).unwrap();
        let map = crate::profile::parse("imported", &profile).unwrap();
        let payload = {
            let mut p = [0u8; 64];
            p[..8].copy_from_slice(&1.0f64.to_le_bytes());
            p
        };
        assert_eq!(map.signals[0].codec.decode(&payload), 1.0, "1FF#000000000000F03F reads 1.0, a REAL64");
    }

    #[test]
    fn numbers_in_every_eds_form_are_evaluated() {
        assert_eq!(evaluate("0x1F", 5), Some(31));
        assert_eq!(evaluate("017", 5), Some(15));
        assert_eq!(evaluate("42", 5), Some(42));
        assert_eq!(evaluate("$NODEID+0x180", 5), Some(0x185));
        assert_eq!(evaluate("0x200 + $NODEID", 5), Some(0x205));
        assert_eq!(evaluate("$nodeid", 7), Some(7));
        assert_eq!(evaluate("-3", 0), Some((-3i64) as u64));
        assert_eq!(evaluate("0xZZ", 0), None);
        assert_eq!(evaluate("", 0), None);
    }

    #[test]
    fn a_module_eds_is_read_and_what_is_not_taken_is_named_by_line() {
        let eds = read(MODULE);
        assert_eq!(eds.product.as_deref(), Some("Cab I/O 8AI 16DI"));
        assert_eq!(eds.default_of(0x1800, 1, 5), Some(0x185));
        assert_eq!(eds.objects[&(0x6401, 1)].data_type, Some(3));
        assert_eq!(
            eds.objects[&(0x6401, 8)].name,
            "Read analog input 16-bit 8",
            "compact sub-objects expanded"
        );
        assert_eq!(eds.default_of(0x6401, 0, 5), Some(8));
        let lines: Vec<(usize, &str)> = eds.warnings.iter().map(|w| (w.line, w.message.as_str())).collect();
        assert_eq!(lines.len(), 3, "{lines:?}");
        assert_eq!(lines[0], (42, "section [Vendor] is not one the bridge reads; skipped"));
        assert_eq!(lines[1], (44, "'this line is junk' is not KEY=VALUE"));
        assert_eq!(lines[2], (45, "section [1000] is a second one for 1000:00; the first is kept"));
    }

    #[test]
    fn a_latin_1_eds_is_read_as_latin_1_with_a_warning_on_its_first_such_line() {
        let bytes =
            b"[DeviceInfo]\nProductName=Servo 24V\n[6064]\nParameterName=Position \xB5m\nDataType=0x0004\n";
        let eds = read_bytes(bytes);
        assert_eq!(eds.objects[&(0x6064, 0)].name, "Position \u{b5}m");
        assert_eq!(eds.warnings.len(), 1, "{:?}", eds.warnings);
        assert_eq!(eds.warnings[0].line, 4);
        assert!(eds.warnings[0].message.contains("Latin-1"), "{:?}", eds.warnings);
        assert_eq!(read_bytes(MODULE.as_bytes()), read(MODULE), "UTF-8 is read as it is");
    }

    #[test]
    fn the_imported_profile_maps_the_default_pdos_and_passes_map_check() {
        let eds = read(MODULE);
        let options = ImportOptions { node_id: 5, bus: "cab", name: "cab_io", source: "io.eds" };
        let (profile, warnings) = to_profile(&eds, &options).unwrap();
        assert_eq!(warnings.len(), 3, "the reader's own: {warnings:?}");
        let map = crate::profile::parse("imported", &profile).unwrap_or_else(|e| panic!("{e}\n{profile}"));
        let canopen = map.canopen.expect("a CANopen node");
        assert_eq!((canopen.nodes[0].id.get(), canopen.nodes[0].heartbeat_ms), (5, 100));
        let message = &map.messages[0];
        assert_eq!((message.name.as_str(), message.id.raw(), message.dlc), ("cab_io_tpdo1", 0x185, 4));
        let names: Vec<&str> = map.signals.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["analog_input_1", "analog_input_1_6401_02"]);
        assert!(profile.contains("value_type = \"signed\""), "{profile}");
        assert!(profile.contains("objects = [\"0x6401:01/16\", \"0x6401:02/16\"]"), "{profile}");
    }

    /// Every default PDO in both directions, by its number: the second's COB-ID (disabled, bit
    /// 31) and transmission type from its communication object where the EDS gives them (else
    /// the predefined connection set's, 0x100 up per PDO), its objects from its own mapping; a
    /// mapping of no objects gives no PDO, and an I/O module is written no drive's objects.
    #[test]
    fn every_default_pdo_is_imported_by_its_number_with_its_own_ids_and_objects() {
        let eds = read(
            "[1000]\nDefaultValue=0x000F0191\n\
             [1800sub1]\nDefaultValue=$NODEID+0x180\n[1800sub2]\nDefaultValue=1\n\
             [1A00sub0]\nDefaultValue=1\n[1A00sub1]\nDefaultValue=0x64010110\n\
             [1801sub1]\nDefaultValue=$NODEID+0x80000280\n[1801sub2]\nDefaultValue=254\n\
             [1A01sub0]\nDefaultValue=2\n[1A01sub1]\nDefaultValue=0x60000108\n[1A01sub2]\nDefaultValue=0x60000208\n\
             [1A02sub0]\nDefaultValue=0\n\
             [1600sub0]\nDefaultValue=1\n[1600sub1]\nDefaultValue=0x62000108\n\
             [1601sub0]\nDefaultValue=1\n[1601sub1]\nDefaultValue=0x64110110\n\
             [6000]\nCompactSubObj=2\nDataType=0x0005\n[6200]\nCompactSubObj=1\nDataType=0x0005\n\
             [6401]\nCompactSubObj=1\nDataType=0x0003\n[6411]\nCompactSubObj=1\nDataType=0x0003\n",
        );
        let options = ImportOptions { node_id: 5, bus: "cab", name: "io", source: "io.eds" };
        let (profile, warnings) = to_profile(&eds, &options).unwrap();
        let disabled: Vec<&str> = warnings
            .iter()
            .filter(|w| w.message.contains("disabled by default"))
            .map(|w| &w.message[..6])
            .collect();
        assert_eq!(disabled, ["TPDO 2"], "TPDO 2's own COB-ID has bit 31: {warnings:?}");
        let map = crate::profile::parse("imported", &profile).unwrap_or_else(|e| panic!("{e}\n{profile}"));
        let messages: Vec<(&str, u32)> = map.messages.iter().map(|m| (m.name.as_str(), m.id.raw())).collect();
        assert_eq!(
            messages,
            [("io_tpdo1", 0x185), ("io_tpdo2", 0x285), ("io_rpdo1", 0x205), ("io_rpdo2", 0x305)],
            "{profile}"
        );
        for objects in [
            "[\"0x6401:01/16\"]",
            "[\"0x6000:01/8\", \"0x6000:02/8\"]",
            "[\"0x6200:01/8\"]",
            "[\"0x6411:01/16\"]",
        ] {
            assert!(profile.contains(&format!("objects = {objects}")), "{objects} in {profile}");
        }
        assert_eq!(profile.matches("the EDS's transmission type").count(), 1, "only TPDO2's 254: {profile}");
        assert!(profile.contains("the EDS's transmission type 254"), "{profile}");
        assert!(!profile.contains("tpdo3"), "a mapping of no objects is no PDO: {profile}");
        assert!(!profile.contains("0x60C2"), "an I/O module has no interpolation period: {profile}");
    }

    /// A drive's interpolation time period is written where both of its entries may be, and
    /// warned of where either may not; its rejoin limits are its profile velocity and
    /// acceleration, else (one of 0, or past 10¹²) its maximum ones.
    #[test]
    fn a_drives_interpolation_period_and_rejoin_limits_come_from_what_its_eds_allows() {
        let leg = include_str!("../../vcan-tests/fixtures/canopen/leg-drive.eds");
        let period = |one: &str, two: &str| {
            format!(
                "{leg}\n[60C2sub1]\nDataType=0x0005\nAccessType={one}\nDefaultValue=1\n\
                 [60C2sub2]\nDataType=0x0002\nAccessType={two}\nDefaultValue=-3\n"
            )
        };
        let import = |text: &str| {
            let options = ImportOptions { node_id: 3, bus: "legs", name: "leg", source: "leg.eds" };
            to_profile(&read(text), &options).unwrap()
        };
        let refused = "60C2 (interpolation time period) cannot be written";
        let (profile, warnings) = import(&period("rw", "rw"));
        assert!(
            profile.contains("object = \"0x60C2:01\"") && profile.contains("object = \"0x60C2:02\""),
            "{profile}"
        );
        assert!(!warnings.iter().any(|w| w.message.contains(refused)), "{warnings:?}");
        assert!(profile.contains("rejoin_velocity_counts_per_s = 250000.0"), "{profile}");
        assert!(profile.contains("rejoin_acceleration_counts_per_s2 = 2000000.0"), "{profile}");
        for (one, two) in [("rw", "ro"), ("const", "rw")] {
            let (profile, warnings) = import(&period(one, two));
            assert!(!profile.contains("0x60C2"), "{one}/{two}: {profile}");
            assert!(warnings.iter().any(|w| w.message.contains(refused)), "{one}/{two}: {warnings:?}");
        }
        let (profile, warnings) = import(leg);
        assert!(!profile.contains("0x60C2") && !warnings.iter().any(|w| w.message.contains(refused)));
        let beyond = leg.replacen("DefaultValue=250000", "DefaultValue=0", 1).replacen(
            "DefaultValue=2000000\n",
            "DefaultValue=2000000000000\n",
            1,
        );
        let maxima =
            "[607F]\nDataType=0x0007\nDefaultValue=300000\n[60C5]\nDataType=0x0007\nDefaultValue=5000000\n";
        let (profile, _) = import(&format!("{beyond}\n{maxima}"));
        assert!(
            profile.contains(
                "rejoin_velocity_counts_per_s = 300000.0  # the drive's max profile velocity (607F)"
            ),
            "{profile}"
        );
        assert!(
            profile.contains(
                "rejoin_acceleration_counts_per_s2 = 5000000.0  # the drive's max acceleration (60C5)"
            ),
            "{profile}"
        );
    }
}
