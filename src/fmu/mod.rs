//! A vehicle as an FMI 3.0 co-simulation FMU: which variables it shows ([`variables`]), the
//! `modelDescription.xml` that declares them ([`description`]), and the instance an importer
//! steps through the standard's state machine ([`instance`]).
//!
//! Pure: text and numbers in, text and numbers out. The C functions an importer calls are in
//! the `fmu/` crate beside this one, which reads the FMU's resources and hands them here; the
//! archive is written by `hilbridge fmu export`.

pub mod description;
pub mod instance;
pub mod variables;

pub use description::{MODEL_IDENTIFIER, model_description};
pub use instance::{FmuError, Instance, Phase};
pub use variables::{Binding, Causality, Interface, ValueType, Variable};
