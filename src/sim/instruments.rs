//! What the instruments and the motion system are driven from (SMI and the cues for CCM):
//! the seeds' 14 maneuvering instruments and 5 ballast/trim indicators in their units, and the
//! specific force and angular velocity at the cab reference point.

use nalgebra::{Matrix3, Vector3, Vector6};

/// The 14 maneuvering instruments (seed 000), in the seeds' units.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Instruments {
    /// Depth of the top of the hull, ft (0 surfaced).
    pub depth_ft: f64,
    /// Depth rate, ft/min, positive descending.
    pub depth_rate_ft_min: f64,
    /// Fathometer: altitude of the keel above the bottom, ft.
    pub fathometer_ft: f64,
    /// Gyro compass heading, 0..360°.
    pub heading_deg: f64,
    /// Speed over the bottom (horizontal), kn.
    pub speed_over_bottom_kn: f64,
    /// Speed through the water, kn.
    pub speed_through_water_kn: f64,
    /// Main thruster speed, kn.
    pub main_thruster_speed_kn: f64,
    /// Side (athwartship) thruster speed, kn.
    pub side_thruster_speed_kn: f64,
    /// Auxiliary thruster speed (the larger of the two), kn.
    pub aux_thruster_speed_kn: f64,
    /// Rudder angle, degrees.
    pub rudder_angle_deg: f64,
    /// Stern angle, degrees.
    pub stern_angle_deg: f64,
    /// Bow angle, degrees.
    pub bow_angle_deg: f64,
    /// Pitch angle, degrees.
    pub pitch_deg: f64,
    /// Roll angle, degrees.
    pub roll_deg: f64,
    /// Ballast/trim indicators: main ballast, variable ballast, drop weight, trim pitch, trim roll.
    pub indicators: [bool; 5],
}

impl Instruments {
    /// The instruments by the names of their output quantities (`instrument.depth`...),
    /// so the runtime can route them without knowing this struct.
    pub fn by_quantity(&self, quantity: &str) -> Option<f64> {
        let value = match quantity {
            "instrument.depth" => self.depth_ft,
            "instrument.depth_rate" => self.depth_rate_ft_min,
            "instrument.fathometer" => self.fathometer_ft,
            "instrument.heading" => self.heading_deg,
            "instrument.speed_over_bottom" => self.speed_over_bottom_kn,
            "instrument.speed_through_water" => self.speed_through_water_kn,
            "instrument.main_thruster_speed" => self.main_thruster_speed_kn,
            "instrument.side_thruster_speed" => self.side_thruster_speed_kn,
            "instrument.aux_thruster_speed" => self.aux_thruster_speed_kn,
            "instrument.rudder_angle" => self.rudder_angle_deg,
            "instrument.stern_angle" => self.stern_angle_deg,
            "instrument.bow_angle" => self.bow_angle_deg,
            "instrument.pitch" => self.pitch_deg,
            "instrument.roll" => self.roll_deg,
            _ => return self.indicator(quantity).map(f64::from),
        };
        Some(value)
    }

    fn indicator(&self, quantity: &str) -> Option<u8> {
        let names = [
            "indicator.main_ballast",
            "indicator.variable_ballast",
            "indicator.drop_weight",
            "indicator.trim_pitch",
            "indicator.trim_roll",
        ];
        names.iter().position(|n| *n == quantity).map(|i| u8::from(self.indicators[i]))
    }
}

/// The motion cues at the cab reference point, body axes (x forward, y starboard, z down).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cues {
    /// Specific force (acceleration minus gravity), m/s²; at rest it is (0, 0, −g).
    pub specific_force: [f64; 3],
    /// Angular velocity p, q, r, rad/s.
    pub angular_velocity: [f64; 3],
    /// Roll, pitch, yaw, rad.
    pub euler: [f64; 3],
}

impl Cues {
    /// The cues felt at `point` (body axes, m from the CG) of a rigid body at attitude and
    /// velocity `eta`, `nu` whose ν̇ is `nu_dot`, under `gravity` (m/s²): the point's
    /// acceleration v̇ + ω̇ × r + ω × (v + ω × r) less gravity in body axes.
    pub fn at_point(
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        nu_dot: &Vector6<f64>,
        point: &Vector3<f64>,
        gravity: f64,
    ) -> Cues {
        let linear: Vector3<f64> = nu.fixed_rows::<3>(0).into();
        let omega: Vector3<f64> = nu.fixed_rows::<3>(3).into();
        let linear_rate: Vector3<f64> = nu_dot.fixed_rows::<3>(0).into();
        let angular_rate: Vector3<f64> = nu_dot.fixed_rows::<3>(3).into();
        let point_velocity = linear + omega.cross(point);
        let acceleration = linear_rate + angular_rate.cross(point) + omega.cross(&point_velocity);
        let rot: Matrix3<f64> = super::rigid_body::rotation(eta[3], eta[4], eta[5]);
        let force = acceleration - rot.row(2).transpose() * gravity;
        Cues {
            specific_force: [force[0], force[1], force[2]],
            angular_velocity: [omega[0], omega[1], omega[2]],
            euler: [eta[3], eta[4], eta[5]],
        }
    }
}
