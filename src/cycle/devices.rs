//! The device seam: a protocol that brings up and watches devices on the rig's buses (CANopen
//! I/O modules and servo drives today) attaches to the cycle here, not inside it.
//!
//! Each cycle the bridge hands the layer every frame it reads, tells it where the rig stands and
//! hears where the devices stand (START waits for them; a device's fault is the bridge's fault),
//! lets it send its own frames before the channel map's (SYNC, NMT, SDO), and lets it complete
//! each process-data frame the channel map encodes (a drive's controlword, its target while it
//! rejoins) before it goes out. A layer is allocation-free after start-up, like the cycle.

use std::fmt;

use super::bridge::Lifecycle;
use crate::frame::Frame;

/// A device protocol attached to the cycle.
pub trait DeviceLayer: Send + fmt::Debug {
    /// A frame read from `bus` in cycle `tick` (every one, the channel map's included).
    fn hear(&mut self, bus: usize, frame: &Frame, tick: u64);

    /// Once a cycle, after reading: advance the protocol to the rig's state; where the devices
    /// stand.
    fn update(&mut self, rig: RigState) -> DeviceStatus;

    /// This cycle's own frames, sent before the channel map's, for the rig as this cycle
    /// leaves it (its lifecycle decided, its outputs moved).
    fn send(&mut self, rig: RigState, send: &mut dyn FnMut(usize, &Frame));

    /// Completes to_rig message `message` (its index in the channel map) before it is sent.
    fn complete(&mut self, message: usize, frame: &mut Frame);

    /// The last frames of a shutdown, after the channel map's final ones: whatever the shutdown
    /// did not get to do in time (a device still moving is stopped where it is: CANopen sends a
    /// drive's RPDO with quick stop, a SYNC so a synchronous RPDO takes effect, then NMT stop).
    fn finish(&mut self, send: &mut dyn FnMut(usize, &Frame));

    /// The devices the layer knows, by index (what a [`DeviceFault`] names).
    fn device_names(&self) -> Vec<String>;

    /// The devices START still waits for, by index.
    fn missing(&self) -> DeviceMask;
}

/// A set of device indices (a layer has at most 64 devices).
pub type DeviceMask = u64;

/// Where the rig stands, as a device layer needs to know it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigState {
    /// The cycle counter.
    pub tick: u64,
    /// The lifecycle: in [`DeviceLayer::update`] as the last cycle left it, in
    /// [`DeviceLayer::send`] as this cycle leaves it.
    pub lifecycle: Lifecycle,
    /// Every output is at neutral and the arming blend is out: nothing moves.
    pub at_rest: bool,
}

/// Where the devices stand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeviceStatus {
    /// Still being brought up (START waits).
    Starting,
    /// Every device is configured and running.
    Ready,
    /// START cannot complete: a device refused its configuration (START retries on a press).
    Refused(DeviceFault),
    /// A device failed while the rig ran.
    Fault(DeviceFault),
    /// A shutdown has stopped every device.
    Stopped,
}

/// What went wrong with which device.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeviceFault {
    /// The device, by index ([`DeviceLayer::device_names`]).
    pub device: u16,
    /// What it did.
    pub problem: DeviceProblem,
}

/// What a device did wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeviceProblem {
    /// It did not announce itself (boot-up) within the start-up time.
    NoBootUp,
    /// It refused a configuration write or read (the protocol's abort code).
    Refused {
        /// Object index.
        index: u16,
        /// Subindex.
        sub: u8,
        /// The abort code.
        abort: u32,
    },
    /// What it reads back is not what was written.
    Mismatch {
        /// Object index.
        index: u16,
        /// Subindex.
        sub: u8,
        /// Written.
        wrote: u32,
        /// Read back.
        read: u32,
    },
    /// Its heartbeat stopped.
    Silent,
    /// It left the operational state (its heartbeat's state byte, or a boot-up: 0).
    LeftOperational {
        /// The state it reports.
        state: u8,
    },
    /// It sent an emergency of a class marked critical.
    Emergency {
        /// The error code.
        code: u16,
    },
    /// A drive reports a fault (its statusword).
    DriveFault {
        /// The statusword.
        statusword: u16,
    },
    /// A drive reports a following error (its statusword).
    FollowingError {
        /// The statusword.
        statusword: u16,
    },
    /// A drive did not reach the state it was commanded to in time (its statusword).
    DriveStuck {
        /// The statusword.
        statusword: u16,
    },
}

impl fmt::Display for DeviceProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            DeviceProblem::NoBootUp => f.write_str("did not boot (no boot-up message)"),
            DeviceProblem::Refused { index, sub, abort } => {
                write!(f, "refused {index:04X}:{sub:02X} (abort {abort:08X})")
            }
            DeviceProblem::Mismatch { index, sub, wrote, read } => {
                write!(f, "{index:04X}:{sub:02X} reads back {read:#X} after {wrote:#X} was written")
            }
            DeviceProblem::Silent => f.write_str("heartbeat stopped"),
            DeviceProblem::LeftOperational { state } => write!(f, "left OPERATIONAL (state {state:#04X})"),
            DeviceProblem::Emergency { code } => write!(f, "critical emergency {code:04X}"),
            DeviceProblem::DriveFault { statusword } => {
                write!(f, "drive fault (statusword {statusword:04X})")
            }
            DeviceProblem::FollowingError { statusword } => {
                write!(f, "following error (statusword {statusword:04X})")
            }
            DeviceProblem::DriveStuck { statusword } => {
                write!(f, "did not reach its commanded state (statusword {statusword:04X})")
            }
        }
    }
}
