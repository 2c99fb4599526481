//! `[[bus]] dbc = "daq.dbc"`: a bus whose messages and signals come from a DBC file. They are
//! turned into the same raw `[[message]]` entries a profile would spell out, so every check and
//! the whole compiled map are the same; errors in them point at the bus's `dbc` key.

use std::collections::BTreeMap;
use std::ops::Range;

use toml::Spanned;

use super::raw::{Direction, RawByteOrder, RawMessage, RawSignal, RawValueType};
use crate::dbc::{DbcMessage, DbcSignal, SignalKind, Timing};

/// Raw messages for the DBC's messages on `bus`, every span set to `span` (the `dbc` key).
pub fn raw_messages(
    bus: &str,
    messages: &[DbcMessage],
    bridge_node: Option<&str>,
    span: &Range<usize>,
) -> Vec<Spanned<RawMessage>> {
    let at = |value| spanned(span, value);
    messages
        .iter()
        .map(|message| {
            let (direction, period_ms, timeout_ms) = match message.timing(bridge_node) {
                // A decode-only message (its signals share bits) is read, never sent.
                Timing::ToRig { .. } if message.decode_only => (Direction::FromRig, None, None),
                Timing::ToRig { period_ms } => (Direction::ToRig, Some(period_ms), None),
                Timing::FromRig { timeout_ms } => (Direction::FromRig, None, timeout_ms),
            };
            spanned(
                span,
                RawMessage {
                    name: at(message.name.clone()),
                    bus: at(bus.to_owned()),
                    id: spanned(span, message.id),
                    extended: message.extended,
                    dlc: spanned(span, message.dlc),
                    direction: spanned(span, direction),
                    period_ms: period_ms.map(|p| spanned(span, p)),
                    timeout_ms: timeout_ms.map(|t| spanned(span, t)),
                    description: message.comment.clone(),
                    overlapping_signals: message.decode_only.then(|| spanned(span, "decode_only".to_owned())),
                    signal: message.signals.iter().map(|s| spanned(span, raw_signal(s, span))).collect(),
                },
            )
        })
        .collect()
}

fn spanned<T>(span: &Range<usize>, value: T) -> Spanned<T> {
    Spanned::new(span.clone(), value)
}

fn raw_signal(signal: &DbcSignal, span: &Range<usize>) -> RawSignal {
    let number = |value: f64| spanned(span, value);
    let range = signal.physical_range();
    RawSignal {
        name: spanned(span, signal.name.clone()),
        start_bit: spanned(span, signal.start_bit),
        length: spanned(span, signal.length),
        byte_order: Some(if signal.motorola { RawByteOrder::Motorola } else { RawByteOrder::Intel }),
        value_type: Some(match signal.kind {
            SignalKind::Unsigned => RawValueType::Unsigned,
            SignalKind::Signed => RawValueType::Signed,
            SignalKind::Float => RawValueType::Float,
        }),
        factor: Some(number(signal.factor)),
        offset: Some(number(signal.offset)),
        minimum: range.map(|(low, _)| number(low)),
        maximum: range.map(|(_, high)| number(high)),
        unit: signal.unit.clone(),
        values: (!signal.values.is_empty()).then(|| {
            spanned(
                span,
                signal.values.iter().map(|(k, v)| (k.to_string(), v.clone())).collect::<BTreeMap<_, _>>(),
            )
        }),
        description: signal.comment.clone(),
        multiplexer: signal.is_multiplexer,
        multiplexed_by: signal.multiplexed.as_ref().map(|m| spanned(span, m.switch.clone())),
        multiplexer_values: signal
            .multiplexed
            .as_ref()
            .map(|m| spanned(span, m.ranges.iter().map(|&(lo, hi)| [lo, hi]).collect())),
    }
}
