//! The binary inside every FMU `hilbridge fmu export` writes: FMI 3.0's C functions (the
//! co-simulation interface, and the rest of the standard's functions refusing with a logged
//! error) over [`hilbridge::fmu::Instance`].
//!
//! This is the FMU's adapter, apart from the pure room: it reads the vehicle profile (and the
//! scenario it starts from) in the FMU's `resources/`, checks the importer's instantiation
//! token against them, and turns every refusal into `fmi3Error` with the reason sent to the
//! importer's logger. No call unwinds into the importer: a panic is caught and logged as a fatal
//! error.

mod exports;
mod handle;

pub use handle::Handle;
