//! The station's routes: the embedded page, the JSON API and the live WebSocket, every request
//! through the access checks of [`super::access`].

use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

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
use super::history::{self, HISTORY_HZ, HISTORY_S, History, HistoryView, Sample};
use super::server::{self, Connections, Peer};
use super::view::{self, Channels, LiveView};
use super::{LIVE_HZ, StationConfig};
use crate::cycle::Command;
use crate::profile::ChannelMap;
use crate::rig::RigLink;

const PAGE: &str = include_str!("assets/index.html");
const SCRIPT: &str = include_str!("assets/station.js");
const PICTURES: &str = include_str!("assets/pictures.js");
const WIDGETS: &str = include_str!("assets/widgets.js");
const DEBRIEF_PAGE: &str = include_str!("assets/debrief.html");
const DEBRIEF: &str = include_str!("assets/debrief.js");
const PICTURES_MARKUP: &str = include_str!("assets/pictures.html");
const STYLE: &str = include_str!("assets/station.css");
const PILOT_PAGE: &str = include_str!("assets/pilot.html");
const PILOT: &str = include_str!("assets/pilot.js");

/// Live WebSockets at once.
pub const MAX_LIVE_SOCKETS: usize = 16;

/// The largest message or frame a live WebSocket takes from the browser, bytes: it sends
/// nothing that matters, so anything longer ends the socket instead of filling memory.
pub const MAX_SOCKET_INPUT: usize = 4096;

/// Clients whose command rate is remembered; beyond it the longest idle is forgotten.
const RATES_REMEMBERED: usize = 1024;

/// What every handler shares.
#[derive(Clone, Debug)]
pub struct State {
    pub(super) link: RigLink,
    channels: Arc<Channels>,
    token: Option<Arc<str>>,
    bound: SocketAddr,
    hosts: Arc<[String]>,
    pub(super) recordings: Arc<PathBuf>,
    rates: Arc<Mutex<HashMap<(std::net::IpAddr, bool), RateLimit>>>,
    sockets: Arc<AtomicUsize>,
    connections: Arc<Mutex<Connections>>,
    page: Arc<str>,
    debrief_page: Arc<str>,
    pilot_page: Arc<str>,
    exercise: Option<crate::attach::dis_gateway::ExerciseBoard>,
    image_generator: Option<crate::attach::cigi_host::HostBoard>,
    history: Arc<Mutex<History>>,
    pub(super) lessons: Arc<PathBuf>,
    pub(super) lesson: Arc<Mutex<Option<super::lesson::LessonRun>>>,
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
            bound: address,
            hosts: config.hosts.clone().into(),
            recordings: Arc::new(config.recordings.clone()),
            rates: Arc::default(),
            sockets: Arc::default(),
            connections: Arc::default(),
            page: Arc::from(inlined(PAGE)),
            debrief_page: Arc::from(inlined(DEBRIEF_PAGE)),
            pilot_page: Arc::from(inlined(PILOT_PAGE)),
            exercise: config.exercise.clone(),
            image_generator: config.image_generator.clone(),
            history: Arc::default(),
            lessons: Arc::new(config.lessons.clone()),
            lesson: Arc::default(),
        }
    }

    /// The count of live sockets open.
    pub(super) fn sockets(&self) -> &Arc<AtomicUsize> {
        &self.sockets
    }

    /// Keeps the rig's present moment in the history.
    fn sample(&self) {
        let snapshot = self.link.snapshot();
        let eta = &snapshot.state.eta;
        let sample = Sample {
            tick: snapshot.report.tick,
            time_s: snapshot.report.tick as f64 / self.link.info().rate_hz,
            ned_m: [eta[0], eta[1], eta[2]],
            heading_deg: history::heading_deg(eta[5]),
            readings: snapshot.readings,
        };
        if let Ok(mut history) = self.history.lock() {
            history.push(sample);
        }
    }

    fn live(&self) -> LiveView {
        let recording = self.link.recording_dir().map(|d| d.display().to_string());
        let exercise = self.exercise.as_ref().map(crate::attach::dis_gateway::ExerciseBoard::read);
        let mut view =
            LiveView::of(&self.link.snapshot(), self.link.info(), self.link.stats(), recording, exercise);
        view.lesson = super::plans::view(self, view.time_s);
        view.image_generator = self.image_generator.as_ref().map(crate::attach::cigi_host::HostBoard::read);
        view
    }
}

/// The routes of a station.
pub fn router(state: State) -> Router {
    Router::new()
        .route("/", get(|Shared(state): Shared<State>| async move { html(state.page) }))
        .route("/debrief", get(|Shared(state): Shared<State>| async move { html(state.debrief_page) }))
        .route("/pilot", get(|Shared(state): Shared<State>| async move { html(state.pilot_page) }))
        .route("/api/scene", get(super::pilot::scene))
        .route("/api/pose", get(super::pilot::pose))
        .route("/api/channels", get(channels))
        .route("/api/snapshot", get(snapshot))
        .route("/api/history", get(recent))
        .route("/api/live", get(live))
        .route("/api/command", post(command))
        .route("/api/estop", post(emergency_stop))
        .route("/api/recording", post(recording))
        .route("/api/lessons", get(super::plans::list))
        .route("/api/lesson", post(super::plans::start_or_stop))
        .route("/api/recordings", get(super::recordings::list))
        .route("/api/recordings/{name}", get(super::recordings::summary))
        .route("/api/recordings/{name}/rows", get(super::recordings::piece))
        .layer(middleware::from_fn_with_state(state.clone(), guard))
        .with_state(state)
}

/// Serves `listener` until `stopped` fires, through [`server::serve`]'s connection caps.
pub async fn serve(listener: std::net::TcpListener, state: State, stopped: oneshot::Receiver<()>) {
    let listener = match tokio::net::TcpListener::from_std(listener) {
        Ok(listener) => listener,
        Err(error) => return tracing::error!(%error, "the station cannot listen"),
    };
    let connections = Arc::clone(&state.connections);
    tokio::spawn(keep_watch(state.clone()));
    server::serve(listener, router(state), connections, stopped).await;
}

/// Samples the rig into the history, and runs the lesson plan, at [`HISTORY_HZ`] for as long
/// as the station serves.
async fn keep_watch(state: State) {
    let mut every = tokio::time::interval(Duration::from_secs_f64(1.0 / HISTORY_HZ));
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        every.tick().await;
        state.sample();
        super::plans::advance(&state);
    }
}

/// A page with its scripts, style and the pictures' markup (both pages draw them) inlined: one
/// request, which carries the token.
fn inlined(page: &str) -> String {
    let script = |file: &str, text: &str| {
        (format!(r#"<script src="{file}"></script>"#), format!("<script>\n{text}</script>"))
    };
    let scripts = [
        script("widgets.js", WIDGETS),
        script("station.js", SCRIPT),
        script("pictures.js", PICTURES),
        script("debrief.js", DEBRIEF),
        script("pilot.js", PILOT),
    ];
    let styled = page
        .replace(r#"<link rel="stylesheet" href="station.css">"#, &format!("<style>\n{STYLE}</style>"))
        .replace("  <!-- pictures.html -->\n", PICTURES_MARKUP);
    scripts.iter().fold(styled, |page, (tag, inline)| page.replace(tag, inline))
}

fn html(page: Arc<str>) -> Response {
    let headers = [(header::CONTENT_TYPE, "text/html; charset=utf-8"), (header::CACHE_CONTROL, "no-store")];
    (headers, page.to_string()).into_response()
}

pub(super) fn refuse(status: StatusCode, why: impl std::fmt::Display) -> Response {
    (status, Json(serde_json::json!({ "error": why.to_string() }))).into_response()
}

/// The `token` query value, wherever a page cannot set a header.
#[derive(Debug, Default, Deserialize)]
struct TokenQuery {
    token: Option<String>,
}

/// Every request: the host it names, the token, and the origin.
async fn guard(
    Shared(state): Shared<State>,
    Query(query): Query<TokenQuery>,
    request: Request,
    next: Next,
) -> Response {
    let headers = request.headers();
    let checked = access::check_host(headers, state.bound, &state.hosts)
        .and_then(|()| access::check_token(state.token.as_deref(), headers, query.token.as_deref()))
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

/// `GET /api/history`'s query.
#[derive(Debug, Deserialize)]
struct HistoryQuery {
    /// How far back, s (default: all the station keeps).
    seconds: Option<f64>,
}

/// `GET /api/history`: the last minutes of the vehicle, as columns.
async fn recent(Shared(state): Shared<State>, Query(query): Query<HistoryQuery>) -> Response {
    let seconds = query.seconds.unwrap_or(HISTORY_S);
    if !(seconds.is_finite() && seconds > 0.0) {
        let why = format!(
            "seconds = {seconds}: must be a positive number (hint: at most {HISTORY_S}, the station keeps no more)"
        );
        return refuse(StatusCode::BAD_REQUEST, why);
    }
    let view = state.history.lock().map(|h| h.view(seconds)).unwrap_or_else(|_| HistoryView::default());
    Json(view).into_response()
}

async fn live(Shared(state): Shared<State>, upgrade: WebSocketUpgrade) -> Response {
    let Some(seat) = LiveSeat::take(&state.sockets) else {
        let why = format!("{MAX_LIVE_SOCKETS} live views are open already (hint: close a station tab)");
        return refuse(StatusCode::SERVICE_UNAVAILABLE, why);
    };
    upgrade
        .max_message_size(MAX_SOCKET_INPUT)
        .max_frame_size(MAX_SOCKET_INPUT)
        .on_upgrade(move |socket| push_live(socket, state, seat))
}

/// One of the [`MAX_LIVE_SOCKETS`] places, given back when the socket ends.
pub(super) struct LiveSeat(Arc<AtomicUsize>);

impl LiveSeat {
    pub(super) fn take(count: &Arc<AtomicUsize>) -> Option<LiveSeat> {
        let taken = count
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| (n < MAX_LIVE_SOCKETS).then_some(n + 1));
        taken.is_ok().then(|| LiveSeat(Arc::clone(count)))
    }
}

impl Drop for LiveSeat {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::AcqRel);
    }
}

/// Pushes the live view at [`LIVE_HZ`] until the browser goes.
async fn push_live(socket: WebSocket, state: State, _seat: LiveSeat) {
    let every = Duration::from_secs_f64(1.0 / LIVE_HZ);
    push_until_gone(socket, every, || serde_json::to_string(&state.live()).ok().map(Some)).await;
}

/// Every `every`, sends what `next` gives (`Some(None)`: nothing new this time; `None`: stop)
/// until the browser goes. The browser sends nothing that matters (commands go through `POST
/// /api/command`), so a closed or stalled socket ends only this task.
pub(super) async fn push_until_gone(
    mut socket: WebSocket,
    every: Duration,
    mut next: impl FnMut() -> Option<Option<String>>,
) {
    let mut every = tokio::time::interval(every);
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        tokio::select! {
            _ = every.tick() => {
                let Some(next) = next() else { return };
                let Some(text) = next else { continue };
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

async fn command(
    Shared(state): Shared<State>,
    peer: Option<axum::Extension<Peer>>,
    body: axum::body::Bytes,
) -> Response {
    let command: Command = match serde_json::from_slice(&body) {
        Ok(command) => command,
        Err(error) => {
            let hint = "e.g. {\"command\": \"freeze\"} or {\"command\": \"set_failure\", \"index\": 0}";
            return refuse(StatusCode::BAD_REQUEST, format!("not a command: {error} (hint: {hint})"));
        }
    };
    give(&state, peer, command)
}

/// `POST /api/estop`, for an external emergency-stop button: the emergency stop, with no body.
async fn emergency_stop(Shared(state): Shared<State>, peer: Option<axum::Extension<Peer>>) -> Response {
    give(&state, peer, Command::EmergencyStop)
}

/// Gives the rig a station command, unless it is not the station's to give, the profile does
/// not let the station arm, or its client has used up its rate (an emergency stop has no rate:
/// it always gets through).
fn give(state: &State, peer: Option<axum::Extension<Peer>>, command: Command) -> Response {
    if command.is_internal() {
        let why = "not a station command: the exercise's contacts come from the DIS gateway (hint: emergency_stop, reset_emergency_stop, arm, disarm, normal, freeze, zero, console_mode, set_current, clear_current, set_turbulence, clear_turbulence, set_failure, clear_failure)";
        return refuse(StatusCode::BAD_REQUEST, why);
    }
    if view::arms(&command) && !state.channels.station_may_arm {
        let why = "this rig's profile does not let the station arm (hint: [profile] station_may_arm = true)";
        return refuse(StatusCode::FORBIDDEN, why);
    }
    if matches!(command, Command::Reposition { .. }) && {
        let report = state.link.snapshot().report;
        crate::cycle::bridge::vehicle_moves(report.lifecycle, report.mode)
    } {
        let why =
            "a reposition is taken only while the vehicle is frozen (hint: freeze first, then reposition)";
        return refuse(StatusCode::CONFLICT, why);
    }
    let client = peer.map_or(std::net::IpAddr::from([0, 0, 0, 0]), |p| p.address.ip());
    let limited = match command {
        Command::EmergencyStop => Ok(()),
        _ => take_rate(&state.rates, (client, view::stops(&command)), Instant::now()),
    };
    if let Err(refusal) = limited {
        return refuse(StatusCode::TOO_MANY_REQUESTS, refusal);
    }
    match state.link.commands().send(command) {
        Ok(()) => {
            match command {
                Command::EmergencyStop | Command::ResetEmergencyStop => {
                    tracing::warn!(?command, "station command")
                }
                _ => tracing::info!(?command, "station command"),
            }
            Json(serde_json::json!({ "ok": true })).into_response()
        }
        Err(error) => refuse(StatusCode::BAD_REQUEST, error),
    }
}

/// Takes one command's token from its client's bucket (`key`: the client's address, and whether
/// the command stops something): each client has its own, so a flooding client exhausts only
/// its own, and the commands that stop or hold (disarm, freeze, zero) have a bucket of
/// their own, which no flood of other commands empties. The longest idle buckets are forgotten
/// beyond [`RATES_REMEMBERED`].
fn take_rate(
    rates: &Mutex<HashMap<(std::net::IpAddr, bool), RateLimit>>,
    key: (std::net::IpAddr, bool),
    now: Instant,
) -> Result<(), Refusal> {
    let Ok(mut rates) = rates.lock() else { return Ok(()) };
    if rates.len() >= RATES_REMEMBERED && !rates.contains_key(&key) {
        let oldest = rates.iter().min_by_key(|(_, r)| r.last_used()).map(|(id, _)| *id);
        if let Some(id) = oldest {
            rates.remove(&id);
        }
    }
    rates.entry(key).or_default().take(now)
}

/// The station's next recording folder: `station-DATE` beside the others
/// ([`crate::rig::recording::dated_dir`]).
fn new_recording_dir(recordings: &std::path::Path, now: SystemTime) -> PathBuf {
    crate::rig::recording::dated_dir(recordings, "station", now)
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
            let dir = new_recording_dir(&state.recordings, SystemTime::now());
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_station_recording_goes_to_a_dated_folder_never_one_made_beforehand() {
        let dir = std::env::temp_dir().join(format!("hilbridge-station-dirs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let when = std::time::UNIX_EPOCH + Duration::from_secs(1_798_045_512);
        assert_eq!(new_recording_dir(&dir, when), dir.join("station-20261223T170512Z"));
        std::fs::create_dir(dir.join("station-20261223T170512Z")).unwrap();
        std::os::unix::fs::symlink("/tmp", dir.join("station-20261223T170512Z-2")).unwrap();
        assert_eq!(new_recording_dir(&dir, when), dir.join("station-20261223T170512Z-3"));
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn each_client_has_its_own_buckets_and_the_stopping_commands_one_apart() {
        let rates = Mutex::new(HashMap::new());
        let now = Instant::now();
        let (flooder, other) =
            (std::net::IpAddr::from([127, 0, 0, 2]), std::net::IpAddr::from([127, 0, 0, 3]));
        for _ in 0..super::access::COMMAND_BURST as usize {
            assert_eq!(take_rate(&rates, (flooder, false), now), Ok(()));
        }
        assert_eq!(take_rate(&rates, (flooder, false), now), Err(Refusal::Rate), "the flood is held");
        assert_eq!(take_rate(&rates, (flooder, true), now), Ok(()), "its disarm still goes");
        assert_eq!(take_rate(&rates, (other, false), now), Ok(()), "another client is not held");
        let later = now + Duration::from_millis(100);
        assert_eq!(take_rate(&rates, (flooder, false), later), Ok(()), "a tenth of a second refills two");
        assert_eq!(take_rate(&rates, (flooder, false), later), Ok(()));
        assert_eq!(take_rate(&rates, (flooder, false), later), Err(Refusal::Rate));
    }

    #[test]
    fn beyond_the_clients_remembered_the_longest_idle_is_forgotten() {
        let rates = Mutex::new(HashMap::new());
        let start = Instant::now();
        let client = |n: usize| (std::net::IpAddr::from([10, 0, (n >> 8) as u8, n as u8]), false);
        for n in 0..RATES_REMEMBERED {
            take_rate(&rates, client(n), start + Duration::from_millis(n as u64 + 1)).unwrap();
        }
        let then = start + Duration::from_secs(5);
        take_rate(&rates, client(0), then).unwrap();
        assert_eq!(rates.lock().unwrap().len(), RATES_REMEMBERED, "a known client forgets no one");
        take_rate(&rates, client(RATES_REMEMBERED), then).unwrap();
        let remembered = rates.lock().unwrap();
        assert_eq!(remembered.len(), RATES_REMEMBERED);
        assert!(!remembered.contains_key(&client(1)), "the longest idle is forgotten");
        assert!(remembered.contains_key(&client(0)) && remembered.contains_key(&client(RATES_REMEMBERED)));
    }

    #[test]
    fn live_views_are_capped_and_a_closed_one_gives_its_place_back() {
        let count = Arc::new(AtomicUsize::new(0));
        let mut seats: Vec<LiveSeat> =
            (0..MAX_LIVE_SOCKETS).map(|_| LiveSeat::take(&count).expect("a place")).collect();
        assert_eq!(count.load(Ordering::Acquire), MAX_LIVE_SOCKETS);
        assert!(LiveSeat::take(&count).is_none(), "the seventeenth is refused");
        drop(seats.pop());
        assert_eq!(count.load(Ordering::Acquire), MAX_LIVE_SOCKETS - 1);
        assert!(LiveSeat::take(&count).is_some(), "a closed tab's place is taken again");
    }

    #[test]
    fn each_page_carries_its_scripts_and_style_inline() {
        let page = inlined(PAGE);
        assert!(!page.contains(".css\"") && !page.contains(".js\"></script>"), "nothing left to fetch");
        for text in [STYLE, WIDGETS, SCRIPT, PICTURES] {
            assert!(page.contains(text));
        }
        let debrief = inlined(DEBRIEF_PAGE);
        assert!(!debrief.contains(".css\"") && !debrief.contains(".js\"></script>"));
        for text in [STYLE, WIDGETS, PICTURES, DEBRIEF] {
            assert!(debrief.contains(text));
        }
        assert!(!debrief.contains(SCRIPT), "the debrief has no live view");
        for page in [&page, &debrief] {
            assert!(page.contains(PICTURES_MARKUP) && !page.contains("<!-- pictures.html -->"));
        }
    }
}
