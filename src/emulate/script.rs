//! What the emulated devices do and when: a timed file of steps (`SECONDS role=value ...`, or
//! `SECONDS fault DEVICE WHAT`), each role and device resolved against the profile when the
//! file is read, so nothing compares a string while the devices run; and the demo's console
//! scripts, which `hilbridge demo` and `hilbridge emulate --script demo:KIND` both play.
//!
//! ```text
//! # seconds  what
//! 1.0   console.arm=1
//! 3.0   ballast.main_flood=1 ballast.variable_pump=1
//! 20.0  fault leg_3 silent
//! 21.5  fault leg_3 back
//! 30.0  fault motion estop
//! 40.0  fault cab flood 2000
//! ```

use std::fmt;

use crate::profile::{Channel, ChannelMap};

/// A console script as the demo holds it: from each time on (s), these roles hold these
/// engineering values.
pub type ConsoleScript = &'static [(f64, &'static [(&'static str, f64)])];

/// The UTNRS cab: dive on main ballast, trim, drive, turn, zero mode to surface.
pub const UTNRS_DEMO: ConsoleScript = &[
    (1.0, &[("console.arm", 1.0)]),
    (3.0, &[("ballast.main_flood", 1.0), ("ballast.variable_pump", 1.0)]),
    (8.0, &[("throttle.main", 0.7), ("throttle.aux_left", 0.5), ("throttle.aux_right", 0.5)]),
    (14.0, &[("trim.pitch_forward", 1.0)]),
    (18.0, &[("trim.pitch_forward", 0.0)]),
    (22.0, &[("helm.rudder", 30.0)]),
    (32.0, &[("helm.rudder", 0.0), ("ballast.variable_pump", 0.0)]),
    (40.0, &[("console.zero_mode", 1.0)]),
    (
        41.0,
        &[
            ("console.zero_mode", 0.0),
            ("throttle.main", 0.0),
            ("throttle.aux_left", 0.0),
            ("throttle.aux_right", 0.0),
        ],
    ),
];

/// The SUB 300 console: switch on at INITIAL CONDITION (panning the camera 30° to starboard and
/// tilting it 20° down), RUN with the heading and depth holds,
/// drive ahead, turn to 090 by the setpoint selector, dive on the Z thumbwheel, HOLD, RUN on.
pub const SUB300_DEMO: ConsoleScript = &[
    (1.0, &[("mode.on", 1.0), ("mode.initial_condition", 1.0), ("camera.pan", 0.5), ("camera.tilt", -0.5)]),
    (
        3.0,
        &[
            ("mode.initial_condition", 0.0),
            ("mode.run", 1.0),
            ("heading.auto", 1.0),
            ("depth.auto", 1.0),
            ("camera.pan", 0.0),
            ("camera.tilt", 0.0),
        ],
    ),
    (5.0, &[("joystick.x", 0.6)]),
    (15.0, &[("heading.setpoint", 90.0)]),
    (30.0, &[("joystick.x", 0.0), ("depth.auto", 0.0), ("joystick.z", 0.6)]),
    (40.0, &[("joystick.z", 0.0), ("depth.auto", 1.0)]),
    (45.0, &[("mode.run", 0.0), ("mode.hold", 1.0)]),
    (50.0, &[("mode.hold", 0.0), ("mode.run", 1.0), ("joystick.y", 0.5)]),
];

/// A standard-equations vehicle (the NPS AUV II) on the UTNRS cab: arm, full ahead, dive on
/// the stern planes, level off, turn to starboard, straighten, zero mode.
pub const STANDARD_DEMO: ConsoleScript = &[
    (1.0, &[("console.arm", 1.0)]),
    (2.0, &[("throttle.main", 1.0)]),
    (8.0, &[("helm.stern_angle", -3.0)]),
    (14.0, &[("helm.stern_angle", 3.0)]),
    (18.0, &[("helm.stern_angle", 0.0)]),
    (25.0, &[("helm.rudder", 20.0)]),
    (40.0, &[("helm.rudder", 0.0)]),
    (48.0, &[("console.zero_mode", 1.0)]),
    (49.0, &[("console.zero_mode", 0.0), ("throttle.main", 0.0)]),
];

/// The demo scripts by the name `--script demo:NAME` takes.
pub const DEMO_SCRIPTS: [(&str, ConsoleScript); 3] =
    [("utnrs", UTNRS_DEMO), ("sub300", SUB300_DEMO), ("standard", STANDARD_DEMO)];

/// A device a fault is done to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Device {
    /// The cab's DAQ (every from_rig message that is neither a node's nor the motion base's).
    Cab,
    /// The motion base's controller.
    Motion,
    /// A CANopen node, by its index in the profile.
    Node(usize),
}

/// What is done to a device.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// It stops sending.
    Silent,
    /// Every fault of the device cleared: it sends, follows and answers again.
    Back,
    /// Its frames carry every bit set (the DAQ's analog reads garbage).
    Garbage,
    /// The bus it is on carries this many frames a second of the highest priority besides.
    Flood(u32),
    /// It cycles its power (a node boots again; the motion base disengages).
    Reboot,
    /// A node raises this emergency.
    Emergency(u16),
    /// A drive (or the motion base) faults.
    DriveFault,
    /// A drive's load holds it.
    Stall,
    /// It follows at this fraction of its speed.
    Lag(f64),
    /// Its power stage loses voltage.
    PowerLoss,
    /// The motion base's emergency stop is pressed.
    EmergencyStop,
}

/// What a step does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// The console's control on this channel holds this engineering value.
    Set(Channel, f64),
    /// A fault is done to a device.
    Fault(Device, Fault),
}

/// One step: from `at_ms` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// When, ms from the start.
    pub at_ms: u64,
    /// What.
    pub action: Action,
}

/// A line of a script that cannot be taken.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScriptError {
    /// The file.
    pub file: String,
    /// Its line, from 1.
    pub line: usize,
    /// What is wrong, with a hint.
    pub message: String,
}

impl fmt::Display for ScriptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.message)
    }
}

impl std::error::Error for ScriptError {}

/// The longest script, s (a day).
const MAX_SCRIPT_S: f64 = 86_400.0;

/// Reads a script file's `text` against `map`, in time order (steps at the same time in file
/// order).
pub fn parse(file: &str, text: &str, map: &ChannelMap) -> Result<Vec<Step>, ScriptError> {
    let mut steps = Vec::new();
    for (number, raw) in text.lines().enumerate() {
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let located = |message: String| ScriptError { file: file.to_owned(), line: number + 1, message };
        let mut words = content.split_whitespace();
        let at = words.next().unwrap_or("");
        let seconds = at.parse::<f64>().ok().filter(|s| s.is_finite() && (0.0..=MAX_SCRIPT_S).contains(s)).ok_or_else(|| {
            located(format!("'{at}' is not a time in seconds of 0..={MAX_SCRIPT_S} (hint: each line is SECONDS role=value ... or SECONDS fault DEVICE WHAT)"))
        })?;
        let at_ms = (seconds * 1000.0).round() as u64;
        let rest: Vec<&str> = words.collect();
        for action in parse_command(&rest, map).map_err(located)? {
            steps.push(Step { at_ms, action });
        }
    }
    steps.sort_by_key(|s| s.at_ms);
    Ok(steps)
}

/// One command, a script line without its time (`role=value ...`, or `fault DEVICE WHAT`):
/// what `hilbridge emulate --stdin` takes from a technician or a test.
pub fn parse_command(words: &[&str], map: &ChannelMap) -> Result<Vec<Action>, String> {
    match words {
        [] => Err("nothing to do (hint: role=value, or fault DEVICE WHAT)".to_owned()),
        ["fault", rest @ ..] => {
            parse_fault(rest, map).map(|(device, fault)| vec![Action::Fault(device, fault)])
        }
        settings => settings
            .iter()
            .map(|setting| parse_setting(setting, map).map(|(channel, value)| Action::Set(channel, value)))
            .collect(),
    }
}

/// A console script's steps against `map`; a role the profile does not map is left out (the
/// demo's scripts are written for every vehicle of their console).
pub fn from_console(script: ConsoleScript, map: &ChannelMap) -> Vec<Step> {
    let mut steps = Vec::new();
    for (at, settings) in script {
        for (role, value) in settings.iter() {
            if let Some(channel) = input_channel(map, role) {
                steps
                    .push(Step { at_ms: (at * 1000.0).round() as u64, action: Action::Set(channel, *value) });
            }
        }
    }
    steps
}

/// The input channel `role` is mapped to in `map`.
pub fn input_channel(map: &ChannelMap, role: &str) -> Option<Channel> {
    let id = crate::roles::find(role)?;
    if let Some(i) = map.analogs.iter().position(|a| a.role == id) {
        return Some(Channel::Analog(i));
    }
    map.discretes.iter().position(|d| d.role == id).map(Channel::Discrete)
}

fn parse_setting(setting: &str, map: &ChannelMap) -> Result<(Channel, f64), String> {
    let Some((role, value)) = setting.split_once('=') else {
        return Err(format!("'{setting}' is not role=value (hint: throttle.main=0.7)"));
    };
    let channel = input_channel(map, role).ok_or_else(|| {
        let known: Vec<&str> = map
            .analogs
            .iter()
            .map(|a| a.role.spec().name)
            .chain(map.discretes.iter().map(|d| d.role.spec().name))
            .collect();
        format!("'{role}' is not an input {} maps (hint: its inputs are {})", map.source, known.join(", "))
    })?;
    let (low, high) = map.engineering_range(channel);
    let value = value.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
        format!("{role}: '{value}' is not a finite number (hint: {role} spans {low} to {high})")
    })?;
    if value < low.min(high) || value > high.max(low) {
        return Err(format!("{role}={value} is outside its range {low} to {high}"));
    }
    Ok((channel, value))
}

fn parse_fault(words: &[&str], map: &ChannelMap) -> Result<(Device, Fault), String> {
    let hint = "hint: fault DEVICE silent|back|garbage|flood HZ|reboot|emcy CODE|drive_fault|stall|lag FRACTION|power_loss|estop; DEVICE is cab, motion or a [[canopen_node]] name";
    let [device, what, argument @ ..] = words else {
        return Err(format!("a fault names a device and what ({hint})"));
    };
    let device = match *device {
        "cab" => Device::Cab,
        "motion" => Device::Motion,
        name => {
            let nodes = map.canopen.as_ref().map_or(&[][..], |c| c.nodes.as_slice());
            Device::Node(
                nodes
                    .iter()
                    .position(|n| n.name == name)
                    .ok_or_else(|| format!("no device '{name}' in {} ({hint})", map.source))?,
            )
        }
    };
    let number = |what: &str| -> Result<f64, String> {
        argument
            .first()
            .and_then(|a| parse_number(a))
            .filter(|n| n.is_finite())
            .ok_or_else(|| format!("{what} needs a number ({hint})"))
    };
    let fault = match *what {
        "silent" => Fault::Silent,
        "back" => Fault::Back,
        "garbage" => Fault::Garbage,
        "flood" => {
            let rate = number("flood")?;
            if !(1.0..=20_000.0).contains(&rate) {
                return Err(format!("flood {rate}: a rate of 1..=20000 frames a second ({hint})"));
            }
            Fault::Flood(rate as u32)
        }
        "reboot" => Fault::Reboot,
        "emcy" => {
            let code = number("emcy")?;
            if !(0.0..=65_535.0).contains(&code) || code.fract() != 0.0 {
                return Err(format!("emcy {code}: a code of 0..=0xFFFF ({hint})"));
            }
            Fault::Emergency(code as u16)
        }
        "drive_fault" => Fault::DriveFault,
        "stall" => Fault::Stall,
        "lag" => {
            let fraction = number("lag")?;
            if !(0.0..=1.0).contains(&fraction) {
                return Err(format!("lag {fraction}: a fraction of 0..=1 of its speed ({hint})"));
            }
            Fault::Lag(fraction)
        }
        "power_loss" => Fault::PowerLoss,
        "estop" => Fault::EmergencyStop,
        other => return Err(format!("'{other}' is not a fault ({hint})")),
    };
    if !can_have(map, device, fault) {
        return Err(format!(
            "{} cannot have '{what}' (hint: garbage is the cab's or the motion base's; emcy a node's; drive_fault, stall, lag and power_loss a drive's or the motion base's; estop the motion base's)",
            words[0]
        ));
    }
    Ok((device, fault))
}

/// Whether `device` can have `fault`.
fn can_have(map: &ChannelMap, device: Device, fault: Fault) -> bool {
    let is_drive = |at: usize| map.canopen.as_ref().is_some_and(|c| c.nodes[at].drive.is_some());
    match (device, fault) {
        (_, Fault::Silent | Fault::Back | Fault::Reboot | Fault::Flood(_)) => true,
        (Device::Cab | Device::Motion, Fault::Garbage) => true,
        (
            Device::Motion,
            Fault::DriveFault | Fault::Stall | Fault::Lag(_) | Fault::PowerLoss | Fault::EmergencyStop,
        ) => true,
        (Device::Node(_), Fault::Emergency(_)) => true,
        (Device::Node(at), Fault::DriveFault | Fault::Stall | Fault::Lag(_) | Fault::PowerLoss) => {
            is_drive(at)
        }
        _ => false,
    }
}

/// A decimal or `0x` hexadecimal number.
fn parse_number(text: &str) -> Option<f64> {
    match text.strip_prefix("0x").or_else(|| text.strip_prefix("0X")) {
        Some(hex) => u32::from_str_radix(hex, 16).ok().map(f64::from),
        None => text.parse().ok(),
    }
}
