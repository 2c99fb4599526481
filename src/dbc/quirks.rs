//! A line scan of the DBC text for what the parser accepts but would read wrongly or silently:
//! standard ids above 0x7FF written without bit 31, names that start with a digit, and where
//! each `VAL_` line is (so an unused one can be reported by line).

use std::collections::HashMap;

use super::DbcWarning;

/// What the scan found.
#[derive(Debug, Clone, Default)]
pub struct Scan {
    /// Warnings so far.
    pub warnings: Vec<DbcWarning>,
    ids: HashMap<String, (u32, bool)>,
    values: Vec<(u32, String, usize)>,
}

impl Scan {
    /// The id a message really has when its `BO_` line needed correcting.
    pub fn true_id(&self, message: &str) -> Option<(u32, bool)> {
        self.ids.get(message).copied()
    }

    /// The line of the `VAL_` entry for (raw id, signal), or 0 when not found.
    pub fn value_line(&self, raw_id: u32, signal: &str) -> usize {
        self.values.iter().find(|(id, name, _)| *id == raw_id && name == signal).map_or(0, |v| v.2)
    }
}

const EXTENDED_FLAG: u32 = 1 << 31;

/// Scans the text line by line.
pub fn scan(text: &str) -> Scan {
    let mut scan = Scan::default();
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let mut words = line.split_whitespace();
        match words.next() {
            Some("BO_") => scan.message_line(number, words.next(), words.next()),
            Some("SG_") => scan.name_starting_with_a_digit(number, "signal", words.next()),
            Some("VAL_") => {
                if let (Some(Ok(id)), Some(name)) = (words.next().map(str::parse::<u32>), words.next()) {
                    scan.values.push((id, name.to_owned(), number));
                }
            }
            _ => {}
        }
    }
    scan
}

impl Scan {
    fn message_line(&mut self, line: usize, id: Option<&str>, name: Option<&str>) {
        let (Some(Ok(id)), Some(name)) = (id.map(str::parse::<u64>), name) else { return };
        let name = name.trim_end_matches(':');
        self.name_starting_with_a_digit(line, "message", Some(name));
        if id & u64::from(EXTENDED_FLAG) == 0 && id > 0x7FF && id <= 0x1FFF_FFFF {
            self.ids.insert(name.to_owned(), (id as u32, true));
            self.warnings.push(DbcWarning {
                line,
                message: format!(
                    "message {name}: id {id} (0x{id:X}) is above 0x7FF but bit 31 is not set; read as the 29-bit extended id 0x{id:X}"
                ),
            });
        }
    }

    fn name_starting_with_a_digit(&mut self, line: usize, what: &str, name: Option<&str>) {
        if let Some(name) = name
            && name.starts_with(|c: char| c.is_ascii_digit())
        {
            self.warnings.push(DbcWarning {
                line,
                message: format!(
                    "{what} name {name} starts with a digit; kept, but C code generators reject it"
                ),
            });
        }
    }
}
