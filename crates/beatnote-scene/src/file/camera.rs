//! `[camera]`: pose, field of view, resolution, pixel sampling and the thin lens, validated
//! into [`Camera`].

use glam::DVec3;
use serde::Deserialize;
use toml::Spanned;

use super::Context;
use super::motion_keys::RawKeyframe;
use crate::error::SceneError;
use crate::types::{Camera, Lens, PixelSampling};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCamera {
    position_m: Spanned<[f64; 3]>,
    look_at_m: Spanned<[f64; 3]>,
    up: Option<Spanned<[f64; 3]>>,
    fov_deg: Spanned<f64>,
    resolution: Spanned<[u32; 2]>,
    spp: Option<Spanned<u32>>,
    sampling: Option<Spanned<RawSampling>>,
    aperture_diameter_m: Option<Spanned<f64>>,
    focus_distance_m: Option<Spanned<f64>>,
    pub(super) velocity_m_s: Option<Spanned<[f64; 3]>>,
    pub(super) angular_velocity_deg_s: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    pub(super) keyframe: Vec<RawKeyframe>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum RawSampling {
    Center,
    Jittered,
}

impl Context<'_> {
    pub(super) fn camera(&self, raw: &RawCamera) -> Result<Camera, SceneError> {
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
    pub(super) fn lens(
        &self,
        raw: &RawCamera,
        sampling: PixelSampling,
    ) -> Result<Lens, SceneError> {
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
}
