//! Commissioning a rig (pure: readings in, calibrations, edits, test sequences and reports out):
//! what stands between bare hardware and a working bridge.
//!
//! - [`stats`]: running statistics of a signal over one step.
//! - [`calibration`]: each input calibrated from what it reads at rest and across its travel.
//! - [`edit`]: a profile's text changed in place (comments and layout kept), and the diff shown.
//! - [`panel`]: the panel test's sequence: each dial through its range, each lamp, each status
//!   field, the motion axes within a reduced envelope.
//! - [`report`]: the commissioning report, Markdown and JSON.

pub mod calibration;
pub mod edit;
pub mod panel;
pub mod report;
pub mod stats;
