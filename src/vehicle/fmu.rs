//! FMU vehicle profiles (`kind = "fmu"`): a team's own vehicle model, an FMI 3.0 co-simulation
//! FMU, behind the cab. Stage two of [`super::fmu_raw`]: the FMU unpacked and its model
//! description read (by `fmi-rs`), every mapping checked against it with the key's line (a
//! missing variable with the closest names, a type that does not match the role, a variable
//! that is not an input or an output, an FMU without a Linux x86-64 binary), into the index
//! form the running vehicle ([`super::fmu_vehicle`]) steps.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use fmi_rs::model_description::fmi3::{Causality, ModelDescription, ModelVariable, VariableType};
use toml::Spanned;

use super::fmu_raw::{RawFmu, RawFmuVehicle};
use super::fmu_vehicle::FmuVehicle;
use super::{Checker, check_with};
use crate::dynamics::{Integrator, VehicleModel};
use crate::profile::error::LoadError;
use crate::roles::{self, RoleId, RoleKind};
use crate::scenario::common::COMMON_COLUMNS;

/// The cue names `[fmu.cues]` takes, in [`crate::fmu::variables::CUES`]' order.
pub const CUE_NAMES: [&str; 6] = ["specific_force_x", "specific_force_y", "specific_force_z", "p", "q", "r"];

/// The most an FMU may hold unpacked, bytes: more is refused, never written out.
const MAX_UNPACKED_BYTES: u64 = 1 << 30;

/// The platform whose binary the bridge loads.
const PLATFORM: &str = "x86_64-linux";

/// Builds the model of a `kind = "fmu"` profile.
pub fn build(file: &str, text: &str, _: Integrator) -> Result<Box<dyn VehicleModel>, LoadError> {
    let plan = check_with(file, text, |checker, raw: &RawFmuVehicle| checker.build_fmu(file, raw))
        .map_err(LoadError::Invalid)?;
    let plan = plan.expect("a plan whenever no error was reported");
    let model = FmuVehicle::start(plan).map_err(|why| LoadError::Model { file: file.to_owned(), why })?;
    Ok(Box::new(model))
}

/// What a value is in the FMU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `fmi3Float64`.
    Float,
    /// `fmi3Boolean`.
    Boolean,
}

/// A role into an input variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    /// The variable's name (a fault names it).
    pub name: String,
    /// The role.
    pub role: RoleId,
    /// The variable's value reference.
    pub reference: u32,
    /// Float64 or Boolean.
    pub kind: Kind,
    /// `variable = role × factor + offset`.
    pub factor: f64,
    /// See `factor`.
    pub offset: f64,
}

/// Where an output variable's value goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The vehicle's quantity at this index.
    Quantity(usize),
    /// The state column at this index of [`COMMON_COLUMNS`].
    State(usize),
    /// The cue at this index of [`CUE_NAMES`].
    Cue(usize),
}

/// An output variable into the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// The variable's name (a fault names it).
    pub name: String,
    /// Its value reference.
    pub reference: u32,
    /// Float64 or Boolean.
    pub kind: Kind,
    /// Where it goes.
    pub target: Target,
    /// `value = variable × factor + offset`.
    pub factor: f64,
    /// See `factor`.
    pub offset: f64,
}

/// An `[[fmu.input]]`'s or `[[fmu.output]]`'s variable and the role (or quantity) named with
/// it, and the key that names the role.
struct Mapping<'a> {
    variable: &'a Spanned<String>,
    role: &'a Spanned<String>,
    role_key: &'a str,
}

/// A checked FMU vehicle, ready to instantiate.
#[derive(Debug)]
pub struct Plan {
    /// The FMU file, as faults name it.
    pub fmu: String,
    /// Its unpacked files (removed when the vehicle is dropped).
    pub unpacked: Unpacked,
    /// Its model description.
    pub description: ModelDescription,
    /// How its variables map onto the vehicle.
    pub bindings: Bindings,
    /// FMU steps per cycle.
    pub steps_per_cycle: u32,
    /// Gravity, m/s².
    pub gravity: f64,
}

/// How an FMU's variables map onto the vehicle's roles, quantities, state and cues.
#[derive(Debug, Default)]
pub struct Bindings {
    /// The inputs, in file order, then by name.
    pub inputs: Vec<Input>,
    /// The outputs.
    pub outputs: Vec<Output>,
    /// The quantities, in the order of [`Target::Quantity`]'s indices.
    pub quantities: Vec<RoleId>,
    /// Parameters' start values by value reference.
    pub parameters: Vec<(u32, f64)>,
}

/// A folder an FMU was unpacked into, removed when dropped.
#[derive(Debug)]
pub struct Unpacked(PathBuf);

impl Unpacked {
    /// The folder.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for Unpacked {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Unpacks `fmu` into a fresh folder of its own under the temporary directory.
fn unpack(fmu: &Path) -> Result<Unpacked, String> {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let name = format!("hilbridge-fmu-{}-{}", std::process::id(), NEXT.fetch_add(1, Ordering::Relaxed));
    let folder = Unpacked(std::env::temp_dir().join(name));
    let file = std::fs::File::open(fmu).map_err(|e| format!("cannot open {}: {e}", fmu.display()))?;
    let mut archive = zip::ZipArchive::new(file)
        .map_err(|e| format!("{} is not an FMU (a zip archive): {e}", fmu.display()))?;
    let mut total = 0u64;
    for index in 0..archive.len() {
        total += archive.by_index(index).map_err(|e| format!("{}: {e}", fmu.display()))?.size();
    }
    if total > MAX_UNPACKED_BYTES {
        return Err(format!(
            "{} unpacks to {total} bytes, more than 1 GiB (hint: is it an FMU?)",
            fmu.display()
        ));
    }
    archive.extract(folder.path()).map_err(|e| format!("cannot unpack {}: {e}", fmu.display()))?;
    Ok(folder)
}

/// The model description of an unpacked FMU: FMI 3.0 with co-simulation and a Linux x86-64
/// binary.
fn description(folder: &Path) -> Result<ModelDescription, String> {
    let path = folder.join("modelDescription.xml");
    let mut text = String::new();
    std::fs::File::open(&path)
        .and_then(|f| f.take(64 << 20).read_to_string(&mut text))
        .map_err(|e| format!("no readable modelDescription.xml: {e} (hint: is it an FMU?)"))?;
    if text.contains("fmiVersion=\"2.0\"") {
        return Err(
            "an FMI 2.0 FMU: the bridge loads FMI 3.0 co-simulation FMUs (hint: export it as FMI 3.0)".into(),
        );
    }
    let description = ModelDescription::from_path(&path).map_err(|e| format!("modelDescription.xml: {e}"))?;
    let Some(cs) = &description.coSimulation else {
        return Err("the FMU has no co-simulation interface (hint: export it for co-simulation)".into());
    };
    let binary = folder.join("binaries").join(PLATFORM).join(format!("{}.so", cs.modelIdentifier));
    if !binary.is_file() {
        let platforms: Vec<String> = std::fs::read_dir(folder.join("binaries"))
            .map(|dir| dir.filter_map(|e| Some(e.ok()?.file_name().to_string_lossy().into_owned())).collect())
            .unwrap_or_default();
        return Err(format!(
            "the FMU has no Linux x86-64 binary (binaries/{PLATFORM}/{}.so); it has: {} (hint: build it for {PLATFORM})",
            cs.modelIdentifier,
            if platforms.is_empty() { "none".to_owned() } else { platforms.join(", ") }
        ));
    }
    Ok(description)
}

fn kind_of(variable: &ModelVariable) -> Option<Kind> {
    match variable.variableType {
        VariableType::Float64 { .. } => Some(Kind::Float),
        VariableType::Boolean { .. } => Some(Kind::Boolean),
        _ => None,
    }
}

fn lowercase(causality: Causality) -> String {
    format!("{causality:?}").to_lowercase()
}

fn type_name(variable: &ModelVariable) -> &'static str {
    variable.variableType.name()
}

impl Checker<'_> {
    fn build_fmu(&mut self, file: &str, raw: &RawFmuVehicle) -> Option<Plan> {
        self.kind(&raw.kind, "fmu");
        let fmu = &raw.fmu;
        let path = Path::new(file).parent().unwrap_or(Path::new(".")).join(fmu.file.get_ref());
        let loaded = unpack(&path).and_then(|unpacked| Ok((description(unpacked.path())?, unpacked)));
        let (description, unpacked) = match loaded {
            Ok(loaded) => loaded,
            Err(why) => {
                self.report(fmu.file.span(), "fmu.file", why, None);
                return None;
            }
        };
        let mut bindings = Bindings::default();
        self.inputs(fmu, &description, &mut bindings);
        self.outputs(fmu, &description, &mut bindings);
        self.parameters(fmu, &description, &mut bindings);
        Some(Plan {
            fmu: path.display().to_string(),
            unpacked,
            description,
            bindings,
            steps_per_cycle: self.steps(fmu),
            gravity: fmu.gravity_m_s2.as_ref().map_or(9.80665, |g| self.positive(g, "fmu.gravity_m_s2")),
        })
    }

    fn steps(&mut self, fmu: &RawFmu) -> u32 {
        let Some(steps) = &fmu.steps_per_cycle else { return 1 };
        let n = *steps.get_ref();
        if !(1..=1000).contains(&n) {
            self.report(steps.span(), "fmu.steps_per_cycle", format!("{n} is not 1 to 1000"), None);
        }
        n.max(1)
    }

    /// The variable a key names, with the causality it must have; reported if absent or not.
    fn variable<'d>(
        &mut self,
        description: &'d ModelDescription,
        name: &Spanned<String>,
        key: &str,
        causality: Causality,
    ) -> Option<&'d ModelVariable> {
        let Some(variable) = description.modelVariables.iter().find(|v| &v.name == name.get_ref()) else {
            let names = description
                .modelVariables
                .iter()
                .filter(|v| v.causality == causality)
                .map(|v| v.name.as_str());
            let hint = format!("closest: {}", roles::closest_names(name.get_ref(), names).join(", "));
            self.report(
                name.span(),
                key,
                format!("the FMU has no variable '{}'", name.get_ref()),
                Some(hint),
            );
            return None;
        };
        if variable.causality != causality {
            let (wanted, is) = (lowercase(causality), lowercase(variable.causality));
            let article = if wanted.starts_with(['i', 'o']) { "an" } else { "a" };
            let message = format!("'{}' is not {article} {wanted} of the FMU but its {is}", variable.name);
            self.report(name.span(), key, message, None);
            return None;
        }
        Some(variable)
    }

    /// The role and the variable of an `[[fmu.input]]` (an input role, an input variable) or an
    /// `[[fmu.output]]` (a quantity or indicator, an output variable); each reported at its key
    /// if it is not one.
    fn mapping<'d>(
        &mut self,
        description: &'d ModelDescription,
        mapping: &Mapping,
        key: &str,
        causality: Causality,
    ) -> Option<(RoleId, &'d ModelVariable)> {
        let kinds: &[RoleKind] = if causality == Causality::Input {
            &[RoleKind::AnalogInput, RoleKind::DiscreteInput]
        } else {
            &[RoleKind::Quantity, RoleKind::Indicator]
        };
        let role = self.role(mapping.role, &format!("{key}.{}", mapping.role_key), kinds);
        let variable = self.variable(description, mapping.variable, &format!("{key}.variable"), causality);
        role.zip(variable)
    }

    fn inputs(&mut self, fmu: &RawFmu, description: &ModelDescription, plan: &mut Bindings) {
        for (index, spanned) in fmu.input.iter().enumerate() {
            let raw = spanned.get_ref();
            let key = format!("fmu.input[{index}]");
            let mapping = Mapping { variable: &raw.variable, role: &raw.role, role_key: "role" };
            if let Some((role, variable)) = self.mapping(description, &mapping, &key, Causality::Input) {
                let input = self.input(role, variable, raw.factor, raw.offset, spanned, &key);
                plan.inputs.extend(input);
            }
        }
        if fmu.map_by_name {
            for variable in description.modelVariables.iter().filter(|v| v.causality == Causality::Input) {
                let Some(role) = roles::find(&variable.name) else { continue };
                let input_kind = matches!(role.spec().kind, RoleKind::AnalogInput | RoleKind::DiscreteInput);
                let mapped = plan.inputs.iter().any(|i| i.reference == variable.valueReference);
                if input_kind && !mapped {
                    let key = "fmu.map_by_name";
                    plan.inputs.extend(self.input(role, variable, None, None, &Spanned::new(0..0, ()), key));
                }
            }
        }
    }

    fn input<T>(
        &mut self,
        role: RoleId,
        variable: &ModelVariable,
        factor: Option<f64>,
        offset: Option<f64>,
        at: &Spanned<T>,
        key: &str,
    ) -> Option<Input> {
        let kind = self.matching(variable, role, at, key)?;
        let (factor, offset) = self.scale(factor, offset, kind, at, key)?;
        Some(Input {
            name: variable.name.clone(),
            role,
            reference: variable.valueReference,
            kind,
            factor,
            offset,
        })
    }

    /// The FMU type of `variable` if it matches the role's (Float64 for an analog or a
    /// quantity, Boolean for a button or a lamp).
    fn matching<T>(
        &mut self,
        variable: &ModelVariable,
        role: RoleId,
        at: &Spanned<T>,
        key: &str,
    ) -> Option<Kind> {
        let wanted = match role.spec().kind {
            RoleKind::DiscreteInput | RoleKind::Indicator => Kind::Boolean,
            _ => Kind::Float,
        };
        if kind_of(variable) == Some(wanted) {
            return Some(wanted);
        }
        let message = format!(
            "'{}' is {} but {role} takes {}",
            variable.name,
            type_name(variable),
            if wanted == Kind::Boolean { "a Boolean" } else { "a Float64" }
        );
        self.report(at.span(), key, message, Some("map a variable of the role's type".into()));
        None
    }

    fn scale<T>(
        &mut self,
        factor: Option<f64>,
        offset: Option<f64>,
        kind: Kind,
        at: &Spanned<T>,
        key: &str,
    ) -> Option<(f64, f64)> {
        let (f, o) = (factor.unwrap_or(1.0), offset.unwrap_or(0.0));
        if kind == Kind::Boolean && (factor.is_some() || offset.is_some()) {
            self.report(at.span(), key, "a Boolean takes no factor or offset", None);
            return None;
        }
        if !(f.is_finite() && f != 0.0 && o.is_finite()) {
            self.report(
                at.span(),
                key,
                format!("factor {f} and offset {o} must be finite, the factor not 0"),
                None,
            );
            return None;
        }
        Some((f, o))
    }

    fn role(&mut self, name: &Spanned<String>, key: &str, kinds: &[RoleKind]) -> Option<RoleId> {
        let found = roles::find(name.get_ref()).filter(|role| kinds.contains(&role.spec().kind));
        if found.is_none() {
            let names = roles::ROLES.iter().filter(|r| kinds.contains(&r.kind)).map(|r| r.name);
            let hint = format!("closest: {}", roles::closest_names(name.get_ref(), names).join(", "));
            let what =
                if kinds.contains(&RoleKind::Quantity) { "quantity or indicator" } else { "input role" };
            self.report(name.span(), key, format!("'{}' is no {what}", name.get_ref()), Some(hint));
        }
        found
    }

    fn outputs(&mut self, fmu: &RawFmu, description: &ModelDescription, plan: &mut Bindings) {
        for (index, spanned) in fmu.output.iter().enumerate() {
            let raw = spanned.get_ref();
            let key = format!("fmu.output[{index}]");
            let mapping = Mapping { variable: &raw.variable, role: &raw.quantity, role_key: "quantity" };
            if let Some((role, variable)) = self.mapping(description, &mapping, &key, Causality::Output) {
                self.quantity(plan, role, variable, raw.factor, raw.offset, spanned, &key);
            }
        }
        self.named_outputs(
            &fmu.state,
            &COMMON_COLUMNS.map(|(name, _)| name),
            "fmu.state",
            description,
            plan,
            Target::State,
        );
        self.named_outputs(&fmu.cues, &CUE_NAMES, "fmu.cues", description, plan, Target::Cue);
        if fmu.map_by_name {
            self.outputs_by_name(description, plan);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn quantity<T>(
        &mut self,
        plan: &mut Bindings,
        role: RoleId,
        variable: &ModelVariable,
        factor: Option<f64>,
        offset: Option<f64>,
        at: &Spanned<T>,
        key: &str,
    ) {
        let Some(kind) = self.matching(variable, role, at, key) else { return };
        let Some((factor, offset)) = self.scale(factor, offset, kind, at, key) else { return };
        if plan.quantities.contains(&role) {
            self.report(at.span(), key, format!("{role} is given twice"), None);
            return;
        }
        plan.quantities.push(role);
        let target = Target::Quantity(plan.quantities.len() - 1);
        let reference = variable.valueReference;
        plan.outputs.push(Output { name: variable.name.clone(), reference, kind, target, factor, offset });
    }

    fn named_outputs(
        &mut self,
        table: &std::collections::BTreeMap<String, Spanned<String>>,
        names: &[&str],
        key: &str,
        description: &ModelDescription,
        plan: &mut Bindings,
        target: fn(usize) -> Target,
    ) {
        for (column, variable_name) in table {
            let key = format!("{key}.{column}");
            let Some(index) = names.iter().position(|n| n == column) else {
                let hint = format!("one of {}", names.join(", "));
                self.report(variable_name.span(), key, format!("no such column '{column}'"), Some(hint));
                continue;
            };
            let Some(variable) = self.variable(description, variable_name, &key, Causality::Output) else {
                continue;
            };
            if kind_of(variable) != Some(Kind::Float) {
                let message = format!("'{}' is {}, not a Float64", variable.name, type_name(variable));
                self.report(variable_name.span(), key, message, None);
                continue;
            }
            let reference = variable.valueReference;
            let output = Output {
                name: variable.name.clone(),
                reference,
                kind: Kind::Float,
                target: target(index),
                factor: 1.0,
                offset: 0.0,
            };
            plan.outputs.push(output);
        }
    }

    /// Every output named as a quantity, a state column or `cue.NAME`, not mapped already.
    fn outputs_by_name(&mut self, description: &ModelDescription, plan: &mut Bindings) {
        for variable in description.modelVariables.iter().filter(|v| v.causality == Causality::Output) {
            if plan.outputs.iter().any(|o| o.reference == variable.valueReference) {
                continue;
            }
            let name = variable.name.as_str();
            let state = COMMON_COLUMNS.iter().position(|(n, _)| *n == name).map(Target::State);
            let cue = name
                .strip_prefix("cue.")
                .and_then(|c| CUE_NAMES.iter().position(|n| *n == c))
                .map(Target::Cue);
            let here = Spanned::new(0..0, ());
            match (state.or(cue), roles::find(name)) {
                (Some(target), _) if kind_of(variable) == Some(Kind::Float) => {
                    let output = Output {
                        name: name.to_owned(),
                        reference: variable.valueReference,
                        kind: Kind::Float,
                        target,
                        factor: 1.0,
                        offset: 0.0,
                    };
                    plan.outputs.push(output);
                }
                (None, Some(role))
                    if matches!(role.spec().kind, RoleKind::Quantity | RoleKind::Indicator) =>
                {
                    self.quantity(plan, role, variable, None, None, &here, "fmu.map_by_name");
                }
                _ => {}
            }
        }
    }

    fn parameters(&mut self, fmu: &RawFmu, description: &ModelDescription, plan: &mut Bindings) {
        for (name, value) in &fmu.parameters {
            let key = format!("fmu.parameters.{name}");
            let named = Spanned::new(value.span(), name.clone());
            let Some(variable) = self.variable(description, &named, &key, Causality::Parameter) else {
                continue;
            };
            if kind_of(variable) != Some(Kind::Float) || !value.get_ref().is_finite() {
                let message = format!(
                    "'{name}' is {} and {} must be a finite Float64",
                    type_name(variable),
                    value.get_ref()
                );
                self.report(value.span(), key, message, None);
                continue;
            }
            plan.parameters.push((variable.valueReference, *value.get_ref()));
        }
    }
}
