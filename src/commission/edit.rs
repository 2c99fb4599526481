//! A profile's text changed in place: the calibration of `[[analog]]` entries and the polarity and
//! debounce of `[[discrete]]` entries, each found by its role, with every comment, blank line and
//! key order of the file kept (`toml_edit`, whose document keeps the text's layout); and the
//! change shown as a unified diff (`similar`) before anything is written.
//!
//! A replaced key keeps its place in its table, the comment above it and the comment after its
//! value; keys the calibration does not own (`deadband`, `clamp`, `filter_tau_ms`, ...) are left
//! as they are.

use std::fmt;

use toml_edit::{Array, DocumentMut, Item, Key, Table, Value};

use super::calibration::Calibration;

/// One change to a profile.
#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    /// An analog input's calibration: `raw` and `eng`, or `table`; and `invert`.
    Analog {
        /// The role of the `[[analog]]` entry.
        role: String,
        /// Its new calibration.
        calibration: Calibration,
        /// Wired in reverse.
        invert: bool,
    },
    /// A button's polarity and, when it bounces longer than its debounce, a longer debounce.
    Discrete {
        /// The role of the `[[discrete]]` entry.
        role: String,
        /// Pressed reads 0.
        active_low: bool,
        /// A new `debounce_ms`.
        debounce_ms: Option<u32>,
    },
}

/// Why a profile's text could not be edited.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EditError {
    /// The text is not TOML.
    Parse(String),
    /// No entry of the table has this role.
    NoEntry {
        /// `analog` or `discrete`.
        table: &'static str,
        /// The role.
        role: String,
    },
    /// The table is written as an inline array, which this editor does not rewrite.
    Inline {
        /// `analog` or `discrete`.
        table: &'static str,
    },
}

impl fmt::Display for EditError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EditError::Parse(why) => write!(f, "the profile is not TOML: {why}"),
            EditError::NoEntry { table, role } => {
                write!(
                    f,
                    "no [[{table}]] entry has role = \"{role}\" (hint: map the role first, then calibrate it)"
                )
            }
            EditError::Inline { table } => write!(
                f,
                "the profile writes {table} as an inline array (hint: write each entry as a [[{table}]] table to calibrate it in place)"
            ),
        }
    }
}

impl std::error::Error for EditError {}

/// `text` with every edit applied; everything else of it as it was.
pub fn apply(text: &str, edits: &[Edit]) -> Result<String, EditError> {
    let mut document: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| EditError::Parse(e.message().trim_end().to_owned()))?;
    for edit in edits {
        match edit {
            Edit::Analog { role, calibration, invert } => {
                edit_analog(entry(&mut document, "analog", role)?, calibration, *invert)
            }
            Edit::Discrete { role, active_low, debounce_ms } => {
                edit_discrete(entry(&mut document, "discrete", role)?, *active_low, *debounce_ms)
            }
        }
    }
    Ok(document.to_string())
}

/// The `[[table]]` entry whose `role` is `role`.
fn entry<'a>(
    document: &'a mut DocumentMut,
    table: &'static str,
    role: &str,
) -> Result<&'a mut Table, EditError> {
    let missing = || EditError::NoEntry { table, role: role.to_owned() };
    let item = document.get_mut(table).ok_or_else(missing)?;
    if item.is_array() {
        return Err(EditError::Inline { table });
    }
    let entries = item.as_array_of_tables_mut().ok_or_else(missing)?;
    entries.iter_mut().find(|t| t.get("role").and_then(Item::as_str) == Some(role)).ok_or_else(missing)
}

/// Where each key of a table sits, so keys put in can be sorted into the places they take.
struct Places {
    order: Vec<String>,
    new: Vec<(String, usize, usize)>,
}

impl Places {
    fn of(table: &Table) -> Places {
        Places { order: table.iter().map(|(k, _)| k.to_owned()).collect(), new: Vec::new() }
    }

    fn index(&self, key: &str) -> Option<usize> {
        self.order.iter().position(|k| k == key)
    }

    /// `key` goes at `anchor` (a place of the table as it was: before the key that stood there),
    /// after the keys put there before it.
    fn put(&mut self, key: &str, anchor: usize) {
        let after = self.new.iter().filter(|(_, a, _)| *a == anchor).count();
        self.new.push((key.to_owned(), anchor, after));
    }

    /// New keys sort before the key that stood at their anchor, in the order they were put.
    fn rank(&self, key: &str) -> (usize, bool, usize) {
        match self.new.iter().find(|(k, _, _)| k == key) {
            Some(&(_, anchor, after)) => (anchor, false, after),
            None => (self.index(key).unwrap_or(usize::MAX), true, 0),
        }
    }

    fn sort(&self, table: &mut Table) {
        table.sort_values_by(|a, _, b, _| self.rank(a.get()).cmp(&self.rank(b.get())));
    }
}

/// A replaced key's comments, carried to the key that replaces it.
#[derive(Clone, Default)]
struct Comments {
    above: Option<String>,
    after: Option<String>,
}

impl Comments {
    fn of(table: &Table, key: &str) -> Comments {
        let above =
            table.key(key).and_then(|k| k.leaf_decor().prefix()).and_then(|r| r.as_str()).map(str::to_owned);
        let after = table.get(key).and_then(Item::as_value).and_then(|v| v.decor().suffix());
        Comments { above, after: after.and_then(|r| r.as_str()).map(str::to_owned) }
    }

    fn put(self, table: &mut Table, key: &str, mut value: Value) {
        value.decor_mut().set_prefix(" ");
        if let Some(after) = self.after {
            value.decor_mut().set_suffix(after);
        }
        let mut formatted = Key::new(key);
        if let Some(above) = self.above {
            formatted.leaf_decor_mut().set_prefix(above);
        }
        table.insert_formatted(&formatted, Item::Value(value));
    }
}

fn edit_analog(table: &mut Table, calibration: &Calibration, invert: bool) {
    let mut places = Places::of(table);
    let owned = ["raw", "eng", "table"];
    let anchor = owned
        .iter()
        .filter_map(|k| places.index(k))
        .min()
        .or_else(|| places.index("signal").map(|i| i + 1))
        .unwrap_or(places.order.len());
    let first = owned.iter().find(|k| table.contains_key(k)).copied();
    let comments = |table: &Table, key: &str| {
        if table.contains_key(key) {
            Comments::of(table, key)
        } else {
            first.map_or_else(Comments::default, |k| Comments::of(table, k))
        }
    };
    let (raw_comments, eng_comments) = match calibration {
        Calibration::Linear { .. } => (comments(table, "raw"), Comments::of(table, "eng")),
        Calibration::Table(_) => (comments(table, "table"), Comments::default()),
    };
    for key in owned {
        table.remove(key);
    }
    match calibration {
        Calibration::Linear { raw, eng } => {
            places.put("raw", anchor);
            raw_comments.put(table, "raw", numbers(raw, false));
            places.put("eng", anchor);
            eng_comments.put(table, "eng", numbers(eng, true));
        }
        Calibration::Table(points) => {
            let mut rows = Array::new();
            for point in points {
                let mut row = Array::new();
                row.push(number(point[0], false));
                row.push(number(point[1], true));
                row.fmt();
                rows.push(row);
            }
            rows.fmt();
            places.put("table", anchor);
            raw_comments.put(table, "table", Value::Array(rows));
        }
    }
    set_flag(table, &mut places, "invert", invert, anchor);
    places.sort(table);
}

fn edit_discrete(table: &mut Table, active_low: bool, debounce_ms: Option<u32>) {
    let mut places = Places::of(table);
    let anchor = places.index("kind").map_or(places.order.len(), |i| i + 1);
    set_flag(table, &mut places, "active_low", active_low, anchor);
    if let Some(ms) = debounce_ms {
        set_value(table, &mut places, "debounce_ms", Value::from(i64::from(ms)), anchor);
    }
    places.sort(table);
}

/// A boolean key set to `on`: its value replaced where it stands, or put in when on.
fn set_flag(table: &mut Table, places: &mut Places, key: &str, on: bool, anchor: usize) {
    if table.contains_key(key) || on {
        set_value(table, places, key, Value::from(on), anchor);
    }
}

/// `key` set to `value`, in place (its comments kept) or put in at `anchor`.
fn set_value(table: &mut Table, places: &mut Places, key: &str, value: Value, anchor: usize) {
    if table.contains_key(key) {
        let comments = Comments::of(table, key);
        table.remove(key);
        comments.put(table, key, value);
    } else {
        places.put(key, anchor);
        Comments::default().put(table, key, value);
    }
}

/// A TOML array of numbers: whole signal values as integers, engineering values (`floats`) as
/// floats, so `[205, 3890]` and `[-90.0, 90.0]` read as the profiles are written.
fn numbers(values: &[f64], floats: bool) -> Value {
    let mut array = Array::new();
    for &v in values {
        array.push(number(v, floats));
    }
    array.fmt();
    Value::Array(array)
}

fn number(value: f64, float: bool) -> Value {
    let whole = value == value.trunc() && value.abs() < 9.0e15;
    if whole && !float { Value::from(value as i64) } else { Value::from(value) }
}

/// A unified diff of `old` and `new` (three lines of context), headed by their names; empty when
/// they are the same.
pub fn diff(old: &str, new: &str, old_name: &str, new_name: &str) -> String {
    if old == new {
        return String::new();
    }
    similar::TextDiff::from_lines(old, new)
        .unified_diff()
        .context_radius(3)
        .header(old_name, new_name)
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    const PROFILE: &str = r#"# the cab
[[analog]]
role = "throttle.main"
signal = "daq_analog_a.throttle_main"
raw = [0, 4095]   # full range of the ADC
eng = [-1.0, 1.0]
deadband = 0.05
critical = true

# The rudder potentiometer does not reach the rails.
[[analog]]
role = "helm.rudder"
signal = "daq_analog_a.rudder"
# measured with a protractor
table = [[205, -90.0], [2048, 0.0], [3890, 90.0]]
invert = true # wired in reverse
deadband = 1.0

[[discrete]]
role = "ballast.main_flood"
signal = "daq_buttons.main_ballast_flood"
kind = "level"
debounce_ms = 20
"#;

    #[test]
    fn a_linear_calibration_becomes_a_table_in_its_place_with_its_comment() {
        let calibration = Calibration::Table(vec![[152.0, -1.0], [2101.0, 0.0], [3988.0, 1.0]]);
        let edit = Edit::Analog { role: "throttle.main".into(), calibration, invert: false };
        let out = apply(PROFILE, &[edit]).unwrap();
        let expected = PROFILE.replace(
            "raw = [0, 4095]   # full range of the ADC\neng = [-1.0, 1.0]\n",
            "table = [[152, -1.0], [2101, 0.0], [3988, 1.0]]   # full range of the ADC\n",
        );
        assert_eq!(out, expected);
    }

    #[test]
    fn a_table_replaced_keeps_the_comment_above_and_invert_is_cleared_where_it_stands() {
        let calibration = Calibration::Table(vec![[150.0, -90.0], [2050.0, 0.0], [3900.0, 90.0]]);
        let edit = Edit::Analog { role: "helm.rudder".into(), calibration, invert: false };
        let out = apply(PROFILE, &[edit]).unwrap();
        let expected = PROFILE
            .replace(
                "table = [[205, -90.0], [2048, 0.0], [3890, 90.0]]",
                "table = [[150, -90.0], [2050, 0.0], [3900, 90.0]]",
            )
            .replace("invert = true # wired in reverse", "invert = false # wired in reverse");
        assert_eq!(out, expected);
    }

    #[test]
    fn a_linear_calibration_and_a_new_invert_go_where_the_old_keys_were() {
        let calibration = Calibration::Linear { raw: [40.0, 4050.0], eng: [-1.0, 1.0] };
        let edit = Edit::Analog { role: "throttle.main".into(), calibration, invert: true };
        let out = apply(PROFILE, &[edit]).unwrap();
        let expected = PROFILE.replace(
            "raw = [0, 4095]   # full range of the ADC\neng = [-1.0, 1.0]\n",
            "raw = [40, 4050]   # full range of the ADC\neng = [-1.0, 1.0]\ninvert = true\n",
        );
        assert_eq!(out, expected);
    }

    #[test]
    fn a_button_gets_its_polarity_and_a_longer_debounce() {
        let edit =
            Edit::Discrete { role: "ballast.main_flood".into(), active_low: true, debounce_ms: Some(55) };
        let out = apply(PROFILE, &[edit]).unwrap();
        let expected = PROFILE.replace(
            "kind = \"level\"\ndebounce_ms = 20\n",
            "kind = \"level\"\nactive_low = true\ndebounce_ms = 55\n",
        );
        assert_eq!(out, expected);
        let unchanged =
            Edit::Discrete { role: "ballast.main_flood".into(), active_low: false, debounce_ms: None };
        assert_eq!(apply(PROFILE, &[unchanged]).unwrap(), PROFILE);
    }

    #[test]
    fn a_role_without_an_entry_and_text_that_is_not_toml_are_refused() {
        let edit = Edit::Discrete { role: "console.arm".into(), active_low: true, debounce_ms: None };
        assert_eq!(
            apply(PROFILE, std::slice::from_ref(&edit)),
            Err(EditError::NoEntry { table: "discrete", role: "console.arm".into() })
        );
        assert!(matches!(apply("[[analog]\n", std::slice::from_ref(&edit)), Err(EditError::Parse(_))));
        assert_eq!(
            apply("discrete = [{ role = \"console.arm\" }]\n", &[edit]),
            Err(EditError::Inline { table: "discrete" })
        );
    }

    #[test]
    fn the_diff_shows_the_changed_lines_with_their_context() {
        let new = PROFILE.replace("deadband = 0.05", "deadband = 0.08");
        let shown = diff(PROFILE, &new, "a/cab.toml", "b/cab.toml");
        assert!(shown.starts_with("--- a/cab.toml\n+++ b/cab.toml\n@@ -4,7 +4,7 @@\n"), "{shown}");
        assert!(shown.contains("\n-deadband = 0.05\n+deadband = 0.08\n"));
        assert_eq!(diff(PROFILE, PROFILE, "a", "b"), "");
    }
}
