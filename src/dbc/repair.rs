//! What a DBC from the wild says that no channel map may: each repaired as cantools (with
//! `strict=False`) reads it, and said by line. A signal that does not fit its message (past the
//! dlc, no bits, a float that is not 32 or 64 bits) is dropped; a value-table key the signal
//! cannot hold is dropped; `[min|max]` with max below min is read as unset; a message whose
//! signals share bits (and no multiplexer keeps them apart) is kept as decode-only: every signal
//! decoded from its own bits, the message never encoded or sent.

use super::{DbcMessage, DbcSignal, DbcWarning, SignalKind};
use crate::codec::{ByteOrder, SignalLayout, ValueType};
use crate::frame::FD_LENGTHS;

/// The longest CAN FD payload, bytes.
const CAN_FD_MAX: usize = 64;

/// A signal another signal's `SG_MUL_VAL_` names as its multiplexer, though not marked `M`, is
/// read as a multiplexer (as cantools reads it), with a warning.
fn mark_named_switches(
    message: &mut DbcMessage,
    line_of: &dyn Fn(&str) -> usize,
    warnings: &mut Vec<DbcWarning>,
) {
    let named: Vec<String> =
        message.signals.iter().filter_map(|s| s.multiplexed.as_ref().map(|m| m.switch.clone())).collect();
    let name = message.name.clone();
    for signal in message.signals.iter_mut().filter(|s| !s.is_multiplexer && named.contains(&s.name)) {
        signal.is_multiplexer = true;
        warnings.push(DbcWarning {
            line: line_of(&signal.name),
            message: format!(
                "message {name}: signal {} selects other signals (SG_MUL_VAL_) but is not marked M; read as a multiplexer",
                signal.name
            ),
        });
    }
}

/// Repairs every message of a file, in place, warning by the lines of `lines`.
pub(super) fn repair(
    messages: &mut Vec<DbcMessage>,
    lines: &super::quirks::Scan,
    warnings: &mut Vec<DbcWarning>,
) {
    messages.retain(|message| fits_a_frame(message, lines, warnings));
    drop_second_definitions(messages, lines, warnings);
    for message in messages.iter_mut() {
        let raw_id = message.id | if message.extended { 1 << 31 } else { 0 };
        round_up_to_a_frame_length(message, lines.message_line_of(raw_id), warnings);
        let line_of = |signal: &str| lines.signal_line(raw_id, signal);
        drop_unfitting(message, &line_of, warnings);
        drop_repeated_signal_names(message, &line_of, warnings);
        drop_inverted_multiplexer_ranges(message, &line_of, warnings);
        mark_named_switches(message, &line_of, warnings);
        for signal in &mut message.signals {
            unset_inverted_range(&message.name, signal, line_of(&signal.name), warnings);
            let values_line = lines.value_line(raw_id, &signal.name);
            drop_impossible_keys(&message.name, signal, values_line, warnings);
            drop_repeated_keys(&message.name, signal, values_line, warnings);
        }
        if let Some((a, b, bit)) = first_overlap(message) {
            message.decode_only = true;
            warnings.push(DbcWarning {
                line: lines.message_line_of(raw_id),
                message: format!(
                    "message {}: signals {a} and {b} share bit {bit} and no multiplexer keeps them apart; imported as decode-only (overlapping_signals = \"decode_only\"): each signal decodes its own bits, the message is never encoded or sent",
                    message.name
                ),
            });
        }
    }
}

/// A second message with an id or a name already used is skipped: a bridge acting on one id
/// must know which message it is.
fn drop_second_definitions(
    messages: &mut Vec<DbcMessage>,
    lines: &super::quirks::Scan,
    warnings: &mut Vec<DbcWarning>,
) {
    let mut kept: Vec<DbcMessage> = Vec::with_capacity(messages.len());
    for message in messages.drain(..) {
        let same =
            |k: &&DbcMessage| (k.id, k.extended) == (message.id, message.extended) || k.name == message.name;
        let Some(first) = kept.iter().find(same) else {
            kept.push(message);
            continue;
        };
        let raw_id = message.id | if message.extended { 1 << 31 } else { 0 };
        let what = if first.name == message.name { "name" } else { "id" };
        warnings.push(DbcWarning {
            line: lines.message_line_of(raw_id),
            message: format!(
                "message {} (id 0x{:X}): its {what} is already message {}'s; skipped",
                message.name, message.id, first.name
            ),
        });
    }
    *messages = kept;
}

/// A second signal of one message with a name already used is dropped (a role naming it would
/// bind to one of them silently).
fn drop_repeated_signal_names(
    message: &mut DbcMessage,
    line_of: &dyn Fn(&str) -> usize,
    warnings: &mut Vec<DbcWarning>,
) {
    let mut seen: Vec<String> = Vec::with_capacity(message.signals.len());
    let name = message.name.clone();
    message.signals.retain(|signal| {
        if seen.contains(&signal.name) {
            warnings.push(DbcWarning {
                line: line_of(&signal.name),
                message: format!("message {name}: a second signal {}; dropped", signal.name),
            });
            return false;
        }
        seen.push(signal.name.clone());
        true
    });
}

/// An `SG_MUL_VAL_` range with its low end above its high end selects nothing: dropped; a signal
/// left with no range is never present, and dropped, and so is every signal it selects.
fn drop_inverted_multiplexer_ranges(
    message: &mut DbcMessage,
    line_of: &dyn Fn(&str) -> usize,
    warnings: &mut Vec<DbcWarning>,
) {
    let name = message.name.clone();
    let names_before: Vec<String> = message.signals.iter().map(|s| s.name.clone()).collect();
    message.signals.retain_mut(|signal| {
        let Some(multiplexed) = signal.multiplexed.as_mut() else { return true };
        let before = multiplexed.ranges.len();
        multiplexed.ranges.retain(|(low, high)| low <= high);
        if multiplexed.ranges.len() == before {
            return true;
        }
        let kept = !multiplexed.ranges.is_empty();
        warnings.push(DbcWarning {
            line: line_of(&signal.name),
            message: format!(
                "message {name}: signal {}'s multiplexer ranges with low above high select nothing; {}",
                signal.name,
                if kept {
                    "those dropped"
                } else {
                    "no range is left, so the signal (never present) is dropped"
                }
            ),
        });
        kept
    });
    let mut never_present: Vec<String> =
        names_before.into_iter().filter(|n| !message.signals.iter().any(|s| &s.name == n)).collect();
    while let Some(switch) = never_present.pop() {
        message.signals.retain(|signal| {
            let selected = signal.multiplexed.as_ref().is_some_and(|m| m.switch == switch);
            if selected {
                warnings.push(DbcWarning {
                    line: line_of(&signal.name),
                    message: format!(
                        "message {name}: signal {} is selected by {switch}, which is never present; dropped",
                        signal.name
                    ),
                });
                never_present.push(signal.name.clone());
            }
            !selected
        });
    }
}

/// A value-table key given twice keeps its first label.
fn drop_repeated_keys(message: &str, signal: &mut DbcSignal, line: usize, warnings: &mut Vec<DbcWarning>) {
    let mut seen: Vec<i64> = Vec::with_capacity(signal.values.len());
    let mut repeated: Vec<String> = Vec::new();
    signal.values.retain(|(key, _)| {
        if seen.contains(key) {
            repeated.push(key.to_string());
            return false;
        }
        seen.push(*key);
        true
    });
    if !repeated.is_empty() {
        warnings.push(DbcWarning {
            line,
            message: format!(
                "message {message}: VAL_ keys {} of signal {} given twice; the first label kept",
                repeated.join(", "),
                signal.name
            ),
        });
    }
}

/// A message longer than any CAN frame (64 bytes) is dropped, with a warning.
fn fits_a_frame(message: &DbcMessage, lines: &super::quirks::Scan, warnings: &mut Vec<DbcWarning>) -> bool {
    let fits = usize::from(message.dlc) <= CAN_FD_MAX;
    if !fits {
        let raw_id = message.id | if message.extended { 1 << 31 } else { 0 };
        warnings.push(DbcWarning {
            line: lines.message_line_of(raw_id),
            message: format!(
                "message {}: {} bytes is longer than any CAN frame (64); skipped",
                message.name, message.dlc
            ),
        });
    }
    fits
}

/// A length between 8 and 64 bytes that no CAN FD frame has (10, say) is carried by the next
/// frame length up: imported as that, with a warning.
fn round_up_to_a_frame_length(message: &mut DbcMessage, line: usize, warnings: &mut Vec<DbcWarning>) {
    let length = usize::from(message.dlc);
    if length <= 8 || FD_LENGTHS.contains(&message.dlc) {
        return;
    }
    let Some(&frame) = FD_LENGTHS.iter().find(|l| usize::from(**l) >= length) else { return };
    warnings.push(DbcWarning {
        line,
        message: format!(
            "message {}: {length} bytes is no CAN FD frame length; imported as {frame}, the frame that carries it",
            message.name
        ),
    });
    message.dlc = frame;
}

/// The layout a signal has in its message, or why it has none.
pub fn layout_of(signal: &DbcSignal, dlc: u8) -> Result<SignalLayout, crate::codec::LayoutError> {
    let order = if signal.motorola { ByteOrder::Motorola } else { ByteOrder::Intel };
    let value_type = match signal.kind {
        SignalKind::Unsigned => ValueType::Unsigned,
        SignalKind::Signed => ValueType::Signed,
        SignalKind::Float => ValueType::Float,
    };
    SignalLayout::new(signal.start_bit, signal.length, order, value_type, usize::from(dlc))
}

fn drop_unfitting(message: &mut DbcMessage, line_of: &dyn Fn(&str) -> usize, warnings: &mut Vec<DbcWarning>) {
    let dlc = message.dlc;
    let name = message.name.clone();
    message.signals.retain(|signal| match layout_of(signal, dlc) {
        Ok(_) if signal.factor == 0.0 || !signal.factor.is_finite() || !signal.offset.is_finite() => {
            warnings.push(DbcWarning {
                line: line_of(&signal.name),
                message: format!(
                    "message {name}: signal {} has factor {} and offset {}: no physical value follows from its bits; dropped",
                    signal.name, signal.factor, signal.offset
                ),
            });
            false
        }
        Ok(_) => true,
        Err(why) => {
            warnings.push(DbcWarning {
                line: line_of(&signal.name),
                message: format!("message {name}: signal {} does not fit: {why}; dropped", signal.name),
            });
            false
        }
    });
    let names: Vec<String> = message.signals.iter().map(|s| s.name.clone()).collect();
    for signal in &mut message.signals {
        if signal.multiplexed.as_ref().is_some_and(|m| !names.contains(&m.switch)) {
            warnings.push(DbcWarning {
                line: line_of(&signal.name),
                message: format!(
                    "message {name}: signal {}'s multiplexer was dropped; it is read whatever the multiplexer says",
                    signal.name
                ),
            });
            signal.multiplexed = None;
        }
    }
}

fn unset_inverted_range(message: &str, signal: &mut DbcSignal, line: usize, warnings: &mut Vec<DbcWarning>) {
    let why = if !(signal.minimum.is_finite() && signal.maximum.is_finite()) {
        "not finite"
    } else if signal.maximum < signal.minimum {
        "max below min"
    } else {
        return;
    };
    warnings.push(DbcWarning {
        line,
        message: format!(
            "message {message}: signal {} has [{}|{}], {why}; read as unset",
            signal.name, signal.minimum, signal.maximum
        ),
    });
    signal.minimum = 0.0;
    signal.maximum = 0.0;
}

/// The raw integers a signal can hold (a float's value table keys are not raw bits: any goes).
fn raw_range(signal: &DbcSignal) -> Option<(i128, i128)> {
    let bits = u32::from(signal.length.min(64));
    match signal.kind {
        SignalKind::Unsigned => Some((0, (1i128 << bits) - 1)),
        SignalKind::Signed => Some((-(1i128 << (bits - 1)), (1i128 << (bits - 1)) - 1)),
        SignalKind::Float => None,
    }
}

fn drop_impossible_keys(message: &str, signal: &mut DbcSignal, line: usize, warnings: &mut Vec<DbcWarning>) {
    let Some((low, high)) = raw_range(signal) else { return };
    let impossible: Vec<i64> =
        signal.values.iter().map(|(k, _)| *k).filter(|k| !(low..=high).contains(&i128::from(*k))).collect();
    if impossible.is_empty() {
        return;
    }
    signal.values.retain(|(k, _)| (low..=high).contains(&i128::from(*k)));
    let keys: Vec<String> = impossible.iter().map(i64::to_string).collect();
    warnings.push(DbcWarning {
        line,
        message: format!(
            "message {message}: VAL_ keys {} of signal {} are outside the {low}..{high} its {} bits hold; dropped",
            keys.join(", "),
            signal.name,
            signal.length
        ),
    });
}

/// Two signals sharing a bit that no multiplexer keeps apart (the same multiplexer selecting
/// them at disjoint values), with the first bit they share.
fn first_overlap(message: &DbcMessage) -> Option<(String, String, u16)> {
    let masks: Vec<[u64; 8]> = message
        .signals
        .iter()
        .map(|s| {
            let mut mask = [0u64; 8];
            if let Ok(layout) = layout_of(s, message.dlc) {
                for bit in layout.bits() {
                    mask[usize::from(bit / 64)] |= 1 << (bit % 64);
                }
            }
            mask
        })
        .collect();
    for (i, a) in message.signals.iter().enumerate() {
        for (j, b) in message.signals.iter().enumerate().take(i) {
            let shared = (0..8).find_map(|w| {
                let both = masks[i][w] & masks[j][w];
                (both != 0).then(|| w as u16 * 64 + both.trailing_zeros() as u16)
            });
            if let Some(bit) = shared
                && !kept_apart(message, a, b)
            {
                return Some((b.name.clone(), a.name.clone(), bit));
            }
        }
    }
    None
}

/// Some multiplexer on both signals' chains (a signal's multiplexer, its multiplexer's, and so
/// on) selects them at values that never meet: they are never present together.
fn kept_apart(message: &DbcMessage, a: &DbcSignal, b: &DbcSignal) -> bool {
    let (x, y) = (chain(message, a), chain(message, b));
    x.iter().any(|(switch, ranges)| {
        y.iter().any(|(other, others)| {
            switch == other && ranges.iter().all(|(lo, hi)| others.iter().all(|(l, h)| hi < l || h < lo))
        })
    })
}

/// The (multiplexer, its values) conditions a signal is present under, nearest first.
fn chain<'m>(message: &'m DbcMessage, signal: &'m DbcSignal) -> Vec<(&'m str, &'m [(u64, u64)])> {
    let mut conditions = Vec::new();
    let mut at = signal;
    while let Some(m) = &at.multiplexed {
        if conditions.len() > message.signals.len() {
            break;
        }
        conditions.push((m.switch.as_str(), m.ranges.as_slice()));
        match message.signals.iter().find(|s| s.name == m.switch) {
            Some(next) => at = next,
            None => break,
        }
    }
    conditions
}
