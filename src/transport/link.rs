//! A CAN interface's link through rtnetlink, as `ip link` sets and shows it: bring a
//! controller up at a bit rate (sample point, CAN FD data rate, automatic restart after bus-off,
//! transmit queue length), bring it down, and read its state (error-active, warning, passive,
//! bus-off), error counters, bit timing, clock, controller statistics (restarts, bus-off count,
//! arbitration lost) and traffic counters. The CAN attributes go through the socketcan crate's
//! netlink support; the link kind, `IFLA_STATS64`, the controller's `IFLA_INFO_XSTATS` and the
//! queue length, which it does not read or set, through [`rtnl`].

pub mod rtnl;

use socketcan::{CanCtrlMode, CanInterface, nl::CanState};

use crate::capabilities::{self, CAP_NET_ADMIN};

/// How to bring a CAN interface up.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinkSettings {
    /// Nominal (arbitration) bit rate, bit/s; `None` for a virtual interface, which has none.
    pub bitrate: Option<u32>,
    /// Sample point as a fraction of the bit (0.875), or the driver's choice.
    pub sample_point: Option<f64>,
    /// CAN FD: the data phase's bit rate, bit/s.
    pub data_bitrate: Option<u32>,
    /// The data phase's sample point.
    pub data_sample_point: Option<f64>,
    /// Restart this long after bus-off, ms (0: never by itself).
    pub restart_ms: Option<u32>,
    /// Transmit queue length, frames.
    pub txqueuelen: Option<u32>,
}

/// What a link operation could not do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkError {
    /// No interface of that name.
    NoSuchInterface(String),
    /// The caller may not change links (not root, no CAP_NET_ADMIN).
    NotPermitted {
        /// The interface.
        iface: String,
        /// What was being done.
        what: &'static str,
    },
    /// A virtual interface (vcan, vxcan) was given a bit rate.
    VirtualHasNoBitrate {
        /// The interface.
        iface: String,
        /// Its link kind.
        kind: String,
    },
    /// A controller was brought up without a bit rate.
    BitrateNeeded(String),
    /// A value the kernel or the controller refused.
    Refused {
        /// The interface.
        iface: String,
        /// What was being set, with its value.
        what: String,
        /// The kernel's reason.
        reason: String,
        /// What to try instead.
        hint: String,
    },
    /// A setting outside what any CAN controller takes.
    Invalid(String),
    /// The interface is not a CAN interface.
    NotCan {
        /// The interface.
        iface: String,
        /// Its link kind.
        kind: String,
    },
}

impl std::fmt::Display for LinkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinkError::NoSuchInterface(iface) => {
                write!(f, "no interface '{iface}' (hint: {})", super::missing_interface_hint(iface))
            }
            LinkError::NotPermitted { iface, what } => write!(
                f,
                "cannot {what} {iface}: operation not permitted (hint: run as root or with CAP_NET_ADMIN, as the systemd unit in deploy/ does)"
            ),
            LinkError::VirtualHasNoBitrate { iface, kind } => write!(
                f,
                "{iface} is a virtual CAN interface ({kind}): it has no bit rate or controller (hint: `bus up {iface}` without --bitrate)"
            ),
            LinkError::BitrateNeeded(iface) => write!(
                f,
                "{iface} is a CAN controller: it needs --bitrate (hint: --bitrate 500000, the rig's bus rate)"
            ),
            LinkError::Refused { iface, what, reason, hint } => {
                write!(f, "{iface} refused {what}: {reason} (hint: {hint})")
            }
            LinkError::Invalid(why) => f.write_str(why),
            LinkError::NotCan { iface, kind } => write!(
                f,
                "{iface} is not a CAN interface (link kind {}) (hint: `ip -details link show {iface}`)",
                if kind.is_empty() { "none".to_owned() } else { format!("'{kind}'") }
            ),
        }
    }
}

impl std::error::Error for LinkError {}

/// The errno inside a socketcan error, if it carries one.
fn errno_of(error: &socketcan::Error) -> Option<i32> {
    match error {
        socketcan::Error::Io(io) => io.raw_os_error(),
        socketcan::Error::Nl(nl) => nl.errno(),
        _ => None,
    }
}

fn reason(errno: Option<i32>, error: &dyn std::fmt::Display) -> String {
    errno.map_or_else(
        || error.to_string(),
        |e| std::io::Error::from_raw_os_error(e).to_string().to_lowercase(),
    )
}

/// A step of bringing a link up or down, with what a refusal of it means.
struct Step<'a> {
    iface: &'a str,
    what: String,
    hint: &'a str,
}

impl Step<'_> {
    fn run(&self, result: Result<(), socketcan::Error>) -> Result<(), LinkError> {
        let Err(error) = result else { return Ok(()) };
        Err(self.refused(errno_of(&error), &error))
    }

    fn refused(&self, errno: Option<i32>, error: &dyn std::fmt::Display) -> LinkError {
        match errno {
            Some(libc::EPERM) | Some(libc::EACCES) => {
                LinkError::NotPermitted { iface: self.iface.to_owned(), what: "configure" }
            }
            Some(libc::ENODEV) => LinkError::NoSuchInterface(self.iface.to_owned()),
            errno => LinkError::Refused {
                iface: self.iface.to_owned(),
                what: self.what.clone(),
                reason: reason(errno, error),
                hint: self.hint.to_owned(),
            },
        }
    }
}

/// Refuses a link change before it is tried when the process may not make it: the socketcan
/// crate reports the kernel's EPERM as a missing acknowledgement.
fn may_change(iface: &str, what: &'static str) -> Result<(), LinkError> {
    if capabilities::holds(CAP_NET_ADMIN) {
        Ok(())
    } else {
        Err(LinkError::NotPermitted { iface: iface.to_owned(), what })
    }
}

fn open(iface: &str) -> Result<(CanInterface, rtnl::LinkFacts), LinkError> {
    let facts = rtnl::link_facts(iface).map_err(|e| match e {
        rtnl::RtnlError::NoSuchInterface => LinkError::NoSuchInterface(iface.to_owned()),
        rtnl::RtnlError::Os(errno) => LinkError::Refused {
            iface: iface.to_owned(),
            what: "a link query".into(),
            reason: reason(Some(errno), &""),
            hint: "the kernel's rtnetlink answered with an error".into(),
        },
        rtnl::RtnlError::Malformed(why) => LinkError::Invalid(format!("{iface}: {why}")),
    })?;
    if !facts.is_can() {
        return Err(LinkError::NotCan { iface: iface.to_owned(), kind: facts.kind.clone() });
    }
    let interface = CanInterface::open_iface(facts.index);
    Ok((interface, facts))
}

/// Tenths of a percent (what the kernel takes) of a sample point given as a fraction.
fn sample_point_tenths(flag: &str, fraction: Option<f64>) -> Result<Option<u32>, LinkError> {
    let Some(fraction) = fraction else { return Ok(None) };
    if !(fraction.is_finite() && fraction > 0.0 && fraction < 1.0) {
        return Err(LinkError::Invalid(format!(
            "{flag} {fraction} is not a fraction of the bit between 0 and 1 (hint: 0.875, CiA's recommendation up to 800 kbit/s)"
        )));
    }
    Ok(Some((fraction * 1000.0).round() as u32))
}

fn check_bitrate(flag: &str, bitrate: Option<u32>, max: u32) -> Result<(), LinkError> {
    match bitrate {
        Some(rate) if rate == 0 || rate > max => Err(LinkError::Invalid(format!(
            "{flag} {rate} is outside 1..={max} bit/s (hint: 125000, 250000, 500000 or 1000000 are the usual rates)"
        ))),
        _ => Ok(()),
    }
}

/// Brings `iface` up with `settings` (down first, since a bit rate cannot change while up), and
/// returns the link as the kernel then reports it.
pub fn bring_up(iface: &str, settings: &LinkSettings) -> Result<LinkStatus, LinkError> {
    check_bitrate("--bitrate", settings.bitrate, 1_000_000)?;
    check_bitrate("--dbitrate", settings.data_bitrate, 15_000_000)?;
    let sample_point = sample_point_tenths("--sample-point", settings.sample_point)?;
    let data_sample_point = sample_point_tenths("--dsample-point", settings.data_sample_point)?;
    let (interface, facts) = open(iface)?;
    let timed =
        settings.bitrate.is_some() || settings.data_bitrate.is_some() || settings.restart_ms.is_some();
    if facts.is_virtual() && timed {
        return Err(LinkError::VirtualHasNoBitrate { iface: iface.to_owned(), kind: facts.kind });
    }
    let bitrate = match settings.bitrate {
        None if !facts.is_virtual() => return Err(LinkError::BitrateNeeded(iface.to_owned())),
        bitrate => bitrate,
    };
    may_change(iface, "configure")?;
    let step = |what: String, hint: &'static str| Step { iface, what, hint };
    step("going down".into(), "is another program holding it?").run(interface.bring_down())?;
    if let Some(bitrate) = bitrate {
        configure_controller(&interface, iface, bitrate, sample_point, settings, data_sample_point)?;
    }
    if let Some(length) = settings.txqueuelen {
        rtnl::set_txqueuelen(facts.index, length).map_err(|e| {
            step(format!("txqueuelen {length}"), "a length of 10 to 1000 frames").refused(e.errno(), &e)
        })?;
    }
    step("going up".into(), "`dmesg | tail` shows what the driver said").run(interface.bring_up())?;
    status(iface)
}

fn configure_controller(
    interface: &CanInterface,
    iface: &str,
    bitrate: u32,
    sample_point: Option<u32>,
    settings: &LinkSettings,
    data_sample_point: Option<u32>,
) -> Result<(), LinkError> {
    let step = |what: String, hint: &'static str| Step { iface, what, hint };
    let fd = settings.data_bitrate.is_some();
    if let Err(error) = interface.set_ctrlmode(CanCtrlMode::Fd, fd) {
        let no_fd = fd && matches!(errno_of(&error), None | Some(libc::EOPNOTSUPP) | Some(libc::EINVAL));
        let fd_step = step(format!("CAN FD {}", if fd { "on" } else { "off" }), "drop --fd and --dbitrate");
        if !no_fd {
            return Err(fd_step.refused(errno_of(&error), &error));
        }
        return Err(fd_step.refused(None, &"the controller is a classic CAN controller, without CAN FD"));
    }
    let rate_hint = "the controller's clock cannot divide to that rate at that sample point; `bus status` shows its clock and limits";
    step(format!("bitrate {bitrate}"), rate_hint).run(interface.set_bitrate(bitrate, sample_point))?;
    if let Some(data) = settings.data_bitrate {
        step(format!("data bitrate {data}"), rate_hint)
            .run(interface.set_data_bitrate(data, data_sample_point))?;
    }
    if let Some(ms) = settings.restart_ms {
        step(format!("restart-ms {ms}"), "0 disables automatic restarts")
            .run(interface.set_restart_ms(ms))?;
    }
    Ok(())
}

/// Brings `iface` down.
pub fn bring_down(iface: &str) -> Result<(), LinkError> {
    let (interface, _) = open(iface)?;
    may_change(iface, "bring down")?;
    Step { iface, what: "going down".into(), hint: "is another program holding it?" }
        .run(interface.bring_down())
}

/// A bit timing as the kernel reports it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BitTiming {
    /// bit/s.
    pub bitrate: u32,
    /// Fraction of the bit.
    pub sample_point: f64,
    /// Time quantum, ns.
    pub tq_ns: u32,
    /// Propagation segment, tq.
    pub prop_seg: u32,
    /// Phase segment 1, tq.
    pub phase_seg1: u32,
    /// Phase segment 2, tq.
    pub phase_seg2: u32,
    /// Synchronisation jump width, tq.
    pub sjw: u32,
    /// Bit-rate prescaler.
    pub brp: u32,
}

impl From<socketcan::nl::CanBitTiming> for BitTiming {
    fn from(t: socketcan::nl::CanBitTiming) -> Self {
        BitTiming {
            bitrate: t.bitrate,
            sample_point: f64::from(t.sample_point) / 1000.0,
            tq_ns: t.tq,
            prop_seg: t.prop_seg,
            phase_seg1: t.phase_seg1,
            phase_seg2: t.phase_seg2,
            sjw: t.sjw,
            brp: t.brp,
        }
    }
}

/// A CAN interface as the kernel reports it (`ip -details -statistics link show`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LinkStatus {
    /// The interface.
    pub iface: String,
    /// The link kind (`can`, `vcan`, `vxcan`).
    pub kind: String,
    /// Administratively up.
    pub up: bool,
    /// The MTU: 16 classic CAN, 72 CAN FD.
    pub mtu: u32,
    /// Transmit queue length, frames.
    pub txqueuelen: u32,
    /// The controller's state (`None` for a virtual interface).
    pub state: Option<&'static str>,
    /// Transmit and receive error counters.
    pub berr: Option<(u16, u16)>,
    /// Nominal bit timing.
    pub bit_timing: Option<BitTiming>,
    /// CAN FD data bit timing.
    pub data_bit_timing: Option<BitTiming>,
    /// The controller's clock, Hz.
    pub clock_hz: Option<u32>,
    /// The controller's name (`sja1000`, `gs_usb`...).
    pub controller: Option<String>,
    /// Automatic restart delay, ms (0: off).
    pub restart_ms: Option<u32>,
    /// CAN FD enabled.
    pub fd: bool,
    /// The controller's statistics.
    pub controller_stats: Option<rtnl::CanDeviceStats>,
    /// Traffic counters.
    pub traffic: rtnl::Traffic,
}

/// The kernel's name of a CAN state, as `ip` prints it.
pub fn state_name(state: CanState) -> &'static str {
    match state {
        CanState::ErrorActive => "ERROR-ACTIVE",
        CanState::ErrorWarning => "ERROR-WARNING",
        CanState::ErrorPassive => "ERROR-PASSIVE",
        CanState::BusOff => "BUS-OFF",
        CanState::Stopped => "STOPPED",
        CanState::Sleeping => "SLEEPING",
    }
}

/// Reads `iface`'s link.
pub fn status(iface: &str) -> Result<LinkStatus, LinkError> {
    let (interface, facts) = open(iface)?;
    let step =
        Step { iface, what: "a CAN parameter query".into(), hint: "the driver reported no CAN parameters" };
    let params = if facts.is_virtual() {
        socketcan::InterfaceCanParams::default()
    } else {
        interface.can_params().map_err(|e| step.refused(errno_of(&e), &e))?
    };
    let controller = params.bit_timing_const.map(|c| {
        let bytes: Vec<u8> = c.name.iter().take_while(|b| **b != 0).map(|b| *b as u8).collect();
        String::from_utf8_lossy(&bytes).into_owned()
    });
    Ok(LinkStatus {
        iface: iface.to_owned(),
        kind: facts.kind.clone(),
        up: facts.up,
        mtu: facts.mtu,
        txqueuelen: facts.txqueuelen,
        state: params.state.map(state_name),
        berr: params.berr_counter.map(|b| (b.txerr, b.rxerr)),
        bit_timing: params.bit_timing.filter(|t| t.bitrate > 0).map(BitTiming::from),
        data_bit_timing: params.data_bit_timing.filter(|t| t.bitrate > 0).map(BitTiming::from),
        clock_hz: params.clock.map(|c| c.freq),
        controller,
        restart_ms: params.restart_ms,
        fd: params.ctrl_mode.is_some_and(|m| m.has_mode(CanCtrlMode::Fd)),
        controller_stats: facts.can_stats,
        traffic: facts.traffic,
    })
}

impl std::fmt::Display for LinkStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let updown = if self.up { "UP" } else { "DOWN" };
        writeln!(f, "{}: {} {updown} mtu {} qlen {}", self.iface, self.kind, self.mtu, self.txqueuelen)?;
        if let Some(state) = self.state {
            write!(f, "    can state {state}")?;
            if let Some((tx, rx)) = self.berr {
                write!(f, " (berr-counter tx {tx} rx {rx})")?;
            }
            writeln!(f, " restart-ms {}", self.restart_ms.unwrap_or(0))?;
        }
        for (label, timing) in [("bitrate", self.bit_timing), ("dbitrate", self.data_bit_timing)] {
            if let Some(t) = timing {
                writeln!(
                    f,
                    "    {label} {} sample-point {:.3} tq {} prop-seg {} phase-seg1 {} phase-seg2 {} sjw {} brp {}",
                    t.bitrate, t.sample_point, t.tq_ns, t.prop_seg, t.phase_seg1, t.phase_seg2, t.sjw, t.brp
                )?;
            }
        }
        if let (Some(name), Some(clock)) = (&self.controller, self.clock_hz) {
            writeln!(f, "    controller {name} clock {clock}{}", if self.fd { " fd" } else { "" })?;
        }
        if let Some(s) = &self.controller_stats {
            writeln!(
                f,
                "    re-started {} bus-errors {} arbit-lost {} error-warn {} error-pass {} bus-off {}",
                s.restarts, s.bus_error, s.arbitration_lost, s.error_warning, s.error_passive, s.bus_off
            )?;
        }
        let t = &self.traffic;
        writeln!(
            f,
            "    RX: bytes {} packets {} errors {} dropped {}",
            t.rx_bytes, t.rx_packets, t.rx_errors, t.rx_dropped
        )?;
        write!(
            f,
            "    TX: bytes {} packets {} errors {} dropped {}",
            t.tx_bytes, t.tx_packets, t.tx_errors, t.tx_dropped
        )
    }
}
