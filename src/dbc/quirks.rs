//! A line scan of the DBC text for what the parser accepts but would read wrongly or silently:
//! standard ids above 0x7FF written without bit 31 (the parser would truncate them to 16 bits,
//! so they are rewritten with bit 31 wherever a message id appears: `BO_`, `VAL_`, `CM_`,
//! `BA_`, `SIG_VALTYPE_`, `SG_MUL_VAL_`, `BO_TX_BU_`), names that start with a digit, and where
//! each `VAL_` line is (so an unused one can be reported by line).

use super::DbcWarning;

/// What the scan found.
#[derive(Debug, Clone, Default)]
pub struct Scan {
    /// Warnings so far.
    pub warnings: Vec<DbcWarning>,
    /// The text with every message id carrying bit 31 where it must.
    pub text: String,
    values: Vec<(u32, String, usize)>,
}

impl Scan {
    /// The line of the `VAL_` entry for (raw id, signal), or 0 when not found.
    pub fn value_line(&self, raw_id: u32, signal: &str) -> usize {
        self.values.iter().find(|(id, name, _)| *id == raw_id && name == signal).map_or(0, |v| v.2)
    }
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
    let value: u64 = id.parse().ok()?;
    (value & u64::from(EXTENDED_FLAG) == 0 && value > 0x7FF && value <= 0x1FFF_FFFF)
        .then_some(value | u64::from(EXTENDED_FLAG))
}

/// Scans the text line by line.
pub fn scan(text: &str) -> Scan {
    let mut scan = Scan { text: String::with_capacity(text.len()), ..Scan::default() };
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let words: Vec<&str> = line.split_whitespace().collect();
        let fixed = id_position(&words).and_then(|at| Some((at, corrected(words.get(at)?)?)));
        match words.as_slice() {
            ["BO_", id, name, ..] => scan.message_line(number, id, name),
            ["SG_", name, ..] => scan.name_starting_with_a_digit(number, "signal", name),
            ["VAL_", id, name, ..] => {
                let id = fixed.map_or_else(|| id.parse().ok(), |(_, v)| u32::try_from(v).ok());
                if let Some(id) = id {
                    scan.values.push((id, (*name).to_owned(), number));
                }
            }
            _ => {}
        }
        match fixed {
            Some((at, value)) => {
                let mut words = words;
                let replacement = value.to_string();
                words[at] = &replacement;
                let indent = &line[..line.len() - line.trim_start().len()];
                scan.text.push_str(indent);
                scan.text.push_str(&words.join(" "));
            }
            None => scan.text.push_str(line),
        }
        scan.text.push('\n');
    }
    scan
}

impl Scan {
    fn message_line(&mut self, line: usize, id: &str, name: &str) {
        let name = name.trim_end_matches(':');
        self.name_starting_with_a_digit(line, "message", name);
        if corrected(id).is_some() {
            let id: u64 = id.parse().unwrap_or_default();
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
