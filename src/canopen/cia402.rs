//! CiA 402's power state machine, from the master's side and pure: a drive's state from its
//! statusword, and the controlword that takes it one transition towards where the bridge wants
//! it (enabled, disabled, quick-stopped). The master repeats the step every cycle, so a drive
//! walks shutdown → switch on → enable operation one confirmed state at a time.

/// The statusword's bits the bridge watches beyond the power state's (which
/// [`PowerState::of`] reads by CiA 402's masks).
pub mod status {
    /// Target reached (in quick stop active: the drive has halted).
    pub const TARGET_REACHED: u16 = 1 << 10;
    /// Following error (cyclic synchronous position mode).
    pub const FOLLOWING_ERROR: u16 = 1 << 13;
}

/// The controlword commands (CiA 402 table 3; bit 7 rising is the fault reset).
pub mod command {
    /// Shutdown: to ready to switch on.
    pub const SHUTDOWN: u16 = 0x0006;
    /// Switch on (and disable operation): to switched on.
    pub const SWITCH_ON: u16 = 0x0007;
    /// Enable operation.
    pub const ENABLE_OPERATION: u16 = 0x000F;
    /// Disable voltage: to switch on disabled.
    pub const DISABLE_VOLTAGE: u16 = 0x0000;
    /// Quick stop.
    pub const QUICK_STOP: u16 = 0x0002;
    /// Fault reset (on its rising edge).
    pub const FAULT_RESET: u16 = 0x0080;
}

/// The states of the power state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PowerState {
    /// Not ready to switch on.
    NotReady,
    /// Switch on disabled.
    SwitchOnDisabled,
    /// Ready to switch on.
    ReadyToSwitchOn,
    /// Switched on.
    SwitchedOn,
    /// Operation enabled: the drive follows its target.
    OperationEnabled,
    /// Quick stop active.
    QuickStopActive,
    /// Fault reaction active.
    FaultReactionActive,
    /// Fault.
    Fault,
}

impl PowerState {
    /// The state a statusword reports (CiA 402 table 30). Not ready to switch on
    /// (xxxx xxxx x0xx 0000) is the last arm, with every pattern the table does not list: a
    /// drive that reports nonsense is treated as one not ready.
    pub fn of(statusword: u16) -> PowerState {
        match (statusword & 0x4F, statusword & 0x6F) {
            (0x40, _) => PowerState::SwitchOnDisabled,
            (0x0F, _) => PowerState::FaultReactionActive,
            (0x08, _) => PowerState::Fault,
            (_, 0x21) => PowerState::ReadyToSwitchOn,
            (_, 0x23) => PowerState::SwitchedOn,
            (_, 0x27) => PowerState::OperationEnabled,
            (_, 0x07) => PowerState::QuickStopActive,
            _ => PowerState::NotReady,
        }
    }

    /// A fault or its reaction.
    pub fn is_fault(self) -> bool {
        matches!(self, PowerState::Fault | PowerState::FaultReactionActive)
    }
}

/// Where the bridge wants a drive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Goal {
    /// Operation enabled, following its target.
    Enabled,
    /// Not following: switched on at most.
    Disabled,
    /// Quick-stopped (a fault): braking at its quick-stop deceleration.
    QuickStop,
}

impl Goal {
    /// Is a drive in `state` where this goal wants it?
    pub fn reached(self, state: PowerState) -> bool {
        match self {
            Goal::Enabled => state == PowerState::OperationEnabled,
            Goal::Disabled => matches!(
                state,
                PowerState::SwitchOnDisabled | PowerState::ReadyToSwitchOn | PowerState::SwitchedOn
            ),
            Goal::QuickStop => state != PowerState::OperationEnabled,
        }
    }
}

/// The controlword that takes a drive reporting `statusword` one transition towards `goal`.
/// `previous` is the last controlword sent (a fault reset needs bit 7 to rise); `reset` allows
/// a fault to be reset at all (only while the rig starts again after a fault).
pub fn next_controlword(statusword: u16, goal: Goal, previous: u16, reset: bool) -> u16 {
    let state = PowerState::of(statusword);
    let halted = statusword & status::TARGET_REACHED != 0;
    match (state, goal) {
        (PowerState::Fault, _) if reset && previous & command::FAULT_RESET == 0 => command::FAULT_RESET,
        (PowerState::Fault | PowerState::FaultReactionActive | PowerState::NotReady, _) => {
            command::DISABLE_VOLTAGE
        }
        (PowerState::OperationEnabled, Goal::Enabled) => command::ENABLE_OPERATION,
        (PowerState::OperationEnabled, Goal::Disabled) => command::SWITCH_ON,
        (PowerState::OperationEnabled | PowerState::QuickStopActive, Goal::QuickStop) => command::QUICK_STOP,
        (PowerState::QuickStopActive, _) if !halted => command::QUICK_STOP,
        (PowerState::QuickStopActive, _) => command::DISABLE_VOLTAGE,
        (PowerState::SwitchOnDisabled, Goal::Enabled) => command::SHUTDOWN,
        (PowerState::ReadyToSwitchOn, Goal::Enabled) => command::SWITCH_ON,
        (PowerState::SwitchedOn, Goal::Enabled) => command::ENABLE_OPERATION,
        (PowerState::SwitchOnDisabled, _) => command::DISABLE_VOLTAGE,
        (PowerState::ReadyToSwitchOn, _) => command::SHUTDOWN,
        (PowerState::SwitchedOn, _) => command::SWITCH_ON,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A drive that obeys the controlword as CiA 402's transitions say (quick stop option 2:
    /// it halts, then falls to switch on disabled).
    fn obey(statusword: u16, controlword: u16) -> u16 {
        let state = PowerState::of(statusword);
        match (state, controlword) {
            (PowerState::Fault, command::FAULT_RESET) => 0x0040,
            (PowerState::SwitchOnDisabled, command::SHUTDOWN) => 0x0021,
            (PowerState::ReadyToSwitchOn, command::SWITCH_ON) => 0x0023,
            (PowerState::SwitchedOn, command::ENABLE_OPERATION) => 0x0027,
            (PowerState::OperationEnabled, command::SWITCH_ON) => 0x0023,
            (PowerState::OperationEnabled, command::QUICK_STOP) => 0x0007,
            (PowerState::QuickStopActive, command::DISABLE_VOLTAGE) => 0x0040,
            (PowerState::QuickStopActive, _) => 0x0407,
            (_, command::DISABLE_VOLTAGE) => 0x0040,
            _ => statusword,
        }
    }

    fn walk(mut statusword: u16, goal: Goal, reset: bool) -> Vec<u16> {
        let mut sent = vec![];
        let mut previous = 0;
        for _ in 0..8 {
            previous = next_controlword(statusword, goal, previous, reset);
            sent.push(previous);
            statusword = obey(statusword, previous);
            if goal.reached(PowerState::of(statusword)) && goal != Goal::QuickStop {
                break;
            }
        }
        sent
    }

    #[test]
    fn every_statusword_state_is_decoded() {
        let cases = [
            (0x0000, PowerState::NotReady),
            (0x0250, PowerState::SwitchOnDisabled),
            (0x0231, PowerState::ReadyToSwitchOn),
            (0x0233, PowerState::SwitchedOn),
            (0x1637, PowerState::OperationEnabled),
            (0x0217, PowerState::QuickStopActive),
            (0x021F, PowerState::FaultReactionActive),
            (0x0218, PowerState::Fault),
        ];
        for (statusword, state) in cases {
            assert_eq!(PowerState::of(statusword), state, "{statusword:04X}");
        }
    }

    #[test]
    fn a_drive_is_walked_to_operation_enabled_one_transition_at_a_time() {
        assert_eq!(walk(0x0040, Goal::Enabled, false), [0x06, 0x07, 0x0F]);
        assert_eq!(walk(0x0027, Goal::Disabled, false), [0x07]);
        assert_eq!(walk(0x0023, Goal::Disabled, false), [0x07]);
    }

    #[test]
    fn a_fault_is_reset_only_when_allowed_and_on_a_rising_edge() {
        assert_eq!(walk(0x0008, Goal::Enabled, true), [0x80, 0x06, 0x07, 0x0F]);
        assert_eq!(next_controlword(0x0008, Goal::Enabled, 0x00, false), 0x00);
        assert_eq!(next_controlword(0x0008, Goal::Enabled, 0x80, true), 0x00, "bit 7 must fall first");
    }

    #[test]
    fn a_quick_stop_brakes_then_the_drive_can_be_enabled_again_once_halted() {
        assert_eq!(next_controlword(0x0027, Goal::QuickStop, 0x0F, false), command::QUICK_STOP);
        assert_eq!(
            next_controlword(0x0007, Goal::Enabled, 0x02, false),
            command::QUICK_STOP,
            "still braking"
        );
        assert_eq!(next_controlword(0x0407, Goal::Enabled, 0x02, false), command::DISABLE_VOLTAGE);
        assert_eq!(walk(0x0407, Goal::Enabled, false), [0x00, 0x06, 0x07, 0x0F]);
        assert!(Goal::QuickStop.reached(PowerState::QuickStopActive));
        assert!(!Goal::QuickStop.reached(PowerState::OperationEnabled));
    }
}
