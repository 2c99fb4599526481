//! Lesson plans: a file of instructor actions (failures, the ocean, modes, a message shown to
//! the instructor), each at its time after the plan starts or when a reading crosses a value,
//! run in order by the station. This module reads a plan (a serde mirror with unknown keys
//! refused, then checked against the rig's vehicle: its readings and failures by name) and runs
//! it as a pure state machine over the rig's time and readings; the station's watch feeds it
//! and sends what falls due through the command box, so each action is logged and recorded as
//! the instructor's own. No file, clock or socket here.

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::cycle::Command;
use crate::profile::{ProfileErrors, check::Checker};
use crate::rig::RigInfo;

/// The latest a timed step may come, s after the plan starts (a day).
pub const MAX_AT_S: f64 = 86_400.0;

/// A lesson plan file, as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlan {
    lesson: RawLesson,
    #[serde(default)]
    step: Vec<Spanned<RawStep>>,
}

/// `[lesson]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLesson {
    name: Spanned<String>,
    #[serde(default)]
    description: String,
    vehicle_kind: Option<Spanned<String>>,
}

/// One `[[step]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStep {
    at_s: Option<Spanned<f64>>,
    when: Option<Spanned<RawWhen>>,
    command: Option<Spanned<Command>>,
    fail: Option<Spanned<String>>,
    clear: Option<Spanned<String>>,
    message: Option<Spanned<String>>,
}

/// A step's `when = { reading = "...", above = N }` (or `below`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWhen {
    reading: Spanned<String>,
    above: Option<Spanned<f64>>,
    below: Option<Spanned<f64>>,
}

/// A checked lesson plan.
#[derive(Clone, Debug, PartialEq)]
pub struct LessonPlan {
    /// Its name.
    pub name: String,
    /// What it trains.
    pub description: String,
    /// Its steps, in the order they run.
    pub steps: Vec<Step>,
}

/// One step: when it comes, what it does, what it says.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// When its turn comes (once every step before it has come).
    pub when: Trigger,
    /// The command it gives, if any.
    pub command: Option<Command>,
    /// The message it shows the instructor, if any.
    pub message: Option<String>,
    /// The step in words, as the station lists it.
    pub text: String,
}

/// When a step comes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Trigger {
    /// This long after the plan started, s.
    At(f64),
    /// When reading `index` goes above (or below) `threshold`.
    Reading {
        /// The reading's index in the session's readings.
        index: usize,
        /// Its quantity.
        quantity: &'static str,
        /// The value it must cross.
        threshold: f64,
        /// Above (true) or below.
        above: bool,
    },
}

impl Trigger {
    fn holds(&self, elapsed_s: f64, readings: &[f64]) -> bool {
        match *self {
            Trigger::At(at_s) => elapsed_s >= at_s,
            Trigger::Reading { index, threshold, above, .. } => {
                readings.get(index).is_some_and(|v| if above { *v > threshold } else { *v < threshold })
            }
        }
    }

    fn text(&self) -> String {
        match *self {
            Trigger::At(at_s) => format!("at {at_s} s"),
            Trigger::Reading { quantity, threshold, above, .. } => {
                format!("when {quantity} {} {threshold}", if above { ">" } else { "<" })
            }
        }
    }
}

/// Reads the plan `text` (of `file`) for a rig named by `info`; every error names its line,
/// key and value.
pub fn parse(file: &str, text: &str, info: &RigInfo) -> Result<LessonPlan, ProfileErrors> {
    crate::profile::check::check_with(file, text, |checker, raw: &RawPlan| build(checker, raw, info))
}

fn build(checker: &mut Checker<'_>, raw: &RawPlan, info: &RigInfo) -> LessonPlan {
    if let Some(kind) = &raw.lesson.vehicle_kind
        && kind.get_ref() != info.vehicle_kind
    {
        let hint = format!("this rig runs a {} (hint: a plan for it, or no vehicle_kind)", info.vehicle_kind);
        checker.report(
            kind.span(),
            "lesson.vehicle_kind",
            format!("the plan is for a {}", kind.get_ref()),
            Some(hint),
        );
    }
    let name = raw.lesson.name.get_ref().trim();
    if name.is_empty() {
        checker.report(raw.lesson.name.span(), "lesson.name", "is blank", None);
    }
    if raw.step.is_empty() {
        checker.report(
            0..0,
            "step",
            "the plan has no [[step]]",
            Some("add [[step]] at_s = 10, message = \"...\"".into()),
        );
    }
    let steps = raw.step.iter().enumerate().filter_map(|(i, s)| step(checker, s, i + 1, info)).collect();
    LessonPlan { name: name.to_owned(), description: raw.lesson.description.trim().to_owned(), steps }
}

fn step(
    checker: &mut Checker<'_>,
    spanned: &Spanned<RawStep>,
    number: usize,
    info: &RigInfo,
) -> Option<Step> {
    let raw = spanned.get_ref();
    let path = format!("step[{number}]");
    let when = trigger(checker, spanned, &path, info);
    let command = action(checker, spanned, &path, info);
    let message = raw.message.as_ref().map(|m| m.get_ref().trim().to_owned()).filter(|m| !m.is_empty());
    if command.is_none() && message.is_none() && names_no_action(raw) {
        let hint = Some("a command, fail = \"NAME\", clear = \"NAME\" or a message".into());
        checker.report(spanned.span(), path.clone(), "the step does nothing", hint);
    }
    let when = when?;
    let text = [Some(when.text()), command.as_ref().map(|c| describe(c, info.failures)), message.clone()]
        .into_iter()
        .flatten()
        .collect::<Vec<_>>()
        .join(": ");
    Some(Step { when, command, message, text })
}

/// True when the step names no action at all (so "does nothing" is the one error to give).
fn names_no_action(raw: &RawStep) -> bool {
    raw.command.is_none() && raw.fail.is_none() && raw.clear.is_none()
}

fn trigger(
    checker: &mut Checker<'_>,
    spanned: &Spanned<RawStep>,
    path: &str,
    info: &RigInfo,
) -> Option<Trigger> {
    let raw = spanned.get_ref();
    match (&raw.at_s, &raw.when) {
        (Some(at), None) => {
            let at_s = *at.get_ref();
            if !(at_s.is_finite() && (0.0..=MAX_AT_S).contains(&at_s)) {
                let hint = Some(format!("seconds after the plan starts, 0..={MAX_AT_S}"));
                checker.report(
                    at.span(),
                    format!("{path}.at_s"),
                    "must be a number of seconds, 0 or more",
                    hint,
                );
                return None;
            }
            Some(Trigger::At(at_s))
        }
        (None, Some(when)) => reading_trigger(checker, when, path, info),
        _ => {
            let hint = Some("at_s = 30, or when = { reading = \"instrument.depth\", above = 100 }".into());
            checker.report(
                spanned.span(),
                path.to_owned(),
                "a step needs exactly one of at_s and when",
                hint,
            );
            None
        }
    }
}

fn reading_trigger(
    checker: &mut Checker<'_>,
    when: &Spanned<RawWhen>,
    path: &str,
    info: &RigInfo,
) -> Option<Trigger> {
    let raw = when.get_ref();
    let name = raw.reading.get_ref();
    let index = info.quantities.iter().position(|q| q.spec().name == name);
    if index.is_none() {
        let known: Vec<&str> = info.quantities.iter().map(|q| q.spec().name).collect();
        let hint = Some(format!("the {} readings: {}", info.vehicle_kind, known.join(", ")));
        checker.report(
            raw.reading.span(),
            format!("{path}.when.reading"),
            "the vehicle has no such reading",
            hint,
        );
    }
    let (threshold, above) = match (&raw.above, &raw.below) {
        (Some(v), None) => (v, true),
        (None, Some(v)) => (v, false),
        _ => {
            let hint = Some("when = { reading = \"...\", above = 100 } or below = 100".into());
            checker.report(when.span(), format!("{path}.when"), "needs exactly one of above and below", hint);
            return None;
        }
    };
    let key = format!("{path}.when.{}", if above { "above" } else { "below" });
    let value = *threshold.get_ref();
    if !value.is_finite() {
        checker.report(threshold.span(), key, "must be a finite number", None);
        return None;
    }
    let quantity = info.quantities[index?].spec().name;
    Some(Trigger::Reading { index: index?, quantity, threshold: value, above })
}

fn action(
    checker: &mut Checker<'_>,
    spanned: &Spanned<RawStep>,
    path: &str,
    info: &RigInfo,
) -> Option<Command> {
    let raw = spanned.get_ref();
    let named = |name: &Spanned<String>, key: &str, checker: &mut Checker<'_>| {
        let index = info.failures.iter().position(|f| f == name.get_ref());
        if index.is_none() {
            let hint = Some(format!("the {} failures: {}", info.vehicle_kind, info.failures.join(", ")));
            checker.report(name.span(), format!("{path}.{key}"), "the vehicle has no such failure", hint);
        }
        index.and_then(|i| u8::try_from(i).ok())
    };
    match (&raw.command, &raw.fail, &raw.clear) {
        (None, None, None) => None,
        (Some(command), None, None) => checked_command(checker, command, path, info),
        (None, Some(name), None) => named(name, "fail", checker).map(|index| Command::SetFailure { index }),
        (None, None, Some(name)) => {
            named(name, "clear", checker).map(|index| Command::ClearFailure { index })
        }
        _ => {
            let hint = Some("one action a step; give the next its own [[step]]".into());
            checker.report(
                spanned.span(),
                path.to_owned(),
                "a step gives at most one of command, fail and clear",
                hint,
            );
            None
        }
    }
}

fn checked_command(
    checker: &mut Checker<'_>,
    command: &Spanned<Command>,
    path: &str,
    info: &RigInfo,
) -> Option<Command> {
    let key = format!("{path}.command");
    let value = *command.get_ref();
    let refusal = if value.is_internal() {
        Some("not an instructor's command (the exercise's contacts come from the DIS gateway)".to_owned())
    } else if value == Command::Arm {
        Some("a lesson plan never arms: the instructor arms the rig".to_owned())
    } else {
        value.check(info.failures).err().map(|e| e.to_string())
    };
    match refusal {
        Some(why) => {
            checker.report(command.span(), key, why, None);
            None
        }
        None => Some(value),
    }
}

/// A command in the instructor's words (a failure by its name in `failures`).
pub fn describe(command: &Command, failures: &[&str]) -> String {
    let failure =
        |index: u8| failures.get(usize::from(index)).map_or(index.to_string(), |f| f.replace('_', " "));
    match *command {
        Command::SetCurrent { speed_m_s, towards_deg } => {
            format!("current {speed_m_s} m/s towards {towards_deg}°")
        }
        Command::SetTurbulence { intensity_m_s, time_scale_s, .. } => {
            format!("turbulence σ {intensity_m_s} m/s over {time_scale_s} s")
        }
        Command::SetFailure { index } => format!("fail {}", failure(index)),
        Command::ClearFailure { index } => format!("clear {}", failure(index)),
        other => serde_json::to_value(other)
            .ok()
            .and_then(|v| v["command"].as_str().map(|c| c.replace('_', " ")))
            .unwrap_or_default(),
    }
}

/// A plan being run.
#[derive(Clone, Debug, PartialEq)]
pub struct LessonRun {
    plan: LessonPlan,
    file: String,
    started_tick: u64,
    started_s: f64,
    came_s: Vec<Option<f64>>,
}

/// A running plan as the station shows it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LessonView {
    /// The plan's file.
    pub file: String,
    /// Its name.
    pub name: String,
    /// The cycle it started at.
    pub started_tick: u64,
    /// Seconds since it started.
    pub elapsed_s: f64,
    /// Its steps.
    pub steps: Vec<StepView>,
    /// The step whose turn comes next (`None`: every one has come).
    pub next: Option<usize>,
}

/// One step as the station shows it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepView {
    /// The step in words.
    pub text: String,
    /// Its message.
    pub message: Option<String>,
    /// When it came, s after the plan started.
    pub came_s: Option<f64>,
}

impl LessonRun {
    /// `plan` (from `file`) started at cycle `tick`, simulated time `time_s`.
    pub fn start(plan: LessonPlan, file: String, tick: u64, time_s: f64) -> LessonRun {
        let came_s = vec![None; plan.steps.len()];
        LessonRun { plan, file, started_tick: tick, started_s: time_s, came_s }
    }

    /// The next step, if its turn has come at `time_s` with `readings`.
    pub fn due(&self, time_s: f64, readings: &[f64]) -> Option<(usize, &Step)> {
        let next = self.came_s.iter().position(Option::is_none)?;
        let step = &self.plan.steps[next];
        step.when.holds(time_s - self.started_s, readings).then_some((next, step))
    }

    /// Step `index` has come at `time_s`.
    pub fn came(&mut self, index: usize, time_s: f64) {
        if let Some(slot) = self.came_s.get_mut(index) {
            *slot = Some(time_s - self.started_s);
        }
    }

    /// Every step has come.
    pub fn finished(&self) -> bool {
        self.came_s.iter().all(Option::is_some)
    }

    /// The plan as the station shows it at `time_s`.
    pub fn view(&self, time_s: f64) -> LessonView {
        let steps = (self.plan.steps.iter().zip(&self.came_s))
            .map(|(s, came_s)| StepView { text: s.text.clone(), message: s.message.clone(), came_s: *came_s })
            .collect();
        LessonView {
            file: self.file.clone(),
            name: self.plan.name.clone(),
            started_tick: self.started_tick,
            elapsed_s: time_s - self.started_s,
            steps,
            next: self.came_s.iter().position(Option::is_none),
        }
    }
}

#[cfg(test)]
mod tests;
