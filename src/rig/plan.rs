//! A session's plan, resolved once for `run`, `demo` and `replay` alike: the channel map, the
//! vehicle (by its profile's kind, refused if it does not give a quantity the map sends), the
//! cycle rate (the profile's, else 100 Hz; always within 1..=10000 Hz), the integrator, the
//! arming policy; and the header a recording of it carries, from which a replay resolves the
//! same plan again.

use std::path::{Path, PathBuf};

use crate::attach::canopen_master::Master;
use crate::cycle::realtime::RealtimeRequest;
use crate::cycle::{Bridge, BridgeConfig, missing_quantities};
use crate::dynamics::{Integrator, VehicleModel};
use crate::profile::error::LoadError;
use crate::profile::{ChannelMap, Checks, read_config};
use crate::record::{CycleLayout, SessionHeader};
use crate::transport::CanTransport;
use crate::vehicle::VehicleError;
use crate::vehicle::registry;

/// The cycle rate when neither the command line nor the profile gives one, Hz.
pub const DEFAULT_RATE_HZ: f64 = 100.0;

pub use crate::profile::RATE_RANGE_HZ;

/// What a session is asked to run.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRequest {
    /// The channel map's file.
    pub profile: PathBuf,
    /// The vehicle profile's file.
    pub vehicle: PathBuf,
    /// The cycle rate, Hz (`None`: the profile's `rate_hz`, else [`DEFAULT_RATE_HZ`]).
    pub rate_hz: Option<f64>,
    /// The integrator, for the vehicles that offer a choice.
    pub integrator: Integrator,
    /// Arm once the I/O check passes.
    pub arm_on_start: bool,
    /// Overruns in a row that fault the bridge (at least 1).
    pub overrun_fault_streak: u32,
    /// Run the cycle thread real-time (SCHED_FIFO, memory locked), or refuse to start.
    pub realtime: Option<RealtimeRequest>,
}

impl PlanRequest {
    /// A request for `profile` and `vehicle` with every other setting at its default.
    pub fn new(profile: impl Into<PathBuf>, vehicle: impl Into<PathBuf>) -> PlanRequest {
        PlanRequest {
            profile: profile.into(),
            vehicle: vehicle.into(),
            rate_hz: None,
            integrator: Integrator::Rk4,
            arm_on_start: false,
            overrun_fault_streak: BridgeConfig::default().overrun_fault_streak,
            realtime: None,
        }
    }
}

/// A plan that cannot be resolved.
#[derive(Debug)]
pub enum PlanError {
    /// The channel map cannot be read or is invalid.
    Profile(LoadError),
    /// The vehicle profile cannot be read, is invalid, or gives no model.
    Vehicle(VehicleError),
    /// The cycle rate is not finite or outside [`RATE_RANGE_HZ`].
    Rate(f64),
    /// The vehicle does not give quantities the channel map sends.
    MissingQuantities {
        /// The vehicle profile.
        vehicle: PathBuf,
        /// The quantities.
        names: Vec<&'static str>,
    },
    /// A recording's header cannot be replayed with these files.
    Recording(String),
}

impl std::fmt::Display for PlanError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlanError::Profile(LoadError::Invalid(errors)) => write!(
                f,
                "{errors}\n{} error(s) in {} (hint: hilbridge map check lists them all)",
                errors.0.len(),
                errors.0.first().map_or("the profile", |e| e.file.as_str())
            ),
            PlanError::Profile(error) => error.fmt(f),
            PlanError::Vehicle(LoadError::Invalid(errors)) => write!(
                f,
                "{errors}\n{} error(s) in {} (hint: every key is in hw-profiles/README.md)",
                errors.0.len(),
                errors.0.first().map_or("the vehicle profile", |e| e.file.as_str())
            ),
            PlanError::Vehicle(error) => error.fmt(f),
            PlanError::Rate(rate) => write!(f, "--rate-hz {rate} is outside 1..=10000"),
            PlanError::MissingQuantities { vehicle, names } => write!(
                f,
                "{}: the vehicle does not give {} that the channel map sends (hint: a console profile runs with its own vehicle: sub300-console.toml with --vehicle sub300 or bluerov2, utnrs-cab.toml with --vehicle utnrs or npsauv)",
                vehicle.display(),
                names.join(", ")
            ),
            PlanError::Recording(why) => f.write_str(why),
        }
    }
}

impl std::error::Error for PlanError {}

/// A resolved session: everything a bridge is built from.
#[derive(Debug)]
pub struct Plan {
    /// The channel map's file.
    pub profile: PathBuf,
    /// The vehicle profile's file.
    pub vehicle_path: PathBuf,
    /// The channel map.
    pub map: ChannelMap,
    /// The vehicle, at its initial condition.
    pub vehicle: Box<dyn VehicleModel>,
    /// The integrator.
    pub integrator: Integrator,
    /// The runtime's settings.
    pub config: BridgeConfig,
    /// How the cycle thread is scheduled: real-time, or (`None`) under the default scheduler.
    pub realtime: Option<RealtimeRequest>,
    /// The texts it was built from, which a recording of it keeps.
    pub texts: PlanTexts,
}

/// The two texts a plan is built from: as read from their files, or as a recording kept them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanTexts {
    /// The channel map's text.
    pub profile: String,
    /// The vehicle profile's text.
    pub vehicle: String,
}

impl PlanTexts {
    /// Reads both files a request names (a shipped profile's path gives the embedded copy when
    /// the file is not on disk).
    pub fn read(request: &PlanRequest) -> Result<PlanTexts, PlanError> {
        Ok(PlanTexts {
            profile: read_config(&request.profile).map_err(PlanError::Profile)?,
            vehicle: read_config(&request.vehicle).map_err(PlanError::Vehicle)?,
        })
    }
}

impl Plan {
    /// Resolves a request: reads and checks both profiles and the rate.
    pub fn resolve(request: &PlanRequest) -> Result<Plan, PlanError> {
        Plan::from_texts(request, PlanTexts::read(request)?)
    }

    /// Resolves a request from the texts of its files (errors name the request's paths).
    pub fn from_texts(request: &PlanRequest, texts: PlanTexts) -> Result<Plan, PlanError> {
        Plan::from_texts_with(request, texts, Checks::Complete)
    }

    fn from_texts_with(request: &PlanRequest, texts: PlanTexts, checks: Checks) -> Result<Plan, PlanError> {
        let vehicle_file = request.vehicle.display().to_string();
        let vehicle =
            registry::build(&vehicle_file, &texts.vehicle, request.integrator).map_err(PlanError::Vehicle)?;
        let map = crate::profile::parse_with(&request.profile.display().to_string(), &texts.profile, checks)
            .map_err(|errors| PlanError::Profile(LoadError::Invalid(errors)))?;
        let rate_hz = request.rate_hz.or(map.rate_hz).unwrap_or(DEFAULT_RATE_HZ);
        if !(rate_hz.is_finite() && RATE_RANGE_HZ.contains(&rate_hz)) {
            return Err(PlanError::Rate(rate_hz));
        }
        let names = missing_quantities(&map, vehicle.as_ref());
        if !names.is_empty() {
            return Err(PlanError::MissingQuantities { vehicle: request.vehicle.clone(), names });
        }
        let config = BridgeConfig {
            rate_hz,
            arm_on_start: request.arm_on_start,
            overrun_fault_streak: request.overrun_fault_streak.max(1),
            realtime: request.realtime.is_some(),
            ..BridgeConfig::default()
        };
        Ok(Plan {
            profile: request.profile.clone(),
            vehicle_path: request.vehicle.clone(),
            map,
            vehicle,
            integrator: request.integrator,
            config,
            realtime: request.realtime,
            texts,
        })
    }

    /// The plan a recording ran, from its header: with the profile and vehicle texts it kept
    /// (a recording made before they were kept: the files it names), or the files `profile` and
    /// `vehicle` if given; the channel map must give the recorded cycle layout.
    pub fn from_header(
        header: &SessionHeader,
        profile: Option<&Path>,
        vehicle: Option<&Path>,
    ) -> Result<Plan, PlanError> {
        Plan::from_header_with(header, profile, vehicle, Checks::Complete)
    }

    /// [`Plan::from_header`] with the given extent of the profile's validation.
    pub fn from_header_with(
        header: &SessionHeader,
        profile: Option<&Path>,
        vehicle: Option<&Path>,
        checks: Checks,
    ) -> Result<Plan, PlanError> {
        if header.first_tick != 0 {
            return Err(PlanError::Recording(format!(
                "the recording starts after cycle {} of its session, not at its start (hint: a recording started while the rig ran plots and plays onto a bus, but only one made from the start replays)",
                header.first_tick
            )));
        }
        let integrator = header.integrator.parse().map_err(PlanError::Recording)?;
        let request = PlanRequest {
            profile: profile.map_or_else(|| PathBuf::from(&header.profile), Path::to_path_buf),
            vehicle: vehicle.map_or_else(|| PathBuf::from(&header.vehicle), Path::to_path_buf),
            rate_hz: Some(header.rate_hz),
            integrator,
            arm_on_start: header.arm_on_start,
            overrun_fault_streak: header.overrun_fault_streak,
            realtime: None,
        };
        let kept = |given: Option<&Path>, text: &Option<String>, path: &Path| match (given, text) {
            (None, Some(text)) => Ok(text.clone()),
            _ => read_config(path),
        };
        let texts = PlanTexts {
            profile: kept(profile, &header.profile_text, &request.profile).map_err(PlanError::Profile)?,
            vehicle: kept(vehicle, &header.vehicle_text, &request.vehicle).map_err(PlanError::Vehicle)?,
        };
        let mut plan = Plan::from_texts_with(&request, texts, checks)?;
        plan.config.realtime = header.realtime;
        if CycleLayout::new(&plan.map) != header.layout {
            return Err(PlanError::Recording(format!(
                "{} does not give the recorded cycle layout (hint: replay with the profile the session ran with, {})",
                request.profile.display(),
                header.profile
            )));
        }
        Ok(plan)
    }

    /// The header a recording of this plan carries; `interfaces` names each logical bus's
    /// interface, in bus order.
    pub fn header(&self, interfaces: Vec<String>) -> SessionHeader {
        SessionHeader {
            profile: self.profile.display().to_string(),
            vehicle: self.vehicle_path.display().to_string(),
            rate_hz: self.config.rate_hz,
            arm_on_start: self.config.arm_on_start,
            integrator: self.integrator.name().to_owned(),
            overrun_fault_streak: self.config.overrun_fault_streak,
            interfaces,
            layout: CycleLayout::new(&self.map),
            first_tick: 0,
            realtime: self.config.realtime,
            profile_text: Some(self.texts.profile.clone()),
            vehicle_text: Some(self.texts.vehicle.clone()),
        }
    }

    /// The bridge of this plan over `transports` (one per logical bus, in bus order).
    /// A profile's CANopen nodes come with the bridge's CANopen master attached.
    pub fn bridge<T: CanTransport>(self, transports: Vec<T>) -> Bridge<T> {
        let dt_s = 1.0 / self.config.rate_hz;
        let master = self.map.canopen.clone().map(|config| Master::new(config, &self.map, dt_s));
        let mut bridge = Bridge::new(self.map, self.vehicle, transports, self.config);
        if let Some(master) = master {
            bridge.set_devices(Box::new(master));
        }
        bridge
    }
}
