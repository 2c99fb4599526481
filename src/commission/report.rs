//! The commissioning report (pure): what was tested on which profile, when, by whom, and each
//! item's verdict with the operator's note, as Markdown for the rig's logbook and JSON for tools.
//! The profile is identified by its SHA-256, so a report names exactly the file it was made with.

use sha2::{Digest, Sha256};

use super::panel::{MotionTest, Target};

/// How an item came out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The operator saw it work.
    Pass,
    /// The operator saw it fail.
    Fail,
    /// Run, but skipped by the operator before the end.
    Skipped,
    /// Never run: the test was stopped before it.
    NotRun,
}

impl Verdict {
    fn word(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "FAIL",
            Verdict::Skipped => "skipped",
            Verdict::NotRun => "not run",
        }
    }
}

/// One item of the report.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ItemReport {
    /// The quantity (or `all lamps`).
    pub name: String,
    /// What it drove.
    pub target: Target,
    /// Each setting, by its label and value.
    pub steps: Vec<(String, f64)>,
    /// The verdict.
    pub verdict: Verdict,
    /// The operator's note.
    pub note: String,
}

/// A panel test's report.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    /// When it started (RFC 3339, UTC).
    pub date: String,
    /// The profile's name.
    pub profile_name: String,
    /// The profile's file.
    pub profile: String,
    /// The SHA-256 of the profile's text, hexadecimal.
    pub profile_sha256: String,
    /// Who ran it.
    pub operator: String,
    /// The transports of the buses, `NAME=TRANSPORT`.
    pub buses: Vec<String>,
    /// The hold of each step, ms.
    pub hold_ms: u64,
    /// The motion base's test envelope, when it was driven.
    pub motion: Option<MotionShare>,
    /// How the test ended (`complete`, `stopped by the operator`, `stopped by SIGTERM`).
    pub ended: String,
    /// Every item, in order.
    pub items: Vec<ItemReport>,
}

/// The motion base's test envelope, for the report.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct MotionShare {
    /// The share of each axis's range each way.
    pub reach: f64,
    /// The share of its speed.
    pub speed: f64,
}

impl From<MotionTest> for MotionShare {
    fn from(motion: MotionTest) -> MotionShare {
        MotionShare { reach: motion.reach, speed: motion.speed }
    }
}

/// The SHA-256 of `bytes`, in lowercase hexadecimal.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

impl Report {
    /// Items that passed, failed and were not judged.
    pub fn counts(&self) -> (usize, usize, usize) {
        let of = |v: Verdict| self.items.iter().filter(|i| i.verdict == v).count();
        (of(Verdict::Pass), of(Verdict::Fail), self.items.len() - of(Verdict::Pass) - of(Verdict::Fail))
    }

    /// The report as Markdown.
    pub fn markdown(&self) -> String {
        let (passed, failed, other) = self.counts();
        let mut out = format!("# Panel test: {}\n\n", self.profile_name);
        out.push_str(&format!("- date: {}\n", self.date));
        out.push_str(&format!("- profile: `{}` (SHA-256 `{}`)\n", self.profile, self.profile_sha256));
        out.push_str(&format!(
            "- operator: {}\n",
            if self.operator.is_empty() { "(not given)" } else { &self.operator }
        ));
        out.push_str(&format!("- buses: {}\n", self.buses.join(", ")));
        out.push_str(&format!("- each step held {} ms\n", self.hold_ms));
        match self.motion {
            Some(m) => out.push_str(&format!(
                "- motion base driven within {:.0} % of each axis's range at {:.0} % of its speed\n",
                m.reach * 100.0,
                m.speed * 100.0
            )),
            None => out.push_str("- motion base not driven\n"),
        }
        out.push_str(&format!("- ended: {}\n", self.ended));
        out.push_str(&format!("- result: {passed} passed, {failed} failed, {other} not judged\n\n"));
        out.push_str("| item | settings | result | note |\n|---|---|---|---|\n");
        for item in &self.items {
            let settings: Vec<String> =
                item.steps.iter().map(|(label, value)| format!("{label} ({})", short(*value))).collect();
            out.push_str(&format!(
                "| {} | {} | {} | {} |\n",
                item.name,
                settings.join(", "),
                item.verdict.word(),
                item.note.replace('|', "\\|")
            ));
        }
        out
    }
}

fn short(value: f64) -> String {
    let text = format!("{value:.4}");
    let trimmed = text.trim_end_matches('0').trim_end_matches('.');
    if trimmed == "-0" { "0".into() } else { trimmed.into() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_report_names_its_profile_by_hash_and_each_item_with_its_verdict() {
        let report = Report {
            date: "2026-12-23T15:00:00Z".into(),
            profile_name: "utnrs-cab".into(),
            profile: "cab.toml".into(),
            profile_sha256: sha256_hex(b"abc"),
            operator: "J. Diver".into(),
            buses: vec!["panel=vcan1".into()],
            hold_ms: 500,
            motion: None,
            ended: "complete".into(),
            items: vec![
                ItemReport {
                    name: "instrument.depth".into(),
                    target: Target::Dial(0),
                    steps: vec![("neutral".into(), 0.0), ("maximum".into(), 9000.0)],
                    verdict: Verdict::Fail,
                    note: "needle sticks | at 3/4".into(),
                },
                ItemReport {
                    name: "lamp.armed".into(),
                    target: Target::Lamp(1),
                    steps: vec![("on".into(), 1.0)],
                    verdict: Verdict::Pass,
                    note: String::new(),
                },
            ],
        };
        assert_eq!(report.profile_sha256, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
        let text = report.markdown();
        assert!(text.contains("- result: 1 passed, 1 failed, 0 not judged\n"), "{text}");
        assert!(
            text.contains(
                "| instrument.depth | neutral (0), maximum (9000) | FAIL | needle sticks \\| at 3/4 |\n"
            ),
            "{text}"
        );
        let json = serde_json::to_value(&report).unwrap();
        assert_eq!(json["items"][0]["target"], serde_json::json!({ "kind": "dial", "index": 0 }));
        assert_eq!(json["items"][1]["verdict"], "pass");
    }
}
