//! An emulated CiA 402 servo drive in cyclic synchronous position, the device's side and pure:
//! its power state machine driven by the controlword (CiA 402 figure 4: shutdown, switch on,
//! enable and disable operation, disable voltage, quick stop, fault reset on bit 7's rising
//! edge), the axis following its target within the drive's own velocity and acceleration
//! limits while operation is enabled, braking to a halt in quick stop, and the following error
//! (statusword bit 13) once the axis trails its target by more than the window (0x6065) for
//! longer than the window time (0x6066), which faults the drive half a second later if the
//! master has not stopped it. It can be told to fault, to
//! lag, to be held by its load or to lose power.

use crate::canopen::cia402::{PowerState, command, status};

/// A drive's statusword bits beyond its power state: voltage enabled (4), remote (9).
const VOLTAGE_ENABLED: u16 = 1 << 4;
const REMOTE: u16 = 1 << 9;

/// How long a drive reports a following error (statusword bit 13) before its own fault
/// reaction faults it, s: the master has this long to react.
pub const FOLLOWING_ERROR_REACTION_S: f64 = 0.5;

/// The emergency codes a drive raises (CiA 402 annex).
pub mod emcy {
    /// Following error.
    pub const FOLLOWING_ERROR: u16 = 0x8611;
    /// Continuous over-current (a drive told to fault).
    pub const OVERCURRENT: u16 = 0x2310;
    /// Mains voltage too low (power lost).
    pub const UNDERVOLTAGE: u16 = 0x3120;
}

/// How the axis moves: its limits, in counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisDynamics {
    /// The fastest it moves, counts per second.
    pub max_velocity: f64,
    /// The hardest it accelerates, counts per second squared.
    pub max_acceleration: f64,
    /// Its quick-stop deceleration, counts per second squared.
    pub quick_stop_deceleration: f64,
}

/// What the test or the technician has done to the drive.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveFaults {
    /// Its load holds it where it is.
    pub stalled: bool,
    /// It follows only this fraction of its speed (1: as fast as it can).
    pub lag: Option<f64>,
    /// Its power stage has no voltage: it cannot be switched on.
    pub unpowered: bool,
}

/// One drive.
#[derive(Clone, Debug, PartialEq)]
pub struct Drive {
    state: PowerState,
    position: f64,
    velocity: f64,
    dynamics: AxisDynamics,
    previous_controlword: u16,
    trailing_s: f64,
    following_error: bool,
    /// What has been done to it.
    pub faults: DriveFaults,
}

impl Drive {
    /// A drive at `position` counts, switch on disabled.
    pub fn new(position: i32, dynamics: AxisDynamics) -> Drive {
        Drive {
            state: PowerState::SwitchOnDisabled,
            position: f64::from(position),
            velocity: 0.0,
            dynamics,
            previous_controlword: 0,
            trailing_s: 0.0,
            following_error: false,
            faults: DriveFaults::default(),
        }
    }

    /// Its power state.
    pub fn state(&self) -> PowerState {
        self.state
    }

    /// Its position, counts.
    pub fn position(&self) -> i32 {
        self.position.round() as i32
    }

    /// Faults the drive (an over-current, or its power lost); the emergency code it raises.
    pub fn fault(&mut self, code: u16) -> u16 {
        self.state = PowerState::Fault;
        self.velocity = 0.0;
        code
    }

    /// The statusword it reports.
    pub fn statusword(&self) -> u16 {
        let state = match self.state {
            PowerState::NotReady => 0x0000,
            PowerState::SwitchOnDisabled => 0x0040,
            PowerState::ReadyToSwitchOn => 0x0021,
            PowerState::SwitchedOn => 0x0023,
            PowerState::OperationEnabled => 0x0027,
            PowerState::QuickStopActive => 0x0007,
            PowerState::FaultReactionActive => 0x000F,
            PowerState::Fault => 0x0008,
        };
        let voltage = if self.faults.unpowered || self.state == PowerState::SwitchOnDisabled {
            0
        } else {
            VOLTAGE_ENABLED
        };
        let halted = self.state == PowerState::QuickStopActive && self.velocity == 0.0;
        let reached = if halted { status::TARGET_REACHED } else { 0 };
        let following = if self.following_error { status::FOLLOWING_ERROR } else { 0 };
        state | voltage | REMOTE | reached | following
    }

    /// One period of `dt_s`: the controlword's transition, then the axis towards `target`;
    /// the emergency code when the drive faults.
    pub fn step(
        &mut self,
        controlword: u16,
        target: i32,
        window: u32,
        window_s: f64,
        dt_s: f64,
    ) -> Option<u16> {
        self.transition(controlword);
        self.previous_controlword = controlword;
        match self.state {
            PowerState::OperationEnabled => self.follow(f64::from(target), dt_s),
            PowerState::QuickStopActive => self.brake(dt_s),
            _ => self.velocity = 0.0,
        }
        let trailing = self.state == PowerState::OperationEnabled
            && (f64::from(target) - self.position).abs() > f64::from(window);
        self.trailing_s = if trailing { self.trailing_s + dt_s } else { 0.0 };
        self.following_error = trailing && self.trailing_s > window_s;
        (self.trailing_s > window_s + FOLLOWING_ERROR_REACTION_S).then(|| self.fault(emcy::FOLLOWING_ERROR))
    }

    /// CiA 402's transitions on the controlword (figure 4, table 3).
    fn transition(&mut self, controlword: u16) {
        let reset =
            controlword & command::FAULT_RESET != 0 && self.previous_controlword & command::FAULT_RESET == 0;
        let word = controlword & 0x0F;
        let disable_voltage = word & 0x02 == 0;
        let quick_stop = word & 0x06 == 0x02;
        self.state = match self.state {
            PowerState::Fault if reset => PowerState::SwitchOnDisabled,
            PowerState::Fault | PowerState::FaultReactionActive => PowerState::Fault,
            PowerState::NotReady => PowerState::SwitchOnDisabled,
            _ if disable_voltage => PowerState::SwitchOnDisabled,
            PowerState::OperationEnabled if quick_stop => PowerState::QuickStopActive,
            PowerState::QuickStopActive => PowerState::QuickStopActive,
            _ if quick_stop => PowerState::SwitchOnDisabled,
            _ if word & 0x07 == command::SHUTDOWN => PowerState::ReadyToSwitchOn,
            _ if self.faults.unpowered => self.state,
            PowerState::ReadyToSwitchOn | PowerState::OperationEnabled if word == command::SWITCH_ON => {
                PowerState::SwitchedOn
            }
            PowerState::SwitchedOn | PowerState::OperationEnabled if word == command::ENABLE_OPERATION => {
                PowerState::OperationEnabled
            }
            PowerState::ReadyToSwitchOn if word == command::ENABLE_OPERATION => PowerState::OperationEnabled,
            state => state,
        };
    }

    /// Towards `target` at no more than the drive's speed and acceleration, slowing in time
    /// to stop on it.
    fn follow(&mut self, target: f64, dt_s: f64) {
        if self.faults.stalled {
            self.velocity = 0.0;
            return;
        }
        let speed = self.dynamics.max_velocity * self.faults.lag.unwrap_or(1.0).clamp(0.0, 1.0);
        let error = target - self.position;
        let braking = (2.0 * self.dynamics.max_acceleration * error.abs()).sqrt();
        let wanted = error.signum() * speed.min(braking).min(error.abs() / dt_s);
        let change = (wanted - self.velocity)
            .clamp(-self.dynamics.max_acceleration * dt_s, self.dynamics.max_acceleration * dt_s);
        self.velocity += change;
        self.position += self.velocity * dt_s;
    }

    /// Brakes at the quick-stop deceleration to a halt.
    fn brake(&mut self, dt_s: f64) {
        let slowing = self.dynamics.quick_stop_deceleration * dt_s;
        self.velocity = if self.velocity.abs() <= slowing {
            0.0
        } else {
            self.velocity - slowing * self.velocity.signum()
        };
        self.position += self.velocity * dt_s;
    }
}
