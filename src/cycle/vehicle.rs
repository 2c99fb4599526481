//! The vehicle a bridge simulates, chosen by the vehicle profile: the UTNRS submersible
//! (seeds 000/001) or the SUB 300 ROV (seed 002). This is the one face the cycle sees: a step
//! under the console's controls, the runtime mode, the motion cues, the output quantities by
//! name and the state a cycle record keeps. Pure, like both models: no I/O, no clock, no
//! allocation per step.
//!
//! The SUB 300's mode selector maps onto the runtime's modes by
//! [`crate::rov::vehicle::RovMode::runtime_mode`]: RUN is normal, HOLD is freeze (everything
//! stops, bit for bit), INITIAL CONDITION and OFF are zero.

use nalgebra::Vector6;

use crate::profile::ChannelMap;
use crate::rov::allocation::Uncontrollable;
use crate::rov::vehicle::{Rov, RovControls, RovDisplays};
use crate::sim::{Controls, Cues, Instruments, Integrator, Mode, SingularMass, Submersible};
use crate::vehicle::VehicleProfile;

/// Every control the console can give, for whichever vehicle runs; each vehicle reads its own.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VehicleControls {
    /// The UTNRS submersible's controls.
    pub submersible: Controls,
    /// The SUB 300's sticks, holds and mode selector.
    pub rov: RovControls,
}

/// The vehicle under simulation.
#[derive(Clone, Debug)]
pub enum Vehicle {
    /// The UTNRS deep submersible.
    Submersible(Box<Submersible>),
    /// The SUB 300 ROV.
    Rov(Box<Rov>),
}

/// A vehicle profile whose model cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VehicleError {
    /// The submersible's mass matrix is singular.
    SingularMass(SingularMass),
    /// The ROV's thrusters cannot control every degree of freedom.
    Uncontrollable(Uncontrollable),
}

impl std::fmt::Display for VehicleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VehicleError::SingularMass(error) => error.fmt(f),
            VehicleError::Uncontrollable(error) => error.fmt(f),
        }
    }
}

impl std::error::Error for VehicleError {}

/// What a vehicle shows at one moment: the UTNRS instruments and indicators, or the SUB 300's
/// displays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Readings {
    /// The UTNRS submersible's instruments.
    Submersible(Instruments),
    /// The SUB 300's displays.
    Rov(RovDisplays),
}

impl Readings {
    /// An output quantity's value by its role name (`instrument.*`, `indicator.*`, `rov.*`);
    /// `None` when this vehicle has no such quantity.
    pub fn quantity(&self, name: &str) -> Option<f64> {
        match self {
            Readings::Submersible(instruments) => instruments.by_quantity(name),
            Readings::Rov(displays) => displays.by_quantity(name),
        }
    }
}

/// The state a cycle record keeps: η, ν and the simulated time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordedState {
    /// Position and attitude.
    pub eta: Vector6<f64>,
    /// Body velocities.
    pub nu: Vector6<f64>,
    /// Simulated time, s.
    pub time_s: f64,
}

impl From<Submersible> for Vehicle {
    fn from(submersible: Submersible) -> Vehicle {
        Vehicle::Submersible(Box::new(submersible))
    }
}

impl From<Rov> for Vehicle {
    fn from(rov: Rov) -> Vehicle {
        Vehicle::Rov(Box::new(rov))
    }
}

impl Vehicle {
    /// The model of a loaded profile, at its initial condition (`integrator` is the UTNRS
    /// core's; the ROV always runs RK4).
    pub fn new(profile: VehicleProfile, integrator: Integrator) -> Result<Vehicle, VehicleError> {
        match profile {
            VehicleProfile::Submersible(params) => {
                Ok(Submersible::new(*params, integrator).map_err(VehicleError::SingularMass)?.into())
            }
            VehicleProfile::Rov(params) => {
                Ok(Rov::new(*params).map_err(VehicleError::Uncontrollable)?.into())
            }
        }
    }

    /// The UTNRS submersible, when that is the vehicle.
    pub fn submersible(&self) -> Option<&Submersible> {
        match self {
            Vehicle::Submersible(sub) => Some(sub),
            Vehicle::Rov(_) => None,
        }
    }

    /// The SUB 300, when that is the vehicle.
    pub fn rov(&self) -> Option<&Rov> {
        match self {
            Vehicle::Rov(rov) => Some(rov),
            Vehicle::Submersible(_) => None,
        }
    }

    /// Gravity, m/s² (the washout's tilt coordination needs it).
    pub fn gravity(&self) -> f64 {
        match self {
            Vehicle::Submersible(sub) => sub.params().gravity,
            Vehicle::Rov(rov) => rov.params().gravity,
        }
    }

    /// One step of `dt` seconds under the vehicle's share of `controls`.
    pub fn step(&mut self, controls: &VehicleControls, dt: f64) {
        match self {
            Vehicle::Submersible(sub) => sub.step(&controls.submersible, dt),
            Vehicle::Rov(rov) => rov.step(&controls.rov, dt),
        }
    }

    /// The runtime mode of the last step.
    pub fn mode(&self) -> Mode {
        match self {
            Vehicle::Submersible(sub) => sub.mode(),
            Vehicle::Rov(rov) => rov.mode().runtime_mode(),
        }
    }

    /// The motion cues of the current state.
    pub fn cues(&self) -> Cues {
        match self {
            Vehicle::Submersible(sub) => sub.cues(),
            Vehicle::Rov(rov) => rov.cues(),
        }
    }

    /// What the vehicle shows now, computed once for a cycle's outputs to read by name.
    pub fn readings(&self) -> Readings {
        match self {
            Vehicle::Submersible(sub) => Readings::Submersible(sub.instruments()),
            Vehicle::Rov(rov) => Readings::Rov(rov.displays()),
        }
    }

    /// The output and lamp quantities `map` sends that neither this vehicle nor the bridge
    /// itself gives (`status.*` and `lamp.*` are the bridge's own): a console run with the
    /// other vehicle would leave those dials at neutral.
    pub fn missing_quantities(&self, map: &ChannelMap) -> Vec<&'static str> {
        let readings = self.readings();
        let outputs = map.outputs.iter().map(|o| o.quantity);
        outputs
            .chain(map.lamps.iter().map(|l| l.quantity))
            .map(|q| q.spec().name)
            .filter(|name| !["status.", "lamp."].iter().any(|own| name.starts_with(own)))
            .filter(|name| readings.quantity(name).is_none())
            .collect()
    }

    /// η, ν and the simulated time.
    pub fn recorded_state(&self) -> RecordedState {
        match self {
            Vehicle::Submersible(sub) => {
                let state = sub.state();
                RecordedState { eta: state.eta, nu: state.nu, time_s: state.time_s }
            }
            Vehicle::Rov(rov) => {
                let state = rov.state();
                RecordedState { eta: state.eta, nu: state.nu, time_s: state.time_s }
            }
        }
    }
}
