//! Recording a session on the cold side: `bus.log` (every frame read and written, through the
//! bridge's bounded tap), `cycles.bin` (a row per cycle from the pool of preallocated rows) and
//! `commands.log` (every command applied, with its cycle: JSON lines), each written by a thread
//! of its own so the cycle never waits for a disk. A directory that holds a recording already is
//! refused: a recording is never overwritten.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::{SystemTime, UNIX_EPOCH};

use super::RigError;
use crate::cycle::{Bridge, Command, TapRecord};
use crate::record::{self, SessionHeader};
use crate::transport::CanTransport;

/// Cycle rows the cold side may fall behind by before rows are dropped (10 s at 100 Hz).
pub const CYCLE_ROWS_IN_FLIGHT: usize = 1024;

/// Frames the cold side may fall behind by before frames are dropped.
pub const FRAMES_IN_FLIGHT: usize = 65_536;

/// The file of a recording's applied commands.
pub const COMMANDS_FILE: &str = "commands.log";

/// One line of `commands.log`.
#[derive(serde::Serialize, serde::Deserialize)]
struct CommandLine {
    tick: u64,
    #[serde(flatten)]
    command: Command,
}

/// The recorder threads of a session.
#[derive(Debug)]
pub(super) struct Recording {
    threads: Vec<(&'static str, JoinHandle<std::io::Result<()>>)>,
    dir: PathBuf,
}

/// The real-time ends of a recording, to be attached to the bridge between two cycles.
#[derive(Debug)]
pub(super) struct RecorderEnds {
    tap: SyncSender<TapRecord>,
    command_tap: SyncSender<(u64, Command)>,
    cycles: record::CycleRecorder,
}

impl RecorderEnds {
    /// From the next cycle on, `bridge` hands every frame, command and cycle row to these ends.
    pub(super) fn attach<T: CanTransport>(self, bridge: &mut Bridge<T>) {
        bridge.set_tap(self.tap);
        bridge.set_command_tap(self.command_tap);
        bridge.set_cycle_recorder(self.cycles);
    }
}

/// Starts the recorder threads into `dir`, which must not hold a recording already; returns
/// them and the ends the bridge must be given.
pub(super) fn start(dir: &Path, header: &SessionHeader) -> Result<(Recording, RecorderEnds), RigError> {
    let io = |what: String| move |error: std::io::Error| RigError::Io { what, error };
    if dir.join("cycles.bin").exists() || dir.join("bus.log").exists() {
        return Err(RigError::RecordingExists(dir.to_path_buf()));
    }
    std::fs::create_dir_all(dir).map_err(io(format!("cannot create {}", dir.display())))?;
    let create = |name: &str| {
        let path = dir.join(name);
        std::fs::File::create(&path)
            .map(BufWriter::new)
            .map_err(io(format!("cannot create {}", path.display())))
    };
    let (frames_out, cycles_out, commands_out) =
        (create("bus.log")?, create("cycles.bin")?, create(COMMANDS_FILE)?);
    let (tap, frames) = sync_channel(FRAMES_IN_FLIGHT);
    let (command_tap, commands) = sync_channel(crate::cycle::commands::COMMAND_BOX_SIZE * 4);
    let (cycles, sink) = record::cycle_pool(header.layout.width(), CYCLE_ROWS_IN_FLIGHT);
    let mut cycles_out = cycles_out;
    record::write_header(&mut cycles_out, header)
        .and_then(|()| cycles_out.flush())
        .map_err(io("cannot write cycles.bin".into()))?;
    let spawn = |name: &'static str, work: Box<dyn FnOnce() -> std::io::Result<()> + Send>| {
        let path = dir.join(name);
        let said_at_once = move || {
            let written = work();
            if let Err(error) = &written {
                tracing::error!(
                    "{}: {}: recording of this file stopped (the session runs on)",
                    path.display(),
                    crate::text::lowercase_first(&error.to_string())
                );
            }
            written
        };
        std::thread::Builder::new().name(format!("hilbridge-{name}")).spawn(said_at_once).map(|t| (name, t))
    };
    let interfaces = header.interfaces.clone();
    let threads = vec![
        spawn("bus.log", Box::new(move || write_frames(frames_out, frames, &interfaces)))
            .map_err(io("cannot start the frame recorder".into()))?,
        spawn("cycles.bin", Box::new(move || write_cycles(cycles_out, sink)))
            .map_err(io("cannot start the cycle recorder".into()))?,
        spawn("commands.log", Box::new(move || write_commands(commands_out, commands)))
            .map_err(io("cannot start the command recorder".into()))?,
    ];
    Ok((Recording { threads, dir: dir.to_path_buf() }, RecorderEnds { tap, command_tap, cycles }))
}

impl Recording {
    /// The directory it writes into.
    pub(super) fn dir(&self) -> &Path {
        &self.dir
    }

    /// Waits for every recorder to write out what it was handed (the bridge's taps must be
    /// closed first, which ends their input).
    pub(super) fn finish(self) -> Result<(), RigError> {
        for (name, thread) in self.threads {
            let what = format!("{}: {name}", self.dir.display());
            thread
                .join()
                .map_err(|_| RigError::Panicked(format!("the {name} recorder")))?
                .map_err(|error| RigError::Io { what, error })?;
        }
        Ok(())
    }
}

fn write_frames(
    mut out: impl Write,
    records: Receiver<TapRecord>,
    interfaces: &[String],
) -> std::io::Result<()> {
    for record in records {
        let ns = record.timestamp_ns.unwrap_or_else(|| {
            SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
        });
        record::write_frame(&mut out, ns, &interfaces[record.bus], &record.frame)?;
    }
    out.flush()
}

fn write_cycles(mut out: impl Write, sink: record::CycleSink) -> std::io::Result<()> {
    for row in sink.rows.iter() {
        record::write_row(&mut out, &row)?;
        let _ = sink.free.try_send(row);
    }
    out.flush()
}

fn write_commands(mut out: impl Write, commands: Receiver<(u64, Command)>) -> std::io::Result<()> {
    for (tick, command) in commands {
        serde_json::to_writer(&mut out, &CommandLine { tick, command })?;
        writeln!(out)?;
    }
    out.flush()
}

/// The commands a recording applied, by cycle, in order; a recording without `commands.log`
/// (made before commands existed) applied none. A line that does not parse names its number.
pub fn read_commands(dir: &Path) -> Result<Vec<(u64, Command)>, String> {
    let path = dir.join(COMMANDS_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(error) => return Err(format!("cannot read {}: {error}", path.display())),
    };
    text.lines()
        .enumerate()
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(index, line)| {
            let parsed: CommandLine =
                serde_json::from_str(line).map_err(|e| format!("{}:{}: {e}", path.display(), index + 1))?;
            Ok((parsed.tick, parsed.command))
        })
        .collect()
}
