//! `hilbridge canopen scan|sdo|nmt`: a technician's CANopen tools in the spirit of
//! CANopenSocket's `cocomm` and python-canopen, on the project's transports: who answers (device
//! type and identity), one object read or written with a typed value (expedited or segmented),
//! and NMT node control. Async, on a current-thread tokio runtime; the protocol is
//! [`hilbridge::canopen`]'s.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use tokio::time::{Instant, timeout_at};

use hilbridge::canopen::sdo::{self, Address, SdoClient, SdoError, SdoStep};
use hilbridge::canopen::value::{DataType, to_hex};
use hilbridge::canopen::{NmtCommand, NodeId, cob_id};
use hilbridge::frame::{CanId, Frame};
use hilbridge::transport::{AnyTransport, AsyncCanTransport, TransportSpec};

/// `hilbridge canopen ...`.
#[derive(Debug, clap::Subcommand)]
pub(super) enum CanopenCommand {
    /// Find the nodes on a bus: each answering node's device type (0x1000) and identity (0x1018).
    Scan {
        /// socketcan:IFACE, udp[:GROUP:PORT], virtual:NAME, or an interface name.
        transport: String,
        /// How long to wait for answers, ms.
        #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u64).range(1..=60_000))]
        timeout_ms: u64,
    },
    /// Read or write one object of a node's dictionary by SDO.
    Sdo {
        /// socketcan:IFACE, udp[:GROUP:PORT], virtual:NAME, or an interface name.
        transport: String,
        /// The node id, 1..=127.
        #[arg(value_parser = node_id)]
        node: NodeId,
        /// read or write.
        action: SdoAction,
        /// The object, INDEX:SUB in hex (1018:01, 0x6040:0).
        #[arg(value_parser = address)]
        object: Address,
        /// The value to write, in the type's syntax (decimal or 0x-hex integers, reals, true or
        /// false, text, hex bytes for octets and domain).
        #[arg(allow_negative_numbers = true)]
        value: Option<String>,
        /// The data type: bool, i8, i16, i32, i64, u8, u16, u32, u64, f32, f64, string, octets,
        /// domain (cocomm's r32, r64, vs, os, d too). A read without it prints the bytes.
        #[arg(long = "type", short = 't', value_parser = data_type)]
        data_type: Option<DataType>,
        /// How long to wait for each answer, ms.
        #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..=60_000))]
        timeout_ms: u64,
    },
    /// NMT node control: start, stop, preop, reset (the node) or reset-comm.
    Nmt {
        /// socketcan:IFACE, udp[:GROUP:PORT], virtual:NAME, or an interface name.
        transport: String,
        /// The node id, 1..=127, or `all`.
        #[arg(value_parser = node_or_all)]
        node: NodeOrAll,
        /// start, stop, preop, reset or reset-comm.
        #[arg(value_parser = nmt_command)]
        command: NmtCommand,
    },
}

/// What `canopen sdo` does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum SdoAction {
    /// Upload the object from the node.
    Read,
    /// Download a value to the node.
    Write,
}

/// A node id or every node.
#[derive(Clone, Copy, Debug)]
pub(super) struct NodeOrAll(Option<NodeId>);

fn node_id(text: &str) -> Result<NodeId, String> {
    let number = match text.strip_prefix("0x") {
        Some(hex) => u8::from_str_radix(hex, 16).ok(),
        None => text.parse().ok(),
    };
    number.and_then(NodeId::new).ok_or_else(|| format!("'{text}' is not a node id (hint: 1..=127)"))
}

fn node_or_all(text: &str) -> Result<NodeOrAll, String> {
    if text == "all" { Ok(NodeOrAll(None)) } else { node_id(text).map(|id| NodeOrAll(Some(id))) }
}

fn address(text: &str) -> Result<Address, String> {
    let bad = || format!("'{text}' is not an object (hint: INDEX:SUB in hex, as 1018:01 or 0x6040:0)");
    let (index, sub) = text.split_once(':').ok_or_else(bad)?;
    let index = index.strip_prefix("0x").unwrap_or(index);
    let sub = sub.strip_prefix("0x").unwrap_or(sub);
    let index = u16::from_str_radix(index, 16).map_err(|_| bad())?;
    let subindex = u8::from_str_radix(sub, 16).map_err(|_| bad())?;
    Ok(Address { index, subindex })
}

fn data_type(text: &str) -> Result<DataType, String> {
    DataType::from_name(text).map_err(|e| e.to_string())
}

fn nmt_command(text: &str) -> Result<NmtCommand, String> {
    NmtCommand::ALL.into_iter().find(|c| c.name() == text).ok_or_else(|| {
        format!("'{text}' is not an NMT command (hint: start, stop, preop, reset or reset-comm)")
    })
}

pub(super) fn run(command: CanopenCommand) -> Result<ExitCode> {
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    runtime.block_on(async {
        match command {
            CanopenCommand::Scan { transport, timeout_ms } => {
                scan(&mut open(&transport)?, Duration::from_millis(timeout_ms)).await
            }
            CanopenCommand::Sdo { transport, node, action, object, value, data_type, timeout_ms } => {
                let request = SdoRequest { node, object, data_type, wait: Duration::from_millis(timeout_ms) };
                let mut bus = open(&transport)?;
                match (action, value) {
                    (SdoAction::Read, None) => read(&mut bus, &request).await,
                    (SdoAction::Read, Some(value)) => {
                        bail!("a read takes no value ('{value}') (hint: canopen sdo ... write {} {value} --type T)", request.object)
                    }
                    (SdoAction::Write, Some(value)) => write(&mut bus, &request, &value).await,
                    (SdoAction::Write, None) => bail!("a write needs a value (hint: canopen sdo ... write {} 1000 --type u16)", request.object),
                }
            }
            CanopenCommand::Nmt { transport, node, command } => {
                let mut bus = open(&transport)?;
                bus.send(&command.frame(node.0)).await.context("sending the NMT command")?;
                Ok(ExitCode::SUCCESS)
            }
        }
    })
}

fn open(text: &str) -> Result<AnyTransport> {
    let spec = TransportSpec::parse(text)?;
    AnyTransport::open(&spec).with_context(|| format!("opening {spec}"))
}

/// One object of one node, and how long to wait for each answer.
struct SdoRequest {
    node: NodeId,
    object: Address,
    data_type: Option<DataType>,
    wait: Duration,
}

async fn read(bus: &mut AnyTransport, request: &SdoRequest) -> Result<ExitCode> {
    let bytes = transfer(bus, request.node, request.wait, SdoClient::upload(request.object)).await?;
    match request.data_type {
        Some(data_type) => {
            let value = data_type.decode(&bytes).with_context(|| at(request))?;
            out!("{value}")?;
        }
        None => out!("{} ({} bytes){}", to_hex(&bytes), bytes.len(), as_unsigned(&bytes))?,
    }
    Ok(ExitCode::SUCCESS)
}

/// The bytes of an untyped read of 1, 2, 4 or 8 bytes read as an unsigned integer too.
fn as_unsigned(bytes: &[u8]) -> String {
    match DataType::from_name(&format!("u{}", bytes.len() * 8)) {
        Ok(unsigned) => unsigned
            .decode(bytes)
            .map_or_else(|_| String::new(), |v| format!(" = {v} as u{}", bytes.len() * 8)),
        Err(_) => String::new(),
    }
}

async fn write(bus: &mut AnyTransport, request: &SdoRequest, value: &str) -> Result<ExitCode> {
    let Some(data_type) = request.data_type else {
        bail!("a write needs the value's type (hint: --type u16; the device's EDS gives each object's)")
    };
    let bytes = data_type.encode(value).with_context(|| at(request))?;
    transfer(bus, request.node, request.wait, SdoClient::download(request.object, bytes)).await?;
    Ok(ExitCode::SUCCESS)
}

fn at(request: &SdoRequest) -> String {
    format!("node {}, object {}", request.node, request.object)
}

/// The longest one transfer may take in all, however its node answers each segment.
const TRANSFER_LIMIT: Duration = Duration::from_secs(60);

/// Runs one SDO transfer to its end (within [`TRANSFER_LIMIT`]); its error names the node and
/// the object.
async fn transfer(
    bus: &mut AnyTransport,
    node: NodeId,
    wait: Duration,
    (mut client, first): (SdoClient, [u8; 8]),
) -> Result<Vec<u8>> {
    let object = client.address();
    let mut request = first;
    let limit = Instant::now() + TRANSFER_LIMIT;
    loop {
        if Instant::now() >= limit {
            send_request(bus, node, &client.timed_out()).await?;
            bail!(
                "node {node}, object {object}: the transfer took longer than {} s; aborted (hint: a node that answers segment after segment without ending it)",
                TRANSFER_LIMIT.as_secs()
            );
        }
        send_request(bus, node, &request).await?;
        let step = match await_response(bus, node, wait).await? {
            Some(payload) => client.on_response(&payload),
            None => {
                send_request(bus, node, &client.timed_out()).await?;
                SdoStep::Failed(SdoError::TimedOut, None)
            }
        };
        match step {
            SdoStep::Send(next) => request = next,
            SdoStep::Uploaded(bytes) => return Ok(bytes),
            SdoStep::Downloaded => return Ok(Vec::new()),
            SdoStep::Failed(error, abort) => {
                if let Some(abort) = abort {
                    send_request(bus, node, &abort).await?;
                }
                return Err(anyhow::Error::new(error).context(format!("node {node}, object {object}")));
            }
        }
    }
}

async fn send_request(bus: &mut AnyTransport, node: NodeId, payload: &[u8; 8]) -> Result<()> {
    let frame = Frame::classic(cob_id(sdo::REQUEST_BASE, node), payload).expect("8 bytes");
    bus.send(&frame).await.with_context(|| format!("sending {frame}"))
}

/// The next SDO response of `node` within `wait` (other frames are passed over).
async fn await_response(bus: &mut AnyTransport, node: NodeId, wait: Duration) -> Result<Option<Vec<u8>>> {
    let deadline = Instant::now() + wait;
    let response = cob_id(sdo::RESPONSE_BASE, node);
    loop {
        match timeout_at(deadline, bus.recv()).await {
            Err(_) => return Ok(None),
            Ok(received) => {
                let received = received.context("receiving")?;
                if received.frame.id() == response {
                    return Ok(Some(received.frame.data().to_vec()));
                }
            }
        }
    }
}

/// Asks every node for its device type at once, then reads the answering nodes' identities the
/// same way, one sub-index for every node at once: a scan takes five waits however many nodes
/// answer, and a node silent at a sub-index is asked for no more of its identity.
async fn scan(bus: &mut AnyTransport, wait: Duration) -> Result<ExitCode> {
    let device_type = Address { index: 0x1000, subindex: 0 };
    let found = read_from_all(bus, NodeId::all().collect(), device_type, wait).await?;
    if found.is_empty() {
        out!("no node answered within {} ms", wait.as_millis())?;
        return Ok(ExitCode::from(1));
    }
    let mut identities: std::collections::BTreeMap<NodeId, Vec<String>> = std::collections::BTreeMap::new();
    let mut asking: Vec<NodeId> = found.keys().copied().collect();
    for subindex in 1..=4 {
        let answers = read_from_all(bus, asking.clone(), Address { index: 0x1018, subindex }, wait).await?;
        for node in &asking {
            let entry = answers.get(node).map_or_else(|| "-".to_owned(), |bytes| identity_entry(bytes));
            identities.entry(*node).or_default().push(entry);
        }
        asking.retain(|node| answers.contains_key(node));
    }
    out!("node  device type          vendor id   product     revision    serial")?;
    for (node, bytes) in found {
        let mut entries = identities.remove(&node).unwrap_or_default();
        entries.resize(4, "-".to_owned());
        let identity: Vec<String> = entries.iter().map(|e| format!("{e:<10}")).collect();
        out!("{node:>4}  {}  {}", describe_device_type(&bytes), identity.join("  "))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Reads `address` from every one of `nodes` at once (expedited uploads), the answers that come
/// within `wait` by node.
async fn read_from_all(
    bus: &mut AnyTransport,
    nodes: Vec<NodeId>,
    address: Address,
    wait: Duration,
) -> Result<std::collections::BTreeMap<NodeId, Vec<u8>>> {
    for node in &nodes {
        send_request(bus, *node, &SdoClient::upload(address).1).await?;
    }
    let mut found = std::collections::BTreeMap::new();
    let deadline = Instant::now() + wait;
    while found.len() < nodes.len() {
        let Ok(received) = timeout_at(deadline, bus.recv()).await else { break };
        let frame = received.context("receiving")?.frame;
        if let Some(node) = responder(&frame).filter(|n| nodes.contains(n)) {
            let (mut client, _) = SdoClient::upload(address);
            if let SdoStep::Uploaded(bytes) = client.on_response(frame.data()) {
                found.insert(node, bytes);
            }
        }
    }
    Ok(found)
}

/// An identity entry: a 32-bit value in hexadecimal, or the bytes as they came.
fn identity_entry(bytes: &[u8]) -> String {
    <[u8; 4]>::try_from(bytes)
        .map_or_else(|_| to_hex(bytes), |raw| format!("{:08X}", u32::from_le_bytes(raw)))
}

fn responder(frame: &Frame) -> Option<NodeId> {
    let CanId::Standard(id) = frame.id() else { return None };
    id.checked_sub(sdo::RESPONSE_BASE).filter(|n| *n <= 0x7F).and_then(|n| NodeId::new(n as u8))
}

/// Object 0x1000: the device profile number (401 I/O, 402 drives) and additional information.
fn describe_device_type(bytes: &[u8]) -> String {
    match <[u8; 4]>::try_from(bytes) {
        Ok(raw) => {
            let value = u32::from_le_bytes(raw);
            format!("{value:08X} (CiA {:<3})", value & 0xFFFF)
        }
        Err(_) => format!("{:<19}", to_hex(bytes)),
    }
}
