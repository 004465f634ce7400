//! Rendering a scene that was loaded (and possibly changed) in code, through the same
//! stages and the same EXR layout as `beatnote render` (`beatnote_cli::pipeline`), for
//! the figures and the golden-image tests.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use beatnote_cli::pipeline::{depth_image, render_in_memory};
use beatnote_gpu::{GpuContext, RenderOptions};
use beatnote_output::ExrImage;
use beatnote_scene::Scene;
use glam::DVec3;

/// A render held in memory: the EXR `beatnote render` would write, and its time.
pub struct Rendered {
    pub image: ExrImage,
    pub seconds: f64,
    /// Traces of a scene in motion (0: static).
    pub traces: u32,
}

impl Rendered {
    /// A channel of the image (they are all present).
    pub fn channel(&self, name: &str) -> &[f32] {
        self.image
            .channel(name)
            .unwrap_or_else(|| panic!("render has no channel {name}"))
    }
    pub fn width(&self) -> usize {
        self.image.width
    }
    pub fn height(&self) -> usize {
        self.image.height
    }
}

/// Loads a scene file (the bust mesh must exist: see [`crate::ensure`]).
pub fn load(path: &Path) -> Result<Scene> {
    beatnote_scene::load_scene(path).with_context(|| format!("loading {}", path.display()))
}

/// Renders `scene` as `beatnote render` does, into the EXR's channels in memory (no
/// file is written).
pub fn render_channels(ctx: &GpuContext, scene: &Scene) -> Result<Rendered> {
    let start = Instant::now();
    let r = render_in_memory(ctx, scene, &RenderOptions::default())?;
    Ok(Rendered {
        image: depth_image(scene, &r.result, &r.valid),
        seconds: start.elapsed().as_secs_f64(),
        traces: r.result.stats.motion_traces,
    })
}

/// Sets the resolution to `width` × `height` pixels, keeping the horizontal field of
/// view (so each pixel sees more of the scene).
pub fn set_resolution(scene: &mut Scene, width: u32, height: u32) {
    scene.camera.width_px = width;
    scene.camera.height_px = height;
}

/// Scales every vertex's offset from the camera by `factor`: the image stays the same
/// and every depth (and path) is multiplied by `factor`.
pub fn scale_depth_about_camera(scene: &mut Scene, factor: f64) {
    // The triangles are stored in the device frame: the camera's position there.
    let eye = scene.geometry.frame.to_device(scene.camera.position_m);
    for tri in &mut scene.geometry.triangles {
        for v in tri.iter_mut() {
            let p: DVec3 = eye + (v.as_dvec3() - eye) * factor;
            *v = p.as_vec3();
        }
    }
}
