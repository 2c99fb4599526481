//! One CIGI frame from the host: IG Control, then the vehicle's Entity Control, the camera's
//! View Control on it, its View Definition (the zoom) and a Weather Control for the water's
//! visibility, appended to one buffer that is reused frame after frame.

use nalgebra::Vector3;

use super::packets::{EntityControl, IgControl, IgMode, ViewControl, ViewDefinition, WeatherControl};
use crate::dis::geodesy::{TangentPlane, ecef_to_geodetic};
use crate::view::settings::{Coordinates, MAX_VISIBILITY_M};
use crate::view::{ViewSettings, ViewState};

/// The view's id and group on the IG.
pub const PILOT_VIEW: (u16, u8) = (0, 0);
/// The near clipping plane, m.
pub const NEAR_M: f32 = 0.1;

/// What one frame tells the IG.
#[derive(Clone, Copy, Debug)]
pub struct FrameInput<'a> {
    /// The host's frame number (the rig's cycle).
    pub host_frame: u32,
    /// The host's time, 10 µs ticks.
    pub timestamp_10us: u32,
    /// The last IG frame heard.
    pub last_ig_frame: u32,
    /// The simulation runs (operate), or not (standby: the IG holds its scene).
    pub operate: bool,
    /// The vehicle's pose: north, east, down m; roll, pitch, yaw rad.
    pub eta: &'a [f64; 6],
    /// The camera's view.
    pub view: &'a ViewState,
    /// The profile's `[view]` section.
    pub settings: &'a ViewSettings,
    /// The tangent plane about the origin, for geodetic coordinates.
    pub plane: &'a TangentPlane,
    /// The bottom's depth, m.
    pub floor_depth_m: f64,
}

/// Replaces `out` with the frame's message.
pub fn write_frame(input: &FrameInput<'_>, out: &mut Vec<u8>) {
    out.clear();
    let mode = if input.operate { IgMode::Operate } else { IgMode::Reset };
    IgControl {
        database: input.settings.cigi_database,
        mode,
        host_frame: input.host_frame,
        timestamp_10us: input.timestamp_10us,
        last_ig_frame: input.last_ig_frame,
    }
    .write(out);
    entity(input).write(out);
    view_control(input).write(out);
    view_definition(input).write(out);
    weather(input).write(out);
}

/// The vehicle's Entity Control: where the database puts it.
pub fn entity(input: &FrameInput<'_>) -> EntityControl {
    let eta = input.eta;
    let (latitude_or_x, longitude_or_y, altitude_m) = match input.settings.cigi_coordinates {
        Coordinates::Ned => (eta[0], eta[1], -eta[2]),
        Coordinates::Geodetic => {
            let geodetic =
                ecef_to_geodetic(&input.plane.position_to_ecef(&Vector3::new(eta[0], eta[1], eta[2])));
            (geodetic.latitude_deg, geodetic.longitude_deg, geodetic.height_m)
        }
    };
    EntityControl {
        entity_id: input.settings.cigi_entity_id,
        entity_type: input.settings.cigi_entity_type,
        active: true,
        roll_deg: eta[3].to_degrees() as f32,
        pitch_deg: eta[4].to_degrees() as f32,
        yaw_deg: eta[5].to_degrees().rem_euclid(360.0) as f32,
        latitude_or_x,
        longitude_or_y,
        altitude_m,
    }
}

/// The camera's View Control: at its mount, panned and tilted.
pub fn view_control(input: &FrameInput<'_>) -> ViewControl {
    let [x, y, z] = input.settings.camera_mount_m;
    ViewControl {
        view_id: PILOT_VIEW.0,
        group: PILOT_VIEW.1,
        entity_id: input.settings.cigi_entity_id,
        offset_m: [x as f32, y as f32, z as f32],
        roll_deg: 0.0,
        pitch_deg: input.view.tilt_rad.to_degrees() as f32,
        yaw_deg: input.view.pan_rad.to_degrees() as f32,
    }
}

/// The View Definition: the field of view on the monitor's aspect, out to the visibility.
pub fn view_definition(input: &FrameInput<'_>) -> ViewDefinition {
    let half_vertical = input.view.field_of_view_rad / 2.0;
    let half_horizontal = (half_vertical.tan() * input.settings.aspect_ratio).atan();
    let (v, h) = (half_vertical.to_degrees() as f32, half_horizontal.to_degrees() as f32);
    ViewDefinition {
        view_id: PILOT_VIEW.0,
        group: PILOT_VIEW.1,
        near_m: NEAR_M,
        far_m: input.view.visibility_m.unwrap_or(MAX_VISIBILITY_M) as f32,
        half_angles_deg: [-h, h, v, -v],
    }
}

/// The Weather Control: the water's visibility as a fog layer from the bottom to the surface.
pub fn weather(input: &FrameInput<'_>) -> WeatherControl {
    WeatherControl {
        enabled: input.view.visibility_m.is_some(),
        visibility_m: input.view.visibility_m.unwrap_or(MAX_VISIBILITY_M) as f32,
        base_elevation_m: -input.floor_depth_m as f32,
        thickness_m: input.floor_depth_m as f32,
    }
}
