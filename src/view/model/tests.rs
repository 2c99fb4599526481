//! The glTF reader against models written here byte by byte: glTF's axes to NED, the
//! placement, the node transforms, strips and fans, colours, and every refusal (none a panic).

use base64::Engine;
use serde_json::{Value, json};

use super::*;

const AT_ORIGIN: Placement = Placement { position_ned_m: [0.0; 3], heading_rad: 0.0, scale: 1.0 };

/// A buffer's bytes as a `data:` URI.
fn data(bytes: &[u8]) -> String {
    format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

fn floats(values: &[[f32; 3]]) -> Vec<u8> {
    values.iter().flatten().flat_map(|v| v.to_le_bytes()).collect()
}

/// A one-mesh model: `positions` (and, when given, u16 `indices` after them) in one buffer,
/// drawn with `mode`, under one node with the given extra node keys.
fn model(positions: &[[f32; 3]], indices: Option<&[u16]>, mode: u32, node: Value) -> Value {
    let mut bytes = floats(positions);
    let position_bytes = bytes.len();
    let mut primitive = json!({ "attributes": { "POSITION": 0 }, "mode": mode });
    let mut views = vec![json!({ "buffer": 0, "byteOffset": 0, "byteLength": position_bytes })];
    let mut accessors =
        vec![json!({ "bufferView": 0, "componentType": 5126, "count": positions.len(), "type": "VEC3",
        "min": [-1e9, -1e9, -1e9], "max": [1e9, 1e9, 1e9] })];
    if let Some(indices) = indices {
        bytes.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
        views.push(json!({ "buffer": 0, "byteOffset": position_bytes, "byteLength": indices.len() * 2 }));
        accessors.push(
            json!({ "bufferView": 1, "componentType": 5123, "count": indices.len(), "type": "SCALAR" }),
        );
        primitive["indices"] = json!(1);
    }
    let mut node = node;
    node["mesh"] = json!(0);
    json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [node],
        "meshes": [{ "primitives": [primitive] }],
        "buffers": [{ "byteLength": bytes.len(), "uri": data(&bytes) }],
        "bufferViews": views,
        "accessors": accessors,
    })
}

fn no_files(uri: &str) -> Result<Vec<u8>, String> {
    Err(format!("no file {uri} here"))
}

fn read_json(model: &Value, placement: &Placement) -> Result<Vec<MeshPart>, ModelError> {
    read(model.to_string().as_bytes(), placement, MAX_SCENE_TRIANGLES, &mut no_files)
}

const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

fn vertices(part: &MeshPart) -> Vec<[f32; 3]> {
    part.positions_m.chunks(3).map(|v| [v[0], v[1], v[2]]).collect()
}

fn near(a: [f32; 3], b: [f64; 3]) -> bool {
    a.iter().zip(b).all(|(a, b)| (f64::from(*a) - b).abs() < 1e-6)
}

#[test]
fn gltfs_forward_right_and_up_are_north_east_and_minus_down() {
    let parts = read_json(&model(&TRIANGLE, None, 4, json!({})), &AT_ORIGIN).unwrap();
    assert_eq!(parts.len(), 1);
    let v = vertices(&parts[0]);
    assert!(near(v[0], [1.0, 0.0, 0.0]), "+Z is forward: north {v:?}");
    assert!(near(v[1], [0.0, 1.0, 0.0]), "-X is right: east {v:?}");
    assert!(near(v[2], [0.0, 0.0, -1.0]), "+Y is up: minus down {v:?}");
    assert_eq!(parts[0].indices, [0, 1, 2]);
    assert_eq!(parts[0].colour_rgb, DEFAULT_COLOUR_RGB, "no material: the default grey");
    // (1,0,0), (0,1,0), (0,0,-1): the face's normal is (-1,-1,1)/√3 by its winding.
    let n = -1.0 / 3f64.sqrt();
    assert!(
        parts[0].normals.chunks(3).all(|v| near([v[0], v[1], v[2]], [n, n, -n])),
        "{:?}",
        parts[0].normals
    );
}

#[test]
fn the_placement_scales_the_model_and_turns_its_front_to_the_heading() {
    let placement =
        Placement { position_ned_m: [100.0, 200.0, 30.0], heading_rad: 90f64.to_radians(), scale: 2.0 };
    let parts = read_json(&model(&TRIANGLE, None, 4, json!({})), &placement).unwrap();
    let v = vertices(&parts[0]);
    // The position is the page's to add (vertices stay small, about the model's origin).
    assert!(near(v[0], [0.0, 2.0, 0.0]), "its front faces east, twice as far {v:?}");
    assert!(near(v[1], [-2.0, 0.0, 0.0]), "its right is south {v:?}");
    assert!(near(v[2], [0.0, 0.0, -2.0]), "{v:?}");
}

#[test]
fn node_transforms_apply_in_the_models_own_axes_before_the_placement() {
    // Up 5 (glTF +Y), then a quarter turn about up (+Y) takes +Z forward to +X (left).
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let node =
        json!({ "translation": [0.0, 5.0, 0.0], "rotation": [0.0, s, 0.0, s], "scale": [3.0, 3.0, 3.0] });
    let parts = read_json(&model(&TRIANGLE, None, 4, node), &AT_ORIGIN).unwrap();
    let v = vertices(&parts[0]);
    assert!(near(v[0], [0.0, -3.0, -5.0]), "forward turned to the left (west), 3 long, 5 up {v:?}");
}

#[test]
fn strips_and_fans_become_triangle_lists_with_their_windings() {
    let square = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
    let strip = read_json(&model(&square, None, 5, json!({})), &AT_ORIGIN).unwrap();
    assert_eq!(strip[0].indices, [0, 1, 2, 2, 1, 3], "a strip's odd triangles swap to keep their winding");
    let fan = read_json(&model(&square, None, 6, json!({})), &AT_ORIGIN).unwrap();
    assert_eq!(fan[0].indices, [0, 1, 2, 0, 2, 3]);
    let indexed = read_json(&model(&square, Some(&[3, 2, 1, 0, 1, 2]), 4, json!({})), &AT_ORIGIN).unwrap();
    assert_eq!(indexed[0].indices, [3, 2, 1, 0, 1, 2]);
    assert_eq!(indexed[0].normals.len(), 12, "a normal a vertex");
}

#[test]
fn primitives_of_one_colour_share_a_part_and_other_colours_get_their_own() {
    let mut two = model(&TRIANGLE, None, 4, json!({}));
    let primitive = two["meshes"][0]["primitives"][0].clone();
    let mut red = primitive.clone();
    red["material"] = json!(0);
    two["meshes"][0]["primitives"] = json!([primitive, red.clone(), red]);
    two["materials"] = json!([{ "pbrMetallicRoughness": { "baseColorFactor": [0.8, 0.3, 0.1, 1.0] } }]);
    let parts = read_json(&two, &AT_ORIGIN).unwrap();
    assert_eq!(parts.len(), 2);
    assert_eq!(parts[1].colour_rgb, [0.8, 0.3, 0.1]);
    assert_eq!(
        parts[1].indices,
        [0, 1, 2, 3, 4, 5],
        "the second red triangle's indices move past the first's"
    );
    assert_eq!(parts[1].positions_m.len(), 18);
}

fn refused(model: &Value) -> ModelError {
    read_json(model, &AT_ORIGIN).expect_err("refused")
}

#[test]
fn points_and_lines_are_refused_as_no_surface() {
    assert_eq!(
        refused(&model(&TRIANGLE, None, 0, json!({}))),
        ModelError::NotTriangles { mesh: 0, mode: "points" }
    );
    for mode in [1, 2, 3] {
        assert_eq!(
            refused(&model(&TRIANGLE, None, mode, json!({}))),
            ModelError::NotTriangles { mesh: 0, mode: "lines" }
        );
    }
}

#[test]
fn an_index_past_the_vertices_or_of_floats_is_refused_not_drawn_or_panicked_on() {
    let past = refused(&model(&TRIANGLE, Some(&[0, 1, 3]), 4, json!({})));
    assert_eq!(past.to_string(), "mesh 0: index 3 points past its 3 vertices");
    let mut floats = model(&TRIANGLE, Some(&[0, 1, 2, 0]), 4, json!({}));
    floats["accessors"][1]["componentType"] = json!(5126);
    floats["accessors"][1]["count"] = json!(2);
    assert!(matches!(refused(&floats), ModelError::Indices { .. } | ModelError::Refused(_)));
}

#[test]
fn positions_missing_mistyped_empty_or_outside_their_buffer_are_refused() {
    let mut missing = model(&TRIANGLE, None, 4, json!({}));
    missing["meshes"][0]["primitives"][0]["attributes"] = json!({ "NORMAL": 0 });
    assert!(matches!(
        refused(&missing),
        ModelError::Positions { why: "are missing", .. } | ModelError::Refused(_)
    ));
    let mut flat = model(&TRIANGLE, None, 4, json!({}));
    flat["accessors"][0]["type"] = json!("VEC2");
    assert!(matches!(refused(&flat), ModelError::Positions { .. } | ModelError::Refused(_)));
    let mut outside = model(&TRIANGLE, None, 4, json!({}));
    outside["accessors"][0]["count"] = json!(30);
    assert!(matches!(refused(&outside), ModelError::Positions { .. } | ModelError::Refused(_)));
    let nan = model(&[[f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], None, 4, json!({}));
    assert_eq!(refused(&nan), ModelError::NotFinite { mesh: 0 });
    let huge = model(&TRIANGLE, None, 4, json!({ "scale": [3e38, 3e38, 3e38] }));
    let tenfold = Placement { scale: 10.0, ..AT_ORIGIN };
    assert_eq!(read_json(&huge, &tenfold), Err(ModelError::NotFinite { mesh: 0 }), "placed past f32's range");
}

#[test]
fn a_buffer_shorter_than_it_says_or_in_a_file_that_cannot_be_read_is_refused() {
    let mut short = model(&TRIANGLE, None, 4, json!({}));
    short["buffers"][0]["uri"] = json!(data(&[0u8; 8]));
    assert_eq!(refused(&short), ModelError::ShortBuffer { index: 0, declared: 36, actual: 8 });
    let mut file = model(&TRIANGLE, None, 4, json!({}));
    file["buffers"][0]["uri"] = json!("legs.bin");
    assert_eq!(refused(&file), ModelError::Buffer { index: 0, why: "no file legs.bin here".into() });
    let mut broken = model(&TRIANGLE, None, 4, json!({}));
    broken["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@");
    assert!(matches!(refused(&broken), ModelError::Buffer { index: 0, .. }));
}

#[test]
fn a_node_inside_itself_ends_in_an_error_not_a_hang() {
    let mut looped = model(&TRIANGLE, None, 4, json!({}));
    looped["nodes"][0]["children"] = json!([0, 0]);
    assert!(matches!(refused(&looped), ModelError::Nodes | ModelError::Refused(_)));
}

#[test]
fn a_model_too_large_for_the_room_left_says_how_large_and_how_much_room() {
    let error =
        read(model(&TRIANGLE, None, 4, json!({})).to_string().as_bytes(), &AT_ORIGIN, 0, &mut no_files)
            .expect_err("no room");
    assert_eq!(error, ModelError::TooLarge { triangles: 1, room: 0 });
    assert!(error.to_string().contains("at most 50000 in all"), "{error}");
}

#[test]
fn what_is_not_gltf_or_needs_an_extension_the_reader_lacks_is_refused() {
    assert!(matches!(read(b"solid cube", &AT_ORIGIN, 10, &mut no_files), Err(ModelError::Refused(_))));
    assert!(matches!(
        read(b"glTF\x02\0\0\0\xff\xff\xff\xff", &AT_ORIGIN, 10, &mut no_files),
        Err(ModelError::Refused(_))
    ));
    let mut draco = model(&TRIANGLE, None, 4, json!({}));
    draco["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    draco["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
    assert!(matches!(refused(&draco), ModelError::Refused(_)));
    let mut empty = model(&TRIANGLE, None, 4, json!({}));
    empty["scenes"] = json!([{ "nodes": [] }]);
    assert_eq!(refused(&empty), ModelError::Empty);
}

proptest::proptest! {
    /// Any byte of a model changed, or the file cut short, is read or refused: never a panic.
    #[test]
    fn a_damaged_model_is_read_or_refused_never_panicked_on(at in 0usize..2000, byte in proptest::prelude::any::<u8>(), cut in 0usize..2000) {
        let text = model(&TRIANGLE, Some(&[0, 1, 2]), 4, json!({ "translation": [1.0, 2.0, 3.0] })).to_string();
        let mut bytes = text.into_bytes();
        let at = at % bytes.len();
        bytes[at] = byte;
        bytes.truncate(bytes.len() - cut % bytes.len());
        let _ = read(&bytes, &AT_ORIGIN, 10, &mut no_files);
    }
}
