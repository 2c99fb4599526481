//! The host's side of CIGI 3.3 (Common Image Generator Interface, SISO-STD-013), a pure room:
//!
//! - [`packets`]: the packets a host sends each frame (IG Control, Entity Control, View Control,
//!   View Definition, Weather Control) written byte for byte, and the IG's Start of Frame read in
//!   either byte order;
//! - [`frame`]: one frame's message built from the vehicle's pose and the camera's view.
//!
//! No crate on crates.io speaks CIGI, so these few packets are written here (see the README).
//! The thread and socket that send them beside a running rig are
//! [`crate::attach::cigi_host`]; this room imports neither the cycle nor the rig.

pub mod frame;
pub mod packets;
