//! The motion base's own word, for a platform whose controller is not CANopen (a hexapod's
//! motion computer, a hydraulic base's PLC): its ready (engaged), fault and emergency-stop
//! states and its actual positions, read as ordinary channel-map inputs (`motion.ready`,
//! `motion.fault`, `motion.estop`, `motion.actual_*`).
//!
//! START waits for ready (when the profile maps it) with no fault or stop asserted; while the
//! rig runs, a fault or an emergency stop from the platform, ready dropping (or its frame going
//! stale), or an axis whose actual position strays from the one commanded by more than its
//! `following_error_limit` for longer than its `following_error_ms`, is a fault of the bridge
//! that names it. Time is the cycle counter: nothing here reads a clock.

use super::inputs::InputImage;
use super::outputs::OutputImage;
use crate::profile::ChannelMap;
use crate::roles::{self, RoleId, id};

const READY: RoleId = id("motion.ready");
const FAULT: RoleId = id("motion.fault");
const ESTOP: RoleId = id("motion.estop");

/// What the motion base reports wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MotionProblem {
    /// Its controller reports a fault (`motion.fault`).
    Fault,
    /// Its emergency stop is pressed (`motion.estop`).
    EmergencyStop,
    /// It is no longer ready (`motion.ready` dropped, or its frame went stale).
    NotReady,
    /// An axis (index into the map's motion axes) strayed from its command for too long.
    FollowingError {
        /// The axis.
        axis: u16,
    },
}

/// One axis whose actual position is watched.
#[derive(Clone, Copy, Debug)]
struct Follow {
    axis: usize,
    actual: usize,
    limit: f64,
    allowed_ticks: u64,
    beyond_since: Option<u64>,
}

/// The motion base's feedback, as a profile maps it.
#[derive(Clone, Debug)]
pub struct MotionFeedback {
    ready: Option<usize>,
    fault: Option<usize>,
    estop: Option<usize>,
    following: Vec<Follow>,
}

impl MotionFeedback {
    /// The feedback `map` reads, at cycles of `dt_s` seconds; `None` when it maps none.
    pub fn new(map: &ChannelMap, dt_s: f64) -> Option<MotionFeedback> {
        let discrete = |role: RoleId| map.discretes.iter().position(|d| d.role == role);
        let following = map
            .axes
            .iter()
            .enumerate()
            .filter_map(|(axis, spec)| {
                let error = spec.following_error?;
                let actual = roles::actual_of(spec.quantity)?;
                let actual = map.analogs.iter().position(|a| a.role == actual)?;
                let allowed_ticks = (f64::from(error.for_ms) / 1000.0 / dt_s).round().max(1.0) as u64;
                Some(Follow { axis, actual, limit: error.limit, allowed_ticks, beyond_since: None })
            })
            .collect();
        let feedback = MotionFeedback {
            ready: discrete(READY),
            fault: discrete(FAULT),
            estop: discrete(ESTOP),
            following,
        };
        let any = feedback.ready.is_some() || feedback.fault.is_some() || feedback.estop.is_some();
        (any || !feedback.following.is_empty()).then_some(feedback)
    }

    /// Ready to be driven: engaged (when mapped, and its frame fresh), with no fault or stop.
    pub fn ready(&self, inputs: &InputImage) -> bool {
        self.asserted(inputs).is_none() && self.ready.is_none_or(|i| inputs.level_fresh(i) == Some(true))
    }

    /// The platform's own fault or stop, if it asserts one.
    fn asserted(&self, inputs: &InputImage) -> Option<MotionProblem> {
        let on = |index: Option<usize>| index.is_some_and(|i| inputs.level_fresh(i) == Some(true));
        if on(self.estop) {
            return Some(MotionProblem::EmergencyStop);
        }
        on(self.fault).then_some(MotionProblem::Fault)
    }

    /// This cycle's problem, if any. `running`: the rig is simulating with the platform engaged
    /// (ready or armed), so ready must hold and the axes must follow their commands (what
    /// `outputs` sent last cycle); otherwise only a fault or stop the platform asserts counts,
    /// and the following timers start again.
    pub fn check(
        &mut self,
        inputs: &InputImage,
        outputs: &OutputImage,
        tick: u64,
        running: bool,
    ) -> Option<MotionProblem> {
        if let Some(problem) = self.asserted(inputs) {
            return Some(problem);
        }
        if !running {
            self.following.iter_mut().for_each(|f| f.beyond_since = None);
            return None;
        }
        if self.ready.is_some_and(|i| inputs.level_fresh(i) != Some(true)) {
            return Some(MotionProblem::NotReady);
        }
        self.following_error(inputs, outputs, tick)
    }

    fn following_error(
        &mut self,
        inputs: &InputImage,
        outputs: &OutputImage,
        tick: u64,
    ) -> Option<MotionProblem> {
        for follow in &mut self.following {
            let commanded = outputs.axis(follow.axis).position;
            let beyond = inputs
                .analog_fresh(follow.actual)
                .is_some_and(|actual| (actual - commanded).abs() > follow.limit);
            if !beyond {
                follow.beyond_since = None;
                continue;
            }
            let since = *follow.beyond_since.get_or_insert(tick);
            if tick - since >= follow.allowed_ticks {
                return Some(MotionProblem::FollowingError { axis: follow.axis as u16 });
            }
        }
        None
    }
}
