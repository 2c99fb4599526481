//! The pilot's view: what the image generator draws and from where. A pure room (no clock,
//! file, socket or runtime), stepped by the cycle like the vehicle:
//!
//! - [`settings`]: a channel map's `[view]` section (the camera's mount, its pan, tilt and zoom
//!   limits, the visibility, the water's colour, the bottom and the wall) and its defaults;
//! - [`camera`]: the pan-and-tilt head and its zoom, driven by the console's camera joystick
//!   at the profile's rates and inside its limits, and the instructor's visibility.
//!
//! The CIGI host that tells a real image generator all this is [`crate::cigi`] with its thread
//! in [`crate::attach::cigi_host`]; the browser's own image generator is the station's pilot
//! page.

pub mod camera;
pub mod model;
pub mod settings;

pub use camera::{Camera, ViewState};
pub use settings::ViewSettings;
