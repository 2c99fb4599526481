//! DBC files: read with the maintained `can-dbc` parser into a plain description of messages and
//! signals ([`DbcFile`]), with the quirks of files in the wild turned into warnings that name
//! their line. Writing a channel map back out as DBC is the profile's
//! ([`crate::profile::dbc_export`]): this module knows DBC, not channel maps.
//!
//! Reading is pure (text in, description out): the profile compiler turns a `dbc = "…"` bus
//! into messages from it, and `map import-dbc` prints it as profile TOML.
//!
//! What `can-dbc` would otherwise guess silently is checked on the text first: a standard id
//! above 0x7FF (bit 31 missing) is read as the 29-bit id it must be, with a warning; a message
//! whose id is no CAN id is skipped, with a warning; `VAL_` entries for signals that do not exist
//! are reported and skipped. What no channel map may hold is then repaired ([`repair`]), by line.

mod import;
mod quirks;
pub mod repair;

pub use import::{ImportOptions, to_profile};

use can_dbc::{
    AttributeValue, ByteOrder as DbcByteOrder, Dbc, MessageId, MultiplexIndicator, SignalExtendedValueType,
    ValueDescription, ValueType as DbcValueType,
};

/// The cycle-time attribute and the default when neither the message nor the file sets one.
pub const CYCLE_TIME_ATTRIBUTE: &str = "GenMsgCycleTime";

/// A DBC that could not be read at all.
#[derive(Debug, Clone, PartialEq)]
pub struct DbcError {
    /// The file.
    pub file: String,
    /// 1-based line of the error.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What is wrong.
    pub message: String,
    /// What would be right.
    pub hint: String,
}

impl std::fmt::Display for DbcError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}:{}: {} (hint: {})", self.file, self.line, self.column, self.message, self.hint)
    }
}

impl std::error::Error for DbcError {}

/// Something read but worth a look: it names the line it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct DbcWarning {
    /// 1-based line.
    pub line: usize,
    /// What was found and what was done with it.
    pub message: String,
}

/// The DBC's messages, in file order, and what was odd about it.
#[derive(Debug, Clone, PartialEq)]
pub struct DbcFile {
    /// Messages with their signals.
    pub messages: Vec<DbcMessage>,
    /// Warnings, by line.
    pub warnings: Vec<DbcWarning>,
}

/// One `BO_`.
#[derive(Debug, Clone, PartialEq)]
pub struct DbcMessage {
    /// Its name.
    pub name: String,
    /// Its identifier, without bit 31.
    pub id: u32,
    /// A 29-bit identifier.
    pub extended: bool,
    /// Payload length, bytes.
    pub dlc: u8,
    /// The node that sends it, if named.
    pub transmitter: Option<String>,
    /// `GenMsgCycleTime` (or the file's default), ms.
    pub cycle_time_ms: Option<u32>,
    /// Its `CM_ BO_` comment.
    pub comment: String,
    /// Its signals.
    pub signals: Vec<DbcSignal>,
    /// Its signals share bits: decoded, never encoded or sent.
    pub decode_only: bool,
}

/// One `SG_`.
#[derive(Debug, Clone, PartialEq)]
pub struct DbcSignal {
    /// Its name.
    pub name: String,
    /// DBC start bit.
    pub start_bit: u16,
    /// Length in bits.
    pub length: u16,
    /// Motorola (`@0`) rather than Intel (`@1`).
    pub motorola: bool,
    /// How the raw bits read.
    pub kind: SignalKind,
    /// physical = raw × factor + offset.
    pub factor: f64,
    /// See `factor`.
    pub offset: f64,
    /// Physical minimum (`[min|max]`; both zero means unset).
    pub minimum: f64,
    /// Physical maximum.
    pub maximum: f64,
    /// Unit.
    pub unit: String,
    /// `VAL_` entries.
    pub values: Vec<(i64, String)>,
    /// `CM_ SG_` comment.
    pub comment: String,
    /// It selects which multiplexed signals are present.
    pub is_multiplexer: bool,
    /// Present only while `switch` reads one of `ranges` (inclusive).
    pub multiplexed: Option<Multiplexed>,
}

impl DbcSignal {
    /// Its `[min|max]`, unless both are zero (DBC's way of leaving them unset).
    pub fn physical_range(&self) -> Option<(f64, f64)> {
        (self.minimum != 0.0 || self.maximum != 0.0).then_some((self.minimum, self.maximum))
    }
}

/// How a signal's raw bits read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignalKind {
    /// Unsigned integer.
    Unsigned,
    /// Two's complement.
    Signed,
    /// IEEE 754 (32 or 64 bits, from `SIG_VALTYPE_`).
    Float,
}

/// A multiplexed signal's condition.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Multiplexed {
    /// The multiplexer signal, in the same message.
    pub switch: String,
    /// The raw values of the switch, inclusive ranges, that carry this signal.
    pub ranges: Vec<(u64, u64)>,
}

/// The default period of a `to_rig` message whose DBC gives no cycle time, ms.
pub const DEFAULT_PERIOD_MS: u32 = 100;

/// How a DBC message travels in a profile: the bridge node's messages are sent by the bridge
/// at their cycle time; the rig's go stale after three cycle times, when the DBC gives one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    /// `to_rig`, sent every `period_ms`.
    ToRig {
        /// Its period.
        period_ms: u32,
    },
    /// `from_rig`.
    FromRig {
        /// Its staleness timeout.
        timeout_ms: Option<u32>,
    },
}

impl DbcMessage {
    /// Its direction and timing when `bridge_node` is the bridge's node in the DBC.
    pub fn timing(&self, bridge_node: Option<&str>) -> Timing {
        if bridge_node.is_some() && self.transmitter.as_deref() == bridge_node {
            Timing::ToRig { period_ms: self.cycle_time_ms.unwrap_or(DEFAULT_PERIOD_MS) }
        } else {
            Timing::FromRig { timeout_ms: self.cycle_time_ms.map(|c| c.saturating_mul(3)) }
        }
    }
}

/// A DBC file's bytes as text: UTF-8, or else Windows-1252 (what most DBC editors write),
/// with a warning saying so.
pub fn decode_text(bytes: &[u8]) -> (std::borrow::Cow<'_, str>, Option<DbcWarning>) {
    match std::str::from_utf8(bytes) {
        Ok(text) => (std::borrow::Cow::Borrowed(text), None),
        Err(error) => {
            let line = 1 + bytes[..error.valid_up_to()].iter().filter(|&&b| b == b'\n').count();
            let (text, _, _) = can_dbc::encodings::WINDOWS_1252.decode(bytes);
            let message = "not UTF-8; read as Windows-1252 (cp1252)".to_owned();
            (text, Some(DbcWarning { line, message }))
        }
    }
}

/// What `map import-dbc` promises of any bytes: they are read, or refused with a located error,
/// and the profile written from what was read passes `map check` and decodes a frame of each of
/// its messages. The fuzz target (`fuzz/`) and its replay in the tests run this; an `Err` names
/// the broken promise.
pub fn import_keeps_its_promise(bytes: &[u8]) -> Result<(), String> {
    let Ok(file) = read_bytes("fuzz.dbc", bytes) else { return Ok(()) };
    let options = ImportOptions { bus: "cab", source: "fuzz.dbc", ..Default::default() };
    let Ok(profile) = to_profile(&file, &options) else { return Ok(()) };
    let map = crate::profile::parse("fuzz.toml", &profile)
        .map_err(|errors| format!("an imported profile fails map check:\n{errors}\n{profile}"))?;
    let payload = [0xA5u8; 64];
    let mut out = Vec::new();
    for message in 0..map.messages.len() {
        out.resize(map.codecs_of(message).len(), 0.0);
        crate::codec::decode_message(map.codecs_of(message), &payload, &mut out);
    }
    Ok(())
}

/// Reads a DBC file's bytes (see [`decode_text`]); `file` names it in errors.
pub fn read_bytes(file: &str, bytes: &[u8]) -> Result<DbcFile, DbcError> {
    let (text, encoding) = decode_text(bytes);
    let mut dbc = read(file, &text)?;
    dbc.warnings.splice(0..0, encoding);
    Ok(dbc)
}

/// Reads a DBC's text; `file` names it in errors.
pub fn read(file: &str, text: &str) -> Result<DbcFile, DbcError> {
    let scan = quirks::scan(text);
    let dbc = Dbc::try_from(scan.text.as_str()).map_err(|error| syntax_error(file, text, &error))?;
    let mut warnings = scan.warnings.clone();
    let default_cycle = dbc.attribute_default(CYCLE_TIME_ATTRIBUTE).and_then(attribute_ms);
    let messages = dbc
        .messages
        .iter()
        .map(|message| {
            let (id, extended) = split_id(message.id);
            let cycle_time_ms = dbc
                .message_attribute(message.id, CYCLE_TIME_ATTRIBUTE)
                .and_then(attribute_ms)
                .or(default_cycle)
                .filter(|ms| *ms > 0);
            DbcMessage {
                name: message.name.clone(),
                id,
                extended,
                dlc: u8::try_from(message.size).unwrap_or(u8::MAX),
                transmitter: message.transmitter.clone(),
                cycle_time_ms,
                comment: dbc.message_comment(message.id).unwrap_or_default().to_owned(),
                signals: message.signals.iter().map(|s| signal(&dbc, message, s)).collect(),
                decode_only: false,
            }
        })
        .collect::<Vec<_>>();
    let mut messages = messages;
    repair::repair(&mut messages, &scan, &mut warnings);
    warn_unused_values(&dbc, &messages, &scan, &mut warnings);
    use_long_names(&dbc, &mut messages);
    warnings.sort_by_key(|w| w.line);
    Ok(DbcFile { messages, warnings })
}

/// The attributes in which Vector's tools keep names longer than DBC's 32 characters.
const LONG_NAMES: (&str, &str) = ("SystemMessageLongSymbol", "SystemSignalLongSymbol");

/// Gives messages and signals their long names where the file has them (as cantools does), the
/// multiplexers' references included.
fn use_long_names(dbc: &Dbc, messages: &mut [DbcMessage]) {
    let text = |value: &AttributeValue| match value {
        AttributeValue::String(name) if !name.is_empty() => Some(name.clone()),
        _ => None,
    };
    for message in messages.iter_mut() {
        let raw_id = message.id | if message.extended { 1 << 31 } else { 0 };
        let id = dbc.messages.iter().map(|m| m.id).find(|id| id.raw() == raw_id);
        let Some(id) = id else { continue };
        let long_signal = |short: &str| {
            dbc.attribute_values_signal
                .iter()
                .find(|a| a.name == LONG_NAMES.1 && a.message_id == id && a.signal_name == short)
                .and_then(|a| text(&a.value))
        };
        for signal in message.signals.iter_mut() {
            if let Some(m) = signal.multiplexed.as_mut()
                && let Some(long) = long_signal(&m.switch)
            {
                m.switch = long;
            }
            if let Some(long) = long_signal(&signal.name) {
                signal.name = long;
            }
        }
        if let Some(long) = dbc.message_attribute(id, LONG_NAMES.0).and_then(text) {
            message.name = long;
        }
    }
}

fn split_id(id: MessageId) -> (u32, bool) {
    match id {
        MessageId::Standard(id) => (u32::from(id), false),
        MessageId::Extended(id) => (id, true),
    }
}

fn attribute_ms(value: &AttributeValue) -> Option<u32> {
    match value {
        AttributeValue::Uint(v) => u32::try_from(*v).ok(),
        AttributeValue::Int(v) => u32::try_from(*v).ok(),
        AttributeValue::Double(v) if v.is_finite() && *v >= 0.0 => Some(v.round() as u32),
        _ => None,
    }
}

fn signal(dbc: &Dbc, message: &can_dbc::Message, s: &can_dbc::Signal) -> DbcSignal {
    let kind = match dbc.extended_value_type_for_signal(message.id, &s.name) {
        Some(SignalExtendedValueType::IEEEfloat32Bit | SignalExtendedValueType::IEEEdouble64bit) => {
            SignalKind::Float
        }
        _ if s.value_type == DbcValueType::Signed => SignalKind::Signed,
        _ => SignalKind::Unsigned,
    };
    let values = dbc
        .value_descriptions_for_signal(message.id, &s.name)
        .map(|list| list.iter().map(|v| (v.id, v.description.clone())).collect())
        .unwrap_or_default();
    let number = |v: &can_dbc::NumericValue| match v {
        can_dbc::NumericValue::Uint(v) => *v as f64,
        can_dbc::NumericValue::Int(v) => *v as f64,
        can_dbc::NumericValue::Double(v) => *v,
    };
    DbcSignal {
        name: s.name.clone(),
        start_bit: u16::try_from(s.start_bit).unwrap_or(u16::MAX),
        length: u16::try_from(s.size).unwrap_or(u16::MAX),
        motorola: s.byte_order == DbcByteOrder::BigEndian,
        kind,
        factor: s.factor,
        offset: s.offset,
        minimum: number(&s.min),
        maximum: number(&s.max),
        unit: s.unit.clone(),
        values,
        comment: dbc.signal_comment(message.id, &s.name).unwrap_or_default().to_owned(),
        is_multiplexer: matches!(
            s.multiplexer_indicator,
            MultiplexIndicator::Multiplexor | MultiplexIndicator::MultiplexorAndMultiplexedSignal(_)
        ),
        multiplexed: multiplexed(dbc, message, s),
    }
}

/// The condition of a multiplexed signal: `SG_MUL_VAL_` when the file has one for it
/// (extended multiplexing), else the message's one multiplexer and the `mN` value. `m` (no value) is read as cantools reads it: by its `SG_MUL_VAL_` line.
fn multiplexed(dbc: &Dbc, message: &can_dbc::Message, s: &can_dbc::Signal) -> Option<Multiplexed> {
    let extended =
        dbc.extended_multiplex.iter().find(|x| x.message_id == message.id && x.signal_name == s.name);
    if let Some(x) = extended {
        return Some(Multiplexed {
            switch: x.multiplexor_signal_name.clone(),
            ranges: x.mappings.iter().map(|m| (m.min_value, m.max_value)).collect(),
        });
    }
    let value = match s.multiplexer_indicator {
        MultiplexIndicator::MultiplexedSignal(v) | MultiplexIndicator::MultiplexorAndMultiplexedSignal(v) => {
            v
        }
        MultiplexIndicator::Multiplexor | MultiplexIndicator::Plain => return None,
    };
    let switch = message.signals.iter().find(|other| {
        other.name != s.name
            && matches!(
                other.multiplexer_indicator,
                MultiplexIndicator::Multiplexor | MultiplexIndicator::MultiplexorAndMultiplexedSignal(_)
            )
    })?;
    Some(Multiplexed { switch: switch.name.clone(), ranges: vec![(value, value)] })
}

/// `VAL_` entries naming a message or signal the file does not define.
fn warn_unused_values(
    dbc: &Dbc,
    messages: &[DbcMessage],
    scan: &quirks::Scan,
    warnings: &mut Vec<DbcWarning>,
) {
    for description in &dbc.value_descriptions {
        let ValueDescription::Signal { message_id, name, .. } = description else { continue };
        let (id, extended) = split_id(*message_id);
        let message = messages.iter().find(|m| m.id == id && m.extended == extended);
        if message.is_some_and(|m| m.signals.iter().any(|s| &s.name == name)) {
            continue;
        }
        let line = scan.value_line(message_id.raw(), name);
        let whose = message.map_or(format!("no message has id {}", message_id.raw()), |m| {
            format!("message {} has no signal {name}", m.name)
        });
        warnings.push(DbcWarning { line, message: format!("VAL_ for {name} is unused: {whose}; skipped") });
    }
}

/// A line as an error quotes it: at most 120 characters, then `…`.
fn shortened(line: &str) -> String {
    const SHOWN: usize = 120;
    match line.char_indices().nth(SHOWN) {
        Some((end, _)) => format!("{}…", &line[..end]),
        None => line.to_owned(),
    }
}

fn syntax_error(file: &str, text: &str, error: &can_dbc::DbcError) -> DbcError {
    let (line, column, message) = match error {
        can_dbc::DbcError::Pest(pest) => {
            let (line, column) = match pest.line_col {
                pest::error::LineColLocation::Pos(at) | pest::error::LineColLocation::Span(at, _) => at,
            };
            let found = text.lines().nth(line.saturating_sub(1)).unwrap_or_default().trim();
            (line, column, format!("cannot read `{}`", shortened(found)))
        }
        other => (1, 1, other.to_string()),
    };
    DbcError {
        file: file.to_owned(),
        line,
        column,
        message,
        hint: "DBC statements are VERSION, NS_, BS_, BU_, BO_ with SG_ lines, CM_, BA_DEF_, BA_DEF_DEF_, BA_, VAL_, SIG_VALTYPE_, SG_MUL_VAL_".into(),
    }
}
