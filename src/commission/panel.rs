//! The panel test's plan (pure): what each output of a profile is set to, in turn, once the
//! panel is wired, in the manner of MobiFlight's output test and an industrial lamp test.
//!
//! - a dial: neutral, its minimum, its quarter points, its maximum, and neutral again;
//! - a status field: each value its signal's value table names (a mode display through `normal`,
//!   `sink/freeze`, `zero`), or its ends, then neutral;
//! - each lamp on alone and off, then every lamp on, then every lamp off (then each back at
//!   its neutral state, which may be lit);
//! - with the motion base asked for: each pose axis to a reduced share of its range each way and
//!   back to neutral, at a reduced share of its speed ([`MotionTest`]); the actuators follow
//!   through the platform's kinematics, as in `run`.
//!
//! The plan only says where each output goes; the command moves them there through the output
//! image (slew, motion limits, the safety envelope), holds each step, and restores neutral.

use crate::profile::{Channel, ChannelMap, POSE_AXES};

/// What the panel test moves, and how far the motion base may go.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanOptions {
    /// Only these quantities (every output, lamp and, with `motion`, pose axis when empty).
    pub only: Vec<String>,
    /// The motion base, within a reduced envelope; `None`: never driven.
    pub motion: Option<MotionTest>,
}

/// How the motion base moves in the panel test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionTest {
    /// The share of each axis's range, each side of neutral, it is driven to (0..=0.5).
    pub reach: f64,
    /// The share of each axis's velocity, acceleration and jerk limits it moves at (0..=1).
    pub speed: f64,
}

impl Default for MotionTest {
    fn default() -> Self {
        MotionTest { reach: 0.25, speed: 0.25 }
    }
}

/// What an item of the test drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "kind", content = "index", rename_all = "snake_case")]
pub enum Target {
    /// A dial (`[[output]]` by index).
    Dial(usize),
    /// A status field (`[[output]]` by index, a `status.*` quantity).
    Status(usize),
    /// A lamp (`[[lamp]]` by index).
    Lamp(usize),
    /// Every lamp at once.
    AllLamps,
    /// A pose axis of the motion base (0..6, surge to yaw).
    Axis(usize),
}

/// One setting of an item, held for the test's interval.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Step {
    /// What it is called in the prompt and the report (`neutral`, `minimum`, `25 %`, `zero`).
    pub label: String,
    /// The engineering value (a lamp: 1 lit, 0 out).
    pub value: f64,
}

/// One item of the test.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Item {
    /// The quantity (or `all lamps`).
    pub name: String,
    /// What it drives.
    pub target: Target,
    /// Its settings in order; the last is neutral.
    pub steps: Vec<Step>,
}

/// A quantity named for the test that the profile does not send.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownItem {
    /// The name given.
    pub name: String,
    /// What the profile sends.
    pub known: Vec<String>,
}

impl std::fmt::Display for UnknownItem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} is not an output, lamp or pose axis of the profile (hint: its outputs are {})",
            self.name,
            self.known.join(", ")
        )
    }
}

impl std::error::Error for UnknownItem {}

/// The test's items in order: dials, status fields, lamps one by one, every lamp, then (with
/// `motion`) the pose axes.
pub fn plan(map: &ChannelMap, options: &PlanOptions) -> Result<Vec<Item>, UnknownItem> {
    let known = known_names(map, options.motion.is_some());
    if let Some(name) = options.only.iter().find(|n| !known.contains(n)) {
        return Err(UnknownItem { name: name.clone(), known });
    }
    let wanted = |name: &str| options.only.is_empty() || options.only.iter().any(|n| n == name);
    let mut items = Vec::new();
    for (index, output) in map.outputs.iter().enumerate() {
        let name = output.quantity.spec().name;
        if !wanted(name) {
            continue;
        }
        let (target, steps) = if name.starts_with("status.") {
            (Target::Status(index), status_steps(map, index))
        } else {
            (Target::Dial(index), dial_steps(map, index))
        };
        items.push(Item { name: name.to_owned(), target, steps });
    }
    let lamps: Vec<usize> =
        (0..map.lamps.len()).filter(|&i| wanted(map.lamps[i].quantity.spec().name)).collect();
    for &index in &lamps {
        let lit = vec![step("on", 1.0), step("off", 0.0)];
        items.push(Item {
            name: map.lamps[index].quantity.spec().name.to_owned(),
            target: Target::Lamp(index),
            steps: lit,
        });
    }
    if lamps.len() > 1 || (options.only.is_empty() && !lamps.is_empty()) {
        let steps = vec![step("every lamp on", 1.0), step("every lamp off", 0.0)];
        items.push(Item { name: "all lamps".into(), target: Target::AllLamps, steps });
    }
    if let Some(motion) = options.motion {
        for (axis, name) in POSE_AXES.iter().enumerate() {
            if wanted(name) && map.axes.iter().any(|a| a.pose_axis() == Some(axis)) {
                items.push(Item {
                    name: (*name).to_owned(),
                    target: Target::Axis(axis),
                    steps: axis_steps(map, axis, motion),
                });
            }
        }
    }
    Ok(items)
}

/// Every name the test can be asked for.
fn known_names(map: &ChannelMap, motion: bool) -> Vec<String> {
    let outputs = map.outputs.iter().map(|o| o.quantity.spec().name);
    let lamps = map.lamps.iter().map(|l| l.quantity.spec().name);
    let axes = map.axes.iter().filter(|a| motion && a.pose_axis().is_some()).map(|a| a.quantity.spec().name);
    outputs.chain(lamps).chain(axes).map(str::to_owned).collect()
}

fn step(label: &str, value: f64) -> Step {
    Step { label: label.to_owned(), value }
}

/// Neutral, the minimum, the quarter points, the maximum, neutral.
fn dial_steps(map: &ChannelMap, index: usize) -> Vec<Step> {
    let output = &map.outputs[index];
    let (low, high) = output.scaling.curve.x_range();
    let span = high - low;
    let mut steps = vec![step("neutral", output.neutral), step("minimum", low)];
    for (label, share) in [("25 %", 0.25), ("50 %", 0.5), ("75 %", 0.75)] {
        steps.push(step(label, low + share * span));
    }
    steps.push(step("maximum", high));
    steps.push(step("neutral", output.neutral));
    steps
}

/// Each value the signal's value table names (as engineering values), else both ends; neutral.
fn status_steps(map: &ChannelMap, index: usize) -> Vec<Step> {
    let output = &map.outputs[index];
    let (low, high) = output.scaling.curve.x_range();
    let mut steps: Vec<Step> =
        map.named_values(Channel::Output(index)).into_iter().map(|(value, name)| step(name, value)).collect();
    if steps.is_empty() {
        steps = vec![step("minimum", low), step("maximum", high)];
    }
    steps.push(step("neutral", output.neutral));
    steps
}

/// Neutral, a reduced share of the range up, neutral, the same share down, neutral.
fn axis_steps(map: &ChannelMap, axis: usize, motion: MotionTest) -> Vec<Step> {
    let limits = map.pose_limits()[axis];
    let up = limits.neutral + motion.reach * (limits.high - limits.neutral);
    let down = limits.neutral - motion.reach * (limits.neutral - limits.low);
    let percent = format!("{:.0} %", motion.reach * 100.0);
    vec![
        step("neutral", limits.neutral),
        step(&format!("+{percent} of its travel"), up),
        step("neutral", limits.neutral),
        step(&format!("-{percent} of its travel"), down),
        step("neutral", limits.neutral),
    ]
}

/// The map with each motion axis's velocity, acceleration and jerk limits scaled by `speed`,
/// so the output image moves it at that share of its speed (the jerk limit keeps its ratio
/// to the acceleration limit, so the smoothing window is the profile's).
pub fn at_reduced_speed(map: &ChannelMap, speed: f64) -> ChannelMap {
    let mut reduced = map.clone();
    for axis in &mut reduced.axes {
        let limits = axis.axis_limits();
        axis.velocity_limit_per_s = Some(limits.velocity * speed);
        axis.acceleration_limit_per_s2 = Some(limits.acceleration * speed);
        axis.jerk_limit_per_s3 = Some(limits.jerk * speed);
    }
    reduced
}

/// The pose the test asks of the motion base at one step of an axis item: every other axis at
/// neutral.
pub fn pose_for(map: &ChannelMap, axis: usize, value: f64) -> crate::cueing::Pose {
    let mut pose = map.pose_limits().map(|l| l.neutral);
    pose[axis] = value;
    pose
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cab() -> ChannelMap {
        ChannelMap::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("hw-profiles/utnrs-cab.toml"))
            .unwrap()
    }

    #[test]
    fn dials_go_through_their_quarter_points_and_status_fields_through_their_named_values() {
        let map = cab();
        let items = plan(&map, &PlanOptions { only: vec![], motion: None }).unwrap();
        let depth = items.iter().find(|i| i.name == "instrument.depth").unwrap();
        let values: Vec<f64> = depth.steps.iter().map(|s| s.value).collect();
        assert_eq!(values, [0.0, 0.0, 2250.0, 4500.0, 6750.0, 9000.0, 0.0]);
        let mode = items.iter().find(|i| i.name == "status.mode").unwrap();
        let labels: Vec<(&str, f64)> = mode.steps.iter().map(|s| (s.label.as_str(), s.value)).collect();
        assert_eq!(labels[..3], [("normal", 0.0), ("sink/freeze", 1.0), ("zero", 2.0)]);
        assert_eq!(labels.last(), Some(&("neutral", 0.0)));
        let lamps = items.iter().filter(|i| matches!(i.target, Target::Lamp(_))).count();
        assert_eq!(lamps, map.lamps.len());
        assert!(items.iter().any(|i| i.target == Target::AllLamps));
        assert!(items.iter().all(|i| !matches!(i.target, Target::Axis(_))), "no motion unless asked");
    }

    #[test]
    fn the_motion_base_moves_a_reduced_share_each_way_at_a_reduced_speed() {
        let map = cab();
        let options = PlanOptions { only: vec!["motion.heave".into()], motion: Some(MotionTest::default()) };
        let items = plan(&map, &options).unwrap();
        assert_eq!(items.len(), 1);
        let limits = map.pose_limits()[2];
        let values: Vec<f64> = items[0].steps.iter().map(|s| s.value).collect();
        let up = limits.neutral + 0.25 * (limits.high - limits.neutral);
        let down = limits.neutral - 0.25 * (limits.neutral - limits.low);
        assert_eq!(values, [limits.neutral, up, limits.neutral, down, limits.neutral]);
        let slow = at_reduced_speed(&map, 0.25);
        let heave = slow.axes.iter().find(|a| a.pose_axis() == Some(2)).unwrap().axis_limits();
        assert!((heave.velocity - 0.25 * limits.velocity).abs() < 1e-12);
        assert!((heave.jerk / heave.acceleration - limits.jerk / limits.acceleration).abs() < 1e-9);
        let pose = pose_for(&map, 2, up);
        assert_eq!(pose[2], up);
    }

    #[test]
    fn a_name_the_profile_does_not_send_is_refused_with_what_it_does() {
        let map = cab();
        let error =
            plan(&map, &PlanOptions { only: vec!["instrument.dept".into()], motion: None }).unwrap_err();
        assert!(error.to_string().starts_with("instrument.dept is not an output, lamp or pose axis of the profile (hint: its outputs are instrument.depth, "));
        let no_motion = plan(&map, &PlanOptions { only: vec!["motion.heave".into()], motion: None });
        assert!(no_motion.is_err(), "an axis only with the motion base asked for");
    }
}
