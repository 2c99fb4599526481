//! What a running rig shows the cold side: the [`Snapshot`] the cycle thread publishes (its
//! lifecycle, mode, health, the vehicle's readings and every output it sends) and the
//! [`RigInfo`] that names them. The cycle fills a snapshot in place, under a `try_lock`, so
//! publishing never waits and never allocates; the cold side takes a copy.

use crate::cycle::{Bridge, BridgeCounters, CycleReport};
use crate::dynamics::{Cues, Instructor, RecordedState, VehicleModel};
use crate::profile::ChannelMap;
use crate::roles::RoleId;
use crate::transport::{CanTransport, Health};

/// What names a rig's snapshot: fixed for the whole session.
#[derive(Clone, Debug, PartialEq)]
pub struct RigInfo {
    /// The vehicle's kind.
    pub vehicle_kind: &'static str,
    /// The quantities of [`Snapshot::readings`], in order.
    pub quantities: &'static [RoleId],
    /// The failures an instructor can set, by index.
    pub failures: &'static [&'static str],
    /// The channel map's `[[output]]` quantities, in order.
    pub outputs: Vec<RoleId>,
    /// The `[[motion_axis]]` quantities, in order.
    pub axes: Vec<RoleId>,
    /// The `[[lamp]]` quantities, in order.
    pub lamps: Vec<RoleId>,
    /// The logical buses' names.
    pub buses: Vec<String>,
    /// The messages' names, by index.
    pub messages: Vec<String>,
    /// The devices' names (CANopen nodes), by index.
    pub devices: Vec<String>,
    /// Cycles per second.
    pub rate_hz: f64,
    /// The vehicle's gravity, m/s².
    pub gravity_m_s2: f64,
    /// How the cycle thread is scheduled: real-time, or (`None`) under the default scheduler.
    pub realtime: Option<crate::cycle::realtime::RealtimeRequest>,
    /// Where the vehicle's profile starts it (north, east, down m; roll, pitch, yaw rad), before
    /// any reposition.
    pub start_eta: [f64; 6],
    /// How fast ahead it starts there, m/s.
    pub start_speed_m_s: f64,
    /// The channel map's `[view]` section: the camera, the water, the image generator's ids.
    pub view: crate::view::ViewSettings,
    /// The bottom's depth, m: the vehicle's floor, else the `[view]` section's.
    pub floor_depth_m: f64,
    /// The simulation's origin on the globe (the `[dis]` section's, else its default).
    pub origin: crate::dis::geodesy::Geodetic,
}

impl RigInfo {
    /// The names of a bridge's session.
    pub fn of<T: CanTransport>(bridge: &Bridge<T>) -> RigInfo {
        RigInfo {
            devices: bridge.device_names(),
            ..RigInfo::of_session(bridge.map(), bridge.vehicle(), bridge.rate_hz())
        }
    }

    /// The names of a session over `map` flying `vehicle` at `rate_hz`, without devices, under
    /// the default scheduler (a recorded session's, as the debrief reads it).
    pub fn of_session(map: &ChannelMap, vehicle: &dyn VehicleModel, rate_hz: f64) -> RigInfo {
        RigInfo {
            vehicle_kind: vehicle.kind(),
            quantities: vehicle.quantities(),
            failures: vehicle.failures(),
            outputs: map.outputs.iter().map(|o| o.quantity).collect(),
            axes: map.axes.iter().map(|a| a.quantity).collect(),
            lamps: map.lamps.iter().map(|l| l.quantity).collect(),
            buses: map.buses.iter().map(|b| b.name.clone()).collect(),
            messages: map.messages.iter().map(|m| m.name.clone()).collect(),
            devices: Vec::new(),
            rate_hz,
            gravity_m_s2: vehicle.gravity(),
            realtime: None,
            start_eta: vehicle.recorded_state().eta.into(),
            start_speed_m_s: vehicle.recorded_state().nu[0],
            view: map.view.clone(),
            floor_depth_m: vehicle.floor_depth_m().unwrap_or(map.view.floor_depth_m),
            origin: map
                .dis
                .as_ref()
                .map_or_else(|| crate::dis::DisProfile::default().origin, |dis| dis.origin),
        }
    }
}

/// One moment of a running rig.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// The last cycle's report (tick, lifecycle, mode, level, stale messages).
    pub report: CycleReport,
    /// Counters since start.
    pub counters: BridgeCounters,
    /// The status frame's error code.
    pub error_code: u8,
    /// The messages START still waits for, by index.
    pub missing: Vec<usize>,
    /// The devices START still waits for, by index (a bit each).
    pub missing_devices: u64,
    /// START waits for the motion base to report ready (`motion.ready`).
    pub motion_base_waiting: bool,
    /// The instructor's emergency stop is latched.
    pub emergency_stop: bool,
    /// Where the devices stand.
    pub devices: crate::cycle::devices::DeviceStatus,
    /// The vehicle's readings, in the order of [`RigInfo::quantities`].
    pub readings: Vec<f64>,
    /// What each `[[output]]` sends now, engineering units.
    pub outputs: Vec<f64>,
    /// Where each `[[motion_axis]]` is now.
    pub axes: Vec<f64>,
    /// What each `[[lamp]]` shows now.
    pub lamps: Vec<bool>,
    /// Each bus's health.
    pub buses: Vec<Health>,
    /// What the instructor has set.
    pub instructor: Instructor,
    /// The vehicle's position, attitude and velocities, and the simulated time.
    pub state: RecordedState,
    /// The motion cues at the vehicle's reference point.
    pub cues: Cues,
    /// Where the pilot's camera looks and how far the pilot sees.
    pub view: crate::view::ViewState,
}

impl Snapshot {
    /// The snapshot of `bridge` as it stands, sized for its session.
    pub fn of<T: CanTransport>(bridge: &Bridge<T>) -> Snapshot {
        let map = bridge.map();
        let report = CycleReport {
            tick: bridge.tick(),
            lifecycle: bridge.lifecycle(),
            mode: bridge.vehicle().mode(),
            level: 0.0,
            stale_messages: 0,
        };
        let mut snapshot = Snapshot {
            report,
            counters: BridgeCounters::default(),
            error_code: 0,
            missing: Vec::with_capacity(map.messages.len()),
            missing_devices: 0,
            motion_base_waiting: false,
            emergency_stop: false,
            devices: bridge.device_status(),
            readings: vec![0.0; bridge.vehicle().quantities().len()],
            outputs: vec![0.0; map.outputs.len()],
            axes: vec![0.0; map.axes.len()],
            lamps: vec![false; map.lamps.len()],
            buses: vec![Health::default(); map.buses.len()],
            instructor: Instructor::default(),
            state: bridge.vehicle().recorded_state(),
            cues: Cues::default(),
            view: bridge.view(),
        };
        snapshot.fill(&report, bridge);
        snapshot
    }

    /// Copies the bridge's state after cycle `report` into this snapshot, in place: nothing is
    /// allocated (every vector was sized for the session).
    pub fn fill<T: CanTransport>(&mut self, report: &CycleReport, bridge: &Bridge<T>) {
        self.report = *report;
        self.counters = bridge.counters();
        self.error_code = bridge.error_code();
        self.missing.clear();
        self.missing.extend(bridge.missing_messages().take(self.missing.capacity()));
        self.missing_devices = bridge.missing_devices();
        self.motion_base_waiting = bridge.motion_base_waiting();
        self.emergency_stop = bridge.emergency_stop();
        self.devices = bridge.device_status();
        self.readings.copy_from_slice(bridge.readings());
        let outputs = bridge.outputs();
        for (index, value) in self.outputs.iter_mut().enumerate() {
            *value = outputs.output(index);
        }
        for (index, value) in self.axes.iter_mut().enumerate() {
            *value = outputs.axis(index).position;
        }
        for (index, lit) in self.lamps.iter_mut().enumerate() {
            *lit = outputs.lamp(index);
        }
        for (health, transport) in self.buses.iter_mut().zip(bridge.transports()) {
            *health = transport.health();
        }
        self.instructor = bridge.instructor();
        self.state = bridge.vehicle().recorded_state();
        self.cues = bridge.vehicle().cues();
        self.view = bridge.view();
    }

    /// The vehicle's reading of `quantity`, if it gives one.
    pub fn reading(&self, info: &RigInfo, quantity: RoleId) -> Option<f64> {
        info.quantities.iter().position(|q| *q == quantity).map(|i| self.readings[i])
    }

    /// Every reading with its quantity's name and unit.
    pub fn named_readings<'a>(
        &'a self,
        info: &'a RigInfo,
    ) -> impl Iterator<Item = (&'static str, &'static str, f64)> + 'a {
        info.quantities.iter().zip(&self.readings).map(|(q, v)| (q.spec().name, q.spec().unit, *v))
    }
}
