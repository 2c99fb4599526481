//! What each parser promises of any input, as the fuzz targets (`fuzz/`) check it and the tests
//! replay it on stable over the seeds and every input that ever broke a promise
//! (`fuzz/regressions/TARGET/`). Each function takes arbitrary bytes; `Err` names the broken
//! promise. A panic is a broken promise too (the fuzzer reports it). None of them touches the
//! disk but for the shipped profiles a scenario names.
//!
//! - [`channel_map`]: any text is a map or located errors; a map's every message decodes and
//!   its resting frame decodes to finite values.
//! - [`vehicle`]: any text is a vehicle model or located errors.
//! - [`scenario`]: any text is a scenario or located errors.
//! - [`candump_lines`]: every line is a frame or a located error; a frame printed in cansend
//!   syntax reads back as the same frame.
//! - [`decode_frame`]: any frame (id, kind, length, payload from the bytes) decodes through the
//!   UTNRS cab's map without a panic, every value finite.
//! - [`recording`]: any bytes as `cycles.bin` are a recording or an error; a recording's rows
//!   are as wide as its layout.
//! - [`udp_datagram`]: any datagram is a frame or refused; a frame encodes back to one that
//!   decodes to itself.
//! - [`eds_import`]: any text is read as an EDS and imported into a profile that is valid TOML;
//!   the profile then compiles or gives located errors.

use std::path::Path;

use crate::frame::{CanId, Frame};
use crate::profile::{ChannelMap, Lookup};

/// Any text as a channel map.
pub fn channel_map(bytes: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(bytes);
    let Ok(map) = crate::profile::parse("fuzz.toml", &text) else { return Ok(()) };
    let payload = [0xA5u8; 64];
    for message in 0..map.messages.len() {
        let mut out = vec![0.0; map.codecs_of(message).len()];
        crate::codec::decode_message(map.codecs_of(message), &payload, &mut out);
        let resting = map.encode_message(message, |channel| map.resting_value(channel));
        crate::codec::decode_message(map.codecs_of(message), resting.padded(), &mut out);
        if let Some(bad) = out.iter().position(|v| !v.is_finite()) {
            let name = &map.signals[map.messages[message].signals.start + bad].name;
            return Err(format!(
                "the resting frame of {} decodes {name} to {}",
                map.messages[message].name, out[bad]
            ));
        }
    }
    Ok(())
}

/// Any text as a vehicle profile.
pub fn vehicle(bytes: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(bytes);
    let _ = crate::vehicle::registry::build("fuzz.toml", &text, crate::dynamics::Integrator::Rk4);
    Ok(())
}

/// Any text as a scenario beside the shipped ones (so `../vehicles/utnrs.toml` is found).
pub fn scenario(bytes: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(bytes);
    let _ = crate::scenario::parse_any(Path::new("hw-profiles/scenarios/fuzz.toml"), &text);
    Ok(())
}

/// Every line as a candump line and as a cansend frame.
pub fn candump_lines(bytes: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(bytes);
    for line in text.lines() {
        if let Ok(Some(record)) = crate::candump::parse_line(line) {
            round_trip(&record.frame)?;
        }
        if let Ok(frame) = crate::candump::parse_compact(line) {
            round_trip(&frame)?;
        }
    }
    Ok(())
}

fn round_trip(frame: &Frame) -> Result<(), String> {
    let printed = frame.to_string();
    match crate::candump::parse_compact(&printed) {
        Ok(again) if again == *frame => Ok(()),
        Ok(again) => Err(format!("{printed} reads back as {again}")),
        Err(error) => Err(format!("{printed} does not read back: {error}")),
    }
}

/// The UTNRS cab's map, parsed once per process.
fn cab() -> &'static ChannelMap {
    static CAB: std::sync::OnceLock<ChannelMap> = std::sync::OnceLock::new();
    CAB.get_or_init(|| {
        let text = crate::shipped::text(Path::new("hw-profiles/utnrs-cab.toml")).expect("shipped");
        crate::profile::parse("hw-profiles/utnrs-cab.toml", text).expect("the shipped cab is valid")
    })
}

/// A frame made from the bytes (id, kind and length from the first five, then the payload)
/// decoded through the UTNRS cab's map on every bus.
pub fn decode_frame(bytes: &[u8]) -> Result<(), String> {
    let Some((head, payload)) = bytes.split_first_chunk::<5>() else { return Ok(()) };
    let raw = u32::from_le_bytes([head[0], head[1], head[2], head[3]]);
    let id = if head[4] & 1 == 0 { CanId::standard(raw & 0x7FF) } else { CanId::extended(raw & 0x1FFF_FFFF) };
    let id = id.expect("masked to range");
    let len = usize::from(head[4] >> 1).min(payload.len()).min(64);
    let frame = if head[4] & 0x80 != 0 {
        let len = crate::frame::FD_LENGTHS.iter().copied().map(usize::from).rfind(|l| *l <= len).unwrap_or(0);
        Frame::fd(id, &payload[..len], false, false)
    } else {
        Frame::classic(id, &payload[..len.min(8)])
    }
    .map_err(|e| format!("a frame the fuzzer built is refused: {e}"))?;
    let map = cab();
    for bus in (0..map.buses.len()).map(Some).chain([None]) {
        let Lookup::Found(message) = map.find(bus, frame.id()) else { continue };
        let mut out = vec![0.0; map.codecs_of(message).len()];
        crate::codec::decode_message(map.codecs_of(message), frame.padded(), &mut out);
        for (index, (signal, value)) in
            map.signals[map.messages[message].signals.clone()].iter().zip(&out).enumerate()
        {
            let _ = map.is_present(message, index, frame.padded());
            if let Some(channel) = signal.channel {
                let engineering = map.engineering_value(channel, *value);
                if !engineering.is_finite() {
                    return Err(format!("{frame}: {} gives {engineering}", signal.name));
                }
            }
        }
    }
    Ok(())
}

/// Any bytes as a recording's `cycles.bin`.
pub fn recording(bytes: &[u8]) -> Result<(), String> {
    let Ok(recorded) = crate::record::read_cycles(&mut &bytes[..]) else { return Ok(()) };
    let width = recorded.header.layout.width();
    match recorded.rows.iter().position(|row| row.len() != width) {
        Some(at) => Err(format!("row {at} has {} values for {width} columns", recorded.rows[at].len())),
        None => Ok(()),
    }
}

/// Any bytes as a python-can `udp_multicast` datagram.
#[cfg(target_os = "linux")]
pub fn udp_datagram(bytes: &[u8]) -> Result<(), String> {
    use crate::transport::udp_multicast::wire;
    let Ok(frame) = wire::decode(bytes) else { return Ok(()) };
    let mut out = [0u8; wire::MAX_DATAGRAM];
    let len = wire::encode(&frame, 0.0, &mut out);
    match wire::decode(&out[..len]) {
        Ok(again) if again == frame => Ok(()),
        other => Err(format!("{frame} encodes to a datagram that decodes as {other:?}")),
    }
}

/// Any bytes as an EDS (UTF-8 or Latin-1), imported for the node id its first byte gives: refused
/// (a drive that cannot do CSP) or written as TOML.
pub fn eds_import(bytes: &[u8]) -> Result<(), String> {
    use crate::canopen::eds;
    let node_id = 1 + bytes.first().map_or(0, |b| b % 127);
    let eds = eds::read_bytes(bytes);
    let options = eds::ImportOptions { node_id, bus: "cab", name: "node", source: "fuzz.eds" };
    let Ok((profile, _)) = eds::to_profile(&eds, &options) else { return Ok(()) };
    if let Err(error) = toml::from_str::<toml::Table>(&profile) {
        return Err(format!("the imported profile is not TOML: {error}\n{profile}"));
    }
    let _ = crate::profile::parse("imported.toml", &profile);
    Ok(())
}
