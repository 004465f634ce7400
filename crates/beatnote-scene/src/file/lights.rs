//! `[[light]]`: point and spot lights, validated into [`Light`]s.

use serde::Deserialize;
use toml::Spanned;

use super::Context;
use crate::error::SceneError;
use crate::types::{Camera, Light};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLight {
    #[serde(rename = "type")]
    kind: Spanned<LightKind>,
    power_w: Spanned<f64>,
    pub(super) position_m: Option<Spanned<[f64; 3]>>,
    /// Spot only.
    direction: Option<Spanned<[f64; 3]>>,
    cutoff_angle_deg: Option<Spanned<f64>>,
    beam_width_deg: Option<Spanned<f64>>,
    /// Default: true when `position_m` is omitted (the light sits at the camera).
    pub(super) moves_with_camera: Option<bool>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum LightKind {
    Point,
    Spot,
}

impl Context<'_> {
    pub(super) fn light(
        &self,
        raw: &RawLight,
        i: usize,
        camera: &Camera,
    ) -> Result<Light, SceneError> {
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
}
