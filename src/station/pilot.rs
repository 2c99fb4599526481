//! The pilot's monitor: `GET /pilot`, a full-screen page whose own small WebGL2 renderer draws
//! the seed's scene (the bottom's 1 × 1 m grid, the wall, the water beyond the visibility) from
//! the camera on the vehicle; `GET /api/scene`, what stands still in it (the profile's glTF
//! models as plain vertex and index lists); and `GET /api/pose`, a
//! WebSocket that pushes the vehicle's pose and the camera's view once for every cycle, which
//! the page interpolates to its own frame rate.

use std::time::Duration;

use axum::Json;
use axum::extract::State as Shared;
use axum::extract::ws::{WebSocket, WebSocketUpgrade};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

use super::api::{LiveSeat, State, refuse};
use crate::rig::{RigInfo, Snapshot};
use crate::view::model::MeshPart;

/// How often the pose socket looks for a new cycle (a cycle of the fastest rig is 1 ms or more).
pub const POSE_LOOK_EVERY: Duration = Duration::from_millis(2);

/// What stands still in the pilot's scene.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Scene {
    /// The vehicle's kind.
    pub vehicle_kind: &'static str,
    /// Cycles per second (the pose's rate).
    pub rate_hz: f64,
    /// The camera's place on the vehicle, forward, starboard, down, m.
    pub camera_mount_m: [f64; 3],
    /// The monitor's width over its height.
    pub aspect_ratio: f64,
    /// The water's colour, linear RGB 0..1.
    pub water_colour_rgb: [f64; 3],
    /// The bottom's depth, m.
    pub floor_depth_m: f64,
    /// The wall's north coordinate, m (none: no wall).
    pub wall_north_m: Option<f64>,
    /// Where the vehicle's profile starts it, north, east, down m (the spectator stands near).
    pub start_ned_m: [f64; 3],
    /// The models standing in the scene, as triangle lists.
    pub models: Vec<DrawnModel>,
}

/// A model as the page draws it: its origin and its triangles about it, a list a colour.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DrawnModel {
    /// Its name.
    pub name: String,
    /// Its origin, north, east, down m.
    pub position_ned_m: [f64; 3],
    /// Its triangles (shared with the channel map).
    pub parts: std::sync::Arc<[MeshPart]>,
}

impl Scene {
    /// The scene of a rig.
    pub fn of(info: &RigInfo) -> Scene {
        let view = &info.view;
        Scene {
            vehicle_kind: info.vehicle_kind,
            rate_hz: info.rate_hz,
            camera_mount_m: view.camera_mount_m,
            aspect_ratio: view.aspect_ratio,
            water_colour_rgb: view.water_colour_rgb,
            floor_depth_m: info.floor_depth_m,
            wall_north_m: view.wall_north_m,
            start_ned_m: [info.start_eta[0], info.start_eta[1], info.start_eta[2]],
            models: view
                .models
                .iter()
                .map(|model| DrawnModel {
                    name: model.name.clone(),
                    position_ned_m: model.placement.position_ned_m,
                    parts: model.parts.clone(),
                })
                .collect(),
        }
    }
}

/// One cycle's pose, as the page draws it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Pose {
    /// The cycle.
    pub tick: u64,
    /// The rig's time, s.
    pub time_s: f64,
    /// North, east, down m; roll, pitch, yaw rad.
    pub eta: [f64; 6],
    /// The camera's pan, rad (starboard positive).
    pub pan_rad: f64,
    /// Its tilt, rad (up positive).
    pub tilt_rad: f64,
    /// The vertical field of view, rad.
    pub field_of_view_rad: f64,
    /// The visibility, m (none: infinite).
    pub visibility_m: Option<f64>,
    /// The simulation runs.
    pub simulating: bool,
    /// When the station sent it, ms since the Unix epoch (the page on the same machine measures
    /// the pose's age on screen from it).
    pub sent_unix_ms: f64,
}

impl Pose {
    /// The pose of a snapshot of a rig cycling at `rate_hz`.
    pub fn of(snapshot: &Snapshot, rate_hz: f64) -> Pose {
        let view = &snapshot.view;
        Pose {
            tick: snapshot.report.tick,
            time_s: snapshot.report.tick as f64 / rate_hz,
            eta: snapshot.state.eta.into(),
            pan_rad: view.pan_rad,
            tilt_rad: view.tilt_rad,
            field_of_view_rad: view.field_of_view_rad,
            visibility_m: view.visibility_m,
            simulating: snapshot.report.lifecycle.simulates(),
            sent_unix_ms: 0.0,
        }
    }
}

/// `GET /api/scene`.
pub async fn scene(Shared(state): Shared<State>) -> Json<Scene> {
    Json(Scene::of(state.link.info()))
}

/// `GET /api/pose`: the pose of every cycle, over a WebSocket (one of the live views' seats).
pub async fn pose(Shared(state): Shared<State>, upgrade: WebSocketUpgrade) -> Response {
    let Some(seat) = LiveSeat::take(state.sockets()) else {
        let why = format!(
            "{} live views are open already (hint: close a station tab)",
            super::api::MAX_LIVE_SOCKETS
        );
        return refuse(StatusCode::SERVICE_UNAVAILABLE, why);
    };
    upgrade
        .max_message_size(super::api::MAX_SOCKET_INPUT)
        .max_frame_size(super::api::MAX_SOCKET_INPUT)
        .on_upgrade(move |socket| push_poses(socket, state, seat))
        .into_response()
}

/// Sends each new cycle's pose until the browser goes.
async fn push_poses(socket: WebSocket, state: State, _seat: LiveSeat) {
    let rate_hz = state.link.info().rate_hz;
    let mut last_tick = None;
    let next = move || {
        let pose = state.link.read_snapshot(|snapshot| Pose::of(snapshot, rate_hz));
        if last_tick == Some(pose.tick) {
            return Some(None);
        }
        last_tick = Some(pose.tick);
        serde_json::to_string(&Pose { sent_unix_ms: unix_ms(), ..pose }).ok().map(Some)
    };
    super::api::push_until_gone(socket, POSE_LOOK_EVERY, next).await;
}

fn unix_ms() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64() * 1e3)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sub300_console() -> RigInfo {
        let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let map = crate::profile::ChannelMap::load(&repo.join("hw-profiles/sub300-console.toml")).unwrap();
        let vehicle = crate::vehicle::registry::load(
            &repo.join("hw-profiles/vehicles/sub300.toml"),
            Default::default(),
        )
        .unwrap();
        RigInfo::of_session(&map, vehicle.as_ref(), 50.0)
    }

    #[test]
    fn an_rov_without_a_floor_takes_the_bottom_and_the_wall_from_the_consoles_view() {
        let scene = Scene::of(&sub300_console());
        assert_eq!(scene.floor_depth_m, 60.0);
        assert_eq!(scene.wall_north_m, Some(25.0));
        assert_eq!(scene.camera_mount_m, [0.9, 0.0, 0.2]);
        assert_eq!(scene.rate_hz, 50.0);
        let [jacket] = scene.models.as_slice() else { panic!("the console's jacket") };
        assert_eq!((jacket.name.as_str(), jacket.position_ned_m), ("jacket", [10.0, 20.0, 60.0]));
        let json = serde_json::to_value(&scene).unwrap();
        let legs = &json["models"][0]["parts"][0];
        assert_eq!(legs["indices"].as_array().unwrap().len(), 64 * 3, "the page gets plain index lists");
        assert_eq!(legs["positions_m"].as_array().unwrap().len(), 4 * 16 * 3, "and vertex lists");
    }

    #[test]
    fn the_utnrs_draws_its_bottom_at_its_own_floor_and_the_views_defaults() {
        let (_, info) = crate::station::utnrs_cab();
        let scene = Scene::of(&info);
        assert!((scene.floor_depth_m - 3000.0 * 0.3048).abs() < 1e-9, "{}", scene.floor_depth_m);
        assert_eq!(scene.wall_north_m, None);
        assert_eq!(scene.camera_mount_m, [0.0; 3]);
    }

    #[test]
    fn a_pose_is_the_snapshots_state_and_view_at_its_time() {
        let (map, info) = crate::station::utnrs_cab();
        let bridge = crate::cycle::Bridge::new(
            map,
            crate::vehicle::registry::load(
                &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("hw-profiles/vehicles/utnrs.toml"),
                Default::default(),
            )
            .unwrap(),
            info.buses.iter().map(|_| crate::transport::virtual_bus::VirtualBus::new(16).attach()).collect(),
            crate::cycle::BridgeConfig::default(),
        );
        let mut snapshot = Snapshot::of(&bridge);
        snapshot.report.tick = 250;
        let pose = Pose::of(&snapshot, 100.0);
        assert_eq!(pose.time_s, 2.5);
        assert_eq!(pose.eta, <[f64; 6]>::from(snapshot.state.eta));
        assert_eq!(pose.visibility_m, Some(4.0));
        assert!(!pose.simulating, "a rig that has not started does not simulate");
    }
}
