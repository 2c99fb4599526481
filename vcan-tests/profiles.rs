//! Profiles: the shipped ones compile; each file in `fixtures/broken-profiles/` fails with
//! exactly the errors its `# expect:` lines give, in order, each naming file, line and column.

use hilbridge::profile::{ChannelMap, LoadError, RoleKind};

use crate::repo_path;

#[test]
fn shipped_profiles_compile() {
    for name in ["hw-profiles/utnrs-cab.toml", "hw-profiles/sub300-console.toml"] {
        let map = ChannelMap::load(&repo_path(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!map.messages.is_empty());
    }
}

#[test]
fn utnrs_profile_covers_the_seed_instruments_and_controls() {
    let map = ChannelMap::load(&repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let quantities: Vec<&str> = map.outputs.iter().map(|o| o.quantity.spec().name).collect();
    let instruments = quantities.iter().filter(|q| q.starts_with("instrument.")).count();
    assert_eq!(instruments, 14, "all 14 maneuvering instruments");
    let indicators = map.lamps.iter().filter(|l| l.quantity.spec().name.starts_with("indicator.")).count();
    assert_eq!(indicators, 5, "all 5 ballast/trim indicators");
    assert_eq!(map.axes.len(), 12, "six motion axes and six leg extensions");
    assert!(map.lamps.iter().any(|l| l.quantity.spec().name == "lamp.ready_simulate"));
    assert!(quantities.contains(&"status.error_code"));
    let analog_roles: Vec<&str> = map.analogs.iter().map(|a| a.role.spec().name).collect();
    for role in [
        "throttle.main",
        "throttle.athwartship",
        "throttle.aux_left",
        "throttle.aux_right",
        "helm.rudder",
        "helm.stern_angle",
        "helm.bow_angle",
        "instructor.current_speed",
        "instructor.current_direction",
    ] {
        assert!(analog_roles.contains(&role), "{role}");
    }
    let discretes: Vec<&str> = map.discretes.iter().map(|d| d.role.spec().name).collect();
    for role in [
        "console.zero_mode",
        "console.freeze",
        "console.start",
        "ballast.main_flood",
        "ballast.drop_weight_1",
        "instructor.fail_main_thruster",
    ] {
        assert!(discretes.contains(&role), "{role}");
    }
    assert!(map.analogs.iter().all(|a| a.role.spec().kind == RoleKind::AnalogInput));
}

#[test]
fn every_broken_profile_gives_its_documented_errors() {
    let folder = repo_path("vcan-tests/fixtures/broken-profiles");
    let mut files: Vec<_> = std::fs::read_dir(&folder).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert!(files.len() >= 20, "at least 20 broken profiles, found {}", files.len());
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        let expected: Vec<String> = text
            .lines()
            .filter_map(|l| l.strip_prefix("# expect: "))
            .map(|e| format!("{}:{e}", file.display()))
            .collect();
        assert!(!expected.is_empty(), "{} documents no expected error", file.display());
        let error = match ChannelMap::load(&file) {
            Ok(_) => panic!("{} loaded but should fail", file.display()),
            Err(LoadError::Invalid(errors)) => errors,
            Err(other) => panic!("{}: {other}", file.display()),
        };
        let actual: Vec<String> = error.0.iter().map(ToString::to_string).collect();
        assert_eq!(actual, expected, "{}", file.display());
    }
}

#[test]
fn a_missing_file_is_named_with_the_reason() {
    let error = ChannelMap::load(&repo_path("hw-profiles/no-such.toml")).unwrap_err().to_string();
    assert!(error.starts_with("cannot read profile "), "{error}");
    assert!(error.contains("no-such.toml: no such file or directory"), "{error}");
}

/// The documentation must not drift from the code: every key of the serde mirrors (channel
/// maps, vehicles, scenarios), every role, and the worked example are checked against
/// `hw-profiles/README.md`.
#[test]
fn hw_profiles_readme_documents_every_key_and_role() {
    let readme = std::fs::read_to_string(repo_path("hw-profiles/README.md")).unwrap();
    let mirrors = [
        "src/profile/raw.rs",
        "src/vehicle/raw.rs",
        "src/vehicle/rov_raw.rs",
        "src/vehicle/bluerov2_raw.rs",
        "src/vehicle/standard_raw.rs",
        "src/vehicle/fmu_raw.rs",
        "src/scenario/auv_raw.rs",
        "src/scenario/raw.rs",
        "src/scenario/rov_raw.rs",
    ];
    let mirror: String = mirrors.iter().map(|m| std::fs::read_to_string(repo_path(m)).unwrap()).collect();
    let keys = mirror
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub "))
        .filter_map(|l| l.split_once(':'))
        .map(|(k, _)| k);
    for key in keys {
        let documented = [
            format!("`{key}`"),
            format!("`[{key}]`"),
            format!("`[[{key}]]`"),
            format!("[{key}."),
            format!(".{key}]"),
        ];
        assert!(documented.iter().any(|form| readme.contains(form)), "key `{key}` is not documented");
    }
    for role in hilbridge::profile::ROLES {
        assert!(
            readme.contains(&format!("| `{}` | {} |", role.name, role.unit)),
            "role {} is not documented",
            role.name
        );
    }
    for (equation, names) in
        hilbridge::standard::terms::EQUATIONS.iter().zip(hilbridge::standard::terms::STANDARD_NAMES)
    {
        for name in names {
            let row = format!("| {equation} | `{}` |", name.replace('|', "\\|"));
            assert!(readme.contains(&row), "coefficient {equation}'{name} is not documented");
        }
    }
    let start = readme.find("```toml\n").unwrap() + 8;
    let example = &readme[start..start + readme[start..].find("```").unwrap()];
    hilbridge::profile::parse("README example", example).unwrap();
}

#[test]
fn axis_velocities_that_could_outrun_a_leg_are_refused() {
    let text = std::fs::read_to_string(repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let slow_legs = text.replace("leg_velocity_max_m_s = 1.0", "leg_velocity_max_m_s = 0.5");
    let errors = hilbridge::profile::parse("slow-legs.toml", &slow_legs).unwrap_err().to_string();
    assert!(errors.contains("motion.platform.leg_velocity_max_m_s = 0.5: the motion axes' limits can drive an actuator at 0.975 m/s, above this limit (hint: lower the [[motion_axis]] velocity_limit_per_s values)"), "{errors}");
}

#[test]
fn axis_limits_that_could_overdrive_a_leg_acceleration_are_refused() {
    let text = std::fs::read_to_string(repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let weak_legs = text.replace("leg_acceleration_max_m_s2 = 15.0", "leg_acceleration_max_m_s2 = 10.0");
    let errors = hilbridge::profile::parse("weak-legs.toml", &weak_legs).unwrap_err().to_string();
    assert!(errors.contains("motion.platform.leg_acceleration_max_m_s2 = 10.0: the motion axes' limits can accelerate an actuator at 13.871 m/s², above this limit (hint: lower the [[motion_axis]] velocity_limit_per_s and acceleration_limit_per_s2 values)"), "{errors}");
}

#[test]
fn the_sub300_profile_loads_and_a_broken_one_names_each_error() {
    let path = repo_path("hw-profiles/vehicles/sub300.toml");
    let params = hilbridge::vehicle::load_rov(&path).unwrap();
    assert_eq!((params.body.mass_kg, params.propeller.diameter_m, params.mounts.len()), (500.0, 0.25, 5));
    let text = std::fs::read_to_string(&path).unwrap();
    let last = text.rfind("[[thruster]]").unwrap();
    let heading = text.find("# The automatic heading control").unwrap();
    let broken = format!("{}{}", &text[..last], &text[heading..])
        .replace("[90.0, -0.45, -0.060]", "[30.0, -0.45, -0.060]");
    let errors = hilbridge::vehicle::rov::parse("broken.toml", &broken).unwrap_err().to_string();
    assert!(errors.contains("thruster: the SUB 300 model has 5 thrusters, not 4 (hint: four horizontal [[thruster]] entries, then the vertical one)"), "{errors}");
    assert!(errors.contains("propeller.four_quadrant = [ ...: point 2: beta must rise strictly"), "{errors}");
    assert!(
        errors.lines().all(|l| l.starts_with("broken.toml:")),
        "every error names the file and line: {errors}"
    );
}

/// Every kind of the registry loads its shipped profile through the one loader, builds the
/// model it names, and takes a body wrench (its thrusters idle): the rigid body by itself.
#[test]
fn every_registered_kind_loads_its_shipped_profile_and_takes_a_body_wrench() {
    use hilbridge::vehicle::registry;
    assert_eq!(registry::kind_names(), ["utnrs", "sub300", "bluerov2", "standard_equations", "fmu"]);
    for (kind, profile) in registry::KINDS.iter().filter_map(|k| Some((k, k.profile?))) {
        let path = repo_path(profile);
        let mut vehicle =
            registry::load(&path, hilbridge::dynamics::Integrator::Rk4).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(vehicle.kind(), kind.name);
        assert!(
            std::path::Path::new(&repo_path(kind.console)).is_file(),
            "{}: its console exists",
            kind.name
        );
        let start = vehicle.recorded_state();
        for _ in 0..100 {
            vehicle.step_with_wrench(&[100.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0.01);
        }
        let after = vehicle.recorded_state();
        assert!(after.nu[0] > 1e-3, "{}: a surge force makes way: u {}", kind.name, after.nu[0]);
        assert!(after.eta[0] > start.eta[0], "{}: and it moves ahead", kind.name);
        assert!((after.time_s - start.time_s - 1.0).abs() < 1e-9, "{}: one simulated second", kind.name);
    }
}

#[test]
fn a_vehicle_profile_without_a_kind_or_with_an_unknown_one_says_which_to_write() {
    use hilbridge::vehicle::registry;
    let text = std::fs::read_to_string(repo_path("hw-profiles/vehicles/sub300.toml")).unwrap();
    let without: String =
        text.lines().filter(|l| !l.starts_with("kind =")).map(|l| format!("{l}\n")).collect();
    let error = registry::kind_of("sub300.toml", &without).unwrap_err().to_string();
    assert!(error.contains("sub300.toml:1:1: kind: no `kind` key"), "{error}");
    assert!(
        error.contains("add kind = \"NAME\" at the top, one of utnrs, sub300, bluerov2, standard_equations"),
        "{error}"
    );
    let typo = text.replace("kind = \"sub300\"", "kind = \"sub30\"");
    let error = registry::kind_of("sub300.toml", &typo).unwrap_err().to_string();
    assert!(error.contains("unknown vehicle kind"), "{error}");
    assert!(error.contains("closest: sub300"), "{error}");
    let wrong = text.replace("kind = \"sub300\"", "kind = \"utnrs\"");
    let error = hilbridge::vehicle::parse("sub300.toml", &wrong).unwrap_err().to_string();
    assert!(error.contains("unknown field"), "the UTNRS loader refuses an ROV profile's tables: {error}");
}

/// `tilt_max_deg = 181` (it passed `map check`, then `motion response` and the cycle thread
/// panicked), a NaN `separation_deg` and `joint_angle_max_deg = 200` are refused where they
/// enter, each with its line and range.
#[test]
fn tilt_max_deg_181_separation_nan_and_joint_angle_200_are_refused() {
    let text = std::fs::read_to_string(repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let bad = text
        .replace("tilt_max_deg = 15.0", "tilt_max_deg = 181.0")
        .replace("  separation_deg = 20.0", "  separation_deg = nan")
        .replace("  joint_angle_max_deg = 70.0", "  joint_angle_max_deg = 200.0");
    let errors = hilbridge::profile::parse("cab.toml", &bad).unwrap_err().to_string();
    for expected in [
        "motion.tilt_max_deg = 181.0: must be between 0 and 60",
        "motion.platform.separation_deg = nan: must be between 0 and 119",
        "motion.platform.joint_angle_max_deg = 200.0: must be between 0 and 90",
    ] {
        assert!(errors.contains(expected), "{expected}: {errors}");
    }
}

/// Two signals with the same name in one message (they passed `map check`, and the role bound to
/// the second: a centred throttle read full astern), a NaN deadband and a NaN or infinite
/// offset are refused where they enter.
#[test]
fn a_signal_name_twice_in_a_message_and_nan_deadband_or_offset_are_refused() {
    let text = std::fs::read_to_string(repo_path("hw-profiles/utnrs-cab.toml")).unwrap();
    let twice = text.replacen("  name = \"throttle_athwartship\"", "  name = \"throttle_main\"", 1);
    let errors = hilbridge::profile::parse("cab.toml", &twice).unwrap_err().to_string();
    assert!(
        errors.contains(
            "signal[throttle_main].name = \"throttle_main\": signal name used twice in this message"
        ),
        "{errors}"
    );
    let nan_deadband = text.replacen("deadband = 0.05", "deadband = nan", 1);
    let errors = hilbridge::profile::parse("cab.toml", &nan_deadband).unwrap_err().to_string();
    assert!(errors.contains("deadband = nan: deadband must be at least 0"), "{errors}");
    let offset = text.replacen(
        "  length = 12\n  unit = \"counts\"\n",
        "  length = 12\n  offset = inf\n  unit = \"counts\"\n",
        1,
    );
    assert_ne!(offset, text);
    let errors = hilbridge::profile::parse("cab.toml", &offset).unwrap_err().to_string();
    assert!(errors.contains("offset = inf: offset must be a finite number"), "{errors}");
}

/// A first-stage (type) error names its key, not only its table: `profile.rate_hz = "100"`.
#[test]
fn a_type_error_names_its_key_rate_hz_as_a_string() {
    let text = std::fs::read_to_string(repo_path("hw-profiles/utnrs-cab.toml"))
        .unwrap()
        .replace("rate_hz = 100", "rate_hz = \"100\"");
    let errors = hilbridge::profile::parse("cab.toml", &text).unwrap_err();
    assert_eq!(
        errors.0[0].to_string(),
        "cab.toml:11:11: profile.rate_hz = \"100\": invalid type: string \"100\" (hint: expected f64)"
    );
}

/// A vehicle profile or a scenario given as a channel map is said to be one.
#[test]
fn a_vehicle_profile_or_a_scenario_given_as_a_channel_map_is_named_as_such() {
    for (file, expected) in [
        (
            "hw-profiles/vehicles/utnrs.toml",
            "this is a vehicle profile (kind = \"utnrs\"), not a channel map (hint: give it as --vehicle",
        ),
        (
            "hw-profiles/scenarios/acceleration.toml",
            "this is a scenario, not a channel map (hint: run it with `hilbridge sim run`",
        ),
    ] {
        let Err(LoadError::Invalid(errors)) = ChannelMap::load(&repo_path(file)) else {
            panic!("{file} loaded")
        };
        assert!(errors.0[0].to_string().contains(expected), "{file}: {}", errors.0[0]);
    }
}

/// The duplicate checks look names and ids up in sets (linear in the messages: `map check` of
/// 50,000 messages takes 0.4 s, not 9 s), and still name the earlier message.
#[test]
fn a_duplicate_message_name_and_id_among_thousands_are_both_named() {
    let mut text = String::from("[profile]\nname = \"big\"\n\n[[bus]]\nname = \"cab\"\n");
    for i in 0..3000 {
        text += &format!(
            "[[message]]\nname = \"m{i}\"\nbus = \"cab\"\nid = 0x{i:08X}\nextended = true\ndlc = 8\ndirection = \"from_rig\"\n"
        );
    }
    text += "[[message]]\nname = \"m7\"\nbus = \"cab\"\nid = 0x00000009\nextended = true\ndlc = 8\ndirection = \"from_rig\"\n";
    let errors = hilbridge::profile::parse("big.toml", &text).unwrap_err().to_string();
    assert!(errors.contains("message[m7].name = \"m7\": message name used twice"), "{errors}");
    assert!(errors.contains("id 0x9 is already used by message 'm9' on bus 'cab'"), "{errors}");
    assert_eq!(errors.lines().count(), 2, "{errors}");
}

/// A `label` names a dial on the station; a blank one, one too long to fit under a gauge, or
/// one holding a control character is refused by its key.
#[test]
fn a_blank_long_or_control_character_label_is_refused_and_a_good_one_kept() {
    let text = std::fs::read_to_string(repo_path("hw-profiles/sub300-console.toml")).unwrap();
    let map = hilbridge::profile::parse("hw-profiles/sub300-console.toml", &text).unwrap();
    assert_eq!(map.outputs[0].label.as_deref(), Some("thruster fwd stbd"));
    let long = format!("\"{}\"", "x".repeat(41));
    for (bad, problem) in [
        ("\"   \"", "is blank"),
        (long.as_str(), "longer than 40 characters"),
        ("\"a\\u0007b\"", "control character"),
    ] {
        let broken = text.replacen("label = \"thruster fwd stbd\"", &format!("label = {bad}"), 1);
        let errors =
            hilbridge::profile::parse("hw-profiles/sub300-console.toml", &broken).unwrap_err().to_string();
        assert!(errors.contains("output[rov.thruster_rpm_1].label"), "{errors}");
        assert!(errors.contains(problem), "{bad}: {errors}");
    }
}
