//! The integration-test binary: one module per topic. Everything but `vcan` runs on any host;
//! `vcan` needs the kernel's CAN stack and joins behind the `vcan-tests` feature.

/// The binary away from its checkout: shipped profiles by name, self-contained recordings.
mod anywhere;
/// The fault campaign on vcan: each fault done to a running, armed, recording rig.
#[cfg(all(feature = "vcan-tests", target_os = "linux"))]
mod campaign;
/// The CANopen master against simulated CiA 401 and CiA 402 nodes on the virtual bus.
mod canopen;
/// `hilbridge map ...` run as a user runs it, output asserted.
mod cli;
/// Codec against cantools' vectors and the bit-at-a-time reference, plus round-trip properties.
mod codec;
/// Commissioning a rig: calibrate and the panel test against a DAQ and a panel played here.
mod commissioning;
/// DBC import and export against cantools' decoding, quirks and malformed files.
mod dbc;
/// The DIS gateway on a running rig, on loopback.
mod dis;
/// `hilbridge emulate` opposite `hilbridge run`, two processes on the udp bus.
mod emulate;
mod fmu;
/// The monitor screen on ratatui's TestBackend.
mod monitor;
/// The motion safety envelope under random abuse.
mod motion;
/// The motion base's own word: its state and actual pose read back, START and its faults.
mod motion_base;
/// The shipped profiles load; every broken profile gives its documented errors.
mod profiles;
/// Every fuzz target's promise over its seeds and regressions, on stable.
mod promises;
/// `run --realtime`: SCHED_FIFO on the cycle thread only, the status flag, the refusals.
mod realtime;
/// Record and replay: a 10-minute session replayed bit for bit.
mod replay;
/// The rig library: a running rig watched through its snapshot, commanded through its box.
mod rig;
/// The bridge runtime on the virtual bus, cycle by cycle.
mod runtime;
/// The shipped scenarios (the seeds' test manoeuvres) and `sim run`.
mod scenarios;
/// The simulation core against the seeds' numbers and laws.
mod sim;
/// The standard-equations vehicle and the NPS AUV II against hand computation and theory.
mod standard;
/// The instructor's station over HTTP and its WebSocket.
mod station;
/// The SUB 300 console driving the SUB 300 through the bridge.
mod sub300;
/// Against the real kernel CAN stack: vcan0..vcan3 up, can-utils installed (scripts/vcan-vm).
#[cfg(all(feature = "vcan-tests", target_os = "linux"))]
mod vcan;

use std::path::PathBuf;

/// A path inside the repository.
fn repo_path(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// A payload from hex digits (`"0a1b…"`), zero-padded to 64 bytes.
fn payload_from_hex(hex: &str) -> [u8; 64] {
    let mut out = [0u8; 64];
    for (i, pair) in hex.as_bytes().chunks(2).enumerate() {
        out[i] = u8::from_str_radix(std::str::from_utf8(pair).unwrap(), 16).unwrap();
    }
    out
}
