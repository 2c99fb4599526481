//! Stage two of profile loading: validate the serde mirror and build the [`ChannelMap`].
//!
//! Every check records its error and carries on, so `map check` lists every problem of a file
//! at once. Each error is located at the value that is wrong and names its key path.

use std::collections::{HashMap, HashSet};
use std::ops::Range;

use toml::Spanned;

use super::check::{Checker, parse_mirror};
use super::error::{ProfileErrors, Source};
use super::raw::{self, Direction, RawProfile};
use super::roles::{self, RoleId, RoleKind};
use super::{
    AnalogInput, Bus, Channel, ChannelMap, DiscreteInput, LampOutput, MAX_JERK_WINDOW_S, Message,
    ScaledOutput, Signal,
};
use crate::codec::scale::{Conditioning, Curve};
use crate::codec::{ByteOrder, Scaling, SignalCodec, SignalLayout, ValueType};
use crate::cueing::{Actuator, Crank, Platform};
use crate::frame::{CLASSIC_MAX_LEN, CanId, FD_LENGTHS, MAX_EXTENDED_ID, MAX_STANDARD_ID};

/// Parses and validates a profile's text; `file` is used in error messages.
pub fn parse(file: &str, text: &str) -> Result<ChannelMap, ProfileErrors> {
    parse_with(file, text, Checks::Complete)
}

/// The mirror's tables the motion base's feedback is checked against.
#[derive(Clone, Copy)]
struct Feedback<'a> {
    motion_axis: &'a [Spanned<raw::RawOutput>],
    analog: &'a [Spanned<raw::RawAnalog>],
    discrete: &'a [Spanned<raw::RawDiscrete>],
}

/// How much of the validation a parse does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Checks {
    /// Every check (what `map check`, `run` and every other caller get).
    Complete,
    /// Every check but the Stewart platform's actuator bounds over the whole envelope
    /// ([`Platform::worst_actuator_motion`], most of a parse's time), for a caller that does
    /// the complete parse beside it and refuses on its errors: `replay` runs it on a second
    /// core while the recording replays.
    WithoutActuatorBounds,
}

/// [`parse`] with the given extent of validation.
pub fn parse_with(file: &str, text: &str, checks: Checks) -> Result<ChannelMap, ProfileErrors> {
    let source = Source { file, text };
    let raw: RawProfile =
        parse_mirror(&source).map_err(|errors| another_kind_of_file(&source).unwrap_or(errors))?;
    let mut compiler = Compiler { check: Checker::new(&source), checks };
    let map = compiler.compile(raw);
    compiler.check.errors.sort_by_key(|e| (e.line, e.column));
    compiler.check.finish(map)
}

/// A vehicle profile or a scenario given where a channel map was expected: said as such, not as
/// the first key a channel map does not have.
fn another_kind_of_file(source: &Source<'_>) -> Option<ProfileErrors> {
    let table: toml::Table = toml::from_str(source.text).ok()?;
    if table.contains_key("bus") || table.contains_key("message") {
        return None;
    }
    let (what, hint) = if let Some(kind) = table.get("kind").and_then(|k| k.as_str()) {
        (
            format!("this is a vehicle profile (kind = \"{kind}\"), not a channel map"),
            "give it as --vehicle; a channel map has [[bus]] and [[message]] tables (hw-profiles/utnrs-cab.toml)",
        )
    } else if table.contains_key("scenario") {
        (
            "this is a scenario, not a channel map".to_owned(),
            "run it with `hilbridge sim run`; a channel map has [[bus]] and [[message]] tables",
        )
    } else {
        return None;
    };
    Some(ProfileErrors(vec![source.error(&(0..0), "(the file)".into(), what, Some(hint.to_owned()))]))
}

/// The shared stage-two checker, compiling a channel map.
pub(super) struct Compiler<'a> {
    check: Checker<'a>,
    checks: Checks,
}

impl<'a> std::ops::Deref for Compiler<'a> {
    type Target = Checker<'a>;

    fn deref(&self) -> &Self::Target {
        &self.check
    }
}

impl std::ops::DerefMut for Compiler<'_> {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.check
    }
}

/// What stage two has learned about signals while compiling messages.
struct SignalIndex {
    by_path: HashMap<String, usize>,
    paths: Vec<String>,
    /// Signals that are declared but were rejected; a channel naming one is not a second error.
    rejected: HashSet<String>,
}

impl Compiler<'_> {
    /// The profile's folder, which the files it names (a DBC, a scene model) are relative to.
    pub(super) fn folder(&self) -> &std::path::Path {
        std::path::Path::new(self.source.file).parent().unwrap_or(std::path::Path::new(""))
    }

    /// The messages of every `[[bus]] dbc = "…"`, read relative to the profile's folder.
    fn messages_from_dbcs(
        &mut self,
        buses: &[Spanned<raw::RawBus>],
        warnings: &mut Vec<String>,
    ) -> Vec<Spanned<raw::RawMessage>> {
        let folder = self.folder().to_path_buf();
        let mut messages = Vec::new();
        for bus in buses {
            let bus = bus.get_ref();
            let Some(dbc) = &bus.dbc else { continue };
            let path = folder.join(dbc.get_ref());
            let key = format!("bus[{}].dbc", bus.name.get_ref());
            let read = super::read_bounded(&path)
                .map_err(|error| {
                    format!(
                        "cannot read {}: {}",
                        path.display(),
                        crate::text::lowercase_first(&error.to_string())
                    )
                })
                .and_then(|bytes| {
                    crate::dbc::read_bytes(&path.display().to_string(), &bytes).map_err(|e| e.to_string())
                });
            match read {
                Ok(file) => {
                    warnings.extend(
                        file.warnings.iter().map(|w| format!("{}:{}: {}", path.display(), w.line, w.message)),
                    );
                    messages.extend(super::dbc_source::raw_messages(
                        bus.name.get_ref(),
                        &file.messages,
                        bus.bridge_node.as_deref(),
                        &dbc.span(),
                    ));
                }
                Err(message) => self.report(
                    dbc.span(),
                    key,
                    message,
                    Some("the path is relative to the profile's folder".into()),
                ),
            }
        }
        messages
    }

    fn compile(&mut self, mut raw: RawProfile) -> ChannelMap {
        let mut warnings = Vec::new();
        let from_dbcs = self.messages_from_dbcs(&raw.bus, &mut warnings);
        raw.message.extend(from_dbcs);
        let header = raw.profile.into_inner();
        let rate_hz = header.rate_hz.as_ref().map(|r| *r.get_ref());
        if let Some(rate) = &header.rate_hz {
            self.check_within(rate, "profile.rate_hz", super::RATE_RANGE_HZ, "cycles per second");
        }
        let buses = self.compile_buses(&raw.bus);
        let mut map = ChannelMap {
            name: header.name,
            description: header.description,
            source: self.source.file.to_owned(),
            rate_hz,
            station_may_arm: header.station_may_arm,
            buses,
            messages: Vec::new(),
            signals: Vec::new(),
            analogs: Vec::new(),
            discretes: Vec::new(),
            outputs: Vec::new(),
            lamps: Vec::new(),
            axes: Vec::new(),
            codecs: Vec::new(),
            lookup: Vec::new(),
            keys: Vec::new(),
            motion: None,
            dis: None,
            view: crate::view::ViewSettings::default(),
            canopen: None,
            warnings,
        };
        let names: Vec<String> = raw.bus.iter().map(|b| b.get_ref().name.get_ref().clone()).collect();
        for message in &raw.message {
            self.compile_message(&mut map, &names, message);
        }
        self.check_duplicate_names(&raw.message);
        self.check_duplicate_ids(&map, &raw.message);
        map.lookup = map.messages.iter().enumerate().map(|(i, m)| (m.bus, m.id, i)).collect();
        map.lookup.sort();
        map.keys = map.lookup.iter().map(|&(bus, id, _)| super::lookup_key(bus, id)).collect();
        map.codecs = map.signals.iter().map(|s| s.codec).collect();
        let index = signal_index(&map, &raw.message);
        let mut roles_seen = HashMap::new();
        for analog in &raw.analog {
            self.compile_analog(&mut map, &index, &mut roles_seen, analog);
        }
        for discrete in &raw.discrete {
            self.compile_discrete(&mut map, &index, &mut roles_seen, discrete);
        }
        for output in &raw.output {
            self.compile_output(&mut map, &index, &mut roles_seen, output, RoleKind::Quantity);
        }
        for lamp in &raw.lamp {
            self.compile_lamp(&mut map, &index, &mut roles_seen, lamp);
        }
        for axis in &raw.motion_axis {
            self.compile_output(&mut map, &index, &mut roles_seen, axis, RoleKind::MotionAxis);
        }
        map.motion = raw
            .motion
            .as_ref()
            .filter(|m| m.washout || m.platform.is_some())
            .map(|m| self.compile_motion(m, &map));
        self.check_actuator_axes(&raw.motion_axis, &map);
        let feedback =
            Feedback { motion_axis: &raw.motion_axis, analog: &raw.analog, discrete: &raw.discrete };
        self.check_motion_feedback(feedback, &map);
        map.dis = raw.dis.as_ref().map(|dis| self.compile_dis(dis));
        map.view =
            raw.view.as_ref().map_or_else(crate::view::ViewSettings::default, |view| self.compile_view(view));
        map.canopen = self.compile_canopen(raw.canopen.as_ref(), &raw.canopen_node, &map);
        map
    }

    /// `motion.actuator_N` axes need the platform, take no limits of their own (they follow the
    /// pose axes), and must be at their neutral when the pose is.
    fn check_actuator_axes(&mut self, raw: &[Spanned<raw::RawOutput>], map: &ChannelMap) {
        let platform = map.motion.as_ref().and_then(|m| m.platform);
        let neutral_pose = map.pose_limits().map(|l| l.neutral);
        for entry in raw {
            let entry = entry.get_ref();
            let Some(leg) = super::ACTUATOR_AXES.iter().position(|n| n == entry.quantity.get_ref()) else {
                continue;
            };
            let path = format!("motion_axis[{}]", entry.quantity.get_ref());
            let Some(platform) = platform else {
                self.report(
                    entry.quantity.span(),
                    format!("{path}.quantity"),
                    "an actuator position needs the platform's geometry",
                    Some("describe the hexapod in [motion.platform], or send the pose axes instead".into()),
                );
                continue;
            };
            for (limit, key) in [
                (&entry.velocity_limit_per_s, "velocity_limit_per_s"),
                (&entry.acceleration_limit_per_s2, "acceleration_limit_per_s2"),
                (&entry.jerk_limit_per_s3, "jerk_limit_per_s3"),
            ] {
                if let Some(limit) = limit {
                    self.report(
                        limit.span(),
                        format!("{path}.{key}"),
                        "an actuator follows the pose axes' limits",
                        Some("set the limits on the motion.surge … motion.yaw axes".into()),
                    );
                }
            }
            let at_neutral = platform.actuator_positions(&neutral_pose)[leg];
            if let Some(neutral) = &entry.neutral
                && (neutral.get_ref() - at_neutral).abs() > 1e-6
            {
                self.report(
                    neutral.span(),
                    format!("{path}.neutral"),
                    format!("the actuator is at {at_neutral:.6} when the pose is neutral"),
                    Some(format!("neutral = {at_neutral:.6}")),
                );
            }
        }
    }

    fn compile_motion(&mut self, raw: &raw::RawMotion, map: &ChannelMap) -> super::MotionConfig {
        let mut washout = crate::cueing::WashoutParams::default();
        if let Some(tilt_max) = &raw.tilt_max_deg {
            self.check_within(
                tilt_max,
                "motion.tilt_max_deg",
                0.0..=60.0,
                "a platform tilted past 60° cannot give a gravity cue",
            );
        }
        let mut value = |v: &Option<Spanned<f64>>, key: &str, default: f64| match v {
            Some(v) => {
                self.check_positive(v, format!("motion.{key}"));
                *v.get_ref()
            }
            None => default,
        };
        let t = washout.translational[0];
        let (omega, zeta) = (
            value(&raw.translational_omega_rad_s, "translational_omega_rad_s", t.omega_rad_s),
            value(&raw.translational_zeta, "translational_zeta", t.zeta),
        );
        let (ret, limit) = (
            value(&raw.return_rad_s, "return_rad_s", t.return_rad_s),
            value(&raw.translational_limit_m_s2, "translational_limit_m_s2", t.limit_m_s2),
        );
        let r = washout.rotational[0];
        let (r_omega, r_zeta) = (
            value(&raw.rotational_omega_rad_s, "rotational_omega_rad_s", r.omega_rad_s),
            value(&raw.rotational_zeta, "rotational_zeta", r.zeta),
        );
        let r_limit = value(&raw.rotational_limit_deg_s, "rotational_limit_deg_s", r.limit_deg_s);
        let tilt = washout.tilt;
        washout.tilt = crate::cueing::washout::Tilt {
            omega_rad_s: value(&raw.tilt_omega_rad_s, "tilt_omega_rad_s", tilt.omega_rad_s),
            zeta: tilt.zeta,
            max_deg: value(&raw.tilt_max_deg, "tilt_max_deg", tilt.max_deg),
            rate_limit_deg_s: value(
                &raw.tilt_rate_limit_deg_s,
                "tilt_rate_limit_deg_s",
                tilt.rate_limit_deg_s,
            ),
            acceleration_limit_deg_s2: value(
                &raw.tilt_acceleration_limit_deg_s2,
                "tilt_acceleration_limit_deg_s2",
                tilt.acceleration_limit_deg_s2,
            ),
        };
        let arm_time_s = value(&raw.arm_time_s, "arm_time_s", 5.0);
        let gains = raw.gains.as_ref().map_or([1.0; 6], |g| *g.get_ref());
        if let Some(g) = &raw.gains
            && g.get_ref().iter().any(|v| !(v.is_finite() && *v >= 0.0))
        {
            self.report(g.span(), "motion.gains", "gains must be zero or more", None);
        }
        for axis in 0..3 {
            washout.translational[axis] = crate::cueing::washout::TranslationalAxis {
                gain: gains[axis],
                limit_m_s2: limit,
                omega_rad_s: omega,
                zeta,
                return_rad_s: ret,
            };
            washout.rotational[axis] = crate::cueing::washout::RotationalAxis {
                gain: gains[axis + 3],
                limit_deg_s: r_limit,
                omega_rad_s: r_omega,
                zeta: r_zeta,
            };
        }
        let platform = raw.platform.as_ref().and_then(|p| self.compile_platform(p, map));
        let (envelope_limits, reachable_fraction) = platform.map_or((map.pose_limits(), 1.0), |p| {
            crate::cueing::reachable_box(&map.pose_limits(), &p, REACHABILITY_SAMPLES)
        });
        super::MotionConfig {
            cue: raw.washout,
            arm_time_s,
            washout,
            platform,
            envelope_limits,
            reachable_fraction,
        }
    }

    fn compile_platform(
        &mut self,
        spanned: &Spanned<raw::RawPlatform>,
        map: &ChannelMap,
    ) -> Option<Platform> {
        let p = spanned.get_ref();
        let mut positive = |v: &Spanned<f64>, key: &str| {
            self.check_positive(v, format!("motion.platform.{key}"));
            *v.get_ref()
        };
        let geometry = (
            positive(&p.base_radius_m, "base_radius_m"),
            positive(&p.platform_radius_m, "platform_radius_m"),
            positive(&p.home_height_m, "home_height_m"),
            positive(&p.joint_angle_max_deg, "joint_angle_max_deg"),
        );
        let (base_radius, platform_radius, home_height, joint_angle) = geometry;
        self.check_within(
            &p.joint_angle_max_deg,
            "motion.platform.joint_angle_max_deg",
            0.0..=90.0,
            "a joint's cone half-angle",
        );
        self.check_within(
            &p.separation_deg,
            "motion.platform.separation_deg",
            0.0..=119.0,
            "the angle between a pair's joints, below the 120° between pairs",
        );
        let stroke = self.compile_stroke(spanned);
        let linear = Platform::symmetric(
            base_radius,
            platform_radius,
            *p.separation_deg.get_ref(),
            home_height,
            stroke.unwrap_or((0.0, f64::INFINITY)),
            joint_angle,
        );
        let (platform, speed, acceleration) = match p.actuator {
            raw::RawActuator::Linear => {
                self.refuse_keys(p, &crank_keys(p), "actuator = \"rotary\"");
                let speed = (&p.leg_velocity_max_m_s, "leg_velocity_max_m_s", "m/s");
                (
                    stroke.map(|_| linear)?,
                    speed,
                    (&p.leg_acceleration_max_m_s2, "leg_acceleration_max_m_s2", "m/s²"),
                )
            }
            raw::RawActuator::Rotary => {
                self.refuse_keys(
                    p,
                    &linear_only_keys(p),
                    "actuator = \"linear\" (cranks take crank_rate_max_deg_s, crank_acceleration_max_deg_s2)",
                );
                let crank = self.compile_crank(spanned, &linear)?;
                let platform = Platform { actuator: Actuator::Rotary(crank), ..linear };
                let speed = (&p.crank_rate_max_deg_s, "crank_rate_max_deg_s", "deg/s");
                (
                    platform,
                    speed,
                    (&p.crank_acceleration_max_deg_s2, "crank_acceleration_max_deg_s2", "deg/s²"),
                )
            }
        };
        let platform = match speed.0 {
            Some(limit) => Platform { actuator_speed_max: Some(*limit.get_ref()), ..platform },
            None => platform,
        };
        let bounded = acceleration.0.is_some() || speed.0.is_some();
        if bounded && self.checks == Checks::Complete {
            let worst = platform.worst_actuator_motion(&map.pose_limits());
            if let (Some(limit), key, unit) = acceleration {
                self.check_actuator_bound(limit, (key, unit, "accelerate"), worst.acceleration);
            }
            if let (Some(limit), key, unit) = speed {
                self.check_actuator_bound(limit, (key, unit, "drive"), worst.speed);
            }
        }
        Some(platform)
    }

    /// `leg_min_m` and `leg_max_m`: required for linear legs; for cranks they default to the
    /// reach of crank and rod, |s − a| .. s + a.
    fn compile_stroke(&mut self, spanned: &Spanned<raw::RawPlatform>) -> Option<(f64, f64)> {
        let p = spanned.get_ref();
        let rotary = p.actuator == raw::RawActuator::Rotary;
        let mut bound = |value: &Option<Spanned<f64>>, key: &str| match value {
            Some(v) => {
                self.check_positive(v, format!("motion.platform.{key}"));
                Some(*v.get_ref())
            }
            None if rotary => None,
            None => {
                self.report(
                    spanned.span(),
                    format!("motion.platform.{key}"),
                    format!("linear legs need {key}"),
                    Some("the leg length between its joints at the end of its stroke, m".into()),
                );
                None
            }
        };
        let (min, max) = (bound(&p.leg_min_m, "leg_min_m"), bound(&p.leg_max_m, "leg_max_m"));
        if rotary {
            let (a, s) = (
                p.crank_length_m.as_ref().map(|v| *v.get_ref()),
                p.rod_length_m.as_ref().map(|v| *v.get_ref()),
            );
            let reach = a.zip(s).map_or((0.0, f64::INFINITY), |(a, s)| ((s - a).abs(), s + a));
            return Some((min.unwrap_or(reach.0), max.unwrap_or(reach.1)));
        }
        min.zip(max)
    }

    fn compile_crank(&mut self, spanned: &Spanned<raw::RawPlatform>, platform: &Platform) -> Option<Crank> {
        let p = spanned.get_ref();
        let mut required = |value: &Option<Spanned<f64>>, key: &str, hint: &str| match value {
            Some(v) => {
                self.check_positive(v, format!("motion.platform.{key}"));
                Some(*v.get_ref())
            }
            None => {
                self.report(
                    spanned.span(),
                    format!("motion.platform.{key}"),
                    format!("rotary actuators need {key}"),
                    Some(hint.into()),
                );
                None
            }
        };
        let arm = required(&p.crank_length_m, "crank_length_m", "the crank (horn) length, m");
        let rod =
            required(&p.rod_length_m, "rod_length_m", "the rod length from crank tip to platform joint, m");
        let angle = p.crank_angle_max_deg.as_ref().map_or(80.0, |v| {
            self.check_positive(v, "motion.platform.crank_angle_max_deg".into());
            *v.get_ref()
        });
        let planes_deg = p
            .crank_planes_deg
            .as_ref()
            .map_or_else(|| Crank::tangent_planes(&platform.base), |v| *v.get_ref());
        Some(Crank { arm_m: arm?, rod_m: rod?, angle_max_deg: angle, planes_deg })
    }

    /// Keys that the chosen actuator does not use are errors, not silently ignored.
    fn refuse_keys(&mut self, p: &raw::RawPlatform, keys: &[(&str, Option<Range<usize>>)], hint: &str) {
        let actuator = if p.actuator == raw::RawActuator::Rotary { "rotary" } else { "linear" };
        for (key, span) in keys {
            if let Some(span) = span {
                self.report(
                    span.clone(),
                    format!("motion.platform.{key}"),
                    format!("{key} is not used by {actuator} actuators"),
                    Some(format!("remove it, or set {hint}")),
                );
            }
        }
    }

    /// The axes' limits must keep every actuator below its speed or acceleration limit anywhere
    /// the envelope can take the platform ([`Platform::worst_actuator_motion`]).
    fn check_actuator_bound(
        &mut self,
        limit: &Spanned<f64>,
        (key, unit, verb): (&str, &str, &str),
        worst: f64,
    ) {
        self.check_positive(limit, format!("motion.platform.{key}"));
        if worst > *limit.get_ref() {
            self.report(
                limit.span(),
                format!("motion.platform.{key}"),
                format!(
                    "the motion axes' limits can {verb} an actuator at {worst:.3} {unit}, above this limit"
                ),
                Some(format!(
                    "lower the [[motion_axis]] {} values",
                    if verb == "drive" {
                        "velocity_limit_per_s"
                    } else {
                        "velocity_limit_per_s and acceleration_limit_per_s2"
                    }
                )),
            );
        }
    }

    fn compile_buses(&mut self, raw: &[Spanned<raw::RawBus>]) -> Vec<Bus> {
        let mut buses: Vec<Bus> = Vec::new();
        for bus in raw {
            let bus = bus.get_ref();
            let name = bus.name.get_ref();
            if buses.iter().any(|b| &b.name == name) {
                self.report(bus.name.span(), format!("bus[{name}].name"), "bus name used twice", None);
            }
            buses.push(Bus { name: name.clone(), description: bus.description.clone(), fd: bus.fd });
        }
        buses
    }

    fn compile_message(
        &mut self,
        map: &mut ChannelMap,
        bus_names: &[String],
        spanned: &Spanned<raw::RawMessage>,
    ) {
        let raw = spanned.get_ref();
        let name = raw.name.get_ref().clone();
        let path = format!("message[{name}]");
        let bus = self.resolve_bus(bus_names, &raw.bus, &path);
        let fd = bus.is_some_and(|b| map.buses[b].fd);
        let id = self.resolve_id(raw, &path);
        let dlc = self.check_dlc(&raw.dlc, fd, &path);
        self.check_timing(spanned, &path);
        let message_index = map.messages.len();
        let first_signal = map.signals.len();
        for signal in &raw.signal {
            if let Some(compiled) = self.compile_signal(signal, message_index, usize::from(dlc), &path) {
                map.signals.push(compiled);
            }
        }
        self.refuse_repeated_names(&raw.signal, &path);
        self.resolve_multiplexing(&mut map.signals[first_signal..], &raw.signal, &path);
        let decode_only = self.decode_only(raw, &path);
        if !decode_only {
            self.check_overlaps(&map.signals[first_signal..], &raw.signal, &path);
        }
        map.messages.push(Message {
            name,
            bus: bus.unwrap_or(0),
            id: id.unwrap_or(CanId::Standard(0)),
            dlc,
            direction: *raw.direction.get_ref(),
            period_ms: raw.period_ms.as_ref().map(|p| *p.get_ref()),
            timeout_ms: raw.timeout_ms.as_ref().map(|t| *t.get_ref()),
            description: raw.description.clone(),
            decode_only,
            signals: first_signal..map.signals.len(),
        });
    }

    /// `overlapping_signals = "decode_only"`: allowed on a message the bridge only reads.
    fn decode_only(&mut self, raw: &raw::RawMessage, path: &str) -> bool {
        let Some(value) = &raw.overlapping_signals else { return false };
        if value.get_ref() != "decode_only" {
            let message = format!("'{}' is not known", value.get_ref());
            let hint =
                Some("the one value is \"decode_only\" (signals may share bits; read, never sent)".into());
            self.report(value.span(), format!("{path}.overlapping_signals"), message, hint);
            return false;
        }
        if *raw.direction.get_ref() == Direction::ToRig {
            self.report(
                raw.direction.span(),
                format!("{path}.direction"),
                "a decode-only message (overlapping_signals) cannot be sent to the rig: its signals share bits",
                Some("from_rig, or give each signal bits of its own".into()),
            );
        }
        true
    }

    /// Two signals of one message with the same name: a role naming it would bind to one of them
    /// silently (a centred throttle read as full astern).
    fn refuse_repeated_names(&mut self, signals: &[Spanned<raw::RawSignal>], path: &str) {
        for (index, signal) in signals.iter().enumerate() {
            let name = signal.get_ref().name.get_ref();
            if signals[..index].iter().any(|earlier| earlier.get_ref().name.get_ref() == name) {
                let key = format!("{path}.signal[{name}].name");
                let hint = Some("give each signal of a message its own name".to_owned());
                self.report(
                    signal.get_ref().name.span(),
                    key,
                    "signal name used twice in this message",
                    hint,
                );
            }
        }
    }

    fn resolve_bus(&mut self, names: &[String], bus: &Spanned<String>, path: &str) -> Option<usize> {
        let found = names.iter().position(|n| n == bus.get_ref());
        if found.is_none() {
            let hint = if names.is_empty() {
                "declare it with [[bus]] name = ...".to_owned()
            } else {
                format!("known buses: {}", names.join(", "))
            };
            self.report(bus.span(), format!("{path}.bus"), "no [[bus]] has this name", Some(hint));
        }
        found
    }

    fn resolve_id(&mut self, raw: &raw::RawMessage, path: &str) -> Option<CanId> {
        let value = *raw.id.get_ref();
        if raw.extended {
            let id = CanId::extended(value);
            if id.is_none() {
                self.report(
                    raw.id.span(),
                    format!("{path}.id"),
                    format!("extended id 0x{value:X} is above 0x{MAX_EXTENDED_ID:X}"),
                    None,
                );
            }
            return id;
        }
        let id = CanId::standard(value);
        if id.is_none() {
            self.report(
                raw.id.span(),
                format!("{path}.id"),
                format!("standard id 0x{value:X} is above 0x{MAX_STANDARD_ID:X}"),
                Some("set extended = true for a 29-bit id".into()),
            );
        }
        id
    }

    fn check_dlc(&mut self, dlc: &Spanned<u8>, fd: bool, path: &str) -> u8 {
        let value = *dlc.get_ref();
        let (ok, hint) = if fd {
            (FD_LENGTHS.contains(&value), "a can fd bus takes 0..=8, 12, 16, 20, 24, 32, 48 or 64")
        } else {
            (
                usize::from(value) <= CLASSIC_MAX_LEN,
                "a classic bus takes 0..=8; set fd = true on the bus for more",
            )
        };
        if !ok {
            self.report(
                dlc.span(),
                format!("{path}.dlc"),
                format!("{value} is not a payload length of this bus"),
                Some(hint.into()),
            );
            return value.min(64);
        }
        value
    }

    fn check_timing(&mut self, spanned: &Spanned<raw::RawMessage>, path: &str) {
        let raw = spanned.get_ref();
        match raw.direction.get_ref() {
            Direction::FromRig => {
                if let Some(period) = &raw.period_ms {
                    self.report(
                        period.span(),
                        format!("{path}.period_ms"),
                        "period_ms is for messages sent to the rig",
                        Some("use timeout_ms for a from_rig message".into()),
                    );
                }
                if let Some(timeout) = &raw.timeout_ms {
                    self.check_nonzero(timeout, format!("{path}.timeout_ms"));
                }
            }
            Direction::ToRig => {
                if let Some(timeout) = &raw.timeout_ms {
                    self.report(
                        timeout.span(),
                        format!("{path}.timeout_ms"),
                        "timeout_ms is for messages read from the rig",
                        Some("use period_ms for a to_rig message".into()),
                    );
                }
                match &raw.period_ms {
                    Some(period) => self.check_nonzero(period, format!("{path}.period_ms")),
                    None => self.report(
                        spanned.span(),
                        format!("{path}.period_ms"),
                        "a to_rig message needs period_ms",
                        Some("how often the bridge sends it, e.g. period_ms = 20".into()),
                    ),
                }
            }
        }
    }

    /// A `label`: 1 to [`MAX_LABEL_CHARS`] characters, no control characters, not blank.
    fn compile_label(&mut self, label: Option<&Spanned<String>>, path: &str) -> Option<String> {
        let label = label?;
        let text = label.get_ref().trim();
        let problem = if text.is_empty() {
            Some("is blank".to_owned())
        } else if text.chars().count() > MAX_LABEL_CHARS {
            Some(format!("'{text}' is longer than {MAX_LABEL_CHARS} characters"))
        } else if text.chars().any(char::is_control) {
            Some(format!("{text:?} holds a control character"))
        } else {
            None
        };
        match problem {
            Some(problem) => {
                let hint = Some(
                    "a label is the few words a dial or lamp is called by on the station, e.g. \"depth\""
                        .into(),
                );
                self.report(label.span(), format!("{path}.label"), problem, hint);
                None
            }
            None => Some(text.to_owned()),
        }
    }

    fn check_nonzero(&mut self, value: &Spanned<u32>, path: String) {
        if *value.get_ref() == 0 {
            self.report(value.span(), path, "must be at least 1", None);
        }
    }

    fn compile_signal(
        &mut self,
        spanned: &Spanned<raw::RawSignal>,
        message: usize,
        dlc: usize,
        message_path: &str,
    ) -> Option<Signal> {
        let raw = spanned.get_ref();
        let name = raw.name.get_ref().clone();
        let path = format!("{message_path}.signal[{name}]");
        let order = match raw.byte_order {
            Some(raw::RawByteOrder::Motorola) => ByteOrder::Motorola,
            Some(raw::RawByteOrder::Intel) | None => ByteOrder::Intel,
        };
        let value_type = match raw.value_type {
            Some(raw::RawValueType::Signed) => ValueType::Signed,
            Some(raw::RawValueType::Float) => ValueType::Float,
            Some(raw::RawValueType::Unsigned) | None => ValueType::Unsigned,
        };
        let layout =
            SignalLayout::new(*raw.start_bit.get_ref(), *raw.length.get_ref(), order, value_type, dlc);
        let layout = match layout {
            Ok(layout) => layout,
            Err(error) => {
                let (span, key) = match error {
                    crate::codec::LayoutError::BadLength(_)
                    | crate::codec::LayoutError::BadFloatLength(_) => (raw.length.span(), "length"),
                    _ => (raw.start_bit.span(), "start_bit"),
                };
                self.report(span, format!("{path}.{key}"), format!("signal '{name}': {error}"), None);
                return None;
            }
        };
        let factor = raw.factor.as_ref().map_or(1.0, |f| *f.get_ref());
        if let Some(f) = &raw.factor
            && (factor == 0.0 || !factor.is_finite())
        {
            self.report(f.span(), format!("{path}.factor"), "factor must be a finite, non-zero number", None);
        }
        let offset = raw.offset.as_ref().map_or(0.0, |o| *o.get_ref());
        if let Some(o) = &raw.offset
            && !offset.is_finite()
        {
            self.report(o.span(), format!("{path}.offset"), "offset must be a finite number", None);
        }
        if let (Some(min), Some(max)) = (&raw.minimum, &raw.maximum)
            && min.get_ref() > max.get_ref()
        {
            self.report(
                max.span(),
                format!("{path}.maximum"),
                format!("maximum is below minimum {}", min.get_ref()),
                None,
            );
        }
        let values = self.compile_value_table(raw, &layout, &path);
        Some(Signal {
            name,
            message,
            codec: SignalCodec { layout, scaling: Scaling { factor, offset } },
            minimum: raw.minimum.as_ref().map(|m| *m.get_ref()),
            maximum: raw.maximum.as_ref().map(|m| *m.get_ref()),
            unit: raw.unit.clone(),
            values,
            description: raw.description.clone(),
            channel: None,
            is_multiplexer: raw.multiplexer,
            multiplexed: None,
        })
    }

    fn compile_value_table(
        &mut self,
        raw: &raw::RawSignal,
        layout: &SignalLayout,
        path: &str,
    ) -> Vec<(i64, String)> {
        let Some(table) = &raw.values else {
            return Vec::new();
        };
        let (low, high) = layout.integer_range();
        let mut values = Vec::new();
        for (key, label) in table.get_ref() {
            match key.parse::<i64>() {
                Ok(number) if (low..=high).contains(&(number as f64)) => values.push((number, label.clone())),
                _ => self.report(
                    table.span(),
                    format!("{path}.values.\"{key}\""),
                    format!("key '{key}' is not an integer the signal can hold ({low}..={high})"),
                    None,
                ),
            }
        }
        values.sort();
        values
    }

    /// `multiplexed_by` names a `multiplexer = true` signal of the same message, and
    /// `multiplexer_values` gives the ranges it must read.
    fn resolve_multiplexing(&mut self, signals: &mut [Signal], raw: &[Spanned<raw::RawSignal>], path: &str) {
        for spanned in raw {
            let raw = spanned.get_ref();
            let Some(switch) = &raw.multiplexed_by else { continue };
            let name = raw.name.get_ref();
            let key = |k: &str| format!("{path}.signal[{name}].{k}");
            let Some(index) = signals.iter().position(|s| &s.name == switch.get_ref() && s.is_multiplexer)
            else {
                let switches: Vec<&str> =
                    signals.iter().filter(|s| s.is_multiplexer).map(|s| s.name.as_str()).collect();
                self.report(
                    switch.span(),
                    key("multiplexed_by"),
                    format!("no multiplexer signal '{}' in this message", switch.get_ref()),
                    Some(if switches.is_empty() {
                        "mark the selecting signal with multiplexer = true".into()
                    } else {
                        format!("multiplexers here: {}", switches.join(", "))
                    }),
                );
                continue;
            };
            let ranges = match &raw.multiplexer_values {
                Some(values)
                    if !values.get_ref().is_empty() && values.get_ref().iter().all(|[lo, hi]| lo <= hi) =>
                {
                    values.get_ref().iter().map(|&[lo, hi]| (lo, hi)).collect()
                }
                other => {
                    self.report(
                        other.as_ref().map_or(spanned.span(), |v| v.span()),
                        key("multiplexer_values"),
                        "a multiplexed signal needs the multiplexer values that carry it",
                        Some("e.g. multiplexer_values = [[1, 1], [4, 6]] (inclusive, low ≤ high)".into()),
                    );
                    continue;
                }
            };
            if let Some(signal) = signals.iter_mut().find(|s| &s.name == name) {
                signal.multiplexed = Some(super::Multiplexed { switch: index, ranges });
            }
        }
    }

    /// Two signals may share bits only when a common multiplexer selects them at disjoint values.
    fn check_overlaps(&mut self, signals: &[Signal], raw: &[Spanned<raw::RawSignal>], path: &str) {
        let masks: Vec<[u64; 8]> = signals
            .iter()
            .map(|s| {
                let mut mask = [0u64; 8];
                for bit in s.codec.layout.bits() {
                    mask[usize::from(bit / 64)] |= 1 << (bit % 64);
                }
                mask
            })
            .collect();
        for (index, signal) in signals.iter().enumerate() {
            let clash = (0..index).find_map(|earlier| {
                let common = (0..8).find_map(|w| {
                    let both = masks[index][w] & masks[earlier][w];
                    (both != 0).then(|| w as u32 * 64 + both.trailing_zeros())
                })?;
                (!exclusive(signals, index, earlier)).then_some((earlier, common))
            });
            let Some((earlier, bit)) = clash else { continue };
            let other = &signals[earlier].name;
            let span = raw
                .iter()
                .find(|r| r.get_ref().name.get_ref() == &signal.name)
                .map_or(0..0, |r| r.get_ref().start_bit.span());
            self.report(
                span,
                format!("{path}.signal[{}].start_bit", signal.name),
                format!("signal '{}' overlaps signal '{other}' at bit {bit}", signal.name),
                Some("each bit belongs to one signal (multiplexed signals: at disjoint multiplexer values); see `hilbridge map show` for the layout".into()),
            );
        }
    }

    /// A message name given to an earlier message too (a set of names: linear in the messages).
    fn check_duplicate_names(&mut self, raw: &[Spanned<raw::RawMessage>]) {
        let mut seen = HashSet::new();
        for message in raw {
            let name = &message.get_ref().name;
            if !seen.insert(name.get_ref().as_str()) {
                let path = format!("message[{}].name", name.get_ref());
                self.report(name.span(), path, "message name used twice", None);
            }
        }
    }

    /// An id an earlier message on the same bus has (a map of ids: linear in the messages).
    fn check_duplicate_ids(&mut self, map: &ChannelMap, raw: &[Spanned<raw::RawMessage>]) {
        let mut first_of: HashMap<(usize, CanId), usize> = HashMap::new();
        for (i, message) in map.messages.iter().enumerate() {
            let earlier = match first_of.entry((message.bus, message.id)) {
                std::collections::hash_map::Entry::Occupied(first) => Some(&map.messages[*first.get()]),
                std::collections::hash_map::Entry::Vacant(slot) => {
                    slot.insert(i);
                    None
                }
            };
            if let Some(first) = earlier {
                let bus = map.buses.get(message.bus).map_or("?", |b| b.name.as_str());
                self.report(
                    raw[i].get_ref().id.span(),
                    format!("message[{}].id", message.name),
                    format!(
                        "id 0x{:X} is already used by message '{}' on bus '{bus}'",
                        message.id.raw(),
                        first.name
                    ),
                    Some("ids are unique per bus; standard and extended ids are separate".into()),
                );
            }
        }
    }

    fn resolve_role(
        &mut self,
        role: &Spanned<String>,
        kind: RoleKind,
        path: &str,
        seen: &mut HashMap<RoleId, String>,
    ) -> Option<RoleId> {
        let name = role.get_ref();
        let key =
            if matches!(kind, RoleKind::AnalogInput | RoleKind::DiscreteInput) { "role" } else { "quantity" };
        let Some(id) = roles::find(name) else {
            let hint = format!("closest: {}", roles::closest(name, kind).join(", "));
            self.report(
                role.span(),
                format!("{path}.{key}"),
                format!("unknown {}", kind_noun(kind)),
                Some(hint),
            );
            return None;
        };
        let actual = id.spec().kind;
        if actual != kind {
            self.report(
                role.span(),
                format!("{path}.{key}"),
                format!(
                    "'{name}' is {}, not {}",
                    with_article(kind_noun(actual)),
                    with_article(kind_noun(kind))
                ),
                Some(format!("put it in a [[{}]] table", actual.table())),
            );
            return None;
        }
        if let Some(first) = seen.get(&id) {
            self.report(
                role.span(),
                format!("{path}.{key}"),
                format!("'{name}' is already fed by {first}"),
                Some("each role has one source; each quantity one signal".into()),
            );
            return None;
        }
        seen.insert(id, path.to_owned());
        Some(id)
    }

    fn resolve_signal(
        &mut self,
        map: &ChannelMap,
        index: &SignalIndex,
        signal: &Spanned<String>,
        want: Direction,
        path: &str,
    ) -> Option<usize> {
        let name = signal.get_ref();
        let Some(&found) = index.by_path.get(name) else {
            if index.rejected.contains(name) {
                return None;
            }
            let closest = roles::closest_names(name, index.paths.iter().map(String::as_str));
            let hint = if closest.is_empty() {
                "write it as message.signal".to_owned()
            } else {
                format!("closest: {}", closest.join(", "))
            };
            self.report(signal.span(), format!("{path}.signal"), "no such signal", Some(hint));
            return None;
        };
        let message = &map.messages[map.signals[found].message];
        if message.direction != want {
            let (is, needs) = match want {
                Direction::FromRig => ("to_rig", "an input reads a from_rig message"),
                Direction::ToRig => ("from_rig", "an output writes a to_rig message"),
            };
            self.report(
                signal.span(),
                format!("{path}.signal"),
                format!("message '{}' is {is}", message.name),
                Some(needs.into()),
            );
            return None;
        }
        if map.signals[found].channel.is_some() {
            self.report(
                signal.span(),
                format!("{path}.signal"),
                "this signal already feeds another channel",
                None,
            );
            return None;
        }
        Some(found)
    }

    fn compile_analog(
        &mut self,
        map: &mut ChannelMap,
        index: &SignalIndex,
        seen: &mut HashMap<RoleId, String>,
        spanned: &Spanned<raw::RawAnalog>,
    ) {
        let raw = spanned.get_ref();
        let path = format!("analog[{}]", raw.role.get_ref());
        let role = self.resolve_role(&raw.role, RoleKind::AnalogInput, &path, seen);
        let signal = self.resolve_signal(map, index, &raw.signal, Direction::FromRig, &path);
        let curve =
            self.compile_curve(&spanned.span(), &raw.raw, &raw.eng, &raw.table, ("raw", "eng"), &path);
        let (Some(role), Some(signal), Some(curve)) = (role, signal, curve) else {
            return;
        };
        let (low, high) = curve.y_range();
        let deadband = raw.deadband.as_ref().map_or(0.0, |d| *d.get_ref());
        if let Some(d) = &raw.deadband
            && (!deadband.is_finite()
                || deadband < 0.0
                || (high > 0.0 && deadband >= high)
                || (low < 0.0 && deadband >= -low))
        {
            self.report(
                d.span(),
                format!("{path}.deadband"),
                format!(
                    "deadband must be at least 0 and inside the range {low}..{high} on each side of zero"
                ),
                None,
            );
        }
        if let Some(tau) = &raw.filter_tau_ms {
            self.check_positive(tau, format!("{path}.filter_tau_ms"));
        }
        let message = &map.messages[map.signals[signal].message];
        let critical = raw.critical.as_ref().is_some_and(|c| *c.get_ref());
        if let Some(flag) = raw.critical.as_ref().filter(|_| critical && message.timeout_ms.is_none()) {
            self.report(
                flag.span(),
                format!("{path}.critical"),
                format!("a critical input needs timeout_ms on message '{}'", message.name),
                Some("add timeout_ms to the message, or set critical = false".into()),
            );
        }
        let safe_value = match &raw.safe_value {
            Some(v) => {
                if !(low..=high).contains(v.get_ref()) {
                    self.report(
                        v.span(),
                        format!("{path}.safe_value"),
                        format!("safe_value is outside the engineering range {low}..{high}"),
                        None,
                    );
                }
                *v.get_ref()
            }
            None => 0.0f64.clamp(low, high),
        };
        map.signals[signal].channel = Some(Channel::Analog(map.analogs.len()));
        map.analogs.push(AnalogInput {
            role,
            signal,
            conditioning: Conditioning {
                curve,
                invert: raw.invert,
                clamp: raw.clamp.unwrap_or(true),
                deadband: deadband.max(0.0),
            },
            filter_tau_ms: raw.filter_tau_ms.as_ref().map(|t| *t.get_ref()),
            critical,
            safe_value,
        });
    }

    fn compile_discrete(
        &mut self,
        map: &mut ChannelMap,
        index: &SignalIndex,
        seen: &mut HashMap<RoleId, String>,
        spanned: &Spanned<raw::RawDiscrete>,
    ) {
        let raw = spanned.get_ref();
        let path = format!("discrete[{}]", raw.role.get_ref());
        let role = self.resolve_role(&raw.role, RoleKind::DiscreteInput, &path, seen);
        let signal = self.resolve_signal(map, index, &raw.signal, Direction::FromRig, &path);
        let (Some(role), Some(signal)) = (role, signal) else {
            return;
        };
        if !self.check_one_bit(map, signal, &raw.signal, &path) {
            return;
        }
        map.signals[signal].channel = Some(Channel::Discrete(map.discretes.len()));
        map.discretes.push(DiscreteInput {
            role,
            signal,
            active_low: raw.active_low,
            debounce_ms: raw.debounce_ms.as_ref().map_or(0, |d| *d.get_ref()),
            kind: *raw.kind.get_ref(),
        });
    }

    fn compile_lamp(
        &mut self,
        map: &mut ChannelMap,
        index: &SignalIndex,
        seen: &mut HashMap<RoleId, String>,
        spanned: &Spanned<raw::RawLamp>,
    ) {
        let raw = spanned.get_ref();
        let path = format!("lamp[{}]", raw.quantity.get_ref());
        let quantity = self.resolve_role(&raw.quantity, RoleKind::Indicator, &path, seen);
        let signal = self.resolve_signal(map, index, &raw.signal, Direction::ToRig, &path);
        let (Some(quantity), Some(signal)) = (quantity, signal) else {
            return;
        };
        if !self.check_one_bit(map, signal, &raw.signal, &path) {
            return;
        }
        let label = self.compile_label(raw.label.as_ref(), &path);
        map.signals[signal].channel = Some(Channel::Lamp(map.lamps.len()));
        map.lamps.push(LampOutput {
            quantity,
            signal,
            active_low: raw.active_low,
            neutral: raw.neutral,
            label,
        });
    }

    fn check_one_bit(&mut self, map: &ChannelMap, signal: usize, name: &Spanned<String>, path: &str) -> bool {
        let length = map.signals[signal].codec.layout.length();
        if length != 1 {
            self.report(
                name.span(),
                format!("{path}.signal"),
                format!("a button or lamp needs a 1-bit signal; '{}' has {length} bits", name.get_ref()),
                Some("give the bit its own signal with length = 1".into()),
            );
        }
        length == 1
    }

    fn compile_output(
        &mut self,
        map: &mut ChannelMap,
        index: &SignalIndex,
        seen: &mut HashMap<RoleId, String>,
        spanned: &Spanned<raw::RawOutput>,
        kind: RoleKind,
    ) {
        let raw = spanned.get_ref();
        let path = format!("{}[{}]", kind.table(), raw.quantity.get_ref());
        let quantity = self.resolve_role(&raw.quantity, kind, &path, seen);
        let signal = self.resolve_signal(map, index, &raw.signal, Direction::ToRig, &path);
        let curve =
            self.compile_curve(&spanned.span(), &raw.eng, &raw.raw, &raw.table, ("eng", "raw"), &path);
        self.check_output_limits(raw, kind, &path);
        let label = self.compile_label(raw.label.as_ref(), &path);
        let neutral = self.check_neutral(spanned, curve.as_ref(), &path);
        let (Some(quantity), Some(signal), Some(curve), Some(neutral)) = (quantity, signal, curve, neutral)
        else {
            return;
        };
        self.check_fits_signal(&map.signals[signal], &curve, raw, &path);
        let output = ScaledOutput {
            quantity,
            signal,
            scaling: Conditioning {
                curve,
                invert: raw.invert,
                clamp: raw.clamp.unwrap_or(true),
                deadband: 0.0,
            },
            slew_per_s: raw.slew_per_s.as_ref().map(|s| *s.get_ref()),
            neutral,
            velocity_limit_per_s: raw.velocity_limit_per_s.as_ref().map(|v| *v.get_ref()),
            acceleration_limit_per_s2: raw.acceleration_limit_per_s2.as_ref().map(|a| *a.get_ref()),
            jerk_limit_per_s3: raw.jerk_limit_per_s3.as_ref().map(|j| *j.get_ref()),
            following_error: raw.following_error_limit.as_ref().map(|limit| super::FollowingError {
                limit: *limit.get_ref(),
                for_ms: raw
                    .following_error_ms
                    .as_ref()
                    .map_or(super::DEFAULT_FOLLOWING_ERROR_MS, |m| *m.get_ref()),
            }),
            label,
        };
        if kind == RoleKind::MotionAxis {
            self.check_jerk_window(&output, raw, &path);
        }
        if kind == RoleKind::MotionAxis {
            map.signals[signal].channel = Some(Channel::Axis(map.axes.len()));
            map.axes.push(output);
        } else {
            map.signals[signal].channel = Some(Channel::Output(map.outputs.len()));
            map.outputs.push(output);
        }
    }

    fn check_output_limits(&mut self, raw: &raw::RawOutput, kind: RoleKind, path: &str) {
        if let Some(slew) = &raw.slew_per_s {
            self.check_positive(slew, format!("{path}.slew_per_s"));
        }
        self.check_following_error(raw, kind, path);
        for (limit, key) in [
            (&raw.velocity_limit_per_s, "velocity_limit_per_s"),
            (&raw.acceleration_limit_per_s2, "acceleration_limit_per_s2"),
            (&raw.jerk_limit_per_s3, "jerk_limit_per_s3"),
        ] {
            let Some(limit) = limit else { continue };
            if kind == RoleKind::MotionAxis {
                self.check_positive(limit, format!("{path}.{key}"));
            } else {
                self.report(
                    limit.span(),
                    format!("{path}.{key}"),
                    format!("{key} is for [[motion_axis]] entries"),
                    Some("use slew_per_s to limit a dial".into()),
                );
            }
        }
    }

    /// `following_error_limit` (positive) and `following_error_ms` (with the limit, at least 1)
    /// belong to motion axes.
    fn check_following_error(&mut self, raw: &raw::RawOutput, kind: RoleKind, path: &str) {
        if kind != RoleKind::MotionAxis {
            let spans = [
                raw.following_error_limit.as_ref().map(|l| l.span()),
                raw.following_error_ms.as_ref().map(|m| m.span()),
            ];
            if let Some(span) = spans.into_iter().flatten().next() {
                self.report(
                    span,
                    format!("{path}.following_error_limit"),
                    "a following error is for [[motion_axis]] entries with a motion.actual_* input",
                    None,
                );
            }
            return;
        }
        if let Some(limit) = &raw.following_error_limit {
            self.check_positive(limit, format!("{path}.following_error_limit"));
        }
        match (&raw.following_error_limit, &raw.following_error_ms) {
            (None, Some(ms)) => self.report(
                ms.span(),
                format!("{path}.following_error_ms"),
                "a time without a following_error_limit",
                Some("set following_error_limit too, in engineering units".into()),
            ),
            (_, Some(ms)) => self.check_nonzero(ms, format!("{path}.following_error_ms")),
            _ => {}
        }
    }

    /// The motion base's feedback inputs: an axis's following error needs the input reading it
    /// back; an input reading back an axis needs the axis; the controller's state is a level.
    fn check_motion_feedback(&mut self, raw: Feedback<'_>, map: &ChannelMap) {
        let named = |role: &Spanned<String>, name: &str| role.get_ref() == name;
        for axis in &map.axes {
            let entry =
                raw.motion_axis.iter().find(|e| named(&e.get_ref().quantity, axis.quantity.spec().name));
            let limit = entry.and_then(|e| e.get_ref().following_error_limit.as_ref());
            let (Some(limit), Some(actual)) = (limit, roles::actual_of(axis.quantity)) else { continue };
            if !map.analogs.iter().any(|a| a.role == actual) {
                self.report(
                    limit.span(),
                    format!("motion_axis[{}].following_error_limit", axis.quantity),
                    format!(
                        "the motion base's actual position is not read: no [[analog]] role = \"{actual}\""
                    ),
                    Some(format!(
                        "map the controller's feedback to {actual}, or leave following_error_limit out"
                    )),
                );
            }
        }
        for analog in &map.analogs {
            let Some(axis) = analog.role.spec().name.strip_prefix("motion.actual_") else { continue };
            let axis = format!("motion.{axis}");
            let Some(entry) = raw.analog.iter().find(|e| named(&e.get_ref().role, analog.role.spec().name))
            else {
                continue;
            };
            if !map.axes.iter().any(|a| a.quantity.spec().name == axis) {
                self.report(
                    entry.get_ref().role.span(),
                    format!("analog[{}].role", analog.role),
                    format!("reads back {axis}, which no [[motion_axis]] sends"),
                    Some(format!("add the [[motion_axis]] quantity = \"{axis}\", or map another role")),
                );
            }
        }
        for discrete in &map.discretes {
            let name = discrete.role.spec().name;
            if !matches!(name, "motion.ready" | "motion.fault" | "motion.estop")
                || discrete.kind == raw::DiscreteKind::Level
            {
                continue;
            }
            if let Some(entry) = raw.discrete.iter().find(|e| named(&e.get_ref().role, name)) {
                self.report(
                    entry.get_ref().kind.span(),
                    format!("discrete[{name}].kind"),
                    "the motion controller's state is a level, held while it lasts",
                    Some("kind = \"level\"".into()),
                );
            }
        }
    }

    /// A jerk limit smooths over 2·A/J seconds, half of it delay: refuse one that needs more
    /// than [`MAX_JERK_WINDOW_S`].
    fn check_jerk_window(&mut self, output: &ScaledOutput, raw: &raw::RawOutput, path: &str) {
        let Some(jerk) = &raw.jerk_limit_per_s3 else { return };
        let limits = output.axis_limits();
        let window_s = 2.0 * limits.acceleration / limits.jerk;
        if *jerk.get_ref() > 0.0 && window_s > MAX_JERK_WINDOW_S {
            self.report(
                jerk.span(),
                format!("{path}.jerk_limit_per_s3"),
                format!(
                    "smoothing the acceleration limit {} to this jerk takes {window_s:.3} s, more than {MAX_JERK_WINDOW_S} s",
                    limits.acceleration
                ),
                Some(format!(
                    "use at least {} (2 × acceleration / {MAX_JERK_WINDOW_S} s)",
                    2.0 * limits.acceleration / MAX_JERK_WINDOW_S
                )),
            );
        }
    }

    fn check_neutral(
        &mut self,
        spanned: &Spanned<raw::RawOutput>,
        curve: Option<&Curve>,
        path: &str,
    ) -> Option<f64> {
        let Some(neutral) = &spanned.get_ref().neutral else {
            self.report(
                spanned.span(),
                format!("{path}.neutral"),
                "an output needs a neutral value",
                Some("the value sent while inactive and ramped to on a fault, e.g. neutral = 0.0".into()),
            );
            return None;
        };
        let value = *neutral.get_ref();
        if let Some(curve) = curve {
            let (low, high) = curve.x_range();
            if !(low..=high).contains(&value) {
                self.report(
                    neutral.span(),
                    format!("{path}.neutral"),
                    format!("neutral is outside the engineering range {low}..{high}"),
                    None,
                );
                return None;
            }
        }
        Some(value)
    }

    fn check_fits_signal(&mut self, signal: &Signal, curve: &Curve, raw: &raw::RawOutput, path: &str) {
        let (low, high) = curve.y_range();
        let (min_number, max_number) = signal.codec.layout.integer_range();
        let Scaling { factor, offset } = signal.codec.scaling;
        let (a, b) = (min_number * factor + offset, max_number * factor + offset);
        let (can_low, can_high) = (a.min(b), a.max(b));
        if low < can_low || high > can_high {
            let span =
                raw.raw.as_ref().map(|r| r.span()).or(raw.table.as_ref().map(|t| t.span())).unwrap_or(0..0);
            self.report(
                span.clone(),
                format!("{path}.raw"),
                format!("signal '{}' holds {can_low}..{can_high}, not {low}..{high}", signal.name),
                Some("widen the signal or narrow the raw range".into()),
            );
        }
    }

    fn compile_curve(
        &mut self,
        entry: &Range<usize>,
        x: &Option<Spanned<[f64; 2]>>,
        y: &Option<Spanned<[f64; 2]>>,
        table: &Option<Spanned<Vec<[f64; 2]>>>,
        names: (&'static str, &'static str),
        path: &str,
    ) -> Option<Curve> {
        let (x_name, y_name) = names;
        let built = match (x, y, table) {
            (Some(x), Some(y), None) => Curve::linear(*x.get_ref(), *y.get_ref(), x_name, y_name)
                .map_err(|e| (e, curve_span(&e, x, y, x_name))),
            (None, None, Some(table)) => {
                let points = table.get_ref().iter().map(|p| (p[0], p[1])).collect();
                Curve::table(points, x_name, y_name).map_err(|e| (e, table.span()))
            }
            _ => {
                self.report(
                    entry.clone(),
                    format!("{path}.{x_name}"),
                    format!(
                        "give either {x_name} and {y_name} (two-point linear) or table, not both or neither"
                    ),
                    Some(format!("e.g. {x_name} = [0, 4095] and {y_name} = [-1.0, 1.0]")),
                );
                return None;
            }
        };
        match built {
            Ok(curve) => Some(curve),
            Err((error, span)) => {
                let key = if table.is_some() {
                    "table"
                } else if span == x.as_ref().map_or(0..0, |x| x.span()) {
                    x_name
                } else {
                    y_name
                };
                self.report(span.clone(), format!("{path}.{key}"), error.to_string(), None);
                None
            }
        }
    }

    /// A value inside `range` (its meaning for the hint), reported otherwise.
    pub(super) fn check_within(
        &mut self,
        value: &Spanned<f64>,
        path: &str,
        range: std::ops::RangeInclusive<f64>,
        what: &str,
    ) {
        let v = *value.get_ref();
        if !(v.is_finite() && range.contains(&v)) {
            let message = format!("must be between {} and {}", range.start(), range.end());
            self.report(value.span(), path.to_owned(), message, Some(what.to_owned()));
        }
    }

    fn check_positive(&mut self, value: &Spanned<f64>, path: String) {
        let v = *value.get_ref();
        if !(v.is_finite() && v > 0.0) {
            self.report(value.span(), path, "must be a positive number", None);
        }
    }
}

/// True when signals `a` and `b` are never present together: some multiplexer on both chains
/// selects them at disjoint values.
fn exclusive(signals: &[Signal], a: usize, b: usize) -> bool {
    let chain = |mut at: usize| {
        let mut links = Vec::new();
        while let Some(m) = &signals[at].multiplexed {
            if links.len() > signals.len() {
                break;
            }
            links.push((m.switch, m.ranges.clone()));
            at = m.switch;
        }
        links
    };
    let (left, right) = (chain(a), chain(b));
    left.iter().any(|(switch, ranges)| {
        right.iter().any(|(other, theirs)| {
            switch == other && ranges.iter().all(|&(lo, hi)| theirs.iter().all(|&(l, h)| hi < l || h < lo))
        })
    })
}

/// The longest `label` a dial or lamp may be given, characters.
pub const MAX_LABEL_CHARS: usize = 40;

/// Poses sampled inside the axis box, besides its corners, when finding the box the platform
/// reaches throughout.
const REACHABILITY_SAMPLES: usize = 4096;

/// The `[motion.platform]` keys only rotary actuators use, with where each was given.
fn crank_keys(p: &raw::RawPlatform) -> [(&'static str, Option<Range<usize>>); 6] {
    let at = |v: &Option<Spanned<f64>>| v.as_ref().map(Spanned::span);
    [
        ("crank_length_m", at(&p.crank_length_m)),
        ("rod_length_m", at(&p.rod_length_m)),
        ("crank_angle_max_deg", at(&p.crank_angle_max_deg)),
        ("crank_planes_deg", p.crank_planes_deg.as_ref().map(Spanned::span)),
        ("crank_rate_max_deg_s", at(&p.crank_rate_max_deg_s)),
        ("crank_acceleration_max_deg_s2", at(&p.crank_acceleration_max_deg_s2)),
    ]
}

/// The `[motion.platform]` keys only linear legs use, with where each was given.
fn linear_only_keys(p: &raw::RawPlatform) -> [(&'static str, Option<Range<usize>>); 2] {
    let at = |v: &Option<Spanned<f64>>| v.as_ref().map(Spanned::span);
    [
        ("leg_velocity_max_m_s", at(&p.leg_velocity_max_m_s)),
        ("leg_acceleration_max_m_s2", at(&p.leg_acceleration_max_m_s2)),
    ]
}

fn curve_span(
    error: &crate::codec::CurveError,
    x: &Spanned<[f64; 2]>,
    y: &Spanned<[f64; 2]>,
    x_name: &str,
) -> Range<usize> {
    use crate::codec::CurveError::{Degenerate, Inverted};
    match error {
        Degenerate(axis) | Inverted(axis) if *axis == x_name => x.span(),
        Degenerate(_) | Inverted(_) => y.span(),
        _ => x.span(),
    }
}

fn signal_index(map: &ChannelMap, raw: &[Spanned<raw::RawMessage>]) -> SignalIndex {
    let paths: Vec<String> =
        map.signals.iter().map(|s| format!("{}.{}", map.messages[s.message].name, s.name)).collect();
    let by_path: HashMap<String, usize> = paths.iter().enumerate().map(|(i, p)| (p.clone(), i)).collect();
    let rejected = raw
        .iter()
        .flat_map(|m| {
            let message = m.get_ref().name.get_ref();
            m.get_ref().signal.iter().map(move |s| format!("{message}.{}", s.get_ref().name.get_ref()))
        })
        .filter(|path| !by_path.contains_key(path))
        .collect();
    SignalIndex { by_path, paths, rejected }
}

fn kind_noun(kind: RoleKind) -> &'static str {
    match kind {
        RoleKind::AnalogInput => "analog input role",
        RoleKind::DiscreteInput => "discrete input role",
        RoleKind::Quantity => "output quantity",
        RoleKind::Indicator => "lamp quantity",
        RoleKind::MotionAxis => "motion axis quantity",
    }
}

fn with_article(noun: &str) -> String {
    let article = if noun.starts_with(['a', 'e', 'i', 'o', 'u']) { "an" } else { "a" };
    format!("{article} {noun}")
}
