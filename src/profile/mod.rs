//! Channel-map profiles: which bits of which frame mean what, and how to calibrate them.
//!
//! Loading has two stages, as ripgrep's low-level and high-level arguments do:
//! [`raw`] mirrors the TOML with serde (`deny_unknown_fields`), then [`compile`] validates it
//! and builds the [`ChannelMap`]: flat vectors addressed by index, sorted id lookup, every
//! default decided, every error collected with its file, line, column and key path. Nothing
//! downstream ever sees a name it has to look up in a string map.

mod canopen;
pub mod check;
pub mod compile;
pub mod dbc_export;
mod dbc_source;
pub mod error;
mod exercise;
pub mod raw;
mod scene;
mod view;
pub use crate::roles;

use std::ops::Range;
use std::path::Path;

use crate::codec::SignalCodec;
use crate::codec::scale::Conditioning;
use crate::frame::CanId;

pub use crate::roles::{ROLES, RoleId, RoleKind, RoleSpec};
pub use compile::{Checks, parse, parse_with};
pub use error::{LoadError, ProfileError, ProfileErrors};
pub use raw::{Direction, DiscreteKind};

/// The largest config file (channel map, vehicle profile, scenario) the bridge reads, bytes.
pub const MAX_CONFIG_BYTES: u64 = 16 << 20;

/// The cycle rates a session can run at, Hz (a profile's `rate_hz`, `--rate-hz`, a recording's).
pub const RATE_RANGE_HZ: std::ops::RangeInclusive<f64> = 1.0..=10_000.0;

/// A config file's text, read to at most [`MAX_CONFIG_BYTES`]: a device such as `/dev/zero` or a
/// huge file is refused, not read until memory runs out. A shipped profile's repository path
/// (`hw-profiles/vehicles/utnrs.toml`) that is not on disk gives the copy built into the binary.
pub fn read_config(path: &Path) -> Result<String, LoadError> {
    let file = path.display().to_string();
    let io = |error: std::io::Error| LoadError::Io { file: file.clone(), error };
    let bytes = read_bounded_or_shipped(path).map_err(io)?;
    String::from_utf8(bytes).map_err(|error| io(std::io::Error::new(std::io::ErrorKind::InvalidData, error)))
}

/// [`read_bounded`], or, for a shipped file's repository path that is not on disk, the copy
/// built into the binary (a shipped profile's scene models are found from any directory).
pub fn read_bounded_or_shipped(path: &Path) -> std::io::Result<Vec<u8>> {
    match read_bounded(path) {
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => {
            crate::shipped::text(path).map(|text| text.as_bytes().to_vec()).ok_or(error)
        }
        read => read,
    }
}

/// A file's bytes, read to at most [`MAX_CONFIG_BYTES`] (a DBC, an EDS, a config file): more is
/// an `InvalidData` error saying it is no config file, never a read until memory runs out.
pub fn read_bounded(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?.take(MAX_CONFIG_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_CONFIG_BYTES {
        let why = format!("it is larger than {} MiB: not a config file", MAX_CONFIG_BYTES >> 20);
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, why));
    }
    Ok(bytes)
}

/// A validated channel map, index-based and ready for the real-time path.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ChannelMap {
    /// The profile's name.
    pub name: String,
    /// What rig it describes.
    pub description: String,
    /// The file it came from.
    pub source: String,
    /// The cycle rate it asks for.
    pub rate_hz: Option<f64>,
    /// The instructor's station may arm and disarm the outputs.
    pub station_may_arm: bool,
    /// Logical buses; a message's `bus` indexes this.
    pub buses: Vec<Bus>,
    /// Messages in file order; a signal's `message` indexes this.
    pub messages: Vec<Message>,
    /// Signals, contiguous per message; a channel's `signal` indexes this.
    pub signals: Vec<Signal>,
    /// Analog inputs.
    pub analogs: Vec<AnalogInput>,
    /// Discrete inputs.
    pub discretes: Vec<DiscreteInput>,
    /// Numeric outputs (dials, status fields).
    pub outputs: Vec<ScaledOutput>,
    /// Boolean outputs (lamps, indicators).
    pub lamps: Vec<LampOutput>,
    /// Motion-base axis outputs.
    pub axes: Vec<ScaledOutput>,
    /// Motion cueing, when the profile asks for it.
    #[serde(skip)]
    pub motion: Option<MotionConfig>,
    /// The vehicle on a DIS exercise, when the profile has a `[dis]` section.
    #[serde(skip)]
    pub dis: Option<crate::dis::DisProfile>,
    /// The pilot's view: the profile's `[view]` section, or its defaults.
    #[serde(skip)]
    pub view: crate::view::ViewSettings,
    /// The CANopen nodes on the buses, when the profile has `[[canopen_node]]` tables.
    #[serde(skip)]
    pub canopen: Option<crate::canopen::config::CanopenConfig>,
    /// The signals' codecs, parallel to `signals`, so a message decodes from one slice.
    #[serde(skip)]
    pub codecs: Vec<SignalCodec>,
    /// (bus, id) → message, sorted for binary search.
    #[serde(skip)]
    lookup: Vec<(usize, CanId, usize)>,
    /// The same lookup as one sorted integer key per message ([`lookup_key`]), for the hot path.
    #[serde(skip)]
    keys: Vec<u64>,
    /// What was read but deserves a look (DBC quirks), each naming its file and line.
    pub warnings: Vec<String>,
}

/// Motion cueing for the axes: the washout and, optionally, the platform bounding it.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionConfig {
    /// The axes follow the washout (otherwise they hold neutral and only the platform applies).
    pub cue: bool,
    /// Time of the arm and disarm ramp, s.
    pub arm_time_s: f64,
    /// The washout's parameters.
    pub washout: crate::cueing::WashoutParams,
    /// The hexapod, when the profile describes one.
    pub platform: Option<crate::cueing::Platform>,
    /// The pose limits the envelope holds targets to: the `[[motion_axis]]` ranges, shrunk about
    /// neutral to the box the platform reaches throughout ([`crate::cueing::reachable_box`]).
    pub envelope_limits: [crate::cueing::AxisLimits; 6],
    /// The fraction of each configured range in that box (1: all of it).
    pub reachable_fraction: f64,
}

/// A logical bus.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Bus {
    /// Its name (`cab`, `panel`, `motion`).
    pub name: String,
    /// What is on it.
    pub description: String,
    /// CAN FD allowed.
    pub fd: bool,
}

/// One frame of the map.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Message {
    /// Its name.
    pub name: String,
    /// Index into [`ChannelMap::buses`].
    pub bus: usize,
    /// Its identifier.
    pub id: CanId,
    /// Payload length in bytes.
    pub dlc: u8,
    /// From or to the rig.
    pub direction: Direction,
    /// Send period, for to_rig messages.
    pub period_ms: Option<u32>,
    /// Staleness timeout, for from_rig messages.
    pub timeout_ms: Option<u32>,
    /// What it is.
    pub description: String,
    /// Its signals may share bits (`overlapping_signals = "decode_only"`): decoded, never
    /// encoded or sent.
    pub decode_only: bool,
    /// Its signals: a range of [`ChannelMap::signals`].
    pub signals: Range<usize>,
}

/// What a signal feeds or carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "table", content = "index", rename_all = "snake_case")]
pub enum Channel {
    /// Index into [`ChannelMap::analogs`].
    Analog(usize),
    /// Index into [`ChannelMap::discretes`].
    Discrete(usize),
    /// Index into [`ChannelMap::outputs`].
    Output(usize),
    /// Index into [`ChannelMap::lamps`].
    Lamp(usize),
    /// Index into [`ChannelMap::axes`].
    Axis(usize),
}

/// One signal of a message.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Signal {
    /// Its name, unique in the message.
    pub name: String,
    /// Index into [`ChannelMap::messages`].
    pub message: usize,
    /// Placement and scaling.
    pub codec: SignalCodec,
    /// Physical minimum, informational.
    pub minimum: Option<f64>,
    /// Physical maximum, informational.
    pub maximum: Option<f64>,
    /// Unit of the physical value.
    pub unit: String,
    /// Value table keyed by the signal's integer value.
    pub values: Vec<(i64, String)>,
    /// What it is.
    pub description: String,
    /// The channel it feeds or carries, if any.
    pub channel: Option<Channel>,
    /// It is a multiplexer: its raw value selects which multiplexed signals are present.
    pub is_multiplexer: bool,
    /// Present only at some values of a multiplexer of the same message.
    pub multiplexed: Option<Multiplexed>,
}

/// A multiplexed signal's condition.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Multiplexed {
    /// The multiplexer: an index into the message's signals (`Message::signals`, from 0).
    pub switch: usize,
    /// Raw values of the multiplexer that carry the signal, inclusive ranges.
    pub ranges: Vec<(u64, u64)>,
}

impl Signal {
    /// The value table's label for a decoded number, if it has one.
    pub fn label(&self, number: f64) -> Option<&str> {
        let key = number as i64;
        (key as f64 == number)
            .then(|| self.values.iter().find(|(k, _)| *k == key).map(|(_, l)| l.as_str()))
            .flatten()
    }
}

/// An analog input: signal → role through calibration.
#[derive(Clone, Debug, serde::Serialize)]
pub struct AnalogInput {
    /// The role it feeds.
    pub role: RoleId,
    /// Index into [`ChannelMap::signals`].
    pub signal: usize,
    /// Calibration, invert, clamp, deadband.
    pub conditioning: Conditioning,
    /// First-order filter time constant, when filtered.
    pub filter_tau_ms: Option<f64>,
    /// A stale frame faults the bridge.
    pub critical: bool,
    /// The value used while the frame is stale.
    pub safe_value: f64,
}

/// A button or switch.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DiscreteInput {
    /// The role it feeds.
    pub role: RoleId,
    /// Index into [`ChannelMap::signals`].
    pub signal: usize,
    /// Pressed reads as 0.
    pub active_low: bool,
    /// A change must hold this long to count.
    pub debounce_ms: u32,
    /// momentary, toggle or level.
    pub kind: DiscreteKind,
}

/// A numeric output or a motion axis: quantity → signal through scaling.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ScaledOutput {
    /// The quantity it carries.
    pub quantity: RoleId,
    /// Index into [`ChannelMap::signals`].
    pub signal: usize,
    /// From engineering units to the signal value.
    pub scaling: Conditioning,
    /// Largest change per second, engineering units.
    pub slew_per_s: Option<f64>,
    /// Sent while inactive and ramped to on a fault.
    pub neutral: f64,
    /// Motion axes: velocity limit, units per second.
    pub velocity_limit_per_s: Option<f64>,
    /// Motion axes: acceleration limit, units per second squared.
    pub acceleration_limit_per_s2: Option<f64>,
    /// Motion axes: jerk limit, units per second cubed.
    pub jerk_limit_per_s3: Option<f64>,
    /// Motion axes: the following error the motion base's actual position may show.
    pub following_error: Option<FollowingError>,
    /// What the instructor's station calls it, when the profile names it.
    pub label: Option<String>,
}

/// How far, and for how long, a motion axis's actual position may stray from the commanded one.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FollowingError {
    /// The largest difference, engineering units.
    pub limit: f64,
    /// How long it may be exceeded before the bridge faults, ms.
    pub for_ms: u32,
}

/// The default `following_error_ms`.
pub const DEFAULT_FOLLOWING_ERROR_MS: u32 = 200;

/// Default motion limits of an axis the profile gives none, per second, as a fraction of its range.
const DEFAULT_AXIS_VELOCITY: f64 = 0.1;
const DEFAULT_AXIS_ACCELERATION: f64 = 0.2;
/// Default jerk limit, per second, as a multiple of the acceleration limit: a 0.1 s smoothing
/// window, 50 ms of delay.
const DEFAULT_AXIS_JERK_PER_ACCELERATION: f64 = 20.0;
/// The longest jerk-smoothing window a profile may ask for, s.
pub const MAX_JERK_WINDOW_S: f64 = 0.4;

impl ScaledOutput {
    /// This output's range, neutral and motion limits as a motion axis (defaults: 10 % of the
    /// range per second, 20 % per second squared, 20 × the acceleration limit per second cubed).
    pub fn axis_limits(&self) -> crate::cueing::AxisLimits {
        let (low, high) = self.scaling.curve.x_range();
        let acceleration = self.acceleration_limit_per_s2.unwrap_or(DEFAULT_AXIS_ACCELERATION * (high - low));
        crate::cueing::AxisLimits {
            low,
            high,
            neutral: self.neutral,
            velocity: self.velocity_limit_per_s.unwrap_or(DEFAULT_AXIS_VELOCITY * (high - low)),
            acceleration,
            jerk: self.jerk_limit_per_s3.unwrap_or(DEFAULT_AXIS_JERK_PER_ACCELERATION * acceleration),
        }
    }
}

/// A lamp or indicator.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LampOutput {
    /// The indicator it shows.
    pub quantity: RoleId,
    /// Index into [`ChannelMap::signals`].
    pub signal: usize,
    /// Lit is sent as 0.
    pub active_low: bool,
    /// The state sent while inactive.
    pub neutral: bool,
    /// What the instructor's station calls it, when the profile names it.
    pub label: Option<String>,
}

/// Where a frame's id led.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lookup {
    /// Exactly one message has this id.
    Found(usize),
    /// No message has it.
    Unknown,
    /// Several buses have a message with this id; the bus must be named.
    Ambiguous,
}

/// One integer per (bus, id), ordered as the `(bus, CanId)` pairs are: bus, then standard
/// before extended, then the id.
pub(crate) fn lookup_key(bus: usize, id: CanId) -> u64 {
    let (space, raw) = match id {
        CanId::Standard(raw) => (0, u64::from(raw)),
        CanId::Extended(raw) => (1, u64::from(raw)),
    };
    (bus as u64) << 33 | space << 32 | raw
}

/// The motion quantities in pose order: surge, sway, heave, roll, pitch, yaw.
pub const POSE_AXES: [&str; 6] =
    ["motion.surge", "motion.sway", "motion.heave", "motion.roll", "motion.pitch", "motion.yaw"];

/// The platform's actuator positions, leg 1 to 6.
pub const ACTUATOR_AXES: [&str; 6] = [
    "motion.actuator_1",
    "motion.actuator_2",
    "motion.actuator_3",
    "motion.actuator_4",
    "motion.actuator_5",
    "motion.actuator_6",
];

impl ScaledOutput {
    /// The pose axis (0..6, surge to yaw) this motion axis carries, if it is one.
    pub fn pose_axis(&self) -> Option<usize> {
        POSE_AXES.iter().position(|name| *name == self.quantity.spec().name)
    }

    /// The platform actuator (0..6) whose position this motion axis carries, if it is one.
    pub fn actuator(&self) -> Option<usize> {
        ACTUATOR_AXES.iter().position(|name| *name == self.quantity.spec().name)
    }
}

impl ChannelMap {
    /// The envelope limits of the six pose axes, from the `[[motion_axis]]` entries (an axis
    /// the profile does not map is pinned at zero).
    pub fn pose_limits(&self) -> [crate::cueing::AxisLimits; 6] {
        POSE_AXES.map(|name| {
            self.axes
                .iter()
                .find(|a| a.quantity.spec().name == name)
                .map_or(crate::cueing::AxisLimits::PINNED, ScaledOutput::axis_limits)
        })
    }

    /// Reads and compiles a profile file.
    pub fn load(path: &Path) -> Result<ChannelMap, LoadError> {
        let text = read_config(path)?;
        parse(&path.display().to_string(), &text).map_err(LoadError::Invalid)
    }

    /// True when signal `signal` (an index into the message's signals) is present in this
    /// payload: not multiplexed, or its multiplexer reads one of its values and is itself
    /// present (extended multiplexing nests). Allocation-free.
    pub fn is_present(&self, message: usize, signal: usize, payload: &[u8; 64]) -> bool {
        let signals = &self.signals[self.messages[message].signals.clone()];
        let mut at = signal;
        for _ in 0..signals.len() {
            let Some(condition) = &signals[at].multiplexed else { return true };
            let raw = signals[condition.switch].codec.layout.extract(payload);
            if !condition.ranges.iter().any(|&(low, high)| (low..=high).contains(&raw)) {
                return false;
            }
            at = condition.switch;
        }
        false
    }

    /// The message for an id on one bus, or on any bus when `bus` is `None`.
    pub fn find(&self, bus: Option<usize>, id: CanId) -> Lookup {
        if let Some(bus) = bus {
            return self.message_on(bus, id).map_or(Lookup::Unknown, Lookup::Found);
        }
        let mut found = (0..self.buses.len()).filter_map(|bus| self.message_on(bus, id));
        match (found.next(), found.next()) {
            (Some(message), None) => Lookup::Found(message),
            (None, _) => Lookup::Unknown,
            (Some(_), Some(_)) => Lookup::Ambiguous,
        }
    }

    /// The message for an id on a bus, by binary search over integer keys: the real-time lookup.
    pub fn message_on(&self, bus: usize, id: CanId) -> Option<usize> {
        self.keys.binary_search(&lookup_key(bus, id)).ok().map(|at| self.lookup[at].2)
    }

    /// A bus index by name.
    pub fn bus_index(&self, name: &str) -> Option<usize> {
        self.buses.iter().position(|b| b.name == name)
    }

    /// The codecs of one message's signals, in signal order.
    pub fn codecs_of(&self, message: usize) -> &[SignalCodec] {
        &self.codecs[self.messages[message].signals.clone()]
    }

    /// The role or quantity a signal feeds or carries.
    pub fn role_of(&self, channel: Channel) -> RoleId {
        match channel {
            Channel::Analog(i) => self.analogs[i].role,
            Channel::Discrete(i) => self.discretes[i].role,
            Channel::Output(i) => self.outputs[i].quantity,
            Channel::Lamp(i) => self.lamps[i].quantity,
            Channel::Axis(i) => self.axes[i].quantity,
        }
    }

    /// The engineering value a channel reads from its signal's physical value: calibrated for
    /// analog inputs, pressed/lit as 1/0 for buttons and lamps, unscaled back for outputs.
    pub fn engineering_value(&self, channel: Channel, physical: f64) -> f64 {
        let active = |active_low: bool| f64::from(u8::from((physical != 0.0) != active_low));
        match channel {
            Channel::Analog(i) => self.analogs[i].conditioning.apply(physical),
            Channel::Discrete(i) => active(self.discretes[i].active_low),
            Channel::Output(i) => self.outputs[i].scaling.unapply(physical),
            Channel::Lamp(i) => active(self.lamps[i].active_low),
            Channel::Axis(i) => self.axes[i].scaling.unapply(physical),
        }
    }

    /// The values the channel's signal's value table names, as the channel's engineering values,
    /// within its range (a status field's `values`, e.g. mode 2 → `zero`).
    pub fn named_values(&self, channel: Channel) -> Vec<(f64, &str)> {
        let signal = match channel {
            Channel::Analog(i) => self.analogs[i].signal,
            Channel::Discrete(i) => self.discretes[i].signal,
            Channel::Output(i) => self.outputs[i].signal,
            Channel::Lamp(i) => self.lamps[i].signal,
            Channel::Axis(i) => self.axes[i].signal,
        };
        let signal = &self.signals[signal];
        let scaling = signal.codec.scaling;
        let (low, high) = self.engineering_range(channel);
        signal
            .values
            .iter()
            .map(|(raw, name)| {
                (
                    self.engineering_value(channel, *raw as f64 * scaling.factor + scaling.offset),
                    name.as_str(),
                )
            })
            .filter(|(value, _)| value.is_finite() && (low..=high).contains(value))
            .collect()
    }

    /// The signal's physical value that makes a channel read `engineering`: inverse
    /// calibration for analog inputs, 1/0 with polarity for buttons and lamps, scaling for outputs.
    pub fn physical_value(&self, channel: Channel, engineering: f64) -> f64 {
        let level = |active_low: bool| f64::from(u8::from((engineering != 0.0) != active_low));
        match channel {
            Channel::Analog(i) => self.analogs[i].conditioning.unapply(engineering),
            Channel::Discrete(i) => level(self.discretes[i].active_low),
            Channel::Output(i) => self.outputs[i].scaling.apply(engineering),
            Channel::Lamp(i) => level(self.lamps[i].active_low),
            Channel::Axis(i) => self.axes[i].scaling.apply(engineering),
        }
    }

    /// A message's frame with each mapped signal at the engineering value `value_of` gives its
    /// channel (unmapped signals are zero); clamped to what each signal can hold.
    pub fn encode_message(&self, message: usize, value_of: impl Fn(Channel) -> f64) -> crate::frame::Frame {
        let spec = &self.messages[message];
        let mut payload = [0u8; 64];
        for signal in &self.signals[spec.signals.clone()] {
            if let Some(channel) = signal.channel {
                signal.codec.encode(&mut payload, self.physical_value(channel, value_of(channel)));
            }
        }
        crate::frame::Frame::data_frame(spec.id, &payload[..usize::from(spec.dlc)])
            .expect("a profile's dlc is a valid length")
    }

    /// The engineering values a channel spans: its calibration's (an analog input), its
    /// scaling's (an output or an axis), off to on (a button or a lamp).
    pub fn engineering_range(&self, channel: Channel) -> (f64, f64) {
        match channel {
            Channel::Analog(i) => self.analogs[i].conditioning.curve.y_range(),
            Channel::Output(i) => self.outputs[i].scaling.curve.x_range(),
            Channel::Axis(i) => self.axes[i].scaling.curve.x_range(),
            Channel::Discrete(_) | Channel::Lamp(_) => (0.0, 1.0),
        }
    }

    /// The engineering value a channel holds when nothing is driving it: an analog input's
    /// safe value, an output's neutral, a released button, a lamp's neutral state.
    pub fn resting_value(&self, channel: Channel) -> f64 {
        match channel {
            Channel::Analog(i) => self.analogs[i].safe_value,
            Channel::Discrete(_) => 0.0,
            Channel::Output(i) => self.outputs[i].neutral,
            Channel::Lamp(i) => f64::from(u8::from(self.lamps[i].neutral)),
            Channel::Axis(i) => self.axes[i].neutral,
        }
    }
}
