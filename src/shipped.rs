//! The profiles shipped in `hw-profiles/`, embedded in the binary, so an installed `hilbridge`
//! runs its own quick start from any directory.
//!
//! Two ways in: a bare name (`utnrs`, `sub300-console`, `main-ballast-dive`) resolves to a
//! shipped file's repository path ([`channel_map_path`], [`scenario_path`], and the vehicle
//! registry's `profile_path`); and [`text`] gives the embedded copy of a repository path when
//! no such file is on disk (the config reader falls back to it). A file on disk always wins,
//! so a checkout's edited profiles are the ones read there.

use std::path::{Component, Path, PathBuf};

/// One shipped file: its repository path and its text.
#[derive(Clone, Copy, Debug)]
pub struct ShippedFile {
    /// The path in the repository (`hw-profiles/vehicles/utnrs.toml`).
    pub path: &'static str,
    /// Its text, as built into the binary.
    pub text: &'static str,
}

macro_rules! shipped {
    ($($path:literal),* $(,)?) => {
        &[$(ShippedFile { path: $path, text: include_str!(concat!("../", $path)) }),*]
    };
}

/// Every shipped profile: console channel maps, vehicles, scenarios, lesson plans, and the
/// scene models the maps name.
pub const FILES: &[ShippedFile] = shipped![
    "hw-profiles/utnrs-cab.toml",
    "hw-profiles/sub300-console.toml",
    "hw-profiles/utnrs-canopen.toml",
    "hw-profiles/utnrs-motion-base.toml",
    "hw-profiles/vehicles/utnrs.toml",
    "hw-profiles/vehicles/sub300.toml",
    "hw-profiles/vehicles/bluerov2.toml",
    "hw-profiles/vehicles/npsauv.toml",
    "hw-profiles/scenarios/acceleration.toml",
    "hw-profiles/scenarios/bluerov2-heading-change.toml",
    "hw-profiles/scenarios/bluerov2-surge-wrench.toml",
    "hw-profiles/scenarios/drop-weight-ascent.toml",
    "hw-profiles/scenarios/heave-wrench.toml",
    "hw-profiles/scenarios/main-ballast-dive.toml",
    "hw-profiles/scenarios/meander.toml",
    "hw-profiles/scenarios/mercury-trim-pitch.toml",
    "hw-profiles/scenarios/npsauv-stern-step.toml",
    "hw-profiles/scenarios/npsauv-turn.toml",
    "hw-profiles/scenarios/steady-turn.toml",
    "hw-profiles/scenarios/sub300-depth-change.toml",
    "hw-profiles/scenarios/sub300-heading-change.toml",
    "hw-profiles/scenarios/sub300-station-keeping.toml",
    "hw-profiles/lessons/sub300-thruster-failure.toml",
    "hw-profiles/lessons/utnrs-emergencies.toml",
    "hw-profiles/lessons/utnrs-meander.toml",
    "hw-profiles/scenes/jacket.gltf",
];

/// The embedded text of a shipped file's repository path (`./` and `..` taken lexically, so a
/// scenario's `vehicle = "../vehicles/utnrs.toml"` finds it); `None` for any other path.
pub fn text(path: &Path) -> Option<&'static str> {
    let wanted = lexical(path)?;
    FILES.iter().find(|file| Path::new(file.path) == wanted).map(|file| file.text)
}

/// A relative path with `.` and `..` resolved without the file system; `None` when it is
/// absolute or climbs above its start.
fn lexical(path: &Path) -> Option<PathBuf> {
    let mut parts: Vec<&std::ffi::OsStr> = Vec::new();
    for component in path.components() {
        match component {
            Component::Normal(part) => parts.push(part),
            Component::CurDir => {}
            Component::ParentDir => {
                parts.pop()?;
            }
            Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    Some(parts.iter().collect())
}

/// True when `text` is a bare name (no `/`, `\` or `.`), not a path.
pub fn is_bare_name(text: &str) -> bool {
    !text.is_empty() && !text.contains(['/', '.', '\\'])
}

/// The console channel maps by name: the file stem, or a vehicle kind's name for the console it
/// flies from (`utnrs` → `utnrs-cab`, `sub300` and `bluerov2` → `sub300-console`).
pub fn channel_map_path(name_or_path: &str) -> PathBuf {
    if !is_bare_name(name_or_path) {
        return PathBuf::from(name_or_path);
    }
    let own = format!("hw-profiles/{name_or_path}.toml");
    if FILES.iter().any(|file| file.path == own) {
        return PathBuf::from(own);
    }
    let vehicle = crate::vehicle::registry::profile_path(name_or_path);
    match crate::vehicle::registry::KINDS
        .iter()
        .find(|kind| kind.profile.is_some_and(|p| Path::new(p) == vehicle))
    {
        Some(kind) => PathBuf::from(kind.console),
        None => PathBuf::from(name_or_path),
    }
}

/// A shipped scenario by name (`main-ballast-dive`), or the path given.
pub fn scenario_path(name_or_path: &str) -> PathBuf {
    if is_bare_name(name_or_path) {
        PathBuf::from(format!("hw-profiles/scenarios/{name_or_path}.toml"))
    } else {
        PathBuf::from(name_or_path)
    }
}

/// The shipped names of one folder (`vehicles`, `scenarios`, or `""` for the consoles), for
/// hints.
pub fn names_in(folder: &str) -> Vec<&'static str> {
    FILES
        .iter()
        .filter_map(|file| {
            let rest = file.path.strip_prefix("hw-profiles/")?;
            let (dir, name) = rest.rsplit_once('/').unwrap_or(("", rest));
            (dir == folder).then(|| name.trim_end_matches(".toml"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_profile_in_hw_profiles_is_shipped_with_its_text() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut on_disk = Vec::new();
        let folders = [
            "hw-profiles",
            "hw-profiles/vehicles",
            "hw-profiles/scenarios",
            "hw-profiles/lessons",
            "hw-profiles/scenes",
        ];
        for dir in folders {
            for entry in std::fs::read_dir(root.join(dir)).unwrap() {
                let name = entry.unwrap().file_name().into_string().unwrap();
                if name.ends_with(".toml") || name.ends_with(".gltf") {
                    on_disk.push(format!("{dir}/{name}"));
                }
            }
        }
        on_disk.sort();
        let mut shipped: Vec<String> = FILES.iter().map(|f| f.path.to_owned()).collect();
        shipped.sort();
        assert_eq!(shipped, on_disk);
        for file in FILES {
            assert_eq!(std::fs::read_to_string(root.join(file.path)).unwrap(), file.text, "{}", file.path);
        }
    }

    #[test]
    fn repository_paths_resolve_lexically() {
        assert!(text(Path::new("hw-profiles/scenarios/../vehicles/utnrs.toml")).is_some());
        assert!(text(Path::new("./hw-profiles/utnrs-cab.toml")).is_some());
        assert!(text(Path::new("/hw-profiles/utnrs-cab.toml")).is_none());
        assert!(text(Path::new("../hw-profiles/utnrs-cab.toml")).is_none());
        assert!(text(Path::new("hw-profiles/nosuch.toml")).is_none());
    }

    #[test]
    fn names_resolve_to_shipped_paths() {
        assert_eq!(channel_map_path("utnrs-cab"), Path::new("hw-profiles/utnrs-cab.toml"));
        assert_eq!(channel_map_path("sub300"), Path::new("hw-profiles/sub300-console.toml"));
        assert_eq!(channel_map_path("bluerov2"), Path::new("hw-profiles/sub300-console.toml"));
        assert_eq!(channel_map_path("npsauv"), Path::new("hw-profiles/utnrs-cab.toml"));
        assert_eq!(channel_map_path("my.toml"), Path::new("my.toml"));
        assert_eq!(scenario_path("meander"), Path::new("hw-profiles/scenarios/meander.toml"));
        assert_eq!(names_in("vehicles"), ["utnrs", "sub300", "bluerov2", "npsauv"]);
        assert_eq!(names_in(""), ["utnrs-cab", "sub300-console", "utnrs-canopen", "utnrs-motion-base"]);
        assert_eq!(channel_map_path("utnrs-canopen"), Path::new("hw-profiles/utnrs-canopen.toml"));
    }
}
