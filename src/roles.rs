//! The one list of every role an input can feed and every quantity an output can carry.
//!
//! A profile names these strings; the simulation core and the runtime read and write them by
//! the [`RoleId`] index the profile compiles them to. Keeping the list in one table lets a typo
//! in a profile be an error with the closest names as its hint, and lets `hw-profiles/README.md`
//! be checked against the code.

use std::fmt;

/// What a role is for, which fixes which profile table may name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RoleKind {
    /// A continuous control read from the rig (`[[analog]]`).
    AnalogInput,
    /// A button or switch read from the rig (`[[discrete]]`).
    DiscreteInput,
    /// A numeric value sent to the rig: a dial or a status field (`[[output]]`).
    Quantity,
    /// A boolean sent to the rig: a lamp or an indicator (`[[lamp]]`).
    Indicator,
    /// A motion-base axis setpoint (`[[motion_axis]]`).
    MotionAxis,
}

impl RoleKind {
    /// The profile table whose entries name roles of this kind.
    pub fn table(self) -> &'static str {
        match self {
            RoleKind::AnalogInput => "analog",
            RoleKind::DiscreteInput => "discrete",
            RoleKind::Quantity => "output",
            RoleKind::Indicator => "lamp",
            RoleKind::MotionAxis => "motion_axis",
        }
    }
}

/// One role or quantity: its name, kind, engineering unit and meaning.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct RoleSpec {
    /// The name a profile uses, e.g. `helm.rudder`.
    pub name: &'static str,
    /// What it is for.
    pub kind: RoleKind,
    /// The engineering unit of its value (`bool` for buttons and lamps).
    pub unit: &'static str,
    /// What it means on the rig.
    pub description: &'static str,
}

/// The index of a role in [`ROLES`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RoleId(pub u16);

impl serde::Serialize for RoleId {
    /// A role serialises as its name, which is what a script reading `map show --json` wants.
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.spec().name)
    }
}

impl RoleId {
    /// The role's entry in the table.
    pub fn spec(self) -> &'static RoleSpec {
        &ROLES[usize::from(self.0)]
    }
}

impl fmt::Display for RoleId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.spec().name)
    }
}

const fn role(name: &'static str, kind: RoleKind, unit: &'static str, description: &'static str) -> RoleSpec {
    RoleSpec { name, kind, unit, description }
}

use RoleKind::{AnalogInput as A, DiscreteInput as D, Indicator as I, MotionAxis as M, Quantity as Q};

/// Every role and quantity, grouped as the seeds' rigs group them.
pub const ROLES: &[RoleSpec] = &[
    // UTNRS maneuvering controls (seed 000, "maneuvering controls").
    role("throttle.main", A, "fraction", "main throttle: -1 full astern .. +1 full ahead"),
    role("throttle.athwartship", A, "fraction", "athwartship throttle: -1 port .. +1 starboard"),
    role("throttle.aux_left", A, "fraction", "left auxiliary thruster throttle, -1 .. +1"),
    role("throttle.aux_right", A, "fraction", "right auxiliary thruster throttle, -1 .. +1"),
    role("helm.rudder", A, "deg", "rudder angle control: turns the main thruster shroud, ±90°"),
    role("helm.stern_angle", A, "deg", "stern angle control: tilts the main thruster, ±40°"),
    role("helm.bow_angle", A, "deg", "bow angle control: auxiliary thruster direction, ±90°"),
    role(
        "ballast.variable_pump",
        A,
        "fraction",
        "variable ballast pump: -1 pump out (lighter) .. +1 pump in",
    ),
    // UTNRS ballast, trim and console buttons.
    role("ballast.main_flood", D, "bool", "main ballast flood valve: floods the main tanks while on"),
    role("ballast.drop_weight_1", D, "bool", "releases drop weight 1"),
    role("ballast.drop_weight_2", D, "bool", "releases drop weight 2"),
    role("ballast.drop_weight_3", D, "bool", "releases drop weight 3"),
    role("ballast.drop_weight_4", D, "bool", "releases drop weight 4"),
    role("trim.pitch_forward", D, "bool", "mercury trim pitch: pump mercury aft → fore while held"),
    role("trim.pitch_aft", D, "bool", "mercury trim pitch: pump mercury fore → aft while held"),
    role("trim.roll_port", D, "bool", "mercury trim roll: pump mercury starboard → port while held"),
    role("trim.roll_starboard", D, "bool", "mercury trim roll: pump mercury port → starboard while held"),
    role("console.zero_mode", D, "bool", "monitor console ZERO MODE pushbutton"),
    role("console.freeze", D, "bool", "monitor console SINK/FREEZE pushbutton"),
    role("console.start", D, "bool", "monitor console START pushbutton: re-initialise surfaced"),
    role("console.arm", D, "bool", "arm switch: outputs follow the simulation while armed"),
    // UTNRS instructor's station.
    role("instructor.current_speed", A, "kn", "ocean current speed set by the instructor"),
    role("instructor.current_direction", A, "deg", "direction the ocean current sets towards, 0..360° true"),
    role("instructor.altitude", A, "ft", "altitude voltage input; zero starts zero mode (seed 000)"),
    role("instructor.fail_main_thruster", D, "bool", "emergency: main thruster failed"),
    role("instructor.fail_athwartship_thruster", D, "bool", "emergency: athwartship thruster failed"),
    role("instructor.fail_aux_thrusters", D, "bool", "emergency: both auxiliary thrusters failed"),
    role("instructor.fail_trim_pump", D, "bool", "emergency: mercury trim pumps failed"),
    // UTNRS maneuvering instruments (seed 000, all 14, with the seeds' ranges).
    role("instrument.depth", Q, "ft", "depth indicator, 0..9000 ft"),
    role("instrument.depth_rate", Q, "ft/min", "depth rate indicator, 0..150 ft/min (positive descending)"),
    role("instrument.fathometer", Q, "ft", "fathometer: altitude above the bottom, 0..6000 ft"),
    role("instrument.heading", Q, "deg", "gyro compass heading, 0..360°"),
    role("instrument.speed_over_bottom", Q, "kn", "speed over bottom, 0..10 kn"),
    role("instrument.speed_through_water", Q, "kn", "speed through water, 0..6 kn"),
    role("instrument.main_thruster_speed", Q, "kn", "main thruster speed, 0..6 kn"),
    role("instrument.side_thruster_speed", Q, "kn", "side (athwartship) thruster speed, 0..2 kn"),
    role("instrument.aux_thruster_speed", Q, "kn", "auxiliary thruster speed, 0..3 kn"),
    role("instrument.rudder_angle", Q, "deg", "rudder angle, ±90°"),
    role("instrument.stern_angle", Q, "deg", "stern angle, ±40°"),
    role("instrument.bow_angle", Q, "deg", "bow (auxiliary thruster) angle, ±90°"),
    role("instrument.pitch", Q, "deg", "pitch angle, ±30°"),
    role("instrument.roll", Q, "deg", "roll angle, ±30°"),
    // UTNRS ballast/trim indicators (all 5) and the monitor console lamps.
    role("indicator.main_ballast", I, "bool", "main ballast indicator: tanks flooding or flooded"),
    role("indicator.variable_ballast", I, "bool", "variable ballast indicator: pump running"),
    role("indicator.drop_weight", I, "bool", "drop weight ballast indicator: a weight has been dropped"),
    role("indicator.trim_pitch", I, "bool", "mercury trim pitch indicator: pitch pump running"),
    role("indicator.trim_roll", I, "bool", "mercury trim roll indicator: roll pump running"),
    role("lamp.ready_simulate", I, "bool", "READY SIMULATE: on while the loop holds real time"),
    role("lamp.armed", I, "bool", "outputs armed and following the simulation"),
    role("lamp.fault", I, "bool", "the bridge is in its fault state; re-arm to recover"),
    role("lamp.zero_mode", I, "bool", "zero mode active"),
    role("lamp.freeze", I, "bool", "sink/freeze mode active"),
    // Status fields of the bridge (the seeds' MCC clock and error routine).
    role("status.mode", Q, "code", "simulation mode: 0 normal, 1 sink/freeze, 2 zero (seed MCC values)"),
    role("status.cycle_counter", Q, "count", "cycles since start (the seeds' internal clock)"),
    role("status.error_code", Q, "code", "last error code (0 none)"),
    role("status.overrun_count", Q, "count", "cycles that overran their deadline"),
    role("status.fault_count", Q, "count", "faults since start"),
    role(
        "status.realtime",
        Q,
        "flag",
        "1 while the cycle runs real-time (run --realtime: SCHED_FIFO, memory locked)",
    ),
    // Motion base axes (the UTNRS cab's six axes).
    role("motion.surge", M, "m", "motion base surge, positive forward"),
    role("motion.sway", M, "m", "motion base sway, positive starboard"),
    role("motion.heave", M, "m", "motion base heave, positive down"),
    role("motion.roll", M, "deg", "motion base roll, positive starboard down"),
    role("motion.pitch", M, "deg", "motion base pitch, positive nose up"),
    role("motion.yaw", M, "deg", "motion base yaw, positive clockwise from above"),
    role(
        "motion.actuator_1",
        M,
        "m or deg",
        "platform actuator 1: linear leg extension (m) or crank angle (deg), by inverse kinematics",
    ),
    role(
        "motion.actuator_2",
        M,
        "m or deg",
        "platform actuator 2: linear leg extension (m) or crank angle (deg), by inverse kinematics",
    ),
    role(
        "motion.actuator_3",
        M,
        "m or deg",
        "platform actuator 3: linear leg extension (m) or crank angle (deg), by inverse kinematics",
    ),
    role(
        "motion.actuator_4",
        M,
        "m or deg",
        "platform actuator 4: linear leg extension (m) or crank angle (deg), by inverse kinematics",
    ),
    role(
        "motion.actuator_5",
        M,
        "m or deg",
        "platform actuator 5: linear leg extension (m) or crank angle (deg), by inverse kinematics",
    ),
    role(
        "motion.actuator_6",
        M,
        "m or deg",
        "platform actuator 6: linear leg extension (m) or crank angle (deg), by inverse kinematics",
    ),
    // The motion base's own word (a motion controller that is not CANopen): its state and
    // where it actually is, read back as inputs.
    role(
        "motion.ready",
        D,
        "bool",
        "motion controller ready: engaged and following setpoints (START waits for it)",
    ),
    role(
        "motion.fault",
        D,
        "bool",
        "motion controller reports a fault of its own: the bridge faults and parks",
    ),
    role(
        "motion.estop",
        D,
        "bool",
        "motion controller's emergency stop is pressed: the bridge faults and parks",
    ),
    role("motion.actual_surge", A, "m", "motion base surge as the controller measures it"),
    role("motion.actual_sway", A, "m", "motion base sway as the controller measures it"),
    role("motion.actual_heave", A, "m", "motion base heave as the controller measures it"),
    role("motion.actual_roll", A, "deg", "motion base roll as the controller measures it"),
    role("motion.actual_pitch", A, "deg", "motion base pitch as the controller measures it"),
    role("motion.actual_yaw", A, "deg", "motion base yaw as the controller measures it"),
    role("motion.actual_actuator_1", A, "m or deg", "platform actuator 1 as the controller measures it"),
    role("motion.actual_actuator_2", A, "m or deg", "platform actuator 2 as the controller measures it"),
    role("motion.actual_actuator_3", A, "m or deg", "platform actuator 3 as the controller measures it"),
    role("motion.actual_actuator_4", A, "m or deg", "platform actuator 4 as the controller measures it"),
    role("motion.actual_actuator_5", A, "m or deg", "platform actuator 5 as the controller measures it"),
    role("motion.actual_actuator_6", A, "m or deg", "platform actuator 6 as the controller measures it"),
    // SUB 300 ROV console (seed 002).
    role("joystick.x", A, "fraction", "3-axis joystick fore/aft, -1 .. +1 (forward)"),
    role("joystick.y", A, "fraction", "3-axis joystick left/right, -1 .. +1 (starboard)"),
    role("joystick.twist", A, "fraction", "3-axis joystick twist (yaw); trims the heading setpoint ±30°"),
    role("joystick.z", A, "fraction", "Z thumbwheel, -1 up .. +1 down"),
    role("joystick.trim_x", A, "fraction", "trim thumbwheel for surge"),
    role("joystick.trim_y", A, "fraction", "trim thumbwheel for sway"),
    role("joystick.trim_yaw", A, "fraction", "trim thumbwheel for yaw"),
    role("heading.setpoint", A, "deg", "heading setpoint selector of the automatic heading control, 0..360°"),
    role("camera.pan", A, "fraction", "camera joystick pan, -1 .. +1"),
    role("camera.tilt", A, "fraction", "camera joystick tilt, -1 .. +1"),
    role("camera.zoom", A, "fraction", "camera zoom, -1 out (wider) .. +1 in (narrower)"),
    role("heading.auto", D, "bool", "automatic heading control on (the twist then trims the setpoint)"),
    role(
        "depth.auto",
        D,
        "bool",
        "automatic depth control on: holds the depth found (the Z thumbwheel then does nothing)",
    ),
    role("mode.on", D, "bool", "simulator ON/OFF switch; arms the outputs when no console.arm is mapped"),
    role(
        "mode.initial_condition",
        D,
        "bool",
        "simulator mode selector INITIAL CONDITION (runtime zero mode)",
    ),
    role("mode.run", D, "bool", "simulator mode selector RUN (runtime normal mode)"),
    role("mode.hold", D, "bool", "simulator mode selector HOLD (runtime freeze; also between positions)"),
    role(
        "rov.thruster_rpm_1",
        Q,
        "rpm",
        "thruster 1 of the vehicle profile rpm (SUB 300: forward starboard)",
    ),
    role("rov.thruster_rpm_2", Q, "rpm", "thruster 2 of the vehicle profile rpm (SUB 300: forward port)"),
    role("rov.thruster_rpm_3", Q, "rpm", "thruster 3 of the vehicle profile rpm (SUB 300: aft starboard)"),
    role("rov.thruster_rpm_4", Q, "rpm", "thruster 4 of the vehicle profile rpm (SUB 300: aft port)"),
    role("rov.thruster_rpm_5", Q, "rpm", "thruster 5 of the vehicle profile rpm (SUB 300: vertical)"),
    role(
        "rov.thruster_rpm_6",
        Q,
        "rpm",
        "thruster 6 of the vehicle profile rpm (BlueROV2: vertical forward port)",
    ),
    role(
        "rov.thruster_rpm_7",
        Q,
        "rpm",
        "thruster 7 of the vehicle profile rpm (BlueROV2: vertical aft starboard)",
    ),
    role(
        "rov.thruster_rpm_8",
        Q,
        "rpm",
        "thruster 8 of the vehicle profile rpm (BlueROV2: vertical aft port)",
    ),
    role("rov.heading_setpoint", Q, "deg", "heading setpoint display, 0..360°"),
    role("rov.heading", Q, "deg", "actual heading display, 0..360°"),
    role("rov.depth", Q, "m", "depth display"),
    role("rov.depth_rate", Q, "m/min", "depth rate display (positive descending)"),
    // The exercise network (DIS): the other entities the gateway hears, for a sonar or a chart.
    role("exercise.contacts", Q, "count", "other entities of the DIS exercise held now"),
    role("exercise.nearest_range", Q, "m", "horizontal range to the nearest other entity"),
    role("exercise.nearest_bearing", Q, "deg", "true bearing of the nearest other entity, 0..360°"),
    role(
        "exercise.nearest_relative_bearing",
        Q,
        "deg",
        "bearing of the nearest other entity from the own heading, -180..180° (positive starboard)",
    ),
    role("exercise.nearest_depth", Q, "m", "depth of the nearest other entity (negative above the surface)"),
    role("exercise.contact", I, "bool", "an other entity of the DIS exercise is held"),
];

/// How many roles and quantities there are: the size of a per-role table.
pub const COUNT: usize = ROLES.len();

/// The id of the role named `name`, found at compile time: `const RUDDER: RoleId =
/// roles::id("helm.rudder");` fails the build if the name is not in [`ROLES`], so a vehicle binds
/// its controls to indices once and never compares a string while it runs.
pub const fn id(name: &str) -> RoleId {
    let mut index = 0;
    while index < ROLES.len() {
        if const_str_eq(ROLES[index].name, name) {
            return RoleId(index as u16);
        }
        index += 1;
    }
    panic!("no such role")
}

const fn const_str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// True for the quantities the bridge itself gives (`status.*`, `lamp.*`), not the vehicle:
/// they follow at once, armed or not, and take no slew.
pub fn is_bridge_own(role: RoleId) -> bool {
    let name = role.spec().name;
    name.starts_with("status.") || name.starts_with("lamp.")
}

/// The feedback role (`motion.actual_X`) that reads back motion axis `motion.X`, if any.
pub fn actual_of(axis: RoleId) -> Option<RoleId> {
    let name = axis.spec().name.strip_prefix("motion.")?;
    find(&format!("motion.actual_{name}")).filter(|r| r.spec().kind == RoleKind::AnalogInput)
}

/// Looks a role up by name.
pub fn find(name: &str) -> Option<RoleId> {
    ROLES.iter().position(|r| r.name == name).map(|i| RoleId(i as u16))
}

/// Up to three names of the given kind closest to `name`, nearest first, for a hint.
pub fn closest(name: &str, kind: RoleKind) -> Vec<&'static str> {
    let names = ROLES.iter().filter(|r| r.kind == kind).map(|r| r.name);
    closest_names(name, names)
}

/// Up to three of `candidates` closest to `name`, nearest first.
pub fn closest_names<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    let mut scored: Vec<(f64, &str)> =
        candidates.map(|c| (strsim::normalized_damerau_levenshtein(name, c), c)).collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    scored.into_iter().take(3).map(|(_, c)| c).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_lowercase() {
        for (i, a) in ROLES.iter().enumerate() {
            assert_eq!(a.name, a.name.to_lowercase());
            assert!(ROLES[i + 1..].iter().all(|b| b.name != a.name), "{} twice", a.name);
        }
    }

    #[test]
    fn compile_time_ids_name_the_same_roles_as_the_table() {
        const RUDDER: RoleId = id("helm.rudder");
        assert_eq!(RUDDER.spec().name, "helm.rudder");
        assert_eq!(Some(id("rov.depth_rate")), find("rov.depth_rate"));
    }

    #[test]
    fn each_motion_axis_has_the_feedback_role_that_reads_it_back() {
        for axis in ROLES.iter().filter(|r| r.kind == RoleKind::MotionAxis) {
            let axis = find(axis.name).unwrap();
            let actual = actual_of(axis).unwrap_or_else(|| panic!("{axis} has no feedback role"));
            assert_eq!(actual.spec().unit, axis.spec().unit, "{axis}");
        }
        assert_eq!(actual_of(id("helm.rudder")), None);
    }

    #[test]
    fn a_typo_suggests_the_intended_name() {
        assert_eq!(closest("helm.ruder", RoleKind::AnalogInput)[0], "helm.rudder");
        assert_eq!(closest("instrument.dept", RoleKind::Quantity)[0], "instrument.depth");
        assert_eq!(find("console.freeze").unwrap().spec().kind, RoleKind::DiscreteInput);
    }
}
