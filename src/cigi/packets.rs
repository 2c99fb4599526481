//! CIGI 3.3's packets as bytes. Every packet starts with its id and its size (a multiple of 8);
//! a host's message opens with IG Control, an IG's with Start of Frame. The host writes in
//! network (big-endian) order; the byte-swap magic at bytes 6–7 of the first packet tells the
//! reader which order a message is in, so Start of Frame is read in either.

/// The CIGI version spoken: 3.3.
pub const MAJOR_VERSION: u8 = 3;
/// Its minor version.
pub const MINOR_VERSION: u8 = 3;
/// The byte-swap magic number, as its sender writes it.
pub const MAGIC: u16 = 0x8000;

/// Packet ids and sizes (bytes) of CIGI 3.3.
pub mod id {
    /// IG Control.
    pub const IG_CONTROL: (u8, usize) = (1, 24);
    /// Entity Control.
    pub const ENTITY_CONTROL: (u8, usize) = (2, 48);
    /// Weather Control.
    pub const WEATHER_CONTROL: (u8, usize) = (12, 56);
    /// View Control.
    pub const VIEW_CONTROL: (u8, usize) = (16, 32);
    /// View Definition.
    pub const VIEW_DEFINITION: (u8, usize) = (21, 32);
    /// Start of Frame.
    pub const START_OF_FRAME: (u8, usize) = (101, 24);
}

/// What the host asks the IG to be.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IgMode {
    /// Reset or standby: the IG clears its scene.
    Reset = 0,
    /// Operate: draw the frames the host sends.
    Operate = 1,
    /// Debug.
    Debug = 2,
    /// Offline maintenance.
    OfflineMaintenance = 3,
}

impl IgMode {
    fn of(bits: u8) -> IgMode {
        match bits & 0x03 {
            0 => IgMode::Reset,
            1 => IgMode::Operate,
            2 => IgMode::Debug,
            _ => IgMode::OfflineMaintenance,
        }
    }
}

/// IG Control: the frame's header.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IgControl {
    /// The database the IG should load.
    pub database: i8,
    /// The mode asked for.
    pub mode: IgMode,
    /// The host's frame number.
    pub host_frame: u32,
    /// The host's time, 10 µs ticks.
    pub timestamp_10us: u32,
    /// The last IG frame number the host heard in a Start of Frame.
    pub last_ig_frame: u32,
}

/// Entity Control: an entity's pose (a top-level entity's geodetic position or database
/// coordinates; roll, pitch and yaw in degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EntityControl {
    /// The entity's id.
    pub entity_id: u16,
    /// Its type (the IG's model).
    pub entity_type: u16,
    /// Active (drawn) or inactive.
    pub active: bool,
    /// Roll, degrees.
    pub roll_deg: f32,
    /// Pitch, degrees.
    pub pitch_deg: f32,
    /// Yaw (heading from north), degrees.
    pub yaw_deg: f32,
    /// Latitude, degrees, or the database's x, m.
    pub latitude_or_x: f64,
    /// Longitude, degrees, or the database's y, m.
    pub longitude_or_y: f64,
    /// Altitude (up), m.
    pub altitude_m: f64,
}

/// View Control: a view's eye on an entity, offset in its body frame and turned from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewControl {
    /// The view's id.
    pub view_id: u16,
    /// Its group.
    pub group: u8,
    /// The entity it rides on.
    pub entity_id: u16,
    /// The eye's offset forward, starboard and down, m.
    pub offset_m: [f32; 3],
    /// Roll, degrees.
    pub roll_deg: f32,
    /// Pitch (tilt, up positive), degrees.
    pub pitch_deg: f32,
    /// Yaw (pan, starboard positive), degrees.
    pub yaw_deg: f32,
}

/// View Definition: a view's frustum (the zoom).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewDefinition {
    /// The view's id.
    pub view_id: u16,
    /// Its group.
    pub group: u8,
    /// Near clipping plane, m.
    pub near_m: f32,
    /// Far clipping plane, m.
    pub far_m: f32,
    /// Half-angles of the frustum, degrees: left (negative), right, top, bottom (negative).
    pub half_angles_deg: [f32; 4],
}

/// Weather Control: a global ground-fog layer standing for the water's visibility.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeatherControl {
    /// The layer is drawn (false: infinite visibility).
    pub enabled: bool,
    /// Visibility range, m.
    pub visibility_m: f32,
    /// The layer's base, m above the origin (the bottom).
    pub base_elevation_m: f32,
    /// Its thickness, m (the water column).
    pub thickness_m: f32,
}

/// Start of Frame: the IG's answer each frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StartOfFrame {
    /// The database the IG has loaded (negative: loading).
    pub database: i8,
    /// Its status code (0: normal).
    pub status: u8,
    /// Its mode.
    pub mode: IgMode,
    /// The IG's frame number.
    pub ig_frame: u32,
    /// The IG's time, 10 µs ticks.
    pub timestamp_10us: u32,
    /// The last host frame the IG received.
    pub last_host_frame: u32,
    /// The message came little-endian.
    pub little_endian: bool,
}

/// Why a datagram is not an IG's Start of Frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReadError {
    /// Shorter than a Start of Frame.
    Short(usize),
    /// Its first packet is not a CIGI 3 Start of Frame (id, size, major version).
    NotStartOfFrame {
        /// The first packet's id.
        id: u8,
        /// Its size byte.
        size: u8,
        /// The version byte.
        version: u8,
    },
    /// The byte-swap magic is neither order's.
    BadMagic(u16),
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadError::Short(n) => write!(f, "{n} bytes is shorter than a start of frame (24)"),
            ReadError::NotStartOfFrame { id, size, version } => {
                write!(f, "packet {id} of {size} bytes, version {version}, is not a CIGI 3 start of frame")
            }
            ReadError::BadMagic(magic) => {
                write!(f, "byte-swap magic {magic:#06x} is neither 0x8000 nor 0x0080")
            }
        }
    }
}

impl std::error::Error for ReadError {}

/// A packet being written: its bytes, zeroed, with id and size in place.
struct Packet<'a>(&'a mut [u8]);

impl<'a> Packet<'a> {
    fn open(out: &'a mut Vec<u8>, (id, size): (u8, usize)) -> Packet<'a> {
        let start = out.len();
        out.resize(start + size, 0);
        let bytes = &mut out[start..];
        bytes[0] = id;
        bytes[1] = size as u8;
        Packet(bytes)
    }

    fn u8(&mut self, at: usize, value: u8) -> &mut Self {
        self.0[at] = value;
        self
    }

    fn u16(&mut self, at: usize, value: u16) -> &mut Self {
        self.0[at..at + 2].copy_from_slice(&value.to_be_bytes());
        self
    }

    fn u32(&mut self, at: usize, value: u32) -> &mut Self {
        self.0[at..at + 4].copy_from_slice(&value.to_be_bytes());
        self
    }

    fn f32(&mut self, at: usize, value: f32) -> &mut Self {
        self.u32(at, value.to_bits())
    }

    fn f64(&mut self, at: usize, value: f64) -> &mut Self {
        self.0[at..at + 8].copy_from_slice(&value.to_be_bytes());
        self
    }
}

impl IgControl {
    /// Appends the packet to `out`.
    pub fn write(&self, out: &mut Vec<u8>) {
        let flags = (self.mode as u8) | 0x04 | (MINOR_VERSION << 4);
        Packet::open(out, id::IG_CONTROL)
            .u8(2, MAJOR_VERSION)
            .u8(3, self.database as u8)
            .u8(4, flags)
            .u16(6, MAGIC)
            .u32(8, self.host_frame)
            .u32(12, self.timestamp_10us)
            .u32(16, self.last_ig_frame);
    }
}

impl EntityControl {
    /// Appends the packet to `out`: not attached, no clamping, opaque.
    pub fn write(&self, out: &mut Vec<u8>) {
        Packet::open(out, id::ENTITY_CONTROL)
            .u16(2, self.entity_id)
            .u8(4, u8::from(self.active))
            .u8(6, 255)
            .u16(8, self.entity_type)
            .f32(12, self.roll_deg)
            .f32(16, self.pitch_deg)
            .f32(20, self.yaw_deg)
            .f64(24, self.latitude_or_x)
            .f64(32, self.longitude_or_y)
            .f64(40, self.altitude_m);
    }
}

impl ViewControl {
    /// Appends the packet to `out`, every offset and angle enabled.
    pub fn write(&self, out: &mut Vec<u8>) {
        let [x, y, z] = self.offset_m;
        Packet::open(out, id::VIEW_CONTROL)
            .u16(2, self.view_id)
            .u8(4, self.group)
            .u8(5, 0x3f)
            .u16(6, self.entity_id)
            .f32(8, x)
            .f32(12, y)
            .f32(16, z)
            .f32(20, self.roll_deg)
            .f32(24, self.pitch_deg)
            .f32(28, self.yaw_deg);
    }
}

impl ViewDefinition {
    /// Appends the packet to `out`: a perspective view, every plane enabled.
    pub fn write(&self, out: &mut Vec<u8>) {
        let [left, right, top, bottom] = self.half_angles_deg;
        Packet::open(out, id::VIEW_DEFINITION)
            .u16(2, self.view_id)
            .u8(4, self.group)
            .u8(5, 0x3f)
            .f32(8, self.near_m)
            .f32(12, self.far_m)
            .f32(16, left)
            .f32(20, right)
            .f32(24, top)
            .f32(28, bottom);
    }
}

impl WeatherControl {
    /// Appends the packet to `out`: layer 0 (ground fog), global scope.
    pub fn write(&self, out: &mut Vec<u8>) {
        Packet::open(out, id::WEATHER_CONTROL)
            .u8(4, 0)
            .u8(6, u8::from(self.enabled))
            .f32(12, self.visibility_m)
            .f32(24, self.base_elevation_m)
            .f32(28, self.thickness_m);
    }
}

impl StartOfFrame {
    /// Reads the Start of Frame that opens an IG's datagram, in whichever byte order it came.
    pub fn read(datagram: &[u8]) -> Result<StartOfFrame, ReadError> {
        let (want_id, want_size) = id::START_OF_FRAME;
        if datagram.len() < want_size {
            return Err(ReadError::Short(datagram.len()));
        }
        let (id, size, version) = (datagram[0], datagram[1], datagram[2]);
        if id != want_id || usize::from(size) != want_size || version != MAJOR_VERSION {
            return Err(ReadError::NotStartOfFrame { id, size, version });
        }
        let little_endian = match u16::from_be_bytes([datagram[6], datagram[7]]) {
            MAGIC => false,
            0x0080 => true,
            magic => return Err(ReadError::BadMagic(magic)),
        };
        let word = |at: usize| {
            let bytes = [datagram[at], datagram[at + 1], datagram[at + 2], datagram[at + 3]];
            if little_endian { u32::from_le_bytes(bytes) } else { u32::from_be_bytes(bytes) }
        };
        Ok(StartOfFrame {
            database: datagram[3] as i8,
            status: datagram[4],
            mode: IgMode::of(datagram[5]),
            ig_frame: word(8),
            timestamp_10us: word(12),
            last_host_frame: word(16),
            little_endian,
        })
    }
}

#[cfg(test)]
mod tests;
