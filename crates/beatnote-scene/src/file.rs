//! The TOML scene file (schema version 1): strict parsing, validation with
//! `file:line:col: field: message` errors, and resolution into a [`Scene`].
//!
//! Parsing goes in three passes over the text, each cheap: a syntax pass that keeps the
//! spanned document (used to name the field at an error's position), a version probe
//! (so a future schema reports "unsupported version" rather than a pile of unknown keys),
//! and the strict serde pass. Validated values are `Spanned` so range errors point at them.
//!
//! This file holds the entry points, the top level of the file and the resolution of the
//! whole; each table's struct and its validation live in a submodule named after it
//! (`camera`, `integrator`, `lights`, `meshes`, `film`, `sensor`, `output`, `motion_keys`),
//! the version probe in `version`, naming the field of a serde error in `de_error`, and
//! its "did you mean" and unit hints in `hints`.

use std::ops::Range;
use std::path::Path;

use beatnote_sensor::SensorConfig;
use glam::DVec3;
use serde::Deserialize;
use serde::de::IgnoredAny;
use toml::Spanned;
use toml::de::DeTable;

use crate::error::{Location, SceneError};
use crate::mesh::load_mesh;
use crate::types::*;

mod camera;
mod de_error;
mod film;
mod hints;
mod integrator;
mod lights;
mod meshes;
mod motion_keys;
mod output;
mod rotation;
mod sensor;
mod version;

use camera::RawCamera;
use film::RawFilm;
use integrator::RawIntegrator;
use lights::RawLight;
pub use meshes::MaterialReport;
use meshes::{RawMesh, append_triangles};
use motion_keys::RawMotion;
use output::RawOutput;

/// Scene file schema versions this crate reads.
pub const SUPPORTED_VERSIONS: &[i64] = &[1];

/// Largest `integrator.max_bounces`.
pub const MAX_BOUNCES: u32 = 64;

/// Largest `motion.substeps` (traces per frame exposure).
pub const MAX_MOTION_SUBSTEPS: u32 = 1024;

/// A scene file's text: an error that names the file if it cannot be read, or locates
/// the first byte that is not UTF-8.
pub fn read_scene_text(path: &Path) -> Result<String, SceneError> {
    let bytes = std::fs::read(path).map_err(|error| SceneError::Read {
        path: path.to_owned(),
        error,
    })?;
    String::from_utf8(bytes).map_err(|e| {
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
    })
}

/// Reads and resolves a scene file; mesh and output paths are relative to its directory.
/// Messages name the file as `path` is written.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let text = read_scene_text(path)?;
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
    parse_with_materials(text, scene_dir, display_name).map(|(scene, _)| scene)
}

/// [`load_scene`], with every material of every mesh file as it will be rendered and
/// where its values came from, in `[[mesh]]` order.
pub fn load_scene_with_materials(path: &Path) -> Result<(Scene, Vec<MaterialReport>), SceneError> {
    let text = read_scene_text(path)?;
    let scene_dir = path.parent().unwrap_or(Path::new(""));
    let (mut scene, report) = parse_with_materials(&text, scene_dir, &path.display().to_string())?;
    scene.source = Some(path.to_owned());
    Ok((scene, report))
}

fn parse_with_materials(
    text: &str,
    scene_dir: &Path,
    display_name: &str,
) -> Result<(Scene, Vec<MaterialReport>), SceneError> {
    let cx = Context {
        text,
        file: display_name,
        doc: parse_syntax(text, display_name)?,
        materials_report: Default::default(),
    };
    cx.check_version()?;
    let raw: RawScene = toml::from_str(text).map_err(|e| cx.de_error(&e))?;
    let scene = cx.resolve(raw, scene_dir)?;
    Ok((scene, cx.materials_report.into_inner()))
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
// Only the top level here; each table's struct is in its submodule.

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

// ---------------------------------------------------------------------------------------

/// The text being parsed, for locating errors; each submodule adds its table's
/// validation to it.
struct Context<'a> {
    text: &'a str,
    file: &'a str,
    doc: DeTable<'a>,
    /// Every mesh file material as resolved, for [`load_scene_with_materials`].
    materials_report: std::cell::RefCell<Vec<MaterialReport>>,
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
        let emits = |e: &meshes::MeshEntry| {
            e.surface.emission_w_m2_sr > 0.0
                || e.overrides.iter().any(|o| o.surface.emission_w_m2_sr > 0.0)
        };
        if lights.is_empty() && !entries.iter().any(emits) {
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
        // The [[mesh]] entry each material belongs to (a scene in motion moves them so).
        let mut material_mesh = Vec::with_capacity(raw.mesh.len());
        let mut mesh_materials = Vec::with_capacity(raw.mesh.len());
        let mut load_notes = Vec::new();
        for (i, (entry, fields)) in raw.mesh.iter().zip(entries).enumerate() {
            let path = scene_dir.join(entry.file.get_ref());
            let mesh = load_mesh(&path).map_err(|error| SceneError::Mesh {
                location: Location::at(self.file, self.text, entry.file.span().start),
                field: format!("mesh[{i}].file"),
                path: path.clone(),
                error: Box::new(error),
            })?;
            let per_file_material = self.resolve_materials(&mesh, &fields, i, &path)?;
            // Equal materials of one entry share an index: a file whose materials the
            // entry's keys make alike renders as one material did before.
            let first = materials.len();
            let none = per_file_material.len() - 1;
            let mut used = vec![false; per_file_material.len()];
            for m in &mesh.triangle_materials {
                used[m.map_or(none, |m| m as usize)] = true;
            }
            let mut index_of = Vec::with_capacity(per_file_material.len());
            for (m, used) in per_file_material.into_iter().zip(used) {
                if !used {
                    // No triangle refers to it: no entry in the device's table.
                    index_of.push(u32::MAX);
                    continue;
                }
                let at = (first..materials.len()).find(|&k| materials[k] == m);
                index_of.push(at.unwrap_or_else(|| {
                    materials.push(m);
                    material_mesh.push(i);
                    materials.len() - 1
                }) as u32);
            }
            // The file's materials, then the one of triangles that name none.
            let material_of: Vec<u32> = (mesh.triangle_materials.iter())
                .map(|m| index_of[m.map_or(none, |m| m as usize)])
                .collect();
            append_triangles(
                &mut geometry,
                &mesh.triangles,
                &material_of,
                &fields.transform,
            );
            mesh_materials.push((first as u32..materials.len() as u32).collect());
            let at = format!("mesh[{i}] ({})", entry.file.get_ref());
            load_notes.extend(mesh.notes.iter().map(|n| format!("{at}: {n}")));
            if mesh.cut_out_triangles > 0 {
                load_notes.push(format!(
                    "{at}: {} triangles cut out (alphaMode MASK, alpha under alphaCutoff)",
                    mesh.cut_out_triangles
                ));
            }
        }
        let mut motion = self.motion(
            &raw.camera,
            &raw.mesh,
            &raw.light,
            raw.motion.as_ref(),
            &camera,
            &translations,
        )?;
        // Per material from here: each moves with its [[mesh]] entry.
        if let Some(m) = &mut motion {
            m.meshes = material_mesh.iter().map(|&i| m.meshes[i].clone()).collect();
        }
        Ok(Scene {
            source: None,
            seed: raw.seed,
            camera,
            integrator,
            lights,
            geometry,
            materials,
            mesh_materials,
            load_notes,
            film,
            sensor,
            output,
            motion,
        })
    }
}
