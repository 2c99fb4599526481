//! The rig as a library: a session resolved from its files ([`plan`]), started on its
//! transports, and a [`RigHandle`] to watch and command it while it runs. `run`, `demo` and
//! `replay` all build their bridge here; the CLI only parses arguments and prints.
//!
//! ```text
//!   Plan::resolve(request) ──► Plan::start(transports, recording) ──► RigHandle
//!                                    │                                  │ snapshot()  (cold side reads)
//!                       cycle thread: drain command box → Bridge::step  │ commands()  (bounded box in)
//!                                    → publish snapshot (try_lock)      │ stop()      (park, final frames, join)
//!                       recorder threads: bus.log, cycles.bin, commands.log
//! ```
//!
//! The cycle thread never waits on the cold side: the command box and the recorders' hand-offs
//! are bounded and non-blocking, the snapshot is published with `try_lock` into vectors sized at
//! start. A front end (the instructor station, a DIS gateway) attaches to a running rig through
//! the handle only: what it reads is the snapshot, what it changes goes through the command box.

pub mod plan;
pub mod recording;
pub mod replay;
pub mod snapshot;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use crate::cycle::commands::command_box;
use crate::cycle::pacing::{LiveStats, run_paced};
use crate::cycle::realtime::{RealtimeError, RealtimeRequest, prepare_cycle_thread};
use crate::cycle::{Bridge, CommandSender};
use crate::record::SessionHeader;
use crate::transport::CanTransport;
pub use plan::{Plan, PlanError, PlanRequest};
use recording::{RecorderEnds, Recording};
pub use snapshot::{RigInfo, Snapshot};

/// Cycles between snapshots are at most this many per second's worth: a front end sees about
/// 50 updates a second whatever the cycle rate.
const SNAPSHOTS_PER_S: f64 = 50.0;

/// A rig that cannot start, or did not stop cleanly.
#[derive(Debug)]
pub enum RigError {
    /// The transports do not match the channel map's buses.
    Buses {
        /// Buses the map has.
        expected: usize,
        /// Transports given.
        given: usize,
    },
    /// A recording directory holds a recording already.
    RecordingExists(PathBuf),
    /// A file or thread could not be made or written.
    Io {
        /// What was being done.
        what: String,
        /// The operating system's reason.
        error: std::io::Error,
    },
    /// A thread of the rig panicked.
    Panicked(String),
    /// Recording was asked to start while recording, or to stop while not.
    Recording(&'static str),
    /// The kernel refused the real-time cycle `run --realtime` asked for.
    Realtime(RealtimeError),
}

impl std::fmt::Display for RigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RigError::Buses { expected, given } => {
                write!(f, "the channel map has {expected} buses but {given} transports were given")
            }
            RigError::RecordingExists(dir) => write!(
                f,
                "{} holds a recording already (hint: record into a new directory; a recording is never overwritten)",
                dir.display()
            ),
            RigError::Io { what, error } => write!(f, "{what}: {error}"),
            RigError::Panicked(what) => write!(f, "{what} panicked"),
            RigError::Recording(what) => f.write_str(what),
            RigError::Realtime(why) => why.fmt(f),
        }
    }
}

impl std::error::Error for RigError {}

/// A running rig: the cycle thread at its absolute deadlines, the recorders, and what the cold
/// side may see and do (its [`RigLink`]).
#[derive(Debug)]
pub struct RigHandle<T: CanTransport> {
    stop: Arc<AtomicBool>,
    cycle: JoinHandle<Bridge<T>>,
    link: RigLink,
}

/// What a front end (the instructor's station, a DIS gateway) holds of a running rig: the
/// snapshot to read, the command box to change it through, the statistics, and the recorder
/// to start and stop. Cloneable and `Send`; holding one never delays a cycle.
#[derive(Clone, Debug)]
pub struct RigLink {
    snapshot: Arc<Mutex<Snapshot>>,
    info: Arc<RigInfo>,
    commands: CommandSender,
    stats: Arc<LiveStats>,
    recorder: Arc<Mutex<RecorderSlot>>,
}

/// The recording a rig makes now, if any, and how to hand the cycle its recorders.
#[derive(Debug)]
struct RecorderSlot {
    recording: Option<Recording>,
    control: SyncSender<RecorderControl>,
    header: SessionHeader,
}

/// What the cold side hands the cycle thread between cycles: a recording's ends to attach, or
/// the word to detach them.
#[derive(Debug)]
enum RecorderControl {
    Attach(Box<RecorderEnds>),
    Detach,
}

/// Attaches or detaches the recorders the cold side has asked for (between cycles).
fn apply_recorder_control<T: CanTransport>(control: &Receiver<RecorderControl>, bridge: &mut Bridge<T>) {
    while let Ok(request) = control.try_recv() {
        match request {
            RecorderControl::Attach(ends) => ends.attach(bridge),
            RecorderControl::Detach => {
                bridge.close_tap();
                bridge.close_cycle_recorder();
            }
        }
    }
}

impl Plan {
    /// Starts this plan's bridge on `transports` (one per logical bus, in bus order; a
    /// recording names them `interfaces`), recording into `record` if given.
    pub fn start<T: CanTransport + Send + 'static>(
        self,
        transports: Vec<T>,
        interfaces: Vec<String>,
        record: Option<&Path>,
    ) -> Result<RigHandle<T>, RigError> {
        if transports.len() != self.map.buses.len() {
            return Err(RigError::Buses { expected: self.map.buses.len(), given: transports.len() });
        }
        let header = self.header(interfaces);
        let realtime = self.realtime;
        let bridge = self.bridge(transports);
        start(bridge, realtime, record, header)
    }
}

/// Starts the cycle thread, which prepares itself (timer slack; under `realtime` SCHED_FIFO,
/// its CPU, locked memory) and says how that went before it runs a cycle; only then is the
/// recording made (so a refused start leaves no directory behind) and the thread let go, its
/// recorders attached before its first cycle.
fn start<T: CanTransport + Send + 'static>(
    mut bridge: Bridge<T>,
    realtime: Option<RealtimeRequest>,
    record: Option<&Path>,
    header: SessionHeader,
) -> Result<RigHandle<T>, RigError> {
    let (recorders, recorder_control) = sync_channel(2);
    let (commands, box_) = command_box(bridge.vehicle().failures());
    bridge.set_command_box(box_);
    let info = RigInfo { realtime, ..RigInfo::of(&bridge) };
    let snapshot = Arc::new(Mutex::new(Snapshot::of(&bridge)));
    let stop = Arc::new(AtomicBool::new(false));
    let stats = Arc::new(LiveStats::default());
    let every = (bridge.rate_hz() / SNAPSHOTS_PER_S).round().max(1.0) as u64;
    let (prepared_tx, prepared) = sync_channel(1);
    let (go, go_rx) = sync_channel::<()>(1);
    let cycle = {
        let (stop, stats, snapshot) = (stop.clone(), stats.clone(), snapshot.clone());
        let rate = bridge.rate_hz();
        std::thread::Builder::new()
            .name("hilbridge-cycle".into())
            .spawn(move || {
                let ready = prepare_cycle_thread(realtime.as_ref());
                let refused = ready.is_err();
                let _ = prepared_tx.send(ready);
                if refused || go_rx.recv().is_err() {
                    return bridge;
                }
                let before = |bridge: &mut Bridge<T>| apply_recorder_control(&recorder_control, bridge);
                run_paced(&mut bridge, rate, &stop, &stats, before, |report, bridge| {
                    if report.tick % every == 0
                        && let Ok(mut slot) = snapshot.try_lock()
                    {
                        slot.fill(report, bridge);
                    }
                });
                bridge
            })
            .map_err(|error| RigError::Io { what: "cannot start the cycle thread".into(), error })?
    };
    let recording = match prepared_then_recording(&prepared, record, &header) {
        Ok(Some((recording, ends))) => {
            recorders.send(RecorderControl::Attach(Box::new(ends))).expect("the control channel is empty");
            Some(recording)
        }
        Ok(None) => None,
        Err(error) => {
            drop(go);
            let _ = cycle.join();
            return Err(error);
        }
    };
    go.send(()).expect("the cycle thread waits for the word");
    let recorder = Arc::new(Mutex::new(RecorderSlot { recording, control: recorders, header }));
    let link = RigLink { snapshot, info: Arc::new(info), commands, stats, recorder };
    Ok(RigHandle { stop, cycle, link })
}

/// Waits for the cycle thread's word on its preparation; if it is ready, starts the recording.
fn prepared_then_recording(
    prepared: &Receiver<Result<(), RealtimeError>>,
    record: Option<&Path>,
    header: &SessionHeader,
) -> Result<Option<(Recording, RecorderEnds)>, RigError> {
    match prepared.recv() {
        Ok(Ok(())) => record.map(|dir| recording::start(dir, header)).transpose(),
        Ok(Err(why)) => Err(RigError::Realtime(why)),
        Err(_) => Err(RigError::Panicked("the cycle thread, preparing,".into())),
    }
}

impl RigLink {
    /// The rig as it stood at its last published cycle.
    pub fn snapshot(&self) -> Snapshot {
        self.snapshot.lock().map_or_else(|poisoned| poisoned.into_inner().clone(), |s| s.clone())
    }

    /// Reads the rig's last published cycle in place, under its lock, without copying it: for
    /// a cold-side thread that needs a few values each cycle (keep `read` short: the cycle
    /// skips publishing while it runs).
    pub fn read_snapshot<R>(&self, read: impl FnOnce(&Snapshot) -> R) -> R {
        match self.snapshot.lock() {
            Ok(snapshot) => read(&snapshot),
            Err(poisoned) => read(&poisoned.into_inner()),
        }
    }

    /// What names the snapshot's entries.
    pub fn info(&self) -> &RigInfo {
        &self.info
    }

    /// The command box's sending end (cloneable; checks every command, never blocks).
    pub fn commands(&self) -> CommandSender {
        self.commands.clone()
    }

    /// The cycle-time and wake-up statistics.
    pub fn stats(&self) -> &LiveStats {
        &self.stats
    }

    fn slot(&self) -> std::sync::MutexGuard<'_, RecorderSlot> {
        self.recorder.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Starts recording the running session into `dir` (which must not hold a recording) from
    /// the next cycle on: `bus.log`, `cycles.bin` and `commands.log` as at the start, the header
    /// saying after which cycle it began (such a recording plots and plays onto a bus; only one
    /// made from the session's start replays).
    pub fn start_recording(&self, dir: &Path) -> Result<(), RigError> {
        let first_tick = self.snapshot().report.tick.max(1);
        let mut slot = self.slot();
        if slot.recording.is_some() {
            return Err(RigError::Recording("the rig is recording already (hint: stop_recording first)"));
        }
        let header = SessionHeader { first_tick, ..slot.header.clone() };
        let (recording, ends) = recording::start(dir, &header)?;
        slot.control
            .send(RecorderControl::Attach(Box::new(ends)))
            .map_err(|_| RigError::Recording("the cycle thread has ended"))?;
        slot.recording = Some(recording);
        Ok(())
    }

    /// Stops recording: the cycle lets go of the recorders between two cycles, and they write
    /// out what they hold.
    pub fn stop_recording(&self) -> Result<(), RigError> {
        let mut slot = self.slot();
        let recording = slot.recording.take().ok_or(RigError::Recording("the rig is not recording"))?;
        slot.control
            .send(RecorderControl::Detach)
            .map_err(|_| RigError::Recording("the cycle thread has ended"))?;
        recording.finish()
    }

    /// Where the rig records now, if it does.
    pub fn recording_dir(&self) -> Option<PathBuf> {
        self.slot().recording.as_ref().map(|r| r.dir().to_path_buf())
    }
}

impl<T: CanTransport> RigHandle<T> {
    /// What a front end holds of this rig.
    pub fn link(&self) -> RigLink {
        self.link.clone()
    }

    /// The rig as it stood at its last published cycle.
    pub fn snapshot(&self) -> Snapshot {
        self.link.snapshot()
    }

    /// What names the snapshot's entries.
    pub fn info(&self) -> &RigInfo {
        self.link.info()
    }

    /// The command box's sending end (cloneable; checks every command, never blocks).
    pub fn commands(&self) -> CommandSender {
        self.link.commands()
    }

    /// The cycle-time and wake-up statistics.
    pub fn stats(&self) -> &LiveStats {
        self.link.stats()
    }

    /// False once the cycle thread has ended (it only ends on [`RigHandle::stop`], or a panic).
    pub fn is_running(&self) -> bool {
        !self.cycle.is_finished()
    }

    /// Starts recording into `dir` from the next cycle on ([`RigLink::start_recording`]).
    pub fn start_recording(&mut self, dir: &Path) -> Result<(), RigError> {
        self.link.start_recording(dir)
    }

    /// Stops recording ([`RigLink::stop_recording`]).
    pub fn stop_recording(&mut self) -> Result<(), RigError> {
        self.link.stop_recording()
    }

    /// True while the rig records.
    pub fn is_recording(&self) -> bool {
        self.link.recording_dir().is_some()
    }

    /// Stops the rig as SIGINT and SIGTERM do: every output ramps to neutral and the motion base
    /// parks (within the shutdown limit), the final frames go out, the cycle thread ends, the
    /// recorders write out what they hold. Returns the bridge as it ended.
    pub fn stop(self) -> Result<Bridge<T>, RigError> {
        self.stop.store(true, Ordering::Relaxed);
        let mut bridge = self.cycle.join().map_err(|_| RigError::Panicked("the cycle thread".into()))?;
        bridge.close_command_box();
        bridge.close_tap();
        bridge.close_cycle_recorder();
        if let Some(recording) = self.link.slot().recording.take() {
            recording.finish()?;
        }
        Ok(bridge)
    }
}
