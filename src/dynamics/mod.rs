//! What every vehicle shares: Fossen's rigid-body terms ([`rigid_body`]), the fixed-step
//! integrators ([`integrate`]), the motion cues at a point of the body ([`cues`]), the runtime
//! [`Mode`], and the face every vehicle shows the cycle ([`model`]: the `VehicleModel` trait and
//! the control image it steps under). Pure: no I/O, no clock, no allocation per step.

pub mod cues;
pub mod integrate;
pub mod mode;
pub mod model;
pub mod rigid_body;
pub mod turbulence;

pub use cues::Cues;
pub use integrate::Integrator;
pub use mode::Mode;
pub(crate) use model::vehicle_model;
pub use model::{ControlImage, Current, Instructor, RecordedState, VehicleModel};
