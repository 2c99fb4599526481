//! The calibration of a rig's inputs from what they read (pure: samples in, a calibration out).
//!
//! An analog control is calibrated as EdgeTX and TauLabs calibrate a stick: every signal's noise
//! is measured with hands off ([`Noise`]); a centred control's centre is captured at rest and
//! averaged (the measured centre, never the mean of the ends); then each end of its travel is
//! reached and held, and optionally each marked engineering value in turn (a rudder at −45 on its
//! scale). A control must travel [`MIN_TRAVEL_PER_NOISE`] times its noise each way or the step is
//! refused, and when it did not move but another signal did, that signal is named. The two sides
//! may span differently (the result is a table through the centre); a control wired in reverse is
//! found from which way its positive end reads and written as `invert`, a separate flag.
//!
//! A button or switch is pressed and released: its rest level gives its polarity, every change is
//! counted, and a bounce longer than its debounce raises it.
//!
//! Readings are rounded to their signal's resolution, so two runs on the same hardware give the
//! same profile.

use std::fmt;

use super::stats::Stats;
use crate::profile::{Channel, ChannelMap, Direction};

/// A control must travel this many times its rest noise (peak to peak) from its reference, each way.
pub const MIN_TRAVEL_PER_NOISE: f64 = 10.0;
/// ... and at least this many steps of its signal's resolution.
pub const MIN_TRAVEL_STEPS: f64 = 8.0;
/// A held control may spread this many times its rest noise (plus two steps) during the hold.
pub const HOLD_SPREAD_PER_NOISE: f64 = 4.0;
/// Changes of a button closer together than this are one press or release with its bounce, s.
pub const BOUNCE_GAP_S: f64 = 0.05;

/// What a control's signal can resolve: its scaling's factor and offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resolution {
    /// One step of the signal's raw number, in signal units (its factor, positive).
    pub step: f64,
    /// The signal's offset: values sit on `offset + k × step`.
    pub offset: f64,
}

impl Resolution {
    /// A signal's resolution from the map.
    pub fn of(map: &ChannelMap, signal: usize) -> Resolution {
        let scaling = map.signals[signal].codec.scaling;
        Resolution { step: scaling.factor.abs(), offset: scaling.offset }
    }

    /// `value` on the nearest step, written with no more decimals than it needs.
    pub fn round(&self, value: f64) -> f64 {
        let steps = ((value - self.offset) / self.step).round();
        clean_decimal(steps * self.step + self.offset)
    }
}

/// `value` rounded to nine decimals, so a step of 0.1 writes 0.3 rather than 0.30000000000000004.
fn clean_decimal(value: f64) -> f64 {
    format!("{value:.9}").parse().unwrap_or(value)
}

/// Which end of a control's travel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum End {
    /// The end that reads the low engineering value (full astern, full left).
    Low,
    /// The end that reads the high engineering value.
    High,
}

/// One step of an analog control's calibration, in the order [`AnalogTarget::steps`] gives.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "step", content = "value", rename_all = "snake_case")]
pub enum AnalogStep {
    /// Hands off: the control at rest, its centre captured.
    Rest,
    /// The control held at one end of its travel.
    End(End),
    /// The control set to a marked engineering value and held.
    Point(f64),
}

/// The shape of a control's engineering range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// The range holds zero inside it: the control rests at a centre (a throttle, a rudder).
    Centred,
    /// The range starts at or above zero (a current speed, a heading selector): two ends.
    OneSided,
}

/// An analog role to calibrate, as its profile entry stands.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalogTarget {
    /// The role.
    pub role: String,
    /// The role's engineering unit.
    pub unit: &'static str,
    /// Its signal, an index into the map's signals.
    pub signal: usize,
    /// Its signal as `message.signal`.
    pub signal_name: String,
    /// The engineering value its low end reads.
    pub low: f64,
    /// The engineering value its high end reads.
    pub high: f64,
    /// Its signal's resolution.
    pub resolution: Resolution,
    /// Its deadband, engineering units.
    pub deadband: f64,
    /// Marked engineering values to capture for a table, beyond the centre and the ends.
    pub points: Vec<f64>,
}

/// A marked value a control cannot be calibrated at.
#[derive(Clone, Debug, PartialEq)]
pub struct PointError {
    /// The role.
    pub role: String,
    /// The value asked for.
    pub value: f64,
    /// The role's range.
    pub range: (f64, f64),
}

impl fmt::Display for PointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (low, high) = self.range;
        write!(
            f,
            "{}: the marked value {} is outside its range {low}..{high} or not a number (hint: mark values inside the range, e.g. {},{})",
            self.role,
            self.value,
            low,
            (low + high) / 2.0
        )
    }
}

impl std::error::Error for PointError {}

impl AnalogTarget {
    /// The map's analog input `index`, with `points` to capture (each finite and inside its range).
    pub fn from_map(map: &ChannelMap, index: usize, points: &[f64]) -> Result<AnalogTarget, PointError> {
        let analog = &map.analogs[index];
        let (low, high) = analog.conditioning.curve.y_range();
        let role = analog.role.spec();
        if let Some(&value) = points.iter().find(|p| !(p.is_finite() && (low..=high).contains(*p))) {
            return Err(PointError { role: role.name.to_owned(), value, range: (low, high) });
        }
        Ok(AnalogTarget {
            role: role.name.to_owned(),
            unit: role.unit,
            signal: analog.signal,
            signal_name: signal_name(map, analog.signal),
            low,
            high,
            resolution: Resolution::of(map, analog.signal),
            deadband: analog.conditioning.deadband,
            points: points.to_vec(),
        })
    }

    /// Centred when its range holds zero inside it.
    pub fn shape(&self) -> Shape {
        if self.low < 0.0 && self.high > 0.0 { Shape::Centred } else { Shape::OneSided }
    }

    /// Its steps in order: a centred control rests, then goes to its high and low ends; a
    /// one-sided control goes to its low end (where its noise is measured), then its high end;
    /// then each marked point.
    pub fn steps(&self) -> Vec<AnalogStep> {
        let ends = match self.shape() {
            Shape::Centred => vec![AnalogStep::Rest, AnalogStep::End(End::High), AnalogStep::End(End::Low)],
            Shape::OneSided => vec![AnalogStep::End(End::Low), AnalogStep::End(End::High)],
        };
        ends.into_iter().chain(self.points.iter().map(|&p| AnalogStep::Point(p))).collect()
    }

    /// The engineering value a step's reading stands for (the centre reads zero).
    pub fn value_of(&self, step: AnalogStep) -> f64 {
        match step {
            AnalogStep::Rest => 0.0,
            AnalogStep::End(End::Low) => self.low,
            AnalogStep::End(End::High) => self.high,
            AnalogStep::Point(value) => value,
        }
    }
}

/// `message.signal` of a signal.
pub fn signal_name(map: &ChannelMap, signal: usize) -> String {
    let spec = &map.signals[signal];
    format!("{}.{}", map.messages[spec.message].name, spec.name)
}

/// `message.signal (role)` of a signal, or `message.signal (not mapped)`.
pub fn signal_and_role(map: &ChannelMap, signal: usize) -> String {
    let role = map.signals[signal].channel.map(|c| map.role_of(c).spec().name);
    format!("{} ({})", signal_name(map, signal), role.unwrap_or("not mapped"))
}

/// What a signal is for, as far as telling which control moved goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Watched {
    /// A multi-bit from_rig signal without a value table: an analog reading.
    Analog,
    /// A one-bit from_rig signal: a button or switch.
    Button,
    /// Anything else (to_rig, enumerations, multiplexers): never named.
    Ignored,
}

/// What kind of reading each signal of the map is.
pub fn watched(map: &ChannelMap) -> Vec<Watched> {
    map.signals
        .iter()
        .map(|signal| {
            let from_rig = map.messages[signal.message].direction == Direction::FromRig;
            let length = signal.codec.layout.length();
            match () {
                _ if !from_rig || signal.is_multiplexer || !signal.values.is_empty() => Watched::Ignored,
                _ if length == 1 => Watched::Button,
                _ => Watched::Analog,
            }
        })
        .collect()
}

/// Every signal's noise with hands off the controls, and so how far it must move to count as moved.
#[derive(Clone, Debug, PartialEq)]
pub struct Noise {
    rest: Vec<f64>,
    peak_to_peak: Vec<f64>,
    std_dev: Vec<f64>,
    resolution: Vec<Resolution>,
    watched: Vec<Watched>,
}

impl Noise {
    /// From each signal's samples with hands off (`quiet[signal]`).
    pub fn from_quiet(map: &ChannelMap, quiet: &[Stats]) -> Noise {
        Noise {
            rest: quiet.iter().map(Stats::mean).collect(),
            peak_to_peak: quiet.iter().map(Stats::peak_to_peak).collect(),
            std_dev: quiet.iter().map(Stats::std_dev).collect(),
            resolution: (0..map.signals.len()).map(|s| Resolution::of(map, s)).collect(),
            watched: watched(map),
        }
    }

    /// How far `signal` must move from its reference to count as moved.
    pub fn needed_travel(&self, signal: usize) -> f64 {
        (MIN_TRAVEL_PER_NOISE * self.peak_to_peak[signal])
            .max(MIN_TRAVEL_STEPS * self.resolution[signal].step)
    }

    /// How far `signal` may spread while it is held still.
    pub fn allowed_spread(&self, signal: usize) -> f64 {
        HOLD_SPREAD_PER_NOISE * self.peak_to_peak[signal] + 2.0 * self.resolution[signal].step
    }

    /// `signal`'s noise with hands off: standard deviation and peak to peak, signal units.
    pub fn of(&self, signal: usize) -> (f64, f64) {
        (self.std_dev[signal], self.peak_to_peak[signal])
    }

    /// The analog signal other than `asked` that strayed most from where it rests (its mean
    /// with hands off) over a step (`during[signal]`), relative to what it needs to count as
    /// moved, if any strayed that far. Measured from rest, not over the step alone: a control
    /// moved before the step's first frame still counts.
    pub fn moved_instead(&self, asked: usize, during: &[Stats]) -> Option<Moved> {
        let candidates = during
            .iter()
            .enumerate()
            .filter(|&(s, stats)| s != asked && self.watched[s] == Watched::Analog && stats.count() > 0);
        let strayed = |signal: usize, stats: &Stats| {
            (stats.max() - self.rest[signal]).abs().max((stats.min() - self.rest[signal]).abs())
        };
        candidates
            .map(|(signal, stats)| Moved {
                signal,
                by: strayed(signal, stats),
                needed: self.needed_travel(signal),
            })
            .filter(|m| m.by >= m.needed)
            .max_by(|a, b| (a.by / a.needed).total_cmp(&(b.by / b.needed)))
    }
}

/// A signal that moved when another was asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moved {
    /// The signal, an index into the map's signals.
    pub signal: usize,
    /// How far it moved, signal units.
    pub by: f64,
    /// How far it needed to move to count.
    pub needed: f64,
}

/// One step's reading: the held value on its resolution, and its spread.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Reading {
    /// The mean of the hold, rounded to the signal's resolution.
    pub value: f64,
    /// The hold's standard deviation, signal units.
    pub std_dev: f64,
    /// The hold's peak to peak, signal units.
    pub peak_to_peak: f64,
    /// Samples in the hold.
    pub samples: u64,
}

/// Why a step's capture was not taken; the step is repeated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepProblem {
    /// No sample of the signal arrived during the hold.
    NoSamples,
    /// The control moved less than it must from its reference; maybe another signal moved.
    TooLittle {
        /// How far it moved from its reference, signal units (signed).
        moved: f64,
        /// How far it must move.
        needed: f64,
        /// The signal that moved instead, if one did.
        instead: Option<Moved>,
    },
    /// It was not still during the hold.
    NotStill {
        /// Its spread, signal units.
        spread: f64,
        /// The spread allowed.
        allowed: f64,
    },
    /// Both ends read on the same side of the centre.
    SameSide {
        /// The end just read.
        end: End,
        /// What it read.
        reading: f64,
        /// The centre.
        centre: f64,
    },
    /// A button did not change at all; maybe another did.
    NoChange {
        /// The button signal that changed instead, and how often.
        instead: Option<(usize, u32)>,
    },
    /// A button ended the step pressed (an odd number of changes).
    NotReleased,
    /// A button was pressed more than once (its changes fall into more than two groups).
    SeveralPresses {
        /// The groups of changes seen.
        groups: usize,
    },
}

impl StepProblem {
    /// The problem in words, naming the signals by `message.signal (role)`; `what` is the
    /// control asked for.
    pub fn describe(&self, map: &ChannelMap, what: &str) -> String {
        match *self {
            StepProblem::NoSamples => format!("no frame of {what}'s message arrived during the hold"),
            StepProblem::TooLittle { moved, needed, instead } => {
                let base = format!(
                    "{what} moved {} from its reference, less than the {} it must (10 × its noise)",
                    short(moved.abs()),
                    short(needed)
                );
                match instead {
                    Some(m) => format!(
                        "{base}; you moved {} instead (by {})",
                        signal_and_role(map, m.signal),
                        short(m.by)
                    ),
                    None => format!("{base} (hint: move it all the way to the end and hold it there)"),
                }
            }
            StepProblem::NotStill { spread, allowed } => format!(
                "{what} moved by {} during the hold, more than the {} a still control spreads (hint: hold it still until the capture ends)",
                short(spread),
                short(allowed)
            ),
            StepProblem::SameSide { end, reading, centre } => format!(
                "the {} end of {what} reads {} on the same side of the centre {} as the other end (hint: move it through its centre to the other end)",
                match end {
                    End::Low => "low",
                    End::High => "high",
                },
                short(reading),
                short(centre)
            ),
            StepProblem::NoChange { instead: Some((signal, changes)) } => format!(
                "{what} did not change; you pressed {} instead ({changes} changes)",
                signal_and_role(map, signal)
            ),
            StepProblem::NoChange { instead: None } => {
                format!("{what} did not change (hint: press it firmly and release it)")
            }
            StepProblem::NotReleased => format!("{what} is still pressed (hint: release it, then confirm)"),
            StepProblem::SeveralPresses { groups } => format!(
                "{what} changed in {groups} separate groups: press it once and release it (hint: a switch goes on, then off)"
            ),
        }
    }
}

/// A number for a message: integers plainly, others to four significant places.
fn short(value: f64) -> String {
    if value == value.round() && value.abs() < 1e12 { format!("{value:.0}") } else { format!("{value:.4}") }
}

/// How a profile entry is calibrated.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Calibration {
    /// `raw = [a, b]`, `eng = [c, d]`.
    Linear {
        /// Signal values, increasing.
        raw: [f64; 2],
        /// Engineering values, increasing.
        eng: [f64; 2],
    },
    /// `table = [[signal, eng], ...]`, signal values increasing.
    Table(Vec<[f64; 2]>),
}

/// An analog control's calibration, ready for its profile entry.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AnalogResult {
    /// The role.
    pub role: String,
    /// Its calibration.
    pub calibration: Calibration,
    /// Wired in reverse.
    pub invert: bool,
    /// The captured centre, for a centred control.
    pub centre: Option<f64>,
    /// The signal values of its low and high ends.
    pub ends: [f64; 2],
    /// Its noise at rest: standard deviation and peak to peak, signal units.
    pub noise: [f64; 2],
    /// Its noise at rest, peak to peak, engineering units.
    pub noise_eng: f64,
    /// What deserves a look (noise beyond the deadband).
    pub notes: Vec<String>,
}

/// Why the readings make no calibration.
#[derive(Clone, Debug, PartialEq)]
pub enum CalibrationError {
    /// A step was never captured.
    Missing(AnalogStep),
    /// Two readings are not in the order of their engineering values.
    Unordered {
        /// The first value and what it read.
        first: (f64, f64),
        /// The second value and what it read.
        second: (f64, f64),
    },
}

impl fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CalibrationError::Missing(step) => write!(f, "the step {step:?} was not captured"),
            CalibrationError::Unordered { first, second } => write!(
                f,
                "the marked value {} reads {} but {} reads {}: their order does not follow the markings (hint: check the markings and capture the points again)",
                first.0,
                short(first.1),
                second.0,
                short(second.1)
            ),
        }
    }
}

impl std::error::Error for CalibrationError {}

/// One analog control's calibration in progress: each step's reading as it is taken.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalogCalibration {
    target: AnalogTarget,
    readings: Vec<(AnalogStep, Reading)>,
}

impl AnalogCalibration {
    /// A calibration of `target`, nothing captured yet.
    pub fn new(target: AnalogTarget) -> AnalogCalibration {
        AnalogCalibration { target, readings: Vec::new() }
    }

    /// The control being calibrated.
    pub fn target(&self) -> &AnalogTarget {
        &self.target
    }

    /// The reading of a step already taken.
    pub fn reading(&self, step: AnalogStep) -> Option<Reading> {
        self.readings.iter().rev().find(|(s, _)| *s == step).map(|(_, r)| *r)
    }

    /// Takes a step from the hold's samples of the control (`held`) and every signal's samples
    /// over the whole step (`during`, indexed by signal), against the signals' `noise`.
    pub fn take(
        &mut self,
        step: AnalogStep,
        held: &Stats,
        during: &[Stats],
        noise: &Noise,
    ) -> Result<Reading, StepProblem> {
        let signal = self.target.signal;
        if held.count() == 0 {
            return Err(StepProblem::NoSamples);
        }
        let allowed = noise.allowed_spread(signal);
        if held.peak_to_peak() > allowed {
            return Err(StepProblem::NotStill { spread: held.peak_to_peak(), allowed });
        }
        let reading = Reading {
            value: self.target.resolution.round(held.mean()),
            std_dev: held.std_dev(),
            peak_to_peak: held.peak_to_peak(),
            samples: held.count(),
        };
        if let AnalogStep::End(end) = step {
            self.check_end(end, reading.value, during, noise)?;
        }
        self.readings.retain(|(s, _)| *s != step);
        self.readings.push((step, reading));
        Ok(reading)
    }

    /// An end must be far enough from its reference (the centre, or the low end of a one-sided
    /// control) and, for a centred control, on the other side of the centre from the other end.
    fn check_end(&self, end: End, value: f64, during: &[Stats], noise: &Noise) -> Result<(), StepProblem> {
        let reference = match (self.target.shape(), end) {
            (Shape::Centred, _) => self.reading(AnalogStep::Rest),
            (Shape::OneSided, End::High) => self.reading(AnalogStep::End(End::Low)),
            (Shape::OneSided, End::Low) => None,
        };
        let Some(reference) = reference else { return Ok(()) };
        let moved = value - reference.value;
        let needed = noise.needed_travel(self.target.signal);
        if moved.abs() < needed {
            let instead = noise.moved_instead(self.target.signal, during);
            return Err(StepProblem::TooLittle { moved, needed, instead });
        }
        let other = match end {
            End::Low => End::High,
            End::High => End::Low,
        };
        match self.reading(AnalogStep::End(other)) {
            Some(o)
                if self.target.shape() == Shape::Centred && (o.value > reference.value) == (moved > 0.0) =>
            {
                Err(StepProblem::SameSide { end, reading: value, centre: reference.value })
            }
            _ => Ok(()),
        }
    }

    /// The calibration from every step's reading.
    pub fn finish(&self, noise: &Noise) -> Result<AnalogResult, CalibrationError> {
        let target = &self.target;
        let get = |step| self.reading(step).ok_or(CalibrationError::Missing(step));
        let (low, high) = (get(AnalogStep::End(End::Low))?, get(AnalogStep::End(End::High))?);
        let centre = match target.shape() {
            Shape::Centred => Some(get(AnalogStep::Rest)?),
            Shape::OneSided => None,
        };
        let invert = high.value < low.value;
        let mut marked: Vec<(f64, f64)> =
            self.readings.iter().map(|(s, r)| (target.value_of(*s), r.value)).collect();
        marked.sort_by(|a, b| a.1.total_cmp(&b.1));
        marked.dedup_by(|a, b| a.0 == b.0 && a.1 == b.1);
        check_order(&marked, invert)?;
        let stored = |eng: f64| if invert { clean_decimal(target.low + target.high - eng) } else { eng };
        let calibration = if marked.len() == 2 {
            Calibration::Linear { raw: [marked[0].1, marked[1].1], eng: [target.low, target.high] }
        } else {
            Calibration::Table(marked.iter().map(|&(eng, raw)| [raw, stored(eng)]).collect())
        };
        let rest = centre.unwrap_or(low);
        let (std_dev, peak_to_peak) = noise.of(target.signal);
        let noise_pp = peak_to_peak.max(rest.peak_to_peak);
        let slope = (target.high - target.low) / (high.value - low.value).abs();
        let noise_eng = noise_pp * slope;
        let mut notes = Vec::new();
        if centre.is_some() && noise_eng > target.deadband {
            notes.push(format!(
                "its noise at rest, {} {} peak to peak, is more than its deadband {}: the value will flicker about zero (hint: raise deadband)",
                short(noise_eng),
                target.unit,
                target.deadband
            ));
        }
        Ok(AnalogResult {
            role: target.role.clone(),
            calibration,
            invert,
            centre: centre.map(|c| c.value),
            ends: [low.value, high.value],
            noise: [std_dev.max(rest.std_dev), noise_pp],
            noise_eng,
            notes,
        })
    }
}

/// The readings, sorted by signal value, must run one way in engineering value (up, or down for a
/// control wired in reverse), with no two at one signal value.
fn check_order(marked: &[(f64, f64)], invert: bool) -> Result<(), CalibrationError> {
    for pair in marked.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let rising = if invert { b.0 < a.0 } else { b.0 > a.0 };
        if !rising || a.1 == b.1 {
            return Err(CalibrationError::Unordered { first: a, second: b });
        }
    }
    Ok(())
}

/// A button or switch to calibrate, as its profile entry stands.
#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteTarget {
    /// The role.
    pub role: String,
    /// Its signal, an index into the map's signals.
    pub signal: usize,
    /// Its signal as `message.signal`.
    pub signal_name: String,
    /// The profile's polarity.
    pub active_low: bool,
    /// The profile's debounce, ms.
    pub debounce_ms: u32,
}

impl DiscreteTarget {
    /// The map's discrete input `index`.
    pub fn from_map(map: &ChannelMap, index: usize) -> DiscreteTarget {
        let discrete = &map.discretes[index];
        DiscreteTarget {
            role: discrete.role.spec().name.to_owned(),
            signal: discrete.signal,
            signal_name: signal_name(map, discrete.signal),
            active_low: discrete.active_low,
            debounce_ms: discrete.debounce_ms,
        }
    }
}

/// A change of a button's signal: when, and the level (the signal's bit) it changed to.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Change {
    /// When, s from the step's start.
    pub at_s: f64,
    /// The signal's bit after the change.
    pub level: bool,
}

/// A button's calibration.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DiscreteResult {
    /// The role.
    pub role: String,
    /// Its bit reads 1 at rest, so pressed reads 0.
    pub active_low: bool,
    /// Changes beyond the one press and one release.
    pub bounces: u32,
    /// The longest press or release with its bounce, first change to last, ms (to 0.1 ms).
    pub longest_bounce_ms: f64,
    /// A new debounce when the bounce outlasts the profile's, ms (a multiple of 5).
    pub debounce_ms: Option<u32>,
}

/// A button's press and release from its rest level and its changes over the step; `others`
/// are the other button signals' change counts over the step, to name one pressed instead.
pub fn evaluate_press(
    target: &DiscreteTarget,
    rest_level: bool,
    changes: &[Change],
    others: &[(usize, u32)],
) -> Result<DiscreteResult, StepProblem> {
    if changes.is_empty() {
        let instead = others.iter().filter(|(s, n)| *s != target.signal && *n > 0).max_by_key(|(_, n)| *n);
        return Err(StepProblem::NoChange { instead: instead.copied() });
    }
    if changes.last().is_some_and(|c| c.level != rest_level) {
        return Err(StepProblem::NotReleased);
    }
    let mut groups: Vec<(f64, f64)> = Vec::new();
    for change in changes {
        match groups.last_mut() {
            Some(group) if change.at_s - group.1 < BOUNCE_GAP_S => group.1 = change.at_s,
            _ => groups.push((change.at_s, change.at_s)),
        }
    }
    if groups.len() > 2 {
        return Err(StepProblem::SeveralPresses { groups: groups.len() });
    }
    let longest_ms =
        groups.iter().map(|(first, last)| ((last - first) * 10_000.0).round() / 10.0).fold(0.0, f64::max);
    let debounce_ms = (longest_ms > f64::from(target.debounce_ms)).then(|| {
        let needed = ((longest_ms + 5.0) / 5.0).ceil() as u32 * 5;
        needed.min(1000)
    });
    Ok(DiscreteResult {
        role: target.role.clone(),
        active_low: rest_level,
        bounces: changes.len().saturating_sub(2) as u32,
        longest_bounce_ms: longest_ms,
        debounce_ms,
    })
}

/// The signal of an input role of the map: its analog or discrete index.
pub fn input_of(map: &ChannelMap, role: &str) -> Option<Channel> {
    let analog = map.analogs.iter().position(|a| a.role.spec().name == role).map(Channel::Analog);
    analog.or_else(|| map.discretes.iter().position(|d| d.role.spec().name == role).map(Channel::Discrete))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cab() -> ChannelMap {
        ChannelMap::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("hw-profiles/utnrs-cab.toml"))
            .unwrap()
    }

    /// Samples about `centre` with a deterministic ±`noise` pattern.
    fn held(centre: f64, noise: f64, count: usize) -> Stats {
        let mut stats = Stats::default();
        for i in 0..count {
            stats.push(centre + noise * [0.0, 1.0, -1.0, 0.5, -0.5][i % 5]);
        }
        stats
    }

    /// Every signal quiet with ±1 count of noise, except those given.
    fn quiet(map: &ChannelMap) -> Noise {
        let stats: Vec<Stats> = (0..map.signals.len()).map(|_| held(1000.0, 1.0, 50)).collect();
        Noise::from_quiet(map, &stats)
    }

    fn during(map: &ChannelMap, moving: &[(usize, f64, f64)]) -> Vec<Stats> {
        let mut all: Vec<Stats> = (0..map.signals.len()).map(|_| held(1000.0, 1.0, 50)).collect();
        for &(signal, from, to) in moving {
            let mut stats = Stats::default();
            stats.push(from);
            stats.push(to);
            all[signal] = stats;
        }
        all
    }

    fn rudder(map: &ChannelMap, points: &[f64]) -> AnalogCalibration {
        let index = map.analogs.iter().position(|a| a.role.spec().name == "helm.rudder").unwrap();
        AnalogCalibration::new(AnalogTarget::from_map(map, index, points).unwrap())
    }

    #[test]
    fn a_centred_control_with_uneven_sides_gives_a_table_through_its_measured_centre() {
        let map = cab();
        let noise = quiet(&map);
        let mut rudder = rudder(&map, &[]);
        let signal = rudder.target().signal;
        assert_eq!(
            rudder.target().steps(),
            [AnalogStep::Rest, AnalogStep::End(End::High), AnalogStep::End(End::Low)]
        );
        let none = during(&map, &[]);
        rudder.take(AnalogStep::Rest, &held(2101.2, 1.0, 60), &none, &noise).unwrap();
        let up = during(&map, &[(signal, 2101.0, 3990.0)]);
        rudder.take(AnalogStep::End(End::High), &held(3987.9, 1.0, 30), &up, &noise).unwrap();
        let down = during(&map, &[(signal, 3990.0, 150.0)]);
        rudder.take(AnalogStep::End(End::Low), &held(152.4, 1.0, 30), &down, &noise).unwrap();
        let result = rudder.finish(&noise).unwrap();
        assert_eq!(
            result.calibration,
            Calibration::Table(vec![[152.0, -90.0], [2101.0, 0.0], [3988.0, 90.0]])
        );
        assert!(!result.invert);
        assert_eq!(result.centre, Some(2101.0), "the measured centre, not the ends' mean 2070");
        assert_eq!(result.ends, [152.0, 3988.0]);
        assert!((result.noise_eng - 2.0 * 180.0 / 3836.0).abs() < 1e-12);
        assert!(result.notes.is_empty(), "noise inside the 1° deadband");
    }

    #[test]
    fn a_control_wired_in_reverse_is_inverted_with_its_table_still_rising() {
        let map = cab();
        let noise = quiet(&map);
        let mut rudder = rudder(&map, &[-45.0]);
        let none = during(&map, &[]);
        rudder.take(AnalogStep::Rest, &held(2048.0, 1.0, 60), &none, &noise).unwrap();
        rudder.take(AnalogStep::End(End::High), &held(100.0, 1.0, 30), &none, &noise).unwrap();
        rudder.take(AnalogStep::End(End::Low), &held(4000.0, 1.0, 30), &none, &noise).unwrap();
        rudder.take(AnalogStep::Point(-45.0), &held(3000.0, 1.0, 30), &none, &noise).unwrap();
        let result = rudder.finish(&noise).unwrap();
        assert!(result.invert);
        assert_eq!(
            result.calibration,
            Calibration::Table(vec![[100.0, -90.0], [2048.0, 0.0], [3000.0, 45.0], [4000.0, 90.0]])
        );
        let index = map.analogs.iter().position(|a| a.role.spec().name == "helm.rudder").unwrap();
        let mut conditioning = map.analogs[index].conditioning.clone();
        conditioning.curve = crate::codec::scale::Curve::table(
            vec![(100.0, -90.0), (2048.0, 0.0), (3000.0, 45.0), (4000.0, 90.0)],
            "signal",
            "eng",
        )
        .unwrap();
        conditioning.invert = true;
        conditioning.deadband = 0.0;
        assert_eq!(conditioning.apply(3000.0), -45.0, "the mark reads its own value");
        assert_eq!(conditioning.apply(100.0), 90.0);
    }

    #[test]
    fn a_sweep_under_the_noise_relative_minimum_is_refused_naming_what_moved_instead() {
        let map = cab();
        let noise = quiet(&map);
        let mut rudder = rudder(&map, &[]);
        let stern = map.analogs.iter().find(|a| a.role.spec().name == "helm.stern_angle").unwrap().signal;
        rudder.take(AnalogStep::Rest, &held(2048.0, 1.0, 60), &during(&map, &[]), &noise).unwrap();
        let wrong = during(&map, &[(stern, 2048.0, 4000.0)]);
        let problem =
            rudder.take(AnalogStep::End(End::High), &held(2060.0, 1.0, 30), &wrong, &noise).unwrap_err();
        assert_eq!(
            problem,
            StepProblem::TooLittle {
                moved: 12.0,
                needed: 20.0,
                instead: Some(Moved { signal: stern, by: 3000.0, needed: 20.0 })
            }
        );
        assert_eq!(
            problem.describe(&map, "helm.rudder"),
            "helm.rudder moved 12 from its reference, less than the 20 it must (10 × its noise); you moved daq_analog_b.stern_angle (helm.stern_angle) instead (by 3000)"
        );
        assert_eq!(rudder.reading(AnalogStep::End(End::High)), None, "nothing taken");
    }

    #[test]
    fn a_hold_that_moves_and_ends_on_one_side_are_refused() {
        let map = cab();
        let noise = quiet(&map);
        let mut rudder = rudder(&map, &[]);
        let none = during(&map, &[]);
        let shaky = held(2048.0, 10.0, 30);
        assert_eq!(
            rudder.take(AnalogStep::Rest, &shaky, &none, &noise),
            Err(StepProblem::NotStill { spread: 20.0, allowed: 10.0 })
        );
        assert_eq!(
            rudder.take(AnalogStep::Rest, &Stats::default(), &none, &noise),
            Err(StepProblem::NoSamples)
        );
        rudder.take(AnalogStep::Rest, &held(2048.0, 1.0, 60), &none, &noise).unwrap();
        rudder.take(AnalogStep::End(End::High), &held(4000.0, 1.0, 30), &none, &noise).unwrap();
        assert_eq!(
            rudder.take(AnalogStep::End(End::Low), &held(3000.0, 1.0, 30), &none, &noise),
            Err(StepProblem::SameSide { end: End::Low, reading: 3000.0, centre: 2048.0 })
        );
    }

    #[test]
    fn marks_out_of_order_are_refused_and_a_one_sided_control_is_linear() {
        let map = cab();
        let noise = quiet(&map);
        let mut rudder = rudder(&map, &[-45.0]);
        let none = during(&map, &[]);
        rudder.take(AnalogStep::Rest, &held(2048.0, 1.0, 60), &none, &noise).unwrap();
        rudder.take(AnalogStep::End(End::High), &held(4000.0, 1.0, 30), &none, &noise).unwrap();
        rudder.take(AnalogStep::End(End::Low), &held(100.0, 1.0, 30), &none, &noise).unwrap();
        rudder.take(AnalogStep::Point(-45.0), &held(2500.0, 1.0, 30), &none, &noise).unwrap();
        assert_eq!(
            rudder.finish(&noise),
            Err(CalibrationError::Unordered { first: (0.0, 2048.0), second: (-45.0, 2500.0) })
        );
        let index =
            map.analogs.iter().position(|a| a.role.spec().name == "instructor.current_speed").unwrap();
        let target = AnalogTarget::from_map(&map, index, &[]).unwrap();
        assert_eq!(target.shape(), Shape::OneSided);
        let mut current = AnalogCalibration::new(target);
        current.take(AnalogStep::End(End::Low), &held(40.0, 1.0, 30), &none, &noise).unwrap();
        current.take(AnalogStep::End(End::High), &held(4050.0, 1.0, 30), &none, &noise).unwrap();
        let result = current.finish(&noise).unwrap();
        assert_eq!(result.calibration, Calibration::Linear { raw: [40.0, 4050.0], eng: [0.0, 3.0] });
        assert!(AnalogTarget::from_map(&map, index, &[4.0]).is_err(), "a mark beyond the range");
        assert!(AnalogTarget::from_map(&map, index, &[f64::NAN]).is_err());
    }

    #[test]
    fn a_button_pulled_to_ground_with_a_bouncing_press_raises_its_debounce() {
        let map = cab();
        let index = map.discretes.iter().position(|d| d.role.spec().name == "ballast.main_flood").unwrap();
        let target = DiscreteTarget::from_map(&map, index);
        assert_eq!(target.debounce_ms, 20);
        let at = |at_s, level| Change { at_s, level };
        let bouncy =
            [at(1.0, false), at(1.01, true), at(1.02, false), at(1.03, true), at(1.05, false), at(2.0, true)];
        let result = evaluate_press(&target, true, &bouncy, &[]).unwrap();
        assert!(result.active_low);
        assert_eq!(result.bounces, 4);
        assert!((result.longest_bounce_ms - 50.0).abs() < 1e-9);
        assert_eq!(result.debounce_ms, Some(55));
        let clean = evaluate_press(&target, false, &[at(0.5, true), at(0.9, false)], &[]).unwrap();
        assert_eq!((clean.active_low, clean.bounces, clean.debounce_ms), (false, 0, None));
        let other = map.discretes[index + 1].signal;
        assert_eq!(
            evaluate_press(&target, false, &[], &[(other, 2)]),
            Err(StepProblem::NoChange { instead: Some((other, 2)) })
        );
        assert_eq!(evaluate_press(&target, false, &[at(0.5, true)], &[]), Err(StepProblem::NotReleased));
        let twice = [at(0.5, true), at(0.9, false), at(1.5, true), at(1.9, false)];
        assert_eq!(
            evaluate_press(&target, false, &twice, &[]),
            Err(StepProblem::SeveralPresses { groups: 4 })
        );
    }

    #[test]
    fn readings_round_to_their_signals_resolution() {
        let counts = Resolution { step: 1.0, offset: 0.0 };
        assert_eq!(counts.round(2047.5000001), 2048.0);
        let tenths = Resolution { step: 0.1, offset: -40.0 };
        assert_eq!(tenths.round(2.98), 3.0);
        assert_eq!(tenths.round(0.26).to_string(), "0.3");
    }
}
