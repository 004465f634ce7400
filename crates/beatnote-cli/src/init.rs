//! `beatnote init [DIR]`: a commented starter scene with its meshes that renders as is —
//! a 20 cm block on a floor 1.2 m below a camera looking down at it, a 120 MHz
//! 4-bucket homodyne camera, and in comments what to change for a GHz cascade.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// The starter scene file.
pub const SCENE_TOML: &str = r#"# A starter scene (written by `beatnote init`): a 20 cm block on a floor, seen from
# 1.2 m above by a 120 MHz 4-bucket homodyne camera with its light at the camera.
# Render it with `beatnote render scene.toml`; the depth EXR and a PNG preview go to
# out/. Every key, its unit and default: docs/scene-format.md in beatnote's repository.
version = 1
seed = 1                      # same scene + seed → the same file, whatever the tiling

[camera]
position_m = [0.0, 1.2, 0.6]
look_at_m = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_deg = 50.0                # horizontal
resolution = [160, 120]
spp = 16                      # samples per pixel
sampling = "jittered"         # or "center": one ray through each pixel centre

[[light]]
type = "point"
power_w = 1.0                 # omitted position_m: co-located with the camera

[[mesh]]                      # OBJ, glTF/GLB; transforms: translation_m, rotation_deg, scale
file = "floor.obj"
albedo = 0.5                  # Lambertian reflectance

[[mesh]]
file = "block.obj"
albedo = 0.8

[integrator]
max_bounces = 1               # 1: direct light only; more: multipath (global illumination)

[film]                        # the per-pixel path-length histogram
bin_width_opl_m = 1e-3
temporal_bins = 256
origin = "first_hit"

[sensor]
type = "homodyne"
waveform = "sine"             # or "square" (Kinect-like cyclic error)
frequencies_hz = [120e6]      # one measurement per frequency, unwrapped coarse to fine
phase_steps_deg = [0, 90, 180, 270]
range_min_m = 0.8             # unambiguous paths [2 · 0.8 m, + c/f) = [1.6 m, 4.1 m)
# A GHz cascade instead (the paper's heterodyne camera): delete the four homodyne keys
# above and give
#   type = "cascade"
#   frame_rate_hz = 40
#   frames = 4
#   range_min_m = 1.28       # 1 GHz: 30 cm of path, so put the window around the block
#   [[sensor.emit]]
#   kind = "mach_zehnder"
#   frequency_hz = 1e9
#   [[sensor.demod]]
#   kind = "mach_zehnder"
#   frequency_hz = 1000000010   # a 10 Hz beat
# `beatnote spectrum scene.toml` prints what such a sensor sees before you render.

[output]
directory = "out"             # relative to this file
name = "starter"
"#;

/// A 2 m × 2 m floor at y = 0, facing up.
pub const FLOOR_OBJ: &str = "# floor: 2 m x 2 m at y = 0, facing +y (two triangles)
v -1 0 -1
v  1 0 -1
v  1 0  1
v -1 0  1
f 1 3 2
f 1 4 3
";

/// A 20 cm cube standing on the floor at the origin.
pub const BLOCK_OBJ: &str = "# block: a 20 cm cube on the floor (12 triangles, outward normals)
v -0.1 0   -0.1
v  0.1 0   -0.1
v  0.1 0.2 -0.1
v -0.1 0.2 -0.1
v -0.1 0    0.1
v  0.1 0    0.1
v  0.1 0.2  0.1
v -0.1 0.2  0.1
f 1 3 2
f 1 4 3
f 5 6 7
f 5 7 8
f 1 5 8
f 1 8 4
f 2 3 7
f 2 7 6
f 4 8 7
f 4 7 3
f 1 2 6
f 1 6 5
";

/// Writes the starter scene and its meshes into `dir` (created if missing); refuses,
/// naming the file, when any of them exists (nothing is overwritten). Returns the files.
pub fn init(dir: &Path) -> Result<Vec<PathBuf>> {
    let files = [
        ("scene.toml", SCENE_TOML),
        ("floor.obj", FLOOR_OBJ),
        ("block.obj", BLOCK_OBJ),
    ];
    for (name, _) in &files {
        let path = dir.join(name);
        anyhow::ensure!(
            !path.exists(),
            "{} exists: beatnote init overwrites nothing; choose another directory (beatnote init DIR)",
            path.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    files
        .iter()
        .map(|(name, text)| {
            let path = dir.join(name);
            beatnote_output::write_atomic(&path, |w| w.write_all(text.as_bytes()))
                .with_context(|| format!("writing {}", path.display()))?;
            Ok(path)
        })
        .collect()
}
