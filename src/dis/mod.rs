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
//! - [`gateway`]: the cold-side threads and sockets joining a running rig to the exercise.

pub mod contacts;
pub mod dead_reckoning;
pub mod gateway;
pub mod geodesy;
pub mod pdu;
pub mod publish;
pub mod settings;

pub use gateway::{
    Board, ExerciseBoard, Gateway, GatewayConfig, GatewayError, GatewayStats, Listener, default_listen,
};
pub use settings::{DisProfile, ExerciseSettings};
