//! `hilbridge bus up|down|status`: a CAN interface's link set and read through rtnetlink
//! ([`hilbridge::transport::link`]), printed as `ip -details -statistics link show` would.

use std::io::Write;
use std::process::ExitCode;

use anyhow::Result;

use super::super::BusCommand;
use hilbridge::transport::link::{self, LinkSettings};

/// An interface named bare (`can0`) or as a transport (`socketcan:can0`).
fn iface_name(text: &str) -> &str {
    text.strip_prefix("socketcan:").unwrap_or(text)
}

/// Writes `text` and a newline to stdout (a closed stdout is a quiet exit, upstream).
fn print(text: &str) -> Result<ExitCode> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}")?;
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}

/// The kernel takes the nearest rate the controller's clock can divide to: say when that is not
/// the rate asked for, since every node on the bus must agree within about 1 %.
fn warn_if_off_rate(flag: &str, asked: Option<u32>, got: Option<u32>) {
    let (Some(asked), Some(got)) = (asked, got) else { return };
    if asked != got {
        let off = (f64::from(got) - f64::from(asked)) / f64::from(asked) * 100.0;
        eprintln!(
            "warning: --{flag} {asked}: the controller's clock gives {got} bit/s, {off:+.2} % from it (hint: every node must agree within about 1 %; pick a rate the clock divides, `bus status` shows it)"
        );
    }
}

pub(super) fn run(command: BusCommand) -> Result<ExitCode> {
    match command {
        BusCommand::Up {
            iface,
            bitrate,
            sample_point,
            fd: _,
            dbitrate,
            dsample_point,
            restart_ms,
            txqueuelen,
        } => {
            let settings = LinkSettings {
                bitrate,
                sample_point,
                data_bitrate: dbitrate,
                data_sample_point: dsample_point,
                restart_ms,
                txqueuelen,
            };
            let status = link::bring_up(iface_name(&iface), &settings)?;
            warn_if_off_rate("bitrate", bitrate, status.bit_timing.map(|t| t.bitrate));
            warn_if_off_rate("dbitrate", dbitrate, status.data_bit_timing.map(|t| t.bitrate));
            print(&status.to_string())
        }
        BusCommand::Down { iface } => {
            link::bring_down(iface_name(&iface))?;
            Ok(ExitCode::SUCCESS)
        }
        BusCommand::Status { iface, json } => {
            let status = link::status(iface_name(&iface))?;
            let text = if json { serde_json::to_string(&status)? } else { status.to_string() };
            print(&text)
        }
        BusCommand::Dump { .. } | BusCommand::Send { .. } => unreachable!("handled by bus::run"),
    }
}
