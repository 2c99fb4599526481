//! `hilbridge bus dump|send`: candump and cansend on the project's own transports, so a
//! technician needs no other tool to poke the rig. Async, on a current-thread tokio runtime.
//! `bus up|down|status` are in [`link`].

#[cfg(target_os = "linux")]
mod link;

use std::io::{self, Write};
use std::process::ExitCode;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail};

use super::BusCommand;
use super::decode::{DecodeTally, Input, Style, decode_record};
use hilbridge::candump::{self, LogRecord, Timestamp};
use hilbridge::profile::ChannelMap;
use hilbridge::transport::{
    AnyTransport, AsyncCanTransport, BusErrorKind, CanTransport, Received, TransportSpec,
};

pub(super) fn run(command: BusCommand) -> Result<ExitCode> {
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    runtime.block_on(async {
        match command {
            BusCommand::Dump { transport, profile, bus, count, idle_timeout_ms, filters } => {
                let map = profile.as_deref().map(super::map::load).transpose()?;
                let bus = resolve_bus(map.as_ref(), bus.as_deref())?;
                let options = DumpOptions { count, idle_timeout: idle_timeout_ms.map(Duration::from_millis) };
                dump(&transport, &filters, map.as_ref(), bus, options).await
            }
            BusCommand::Send { transport, frames } => send(&transport, &frames).await,
            #[cfg(target_os = "linux")]
            command => link::run(command),
            #[cfg(not(target_os = "linux"))]
            _ => bail!("bus up, down and status need Linux's CAN stack"),
        }
    })
}

fn resolve_bus(map: Option<&ChannelMap>, bus: Option<&str>) -> Result<Option<usize>> {
    let (Some(map), Some(name)) = (map, bus) else { return Ok(None) };
    let known: Vec<&str> = map.buses.iter().map(|b| b.name.as_str()).collect();
    map.bus_index(name).map(Some).with_context(|| {
        format!("no bus '{name}' in {} (hint: known buses: {})", map.source, known.join(", "))
    })
}

fn open(text: &str, filters: &[String]) -> Result<(TransportSpec, AnyTransport)> {
    let spec = TransportSpec::parse(text)?;
    let transport = match &spec {
        #[cfg(target_os = "linux")]
        TransportSpec::SocketCan(iface) => {
            let options = hilbridge::transport::socketcan::SocketCanOptions {
                filters: filters.iter().map(|f| parse_filter(f)).collect::<Result<_>>()?,
                ..Default::default()
            };
            AnyTransport::SocketCan(hilbridge::transport::socketcan::SocketCanTransport::open(
                iface, &options,
            )?)
        }
        _ if !filters.is_empty() => bail!("--filter needs a socketcan transport, not {spec}"),
        _ => AnyTransport::open(&spec)?,
    };
    Ok((spec, transport))
}

#[cfg(target_os = "linux")]
fn parse_filter(text: &str) -> Result<(u32, u32)> {
    let parse = |hex: &str| u32::from_str_radix(hex, 16).ok();
    text.split_once(':')
        .and_then(|(id, mask)| Some((parse(id)?, parse(mask)?)))
        .with_context(|| format!("filter '{text}' is not ID:MASK in hex (hint: 123:7FF)"))
}

struct DumpOptions {
    count: Option<u64>,
    idle_timeout: Option<Duration>,
}

async fn dump(
    text: &str,
    filters: &[String],
    map: Option<&ChannelMap>,
    bus: Option<usize>,
    options: DumpOptions,
) -> Result<ExitCode> {
    let (spec, mut transport) = open(text, filters)?;
    let mut out = io::stdout().lock();
    let mut tally = DecodeTally::default();
    let mut seen = 0u64;
    let interrupted = tokio::signal::ctrl_c();
    tokio::pin!(interrupted);
    while options.count.is_none_or(|limit| seen < limit) {
        let idle = tokio::time::sleep(options.idle_timeout.unwrap_or(Duration::MAX / 4));
        let received = tokio::select! {
            received = transport.recv() => received,
            _ = idle => break,
            _ = &mut interrupted => break,
        };
        match received {
            Ok(received) => {
                seen += 1;
                let record = log_record(&spec, &received);
                let input = Input { record: &record, text: None, keys: None };
                decode_record(&mut out, map, bus, input, &mut tally, Style::Lines)?;
                out.flush()?;
            }
            Err(error) if error.kind == BusErrorKind::Down => {
                eprintln!("{spec}: {error}; waiting for it to come back up");
            }
            Err(error) => bail!("{spec}: {error}"),
        }
    }
    let health = transport.health();
    eprintln!(
        "{spec}: {seen} frame(s), {} error frame(s), {} dropped before read; {}",
        health.errors.frames,
        health.rx_dropped,
        tally.summary()
    );
    Ok(ExitCode::SUCCESS)
}

fn log_record<'a>(spec: &'a TransportSpec, received: &Received) -> LogRecord<'a> {
    let nanos = received
        .timestamp_ns
        .unwrap_or_else(|| SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64));
    let timestamp = Timestamp { secs: nanos / 1_000_000_000, nanos: (nanos % 1_000_000_000) as u32 };
    LogRecord { timestamp: Some(timestamp), iface: Some(spec.name()), frame: received.frame, direction: None }
}

async fn send(text: &str, frames: &[String]) -> Result<ExitCode> {
    let parsed: Vec<_> = frames.iter().map(|f| candump::parse_compact(f)).collect::<Result<_, _>>()?;
    let (spec, mut transport) = open(text, &[])?;
    for frame in &parsed {
        transport.send(frame).await.with_context(|| format!("{spec}: sending {frame}"))?;
    }
    Ok(ExitCode::SUCCESS)
}
