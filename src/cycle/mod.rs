//! The bridge runtime: the real-time cycle from DAQ frames to dial and motion frames.
//!
//! - [`devices`]: the seam a device protocol (CANopen) attaches to the cycle through.
//! - [`commands`]: the bounded command box (arm, modes, current, failures) drained each step.
//! - [`inputs`]: the input image (CIV): decode, calibrate, filter, debounce, stamp freshness.
//! - [`outputs`]: the output image: arming blend, slew and motion limits, encoding (RTIO out).
//! - [`bridge`]: one synchronous `step` per cycle and the lifecycle (START, faults, shutdown).
//! - [`sources`]: what each output carries (a vehicle quantity, a status field or lamp of the
//!   bridge, a pose axis), resolved once by index.
//! - [`pacing`]: the dedicated thread that runs the cycle at absolute deadlines, skipping and
//!   counting overruns, and the cycle-time statistics the cold side reads.
//! - [`realtime`]: what the cycle thread asks of Linux (timer slack, absolute sleeps, and under
//!   `--realtime` SCHED_FIFO, a CPU, locked memory), with the errors that name the fix.

pub mod bridge;
pub mod commands;
pub mod devices;
pub mod feedback;
pub mod inputs;
pub mod ocean;
pub mod outputs;
pub mod pacing;
pub mod realtime;
pub mod sources;

pub use bridge::{
    Bridge, BridgeConfig, BridgeCounters, CycleReport, FaultCause, Lifecycle, TapDirection, TapRecord,
};
pub use commands::{Command, CommandError, CommandSender};
pub use sources::missing_quantities;
