//! The bus monitor's state and screen, in the spirit of `cantools monitor`: every message of the
//! channel map with its measured period against the expected one (a to_rig message's period, a
//! from_rig message's timeout after which it is stale) and a stale flag, every signal
//! decoded with its unit (and, when mapped, the engineering value of its role) and a bar over its
//! range, the simulation mode from the bridge's status frame, and error frames counted by cause
//! per bus; the CANopen nodes heard (NMT state from their heartbeats, their last emergency). A
//! text filter and a pause. Pure: frames and times come in, a ratatui frame is drawn;
//! the terminal loop lives in the CLI, so tests render known states on ratatui's TestBackend.

use ratatui::Frame as Screen;
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph, Row, Table};

use crate::canopen::{Emergency, NmtState, NodeId, Service};
use crate::dis::contacts::ContactView;
use crate::frame::Frame;
use crate::profile::{ChannelMap, Direction};
use crate::transport::{ErrorClass, ErrorCounts, Health};

/// Weight of the newest inter-arrival time in the measured period.
const PERIOD_SMOOTHING: f64 = 0.2;
/// A to_rig message is stale after this many periods without it.
const STALE_PERIODS: f64 = 3.0;
/// Characters of a value bar.
const BAR_WIDTH: usize = 12;

/// What the monitor knows of one message.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Watch {
    last: Option<Frame>,
    last_seen_s: Option<f64>,
    count: u64,
    period_s: Option<f64>,
}

/// What the monitor heard of one CANopen node (frames outside the map).
#[derive(Clone, Copy, Debug, PartialEq)]
struct NodeHeard {
    /// The state of its last heartbeat, and when.
    heartbeat: Option<(NmtState, f64)>,
    /// Its last emergency, and when.
    emergency: Option<(Emergency, f64)>,
    /// Its SDO responses.
    sdo_responses: u64,
}

/// CANopen node rows the panel shows at most.
const CANOPEN_ROWS: usize = 8;

/// The monitor: the map, what each message last carried, and the counters.
#[derive(Debug)]
pub struct Monitor {
    map: ChannelMap,
    watches: Vec<Watch>,
    /// Each bus's transport counters; `None` for a bus no transport watches.
    health: Vec<Option<Health>>,
    unknown: u64,
    /// Only messages and signals whose name contains this are shown.
    pub filter: String,
    /// While paused, frames are counted but the shown values do not change.
    pub paused: bool,
    /// The first row of the table shown (the table scrolls when it is longer than the screen).
    pub scroll: usize,
    /// The DIS exercise's other entities, when the monitor listens to one.
    exercise: Option<Vec<ContactView>>,
    /// The latest log lines of the program the monitor runs in, shown in a pane of their own
    /// (so they are never written under the screen).
    log: Vec<String>,
    /// The CANopen nodes heard, by node id.
    canopen: std::collections::BTreeMap<NodeId, NodeHeard>,
}

/// Entity rows the exercise panel shows at most.
const EXERCISE_ROWS: usize = 8;

/// The signal that carries `status.mode`, if the map sends it.
fn mode_signal(map: &ChannelMap) -> Option<usize> {
    map.signals.iter().position(|s| s.channel.is_some_and(|c| map.role_of(c).spec().name == "status.mode"))
}

/// A mode number's name: the status signal's value table's (the SUB 300 console calls the
/// modes run, hold...), else the runtime's own (normal, sink/freeze, zero).
pub fn mode_name(map: &ChannelMap, value: f64) -> &str {
    let named = mode_signal(map).and_then(|s| map.signals[s].values.iter().find(|(v, _)| *v as f64 == value));
    if let Some((_, name)) = named {
        return name;
    }
    match value as u8 {
        0 => "normal",
        1 => "sink/freeze",
        2 => "zero",
        _ => "?",
    }
}

/// Log lines the log pane shows at most.
pub const LOG_ROWS: usize = 5;

impl Monitor {
    /// A monitor of `map`'s messages, nothing seen yet.
    pub fn new(map: ChannelMap) -> Monitor {
        let watches = vec![Watch::default(); map.messages.len()];
        let health = vec![None; map.buses.len()];
        Monitor {
            map,
            watches,
            health,
            unknown: 0,
            filter: String::new(),
            paused: false,
            scroll: 0,
            exercise: None,
            log: Vec::new(),
            canopen: std::collections::BTreeMap::new(),
        }
    }

    /// The log lines to show, oldest first (the last [`LOG_ROWS`] are shown).
    pub fn set_log(&mut self, lines: Vec<String>) {
        let skip = lines.len().saturating_sub(LOG_ROWS);
        self.log = lines.into_iter().skip(skip).collect();
    }

    /// The DIS exercise's other entities as they stand (shown in a panel of their own).
    pub fn set_exercise(&mut self, contacts: Vec<ContactView>) {
        self.exercise = Some(contacts);
    }

    /// A frame seen on logical bus `bus` at `now_s`.
    pub fn ingest(&mut self, bus: usize, frame: &Frame, now_s: f64) {
        let Some(message) = self.map.message_on(bus, frame.id()) else {
            self.unknown += 1;
            self.hear_canopen(frame, now_s);
            return;
        };
        let watch = &mut self.watches[message];
        if let Some(before) = watch.last_seen_s {
            let gap = (now_s - before).max(0.0);
            watch.period_s = Some(watch.period_s.map_or(gap, |p| p + PERIOD_SMOOTHING * (gap - p)));
        }
        watch.count += 1;
        watch.last_seen_s = Some(now_s);
        if !self.paused {
            watch.last = Some(*frame);
        }
    }

    /// A frame outside the map that is a CANopen node's heartbeat, emergency or SDO response.
    fn hear_canopen(&mut self, frame: &Frame, now_s: f64) {
        let (node, heard): (NodeId, fn(&mut NodeHeard, &Frame, f64)) = match Service::of(frame.id()) {
            Some(Service::Heartbeat(node)) => (node, |heard, frame, now_s| {
                if let [byte] = frame.data() {
                    heard.heartbeat = NmtState::of_heartbeat(*byte).map(|state| (state, now_s));
                }
            }),
            Some(Service::Emcy(node)) => (node, |heard, frame, now_s| {
                heard.emergency = Emergency::decode(frame.data()).map(|e| (e, now_s)).or(heard.emergency);
            }),
            Some(Service::SdoResponse(node)) => (node, |heard, _, _| heard.sdo_responses += 1),
            _ => return,
        };
        let entry = self.canopen.entry(node).or_insert(NodeHeard {
            heartbeat: None,
            emergency: None,
            sdo_responses: 0,
        });
        heard(entry, frame, now_s);
    }

    /// The transport counters of bus `bus` (error frames by class); a bus never given them is
    /// shown as not watched.
    pub fn set_health(&mut self, bus: usize, health: Health) {
        if let Some(slot) = self.health.get_mut(bus) {
            *slot = Some(health);
        }
    }

    /// Scrolls the table by `rows` (negative: up), within its rows.
    pub fn scroll_by(&mut self, rows: isize, now_s: f64) {
        let last = self.rows(now_s).len().saturating_sub(1);
        self.scroll = self.scroll.saturating_add_signed(rows).min(last);
    }

    /// True when `message` has not been seen within its timeout (from_rig) or three periods
    /// (to_rig), or never.
    pub fn is_stale(&self, message: usize, now_s: f64) -> bool {
        let spec = &self.map.messages[message];
        let limit_s = match spec.direction {
            Direction::FromRig => spec.timeout_ms.map(|t| f64::from(t) / 1000.0),
            Direction::ToRig => spec.period_ms.map(|p| STALE_PERIODS * f64::from(p) / 1000.0),
        };
        match (self.watches[message].last_seen_s, limit_s) {
            (None, _) => true,
            (Some(seen), Some(limit)) => now_s - seen > limit,
            (Some(_), None) => false,
        }
    }

    fn shown(&self, name: &str) -> bool {
        self.filter.is_empty() || name.contains(self.filter.as_str())
    }

    /// The mode the bridge's status frame last reported, if one was seen: its name in the
    /// signal's value table (the SUB 300 console calls the modes run, hold...), else the
    /// runtime's own.
    fn mode(&self) -> Option<&str> {
        let signal = mode_signal(&self.map)?;
        let frame = self.watches[self.map.signals[signal].message].last?;
        Some(mode_name(&self.map, self.map.signals[signal].codec.decode(frame.padded())))
    }

    /// Draws the whole screen as of `now_s`.
    pub fn draw(&self, screen: &mut Screen, now_s: f64) {
        let exercise_height =
            self.exercise.as_ref().map_or(0, |c| 2 + c.len().clamp(1, EXERCISE_ROWS) as u16);
        let log_height = if self.log.is_empty() { 0 } else { 1 + self.log.len() as u16 };
        let canopen_height =
            if self.canopen.is_empty() { 0 } else { 1 + self.canopen.len().min(CANOPEN_ROWS) as u16 };
        let [top, table, exercise, canopen, bottom, log] = Layout::vertical([
            Constraint::Length(1),
            Constraint::Min(3),
            Constraint::Length(exercise_height),
            Constraint::Length(canopen_height),
            Constraint::Length(1 + self.health.len() as u16),
            Constraint::Length(log_height),
        ])
        .areas(screen.area());
        screen.render_widget(Paragraph::new(self.title_line()), top);
        let all = self.rows(now_s);
        let visible = usize::from(table.height.saturating_sub(2)).max(1);
        let first = self.scroll.min(all.len().saturating_sub(visible));
        let total = all.len();
        let rows: Vec<Row> = all.into_iter().skip(first).take(visible).collect();
        let widths = [
            Constraint::Length(28),
            Constraint::Length(24),
            Constraint::Length(BAR_WIDTH as u16 + 2),
            Constraint::Min(20),
        ];
        let header = Row::new(["message / signal", "value", "range", "role / period"])
            .style(Style::default().add_modifier(Modifier::BOLD));
        let mut block = Block::default().borders(Borders::TOP);
        if total > visible {
            let shown =
                format!(" rows {}–{} of {total} (↑ ↓ PgUp PgDn Home End) ", first + 1, first + rows.len());
            block = block.title(shown);
        }
        screen.render_widget(Table::new(rows, widths).header(header).block(block), table);
        if let Some(contacts) = &self.exercise {
            screen.render_widget(Paragraph::new(exercise_lines(contacts)), exercise);
        }
        if !self.canopen.is_empty() {
            screen.render_widget(Paragraph::new(self.canopen_lines(now_s)), canopen);
        }
        screen.render_widget(Paragraph::new(self.error_lines()), bottom);
        if !self.log.is_empty() {
            let lines: Vec<Line> = self.log.iter().map(|l| Line::raw(l.clone())).collect();
            let pane = Block::default().borders(Borders::TOP).title("log");
            screen.render_widget(Paragraph::new(lines).block(pane), log);
        }
    }

    fn title_line(&self) -> Line<'static> {
        let mode = self.mode().map_or("mode: no status frame".to_owned(), |m| format!("mode: {m}"));
        let mut spans = vec![
            Span::styled(
                format!("hilbridge monitor: {}", self.map.name),
                Style::default().add_modifier(Modifier::BOLD),
            ),
            Span::raw(format!("  {mode}  unknown ids: {}", self.unknown)),
        ];
        if self.paused {
            spans.push(Span::styled("  PAUSED", Style::default().fg(Color::Yellow)));
        }
        if !self.filter.is_empty() {
            spans.push(Span::raw(format!("  filter: {}", self.filter)));
        }
        spans.push(Span::raw("  (q quit, space pause, / filter, ↑ ↓ scroll)"));
        Line::from(spans)
    }

    fn rows(&self, now_s: f64) -> Vec<Row<'static>> {
        let mut rows = Vec::new();
        for (index, spec) in self.map.messages.iter().enumerate() {
            let signals = &self.map.signals[spec.signals.clone()];
            let message_shown = self.shown(&spec.name);
            if !message_shown && !signals.iter().any(|s| self.shown(&s.name)) {
                continue;
            }
            rows.push(self.message_row(index, now_s));
            let watch = &self.watches[index];
            for (position, signal) in signals.iter().enumerate() {
                if !message_shown && !self.shown(&signal.name) {
                    continue;
                }
                let present = watch.last.is_some_and(|f| self.map.is_present(index, position, f.padded()));
                rows.push(self.signal_row(signal, watch.last.filter(|_| present)));
            }
        }
        rows
    }

    fn message_row(&self, message: usize, now_s: f64) -> Row<'static> {
        let spec = &self.map.messages[message];
        let watch = &self.watches[message];
        let measured = watch.period_s.map_or("-".to_owned(), |p| format!("{:.1} ms", p * 1000.0));
        let timing = match (spec.period_ms, spec.timeout_ms) {
            (Some(period), _) => format!("period {measured} (expected {period} ms)"),
            (None, Some(timeout)) => format!("period {measured} (stale after {timeout} ms)"),
            (None, None) => format!("period {measured}"),
        };
        let stale = self.is_stale(message, now_s);
        let bus = &self.map.buses[spec.bus].name;
        let style = if stale {
            Style::default().fg(Color::Red)
        } else {
            Style::default().add_modifier(Modifier::BOLD)
        };
        Row::new(vec![
            format!("{} ({bus} {})", spec.name, spec.id),
            format!("{} frames", watch.count),
            if stale { "STALE".to_owned() } else { String::new() },
            timing,
        ])
        .style(style)
    }

    fn signal_row(&self, signal: &crate::profile::Signal, frame: Option<Frame>) -> Row<'static> {
        let Some(frame) = frame else {
            return Row::new(vec![
                format!("  {}", signal.name),
                "-".to_owned(),
                String::new(),
                String::new(),
            ]);
        };
        let physical = signal.codec.decode(frame.padded());
        let label = signal.label(physical).map_or(String::new(), |l| format!(" \"{l}\""));
        let value = format!("{} {}{label}", trim(physical), signal.unit);
        let role = signal.channel.map_or(String::new(), |c| {
            let spec = self.map.role_of(c).spec();
            format!("{} = {} {}", spec.name, trim(self.map.engineering_value(c, physical)), spec.unit)
        });
        Row::new(vec![format!("  {}", signal.name), value, bar(signal, physical), role])
    }

    fn canopen_lines(&self, now_s: f64) -> Vec<Line<'static>> {
        let title = format!("CANopen nodes heard: {}", self.canopen.len());
        let mut lines = vec![Line::from(Span::styled(title, Style::default().add_modifier(Modifier::BOLD)))];
        for (node, heard) in self.canopen.iter().take(CANOPEN_ROWS) {
            let state = heard.heartbeat.map_or("no heartbeat".to_owned(), |(state, at)| {
                format!("{state}, heartbeat {:.1} s ago", (now_s - at).max(0.0))
            });
            let emergency = heard.emergency.map_or(String::new(), |(e, at)| {
                format!("; EMCY {:04X} ({}) {:.1} s ago", e.code, e.class(), (now_s - at).max(0.0))
            });
            let sdo = if heard.sdo_responses > 0 {
                format!("; {} SDO responses", heard.sdo_responses)
            } else {
                String::new()
            };
            let style = if heard.emergency.is_some_and(|(e, _)| e.code != 0) {
                Style::default().fg(Color::Red)
            } else {
                Style::default()
            };
            lines.push(Line::from(Span::styled(format!("  node {node}: {state}{emergency}{sdo}"), style)));
        }
        lines
    }

    fn error_lines(&self) -> Vec<Line<'static>> {
        let mut lines = vec![Line::from(Span::styled(
            "error frames by cause",
            Style::default().add_modifier(Modifier::BOLD),
        ))];
        for (bus, health) in self.map.buses.iter().zip(&self.health) {
            let line = match health {
                Some(health) => format!("  {}: {:?}, {}", bus.name, health.state, causes(&health.errors)),
                None => format!("  {}: not watched (no --bus {}=...)", bus.name, bus.name),
            };
            lines.push(Line::from(line));
        }
        lines
    }
}

fn causes(errors: &ErrorCounts) -> String {
    if errors.frames == 0 {
        return "no error frames".into();
    }
    let seen: Vec<String> = ErrorClass::ALL
        .iter()
        .filter(|&&c| errors.of(c) > 0)
        .map(|&c| format!("{} {}", c.name(), errors.of(c)))
        .collect();
    format!("{} error frames: {}", errors.frames, seen.join(", "))
}

fn trim(value: f64) -> String {
    let text = format!("{value:.4}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" { "0".to_owned() } else { text.to_owned() }
}

/// A bar of where `physical` lies in the signal's range (its minimum..maximum, else what its
/// bits can hold).
fn bar(signal: &crate::profile::Signal, physical: f64) -> String {
    let (low, high) = match (signal.minimum, signal.maximum) {
        (Some(low), Some(high)) if high > low => (low, high),
        _ => {
            let (a, b) = signal.codec.layout.integer_range();
            let s = signal.codec.scaling;
            let (a, b) = (a * s.factor + s.offset, b * s.factor + s.offset);
            (a.min(b), a.max(b))
        }
    };
    if !(physical.is_finite() && high > low) {
        return String::new();
    }
    let filled = (((physical - low) / (high - low)).clamp(0.0, 1.0) * BAR_WIDTH as f64).round() as usize;
    format!("{}{}", "█".repeat(filled), "░".repeat(BAR_WIDTH - filled))
}

/// The exercise panel: a line per other entity, nearest first.
fn exercise_lines(contacts: &[ContactView]) -> Vec<Line<'static>> {
    let title = format!("DIS exercise: {} entities heard", contacts.len());
    let mut lines = vec![Line::from(Span::styled(title, Style::default().add_modifier(Modifier::BOLD)))];
    let mut nearest: Vec<&ContactView> = contacts.iter().collect();
    nearest.sort_by(|a, b| a.range_m.total_cmp(&b.range_m));
    for c in nearest.iter().take(EXERCISE_ROWS) {
        lines.push(Line::from(format!(
            "  {:<12} {:<11} {:<15} range {:>7.0} m  bearing {:>5.1}°  depth {:>6.1} m  heading {:>5.1}°  {:>4.1} m/s  {:.1} s ago{}",
            c.id,
            c.marking,
            c.entity_type,
            c.range_m,
            c.bearing_deg,
            c.ned_m[2],
            c.heading_deg,
            c.speed_m_s,
            c.age_s,
            if c.frozen { "  frozen" } else { "" }
        )));
    }
    if contacts.is_empty() {
        lines.push(Line::from("  no other entity heard"));
    }
    lines
}
