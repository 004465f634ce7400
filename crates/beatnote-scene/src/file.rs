//! The TOML scene file (schema version 1): strict parsing, validation with
//! `file:line:col: field: message` errors, and resolution into a [`Scene`].
//!
//! Parsing goes in three passes over the text, each cheap: a syntax pass that keeps the
//! spanned document (used to name the field at an error's position), a version probe
//! (so a future schema reports "unsupported version" rather than a pile of unknown keys),
//! and the strict serde pass. Validated values are `Spanned` so range errors point at them.

use std::ops::Range;
use std::path::{Path, PathBuf};

use beatnote_sensor::SensorConfig;
use glam::{DMat3, DMat4, DVec3};
use serde::de::{self, IgnoredAny};
use serde::{Deserialize, Deserializer};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::error::{Location, SceneError};
use crate::mesh::load_mesh;
use crate::types::*;

mod hints;
mod motion_keys;

#[cfg(test)]
use hints::edit_distance;
use hints::{suggestion, type_hint, unit_of};

/// Scene file schema versions this crate reads.
pub const SUPPORTED_VERSIONS: &[i64] = &[1];

/// Largest `integrator.max_bounces`.
pub const MAX_BOUNCES: u32 = 64;

/// Largest `motion.substeps` (traces per frame exposure).
pub const MAX_MOTION_SUBSTEPS: u32 = 1024;

/// Reads and resolves a scene file; mesh and output paths are relative to its directory.
/// Messages name the file as `path` is written.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let bytes = std::fs::read(path).map_err(|error| SceneError::Read {
        path: path.to_owned(),
        error,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        // Located at the first byte that is not UTF-8 (the text before it is).
        let valid = e.utf8_error().valid_up_to();
        let prefix = std::str::from_utf8(&e.as_bytes()[..valid]).unwrap_or_default();
        SceneError::Syntax {
            location: Location::at(&path.display().to_string(), prefix, valid),
            field: crate::error::syntax_field(prefix, valid),
            message: format!(
                "byte 0x{:02x} is not UTF-8 text; save the file as UTF-8",
                e.as_bytes()[valid]
            ),
        }
    })?;
    let scene_dir = path.parent().unwrap_or(Path::new(""));
    let mut scene = parse_scene_str(&text, scene_dir, &path.display().to_string())?;
    scene.source = Some(path.to_owned());
    Ok(scene)
}

/// Parses scene-file text. Meshes are loaded and the output directory resolved relative to
/// `scene_dir`; `display_name` is the file name used in messages and, through its stem,
/// the default output name. `Scene::source` is left `None`.
pub fn parse_scene_str(
    text: &str,
    scene_dir: &Path,
    display_name: &str,
) -> Result<Scene, SceneError> {
    let cx = Context {
        text,
        file: display_name,
        doc: parse_syntax(text, display_name)?,
    };
    cx.check_version()?;
    let raw: RawScene = toml::from_str(text).map_err(|e| cx.de_error(&e))?;
    cx.resolve(raw, scene_dir)
}

fn parse_syntax<'i>(text: &'i str, file: &str) -> Result<DeTable<'i>, SceneError> {
    DeTable::parse(text).map(Spanned::into_inner).map_err(|e| {
        let offset = e.span().map_or(0, |s| s.start);
        SceneError::Syntax {
            location: Location::at(file, text, offset),
            field: crate::error::syntax_field(text, offset),
            message: e.message().to_owned(),
        }
    })
}

// ---------------------------------------------------------------------------------------
// The file as written. Everything is `deny_unknown_fields`; `Spanned` where validated.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    /// Checked by the version probe before this pass.
    #[serde(rename = "version")]
    _version: IgnoredAny,
    #[serde(default)]
    seed: u64,
    camera: RawCamera,
    #[serde(default)]
    integrator: Option<RawIntegrator>,
    #[serde(default)]
    light: Vec<RawLight>,
    #[serde(default)]
    mesh: Vec<RawMesh>,
    film: RawFilm,
    sensor: Spanned<SensorConfig>,
    #[serde(default)]
    output: RawOutput,
    motion: Option<Spanned<RawMotion>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMotion {
    substeps: Option<Spanned<u32>>,
}

/// `[[mesh.keyframe]]` / `[[camera.keyframe]]`: moved and turned from the file's pose.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKeyframe {
    time_s: Spanned<f64>,
    offset_m: Option<Spanned<[f64; 3]>>,
    rotation_deg: Option<Spanned<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    position_m: Spanned<[f64; 3]>,
    look_at_m: Spanned<[f64; 3]>,
    up: Option<Spanned<[f64; 3]>>,
    fov_deg: Spanned<f64>,
    resolution: Spanned<[u32; 2]>,
    spp: Option<Spanned<u32>>,
    sampling: Option<Spanned<RawSampling>>,
    aperture_diameter_m: Option<Spanned<f64>>,
    focus_distance_m: Option<Spanned<f64>>,
    velocity_m_s: Option<Spanned<[f64; 3]>>,
    angular_velocity_deg_s: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    keyframe: Vec<RawKeyframe>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIntegrator {
    max_bounces: Option<Spanned<u32>>,
    rr_start_bounce: Option<Spanned<u32>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum RawSampling {
    Center,
    Jittered,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLight {
    #[serde(rename = "type")]
    kind: Spanned<LightKind>,
    power_w: Spanned<f64>,
    position_m: Option<Spanned<[f64; 3]>>,
    /// Spot only.
    direction: Option<Spanned<[f64; 3]>>,
    cutoff_angle_deg: Option<Spanned<f64>>,
    beam_width_deg: Option<Spanned<f64>>,
    /// Default: true when `position_m` is omitted (the light sits at the camera).
    moves_with_camera: Option<bool>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum LightKind {
    Point,
    Spot,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMesh {
    file: Spanned<String>,
    material: Option<Spanned<RawMaterialKind>>,
    albedo: Option<Spanned<f64>>,
    roughness: Option<Spanned<f64>>,
    emission_w_m2_sr: Option<Spanned<f64>>,
    translation_m: Option<Spanned<[f64; 3]>>,
    rotation_deg: Option<Spanned<[f64; 3]>>,
    scale: Option<Spanned<Scale>>,
    velocity_m_s: Option<Spanned<[f64; 3]>>,
    angular_velocity_deg_s: Option<Spanned<[f64; 3]>>,
    pivot_m: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    keyframe: Vec<RawKeyframe>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum RawMaterialKind {
    Lambertian,
    Mirror,
    Ggx,
}

/// A `[[mesh]]` entry's validated fields (everything but the file).
struct MeshEntry {
    transform: DMat4,
    /// None: the mesh file's albedo, else 0.5.
    albedo: Option<f32>,
    kind: MaterialKind,
    roughness: f32,
    emission_w_m2_sr: f32,
}

/// `scale = 2.0` or `scale = [sx, sy, sz]`. Hand-written (not `untagged`) so a wrong value
/// gets a message saying what is expected and keeps its span.
struct Scale([f64; 3]);

impl<'de> Deserialize<'de> for Scale {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ScaleVisitor;
        impl<'de> de::Visitor<'de> for ScaleVisitor {
            type Value = Scale;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an array [sx, sy, sz]")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Scale, E> {
                Ok(Scale([v; 3]))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Scale, E> {
                Ok(Scale([v as f64; 3]))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Scale, E> {
                Ok(Scale([v as f64; 3]))
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, seq: A) -> Result<Scale, A::Error> {
                Deserialize::deserialize(de::value::SeqAccessDeserializer::new(seq)).map(Scale)
            }
        }
        deserializer.deserialize_any(ScaleVisitor)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFilm {
    bin_width_opl_m: Spanned<f64>,
    temporal_bins: Spanned<u32>,
    origin: Option<Spanned<RawOrigin>>,
    start_opl_m: Option<Spanned<f64>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum RawOrigin {
    FirstHit,
    Fixed,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    directory: Option<Spanned<String>>,
    name: Option<Spanned<String>>,
}

/// Only `version`, read leniently (other keys ignored) before the strict pass.
#[derive(Deserialize)]
struct VersionProbe {
    version: Option<Spanned<toml::Value>>,
}

// ---------------------------------------------------------------------------------------

struct Context<'a> {
    text: &'a str,
    file: &'a str,
    doc: DeTable<'a>,
}

impl Context<'_> {
    fn invalid(
        &self,
        span: Range<usize>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> SceneError {
        SceneError::Invalid {
            location: Location::at(self.file, self.text, span.start),
            field: field.into(),
            message: message.into(),
        }
    }

    fn check_version(&self) -> Result<(), SceneError> {
        let probe: VersionProbe = toml::from_str(self.text).map_err(|e| self.de_error(&e))?;
        let supported = SUPPORTED_VERSIONS
            .iter()
            .map(i64::to_string)
            .collect::<Vec<_>>()
            .join(", ");
        let Some(version) = probe.version else {
            return Err(self.invalid(
                0..0,
                "version",
                format!("missing; start the file with `version = 1` (supported: {supported})"),
            ));
        };
        match version.get_ref() {
            toml::Value::Integer(v) if SUPPORTED_VERSIONS.contains(v) => Ok(()),
            toml::Value::Integer(v) => Err(self.invalid(
                version.span(),
                "version",
                format!("scene file version {v} is not supported; supported versions: {supported}"),
            )),
            other => Err(self.invalid(
                version.span(),
                "version",
                format!(
                    "must be an integer (supported versions: {supported}), not a {}",
                    other.type_str()
                ),
            )),
        }
    }

    /// A serde error: locate it, name the field from the spanned document, add a
    /// "did you mean" for unknown keys and variants.
    fn de_error(&self, error: &toml::de::Error) -> SceneError {
        let span = error.span().unwrap_or(0..0);
        let mut field = field_at(&self.doc, &span);
        let mut message = error.message().to_owned();
        // Missing-field errors point at the table; name the field that is missing.
        if let Some(missing) = message
            .strip_prefix("missing field `")
            .and_then(|rest| rest.split('`').next())
        {
            field = join(&field, missing);
        }
        if let Some(suggestion) = suggestion(&message) {
            message.push_str(&format!("; did you mean `{suggestion}`?"));
            // `fov_rad` for `fov_deg`: the value needs converting, not just the key.
            let unknown = message.split('`').nth(1).unwrap_or("").to_owned();
            // Only a misplaced underscore (`velocity_ms`): the same unit, spelt otherwise.
            let respelt = unknown.replace('_', "") == suggestion.replace('_', "");
            if let (Some(want), Some(given)) = (unit_of(&suggestion), unit_of(&unknown))
                && want != given
                && !respelt
            {
                message.push_str(&format!(
                    " (units are part of the key: `{suggestion}` is in {want}, not {given}; \
                     convert the value)"
                ));
            }
        }
        if let Some(hint) = type_hint(&field, &message) {
            message.push_str(&hint);
        }
        if field.is_empty() {
            field.push_str("(file)");
        }
        self.invalid(span, field, message)
    }

    fn finite3(&self, v: &Spanned<[f64; 3]>, field: &str) -> Result<DVec3, SceneError> {
        let a = *v.get_ref();
        if a.iter().all(|x| x.is_finite()) {
            Ok(DVec3::from_array(a))
        } else {
            Err(self.invalid(v.span(), field, format!("{a:?} must be finite")))
        }
    }

    fn resolve(&self, raw: RawScene, scene_dir: &Path) -> Result<Scene, SceneError> {
        let camera = self.camera(&raw.camera)?;
        let integrator = self.integrator(raw.integrator.as_ref())?;
        let lights = raw
            .light
            .iter()
            .enumerate()
            .map(|(i, light)| self.light(light, i, &camera))
            .collect::<Result<Vec<_>, _>>()?;
        let film = self.film(&raw.film)?;
        let sensor = self.sensor(raw.sensor)?;
        let output = self.output(&raw.output, scene_dir)?;
        // Entry fields first, so a typo is reported before a slow mesh load.
        let entries = raw
            .mesh
            .iter()
            .enumerate()
            .map(|(i, mesh)| self.mesh_entry(mesh, i))
            .collect::<Result<Vec<_>, _>>()?;
        if lights.is_empty() && !entries.iter().any(|e| e.emission_w_m2_sr > 0.0) {
            return Err(self.invalid(
                0..0,
                "light",
                "the scene has no light; add a [[light]] table with type = \"point\" and power_w \
                 (or a [[mesh]] with emission_w_m2_sr > 0)",
            ));
        }
        // Anchored at the camera: device numbers are distances within the scene.
        let mut geometry = Geometry {
            frame: DeviceFrame::of_camera(&camera),
            ..Geometry::default()
        };
        // A mesh turns about its own origin unless it names a pivot.
        let translations: Vec<DVec3> = entries
            .iter()
            .map(|e| e.transform.w_axis.truncate())
            .collect();
        let mut materials = Vec::with_capacity(raw.mesh.len());
        for (i, (entry, fields)) in raw.mesh.iter().zip(entries).enumerate() {
            let path = scene_dir.join(entry.file.get_ref());
            let mesh = load_mesh(&path).map_err(|error| SceneError::Mesh {
                location: Location::at(self.file, self.text, entry.file.span().start),
                field: format!("mesh[{i}].file"),
                path: path.clone(),
                error: Box::new(error),
            })?;
            // One material per [[mesh]] entry: its albedo, else the file's first material's,
            // else 0.5. Per-face materials inside a file are not distinguished.
            let albedo = fields.albedo.or(mesh.albedo).unwrap_or(0.5);
            materials.push(Material {
                kind: fields.kind,
                albedo,
                roughness: fields.roughness,
                emission_w_m2_sr: fields.emission_w_m2_sr,
            });
            append_triangles(&mut geometry, &mesh.triangles, &fields.transform, i as u32);
        }
        let motion = self.motion(
            &raw.camera,
            &raw.mesh,
            &raw.light,
            raw.motion.as_ref(),
            &camera,
            &translations,
        )?;
        Ok(Scene {
            source: None,
            seed: raw.seed,
            camera,
            integrator,
            lights,
            geometry,
            materials,
            film,
            sensor,
            output,
            motion,
        })
    }

    fn camera(&self, raw: &RawCamera) -> Result<Camera, SceneError> {
        let position_m = self.finite3(&raw.position_m, "camera.position_m")?;
        let look_at_m = self.finite3(&raw.look_at_m, "camera.look_at_m")?;
        let direction = look_at_m - position_m;
        if direction.length_squared() == 0.0 {
            return Err(self.invalid(
                raw.look_at_m.span(),
                "camera.look_at_m",
                "equals camera.position_m, so the camera has no view direction",
            ));
        }
        let up = match &raw.up {
            Some(up) => self.finite3(up, "camera.up")?,
            None => DVec3::Y,
        };
        let sine = direction.cross(up).length() / (direction.length() * up.length());
        if sine.is_nan() || sine <= 1e-9 {
            let (span, what) = match &raw.up {
                Some(s) => (s.span(), format!("{:?}", s.get_ref())),
                None => (raw.look_at_m.span(), "the default [0, 1, 0]".to_owned()),
            };
            return Err(self.invalid(
                span,
                "camera.up",
                format!(
                    "{what} is zero or parallel to the view direction (look_at_m - position_m); \
                     set camera.up to a vector across it"
                ),
            ));
        }
        let fov_deg = *raw.fov_deg.get_ref();
        if !(fov_deg > 0.0 && fov_deg < 180.0) {
            return Err(self.invalid(
                raw.fov_deg.span(),
                "camera.fov_deg",
                format!("{fov_deg} must be in (0, 180) degrees"),
            ));
        }
        let [width_px, height_px] = *raw.resolution.get_ref();
        if width_px == 0 || height_px == 0 {
            return Err(self.invalid(
                raw.resolution.span(),
                "camera.resolution",
                format!(
                    "[{width_px}, {height_px}]: width and height must each be at least 1 pixel"
                ),
            ));
        }
        let spp = raw.spp.as_ref().map_or(1, |s| *s.get_ref());
        if spp == 0 {
            let span = raw.spp.as_ref().map_or(0..0, Spanned::span);
            return Err(self.invalid(span, "camera.spp", "0 samples per pixel; use at least 1"));
        }
        let sampling = match raw.sampling.as_ref() {
            Some(s) if *s.get_ref() == RawSampling::Center => {
                if spp > 1 {
                    return Err(self.invalid(
                        s.span(),
                        "camera.sampling",
                        format!(
                            "\"center\" with spp = {spp} would trace the same ray {spp} times; \
                             use sampling = \"jittered\" or spp = 1"
                        ),
                    ));
                }
                PixelSampling::Center
            }
            _ => PixelSampling::Jittered,
        };
        let lens = self.lens(raw, sampling)?;
        Ok(Camera {
            position_m,
            look_at_m,
            up,
            fov_deg,
            width_px,
            height_px,
            spp,
            sampling,
            lens,
        })
    }

    /// `aperture_diameter_m` and `focus_distance_m` together make a thin lens.
    fn lens(&self, raw: &RawCamera, sampling: PixelSampling) -> Result<Lens, SceneError> {
        match (&raw.aperture_diameter_m, &raw.focus_distance_m) {
            (None, None) => Ok(Lens::Pinhole),
            (Some(a), None) => Err(self.invalid(
                a.span(),
                "camera.focus_distance_m",
                "a thin lens (aperture_diameter_m) needs focus_distance_m, the distance (m) \
                 along the view direction of the plane in focus",
            )),
            (None, Some(f)) => Err(self.invalid(
                f.span(),
                "camera.focus_distance_m",
                "only used with aperture_diameter_m (a thin lens); remove it or add the aperture",
            )),
            (Some(a), Some(f)) => {
                let aperture = *a.get_ref();
                if !(aperture.is_finite() && aperture >= 0.0) {
                    return Err(self.invalid(
                        a.span(),
                        "camera.aperture_diameter_m",
                        format!("{aperture} m must be finite and at least 0 (0: pinhole)"),
                    ));
                }
                let focus = *f.get_ref();
                if !(focus.is_finite() && focus > 0.0) {
                    return Err(self.invalid(
                        f.span(),
                        "camera.focus_distance_m",
                        format!("{focus} m must be positive and finite"),
                    ));
                }
                if aperture == 0.0 {
                    return Ok(Lens::Pinhole);
                }
                if sampling == PixelSampling::Center {
                    let span = raw.sampling.as_ref().map_or(a.span(), Spanned::span);
                    return Err(self.invalid(
                        span,
                        "camera.sampling",
                        "\"center\" traces only the lens centre; a thin lens needs \
                         sampling = \"jittered\" (and spp > 1 to show its blur)",
                    ));
                }
                Ok(Lens::ThinLens {
                    aperture_diameter_m: aperture,
                    focus_distance_m: focus,
                })
            }
        }
    }

    fn integrator(&self, raw: Option<&RawIntegrator>) -> Result<Integrator, SceneError> {
        let mut out = Integrator::default();
        let Some(raw) = raw else {
            return Ok(out);
        };
        if let Some(b) = &raw.max_bounces {
            out.max_bounces = *b.get_ref();
            if !(1..=MAX_BOUNCES).contains(&out.max_bounces) {
                return Err(self.invalid(
                    b.span(),
                    "integrator.max_bounces",
                    format!(
                        "{} must be in 1..={MAX_BOUNCES} (1: direct light only)",
                        out.max_bounces
                    ),
                ));
            }
        }
        if let Some(r) = &raw.rr_start_bounce {
            out.rr_start_bounce = *r.get_ref();
            if out.rr_start_bounce == 0 {
                return Err(self.invalid(
                    r.span(),
                    "integrator.rr_start_bounce",
                    "0: Russian roulette can start after the first reflection at the earliest; \
                     use at least 1 (or max_bounces or more to turn it off)",
                ));
            }
        }
        Ok(out)
    }

    fn light(&self, raw: &RawLight, i: usize, camera: &Camera) -> Result<Light, SceneError> {
        let power_w = *raw.power_w.get_ref();
        if !(power_w.is_finite() && power_w > 0.0) {
            return Err(self.invalid(
                raw.power_w.span(),
                format!("light[{i}].power_w"),
                format!("{power_w} W must be positive and finite"),
            ));
        }
        let position_m = match &raw.position_m {
            Some(p) => self.finite3(p, &format!("light[{i}].position_m"))?,
            None => camera.position_m,
        };
        let field = |name: &str| format!("light[{i}].{name}");
        match raw.kind.get_ref() {
            LightKind::Point => {
                let spot_only = [
                    ("direction", raw.direction.as_ref().map(Spanned::span)),
                    (
                        "cutoff_angle_deg",
                        raw.cutoff_angle_deg.as_ref().map(Spanned::span),
                    ),
                    (
                        "beam_width_deg",
                        raw.beam_width_deg.as_ref().map(Spanned::span),
                    ),
                ];
                if let Some((name, Some(span))) = spot_only.into_iter().find(|(_, s)| s.is_some()) {
                    return Err(self.invalid(
                        span,
                        field(name),
                        "only used with type = \"spot\"; remove it or make the light a spot",
                    ));
                }
                Ok(Light::Point {
                    position_m,
                    power_w,
                })
            }
            LightKind::Spot => {
                let direction = match &raw.direction {
                    Some(d) => {
                        let v = self.finite3(d, &field("direction"))?;
                        if v.length_squared() == 0.0 {
                            return Err(self.invalid(
                                d.span(),
                                field("direction"),
                                "[0, 0, 0] has no direction",
                            ));
                        }
                        v.normalize()
                    }
                    None => (camera.look_at_m - camera.position_m).normalize(),
                };
                let cutoff_angle_deg = match &raw.cutoff_angle_deg {
                    Some(c) => {
                        let v = *c.get_ref();
                        if !(v > 0.0 && v < 180.0) {
                            return Err(self.invalid(
                                c.span(),
                                field("cutoff_angle_deg"),
                                format!("{v} must be in (0, 180) degrees (half-angle of the cone)"),
                            ));
                        }
                        v
                    }
                    None => 20.0,
                };
                let beam_width_deg = match &raw.beam_width_deg {
                    Some(b) => {
                        let v = *b.get_ref();
                        if !(v > 0.0 && v <= cutoff_angle_deg) {
                            return Err(self.invalid(
                                b.span(),
                                field("beam_width_deg"),
                                format!(
                                    "{v} must be in (0, cutoff_angle_deg = {cutoff_angle_deg}] degrees"
                                ),
                            ));
                        }
                        v
                    }
                    None => 0.75 * cutoff_angle_deg,
                };
                Ok(Light::Spot {
                    position_m,
                    direction,
                    power_w,
                    cutoff_angle_deg,
                    beam_width_deg,
                })
            }
        }
    }

    fn film(&self, raw: &RawFilm) -> Result<Film, SceneError> {
        let bin_width_opl_m = *raw.bin_width_opl_m.get_ref();
        if !(bin_width_opl_m.is_finite() && bin_width_opl_m > 0.0) {
            return Err(self.invalid(
                raw.bin_width_opl_m.span(),
                "film.bin_width_opl_m",
                format!("{bin_width_opl_m} m must be positive and finite"),
            ));
        }
        let temporal_bins = *raw.temporal_bins.get_ref();
        if temporal_bins == 0 {
            return Err(self.invalid(
                raw.temporal_bins.span(),
                "film.temporal_bins",
                "0 bins; use at least 1",
            ));
        }
        let fixed = raw
            .origin
            .as_ref()
            .filter(|o| *o.get_ref() == RawOrigin::Fixed);
        let origin = match (fixed, &raw.start_opl_m) {
            (None, None) => FilmOrigin::FirstHit,
            (None, Some(start)) => {
                return Err(self.invalid(
                    start.span(),
                    "film.start_opl_m",
                    "only used with origin = \"fixed\"; remove it or set origin = \"fixed\"",
                ));
            }
            (Some(origin), None) => {
                return Err(self.invalid(
                    origin.span(),
                    "film.start_opl_m",
                    "origin = \"fixed\" needs start_opl_m, the path length (m) where bin 0 starts",
                ));
            }
            (Some(_), Some(start)) => {
                let start_opl_m = *start.get_ref();
                if !(start_opl_m.is_finite() && start_opl_m >= 0.0) {
                    return Err(self.invalid(
                        start.span(),
                        "film.start_opl_m",
                        format!("{start_opl_m} m must be finite and at least 0"),
                    ));
                }
                FilmOrigin::Fixed { start_opl_m }
            }
        };
        Ok(Film {
            bin_width_opl_m,
            temporal_bins,
            origin,
        })
    }

    /// Validates the sensor and reports at the offending key's value when it is written,
    /// else at the `[sensor]` table (a defaulted field).
    fn sensor(&self, raw: Spanned<SensorConfig>) -> Result<SensorConfig, SceneError> {
        let span = raw.span();
        let sensor = raw.into_inner();
        if let Err(e) = sensor.validate() {
            // The field is a path below `sensor`: `frame_rate_hz`, `emit[1].duty`.
            let mut node = self.doc.get("sensor");
            for part in e.field.split('.') {
                let (key, index) = match part.split_once('[') {
                    Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
                    None => (part, None),
                };
                node = node.and_then(|n| n.get_ref().get(key));
                if let Some(i) = index {
                    node = node
                        .and_then(|n| n.get_ref().as_array())
                        .and_then(|a| a.get(i));
                }
            }
            let span = node.map_or(span, Spanned::span);
            return Err(self.invalid(span, format!("sensor.{}", e.field), e.message));
        }
        Ok(sensor)
    }

    fn output(&self, raw: &RawOutput, scene_dir: &Path) -> Result<OutputPaths, SceneError> {
        let directory = raw
            .directory
            .as_ref()
            .map_or_else(|| PathBuf::from("out"), |d| PathBuf::from(d.get_ref()));
        let name = match &raw.name {
            Some(name) => {
                let n = name.get_ref();
                if n.is_empty() || n.contains(['/', '\\']) || n == "." || n == ".." {
                    return Err(self.invalid(
                        name.span(),
                        "output.name",
                        format!("{n:?} must be a plain file stem (no directory separators)"),
                    ));
                }
                n.clone()
            }
            None => Path::new(self.file)
                .file_stem()
                .and_then(|s| s.to_str())
                .filter(|s| !s.is_empty())
                .unwrap_or("scene")
                .to_owned(),
        };
        Ok(OutputPaths {
            directory: scene_dir.join(directory),
            name,
        })
    }

    /// The entry's transform and material, validated.
    fn mesh_entry(&self, raw: &RawMesh, i: usize) -> Result<MeshEntry, SceneError> {
        let field = |name: &str| format!("mesh[{i}].{name}");
        let albedo = match &raw.albedo {
            Some(a) => {
                let v = *a.get_ref();
                if !(0.0..=1.0).contains(&v) {
                    return Err(self.invalid(
                        a.span(),
                        field("albedo"),
                        format!("{v} must be in [0, 1]"),
                    ));
                }
                Some(v as f32)
            }
            None => None,
        };
        let kind = match raw.material.as_ref().map(Spanned::get_ref) {
            None | Some(RawMaterialKind::Lambertian) => MaterialKind::Lambertian,
            Some(RawMaterialKind::Mirror) => MaterialKind::Mirror,
            Some(RawMaterialKind::Ggx) => MaterialKind::Ggx,
        };
        let roughness = match (&raw.roughness, kind) {
            (Some(r), MaterialKind::Ggx) => {
                let v = *r.get_ref();
                if !(v > 0.0 && v <= 1.0) {
                    return Err(self.invalid(
                        r.span(),
                        field("roughness"),
                        format!("{v} must be in (0, 1] (α = roughness²; use material = \"mirror\" for 0)"),
                    ));
                }
                v as f32
            }
            (Some(r), _) => {
                return Err(self.invalid(
                    r.span(),
                    field("roughness"),
                    "only used with material = \"ggx\"",
                ));
            }
            (None, MaterialKind::Ggx) => {
                let span = raw.material.as_ref().map_or(0..0, Spanned::span);
                return Err(self.invalid(
                    span,
                    field("roughness"),
                    "material = \"ggx\" needs roughness in (0, 1]",
                ));
            }
            (None, _) => 1.0,
        };
        let emission_w_m2_sr = match &raw.emission_w_m2_sr {
            Some(e) => {
                let v = *e.get_ref();
                if !(v.is_finite() && v >= 0.0) {
                    return Err(self.invalid(
                        e.span(),
                        field("emission_w_m2_sr"),
                        format!("{v} W/(m² sr) must be finite and at least 0"),
                    ));
                }
                v as f32
            }
            None => 0.0,
        };
        let translation = match &raw.translation_m {
            Some(t) => self.finite3(t, &field("translation_m"))?,
            None => DVec3::ZERO,
        };
        let rotation = match &raw.rotation_deg {
            Some(r) => self.finite3(r, &field("rotation_deg"))?,
            None => DVec3::ZERO,
        };
        let scale = match &raw.scale {
            Some(s) => {
                let v = s.get_ref().0;
                if !v.iter().all(|x| x.is_finite() && *x != 0.0) {
                    return Err(self.invalid(
                        s.span(),
                        field("scale"),
                        format!("{v:?}: every factor must be nonzero and finite"),
                    ));
                }
                DVec3::from_array(v)
            }
            None => DVec3::ONE,
        };
        Ok(MeshEntry {
            transform: entry_transform(scale, rotation, translation),
            albedo,
            kind,
            roughness,
            emission_w_m2_sr,
        })
    }
}

/// `T · Rz · Ry · Rx · S`: scale, then rotate about X, Y, Z (degrees), then translate.
pub(crate) fn entry_transform(scale: DVec3, rotation_deg: DVec3, translation: DVec3) -> DMat4 {
    let rotation = axis_rotation(rotation_deg.z, 2)
        * axis_rotation(rotation_deg.y, 1)
        * axis_rotation(rotation_deg.x, 0);
    DMat4::from_translation(translation) * DMat4::from_mat3(rotation) * DMat4::from_scale(scale)
}

/// Right-handed rotation about axis 0/1/2 (x/y/z). Multiples of 90° are exact, so an
/// axis-aligned scene stays exactly axis-aligned (the analytic tests rely on that).
fn axis_rotation(degrees: f64, axis: usize) -> DMat3 {
    let (s, c) = match degrees.rem_euclid(360.0) {
        0.0 => (0.0, 1.0),
        90.0 => (1.0, 0.0),
        180.0 => (0.0, -1.0),
        270.0 => (-1.0, 0.0),
        _ => degrees.to_radians().sin_cos(),
    };
    match axis {
        0 => DMat3::from_cols(DVec3::X, DVec3::new(0.0, c, s), DVec3::new(0.0, -s, c)),
        1 => DMat3::from_cols(DVec3::new(c, 0.0, -s), DVec3::Y, DVec3::new(s, 0.0, c)),
        _ => DMat3::from_cols(DVec3::new(c, s, 0.0), DVec3::new(-s, c, 0.0), DVec3::Z),
    }
}

/// Transforms in f64 into the world, then into the device frame (still f64), and only
/// then casts to f32 (`Geometry::push_world`).
fn append_triangles(geometry: &mut Geometry, triangles: &[[DVec3; 3]], m: &DMat4, material: u32) {
    for tri in triangles {
        geometry.push_world(tri.map(|p| m.transform_point3(p)), material);
    }
}

// ---------------------------------------------------------------------------------------
// Naming the field at an error's position.

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_owned()
    } else {
        format!("{prefix}.{key}")
    }
}

fn contains(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end
}

/// The dotted path of the deepest key or value whose span contains `span` (`""` for the
/// document itself). The whole tree is searched: a `[table]`'s span covers only its header.
fn field_at(doc: &DeTable, span: &Range<usize>) -> String {
    fn walk(
        value: &DeValue,
        path: &str,
        depth: usize,
        span: &Range<usize>,
        best: &mut (usize, String),
    ) {
        let mut visit = |child: &Spanned<DeValue>, key_span: Option<Range<usize>>, path: String| {
            let hit = contains(&child.span(), span) || key_span.is_some_and(|k| contains(&k, span));
            if hit && depth + 1 > best.0 {
                *best = (depth + 1, path.clone());
            }
            walk(child.get_ref(), &path, depth + 1, span, best);
        };
        match value {
            DeValue::Table(table) => {
                for (key, child) in table.iter() {
                    visit(child, Some(key.span()), join(path, key.get_ref()));
                }
            }
            DeValue::Array(array) => {
                for (i, child) in array.iter().enumerate() {
                    visit(child, None, format!("{path}[{i}]"));
                }
            }
            _ => {}
        }
    }
    if span.is_empty() {
        return String::new();
    }
    let mut best = (0, String::new());
    for (key, child) in doc.iter() {
        let path = key.get_ref().to_string();
        let hit = contains(&child.span(), span) || contains(&key.span(), span);
        if hit && best.0 < 1 {
            best = (1, path.clone());
        }
        walk(child.get_ref(), &path, 1, span, &mut best);
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_counts_single_edits() {
        assert_eq!(edit_distance("fov_deg", "fov_deg"), 0);
        assert_eq!(edit_distance("fov_dg", "fov_deg"), 1);
        assert_eq!(edit_distance("fvo_deg", "fov_deg"), 2);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn suggestions_for_typos_and_missing_unit_suffixes() {
        let msg = "unknown field `fov_dg`, expected one of `position_m`, `fov_deg`, `spp`";
        assert_eq!(suggestion(msg).as_deref(), Some("fov_deg"));
        let msg = "unknown field `power`, expected `type` or `power_w`";
        assert_eq!(suggestion(msg).as_deref(), Some("power_w"));
        let msg = "unknown variant `jitered`, expected `center` or `jittered`";
        assert_eq!(suggestion(msg).as_deref(), Some("jittered"));
        let msg = "unknown field `dir`, expected `directory` or `name`";
        assert_eq!(suggestion(msg).as_deref(), Some("directory"));
        let msg = "unknown field `colour`, expected `file` or `albedo`";
        assert_eq!(suggestion(msg), None);
        assert_eq!(suggestion("invalid type: string \"x\", expected f64"), None);
        // The same name in other units.
        let msg = "unknown field `fov_rad`, expected one of `position_m`, `fov_deg`, `spp`";
        assert_eq!(suggestion(msg).as_deref(), Some("fov_deg"));
        let msg = "unknown field `bin_width_opl_mm`, expected `bin_width_opl_m` or `origin`";
        assert_eq!(suggestion(msg).as_deref(), Some("bin_width_opl_m"));
    }

    #[test]
    fn type_hints_name_the_unit_of_the_key() {
        let hint = type_hint(
            "film.bin_width_opl_m",
            "invalid type: string \"1 mm\", expected f64",
        );
        assert!(
            hint.unwrap()
                .contains("`bin_width_opl_m` takes a plain number in metres")
        );
        let hint = type_hint(
            "camera.resolution[0]",
            "invalid value: integer `-1`, expected u32",
        );
        assert_eq!(
            hint.as_deref(),
            Some("; `resolution` takes a whole number ≥ 0")
        );
        assert_eq!(type_hint("camera", "missing field `fov_deg`"), None);
    }

    #[test]
    fn axis_rotations_match_glam_and_are_exact_at_right_angles() {
        for deg in [12.5, -37.0, 200.0] {
            let r = f64::to_radians(deg);
            assert!(axis_rotation(deg, 0).abs_diff_eq(DMat3::from_rotation_x(r), 1e-15));
            assert!(axis_rotation(deg, 1).abs_diff_eq(DMat3::from_rotation_y(r), 1e-15));
            assert!(axis_rotation(deg, 2).abs_diff_eq(DMat3::from_rotation_z(r), 1e-15));
        }
        let m = entry_transform(DVec3::ONE, DVec3::new(-90.0, 0.0, 0.0), DVec3::ZERO);
        assert_eq!(m.transform_point3(DVec3::Y), DVec3::new(0.0, 0.0, -1.0));
    }

    #[test]
    fn field_at_names_nested_keys_and_array_elements() {
        let text =
            "version = 1\n[camera]\nfov_deg = 'x'\n[[mesh]]\nfile = 'a'\n[[mesh]]\nfile = 1\n";
        let doc = DeTable::parse(text).unwrap().into_inner();
        let at = |needle: &str| {
            let start = text.rfind(needle).unwrap();
            field_at(&doc, &(start..start + needle.len()))
        };
        assert_eq!(at("'x'"), "camera.fov_deg");
        assert_eq!(at("[camera]"), "camera");
        assert_eq!(at("1"), "mesh[1].file");
        assert_eq!(at("'a'"), "mesh[0].file");
        assert_eq!(field_at(&doc, &(0..0)), "");
    }
}
