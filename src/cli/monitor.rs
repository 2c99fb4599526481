//! `hilbridge monitor --profile P --bus NAME=TRANSPORT...`: the bus monitor in the terminal
//! (ratatui), on live buses (any of the profile's, at least one) or on the demo's
//! (`demo --monitor`). Keys: q or Esc quits, space
//! pauses the shown values, `/` starts a filter (Enter ends it, Backspace edits it). A timed
//! session (`--duration-s`) ends by printing its last screen as plain text.

use std::io::IsTerminal;
use std::net::SocketAddr;
use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind};

use hilbridge::attach::dis_gateway::Listener;
use hilbridge::monitor::Monitor;
use hilbridge::profile::ChannelMap;
use hilbridge::transport::{AnyTransport, CanTransport};

/// How often the screen is redrawn.
const REFRESH: Duration = Duration::from_millis(100);
/// How often the buses are read and the keyboard polled between redraws.
const POLL: Duration = Duration::from_millis(2);
/// Frames read per bus per poll, at most (a flood must not freeze the screen).
const MAX_FRAMES_PER_POLL: usize = 10_000;

/// Where the exercise's entities come from: a running gateway's board (`demo --monitor --dis`)
/// or a listener of the monitor's own (`monitor --dis`).
pub(super) type ExerciseFeed<'a> = &'a dyn Fn() -> Vec<hilbridge::dis::contacts::ContactView>;

pub(super) fn run(
    profile: &Path,
    buses: &[String],
    duration_s: Option<f64>,
    dis: Option<SocketAddr>,
) -> Result<ExitCode> {
    let map = super::map::load(profile)?;
    let listener = match dis {
        Some(listen) => {
            let settings = map.dis.clone().unwrap_or_default();
            let timeout = settings.contact_timeout_s;
            Some(Listener::start(listen, settings.exercise, settings.origin, timeout)?)
        }
        None => None,
    };
    let contacts = || listener.as_ref().map_or_else(Vec::new, Listener::contacts);
    let mut transports = Vec::new();
    for spec in super::run::given_specs(&map, buses)? {
        let transport =
            spec.map(|s| AnyTransport::open(&s).with_context(|| format!("opening {s}"))).transpose()?;
        transports.push(transport);
    }
    let until = duration_s.filter(|d| d.is_finite() && *d >= 0.0).map(Duration::from_secs_f64);
    watch(map, transports, until, listener.is_some().then_some(&contacts as ExerciseFeed))?;
    Ok(ExitCode::SUCCESS)
}

/// Runs the monitor until q/Esc, or until `until` has passed; returns true when the user quit.
/// A bus without a transport (`None`) is shown but never read.
pub(super) fn watch<T: CanTransport>(
    map: ChannelMap,
    mut transports: Vec<Option<T>>,
    until: Option<Duration>,
    exercise: Option<ExerciseFeed>,
) -> Result<bool> {
    if transports.iter().all(Option::is_none) {
        bail!("the monitor needs at least one bus (hint: --bus cab=socketcan:vcan0)");
    }
    let mut monitor = Monitor::new(map);
    if !(std::io::stdout().is_terminal() && std::io::stdin().is_terminal()) {
        return watch_without_a_terminal(&mut monitor, &mut transports, until, exercise);
    }
    let capture = super::log_pane::Capture::start();
    let mut terminal = ratatui::try_init()?;
    let started = Instant::now();
    let mut filtering = false;
    let outcome = loop {
        let now = started.elapsed().as_secs_f64();
        if let Some(feed) = exercise {
            monitor.set_exercise(feed());
        }
        monitor.set_log(capture.latest(hilbridge::monitor::LOG_ROWS));
        if let Err(error) = terminal.draw(|screen| monitor.draw(screen, now)) {
            break Err(error.into());
        }
        if until.is_some_and(|limit| started.elapsed() >= limit) {
            let size = terminal.size()?;
            ratatui::restore();
            drop(capture);
            print_last_screen(&monitor, now, (size.width, size.height))?;
            return Ok(false);
        }
        match read_until_redraw(&mut monitor, &mut transports, started, Some(&mut filtering)) {
            Ok(true) => break Ok(true),
            Ok(false) => {}
            Err(error) => break Err(error),
        }
    };
    ratatui::restore();
    outcome
}

/// The monitor in a pipe, a log or a script (stdout or stdin not a terminal): no screen and no
/// keys; it reads the buses for `until` and prints the screen as it stands then, as text of
/// `$COLUMNS` × `$LINES` (160 × 50 when unset).
fn watch_without_a_terminal<T: CanTransport>(
    monitor: &mut Monitor,
    transports: &mut [Option<T>],
    until: Option<Duration>,
    exercise: Option<ExerciseFeed>,
) -> Result<bool> {
    let Some(until) = until else {
        bail!(
            "without a terminal the monitor needs --duration-s, and prints its screen as text when it ends (hint: --duration-s 10; on a terminal it runs until q)"
        );
    };
    let started = Instant::now();
    while started.elapsed() < until {
        read_until_redraw(monitor, transports, started, None)?;
    }
    if let Some(feed) = exercise {
        monitor.set_exercise(feed());
    }
    let size =
        |name: &str, default: u16| std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default);
    print_last_screen(monitor, started.elapsed().as_secs_f64(), (size("COLUMNS", 160), size("LINES", 50)))?;
    Ok(false)
}

/// Prints the screen as it last stood, as plain text, once a timed session (`--duration-s`)
/// ends: a script or a log keeps what the monitor showed.
fn print_last_screen(monitor: &Monitor, now_s: f64, (width, height): (u16, u16)) -> Result<()> {
    let mut snapshot = ratatui::Terminal::new(ratatui::backend::TestBackend::new(width, height))?;
    snapshot.draw(|screen| monitor.draw(screen, now_s))?;
    let buffer = snapshot.backend().buffer();
    out!("hilbridge monitor: the last screen, at {now_s:.1} s")?;
    for y in 0..buffer.area.height {
        let line: String = (0..buffer.area.width).map(|x| buffer[(x, y)].symbol()).collect();
        out!("{}", line.trim_end())?;
    }
    Ok(())
}

/// Reads the buses every [`POLL`] until the next redraw (frames timed on arrival, or by the
/// kernel's receive timestamp when the transport has one) and handles the keys; true when the
/// user quit (without `keys`, no key is read).
fn read_until_redraw<T: CanTransport>(
    monitor: &mut Monitor,
    transports: &mut [Option<T>],
    started: Instant,
    mut keys: Option<&mut bool>,
) -> Result<bool> {
    let epoch_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
        .saturating_sub(started.elapsed().as_nanos() as u64);
    let redraw = Instant::now() + REFRESH;
    while Instant::now() < redraw {
        for (bus, transport) in transports.iter_mut().enumerate().filter_map(|(b, t)| Some((b, t.as_mut()?)))
        {
            for _ in 0..MAX_FRAMES_PER_POLL {
                match transport.try_recv() {
                    Ok(Some(received)) => {
                        let at = received.timestamp_ns.map_or_else(
                            || started.elapsed().as_secs_f64(),
                            |ns| ns.saturating_sub(epoch_ns) as f64 / 1e9,
                        );
                        monitor.ingest(bus, &received.frame, at);
                    }
                    Ok(None) | Err(_) => break,
                }
            }
            monitor.set_health(bus, transport.health());
        }
        match keys.as_deref_mut() {
            Some(filtering) => {
                if key(monitor, filtering)? {
                    return Ok(true);
                }
            }
            None => std::thread::sleep(POLL),
        }
    }
    Ok(false)
}

/// Rows PgUp and PgDn move the table by.
const PAGE_ROWS: isize = 20;

/// Handles a key pressed within one poll; true when the user quit.
fn key(monitor: &mut Monitor, filtering: &mut bool) -> Result<bool> {
    if !event::poll(POLL)? {
        return Ok(false);
    }
    let Event::Key(key) = event::read()? else { return Ok(false) };
    if key.kind != KeyEventKind::Press {
        return Ok(false);
    }
    match (key.code, *filtering) {
        (KeyCode::Enter | KeyCode::Esc, true) => *filtering = false,
        (KeyCode::Backspace, true) => {
            monitor.filter.pop();
        }
        (KeyCode::Char(c), true) => monitor.filter.push(c),
        (KeyCode::Char('q') | KeyCode::Esc, false) => return Ok(true),
        (KeyCode::Char(' '), false) => monitor.paused = !monitor.paused,
        (KeyCode::Down | KeyCode::Char('j'), false) => monitor.scroll_by(1, 0.0),
        (KeyCode::Up | KeyCode::Char('k'), false) => monitor.scroll_by(-1, 0.0),
        (KeyCode::PageDown, false) => monitor.scroll_by(PAGE_ROWS, 0.0),
        (KeyCode::PageUp, false) => monitor.scroll_by(-PAGE_ROWS, 0.0),
        (KeyCode::Home, false) => monitor.scroll = 0,
        (KeyCode::End, false) => monitor.scroll_by(isize::MAX / 2, 0.0),
        (KeyCode::Char('/'), false) => {
            *filtering = true;
            monitor.filter.clear();
        }
        _ => {}
    }
    Ok(false)
}
