//! What the instruments are driven from (SMI): the seeds' 14 maneuvering instruments and
//! 5 ballast/trim indicators in their units, and the output quantities they are sent as.

use crate::roles::{self, RoleId};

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
    /// The output quantities, in the order of [`Instruments::values`].
    pub const QUANTITIES: [RoleId; 19] = [
        roles::id("instrument.depth"),
        roles::id("instrument.depth_rate"),
        roles::id("instrument.fathometer"),
        roles::id("instrument.heading"),
        roles::id("instrument.speed_over_bottom"),
        roles::id("instrument.speed_through_water"),
        roles::id("instrument.main_thruster_speed"),
        roles::id("instrument.side_thruster_speed"),
        roles::id("instrument.aux_thruster_speed"),
        roles::id("instrument.rudder_angle"),
        roles::id("instrument.stern_angle"),
        roles::id("instrument.bow_angle"),
        roles::id("instrument.pitch"),
        roles::id("instrument.roll"),
        roles::id("indicator.main_ballast"),
        roles::id("indicator.variable_ballast"),
        roles::id("indicator.drop_weight"),
        roles::id("indicator.trim_pitch"),
        roles::id("indicator.trim_roll"),
    ];

    /// Writes every value into the first places of `out` (a vehicle's readings), in the order
    /// of [`Instruments::QUANTITIES`].
    pub fn write(&self, out: &mut [f64]) {
        let values = self.values();
        out[..values.len()].copy_from_slice(&values);
    }

    /// Every instrument and indicator (1 or 0) in the order of [`Instruments::QUANTITIES`].
    pub fn values(&self) -> [f64; 19] {
        let [a, b, c, d, e] = self.indicators.map(|lit| f64::from(u8::from(lit)));
        [
            self.depth_ft,
            self.depth_rate_ft_min,
            self.fathometer_ft,
            self.heading_deg,
            self.speed_over_bottom_kn,
            self.speed_through_water_kn,
            self.main_thruster_speed_kn,
            self.side_thruster_speed_kn,
            self.aux_thruster_speed_kn,
            self.rudder_angle_deg,
            self.stern_angle_deg,
            self.bow_angle_deg,
            self.pitch_deg,
            self.roll_deg,
            a,
            b,
            c,
            d,
            e,
        ]
    }
}
