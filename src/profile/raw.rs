//! Stage one of profile loading: a serde mirror of the TOML, nothing more.
//!
//! Every table denies unknown keys. Values that stage two checks are wrapped in [`Spanned`] so
//! an error can name the line and column of the bad value. No defaults are decided and nothing is
//! checked here beyond what the types say; [`super::compile`] does the rest.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

/// A whole channel-map file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawProfile {
    /// `[profile]`: name and description.
    pub profile: Spanned<RawHeader>,
    /// `[[bus]]`: the logical buses.
    #[serde(default)]
    pub bus: Vec<Spanned<RawBus>>,
    /// `[[message]]`: frames and their signals.
    #[serde(default)]
    pub message: Vec<Spanned<RawMessage>>,
    /// `[[analog]]`: analog inputs.
    #[serde(default)]
    pub analog: Vec<Spanned<RawAnalog>>,
    /// `[[discrete]]`: buttons and switches.
    #[serde(default)]
    pub discrete: Vec<Spanned<RawDiscrete>>,
    /// `[[output]]`: numeric outputs (dials, status fields).
    #[serde(default)]
    pub output: Vec<Spanned<RawOutput>>,
    /// `[[lamp]]`: boolean outputs.
    #[serde(default)]
    pub lamp: Vec<Spanned<RawLamp>>,
    /// `[[motion_axis]]`: motion-base axis outputs.
    #[serde(default)]
    pub motion_axis: Vec<Spanned<RawOutput>>,
    /// `[motion]`: motion cueing and the platform.
    pub motion: Option<RawMotion>,
    /// `[dis]`: the vehicle on a DIS exercise.
    pub dis: Option<RawDis>,
    /// `[view]`: the pilot's view and the image generator.
    pub view: Option<RawView>,
    /// `[canopen]`: how the CANopen nodes are run.
    pub canopen: Option<Spanned<RawCanopen>>,
    /// `[[canopen_node]]`: the CANopen devices on the buses.
    #[serde(default)]
    pub canopen_node: Vec<Spanned<RawCanopenNode>>,
}

/// `[dis]`: who the vehicle is on a DIS exercise and how it is published (every key optional).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDis {
    /// The exercise id, 1..255.
    pub exercise_id: Option<Spanned<i64>>,
    /// The site id, 1..65534.
    pub site_id: Option<Spanned<i64>>,
    /// The application id, 1..65534.
    pub application_id: Option<Spanned<i64>>,
    /// The entity id, 1..65534.
    pub entity_id: Option<Spanned<i64>>,
    /// `kind.domain.country.category.subcategory.specific.extra`.
    pub entity_type: Option<Spanned<String>>,
    /// `other`, `friendly`, `opposing` or `neutral`.
    pub force: Option<Spanned<String>>,
    /// At most 11 ASCII characters.
    pub marking: Option<Spanned<String>>,
    /// Latitude of the simulation's origin.
    pub origin_latitude_deg: Option<Spanned<f64>>,
    /// Longitude of the simulation's origin.
    pub origin_longitude_deg: Option<Spanned<f64>>,
    /// Height of the origin (the sea surface) above the WGS-84 ellipsoid.
    pub origin_height_m: Option<Spanned<f64>>,
    /// Position threshold of the issuance rule.
    pub position_threshold_m: Option<Spanned<f64>>,
    /// Orientation threshold of the issuance rule.
    pub orientation_threshold_deg: Option<Spanned<f64>>,
    /// Longest time between two PDUs.
    pub heartbeat_s: Option<Spanned<f64>>,
    /// Silence after which another entity is dropped.
    pub contact_timeout_s: Option<Spanned<f64>>,
    /// The dead-reckoning algorithm the vehicle is published with.
    pub dead_reckoning: Option<Spanned<String>>,
}

/// `[view]`: the camera on the vehicle, the water the pilot sees through and the image
/// generator's ids (every key optional).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawView {
    /// The camera's place on the vehicle, forward, starboard, down from its reference point.
    pub camera_mount_m: Option<Spanned<[f64; 3]>>,
    /// How far the head pans, left (negative) and right.
    pub pan_limits_deg: Option<Spanned<[f64; 2]>>,
    /// How far it tilts, down (negative) and up.
    pub tilt_limits_deg: Option<Spanned<[f64; 2]>>,
    /// Pan rate at full joystick.
    pub pan_rate_deg_s: Option<Spanned<f64>>,
    /// Tilt rate at full joystick.
    pub tilt_rate_deg_s: Option<Spanned<f64>>,
    /// The vertical field of view at start.
    pub field_of_view_deg: Option<Spanned<f64>>,
    /// The narrowest and widest field of view.
    pub zoom_limits_deg: Option<Spanned<[f64; 2]>>,
    /// Zoom rate at full `camera.zoom`.
    pub zoom_rate_deg_s: Option<Spanned<f64>>,
    /// The monitor's width over its height.
    pub aspect_ratio: Option<Spanned<f64>>,
    /// How far the pilot sees at start (`"infinite"` or metres).
    pub visibility_m: Option<Spanned<RawVisibility>>,
    /// The water's colour, linear RGB 0..1.
    pub water_colour_rgb: Option<Spanned<[f64; 3]>>,
    /// The bottom's depth where the vehicle's profile has no floor.
    pub floor_depth_m: Option<Spanned<f64>>,
    /// The wall's north coordinate.
    pub wall_north_m: Option<Spanned<f64>>,
    /// The vehicle's CIGI entity id.
    pub cigi_entity_id: Option<Spanned<i64>>,
    /// Its CIGI entity type.
    pub cigi_entity_type: Option<Spanned<i64>>,
    /// The IG's database number.
    pub cigi_database: Option<Spanned<i64>>,
    /// `ned` or `geodetic`.
    pub cigi_coordinates: Option<Spanned<String>>,
    /// `[[view.model]]`: glTF models standing in the scene.
    #[serde(default)]
    pub model: Vec<Spanned<RawModel>>,
}

/// `[[view.model]]`: a glTF 2.0 model placed in the scene.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawModel {
    /// Its name (default: the file's stem).
    pub name: Option<Spanned<String>>,
    /// The `.gltf` or `.glb` file, relative to the profile's folder.
    pub file: Spanned<String>,
    /// Where its origin stands, north, east, down.
    pub position_ned_m: Option<Spanned<[f64; 3]>>,
    /// The heading its front (glTF's +Z) faces.
    pub heading_deg: Option<Spanned<f64>>,
    /// Metres of the scene for one unit of the model.
    pub scale: Option<Spanned<f64>>,
}

/// A visibility: metres, or the word `infinite`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum RawVisibility {
    /// Metres.
    Metres(f64),
    /// `"infinite"` (any other word is an error at stage two).
    Word(String),
}

/// `[motion]`: classical washout parameters (defaults from the motion notes) and, optionally,
/// the hexapod that bounds what the axes may ask for.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMotion {
    /// The axes follow the washout of the simulation's cues (default false: they hold neutral).
    #[serde(default)]
    pub washout: bool,
    /// Per-axis gains, surge sway heave roll pitch yaw.
    pub gains: Option<Spanned<[f64; 6]>>,
    /// Time of the arm and disarm ramp (default 5 s).
    pub arm_time_s: Option<Spanned<f64>>,
    /// Translational high-pass natural frequency.
    pub translational_omega_rad_s: Option<Spanned<f64>>,
    /// Translational high-pass damping ratio.
    pub translational_zeta: Option<Spanned<f64>>,
    /// Translational return-to-zero break frequency.
    pub return_rad_s: Option<Spanned<f64>>,
    /// Smooth limit of the scaled specific force.
    pub translational_limit_m_s2: Option<Spanned<f64>>,
    /// Rotational high-pass natural frequency.
    pub rotational_omega_rad_s: Option<Spanned<f64>>,
    /// Rotational high-pass damping ratio.
    pub rotational_zeta: Option<Spanned<f64>>,
    /// Smooth limit of the scaled angular rate.
    pub rotational_limit_deg_s: Option<Spanned<f64>>,
    /// Tilt-coordination low-pass natural frequency.
    pub tilt_omega_rad_s: Option<Spanned<f64>>,
    /// Largest tilt.
    pub tilt_max_deg: Option<Spanned<f64>>,
    /// Largest tilt rate.
    pub tilt_rate_limit_deg_s: Option<Spanned<f64>>,
    /// Largest tilt acceleration.
    pub tilt_acceleration_limit_deg_s2: Option<Spanned<f64>>,
    /// `[motion.platform]`: a symmetric hexapod.
    pub platform: Option<Spanned<RawPlatform>>,
}

/// `[motion.platform]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlatform {
    /// Radius of the base joint circle.
    pub base_radius_m: Spanned<f64>,
    /// Radius of the platform joint circle.
    pub platform_radius_m: Spanned<f64>,
    /// Angle between the two joints of a pair.
    pub separation_deg: Spanned<f64>,
    /// Height of the platform above the base at neutral.
    pub home_height_m: Spanned<f64>,
    /// What drives the legs (default linear).
    #[serde(default)]
    pub actuator: RawActuator,
    /// Shortest leg (required for linear legs).
    pub leg_min_m: Option<Spanned<f64>>,
    /// Longest leg (required for linear legs).
    pub leg_max_m: Option<Spanned<f64>>,
    /// Largest angle of a leg (or rod) from the base normal.
    pub joint_angle_max_deg: Spanned<f64>,
    /// Linear legs: largest leg speed; the axes' velocity limits must keep every leg below it.
    pub leg_velocity_max_m_s: Option<Spanned<f64>>,
    /// Rotary: crank (horn) length.
    pub crank_length_m: Option<Spanned<f64>>,
    /// Rotary: rod length.
    pub rod_length_m: Option<Spanned<f64>>,
    /// Rotary: largest crank angle either way from horizontal (default 80).
    pub crank_angle_max_deg: Option<Spanned<f64>>,
    /// Rotary: each crank's plane, degrees from x towards y (default tangent to the base circle).
    pub crank_planes_deg: Option<Spanned<[f64; 6]>>,
    /// Rotary: largest crank rate; the axes' velocity limits must keep every crank below it.
    pub crank_rate_max_deg_s: Option<Spanned<f64>>,
    /// Linear legs: largest leg acceleration; the axes' limits must keep every leg below it.
    pub leg_acceleration_max_m_s2: Option<Spanned<f64>>,
    /// Rotary: largest crank acceleration; the axes' limits must keep every crank below it.
    pub crank_acceleration_max_deg_s2: Option<Spanned<f64>>,
}

/// `actuator` of `[motion.platform]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RawActuator {
    /// Linear legs.
    #[default]
    Linear,
    /// Rotary cranks with rods.
    Rotary,
}

/// `[profile]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHeader {
    /// The profile's name.
    pub name: String,
    /// What rig it describes.
    #[serde(default)]
    pub description: String,
    /// The cycle rate the rig is meant to run at.
    pub rate_hz: Option<Spanned<f64>>,
    /// The instructor's station may arm and disarm the outputs.
    #[serde(default)]
    pub station_may_arm: bool,
}

/// `[[bus]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBus {
    /// The logical name (`cab`, `panel`, `motion`); the interface is chosen at run time.
    pub name: Spanned<String>,
    /// What is on it.
    #[serde(default)]
    pub description: String,
    /// CAN FD frames (payloads up to 64 bytes) are allowed on it.
    #[serde(default)]
    pub fd: bool,
    /// A DBC file (relative to the profile) whose messages travel on this bus.
    pub dbc: Option<Spanned<String>>,
    /// The DBC node that is the bridge: the messages it transmits are `to_rig`.
    pub bridge_node: Option<String>,
}

/// Which way a message travels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Sent by the rig, read by the bridge.
    FromRig,
    /// Sent by the bridge to the rig.
    ToRig,
}

/// `[[message]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMessage {
    /// Unique name in the profile.
    pub name: Spanned<String>,
    /// The `[[bus]]` it travels on.
    pub bus: Spanned<String>,
    /// The CAN identifier.
    pub id: Spanned<u32>,
    /// A 29-bit identifier.
    #[serde(default)]
    pub extended: bool,
    /// The payload length in bytes.
    pub dlc: Spanned<u8>,
    /// From the rig or to the rig.
    pub direction: Spanned<Direction>,
    /// How often the bridge sends it (to_rig).
    pub period_ms: Option<Spanned<u32>>,
    /// How long without it before its inputs go stale (from_rig).
    pub timeout_ms: Option<Spanned<u32>>,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// `"decode_only"`: its signals may share bits; it is decoded, never encoded or sent.
    pub overlapping_signals: Option<Spanned<String>>,
    /// Its signals.
    #[serde(default)]
    pub signal: Vec<Spanned<RawSignal>>,
}

/// Byte order spelling in a profile.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RawByteOrder {
    /// Little endian, DBC `@1`.
    Intel,
    /// Big endian, DBC `@0`.
    Motorola,
}

/// Value type spelling in a profile.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RawValueType {
    /// Unsigned integer.
    Unsigned,
    /// Two's complement.
    Signed,
    /// IEEE float (32 or 64 bits).
    Float,
}

/// `[[message.signal]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSignal {
    /// Unique name in the message.
    pub name: Spanned<String>,
    /// DBC start bit (Intel: LSB; Motorola: MSB, sawtooth numbering).
    pub start_bit: Spanned<u16>,
    /// Length in bits, 1..=64.
    pub length: Spanned<u16>,
    /// `intel` (default) or `motorola`.
    pub byte_order: Option<RawByteOrder>,
    /// `unsigned` (default), `signed` or `float`.
    pub value_type: Option<RawValueType>,
    /// physical = raw × factor + offset; default 1.
    pub factor: Option<Spanned<f64>>,
    /// Default 0.
    pub offset: Option<Spanned<f64>>,
    /// Physical minimum, informational as in DBC.
    pub minimum: Option<Spanned<f64>>,
    /// Physical maximum, informational as in DBC.
    pub maximum: Option<Spanned<f64>>,
    /// Unit of the physical value.
    #[serde(default)]
    pub unit: String,
    /// Value table: raw integer (as a string key) → label.
    pub values: Option<Spanned<BTreeMap<String, String>>>,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// Its raw value selects which multiplexed signals of the message are present.
    #[serde(default)]
    pub multiplexer: bool,
    /// The multiplexer signal (same message) this one depends on.
    pub multiplexed_by: Option<Spanned<String>>,
    /// The multiplexer's raw values that carry this signal: `[[low, high], ...]`, inclusive.
    pub multiplexer_values: Option<Spanned<Vec<[u64; 2]>>>,
}

/// `[[analog]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAnalog {
    /// The role it feeds.
    pub role: Spanned<String>,
    /// `message.signal`.
    pub signal: Spanned<String>,
    /// Two-point calibration: signal values...
    pub raw: Option<Spanned<[f64; 2]>>,
    /// ...and the engineering values they mean.
    pub eng: Option<Spanned<[f64; 2]>>,
    /// Piecewise calibration: `[[signal value, engineering value], ...]`.
    pub table: Option<Spanned<Vec<[f64; 2]>>>,
    /// Engineering values closer to zero than this read as zero.
    pub deadband: Option<Spanned<f64>>,
    /// Mirror within the engineering range.
    #[serde(default)]
    pub invert: bool,
    /// Clamp to the engineering range (default true).
    pub clamp: Option<bool>,
    /// First-order filter time constant.
    pub filter_tau_ms: Option<Spanned<f64>>,
    /// A stale frame faults the bridge.
    pub critical: Option<Spanned<bool>>,
    /// The value used while the frame is stale.
    pub safe_value: Option<Spanned<f64>>,
}

/// How a discrete input turns into a state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DiscreteKind {
    /// A pushbutton: each press is one event.
    Momentary,
    /// A pushbutton that flips a latched state on each press.
    Toggle,
    /// A switch: its position is the state.
    Level,
}

/// `[[discrete]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDiscrete {
    /// The role it feeds.
    pub role: Spanned<String>,
    /// `message.signal`, a 1-bit signal.
    pub signal: Spanned<String>,
    /// Pressed reads as 0.
    #[serde(default)]
    pub active_low: bool,
    /// A change must hold this long to count.
    pub debounce_ms: Option<Spanned<u32>>,
    /// momentary, toggle or level.
    pub kind: Spanned<DiscreteKind>,
}

/// `[[output]]` and `[[motion_axis]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    /// The quantity it carries.
    pub quantity: Spanned<String>,
    /// `message.signal`.
    pub signal: Spanned<String>,
    /// Two-point scaling: engineering values...
    pub eng: Option<Spanned<[f64; 2]>>,
    /// ...and the signal values they are sent as.
    pub raw: Option<Spanned<[f64; 2]>>,
    /// Piecewise scaling: `[[engineering value, signal value], ...]`.
    pub table: Option<Spanned<Vec<[f64; 2]>>>,
    /// Clamp to the engineering range (default true).
    pub clamp: Option<bool>,
    /// Mirror within the engineering range.
    #[serde(default)]
    pub invert: bool,
    /// Largest change per second, engineering units.
    pub slew_per_s: Option<Spanned<f64>>,
    /// The value sent while inactive, and ramped to on a fault. Required.
    pub neutral: Option<Spanned<f64>>,
    /// Motion axes: velocity limit, engineering units per second.
    pub velocity_limit_per_s: Option<Spanned<f64>>,
    /// Motion axes: acceleration limit, engineering units per second squared.
    pub acceleration_limit_per_s2: Option<Spanned<f64>>,
    /// Motion axes: jerk limit, engineering units per second cubed.
    pub jerk_limit_per_s3: Option<Spanned<f64>>,
    /// Motion axes: how far the controller's actual position (`motion.actual_*`) may stray
    /// from the commanded one, engineering units.
    pub following_error_limit: Option<Spanned<f64>>,
    /// Motion axes: how long it may stray beyond that before the bridge faults, ms.
    pub following_error_ms: Option<Spanned<u32>>,
    /// What the instructor's station calls it (default: a readable form of the quantity).
    pub label: Option<Spanned<String>>,
}

/// `[[lamp]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLamp {
    /// The indicator it shows.
    pub quantity: Spanned<String>,
    /// `message.signal`, a 1-bit signal.
    pub signal: Spanned<String>,
    /// Lit is sent as 0.
    #[serde(default)]
    pub active_low: bool,
    /// The state sent while inactive (default off).
    #[serde(default)]
    pub neutral: bool,
    /// What the instructor's station calls it (default: a readable form of the quantity).
    pub label: Option<Spanned<String>>,
}

/// `[canopen]`: how the bridge runs the CANopen nodes of the map (every key optional).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCanopen {
    /// A SYNC every this many cycles; 0: none.
    pub sync_every_cycles: Option<Spanned<i64>>,
    /// START's wait for a boot-up before it resets the node again.
    pub boot_timeout_ms: Option<Spanned<i64>>,
    /// An SDO request's wait for its answer.
    pub sdo_timeout_ms: Option<Spanned<i64>>,
    /// A drive's time to reach a commanded state.
    pub state_timeout_ms: Option<Spanned<i64>>,
    /// The emergency error classes that fault the bridge.
    pub critical_emcy: Option<Vec<Spanned<String>>>,
}

/// `[[canopen_node]]`: one CANopen device on a bus.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCanopenNode {
    /// Unique name in the profile.
    pub name: Spanned<String>,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// The `[[bus]]` it is on.
    pub bus: Spanned<String>,
    /// Its node id, 1..=127.
    pub node_id: Spanned<i64>,
    /// `io` (CiA 401) or `drive` (CiA 402).
    pub kind: Spanned<String>,
    /// The heartbeat producer time START gives it.
    pub heartbeat_ms: Spanned<i64>,
    /// Silence after which the bridge faults (default 3 × `heartbeat_ms`).
    pub heartbeat_timeout_ms: Option<Spanned<i64>>,
    /// A drive's rejoin speed after it is enabled.
    pub rejoin_velocity_counts_per_s: Option<Spanned<f64>>,
    /// A drive's rejoin acceleration.
    pub rejoin_acceleration_counts_per_s2: Option<Spanned<f64>>,
    /// Writes START makes (before the PDO parameters).
    #[serde(default)]
    pub sdo: Vec<Spanned<RawSdoWrite>>,
    /// Transmit PDOs: the node's inputs.
    #[serde(default)]
    pub tpdo: Vec<Spanned<RawPdo>>,
    /// Receive PDOs: the bridge's outputs to the node.
    #[serde(default)]
    pub rpdo: Vec<Spanned<RawPdo>>,
}

/// `[[canopen_node.sdo]]`: one object START writes and reads back.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSdoWrite {
    /// `0xINDEX:SUB`.
    pub object: Spanned<String>,
    /// Its data type (`u8`, `i16`, `u32`, ...), at most 4 bytes.
    pub data_type: Spanned<String>,
    /// The value.
    pub value: Spanned<toml::Value>,
}

/// `[[canopen_node.tpdo]]` and `[[canopen_node.rpdo]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPdo {
    /// The PDO's number, 1..=512.
    pub number: Spanned<i64>,
    /// The channel-map message it is (its id the PDO's COB-ID).
    pub message: Spanned<String>,
    /// The transmission type, 0..=255 (default 1: every SYNC).
    pub transmission_type: Option<Spanned<i64>>,
    /// The mapped objects in frame order, `0xINDEX:SUB/BITS`.
    pub objects: Spanned<Vec<String>>,
}
