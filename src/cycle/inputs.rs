//! The input image (the seeds' CIV, "convert input variables"): frames in, conditioned
//! engineering values and debounced buttons out, each stamped with when its frame was last seen.
//!
//! Frames are ingested as they are drained; [`InputImage::condition`] runs once per cycle:
//! calibration (through the channel map), first-order filters, debounce, toggles and pulses,
//! and staleness: a stale analog input reads its safe value, a stale button reads released
//! (its debounced history is kept, so its return is not mistaken for a fresh press). Then [`InputImage::controls`] maps
//! roles onto the vehicle's controls. Time is the cycle counter: nothing here reads a clock.

use super::vehicle::VehicleControls;
use crate::frame::{Frame, FrameKind};
use crate::profile::{Channel, ChannelMap, DiscreteKind};
use crate::rov::vehicle::RovMode;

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
    physical: Option<f64>,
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
    analogs: Vec<AnalogSlot>,
    discretes: Vec<DiscreteSlot>,
    last_seen: Vec<Option<u64>>,
    scratch: Vec<f64>,
    targets: Vec<Option<Target>>,
    discrete_targets: Vec<Option<Target>>,
    /// Frame counters.
    pub counters: InputCounters,
}

/// Which control a role drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Target {
    ThrottleMain,
    ThrottleAthwartship,
    ThrottleAuxLeft,
    ThrottleAuxRight,
    Rudder,
    Stern,
    Bow,
    VariableBallast,
    CurrentSpeed,
    CurrentDirection,
    Altitude,
    MainFlood,
    DropWeight(usize),
    TrimPitchForward,
    TrimPitchAft,
    TrimRollPort,
    TrimRollStarboard,
    ZeroMode,
    Freeze,
    Start,
    Arm,
    FailMain,
    FailAthwartship,
    FailAux,
    FailTrim,
    JoystickX,
    JoystickY,
    JoystickTwist,
    JoystickZ,
    TrimX,
    TrimY,
    TrimYaw,
    HeadingSelector,
    HeadingAuto,
    DepthAuto,
    Selector(SelectorPosition),
}

/// A contact of the SUB 300's simulator mode selector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SelectorPosition {
    On,
    InitialCondition,
    Run,
    Hold,
}

/// What the mode selector's contacts read this cycle.
#[derive(Clone, Copy, Debug, Default)]
struct Selector {
    stale: bool,
    on: Option<bool>,
    positions_mapped: bool,
    initial_condition: bool,
    run: bool,
    hold: bool,
}

impl Selector {
    fn read(&mut self, position: SelectorPosition, fresh: bool, on: bool) {
        self.stale |= !fresh;
        match position {
            SelectorPosition::On => self.on = Some(on),
            SelectorPosition::InitialCondition => self.initial_condition = on,
            SelectorPosition::Run => self.run = on,
            SelectorPosition::Hold => self.hold = on,
        }
        self.positions_mapped |= position != SelectorPosition::On;
    }

    /// The mode the contacts select. A console without a selector runs. A stale selector, or
    /// one between positions, holds: neither may throw a session back to its start.
    fn mode(&self) -> RovMode {
        if self.on.is_none() && !self.positions_mapped {
            return RovMode::Run;
        }
        if self.stale {
            return RovMode::Hold;
        }
        if self.on == Some(false) {
            return RovMode::Off;
        }
        match (self.positions_mapped, self.hold, self.initial_condition, self.run) {
            (false, ..) => RovMode::Run,
            (true, true, ..) => RovMode::Hold,
            (true, false, true, _) => RovMode::InitialCondition,
            (true, false, false, true) => RovMode::Run,
            (true, false, false, false) => RovMode::Hold,
        }
    }
}

fn target_of(role: &str) -> Option<Target> {
    let target = match role {
        "throttle.main" => Target::ThrottleMain,
        "throttle.athwartship" => Target::ThrottleAthwartship,
        "throttle.aux_left" => Target::ThrottleAuxLeft,
        "throttle.aux_right" => Target::ThrottleAuxRight,
        "helm.rudder" => Target::Rudder,
        "helm.stern_angle" => Target::Stern,
        "helm.bow_angle" => Target::Bow,
        "ballast.variable_pump" => Target::VariableBallast,
        "instructor.current_speed" => Target::CurrentSpeed,
        "instructor.current_direction" => Target::CurrentDirection,
        "instructor.altitude" => Target::Altitude,
        "ballast.main_flood" => Target::MainFlood,
        "ballast.drop_weight_1" => Target::DropWeight(0),
        "ballast.drop_weight_2" => Target::DropWeight(1),
        "ballast.drop_weight_3" => Target::DropWeight(2),
        "ballast.drop_weight_4" => Target::DropWeight(3),
        "trim.pitch_forward" => Target::TrimPitchForward,
        "trim.pitch_aft" => Target::TrimPitchAft,
        "trim.roll_port" => Target::TrimRollPort,
        "trim.roll_starboard" => Target::TrimRollStarboard,
        "console.zero_mode" => Target::ZeroMode,
        "console.freeze" => Target::Freeze,
        "console.start" => Target::Start,
        "console.arm" => Target::Arm,
        "instructor.fail_main_thruster" => Target::FailMain,
        "instructor.fail_athwartship_thruster" => Target::FailAthwartship,
        "instructor.fail_aux_thrusters" => Target::FailAux,
        "instructor.fail_trim_pump" => Target::FailTrim,
        "joystick.x" => Target::JoystickX,
        "joystick.y" => Target::JoystickY,
        "joystick.twist" => Target::JoystickTwist,
        "joystick.z" => Target::JoystickZ,
        "joystick.trim_x" => Target::TrimX,
        "joystick.trim_y" => Target::TrimY,
        "joystick.trim_yaw" => Target::TrimYaw,
        "heading.setpoint" => Target::HeadingSelector,
        "heading.auto" => Target::HeadingAuto,
        "depth.auto" => Target::DepthAuto,
        "mode.on" => Target::Selector(SelectorPosition::On),
        "mode.initial_condition" => Target::Selector(SelectorPosition::InitialCondition),
        "mode.run" => Target::Selector(SelectorPosition::Run),
        "mode.hold" => Target::Selector(SelectorPosition::Hold),
        _ => return None,
    };
    Some(target)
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
    /// An image for the map's inputs, nothing seen yet.
    pub fn new(map: &ChannelMap) -> InputImage {
        let targets = map.analogs.iter().map(|a| target_of(a.role.spec().name)).collect();
        let discrete_targets = map.discretes.iter().map(|d| target_of(d.role.spec().name)).collect();
        InputImage {
            analogs: vec![AnalogSlot::default(); map.analogs.len()],
            discretes: vec![DiscreteSlot::default(); map.discretes.len()],
            last_seen: vec![None; map.messages.len()],
            scratch: vec![0.0; 512],
            targets,
            discrete_targets,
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

    /// Conditions every input for cycle `tick` of length `dt_s`; returns the staleness found.
    pub fn condition(&mut self, map: &ChannelMap, tick: u64, dt_s: f64) -> Staleness {
        let mut staleness = Staleness::default();
        for (message, seen) in self.last_seen.iter().enumerate() {
            if map.messages[message].timeout_ms.is_some() && Self::is_stale(map, *seen, message, tick, dt_s) {
                staleness.stale_messages += 1;
            }
        }
        for (slot, analog) in self.analogs.iter_mut().zip(&map.analogs) {
            let message = map.signals[analog.signal].message;
            let stale = Self::is_stale(map, self.last_seen[message], message, tick, dt_s);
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
            slot.value = match analog.filter_tau_ms {
                Some(tau_ms) if slot.filtered => {
                    slot.value + (reading - slot.value) * (1.0 - (-dt_s * 1000.0 / tau_ms).exp())
                }
                _ => reading,
            };
            slot.filtered = true;
        }
        for (slot, discrete) in self.discretes.iter_mut().zip(&map.discretes) {
            let message = map.signals[discrete.signal].message;
            slot.fresh = !Self::is_stale(map, self.last_seen[message], message, tick, dt_s);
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
        dt_s: f64,
    ) -> impl Iterator<Item = usize> + 'a {
        (0..self.last_seen.len()).filter(move |&m| {
            map.messages[m].timeout_ms.is_some() && Self::is_stale(map, self.last_seen[m], m, tick, dt_s)
        })
    }

    /// The vehicle's controls and the console's requests to the bridge. Without an arm switch,
    /// the SUB 300's ON/OFF switch arms and disarms the outputs.
    pub fn controls(&self, map: &ChannelMap) -> (VehicleControls, ConsoleRequests) {
        let mut reading = ConsoleReading::default();
        for (index, target) in self.targets.iter().enumerate() {
            if let Some(target) = target {
                analog_control(&mut reading.controls, *target, self.analogs[index].value);
            }
        }
        for (index, target) in self.discrete_targets.iter().enumerate() {
            if let Some(target) = target {
                let fresh = self.discretes[index].fresh;
                reading.discrete(*target, fresh, fresh && self.discrete(index, map.discretes[index].kind));
            }
        }
        reading.finish()
    }
}

/// The console's buttons and switches as they are read, role by role, before they are
/// combined (trim pairs, the mode selector's contacts, the arm switch over the ON switch).
#[derive(Default)]
struct ConsoleReading {
    controls: VehicleControls,
    requests: ConsoleRequests,
    trim: [i8; 4],
    selector: Selector,
    arm_switch: Option<Option<bool>>,
}

impl ConsoleReading {
    /// One discrete input: `on` is its state, `fresh` whether its frame is.
    fn discrete(&mut self, target: Target, fresh: bool, on: bool) {
        let c = &mut self.controls.submersible;
        match target {
            Target::MainFlood => c.main_ballast_flood = on,
            Target::DropWeight(n) => c.drop_weight[n] = on,
            Target::TrimPitchForward => self.trim[0] = i8::from(on),
            Target::TrimPitchAft => self.trim[1] = i8::from(on),
            Target::TrimRollPort => self.trim[2] = i8::from(on),
            Target::TrimRollStarboard => self.trim[3] = i8::from(on),
            Target::ZeroMode => c.zero_mode = on,
            Target::Freeze => c.freeze = on,
            Target::Start => self.requests.start = on,
            Target::Arm => self.arm_switch = Some(fresh.then_some(on)),
            Target::FailMain => c.failures.main_thruster = on,
            Target::FailAthwartship => c.failures.athwartship_thruster = on,
            Target::FailAux => c.failures.aux_thrusters = on,
            Target::FailTrim => c.failures.trim_pump = on,
            Target::HeadingAuto => self.controls.rov.heading_auto = on,
            Target::DepthAuto => self.controls.rov.depth_auto = on,
            Target::Selector(position) => {
                self.selector.read(position, fresh, on);
                if position == SelectorPosition::On {
                    self.requests.arm = fresh.then_some(on);
                }
            }
            _ => {}
        }
    }

    /// The controls and requests: trim pairs combined, the selector's mode, and the arm switch
    /// (when the profile maps one) in place of the ON switch.
    fn finish(mut self) -> (VehicleControls, ConsoleRequests) {
        if let Some(arm) = self.arm_switch {
            self.requests.arm = arm;
        }
        let sub = &mut self.controls.submersible;
        sub.trim_pitch = self.trim[0] - self.trim[1];
        sub.trim_roll = self.trim[3] - self.trim[2];
        self.controls.rov.mode = self.selector.mode();
        (self.controls, self.requests)
    }
}

/// Puts one conditioned analog value where its role sends it.
fn analog_control(controls: &mut VehicleControls, target: Target, value: f64) {
    let (c, sticks) = (&mut controls.submersible, &mut controls.rov.sticks);
    match target {
        Target::ThrottleMain => c.throttle_main = value,
        Target::ThrottleAthwartship => c.throttle_athwartship = value,
        Target::ThrottleAuxLeft => c.throttle_aux_left = value,
        Target::ThrottleAuxRight => c.throttle_aux_right = value,
        Target::Rudder => c.rudder_deg = value,
        Target::Stern => c.stern_deg = value,
        Target::Bow => c.bow_deg = value,
        Target::VariableBallast => c.variable_ballast_pump = value,
        Target::CurrentSpeed => c.current_speed_kn = value,
        Target::CurrentDirection => c.current_direction_deg = value,
        Target::Altitude => c.altitude_input_ft = Some(value),
        Target::JoystickX => sticks.x = value,
        Target::JoystickY => sticks.y = value,
        Target::JoystickTwist => sticks.twist = value,
        Target::JoystickZ => sticks.z = value,
        Target::TrimX => sticks.trim_x = value,
        Target::TrimY => sticks.trim_y = value,
        Target::TrimYaw => sticks.trim_yaw = value,
        Target::HeadingSelector => controls.rov.heading_selector_deg = value,
        _ => {}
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

#[cfg(test)]
mod tests {
    use super::*;

    fn selector(contacts: &[(SelectorPosition, bool, bool)]) -> RovMode {
        let mut selector = Selector::default();
        for &(position, fresh, on) in contacts {
            selector.read(position, fresh, on);
        }
        selector.mode()
    }

    #[test]
    fn the_mode_selector_reads_as_the_seed_names_its_positions_and_holds_when_unsure() {
        use SelectorPosition::{Hold, InitialCondition, On, Run};
        let fresh = |position, on| (position, true, on);
        let all = |on: bool, ic: bool, run: bool, hold: bool| {
            selector(&[fresh(On, on), fresh(InitialCondition, ic), fresh(Run, run), fresh(Hold, hold)])
        };
        assert_eq!(all(false, false, true, false), RovMode::Off, "OFF whatever the selector says");
        assert_eq!(all(true, true, false, false), RovMode::InitialCondition);
        assert_eq!(all(true, false, true, false), RovMode::Run);
        assert_eq!(all(true, false, false, true), RovMode::Hold);
        assert_eq!(all(true, false, true, true), RovMode::Hold, "two contacts: HOLD wins");
        assert_eq!(all(true, false, false, false), RovMode::Hold, "between positions");
        let stale = selector(&[fresh(On, true), (Run, false, false)]);
        assert_eq!(stale, RovMode::Hold, "a stale contact holds, never resets");
        assert_eq!(selector(&[]), RovMode::Run, "a console without a selector runs");
        assert_eq!(selector(&[fresh(On, true)]), RovMode::Run, "only an ON switch: on runs");
    }
}
