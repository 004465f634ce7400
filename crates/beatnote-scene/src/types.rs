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
    /// How light paths are built: bounces, Russian roulette.
    pub integrator: Integrator,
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

/// Pinhole or thin-lens camera.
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
    pub lens: Lens,
}

/// The camera's aperture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lens {
    /// Every ray starts at `position_m`: everything is in focus.
    Pinhole,
    /// An ideal thin lens centred on `position_m`, perpendicular to the view direction:
    /// rays start on a disc of this diameter and converge on the plane at
    /// `focus_distance_m` (planar, along the view direction). Path lengths are those of
    /// an isochronous (ideal) lens: every ray from a point on the focus plane has the
    /// optical path of the ray through the lens centre.
    ThinLens {
        aperture_diameter_m: f64,
        focus_distance_m: f64,
    },
}

/// Path construction (`[integrator]` in the scene file).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Integrator {
    /// Most surface reflections on one path: 1 is direct light only (camera → surface →
    /// light), 2 adds one interreflection, and so on. Emitters seen directly always count.
    pub max_bounces: u32,
    /// Russian roulette may end a path once it has this many reflections (survival
    /// probability = path throughput); at or above `max_bounces` it never runs.
    pub rr_start_bounce: u32,
}

impl Default for Integrator {
    fn default() -> Self {
        Self {
            max_bounces: 1,
            rr_start_bounce: 3,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// Isotropic point light: intensity power_w / (4π) W/sr.
    Point { position_m: DVec3, power_w: f64 },
    /// Spot light (pbrt-v4's): intensity I₀ · smoothstep(cos cutoff, cos beam_width, cos θ)
    /// at angle θ off `direction`; full intensity inside `beam_width_deg`, none outside
    /// `cutoff_angle_deg` (both half-angles). I₀ is set so the total power is `power_w`:
    /// I₀ = P / (2π [(1 − cos β) + (cos β − cos γ)/2]), β = beam width, γ = cutoff.
    Spot {
        position_m: DVec3,
        /// Unit vector along the cone's axis.
        direction: DVec3,
        power_w: f64,
        cutoff_angle_deg: f64,
        beam_width_deg: f64,
    },
}

impl Light {
    pub fn position_m(&self) -> DVec3 {
        match self {
            Light::Point { position_m, .. } | Light::Spot { position_m, .. } => *position_m,
        }
    }

    /// On-axis radiant intensity, W/sr.
    pub fn peak_intensity_w_sr(&self) -> f64 {
        use std::f64::consts::{PI, TAU};
        match self {
            Light::Point { power_w, .. } => power_w / (4.0 * PI),
            Light::Spot {
                power_w,
                cutoff_angle_deg,
                beam_width_deg,
                ..
            } => {
                let cos_cut = cutoff_angle_deg.to_radians().cos();
                let cos_beam = beam_width_deg.to_radians().cos();
                power_w / (TAU * ((1.0 - cos_beam) + (cos_beam - cos_cut) / 2.0))
            }
        }
    }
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

/// How a surface reflects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaterialKind {
    /// Ideal diffuse: BRDF albedo/π.
    Lambertian,
    /// Perfect specular reflection with reflectance `albedo`.
    Mirror,
    /// Rough microfacet reflector: GGX normal distribution with α = roughness², Smith
    /// height-correlated masking-shadowing, Schlick Fresnel with F₀ = albedo.
    Ggx,
}

/// A surface at the sensor's (single) wavelength. Surfaces are two-sided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    pub kind: MaterialKind,
    /// In [0, 1]: diffuse albedo (Lambertian), reflectance (mirror), F₀ (GGX).
    pub albedo: f32,
    /// GGX roughness in (0, 1] (α = roughness²); unused by the other kinds.
    pub roughness: f32,
    /// Radiance emitted by both faces, W·m⁻²·sr⁻¹ (an area light when > 0).
    pub emission_w_m2_sr: f32,
}

impl Material {
    /// A non-emitting Lambertian reflector.
    pub fn lambertian(albedo: f32) -> Self {
        Self {
            kind: MaterialKind::Lambertian,
            albedo,
            roughness: 1.0,
            emission_w_m2_sr: 0.0,
        }
    }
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
