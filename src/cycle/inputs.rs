//! The input image (the seeds' CIV, "convert input variables"): frames in, conditioned
//! engineering values and debounced buttons out, each stamped with when its frame was last seen.
//!
//! Frames are ingested as they are drained; [`InputImage::condition`] runs once per cycle:
//! calibration (through the channel map), first-order filters, debounce, toggles and pulses,
//! and staleness: a stale analog input reads its safe value, a stale button reads released
//! (its debounced history is kept, so its return is not mistaken for a fresh press). Then
//! [`InputImage::controls`] writes every role into the vehicle's control image by index. Time is the cycle counter: nothing here reads a clock.

use crate::dynamics::ControlImage;
use crate::frame::{Frame, FrameKind};
use crate::profile::{Channel, ChannelMap, DiscreteKind};
use crate::roles::{RoleId, id};

const ARM: RoleId = id("console.arm");
const START: RoleId = id("console.start");

/// What happened to one ingested frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ingest {
    /// Decoded into the image.
    Decoded,
    /// No message of the map has this id on this bus.
    Unknown,
    /// A known id, but the frame does not fit the message (length, kind, or a to_rig message).
    Malformed,
    /// An error frame (counted by the transport).
    ErrorFrame,
}

/// Counters of ingested frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct InputCounters {
    /// Frames decoded.
    pub decoded: u64,
    /// Frames with an id the map does not know.
    pub unknown: u64,
    /// Frames that do not fit their message.
    pub malformed: u64,
}

#[derive(Clone, Copy, Debug, Default)]
struct AnalogSlot {
    /// The first-order filter's gain for one cycle, from its `filter_tau_ms` (none: unfiltered).
    filter_gain: Option<f64>,
    physical: Option<f64>,
    fresh: bool,
    value: f64,
    filtered: bool,
}

#[derive(Clone, Copy, Debug, Default)]
struct DiscreteSlot {
    fresh: bool,
    level: bool,
    debounced: bool,
    candidate_since: Option<u64>,
    latched: bool,
    pulse: bool,
}

/// The conditioned inputs of one cycle.
#[derive(Clone, Debug)]
pub struct InputImage {
    /// The cycle's length, s.
    dt_s: f64,
    analogs: Vec<AnalogSlot>,
    discretes: Vec<DiscreteSlot>,
    last_seen: Vec<Option<u64>>,
    /// Each message's staleness as `condition` last found it, so that every input of a
    /// message reads the one verdict.
    stale: Vec<bool>,
    scratch: Vec<f64>,
    /// Frame counters.
    pub counters: InputCounters,
}

/// What the console asks of the bridge itself, besides the simulation's controls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ConsoleRequests {
    /// The arm switch is on (`None` when the profile maps none, or its frame is stale: an arm
    /// switch that comes back after an outage is not a fresh arming).
    pub arm: Option<bool>,
    /// START was pressed this cycle.
    pub start: bool,
}

/// Staleness of the inputs this cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Staleness {
    /// A critical analog input is stale; the first such message's index.
    pub critical_message: Option<usize>,
    /// How many from_rig messages with a timeout are stale.
    pub stale_messages: usize,
}

impl InputImage {
    /// An image for the map's inputs at cycles of `dt_s` seconds, nothing seen yet.
    pub fn new(map: &ChannelMap, dt_s: f64) -> InputImage {
        let slot = |analog: &crate::profile::AnalogInput| AnalogSlot {
            filter_gain: analog.filter_tau_ms.map(|tau_ms| 1.0 - (-dt_s * 1000.0 / tau_ms).exp()),
            ..AnalogSlot::default()
        };
        InputImage {
            dt_s,
            analogs: map.analogs.iter().map(slot).collect(),
            discretes: vec![DiscreteSlot::default(); map.discretes.len()],
            last_seen: vec![None; map.messages.len()],
            stale: vec![true; map.messages.len()],
            scratch: vec![0.0; 512],
            counters: InputCounters::default(),
        }
    }

    /// Decodes one received frame into the image and stamps its message as seen at `tick`.
    pub fn ingest(&mut self, map: &ChannelMap, bus: usize, frame: &Frame, tick: u64) -> Ingest {
        if frame.kind() == FrameKind::Error {
            return Ingest::ErrorFrame;
        }
        let Some(message) = map.message_on(bus, frame.id()) else {
            self.counters.unknown += 1;
            return Ingest::Unknown;
        };
        let spec = &map.messages[message];
        let fits = frame.len() == usize::from(spec.dlc)
            && frame.kind() != FrameKind::Remote
            && spec.direction == crate::profile::Direction::FromRig;
        if !fits {
            self.counters.malformed += 1;
            return Ingest::Malformed;
        }
        crate::codec::decode_message(map.codecs_of(message), frame.padded(), &mut self.scratch);
        for (index, (signal, &physical)) in
            map.signals[spec.signals.clone()].iter().zip(&self.scratch).enumerate()
        {
            if signal.multiplexed.is_some() && !map.is_present(message, index, frame.padded()) {
                continue;
            }
            match signal.channel {
                Some(Channel::Analog(i)) => self.analogs[i].physical = Some(physical),
                Some(Channel::Discrete(i)) => {
                    self.discretes[i].level = (physical != 0.0) != map.discretes[i].active_low
                }
                _ => {}
            }
        }
        self.last_seen[message] = Some(tick);
        self.counters.decoded += 1;
        Ingest::Decoded
    }

    fn is_stale(map: &ChannelMap, last_seen: Option<u64>, message: usize, tick: u64, dt_s: f64) -> bool {
        let Some(timeout_ms) = map.messages[message].timeout_ms else { return last_seen.is_none() };
        match last_seen {
            None => true,
            Some(seen) => (tick - seen) as f64 * dt_s * 1000.0 > f64::from(timeout_ms),
        }
    }

    /// Conditions every input for cycle `tick`; returns the staleness found.
    pub fn condition(&mut self, map: &ChannelMap, tick: u64) -> Staleness {
        let dt_s = self.dt_s;
        let mut staleness = Staleness::default();
        for (message, (seen, stale)) in self.last_seen.iter().zip(&mut self.stale).enumerate() {
            *stale = Self::is_stale(map, *seen, message, tick, dt_s);
            if *stale && map.messages[message].timeout_ms.is_some() {
                staleness.stale_messages += 1;
            }
        }
        for (slot, analog) in self.analogs.iter_mut().zip(&map.analogs) {
            let message = map.signals[analog.signal].message;
            let stale = self.stale[message];
            slot.fresh = !stale;
            if stale && analog.critical && staleness.critical_message.is_none() {
                staleness.critical_message = Some(message);
            }
            let reading = match slot.physical {
                Some(physical) if !stale => analog.conditioning.apply(physical),
                _ => {
                    slot.value = analog.safe_value;
                    slot.filtered = false;
                    continue;
                }
            };
            slot.value = match slot.filter_gain {
                Some(gain) if slot.filtered => slot.value + (reading - slot.value) * gain,
                _ => reading,
            };
            slot.filtered = true;
        }
        for (slot, discrete) in self.discretes.iter_mut().zip(&map.discretes) {
            let message = map.signals[discrete.signal].message;
            slot.fresh = !self.stale[message];
            if slot.fresh {
                debounce(slot, slot.level, discrete.debounce_ms, discrete.kind, tick, dt_s);
            } else {
                slot.pulse = false;
            }
        }
        staleness
    }

    /// The conditioned value of analog input `index`, engineering units.
    pub fn analog(&self, index: usize) -> f64 {
        self.analogs[index].value
    }

    /// The conditioned value of analog input `index` while its frame is fresh.
    pub fn analog_fresh(&self, index: usize) -> Option<f64> {
        let slot = &self.analogs[index];
        slot.fresh.then_some(slot.value)
    }

    /// The debounced level of discrete input `index` while its frame is fresh.
    pub fn level_fresh(&self, index: usize) -> Option<bool> {
        let slot = &self.discretes[index];
        slot.fresh.then_some(slot.debounced)
    }

    /// The state of discrete input `index`: the switch position (level), the latch (toggle), or
    /// the one-cycle press (momentary).
    pub fn discrete(&self, index: usize, kind: DiscreteKind) -> bool {
        let slot = &self.discretes[index];
        match kind {
            DiscreteKind::Level => slot.debounced,
            DiscreteKind::Toggle => slot.latched,
            DiscreteKind::Momentary => slot.pulse,
        }
    }

    /// The from_rig messages with a timeout not seen within it, by index.
    pub fn missing_messages<'a>(
        &'a self,
        map: &'a ChannelMap,
        tick: u64,
    ) -> impl Iterator<Item = usize> + 'a {
        (0..self.last_seen.len()).filter(move |&m| {
            map.messages[m].timeout_ms.is_some() && Self::is_stale(map, self.last_seen[m], m, tick, self.dt_s)
        })
    }

    /// A control image in which the map's input roles are mapped.
    pub fn control_image(map: &ChannelMap) -> ControlImage {
        let analogs = map.analogs.iter().map(|a| a.role);
        ControlImage::with_mapped(analogs.chain(map.discretes.iter().map(|d| d.role)))
    }

    /// Writes every conditioned input into `image` by its role (a discrete as 1 while on and
    /// fresh) and returns the console's requests to the bridge; `arm_switch` is the vehicle's
    /// switch that arms the outputs when the map has no `console.arm`.
    pub fn controls(
        &self,
        map: &ChannelMap,
        image: &mut ControlImage,
        arm_switch: Option<RoleId>,
    ) -> ConsoleRequests {
        for (slot, analog) in self.analogs.iter().zip(&map.analogs) {
            image.set(analog.role, slot.value, slot.fresh);
        }
        for (index, discrete) in map.discretes.iter().enumerate() {
            let fresh = self.discretes[index].fresh;
            let on = fresh && self.discrete(index, discrete.kind);
            image.set(discrete.role, f64::from(u8::from(on)), fresh);
        }
        let arm =
            if image.mapped(ARM) { image.switch(ARM) } else { arm_switch.and_then(|r| image.switch(r)) };
        ConsoleRequests { arm, start: image.on(START) }
    }
}

/// A change of level counts once it has held for `debounce_ms`; toggles flip on each debounced
/// press; momentary buttons give a one-cycle pulse on each debounced press.
fn debounce(
    slot: &mut DiscreteSlot,
    level: bool,
    debounce_ms: u32,
    kind: DiscreteKind,
    tick: u64,
    dt_s: f64,
) {
    slot.pulse = false;
    if level == slot.debounced {
        slot.candidate_since = None;
        return;
    }
    let since = *slot.candidate_since.get_or_insert(tick);
    let held_ms = (tick - since + 1) as f64 * dt_s * 1000.0;
    if held_ms + 1e-9 < f64::from(debounce_ms) {
        return;
    }
    slot.debounced = level;
    slot.candidate_since = None;
    if level {
        slot.pulse = kind == DiscreteKind::Momentary;
        if kind == DiscreteKind::Toggle {
            slot.latched = !slot.latched;
        }
    }
}
