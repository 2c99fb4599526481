//! The adapters that join a protocol's pure room to the rig through the rig's seams, kept apart
//! so that [`crate::canopen`], [`crate::dis`] and [`crate::cigi`] import neither the cycle nor the rig:
//!
//! - [`canopen_master`]: the bridge's CANopen master, a [`crate::cycle::devices::DeviceLayer`]
//!   the cycle ticks (NMT, SDO configuration, heartbeat and EMCY consumers, CiA 402 drives);
//! - [`dis_gateway`]: the DIS gateway's threads and sockets on the rig's cold side, through
//!   [`crate::rig::RigLink`] (and the monitor's passive listener);
//! - [`cigi_host`]: the CIGI host's threads and sockets, telling a real image generator the
//!   vehicle's pose and the camera's view each cycle;
//! - `udp`: the sending socket both use.

pub mod canopen_master;
pub mod cigi_host;
pub mod dis_gateway;
mod udp;
