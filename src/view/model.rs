//! A glTF 2.0 model turned into what the pilot's page draws: triangle lists in NED metres about
//! the model's place in the scene, one list for each material colour. The `gltf` crate reads
//! and validates the file; this module walks its default scene, applies each node's transform,
//! turns glTF's axes (+Y up, +Z forward, −X right) into north, east, down, scales it and turns
//! it to its heading, and refuses what the page could not draw (points and lines, a missing or
//! mistyped position, an index past the vertices, a non-finite coordinate) or would draw too
//! slowly (more than [`MAX_SCENE_TRIANGLES`] in the scene). Pure: the file's bytes and a reader
//! of the buffers it names come in; nothing here opens a file.

use std::sync::Arc;

use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;
use nalgebra::{Matrix4, Vector4};

/// The most triangles a scene's models may hold together: the page draws 50,000 in software
/// WebGL at 1280 × 720 within its 30 frames a second on two cores.
pub const MAX_SCENE_TRIANGLES: usize = 50_000;
/// The deepest node hierarchy read (a deeper one is refused, as is a loop of nodes).
const MAX_NODE_DEPTH: usize = 32;
/// The most nodes visited in a scene (a node used as its own child would otherwise never end).
const MAX_NODE_VISITS: usize = 10_000;
/// A material without a colour of its own: glTF's default base colour is white; a light grey
/// reads better against the water.
const DEFAULT_COLOUR_RGB: [f32; 3] = [0.7, 0.7, 0.7];

/// Where a model stands in the scene and how it is turned and sized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// The model's origin, north, east, down from the simulation's origin, m.
    pub position_ned_m: [f64; 3],
    /// The heading its front (glTF's +Z) faces, radians from north towards east.
    pub heading_rad: f64,
    /// Metres of the scene for one unit of the model.
    pub scale: f64,
}

/// One material's triangles.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MeshPart {
    /// Its base colour, linear RGB 0..1.
    pub colour_rgb: [f32; 3],
    /// Vertices, north, east, down m from the model's origin, three numbers each.
    pub positions_m: Vec<f32>,
    /// Each vertex's normal, a unit vector in NED: the area-weighted mean of its triangles'
    /// (a vertex the file shares between faces is shaded smooth across them, one it repeats
    /// is a sharp edge), so the page shades without derivatives.
    pub normals: Vec<f32>,
    /// Three vertex indices a triangle.
    pub indices: Vec<u32>,
}

impl MeshPart {
    /// Its triangles.
    pub fn triangles(&self) -> usize {
        self.indices.len() / 3
    }
}

/// A model as read from its file and placed in the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneModel {
    /// Its name in the profile.
    pub name: String,
    /// The file it came from, as the profile names it.
    pub file: String,
    /// Where it stands.
    pub placement: Placement,
    /// Its triangles (shared: a map's clones share one copy).
    pub parts: Arc<[MeshPart]>,
}

impl SceneModel {
    /// Its triangles, all parts.
    pub fn triangles(&self) -> usize {
        self.parts.iter().map(MeshPart::triangles).sum()
    }
}

impl serde::Serialize for SceneModel {
    /// A summary (a channel map's JSON does not carry the geometry; the station's scene does).
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut summary = serializer.serialize_struct("SceneModel", 6)?;
        summary.serialize_field("name", &self.name)?;
        summary.serialize_field("file", &self.file)?;
        summary.serialize_field("position_ned_m", &self.placement.position_ned_m)?;
        summary.serialize_field("heading_deg", &self.placement.heading_rad.to_degrees())?;
        summary.serialize_field("scale", &self.placement.scale)?;
        summary.serialize_field("triangles", &self.triangles())?;
        summary.end()
    }
}

/// Why a model cannot be drawn. `mesh` is the glTF mesh's index in its file.
#[derive(Debug, PartialEq)]
pub enum ModelError {
    /// The crate refused the file (not glTF 2.0, invalid, or an extension it does not read).
    Refused(String),
    /// A buffer it names could not be read.
    Buffer {
        /// The buffer's index.
        index: usize,
        /// Why.
        why: String,
    },
    /// A buffer is shorter than its declared length.
    ShortBuffer {
        /// The buffer's index.
        index: usize,
        /// Its declared `byteLength`.
        declared: usize,
        /// The bytes it has.
        actual: usize,
    },
    /// It has no scene to draw.
    NoScene,
    /// Its nodes nest deeper than [`MAX_NODE_DEPTH`] or visit more than [`MAX_NODE_VISITS`].
    Nodes,
    /// A primitive draws points or lines.
    NotTriangles {
        /// The mesh.
        mesh: usize,
        /// `points` or `lines`.
        mode: &'static str,
    },
    /// A primitive's positions are missing, mistyped or outside their buffer.
    Positions {
        /// The mesh.
        mesh: usize,
        /// What is wrong with them.
        why: &'static str,
    },
    /// A primitive's indices are not unsigned integers, or one points past the vertices.
    Indices {
        /// The mesh.
        mesh: usize,
        /// What is wrong with them.
        why: String,
    },
    /// A node's transform, or a vertex after it, is not finite.
    NotFinite {
        /// The mesh.
        mesh: usize,
    },
    /// The scene would hold more than [`MAX_SCENE_TRIANGLES`] triangles.
    TooLarge {
        /// The triangles the scene would have with this model's read so far.
        triangles: usize,
        /// The room the scene had left for it.
        room: usize,
    },
    /// No triangle is left to draw.
    Empty,
}

impl std::fmt::Display for ModelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModelError::Refused(why) => write!(f, "not a glTF 2.0 model the reader takes: {why}"),
            ModelError::Buffer { index, why } => write!(f, "its buffer {index} cannot be read: {why}"),
            ModelError::ShortBuffer { index, declared, actual } => {
                write!(f, "its buffer {index} holds {actual} bytes of the {declared} it declares")
            }
            ModelError::NoScene => f.write_str("it has no scene"),
            ModelError::Nodes => write!(
                f,
                "its nodes nest deeper than {MAX_NODE_DEPTH} or number more than {MAX_NODE_VISITS} (a node inside itself?)"
            ),
            ModelError::NotTriangles { mesh, mode } => {
                write!(f, "mesh {mesh} draws {mode}; the pilot's view draws triangles only")
            }
            ModelError::Positions { mesh, why } => write!(f, "mesh {mesh}: its positions {why}"),
            ModelError::Indices { mesh, why } => write!(f, "mesh {mesh}: {why}"),
            ModelError::NotFinite { mesh } => {
                write!(f, "mesh {mesh} has a coordinate that is not a finite number")
            }
            ModelError::TooLarge { triangles, room } => write!(
                f,
                "it has {triangles} triangles and the scene has room for {room} more (at most {MAX_SCENE_TRIANGLES} in all)"
            ),
            ModelError::Empty => f.write_str("it has no triangles to draw"),
        }
    }
}

impl std::error::Error for ModelError {}

/// glTF's axes (right-handed, +Y up, +Z forward, −X right) to north, east, down of a model
/// facing north: north = +Z, east = −X, down = −Y (a rotation, determinant +1).
fn gltf_to_ned() -> Matrix4<f64> {
    Matrix4::new(
        0.0, 0.0, 1.0, 0.0, //
        -1.0, 0.0, 0.0, 0.0, //
        0.0, -1.0, 0.0, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    )
}

/// The placement's turn and size: a model facing north turned to its heading about down.
fn placement_matrix(placement: &Placement) -> Matrix4<f64> {
    let (sin, cos) = placement.heading_rad.sin_cos();
    let s = placement.scale;
    let heading = Matrix4::new(
        cos * s,
        -sin * s,
        0.0,
        0.0, //
        sin * s,
        cos * s,
        0.0,
        0.0, //
        0.0,
        0.0,
        s,
        0.0, //
        0.0,
        0.0,
        0.0,
        1.0,
    );
    heading * gltf_to_ned()
}

/// Reads a model from its file's bytes (`.gltf` JSON or `.glb`), placed at `placement`, with
/// at most `room` triangles; `read_uri` gives the bytes of a buffer the file names by URI
/// (relative to the model's folder, or a `data:` URI).
pub fn read(
    bytes: &[u8],
    placement: &Placement,
    room: usize,
    read_uri: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
) -> Result<Vec<MeshPart>, ModelError> {
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| ModelError::Refused(e.to_string()))?;
    let buffers = buffers(&gltf, read_uri)?;
    let scene = gltf.default_scene().or_else(|| gltf.scenes().next()).ok_or(ModelError::NoScene)?;
    let mut walk = Walk { buffers: &buffers, parts: Vec::new(), triangles: 0, room, visits: 0 };
    let root = placement_matrix(placement);
    for node in scene.nodes() {
        walk.node(&node, &root, 0)?;
    }
    if walk.triangles == 0 {
        return Err(ModelError::Empty);
    }
    for part in &mut walk.parts {
        part.normals = vertex_normals(&part.positions_m, &part.indices);
    }
    Ok(walk.parts)
}

/// Every buffer's bytes, each at least as long as it says it is.
fn buffers(
    gltf: &gltf::Gltf,
    read_uri: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
) -> Result<Vec<Vec<u8>>, ModelError> {
    gltf.buffers()
        .map(|buffer| {
            let index = buffer.index();
            let bytes = match buffer.source() {
                gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| ModelError::Buffer {
                    index,
                    why: "it is the binary chunk of a .glb and this file has none".into(),
                })?,
                gltf::buffer::Source::Uri(uri) => match data_uri(uri) {
                    Some(decoded) => decoded,
                    None => read_uri(uri),
                }
                .map_err(|why| ModelError::Buffer { index, why })?,
            };
            if bytes.len() < buffer.length() {
                return Err(ModelError::ShortBuffer {
                    index,
                    declared: buffer.length(),
                    actual: bytes.len(),
                });
            }
            Ok(bytes)
        })
        .collect()
}

/// The bytes of a `data:` URI (base64, as glTF exporters write them); `None` for any other URI.
fn data_uri(uri: &str) -> Option<Result<Vec<u8>, String>> {
    use base64::Engine;
    let rest = uri.strip_prefix("data:")?;
    let Some((header, data)) = rest.split_once(',') else {
        return Some(Err("a data: URI without its comma".into()));
    };
    if !header.ends_with(";base64") {
        return Some(Err(format!("a data: URI that is not base64 ('{header}')")));
    }
    Some(
        base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| format!("its base64 is broken: {e}")),
    )
}

/// The walk down a scene's nodes, gathering triangles by colour.
struct Walk<'a> {
    buffers: &'a [Vec<u8>],
    parts: Vec<MeshPart>,
    triangles: usize,
    room: usize,
    visits: usize,
}

impl Walk<'_> {
    fn node(&mut self, node: &gltf::Node<'_>, parent: &Matrix4<f64>, depth: usize) -> Result<(), ModelError> {
        self.visits += 1;
        if depth > MAX_NODE_DEPTH || self.visits > MAX_NODE_VISITS {
            return Err(ModelError::Nodes);
        }
        let local = node.transform().matrix();
        let local = Matrix4::from_fn(|row, column| f64::from(local[column][row]));
        let transform = parent * local;
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                self.primitive(mesh.index(), &primitive, &transform)?;
            }
        }
        for child in node.children() {
            self.node(&child, &transform, depth + 1)?;
        }
        Ok(())
    }

    fn primitive(
        &mut self,
        mesh: usize,
        primitive: &gltf::Primitive<'_>,
        transform: &Matrix4<f64>,
    ) -> Result<(), ModelError> {
        let positions = self.positions(mesh, primitive, transform)?;
        let corners = self.corners(mesh, primitive, positions.len() / 3)?;
        let triangles = triangle_list(primitive.mode(), &corners)
            .map_err(|mode| ModelError::NotTriangles { mesh, mode })?;
        let count = triangles.len() / 3;
        if self.triangles + count > self.room {
            return Err(ModelError::TooLarge { triangles: self.triangles + count, room: self.room });
        }
        self.triangles += count;
        let colour = colour_of(primitive);
        let part = match self.parts.iter_mut().position(|p| p.colour_rgb == colour) {
            Some(at) => &mut self.parts[at],
            None => {
                self.parts.push(MeshPart {
                    colour_rgb: colour,
                    positions_m: Vec::new(),
                    normals: Vec::new(),
                    indices: Vec::new(),
                });
                self.parts.last_mut().expect("just pushed")
            }
        };
        let base = (part.positions_m.len() / 3) as u32;
        part.positions_m.extend(positions);
        part.indices.extend(triangles.iter().map(|i| base + i));
        Ok(())
    }

    /// The primitive's vertices, transformed into the scene, three numbers each.
    fn positions(
        &self,
        mesh: usize,
        primitive: &gltf::Primitive<'_>,
        transform: &Matrix4<f64>,
    ) -> Result<Vec<f32>, ModelError> {
        let accessor = primitive
            .get(&gltf::Semantic::Positions)
            .ok_or(ModelError::Positions { mesh, why: "are missing" })?;
        let wrong = accessor.dimensions() != Dimensions::Vec3
            || accessor.data_type() != DataType::F32
            || accessor.normalized();
        if wrong {
            return Err(ModelError::Positions { mesh, why: "are not three 32-bit floats a vertex" });
        }
        check_layout(&accessor).map_err(|why| ModelError::Positions { mesh, why })?;
        let reader = primitive.reader(|buffer| self.buffers.get(buffer.index()).map(Vec::as_slice));
        let read =
            reader.read_positions().ok_or(ModelError::Positions { mesh, why: "lie outside their buffer" })?;
        let mut out = Vec::with_capacity(accessor.count() * 3);
        for [x, y, z] in read {
            let placed = transform * Vector4::new(f64::from(x), f64::from(y), f64::from(z), 1.0);
            let vertex = [placed.x as f32, placed.y as f32, placed.z as f32];
            if !vertex.iter().all(|v| v.is_finite()) {
                return Err(ModelError::NotFinite { mesh });
            }
            out.extend(vertex);
        }
        Ok(out)
    }

    /// The primitive's vertex indices (`0..vertices` when it has none), each below `vertices`.
    fn corners(
        &self,
        mesh: usize,
        primitive: &gltf::Primitive<'_>,
        vertices: usize,
    ) -> Result<Vec<u32>, ModelError> {
        let Some(accessor) = primitive.indices() else {
            return Ok((0..vertices as u32).collect());
        };
        let unsigned = matches!(accessor.data_type(), DataType::U8 | DataType::U16 | DataType::U32);
        if accessor.dimensions() != Dimensions::Scalar || !unsigned {
            return Err(ModelError::Indices { mesh, why: "its indices are not unsigned integers".into() });
        }
        check_layout(&accessor)
            .map_err(|why| ModelError::Indices { mesh, why: format!("its indices {why}") })?;
        let reader = primitive.reader(|buffer| self.buffers.get(buffer.index()).map(Vec::as_slice));
        let read = reader.read_indices().ok_or_else(|| ModelError::Indices {
            mesh,
            why: "its indices lie outside their buffer".into(),
        })?;
        let indices: Vec<u32> = read.into_u32().collect();
        if let Some(bad) = indices.iter().find(|&&i| i as usize >= vertices) {
            return Err(ModelError::Indices {
                mesh,
                why: format!("index {bad} points past its {vertices} vertices"),
            });
        }
        Ok(indices)
    }
}

/// What the crate's reader assumes and does not check: at least one element, a stride no
/// shorter than an element, and no sparse storage (which this reader does not take).
fn check_layout(accessor: &gltf::Accessor<'_>) -> Result<(), &'static str> {
    if accessor.count() == 0 {
        return Err("are empty");
    }
    if accessor.sparse().is_some() {
        return Err(
            "are sparse, which the pilot's view does not read (hint: export without sparse accessors)",
        );
    }
    let stride = accessor.view().and_then(|view| view.stride());
    if stride.is_some_and(|stride| stride < accessor.size()) {
        return Err("have a byte stride shorter than one element");
    }
    Ok(())
}

/// Three indices a triangle from a primitive's corners, or the name of a mode that is no surface.
fn triangle_list(mode: Mode, corners: &[u32]) -> Result<Vec<u32>, &'static str> {
    match mode {
        Mode::Triangles => Ok(corners[..corners.len() / 3 * 3].to_vec()),
        Mode::TriangleStrip => Ok((2..corners.len())
            .flat_map(|i| {
                let (a, b) = if i % 2 == 0 { (i - 2, i - 1) } else { (i - 1, i - 2) };
                [corners[a], corners[b], corners[i]]
            })
            .collect()),
        Mode::TriangleFan => {
            Ok((2..corners.len()).flat_map(|i| [corners[0], corners[i - 1], corners[i]]).collect())
        }
        Mode::Points => Err("points"),
        Mode::Lines | Mode::LineLoop | Mode::LineStrip => Err("lines"),
    }
}

/// Each vertex's normal: the sum of its triangles' cross products (their normals weighted by
/// their areas), made a unit vector; a vertex of degenerate triangles only points down.
fn vertex_normals(positions: &[f32], indices: &[u32]) -> Vec<f32> {
    let vertex = |i: u32| {
        let at = i as usize * 3;
        nalgebra::Vector3::new(positions[at], positions[at + 1], positions[at + 2])
    };
    let mut sums = vec![nalgebra::Vector3::<f32>::zeros(); positions.len() / 3];
    for triangle in indices.chunks_exact(3) {
        let [a, b, c] = [triangle[0], triangle[1], triangle[2]];
        let face = (vertex(b) - vertex(a)).cross(&(vertex(c) - vertex(a)));
        for i in [a, b, c] {
            sums[i as usize] += face;
        }
    }
    sums.iter()
        .flat_map(|sum| {
            let normal = sum.try_normalize(1e-12).unwrap_or_else(nalgebra::Vector3::z);
            [normal.x, normal.y, normal.z]
        })
        .collect()
}

/// A primitive's base colour, or the default's.
fn colour_of(primitive: &gltf::Primitive<'_>) -> [f32; 3] {
    let material = primitive.material();
    if material.index().is_none() {
        return DEFAULT_COLOUR_RGB;
    }
    let [r, g, b, _] = material.pbr_metallic_roughness().base_color_factor();
    [r, g, b].map(|c| if c.is_finite() { c.clamp(0.0, 1.0) } else { 0.0 })
}

#[cfg(test)]
mod tests;
