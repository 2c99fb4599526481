//! The standard-equations vehicle (`kind = "standard_equations"`) and the NPS AUV II profile:
//! forces computed by hand term by term, the rigid-body terms against the standard equations'
//! own left-hand side, port/starboard symmetry, the steady turn against the linear theory of the
//! same coefficients, RK4's fourth order, the shipped scenarios, the profile's errors, and the
//! vehicle flown from the UTNRS cab's roles through the trait.

use nalgebra::{Vector3, Vector6};

use hilbridge::dynamics::{ControlImage, Instructor, Mode, VehicleModel, rigid_body};
use hilbridge::profile::error::LoadError;
use hilbridge::roles::id;
use hilbridge::scenario::auv::{self, AuvSample, column};
use hilbridge::standard::{Commands, StandardParams, StandardVehicle};
use hilbridge::vehicle::{registry, standard};

use crate::repo_path;

const L: f64 = 5.3;
const RHO: f64 = 1025.0;

fn npsauv_text() -> String {
    std::fs::read_to_string(repo_path("hw-profiles/vehicles/npsauv.toml")).unwrap()
}

fn npsauv() -> StandardParams {
    standard::parse("npsauv.toml", &npsauv_text()).unwrap_or_else(|e| panic!("{e}"))
}

/// The NPS AUV II's hull with only the coefficients given, no cross-flow drag and no
/// propeller resistance: a vehicle whose hydrodynamics are those terms alone.
fn with_only(coefficients: &str) -> StandardVehicle {
    let text = npsauv_text();
    let hull_end = text.find("[coefficients.X]").unwrap();
    let propeller = text.find("[propeller]").unwrap();
    let rest = text[propeller..].replace("resistance_cd0 = 0.00385", "resistance_cd0 = 0.0");
    let crossflow =
        "[crossflow]\ncdy = 0.0\ncdz = 0.0\nstations = [[-2.65, 0.53, 0.53], [2.65, 0.53, 0.53]]\n\n";
    let profile = format!("{}{coefficients}\n{crossflow}{rest}", &text[..hull_end]);
    StandardVehicle::new(standard::parse("test.toml", &profile).unwrap_or_else(|e| panic!("{e}"))).unwrap()
}

fn close(actual: f64, expected: f64, what: &str) {
    assert!(
        (actual - expected).abs() <= 1e-9 * expected.abs().max(1e-6),
        "{what}: {actual}, by hand {expected}"
    );
}

#[test]
fn each_term_by_itself_is_the_prime_coefficient_times_half_rho_l_to_its_power() {
    let nu = Vector6::new(1.6, 0.12, -0.08, 0.03, -0.02, 0.05);
    let deflections = [0.1, -0.15, 0.05, 0.07];
    let half_rho = RHO / 2.0;
    let (u, v, w, p, q, r) = (nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]);
    let cases: [(&str, usize, f64); 9] = [
        ("[coefficients.Z]\nw = -0.3", 2, half_rho * L.powi(2) * -0.3 * u * w),
        ("[coefficients.Z]\nq = -0.14", 2, half_rho * L.powi(3) * -0.14 * u * q),
        ("[coefficients.M]\nuw = 0.1", 4, half_rho * L.powi(3) * 0.1 * u * w),
        ("[coefficients.M]\nds = -0.041", 4, half_rho * L.powi(3) * -0.041 * u * u * -0.15),
        ("[coefficients.K]\npq = -6.9e-5", 3, half_rho * L.powi(5) * -6.9e-5 * p * q),
        ("[coefficients.N]\nwr = 7.4e-3", 5, half_rho * L.powi(4) * 7.4e-3 * w * r),
        ("[coefficients.X]\nwdbs = 0.005", 0, half_rho * L.powi(2) * 0.005 * u * w * 0.07),
        ("[coefficients.Y]\n\"v|v|\" = -1.2", 1, half_rho * L.powi(2) * -1.2 * v * v.abs()),
        ("[coefficients.X]\nrdr = -1e-3", 0, half_rho * L.powi(3) * -1e-3 * u * r * 0.1),
    ];
    for (coefficients, equation, expected) in cases {
        let tau = with_only(coefficients).hydrodynamics(&nu, &deflections, 0.0);
        close(tau[equation], expected, coefficients);
        for other in (0..6).filter(|e| *e != equation) {
            assert_eq!(tau[other], 0.0, "{coefficients}: nothing in equation {other}");
        }
    }
}

#[test]
fn the_propeller_terms_follow_healey_and_lienard() {
    let vehicle = with_only("[coefficients.Z]\nqn = -2.9e-3");
    let (u, q, rpm) = (1.2, 0.04, 1500.0);
    let eta = 0.012 * rpm * std::f64::consts::TAU / 60.0 / u;
    let a = 0.008 * L * L / 2.0;
    let epsilon = -1.0 + ((a * eta * eta + 1.0).sqrt() - 1.0) / ((a + 1.0).sqrt() - 1.0);
    let nu = Vector6::new(u, 0.0, 0.0, 0.0, q, 0.0);
    let tau = vehicle.hydrodynamics(&nu, &[0.0; 4], rpm);
    close(tau[2], RHO / 2.0 * L.powi(3) * -2.9e-3 * u * q * epsilon, "Z'qn u q ε");
    assert_eq!(tau[0], 0.0, "no resistance coefficient: no surge force");
    let full = StandardVehicle::new(npsauv()).unwrap();
    let surge = full.hydrodynamics(&Vector6::new(u, 0.0, 0.0, 0.0, 0.0, 0.0), &[0.0; 4], rpm)[0];
    close(surge, RHO / 2.0 * L * L * u * u * 0.00385 * (eta * eta - 1.0), "X_prop = ½ρL² u² C_d0 (η|η| − 1)");
}

#[test]
fn the_cross_flow_of_the_profile_drags_a_sideslipping_hull() {
    let params = npsauv();
    let vehicle = StandardVehicle::new(params.clone()).unwrap();
    let nu = Vector6::new(0.0, 0.3, 0.0, 0.0, 0.0, 0.0);
    let cross = params.crossflow.forces(&[0.0, 0.3, 0.0, 0.0, 0.0, 0.0], RHO);
    close(cross[0], -RHO / 2.0 * 0.5 * 0.53 * L * 0.09, "C_Dy h L v|v| over ½ρ");
    let at_rest_terms = vehicle.hydrodynamics(&nu, &[0.0; 4], 0.0)[1];
    close(at_rest_terms, cross[0], "at u = 0 only the cross flow acts sideways");
}

/// The standard equations' rigid-body left-hand side without its accelerations, for r_G and
/// the products of inertia (Fossen 2011, eqs. 3.52 and 3.57).
fn standard_rigid_body(p: &StandardParams, nu: &Vector6<f64>) -> Vector6<f64> {
    let m = p.mass_kg;
    let (xg, yg, zg) = (p.r_g[0], p.r_g[1], p.r_g[2]);
    let i = &p.inertia;
    let (ix, iy, iz, ixy, iyz, ixz) = (i[(0, 0)], i[(1, 1)], i[(2, 2)], -i[(0, 1)], -i[(1, 2)], -i[(0, 2)]);
    let (u, v, w, pp, q, r) = (nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]);
    Vector6::new(
        m * (-v * r + w * q - xg * (q * q + r * r) + yg * pp * q + zg * pp * r),
        m * (u * r - w * pp + xg * pp * q - yg * (pp * pp + r * r) + zg * q * r),
        m * (v * pp - u * q + xg * pp * r + yg * q * r - zg * (pp * pp + q * q)),
        (iz - iy) * q * r - pp * q * ixz
            + (r * r - q * q) * iyz
            + pp * r * ixy
            + m * (yg * (v * pp - u * q) - zg * (u * r - w * pp)),
        (ix - iz) * r * pp - q * r * ixy
            + (pp * pp - r * r) * ixz
            + q * pp * iyz
            + m * (zg * (w * q - v * r) - xg * (v * pp - u * q)),
        (iy - ix) * pp * q - pp * r * iyz
            + (q * q - pp * pp) * ixy
            + r * q * ixz
            + m * (xg * (u * r - w * pp) - yg * (w * q - v * r)),
    )
}

#[test]
fn the_rigid_body_coriolis_terms_are_the_standard_equations_left_hand_side() {
    let mut params = npsauv();
    params.r_g = Vector3::new(0.04, -0.02, 0.061);
    let nu = Vector6::new(1.7, 0.2, -0.1, 0.05, -0.03, 0.08);
    let ours = rigid_body::coriolis(&params.rigid_body_mass(), &nu);
    let standard = standard_rigid_body(&params, &nu);
    for axis in 0..6 {
        close(ours[axis], standard[axis], &format!("axis {axis}"));
    }
}

/// A run of `seconds` from straight and level at 1500 rpm with `commands` held from the start.
fn fly(params: &StandardParams, commands: Commands, seconds: f64, h: f64) -> StandardVehicle {
    let mut vehicle = StandardVehicle::new(params.clone()).unwrap();
    for _ in 0..(seconds / h).round() as u64 {
        vehicle.step(&commands, None, Mode::Normal, h);
    }
    vehicle
}

fn straight_and_level() -> StandardParams {
    let mut params = npsauv();
    params.start.rpm = 1500.0;
    params.start.speed_m_s = params.propeller.advance_speed(1500.0);
    params
}

fn rudder(degrees: f64) -> Commands {
    Commands { deflections_rad: [degrees.to_radians(), 0.0, 0.0, 0.0], rpm: 1500.0, ..Commands::default() }
}

#[test]
fn a_port_turn_mirrors_a_starboard_one() {
    let mut params = straight_and_level();
    params.inertia[(0, 1)] = 0.0;
    params.inertia[(1, 0)] = 0.0;
    params.inertia[(1, 2)] = 0.0;
    params.inertia[(2, 1)] = 0.0;
    let port = fly(&params, rudder(15.0), 60.0, 0.02);
    let starboard = fly(&params, rudder(-15.0), 60.0, 0.02);
    let (a, b) = (port.state(), starboard.state());
    for (axis, sign) in [(0, 1.0), (1, -1.0), (2, 1.0), (3, -1.0), (4, 1.0)] {
        close(a.eta[axis], sign * b.eta[axis], &format!("η[{axis}]"));
    }
    close(a.eta[5], std::f64::consts::TAU - b.eta[5], "heading");
    for (axis, sign) in [(0, 1.0), (1, -1.0), (2, 1.0), (3, -1.0), (4, 1.0), (5, -1.0)] {
        close(a.nu[axis], sign * b.nu[axis], &format!("ν[{axis}]"));
    }
    assert!(a.nu[5] < -0.05, "a positive rudder turns to port: r = {}", a.nu[5]);
}

/// The steady turning diameter of a run: twice the speed over the yaw rate, once steady.
fn steady_turn(params: &StandardParams, rudder_deg: f64) -> (f64, f64) {
    let vehicle = fly(params, rudder(rudder_deg), 400.0, 0.02);
    let speed = vehicle.state().nu.fixed_rows::<3>(0).norm();
    (2.0 * speed / vehicle.state().nu[5].abs(), speed)
}

/// The linear theory of the same coefficients: Y'v v' + (Y'r − m') r' = −Y'δ δ and
/// N'v v' + N'r r' = −N'δ δ give r' = rL/U, the diameter 2L/|r'|.
fn linear_diameter(rudder_deg: f64) -> f64 {
    let m = 53400.0 / 9.81 / (RHO / 2.0 * L.powi(3));
    let (yv, yr, yd, nv, nr, nd) = (-1.0e-1, 3.0e-2, 2.7e-2, -7.4e-3, -1.6e-2, -1.3e-2);
    let r_prime = -(yv * nd - nv * yd) / (yv * nr - nv * (yr - m)) * rudder_deg.to_radians();
    2.0 * L / r_prime.abs()
}

#[test]
fn small_rudder_turns_match_the_linear_theory_and_full_rudder_turns_wider() {
    let params = straight_and_level();
    for rudder_deg in [1.0, 2.0] {
        let (diameter, _) = steady_turn(&params, rudder_deg);
        let linear = linear_diameter(rudder_deg);
        eprintln!("δr {rudder_deg}°: steady turning diameter {diameter:.2} m, linear theory {linear:.2} m");
        assert!(
            (diameter / linear - 1.0).abs() < 0.03,
            "δr {rudder_deg}°: {diameter} m, linear theory {linear} m"
        );
    }
    let (diameter, speed) = steady_turn(&params, 20.0);
    let linear = linear_diameter(20.0);
    eprintln!(
        "δr 20°: {diameter:.2} m ({:.2} L), linear theory {linear:.2} m, speed {speed:.3} m/s",
        diameter / L
    );
    assert!(diameter > linear_diameter(20.0) * 1.1, "the cross flow widens a tight turn: {diameter} m");
    assert!((30.0..36.0).contains(&diameter), "20° rudder: {diameter} m ({} L)", diameter / L);
    let loss = 1.0 - speed / params.start.speed_m_s;
    assert!((0.25..0.36).contains(&loss), "speed loss in the turn {loss}");
}

#[test]
fn rk4_converges_at_fourth_order() {
    let params = straight_and_level();
    let commands = Commands { deflections_rad: [0.3, 0.1, -0.05, 0.05], rpm: 1200.0, ..Commands::default() };
    let final_state = |h: f64| {
        let s = *fly(&params, commands, 20.0, h).state();
        let mut x = [0.0; 12];
        x[..6].copy_from_slice(s.eta.as_slice());
        x[6..].copy_from_slice(s.nu.as_slice());
        x
    };
    let (coarse, fine, finest) = (final_state(0.2), final_state(0.1), final_state(0.05));
    let distance =
        |a: &[f64; 12], b: &[f64; 12]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
    let ratio = distance(&coarse, &fine) / distance(&fine, &finest);
    eprintln!("RK4: |x(0.2) − x(0.1)| / |x(0.1) − x(0.05)| = {ratio:.2}");
    assert!((12.0..20.0).contains(&ratio), "error ratio {ratio} at h and h/2 (16 for fourth order)");
}

fn scenario_rows(name: &str) -> Vec<AuvSample> {
    let scenario = auv::load(&repo_path(&format!("hw-profiles/scenarios/{name}.toml")))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut rows = Vec::new();
    auv::run(&scenario, |s| rows.push(*s), |_| {}).unwrap();
    rows
}

fn at(rows: &[AuvSample], time_s: f64, name: &str) -> f64 {
    let row = rows.iter().min_by(|a, b| (a[0] - time_s).abs().total_cmp(&(b[0] - time_s).abs())).unwrap();
    row[column(name).unwrap()]
}

#[test]
fn the_turn_scenario_settles_into_a_steady_port_turn() {
    let rows = scenario_rows("npsauv-turn");
    assert!((at(&rows, 19.0, "speed_m_s") - 1.885).abs() < 1e-3, "straight and level, self-propelled first");
    assert!(at(&rows, 19.0, "r_deg_s").abs() < 1e-6);
    let rate = at(&rows, 300.0, "r_deg_s");
    assert!((rate - at(&rows, 250.0, "r_deg_s")).abs() < 1e-3, "steady by 250 s");
    assert!((-4.8..-4.3).contains(&rate), "yaw rate {rate}°/s");
    assert!((at(&rows, 300.0, "speed_m_s") - 1.30).abs() < 0.03);
    assert!((at(&rows, 300.0, "delta_r_deg") - 20.0).abs() < 1e-9, "held at its limit");
}

#[test]
fn the_stern_plane_step_pitches_the_bow_down_to_a_steady_dive() {
    let rows = scenario_rows("npsauv-stern-step");
    assert!(at(&rows, 9.0, "pitch_deg").abs() < 1e-3);
    let pitch = at(&rows, 150.0, "pitch_deg");
    assert!((-11.5..-10.0).contains(&pitch), "steady pitch {pitch}°");
    assert!((pitch - at(&rows, 130.0, "pitch_deg")).abs() < 0.05, "settled");
    let rate = (at(&rows, 150.0, "depth_m") - at(&rows, 140.0, "depth_m")) / 10.0;
    assert!((0.3..0.4).contains(&rate), "dives at {rate} m/s");
}

#[test]
fn the_same_commands_give_bit_identical_runs() {
    let params = straight_and_level();
    let a = fly(&params, rudder(12.0), 30.0, 0.01);
    let b = fly(&params, rudder(12.0), 30.0, 0.01);
    assert_eq!(a.state(), b.state());
}

#[test]
fn an_unknown_coefficient_names_its_line_and_the_closest_standard_names() {
    let text = npsauv_text()
        .replace("vdot = -5.5e-2", "vdto = -5.5e-2")
        .replace("uw = 1.0e-1", "uw = 1.0e-1\nw = 0.2");
    let errors = standard::parse("npsauv.toml", &text).unwrap_err().to_string();
    assert!(errors.contains("coefficients.Y.vdto"), "{errors}");
    assert!(errors.contains("unknown coefficient: 'dto' is not a factor"), "{errors}");
    assert!(errors.contains("closest: vdot"), "{errors}");
    assert!(errors.contains("coefficients.M.w") && errors.contains("the same term as `uw`"), "{errors}");
    let line = text.lines().position(|l| l.starts_with("vdto")).unwrap() + 1;
    assert!(errors.contains(&format!("npsauv.toml:{line}:")), "{errors}");
}

#[test]
fn a_bad_number_is_refused_where_it_enters() {
    for (from, to, key) in [
        ("length_m = 5.3", "length_m = 0.0", "hull.length_m"),
        ("max_rpm = 1500.0", "max_rpm = nan", "propeller.max_rpm"),
        ("max_deg = 20.0", "max_deg = 91.0", "surfaces.max_deg"),
        ("depth_m = 30.0", "depth_m = 400.0", "start.depth_m"),
        ("pq = -6.9e-5", "pq = inf", "coefficients.K.pq"),
    ] {
        let errors =
            standard::parse("npsauv.toml", &npsauv_text().replacen(from, to, 1)).unwrap_err().to_string();
        assert!(errors.contains(key), "{to}: {errors}");
    }
}

#[test]
fn the_registry_builds_it_by_kind_and_the_cab_flies_it() {
    let path = registry::profile_path("npsauv");
    assert_eq!(path, std::path::PathBuf::from("hw-profiles/vehicles/npsauv.toml"));
    let vehicle = registry::load(&repo_path("hw-profiles/vehicles/npsauv.toml"), Default::default()).unwrap();
    assert_eq!(vehicle.kind(), "standard_equations");
    assert_eq!(registry::kind(vehicle.kind()).console, registry::UTNRS_CAB);
    let broken = npsauv_text().replace("kind = \"standard_equations\"", "kind = \"standard_equation\"");
    let error = registry::kind_of("x.toml", &broken).unwrap_err().to_string();
    assert!(error.contains("closest: standard_equations"), "{error}");
    assert!(matches!(
        registry::load(&repo_path("hw-profiles/vehicles/no-such.toml"), Default::default()),
        Err(LoadError::Io { .. })
    ));
}

fn cab(throttle: f64, rudder_deg: f64, stern_deg: f64) -> ControlImage {
    let mut image = ControlImage::default();
    image.set(id("throttle.main"), throttle, true);
    image.set(id("helm.rudder"), rudder_deg, true);
    image.set(id("helm.stern_angle"), stern_deg, true);
    image.set(id("helm.bow_angle"), 0.0, true);
    image
}

fn instrument(vehicle: &dyn VehicleModel, name: &str) -> f64 {
    vehicle.quantity(hilbridge::roles::find(name).unwrap()).unwrap()
}

#[test]
fn from_the_cab_a_positive_rudder_turns_to_starboard_and_the_stern_angle_raises_the_bow() {
    let mut vehicle: Box<dyn VehicleModel> = Box::new(StandardVehicle::new(npsauv()).unwrap());
    for _ in 0..3000 {
        vehicle.step(&cab(1.0, 15.0, 0.0), 0.01);
    }
    let heading = instrument(vehicle.as_ref(), "instrument.heading");
    assert!((20.0..180.0).contains(&heading), "turned to starboard: heading {heading}°");
    assert!(
        (instrument(vehicle.as_ref(), "instrument.rudder_angle") - 15.0).abs() < 1e-6,
        "the dial shows the cab's angle"
    );
    assert!(
        (instrument(vehicle.as_ref(), "instrument.main_thruster_speed") - 3.664).abs() < 0.01,
        "1500 rpm: 1.885 m/s"
    );
    for _ in 0..1000 {
        vehicle.step(&cab(1.0, 0.0, 10.0), 0.01);
    }
    assert!(instrument(vehicle.as_ref(), "instrument.pitch") > 2.0, "bow up");
    assert_eq!(instrument(vehicle.as_ref(), "instrument.side_thruster_speed"), 0.0, "it has none");
}

#[test]
fn freeze_holds_every_state_and_zero_mode_returns_it_to_its_initial_condition() {
    let mut vehicle = StandardVehicle::new(npsauv()).unwrap();
    for _ in 0..2000 {
        VehicleModel::step(&mut vehicle, &cab(1.0, 10.0, 5.0), 0.01);
    }
    let before = *vehicle.state();
    let mut frozen = cab(1.0, 10.0, 5.0);
    frozen.instructor = Instructor { mode: Some(Mode::Freeze), ..Instructor::default() };
    for _ in 0..100 {
        VehicleModel::step(&mut vehicle, &frozen, 0.01);
    }
    assert_eq!(vehicle.state(), &before, "frozen bit for bit");
    let mut zero = cab(0.0, 0.0, 0.0);
    zero.instructor.mode = Some(Mode::Zero);
    let start = vehicle.params().start;
    let initial = Vector6::new(start.speed_m_s, 0.0, 0.0, 0.0, 0.0, 0.0);
    for _ in 0..60_000 {
        VehicleModel::step(&mut vehicle, &zero, 0.01);
        if vehicle.state().nu == initial {
            break;
        }
    }
    let s = vehicle.state();
    assert_eq!(
        (s.eta[2], s.eta[3], s.eta[4], s.eta[5]),
        (30.0, 0.0, 0.0, 0.0),
        "back at 30 m, level, heading north"
    );
    assert_eq!(
        (s.nu, s.rpm, s.deflections_rad),
        (initial, 1500.0, [0.0; 4]),
        "under way again, planes centred"
    );
    assert_eq!(VehicleModel::mode(&vehicle), Mode::Zero);
}

#[test]
fn a_failed_propeller_spins_down_and_the_vehicle_slows() {
    let mut vehicle = StandardVehicle::new(straight_and_level()).unwrap();
    let mut failed = cab(1.0, 0.0, 0.0);
    failed.instructor.failures = 1;
    for _ in 0..3000 {
        VehicleModel::step(&mut vehicle, &failed, 0.01);
    }
    assert!(vehicle.state().rpm.abs() < 1e-6);
    assert!(vehicle.state().nu[0] < 1.4, "coasting down: {} m/s", vehicle.state().nu[0]);
    assert_eq!(VehicleModel::failures(&vehicle)[0], "propeller");
}

#[test]
fn sim_run_writes_the_turns_csv_and_chart_and_sums_it_up() {
    let (summary, csv, chart) = crate::scenarios::sim_run("npsauv-turn");
    assert!(summary.starts_with("npsauv-turn: 300 s simulated in "), "{summary}");
    assert!(summary.contains("speed 1.3 m/s, rpm 1500"), "{summary}");
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("time_s,depth_m,heading_deg,pitch_deg,roll_deg,speed_m_s,sideslip_deg"),
        "{header}"
    );
    assert!(header.ends_with("p_rad_s,q_rad_s,r_rad_s"), "{header}");
    assert_eq!(lines.count(), 3001, "a row every 0.1 s plus the initial one");
    for channel in ["delta_r_deg [deg]", "sideslip_deg [deg]", "speed_m_s [m/s]"] {
        assert!(chart.contains(channel), "{channel}");
    }
}

#[test]
fn an_inertia_tensor_that_is_not_positive_definite_is_refused() {
    let text = npsauv_text().replace(
        "products_of_inertia_kg_m2 = [-13.58, -13.58, -13.58]",
        "products_of_inertia_kg_m2 = [-13.58, -13.58, -9000.0]",
    );
    let errors = standard::parse("npsauv.toml", &text).unwrap_err().to_string();
    assert!(
        errors.contains("hull.products_of_inertia_kg_m2") && errors.contains("positive definite"),
        "{errors}"
    );
}
