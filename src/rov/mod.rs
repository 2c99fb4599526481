//! The TNO SUB 300 ROV of seed 002, as pure models: its thrusters (four-quadrant tables, power
//! limit, actuator-disk outflow, momentum drag), the thruster allocation from the pilot's
//! joystick and thumbwheels, the automatic heading and depth holds, and the quasi-static
//! parabolic tether between garage and ROV.
//!
//! These are the first part of issue #7; the vehicle that puts them on the rigid-body core and
//! the SUB 300 console in the bridge come next.

pub mod allocation;
pub mod heading;
pub mod tether;
pub mod thruster;
pub mod vehicle;
