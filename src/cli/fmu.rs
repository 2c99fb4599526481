//! `hilbridge fmu export TARGET`: a vehicle as an FMI 3.0 co-simulation FMU (its model
//! description, the `fmu/` crate's binary, its profile and the scenario it starts from as
//! resources), and `hilbridge fmu inputs SCENARIO`: the scenario's control inputs, step by
//! step, as the input CSV an importer such as FMPy feeds the FMU.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Subcommand;

use super::output::{self, PendingFile};
use hilbridge::dynamics::{Integrator, VehicleModel};
use hilbridge::fmu::description::{Header, VEHICLE_RESOURCE, instantiation_token, resources};
use hilbridge::fmu::{Interface, MODEL_IDENTIFIER, model_description};
use hilbridge::roles::RoleId;
use hilbridge::scenario::{self, AnyScenario};

/// The FMU's binary as cargo builds it, beside the hilbridge executable.
const LIBRARY_FILE: &str = "libhilbridge_vehicle.so";
/// The default communication step of an FMU exported from a profile alone (the rig's 50 Hz).
const DEFAULT_STEP_S: f64 = 0.02;

#[derive(Debug, Subcommand)]
pub(super) enum FmuCommand {
    /// Write a vehicle as an FMI 3.0 co-simulation FMU: its controls as inputs, its quantities,
    /// state and motion cues as outputs, where it starts as parameters.
    Export {
        /// A vehicle kind (utnrs, sub300, bluerov2, standard_equations), a shipped vehicle or
        /// scenario by name (npsauv, steady-turn), a vehicle profile, or a scenario file (the
        /// FMU then starts where the scenario starts).
        target: String,
        /// The FMU to write (default: the target's name, .fmu).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// The FMU's binary (default: libhilbridge_vehicle.so beside this executable, which
        /// `cargo build -p hilbridge-fmu` puts there).
        #[arg(long)]
        library: Option<PathBuf>,
        /// Replace the FMU if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Write a scenario's control inputs, one row per step, as an FMU importer's input CSV.
    Inputs {
        /// The scenario (a `[scenario]` or `[auv_scenario]` file, or a shipped one by name).
        scenario: PathBuf,
        /// The CSV to write.
        #[arg(short, long)]
        output: PathBuf,
        /// Replace the CSV if it exists.
        #[arg(long)]
        force: bool,
    },
}

pub(super) fn run(command: FmuCommand) -> Result<ExitCode> {
    match command {
        FmuCommand::Export { target, output, library, force } => export(&target, output, library, force),
        FmuCommand::Inputs { scenario, output, force } => inputs(&scenario, &output, force),
    }
}

/// What an FMU is exported from.
struct Source {
    /// The file named.
    path: PathBuf,
    /// The vehicle profile's text.
    vehicle: String,
    /// The scenario's text (its vehicle renamed to the resource), if from a scenario.
    scenario: Option<String>,
    /// The model at its start.
    model: Box<dyn VehicleModel>,
    /// Its name, default step and stop time.
    name: String,
    step_s: f64,
    stop_s: Option<f64>,
}

fn export(target: &str, output: Option<PathBuf>, library: Option<PathBuf>, force: bool) -> Result<ExitCode> {
    let source = source(target)?;
    let output = output.unwrap_or_else(|| {
        PathBuf::from(format!("{}.fmu", source.path.file_stem().unwrap_or_default().to_string_lossy()))
    });
    let library = library.map_or_else(default_library, Ok)?;
    output::check(&[&source.path, &library], &[&output], force)?;
    let binary = std::fs::read(&library).with_context(|| {
        format!(
            "cannot read the FMU's binary {} (hint: cargo build -p hilbridge-fmu, or --library PATH)",
            library.display()
        )
    })?;
    let resources = resources(source.vehicle.as_bytes(), source.scenario.as_deref().map(str::as_bytes));
    let interface = Interface::of(source.model.as_ref());
    let token = instantiation_token(&interface, &resources);
    let description =
        format!("{} vehicle exported by hilbridge from {}", interface.kind, source.path.display());
    let header = Header {
        model_name: &source.name,
        description: &description,
        step_s: source.step_s,
        stop_s: source.stop_s,
    };
    let xml = model_description(&interface, &header, &token);
    let mut file = PendingFile::create(&output)?;
    write_archive(file.writer(), &xml, &binary, &resources)
        .with_context(|| format!("cannot write {}", output.display()))?;
    file.commit()?;
    let counts = counts(&interface);
    println!(
        "{}: FMI 3.0 co-simulation FMU of {} ({} inputs, {} outputs, {} parameters), token {token}",
        output.display(),
        interface.kind,
        counts[0],
        counts[1],
        counts[2]
    );
    Ok(ExitCode::SUCCESS)
}

fn counts(interface: &Interface) -> [usize; 3] {
    use hilbridge::fmu::Causality::{Input, Output, Parameter};
    [Input, Output, Parameter].map(|c| interface.variables.iter().filter(|v| v.causality == c).count())
}

fn write_archive(
    writer: impl Write + std::io::Seek,
    xml: &str,
    binary: &[u8],
    resources: &[(&str, &[u8])],
) -> Result<()> {
    let mut zip = zip::ZipWriter::new(writer);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    zip.start_file("modelDescription.xml", options)?;
    zip.write_all(xml.as_bytes())?;
    let executable = options.unix_permissions(0o755);
    zip.start_file(format!("binaries/x86_64-linux/{MODEL_IDENTIFIER}.so"), executable)?;
    zip.write_all(binary)?;
    for (name, bytes) in resources {
        zip.start_file(format!("resources/{name}"), options)?;
        zip.write_all(bytes)?;
    }
    zip.finish()?;
    Ok(())
}

fn default_library() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("cannot find this executable (hint: --library PATH)")?;
    Ok(exe.with_file_name(LIBRARY_FILE))
}

/// The target as a vehicle kind's shipped profile, a shipped scenario by name, or a file of
/// either.
fn source(target: &str) -> Result<Source> {
    let path = if hilbridge::shipped::is_bare_name(target) {
        let vehicle = hilbridge::vehicle::registry::profile_path(target);
        let kind = hilbridge::vehicle::KINDS.iter().find(|k| k.name == target).and_then(|k| k.profile);
        match kind {
            Some(profile) => PathBuf::from(profile),
            None if vehicle.exists() || hilbridge::shipped::text(&vehicle).is_some() => vehicle,
            None => hilbridge::shipped::scenario_path(target),
        }
    } else {
        PathBuf::from(target)
    };
    let text = hilbridge::profile::read_config(&path)?;
    let table: toml::Table = text.parse().with_context(|| format!("{} is not TOML", path.display()))?;
    if ["scenario", "rov_scenario", "auv_scenario"].iter().any(|t| table.contains_key(*t)) {
        from_scenario(path, &text)
    } else {
        let model =
            hilbridge::vehicle::registry::build(&path.display().to_string(), &text, Integrator::default())?;
        let name = vehicle_name(&table).unwrap_or_else(|| model.kind().to_owned());
        Ok(Source { path, vehicle: text, scenario: None, model, name, step_s: DEFAULT_STEP_S, stop_s: None })
    }
}

fn from_scenario(path: PathBuf, text: &str) -> Result<Source> {
    let scenario = scenario::parse_any(&path, text)?;
    let mut document: toml_edit::DocumentMut = text.parse().context("the scenario is not TOML")?;
    let table = ["scenario", "rov_scenario", "auv_scenario"]
        .into_iter()
        .find(|t| document.get(t).is_some_and(|item| item.is_table()))
        .context("the scenario has no header table")?;
    let header = document[table].as_table_mut().context("the scenario has no header table")?;
    let vehicle_key =
        header.get("vehicle").and_then(|v| v.as_str()).context("the scenario names no vehicle")?;
    let vehicle_path = path.parent().unwrap_or(Path::new(".")).join(vehicle_key);
    let vehicle = hilbridge::profile::read_config(&vehicle_path)?;
    header["vehicle"] = toml_edit::value(VEHICLE_RESOURCE);
    let model = scenario.vehicle_at_start().map_err(anyhow::Error::msg)?;
    let (name, step_s, duration_s) = scenario.timing();
    let name = name.to_owned();
    Ok(Source {
        path,
        vehicle,
        scenario: Some(document.to_string()),
        model,
        name,
        step_s,
        stop_s: Some(duration_s),
    })
}

fn vehicle_name(table: &toml::Table) -> Option<String> {
    table.get("vehicle")?.get("name")?.as_str().map(str::to_owned)
}

fn inputs(path: &Path, output: &Path, force: bool) -> Result<ExitCode> {
    let path = hilbridge::shipped::scenario_path(&path.to_string_lossy());
    output::check(&[&path], &[output], force)?;
    let rows = match scenario::load_any(&path)? {
        AnyScenario::Submersible(s) => utnrs_rows(&s)?,
        AnyScenario::Auv(s) => auv_rows(&s)?,
        AnyScenario::Rov(_) => bail!(
            "{}: an ROV scenario's inputs cannot be written yet (hint: the UTNRS [scenario] and [auv_scenario] files can)",
            path.display()
        ),
    };
    let mut file = PendingFile::create(output)?;
    write_rows(file.writer(), &rows).with_context(|| format!("cannot write {}", output.display()))?;
    file.commit()?;
    println!("{}: {} steps of {} inputs", output.display(), rows.times.len(), rows.roles.len());
    Ok(ExitCode::SUCCESS)
}

/// A scenario's inputs: the roles (columns) and one row of values per step.
struct Rows {
    roles: Vec<RoleId>,
    times: Vec<f64>,
    values: Vec<f64>,
}

impl Rows {
    fn push(&mut self, time_s: f64, values: impl Iterator<Item = (RoleId, f64)>) {
        let start = self.values.len();
        for (role, value) in values {
            if self.times.is_empty() {
                self.roles.push(role);
            }
            self.values.push(value);
        }
        debug_assert_eq!(self.values.len() - start, self.roles.len());
        self.times.push(time_s);
    }
}

fn utnrs_rows(scenario: &scenario::Scenario) -> Result<Rows> {
    let mut rows = Rows { roles: Vec::new(), times: Vec::new(), values: Vec::new() };
    let mut wrench_at = None;
    scenario::run_observed(
        scenario,
        |_| {},
        |_| {},
        |time, controls, wrench| {
            if wrench.is_some() && wrench_at.is_none() {
                wrench_at = Some(time);
            }
            rows.push(time, hilbridge::sim::model::role_values(controls));
        },
    )?;
    if let Some(time) = wrench_at {
        bail!(
            "{}: from {time} s it holds a body wrench, which is no input of the vehicle's FMU",
            scenario.name
        );
    }
    Ok(rows)
}

fn auv_rows(scenario: &scenario::auv::AuvScenario) -> Result<Rows> {
    let mut rows = Rows { roles: Vec::new(), times: Vec::new(), values: Vec::new() };
    let propeller = &scenario.vehicle.propeller;
    scenario::auv::run_observed(
        scenario,
        |_| {},
        |_| {},
        |time, commands| {
            rows.push(time, hilbridge::standard::model::role_values(commands, propeller).into_iter());
        },
    )?;
    Ok(rows)
}

fn write_rows(mut out: impl Write, rows: &Rows) -> std::io::Result<()> {
    write!(out, "time")?;
    for role in &rows.roles {
        write!(out, ",{role}")?;
    }
    writeln!(out)?;
    let mut buffer = ryu::Buffer::new();
    for (time, values) in rows.times.iter().zip(rows.values.chunks(rows.roles.len().max(1))) {
        out.write_all(buffer.format(*time).as_bytes())?;
        for (role, value) in rows.roles.iter().zip(values) {
            let text = match role.spec().kind {
                hilbridge::roles::RoleKind::DiscreteInput => {
                    if *value != 0.0 {
                        "1"
                    } else {
                        "0"
                    }
                }
                _ => buffer.format(*value),
            };
            write!(out, ",{text}")?;
        }
        writeln!(out)?;
    }
    Ok(())
}
