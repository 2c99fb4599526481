//! The safety envelope: last, and independent of the cueing. Whatever comes in (a spike, NaN, a
//! huge value, an unreachable pose), what goes out is finite, inside each axis's range, reachable
//! by the platform, and moves within each axis's velocity and acceleration limits.
//!
//! Order per cycle: non-finite input → hold the last good target and flag a fault; a
//! three-sample median per axis removes single-sample spikes; each axis is clamped to its range;
//! an unreachable combination is scaled back toward neutral one axis at a time, the axis most
//! out of proportion first, so the axes that were fine keep their value; then each axis moves
//! towards its target within its limits ([`AxisMover`]), braking in time, never overshooting.

use super::stewart::Platform;
use super::washout::Pose;

/// Limits of one axis, engineering units (m or degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisLimits {
    /// Lowest position.
    pub low: f64,
    /// Highest position.
    pub high: f64,
    /// Neutral (park) position.
    pub neutral: f64,
    /// Largest speed, per second.
    pub velocity: f64,
    /// Largest acceleration, per second squared.
    pub acceleration: f64,
}

/// The 64 corners of the box the axis ranges span.
pub fn box_corners(limits: &[AxisLimits; 6]) -> impl Iterator<Item = Pose> + '_ {
    (0..64u32).map(|c| std::array::from_fn(|a| if c >> a & 1 == 1 { limits[a].high } else { limits[a].low }))
}

/// `count` poses spread uniformly over that box, the same ones for the same `seed` (a xorshift
/// sequence): the samples of workspace and leg-speed checks.
pub fn box_samples(limits: &[AxisLimits; 6], count: usize, seed: u64) -> impl Iterator<Item = Pose> + '_ {
    let mut state = seed;
    let mut unit = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..count)
        .map(move |_| std::array::from_fn(|a| limits[a].low + unit() * (limits[a].high - limits[a].low)))
}

/// An axis's position and velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxisMotion {
    /// Where it is.
    pub position: f64,
    /// How fast it moves.
    pub velocity: f64,
}

/// Moves one axis towards a goal within its velocity and acceleration limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisMover;

impl AxisMover {
    /// One step of `dt`: accelerate at most `acceleration·dt`, never faster than `velocity`,
    /// braking early enough to stop at the goal; settles exactly once it can stop in one step.
    pub fn step(motion: &mut AxisMotion, limits: &AxisLimits, goal: f64, dt: f64) {
        let goal = goal.clamp(limits.low, limits.high);
        let error = goal - motion.position;
        let step = limits.acceleration * dt;
        if error.abs() <= step * dt && motion.velocity.abs() <= step {
            *motion = AxisMotion { position: goal, velocity: 0.0 };
            return;
        }
        let braking = error.signum()
            * (2.0 * limits.acceleration * (error.abs() - motion.velocity.abs() * dt).max(0.0)).sqrt();
        let wanted = braking.clamp(-limits.velocity, limits.velocity);
        motion.velocity += (wanted - motion.velocity).clamp(-step, step);
        motion.position = (motion.position + motion.velocity * dt).clamp(limits.low, limits.high);
    }
}

/// The envelope's state.
#[derive(Clone, Debug)]
pub struct Envelope {
    limits: [AxisLimits; 6],
    platform: Option<Platform>,
    history: [[f64; 3]; 6],
    last_good: Pose,
    motion: [AxisMotion; 6],
    fault: bool,
    legs: [f64; 6],
    leg_speed_exceeded: u64,
}

fn median3(v: [f64; 3]) -> f64 {
    let [a, b, c] = v;
    a.max(b).min(a.min(b).max(c))
}

impl Envelope {
    /// At neutral, with these per-axis limits and, when given, the platform's reachability.
    pub fn new(limits: [AxisLimits; 6], platform: Option<Platform>) -> Envelope {
        let neutral: Pose = limits.map(|l| l.neutral);
        Envelope {
            limits,
            platform,
            history: neutral.map(|n| [n; 3]),
            last_good: neutral,
            motion: neutral.map(|n| AxisMotion { position: n, velocity: 0.0 }),
            fault: false,
            legs: platform.map_or([0.0; 6], |p| p.leg_lengths(&neutral)),
            leg_speed_exceeded: 0,
        }
    }

    /// True once a non-finite pose was seen (latched until [`Envelope::clear_fault`]).
    pub fn fault(&self) -> bool {
        self.fault
    }

    /// Cycles in which a leg moved faster than the platform's `leg_velocity_max_m_s` (the
    /// profile check keeps the axis limits below it, so this stays zero; it is the monitor).
    pub fn leg_speed_exceeded(&self) -> u64 {
        self.leg_speed_exceeded
    }

    /// Clears the fault flag (on a re-arm).
    pub fn clear_fault(&mut self) {
        self.fault = false;
    }

    /// The axes' positions and velocities.
    pub fn motion(&self) -> [AxisMotion; 6] {
        self.motion
    }

    /// The target the envelope allows for a wanted pose (no motion limits yet).
    pub fn target(&mut self, wanted: &Pose) -> Pose {
        let wanted = if wanted.iter().all(|v| v.is_finite()) {
            *wanted
        } else {
            self.fault = true;
            self.last_good
        };
        let mut target = [0.0; 6];
        for (((slot, history), limits), value) in
            target.iter_mut().zip(&mut self.history).zip(&self.limits).zip(wanted)
        {
            *history = [history[1], history[2], value];
            *slot = median3(*history).clamp(limits.low, limits.high);
        }
        self.last_good = wanted;
        self.reachable(target)
    }

    /// Scales back, toward neutral, the axis most out of proportion until the platform can
    /// reach the pose; neutral if nothing else is reachable.
    fn reachable(&self, mut pose: Pose) -> Pose {
        let Some(platform) = &self.platform else { return pose };
        for _ in 0..200 {
            if platform.check(&pose).is_none() {
                return pose;
            }
            let share = |axis: usize| {
                let l = &self.limits[axis];
                (pose[axis] - l.neutral).abs() / (l.high - l.low).max(1e-12)
            };
            let worst = (0..6).max_by(|&a, &b| share(a).total_cmp(&share(b))).expect("six axes");
            let neutral = self.limits[worst].neutral;
            pose[worst] = neutral + (pose[worst] - neutral) * 0.9;
        }
        self.limits.map(|l| l.neutral)
    }

    /// One cycle: the allowed target, then each axis moved within its limits; `park` sends
    /// every axis to neutral instead.
    pub fn step(&mut self, wanted: &Pose, dt: f64, park: bool) -> Pose {
        let target = if park { self.limits.map(|l| l.neutral) } else { self.target(wanted) };
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        for ((motion, limits), goal) in self.motion.iter_mut().zip(&self.limits).zip(target) {
            AxisMover::step(motion, limits, goal, dt);
        }
        let pose = self.motion.map(|m| m.position);
        self.monitor_legs(&pose, dt);
        pose
    }

    fn monitor_legs(&mut self, pose: &Pose, dt: f64) {
        let Some(platform) = &self.platform else { return };
        let legs = platform.leg_lengths(pose);
        if let Some(limit) = platform.leg_velocity_max_m_s
            && dt > 0.0
            && legs
                .iter()
                .zip(&self.legs)
                .any(|(now, before)| (now - before).abs() > limit * dt * (1.0 + 1e-9))
        {
            self.leg_speed_exceeded += 1;
        }
        self.legs = legs;
    }
}
