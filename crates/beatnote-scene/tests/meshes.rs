//! Mesh loading: glTF hierarchy/GLB/non-indexed/refusals and OBJ groups/materials, via
//! `load_mesh` (file frame, f64) and through a scene (scene transform, f32, filtering).

mod common;

use std::path::{Path, PathBuf};

use beatnote_scene::{MeshError, load_mesh, parse_scene_str};
use common::{BASE, Bin, unit_triangle, write};
use glam::{DVec3, Vec3};

fn d(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}

fn mesh_err(path: &Path) -> MeshError {
    load_mesh(path).expect_err("load should fail")
}

/// Nodes and scenes that place mesh 0 once, untransformed, in the default scene.
const ONE_NODE: &str = r#""nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0"#;

/// The glTF `rest` (see [`Bin::json`]) of the unit triangle as mesh 0, added to `bin`:
/// `primitive` holds more keys of its primitive (with a leading comma), `after` the nodes,
/// scenes, ... that follow the meshes.
fn triangle_rest(bin: &mut Bin, primitive: &str, after: &str) -> String {
    let (p, i) = unit_triangle(bin);
    format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{p}}},"indices":{i}{primitive}}}]}}],{after}"#
    )
}

/// Writes `rest` as a self-contained `.gltf` (the buffer as a `data:` URI) named `name`
/// in `dir`; its path.
fn write_embedded(dir: &Path, name: &str, bin: &Bin, rest: &str) -> PathBuf {
    let uri = bin.data_uri();
    write(dir, name, bin.json(Some(&uri), rest));
    dir.join(name)
}

/// A scene with one [[mesh]] entry (`entry` holds its keys).
fn scene_with_mesh(
    dir: &Path,
    entry: &str,
) -> Result<beatnote_scene::Scene, beatnote_scene::SceneError> {
    parse_scene_str(&format!("{BASE}\n[[mesh]]\n{entry}\n"), dir, "scene.toml")
}

#[test]
fn gltf_embedded_hierarchy_and_matrix_node_are_exact() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let rest = triangle_rest(
        &mut bin,
        "",
        r#""nodes":[
            {"translation":[1,2,3],"children":[1]},
            {"scale":[2,2,2],"mesh":0},
            {"matrix":[0,1,0,0, -1,0,0,0, 0,0,1,0, 5,0,0,1],"mesh":0},
            {"translation":[100,0,0],"mesh":0}
        ],
        "scenes":[{"nodes":[0,2]},{"nodes":[3]}],
        "scene":0"#,
    );
    let mesh = load_mesh(&write_embedded(dir.path(), "h.gltf", &bin, &rest)).unwrap();
    // Parent translation (1,2,3) after child scale 2; then the matrix node: x' = 5 - y, y' = x.
    // Node 3 is only in scene 1, not the default scene, so it is not loaded.
    assert_eq!(
        mesh.triangles,
        vec![
            [d(1.0, 2.0, 3.0), d(3.0, 2.0, 3.0), d(1.0, 4.0, 3.0)],
            [d(5.0, 0.0, 0.0), d(5.0, 1.0, 0.0), d(4.0, 0.0, 0.0)],
        ]
    );
    assert!(mesh.materials.is_empty());
    assert_eq!(mesh.triangle_materials, vec![None, None]);

    // Through a scene: same positions, f32, default albedo 0.5.
    let scene = scene_with_mesh(dir.path(), r#"file = "h.gltf""#).unwrap();
    assert_eq!(
        scene.geometry.triangles[0],
        [
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(3.0, 2.0, 3.0),
            Vec3::new(1.0, 4.0, 3.0)
        ]
    );
    assert_eq!(scene.geometry.material_index, vec![0, 0]);
    assert_eq!(scene.materials[0].albedo, 0.5);
}

#[test]
fn gltf_without_default_scene_loads_every_scene() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let rest = triangle_rest(
        &mut bin,
        "",
        r#""nodes":[{"mesh":0},{"translation":[0,0,7],"mesh":0}],
        "scenes":[{"nodes":[0]},{"nodes":[1]}]"#,
    );
    let mesh = load_mesh(&write_embedded(dir.path(), "s.gltf", &bin, &rest)).unwrap();
    assert_eq!(mesh.triangles.len(), 2);
    assert_eq!(mesh.triangles[1][0], d(0.0, 0.0, 7.0));
}

#[test]
fn glb_with_bin_chunk_and_base_color_albedo() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let rest = triangle_rest(
        &mut bin,
        r#","material":0"#,
        r#""materials":[{"pbrMetallicRoughness":{"baseColorFactor":[0.2,0.4,0.6,1.0]}}],
        "nodes":[{"translation":[0,0,-2],"mesh":0}],
        "scenes":[{"nodes":[0]}],"scene":0"#,
    );
    write(dir.path(), "t.glb", bin.glb(&bin.json(None, &rest)));
    let mesh = load_mesh(&dir.path().join("t.glb")).unwrap();
    assert_eq!(
        mesh.triangles,
        vec![[d(0.0, 0.0, -2.0), d(1.0, 0.0, -2.0), d(0.0, 1.0, -2.0)]]
    );
    assert!((mesh.materials[0].albedo(Default::default()).unwrap() - 0.4).abs() < 1e-6);
    assert_eq!(mesh.triangle_materials, vec![Some(0)]);

    // The scene-file albedo wins over the file's.
    let scene = scene_with_mesh(dir.path(), "file = \"t.glb\"\nalbedo = 0.9").unwrap();
    assert_eq!(scene.materials[0].albedo, 0.9);
    let scene = scene_with_mesh(dir.path(), "file = \"t.glb\"").unwrap();
    assert!((scene.materials[0].albedo - 0.4).abs() < 1e-6);
}

#[test]
fn gltf_external_bin_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let rest = triangle_rest(&mut bin, "", ONE_NODE);
    write(dir.path(), "e.bin", &bin.bytes);
    write(dir.path(), "e.gltf", bin.json(Some("e.bin"), &rest));
    assert_eq!(
        load_mesh(&dir.path().join("e.gltf"))
            .unwrap()
            .triangles
            .len(),
        1
    );
}

#[test]
fn gltf_non_indexed_primitive() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let p = bin.positions(&[
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [0.0, 1.0, 1.0],
    ]);
    let rest =
        format!(r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{p}}}}}]}}],{ONE_NODE}"#);
    let mesh = load_mesh(&write_embedded(dir.path(), "n.gltf", &bin, &rest)).unwrap();
    assert_eq!(
        mesh.triangles,
        vec![
            [d(0.0, 0.0, 0.0), d(1.0, 0.0, 0.0), d(0.0, 1.0, 0.0)],
            [d(0.0, 0.0, 1.0), d(1.0, 0.0, 1.0), d(0.0, 1.0, 1.0)],
        ]
    );
}

#[test]
fn gltf_non_triangle_mode_is_an_error_naming_the_mode() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let rest = triangle_rest(&mut bin, r#","mode":1"#, ONE_NODE);
    let msg = mesh_err(&write_embedded(dir.path(), "l.gltf", &bin, &rest)).to_string();
    assert!(msg.contains("mesh 0 primitive 0"), "{msg}");
    assert!(msg.contains("Lines (1)"), "{msg}");
}

fn refused(extensions: &str, uri: Option<&str>) -> String {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let rest = triangle_rest(&mut bin, "", &format!("{ONE_NODE}{extensions}"));
    let data_uri = bin.data_uri();
    write(
        dir.path(),
        "r.gltf",
        bin.json(Some(uri.unwrap_or(&data_uri)), &rest),
    );
    let err = scene_with_mesh(dir.path(), r#"file = "r.gltf""#).expect_err("must be refused");
    let msg = err.to_string();
    assert!(
        msg.contains("scene.toml:26:8: mesh[0].file: cannot load mesh"),
        "{msg}"
    );
    assert!(msg.contains("r.gltf"), "{msg}");
    msg
}

#[test]
fn meshopt_is_refused_by_name() {
    // Only "used" (with a fallback) is refused too: we would silently read the fallback.
    let msg = refused(r#","extensionsUsed":["EXT_meshopt_compression"]"#, None);
    assert!(msg.contains("`EXT_meshopt_compression`"), "{msg}");
    let msg = refused(
        r#","extensionsRequired":["KHR_meshopt_compression"],"extensionsUsed":["KHR_meshopt_compression"]"#,
        None,
    );
    assert!(msg.contains("`KHR_meshopt_compression`"), "{msg}");
}

#[test]
fn other_required_extensions_are_refused_by_name() {
    let msg = refused(
        r#","extensionsUsed":["KHR_mesh_quantization"],"extensionsRequired":["KHR_mesh_quantization"]"#,
        None,
    );
    assert!(msg.contains("`KHR_mesh_quantization`"), "{msg}");
}

#[test]
fn remote_uris_are_refused_never_fetched() {
    let msg = refused("", Some("https://example.com/mesh.bin"));
    assert!(
        msg.contains("remote URI `https://example.com/mesh.bin`"),
        "{msg}"
    );
    let msg = refused(r#","images":[{"uri":"HTTP://example.com/t.png"}]"#, None);
    assert!(msg.contains("`HTTP://example.com/t.png`"), "{msg}");
}

#[test]
fn corrupt_gltf_reports_the_parser_error() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "c.gltf", "{ not json");
    assert!(matches!(
        mesh_err(&dir.path().join("c.gltf")),
        MeshError::Gltf(_)
    ));
    // A GLB whose header declares 255 bytes in a 12-byte file: the container is checked
    // before the parser runs.
    write(dir.path(), "c.glb", b"glTF\x02\x00\x00\x00\xff\x00\x00\x00");
    assert!(matches!(
        mesh_err(&dir.path().join("c.glb")),
        MeshError::Glb(_)
    ));
}

const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";

#[test]
fn obj_quad_is_triangulated() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "quad.obj", QUAD);
    let mesh = load_mesh(&dir.path().join("quad.obj")).unwrap();
    assert_eq!(
        mesh.triangles,
        vec![
            [d(0.0, 0.0, 0.0), d(1.0, 0.0, 0.0), d(1.0, 1.0, 0.0)],
            [d(0.0, 0.0, 0.0), d(1.0, 1.0, 0.0), d(0.0, 1.0, 0.0)],
        ]
    );
    assert!(mesh.materials.is_empty());
}

#[test]
fn obj_two_groups_are_both_loaded_and_mtl_kd_gives_albedo() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "groups.obj",
        "mtllib groups.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
         g first\nusemtl grey\nf 1 2 3\ng second\nf 1 3 4\n",
    );
    write(dir.path(), "groups.mtl", "newmtl grey\nKd 0.2 0.4 0.6\n");
    let mesh = load_mesh(&dir.path().join("groups.obj")).unwrap();
    assert_eq!(mesh.triangles.len(), 2);
    assert_eq!(
        mesh.triangles[1],
        [d(0.0, 0.0, 0.0), d(1.0, 1.0, 0.0), d(0.0, 1.0, 0.0)]
    );
    assert_eq!(mesh.materials.len(), 1);
    assert_eq!(mesh.materials[0].name, "grey");
    assert!((mesh.materials[0].albedo(Default::default()).unwrap() - 0.4).abs() < 1e-6);
    // `usemtl` is state: the second group keeps the first's material.
    assert_eq!(mesh.triangle_materials, vec![Some(0), Some(0)]);
}

#[test]
fn obj_with_missing_mtl_still_loads() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "m.obj",
        format!("mtllib nowhere.mtl\nusemtl x\n{QUAD}"),
    );
    let mesh = load_mesh(&dir.path().join("m.obj")).unwrap();
    assert_eq!(mesh.triangles.len(), 2);
    assert!(mesh.materials.is_empty());
    assert_eq!(mesh.triangle_materials, vec![None, None]);
    let scene = scene_with_mesh(dir.path(), r#"file = "m.obj""#).unwrap();
    assert_eq!(scene.materials[0].albedo, 0.5);
}

/// The error of a scene whose one [[mesh]] is the file `name` holding `contents`.
fn mesh_file_error(name: &str, contents: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), name, contents);
    scene_with_mesh(dir.path(), &format!("file = \"{name}\""))
        .expect_err("the mesh must be refused")
        .to_string()
}

#[test]
fn corrupt_obj_is_an_error_with_the_scene_location() {
    let msg = mesh_file_error("bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 9\n");
    assert!(
        msg.starts_with("scene.toml:26:8: mesh[0].file: cannot load mesh `"),
        "{msg}"
    );
    assert!(
        msg.contains(
            "bad.obj`: invalid OBJ: line 3 (`f 1 2 9`): vertex index 9 is out of range: \
             the file has 2 vertices"
        ),
        "{msg}"
    );
}

#[test]
fn unknown_mesh_extension_is_an_error() {
    let msg = mesh_file_error("x.ply", "ply\n");
    assert!(
        msg.contains("unsupported mesh format `.ply`; use .obj, .gltf or .glb"),
        "{msg}"
    );
}

#[test]
fn scene_transform_scales_then_rotates_then_translates_exactly() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "quad.obj", QUAD);
    let scene = scene_with_mesh(
        dir.path(),
        "file = \"quad.obj\"\nscale = [2, 3, 1]\nrotation_deg = [0, 0, 90]\ntranslation_m = [0, 0, -2]",
    )
    .unwrap();
    // (x, y, z) -> scale (2x, 3y, z) -> Rz(90°) (-3y, 2x, z) -> + (0, 0, -2).
    assert_eq!(
        scene.geometry.triangles[0],
        [
            Vec3::new(0.0, 0.0, -2.0),
            Vec3::new(0.0, 2.0, -2.0),
            Vec3::new(-3.0, 2.0, -2.0)
        ]
    );
    // X is applied before Y: Rx(90) takes +y to +z, then Ry(90) takes +z to +x.
    let scene = scene_with_mesh(
        dir.path(),
        "file = \"quad.obj\"\nrotation_deg = [90, 90, 0]",
    )
    .unwrap();
    assert_eq!(scene.geometry.triangles[1][2], Vec3::new(1.0, 0.0, 0.0));
    // Uniform scale as a number.
    let scene = scene_with_mesh(dir.path(), "file = \"quad.obj\"\nscale = 0.5").unwrap();
    assert_eq!(scene.geometry.triangles[0][2], Vec3::new(0.5, 0.5, 0.0));
}

#[test]
fn degenerate_and_non_finite_triangles_are_counted_and_dropped() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "dirty.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nv 2 0 0\nv 1e30 0 0\nv 0 1e30 0\n\
         f 1 2 3\nf 1 2 5\nf 1 1 3\nf 4 2 3\nf 1 6 7\n",
    );
    let mesh = load_mesh(&dir.path().join("dirty.obj")).unwrap();
    assert_eq!(mesh.triangles.len(), 5);
    // Scale 1e10 overflows f32 for the 1e30 vertices: non-finite as stored.
    let scene = scene_with_mesh(dir.path(), "file = \"dirty.obj\"\nscale = 1e10").unwrap();
    let g = &scene.geometry;
    assert_eq!(g.triangles.len(), 1);
    assert_eq!(g.material_index, vec![0]);
    assert_eq!(
        g.skipped_degenerate, 2,
        "collinear and repeated-vertex triangles"
    );
    assert_eq!(g.skipped_non_finite, 2, "NaN vertex and f32 overflow");
}

#[test]
fn materials_are_one_per_mesh_entry() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "quad.obj", QUAD);
    let text = format!(
        "{BASE}\n[[mesh]]\nfile = \"quad.obj\"\nalbedo = 0.25\n\n[[mesh]]\nfile = \"quad.obj\"\ntranslation_m = [0, 0, -1]\n"
    );
    let scene = parse_scene_str(&text, dir.path(), "scene.toml").unwrap();
    assert_eq!(scene.materials.len(), 2);
    assert_eq!(scene.materials[0].albedo, 0.25);
    assert_eq!(scene.materials[1].albedo, 0.5);
    assert_eq!(scene.geometry.material_index, vec![0, 0, 1, 1]);
    assert_eq!(scene.geometry.triangles[2][0], Vec3::new(0.0, 0.0, -1.0));
}

#[test]
fn gltf_missing_external_buffer_names_the_buffer() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let rest = triangle_rest(&mut bin, "", ONE_NODE);
    write(dir.path(), "g.gltf", bin.json(Some("gone.bin"), &rest));
    let msg = mesh_err(&dir.path().join("g.gltf")).to_string();
    // The message names the resolved path: relative URIs are relative to the glTF file.
    let resolved = dir.path().join("gone.bin");
    assert!(
        msg.starts_with(&format!(
            "buffer 0 (`gone.bin`): {}: No such file or directory",
            resolved.display()
        )),
        "{msg}"
    );
    // A short buffer is corrupt, not silently truncated.
    write(dir.path(), "gone.bin", &bin.bytes[..10]);
    let msg = mesh_err(&dir.path().join("g.gltf")).to_string();
    assert!(msg.contains("but the file declares byteLength"), "{msg}");
}

/// The Cornell box's way: one OBJ, its `.mtl` naming a colour per `usemtl` group.
const GROUPS_OBJ: &str = "mtllib box.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
    usemtl red\nf 1 2 3\nusemtl white\nf 1 3 4\nusemtl green\nf 2 3 4\nusemtl red\nf 1 2 4\n";
const GROUPS_MTL: &str = "newmtl red\nKd 0.63 0.065 0.05\nnewmtl green\nKd 0.14 0.45 0.091\n\
    newmtl white\nKd 0.725 0.71 0.68\n";

#[test]
fn obj_usemtl_groups_resolve_to_their_material_per_triangle() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "box.obj", GROUPS_OBJ);
    write(dir.path(), "box.mtl", GROUPS_MTL);
    let mesh = load_mesh(&dir.path().join("box.obj")).unwrap();
    let names: Vec<&str> = mesh.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["red", "green", "white"]);
    assert_eq!(
        mesh.triangle_materials,
        vec![Some(0), Some(2), Some(1), Some(0)]
    );

    // Through a scene: each triangle its material's mean Kd; equal materials share one.
    let scene = scene_with_mesh(dir.path(), r#"file = "box.obj""#).unwrap();
    let albedo = |t: usize| scene.materials[scene.geometry.material_index[t] as usize].albedo;
    let mean = |rgb: [f32; 3]| (rgb[0] + rgb[1] + rgb[2]) / 3.0;
    assert_eq!(albedo(0), mean([0.63, 0.065, 0.05]));
    assert_eq!(albedo(1), mean([0.725, 0.71, 0.68]));
    assert_eq!(albedo(2), mean([0.14, 0.45, 0.091]));
    assert_eq!(
        scene.geometry.material_index[0],
        scene.geometry.material_index[3]
    );

    // One override by name: the white wall at a measured NIR albedo, and emitting.
    let scene = scene_with_mesh(
        dir.path(),
        "file = \"box.obj\"\n[[mesh.materials]]\nname = \"white\"\nalbedo = 0.8\nemission_w_m2_sr = 2.0",
    )
    .unwrap();
    let m = |t: usize| scene.materials[scene.geometry.material_index[t] as usize];
    assert_eq!((m(1).albedo, m(1).emission_w_m2_sr), (0.8, 2.0));
    assert_eq!(
        (m(0).albedo, m(0).emission_w_m2_sr),
        (mean([0.63, 0.065, 0.05]), 0.0)
    );

    // The entry's albedo is every material's, unless overridden: all alike, one material.
    let scene = scene_with_mesh(dir.path(), "file = \"box.obj\"\nalbedo = 0.3").unwrap();
    assert_eq!(scene.materials.len(), 1);
    assert_eq!(scene.geometry.material_index, vec![0; 4]);
}

#[test]
fn a_material_override_must_name_a_material_of_the_file() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "box.obj", GROUPS_OBJ);
    write(dir.path(), "box.mtl", GROUPS_MTL);
    let e = scene_with_mesh(
        dir.path(),
        "file = \"box.obj\"\n[[mesh.materials]]\nname = \"blue\"\nalbedo = 0.8",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("mesh[0].materials[0].name: `blue` is not a material of"),
        "{e}"
    );
    assert!(e.contains("it has `red`, `green`, `white`"), "{e}");
    let e = scene_with_mesh(
        dir.path(),
        "file = \"box.obj\"\n[[mesh.materials]]\nname = \"red\"\n[[mesh.materials]]\nname = \"red\"",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("mesh[0].materials[1].name: `red` is overridden twice"),
        "{e}"
    );
    // The override's keys are checked as the entry's are.
    let e = scene_with_mesh(
        dir.path(),
        "file = \"box.obj\"\n[[mesh.materials]]\nname = \"red\"\nalbedo = 1.5",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("mesh[0].materials[0].albedo: 1.5 must be in [0, 1]"),
        "{e}"
    );
}

#[test]
fn gltf_primitives_keep_their_own_materials() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let (p, i) = unit_triangle(&mut bin);
    let rest = format!(
        r#""meshes":[{{"primitives":[
            {{"attributes":{{"POSITION":{p}}},"indices":{i},"material":1}},
            {{"attributes":{{"POSITION":{p}}},"indices":{i},"material":0}},
            {{"attributes":{{"POSITION":{p}}},"indices":{i}}}]}}],
        "materials":[
            {{"name":"dark ink","pbrMetallicRoughness":{{"baseColorFactor":[0.1,0.1,0.1,1.0]}}}},
            {{"pbrMetallicRoughness":{{"baseColorFactor":[0.9,0.6,0.3,1.0]}}}}],
        {ONE_NODE}"#
    );
    let path = write_embedded(dir.path(), "two.gltf", &bin, &rest);
    let mesh = load_mesh(&path).unwrap();
    let names: Vec<&str> = mesh.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["dark ink", "material 1"]);
    assert_eq!(mesh.triangle_materials, vec![Some(1), Some(0), None]);
    let scene = scene_with_mesh(
        dir.path(),
        "file = \"two.gltf\"\n[[mesh.materials]]\nname = \"material 1\"\nalbedo = 0.7",
    )
    .unwrap();
    let albedo = |t: usize| scene.materials[scene.geometry.material_index[t] as usize].albedo;
    assert_eq!(albedo(0), 0.7);
    assert!((albedo(1) - 0.1).abs() < 1e-7);
    // No material: the entry's surface, here the default 0.5.
    assert_eq!(albedo(2), 0.5);
}

#[test]
fn albedo_from_maps_the_file_colour_as_asked() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "box.obj", GROUPS_OBJ);
    write(dir.path(), "box.mtl", GROUPS_MTL);
    let red = |mapping: &str| {
        let entry = format!("file = \"box.obj\"\nalbedo_from = \"{mapping}\"");
        let scene = scene_with_mesh(dir.path(), &entry).unwrap();
        scene.materials[scene.geometry.material_index[0] as usize].albedo
    };
    // The red wall's Kd 0.63 0.065 0.05.
    assert_eq!(red("red"), 0.63);
    assert_eq!(red("green"), 0.065);
    assert_eq!(red("blue"), 0.05);
    assert_eq!(red("max"), 0.63);
    assert_eq!(red("mean"), (0.63 + 0.065 + 0.05) / 3.0);
    assert_eq!(
        red("luminance"),
        0.2126 * 0.63 + 0.7152 * 0.065 + 0.0722 * 0.05
    );
    let e = scene_with_mesh(dir.path(), "file = \"box.obj\"\nalbedo_from = \"nir\"")
        .unwrap_err()
        .to_string();
    assert!(e.contains("mesh[0].albedo_from"), "{e}");
}

#[test]
fn gltf_mask_primitives_with_constant_alpha_under_the_cutoff_are_cut_out() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let (p, i) = unit_triangle(&mut bin);
    let prim =
        |m: u32| format!(r#"{{"attributes":{{"POSITION":{p}}},"indices":{i},"material":{m}}}"#);
    let rest = format!(
        r#""meshes":[{{"primitives":[{},{},{},{}]}}],
        "materials":[
            {{"name":"leaf gap","alphaMode":"MASK","pbrMetallicRoughness":{{"baseColorFactor":[0.5,0.5,0.5,0.2],"metallicFactor":0}}}},
            {{"name":"leaf","alphaMode":"MASK","pbrMetallicRoughness":{{"baseColorFactor":[0.5,0.5,0.5,0.8],"metallicFactor":0}}}},
            {{"name":"strict","alphaMode":"MASK","alphaCutoff":0.9,"pbrMetallicRoughness":{{"baseColorFactor":[0.5,0.5,0.5,0.8],"metallicFactor":0}}}},
            {{"name":"opaque","pbrMetallicRoughness":{{"baseColorFactor":[0.5,0.5,0.5,0.0],"metallicFactor":0}}}}],
        {ONE_NODE}"#,
        prim(0),
        prim(1),
        prim(2),
        prim(3)
    );
    let path = write_embedded(dir.path(), "mask.gltf", &bin, &rest);
    let mesh = load_mesh(&path).unwrap();
    // Alpha 0.2 < 0.5 and 0.8 < 0.9 are cut; 0.8 ≥ 0.5 stays; OPAQUE ignores alpha.
    assert_eq!(mesh.triangle_materials, vec![Some(1), Some(3)]);
    assert_eq!(mesh.cut_out_triangles, 2);
    assert!(mesh.notes.is_empty(), "{:?}", mesh.notes);
    let scene = scene_with_mesh(dir.path(), r#"file = "mask.gltf""#).unwrap();
    assert_eq!(scene.geometry.triangles.len(), 2);
    assert_eq!(
        scene.load_notes,
        ["mesh[0] (mask.gltf): 2 triangles cut out (alphaMode MASK, alpha under alphaCutoff)"]
    );
}

#[test]
fn what_a_file_has_but_is_not_rendered_is_said() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let (p, i) = unit_triangle(&mut bin);
    // A textured, metallic (glTF's default), emitting material on a primitive with normals.
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{p},"NORMAL":{p}}},"indices":{i},"material":0}}]}}],
        "materials":[{{"name":"painted","emissiveFactor":[1,0,0],"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],
        "textures":[{{"source":0}}],"images":[{{"uri":"paint.png"}}],
        {ONE_NODE}"#
    );
    let path = write_embedded(dir.path(), "painted.gltf", &bin, &rest);
    let notes = load_mesh(&path).unwrap().notes.join("\n");
    for said in [
        "material(s) `painted` have textures, which are not read yet",
        "material(s) `painted` are metallic (metallicFactor > 0; glTF's default is 1)",
        "material(s) `painted` emit (emissiveFactor)",
        "the file has vertex normals (NORMAL), which are not read yet: surfaces are flat-shaded",
    ] {
        assert!(notes.contains(said), "{said}:\n{notes}");
    }
    write(
        dir.path(),
        "n.obj",
        "mtllib n.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nusemtl wood\nf 1//1 2//1 3//1\n",
    );
    write(
        dir.path(),
        "n.mtl",
        "newmtl wood\nKd 0.5 0.4 0.3\nmap_Kd wood.jpg\n",
    );
    let notes = load_mesh(&dir.path().join("n.obj"))
        .unwrap()
        .notes
        .join("\n");
    assert!(
        notes.contains("material(s) `wood` have texture maps (map_Kd, map_d)"),
        "{notes}"
    );
    assert!(
        notes.contains("vertex normals (vn), which are not read yet"),
        "{notes}"
    );
}

/// `positions` (a quad fan) encoded as a Draco mesh, lossless: 30-bit quantization of a
/// unit cube keeps these values exact.
fn draco_quad(positions: &[[f32; 3]; 4], level: i32) -> Vec<u8> {
    use draco_core::{
        DataType, EncoderBuffer, EncoderOptions, FaceIndex, GeometryAttributeType, Mesh,
        MeshEncoder, PointAttribute, PointIndex,
    };
    let mut mesh = Mesh::new();
    let mut position = PointAttribute::new();
    position.init(
        GeometryAttributeType::Position,
        3,
        DataType::Float32,
        false,
        4,
    );
    for (i, p) in positions.iter().enumerate() {
        let bytes: Vec<u8> = p.iter().flat_map(|v| v.to_le_bytes()).collect();
        position.buffer_mut().write(i * 12, &bytes);
    }
    mesh.add_attribute(position);
    mesh.set_num_faces(2);
    mesh.set_face(FaceIndex(0), [PointIndex(0), PointIndex(1), PointIndex(2)]);
    mesh.set_face(FaceIndex(1), [PointIndex(0), PointIndex(2), PointIndex(3)]);
    let mut encoder = MeshEncoder::new();
    encoder.set_mesh(mesh);
    let mut options = EncoderOptions::new();
    options.set_compression_level(level);
    let mut out = EncoderBuffer::new();
    encoder.encode(&options, &mut out).unwrap();
    out.data().to_vec()
}

/// A glTF whose one primitive is the Draco bitstream `draco` (bufferView 0), with
/// `material`.
fn draco_gltf(draco: &[u8]) -> String {
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        common::base64(draco)
    );
    format!(
        r#"{{"asset":{{"version":"2.0"}},
        "extensionsUsed":["KHR_draco_mesh_compression"],
        "extensionsRequired":["KHR_draco_mesh_compression"],
        "buffers":[{{"byteLength":{len},"uri":"{uri}"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{len}}}],
        "accessors":[
            {{"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
            {{"componentType":5125,"count":6,"type":"SCALAR"}}],
        "materials":[{{"name":"ink","pbrMetallicRoughness":{{"baseColorFactor":[0.1,0.1,0.1,1],"metallicFactor":0}}}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"material":0,
            "extensions":{{"KHR_draco_mesh_compression":{{"bufferView":0,"attributes":{{"POSITION":0}}}}}}}}]}}],
        {ONE_NODE}}}"#,
        len = draco.len()
    )
}

#[test]
fn draco_compressed_primitives_are_decoded() {
    let quad = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let dir = tempfile::tempdir().unwrap();
    // Sequential (level 0) and EdgeBreaker (7) bitstreams alike.
    for level in [0, 7] {
        write(
            dir.path(),
            "quad.gltf",
            draco_gltf(&draco_quad(&quad, level)),
        );
        let mesh = load_mesh(&dir.path().join("quad.gltf")).unwrap();
        assert_eq!(mesh.triangles.len(), 2, "level {level}");
        assert_eq!(mesh.triangle_materials, vec![Some(0), Some(0)]);
        // Every decoded vertex is one of the quad's (within the default quantization's
        // step), and together they cover all four.
        let step = 1.0 / ((1 << 11) as f64);
        let mut seen = [false; 4];
        for v in mesh.triangles.iter().flatten() {
            let k = (quad.iter())
                .position(|q| (0..3).all(|c| (v[c] - q[c] as f64).abs() <= step))
                .unwrap_or_else(|| panic!("level {level}: {v:?} is none of the quad's corners"));
            seen[k] = true;
        }
        assert_eq!(seen, [true; 4], "level {level}");
        // Both faces keep the quad's orientation (+z normal).
        for t in &mesh.triangles {
            assert!(
                (t[1] - t[0]).cross(t[2] - t[0]).z > 0.0,
                "level {level}: {t:?}"
            );
        }
    }
    // Data that is not Draco is an error naming the extension, never a panic.
    let mut bad = draco_quad(&quad, 7);
    bad[..5].copy_from_slice(b"OCARD");
    write(dir.path(), "bad.gltf", draco_gltf(&bad));
    let e = load_mesh(&dir.path().join("bad.gltf"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("KHR_draco_mesh_compression: the Draco data does not decode"),
        "{e}"
    );
    // A damaged stream that still decodes yields what it yields; the scene loader drops
    // non-finite triangles and counts them (never a panic).
    let mut damaged = draco_quad(&quad, 7);
    let n = damaged.len();
    damaged[n / 2..].iter_mut().for_each(|b| *b = 0xff);
    write(dir.path(), "damaged.gltf", draco_gltf(&damaged));
    let _ = load_mesh(&dir.path().join("damaged.gltf"));
}
