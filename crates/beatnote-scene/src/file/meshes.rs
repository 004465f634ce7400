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
use crate::types::{Geometry, MaterialKind};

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
    /// None: the mesh file's albedo, else 0.5.
    pub(super) albedo: Option<f32>,
    pub(super) kind: MaterialKind,
    pub(super) roughness: f32,
    pub(super) emission_w_m2_sr: f32,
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

/// Transforms in f64 into the world, then into the device frame (still f64), and only
/// then casts to f32 (`Geometry::push_world`).
pub(super) fn append_triangles(
    geometry: &mut Geometry,
    triangles: &[[DVec3; 3]],
    m: &DMat4,
    material: u32,
) {
    for tri in triangles {
        geometry.push_world(tri.map(|p| m.transform_point3(p)), material);
    }
}
