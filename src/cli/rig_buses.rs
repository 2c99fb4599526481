//! The rig's buses as a commissioning command sees them: the transports `--bus NAME=TRANSPORT`
//! names, every from_rig frame decoded through the channel map as it arrives (each signal's
//! value handed on, the latest kept, each message's last arrival noted), and frames sent.

use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

use hilbridge::frame::{Frame, FrameKind};
use hilbridge::profile::{ChannelMap, Direction};
use hilbridge::transport::{AnyTransport, CanTransport};

/// Frames one [`RigBuses::pump`] reads from a bus at most.
const MAX_FRAMES_PER_PUMP: usize = 4096;

/// The rig's buses, opened.
pub(super) struct RigBuses {
    transports: Vec<Option<AnyTransport>>,
    last_seen: Vec<Option<Instant>>,
    latest: Vec<Option<f64>>,
    scratch: Vec<f64>,
}

impl RigBuses {
    /// Opens the transports given for the map's buses (a bus not given is not read).
    pub(super) fn open(map: &ChannelMap, given: &[String]) -> Result<RigBuses> {
        let mut transports = Vec::new();
        for spec in super::run::given_specs(map, given)? {
            transports.push(
                spec.map(|s| AnyTransport::open(&s).with_context(|| format!("opening {s}"))).transpose()?,
            );
        }
        Ok(RigBuses {
            transports,
            last_seen: vec![None; map.messages.len()],
            latest: vec![None; map.signals.len()],
            scratch: vec![0.0; 512],
        })
    }

    /// Refuses a message whose bus has no transport, naming the flag that gives it one.
    pub(super) fn require(&self, map: &ChannelMap, message: usize, what: &str) -> Result<()> {
        let bus = map.messages[message].bus;
        if self.transports[bus].is_none() {
            let name = &map.buses[bus].name;
            bail!(
                "{what} is on bus {name} (message {}), which has no transport (hint: --bus {name}=socketcan:can0)",
                map.messages[message].name
            );
        }
        Ok(())
    }

    /// Reads every frame waiting on every bus; each from_rig signal's value goes to `each` (by
    /// signal index) with the time it arrived.
    pub(super) fn pump(&mut self, map: &ChannelMap, mut each: impl FnMut(usize, f64, Instant)) {
        for bus in 0..self.transports.len() {
            for _ in 0..MAX_FRAMES_PER_PUMP {
                let Some(transport) = self.transports[bus].as_mut() else { break };
                let Ok(Some(received)) = transport.try_recv() else { break };
                self.take(map, bus, &received.frame, &mut each);
            }
        }
    }

    fn take(
        &mut self,
        map: &ChannelMap,
        bus: usize,
        frame: &Frame,
        each: &mut impl FnMut(usize, f64, Instant),
    ) {
        if frame.kind() == FrameKind::Error || frame.kind() == FrameKind::Remote {
            return;
        }
        let Some(message) = map.message_on(bus, frame.id()) else { return };
        let spec = &map.messages[message];
        if spec.direction != Direction::FromRig || frame.len() != usize::from(spec.dlc) {
            return;
        }
        let now = Instant::now();
        self.last_seen[message] = Some(now);
        hilbridge::codec::decode_message(map.codecs_of(message), frame.padded(), &mut self.scratch);
        for (index, &value) in self.scratch[..spec.signals.len()].iter().enumerate() {
            if map.signals[spec.signals.start + index].multiplexed.is_some()
                && !map.is_present(message, index, frame.padded())
            {
                continue;
            }
            let signal = spec.signals.start + index;
            self.latest[signal] = Some(value);
            each(signal, value, now);
        }
    }

    /// The latest value of a signal, if a frame of it has arrived.
    pub(super) fn latest(&self, signal: usize) -> Option<f64> {
        self.latest[signal]
    }

    /// How long ago a message last arrived (`None`: never).
    pub(super) fn age(&self, message: usize) -> Option<Duration> {
        self.last_seen[message].map(|at| at.elapsed())
    }

    /// Sends a frame on bus `bus` (a bus without a transport sends nothing); false when the
    /// transport refused it.
    pub(super) fn send(&mut self, bus: usize, frame: &Frame) -> bool {
        self.transports[bus].as_mut().is_none_or(|t| t.try_send(frame).is_ok())
    }
}
