//! Typed errors of profile loading, each naming the file, line, column, key path and value.
//!
//! Messages are lowercase and end with a hint listing the known alternatives where there are
//! any, in the style of cargo-nextest: `file:line:col: key = value: what is wrong (hint: ...)`.

use std::fmt;
use std::ops::Range;

/// One problem in a profile, located.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ProfileError {
    /// The file as given.
    pub file: String,
    /// 1-based line of the bad value.
    pub line: usize,
    /// 1-based column of the bad value.
    pub column: usize,
    /// Where in the profile, e.g. `message[daq_analog_a].signal[rudder].start_bit`.
    pub key_path: String,
    /// The bad value as written.
    pub value: String,
    /// What is wrong, lowercase.
    pub message: String,
    /// What would be right, when something can be suggested.
    pub hint: Option<String>,
}

impl fmt::Display for ProfileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: {}", self.file, self.line, self.column, self.key_path)?;
        if !self.value.is_empty() {
            write!(f, " = {}", self.value)?;
        }
        write!(f, ": {}", self.message)?;
        if let Some(hint) = &self.hint {
            write!(f, " (hint: {hint})")?;
        }
        Ok(())
    }
}

/// Every problem found in one file, in file order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ProfileErrors(pub Vec<ProfileError>);

impl fmt::Display for ProfileErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, error) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{error}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ProfileErrors {}

/// Why a profile could not be loaded.
#[derive(Debug)]
pub enum LoadError {
    /// The file could not be read.
    Io {
        /// The file as given.
        file: String,
        /// The operating system's reason.
        error: std::io::Error,
    },
    /// The file was read but is not a valid profile.
    Invalid(ProfileErrors),
    /// A valid vehicle profile whose model cannot be built (a singular mass matrix, thrusters
    /// that cannot control every degree of freedom).
    Model {
        /// The file as given.
        file: String,
        /// Why.
        why: String,
    },
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LoadError::Io { file, error } => {
                write!(f, "cannot read profile {file}: {}", lowercase_first(&error.to_string()))
            }
            LoadError::Invalid(errors) => write!(f, "{errors}"),
            LoadError::Model { file, why } => write!(f, "{file}: {why}"),
        }
    }
}

impl std::error::Error for LoadError {}

pub use crate::text::lowercase_first;

/// A profile's text with its name, able to turn byte offsets into lines and columns.
#[derive(Debug)]
pub struct Source<'a> {
    /// The file as given.
    pub file: &'a str,
    /// Its contents.
    pub text: &'a str,
}

impl Source<'_> {
    /// 1-based line and column of a byte offset.
    pub fn line_column(&self, offset: usize) -> (usize, usize) {
        let before = &self.text[..offset.min(self.text.len())];
        let line = before.matches('\n').count() + 1;
        let column = before.rfind('\n').map_or(before.len(), |nl| before.len() - nl - 1) + 1;
        (line, column)
    }

    /// The text of a span, trimmed, for the `= value` part of a message.
    pub fn snippet(&self, span: &Range<usize>) -> String {
        let text = self.text.get(span.clone()).unwrap_or("").trim();
        match text.lines().next() {
            Some(first) if first.len() < text.len() => format!("{first} ..."),
            _ => text.to_owned(),
        }
    }

    /// The `[header]` or `[[header]]` that encloses a byte offset, for a syntax error's key path.
    pub fn enclosing_header(&self, offset: usize) -> Option<&str> {
        self.text[..offset.min(self.text.len())]
            .lines()
            .rev()
            .map(str::trim)
            .find(|line| line.starts_with('['))
            .map(|line| line.trim_matches(|c| c == '[' || c == ']'))
    }

    /// The key of the `key = value` line a byte offset of its value falls on.
    pub fn key_at(&self, offset: usize) -> Option<&str> {
        let start = self.text[..offset.min(self.text.len())].rfind('\n').map_or(0, |nl| nl + 1);
        let before = &self.text[start..offset.min(self.text.len())];
        let (key, _) = before.split_once('=')?;
        let key = key.trim().trim_matches('"');
        (!key.is_empty() && !key.starts_with('[')).then_some(key)
    }

    /// A stage-one (TOML syntax, type or unknown key) error, located at its span, keyed by the
    /// enclosing table header and the key whose value it is, with serde's "expected ..." list as
    /// the hint.
    pub fn syntax_error(&self, error: &toml::de::Error) -> ProfileError {
        let span = error.span().unwrap_or(0..0);
        let key_path = match (self.enclosing_header(span.start), self.key_at(span.start)) {
            (Some(header), Some(key)) => format!("{header}.{key}"),
            (None, Some(key)) => key.to_owned(),
            (Some(header), None) => format!("[{header}]"),
            (None, None) => "(top level)".to_owned(),
        };
        let first_line = error.message().lines().next().unwrap_or("").trim_end_matches('.');
        let (message, hint) = match first_line.split_once(", expected ") {
            Some((what, expected)) => (what.to_owned(), Some(format!("expected {expected}"))),
            None => (first_line.to_owned(), None),
        };
        let value = if message.starts_with("unknown field") { String::new() } else { self.snippet(&span) };
        let (line, column) = self.line_column(span.start);
        ProfileError {
            file: self.file.to_owned(),
            line,
            column,
            key_path,
            value,
            message: lowercase_first(&message),
            hint,
        }
    }

    /// A located error.
    pub fn error(
        &self,
        span: &Range<usize>,
        key_path: String,
        message: String,
        hint: Option<String>,
    ) -> ProfileError {
        let (line, column) = self.line_column(span.start);
        ProfileError {
            file: self.file.to_owned(),
            line,
            column,
            key_path,
            value: Some(self.snippet(span)).filter(|v| !is_table_header(v)).unwrap_or_default(),
            message,
            hint,
        }
    }
}

/// True for `[name]` or `[[name.sub]]`: an error located at a whole table, which has no value
/// of its own to quote (unlike an array value such as `["a"]` or `[[0, 1], [2, 3]]`).
fn is_table_header(text: &str) -> bool {
    let name = text.trim_start_matches('[').trim_end_matches(']');
    text.starts_with('[')
        && !name.is_empty()
        && name.chars().any(|c| c.is_ascii_alphabetic())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.' || c == '-')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locates_offsets() {
        let source = Source { file: "x.toml", text: "a = 1\n[[message]]\nid = 3\n" };
        assert_eq!(source.line_column(0), (1, 1));
        assert_eq!(source.line_column(23), (3, 6));
        assert_eq!(source.enclosing_header(23), Some("message"));
        assert_eq!(source.snippet(&(23..24)), "3");
    }

    #[test]
    fn tells_table_headers_from_array_values() {
        assert!(is_table_header("[[message]]") && is_table_header("[message.signal]"));
        assert!(
            !is_table_header("[\"depth_ft\"]")
                && !is_table_header("[[0, 1], [2, 3]]")
                && !is_table_header("[1]")
        );
    }
}
