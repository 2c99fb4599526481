//! A line scan of the DBC text for what the parser accepts but would read wrongly or silently:
//! standard ids above 0x7FF written without bit 31 (the parser would truncate them to 16 bits,
//! so they are rewritten with bit 31 wherever a message id appears: `BO_`, `VAL_`, `CM_`,
//! `BA_`, `SIG_VALTYPE_`, `SG_MUL_VAL_`, `BO_TX_BU_`), names that start with a digit, and where
//! each `BO_`, `SG_` and `VAL_` line is (so what is repaired later can be reported by line). A
//! message whose id is no CAN id (bits above the 29 of an extended id, Vector's
//! `VECTOR__INDEPENDENT_SIG_MSG` among them) is blanked out with every line naming its id: the
//! parser would cut such an id to 16 bits, and a bridge must never act on a changed id.

use super::DbcWarning;

/// What the scan found.
#[derive(Debug, Clone, Default)]
pub struct Scan {
    /// Warnings so far.
    pub warnings: Vec<DbcWarning>,
    /// The text with every message id carrying bit 31 where it must.
    pub text: String,
    values: Vec<(u32, String, usize)>,
    messages: Vec<(u32, usize)>,
    signals: Vec<(u32, String, usize)>,
}

impl Scan {
    /// The line of the `VAL_` entry for (raw id, signal), or 0 when not found.
    pub fn value_line(&self, raw_id: u32, signal: &str) -> usize {
        self.values.iter().find(|(id, name, _)| *id == raw_id && name == signal).map_or(0, |v| v.2)
    }

    /// The line of the `BO_` of raw id `raw_id`, or 0 when not found.
    pub fn message_line_of(&self, raw_id: u32) -> usize {
        self.messages.iter().find(|(id, _)| *id == raw_id).map_or(0, |m| m.1)
    }

    /// The line of the `SG_` of (raw id, signal), or 0 when not found.
    pub fn signal_line(&self, raw_id: u32, signal: &str) -> usize {
        self.signals.iter().find(|(id, name, _)| *id == raw_id && name == signal).map_or(0, |v| v.2)
    }
}

/// A line's words, a keyword written against its id (`BO_11792`, which the parser accepts) split
/// in two.
fn statement_words(line: &str) -> Vec<&str> {
    let mut words: Vec<&str> = line.split_whitespace().collect();
    if let Some(first) = words.first().copied() {
        let keyword = ["BO_TX_BU_", "BO_", "VAL_", "SIG_VALTYPE_", "SG_MUL_VAL_"].into_iter().find(|k| {
            first.strip_prefix(k).is_some_and(|rest| rest.starts_with(|c: char| c.is_ascii_digit()))
        });
        if let Some(keyword) = keyword {
            words.splice(0..1, [&first[..keyword.len()], &first[keyword.len()..]]);
        }
    }
    words
}

/// The number a message id word starts with (the parser reads `46602name:` as id 46602 and
/// name `name`, so the scan reads it the same way).
fn id_value(word: &str) -> Option<u64> {
    let digits = word.len() - word.trim_start_matches(|c: char| c.is_ascii_digit()).len();
    word[..digits].parse().ok()
}

/// The raw id of a `BO_` that is no CAN id: bits set above the 29 of an extended id.
fn not_a_can_id(id: &str) -> Option<u64> {
    let value = id_value(id)?;
    let without_flag = value & !u64::from(EXTENDED_FLAG);
    (without_flag > 0x1FFF_FFFF).then_some(value)
}

const EXTENDED_FLAG: u32 = 1 << 31;

/// The position of the message id among a line's words, by its keyword(s).
fn id_position(words: &[&str]) -> Option<usize> {
    match words {
        ["BO_" | "VAL_" | "SIG_VALTYPE_" | "SG_MUL_VAL_" | "BO_TX_BU_", ..] => Some(1),
        ["CM_", "BO_" | "SG_", ..] => Some(2),
        ["BA_", _, "BO_" | "SG_", ..] => Some(3),
        _ => None,
    }
}

/// A standard id written above 0x7FF: the 29-bit id with bit 31 it must mean.
fn corrected(id: &str) -> Option<u64> {
    let value = id_value(id)?;
    (value & u64::from(EXTENDED_FLAG) == 0 && value > 0x7FF && value <= 0x1FFF_FFFF)
        .then_some(value | u64::from(EXTENDED_FLAG))
}

/// The ids of the `BO_`s that are no CAN id, with their lines and names.
fn impossible_ids(text: &str) -> Vec<(String, usize, String)> {
    text.lines()
        .enumerate()
        .filter_map(|(index, line)| match statement_words(line).as_slice() {
            ["BO_", id, name, ..] if not_a_can_id(id).is_some() => {
                Some(((*id).to_owned(), index + 1, name.trim_end_matches(':').to_owned()))
            }
            _ => None,
        })
        .collect()
}

/// Scans the text line by line.
pub fn scan(text: &str) -> Scan {
    let mut scan = Scan { text: String::with_capacity(text.len()), ..Scan::default() };
    let impossible = impossible_ids(text);
    let mut message: Option<u32> = None;
    let mut blanking = Blanking::None;
    let mut statement = Statement::default();
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let words = statement_words(line);
        if blanking.goes_on(&words) || names_impossible(&words, &impossible) {
            blanking = blanking.next(&words, line);
            scan.text.push('\n');
            continue;
        }
        blanking = Blanking::None;
        let fixed = id_position(&words).and_then(|at| Some((at, corrected(words.get(at)?)?)));
        match words.as_slice() {
            ["BO_", id, name, ..] => {
                message = fixed.map_or_else(
                    || id_value(id).and_then(|v| u32::try_from(v).ok()),
                    |(_, v)| u32::try_from(v).ok(),
                );
                if let Some(id) = message {
                    scan.messages.push((id, number));
                }
                scan.message_line(number, id, name)
            }
            ["SG_", name, ..] => {
                if let Some(id) = message {
                    scan.signals.push((id, (*name).to_owned(), number));
                }
                scan.name_starting_with_a_digit(number, "signal", name)
            }
            ["VAL_", id, name, ..] => {
                let id = fixed.map_or_else(
                    || id_value(id).and_then(|v| u32::try_from(v).ok()),
                    |(_, v)| u32::try_from(v).ok(),
                );
                if let Some(id) = id {
                    scan.values.push((id, (*name).to_owned(), number));
                }
            }
            _ => {}
        }
        match fixed {
            Some((at, value)) => {
                let mut rewritten = words.clone();
                let word = words[at];
                let rest = word.trim_start_matches(|c: char| c.is_ascii_digit());
                let replacement = format!("{value}{rest}");
                rewritten[at] = &replacement;
                let indent = &line[..line.len() - line.trim_start().len()];
                scan.text.push_str(indent);
                scan.text.push_str(&rewritten.join(" "));
            }
            None => scan.text.push_str(line),
        }
        if statement.ends_without_semicolon(&words, line) {
            scan.text.push(';');
            let keyword = if statement.keyword.is_empty() { words[0] } else { statement.keyword };
            scan.warnings.push(DbcWarning {
                line: number,
                message: format!("{keyword} statement without its ';'; read as ended here"),
            });
        }
        statement.carry_on(&words, line);
        scan.text.push('\n');
    }
    for (id, line, name) in impossible {
        scan.warnings.push(DbcWarning { line, message: impossible_message(&id, &name) });
    }
    scan
}

/// A `CM_` or `VAL_` statement being read: its keyword and whether a quoted string is open.
#[derive(Clone, Copy, Debug, Default)]
struct Statement {
    keyword: &'static str,
    open_quote: bool,
}

/// The line starts a `CM_` or `VAL_` statement (not the bare keyword of the `NS_` list).
fn starts_statement(words: &[&str]) -> bool {
    matches!(words, ["CM_" | "VAL_", _, ..])
}

/// How many `"` of a line are not escaped.
fn quotes(line: &str) -> usize {
    let bytes = line.as_bytes();
    (0..bytes.len()).filter(|&i| bytes[i] == b'"' && (i == 0 || bytes[i - 1] != b'\\')).count()
}

impl Statement {
    /// This line ends a `CM_` or `VAL_` statement (its strings closed) without the `;` DBC
    /// requires: editors write such files, and the parser would stop at the next line.
    fn ends_without_semicolon(&self, words: &[&str], line: &str) -> bool {
        let starts = starts_statement(words);
        if !starts && self.keyword.is_empty() {
            return false;
        }
        let open = self.open_quote ^ (quotes(line) % 2 == 1);
        !open && !line.trim_end().ends_with(';') && !line.trim().is_empty()
    }

    /// Follows the statement over this line.
    fn carry_on(&mut self, words: &[&str], line: &str) {
        let keyword = match words.first() {
            _ if !self.keyword.is_empty() => self.keyword,
            Some(&"CM_") if starts_statement(words) => "CM_",
            Some(&"VAL_") if starts_statement(words) => "VAL_",
            _ => return,
        };
        let open = self.open_quote ^ (quotes(line) % 2 == 1);
        *self = if open { Statement { keyword, open_quote: true } } else { Statement::default() };
    }
}

/// Why a message with no CAN id is skipped.
fn impossible_message(id: &str, name: &str) -> String {
    let value = id_value(id).unwrap_or_default();
    if name == "VECTOR__INDEPENDENT_SIG_MSG" {
        format!(
            "message {name} (id 0x{value:X}) is Vector's holder for signals placed in no frame, not a frame; skipped"
        )
    } else {
        format!(
            "message {name}: id {value} (0x{value:X}) has bits above the 29 of an extended CAN id; no frame carries it, so the message is skipped (never imported with a changed id)"
        )
    }
}

/// True for a line that names one of the impossible ids where a message id goes.
fn names_impossible(words: &[&str], impossible: &[(String, usize, String)]) -> bool {
    id_position(words)
        .and_then(|at| words.get(at))
        .is_some_and(|id| impossible.iter().any(|(bad, _, _)| id_value(bad) == id_value(id)))
}

/// What is being blanked out after a line naming an impossible id: its `SG_` lines, or the rest
/// of a statement running over several lines (a comment), up to its `;`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Blanking {
    None,
    Signals,
    Statement,
}

impl Blanking {
    /// This line is still part of what is blanked.
    fn goes_on(self, words: &[&str]) -> bool {
        match self {
            Blanking::None => false,
            Blanking::Signals => words.first() == Some(&"SG_"),
            Blanking::Statement => true,
        }
    }

    /// What is blanked after this (blanked) line.
    fn next(self, words: &[&str], line: &str) -> Blanking {
        let ends = line.trim_end().ends_with(';');
        match (self, words.first()) {
            (Blanking::Statement, _)
            | (_, Some(&"VAL_" | &"CM_" | &"BA_" | &"SIG_VALTYPE_" | &"SG_MUL_VAL_"))
                if !ends =>
            {
                Blanking::Statement
            }
            (_, Some(&"BO_" | &"SG_")) => Blanking::Signals,
            _ => Blanking::None,
        }
    }
}

impl Scan {
    fn message_line(&mut self, line: usize, id: &str, name: &str) {
        let name = name.trim_end_matches(':');
        self.name_starting_with_a_digit(line, "message", name);
        if corrected(id).is_some() {
            let id = id_value(id).unwrap_or_default();
            self.warnings.push(DbcWarning {
                line,
                message: format!(
                    "message {name}: id {id} (0x{id:X}) is above 0x7FF but bit 31 is not set; read as the 29-bit extended id 0x{id:X}"
                ),
            });
        }
    }

    fn name_starting_with_a_digit(&mut self, line: usize, what: &str, name: &str) {
        if name.starts_with(|c: char| c.is_ascii_digit()) {
            self.warnings.push(DbcWarning {
                line,
                message: format!(
                    "{what} name {name} starts with a digit; kept, but C code generators reject it"
                ),
            });
        }
    }
}
