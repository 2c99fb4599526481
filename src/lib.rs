//! hilbridge: a hardware-in-the-loop bridge between a trainee's control cab on SocketCAN and
//! the simulation core of an underwater vehicle.
//!
//! ```text
//!  DAQ frames ──► transport ──► codec + channel map ──► input image ──► sim ──► instruments ─┐
//!                                                                                          │
//!  dial / motion frames ◄── transport ◄── codec + channel map ◄── output image ◄── cueing ◄──┘
//! ```
//!
//! One cycle is read → update → write. The modules follow that flow:
//! - [`attach`]: the adapters joining a protocol room to the rig: the CANopen master (a device
//!   layer of the cycle) and the DIS gateway (threads on the rig's cold side).
//! - [`capabilities`]: which Linux capabilities the process holds (link changes, real time).
//! - [`bluerov2`]: the BlueROV2 Heavy (von Benzon et al. 2022), a third vehicle; pure.
//! - [`cueing`]: motion cueing (classical washout) and Stewart-platform kinematics; pure.
//! - [`canopen`]: CANopen (CiA 301): the predefined connection set named and decoded, NMT,
//!   heartbeat, EMCY, and a sans-I/O SDO client; and the device's side, a node and a CiA 402
//!   drive played from a profile; pure.
//! - [`emulate`]: the rig's devices played from its profile (the cab's DAQ, the panel, the
//!   motion base, every CANopen node) with faults on command, for `hilbridge emulate`; pure.
//! - [`cycle`]: the runtime: input and output images, the bridge's `step`, pacing.
//! - [`rig`]: the rig as a library: a session's plan, started on its transports, and the handle
//!   (snapshot, command box, stop) every front end attaches through; recording and replay.
//! - [`dynamics`]: what every vehicle shares: rigid-body terms, integrators, cues, and the
//!   `VehicleModel` trait the cycle steps.
//! - [`roles`]: the one list of roles and quantities, with their units.
//! - [`dis`]: the vehicle on a DIS exercise (IEEE 1278.1): Entity State PDUs out, the other
//!   entities in, on the cold side of a running rig.
//! - [`view`]: the pilot's view: the camera's pan, tilt and zoom on the vehicle, the
//!   visibility, the bottom and the wall; pure, stepped by the cycle.
//! - [`cigi`]: the host's side of CIGI 3.3, the packets that tell a real image generator the
//!   vehicle's pose and the camera's view; pure (its thread is in [`attach`]).
//! - [`fmu`]: a vehicle as an FMI 3.0 co-simulation FMU: its variables, its model description
//!   and the instance an importer steps; pure (its C functions are the `fmu/` crate's).
//! - [`frame`]: the `Copy` CAN frame value shared by everything.
//! - [`candump`]: the can-utils text formats (cansend frames, every candump style).
//! - [`codec`]: bits ⇄ values with DBC semantics, pure and allocation-free.
//! - [`promises`]: what each parser promises of any input, for the fuzz targets and their replay.
//! - [`profile`]: channel-map profiles, loaded in two stages (serde mirror, then a validated,
//!   index-based [`profile::ChannelMap`]), and the one list of roles and quantities.
//! - [`chart`]: strip charts (SVG) like the seeds' eight-channel recorder.
//! - [`shipped`]: the shipped profiles, embedded, and the names that resolve to them.
//! - [`scenario`]: the offline scenario runner (timed inputs, autopilot holds, samples).
//! - [`sim`]: the simulation core (the seeds' deep submersible), pure and deterministic.
//! - [`vehicle`]: vehicle profiles, loaded like channel maps, into the sim's parameters.
//! - [`transport`]: the seam to the bus: a non-blocking trait for the cycle, an async one for
//!   tools; SocketCAN (Linux) and an in-process virtual bus behind it.
#![deny(missing_docs, missing_debug_implementations)]

pub mod attach;
pub mod bluerov2;
pub mod candump;
pub mod canopen;
pub mod capabilities;
pub mod chart;
pub mod cigi;
pub mod codec;
pub mod commission;
pub mod cueing;
pub mod cycle;
pub mod dbc;
pub mod dis;
pub mod dynamics;
pub mod emulate;
pub mod fmu;
pub mod frame;
pub mod monitor;
pub mod profile;
pub mod promises;
pub mod record;
pub mod rig;
pub mod roles;
pub mod rov;
pub mod scenario;
pub mod shipped;
pub mod sim;
pub mod standard;
pub mod station;
pub mod text;
pub mod transport;
pub mod vehicle;
pub mod view;
