//! The text of `hilbridge map show`: buses, messages, signals, channels and a bit-layout grid
//! per message in the spirit of `cantools dump`, showing each signal's MSB and LSB so the
//! Motorola start-bit convention cannot be misread.

use std::io::{self, Write};

use super::number;
use hilbridge::codec::{ByteOrder, Curve, ValueType};
use hilbridge::profile::{Channel, ChannelMap, Direction, Message};

pub(super) fn write_map(out: &mut impl Write, map: &ChannelMap) -> io::Result<()> {
    writeln!(out, "profile {} ({})", map.name, map.source)?;
    if !map.description.is_empty() {
        writeln!(out, "  {}", map.description)?;
    }
    if let Some(rate) = map.rate_hz {
        writeln!(out, "  cycle rate {} Hz", number(rate))?;
    }
    for (bus_index, bus) in map.buses.iter().enumerate() {
        let kind = if bus.fd { "can fd" } else { "classic can" };
        writeln!(out, "\nbus {} ({kind}){}", bus.name, describe(&bus.description))?;
        for (index, message) in map.messages.iter().enumerate().filter(|(_, m)| m.bus == bus_index) {
            write_message(out, map, index, message)?;
        }
    }
    Ok(())
}

fn describe(text: &str) -> String {
    if text.is_empty() { String::new() } else { format!(": {text}") }
}

fn write_message(out: &mut impl Write, map: &ChannelMap, index: usize, message: &Message) -> io::Result<()> {
    let format = if message.id.is_extended() { "extended" } else { "standard" };
    let timing = match (message.direction, message.period_ms, message.timeout_ms) {
        (Direction::ToRig, Some(period), _) => format!("to rig, every {period} ms"),
        (Direction::FromRig, _, Some(timeout)) => format!("from rig, stale after {timeout} ms"),
        (Direction::FromRig, _, None) => "from rig, no timeout".to_owned(),
        (Direction::ToRig, None, _) => "to rig".to_owned(),
    };
    writeln!(
        out,
        "\n  message {} id 0x{:X} ({format}), dlc {}, {timing}{}",
        message.name,
        message.id.raw(),
        message.dlc,
        describe(&message.description)
    )?;
    writeln!(
        out,
        "    {:<3} {:<20} {:>5} {:>4} {:<8} {:<8} {:>4} {:>4} {:>10} {:>10}  unit",
        "", "signal", "start", "len", "order", "type", "msb", "lsb", "factor", "offset"
    )?;
    for (i, signal_index) in message.signals.clone().enumerate() {
        let signal = &map.signals[signal_index];
        let layout = &signal.codec.layout;
        let order = match layout.byte_order() {
            ByteOrder::Intel => "intel",
            ByteOrder::Motorola => "motorola",
        };
        let value_type = match layout.value_type() {
            ValueType::Unsigned => "unsigned",
            ValueType::Signed => "signed",
            ValueType::Float => "float",
        };
        writeln!(
            out,
            "    {:<3} {:<20} {:>5} {:>4} {:<8} {:<8} {:>4} {:>4} {:>10} {:>10}  {}",
            letter(i),
            signal.name,
            layout.start_bit(),
            layout.length(),
            order,
            value_type,
            layout.msb_bit(),
            layout.lsb_bit(),
            number(signal.codec.scaling.factor),
            number(signal.codec.scaling.offset),
            signal.unit
        )?;
        if !signal.values.is_empty() {
            let labels: Vec<String> = signal.values.iter().map(|(k, l)| format!("{k} = \"{l}\"")).collect();
            writeln!(out, "        values: {}", labels.join(", "))?;
        }
        if signal.is_multiplexer {
            writeln!(out, "        multiplexer: selects the signals present")?;
        }
        if let Some(m) = &signal.multiplexed {
            let switch = &map.signals[message.signals.start + m.switch].name;
            let ranges: Vec<String> = m
                .ranges
                .iter()
                .map(|&(lo, hi)| if lo == hi { lo.to_string() } else { format!("{lo}..={hi}") })
                .collect();
            writeln!(out, "        present when {switch} reads {}", ranges.join(", "))?;
        }
        if let Some(channel) = signal.channel {
            writeln!(out, "        → {}", describe_channel(map, channel))?;
        }
    }
    write_layout(out, map, index, message)
}

fn letter(index: usize) -> String {
    let letters = b"abcdefghijklmnopqrstuvwxyz";
    if index < letters.len() {
        char::from(letters[index]).to_string()
    } else {
        format!("{}{}", char::from(letters[index / 26 - 1]), char::from(letters[index % 26]))
    }
}

fn curve_text(curve: &Curve, from: &str, to: &str) -> String {
    match curve {
        Curve::Linear { x, y } => {
            format!("{from} {}..{} → {to} {}..{}", number(x[0]), number(x[1]), number(y[0]), number(y[1]))
        }
        Curve::Table { points } => {
            let pairs: Vec<String> =
                points.iter().map(|(a, b)| format!("{}→{}", number(*a), number(*b))).collect();
            format!("table {from}→{to} [{}]", pairs.join(", "))
        }
    }
}

fn describe_channel(map: &ChannelMap, channel: Channel) -> String {
    let role = map.role_of(channel).spec();
    let head = format!("{} [{}] {}", role.name, role.unit, channel_table(channel));
    let details = match channel {
        Channel::Analog(i) => {
            let a = &map.analogs[i];
            let mut parts = vec![curve_text(&a.conditioning.curve, "raw", "eng")];
            if a.conditioning.deadband > 0.0 {
                parts.push(format!("deadband {}", number(a.conditioning.deadband)));
            }
            if a.conditioning.invert {
                parts.push("inverted".into());
            }
            if !a.conditioning.clamp {
                parts.push("unclamped".into());
            }
            if let Some(tau) = a.filter_tau_ms {
                parts.push(format!("filter τ {} ms", number(tau)));
            }
            if a.critical {
                parts.push("critical".into());
            }
            parts.push(format!("safe {}", number(a.safe_value)));
            parts
        }
        Channel::Discrete(i) => {
            let d = &map.discretes[i];
            let polarity = if d.active_low { "active low" } else { "active high" };
            vec![
                format!("{:?}", d.kind).to_lowercase(),
                polarity.into(),
                format!("debounce {} ms", d.debounce_ms),
            ]
        }
        Channel::Output(i) | Channel::Axis(i) => {
            let o = if matches!(channel, Channel::Output(_)) { &map.outputs[i] } else { &map.axes[i] };
            let mut parts =
                vec![curve_text(&o.scaling.curve, "eng", "raw"), format!("neutral {}", number(o.neutral))];
            if let Some(slew) = o.slew_per_s {
                parts.push(format!("slew {}/s", number(slew)));
            }
            if let Some(v) = o.velocity_limit_per_s {
                parts.push(format!("velocity ≤ {}/s", number(v)));
            }
            if let Some(a) = o.acceleration_limit_per_s2 {
                parts.push(format!("acceleration ≤ {}/s²", number(a)));
            }
            if let Some(j) = o.jerk_limit_per_s3 {
                parts.push(format!("jerk ≤ {}/s³", number(j)));
            }
            parts
        }
        Channel::Lamp(i) => {
            let l = &map.lamps[i];
            vec![
                if l.active_low { "active low" } else { "active high" }.into(),
                format!("neutral {}", if l.neutral { "on" } else { "off" }),
            ]
        }
    };
    format!("{head}: {}", details.join(", "))
}

fn channel_table(channel: Channel) -> &'static str {
    match channel {
        Channel::Analog(_) => "analog input",
        Channel::Discrete(_) => "discrete input",
        Channel::Output(_) => "output",
        Channel::Lamp(_) => "lamp",
        Channel::Axis(_) => "motion axis",
    }
}

/// The bit grid: one row per byte, bit 7 on the left; each cell holds its signal's letter,
/// uppercase at the signal's MSB, with '.' after the letter at its LSB.
fn write_layout(out: &mut impl Write, map: &ChannelMap, index: usize, message: &Message) -> io::Result<()> {
    if message.dlc == 0 {
        return Ok(());
    }
    let mut cells = vec![String::from("   "); usize::from(message.dlc) * 8];
    for (i, signal) in map.codecs_of(index).iter().enumerate() {
        let (msb, lsb) = (signal.layout.msb_bit(), signal.layout.lsb_bit());
        let name = letter(i);
        for bit in signal.layout.bits() {
            let text = if bit == msb { name.to_uppercase() } else { name.clone() };
            let text = if bit == lsb { format!("{text}.") } else { text };
            cells[usize::from(bit)] = format!("{text:^3}");
        }
    }
    writeln!(out, "    bit layout (uppercase = msb, '.' = lsb):")?;
    writeln!(out, "               7   6   5   4   3   2   1   0")?;
    let rule = format!("             +{}", "---+".repeat(8));
    writeln!(out, "{rule}")?;
    for byte in 0..usize::from(message.dlc) {
        let row: String = (0..8).rev().map(|bit| format!("{}|", cells[byte * 8 + bit])).collect();
        writeln!(out, "     byte {byte:>2} |{row}")?;
        writeln!(out, "{rule}")?;
    }
    Ok(())
}
