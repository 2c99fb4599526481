//! Thruster allocation (seed 002's "thruster allocation logic"): the commanded surge and sway
//! force, heave force and yaw moment → a thrust per thruster through the pseudo-inverse of the
//! configuration matrix, computed once. When a thruster would pass its largest thrust, every
//! thrust is scaled by the same factor, so the direction of the commanded force and moment is
//! kept and only its size shrinks. The joystick (X, Y, twist), the Z thumbwheel and the three
//! trim thumbwheels make the command.

use nalgebra::{SMatrix, SVector, Vector3};

/// The degrees of freedom allocated: surge X, sway Y, heave Z (N) and yaw N (N·m).
pub type Wrench = SVector<f64, 4>;

/// Thrusters of an allocation; the SUB 300 has five.
pub const THRUSTERS: usize = 5;

/// Where a thruster sits and which way it pushes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mount {
    /// Position in body axes (x forward, y starboard, z down), m.
    pub position_m: Vector3<f64>,
    /// Unit vector of positive thrust, body axes.
    pub direction: Vector3<f64>,
    /// The largest thrust either way, N.
    pub thrust_max_n: f64,
}

/// A configuration that cannot control all four degrees of freedom.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Uncontrollable;

impl std::fmt::Display for Uncontrollable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the thrusters cannot give every surge, sway, heave and yaw command, or the mass matrix is \
             singular (hint: check [[thruster]] and the masses)"
        )
    }
}

impl std::error::Error for Uncontrollable {}

/// The allocation: the configuration matrix's pseudo-inverse and the thrust limits.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocation {
    configuration: SMatrix<f64, 4, THRUSTERS>,
    inverse: SMatrix<f64, THRUSTERS, 4>,
    thrust_max_n: [f64; THRUSTERS],
}

/// The allocation's answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocated {
    /// Thrust per thruster, N.
    pub thrust_n: [f64; THRUSTERS],
    /// The factor the command was scaled by to respect the limits (1: not at all).
    pub scale: f64,
}

impl Allocation {
    /// The allocation for these mounts; each column of the configuration matrix is what a
    /// thruster's unit thrust gives: (dₓ, d_y, d_z, (r × d)_z).
    pub fn new(mounts: &[Mount; THRUSTERS]) -> Result<Allocation, Uncontrollable> {
        let configuration = SMatrix::<f64, 4, THRUSTERS>::from_fn(|row, column| {
            let Mount { position_m: r, direction: d, .. } = mounts[column];
            match row {
                0..=2 => d[row],
                _ => r.cross(&d)[2],
            }
        });
        let inverse = configuration.pseudo_inverse(1e-12).map_err(|_| Uncontrollable)?;
        if (configuration * inverse - SMatrix::<f64, 4, 4>::identity()).amax() > 1e-9 {
            return Err(Uncontrollable);
        }
        Ok(Allocation { configuration, inverse, thrust_max_n: mounts.map(|m| m.thrust_max_n) })
    }

    /// The thrusts for `command`, scaled down together when one would pass its limit.
    pub fn allocate(&self, command: &Wrench) -> Allocated {
        let thrust = self.inverse * command;
        let over = thrust.iter().zip(&self.thrust_max_n).map(|(t, max)| t.abs() / max).fold(0.0, f64::max);
        let scale = if over > 1.0 { 1.0 / over } else { 1.0 };
        Allocated { thrust_n: std::array::from_fn(|i| thrust[i] * scale), scale }
    }

    /// What a set of thrusts gives: the configuration matrix times the thrusts.
    pub fn wrench(&self, thrust_n: &[f64; THRUSTERS]) -> Wrench {
        self.configuration * SVector::<f64, THRUSTERS>::from_column_slice(thrust_n)
    }
}

/// The pilot's console as fractions of full scale (−1..1): the joystick's X (fore/aft), Y
/// (port/starboard) and twist, the Z thumbwheel (positive down) and the three trim thumbwheels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sticks {
    /// Joystick fore/aft.
    pub x: f64,
    /// Joystick left/right.
    pub y: f64,
    /// Joystick twist (yaw), when the heading control is off.
    pub twist: f64,
    /// Z thumbwheel.
    pub z: f64,
    /// Surge trim.
    pub trim_x: f64,
    /// Sway trim.
    pub trim_y: f64,
    /// Yaw trim.
    pub trim_yaw: f64,
}

/// The command at full deflection of each axis: X, Y, Z (N) and yaw (N·m).
pub type FullScale = [f64; 4];

/// The command the sticks give; trims add to their axis, each axis is held to ±1 of full scale.
/// `yaw_command` (from the heading control, −1..1) replaces the twist when given.
pub fn command(sticks: &Sticks, full_scale: &FullScale, yaw_command: Option<f64>) -> Wrench {
    let axis = |value: f64| if value.is_finite() { value.clamp(-1.0, 1.0) } else { 0.0 };
    let yaw = yaw_command.unwrap_or(sticks.twist + sticks.trim_yaw);
    Wrench::new(
        full_scale[0] * axis(sticks.x + sticks.trim_x),
        full_scale[1] * axis(sticks.y + sticks.trim_y),
        full_scale[2] * axis(sticks.z),
        full_scale[3] * axis(yaw),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sub300() -> [Mount; THRUSTERS] {
        crate::vehicle::sub300().mounts
    }

    #[test]
    fn the_allocated_thrusts_give_the_commanded_force_and_moment() {
        let allocation = Allocation::new(&sub300()).unwrap();
        for command in [
            Wrench::new(300.0, 0.0, 0.0, 0.0),
            Wrench::new(-100.0, 250.0, 150.0, 80.0),
            Wrench::new(0.0, 0.0, -400.0, -120.0),
        ] {
            let allocated = allocation.allocate(&command);
            assert_eq!(allocated.scale, 1.0, "within the limits");
            let got = allocation.wrench(&allocated.thrust_n);
            assert!((got - command).amax() < 1e-9, "{command} → {got}");
        }
    }

    #[test]
    fn saturation_keeps_the_direction_of_the_command() {
        let allocation = Allocation::new(&sub300()).unwrap();
        let command = Wrench::new(4000.0, 3000.0, 0.0, 800.0);
        let allocated = allocation.allocate(&command);
        assert!(allocated.scale < 1.0, "{allocated:?}");
        let largest = allocated.thrust_n.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        assert!((largest - 1400.0).abs() < 1e-9, "one thruster at its limit: {allocated:?}");
        let got = allocation.wrench(&allocated.thrust_n);
        assert!((got - command * allocated.scale).amax() < 1e-9, "the same direction, shorter: {got}");
    }

    #[test]
    fn a_configuration_without_a_vertical_thruster_is_refused() {
        let mut mounts = sub300();
        mounts[4].direction = Vector3::new(1.0, 0.0, 0.0);
        assert_eq!(Allocation::new(&mounts), Err(Uncontrollable));
    }

    #[test]
    fn the_sticks_and_trims_make_the_command() {
        let full = [500.0, 400.0, 300.0, 150.0];
        let sticks =
            Sticks { x: 0.5, trim_x: 0.2, y: -1.0, trim_y: -0.5, z: 0.25, twist: 0.4, trim_yaw: 0.1 };
        assert_eq!(command(&sticks, &full, None), Wrench::new(350.0, -400.0, 75.0, 75.0));
        assert_eq!(
            command(&sticks, &full, Some(-0.2)),
            Wrench::new(350.0, -400.0, 75.0, -30.0),
            "the heading control's yaw"
        );
        let broken = Sticks { x: f64::NAN, ..sticks };
        assert_eq!(command(&broken, &full, None)[0], 0.0, "a non-finite axis commands nothing");
    }
}
