//! The output image (the seeds' SMI and CCM scaling, then RTIO): engineering values per output,
//! blended between neutral and the simulation by the arming level, slew- and motion-limited,
//! then encoded into the messages due this cycle.
//!
//! Nothing jumps: dials move at most `slew_per_s`; motion axes move within their velocity,
//! acceleration and jerk limits (braking early enough to stop at the target); arming and disarming ramp
//! the blend level. On a fault the dials hold and the axes park at neutral along their limits.
//! Lamps and status fields of the bridge itself (`lamp.*`, `status.*`) always tell the truth.
//! Actuator axes (`motion.actuator_N`) are the platform's inverse kinematics of the pose axes
//! as sent, so they inherit the pose axes' limits and never disagree with them.

use super::sources::{Source, Sources};
pub use crate::cueing::AxisMotion;
use crate::cueing::{AxisTrajectory, Platform, Pose};
use crate::frame::Frame;
use crate::profile::{Channel, ChannelMap, Direction};
use crate::roles::is_bridge_own;

/// How outputs are driven this cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    /// 0 = neutral, 1 = following the simulation; ramps in between.
    pub level: f64,
    /// Dials hold their last value (a fault).
    pub hold: bool,
    /// Axes go to neutral whatever the simulation says (a fault, a shutdown).
    pub park: bool,
}

/// The output image.
#[derive(Clone, Debug)]
pub struct OutputImage {
    sent: Vec<f64>,
    lamps: Vec<bool>,
    own_outputs: Vec<bool>,
    own_lamps: Vec<bool>,
    axes: Vec<AxisTrajectory>,
    actuators: Actuators,
    period_ticks: Vec<u64>,
}

/// The actuator positions of the platform, when the map sends any.
#[derive(Clone, Debug)]
struct Actuators {
    platform: Option<Platform>,
    neutral_pose: Pose,
    positions: [AxisMotion; 6],
    leg_of: Vec<Option<usize>>,
    pose_of: Vec<Option<usize>>,
}

impl Actuators {
    fn new(map: &ChannelMap) -> Actuators {
        let platform = map
            .motion
            .as_ref()
            .and_then(|m| m.platform)
            .filter(|_| map.axes.iter().any(|a| a.actuator().is_some()));
        let neutral_pose = map.pose_limits().map(|l| l.neutral);
        let at_rest = |position: f64| AxisMotion { position, velocity: 0.0 };
        let positions =
            platform.map_or([at_rest(0.0); 6], |p| p.actuator_positions(&neutral_pose).map(at_rest));
        Actuators {
            platform,
            neutral_pose,
            positions,
            leg_of: map.axes.iter().map(|a| a.actuator()).collect(),
            pose_of: map.axes.iter().map(|a| a.pose_axis()).collect(),
        }
    }

    /// Inverse kinematics of the pose the axes now send.
    fn follow(&mut self, axes: &[AxisTrajectory], dt_s: f64) {
        let Some(platform) = &self.platform else { return };
        let mut pose = self.neutral_pose;
        for (axis, pose_axis) in axes.iter().zip(&self.pose_of) {
            if let Some(index) = pose_axis {
                pose[*index] = axis.motion().position;
            }
        }
        for (motion, position) in self.positions.iter_mut().zip(platform.actuator_positions(&pose)) {
            *motion = AxisMotion { position, velocity: (position - motion.position) / dt_s };
        }
    }
}

impl OutputImage {
    /// Every output at neutral; periods converted to cycles of `dt_s`.
    pub fn new(map: &ChannelMap, dt_s: f64) -> OutputImage {
        let period_ticks = map
            .messages
            .iter()
            .map(|m| m.period_ms.map_or(0, |p| ((f64::from(p) / 1000.0 / dt_s).round() as u64).max(1)))
            .collect();
        OutputImage {
            sent: map.outputs.iter().map(|o| o.neutral).collect(),
            lamps: map.lamps.iter().map(|l| l.neutral).collect(),
            own_outputs: map.outputs.iter().map(|o| is_bridge_own(o.quantity)).collect(),
            own_lamps: map.lamps.iter().map(|l| is_bridge_own(l.quantity)).collect(),
            axes: map.axes.iter().map(|a| AxisTrajectory::new(&a.axis_limits(), dt_s)).collect(),
            actuators: Actuators::new(map),
            period_ticks,
        }
    }

    /// The engineering value output `index` sends.
    pub fn output(&self, index: usize) -> f64 {
        self.sent[index]
    }

    /// The state of axis `index`: a pose axis's own, an actuator's from the pose.
    pub fn axis(&self, index: usize) -> AxisMotion {
        self.actuators.leg_of[index]
            .map_or_else(|| self.axes[index].motion(), |leg| self.actuators.positions[leg])
    }

    /// The state lamp `index` shows.
    pub fn lamp(&self, index: usize) -> bool {
        self.lamps[index]
    }

    /// True when every axis is at neutral and still.
    pub fn parked(&self, map: &ChannelMap) -> bool {
        let legs = &self.actuators.leg_of;
        self.axes
            .iter()
            .zip(&map.axes)
            .zip(legs)
            .all(|((a, spec), leg)| leg.is_some() || a.rests_at(spec.neutral))
    }

    /// Moves every output one cycle towards its target. `target` gives the value of a source
    /// (numeric outputs and axes) and `lamp` a lamp's, each output's source from `sources`;
    /// `None` means neutral.
    pub fn update(
        &mut self,
        map: &ChannelMap,
        dt_s: f64,
        drive: Drive,
        sources: &Sources,
        target: impl Fn(Source) -> Option<f64>,
        lamp: impl Fn(Source) -> Option<bool>,
    ) {
        let outputs = self.sent.iter_mut().zip(&map.outputs).zip(&sources.outputs).zip(&self.own_outputs);
        for (((sent, spec), source), &own) in outputs {
            let wanted = target(*source).filter(|v| v.is_finite()).unwrap_or(spec.neutral);
            let goal = if own {
                wanted
            } else if drive.hold {
                *sent
            } else {
                spec.neutral + drive.level * (wanted - spec.neutral)
            };
            *sent = match spec.slew_per_s {
                Some(slew) if !own => *sent + (goal - *sent).clamp(-slew * dt_s, slew * dt_s),
                _ => goal,
            };
        }
        let lamps = self.lamps.iter_mut().zip(&map.lamps).zip(&sources.lamps).zip(&self.own_lamps);
        for (((state, spec), source), &own) in lamps {
            let wanted = lamp(*source).unwrap_or(spec.neutral);
            *state = if own || drive.level >= 0.5 { wanted } else { spec.neutral };
        }
        let legs = &self.actuators.leg_of;
        let axes = self.axes.iter_mut().zip(&map.axes).zip(&sources.axes).zip(legs);
        for (((axis, spec), source), _) in axes.filter(|(_, leg)| leg.is_none()) {
            let wanted = target(*source).filter(|v| v.is_finite()).unwrap_or(spec.neutral);
            let goal =
                if drive.park { spec.neutral } else { spec.neutral + drive.level * (wanted - spec.neutral) };
            axis.step(&spec.axis_limits(), goal, dt_s);
        }
        self.actuators.follow(&self.axes, dt_s);
    }

    /// Encodes the to_rig messages due at `tick` and hands each frame to `send` with its bus
    /// and its message's index.
    pub fn encode_due(&self, map: &ChannelMap, tick: u64, mut send: impl FnMut(usize, usize, &Frame)) {
        for (message, &period) in self.period_ticks.iter().enumerate() {
            if period > 0
                && tick.is_multiple_of(period)
                && map.messages[message].direction == Direction::ToRig
            {
                send(map.messages[message].bus, message, &self.encode(map, message));
            }
        }
    }

    /// Encodes every to_rig message now (the final frames of a shutdown).
    pub fn encode_all(&self, map: &ChannelMap, mut send: impl FnMut(usize, usize, &Frame)) {
        for (message, spec) in map.messages.iter().enumerate() {
            if spec.direction == Direction::ToRig {
                send(spec.bus, message, &self.encode(map, message));
            }
        }
    }

    fn encode(&self, map: &ChannelMap, message: usize) -> Frame {
        let spec = &map.messages[message];
        let mut payload = [0u8; 64];
        for signal in &map.signals[spec.signals.clone()] {
            let Some(channel) = signal.channel else { continue };
            let value = match channel {
                Channel::Output(i) => self.sent[i],
                Channel::Lamp(i) => f64::from(u8::from(self.lamps[i])),
                Channel::Axis(i) => self.axis(i).position,
                Channel::Analog(_) | Channel::Discrete(_) => continue,
            };
            signal.codec.encode(&mut payload, map.physical_value(channel, value));
        }
        Frame::data_frame(spec.id, &payload[..usize::from(spec.dlc)])
            .expect("the profile's dlc is a valid length")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn utnrs() -> ChannelMap {
        ChannelMap::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("hw-profiles/utnrs-cab.toml"))
            .unwrap()
    }

    fn output_named(map: &ChannelMap, name: &str) -> usize {
        map.outputs.iter().position(|o| o.quantity.spec().name == name).unwrap()
    }

    fn axis_named(map: &ChannelMap, name: &str) -> usize {
        map.axes.iter().position(|a| a.quantity.spec().name == name).unwrap()
    }

    fn lamp_named(map: &ChannelMap, name: &str) -> usize {
        map.lamps.iter().position(|l| l.quantity.spec().name == name).unwrap()
    }

    /// Every output and lamp fed by the vehicle reading of its own index.
    fn vehicle_sources(map: &ChannelMap) -> Sources {
        Sources {
            outputs: (0..map.outputs.len()).map(Source::Vehicle).collect(),
            lamps: (0..map.lamps.len()).map(Source::Vehicle).collect(),
            ..Sources::pose_only(map)
        }
    }

    const DRIVEN: Drive = Drive { level: 1.0, hold: false, park: false };

    #[test]
    fn a_dial_follows_the_arming_blend_about_its_neutral_at_most_its_slew_a_cycle() {
        let mut map = utnrs();
        let (depth, heading) =
            (output_named(&map, "instrument.depth"), output_named(&map, "instrument.heading"));
        map.outputs[depth].neutral = 10.0;
        map.outputs[heading].neutral = 10.0;
        let dt = 0.01;
        let mut image = OutputImage::new(&map, dt);
        assert_eq!((image.output(depth), image.output(heading)), (10.0, 10.0), "neutral before any cycle");
        let sources = vehicle_sources(&map);
        let wanted = std::cell::Cell::new(110.0);
        let target = |_: Source| Some(wanted.get());
        let half = Drive { level: 0.5, ..DRIVEN };
        image.update(&map, dt, half, &sources, target, |_| None);
        assert_eq!(image.output(heading), 60.0, "no slew limit: neutral + level·(wanted − neutral)");
        assert_eq!(image.output(depth), 16.0, "600 ft/s for 10 ms from 10 ft");
        for _ in 0..8 {
            image.update(&map, dt, half, &sources, target, |_| None);
        }
        assert_eq!(image.output(depth), 60.0, "lands on its goal without passing it");
        wanted.set(-1000.0);
        image.update(&map, dt, DRIVEN, &sources, target, |_| None);
        assert_eq!(
            (image.output(depth), image.output(heading)),
            (54.0, -1000.0),
            "down by 6 ft, and at once"
        );
    }

    #[test]
    fn on_a_fault_the_dials_hold_while_the_bridge_own_fields_tell_the_truth() {
        let mut map = utnrs();
        let (depth, heading) =
            (output_named(&map, "instrument.depth"), output_named(&map, "instrument.heading"));
        let fault_count = output_named(&map, "status.fault_count");
        map.outputs[fault_count].slew_per_s = Some(1.0);
        let dt = 0.01;
        let mut image = OutputImage::new(&map, dt);
        let sources = vehicle_sources(&map);
        let wanted = std::cell::Cell::new(30.0);
        let target = |_: Source| Some(wanted.get());
        image.update(&map, dt, DRIVEN, &sources, target, |_| None);
        assert_eq!((image.output(depth), image.output(heading)), (6.0, 30.0));
        wanted.set(200.0);
        let fault = Drive { level: 0.0, hold: true, park: true };
        for _ in 0..3 {
            image.update(&map, dt, fault, &sources, target, |_| None);
        }
        assert_eq!(
            (image.output(depth), image.output(heading)),
            (6.0, 30.0),
            "held where the fault found them"
        );
        assert_eq!(
            image.output(fault_count),
            200.0,
            "a status field is never blended, held or slewed, even given a slew"
        );
        let not_a_number = |_: Source| Some(f64::NAN);
        image.update(&map, dt, DRIVEN, &sources, not_a_number, |_| None);
        assert_eq!(image.output(heading), 0.0, "a non-finite value sends neutral");
        assert_eq!(image.output(fault_count), 0.0);
    }

    #[test]
    fn panel_lamps_light_from_half_armed_and_the_bridge_lamps_always() {
        let map = utnrs();
        let indicator = lamp_named(&map, "indicator.main_ballast");
        let (armed, fault) = (lamp_named(&map, "lamp.armed"), lamp_named(&map, "lamp.fault"));
        let dt = 0.01;
        let mut image = OutputImage::new(&map, dt);
        assert!(
            !image.lamp(indicator) && !image.lamp(armed) && image.lamp(fault),
            "neutral: the fault lamp lit"
        );
        let sources = vehicle_sources(&map);
        let lamp = |source: Source| Some(source != Source::Vehicle(fault));
        let at = |level: f64| Drive { level, ..DRIVEN };
        image.update(&map, dt, at(0.0), &sources, |_| None, lamp);
        assert!(!image.lamp(indicator) && image.lamp(armed) && !image.lamp(fault), "own lamps at level 0");
        image.update(&map, dt, at(0.499), &sources, |_| None, lamp);
        assert!(!image.lamp(indicator), "below half the blend a panel lamp stays at neutral");
        image.update(&map, dt, at(0.5), &sources, |_| None, lamp);
        assert!(image.lamp(indicator));
        image.update(&map, dt, at(1.0), &sources, |_| None, |_| None);
        assert!(!image.lamp(indicator) && image.lamp(fault), "no source: neutral");
    }

    #[test]
    fn an_axis_blends_about_its_own_neutral_and_parks_back_to_it() {
        let mut map = utnrs();
        let pitch = axis_named(&map, "motion.pitch");
        map.axes[pitch].neutral = 2.0;
        let dt = 0.01;
        let mut image = OutputImage::new(&map, dt);
        assert_eq!(image.axis(pitch), AxisMotion { position: 2.0, velocity: 0.0 });
        let sources = Sources::pose_only(&map);
        let target = |source: Source| (source == Source::Pose(4)).then_some(12.0);
        for _ in 0..500 {
            image.update(&map, dt, Drive { level: 0.5, ..DRIVEN }, &sources, target, |_| None);
        }
        assert_eq!(image.axis(pitch), AxisMotion { position: 7.0, velocity: 0.0 });
        assert!(!image.parked(&map));
        for _ in 0..500 {
            image.update(&map, dt, Drive { level: 0.5, hold: false, park: true }, &sources, target, |_| None);
        }
        assert_eq!(image.axis(pitch), AxisMotion { position: 2.0, velocity: 0.0 });
        assert!(image.parked(&map));
    }

    #[test]
    fn each_to_rig_message_is_encoded_on_the_ticks_of_its_period_and_a_from_rig_one_never() {
        let map = utnrs();
        let image = OutputImage::new(&map, 0.01);
        let mut sent = vec![Vec::new(); map.messages.len()];
        for tick in 0..20 {
            image.encode_due(&map, tick, |bus, message, frame| {
                assert_eq!((bus, frame.id()), (map.messages[message].bus, map.messages[message].id));
                sent[message].push(tick);
            });
        }
        for (message, ticks) in map.messages.iter().zip(&sent) {
            let expected: Vec<u64> = match (message.direction, message.period_ms) {
                (Direction::ToRig, Some(10)) => (0..20).collect(),
                (Direction::ToRig, Some(50)) => vec![0, 5, 10, 15],
                (Direction::ToRig, Some(100)) => vec![0, 10],
                (Direction::FromRig, _) => vec![],
                other => panic!("{}: no case for {other:?}", message.name),
            };
            assert_eq!(ticks, &expected, "{}", message.name);
        }
        let mut all = Vec::new();
        image.encode_all(&map, |_, message, _| all.push(message));
        let to_rig: Vec<usize> =
            (0..map.messages.len()).filter(|&m| map.messages[m].direction == Direction::ToRig).collect();
        assert_eq!(all, to_rig);
    }

    #[test]
    fn axes_move_and_park_within_their_velocity_acceleration_and_jerk_limits() {
        let map = utnrs();
        let dt = 0.01;
        let mut image = OutputImage::new(&map, dt);
        let pitch = axis_named(&map, "motion.pitch");
        let limits = map.axes[pitch].axis_limits();
        let sources = Sources::pose_only(&map);
        let target = |source: Source| (source == Source::Pose(4)).then_some(15.0);
        let mut sent = [0.0; 4];
        let mut check = |image: &OutputImage| {
            sent = [sent[1], sent[2], sent[3], image.axis(pitch).position];
            let x = sent;
            let within = |value: f64, limit: f64| value.abs() <= limit * (1.0 + 1e-9);
            assert!(within((x[3] - x[2]) / dt, limits.velocity), "velocity: {x:?}");
            assert!(
                within((x[3] - 2.0 * x[2] + x[1]) / dt.powi(2), limits.acceleration),
                "acceleration: {x:?}"
            );
            assert!(within((x[3] - 3.0 * x[2] + 3.0 * x[1] - x[0]) / dt.powi(3), limits.jerk), "jerk: {x:?}");
        };
        for _ in 0..500 {
            image
                .update(&map, dt, Drive { level: 1.0, hold: false, park: false }, &sources, target, |_| None);
            check(&image);
            assert!(image.axis(pitch).position <= 15.0, "no overshoot");
        }
        assert_eq!(image.axis(pitch), AxisMotion { position: 15.0, velocity: 0.0 });
        for _ in 0..500 {
            image.update(&map, dt, Drive { level: 1.0, hold: true, park: true }, &sources, target, |_| None);
            check(&image);
            assert!(image.axis(pitch).position >= 0.0, "no overshoot through neutral");
        }
        assert!(image.parked(&map));
    }

    #[test]
    fn actuator_axes_send_the_inverse_kinematics_of_the_pose_sent() {
        let map = utnrs();
        let dt = 0.01;
        let mut image = OutputImage::new(&map, dt);
        let platform = map.motion.as_ref().and_then(|m| m.platform).unwrap();
        let legs: Vec<usize> = (1..=6).map(|i| axis_named(&map, &format!("motion.actuator_{i}"))).collect();
        let pose_axes: Vec<usize> =
            crate::profile::POSE_AXES.iter().map(|name| axis_named(&map, name)).collect();
        let sources = Sources::pose_only(&map);
        let target = |source: Source| match source {
            Source::Pose(4) => Some(12.0),
            Source::Pose(2) => Some(-0.1),
            Source::Pose(5) => Some(-5.0),
            _ => None,
        };
        let mut previous = platform.actuator_positions(&[0.0; 6]);
        for _ in 0..150 {
            image
                .update(&map, dt, Drive { level: 1.0, hold: false, park: false }, &sources, target, |_| None);
            let pose: Pose = std::array::from_fn(|a| image.axis(pose_axes[a]).position);
            let expected = platform.actuator_positions(&pose);
            for (leg, &axis) in legs.iter().enumerate() {
                assert_eq!(image.axis(axis).position, expected[leg], "leg {} at {pose:?}", leg + 1);
                let velocity = (expected[leg] - previous[leg]) / dt;
                assert_eq!(image.axis(axis).velocity, velocity, "leg {} speed at {pose:?}", leg + 1);
            }
            previous = expected;
        }
        let message = map.messages.iter().position(|m| m.name == "motion_legs_a").unwrap();
        let frame = image.encode(&map, message);
        let counts = |i: usize| f64::from(u16::from_le_bytes([frame.data()[2 * i], frame.data()[2 * i + 1]]));
        for (leg, &axis) in legs.iter().enumerate().take(3) {
            let extension = image.axis(axis).position;
            assert!((extension - 0.873998).abs() > 0.01, "leg {} moved off neutral: {extension}", leg + 1);
            assert_eq!(counts(leg), (extension * 10_000.0).round(), "leg {} in 0.1 mm", leg + 1);
        }
    }
}
