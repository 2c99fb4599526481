//! `hilbridge calibrate PROFILE --bus NAME=TRANSPORT... [ROLE...]`: each input of the profile
//! calibrated on the live rig, step by step with the operator, then written into the profile in
//! place (shown as a diff first, the old file kept beside it).
//!
//! The steps and their verdicts are [`hilbridge::commission::calibration`]'s; this side reads the
//! buses, times the captures, talks to the operator ([`super::operator`]) and writes the file.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use serde_json::json;

use hilbridge::commission::calibration::{
    self, AnalogCalibration, AnalogResult, AnalogStep, AnalogTarget, Change, DiscreteResult, DiscreteTarget,
    End, Noise, Watched,
};
use hilbridge::commission::edit::{self, Edit};
use hilbridge::commission::stats::Stats;
use hilbridge::profile::{Channel, ChannelMap};

use super::operator::{Answer, Operator};
use super::rig_buses::RigBuses;

/// Options of `hilbridge calibrate`.
#[derive(Debug, clap::Args)]
pub(super) struct CalibrateOptions {
    /// The channel map to calibrate (a file: it is written in place unless -o is given).
    #[arg(value_parser = super::run::CHANNEL_MAPS)]
    profile: PathBuf,
    /// The transport of a logical bus, NAME=TRANSPORT (the buses the inputs are on).
    #[arg(long = "bus", required = true)]
    buses: Vec<String>,
    /// The input roles to calibrate (default: every [[analog]] then every [[discrete]] role).
    roles: Vec<String>,
    /// Marked engineering values of a control to capture for a table, ROLE=V,V,... (repeatable):
    /// `--points helm.rudder=-45,45`.
    #[arg(long = "points", value_name = "ROLE=V,V,...")]
    points: Vec<String>,
    /// How long each held position is captured and averaged, s.
    #[arg(long, default_value_t = 0.5, value_parser = super::seconds)]
    capture_s: f64,
    /// How long every signal's noise is measured with hands off, s.
    #[arg(long, default_value_t = 1.0, value_parser = super::seconds)]
    quiet_s: f64,
    /// A script drives the session: one JSON event per line on stdout, answers (next, skip,
    /// quit, yes, no) one per line on stdin.
    #[arg(long)]
    json: bool,
    /// Write the calibrated profile without asking (the diff is still shown).
    #[arg(long)]
    write: bool,
    /// Write the calibrated profile here instead of in place.
    #[arg(short = 'o', long = "output")]
    output: Option<PathBuf>,
    /// Replace the -o file if it exists.
    #[arg(long)]
    force: bool,
}

/// How often the live line is redrawn and the buses read while the operator is waited for.
const POLL: Duration = Duration::from_millis(2);
const REDRAW: Duration = Duration::from_millis(100);
/// How long a message may be silent during a step when it has no `timeout_ms`.
const DEFAULT_SILENCE: Duration = Duration::from_millis(500);

pub(super) fn run(options: CalibrateOptions) -> Result<ExitCode> {
    let map = super::map::load(&options.profile)?;
    let text = hilbridge::profile::read_config(&options.profile)?;
    let target = write_target(&options)?;
    let items = items(&map, &options)?;
    let buses = RigBuses::open(&map, &options.buses)?;
    for item in &items {
        buses.require(&map, item.message(&map), item.role())?;
    }
    let operator = Operator::start(options.json)?;
    let capture = Duration::from_secs_f64(options.capture_s);
    let mut session = Session { map: &map, buses, operator, capture };
    let Some(noise) = session.quiet(&items, Duration::from_secs_f64(options.quiet_s))? else {
        return stopped(&mut session.operator);
    };
    let mut edits = Vec::new();
    for item in &items {
        match session.calibrate(item, &noise)? {
            Outcome::Done(edit) => edits.push(edit),
            Outcome::Skipped => {}
            Outcome::Quit => return stopped(&mut session.operator),
        }
    }
    write(&mut session.operator, &options, &target, &text, &edits)
}

fn stopped(operator: &mut Operator) -> Result<ExitCode> {
    operator.say("stopped", json!({}), "calibration stopped: nothing was written")?;
    Ok(ExitCode::from(1))
}

/// Where the calibrated profile goes: in place (a file on disk), or `-o`.
fn write_target(options: &CalibrateOptions) -> Result<PathBuf> {
    if let Some(output) = &options.output {
        super::output::check(&[&options.profile], &[output], options.force)?;
        return Ok(output.clone());
    }
    if !options.profile.is_file() {
        bail!(
            "{} is a shipped profile built into the binary, not a file to write (hint: -o my-rig.toml writes the calibrated copy)",
            options.profile.display()
        );
    }
    Ok(options.profile.clone())
}

/// One input to calibrate: an analog control or a button.
enum Item {
    Analog(AnalogTarget),
    Discrete(DiscreteTarget),
}

impl Item {
    fn signal(&self) -> usize {
        match self {
            Item::Analog(t) => t.signal,
            Item::Discrete(t) => t.signal,
        }
    }

    fn message(&self, map: &ChannelMap) -> usize {
        map.signals[self.signal()].message
    }

    fn role(&self) -> &str {
        match self {
            Item::Analog(t) => &t.role,
            Item::Discrete(t) => &t.role,
        }
    }
}

/// The inputs to calibrate, in the order given (default: every analog, then every discrete).
fn items(map: &ChannelMap, options: &CalibrateOptions) -> Result<Vec<Item>> {
    let points = points(map, &options.points)?;
    let channels: Vec<Channel> = if options.roles.is_empty() {
        (0..map.analogs.len())
            .map(Channel::Analog)
            .chain((0..map.discretes.len()).map(Channel::Discrete))
            .collect()
    } else {
        options.roles.iter().map(|role| input(map, role)).collect::<Result<_>>()?
    };
    if let Some((role, _)) = points.iter().find(|(role, _)| {
        !channels.iter().any(|c| matches!(c, Channel::Analog(i) if map.analogs[*i].role.spec().name == role))
    }) {
        bail!(
            "--points {role}: {role} is not an analog role being calibrated (hint: name it among the roles, or leave the roles out)"
        );
    }
    channels
        .into_iter()
        .map(|channel| match channel {
            Channel::Analog(i) => {
                let name = map.analogs[i].role.spec().name;
                let marks = points.iter().find(|(r, _)| r == name).map_or(&[][..], |(_, p)| p);
                Ok(Item::Analog(AnalogTarget::from_map(map, i, marks)?))
            }
            Channel::Discrete(i) => Ok(Item::Discrete(DiscreteTarget::from_map(map, i))),
            _ => unreachable!("inputs are analog or discrete"),
        })
        .collect()
}

/// An input role of the map, or an error naming the mapped ones.
fn input(map: &ChannelMap, role: &str) -> Result<Channel> {
    calibration::input_of(map, role).with_context(|| {
        let mapped: Vec<&str> = (map.analogs.iter().map(|a| a.role.spec().name))
            .chain(map.discretes.iter().map(|d| d.role.spec().name))
            .collect();
        let near = hilbridge::roles::closest_names(role, mapped.iter().copied());
        format!(
            "{role} is not an input {} maps (hint: did you mean {}? the mapped inputs are {})",
            map.source,
            near.first().unwrap_or(&"?"),
            mapped.join(", ")
        )
    })
}

/// `--points ROLE=V,V,...` read into each role's marked values.
fn points(map: &ChannelMap, given: &[String]) -> Result<Vec<(String, Vec<f64>)>> {
    given
        .iter()
        .map(|pair| {
            let (role, values) = pair.split_once('=').with_context(|| {
                format!("--points '{pair}' is not ROLE=V,V,... (hint: helm.rudder=-45,45)")
            })?;
            match input(map, role)? {
                Channel::Analog(_) => {}
                _ => bail!("--points {role}: {role} is a button; only analog controls have marked values"),
            }
            let values = values
                .split(',')
                .map(|v| {
                    v.trim().parse::<f64>().with_context(|| format!("--points {role}: '{v}' is not a number"))
                })
                .collect::<Result<Vec<f64>>>()?;
            Ok((role.to_owned(), values))
        })
        .collect()
}

/// What became of one input.
enum Outcome {
    Done(Edit),
    Skipped,
    Quit,
}

/// The operator's answer to a step, or the bus going silent under it.
enum Heard {
    Answer(Answer),
    Silent { message: usize, for_ms: u128 },
}

/// Every signal's samples over one step, and the changes of each button signal.
struct StepSamples {
    started: Instant,
    during: Vec<Stats>,
    held: Stats,
    holding: Option<usize>,
    levels: Vec<Option<bool>>,
    changes: Vec<Vec<Change>>,
}

impl StepSamples {
    fn new(map: &ChannelMap, buses: &RigBuses) -> StepSamples {
        let levels = (0..map.signals.len()).map(|s| buses.latest(s).map(|v| v != 0.0)).collect();
        StepSamples {
            started: Instant::now(),
            during: vec![Stats::default(); map.signals.len()],
            held: Stats::default(),
            holding: None,
            levels,
            changes: vec![Vec::new(); map.signals.len()],
        }
    }

    fn take(&mut self, watched: &[Watched], signal: usize, value: f64, at: Instant) {
        self.during[signal].push(value);
        if self.holding == Some(signal) {
            self.held.push(value);
        }
        if watched[signal] == Watched::Button {
            let level = value != 0.0;
            if self.levels[signal].is_some_and(|l| l != level) {
                let at_s = at.duration_since(self.started).as_secs_f64();
                self.changes[signal].push(Change { at_s, level });
            }
            self.levels[signal] = Some(level);
        }
    }
}

struct Session<'a> {
    map: &'a ChannelMap,
    buses: RigBuses,
    operator: Operator,
    capture: Duration,
}

impl Session<'_> {
    /// Reads the buses into `samples` until the operator answers, drawing `live` now and then;
    /// a watched message silent longer than its timeout ends the wait.
    fn until_answer(
        &mut self,
        samples: &mut StepSamples,
        watch: Option<usize>,
        live: &dyn Fn(&StepSamples, &RigBuses) -> String,
    ) -> Heard {
        let watched = calibration::watched(self.map);
        let mut drawn = Instant::now() - REDRAW;
        loop {
            self.buses.pump(self.map, |s, v, at| samples.take(&watched, s, v, at));
            if let Some(silent) = watch.and_then(|m| self.silent(m)) {
                return silent;
            }
            if let Some(answer) = self.operator.poll() {
                self.buses.pump(self.map, |s, v, at| samples.take(&watched, s, v, at));
                return Heard::Answer(answer);
            }
            if drawn.elapsed() >= REDRAW {
                self.operator.live(&live(samples, &self.buses));
                drawn = Instant::now();
            }
            std::thread::sleep(POLL);
        }
    }

    /// A message silent longer than its `timeout_ms` (500 ms without one).
    fn silent(&self, message: usize) -> Option<Heard> {
        let limit = self.map.messages[message]
            .timeout_ms
            .map_or(DEFAULT_SILENCE, |ms| Duration::from_millis(u64::from(ms)));
        let age = self.buses.age(message).unwrap_or(Duration::MAX);
        (age > limit)
            .then(|| Heard::Silent { message, for_ms: age.min(Duration::from_secs(3600)).as_millis() })
    }

    /// Reads the buses into `samples` for `duration`, the held signal's samples apart.
    fn hold(&mut self, samples: &mut StepSamples, signal: usize, duration: Duration) -> Option<Heard> {
        let watched = calibration::watched(self.map);
        samples.holding = Some(signal);
        let until = Instant::now() + duration;
        while Instant::now() < until {
            self.buses.pump(self.map, |s, v, at| samples.take(&watched, s, v, at));
            if let Some(silent) = self.silent(self.map.signals[signal].message) {
                return Some(silent);
            }
            std::thread::sleep(POLL);
        }
        None
    }

    /// Says the bus went silent under a step, waits until the message arrives again (or the
    /// operator quits: false), and says so.
    fn say_silent(&mut self, role: &str, message: usize, for_ms: u128) -> Result<bool> {
        let spec = &self.map.messages[message];
        let bus = self.map.buses[spec.bus].name.clone();
        let text = format!(
            "bus {bus} went silent: no {} ({:#05X}) for {for_ms} ms; the step stopped until it is back (hint: check the DAQ and the cable)",
            spec.name,
            spec.id.raw()
        );
        let fields = json!({ "role": role, "bus": bus, "message": spec.name });
        self.operator.say("silent", fields.clone(), &text)?;
        if !self.await_message(message) {
            return Ok(false);
        }
        let text = format!("bus {bus} is back: the step starts again");
        self.operator.say("resumed", fields, &text)?;
        Ok(true)
    }

    /// Reads the buses until `message` arrives fresh (true), or the operator quits (false).
    fn await_message(&mut self, message: usize) -> bool {
        loop {
            self.buses.pump(self.map, |_, _, _| {});
            if self.silent(message).is_none() {
                return true;
            }
            if self.operator.wait(POLL) == Some(Answer::Quit) {
                return false;
            }
        }
    }

    /// Every signal's noise with hands off; `None` when the operator quit.
    fn quiet(&mut self, items: &[Item], duration: Duration) -> Result<Option<Noise>> {
        let text = format!(
            "hands off every control: press Enter to measure each signal's noise for {:.1} s",
            duration.as_secs_f64()
        );
        loop {
            self.operator.say("prompt", json!({ "step": "quiet" }), &text)?;
            let mut samples = StepSamples::new(self.map, &self.buses);
            match self.until_answer(&mut samples, None, &|_, _| "waiting for Enter".to_owned()) {
                Heard::Answer(Answer::Quit) => return Ok(None),
                Heard::Answer(_) => {}
                Heard::Silent { .. } => continue,
            }
            self.operator.say(
                "capturing",
                json!({ "step": "quiet", "seconds": duration.as_secs_f64() }),
                "measuring",
            )?;
            let mut samples = StepSamples::new(self.map, &self.buses);
            let watched = calibration::watched(self.map);
            let until = Instant::now() + duration;
            while Instant::now() < until {
                self.buses.pump(self.map, |s, v, at| samples.take(&watched, s, v, at));
                std::thread::sleep(POLL);
            }
            let missing: Vec<&str> = items
                .iter()
                .map(|item| item.message(self.map))
                .filter(|&m| samples.during[self.map.messages[m].signals.start].count() == 0)
                .map(|m| self.map.messages[m].name.as_str())
                .collect();
            if missing.is_empty() {
                let noise = Noise::from_quiet(self.map, &samples.during);
                self.report_noise(items, &noise)?;
                return Ok(Some(noise));
            }
            let text = format!(
                "no frame of {} arrived in {:.1} s (hint: is the DAQ on, and is --bus the right interface? press Enter to try again)",
                missing.join(", "),
                duration.as_secs_f64()
            );
            self.operator.say("silent", json!({ "step": "quiet", "messages": missing }), &text)?;
        }
    }

    fn report_noise(&mut self, items: &[Item], noise: &Noise) -> Result<()> {
        for item in items {
            let Item::Analog(target) = item else { continue };
            let (std_dev, peak_to_peak) = noise.of(target.signal);
            let text = format!(
                "{}: noise {} peak to peak (σ {:.2}) on {}",
                target.role,
                super::number(peak_to_peak),
                std_dev,
                target.signal_name
            );
            let fields = json!({ "role": target.role, "std_dev": std_dev, "peak_to_peak": peak_to_peak });
            self.operator.say("noise", fields, &text)?;
        }
        Ok(())
    }

    fn calibrate(&mut self, item: &Item, noise: &Noise) -> Result<Outcome> {
        match item {
            Item::Analog(target) => self.calibrate_analog(target, noise),
            Item::Discrete(target) => self.calibrate_discrete(target),
        }
    }

    fn calibrate_analog(&mut self, target: &AnalogTarget, noise: &Noise) -> Result<Outcome> {
        let description = hilbridge::roles::find(&target.role).map_or("", |r| r.spec().description);
        let text = format!("calibrating {} ({description}) on {}", target.role, target.signal_name);
        self.operator.say("role", json!({ "role": target.role, "signal": target.signal_name }), &text)?;
        loop {
            let mut calibration = AnalogCalibration::new(target.clone());
            for step in target.steps() {
                match self.analog_step(&mut calibration, step, noise)? {
                    Some(Answer::Skip) => return self.skipped(&target.role),
                    Some(Answer::Quit) => return Ok(Outcome::Quit),
                    _ => {}
                }
            }
            match calibration.finish(noise) {
                Ok(result) => return self.analog_result(result),
                Err(error) => {
                    let text = format!("{}: {error}; the role starts again", target.role);
                    self.operator.say("problem", json!({ "role": target.role }), &text)?;
                }
            }
        }
    }

    fn skipped(&mut self, role: &str) -> Result<Outcome> {
        self.operator.say("skipped", json!({ "role": role }), &format!("{role} skipped: left as it is"))?;
        Ok(Outcome::Skipped)
    }

    /// One step until it is taken (`None`), skipped or quit.
    fn analog_step(
        &mut self,
        calibration: &mut AnalogCalibration,
        step: AnalogStep,
        noise: &Noise,
    ) -> Result<Option<Answer>> {
        let target = calibration.target().clone();
        let message = self.map.signals[target.signal].message;
        loop {
            self.operator.say("prompt", step_fields(&target, step), &prompt(&target, step))?;
            let mut samples = StepSamples::new(self.map, &self.buses);
            let signal = target.signal;
            let live = |s: &StepSamples, b: &RigBuses| live_analog(&target, s, b);
            match self.until_answer(&mut samples, Some(message), &live) {
                Heard::Answer(answer @ (Answer::Skip | Answer::Quit)) => return Ok(Some(answer)),
                Heard::Answer(_) => {}
                Heard::Silent { message, for_ms } => {
                    if !self.say_silent(&target.role, message, for_ms)? {
                        return Ok(Some(Answer::Quit));
                    }
                    continue;
                }
            }
            let fields = json!({ "role": target.role, "seconds": self.capture.as_secs_f64() });
            self.operator.say("capturing", fields, "hold it there")?;
            if let Some(Heard::Silent { message, for_ms }) = self.hold(&mut samples, signal, self.capture) {
                if !self.say_silent(&target.role, message, for_ms)? {
                    return Ok(Some(Answer::Quit));
                }
                continue;
            }
            match calibration.take(step, &samples.held, &samples.during, noise) {
                Ok(reading) => {
                    let text = format!(
                        "{}: {} reads {} (σ {:.2}, {} samples)",
                        target.role,
                        step_name(&target, step),
                        super::number(reading.value),
                        reading.std_dev,
                        reading.samples
                    );
                    let mut fields = step_fields(&target, step);
                    fields["reading"] = serde_json::to_value(reading)?;
                    self.operator.say("captured", fields, &text)?;
                    return Ok(None);
                }
                Err(problem) => {
                    let mut fields = step_fields(&target, step);
                    if let calibration::StepProblem::TooLittle { instead: Some(moved), .. } = problem {
                        fields["instead"] = calibration::signal_name(self.map, moved.signal).into();
                    }
                    let text = format!("{}; the step is repeated", problem.describe(self.map, &target.role));
                    self.operator.say("problem", fields, &text)?;
                }
            }
        }
    }

    fn analog_result(&mut self, result: AnalogResult) -> Result<Outcome> {
        let pair = |[a, b]: [f64; 2]| format!("[{}, {}]", super::number(a), super::number(b));
        let shape = match &result.calibration {
            calibration::Calibration::Linear { raw, eng } => {
                format!("raw = {}, eng = {}", pair(*raw), pair(*eng))
            }
            calibration::Calibration::Table(points) => {
                format!("table = [{}]", points.iter().map(|p| pair(*p)).collect::<Vec<_>>().join(", "))
            }
        };
        let mut text = format!(
            "{}: {shape}{}; noise {} {} peak to peak",
            result.role,
            if result.invert { ", invert = true (wired in reverse)" } else { "" },
            super::number(result.noise_eng),
            hilbridge::roles::find(&result.role).map_or("", |r| r.spec().unit)
        );
        for note in &result.notes {
            text.push_str(&format!("\n  note: {note}"));
        }
        self.operator.say("result", json!({ "role": result.role, "result": result }), &text)?;
        Ok(Outcome::Done(Edit::Analog {
            role: result.role.clone(),
            calibration: result.calibration,
            invert: result.invert,
        }))
    }

    fn calibrate_discrete(&mut self, target: &DiscreteTarget) -> Result<Outcome> {
        let description = hilbridge::roles::find(&target.role).map_or("", |r| r.spec().description);
        loop {
            let text = format!(
                "press {} ({description}) once and release it (a switch: on, then off), then press Enter",
                target.role
            );
            self.operator.say("prompt", json!({ "role": target.role, "step": "press" }), &text)?;
            let message = self.map.signals[target.signal].message;
            let mut samples = StepSamples::new(self.map, &self.buses);
            let Some(rest) = samples.levels[target.signal] else {
                if !self.say_silent(&target.role, message, 0)? {
                    return Ok(Outcome::Quit);
                }
                continue;
            };
            let live = |s: &StepSamples, b: &RigBuses| {
                let now = b.latest(target.signal).map_or("-".into(), super::number);
                format!("  {} = {now}  changes {}", target.signal_name, s.changes[target.signal].len())
            };
            match self.until_answer(&mut samples, Some(message), &live) {
                Heard::Answer(Answer::Skip) => return self.skipped(&target.role),
                Heard::Answer(Answer::Quit) => return Ok(Outcome::Quit),
                Heard::Answer(_) => {}
                Heard::Silent { message, for_ms } => {
                    if !self.say_silent(&target.role, message, for_ms)? {
                        return Ok(Outcome::Quit);
                    }
                    continue;
                }
            }
            let watched = calibration::watched(self.map);
            let others: Vec<(usize, u32)> = (0..self.map.signals.len())
                .filter(|&s| watched[s] == Watched::Button)
                .map(|s| (s, samples.changes[s].len() as u32))
                .collect();
            match calibration::evaluate_press(target, rest, &samples.changes[target.signal], &others) {
                Ok(result) => return self.discrete_result(target, result),
                Err(problem) => {
                    let mut fields = json!({ "role": target.role, "step": "press" });
                    if let calibration::StepProblem::NoChange { instead: Some((signal, _)) } = problem {
                        fields["instead"] = calibration::signal_name(self.map, signal).into();
                    }
                    let text = format!("{}; the step is repeated", problem.describe(self.map, &target.role));
                    self.operator.say("problem", fields, &text)?;
                }
            }
        }
    }

    fn discrete_result(&mut self, target: &DiscreteTarget, result: DiscreteResult) -> Result<Outcome> {
        let mut text = format!(
            "{}: {} at rest, so active_low = {}; {} bounce{} (longest {} ms)",
            result.role,
            u8::from(result.active_low),
            result.active_low,
            result.bounces,
            if result.bounces == 1 { "" } else { "s" },
            super::number(result.longest_bounce_ms)
        );
        if let Some(ms) = result.debounce_ms {
            text.push_str(&format!("; debounce_ms {} → {ms}", target.debounce_ms));
        }
        self.operator.say("result", json!({ "role": result.role, "result": result }), &text)?;
        Ok(Outcome::Done(Edit::Discrete {
            role: result.role.clone(),
            active_low: result.active_low,
            debounce_ms: result.debounce_ms,
        }))
    }
}

fn step_name(target: &AnalogTarget, step: AnalogStep) -> String {
    match step {
        AnalogStep::Rest => "rest".into(),
        AnalogStep::End(End::Low) => format!("low end ({} {})", super::number(target.low), target.unit),
        AnalogStep::End(End::High) => format!("high end ({} {})", super::number(target.high), target.unit),
        AnalogStep::Point(v) => format!("mark {} {}", super::number(v), target.unit),
    }
}

fn step_fields(target: &AnalogTarget, step: AnalogStep) -> serde_json::Value {
    let (name, value) = match step {
        AnalogStep::Rest => ("rest", 0.0),
        AnalogStep::End(End::Low) => ("low", target.low),
        AnalogStep::End(End::High) => ("high", target.high),
        AnalogStep::Point(v) => ("point", v),
    };
    json!({ "role": target.role, "step": name, "value": value })
}

fn prompt(target: &AnalogTarget, step: AnalogStep) -> String {
    let (role, unit) = (&target.role, target.unit);
    match step {
        AnalogStep::Rest => format!("leave {role} at rest (its centre), then press Enter"),
        AnalogStep::End(end) => {
            let (which, value) = match end {
                End::Low => ("low", target.low),
                End::High => ("high", target.high),
            };
            format!(
                "move {role} all the way to its {which} end ({} {unit}) and hold it there, then press Enter",
                super::number(value)
            )
        }
        AnalogStep::Point(value) => format!(
            "set {role} to {} {unit} on its markings and hold it there, then press Enter",
            super::number(value)
        ),
    }
}

fn live_analog(target: &AnalogTarget, samples: &StepSamples, buses: &RigBuses) -> String {
    let now = buses.latest(target.signal).map_or("-".into(), super::number);
    let during = &samples.during[target.signal];
    let range = if during.count() > 0 {
        format!("  (this step {} .. {})", super::number(during.min()), super::number(during.max()))
    } else {
        String::new()
    };
    format!("  {} = {now}{range}", target.signal_name)
}

/// Applies the edits, checks the result as `map check` would, shows the diff and writes it
/// (after the operator's yes, or with `--write`), keeping the old file beside it.
fn write(
    operator: &mut Operator,
    options: &CalibrateOptions,
    target: &Path,
    text: &str,
    edits: &[Edit],
) -> Result<ExitCode> {
    let new = edit::apply(text, edits).with_context(|| format!("editing {}", options.profile.display()))?;
    let name = target.display().to_string();
    if let Err(errors) = hilbridge::profile::parse(&name, &new) {
        operator.show("refused", &format!("{errors}\n"))?;
        bail!(
            "the calibrated profile would fail map check ({} error(s) above): nothing was written",
            errors.0.len()
        );
    }
    let diff =
        edit::diff(text, &new, &options.profile.display().to_string(), &format!("{name} (calibrated)"));
    if diff.is_empty() && options.output.is_none() {
        operator.say(
            "unchanged",
            json!({ "path": name }),
            &format!("{name} already holds this calibration: nothing to write"),
        )?;
        return Ok(ExitCode::SUCCESS);
    }
    operator.show("diff", &diff)?;
    let question = format!("write the calibration to {name}?");
    if !options.write && !operator.confirm(json!({ "path": name }), &question)? {
        operator.say("not_written", json!({ "path": name }), "nothing was written")?;
        return Ok(ExitCode::from(1));
    }
    let backup = if options.output.is_some() { None } else { Some(keep_old(target)?) };
    super::output::write_file(target, new.as_bytes())?;
    let kept = backup.as_ref().map(|b| format!(" (the old file is {})", b.display())).unwrap_or_default();
    let fields = json!({ "path": name, "backup": backup.as_ref().map(|b| b.display().to_string()) });
    operator.say("written", fields, &format!("wrote {name}{kept}"))?;
    Ok(ExitCode::SUCCESS)
}

/// Copies `path` to the first of `path.bak`, `path.bak.1`, ... that does not exist (never over an
/// earlier backup).
fn keep_old(path: &Path) -> Result<PathBuf> {
    use std::io::Write as _;
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    for n in 0..1000 {
        let suffix = if n == 0 { ".bak".to_owned() } else { format!(".bak.{n}") };
        let mut name = path.as_os_str().to_owned();
        name.push(&suffix);
        let backup = PathBuf::from(name);
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&backup) {
            Ok(mut file) => {
                file.write_all(&bytes)
                    .and_then(|()| file.sync_all())
                    .with_context(|| format!("writing {}", backup.display()))?;
                return Ok(backup);
            }
            Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(error) => return Err(error).with_context(|| format!("creating {}", backup.display())),
        }
    }
    bail!("{}.bak through .bak.999 all exist (hint: clear out old backups)", path.display())
}
