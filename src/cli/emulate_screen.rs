//! `hilbridge emulate --tui`: the emulated console on a terminal. Every input the console holds
//! is listed with its value and a bar over its range; ↑ and ↓ choose one, ← and → move an analog
//! control by a fiftieth of its range (PgUp and PgDn by a tenth), space toggles a button, `:`
//! takes a command as stdin does (`fault leg_3 silent`, `helm.rudder=30`); beside them the panel's
//! dials and lamps as the bridge last sent them, and at the foot the motion base, each CANopen
//! node's state and the last commands. q quits.

use ratatui::Frame as Screen;
use ratatui::crossterm::event::{KeyCode, KeyEvent};
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph, Wrap};

use hilbridge::emulate::Emulation;
use hilbridge::emulate::script::{self, Action};
use hilbridge::profile::{Channel, ChannelMap};

/// The last commands the foot shows.
const HISTORY: usize = 4;
/// A bar's width, characters.
const BAR: usize = 12;
/// Lamps a line of the panel shows.
const LAMPS_PER_LINE: usize = 3;

/// The console screen's state.
#[derive(Debug)]
pub(super) struct ConsoleScreen {
    /// The console's inputs (the motion base's feedback left out).
    controls: Vec<Channel>,
    selected: usize,
    command: Option<String>,
    history: Vec<String>,
}

/// What a key asks of the emulation.
#[derive(Debug, PartialEq)]
pub(super) enum KeyOutcome {
    /// Nothing more.
    Nothing,
    /// Do these.
    Apply(Vec<Action>),
    /// Quit.
    Quit,
}

impl ConsoleScreen {
    /// The screen of `emulation`'s console.
    pub(super) fn new(emulation: &Emulation) -> ConsoleScreen {
        let map = emulation.map();
        let feedback = |c: Channel| emulation.motion_base().is_some_and(|b| b.reports(c));
        let controls = (0..map.analogs.len())
            .map(Channel::Analog)
            .chain((0..map.discretes.len()).map(Channel::Discrete))
            .filter(|c| !feedback(*c))
            .collect();
        ConsoleScreen { controls, selected: 0, command: None, history: Vec::new() }
    }

    /// Handles one key.
    pub(super) fn key(&mut self, key: KeyEvent, emulation: &Emulation) -> KeyOutcome {
        if let Some(command) = &mut self.command {
            match key.code {
                KeyCode::Esc => self.command = None,
                KeyCode::Backspace => drop(command.pop()),
                KeyCode::Char(c) => command.push(c),
                KeyCode::Enter => {
                    let line = self.command.take().unwrap_or_default();
                    return self.run_command(&line, emulation.map());
                }
                _ => {}
            }
            return KeyOutcome::Nothing;
        }
        let Some(&channel) = self.controls.get(self.selected) else {
            return if key.code == KeyCode::Char('q') { KeyOutcome::Quit } else { KeyOutcome::Nothing };
        };
        let map = emulation.map();
        let (low, high) = map.engineering_range(channel);
        let nudge = |fraction: f64| {
            let value =
                (emulation.console(channel) + fraction * (high - low)).clamp(low.min(high), high.max(low));
            KeyOutcome::Apply(vec![Action::Set(channel, value)])
        };
        match key.code {
            KeyCode::Char('q') => KeyOutcome::Quit,
            KeyCode::Up => {
                self.selected = self.selected.saturating_sub(1);
                KeyOutcome::Nothing
            }
            KeyCode::Down => {
                self.selected = (self.selected + 1).min(self.controls.len() - 1);
                KeyOutcome::Nothing
            }
            KeyCode::Char(':') => {
                self.command = Some(String::new());
                KeyOutcome::Nothing
            }
            KeyCode::Left if matches!(channel, Channel::Analog(_)) => nudge(-0.02),
            KeyCode::Right if matches!(channel, Channel::Analog(_)) => nudge(0.02),
            KeyCode::PageDown if matches!(channel, Channel::Analog(_)) => nudge(-0.1),
            KeyCode::PageUp if matches!(channel, Channel::Analog(_)) => nudge(0.1),
            KeyCode::Char(' ') if matches!(channel, Channel::Discrete(_)) => {
                let on = emulation.console(channel) != 0.0;
                KeyOutcome::Apply(vec![Action::Set(channel, if on { 0.0 } else { 1.0 })])
            }
            _ => KeyOutcome::Nothing,
        }
    }

    fn run_command(&mut self, line: &str, map: &ChannelMap) -> KeyOutcome {
        let words: Vec<&str> = line.split_whitespace().collect();
        match script::parse_command(&words, map) {
            Ok(actions) => {
                self.note(format!("applied: {line}"));
                KeyOutcome::Apply(actions)
            }
            Err(error) => {
                self.note(format!("error: {line}: {error}"));
                KeyOutcome::Nothing
            }
        }
    }

    fn note(&mut self, line: String) {
        self.history.push(line);
        if self.history.len() > HISTORY {
            self.history.remove(0);
        }
    }

    /// Draws the screen.
    pub(super) fn draw(&self, screen: &mut Screen, emulation: &Emulation) {
        let [title, body, foot, prompt] = Layout::vertical([
            Constraint::Length(1),
            Constraint::Min(6),
            Constraint::Length(4 + HISTORY as u16),
            Constraint::Length(1),
        ])
        .areas(screen.area());
        let map = emulation.map();
        let heading = format!(
            " hilbridge emulate {}  t={:.1} s   ↑↓ choose  ←→ PgUp PgDn move  space toggle  : command  q quit",
            map.name,
            emulation.time_ms() as f64 / 1000.0
        );
        screen.render_widget(
            Paragraph::new(heading).style(Style::new().add_modifier(Modifier::REVERSED)),
            title,
        );
        let [console, panel] =
            Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(body);
        screen.render_widget(self.console(emulation, console.height.saturating_sub(2) as usize), console);
        screen.render_widget(panel_view(emulation), panel);
        screen.render_widget(self.devices(emulation), foot);
        let prompt_text = self.command.as_ref().map_or_else(String::new, |c| format!(":{c}"));
        screen.render_widget(Paragraph::new(prompt_text), prompt);
    }

    fn console(&self, emulation: &Emulation, rows: usize) -> Paragraph<'static> {
        let map = emulation.map();
        let first = self.selected.saturating_sub(rows.saturating_sub(1));
        let lines: Vec<Line> = self
            .controls
            .iter()
            .enumerate()
            .skip(first)
            .take(rows.max(1))
            .map(|(i, &channel)| {
                let spec = map.role_of(channel).spec();
                let value = emulation.console(channel);
                let shown = match channel {
                    Channel::Discrete(_) => (if value != 0.0 { "ON" } else { "off" }).to_owned(),
                    _ => format!(
                        "{value:>9.2} {:<8} {}",
                        spec.unit,
                        bar(value, map.engineering_range(channel))
                    ),
                };
                let style = if i == self.selected {
                    Style::new().add_modifier(Modifier::REVERSED)
                } else {
                    Style::new()
                };
                Line::from(Span::styled(format!("{:<28} {shown}", spec.name), style))
            })
            .collect();
        Paragraph::new(lines)
            .block(Block::new().borders(Borders::ALL).title(" console (the DAQ sends these) "))
    }

    fn devices(&self, emulation: &Emulation) -> Paragraph<'static> {
        let mut states = Vec::new();
        if let Some(base) = emulation.motion_base() {
            states.push(if base.ready() {
                "motion base ready".to_owned()
            } else {
                "motion base NOT READY".to_owned()
            });
        }
        for node in emulation.nodes() {
            let nmt = node.nmt().map_or_else(|| "booting".to_owned(), |s| s.to_string());
            let drive =
                node.drive().map_or_else(String::new, |d| format!(" {:?} at {}", d.state(), d.position()));
            states.push(format!("{} {}: {nmt}{drive}", node.id(), node.name()));
        }
        let mut lines = vec![Line::from(states.join("  |  "))];
        lines.extend(self.history.iter().map(|h| Line::from(h.clone())));
        Paragraph::new(lines)
            .wrap(Wrap { trim: true })
            .block(Block::new().borders(Borders::ALL).title(" devices "))
    }
}

/// The panel's dials (value and unit, `-` before the first frame) and its lamps (● lit, ○ dark).
fn panel_view(emulation: &Emulation) -> Paragraph<'static> {
    let map = emulation.map();
    let panel = emulation.panel();
    let mut lines: Vec<Line> = map
        .outputs
        .iter()
        .zip(&panel.outputs)
        .map(|(output, value)| {
            let spec = output.quantity.spec();
            let shown = value.map_or_else(|| "-".to_owned(), |v| format!("{v:.1}"));
            Line::from(format!("{:<31} {shown:>9} {}", spec.name, spec.unit))
        })
        .collect();
    let lamps: Vec<String> = map
        .lamps
        .iter()
        .zip(&panel.lamps)
        .map(|(lamp, value)| {
            let name = lamp.quantity.spec().name.split_once('.').map_or("", |(_, n)| n);
            format!("{}{name}", if value.is_some_and(|v| v != 0.0) { "● " } else { "○ " })
        })
        .collect();
    lines.extend(lamps.chunks(LAMPS_PER_LINE).map(|row| Line::from(row.join("  "))));
    Paragraph::new(lines).block(Block::new().borders(Borders::ALL).title(" panel (the bridge sends these) "))
}

/// A bar of `value` over `(low, high)`.
fn bar(value: f64, (low, high): (f64, f64)) -> String {
    let span = high - low;
    let filled = if span.abs() > 0.0 {
        (((value - low) / span).clamp(0.0, 1.0) * BAR as f64).round() as usize
    } else {
        0
    };
    format!("[{}{}]", "#".repeat(filled), "·".repeat(BAR - filled))
}

#[cfg(test)]
mod tests {
    use ratatui::crossterm::event::KeyModifiers;

    use super::*;
    use hilbridge::emulate::{Devices, EmulationOptions};

    fn emulation(profile: &str) -> Emulation {
        let map = hilbridge::profile::ChannelMap::load(std::path::Path::new(profile)).unwrap();
        Emulation::new(&map, Devices::ALL, Vec::new(), EmulationOptions::default())
    }

    fn press(screen: &mut ConsoleScreen, emulation: &mut Emulation, code: KeyCode) -> KeyOutcome {
        let outcome = screen.key(KeyEvent::new(code, KeyModifiers::NONE), emulation);
        if let KeyOutcome::Apply(actions) = &outcome {
            for action in actions {
                emulation.apply(*action, &mut |_, _| {});
            }
        }
        outcome
    }

    fn text(screen: &ConsoleScreen, emulation: &Emulation) -> String {
        let mut terminal = ratatui::Terminal::new(ratatui::backend::TestBackend::new(120, 40)).unwrap();
        terminal.draw(|s| screen.draw(s, emulation)).unwrap();
        let buffer = terminal.backend().buffer();
        (0..buffer.area.height)
            .map(|y| {
                (0..buffer.area.width)
                    .map(|x| buffer[(x, y)].symbol())
                    .collect::<String>()
                    .trim_end()
                    .to_owned()
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn keys_move_the_chosen_control_toggle_a_button_and_take_a_command() {
        let mut emulation = emulation("hw-profiles/utnrs-motion-base.toml");
        let mut screen = ConsoleScreen::new(&emulation);
        let throttle = script::input_channel(emulation.map(), "throttle.main").unwrap();
        assert_eq!(screen.controls[0], throttle, "the first analog input is chosen first");
        let before = emulation.console(throttle);
        for _ in 0..3 {
            press(&mut screen, &mut emulation, KeyCode::Right);
        }
        press(&mut screen, &mut emulation, KeyCode::PageUp);
        let (low, high) = emulation.map().engineering_range(throttle);
        let moved = emulation.console(throttle) - before;
        assert!((moved - 0.16 * (high - low)).abs() < 1e-9, "three fiftieths and a tenth: {moved}");
        assert!(
            !screen.controls.iter().any(|c| emulation.motion_base().unwrap().reports(*c)),
            "the motion base's feedback is not the console's"
        );
        let arm = screen
            .controls
            .iter()
            .position(|c| *c == script::input_channel(emulation.map(), "console.arm").unwrap())
            .unwrap();
        for _ in 0..arm {
            press(&mut screen, &mut emulation, KeyCode::Down);
        }
        press(&mut screen, &mut emulation, KeyCode::Char(' '));
        assert_eq!(emulation.console(screen.controls[arm]), 1.0, "space switches the arm switch on");
        for c in ":fault motion estop".chars() {
            press(&mut screen, &mut emulation, KeyCode::Char(c));
        }
        press(&mut screen, &mut emulation, KeyCode::Enter);
        assert!(!emulation.motion_base().unwrap().ready(), "the command was done");
        for c in ":helm.rudder=400".chars() {
            press(&mut screen, &mut emulation, KeyCode::Char(c));
        }
        assert_eq!(press(&mut screen, &mut emulation, KeyCode::Enter), KeyOutcome::Nothing);
        let shown = text(&screen, &emulation);
        assert!(shown.contains("error: helm.rudder=400: helm.rudder=400 is outside its range"), "{shown}");
        assert!(
            shown.contains("motion base NOT READY") && shown.contains("applied: fault motion estop"),
            "{shown}"
        );
        assert!(shown.contains("console.arm") && shown.contains("ON"), "{shown}");
        assert_eq!(press(&mut screen, &mut emulation, KeyCode::Char('q')), KeyOutcome::Quit);
    }

    #[test]
    fn the_panel_shows_each_dial_once_heard_and_each_lamp() {
        let mut emulation = emulation("hw-profiles/utnrs-canopen.toml");
        let screen = ConsoleScreen::new(&emulation);
        let shown = text(&screen, &emulation);
        assert!(
            shown.contains("instrument.depth") && shown.contains(" - "),
            "no dial before its frame:\n{shown}"
        );
        assert!(shown.contains("○ armed"), "{shown}");
        let map = emulation.map().clone();
        let lamps = map.messages.iter().position(|m| m.name == "panel_lamps").unwrap();
        let armed = map.lamps.iter().position(|l| l.quantity.spec().name == "lamp.armed").unwrap();
        let frame = map.encode_message(lamps, |c| if c == Channel::Lamp(armed) { 1.0 } else { 0.0 });
        emulation.hear(map.messages[lamps].bus, &frame, &mut |_, _| {});
        let shown = text(&screen, &emulation);
        assert!(shown.contains("● armed"), "{shown}");
        assert!(shown.contains("11 leg_1: booting"), "{shown}");
    }
}
