//! The lesson plans' adapter to the rig: the station's folder of plans (`GET /api/lessons`),
//! starting and stopping one (`POST /api/lesson`), and the watch's turn, which gives each step
//! that falls due to the command box, so the rig logs and records it as an instructor's
//! command. The plans themselves, read and run, are [`super::lesson`]'s.

use std::path::Path;

use axum::Json;
use axum::extract::State as Shared;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};

use super::api::{State, refuse};
use super::lesson::{self, LessonRun, LessonView};

/// The most plans a folder lists.
const MAX_PLANS: usize = 200;

/// One plan of the folder, as `GET /api/lessons` lists it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanEntry {
    /// Its file name.
    pub file: String,
    /// Its name (the file's, when it cannot be read).
    pub name: String,
    /// What it trains.
    pub description: String,
    /// How many steps.
    pub steps: usize,
    /// Why it cannot run on this rig, if it cannot.
    pub error: Option<String>,
}

/// The plans' files in `folder`, by name: those on disk, else (for the shipped folder, when
/// the binary runs away from its checkout) the shipped ones.
fn plan_files(folder: &Path) -> Vec<(String, String)> {
    let on_disk = std::fs::read_dir(folder).ok().map(|entries| {
        let mut files: Vec<(String, String)> = entries
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml") && p.is_file())
            .take(MAX_PLANS)
            .filter_map(|p| {
                Some((p.file_name()?.to_str()?.to_owned(), crate::profile::read_config(&p).ok()?))
            })
            .collect();
        files.sort();
        files
    });
    on_disk.unwrap_or_else(|| {
        (crate::shipped::FILES.iter())
            .filter(|f| Path::new(f.path).parent() == Some(folder))
            .filter_map(|f| Some((Path::new(f.path).file_name()?.to_str()?.to_owned(), f.text.to_owned())))
            .collect()
    })
}

/// `GET /api/lessons`.
pub async fn list(Shared(state): Shared<State>) -> Json<Vec<PlanEntry>> {
    let info = state.link.info();
    let entries = plan_files(&state.lessons)
        .into_iter()
        .map(|(file, text)| match lesson::parse(&file, &text, info) {
            Ok(plan) => PlanEntry {
                file,
                name: plan.name,
                description: plan.description,
                steps: plan.steps.len(),
                error: None,
            },
            Err(errors) => PlanEntry {
                name: file.clone(),
                file,
                description: String::new(),
                steps: 0,
                error: Some(errors.to_string()),
            },
        })
        .collect();
    Json(entries)
}

/// `POST /api/lesson`'s body.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LessonRequest {
    /// `start` or `stop`.
    action: String,
    /// The plan's file name in the station's folder (to start).
    file: Option<String>,
}

/// `POST /api/lesson`: starts a plan of the folder, or stops the one running.
pub async fn start_or_stop(Shared(state): Shared<State>, Json(request): Json<LessonRequest>) -> Response {
    let result = match (request.action.as_str(), request.file) {
        ("start", Some(file)) => start(&state, &file),
        ("stop", None) => stop(&state),
        _ => Err((
            StatusCode::BAD_REQUEST,
            "expected {\"action\": \"start\", \"file\": \"NAME.toml\"} or {\"action\": \"stop\"}".to_owned(),
        )),
    };
    match result {
        Ok(name) => Json(serde_json::json!({ "ok": true, "lesson": name })).into_response(),
        Err((status, why)) => refuse(status, why),
    }
}

fn start(state: &State, file: &str) -> Result<String, (StatusCode, String)> {
    let plain = Path::new(file).file_name().is_some_and(|n| n == file) && file.ends_with(".toml");
    if !plain {
        return Err((
            StatusCode::BAD_REQUEST,
            format!("'{file}' is not a plan's file name (hint: NAME.toml, as GET /api/lessons lists it)"),
        ));
    }
    let Some((_, text)) = plan_files(&state.lessons).into_iter().find(|(f, _)| f == file) else {
        return Err((StatusCode::NOT_FOUND, format!("no lesson plan {file} in {}", state.lessons.display())));
    };
    let plan = lesson::parse(file, &text, state.link.info())
        .map_err(|e| (StatusCode::BAD_REQUEST, e.to_string()))?;
    let Ok(mut running) = state.lesson.lock() else {
        return Err((StatusCode::INTERNAL_SERVER_ERROR, "the lesson's lock is poisoned".to_owned()));
    };
    if let Some(run) = running.as_ref().filter(|r| !r.finished()) {
        let name = run.view(0.0).name;
        return Err((StatusCode::CONFLICT, format!("the plan '{name}' is running (hint: stop it first)")));
    }
    let snapshot = state.link.snapshot();
    let time_s = snapshot.report.tick as f64 / state.link.info().rate_hz;
    let name = plan.name.clone();
    tracing::info!(file, name, "lesson plan started");
    *running = Some(LessonRun::start(plan, file.to_owned(), snapshot.report.tick, time_s));
    Ok(name)
}

fn stop(state: &State) -> Result<String, (StatusCode, String)> {
    let taken = state.lesson.lock().ok().and_then(|mut running| running.take());
    match taken {
        Some(run) => {
            let name = run.view(0.0).name;
            tracing::info!(name, "lesson plan stopped");
            Ok(name)
        }
        None => Err((StatusCode::CONFLICT, "no lesson plan is running".to_owned())),
    }
}

/// The watch's turn: every step whose turn has come goes to the command box, in order; a step
/// the box cannot take now waits for the next turn.
pub fn advance(state: &State) {
    let Ok(mut running) = state.lesson.lock() else { return };
    let Some(run) = running.as_mut() else { return };
    let snapshot = state.link.snapshot();
    let time_s = snapshot.report.tick as f64 / state.link.info().rate_hz;
    while let Some((index, step)) = run.due(time_s, &snapshot.readings) {
        if let Some(command) = step.command
            && let Err(error) = state.link.commands().send(command)
        {
            tracing::warn!(%error, step = index + 1, "a lesson step waits: the command box refused it");
            return;
        }
        tracing::info!(step = index + 1, text = step.text, "lesson step");
        run.came(index, time_s);
    }
}

/// The running plan, as the live view shows it at `time_s`.
pub fn view(state: &State, time_s: f64) -> Option<LessonView> {
    state.lesson.lock().ok()?.as_ref().map(|run| run.view(time_s))
}
