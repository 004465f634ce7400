//! The generated meshes and the committed scene files: determinism, freshness of the
//! committed files, watertightness, dimensions measured from the geometry (by casting
//! rays at it, as a camera would), the chart's sidecar, and that every scene file loads,
//! frames its model and keeps it inside the sensor's unambiguous range.

use std::path::{Path, PathBuf};

use beatnote_tools::bust::{self, BustParams};
use beatnote_tools::chart::{ChartParams, ChartSidecar};
use beatnote_tools::key::{KeyParams, KeySidecar};
use beatnote_tools::mesh::{SoupReport, analyse_soup, cross, dot, sub};
use beatnote_tools::{chart_files, default_scenes_dir, ensure, key_files};

type Tri = [[f64; 3]; 3];

fn scenes() -> PathBuf {
    default_scenes_dir()
}

/// The triangles a renderer sees in a mesh file (through the project's own loader).
fn load_soup(path: &Path) -> Vec<Tri> {
    let data =
        beatnote_scene::load_mesh(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    data.triangles
        .iter()
        .map(|t| t.map(|v| [v.x, v.y, v.z]))
        .collect()
}

/// Nearest hit distance of a ray (Möller–Trumbore, both faces), if any.
fn cast(soup: &[Tri], origin: [f64; 3], dir: [f64; 3]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for [a, b, c] in soup {
        let e1 = sub(*b, *a);
        let e2 = sub(*c, *a);
        let p = cross(dir, e2);
        let det = dot(e1, p);
        if det.abs() < 1e-30 {
            continue;
        }
        let s = sub(origin, *a);
        let u = dot(s, p) / det;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = cross(s, e1);
        let v = dot(dir, q) / det;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let t = dot(e2, q) / det;
        if t > 0.0 && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    }
    best
}

/// z of the first surface hit looking down −z at (x, y); `None` on a miss.
fn surface_z(soup: &[Tri], x: f64, y: f64) -> Option<f64> {
    cast(soup, [x, y, 1.0], [0.0, 0.0, -1.0]).map(|t| 1.0 - t)
}

fn assert_closed(name: &str, r: &SoupReport) {
    assert!(r.is_watertight(), "{name} is not watertight: {r:?}");
    assert_eq!(r.degenerate, 0, "{name} has degenerate triangles: {r:?}");
    assert!(r.signed_volume > 0.0, "{name} faces inwards: {r:?}");
}

/// The committed model `glb` (in the scenes directory): its triangles, their report
/// (asserted closed, naming it `name`), and its JSON sidecar.
fn closed_model_with_sidecar<S: serde::de::DeserializeOwned>(
    glb: &str,
    name: &str,
) -> (Vec<Tri>, SoupReport, S) {
    let path = scenes().join(glb);
    let soup = load_soup(&path);
    let report = analyse_soup(&soup);
    assert_closed(name, &report);
    let side =
        serde_json::from_slice(&std::fs::read(path.with_extension("json")).unwrap()).unwrap();
    (soup, report, side)
}

#[test]
fn generators_are_deterministic() {
    let k = KeyParams::default();
    assert_eq!(key_files(&k).unwrap().glb, key_files(&k).unwrap().glb);
    assert_eq!(
        key_files(&k).unwrap().sidecar,
        key_files(&k).unwrap().sidecar
    );
    let c = ChartParams::default();
    assert_eq!(chart_files(&c).unwrap().glb, chart_files(&c).unwrap().glb);
    assert_eq!(
        chart_files(&c).unwrap().sidecar,
        chart_files(&c).unwrap().sidecar
    );
    let b = BustParams {
        fine_cell_mm: 6.0,
        coarse_cell_mm: 12.0,
        ..BustParams::default()
    };
    let first = beatnote_tools::bust_files(&b).unwrap().glb;
    assert_eq!(first, beatnote_tools::bust_files(&b).unwrap().glb);
    // Different parameters, different bytes.
    let other = BustParams { seed: 2, ..b };
    assert_ne!(first, beatnote_tools::bust_files(&other).unwrap().glb);
}

/// The committed key and chart files are exactly what the generators make now (run
/// `cargo run --release -p beatnote-tools -- all` after changing a generator).
#[test]
fn committed_meshes_are_current() {
    let dir = scenes();
    for (rel, g) in [
        (
            beatnote_tools::KEY_GLB,
            key_files(&KeyParams::default()).unwrap(),
        ),
        (
            beatnote_tools::CHART_GLB,
            chart_files(&ChartParams::default()).unwrap(),
        ),
    ] {
        let path = dir.join(rel);
        let stale = "is stale: run `cargo run --release -p beatnote-tools -- all`";
        assert!(
            std::fs::read(&path).unwrap() == g.glb,
            "{} {stale}",
            path.display()
        );
        let json = path.with_extension("json");
        assert!(
            std::fs::read(&json).unwrap() == g.sidecar.unwrap(),
            "{} {stale}",
            json.display()
        );
        assert!(
            g.glb.len() < 200_000,
            "{} grew to {} bytes",
            path.display(),
            g.glb.len()
        );
    }
}

#[test]
fn key_is_watertight_and_has_the_specified_features() {
    let (soup, report, side): (_, _, KeySidecar) =
        closed_model_with_sidecar(beatnote_tools::KEY_GLB, "key");
    let p = KeyParams::default();
    let mm = 1e-3;
    let tol = 1e-6; // f32 coordinates of mm-scale numbers are good to ~1e-9 m

    // Blade: 9 mm wide, 30 mm long, 2 mm thick (SPEC §9: 8–10, ≈ 30, 2 mm).
    let tip = cast(&soup, [1.0, 2.0 * mm, -mm], [-1.0, 0.0, 0.0]).map(|t| 1.0 - t);
    assert!((tip.unwrap() - 30.0 * mm).abs() < tol, "tip at {tip:?}");
    let bottom = cast(&soup, [10.0 * mm, -1.0, -mm], [0.0, 1.0, 0.0]).map(|t| t - 1.0);
    assert!(bottom.unwrap().abs() < tol, "bottom edge at {bottom:?}");
    let back = cast(&soup, [10.0 * mm, 3.0 * mm, -1.0], [0.0, 0.0, 1.0]).map(|t| t - 1.0);
    assert!(
        (back.unwrap() + 2.0 * mm).abs() < tol,
        "back face at {back:?}"
    );
    assert!(surface_z(&soup, 10.0 * mm, 3.0 * mm).unwrap().abs() < tol);
    let (lo, hi) = (report.bounds_min, report.bounds_max);
    assert!(
        (hi[0] - 30.0 * mm).abs() < tol && (hi[2]).abs() < tol && (lo[2] + 2.0 * mm).abs() < tol
    );
    assert!(
        hi[0] - lo[0] > 0.045 && hi[0] - lo[0] < 0.06,
        "key length {}",
        hi[0] - lo[0]
    );

    // Bitting cuts: 6, 0.3–1.5 mm deep, measured at each cut's centre from above.
    assert_eq!(side.cuts.len(), 6);
    for (i, cut) in side.cuts.iter().enumerate() {
        let top = cast(&soup, [cut.x_m, 1.0, -mm], [0.0, -1.0, 0.0]).map(|t| 1.0 - t);
        let depth = 9.0 * mm - top.unwrap();
        assert!(
            (depth - p.cut_depths_mm[i] * mm).abs() < tol,
            "cut {i}: {depth} m deep"
        );
        assert!((0.3 * mm - tol..=1.5 * mm + tol).contains(&depth));
        assert!((depth - cut.depth_m).abs() < tol);
        // Between cuts the blade is uncut.
        if i + 1 < side.cuts.len() {
            let x = (cut.x_m + side.cuts[i + 1].x_m) / 2.0;
            let top = cast(&soup, [x, 1.0, -mm], [0.0, -1.0, 0.0]).map(|t| 1.0 - t);
            assert!((top.unwrap() - 9.0 * mm).abs() < tol);
        }
    }

    // Warding grooves: scan the front face across the blade at x = 12 mm.
    let step = 0.005 * mm;
    let mut runs: Vec<(f64, f64, f64)> = Vec::new(); // (y start, y end, min z)
    let mut y = 0.1 * mm;
    while y < 7.0 * mm {
        let z = surface_z(&soup, 12.0 * mm, y).unwrap();
        if z < -tol {
            match runs.last_mut() {
                Some(run) if (y - step - run.1).abs() < step / 2.0 => {
                    run.1 = y;
                    run.2 = run.2.min(z);
                }
                _ => runs.push((y, y, z)),
            }
        }
        y += step;
    }
    assert_eq!(runs.len(), p.grooves.len(), "grooves found: {runs:?}");
    for (g, run) in p.grooves.iter().zip(&runs) {
        let width = run.1 - run.0 + step;
        assert!(
            (width - g.width_mm * mm).abs() <= step * 1.01,
            "groove width {width} vs {g:?}"
        );
        assert!(
            (run.2 + g.depth_mm * mm).abs() < tol,
            "groove depth {} vs {g:?}",
            -run.2
        );
        assert!((0.2 * mm..=0.5 * mm).contains(&(g.width_mm * mm)));
        assert!((0.2 * mm..=0.5 * mm).contains(&(g.depth_mm * mm)));
    }
    // The grooves run lengthwise: same depth near both ends.
    for g in &side.grooves {
        let yc = (g.y_min_m + g.y_max_m) / 2.0;
        for x in [g.x_min_m + 0.2 * mm, g.x_max_m - 0.2 * mm] {
            assert!((surface_z(&soup, x, yc).unwrap() - g.floor_z_m).abs() < tol);
        }
    }

    // The bow has a hole straight through it, and material around it.
    let bow_x = lo[0] + 11.0 * mm;
    let hole_x = lo[0] + (11.0 - 4.5) * mm;
    assert!(
        surface_z(&soup, hole_x, 4.5 * mm).is_none(),
        "no hole in the bow"
    );
    assert!(surface_z(&soup, bow_x, 4.5 * mm).is_some());
    assert!(surface_z(&soup, lo[0] + 1.5 * mm, 4.5 * mm).is_some());
}

#[test]
fn chart_is_watertight_and_matches_its_sidecar() {
    let (soup, report, side): (_, _, ChartSidecar) =
        closed_model_with_sidecar(beatnote_tools::CHART_GLB, "chart");
    let p = ChartParams::default();
    assert_eq!(side.elements.len(), p.sizes_um.len() * p.heights_um.len());
    let tol = 1e-7;
    for e in &side.elements {
        assert!((e.size_m - p.sizes_um[e.row] * 1e-6).abs() < 1e-12, "{e:?}");
        assert!(
            (e.height_m - p.heights_um[e.column] * 1e-6).abs() < 1e-12,
            "{e:?}"
        );
        let [cx, cy] = e.center_m;
        let top = surface_z(&soup, cx, cy).unwrap();
        assert!(
            (top - e.top_z_m).abs() < tol,
            "element {} top at {top}: {e:?}",
            e.id
        );
        // Just inside each edge: still the top; just outside: the plate's front face.
        let h = e.size_m / 2.0;
        for (dx, dy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            let inner = surface_z(&soup, cx + dx * 0.9 * h, cy + dy * 0.9 * h).unwrap();
            assert!((inner - e.top_z_m).abs() < tol, "element {} edge", e.id);
            let out = h + 0.1e-3;
            let outer = surface_z(&soup, cx + dx * out, cy + dy * out).unwrap();
            assert!(
                (outer - side.plate_front_z_m).abs() < tol,
                "element {} surround",
                e.id
            );
        }
    }
    // Sizes 50 µm … 10 mm, heights 50 µm … 2 mm (SPEC §9).
    assert_eq!(p.sizes_um.first(), Some(&50.0));
    assert_eq!(p.sizes_um.last(), Some(&10_000.0));
    assert_eq!(p.heights_um.first(), Some(&50.0));
    assert_eq!(p.heights_um.last(), Some(&2_000.0));
    let (lo, hi) = (report.bounds_min, report.bounds_max);
    for (found, expected) in lo.iter().zip(side.plate_min_m) {
        assert!((found - expected).abs() < tol);
    }
    assert!((hi[0] - side.plate_max_m[0]).abs() < tol && (hi[1] - side.plate_max_m[1]).abs() < tol);
    assert!((hi[2] - 2e-3).abs() < tol, "tallest element");
}

#[test]
fn bust_culling_is_exact() {
    let p = BustParams {
        fine_cell_mm: 7.0,
        coarse_cell_mm: 14.0,
        ..BustParams::default()
    };
    let culled = bust::generate_with(&p, true).unwrap();
    let full = bust::generate_with(&p, false).unwrap();
    assert!(culled.stats.evaluated_points < full.stats.evaluated_points);
    assert_eq!(culled.mesh, full.mesh);
}

/// Scene files whose model is deeper than the unambiguous window, on purpose: only the
/// near end is checked (the nearest surface must not wrap). The figures report how
/// many pixels wrap.
const WRAPS: &[(&str, &str)] = &[(
    "bust/bust_1ghz.toml",
    "a single 1 GHz line has 15 cm of range; the bust is 16.6 cm deep",
)];

/// Every scene file under scenes/key, scenes/chart and scenes/bust loads with the
/// renderer's loader (the bust mesh is generated on first use), drops no triangle, shows
/// its whole model inside the image and keeps it inside the unambiguous range.
#[test]
fn scene_files_load_frame_their_model_and_stay_unambiguous() {
    let dir = scenes();
    ensure(&dir).unwrap();
    let mut count = 0;
    for sub in ["key", "chart", "bust"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join(sub))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        assert!(!files.is_empty(), "no scene files in scenes/{sub}");
        for file in files {
            count += 1;
            let scene = beatnote_scene::load_scene(&file).unwrap_or_else(|e| panic!("{e}"));
            let name = file.display();
            let g = &scene.geometry;
            assert!(!g.triangles.is_empty(), "{name}: no triangles");
            assert_eq!(g.skipped_degenerate, 0, "{name}: degenerate triangles");
            assert_eq!(g.skipped_non_finite, 0, "{name}: non-finite triangles");

            let cam = &scene.camera;
            let pos = cam.position_m;
            let fwd = (cam.look_at_m - pos).normalize();
            let right = fwd.cross(cam.up).normalize();
            let up = right.cross(fwd);
            let tan_x = (cam.fov_deg.to_radians() / 2.0).tan();
            let tan_y = tan_x * cam.height_px as f64 / cam.width_px as f64;
            let (mut near, mut far) = (f64::INFINITY, 0.0f64);
            for v in g.world_triangles().flatten() {
                let d = v - pos;
                let z = d.dot(fwd);
                assert!(z > 0.0, "{name}: geometry behind the camera");
                let (u, w) = (d.dot(right) / (z * tan_x), d.dot(up) / (z * tan_y));
                assert!(
                    u.abs() < 0.98 && w.abs() < 0.98,
                    "{name}: vertex {v} outside the image"
                );
                near = near.min(d.length());
                far = far.max(d.length());
            }

            // Unambiguous window of every measurement (homodyne frequency or cascade
            // target line; a beat comb's coarsest line): paths in [2 r_min, 2 r_min + c/f).
            let (near_only, why) = WRAPS
                .iter()
                .find(|(f, _)| file.ends_with(f))
                .map_or((false, ""), |&(_, why)| (true, why));
            let measurements = scene.sensor.measurements().unwrap();
            assert!(!measurements.is_empty(), "{name}: no measurement");
            let model = scene.sensor.model().unwrap();
            for m in &measurements {
                let window = match scene.sensor.unwrap {
                    beatnote_sensor::config::Unwrap::BeatComb => {
                        model.steps[0].table.wavelength_m()
                    }
                    _ => 299_792_458.0 / m.target_emit_hz,
                };
                let start = m.window_start_m;
                assert!(
                    2.0 * near > start && (near_only || 2.0 * far < start + window),
                    "{name}: paths {:.3}–{:.3} m outside the window from {start:.3} m ({window:.3} m long)",
                    2.0 * near,
                    2.0 * far,
                );
                if near_only {
                    assert!(
                        2.0 * far >= start + window,
                        "{name} is listed in WRAPS ({why}) but fits its window: remove it there"
                    );
                }
            }
        }
    }
    assert!(count >= 5);
}

/// The bust: human scale (SPEC §9), within the triangle budget, closed and outward.
#[test]
fn bust_has_human_proportions() {
    let dir = scenes();
    ensure(&dir).unwrap();
    let soup = load_soup(&dir.join(beatnote_tools::BUST_GLB));
    let r = analyse_soup(&soup);
    assert!(r.triangles <= 300_000, "{} triangles", r.triangles);
    assert_eq!(r.degenerate, 0, "{r:?}");
    assert!(r.signed_volume > 0.0, "{r:?}");
    assert_eq!(r.unmatched_edges, 0, "surface nets leave no hole: {r:?}");
    let width = r.bounds_max[0] - r.bounds_min[0];
    assert!((0.43..0.48).contains(&width), "shoulders {width} m");
    assert!(r.bounds_min[1].abs() < 3e-3, "base at {}", r.bounds_min[1]);
    // Head: crown to chin along the face's front (rays down the midline x = 0, cast at
    // the triangles that straddle it).
    let soup: Vec<Tri> = soup
        .into_iter()
        .filter(|t| t.iter().any(|v| v[0] <= 0.0) && t.iter().any(|v| v[0] >= 0.0))
        .collect();
    let crown = r.bounds_max[1];
    let chin = (0..200)
        .map(|i| 0.30 + i as f64 * 0.0005)
        .find(|&y| surface_z(&soup, 0.0, y).is_some_and(|z| z > 0.06))
        .unwrap();
    let head = crown - chin;
    assert!(
        (0.21..0.25).contains(&head),
        "head {head} m (crown {crown}, chin {chin})"
    );
    // The face is in front of the neck: nose tip ahead of the chin, chin ahead of the neck.
    let nose = surface_z(&soup, 0.0, 0.42).unwrap();
    let neck = surface_z(&soup, 0.0, 0.30).unwrap();
    assert!(
        nose > 0.11 && nose - neck > 0.05,
        "nose {nose}, neck {neck}"
    );
}

/// The cached bust is what the generator makes now: a change of the generator's output
/// must come with a bump of `GENERATOR_VERSION`, or `ensure` would keep a stale cache.
#[test]
fn cached_bust_is_current() {
    let dir = scenes();
    ensure(&dir).unwrap();
    let fresh = beatnote_tools::bust_files(&BustParams::default()).unwrap();
    let cached = std::fs::read(dir.join(beatnote_tools::BUST_GLB)).unwrap();
    assert!(
        cached == fresh.glb,
        "scenes/bust/bust.glb differs from the generator's output: bump GENERATOR_VERSION \
         in tools/src/lib.rs"
    );
    assert!(fresh.triangles <= 300_000);
}
