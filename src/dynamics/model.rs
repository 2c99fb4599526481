//! The one face every vehicle shows the cycle ([`VehicleModel`]) and what the cycle hands it each
//! step: the [`ControlImage`], every role's conditioned value by [`RoleId`] index.
//!
//! The cycle knows no vehicle's names: it fills the control image from the channel map, steps
//! the vehicle, and reads back the quantities the vehicle declares, by index. Each vehicle binds
//! the roles it reads to compile-time ids ([`crate::roles::id`]), so nothing compares a string
//! while it runs. Pure: no I/O, no clock, no allocation per step.

use std::any::Any;

use nalgebra::Vector6;

use super::{Cues, Mode};
use crate::roles::{self, RoleId};

/// An ocean current the instructor (or a scenario) sets: its velocity, NED, m/s.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Current {
    /// North, east, down, m/s.
    pub ned_m_s: [f64; 3],
}

impl Current {
    /// A horizontal current of `speed_m_s` setting towards `towards_deg` (degrees true).
    pub fn towards(speed_m_s: f64, towards_deg: f64) -> Current {
        let (sin, cos) = towards_deg.to_radians().sin_cos();
        Current { ned_m_s: [speed_m_s * cos, speed_m_s * sin, 0.0] }
    }

    /// Its horizontal speed, m/s.
    pub fn speed_m_s(&self) -> f64 {
        self.ned_m_s[0].hypot(self.ned_m_s[1])
    }

    /// The direction it sets towards, degrees true in [0, 360).
    pub fn towards_deg(&self) -> f64 {
        self.ned_m_s[1].atan2(self.ned_m_s[0]).to_degrees().rem_euclid(360.0)
    }
}

/// What the instructor's station has set, over the console: a mode, an ocean current, failures.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Instructor {
    /// The runtime mode the instructor holds the vehicle in; `None` leaves it to the console.
    pub mode: Option<Mode>,
    /// The ocean current; `None` leaves it to the console or the profile.
    pub current: Option<Current>,
    /// Failures set, one bit per entry of [`VehicleModel::failures`].
    pub failures: u32,
    /// The turbulence blowing over the current, if the instructor has set it (the gusts are
    /// already in `current`).
    pub turbulence: Option<super::turbulence::TurbulenceSettings>,
}

impl Instructor {
    /// The instructor has set failure `index`.
    pub fn failed(&self, index: usize) -> bool {
        index < 32 && self.failures & (1 << index) != 0
    }
}

/// Every role's conditioned value this cycle, by role index: an analog's engineering value, a
/// discrete's state (1 or 0), whether its frame is fresh, and whether the profile maps it.
/// Roles the profile does not map read 0, not fresh. Over them, what the instructor has set.
#[derive(Clone, Debug)]
pub struct ControlImage {
    values: [f64; roles::COUNT],
    fresh: [bool; roles::COUNT],
    mapped: [bool; roles::COUNT],
    /// The instructor's settings.
    pub instructor: Instructor,
}

impl Default for ControlImage {
    fn default() -> Self {
        ControlImage::with_mapped(std::iter::empty())
    }
}

impl ControlImage {
    /// An image in which the given roles are mapped, all at 0 and not yet fresh.
    pub fn with_mapped(mapped: impl IntoIterator<Item = RoleId>) -> ControlImage {
        let mut image = ControlImage {
            values: [0.0; roles::COUNT],
            fresh: [false; roles::COUNT],
            mapped: [false; roles::COUNT],
            instructor: Instructor::default(),
        };
        for role in mapped {
            image.mapped[usize::from(role.0)] = true;
        }
        image
    }

    /// Sets a role's value and freshness (a discrete's value is 1 when on).
    pub fn set(&mut self, role: RoleId, value: f64, fresh: bool) {
        let index = usize::from(role.0);
        self.values[index] = value;
        self.fresh[index] = fresh;
        self.mapped[index] = true;
    }

    /// A role's value (an analog in its engineering unit, a discrete 1 or 0).
    pub fn value(&self, role: RoleId) -> f64 {
        self.values[usize::from(role.0)]
    }

    /// A discrete role is on (and its frame is fresh: a stale button reads released).
    pub fn on(&self, role: RoleId) -> bool {
        self.values[usize::from(role.0)] != 0.0
    }

    /// The role's frame is fresh.
    pub fn fresh(&self, role: RoleId) -> bool {
        self.fresh[usize::from(role.0)]
    }

    /// The profile maps the role.
    pub fn mapped(&self, role: RoleId) -> bool {
        self.mapped[usize::from(role.0)]
    }

    /// A mapped switch's position, `None` when unmapped or stale (a switch that comes back
    /// after an outage must not count as freshly thrown).
    pub fn switch(&self, role: RoleId) -> Option<bool> {
        self.mapped(role).then(|| self.fresh(role).then(|| self.on(role))).flatten()
    }
}

/// The state a cycle record keeps: η, ν and the simulated time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordedState {
    /// Position and attitude: north, east, down m; roll, pitch, yaw rad.
    pub eta: Vector6<f64>,
    /// Body velocities: u, v, w m/s; p, q, r rad/s.
    pub nu: Vector6<f64>,
    /// Simulated time, s.
    pub time_s: f64,
}

/// A vehicle the bridge can simulate. Implementations are pure and allocate nothing per step.
pub trait VehicleModel: std::fmt::Debug + Send {
    /// Its kind, as the vehicle profile's `kind` key names it.
    fn kind(&self) -> &'static str;

    /// One step of `dt` seconds under the console's controls.
    fn step(&mut self, controls: &ControlImage, dt: f64);

    /// One step of `dt` seconds with a body wrench [X, Y, Z, K, M, N] (N, N·m) applied at the
    /// CG instead of the thrusters' (which idle), in normal mode: how a scenario checks the rigid
    /// body against a published trajectory.
    fn step_with_wrench(&mut self, wrench: &[f64; 6], dt: f64);

    /// Puts the vehicle at `eta` (north, east, down m; roll, pitch, yaw rad) moving ahead at
    /// `speed_m_s` (surge, body frame; no other motion), and makes that its initial condition
    /// (where a scenario starts it). A vehicle whose propulsion has a state starts it at what
    /// holds that speed where its profile says so, else at rest.
    fn set_start(&mut self, eta: &[f64; 6], speed_m_s: f64);

    /// The runtime mode of the last step.
    fn mode(&self) -> Mode;

    /// The motion cues of the current state.
    fn cues(&self) -> Cues;

    /// Gravity, m/s² (the washout's tilt coordination needs it).
    fn gravity(&self) -> f64;

    /// The roles the vehicle reads from the control image (its controls), as an FMU exports
    /// them as inputs.
    fn controls(&self) -> &'static [RoleId];

    /// The quantities the vehicle gives, in the order [`VehicleModel::read`] fills them.
    fn quantities(&self) -> &'static [RoleId];

    /// The current value of every quantity of [`VehicleModel::quantities`], in that order
    /// (`out` has at least that many places; an indicator is 1 or 0).
    fn read(&self, out: &mut [f64]);

    /// η, ν and the simulated time.
    fn recorded_state(&self) -> RecordedState;

    /// The failures an instructor can set, by name, in the order of [`Instructor::failures`]'s
    /// bits (at most 32).
    fn failures(&self) -> &'static [&'static str] {
        &[]
    }

    /// The switch that arms the outputs on a console that maps no `console.arm` (the SUB 300's
    /// ON/OFF switch), if the vehicle's console has one.
    fn arm_switch(&self) -> Option<RoleId> {
        None
    }

    /// The depth of the sea floor the vehicle rests on, m, if its profile has one (the pilot's
    /// view draws its bottom there).
    fn floor_depth_m(&self) -> Option<f64> {
        None
    }

    /// The vehicle as [`Any`], so a test or a tool can reach its own interface.
    fn as_any(&self) -> &dyn Any;
}

/// Implements [`VehicleModel`] for `$vehicle`, writing once what every vehicle of this crate
/// gives the same way from its inherent interface (`cues()`, `params().gravity`, and `state()`
/// with `eta`, `nu` and `time_s`); the methods in braces are the vehicle's own.
macro_rules! vehicle_model {
    ($vehicle:ty, $kind:literal, { $($own:tt)* }) => {
        impl $crate::dynamics::VehicleModel for $vehicle {
            fn kind(&self) -> &'static str {
                $kind
            }

            fn cues(&self) -> $crate::dynamics::Cues {
                <$vehicle>::cues(self)
            }

            fn gravity(&self) -> f64 {
                self.params().gravity
            }

            fn recorded_state(&self) -> $crate::dynamics::RecordedState {
                let state = self.state();
                $crate::dynamics::RecordedState { eta: state.eta, nu: state.nu, time_s: state.time_s }
            }

            fn as_any(&self) -> &dyn ::std::any::Any {
                self
            }

            $($own)*
        }
    };
}
pub(crate) use vehicle_model;

impl dyn VehicleModel + '_ {
    /// The vehicle as its concrete type, when it is one.
    pub fn downcast<T: 'static>(&self) -> Option<&T> {
        self.as_any().downcast_ref()
    }

    /// The current value of `quantity`, if the vehicle gives it (a linear search: for tools
    /// and tests, not the cycle, which resolves quantities to indices once).
    pub fn quantity(&self, quantity: RoleId) -> Option<f64> {
        let index = self.quantities().iter().position(|q| *q == quantity)?;
        let mut values = [0.0; roles::COUNT];
        self.read(&mut values);
        Some(values[index])
    }
}
