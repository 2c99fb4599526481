//! Commands to a running bridge from outside its buses (the instructor's station, a tool):
//! arm and disarm, the runtime modes, the ocean current and its turbulence, failures, the
//! pilot's visibility and zoom. They arrive through a bounded
//! box that the cycle drains at the start of each step without allocating or waiting, so a
//! command takes effect at a cycle boundary, and a recording that logs the applied commands by
//! cycle replays bit for bit.

use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};

use crate::dis::contacts::Nearest;
use crate::dynamics::turbulence::TurbulenceSettings;
use crate::dynamics::{Current, Mode};
use crate::view::settings::{FIELD_OF_VIEW_BOUNDS_DEG, MAX_VISIBILITY_M};

/// Commands the cycle applies in one step at most; the rest wait for the next.
pub const MAX_COMMANDS_PER_CYCLE: usize = 16;

/// Commands that may wait in the box.
pub const COMMAND_BOX_SIZE: usize = 64;

/// Fastest current the instructor can set, m/s (about 19 kn).
pub const MAX_CURRENT_M_S: f64 = 10.0;

/// Strongest turbulence the instructor can set (σ of the horizontal gusts), m/s.
pub const MAX_TURBULENCE_M_S: f64 = 2.0;

/// The turbulence's correlation times the instructor can set, s.
pub const TURBULENCE_TIME_SCALE_S: std::ops::RangeInclusive<f64> = 0.5..=3600.0;

/// One command to the bridge.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", tag = "command")]
pub enum Command {
    /// Arm the outputs, as the arm switch's rising edge does (after a fault: START again, then
    /// armed once the I/O check passes).
    Arm,
    /// Disarm: outputs ramp to neutral, as the arm switch's falling edge does.
    Disarm,
    /// Emergency stop: a fault at once (the motion base parks along its fault ramp, every
    /// output goes to neutral), latched: nothing arms until [`Command::ResetEmergencyStop`].
    EmergencyStop,
    /// Releases a latched emergency stop; the rig stays in its fault until START or the arm
    /// switch starts it again.
    ResetEmergencyStop,
    /// Hold the vehicle in normal mode (SUB 300: RUN), whatever the console's mode buttons say.
    Normal,
    /// Hold it in freeze (SUB 300: HOLD).
    Freeze,
    /// Hold it in zero mode (SUB 300: INITIAL CONDITION).
    Zero,
    /// Give the mode back to the console.
    ConsoleMode,
    /// Set the ocean current.
    SetCurrent {
        /// Speed, m/s.
        speed_m_s: f64,
        /// The direction it sets towards, degrees true.
        towards_deg: f64,
    },
    /// Give the current back to the console or the profile.
    ClearCurrent,
    /// Blow turbulence over the current: seeded Gauss–Markov gusts of `intensity_m_s` (σ,
    /// horizontal; half that vertically) with correlation time `time_scale_s`.
    SetTurbulence {
        /// σ of the horizontal gusts, m/s.
        intensity_m_s: f64,
        /// Their correlation time, s.
        time_scale_s: f64,
        /// The seed of the gust sequence.
        seed: u64,
    },
    /// Calm the turbulence.
    ClearTurbulence,
    /// Put the vehicle at a place and heading, level, moving ahead at a speed (0: at rest), as
    /// its new initial condition; taken only while the vehicle does not move (in freeze, or
    /// before the rig is ready).
    Reposition {
        /// North of the simulation's origin, m.
        north_m: f64,
        /// East of it, m.
        east_m: f64,
        /// Depth, m.
        depth_m: f64,
        /// Heading, degrees true.
        heading_deg: f64,
        /// Speed ahead, m/s (absent in a recording made before speeds: 0).
        #[serde(default)]
        speed_m_s: f64,
    },
    /// Set failure `index` of the vehicle's list.
    SetFailure {
        /// Its index in the vehicle's failures.
        index: u8,
    },
    /// Clear failure `index`.
    ClearFailure {
        /// Its index in the vehicle's failures.
        index: u8,
    },
    /// How far the pilot sees through the water, m (absent: infinite visibility).
    SetVisibility {
        /// The range, m: above 0 and up to 10,000.
        #[serde(default)]
        visibility_m: Option<f64>,
    },
    /// The camera's vertical field of view (its zoom), degrees, held inside the profile's
    /// `view.zoom_limits_deg`.
    SetFieldOfView {
        /// Degrees, 1..=150.
        field_of_view_deg: f64,
    },
    /// The nearest other entity of the exercise (from the DIS gateway), for the
    /// `exercise.*` quantities.
    SetNearestContact(Nearest),
    /// The exercise holds no other entity.
    ClearContacts,
}

/// Why a command was refused before it reached the cycle.
#[derive(Clone, Debug, PartialEq)]
pub enum CommandError {
    /// A number that is not finite or out of its range.
    OutOfRange {
        /// Which value.
        what: &'static str,
        /// The value.
        value: f64,
        /// The range it must be in.
        range: &'static str,
    },
    /// The vehicle has no failure of that index.
    NoSuchFailure {
        /// The index asked for.
        index: u8,
        /// The vehicle's failures.
        known: &'static [&'static str],
    },
    /// The box is full: the cycle is not draining it (stopped or stalled).
    Full,
    /// The bridge has stopped.
    Stopped,
}

impl std::fmt::Display for CommandError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CommandError::OutOfRange { what, value, range } => {
                write!(f, "{what} {value} is outside {range}")
            }
            CommandError::NoSuchFailure { index, known: [] } => {
                write!(f, "no failure {index}: this vehicle has no failures to set")
            }
            CommandError::NoSuchFailure { index, known } => {
                write!(f, "no failure {index} (hint: 0..{}: {})", known.len(), known.join(", "))
            }
            CommandError::Full => write!(f, "the command box is full (hint: the cycle is not running)"),
            CommandError::Stopped => write!(f, "the bridge has stopped"),
        }
    }
}

impl std::error::Error for CommandError {}

impl Command {
    /// True for the commands only the rig's own front ends give (the DIS gateway's contact
    /// updates): never taken from the instructor's station.
    pub fn is_internal(&self) -> bool {
        matches!(self, Command::SetNearestContact(_) | Command::ClearContacts)
    }

    /// Checks the command's numbers, and a failure's index against the vehicle's `failures`.
    pub fn check(&self, failures: &'static [&'static str]) -> Result<(), CommandError> {
        match *self {
            Command::SetCurrent { speed_m_s, towards_deg } => {
                if !(speed_m_s.is_finite() && (0.0..=MAX_CURRENT_M_S).contains(&speed_m_s)) {
                    let (what, range) = ("current speed m/s", "0..=10");
                    return Err(CommandError::OutOfRange { what, value: speed_m_s, range });
                }
                if !(towards_deg.is_finite() && (-360.0..=360.0).contains(&towards_deg)) {
                    let (what, range) = ("current direction deg", "-360..=360");
                    return Err(CommandError::OutOfRange { what, value: towards_deg, range });
                }
                Ok(())
            }
            Command::SetTurbulence { intensity_m_s, time_scale_s, .. } => {
                if !(intensity_m_s.is_finite() && (0.0..=MAX_TURBULENCE_M_S).contains(&intensity_m_s)) {
                    let (what, range) = ("turbulence intensity m/s", "0..=2");
                    return Err(CommandError::OutOfRange { what, value: intensity_m_s, range });
                }
                if !(time_scale_s.is_finite() && TURBULENCE_TIME_SCALE_S.contains(&time_scale_s)) {
                    let (what, range) = ("turbulence time scale s", "0.5..=3600");
                    return Err(CommandError::OutOfRange { what, value: time_scale_s, range });
                }
                Ok(())
            }
            Command::SetVisibility { visibility_m: Some(v) }
                if !(v.is_finite() && v > 0.0 && v <= MAX_VISIBILITY_M) =>
            {
                Err(CommandError::OutOfRange { what: "visibility m", value: v, range: "above 0 up to 10000" })
            }
            Command::SetFieldOfView { field_of_view_deg: v }
                if !(v.is_finite()
                    && (FIELD_OF_VIEW_BOUNDS_DEG.0..=FIELD_OF_VIEW_BOUNDS_DEG.1).contains(&v)) =>
            {
                Err(CommandError::OutOfRange { what: "field of view deg", value: v, range: "1..=150" })
            }
            Command::SetNearestContact(nearest) => check_nearest(&nearest),
            Command::Reposition { north_m, east_m, depth_m, heading_deg, speed_m_s } => {
                check_reposition(north_m, east_m, depth_m, heading_deg, speed_m_s)
            }
            Command::SetFailure { index } | Command::ClearFailure { index }
                if usize::from(index) >= failures.len().min(32) =>
            {
                Err(CommandError::NoSuchFailure { index, known: failures })
            }
            _ => Ok(()),
        }
    }

    /// The turbulence this command sets, if it sets one.
    pub fn turbulence(&self) -> Option<TurbulenceSettings> {
        match *self {
            Command::SetTurbulence { intensity_m_s, time_scale_s, seed } => {
                Some(TurbulenceSettings { intensity_m_s, time_scale_s, seed })
            }
            _ => None,
        }
    }

    /// The current this command sets, if it sets one.
    pub fn current(&self) -> Option<Current> {
        match *self {
            Command::SetCurrent { speed_m_s, towards_deg } => Some(Current::towards(speed_m_s, towards_deg)),
            _ => None,
        }
    }

    /// The instructor's mode after this command, from `mode` before it.
    pub fn mode(&self, mode: Option<Mode>) -> Option<Mode> {
        match self {
            Command::Normal => Some(Mode::Normal),
            Command::Freeze => Some(Mode::Freeze),
            Command::Zero => Some(Mode::Zero),
            Command::ConsoleMode => None,
            _ => mode,
        }
    }
}

/// The ranges an exercise contact's numbers must lie in: at least the one contact it is, and no
/// How far from the simulation's origin a reposition may put the vehicle, m.
pub const MAX_REPOSITION_M: f64 = 100_000.0;

/// The deepest a reposition may put the vehicle, m.
pub const MAX_REPOSITION_DEPTH_M: f64 = 11_000.0;

/// The fastest a reposition may start the vehicle, m/s.
pub const MAX_REPOSITION_SPEED_M_S: f64 = 20.0;

/// A reposition's place: finite, within [`MAX_REPOSITION_M`] of the origin, 0..=11,000 m deep,
/// a heading of -360..=360°, a speed of 0..=20 m/s.
fn check_reposition(
    north_m: f64,
    east_m: f64,
    depth_m: f64,
    heading_deg: f64,
    speed_m_s: f64,
) -> Result<(), CommandError> {
    let checks: [(&'static str, f64, std::ops::RangeInclusive<f64>, &'static str); 5] = [
        ("reposition north m", north_m, -MAX_REPOSITION_M..=MAX_REPOSITION_M, "-100000..=100000"),
        ("reposition east m", east_m, -MAX_REPOSITION_M..=MAX_REPOSITION_M, "-100000..=100000"),
        ("reposition depth m", depth_m, 0.0..=MAX_REPOSITION_DEPTH_M, "0..=11000"),
        ("reposition heading deg", heading_deg, -360.0..=360.0, "-360..=360"),
        ("reposition speed m/s", speed_m_s, 0.0..=MAX_REPOSITION_SPEED_M_S, "0..=20"),
    ];
    match checks.into_iter().find(|(_, value, range, _)| !(value.is_finite() && range.contains(value))) {
        Some((what, value, _, range)) => Err(CommandError::OutOfRange { what, value, range }),
        None => Ok(()),
    }
}

/// more than the gateway's table holds.
fn check_nearest(nearest: &Nearest) -> Result<(), CommandError> {
    let contacts = f64::from(nearest.contacts);
    if !(1.0..=crate::dis::contacts::MAX_CONTACTS as f64).contains(&contacts) {
        return Err(CommandError::OutOfRange { what: "contacts", value: contacts, range: "1..=512" });
    }
    let checks: [(&'static str, f64, &'static str, std::ops::RangeInclusive<f64>); 4] = [
        ("contact range m", nearest.range_m, "0..=1e8", 0.0..=1e8),
        ("contact bearing deg", nearest.bearing_deg, "0..=360", 0.0..=360.0),
        ("contact relative bearing deg", nearest.relative_bearing_deg, "-180..=180", -180.0..=180.0),
        ("contact depth m", nearest.depth_m, "-1e8..=1e8", -1e8..=1e8),
    ];
    for (what, value, range, allowed) in checks {
        if !(value.is_finite() && allowed.contains(&value)) {
            return Err(CommandError::OutOfRange { what, value, range });
        }
    }
    Ok(())
}

/// The sending end of a bridge's command box: cloneable, checked, never blocking.
#[derive(Clone, Debug)]
pub struct CommandSender {
    sender: SyncSender<Command>,
    failures: &'static [&'static str],
}

impl CommandSender {
    /// Checks `command` and puts it in the box for the next cycle.
    pub fn send(&self, command: Command) -> Result<(), CommandError> {
        command.check(self.failures)?;
        self.sender.try_send(command).map_err(|error| match error {
            TrySendError::Full(_) => CommandError::Full,
            TrySendError::Disconnected(_) => CommandError::Stopped,
        })
    }

    /// The vehicle's failures, by index.
    pub fn failures(&self) -> &'static [&'static str] {
        self.failures
    }
}

/// A command box: the sender for the cold side, the receiver for the cycle.
pub fn command_box(failures: &'static [&'static str]) -> (CommandSender, Receiver<Command>) {
    let (sender, receiver) = sync_channel(COMMAND_BOX_SIZE);
    (CommandSender { sender, failures }, receiver)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_emergency_stop_and_its_reset_are_station_commands_by_their_json_names() {
        for (json, command) in [
            (r#"{"command":"emergency_stop"}"#, Command::EmergencyStop),
            (r#"{"command":"reset_emergency_stop"}"#, Command::ResetEmergencyStop),
        ] {
            assert_eq!(serde_json::from_str::<Command>(json).unwrap(), command);
            assert_eq!(serde_json::to_string(&command).unwrap(), json);
            assert!(!command.is_internal() && command.check(&[]).is_ok());
            assert_eq!(command.mode(Some(Mode::Freeze)), Some(Mode::Freeze), "the mode is left as it is");
        }
    }

    #[test]
    fn bad_numbers_and_unknown_failures_are_refused_before_the_cycle() {
        let (sender, receiver) = command_box(&["main_thruster"]);
        assert_eq!(sender.failures(), ["main_thruster"], "the sender names the vehicle's failures");
        for speed in [f64::NAN, f64::INFINITY, -0.1, 10.5] {
            let refused = sender.send(Command::SetCurrent { speed_m_s: speed, towards_deg: 0.0 });
            assert!(matches!(refused, Err(CommandError::OutOfRange { .. })), "{speed}");
        }
        for direction in [f64::NAN, 360.5, -400.0] {
            let refused = sender.send(Command::SetCurrent { speed_m_s: 1.0, towards_deg: direction });
            assert!(
                matches!(refused, Err(CommandError::OutOfRange { what: "current direction deg", .. })),
                "{direction}"
            );
        }
        let turbulence =
            |intensity_m_s, time_scale_s| Command::SetTurbulence { intensity_m_s, time_scale_s, seed: 1 };
        for (intensity, time_scale, named) in [
            (2.5, 10.0, "turbulence intensity m/s"),
            (-0.1, 10.0, "turbulence intensity m/s"),
            (0.5, 0.1, "turbulence time scale s"),
            (0.5, 4000.0, "turbulence time scale s"),
        ] {
            match sender.send(turbulence(intensity, time_scale)) {
                Err(CommandError::OutOfRange { what, .. }) => assert_eq!(what, named),
                other => panic!("{intensity} m/s over {time_scale} s not refused: {other:?}"),
            }
        }
        assert!(receiver.try_recv().is_err(), "nothing refused reaches the cycle");
        sender.send(turbulence(0.5, 10.0)).unwrap();
        assert_eq!(receiver.try_recv(), Ok(turbulence(0.5, 10.0)));
        let unknown = sender.send(Command::SetFailure { index: 1 }).unwrap_err();
        assert_eq!(unknown.to_string(), "no failure 1 (hint: 0..1: main_thruster)");
        sender.send(Command::SetFailure { index: 0 }).unwrap();
        assert_eq!(receiver.try_recv(), Ok(Command::SetFailure { index: 0 }));
        for _ in 0..COMMAND_BOX_SIZE {
            sender.send(Command::Arm).unwrap();
        }
        assert_eq!(sender.send(Command::Arm), Err(CommandError::Full), "bounded, never blocking");
        drop(receiver);
        assert_eq!(sender.send(Command::Disarm), Err(CommandError::Stopped));
    }

    #[test]
    fn a_nearest_contact_outside_its_ranges_is_refused_naming_the_number() {
        let (sender, receiver) = command_box(&[]);
        let ship = Nearest {
            contacts: 3,
            range_m: 1200.0,
            bearing_deg: 45.0,
            relative_bearing_deg: -20.0,
            depth_m: 0.0,
        };
        let bad = [
            (Nearest { contacts: 0, ..ship }, "contacts"),
            (Nearest { contacts: 513, ..ship }, "contacts"),
            (Nearest { range_m: -1.0, ..ship }, "contact range m"),
            (Nearest { range_m: 2e8, ..ship }, "contact range m"),
            (Nearest { bearing_deg: 360.5, ..ship }, "contact bearing deg"),
            (Nearest { relative_bearing_deg: f64::NAN, ..ship }, "contact relative bearing deg"),
            (Nearest { depth_m: f64::INFINITY, ..ship }, "contact depth m"),
        ];
        for (nearest, named) in bad {
            match sender.send(Command::SetNearestContact(nearest)) {
                Err(CommandError::OutOfRange { what, .. }) => assert_eq!(what, named, "{nearest:?}"),
                other => panic!("{nearest:?} not refused: {other:?}"),
            }
        }
        assert!(receiver.try_recv().is_err(), "nothing refused reaches the cycle");
        sender.send(Command::SetNearestContact(ship)).unwrap();
        assert_eq!(receiver.try_recv(), Ok(Command::SetNearestContact(ship)));
    }

    #[test]
    fn the_mode_commands_set_the_instructors_mode_and_console_mode_hands_it_back() {
        for before in [None, Some(Mode::Normal), Some(Mode::Freeze), Some(Mode::Zero)] {
            assert_eq!(Command::Normal.mode(before), Some(Mode::Normal), "{before:?}");
            assert_eq!(Command::Freeze.mode(before), Some(Mode::Freeze), "{before:?}");
            assert_eq!(Command::Zero.mode(before), Some(Mode::Zero), "{before:?}");
            assert_eq!(Command::ConsoleMode.mode(before), None, "{before:?}");
            assert_eq!(Command::Arm.mode(before), before, "other commands leave it");
        }
    }

    #[test]
    fn commands_serialise_as_tagged_json() {
        let command = Command::SetCurrent { speed_m_s: 0.5, towards_deg: 90.0 };
        let json = serde_json::to_string(&command).unwrap();
        assert_eq!(json, r#"{"command":"set_current","speed_m_s":0.5,"towards_deg":90.0}"#);
        assert_eq!(serde_json::from_str::<Command>(&json).unwrap(), command);
    }
}
