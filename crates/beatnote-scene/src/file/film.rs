//! `[film]`: the temporal bins and where bin 0 starts, validated into [`Film`].

use serde::Deserialize;
use toml::Spanned;

use super::Context;
use crate::error::SceneError;
use crate::types::{Film, FilmOrigin};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFilm {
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

impl Context<'_> {
    pub(super) fn film(&self, raw: &RawFilm) -> Result<Film, SceneError> {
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
}
