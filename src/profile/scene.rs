//! Stage two of a channel map's `[[view.model]]` tables: each model's placement checked, its
//! glTF file read relative to the profile's folder (a shipped profile's from the binary when
//! it runs away from its checkout) and turned into triangles by [`crate::view::model`], the
//! scene's triangles bounded; a file that cannot be read, that the glTF reader refuses or that
//! is too large is an error at its `file` key.

use std::path::{Path, PathBuf};

use toml::Spanned;

use super::compile::Compiler;
use super::raw::RawModel;
use crate::view::model::{self, MAX_SCENE_TRIANGLES, Placement, SceneModel};

/// The largest scale a model may be given (a millimetre model up to a kilometre), either way.
const SCALE_BOUNDS: (f64, f64) = (1e-3, 1e3);

impl Compiler<'_> {
    /// The `[[view.model]]` tables, read and placed.
    pub(super) fn compile_models(&mut self, raw: &[Spanned<RawModel>]) -> Vec<SceneModel> {
        let folder = self.folder().to_path_buf();
        let mut models: Vec<SceneModel> = Vec::new();
        let mut names: Vec<String> = Vec::new();
        for (index, entry) in raw.iter().enumerate() {
            let entry = entry.get_ref();
            let key = format!("view.model[{index}]");
            let placement = self.placement(entry, &key);
            let name =
                entry.name.as_ref().map_or_else(|| stem(entry.file.get_ref()), |n| n.get_ref().clone());
            if let Some(named) = &entry.name
                && let Some(first) = names.iter().position(|n| n == named.get_ref())
            {
                let message = format!("'{name}' is the name of view.model[{first}] too");
                self.report(
                    named.span(),
                    format!("{key}.name"),
                    message,
                    Some("give each model its own name".into()),
                );
            }
            names.push(name.clone());
            let room = MAX_SCENE_TRIANGLES - models.iter().map(SceneModel::triangles).sum::<usize>();
            let path = folder.join(entry.file.get_ref());
            match read_model(&path, &placement, room) {
                Ok(parts) => models.push(SceneModel {
                    name,
                    file: entry.file.get_ref().clone(),
                    placement,
                    parts: parts.into(),
                }),
                Err(why) => {
                    let hint = match why {
                        ReadError::Model(model::ModelError::TooLarge { .. }) => {
                            "a simpler model (fewer triangles), or fewer models in the scene"
                        }
                        _ => "a glTF 2.0 file (.gltf or .glb), its path relative to the profile's folder",
                    };
                    self.report(entry.file.span(), format!("{key}.file"), why.to_string(), Some(hint.into()));
                }
            }
        }
        models
    }

    fn placement(&mut self, entry: &RawModel, key: &str) -> Placement {
        let mut placement = Placement { position_ned_m: [0.0; 3], heading_rad: 0.0, scale: 1.0 };
        if let Some(position) = &entry.position_ned_m {
            placement.position_ned_m = self.finite_vector(position, &format!("{key}.position_ned_m")).into();
        }
        if let Some(heading) = &entry.heading_deg {
            self.check_within(heading, &format!("{key}.heading_deg"), -360.0..=360.0, "degrees from north");
            placement.heading_rad = heading.get_ref().to_radians();
        }
        if let Some(scale) = &entry.scale {
            let (low, high) = SCALE_BOUNDS;
            self.check_within(scale, &format!("{key}.scale"), low..=high, "metres for one unit of the model");
            placement.scale = *scale.get_ref();
        }
        placement
    }
}

/// Why a model's file gave no triangles.
#[derive(Debug)]
enum ReadError {
    Io(std::io::Error),
    Model(model::ModelError),
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadError::Io(error) => {
                write!(f, "cannot read it: {}", crate::text::lowercase_first(&error.to_string()))
            }
            ReadError::Model(error) => error.fmt(f),
        }
    }
}

/// A model's file read and turned into triangles; the buffers it names by a relative URI are
/// read from beside it.
fn read_model(path: &Path, placement: &Placement, room: usize) -> Result<Vec<model::MeshPart>, ReadError> {
    let bytes = super::read_bounded_or_shipped(path).map_err(ReadError::Io)?;
    let beside = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let mut read_uri = |uri: &str| buffer_beside(&beside, uri);
    model::read(&bytes, placement, room, &mut read_uri).map_err(ReadError::Model)
}

/// A buffer named by a relative URI (percent-encoded, as glTF's URIs are) beside the model.
fn buffer_beside(folder: &Path, uri: &str) -> Result<Vec<u8>, String> {
    let decoded = percent_encoding::percent_decode_str(uri)
        .decode_utf8()
        .map_err(|_| format!("'{uri}' is not UTF-8 once decoded"))?;
    let relative = PathBuf::from(decoded.as_ref());
    if uri.contains(':') || relative.is_absolute() {
        return Err(format!(
            "'{uri}' is not a path relative to the model (only those and data: URIs are read)"
        ));
    }
    let path = folder.join(relative);
    super::read_bounded_or_shipped(&path)
        .map_err(|error| format!("{}: {}", path.display(), crate::text::lowercase_first(&error.to_string())))
}

/// A file's stem, the default name of its model.
fn stem(file: &str) -> String {
    Path::new(file).file_stem().map_or_else(|| file.to_owned(), |s| s.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::ChannelMap;

    fn repo(path: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
    }

    #[test]
    fn the_shipped_jacket_stands_on_the_sub300_consoles_bottom_in_two_colours() {
        let map = ChannelMap::load(&repo("hw-profiles/sub300-console.toml")).unwrap();
        let [jacket] = map.view.models.as_slice() else { panic!("{:?}", map.view.models) };
        assert_eq!((jacket.name.as_str(), jacket.triangles()), ("jacket", 544));
        assert_eq!(jacket.placement.position_ned_m, [10.0, 20.0, 60.0]);
        let [legs, braces] = &jacket.parts[..] else { panic!("two materials") };
        assert_eq!(legs.colour_rgb, [0.70, 0.18, 0.12]);
        assert_eq!((legs.triangles(), braces.triangles()), (64, 480));
        let corner = |part: &model::MeshPart, f: fn(f32, f32) -> f32, axis: usize| {
            part.positions_m.chunks(3).map(|v| v[axis]).fold(part.positions_m[axis], f)
        };
        // The legs: a 20 m square on the bottom (0.6 m tubes), up to the surface 60 m above.
        assert!(
            (corner(legs, f32::max, 0) - 10.6).abs() < 0.01
                && (corner(legs, f32::min, 1) + 10.6).abs() < 0.01
        );
        assert!((corner(legs, f32::min, 2) + 60.06).abs() < 0.01, "the top is 60 m up (down negative)");
        assert!(corner(legs, f32::max, 2).abs() < 0.1, "the base is on the bottom");
    }

    #[test]
    fn a_buffer_beside_the_model_is_read_by_its_percent_encoded_name_and_nothing_outside_is() {
        let dir = std::env::temp_dir().join(format!("hilbridge-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("a b.bin"), b"bytes").unwrap();
        assert_eq!(buffer_beside(&dir, "a%20b.bin"), Ok(b"bytes".to_vec()));
        assert!(
            buffer_beside(&dir, "missing.bin")
                .unwrap_err()
                .ends_with("missing.bin: no such file or directory (os error 2)")
        );
        for outside in ["/etc/passwd", "file:///etc/passwd", "https://example.com/a.bin"] {
            let refused = buffer_beside(&dir, outside).unwrap_err();
            assert!(refused.contains("is not a path relative to the model"), "{outside}: {refused}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_model_is_read_from_the_binary_when_its_shipped_profile_is_not_on_disk() {
        // The repository path from a folder with no checkout in it (as a shipped profile's
        // folder joined with its model's path is, run from anywhere).
        let away = Path::new("no-checkout-here/../hw-profiles/scenes/jacket.gltf");
        assert!(std::fs::metadata(away).is_err(), "not on disk");
        let placement = Placement { position_ned_m: [0.0; 3], heading_rad: 0.0, scale: 1.0 };
        let parts = read_model(away, &placement, MAX_SCENE_TRIANGLES).unwrap();
        assert_eq!(parts.iter().map(model::MeshPart::triangles).sum::<usize>(), 544);
    }
}
