//! Materials from the mesh file, rendered: an OBJ quad whose halves are two `usemtl`
//! groups of different `Kd`, under the light at the pinhole. Mirror-image pixels see the
//! same geometry, so their amplitudes stand in the ratio of the halves' albedos (the
//! amplitude is linear in albedo) and their depths are equal; a `[[mesh.materials]]`
//! override by name changes one half only.

mod common;

use beatnote_gpu::RenderOptions;
use beatnote_scene::parse_scene_str;

const SCENE: &str = r#"version = 1
[camera]
position_m = [0.0, 0.0, 0.0]
look_at_m = [0.0, 0.0, -1.0]
fov_deg = 40.0
resolution = [24, 8]
spp = 1
sampling = "center"
[[light]]
type = "point"
power_w = 1.0
[[mesh]]
file = "halves.obj"
translation_m = [0.0, 0.0, -2.0]
[film]
bin_width_opl_m = 1e-3
temporal_bins = 64
[sensor]
type = "homodyne"
waveform = "sine"
frequencies_hz = [30e6]
phase_steps_deg = [0, 90, 180, 270]
"#;

/// A 4 m × 2 m quad facing +z: x < 0 is `bright`, x > 0 `dark`.
const OBJ: &str = "mtllib halves.mtl\nv -2 -1 0\nv 0 -1 0\nv 0 1 0\nv -2 1 0\nv 2 -1 0\nv 2 1 0\n\
    usemtl bright\nf 1 2 3\nf 1 3 4\nusemtl dark\nf 2 5 6\nf 2 6 3\n";
const MTL: &str = "newmtl bright\nKd 0.8 0.7 0.6\nnewmtl dark\nKd 0.2 0.1 0.3\n";

/// (amplitude, depth) of every pixel of the scene with `extra` appended to its mesh.
fn render(extra: &str) -> (Vec<(f32, f32)>, u32) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("halves.obj"), OBJ).unwrap();
    std::fs::write(dir.path().join("halves.mtl"), MTL).unwrap();
    let text = SCENE.replace("[film]", &format!("{extra}\n[film]"));
    let scene = parse_scene_str(&text, dir.path(), "halves.toml").unwrap();
    let out = common::render_with(&scene, &RenderOptions::default()).unwrap();
    let pixels = out
        .pixels
        .iter()
        .map(|p| (p.amplitude, p.depth_m))
        .collect();
    (pixels, scene.camera.width_px)
}

/// The amplitude ratio left/right over every pair of mirror-image pixels, and the
/// largest depth difference between them.
fn mirror_ratios(pixels: &[(f32, f32)], width: u32) -> (Vec<f64>, f32) {
    let w = width as usize;
    let mut ratios = Vec::new();
    let mut depth = 0.0f32;
    for row in pixels.chunks_exact(w) {
        for x in 0..w / 2 {
            let (left, right) = (row[x], row[w - 1 - x]);
            assert!(left.0 > 0.0 && right.0 > 0.0, "{left:?} {right:?}");
            ratios.push(left.0 as f64 / right.0 as f64);
            depth = depth.max((left.1 - right.1).abs());
        }
    }
    (ratios, depth)
}

#[test]
fn each_half_renders_with_its_own_file_material() {
    let (pixels, width) = render("");
    let (ratios, depth) = mirror_ratios(&pixels, width);
    // The mean Kd of each: 0.7 against 0.2.
    let expected = 0.7 / 0.2;
    for r in &ratios {
        assert!(
            (r / expected - 1.0).abs() < 1e-5,
            "ratio {r}, expected {expected}"
        );
    }
    // Depth does not depend on the albedo (noise-free: decoded within f32 rounding).
    assert!(depth < 1e-5, "mirror pixels' depths differ by {depth} m");

    // The dark ink overridden by name with its measured NIR albedo; the bright half keeps
    // the file's.
    let (pixels, width) = render("[[mesh.materials]]\nname = \"dark\"\nalbedo = 0.35");
    let (ratios, _) = mirror_ratios(&pixels, width);
    let expected = 0.7 / 0.35;
    for r in &ratios {
        assert!(
            (r / expected - 1.0).abs() < 1e-5,
            "ratio {r}, expected {expected}"
        );
    }
}

#[test]
fn the_materials_listing_says_where_each_value_came_from() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("halves.obj"), OBJ).unwrap();
    std::fs::write(dir.path().join("halves.mtl"), MTL).unwrap();
    let text = SCENE.replace(
        "[film]",
        "[[mesh.materials]]\nname = \"dark\"\nalbedo = 0.35\nmaterial = \"mirror\"\n[film]",
    );
    let path = dir.path().join("halves.toml");
    std::fs::write(&path, text).unwrap();
    let (scene, report) = beatnote_scene::load_scene_with_materials(&path).unwrap();
    assert_eq!(
        scene.materials.len(),
        2,
        "bright and dark; none for the unnamed"
    );
    let table = beatnote_cli::commands::materials_table(&report);
    let line = |name: &str| {
        table
            .lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap_or_else(|| panic!("no {name} line:\n{table}"))
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
    };
    assert_eq!(
        line("bright"),
        "bright 2 lambertian 0.700 the file's colour (mean of linear RGB) - 0 [[mesh]]"
    );
    assert_eq!(
        line("dark"),
        "dark 2 mirror 0.350 [[mesh.materials]] albedo - 0 [[mesh.materials]]"
    );
    // Every triangle names a material: no line for the unnamed.
    assert!(!table.contains("(none named)"), "{table}");
}

#[test]
fn an_entry_that_gives_no_triangles_is_named_whatever_materials_the_others_have() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("halves.obj"), OBJ).unwrap();
    std::fs::write(dir.path().join("halves.mtl"), MTL).unwrap();
    // Two degenerate triangles only: nothing survives loading.
    std::fs::write(
        dir.path().join("flat.obj"),
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 3 2 1\n",
    )
    .unwrap();
    let text = SCENE.replace(
        "[film]",
        "[[mesh]]\nfile = \"flat.obj\"\ntranslation_m = [0.0, 0.0, -3.0]\n[film]",
    );
    let path = dir.path().join("two.toml");
    std::fs::write(&path, text).unwrap();
    let request = beatnote_cli::pipeline::RenderRequest {
        out_dir: Some(dir.path().join("out")),
        ..Default::default()
    };
    let report =
        beatnote_cli::pipeline::render_scene(&common::gpu(), &path, &request, &mut |_| {}).unwrap();
    // mesh[0] gave two materials (indices 0 and 1): the empty entry is mesh[1].
    assert_eq!(report.scene.mesh_materials, vec![vec![0, 1], vec![2]]);
    let warnings = report.warnings();
    let empty: Vec<&String> = warnings
        .iter()
        .filter(|w| w.contains("has no triangles"))
        .collect();
    assert_eq!(empty.len(), 1, "{warnings:?}");
    assert!(
        empty[0].starts_with("mesh[1] has no triangles"),
        "{warnings:?}"
    );
}
