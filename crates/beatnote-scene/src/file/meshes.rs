//! `[[mesh]]`: material, placement (`T · R · S`) and the triangles put into the world, and
//! the axis rotations `rotation_deg` keys share.

use glam::{DMat4, DVec3};
use serde::de;
use serde::{Deserialize, Deserializer};
use toml::Spanned;

use super::Context;
use super::motion_keys::RawKeyframe;
use super::rotation::entry_transform;
use crate::error::SceneError;
use crate::mesh::{ColourToAlbedo, MeshData};
use crate::types::{Geometry, Material, MaterialKind};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMesh {
    pub(super) file: Spanned<String>,
    material: Option<Spanned<RawMaterialKind>>,
    albedo: Option<Spanned<f64>>,
    roughness: Option<Spanned<f64>>,
    emission_w_m2_sr: Option<Spanned<f64>>,
    translation_m: Option<Spanned<[f64; 3]>>,
    rotation_deg: Option<Spanned<[f64; 3]>>,
    scale: Option<Spanned<Scale>>,
    pub(super) velocity_m_s: Option<Spanned<[f64; 3]>>,
    pub(super) angular_velocity_deg_s: Option<Spanned<[f64; 3]>>,
    pub(super) pivot_m: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    pub(super) keyframe: Vec<RawKeyframe>,
    /// `[[mesh.materials]]`: overrides of the file's materials, by name.
    #[serde(default)]
    materials: Vec<RawFileMaterial>,
    albedo_from: Option<Spanned<ColourToAlbedo>>,
}

/// One `[[mesh.materials]]` table.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFileMaterial {
    name: Spanned<String>,
    material: Option<Spanned<RawMaterialKind>>,
    albedo: Option<Spanned<f64>>,
    roughness: Option<Spanned<f64>>,
    emission_w_m2_sr: Option<Spanned<f64>>,
}

/// The surface keys a `[[mesh]]` entry and a `[[mesh.materials]]` table share.
struct RawSurface {
    material: Option<Spanned<RawMaterialKind>>,
    albedo: Option<Spanned<f64>>,
    roughness: Option<Spanned<f64>>,
    emission_w_m2_sr: Option<Spanned<f64>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum RawMaterialKind {
    Lambertian,
    Mirror,
    Ggx,
}

/// A `[[mesh]]` entry's validated fields (everything but the file).
pub(super) struct MeshEntry {
    pub(super) transform: DMat4,
    /// How the file's colours become albedos.
    pub(super) albedo_from: ColourToAlbedo,
    pub(super) surface: Surface,
    pub(super) overrides: Vec<MaterialOverride>,
}

/// How a surface reflects and emits, as the scene file sets it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Surface {
    /// None: the mesh file's material's albedo, else 0.5.
    pub(super) albedo: Option<f32>,
    pub(super) kind: MaterialKind,
    pub(super) roughness: f32,
    pub(super) emission_w_m2_sr: f32,
}

/// A `[[mesh.materials]]` override: the surface of the file's material `name`.
pub(super) struct MaterialOverride {
    pub(super) name: String,
    /// The table sets `albedo` itself (else it is the entry's).
    pub(super) albedo_given: bool,
    pub(super) name_span: std::ops::Range<usize>,
    /// `mesh[i].materials[j].name`, for messages.
    pub(super) field: String,
    pub(super) surface: Surface,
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

impl Context<'_> {
    /// The entry's transform and material, validated.
    pub(super) fn mesh_entry(&self, raw: &RawMesh, i: usize) -> Result<MeshEntry, SceneError> {
        let field = |name: &str| format!("mesh[{i}].{name}");
        let surface = self.surface(
            &RawSurface {
                material: raw.material.clone(),
                albedo: raw.albedo.clone(),
                roughness: raw.roughness.clone(),
                emission_w_m2_sr: raw.emission_w_m2_sr.clone(),
            },
            &format!("mesh[{i}]"),
        )?;
        let overrides = self.file_material_overrides(raw, i)?;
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
        let albedo_from =
            (raw.albedo_from.as_ref()).map_or_else(Default::default, |a| *a.get_ref());
        Ok(MeshEntry {
            transform: entry_transform(scale, rotation, translation),
            albedo_from,
            surface,
            overrides,
        })
    }

    /// The surface keys of a `[[mesh]]` entry or of one of its `[[mesh.materials]]`
    /// (`prefix` names which), validated.
    fn surface(&self, raw: &RawSurface, prefix: &str) -> Result<Surface, SceneError> {
        let field = |name: &str| format!("{prefix}.{name}");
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
        Ok(Surface {
            albedo,
            kind,
            roughness,
            emission_w_m2_sr,
        })
    }

    /// `[[mesh.materials]]` of entry `i`: each names one of the file's materials (checked
    /// once the file is read) and overrides its surface; keys it leaves out are the
    /// entry's (roughness only with the entry's own material kind).
    fn file_material_overrides(
        &self,
        raw: &RawMesh,
        i: usize,
    ) -> Result<Vec<MaterialOverride>, SceneError> {
        let mut out: Vec<MaterialOverride> = Vec::new();
        for (j, m) in raw.materials.iter().enumerate() {
            let prefix = format!("mesh[{i}].materials[{j}]");
            if out.iter().any(|o| o.name == *m.name.get_ref()) {
                return Err(self.invalid(
                    m.name.span(),
                    format!("{prefix}.name"),
                    format!(
                        "`{}` is overridden twice; merge the two tables",
                        m.name.get_ref()
                    ),
                ));
            }
            let own_kind = m.material.is_some();
            let merged = RawSurface {
                material: m.material.clone().or_else(|| raw.material.clone()),
                albedo: m.albedo.clone().or_else(|| raw.albedo.clone()),
                roughness: match own_kind {
                    true => m.roughness.clone(),
                    false => m.roughness.clone().or_else(|| raw.roughness.clone()),
                },
                emission_w_m2_sr: (m.emission_w_m2_sr.clone())
                    .or_else(|| raw.emission_w_m2_sr.clone()),
            };
            out.push(MaterialOverride {
                name: m.name.get_ref().clone(),
                albedo_given: m.albedo.is_some(),
                name_span: m.name.span(),
                field: format!("{prefix}.name"),
                surface: self.surface(&merged, &prefix)?,
            });
        }
        Ok(out)
    }
}

/// Transforms in f64 into the world, then into the device frame (still f64), and only
/// then casts to f32 (`Geometry::push_world`).
pub(super) fn append_triangles(
    geometry: &mut Geometry,
    triangles: &[[DVec3; 3]],
    materials: &[u32],
    m: &DMat4,
) {
    for (tri, &material) in triangles.iter().zip(materials) {
        geometry.push_world(tri.map(|p| m.transform_point3(p)), material);
    }
}

impl Context<'_> {
    /// The materials of mesh entry `i`, whose file `path` read as `mesh`: one per file material, in file
    /// order, then one for triangles that name none. Each takes the file's colour as
    /// its albedo unless the entry or its `[[mesh.materials]]` override says otherwise;
    /// an override naming no material of the file is an error listing the names.
    pub(super) fn resolve_materials(
        &self,
        mesh: &MeshData,
        entry: &MeshEntry,
        i: usize,
        path: &std::path::Path,
    ) -> Result<Vec<Material>, SceneError> {
        for o in &entry.overrides {
            if !mesh.materials.iter().any(|m| m.name == o.name) {
                let names: Vec<String> = mesh
                    .materials
                    .iter()
                    .map(|m| format!("`{}`", m.name))
                    .collect();
                return Err(self.invalid(
                    o.name_span.clone(),
                    o.field.clone(),
                    match names.is_empty() {
                        true => format!(
                            "`{}`: {} has no materials to override (no OBJ `usemtl` with \
                             its `.mtl`, no glTF `materials`): remove this table, or set the \
                             [[mesh]] entry's own keys",
                            o.name,
                            path.display()
                        ),
                        false => format!(
                            "`{}` is not a material of {}; it has {}: use one of those names",
                            o.name,
                            path.display(),
                            names.join(", ")
                        ),
                    },
                ));
            }
        }
        let mut triangles = vec![0usize; mesh.materials.len() + 1];
        for m in &mesh.triangle_materials {
            triangles[m.map_or(mesh.materials.len(), |m| m as usize)] += 1;
        }
        let mut out = Vec::with_capacity(mesh.materials.len() + 1);
        let mut report = self.materials_report.borrow_mut();
        let file_and_none = (mesh.materials.iter().map(Some)).chain(std::iter::once(None));
        for (m, triangles) in file_and_none.zip(triangles) {
            let over = m.and_then(|m| entry.overrides.iter().find(|o| o.name == m.name));
            let (surface, surface_from) = match over {
                Some(o) => (&o.surface, "[[mesh.materials]]"),
                None => (&entry.surface, "[[mesh]]"),
            };
            let file_albedo = m.and_then(|m| m.albedo(entry.albedo_from));
            // In the order `surface.albedo.or(file_albedo)` below takes them.
            let albedo_from = if over.is_some_and(|o| o.albedo_given) {
                "[[mesh.materials]] albedo"
            } else if entry.surface.albedo.is_some() {
                "[[mesh]] albedo"
            } else if file_albedo.is_some() {
                entry.albedo_from.source()
            } else {
                "default"
            };
            let material = Material {
                kind: surface.kind,
                albedo: surface.albedo.or(file_albedo).unwrap_or(0.5),
                roughness: surface.roughness,
                emission_w_m2_sr: surface.emission_w_m2_sr,
            };
            report.push(MaterialReport {
                mesh: i,
                file: path.to_owned(),
                name: m.map(|m| m.name.clone()),
                triangles,
                material,
                albedo_from,
                surface_from,
            });
            out.push(material);
        }
        Ok(out)
    }
}

/// One material of one `[[mesh]]` entry's file as it will be rendered, and where its
/// values came from (`beatnote materials`).
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialReport {
    /// The `[[mesh]]` entry (0-based).
    pub mesh: usize,
    pub file: std::path::PathBuf,
    /// The file's name for it; None for the triangles that name no material.
    pub name: Option<String>,
    /// Triangles of the file that use it.
    pub triangles: usize,
    pub material: Material,
    /// Where the albedo came from: a `[[mesh.materials]]` or `[[mesh]]` albedo, the
    /// file's colour, or the default 0.5.
    pub albedo_from: &'static str,
    /// Where the kind, roughness and emission came from.
    pub surface_from: &'static str,
}
