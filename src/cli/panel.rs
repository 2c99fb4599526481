//! `hilbridge panel test PROFILE --bus NAME=TRANSPORT... [QUANTITY...]`: every dial, status field
//! and lamp of the panel driven through its test settings in turn ([`hilbridge::commission::panel`])
//! while the operator watches, each judged pass or fail (or all at once after a round robin);
//! with `--motion`, confirmed, the motion base within a reduced envelope at reduced speed. The
//! outputs move through the same output image as `run` (slew, motion limits, the safety
//! envelope, the platform's kinematics); neutral is restored at the end, on Ctrl-C, SIGTERM and
//! SIGHUP (the last frames sent are neutral); a Markdown and a JSON report are written.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant, SystemTime};

use anyhow::{Context, Result, bail};
use serde_json::json;

use hilbridge::commission::panel::{self, Item, MotionTest, PlanOptions, Target};
use hilbridge::commission::report::{self, ItemReport, Report, Verdict};
use hilbridge::cueing::{Envelope, Pose};
use hilbridge::cycle::outputs::{Drive, OutputImage};
use hilbridge::cycle::sources::{Source, Sources};
use hilbridge::profile::{Channel, ChannelMap};

use super::operator::{Answer, Operator};
use super::rig_buses::RigBuses;
use super::signals::{catch_stop_signals, stop_signal};

/// `hilbridge panel ...`.
#[derive(Debug, clap::Subcommand)]
pub(super) enum PanelCommand {
    /// Drive each dial, status field and lamp (and with --motion the motion base) through its
    /// test settings, the operator judging each; neutral at the end; a commissioning report.
    Test(PanelTestOptions),
}

/// Options of `hilbridge panel test`.
#[derive(Debug, clap::Args)]
pub(super) struct PanelTestOptions {
    /// The channel map.
    #[arg(value_parser = super::run::CHANNEL_MAPS)]
    profile: PathBuf,
    /// The transport of a logical bus, NAME=TRANSPORT (the panel's, and the motion base's with
    /// --motion).
    #[arg(long = "bus", required = true)]
    buses: Vec<String>,
    /// Only these outputs, lamps and pose axes (default: every one).
    quantities: Vec<String>,
    /// How long each setting is held once reached, ms.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    hold_ms: u64,
    /// Run every item in turn without a verdict each; the failures are named at the end.
    #[arg(long)]
    round_robin: bool,
    /// Also drive the motion base (asks for a confirmation first).
    #[arg(long)]
    motion: bool,
    /// The share of each axis's range, each way from neutral, the motion base is driven to.
    #[arg(long, default_value_t = 0.25, requires = "motion", value_parser = share(0.5))]
    motion_reach: f64,
    /// The share of each axis's speed, acceleration and jerk limits it moves at.
    #[arg(long, default_value_t = 0.25, requires = "motion", value_parser = share(1.0))]
    motion_speed: f64,
    /// A script drives the test: one JSON event per line on stdout, answers on stdin (next,
    /// pass [NOTE], fail NOTE, repeat, skip, quit, yes, no).
    #[arg(long)]
    json: bool,
    /// The folder the report is written into (panel-test-PROFILE-DATE.md and .json).
    #[arg(long, default_value = ".")]
    report_dir: PathBuf,
    /// Who runs the test, for the report.
    #[arg(long = "operator", default_value = "")]
    operator_name: String,
    /// Cycle rate (default: the profile's rate_hz, else 100).
    #[arg(long)]
    rate_hz: Option<f64>,
}

/// A share above 0, at most `max`.
fn share(max: f64) -> impl Fn(&str) -> Result<f64, String> + Clone {
    move |text: &str| match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= max => Ok(v),
        _ => Err(format!("{text} is not a share above 0 and at most {max}")),
    }
}

/// The longest a setting may take to be reached before it is noted and the test goes on.
const REACH_LIMIT: Duration = Duration::from_secs(600);

pub(super) fn run(command: PanelCommand) -> Result<ExitCode> {
    let PanelCommand::Test(options) = command;
    let map = super::map::load(&options.profile)?;
    let text = hilbridge::profile::read_config(&options.profile)?;
    let motion =
        options.motion.then_some(MotionTest { reach: options.motion_reach, speed: options.motion_speed });
    if motion.is_some() {
        refuse_drives(&map)?;
    }
    let items = panel::plan(&map, &PlanOptions { only: options.quantities.clone(), motion })?;
    if items.is_empty() {
        bail!(
            "{} sends no dial, lamp or status field to test (hint: map [[output]] and [[lamp]] entries first)",
            map.source
        );
    }
    let buses = RigBuses::open(&map, &options.buses)?;
    require_buses(&map, &buses, &items)?;
    let rate_hz = options.rate_hz.or(map.rate_hz).unwrap_or(100.0);
    if !hilbridge::profile::RATE_RANGE_HZ.contains(&rate_hz) {
        bail!("a cycle rate of {rate_hz} Hz is outside 1..=10000 (hint: --rate-hz 100)");
    }
    std::fs::create_dir_all(&options.report_dir)
        .with_context(|| format!("creating the report folder {}", options.report_dir.display()))?;
    let mut operator = Operator::start(options.json)?;
    if let Some(motion) = motion
        && !confirm_motion(&mut operator, motion)?
    {
        operator.say("stopped", json!({}), "the motion base was not confirmed: nothing was sent")?;
        return Ok(ExitCode::from(1));
    }
    catch_stop_signals();
    let started = SystemTime::now();
    let driven = match motion {
        Some(m) => panel::at_reduced_speed(&map, m.speed),
        None => map.clone(),
    };
    let mut rig = PanelRig::new(&driven, buses, rate_hz, motion.is_some());
    let hold = Duration::from_millis(options.hold_ms);
    let mut test = Test { rig: &mut rig, operator: &mut operator, hold, early: Default::default() };
    let (verdicts, ended) = test.run_all(&items, options.round_robin)?;
    rig.park();
    let report = Report {
        date: humantime::format_rfc3339_seconds(started).to_string(),
        profile_name: map.name.clone(),
        profile: options.profile.display().to_string(),
        profile_sha256: report::sha256_hex(text.as_bytes()),
        operator: options.operator_name.clone(),
        buses: options.buses.clone(),
        hold_ms: options.hold_ms,
        motion: motion.map(Into::into),
        ended,
        items: items
            .iter()
            .zip(verdicts)
            .map(|(item, (verdict, note))| item_report(item, verdict, note))
            .collect(),
    };
    write_report(&mut operator, &options, &report, started)
}

fn item_report(item: &Item, verdict: Verdict, note: String) -> ItemReport {
    let steps = item.steps.iter().map(|s| (s.label.clone(), s.value)).collect();
    ItemReport { name: item.name.clone(), target: item.target, steps, verdict, note }
}

/// A motion base of CiA 402 drives is brought up by the CANopen master, which `run` is.
fn refuse_drives(map: &ChannelMap) -> Result<()> {
    let drives = map.canopen.as_ref().is_some_and(|c| c.nodes.iter().any(|n| n.drive.is_some()));
    if drives {
        bail!(
            "{}'s motion base is CiA 402 drives, which need the CANopen master to enable them (hint: drive it with hilbridge run; panel test --motion drives plain setpoint axes)",
            map.source
        );
    }
    if !map.axes.iter().any(|a| a.pose_axis().is_some()) {
        bail!("{} has no pose axis (motion.surge ... motion.yaw) to drive", map.source);
    }
    Ok(())
}

/// Every item's bus has a transport.
fn require_buses(map: &ChannelMap, buses: &RigBuses, items: &[Item]) -> Result<()> {
    for item in items {
        let signals: Vec<usize> = match item.target {
            Target::Dial(i) | Target::Status(i) => vec![map.outputs[i].signal],
            Target::Lamp(i) => vec![map.lamps[i].signal],
            Target::AllLamps => map.lamps.iter().map(|l| l.signal).collect(),
            Target::Axis(axis) => {
                map.axes.iter().filter(|a| a.pose_axis() == Some(axis)).map(|a| a.signal).collect()
            }
        };
        for signal in signals {
            buses.require(map, map.signals[signal].message, &item.name)?;
        }
    }
    Ok(())
}

fn confirm_motion(operator: &mut Operator, motion: MotionTest) -> Result<bool> {
    let question = format!(
        "the motion base will move: each pose axis to ±{:.0} % of its travel at {:.0} % of its speed; is the platform clear of people and the emergency stop in reach?",
        motion.reach * 100.0,
        motion.speed * 100.0
    );
    operator.confirm(json!({ "reach": motion.reach, "speed": motion.speed }), &question)
}

/// What each output is asked for now (`None`: neutral).
struct Wanted {
    outputs: Vec<Option<f64>>,
    lamps: Vec<Option<bool>>,
    pose: Option<Pose>,
}

impl Wanted {
    fn neutral(map: &ChannelMap) -> Wanted {
        Wanted { outputs: vec![None; map.outputs.len()], lamps: vec![None; map.lamps.len()], pose: None }
    }

    fn at(map: &ChannelMap, target: Target, value: f64) -> Wanted {
        let mut wanted = Wanted::neutral(map);
        match target {
            Target::Dial(i) | Target::Status(i) => wanted.outputs[i] = Some(value),
            Target::Lamp(i) => wanted.lamps[i] = Some(value != 0.0),
            Target::AllLamps => wanted.lamps.iter_mut().for_each(|l| *l = Some(value != 0.0)),
            Target::Axis(axis) => wanted.pose = Some(panel::pose_for(map, axis, value)),
        }
        wanted
    }
}

/// The panel's side of the rig: the output image and the buses, one cycle at a time.
struct PanelRig<'a> {
    map: &'a ChannelMap,
    buses: RigBuses,
    outputs: OutputImage,
    sources: Sources,
    envelope: Envelope,
    motion: bool,
    motion_messages: Vec<bool>,
    dt: Duration,
    tick: u64,
    next: Instant,
    pose: Option<Pose>,
    asked: Option<Pose>,
    pose_steady: u32,
    sent_at: Vec<u64>,
}

impl<'a> PanelRig<'a> {
    fn new(map: &'a ChannelMap, buses: RigBuses, rate_hz: f64, motion: bool) -> PanelRig<'a> {
        let dt_s = 1.0 / rate_hz;
        let carries_axis = |m: &hilbridge::profile::Message| {
            map.signals[m.signals.clone()].iter().any(|s| matches!(s.channel, Some(Channel::Axis(_))))
        };
        let limits = map.motion.as_ref().map_or_else(|| map.pose_limits(), |m| m.envelope_limits);
        let platform = map.motion.as_ref().and_then(|m| m.platform);
        PanelRig {
            map,
            buses,
            outputs: OutputImage::new(map, dt_s),
            sources: Sources {
                outputs: (0..map.outputs.len()).map(Source::Vehicle).collect(),
                axes: Sources::pose_only(map).axes,
                lamps: (0..map.lamps.len()).map(Source::Vehicle).collect(),
            },
            envelope: Envelope::new(limits, platform, dt_s),
            motion,
            motion_messages: map.messages.iter().map(carries_axis).collect(),
            dt: Duration::from_secs_f64(dt_s),
            tick: 0,
            next: Instant::now(),
            pose: None,
            asked: None,
            pose_steady: 0,
            sent_at: vec![0; map.messages.len()],
        }
    }

    /// One cycle: the outputs moved towards `wanted` (the axes parked when `park`), the messages
    /// due sent (a message carrying a motion axis only when the motion base is driven), then a
    /// sleep to the next deadline.
    fn cycle(&mut self, wanted: &Wanted, park: bool) {
        self.tick += 1;
        let pose = if self.motion && !park { wanted.pose.map(|p| self.envelope.target(&p)) } else { None };
        let same = pose == self.pose && wanted.pose == self.asked;
        self.pose_steady = if same { self.pose_steady.saturating_add(1) } else { 0 };
        (self.pose, self.asked) = (pose, wanted.pose);
        let drive = Drive { level: 1.0, hold: false, park: park || !self.motion };
        let target = |source: Source| match source {
            Source::Vehicle(i) => wanted.outputs[i],
            Source::Pose(axis) => pose.map(|p| p[axis]),
            _ => None,
        };
        let lamp = |source: Source| match source {
            Source::Vehicle(i) => wanted.lamps[i],
            _ => None,
        };
        let dt_s = self.dt.as_secs_f64();
        self.outputs.update(self.map, dt_s, drive, &self.sources, target, lamp);
        let PanelRig { outputs, buses, motion, motion_messages, map, tick, sent_at, .. } = self;
        outputs.encode_due(map, *tick, |bus, message, frame| {
            if *motion || !motion_messages[message] {
                buses.send(bus, frame);
                sent_at[message] = *tick;
            }
        });
        self.buses.pump(self.map, |_, _, _| {});
        self.next += self.dt;
        match self.next.checked_duration_since(Instant::now()) {
            Some(wait) => std::thread::sleep(wait),
            None => self.next = Instant::now(),
        }
    }

    /// The item's output stands at the step's setting (an axis: at rest where the envelope
    /// let it go, once the envelope's spike filter has settled on it).
    fn reached(&self, target: Target, value: f64) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
        match target {
            Target::Dial(i) | Target::Status(i) => close(self.outputs.output(i), value),
            Target::Lamp(_) | Target::AllLamps => self.tick > 0,
            Target::Axis(axis) => {
                let Some(goal) = self.pose.map(|p| p[axis]).filter(|_| self.pose_steady >= 3) else {
                    return false;
                };
                self.map.axes.iter().enumerate().filter(|(_, a)| a.pose_axis() == Some(axis)).all(|(i, a)| {
                    let motion = self.outputs.axis(i);
                    let limits = a.axis_limits();
                    let tolerance = 1e-6 * (limits.high - limits.low);
                    (motion.position - goal).abs() <= tolerance && motion.velocity.abs() <= tolerance
                })
            }
        }
    }

    /// Every message carrying the item's output has been sent after cycle `tick`.
    fn shown_since(&self, target: Target, tick: u64) -> bool {
        let message = |signal: usize| self.map.signals[signal].message;
        let sent = |signal: usize| self.sent_at[message(signal)] > tick;
        match target {
            Target::Dial(i) | Target::Status(i) => sent(self.map.outputs[i].signal),
            Target::Lamp(i) => sent(self.map.lamps[i].signal),
            Target::AllLamps => self.map.lamps.iter().all(|l| sent(l.signal)),
            Target::Axis(axis) => {
                self.map.axes.iter().filter(|a| a.pose_axis() == Some(axis)).all(|a| sent(a.signal))
            }
        }
    }

    /// Every output back to neutral (dials within their slew, the motion base within its
    /// limits), then every message once more: the last frames on the bus are neutral.
    fn park(&mut self) {
        let neutral = Wanted::neutral(self.map);
        let at_neutral = |rig: &PanelRig| {
            rig.outputs.parked(rig.map)
                && rig.map.outputs.iter().enumerate().all(|(i, o)| rig.outputs.output(i) == o.neutral)
        };
        let until = Instant::now() + REACH_LIMIT;
        while !at_neutral(self) && Instant::now() < until {
            self.cycle(&neutral, true);
        }
        self.cycle(&neutral, true);
        let PanelRig { outputs, buses, motion, motion_messages, map, .. } = self;
        outputs.encode_all(map, |bus, message, frame| {
            if *motion || !motion_messages[message] {
                buses.send(bus, frame);
            }
        });
    }
}

/// What the operator did with a step.
enum Interrupt {
    Skip,
    Quit,
}

struct Test<'r, 'a> {
    rig: &'r mut PanelRig<'a>,
    operator: &'r mut Operator,
    hold: Duration,
    /// Answers typed while an item ran (a verdict given early, a round robin's `fail ITEM`),
    /// kept for when they are asked for.
    early: std::collections::VecDeque<Answer>,
}

impl Test<'_, '_> {
    /// Every item in turn; each one's verdict and note, and how the test ended.
    fn run_all(&mut self, items: &[Item], round_robin: bool) -> Result<(Vec<(Verdict, String)>, String)> {
        let mut verdicts = vec![(Verdict::NotRun, String::new()); items.len()];
        let mut ended = "complete".to_owned();
        for (index, item) in items.iter().enumerate() {
            match self.item(item, index, items.len(), round_robin)? {
                Ok(verdict) => verdicts[index] = verdict,
                Err(reason) => {
                    ended = reason;
                    break;
                }
            }
        }
        if round_robin && ended == "complete" {
            self.round_robin_verdicts(items, &mut verdicts)?;
        }
        Ok((verdicts, ended))
    }

    /// One item, repeated on request; its verdict, or why the test stopped.
    fn item(
        &mut self,
        item: &Item,
        index: usize,
        count: usize,
        round_robin: bool,
    ) -> Result<Result<(Verdict, String), String>> {
        loop {
            let fields = json!({ "item": item.name, "index": index, "count": count, "steps": item.steps });
            let text = format!(
                "[{}/{count}] {}: watch it go through {} settings",
                index + 1,
                item.name,
                item.steps.len()
            );
            self.operator.say("item", fields, &text)?;
            match self.steps(item)? {
                Some(Interrupt::Skip) => return Ok(Ok((Verdict::Skipped, "skipped by the operator".into()))),
                Some(Interrupt::Quit) => return Ok(Err(self.stop_reason())),
                None => {}
            }
            if round_robin {
                return Ok(Ok((Verdict::Pass, String::new())));
            }
            let question =
                format!("{}: did it show every setting? pass [note], fail NOTE, or repeat", item.name);
            self.operator.say("verdict", json!({ "item": item.name }), &question)?;
            match self.answer()? {
                Answer::Pass(note) => return Ok(Ok((Verdict::Pass, note))),
                Answer::Fail(note) => return Ok(Ok((Verdict::Fail, note))),
                Answer::Skip => return Ok(Ok((Verdict::Skipped, "skipped by the operator".into()))),
                Answer::Quit => return Ok(Err(self.stop_reason())),
                _ => {}
            }
        }
    }

    fn stop_reason(&self) -> String {
        stop_signal().map_or_else(|| "stopped by the operator".to_owned(), |s| format!("stopped by {s}"))
    }

    /// Waits for an answer (one typed early first) while the outputs hold neutral; a stop
    /// signal is a quit.
    fn answer(&mut self) -> Result<Answer> {
        let neutral = Wanted::neutral(self.rig.map);
        loop {
            if stop_signal().is_some() {
                return Ok(Answer::Quit);
            }
            if let Some(answer) = self.early.pop_front().or_else(|| self.operator.poll()) {
                return Ok(answer);
            }
            self.rig.cycle(&neutral, false);
        }
    }

    /// Each setting of the item reached and held; a skip or quit ends it early.
    fn steps(&mut self, item: &Item) -> Result<Option<Interrupt>> {
        for step in &item.steps {
            let fields = json!({ "item": item.name, "step": step.label, "value": step.value });
            self.operator.say(
                "step",
                fields,
                &format!("  {}: {} ({})", item.name, step.label, super::number(step.value)),
            )?;
            let wanted = Wanted::at(self.rig.map, item.target, step.value);
            let until = Instant::now() + REACH_LIMIT;
            loop {
                if let Some(interrupt) = self.interrupted() {
                    return Ok(Some(interrupt));
                }
                self.rig.cycle(&wanted, false);
                if self.rig.reached(item.target, step.value) || Instant::now() >= until {
                    break;
                }
            }
            let (held, reached_at) = (Instant::now() + self.hold, self.rig.tick);
            while Instant::now() < held || !self.rig.shown_since(item.target, reached_at) {
                if let Some(interrupt) = self.interrupted() {
                    return Ok(Some(interrupt));
                }
                self.rig.cycle(&wanted, false);
            }
        }
        Ok(None)
    }

    fn interrupted(&mut self) -> Option<Interrupt> {
        if stop_signal().is_some() {
            return Some(Interrupt::Quit);
        }
        match self.operator.poll() {
            Some(Answer::Skip) => Some(Interrupt::Skip),
            Some(Answer::Quit) => Some(Interrupt::Quit),
            Some(Answer::Next) | None => None,
            Some(other) => {
                self.early.push_back(other);
                None
            }
        }
    }

    /// After a round robin: the operator names each item that failed (`fail ITEM NOTE`), then
    /// Enter; the others passed.
    fn round_robin_verdicts(&mut self, items: &[Item], verdicts: &mut [(Verdict, String)]) -> Result<()> {
        let text = "round robin done: for each item that did not work type `fail ITEM NOTE`, then Enter";
        self.operator.say(
            "verdicts",
            json!({ "items": items.iter().map(|i| &i.name).collect::<Vec<_>>() }),
            text,
        )?;
        loop {
            match self.answer()? {
                Answer::Fail(line) => {
                    let (name, note) = line.split_once(char::is_whitespace).unwrap_or((&line, ""));
                    match items.iter().position(|i| i.name == name) {
                        Some(index) => verdicts[index] = (Verdict::Fail, note.trim().to_owned()),
                        None => self.operator.say(
                            "problem",
                            json!({ "item": name }),
                            &format!("no item is named {name}"),
                        )?,
                    }
                }
                Answer::Next | Answer::Quit => return Ok(()),
                _ => self.operator.say("problem", json!({}), "type `fail ITEM NOTE`, or Enter when done")?,
            }
        }
    }
}

/// Writes the report as Markdown and JSON (new files, never over an earlier report).
fn write_report(
    operator: &mut Operator,
    options: &PanelTestOptions,
    report: &Report,
    started: SystemTime,
) -> Result<ExitCode> {
    let stamp: String = humantime::format_rfc3339_seconds(started)
        .to_string()
        .chars()
        .filter(|c| *c != ':' && *c != '-')
        .collect();
    let stem = options.report_dir.join(format!("panel-test-{}-{stamp}", report.profile_name));
    let markdown = stem.with_extension("md");
    let json_path = stem.with_extension("json");
    new_file(&markdown, report.markdown().as_bytes())?;
    new_file(&json_path, format!("{}\n", serde_json::to_string_pretty(report)?).as_bytes())?;
    let (passed, failed, other) = report.counts();
    let text = format!(
        "panel test {}: {passed} passed, {failed} failed, {other} not judged; neutral restored; report {} and {}",
        report.ended,
        markdown.display(),
        json_path.display()
    );
    let fields = json!({ "markdown": markdown, "json": json_path, "passed": passed, "failed": failed, "ended": report.ended });
    operator.say("report", fields, &text)?;
    Ok(if report.ended == "complete" && failed == 0 { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

fn new_file(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write as _;
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .with_context(|| format!("creating {} (an earlier report is never replaced)", path.display()))?;
    file.write_all(bytes).with_context(|| format!("writing {}", path.display()))
}
