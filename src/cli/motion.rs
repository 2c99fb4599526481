//! `hilbridge motion check|response`: the motion platform's workspace against the configured
//! axis ranges, and the washout's response to a step or pulse, printed and plotted.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};

use super::number;
use hilbridge::chart::{self, Channel};
use hilbridge::cueing::{Actuator, Limit, Platform, Pose, Washout, WashoutParams};
use hilbridge::profile::{ChannelMap, POSE_AXES};
use hilbridge::sim::Cues;

const G: f64 = 9.80665;
const AXES: [&str; 6] = ["surge", "sway", "heave", "roll", "pitch", "yaw"];
const UNITS: [&str; 6] = ["m", "m", "m", "deg", "deg", "deg"];

fn platform_of(map: &ChannelMap) -> Result<Platform> {
    map.motion.as_ref().and_then(|m| m.platform).with_context(|| {
        format!(
            "{} has no [motion.platform] (hint: describe the hexapod there; see hw-profiles/README.md)",
            map.source
        )
    })
}

/// Workspace: each axis alone swept to where the platform stops it, then 100,000 random
/// combined poses inside the configured ranges.
pub(super) fn check(path: &Path) -> Result<ExitCode> {
    let map = super::map::load(path)?;
    let platform = platform_of(&map)?;
    let limits = map.pose_limits();
    out!("motion workspace of {}:", map.source)?;
    for axis in 0..6 {
        let reach = |direction: f64| {
            let step = (limits[axis].high - limits[axis].low).max(1e-9) / 200.0;
            let mut pose: Pose = limits.map(|l| l.neutral);
            for _ in 0..2000 {
                pose[axis] += direction * step;
                if let Some(limit) = platform.check(&pose) {
                    return (pose[axis] - direction * step, Some(limit));
                }
            }
            (pose[axis], None)
        };
        let ((low, low_limit), (high, high_limit)) = (reach(-1.0), reach(1.0));
        let fits = low <= limits[axis].low && high >= limits[axis].high;
        out!(
            "  {:<5} configured {}..{} {}, reachable {}..{} ({}){}",
            AXES[axis],
            number(limits[axis].low),
            number(limits[axis].high),
            UNITS[axis],
            number((low * 1e4).round() / 1e4),
            number((high * 1e4).round() / 1e4),
            [low_limit, high_limit].iter().flatten().map(describe).collect::<Vec<_>>().join(", "),
            if fits { "" } else { "  ← the configured range is NOT all reachable" }
        )?;
    }
    let speeds = limits.map(|l| l.velocity);
    let neutral = limits.map(|l| l.neutral);
    let bound = platform.actuator_motion(&neutral, &speeds, &limits.map(|l| l.acceleration)).speed;
    let (what, unit) = match platform.actuator {
        Actuator::Linear => ("leg speed", "m/s"),
        Actuator::Rotary(_) => ("crank rate", "deg/s"),
    };
    let limit = platform
        .actuator_speed_max
        .map_or(format!("no {what} limit given"), |v| format!("limit {} {unit}", number(v)));
    out!(
        "  {what} at the axes' velocity limits, at neutral: up to {} {unit} ({limit})",
        number((bound * 1000.0).round() / 1000.0)
    )?;
    let positions = platform.actuator_positions(&neutral);
    out!(
        "  actuators at neutral: {} {}",
        positions.iter().map(|p| number((p * 1e4).round() / 1e4)).collect::<Vec<_>>().join(", "),
        if unit == "m/s" { "m of extension" } else { "deg of crank" }
    )?;
    let (mut reachable, mut limiting) = (0u32, std::collections::BTreeMap::<String, u32>::new());
    const SAMPLES: u32 = 100_000;
    for pose in hilbridge::cueing::box_samples(&limits, SAMPLES as usize, 0x9E37_79B9_7F4A_7C15) {
        match platform.check(&pose) {
            None => reachable += 1,
            Some(limit) => *limiting.entry(describe(&limit)).or_default() += 1,
        }
    }
    out!(
        "  {SAMPLES} random combined poses in the configured ranges: {:.3} % reachable",
        f64::from(reachable) * 100.0 / f64::from(SAMPLES)
    )?;
    let fraction = map.motion.as_ref().map_or(1.0, |m| m.reachable_fraction);
    out!(
        "  reachable throughout: {:.1} % of each configured range about neutral (the envelope holds targets inside that box)",
        fraction * 100.0
    )?;
    let mut limits_seen: Vec<(String, u32)> = limiting.into_iter().collect();
    limits_seen.sort_by_key(|seen| std::cmp::Reverse(seen.1));
    for (limit, count) in limits_seen.iter().take(6) {
        out!("    limited by {limit}: {count}")?;
    }
    Ok(ExitCode::SUCCESS)
}

fn describe(limit: &Limit) -> String {
    match limit {
        Limit::TooShort { leg } => format!("leg {} at its minimum", leg + 1),
        Limit::TooLong { leg } => format!("leg {} at its maximum", leg + 1),
        Limit::JointAngle { leg } => format!("leg {} base joint angle", leg + 1),
        Limit::PlatformJointAngle { leg } => format!("leg {} platform joint angle", leg + 1),
        Limit::CrankReach { leg } => format!("crank {} out of reach", leg + 1),
        Limit::CrankAngle { leg } => format!("crank {} at its angle limit", leg + 1),
        Limit::NotFinite => "not finite".to_owned(),
    }
}

/// The washout's response to a step (or a pulse of `pulse_s`) of specific force (m/s², surge,
/// sway, heave) or angular rate (deg/s, roll, pitch, yaw).
pub(super) fn response(
    path: &Path,
    step: &str,
    pulse_s: Option<f64>,
    duration_s: f64,
    svg: Option<&Path>,
    force: bool,
) -> Result<ExitCode> {
    super::output::check(&[path], &svg.into_iter().collect::<Vec<_>>(), force)?;
    let map = super::map::load(path)?;
    let (name, value) = step
        .split_once('=')
        .with_context(|| format!("--step '{step}' is not AXIS=VALUE (hint: surge=1.0)"))?;
    let axis = AXES
        .iter()
        .position(|a| *a == name)
        .with_context(|| format!("--step {name}: no such axis (hint: {})", AXES.join(", ")))?;
    let value: f64 = value
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .with_context(|| format!("--step {name}={value}: not a number"))?;
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 3600.0) {
        bail!("--duration-s {duration_s} is outside (0, 3600]");
    }
    let dt = 1.0 / map.rate_hz.unwrap_or(100.0);
    let params = map.motion.as_ref().map_or_else(WashoutParams::default, |m| m.washout);
    let mut washout = Washout::new(params, dt);
    let rest = Cues { specific_force: [0.0, 0.0, -G], angular_velocity: [0.0; 3], euler: [0.0; 3] };
    washout.reset(&rest);
    let stepped = stepped_cues(rest, axis, value);
    let steps = (duration_s / dt).round() as usize;
    let (mut time, mut input) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
    let mut outputs: [Vec<f64>; 6] = Default::default();
    for k in 1..=steps {
        let t = k as f64 * dt;
        let on = pulse_s.is_none_or(|p| t <= p);
        let pose = washout.step(if on { &stepped } else { &rest }, dt, false);
        time.push(t);
        input.push(if on { value } else { 0.0 });
        for (series, v) in outputs.iter_mut().zip(pose) {
            series.push(v);
        }
    }
    let what = if pulse_s.is_some() { "pulse" } else { "step" };
    out!(
        "washout response to a {what} of {name} = {} {} ({} s at {} Hz):",
        number(value),
        if axis < 3 { "m/s²" } else { "deg/s" },
        number(duration_s),
        number(1.0 / dt)
    )?;
    for (a, series) in outputs.iter().enumerate() {
        let (peak_at, peak) = series
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.abs().total_cmp(&y.1.abs()))
            .map(|(i, v)| (time[i], *v))
            .unwrap_or((0.0, 0.0));
        out!(
            "  {:<5} peak {} {} at {} s, final {} {}",
            AXES[a],
            number(peak),
            UNITS[a],
            number(peak_at),
            number(*series.last().unwrap_or(&0.0)),
            UNITS[a]
        )?;
    }
    if let Some(svg) = svg {
        let input_unit = if axis < 3 { "m/s²" } else { "deg/s" };
        let mut channels = vec![Channel { name: "input", unit: input_unit, samples: &input }];
        channels.extend(outputs.iter().enumerate().map(|(a, s)| Channel {
            name: POSE_AXES[a],
            unit: UNITS[a],
            samples: s,
        }));
        let title = format!("washout: {what} of {name} = {}", number(value));
        let format = chart::Format::of(svg).with_context(|| {
            format!(
                "{}: charts are written as SVG or PNG (hint: -o response.svg or -o response.png)",
                svg.display()
            )
        })?;
        super::output::write_file(svg, &chart::strip_chart(format, &title, &time, &channels)?)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn stepped_cues(rest: Cues, axis: usize, value: f64) -> Cues {
    let mut cues = rest;
    match axis {
        0..=2 => cues.specific_force[axis] += value,
        _ => cues.angular_velocity[axis - 3] = value.to_radians(),
    }
    cues
}
