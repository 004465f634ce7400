//! `[integrator]`: bounce limit and Russian roulette, validated into [`Integrator`].

use serde::Deserialize;
use toml::Spanned;

use super::{Context, MAX_BOUNCES};
use crate::error::SceneError;
use crate::types::Integrator;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawIntegrator {
    max_bounces: Option<Spanned<u32>>,
    rr_start_bounce: Option<Spanned<u32>>,
}

impl Context<'_> {
    pub(super) fn integrator(&self, raw: Option<&RawIntegrator>) -> Result<Integrator, SceneError> {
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
}
