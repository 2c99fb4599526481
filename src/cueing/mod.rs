//! Motion cueing: what the trainee feels. Pure and allocation-free, like the sim and the codec.
//!
//! - [`filter`]: exact discrete state-space filters (high-pass with return, low-pass).
//! - [`washout`]: classical washout from the sim's cues to a platform pose.
//! - [`envelope`]: the safety envelope (spikes, NaN, ranges, reachability, motion limits).
//! - [`stewart`]: hexapod inverse and forward kinematics with stroke and joint-angle checks.
//! - [`sensitivity`]: the actuators' first and second derivatives in the pose, in closed form,
//!   and the speed and acceleration bounds they give.

pub mod envelope;
pub mod filter;
pub mod sensitivity;
pub mod stewart;
pub mod washout;

pub use envelope::{
    AxisLimits, AxisMotion, AxisTrajectory, Envelope, MAX_JERK_WINDOW, box_corners, box_samples,
    move_towards, reachable_box,
};
pub use sensitivity::Sensitivity;
pub use stewart::{Actuator, Crank, Limit, Platform};
pub use washout::{Pose, Washout, WashoutParams};
