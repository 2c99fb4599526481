//! The station's routes: the embedded page, the JSON API and the live WebSocket, every request
//! through the access checks of [`super::access`].

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use axum::Json;
use axum::Router;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, Request, State as Shared};
use axum::http::{StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::Deserialize;
use tokio::sync::oneshot;

use super::access::{self, RateLimit, Refusal};
use super::view::{self, Channels, LiveView};
use super::{LIVE_HZ, StationConfig};
use crate::cycle::Command;
use crate::profile::ChannelMap;
use crate::rig::RigLink;

const PAGE: &str = include_str!("assets/index.html");
const SCRIPT: &str = include_str!("assets/station.js");
const STYLE: &str = include_str!("assets/station.css");

/// What every handler shares.
#[derive(Clone, Debug)]
pub struct State {
    link: RigLink,
    channels: Arc<Channels>,
    token: Option<Arc<str>>,
    recordings: Arc<PathBuf>,
    rate: Arc<Mutex<RateLimit>>,
    page: Arc<str>,
    exercise: Option<crate::dis::ExerciseBoard>,
}

impl State {
    /// The shared state of a station for `link` over `map`, served at `address`.
    pub fn new(link: RigLink, map: &ChannelMap, config: &StationConfig, address: SocketAddr) -> State {
        let channels = Arc::new(Channels::of(map, link.info()));
        tracing::info!(%address, "instructor station at http://{address}/");
        State {
            link,
            channels,
            token: config.token.as_deref().map(Arc::from),
            recordings: Arc::new(config.recordings.clone()),
            rate: Arc::new(Mutex::new(RateLimit::default())),
            page: Arc::from(page()),
            exercise: config.exercise.clone(),
        }
    }

    fn live(&self) -> LiveView {
        let recording = self.link.recording_dir().map(|d| d.display().to_string());
        let exercise = self.exercise.as_ref().map(crate::dis::ExerciseBoard::read);
        LiveView::of(&self.link.snapshot(), self.link.info(), self.link.stats(), recording, exercise)
    }
}

/// The routes of a station.
pub fn router(state: State) -> Router {
    Router::new()
        .route("/", get(|Shared(state): Shared<State>| async move { html(state.page) }))
        .route("/api/channels", get(channels))
        .route("/api/snapshot", get(snapshot))
        .route("/api/live", get(live))
        .route("/api/command", post(command))
        .route("/api/recording", post(recording))
        .layer(middleware::from_fn_with_state(state.clone(), guard))
        .with_state(state)
}

/// Serves `listener` until `stopped` fires.
pub async fn serve(listener: std::net::TcpListener, state: State, stopped: oneshot::Receiver<()>) {
    let listener = match tokio::net::TcpListener::from_std(listener) {
        Ok(listener) => listener,
        Err(error) => return tracing::error!(%error, "the station cannot listen"),
    };
    let served = axum::serve(listener, router(state)).with_graceful_shutdown(async {
        let _ = stopped.await;
    });
    if let Err(error) = served.await {
        tracing::error!(%error, "the station stopped serving");
    }
}

/// The page with its script and style inlined: one request, which carries the token.
fn page() -> String {
    PAGE.replace(r#"<link rel="stylesheet" href="station.css">"#, &format!("<style>\n{STYLE}</style>"))
        .replace(r#"<script src="station.js"></script>"#, &format!("<script>\n{SCRIPT}</script>"))
}

fn html(page: Arc<str>) -> Response {
    let headers = [(header::CONTENT_TYPE, "text/html; charset=utf-8"), (header::CACHE_CONTROL, "no-store")];
    (headers, page.to_string()).into_response()
}

fn refuse(status: StatusCode, why: impl std::fmt::Display) -> Response {
    (status, Json(serde_json::json!({ "error": why.to_string() }))).into_response()
}

/// The `token` query value, wherever a page cannot set a header.
#[derive(Debug, Default, Deserialize)]
struct TokenQuery {
    token: Option<String>,
}

/// Every request: the token, and the origin of anything but a plain page load.
async fn guard(
    Shared(state): Shared<State>,
    Query(query): Query<TokenQuery>,
    request: Request,
    next: Next,
) -> Response {
    let headers = request.headers();
    let checked = access::check_token(state.token.as_deref(), headers, query.token.as_deref())
        .and_then(|()| access::check_origin(headers));
    match checked {
        Ok(()) => next.run(request).await,
        Err(refusal @ Refusal::Token) => refuse(StatusCode::UNAUTHORIZED, refusal),
        Err(refusal) => refuse(StatusCode::FORBIDDEN, refusal),
    }
}

async fn channels(Shared(state): Shared<State>) -> Json<Channels> {
    Json(state.channels.as_ref().clone())
}

async fn snapshot(Shared(state): Shared<State>) -> Json<LiveView> {
    Json(state.live())
}

async fn live(Shared(state): Shared<State>, upgrade: WebSocketUpgrade) -> Response {
    upgrade.on_upgrade(move |socket| push_live(socket, state))
}

/// Pushes the live view at [`LIVE_HZ`] until the browser goes; it sends nothing that matters
/// (commands go through `POST /api/command`), so a closed or stalled socket ends only this task.
async fn push_live(mut socket: WebSocket, state: State) {
    let mut every = tokio::time::interval(Duration::from_secs_f64(1.0 / LIVE_HZ));
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        tokio::select! {
            _ = every.tick() => {
                let Ok(text) = serde_json::to_string(&state.live()) else { return };
                let sent = tokio::time::timeout(Duration::from_secs(5), socket.send(Message::Text(text.into())));
                if !matches!(sent.await, Ok(Ok(()))) {
                    return;
                }
            }
            received = socket.recv() => {
                if !matches!(received, Some(Ok(_))) {
                    return;
                }
            }
        }
    }
}

async fn command(Shared(state): Shared<State>, body: axum::body::Bytes) -> Response {
    let command: Command = match serde_json::from_slice(&body) {
        Ok(command) => command,
        Err(error) => {
            let hint = "e.g. {\"command\": \"freeze\"} or {\"command\": \"set_failure\", \"index\": 0}";
            return refuse(StatusCode::BAD_REQUEST, format!("not a command: {error} (hint: {hint})"));
        }
    };
    if view::arms(&command) && !state.channels.station_may_arm {
        let why = "this rig's profile does not let the station arm (hint: [profile] station_may_arm = true)";
        return refuse(StatusCode::FORBIDDEN, why);
    }
    let limited = state.rate.lock().map_or(Ok(()), |mut rate| rate.take(Instant::now()));
    if let Err(refusal) = limited {
        return refuse(StatusCode::TOO_MANY_REQUESTS, refusal);
    }
    match state.link.commands().send(command) {
        Ok(()) => {
            tracing::info!(?command, "station command");
            Json(serde_json::json!({ "ok": true })).into_response()
        }
        Err(error) => refuse(StatusCode::BAD_REQUEST, error),
    }
}

/// `POST /api/recording`'s body.
#[derive(Debug, Deserialize)]
struct RecordingRequest {
    /// `start` or `stop`.
    action: String,
}

async fn recording(Shared(state): Shared<State>, Json(request): Json<RecordingRequest>) -> Response {
    let result = match request.action.as_str() {
        "start" => {
            let seconds = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
            let dir = state.recordings.join(format!("station-{seconds}"));
            state.link.start_recording(&dir).map(|()| Some(dir))
        }
        "stop" => state.link.stop_recording().map(|()| None),
        other => {
            return refuse(
                StatusCode::BAD_REQUEST,
                format!("unknown action '{other}' (hint: start or stop)"),
            );
        }
    };
    match result {
        Ok(dir) => {
            tracing::info!(action = request.action, dir = ?dir, "station recording");
            Json(serde_json::json!({ "ok": true, "dir": dir.map(|d| d.display().to_string()) }))
                .into_response()
        }
        Err(error) => refuse(StatusCode::CONFLICT, error),
    }
}
