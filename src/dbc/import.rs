//! A DBC's messages as profile TOML (`map import-dbc`): one `[[bus]]`, a `[[message]]` per
//! message with its signals, multiplexing and value tables, ready for roles to be added.
//! Messages the bridge's node sends become `to_rig` with their cycle time as the period; the
//! others are `from_rig`, with three cycle times as their staleness timeout when known.

use std::fmt::Write;

use super::{DbcFile, DbcMessage, DbcSignal, SignalKind, Timing};

/// What to import and how.
#[derive(Debug, Clone, Default)]
pub struct ImportOptions<'a> {
    /// The logical bus the messages travel on.
    pub bus: &'a str,
    /// Only these messages (all when empty).
    pub messages: &'a [String],
    /// The DBC node that is the bridge: its messages are `to_rig`.
    pub bridge_node: Option<&'a str>,
    /// Where the DBC came from, for the header comment.
    pub source: &'a str,
}

/// Text as a TOML comment may hold it: control characters (a DBC's bytes, quoted in a
/// warning) written as `\u{..}` escapes.
fn comment_safe(text: &str) -> String {
    text.chars()
        .map(|c| if c.is_control() { c.escape_unicode().to_string() } else { c.to_string() })
        .collect()
}

fn quoted(text: &str) -> String {
    toml::Value::String(text.to_owned()).to_string()
}

/// The profile TOML, or the names asked for that the DBC does not have.
pub fn to_profile(dbc: &DbcFile, options: &ImportOptions) -> Result<String, Vec<String>> {
    let missing: Vec<String> =
        options.messages.iter().filter(|n| !dbc.messages.iter().any(|m| &m.name == *n)).cloned().collect();
    if !missing.is_empty() {
        return Err(missing);
    }
    let chosen: Vec<&DbcMessage> = dbc
        .messages
        .iter()
        .filter(|m| options.messages.is_empty() || options.messages.contains(&m.name))
        .collect();
    let mut out = format!(
        "# Imported from {} by hilbridge map import-dbc; add [[analog]], [[discrete]], [[output]] entries for the roles.\n",
        options.source
    );
    for warning in &dbc.warnings {
        let text = format!("{}:{}: {}", options.source, warning.line, warning.message);
        let _ = writeln!(out, "# warning: {}", comment_safe(&text));
    }
    let _ = writeln!(out, "[profile]\nname = {}\n", quoted(options.bus));
    let fd = chosen.iter().any(|m| m.dlc > 8);
    let _ = writeln!(out, "[[bus]]\nname = {}{}", quoted(options.bus), if fd { "\nfd = true" } else { "" });
    for message in chosen {
        write_message(&mut out, message, options);
    }
    Ok(out)
}

fn write_message(out: &mut String, message: &DbcMessage, options: &ImportOptions) {
    let _ = write!(
        out,
        "\n[[message]]\nname = {}\nbus = {}\nid = 0x{:X}\n{}dlc = {}\n",
        quoted(&message.name),
        quoted(options.bus),
        message.id,
        if message.extended { "extended = true\n" } else { "" },
        message.dlc
    );
    match message.timing(options.bridge_node) {
        Timing::ToRig { .. } if message.decode_only => {
            out.push_str(
                "# the bridge's node sends it in the DBC, but a decode-only message is never sent\n",
            );
            out.push_str("direction = \"from_rig\"\n");
        }
        Timing::ToRig { period_ms } => {
            let _ = writeln!(out, "direction = \"to_rig\"\nperiod_ms = {period_ms}");
        }
        Timing::FromRig { timeout_ms } => {
            out.push_str("direction = \"from_rig\"\n");
            if let Some(timeout) = timeout_ms {
                let _ = writeln!(out, "timeout_ms = {timeout}");
            }
        }
    }
    if !message.comment.is_empty() {
        let _ = writeln!(out, "description = {}", quoted(&message.comment));
    }
    if message.decode_only {
        out.push_str("overlapping_signals = \"decode_only\"\n");
    }
    for signal in &message.signals {
        write_signal(out, signal);
    }
}

fn write_signal(out: &mut String, signal: &DbcSignal) {
    let _ = write!(
        out,
        "\n  [[message.signal]]\n  name = {}\n  start_bit = {}\n  length = {}\n",
        quoted(&signal.name),
        signal.start_bit,
        signal.length
    );
    if signal.motorola {
        out.push_str("  byte_order = \"motorola\"\n");
    }
    match signal.kind {
        SignalKind::Unsigned => {}
        SignalKind::Signed => out.push_str("  value_type = \"signed\"\n"),
        SignalKind::Float => out.push_str("  value_type = \"float\"\n"),
    }
    if signal.factor != 1.0 {
        let _ = writeln!(out, "  factor = {:?}", signal.factor);
    }
    if signal.offset != 0.0 {
        let _ = writeln!(out, "  offset = {:?}", signal.offset);
    }
    if let Some((minimum, maximum)) = signal.physical_range() {
        let _ = writeln!(out, "  minimum = {minimum:?}\n  maximum = {maximum:?}");
    }
    if !signal.unit.is_empty() {
        let _ = writeln!(out, "  unit = {}", quoted(&signal.unit));
    }
    if !signal.comment.is_empty() {
        let _ = writeln!(out, "  description = {}", quoted(&signal.comment));
    }
    if signal.is_multiplexer {
        out.push_str("  multiplexer = true\n");
    }
    if let Some(m) = &signal.multiplexed {
        let ranges: Vec<String> = m.ranges.iter().map(|(lo, hi)| format!("[{lo}, {hi}]")).collect();
        let _ = writeln!(
            out,
            "  multiplexed_by = {}\n  multiplexer_values = [{}]",
            quoted(&m.switch),
            ranges.join(", ")
        );
    }
    if !signal.values.is_empty() {
        let entries: Vec<String> =
            signal.values.iter().map(|(k, v)| format!("\"{k}\" = {}", quoted(v))).collect();
        let _ = writeln!(out, "  values = {{ {} }}", entries.join(", "));
    }
}
