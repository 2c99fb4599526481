//! The debrief's adapter to the station: the recordings folder's list (`GET /api/recordings`),
//! one recording's summary (`GET /api/recordings/NAME`) and its rows in pieces (`GET
//! /api/recordings/NAME/rows`, little-endian f64s as the file holds them), each read off the
//! station's runtime on a blocking thread. What a recording says is [`super::debrief`]'s.

use axum::Json;
use axum::extract::{Path as UrlPath, Query, State as Shared};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;

use super::api::{State, refuse};
use super::debrief;
use crate::record::pieces::RowFile;

/// The most rows one piece holds.
pub const MAX_PIECE_ROWS: usize = 20_000;

/// The widest stride a piece takes, rows.
pub const MAX_EVERY: u64 = 1_000_000;

/// `GET /api/recordings`: the folder's recordings, newest first.
pub async fn list(Shared(state): Shared<State>) -> Response {
    let folder = state.recordings.clone();
    let now = state.link.recording_dir();
    blocking(move || Ok(Json(debrief::entries(&folder, now.as_deref())).into_response())).await
}

/// `GET /api/recordings/NAME`: what the debrief needs to play it.
pub async fn summary(Shared(state): Shared<State>, UrlPath(name): UrlPath<String>) -> Response {
    let folder = state.recordings.clone();
    let now = state.link.recording_dir();
    blocking(move || {
        let dir = debrief::folder_of(&folder, &name).map_err(not_found)?;
        debrief::open(&dir, &name, now.as_deref())
            .map(|summary| Json(summary).into_response())
            .map_err(unplayable)
    })
    .await
}

/// `GET /api/recordings/NAME/rows`'s query.
#[derive(Debug, Deserialize)]
pub struct PieceQuery {
    /// The piece starts at the first row of this cycle or after it.
    from_tick: f64,
    /// Rows, at most [`MAX_PIECE_ROWS`].
    count: usize,
    /// Every how many rows (1 for each).
    #[serde(default = "every_row")]
    every: u64,
}

fn every_row() -> u64 {
    1
}

/// `GET /api/recordings/NAME/rows?from_tick=T&count=N&every=K`: N rows from cycle T on,
/// every K-th, each its columns as little-endian f64s (the summary's `columns.width` each).
pub async fn piece(
    Shared(state): Shared<State>,
    UrlPath(name): UrlPath<String>,
    Query(query): Query<PieceQuery>,
) -> Response {
    if let Err(why) = check_piece(&query) {
        return refuse(StatusCode::BAD_REQUEST, why);
    }
    let folder = state.recordings.clone();
    blocking(move || {
        let dir = debrief::folder_of(&folder, &name).map_err(not_found)?;
        let file = RowFile::open(&dir).map_err(unplayable)?;
        let first = file.row_at_tick(query.from_tick).map_err(unplayable)?;
        let mut bytes = Vec::new();
        file.read_row_bytes(first, query.count, query.every, &mut bytes).map_err(unplayable)?;
        Ok(([(header::CONTENT_TYPE, "application/octet-stream"), (header::CACHE_CONTROL, "no-store")], bytes)
            .into_response())
    })
    .await
}

fn check_piece(query: &PieceQuery) -> Result<(), String> {
    if !(query.from_tick.is_finite() && query.from_tick >= 0.0) {
        return Err(format!("from_tick = {}: must be a cycle, 0 or more", query.from_tick));
    }
    if !(1..=MAX_PIECE_ROWS).contains(&query.count) {
        return Err(format!(
            "count = {}: must be 1..={MAX_PIECE_ROWS} (hint: ask for more pieces)",
            query.count
        ));
    }
    if !(1..=MAX_EVERY).contains(&query.every) {
        return Err(format!("every = {}: must be 1..={MAX_EVERY}", query.every));
    }
    Ok(())
}

fn not_found(why: String) -> Response {
    refuse(StatusCode::NOT_FOUND, why)
}

fn unplayable(why: String) -> Response {
    refuse(StatusCode::UNPROCESSABLE_ENTITY, why)
}

/// Runs `work`, which reads files, on a blocking thread.
async fn blocking(work: impl FnOnce() -> Result<Response, Response> + Send + 'static) -> Response {
    match tokio::task::spawn_blocking(work).await {
        Ok(Ok(response) | Err(response)) => response,
        Err(_) => refuse(StatusCode::INTERNAL_SERVER_ERROR, "the recording's reader ended early"),
    }
}
