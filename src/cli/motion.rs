//! `hilbridge motion check|response`: the motion platform's workspace against the configured
//! axis ranges, and the washout's response to a step or pulse, printed and plotted.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};

use super::number;
use hilbridge::chart::{self, Channel};
use hilbridge::cueing::{Actuator, Envelope, Limit, Platform, Pose, Washout, WashoutParams};
use hilbridge::profile::{ChannelMap, POSE_AXES};
use hilbridge::sim::Cues;

const G: f64 = 9.80665;
const AXES: [&str; 6] = ["surge", "sway", "heave", "roll", "pitch", "yaw"];
const UNITS: [&str; 6] = ["m", "m", "m", "deg", "deg", "deg"];
const INPUT_UNITS: [&str; 6] = ["m/s²", "m/s²", "m/s²", "deg/s", "deg/s", "deg/s"];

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
/// sway, heave) or angular rate (deg/s, roll, pitch, yaw), and beside it what the platform does
/// with it: the same poses through the safety envelope (axis ranges, the reachable box, the
/// axes' rate, acceleration and jerk limits), as the rig would move them. A washout pose beyond
/// an axis's range is warned of, naming the axis and by how much.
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
    let (axis, value) = parse_step(step)?;
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 3600.0) {
        bail!("--duration-s {duration_s} is outside (0, 3600]");
    }
    let run = simulate_response(&map, axis, value, pulse_s, duration_s);
    let what = if pulse_s.is_some() { "pulse" } else { "step" };
    print_response(&map, &run, what, axis, value, duration_s)?;
    warn_beyond_axes(&map, &run);
    if let Some(svg) = svg {
        chart_response(svg, &run, what, axis, value)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// `AXIS=VALUE` as the axis index and a finite value.
fn parse_step(step: &str) -> Result<(usize, f64)> {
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
    Ok((axis, value))
}

/// One response run: the times, the input, the washout's pose and, for a profile with a
/// `[motion]` section, the platform's.
struct ResponseRun {
    dt: f64,
    time: Vec<f64>,
    input: Vec<f64>,
    washout: [Vec<f64>; 6],
    platform: Option<[Vec<f64>; 6]>,
}

fn simulate_response(
    map: &ChannelMap,
    axis: usize,
    value: f64,
    pulse_s: Option<f64>,
    duration_s: f64,
) -> ResponseRun {
    let dt = 1.0 / map.rate_hz.unwrap_or(100.0);
    let params = map.motion.as_ref().map_or_else(WashoutParams::default, |m| m.washout);
    let mut washout = Washout::new(params, dt);
    let mut envelope = map.motion.as_ref().map(|m| Envelope::new(m.envelope_limits, m.platform, dt));
    let rest = Cues { specific_force: [0.0, 0.0, -G], angular_velocity: [0.0; 3], euler: [0.0; 3] };
    washout.reset(&rest);
    let stepped = stepped_cues(rest, axis, value);
    let steps = (duration_s / dt).round() as usize;
    let mut run = ResponseRun {
        dt,
        time: Vec::with_capacity(steps),
        input: Vec::with_capacity(steps),
        washout: Default::default(),
        platform: envelope.as_ref().map(|_| Default::default()),
    };
    for k in 1..=steps {
        let t = k as f64 * dt;
        let on = pulse_s.is_none_or(|p| t <= p);
        let pose = washout.step(if on { &stepped } else { &rest }, dt, false);
        run.time.push(t);
        run.input.push(if on { value } else { 0.0 });
        push_pose(&mut run.washout, &pose);
        if let (Some(envelope), Some(platform)) = (envelope.as_mut(), run.platform.as_mut()) {
            push_pose(platform, &envelope.step(&pose, dt, false));
        }
    }
    run
}

fn push_pose(series: &mut [Vec<f64>; 6], pose: &Pose) {
    for (series, v) in series.iter_mut().zip(pose) {
        series.push(*v);
    }
}

/// The largest magnitude of `series` and when, and its last value.
fn peak_and_final(series: &[f64], time: &[f64]) -> (f64, f64, f64) {
    let (peak_at, peak) = series
        .iter()
        .enumerate()
        .max_by(|x, y| x.1.abs().total_cmp(&y.1.abs()))
        .map_or((0.0, 0.0), |(i, v)| (time[i], *v));
    (peak, peak_at, *series.last().unwrap_or(&0.0))
}

fn print_response(
    map: &ChannelMap,
    run: &ResponseRun,
    what: &str,
    axis: usize,
    value: f64,
    duration_s: f64,
) -> Result<()> {
    out!(
        "washout response to a {what} of {} = {} {} ({} s at {} Hz):",
        AXES[axis],
        number(value),
        INPUT_UNITS[axis],
        number(duration_s),
        number(1.0 / run.dt)
    )?;
    for a in 0..6 {
        let (peak, peak_at, last) = peak_and_final(&run.washout[a], &run.time);
        let washout = format!(
            "  {:<5} peak {} {} at {} s, final {} {}",
            AXES[a],
            number(peak),
            UNITS[a],
            number(peak_at),
            number(last),
            UNITS[a]
        );
        match &run.platform {
            Some(platform) => {
                let (peak, peak_at, last) = peak_and_final(&platform[a], &run.time);
                out!(
                    "{washout}; platform peak {} {} at {} s, final {} {}",
                    number(peak),
                    UNITS[a],
                    number(peak_at),
                    number(last),
                    UNITS[a]
                )?;
            }
            None => out!("{washout}")?,
        }
    }
    if run.platform.is_none() {
        out!("  ({} has no [motion] section: the rig moves no axes with this washout)", map.source)?;
    }
    Ok(())
}

/// A warning on stderr for every axis whose washout pose leaves the range the envelope holds
/// it to (the configured range, shrunk to the box the platform reaches throughout).
fn warn_beyond_axes(map: &ChannelMap, run: &ResponseRun) {
    let Some(motion) = &map.motion else { return };
    for (a, limits) in motion.envelope_limits.iter().enumerate() {
        let (peak, peak_at, _) = peak_and_final(&run.washout[a], &run.time);
        if peak >= limits.low && peak <= limits.high {
            continue;
        }
        let bound = if peak > limits.high { limits.high } else { limits.low };
        let configured = map.pose_limits()[a];
        let range = if motion.reachable_fraction < 1.0 {
            format!(
                "the range the platform reaches throughout, {}..{} {} ({:.1} % of the configured {}..{})",
                number(limits.low),
                number(limits.high),
                UNITS[a],
                motion.reachable_fraction * 100.0,
                number(configured.low),
                number(configured.high)
            )
        } else {
            format!("its range {}..{} {}", number(limits.low), number(limits.high), UNITS[a])
        };
        eprintln!(
            "warning: the washout moves {} to {} {} at {} s, beyond {range}: the platform stops at {} {} \
             (hint: lower this axis's gain in [motion] gains, or the step)",
            AXES[a],
            number(peak),
            UNITS[a],
            number(peak_at),
            number(bound),
            UNITS[a]
        );
    }
}

fn chart_response(svg: &Path, run: &ResponseRun, what: &str, axis: usize, value: f64) -> Result<()> {
    let platform_names: [String; 6] = POSE_AXES.map(|name| format!("{name} (platform)"));
    let mut channels = vec![Channel { name: "input", unit: INPUT_UNITS[axis], samples: &run.input }];
    for a in 0..6 {
        channels.push(Channel { name: POSE_AXES[a], unit: UNITS[a], samples: &run.washout[a] });
        if let Some(platform) = &run.platform {
            channels.push(Channel { name: &platform_names[a], unit: UNITS[a], samples: &platform[a] });
        }
    }
    let title = format!("washout and platform: {what} of {} = {}", AXES[axis], number(value));
    let format = chart::Format::of(svg).with_context(|| {
        format!(
            "{}: charts are written as SVG or PNG (hint: -o response.svg or -o response.png)",
            svg.display()
        )
    })?;
    super::output::write_file(svg, &chart::strip_chart(format, &title, &run.time, &channels)?)
}

fn stepped_cues(rest: Cues, axis: usize, value: f64) -> Cues {
    let mut cues = rest;
    match axis {
        0..=2 => cues.specific_force[axis] += value,
        _ => cues.angular_velocity[axis - 3] = value.to_radians(),
    }
    cues
}
