//! The integration-test binary: one module per topic. Everything here runs on any host; the
//! tests that need the kernel's CAN stack join as `vcan` behind the `vcan-tests` feature.

/// `hilbridge map ...` run as a user runs it, output asserted.
mod cli;
/// Codec against cantools' vectors and the bit-at-a-time reference, plus round-trip properties.
mod codec;
/// The shipped profiles load; every broken profile gives its documented errors.
mod profiles;

use std::path::PathBuf;

/// A path inside the repository.
fn repo_path(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(relative)
}
