//! The beat-comb bust (scenes/bust/bust_comb.toml, SPEC §12) at the photon budget the
//! figures share: one K = 2 capture, three lines unwrapped coarse to fine, decodes every
//! valid pixel of the bust unwrapped, where the single 1 GHz cascade wraps the shoulders;
//! and a head-sized object 1 m away decodes unwrapped from one capture at GHz precision.
//! GPU tests: they run on lavapipe and fail, never skip, without a Vulkan adapter.
#![cfg(feature = "figures")]

mod common;

use beatnote_tools::figures::measure::depth_error;
use beatnote_tools::{default_scenes_dir, ensure, render};
use common::gpu;

const C: f64 = 299_792_458.0;

#[test]
fn the_comb_bust_has_no_wrapped_pixel_where_one_line_wraps() {
    let dir = default_scenes_dir();
    ensure(&dir).unwrap();
    let ctx = gpu();
    let comb = render::load(&dir.join("bust/bust_comb.toml")).unwrap();
    let r = render::render_channels(&ctx, &comb).unwrap();
    // A wrong wrap at any step moves the depth by at least half the finest line's
    // wavelength (10 cm of range); depth_error counts errors past a quarter of that.
    let e = depth_error(&r, 0.5 * C / 1.5e9);
    // As many valid pixels as the single 1 GHz cascade's 17215 (measured), none wrapped,
    // and the noise of a GHz camera (measured σ 0.82 mm, against 1.21 mm at 1 GHz).
    assert!(e.pixels > 17_000, "{} valid pixels", e.pixels);
    assert_eq!(e.wrapped_fraction, 0.0, "{e:?}");
    assert!(e.robust_sigma_m < 1.2e-3, "σ {} m", e.robust_sigma_m);
    // The same capture decoded at its all-plus line alone (the paper's decode) wraps.
    let mut single = comb.clone();
    single.sensor.unwrap = beatnote_sensor::config::Unwrap::CoarseToFine;
    single.sensor.comb_lines = None;
    single.sensor.range_min_m = 1.168;
    let one = depth_error(
        &render::render_channels(&ctx, &single).unwrap(),
        0.5 * C / 1.9e9,
    );
    assert!(one.wrapped_fraction > 0.1, "{one:?}");
}
