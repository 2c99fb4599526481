//! The registry of vehicle kinds: every vehicle profile names its kind (`kind = "utnrs"`), and
//! this table says which loader reads it, which model it builds and which console profile flies
//! it by default. Adding a vehicle is one line here, its own module and its profile.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::dynamics::{Integrator, VehicleModel};
use crate::profile::error::{LoadError, ProfileErrors, Source};

/// Builds a vehicle model from a profile's text (`file` names it in errors); the integrator is
/// the one `--integrator` chose, for the vehicles that offer a choice.
pub type Build =
    fn(file: &str, text: &str, integrator: Integrator) -> Result<Box<dyn VehicleModel>, VehicleError>;

/// One kind of vehicle the bridge can simulate.
#[derive(Clone, Copy, Debug)]
pub struct VehicleKind {
    /// The `kind` key's value, and the name `--vehicle` takes for the shipped profile
    /// `hw-profiles/vehicles/NAME.toml`.
    pub name: &'static str,
    /// What it is.
    pub description: &'static str,
    /// The console profile that flies it by default (repository-relative).
    pub console: &'static str,
    /// Its shipped profile (repository-relative), if it has one (an FMU vehicle's profile is
    /// the team's own).
    pub profile: Option<&'static str>,
    /// Builds its model.
    pub build: Build,
}

/// The UTNRS cab's profile, which the UTNRS and the standard-equations vehicles fly from.
pub const UTNRS_CAB: &str = "hw-profiles/utnrs-cab.toml";

/// The SUB 300's console profile, which the SUB 300 and the BlueROV2 fly from.
pub const SUB300_CONSOLE: &str = "hw-profiles/sub300-console.toml";

/// Every vehicle kind, by its `kind` key.
pub const KINDS: &[VehicleKind] = &[
    VehicleKind {
        name: "utnrs",
        description: "the UTNRS deep submersible of seeds 000/001 (the Fossen model, RK4 or AB2)",
        console: UTNRS_CAB,
        profile: Some("hw-profiles/vehicles/utnrs.toml"),
        build: super::build_utnrs,
    },
    VehicleKind {
        name: "sub300",
        description: "the TNO SUB 300 ROV of seed 002 (five four-quadrant thrusters, holds)",
        console: SUB300_CONSOLE,
        profile: Some("hw-profiles/vehicles/sub300.toml"),
        build: super::rov::build,
    },
    VehicleKind {
        name: "bluerov2",
        description: "the BlueROV2 Heavy of von Benzon et al. 2022 (eight T200 thrusters), on the SUB 300 console",
        console: SUB300_CONSOLE,
        profile: Some("hw-profiles/vehicles/bluerov2.toml"),
        build: super::bluerov2::build,
    },
    VehicleKind {
        name: "standard_equations",
        description: "a coefficient-based model of the standard submarine equations (NSRDC 2510), e.g. the NPS AUV II, on the UTNRS cab",
        console: UTNRS_CAB,
        profile: Some("hw-profiles/vehicles/npsauv.toml"),
        build: super::standard::build,
    },
    VehicleKind {
        name: "fmu",
        description: "a team's own vehicle model as an FMI 3.0 co-simulation FMU, its variables mapped onto the cab's roles (on the UTNRS cab unless --profile says otherwise)",
        console: UTNRS_CAB,
        profile: None,
        build: super::fmu::build,
    },
];

/// A vehicle profile that does not give a model: unreadable, invalid, or a model that cannot be
/// built ([`LoadError::Model`]).
pub type VehicleError = LoadError;

/// The `kind` key alone, read before the kind's own mirror reads the whole file.
#[derive(Deserialize)]
struct KindOnly {
    kind: Option<Spanned<String>>,
}

/// The names of every kind, for hints.
pub fn kind_names() -> Vec<&'static str> {
    KINDS.iter().map(|k| k.name).collect()
}

/// The kind a profile's text names; a missing or unknown kind is an error naming its line.
pub fn kind_of(file: &str, text: &str) -> Result<&'static VehicleKind, ProfileErrors> {
    let source = Source { file, text };
    let raw: KindOnly = toml::from_str(text).map_err(|e| ProfileErrors(vec![source.syntax_error(&e)]))?;
    let names = kind_names().join(", ");
    let Some(kind) = raw.kind else {
        let hint = format!("add kind = \"NAME\" at the top, one of {names}");
        let message = "no `kind` key: which vehicle model reads this profile?".to_owned();
        return Err(ProfileErrors(vec![source.error(&(0..0), "kind".into(), message, Some(hint))]));
    };
    KINDS.iter().find(|k| k.name == kind.get_ref()).ok_or_else(|| {
        let closest = crate::roles::closest_names(kind.get_ref(), KINDS.iter().map(|k| k.name));
        let hint = format!("known kinds: {names}; closest: {}", closest.join(", "));
        ProfileErrors(vec![source.error(
            &kind.span(),
            "kind".into(),
            "unknown vehicle kind".into(),
            Some(hint),
        )])
    })
}

/// Reads a vehicle profile and builds its model, by the kind it names.
pub fn load(path: &Path, integrator: Integrator) -> Result<Box<dyn VehicleModel>, VehicleError> {
    let (file, text) = super::read(path)?;
    build(&file, &text, integrator)
}

/// Builds the model of a vehicle profile's text, by the kind it names; `file` names it in errors.
pub fn build(file: &str, text: &str, integrator: Integrator) -> Result<Box<dyn VehicleModel>, VehicleError> {
    let kind = kind_of(file, text).map_err(LoadError::Invalid)?;
    (kind.build)(file, text, integrator)
}

/// The registered kind of that name (a model's [`VehicleModel::kind`]).
pub fn kind(name: &str) -> &'static VehicleKind {
    KINDS.iter().find(|k| k.name == name).expect("every model names a registered kind")
}

/// True when vehicles of `kind` fly from the SUB 300 console (its roles and displays).
pub fn flies_from_sub300_console(kind: &VehicleKind) -> bool {
    kind.console == SUB300_CONSOLE
}

/// A shipped vehicle's profile by its name (`utnrs`, `sub300`, `bluerov2`, `npsauv`: a bare word,
/// no `/` and no extension, names `hw-profiles/vehicles/NAME.toml`), or the path given.
pub fn profile_path(name_or_path: &str) -> PathBuf {
    let bare = !name_or_path.is_empty() && !name_or_path.contains(['/', '.', '\\']);
    if bare {
        PathBuf::from(format!("hw-profiles/vehicles/{name_or_path}.toml"))
    } else {
        PathBuf::from(name_or_path)
    }
}

/// Checks that a kind's own loader reads a profile of its kind: `kind` is the mirror's value.
pub(super) fn expect_kind(
    source: &Source<'_>,
    kind: &Option<Spanned<String>>,
    expected: &str,
) -> Option<crate::profile::error::ProfileError> {
    let hint = Some(format!("kind = \"{expected}\""));
    match kind {
        None => Some(source.error(&(0..0), "kind".into(), "no `kind` key".into(), hint)),
        Some(kind) if kind.get_ref() != expected => Some(source.error(
            &kind.span(),
            "kind".into(),
            format!("this loader reads `{expected}` profiles"),
            hint,
        )),
        Some(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kind's shipped vehicle, repositioned with way on: there, level, moving ahead at
    /// that speed and nothing else; the standard equations' shaft at its cruise rpm scaled.
    #[test]
    fn every_kind_starts_where_and_as_fast_as_a_reposition_says() {
        let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
        let eta = [120.0, -30.0, 40.0, 0.0, 0.0, 1.0];
        for (kind, profile) in KINDS.iter().filter_map(|k| Some((k, k.profile?))) {
            let mut model = load(&repo.join(profile), Integrator::default()).unwrap();
            model.set_start(&eta, 1.25);
            let state = model.recorded_state();
            assert_eq!(state.eta.as_slice(), eta, "{}", kind.name);
            assert_eq!(state.nu.as_slice(), [1.25, 0.0, 0.0, 0.0, 0.0, 0.0], "{}", kind.name);
            model.set_start(&eta, 0.0);
            assert_eq!(model.recorded_state().nu.norm(), 0.0, "{}: at rest", kind.name);
        }
    }
}
