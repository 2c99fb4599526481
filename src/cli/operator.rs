//! The operator of a commissioning command (`calibrate`, `panel test`): prompts out and answers
//! in, on a terminal (text on stderr, a live line redrawn in place, answers typed on stdin) or for
//! a script (`--json`: one JSON event per line on stdout, answers one word per line on stdin), so
//! a test drives the very procedure a technician follows.
//!
//! Answers: Enter or `next`; `skip`; `quit`; `yes`/`no` (also `y`/`n`); `pass`/`fail` with an
//! optional note after it. stdin reaching its end is a quit.

use std::io::{BufRead, IsTerminal, Write};
use std::sync::mpsc::{Receiver, RecvTimeoutError, TryRecvError, channel};
use std::time::Duration;

use anyhow::Result;

/// What the operator said.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) enum Answer {
    /// Go on (Enter).
    Next,
    /// Skip this item.
    Skip,
    /// Stop here.
    Quit,
    /// Yes to a question.
    Yes,
    /// No to a question.
    No,
    /// The item passed, with a note.
    Pass(String),
    /// The item failed, with a note.
    Fail(String),
    /// Anything else, as typed.
    Other(String),
}

impl Answer {
    fn parse(line: &str) -> Answer {
        let line = line.trim();
        let (word, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        let note = rest.trim().to_owned();
        match word.to_ascii_lowercase().as_str() {
            "" | "next" | "ok" => Answer::Next,
            "s" | "skip" => Answer::Skip,
            "q" | "quit" => Answer::Quit,
            "y" | "yes" => Answer::Yes,
            "n" | "no" => Answer::No,
            "p" | "pass" => Answer::Pass(note),
            "f" | "fail" => Answer::Fail(note),
            _ => Answer::Other(line.to_owned()),
        }
    }
}

/// The operator's side of the session.
pub(super) struct Operator {
    json: bool,
    answers: Receiver<String>,
    live_shown: bool,
    terminal: bool,
}

impl Operator {
    /// An operator on this process's stdin and stdout/stderr; `json` for a script.
    pub(super) fn start(json: bool) -> Result<Operator> {
        let (send, answers) = channel();
        std::thread::Builder::new().name("operator".into()).spawn(move || {
            for line in std::io::stdin().lock().lines() {
                let Ok(line) = line else { break };
                if send.send(line).is_err() {
                    break;
                }
            }
        })?;
        Ok(Operator { json, answers, live_shown: false, terminal: std::io::stderr().is_terminal() })
    }

    /// Tells the operator something: a JSON event `{"event": kind, ...fields, "text": text}`, or
    /// the text on its own line.
    pub(super) fn say(&mut self, kind: &str, fields: serde_json::Value, text: &str) -> Result<()> {
        if self.json {
            let mut event = serde_json::Map::new();
            event.insert("event".into(), kind.into());
            if let serde_json::Value::Object(fields) = fields {
                event.extend(fields);
            }
            event.insert("text".into(), text.into());
            let mut out = std::io::stdout().lock();
            writeln!(out, "{}", serde_json::Value::Object(event))?;
            out.flush()?;
            return Ok(());
        }
        self.clear_live();
        eprintln!("{text}");
        Ok(())
    }

    /// What the operator reads on stdout as the command's result (a diff, a report): printed as
    /// text on a terminal, as an event for a script.
    pub(super) fn show(&mut self, kind: &str, text: &str) -> Result<()> {
        if self.json {
            return self.say(kind, serde_json::json!({}), text);
        }
        self.clear_live();
        let mut out = std::io::stdout().lock();
        out.write_all(text.as_bytes())?;
        out.flush()?;
        Ok(())
    }

    /// The live line (what a control reads now), redrawn in place on a terminal; nothing for a
    /// script, which reads the events.
    pub(super) fn live(&mut self, line: &str) {
        if self.json || !self.terminal {
            return;
        }
        eprint!("\r{line}\x1b[K");
        self.live_shown = true;
    }

    fn clear_live(&mut self) {
        if self.live_shown {
            eprint!("\r\x1b[K");
            self.live_shown = false;
        }
    }

    /// The operator's answer if one has come, without waiting.
    pub(super) fn poll(&mut self) -> Option<Answer> {
        match self.answers.try_recv() {
            Ok(line) => Some(Answer::parse(&line)),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Answer::Quit),
        }
    }

    /// Waits up to `timeout` for an answer.
    pub(super) fn wait(&mut self, timeout: Duration) -> Option<Answer> {
        match self.answers.recv_timeout(timeout) {
            Ok(line) => Some(Answer::parse(&line)),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => Some(Answer::Quit),
        }
    }

    /// Asks a yes/no question and waits for the answer (anything but yes is no).
    pub(super) fn confirm(&mut self, fields: serde_json::Value, question: &str) -> Result<bool> {
        let prompt = if self.json { question.to_owned() } else { format!("{question} [y/N] ") };
        self.say("confirm", fields, &prompt)?;
        loop {
            match self.wait(Duration::from_secs(3600)) {
                Some(Answer::Yes) => return Ok(true),
                Some(Answer::No | Answer::Quit | Answer::Next) => return Ok(false),
                Some(_) => self.say("confirm", serde_json::json!({}), "answer yes or no")?,
                None => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_are_read_by_their_first_word_with_a_note_after_it() {
        assert_eq!(Answer::parse(""), Answer::Next);
        assert_eq!(Answer::parse("  NEXT "), Answer::Next);
        assert_eq!(Answer::parse("s"), Answer::Skip);
        assert_eq!(Answer::parse("fail needle sticks at 3/4"), Answer::Fail("needle sticks at 3/4".into()));
        assert_eq!(Answer::parse("pass"), Answer::Pass(String::new()));
        assert_eq!(Answer::parse("maybe"), Answer::Other("maybe".into()));
    }
}
