//! Recording a session on the cold side: `bus.log` (every frame read and written, through the
//! bridge's bounded tap), `cycles.bin` (a row per cycle from the pool of preallocated rows) and
//! `commands.log` (every command applied, with its cycle: JSON lines), each written by a thread
//! of its own so the cycle never waits for a disk. A directory that holds any of the three files
//! already is refused, and each is created new without following a link (a symlink planted
//! where a file goes is refused, never written through): a recording is never overwritten and
//! never writes elsewhere. Each command line is flushed as it is written, so a kill loses none;
//! a line cut off by one is read as bus.log's is.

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

/// The files of a recording.
pub const RECORDING_FILES: [&str; 3] = ["bus.log", "cycles.bin", COMMANDS_FILE];

/// A recording folder under `parent` that does not exist yet: `PREFIX-DATE` (UTC, to the
/// second), with `-2`, `-3`... when one of that second exists (a folder made beforehand is never
/// recorded into). A rig restarted by its service records each session beside the last.
pub fn dated_dir(parent: &Path, prefix: &str, now: SystemTime) -> PathBuf {
    let stamp: String = humantime::format_rfc3339_seconds(now)
        .to_string()
        .chars()
        .filter(|c| *c != '-' && *c != ':')
        .collect();
    let free = |name: &str| std::fs::symlink_metadata(parent.join(name)).is_err();
    let base = format!("{prefix}-{stamp}");
    let name = (1..).map(|n| if n == 1 { base.clone() } else { format!("{base}-{n}") }).find(|n| free(n));
    parent.join(name.unwrap_or(base))
}

/// Creates `path` only if nothing is there, not even a link (`O_EXCL` never follows one, and
/// `O_NOFOLLOW` says so twice).
fn create_new(path: &Path) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new().write(true).create_new(true).custom_flags(libc::O_NOFOLLOW).open(path)
}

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
    if RECORDING_FILES.iter().any(|name| std::fs::symlink_metadata(dir.join(name)).is_ok()) {
        return Err(RigError::RecordingExists(dir.to_path_buf()));
    }
    std::fs::create_dir_all(dir).map_err(io(format!("cannot create {}", dir.display())))?;
    let create = |name: &str| {
        let path = dir.join(name);
        create_new(&path).map(BufWriter::new).map_err(|error| match error.kind() {
            std::io::ErrorKind::AlreadyExists => RigError::RecordingExists(dir.to_path_buf()),
            _ => RigError::Io { what: format!("cannot create {}", path.display()), error },
        })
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

/// Writes each command as one JSON line, flushed at once: the file holds every command applied
/// up to a kill (commands are few; a flush each costs nothing the cycle waits for).
fn write_commands(mut out: impl Write, commands: Receiver<(u64, Command)>) -> std::io::Result<()> {
    for (tick, command) in commands {
        serde_json::to_writer(&mut out, &CommandLine { tick, command })?;
        writeln!(out)?;
        out.flush()?;
    }
    out.flush()
}

/// A recording's applied commands, by cycle, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct CommandLog {
    /// Each command with the cycle it applied at.
    pub commands: Vec<(u64, Command)>,
    /// The line cut off by a kill or a power loss (the file's last, without its end), left out.
    pub torn_line: Option<usize>,
}

/// The commands a recording applied; a recording without `commands.log` (made before commands
/// existed) applied none. The last line cut off before its end (a kill) is left out and named;
/// any other line that does not parse, a cycle that goes back, or a command outside what the
/// vehicle (`failures`) and the ranges take is an error naming its line.
pub fn read_commands(dir: &Path, failures: &'static [&'static str]) -> Result<CommandLog, String> {
    let path = dir.join(COMMANDS_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => {
            return Ok(CommandLog { commands: Vec::new(), torn_line: None });
        }
        Err(error) => return Err(format!("cannot read {}: {error}", path.display())),
    };
    let lines: Vec<&str> = text.lines().collect();
    let cut_off = !text.is_empty() && !text.ends_with('\n');
    let mut log = CommandLog { commands: Vec::new(), torn_line: None };
    for (index, line) in lines.iter().enumerate().filter(|(_, line)| !line.trim().is_empty()) {
        let at = |why: String| format!("{}:{}: {why}", path.display(), index + 1);
        let parsed: CommandLine = match serde_json::from_str(line) {
            Ok(parsed) => parsed,
            Err(_) if cut_off && index + 1 == lines.len() => {
                log.torn_line = Some(index + 1);
                break;
            }
            Err(error) => {
                return Err(at(format!(
                    "{error} (hint: a damaged recording; its other files may still replay without it)"
                )));
            }
        };
        if let Some(&(previous, _)) = log.commands.last()
            && parsed.tick < previous
        {
            return Err(at(format!(
                "cycle {} goes back from cycle {previous}: the file is damaged",
                parsed.tick
            )));
        }
        parsed.command.check(failures).map_err(|error| at(format!("{error}: the file is damaged")))?;
        log.commands.push((parsed.tick, parsed.command));
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hilbridge-recording-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn commands_read_back_bit_for_bit_every_line_flushed_as_written() {
        let dir = scratch("roundtrip");
        let (send, receive) = sync_channel(8);
        let file = create_new(&dir.join(COMMANDS_FILE)).unwrap();
        let writer = std::thread::spawn(move || write_commands(BufWriter::new(file), receive));
        let awkward = Command::SetCurrent { speed_m_s: 0.1, towards_deg: 229.476_129_356_833_58 };
        send.send((7, awkward)).unwrap();
        send.send((9, Command::Freeze)).unwrap();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
        while std::fs::read_to_string(dir.join(COMMANDS_FILE)).unwrap().lines().count() < 2 {
            assert!(std::time::Instant::now() < deadline, "both lines on disk while the recorder still runs");
            std::thread::yield_now();
        }
        drop(send);
        writer.join().unwrap().unwrap();
        let log = read_commands(&dir, &[]).unwrap();
        assert_eq!(log.commands, [(7, awkward), (9, Command::Freeze)]);
        let Command::SetCurrent { towards_deg, .. } = log.commands[0].1 else { unreachable!() };
        assert_eq!(
            towards_deg.to_bits(),
            229.476_129_356_833_58f64.to_bits(),
            "the float round-trips exactly"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_torn_last_line_is_left_out_and_a_damaged_file_is_refused_by_line() {
        let dir = scratch("damaged");
        let path = dir.join(COMMANDS_FILE);
        std::fs::write(&path, "{\"tick\":3,\"command\":\"freeze\"}\n{\"tick\":5,\"comm").unwrap();
        let log = read_commands(&dir, &[]).unwrap();
        assert_eq!((log.commands, log.torn_line), (vec![(3, Command::Freeze)], Some(2)));
        std::fs::write(&path, "{\"tick\":5,\"command\":\"freeze\"}\n{\"tick\":3,\"command\":\"zero\"}\n")
            .unwrap();
        let back = read_commands(&dir, &[]).unwrap_err();
        assert!(
            back.ends_with("commands.log:2: cycle 3 goes back from cycle 5: the file is damaged"),
            "{back}"
        );
        std::fs::write(
            &path,
            "{\"tick\":5,\"command\":\"set_current\",\"speed_m_s\":99,\"towards_deg\":0}\n",
        )
        .unwrap();
        let fast = read_commands(&dir, &[]).unwrap_err();
        assert!(
            fast.contains("commands.log:1: current speed m/s 99 is outside 0..=10: the file is damaged"),
            "{fast}"
        );
        std::fs::write(&path, "not json\n{\"tick\":5,\"command\":\"freeze\"}\n").unwrap();
        assert!(
            read_commands(&dir, &[]).unwrap_err().contains("commands.log:1: "),
            "only a last line is torn"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_file_or_a_link_where_a_recording_file_goes_is_never_written_through() {
        let dir = scratch("links");
        let target = dir.join("precious.txt");
        std::fs::write(&target, "keep me").unwrap();
        let link = dir.join("bus.log");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        assert_eq!(create_new(&link).unwrap_err().kind(), std::io::ErrorKind::AlreadyExists);
        let dangling = dir.join("cycles.bin");
        std::os::unix::fs::symlink(dir.join("elsewhere.bin"), &dangling).unwrap();
        assert_eq!(create_new(&dangling).unwrap_err().kind(), std::io::ErrorKind::AlreadyExists);
        assert!(!dir.join("elsewhere.bin").exists(), "nothing made through a dangling link");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
