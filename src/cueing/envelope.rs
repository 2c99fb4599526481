//! The safety envelope: last, and independent of the cueing. Whatever comes in (a spike, NaN, a
//! huge value, an unreachable pose), what goes out is finite, inside each axis's range, reachable
//! by the platform, and moves within each axis's velocity, acceleration and jerk limits.
//!
//! Order per cycle: non-finite input → hold the last good target and flag a fault; a
//! three-sample median per axis removes single-sample spikes; each axis is clamped to its range
//! (given as the box the platform reaches throughout, see [`reachable_box`]);
//! an unreachable combination is scaled back toward neutral one axis at a time, the axis most
//! out of proportion first, so the axes that were fine keep their value; then each axis moves
//! towards its target within its limits ([`AxisTrajectory`]), braking in time, never overshooting.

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
    /// Largest jerk, per second cubed (`f64::INFINITY`: none).
    pub jerk: f64,
}

impl AxisLimits {
    /// An axis pinned at zero (one the profile does not map).
    pub const PINNED: AxisLimits = AxisLimits {
        low: 0.0,
        high: 0.0,
        neutral: 0.0,
        velocity: 1.0,
        acceleration: 1.0,
        jerk: f64::INFINITY,
    };

    /// The moving-average length, in cycles of `dt`, that keeps the jerk within its limit:
    /// averaging N steps of an acceleration-limited path bounds the jerk by 2·A/(N·dt).
    /// At least 1, at most [`MAX_JERK_WINDOW`].
    pub fn jerk_window(&self, dt: f64) -> usize {
        let cycles = (2.0 * self.acceleration / (self.jerk * dt)).ceil();
        if cycles.is_finite() && cycles >= 1.0 { (cycles as usize).min(MAX_JERK_WINDOW) } else { 1 }
    }
}

/// The longest jerk-smoothing window, cycles (4 s at 1 kHz); the profile check refuses a jerk
/// limit that would need more.
pub const MAX_JERK_WINDOW: usize = 4096;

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

/// The axis limits shrunk about neutral, by one factor for every axis, until the platform
/// reaches the 64 corners and `samples` poses spread over the box (bisection to 1/1024). With
/// targets inside that box every pose on the way between two of them is inside it too (each
/// axis moves between its targets, and the jerk smoothing averages positions of a convex box),
/// so what the axes pass through is reachable as far as those samples show. Returns the
/// limits and the factor (1 when the whole configured box is reachable, 0 when only neutral is).
pub fn reachable_box(
    limits: &[AxisLimits; 6],
    platform: &Platform,
    samples: usize,
) -> ([AxisLimits; 6], f64) {
    let scaled = |factor: f64| {
        limits.map(|l| AxisLimits {
            low: l.neutral + factor * (l.low - l.neutral),
            high: l.neutral + factor * (l.high - l.neutral),
            ..l
        })
    };
    let reachable = |factor: f64| {
        let box_limits = scaled(factor);
        box_corners(&box_limits)
            .chain(box_samples(&box_limits, samples, 0x5851_F42D_4C95_7F2D))
            .all(|pose| platform.check(&pose).is_none())
    };
    if reachable(1.0) {
        return (*limits, 1.0);
    }
    let (mut low, mut high) = (0.0, 1.0);
    for _ in 0..10 {
        let middle = (low + high) / 2.0;
        if reachable(middle) { low = middle } else { high = middle }
    }
    (scaled(low), low)
}

/// An axis's position and velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxisMotion {
    /// Where it is.
    pub position: f64,
    /// How fast it moves.
    pub velocity: f64,
}

/// One step of `dt` towards `goal` within the velocity and acceleration limits: accelerate at
/// most `acceleration·dt`, never faster than `velocity`, braking early enough to stop at the
/// goal. The velocity kept is always the last step's displacement over `dt`, so every second
/// difference of the positions stays within `acceleration·dt²`: it lands on the goal once it
/// can within that and within `velocity·dt`, and stops there the step after.
pub fn move_towards(motion: &mut AxisMotion, limits: &AxisLimits, goal: f64, dt: f64) {
    let goal = goal.clamp(limits.low, limits.high);
    let error = goal - motion.position;
    let step = limits.acceleration * dt;
    let landing = step.min(limits.velocity) * dt;
    if error.abs() <= landing && (error - motion.velocity * dt).abs() <= step * dt {
        *motion = AxisMotion { position: goal, velocity: error / dt };
        return;
    }
    let braking = error.signum()
        * (2.0 * limits.acceleration * (error.abs() - motion.velocity.abs() * dt).max(0.0)).sqrt();
    let wanted = braking.clamp(-limits.velocity, limits.velocity);
    let velocity = motion.velocity + (wanted - motion.velocity).clamp(-step, step);
    let position = (motion.position + velocity * dt).clamp(limits.low, limits.high);
    *motion = AxisMotion { position, velocity: (position - motion.position) / dt };
}

/// One axis's path: `move_towards` within the velocity and acceleration limits, then a moving
/// average over [`AxisLimits::jerk_window`] cycles. The average of positions, speeds and
/// accelerations that respect a limit respects it too, and never leaves the range the raw
/// path stayed in, so the output keeps every limit and adds the jerk limit (at the cost of
/// half the window as delay). The window is sized once, for the nominal cycle; no allocation
/// per step.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisTrajectory {
    raw: AxisMotion,
    window: Vec<f64>,
    next: usize,
    output: AxisMotion,
}

impl AxisTrajectory {
    /// At rest at neutral, smoothing for cycles of `dt`.
    pub fn new(limits: &AxisLimits, dt: f64) -> AxisTrajectory {
        let rest = AxisMotion { position: limits.neutral, velocity: 0.0 };
        AxisTrajectory {
            raw: rest,
            window: vec![limits.neutral; limits.jerk_window(dt)],
            next: 0,
            output: rest,
        }
    }

    /// Where the axis is and how fast it moves.
    pub fn motion(&self) -> AxisMotion {
        self.output
    }

    /// True when the axis is still at `position`, its whole smoothing window included.
    pub fn rests_at(&self, position: f64) -> bool {
        self.output == AxisMotion { position, velocity: 0.0 }
            && self.raw.velocity == 0.0
            && self.window.iter().all(|&p| p == position)
    }

    /// One cycle of `dt` towards `goal` (nothing moves when `dt` is zero).
    pub fn step(&mut self, limits: &AxisLimits, goal: f64, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        move_towards(&mut self.raw, limits, goal, dt);
        self.window[self.next] = self.raw.position;
        self.next = (self.next + 1) % self.window.len();
        let (mut sum, mut low, mut high) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
        for &position in &self.window {
            sum += position;
            low = low.min(position);
            high = high.max(position);
        }
        let position = if low == high { low } else { (sum / self.window.len() as f64).clamp(low, high) };
        self.output = AxisMotion { position, velocity: (position - self.output.position) / dt };
    }
}

/// The envelope's state.
#[derive(Clone, Debug)]
pub struct Envelope {
    limits: [AxisLimits; 6],
    platform: Option<Platform>,
    history: [[f64; 3]; 6],
    last_good: Pose,
    axes: [AxisTrajectory; 6],
    fault: bool,
    legs: [f64; 6],
    leg_speed_exceeded: u64,
}

fn median3(v: [f64; 3]) -> f64 {
    let [a, b, c] = v;
    a.max(b).min(a.min(b).max(c))
}

impl Envelope {
    /// At neutral, with these per-axis limits and, when given, the platform's reachability,
    /// for cycles of `dt`.
    pub fn new(limits: [AxisLimits; 6], platform: Option<Platform>, dt: f64) -> Envelope {
        let neutral: Pose = limits.map(|l| l.neutral);
        Envelope {
            limits,
            platform,
            history: neutral.map(|n| [n; 3]),
            last_good: neutral,
            axes: limits.map(|l| AxisTrajectory::new(&l, dt)),
            fault: false,
            legs: platform.map_or([0.0; 6], |p| p.actuator_positions(&neutral)),
            leg_speed_exceeded: 0,
        }
    }

    /// True once a non-finite pose was seen (latched until [`Envelope::clear_fault`]).
    pub fn fault(&self) -> bool {
        self.fault
    }

    /// Cycles in which an actuator moved faster than the platform's speed limit (the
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
        std::array::from_fn(|axis| self.axes[axis].motion())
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
        for ((axis, limits), goal) in self.axes.iter_mut().zip(&self.limits).zip(target) {
            axis.step(limits, goal, dt);
        }
        let pose = std::array::from_fn(|axis| self.axes[axis].motion().position);
        self.monitor_legs(&pose, dt);
        pose
    }

    fn monitor_legs(&mut self, pose: &Pose, dt: f64) {
        let Some(platform) = &self.platform else { return };
        let legs = platform.actuator_positions(pose);
        if let Some(limit) = platform.actuator_speed_max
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

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(acceleration: f64, jerk: f64) -> AxisLimits {
        AxisLimits { low: -1.0, high: 1.0, neutral: 0.0, velocity: 1.0, acceleration, jerk }
    }

    #[test]
    fn the_jerk_window_is_one_cycle_without_a_jerk_limit_and_capped_with_a_tight_one() {
        assert_eq!(axis(2.0, f64::INFINITY).jerk_window(0.001), 1, "no jerk limit: no smoothing");
        assert_eq!(axis(0.0, 100.0).jerk_window(0.001), 1, "an axis that cannot accelerate");
        assert_eq!(axis(f64::NAN, 100.0).jerk_window(0.001), 1);
        assert_eq!(axis(2.0, 0.0).jerk_window(0.001), 1, "an infinite window is refused by the profile");
        assert_eq!(axis(2.0, 400.0).jerk_window(0.001), 10, "2·A/(J·dt) = 10 cycles");
        assert_eq!(axis(2.0, 390.0).jerk_window(0.001), 11, "10.26 rounds up");
        assert_eq!(axis(2.0, 1e-3).jerk_window(0.001), MAX_JERK_WINDOW);
    }

    #[test]
    fn an_axis_without_a_jerk_limit_follows_its_raw_path() {
        let limits = axis(2.0, f64::INFINITY);
        let mut trajectory = AxisTrajectory::new(&limits, 0.01);
        trajectory.step(&limits, 1.0, 0.01);
        let first = trajectory.motion();
        assert!((first.position - 2.0e-4).abs() < 1e-15, "one step of A·dt²: {first:?}");
        assert!((first.velocity - 0.02).abs() < 1e-12, "{first:?}");
    }

    /// Steps `move_towards` from `start` towards `goal` until it rests; every step within the
    /// range, the velocity limit and the acceleration limit (second differences of position),
    /// the velocity the displacement over dt. Returns the path.
    fn path(limits: &AxisLimits, start: AxisMotion, goal: f64, dt: f64) -> Vec<AxisMotion> {
        let mut motion = start;
        let mut path = vec![motion];
        for _ in 0..100_000 {
            let before = motion;
            move_towards(&mut motion, limits, goal, dt);
            let tolerance = 1e-9 * (1.0 + motion.position.abs());
            assert!((limits.low..=limits.high).contains(&motion.position), "{motion:?} left the range");
            assert!(
                motion.velocity.abs() <= limits.velocity * (1.0 + 1e-12) + tolerance / dt,
                "{motion:?} too fast"
            );
            assert!(
                (motion.velocity * dt - (motion.position - before.position)).abs() <= tolerance,
                "{motion:?}"
            );
            let change = motion.velocity - before.velocity;
            assert!(
                change.abs() <= limits.acceleration * dt * (1.0 + 1e-9),
                "{before:?} → {motion:?} accelerates too hard"
            );
            path.push(motion);
            if motion == before && motion.velocity == 0.0 {
                return path;
            }
        }
        panic!("never came to rest: {motion:?}");
    }

    #[test]
    fn move_towards_accelerates_cruises_brakes_and_rests_exactly_on_the_goal() {
        let limits = AxisLimits {
            low: -2.0,
            high: 2.0,
            neutral: 0.0,
            velocity: 0.5,
            acceleration: 1.0,
            jerk: f64::INFINITY,
        };
        let dt = 0.01;
        let path = path(&limits, AxisMotion::default(), 1.5, dt);
        assert_eq!(path.last().unwrap().position, 1.5, "it stops on the goal");
        assert!(
            (path[1].position - 1e-4).abs() < 1e-15 && (path[1].velocity - 0.01).abs() < 1e-12,
            "A·dt² first: {:?}",
            path[1]
        );
        let top = path.iter().map(|m| m.velocity).fold(0.0, f64::max);
        assert!((top - 0.5).abs() < 1e-12, "it cruises at the velocity limit: {top}");
        assert!(path.iter().all(|m| m.position <= 1.5 + 1e-12), "never beyond the goal");
        assert!(path.windows(2).all(|w| w[1].position >= w[0].position), "never backwards");
        let seconds = path.len() as f64 * dt;
        assert!((3.3..=3.7).contains(&seconds), "0.5 s up, 2.5 s at 0.5 m/s, 0.5 s down: {seconds} s");
        let back = self::path(&limits, *path.last().unwrap(), -1.0, dt);
        assert_eq!(back.last().unwrap().position, -1.0, "and back the other way");
        assert!(back.iter().all(|m| m.position >= -1.0 - 1e-12 && m.velocity <= 1e-12), "{:?}", back.last());
    }

    #[test]
    fn move_towards_brakes_turns_and_clamps_within_its_limits_from_any_start() {
        let limits = AxisLimits {
            low: -1.0,
            high: 1.0,
            neutral: 0.0,
            velocity: 2.0,
            acceleration: 4.0,
            jerk: f64::INFINITY,
        };
        let dt = 0.005;
        let rushing = AxisMotion { position: 0.0, velocity: 1.5 };
        let path = path(&limits, rushing, 0.5, dt);
        let furthest = path.iter().map(|m| m.position).fold(f64::MIN, f64::max);
        assert!(furthest <= 0.5 + 1e-12, "braked in time: {furthest}");
        assert_eq!(path.last().unwrap().position, 0.5);
        let away = AxisMotion { position: 0.2, velocity: -1.0 };
        let path = self::path(&limits, away, 0.6, dt);
        assert!(
            path[1].velocity > -1.0 && path[1].velocity <= -1.0 + 4.0 * dt + 1e-12,
            "first it brakes: {:?}",
            path[1]
        );
        assert_eq!(path.last().unwrap().position, 0.6, "then turns and arrives");
        let beyond = self::path(&limits, AxisMotion::default(), 5.0, dt);
        assert_eq!(beyond.last().unwrap().position, 1.0, "a goal beyond the range stops at its end");
        let timed = self::path(&limits, AxisMotion::default(), 0.5, dt);
        let seconds = (timed.len() - 2) as f64 * dt;
        assert!((0.70..=0.75).contains(&seconds), "bang-bang: 2·√(d/A) = 0.707 s, not {seconds} s");
        let a_dt = limits.acceleration * dt;
        let receding = AxisMotion { position: 0.5 + 0.9 * a_dt * dt, velocity: 0.9 * a_dt };
        let turned = self::path(&limits, receding, 0.5, dt);
        assert_eq!(
            turned.last().unwrap().position,
            0.5,
            "an axis just past its goal, leaving it, turns back within A"
        );
        let fast = AxisMotion { position: -5e-5, velocity: 1.0 };
        let overshot = self::path(&limits, fast, 0.0, dt);
        let furthest = overshot.iter().map(|m| m.position).fold(f64::MIN, f64::max);
        assert!(furthest > 0.1, "at 1 m/s a goal 50 µm ahead is overshot, braking within A: {furthest}");
        assert_eq!(overshot.last().unwrap().position, 0.0);
        let near = self::path(&limits, AxisMotion::default(), 5e-5, dt);
        assert_eq!(near[1].position, 5e-5, "a goal within A·dt² is reached in one step");
        assert_eq!(near[2], AxisMotion { position: 5e-5, velocity: 0.0 }, "and held the next");
    }

    #[test]
    fn a_jerk_limited_trajectory_is_the_moving_average_of_its_raw_path_and_rests_only_when_all_of_it_does() {
        let limits =
            AxisLimits { low: -1.0, high: 1.0, neutral: 0.0, velocity: 0.5, acceleration: 2.0, jerk: 40.0 };
        let dt = 0.01;
        let window = limits.jerk_window(dt);
        assert_eq!(window, 10, "2·A/(J·dt)");
        let mut trajectory = AxisTrajectory::new(&limits, dt);
        assert!(trajectory.rests_at(0.0) && !trajectory.rests_at(0.3), "at rest at neutral");
        let (mut raw, mut raws) = (AxisMotion::default(), vec![0.0; window]);
        let (mut previous, mut previous_acceleration) = (trajectory.motion(), 0.0);
        let mut raw_arrived = None;
        for step in 0..300 {
            trajectory.step(&limits, 0.3, dt);
            move_towards(&mut raw, &limits, 0.3, dt);
            raws.push(raw.position);
            let mean = raws[raws.len() - window..].iter().sum::<f64>() / window as f64;
            let out = trajectory.motion();
            assert!(
                (out.position - mean).abs() < 1e-12,
                "step {step}: {} is not the mean {mean}",
                out.position
            );
            assert!(out.velocity.abs() <= limits.velocity + 1e-9, "step {step}: {out:?}");
            let acceleration = (out.velocity - previous.velocity) / dt;
            assert!(acceleration.abs() <= limits.acceleration + 1e-6, "step {step}: {acceleration}");
            let jerk = (acceleration - previous_acceleration) / dt;
            assert!(jerk.abs() <= limits.jerk * (1.0 + 1e-6), "step {step}: jerk {jerk}");
            if raw == (AxisMotion { position: 0.3, velocity: 0.0 }) && raw_arrived.is_none() {
                raw_arrived = Some(step);
                assert!(!trajectory.rests_at(0.3), "the raw path rests, its average does not yet");
            }
            if out.position == 0.3 && previous.position != 0.3 {
                assert!(out.velocity != 0.0 && !trajectory.rests_at(0.3), "arriving is not resting yet");
            }
            (previous, previous_acceleration) = (out, acceleration);
        }
        assert!(raw_arrived.is_some_and(|s| s < 200), "{raw_arrived:?}");
        assert!(
            trajectory.rests_at(0.3) && !trajectory.rests_at(0.0),
            "and then all of it rests at the goal"
        );
        assert_eq!(trajectory.motion(), AxisMotion { position: 0.3, velocity: 0.0 });
    }

    #[test]
    fn the_spike_filter_takes_the_middle_of_three_in_any_order() {
        for v in [
            [1.0, 2.0, 3.0],
            [1.0, 3.0, 2.0],
            [2.0, 1.0, 3.0],
            [2.0, 3.0, 1.0],
            [3.0, 1.0, 2.0],
            [3.0, 2.0, 1.0],
        ] {
            assert_eq!(median3(v), 2.0, "{v:?}");
        }
        assert_eq!(median3([0.1, 50.0, 0.1]), 0.1, "a one-sample spike is removed");
        assert_eq!(median3([-4.0, -4.0, 7.0]), -4.0);
    }

    #[test]
    fn corner_c_has_axis_a_high_when_bit_a_of_c_is_set() {
        let limits: [AxisLimits; 6] = std::array::from_fn(|a| AxisLimits {
            low: -(a as f64) - 1.0,
            high: a as f64 + 1.0,
            ..AxisLimits::PINNED
        });
        let corners: Vec<Pose> = box_corners(&limits).collect();
        assert_eq!(corners.len(), 64);
        for (c, corner) in corners.iter().enumerate() {
            for (a, value) in corner.iter().enumerate() {
                let high = c >> a & 1 == 1;
                assert_eq!(*value, if high { limits[a].high } else { limits[a].low }, "corner {c} axis {a}");
            }
        }
    }

    #[test]
    fn the_reachable_box_shrinks_every_axis_about_its_own_neutral_by_one_factor() {
        let platform = Platform::symmetric(1.5, 1.0, 20.0, 1.6, (1.3, 2.2), 60.0);
        let mut limits = [AxisLimits::PINNED; 6];
        limits[0] = AxisLimits { low: -0.6, high: 0.9, neutral: 0.2, ..AxisLimits::PINNED };
        limits[4] = AxisLimits { low: -30.0, high: 40.0, neutral: 5.0, ..AxisLimits::PINNED };
        let (shrunk, factor) = reachable_box(&limits, &platform, 256);
        assert!(factor > 0.0 && factor < 1.0, "the configured box is out of reach: {factor}");
        for (axis, (before, after)) in limits.iter().zip(&shrunk).enumerate() {
            assert_eq!(after.neutral, before.neutral, "axis {axis}");
            assert!((after.high - after.neutral - factor * (before.high - before.neutral)).abs() < 1e-12);
            assert!((after.low - after.neutral - factor * (before.low - before.neutral)).abs() < 1e-12);
        }
        assert!(
            box_corners(&shrunk).all(|pose| platform.check(&pose).is_none()),
            "what it keeps is reachable"
        );
        let wider = limits.map(|l| AxisLimits {
            low: l.neutral + (factor + 2.0 / 1024.0) * (l.low - l.neutral),
            high: l.neutral + (factor + 2.0 / 1024.0) * (l.high - l.neutral),
            ..l
        });
        let reach_all = box_corners(&wider).chain(box_samples(&wider, 256, 0x5851_F42D_4C95_7F2D));
        assert!(!reach_all.into_iter().all(|pose| platform.check(&pose).is_none()), "and no more");
    }

    #[test]
    fn box_samples_are_marsaglias_xorshift64_scaled_into_the_box() {
        let unit: [AxisLimits; 6] = [AxisLimits { low: 0.0, high: 1.0, ..AxisLimits::PINNED }; 6];
        let poses: Vec<Pose> = box_samples(&unit, 2, 0x9E37_79B9_7F4A_7C15).collect();
        // The first twelve outputs of xorshift64 (13, 7, 17) from this seed, as (x >> 11) / 2⁵³,
        // computed with Python's integers.
        let expected = [
            0.8597941207808165,
            0.39430133835633674,
            0.48058787404949177,
            0.18894988582774552,
            0.17546217903306627,
            0.5900896671941921,
            0.6047802727761427,
            0.8502574670373677,
            0.8658799244302275,
            0.5607706204257373,
            0.03498011821003166,
            0.18233521453552404,
        ];
        assert_eq!(poses.concat(), expected);
        let wide = [AxisLimits { low: -2.0, high: 6.0, ..AxisLimits::PINNED }; 6];
        let scaled: Vec<Pose> = box_samples(&wide, 2, 0x9E37_79B9_7F4A_7C15).collect();
        for (value, unit) in scaled.concat().iter().zip(expected) {
            assert_eq!(*value, -2.0 + unit * 8.0);
        }
        assert_eq!(box_samples(&wide, 1000, 7).count(), 1000);
    }

    /// An axis whose acceleration limit reaches its top speed within a cycle once landed on its
    /// goal in one jump of up to `acceleration·dt²` (0.1 m at 1000 m/s² and 100 Hz: 10 m/s
    /// against a limit of 0.1): its landing step is within the velocity limit too.
    #[test]
    fn an_axis_that_reaches_top_speed_within_a_cycle_still_lands_within_its_velocity_limit() {
        let dt = 0.01;
        for (velocity, acceleration, goal) in [(0.1, 1000.0, 0.25), (0.5, 80.0, -0.3), (2.0, 400.0, 0.77)] {
            let limits = AxisLimits {
                low: -1.0,
                high: 1.0,
                neutral: 0.0,
                velocity,
                acceleration,
                jerk: f64::INFINITY,
            };
            let steps = path(&limits, AxisMotion::default(), goal, dt);
            let mut previous = AxisMotion::default();
            for motion in &steps {
                assert!(
                    (motion.position - previous.position).abs() <= velocity * dt * (1.0 + 1e-12),
                    "{velocity} m/s, {acceleration} m/s²: a step of {} m",
                    motion.position - previous.position
                );
                previous = *motion;
            }
            assert_eq!(steps.last().copied(), Some(AxisMotion { position: goal, velocity: 0.0 }));
        }
    }

    /// Limits with every neutral off zero, so that a pose of zeros is never a right answer.
    fn offset_limits(velocity: f64) -> [AxisLimits; 6] {
        let axis = |low: f64, high: f64, neutral: f64| AxisLimits {
            low,
            high,
            neutral,
            velocity,
            acceleration: 1000.0,
            jerk: f64::INFINITY,
        };
        [
            axis(-1.0, 1.0, 0.2),
            axis(-0.5, 0.5, -0.1),
            axis(-0.3, 0.3, 0.05),
            axis(-30.0, 30.0, 2.0),
            axis(-30.0, 30.0, -3.0),
            axis(-30.0, 30.0, 4.0),
        ]
    }

    fn hexapod() -> Platform {
        Platform::symmetric(1.5, 1.0, 20.0, 1.6, (1.3, 2.2), 60.0)
    }

    fn neutral_of(limits: &[AxisLimits; 6]) -> Pose {
        limits.map(|l| l.neutral)
    }

    #[test]
    fn a_non_finite_wanted_pose_latches_the_fault_holds_the_last_good_pose_and_clears_on_request() {
        let limits = offset_limits(1.0);
        let mut envelope = Envelope::new(limits, None, 0.01);
        assert!(!envelope.fault());
        let good = [0.5, -0.2, 0.1, 10.0, -5.0, 8.0];
        assert_eq!(envelope.target(&good), neutral_of(&limits), "one new pose is a spike to the filter");
        assert_eq!(envelope.target(&good), good, "two are not");
        assert_eq!(envelope.target(&[0.5, f64::NAN, 0.1, 10.0, -5.0, 8.0]), good, "the last good pose held");
        assert!(envelope.fault(), "and latched");
        assert_eq!(envelope.target(&good), good);
        assert!(envelope.fault(), "until cleared");
        envelope.clear_fault();
        assert!(!envelope.fault());
        envelope.target(&[9.0; 6]);
        assert_eq!(envelope.target(&[9.0; 6])[0], 1.0, "a target beyond the range is clamped to it");
    }

    #[test]
    fn an_unreachable_target_is_scaled_back_toward_neutral_worst_share_first_until_it_is_reachable() {
        let limits = offset_limits(1.0);
        let platform = hexapod();
        let envelope = Envelope::new(limits, Some(platform), 0.01);
        let wanted = [0.95, -0.45, 0.28, 25.0, -25.0, 20.0];
        assert!(platform.check(&wanted).is_some(), "the test needs a pose out of reach");
        let got = envelope.reachable(wanted);
        assert!(platform.check(&got).is_none(), "what it gives is reachable: {got:?}");
        let share = |pose: &Pose, axis: usize| {
            (pose[axis] - limits[axis].neutral).abs() / (limits[axis].high - limits[axis].low)
        };
        let most = (0..6).map(|axis| share(&got, axis)).fold(0.0, f64::max);
        let mut scaled = 0;
        for axis in 0..6 {
            let (n, w, g) = (limits[axis].neutral, wanted[axis], got[axis]);
            assert!(
                (g - n) * (w - n) >= 0.0 && (g - n).abs() <= (w - n).abs(),
                "axis {axis} only toward neutral"
            );
            if g != w {
                scaled += 1;
                let ratio = (g - n) / (w - n);
                let steps = ratio.ln() / 0.9f64.ln();
                assert!((steps - steps.round()).abs() < 1e-6, "axis {axis}: by whole steps of 0.9, {steps}");
                assert!(
                    share(&got, axis) >= 0.9 * most - 1e-12,
                    "axis {axis} was the worst share when scaled"
                );
            }
        }
        assert!(scaled >= 2, "the pose needs more than one axis scaled here: {got:?}");
        let one_step_less: Vec<Pose> = (0..6)
            .filter(|&axis| got[axis] != wanted[axis])
            .map(|axis| {
                let mut pose = got;
                pose[axis] = limits[axis].neutral + (got[axis] - limits[axis].neutral) / 0.9;
                pose
            })
            .collect();
        assert!(
            one_step_less.iter().any(|pose| platform.check(pose).is_some()),
            "and no further than needed"
        );
    }

    #[test]
    fn a_platform_that_cannot_reach_even_its_neutral_gets_the_neutral_pose() {
        let mut limits = offset_limits(1.0);
        limits[2] = AxisLimits { low: 1.0, high: 2.0, neutral: 1.5, ..limits[2] };
        let platform = hexapod();
        assert!(platform.check(&neutral_of(&limits)).is_some());
        let envelope = Envelope::new(limits, Some(platform), 0.01);
        assert_eq!(envelope.reachable([0.9, 0.4, 1.9, 20.0, 20.0, 20.0]), neutral_of(&limits));
    }

    #[test]
    fn a_step_of_no_finite_positive_length_moves_nothing_and_one_of_a_cycle_moves_every_axis() {
        let limits = offset_limits(1.0);
        let wanted = [0.9, 0.4, 0.25, 20.0, 20.0, 20.0];
        for dt in [f64::INFINITY, f64::NAN, -0.01, 0.0] {
            let mut envelope = Envelope::new(limits, None, 0.01);
            for _ in 0..5 {
                assert_eq!(envelope.step(&wanted, dt, false), neutral_of(&limits), "dt {dt}");
            }
            assert!(envelope.motion().iter().all(|m| m.velocity == 0.0), "dt {dt}");
        }
        let mut envelope = Envelope::new(limits, None, 0.01);
        let pose = (0..5).map(|_| envelope.step(&wanted, 0.01, false)).last().unwrap();
        let motion = envelope.motion();
        for axis in 0..6 {
            assert_eq!(motion[axis].position, pose[axis]);
            assert!(
                motion[axis].velocity > 0.0 && pose[axis] > limits[axis].neutral,
                "axis {axis}: {pose:?}"
            );
        }
        let parked = (0..2000).map(|_| envelope.step(&wanted, 0.01, true)).last().unwrap();
        assert_eq!(parked, neutral_of(&limits), "parking goes to neutral whatever is wanted");
    }

    /// An envelope on the hexapod moved in heave from neutral to `heave_m` at `velocity` m/s,
    /// with the leg-speed monitor at `leg_limit`: its count, and the fastest leg step seen.
    fn leg_monitor_after_heave(velocity: f64, leg_limit: Option<f64>) -> (u64, f64) {
        let limits = offset_limits(velocity);
        let platform = Platform { actuator_speed_max: leg_limit, ..hexapod() };
        let mut envelope = Envelope::new(limits, Some(platform), 0.01);
        let mut wanted = neutral_of(&limits);
        wanted[2] = 0.25;
        let mut legs = platform.actuator_positions(&neutral_of(&limits));
        let mut fastest: f64 = 0.0;
        for _ in 0..300 {
            let now = platform.actuator_positions(&envelope.step(&wanted, 0.01, false));
            fastest = now.iter().zip(&legs).map(|(a, b)| (a - b).abs()).fold(fastest, f64::max);
            legs = now;
        }
        (envelope.leg_speed_exceeded(), fastest)
    }

    #[test]
    fn the_leg_monitor_counts_every_cycle_a_leg_outruns_its_speed_limit_and_no_other() {
        let (fast, fastest) = leg_monitor_after_heave(2.0, Some(0.5));
        assert!(fastest > 0.5 * 0.01, "legs faster than 0.5 m/s: {fastest} m a cycle");
        assert!((5..=20).contains(&fast), "a count of each fast cycle, not a flag: {fast}");
        let (slow, slowest) = leg_monitor_after_heave(0.1, Some(0.5));
        assert!(slowest > 0.0 && slowest < 0.5 * 0.01, "{slowest}");
        assert_eq!(slow, 0, "legs within their limit are not counted, however long they move");
        assert_eq!(leg_monitor_after_heave(2.0, None).0, 0, "no limit, no monitor");
    }

    #[test]
    fn a_leg_moving_at_exactly_its_speed_limit_is_within_it() {
        let (_, fastest) = leg_monitor_after_heave(0.1, None);
        let limit = fastest / 0.01;
        assert_eq!(
            leg_monitor_after_heave(0.1, Some(limit)).0,
            0,
            "the rounding slack is on the side of the limit"
        );
        assert!(
            leg_monitor_after_heave(0.1, Some(limit * (1.0 - 1e-6))).0 > 0,
            "a hair slower limit counts it"
        );
    }
}
