//! The safety envelope cannot be broken: 10,000 random input sequences (steps, spikes, NaN,
//! huge values, freeze flips, arm and disarm at any moment) through the washout and the envelope
//! never leave an axis's range, never exceed its velocity, acceleration or jerk limit (measured
//! as finite differences of the positions sent), never give NaN, never ask the hexapod for
//! an unreachable pose, and never accelerate a leg beyond the bound the profile check uses.

use hilbridge::cueing::{AxisLimits, Envelope, Platform, Washout, WashoutParams};
use hilbridge::sim::Cues;

const G: f64 = 9.80665;
const H: f64 = 0.01;

fn limits() -> [AxisLimits; 6] {
    let linear = |range: f64, velocity: f64| AxisLimits {
        low: -range,
        high: range,
        neutral: 0.0,
        velocity,
        acceleration: 4.0,
        jerk: 80.0,
    };
    let angular = AxisLimits {
        low: -20.0,
        high: 20.0,
        neutral: 0.0,
        velocity: 30.0,
        acceleration: 200.0,
        jerk: 4000.0,
    };
    [linear(0.24, 0.5), linear(0.24, 0.5), linear(0.17, 0.3), angular, angular, angular]
}

struct Random(u64);

impl Random {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn value(&mut self) -> f64 {
        match (self.unit() * 20.0) as u32 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => -1e12,
            3 => 1e6 * (self.unit() - 0.5),
            _ => 20.0 * (self.unit() - 0.5),
        }
    }

    fn cues(&mut self) -> Cues {
        Cues {
            specific_force: [self.value(), self.value(), -G + self.value()],
            angular_velocity: [self.value() * 0.1, self.value() * 0.1, self.value() * 0.1],
            euler: [self.value() * 0.05, self.value() * 0.05, self.value()],
        }
    }
}

/// A hexapod whose stroke and joints (80°, at the base and at the platform) cover the whole box
/// of the axis ranges (checked below), so that axes moving independently within their limits can
/// never leave its workspace.
fn roomy_platform() -> Platform {
    let platform = Platform::symmetric(1.5, 1.0, 20.0, 1.6, (1.0, 2.9), 80.0);
    Platform { actuator_speed_max: Some(1.75), ..platform }
}

#[test]
fn the_roomy_platform_reaches_every_pose_of_the_axis_box() {
    let (limits, platform) = (limits(), roomy_platform());
    let (speeds, accelerations) = (limits.map(|l| l.velocity), limits.map(|l| l.acceleration));
    assert!(
        platform.actuator_motion(&[0.0; 6], &speeds, &accelerations).speed < 1.75,
        "the axis velocities keep the legs below 1.75 m/s"
    );
    for pose in hilbridge::cueing::box_corners(&limits) {
        assert_eq!(platform.check(&pose), None, "corner {pose:?}");
    }
    let mut random = Random(7);
    for _ in 0..100_000 {
        let pose: [f64; 6] =
            std::array::from_fn(|a| limits[a].low + random.unit() * (limits[a].high - limits[a].low));
        assert_eq!(platform.check(&pose), None, "{pose:?}");
    }
}

#[test]
fn an_unreachable_pose_is_scaled_back_without_shrinking_the_axes_that_were_fine() {
    let tight = Platform::symmetric(1.5, 1.0, 20.0, 1.6, (1.3, 2.2), 60.0);
    let mut envelope = Envelope::new(limits(), Some(tight), H);
    let wanted = [0.02, 0.0, 0.0, -20.0, 20.0, 3.0];
    assert!(tight.check(&wanted).is_some(), "the test pose must be out of reach");
    let mut target = [0.0; 6];
    for _ in 0..3 {
        target = envelope.target(&wanted);
    }
    assert_eq!(tight.check(&target), None, "scaled into reach: {target:?}");
    assert_eq!(
        (target[0], target[1], target[2], target[5]),
        (0.02, 0.0, 0.0, 3.0),
        "fine axes untouched: {target:?}"
    );
    assert!(
        target[3] > -20.0 && target[4] < 20.0 && target[3] < -10.0 && target[4] > 10.0,
        "roll and pitch scaled back: {target:?}"
    );
}

#[test]
fn ten_thousand_random_sequences_never_break_the_envelope() {
    let limits = limits();
    let platform = roomy_platform();
    let mut random = Random(0x9E37_79B9_7F4A_7C15);
    let mut faults = 0;
    let (speeds, accelerations) = (limits.map(|l| l.velocity), limits.map(|l| l.acceleration));
    let leg_acceleration_bound = hilbridge::cueing::box_corners(&limits)
        .chain(hilbridge::cueing::box_samples(&limits, 512, 3))
        .map(|pose| platform.actuator_motion(&pose, &speeds, &accelerations).acceleration)
        .fold(0.0, f64::max);
    let mut worst_leg_acceleration = 0.0f64;
    for sequence in 0..10_000 {
        let mut washout = Washout::new(WashoutParams::default(), H);
        let mut envelope = Envelope::new(limits, Some(platform), H);
        let (mut cues, mut frozen, mut parked) = (random.cues(), false, random.unit() < 0.5);
        let mut sent: [[f64; 4]; 6] = [[0.0; 4]; 6];
        let mut legs = [platform.actuator_positions(&[0.0; 6]); 3];
        for step in 0..150 {
            match (random.unit() * 10.0) as u32 {
                0 => cues = random.cues(),
                1 => frozen = !frozen,
                2 => parked = !parked,
                3 => washout.reset(&cues),
                _ => {}
            }
            let spike = random.unit() < 0.05;
            let input = if spike { random.cues() } else { cues };
            let dt = if random.unit() < 0.01 { 5.0 } else { H };
            let pose = washout.step(&input, dt, frozen);
            let out = envelope.step(&pose, H, parked);
            for axis in 0..6 {
                let (l, x) = (&limits[axis], &mut sent[axis]);
                *x = [x[1], x[2], x[3], out[axis]];
                let context = || format!("sequence {sequence} step {step} axis {axis}: {x:?}");
                let velocity = (x[3] - x[2]) / H;
                let acceleration = (x[3] - 2.0 * x[2] + x[1]) / (H * H);
                let jerk = (x[3] - 3.0 * x[2] + 3.0 * x[1] - x[0]) / (H * H * H);
                let within = |value: f64, limit: f64| value.abs() <= limit * (1.0 + 1e-6) + 1e-6;
                assert!(out[axis].is_finite(), "{}", context());
                assert!(out[axis] >= l.low && out[axis] <= l.high, "position {}", context());
                assert!(within(velocity, l.velocity), "velocity {velocity} {}", context());
                assert!(within(acceleration, l.acceleration), "acceleration {acceleration} {}", context());
                assert!(within(jerk, l.jerk), "jerk {jerk} {}", context());
            }
            assert_eq!(
                platform.check(&out),
                None,
                "unreachable output in sequence {sequence} step {step}: {out:?}"
            );
            legs = [legs[1], legs[2], platform.actuator_positions(&out)];
            let [before, previous, now] = legs;
            for ((a, b), c) in before.iter().zip(previous).zip(now) {
                worst_leg_acceleration = worst_leg_acceleration.max(((c - 2.0 * b + a) / (H * H)).abs());
            }
        }
        faults += usize::from(envelope.fault());
        assert_eq!(envelope.leg_speed_exceeded(), 0, "a leg outran 1.75 m/s in sequence {sequence}");
    }
    assert!(faults > 0, "NaN inputs were seen and flagged");
    assert!(
        worst_leg_acceleration <= leg_acceleration_bound * 1.1,
        "leg acceleration {worst_leg_acceleration} m/s² against the bound {leg_acceleration_bound} m/s²"
    );
}

/// The rotary seat of `fixtures/rotary-seat.toml`: pose axes in, six crank angles out.
#[test]
fn the_rotary_seat_sends_crank_angles_that_put_every_rod_on_its_joint() {
    use hilbridge::cueing::Actuator;
    use hilbridge::cycle::outputs::{Drive, OutputImage};
    use hilbridge::cycle::sources::{Source, Sources};
    let map = hilbridge::profile::ChannelMap::load(&crate::repo_path("vcan-tests/fixtures/rotary-seat.toml"))
        .unwrap();
    let platform = map.motion.as_ref().and_then(|m| m.platform).unwrap();
    let Actuator::Rotary(crank) = platform.actuator else { panic!("the seat has cranks") };
    let axis_of = |name: &str| map.axes.iter().position(|a| a.quantity.spec().name == name).unwrap();
    let cranks: Vec<usize> = (1..=6).map(|i| axis_of(&format!("motion.actuator_{i}"))).collect();
    let mut image = OutputImage::new(&map, H);
    let sources = Sources::pose_only(&map);
    let target = |source: Source| match source {
        Source::Pose(4) => Some(4.0),
        Source::Pose(2) => Some(0.01),
        Source::Pose(1) => Some(-0.015),
        _ => None,
    };
    for _ in 0..200 {
        image.update(&map, H, Drive { level: 1.0, hold: false, park: false }, &sources, target, |_| None);
    }
    let pose = [0.0, -0.015, 0.01, 0.0, 4.0, 0.0];
    assert_eq!(image.axis(axis_of("motion.pitch")).position, 4.0, "the pose axes arrived");
    let legs = platform.leg_vectors(&pose);
    for (leg, &axis) in cranks.iter().enumerate() {
        let alpha = image.axis(axis).position.to_radians();
        let beta = crank.planes_deg[leg].to_radians();
        let tip = crank.arm_m
            * nalgebra::Vector3::new(alpha.cos() * beta.cos(), alpha.cos() * beta.sin(), -alpha.sin());
        let rod = (legs[leg] - tip).norm();
        assert!((rod - crank.rod_m).abs() < 1e-12, "crank {}: rod {rod} m", leg + 1);
        assert!(alpha.to_degrees().abs() > 0.5, "crank {} turned: {alpha}", leg + 1);
    }
    let frame = map.messages.iter().position(|m| m.name == "cranks_a").unwrap();
    let mut sent = Vec::new();
    image.encode_all(&map, |_, _, f| sent.push(*f));
    let cranks_a = sent.iter().find(|f| f.id() == map.messages[frame].id).unwrap();
    let counts = i16::from_le_bytes([cranks_a.data()[0], cranks_a.data()[1]]);
    assert_eq!(f64::from(counts), (image.axis(cranks[0]).position * 100.0).round(), "crank 1 in 0.01 deg");
}

/// The rotary seat reaches only 90 % of its configured axis box; the envelope holds targets to
/// the box it reaches throughout (56.8 % of each range), so under the same abuse as above no
/// pose it sends, on the way or at rest, is out of the cranks' reach.
#[test]
fn a_platform_that_misses_part_of_the_axis_box_is_never_sent_an_unreachable_pose() {
    let map = hilbridge::profile::ChannelMap::load(&crate::repo_path("vcan-tests/fixtures/rotary-seat.toml"))
        .unwrap();
    let motion = map.motion.as_ref().unwrap();
    let platform = motion.platform.unwrap();
    assert!(
        motion.reachable_fraction > 0.5 && motion.reachable_fraction < 0.6,
        "{}",
        motion.reachable_fraction
    );
    assert!(
        hilbridge::cueing::box_corners(&map.pose_limits()).any(|pose| platform.check(&pose).is_some()),
        "the configured box is not all reachable"
    );
    let mut random = Random(0xD1B5_4A32_D192_ED03);
    for sequence in 0..2_000 {
        let mut washout = Washout::new(WashoutParams::default(), H);
        let mut envelope = Envelope::new(motion.envelope_limits, Some(platform), H);
        let (mut cues, mut parked) = (random.cues(), false);
        for step in 0..150 {
            match (random.unit() * 10.0) as u32 {
                0 => cues = random.cues(),
                1 => parked = !parked,
                _ => {}
            }
            let pose = washout.step(&cues, H, false);
            let out = envelope.step(&pose, H, parked);
            assert_eq!(platform.check(&out), None, "sequence {sequence} step {step}: {out:?}");
        }
    }
}
