//! The resolved scene: what the renderer consumes. Built from a scene file by
//! `load_scene`, or directly in code (tests build analytic scenes this way).
//! All positions are world space, metres; the camera looks along `look_at_m - position_m`.

use std::path::PathBuf;

use beatnote_sensor::SensorConfig;
use glam::{DMat3, DQuat, DVec3, Vec3};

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
    /// Per `[[mesh]]` entry of the scene file, the materials it gave its triangles
    /// (none for an entry whose file gave none). Empty for a scene built in code, where
    /// each material stands for one mesh.
    pub mesh_materials: Vec<Vec<u32>>,
    /// What the mesh files have that is not rendered (textures, vertex normals, ...)
    /// and what was cut out, one line each, naming the `[[mesh]]` entry and its file.
    pub load_notes: Vec<String>,
    pub film: Film,
    pub sensor: SensorConfig,
    pub output: OutputPaths,
    /// What moves, and how (SPEC §13); None: a static scene, rendered from one instant.
    pub motion: Option<crate::motion::Motion>,
}

impl Scene {
    /// The same scene placed elsewhere: every world position (camera, lights, geometry)
    /// moved by the rigid motion p ↦ `rotation` · p + `translation_m`, in f64, and the
    /// geometry re-anchored at the moved camera ([`DeviceFrame::of_camera`]). Renders
    /// of the two differ only by the f32 rounding of device coordinates that agree to
    /// f64 rounding, however large the translation.
    pub fn rigidly_moved(&self, rotation: DQuat, translation_m: DVec3) -> Scene {
        let moved = |p: DVec3| rotation * p + translation_m;
        let mut scene = self.clone();
        let camera = &mut scene.camera;
        camera.position_m = moved(camera.position_m);
        camera.look_at_m = moved(camera.look_at_m);
        camera.up = rotation * camera.up;
        for light in &mut scene.lights {
            match light {
                Light::Point { position_m, .. } => *position_m = moved(*position_m),
                Light::Spot {
                    position_m,
                    direction,
                    ..
                } => {
                    *position_m = moved(*position_m);
                    *direction = rotation * *direction;
                }
            }
        }
        let mut geometry = Geometry {
            frame: DeviceFrame::of_camera(&scene.camera),
            skipped_degenerate: self.geometry.skipped_degenerate,
            skipped_non_finite: self.geometry.skipped_non_finite,
            ..Geometry::default()
        };
        for (tri, &material) in self
            .geometry
            .world_triangles()
            .zip(&self.geometry.material_index)
        {
            geometry.push_world(tri.map(moved), material);
        }
        scene.geometry = geometry;
        if let Some(motion) = &mut scene.motion {
            for t in motion
                .meshes
                .iter_mut()
                .flatten()
                .chain(motion.camera.as_mut())
            {
                *t = t.rigidly_moved(rotation, translation_m);
            }
        }
        scene
    }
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

/// Triangle soup, f32 (full precision, never compressed), stored in the device frame
/// `frame`: a vertex's world position is `frame.to_world(v)`. Scene files anchor the
/// frame at the camera, so the f32 numbers are distances within the scene wherever the
/// world's origin is (SPEC §14).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Geometry {
    /// Where the f32 numbers are measured from. Scenes built in code keep the identity
    /// (their triangles are world positions).
    pub frame: DeviceFrame,
    pub triangles: Vec<[Vec3; 3]>,
    /// Material of each triangle (index into `Scene::materials`).
    pub material_index: Vec<u32>,
    /// Triangles dropped while loading, with the reason.
    pub skipped_degenerate: usize,
    pub skipped_non_finite: usize,
}

impl Geometry {
    /// Adds a triangle given in world space (f64): re-based into `frame` in f64, cast to
    /// f32, and kept when it is finite and has nonzero area *as stored* (the area test
    /// runs on the f32 vertices, widened to f64); otherwise counted as skipped.
    pub fn push_world(&mut self, world: [DVec3; 3], material: u32) {
        let v = world.map(|p| self.frame.to_device(p).as_vec3());
        if !v.iter().all(|p| p.is_finite()) {
            self.skipped_non_finite += 1;
            return;
        }
        let [a, b, c] = v.map(|p| p.as_dvec3());
        if (b - a).cross(c - a).length_squared() == 0.0 {
            self.skipped_degenerate += 1;
            return;
        }
        self.triangles.push(v);
        self.material_index.push(material);
    }

    /// The triangles' world positions (f64; exact for the identity frame).
    pub fn world_triangles(&self) -> impl Iterator<Item = [DVec3; 3]> + '_ {
        self.triangles
            .iter()
            .map(|t| t.map(|v| self.frame.to_world(v.as_dvec3())))
    }
}

/// A rigid frame for the numbers the device works in: device = `rotation` · (world −
/// `origin_m`), in f64. The tracer sees only device coordinates (f32), whose spacing is
/// then set by the scene's own extent, not by its distance from the world origin.
/// Every output is a length along rays (path, planar depth, bin origin), which a rigid
/// change of frame keeps, so no output depends on the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeviceFrame {
    /// World position of the device origin, metres.
    pub origin_m: DVec3,
    /// World → device rotation (orthonormal, determinant +1).
    pub rotation: DMat3,
}

impl Default for DeviceFrame {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl DeviceFrame {
    /// Device coordinates are world coordinates.
    pub const IDENTITY: Self = Self {
        origin_m: DVec3::ZERO,
        rotation: DMat3::IDENTITY,
    };

    /// The camera's own frame: origin at the camera (the lens centre), x right, y up,
    /// −z along the view direction. A rigid motion of the whole world (camera, lights
    /// and geometry together) leaves every device coordinate the same up to f64
    /// rounding, so it leaves the render the same up to the f32 rounding of those
    /// coordinates.
    pub fn of_camera(camera: &Camera) -> Self {
        let forward = (camera.look_at_m - camera.position_m).normalize();
        let right = forward.cross(camera.up).normalize();
        let up = right.cross(forward);
        Self {
            origin_m: camera.position_m,
            // Rows right, up, −forward: the inverse (transpose) of the camera's axes.
            rotation: DMat3::from_cols(right, up, -forward).transpose(),
        }
    }

    pub fn is_identity(&self) -> bool {
        *self == Self::IDENTITY
    }

    /// A world point in device coordinates. The identity frame returns `p` unchanged
    /// (bit for bit), so scenes built in code render as they always have.
    pub fn to_device(&self, p: DVec3) -> DVec3 {
        if self.is_identity() {
            return p;
        }
        self.rotation * (p - self.origin_m)
    }

    /// A world direction (or offset) in device coordinates.
    pub fn to_device_vector(&self, v: DVec3) -> DVec3 {
        if self.is_identity() {
            return v;
        }
        self.rotation * v
    }

    /// A device point in world coordinates.
    pub fn to_world(&self, p: DVec3) -> DVec3 {
        if self.is_identity() {
            return p;
        }
        self.rotation.transpose() * p + self.origin_m
    }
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
