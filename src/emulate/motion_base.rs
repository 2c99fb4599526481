//! A motion base's controller that is not CANopen, emulated and pure: each axis follows the
//! setpoint the bridge last sent it within the profile's velocity and acceleration limits for
//! the axis (the controller's own trajectory generator), and the controller reports what the
//! commissioning issue's feedback roles read: ready (engaged, following), its own fault, its
//! emergency stop, and each axis's actual position. It can be told to fault, to lag, to lose
//! power (it holds where it is, not ready) or to have its emergency stop pressed.

use crate::cueing::{AxisLimits, AxisMotion, move_towards};
use crate::profile::{Channel, ChannelMap};

/// One axis.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Axis {
    limits: AxisLimits,
    motion: AxisMotion,
    setpoint: f64,
}

/// What a feedback channel reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Feedback {
    Ready,
    Fault,
    EmergencyStop,
    Actual(usize),
}

/// The controller.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionBase {
    axes: Vec<Axis>,
    /// The feedback channels, by analog and discrete input index.
    analog_feedback: Vec<Option<Feedback>>,
    discrete_feedback: Vec<Option<Feedback>>,
    faulted: bool,
    emergency_stop: bool,
    powered: bool,
    lag: f64,
}

impl MotionBase {
    /// The controller of `map`'s motion axes, every axis at neutral; `None` when the profile
    /// maps no feedback role (its motion base reports nothing the bridge reads).
    pub fn of(map: &ChannelMap) -> Option<MotionBase> {
        let axes: Vec<Axis> = map
            .axes
            .iter()
            .map(|a| {
                let limits = a.axis_limits();
                Axis {
                    limits,
                    motion: AxisMotion { position: limits.neutral, velocity: 0.0 },
                    setpoint: limits.neutral,
                }
            })
            .collect();
        let feedback = |role: &str| -> Option<Feedback> {
            match role {
                "motion.ready" => Some(Feedback::Ready),
                "motion.fault" => Some(Feedback::Fault),
                "motion.estop" => Some(Feedback::EmergencyStop),
                _ => {
                    let quantity = format!("motion.{}", role.strip_prefix("motion.actual_")?);
                    map.axes.iter().position(|a| a.quantity.spec().name == quantity).map(Feedback::Actual)
                }
            }
        };
        let analog_feedback: Vec<_> = map.analogs.iter().map(|a| feedback(a.role.spec().name)).collect();
        let discrete_feedback: Vec<_> = map.discretes.iter().map(|d| feedback(d.role.spec().name)).collect();
        let reports = analog_feedback.iter().chain(&discrete_feedback).any(Option::is_some);
        reports.then_some(MotionBase {
            axes,
            analog_feedback,
            discrete_feedback,
            faulted: false,
            emergency_stop: false,
            powered: true,
            lag: 1.0,
        })
    }

    /// Whether `channel` is one of the controller's feedback channels.
    pub fn reports(&self, channel: Channel) -> bool {
        self.feedback(channel).is_some()
    }

    fn feedback(&self, channel: Channel) -> Option<Feedback> {
        match channel {
            Channel::Analog(i) => self.analog_feedback.get(i).copied().flatten(),
            Channel::Discrete(i) => self.discrete_feedback.get(i).copied().flatten(),
            _ => None,
        }
    }

    /// Ready: powered, no fault of its own, its emergency stop released.
    pub fn ready(&self) -> bool {
        self.powered && !self.faulted && !self.emergency_stop
    }

    /// The engineering value a feedback channel reads, `None` for another channel.
    pub fn read(&self, channel: Channel) -> Option<f64> {
        let flag = |on: bool| f64::from(u8::from(on));
        Some(match self.feedback(channel)? {
            Feedback::Ready => flag(self.ready()),
            Feedback::Fault => flag(self.faulted),
            Feedback::EmergencyStop => flag(self.emergency_stop),
            Feedback::Actual(axis) => self.axes[axis].motion.position,
        })
    }

    /// The setpoint the bridge sent axis `axis`; a value that is not finite is ignored (a
    /// controller holds its last good command).
    pub fn command(&mut self, axis: usize, setpoint: f64) {
        if let Some(a) = self.axes.get_mut(axis)
            && setpoint.is_finite()
        {
            a.setpoint = setpoint;
        }
    }

    /// Axis `axis`'s actual position.
    pub fn position(&self, axis: usize) -> Option<f64> {
        self.axes.get(axis).map(|a| a.motion.position)
    }

    /// One period of `dt_s`: while ready, every axis towards its setpoint within its limits
    /// (scaled by the lag); otherwise braking to a halt within them.
    pub fn step(&mut self, dt_s: f64) {
        let ready = self.ready();
        let lag = self.lag;
        for axis in &mut self.axes {
            let limits = AxisLimits { velocity: axis.limits.velocity * lag, ..axis.limits };
            let goal = if ready { axis.setpoint } else { stopping_point(axis.motion, &limits) };
            if limits.velocity > 0.0 {
                move_towards(&mut axis.motion, &limits, goal, dt_s);
            }
        }
    }

    /// Faults it (its own fault word set) or clears every fault (`false`).
    pub fn set_faulted(&mut self, faulted: bool) {
        self.faulted = faulted;
    }

    /// Presses or releases its emergency stop.
    pub fn set_emergency_stop(&mut self, pressed: bool) {
        self.emergency_stop = pressed;
    }

    /// Takes its power away or gives it back.
    pub fn set_powered(&mut self, powered: bool) {
        self.powered = powered;
    }

    /// Follows at `fraction` of each axis's speed.
    pub fn set_lag(&mut self, fraction: f64) {
        self.lag = fraction.clamp(0.0, 1.0);
    }
}

/// Where an axis moving at its velocity stops braking at its acceleration limit.
fn stopping_point(motion: AxisMotion, limits: &AxisLimits) -> f64 {
    let v = motion.velocity;
    motion.position + v * v.abs() / (2.0 * limits.acceleration)
}
