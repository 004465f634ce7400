//! The motion keys of a scene file (SPEC §13): velocities, spins, pivots and keyframes of
//! the camera and every mesh, and `[motion]`, validated into [`Motion`].

use glam::{DQuat, DVec3};
use serde::Deserialize;
use toml::Spanned;

use super::rotation::xyz_rotation;
use super::{Context, MAX_MOTION_SUBSTEPS, RawCamera, RawLight, RawMesh};
use crate::error::SceneError;
use crate::motion::{Keyframe, Motion, Path as MotionPath, Trajectory};
use crate::types::Camera;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMotion {
    substeps: Option<Spanned<u32>>,
}

/// `[[mesh.keyframe]]` / `[[camera.keyframe]]`: moved and turned from the file's pose.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawKeyframe {
    time_s: Spanned<f64>,
    offset_m: Option<Spanned<[f64; 3]>>,
    rotation_deg: Option<Spanned<[f64; 3]>>,
}

impl Context<'_> {
    /// What moves: `velocity_m_s`, `angular_velocity_deg_s`, `pivot_m` and
    /// `[[keyframe]]`s of the camera and every mesh. None when nothing does (a zero
    /// velocity is no motion), so a static scene renders as it always has.
    pub(super) fn motion(
        &self,
        cam: &RawCamera,
        raw_meshes: &[RawMesh],
        raw_lights: &[RawLight],
        raw_motion: Option<&Spanned<RawMotion>>,
        camera: &Camera,
        mesh_translations: &[DVec3],
    ) -> Result<Option<Motion>, SceneError> {
        let camera_path = self.trajectory(
            "camera.",
            cam.velocity_m_s.as_ref(),
            cam.angular_velocity_deg_s.as_ref(),
            None,
            &cam.keyframe,
            camera.position_m,
        )?;
        let meshes = raw_meshes
            .iter()
            .zip(mesh_translations)
            .enumerate()
            .map(|(i, (m, &translation))| {
                self.trajectory(
                    &format!("mesh[{i}]."),
                    m.velocity_m_s.as_ref(),
                    m.angular_velocity_deg_s.as_ref(),
                    m.pivot_m.as_ref(),
                    &m.keyframe,
                    translation,
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        let moves = camera_path.is_some() || meshes.iter().any(Option::is_some);
        let substeps = match raw_motion.and_then(|m| m.get_ref().substeps.as_ref()) {
            Some(n) if !(1..=MAX_MOTION_SUBSTEPS).contains(n.get_ref()) => {
                return Err(self.invalid(
                    n.span(),
                    "motion.substeps",
                    format!(
                        "{} traces per exposure; use 1 to {MAX_MOTION_SUBSTEPS} (or omit it to \
                         choose from the speeds)",
                        n.get_ref()
                    ),
                ));
            }
            n => n.map(|n| *n.get_ref()),
        };
        if !moves {
            if let Some(table) = raw_motion {
                return Err(self.invalid(
                    table.span(),
                    "motion",
                    "nothing in the scene moves (no velocity_m_s, angular_velocity_deg_s or \
                     [[keyframe]] on the camera or a mesh); remove the [motion] table",
                ));
            }
            return Ok(None);
        }
        Ok(Some(Motion {
            meshes,
            camera: camera_path,
            lights_with_camera: raw_lights
                .iter()
                .map(|l| l.moves_with_camera.unwrap_or(l.position_m.is_none()))
                .collect(),
            substeps,
        }))
    }

    /// One thing's motion from its keys; `prefix` names it in errors (`mesh[2].`).
    fn trajectory(
        &self,
        prefix: &str,
        velocity: Option<&Spanned<[f64; 3]>>,
        angular: Option<&Spanned<[f64; 3]>>,
        pivot: Option<&Spanned<[f64; 3]>>,
        keyframes: &[RawKeyframe],
        default_pivot_m: DVec3,
    ) -> Result<Option<Trajectory>, SceneError> {
        let field = |name: &str| format!("{prefix}{name}");
        let pivot_m = match pivot {
            Some(p) => {
                if angular.is_none() && keyframes.is_empty() {
                    return Err(self.invalid(
                        p.span(),
                        field("pivot_m"),
                        "is what rotations turn about; give angular_velocity_deg_s or \
                         [[keyframe]]s with rotation_deg, or remove it",
                    ));
                }
                self.finite3(p, &field("pivot_m"))?
            }
            None => default_pivot_m,
        };
        if let Some(first) = keyframes.first() {
            if let Some(v) = velocity.or(angular) {
                return Err(self.invalid(
                    v.span(),
                    field(if velocity.is_some() {
                        "velocity_m_s"
                    } else {
                        "angular_velocity_deg_s"
                    }),
                    format!(
                        "{prefix}keyframe gives the motion already; use either keyframes or \
                         constant velocities, not both"
                    ),
                ));
            }
            if keyframes.len() < 2 {
                return Err(self.invalid(
                    first.time_s.span(),
                    field("keyframe"),
                    "one keyframe is no motion; give at least two, in increasing time_s",
                ));
            }
            let mut keys = Vec::with_capacity(keyframes.len());
            for (k, key) in keyframes.iter().enumerate() {
                let name = |n: &str| field(&format!("keyframe[{k}].{n}"));
                let time_s = *key.time_s.get_ref();
                if !time_s.is_finite() {
                    return Err(self.invalid(
                        key.time_s.span(),
                        name("time_s"),
                        "must be finite seconds",
                    ));
                }
                if let Some(before) = keys.last().map(|k: &Keyframe| k.time_s)
                    && time_s <= before
                {
                    return Err(self.invalid(
                        key.time_s.span(),
                        name("time_s"),
                        format!("{time_s} s is not after the keyframe before it ({before} s); list keyframes in increasing time"),
                    ));
                }
                let offset_m = match &key.offset_m {
                    Some(o) => self.finite3(o, &name("offset_m"))?,
                    None => DVec3::ZERO,
                };
                let rotation = match &key.rotation_deg {
                    Some(r) => {
                        let deg = self.finite3(r, &name("rotation_deg"))?;
                        DQuat::from_mat3(&xyz_rotation(deg))
                    }
                    None => DQuat::IDENTITY,
                };
                keys.push(Keyframe {
                    time_s,
                    offset_m,
                    rotation,
                });
            }
            let still = keys
                .iter()
                .all(|k| k.offset_m == keys[0].offset_m && k.rotation == keys[0].rotation);
            if still && keys[0].offset_m == DVec3::ZERO && keys[0].rotation == DQuat::IDENTITY {
                return Ok(None);
            }
            return Ok(Some(Trajectory {
                pivot_m,
                path: MotionPath::Keyframes(keys),
            }));
        }
        let velocity_m_s = match velocity {
            Some(v) => self.finite3(v, &field("velocity_m_s"))?,
            None => DVec3::ZERO,
        };
        let angular_velocity_rad_s = match angular {
            Some(w) => {
                self.finite3(w, &field("angular_velocity_deg_s"))? * (std::f64::consts::PI / 180.0)
            }
            None => DVec3::ZERO,
        };
        if velocity_m_s == DVec3::ZERO && angular_velocity_rad_s == DVec3::ZERO {
            return Ok(None);
        }
        Ok(Some(Trajectory {
            pivot_m,
            path: MotionPath::Constant {
                velocity_m_s,
                angular_velocity_rad_s,
            },
        }))
    }
}
