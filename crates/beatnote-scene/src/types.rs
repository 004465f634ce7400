//! The resolved scene: what the renderer consumes. Built from a scene file by
//! `load_scene`, or directly in code (tests build analytic scenes this way).
//! All positions are world space, metres; the camera looks along `look_at_m - position_m`.

use std::path::PathBuf;

use beatnote_sensor::SensorConfig;
use glam::{DVec3, Vec3};

#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The scene file this came from, if any (for messages).
    pub source: Option<PathBuf>,
    /// Seed of every counter-based random stream of the render.
    pub seed: u64,
    pub camera: Camera,
    pub lights: Vec<Light>,
    pub geometry: Geometry,
    /// Indexed by `Geometry::material_index`.
    pub materials: Vec<Material>,
    pub film: Film,
    pub sensor: SensorConfig,
    pub output: OutputPaths,
}

/// How sub-pixel sample positions are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelSampling {
    /// One ray through the pixel centre (only with spp = 1): the analytic tests use it.
    Center,
    /// Low-discrepancy (R2) positions, rotated per pixel: a box pixel filter.
    Jittered,
}

/// Pinhole camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub position_m: DVec3,
    pub look_at_m: DVec3,
    /// Approximate up vector; orthogonalised against the view direction.
    pub up: DVec3,
    /// Full horizontal field of view (across the image width), degrees.
    pub fov_deg: f64,
    pub width_px: u32,
    pub height_px: u32,
    /// Samples per pixel.
    pub spp: u32,
    pub sampling: PixelSampling,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// Isotropic point light: intensity power_w / (4π) W/sr.
    Point { position_m: DVec3, power_w: f64 },
}

/// World-space triangle soup, f32 (full precision, never compressed).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Geometry {
    pub triangles: Vec<[Vec3; 3]>,
    /// Material of each triangle (index into `Scene::materials`).
    pub material_index: Vec<u32>,
    /// Triangles dropped while loading, with the reason.
    pub skipped_degenerate: usize,
    pub skipped_non_finite: usize,
}

/// Lambertian reflector at the sensor's (single) wavelength.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Diffuse albedo in [0, 1].
    pub albedo: f32,
}

/// Path-length histogram settings (names as in mitransient).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Film {
    /// Bin width in optical path length, metres.
    pub bin_width_opl_m: f64,
    pub temporal_bins: u32,
    pub origin: FilmOrigin,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FilmOrigin {
    /// Each pixel's histogram starts just below the path length of its first hit.
    FirstHit,
    /// Every pixel's histogram starts at the same path length.
    Fixed { start_opl_m: f64 },
}

/// Where a render writes its files.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputPaths {
    /// Directory (resolved: relative paths in the file are relative to the scene file).
    pub directory: PathBuf,
    /// File stem: `<directory>/<name>.exr` and `<name>.png`.
    pub name: String,
}

impl OutputPaths {
    pub fn depth_exr(&self) -> PathBuf {
        self.directory.join(format!("{}.exr", self.name))
    }
    pub fn preview_png(&self) -> PathBuf {
        self.directory.join(format!("{}.png", self.name))
    }
}
