//! The vehicle on a Distributed Interactive Simulation exercise (IEEE 1278.1, DIS 7): published
//! as Entity State PDUs, the other entities received, reckoned and offered to the panel. The
//! PDUs' wire format is dis-rs's (see the README for why); the rest is here:
//!
//! - [`geodesy`]: WGS-84, the simulation's tangent plane, DIS Euler angles; pure.
//! - [`dead_reckoning`]: IEEE 1278.1 Annex E's algorithms; pure.
//! - [`publish`]: when the own vehicle needs a PDU (thresholds, heartbeat, appearance); pure.
//! - [`pdu`]: the Entity State PDU both ways, through dis-rs.
//! - [`contacts`]: the other entities, their timeout and the nearest of them; pure.
//! - [`settings`]: a channel map's `[dis]` section and its defaults.
//!
//! The threads and sockets that join a running rig to the exercise are
//! [`crate::attach::dis_gateway`]: this room imports neither the cycle nor the rig.

pub mod contacts;
pub mod dead_reckoning;
pub mod geodesy;
pub mod pdu;
pub mod publish;
pub mod settings;

pub use settings::{DisProfile, ExerciseSettings};
