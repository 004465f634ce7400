//! Counter-based random numbers: a pure function of (seed, pixel, sample, dimension).
//! Twin of shaders/shared/random.wgsl (bit-exact).

// The generator itself is shared with the noise stage (one definition).
pub use beatnote_sensor::random::{pcg4d, seed_words, to_unit};

pub fn random2(seed: [u32; 2], pixel: u32, sample: u32, dim: u32) -> [f32; 2] {
    let h = pcg4d([pixel, sample, dim ^ seed[1], seed[0]]);
    [to_unit(h[0]), to_unit(h[1])]
}

/// Four uniforms for (pixel, sample, dimension). Twin of `random4` in random.wgsl.
pub fn random4(seed: [u32; 2], pixel: u32, sample: u32, dim: u32) -> [f32; 4] {
    pcg4d([pixel, sample, dim ^ seed[1], seed[0]]).map(to_unit)
}

/// Dimensions of a sample's random numbers, as shaders/trace.wgsl numbers them (the
/// constants are checked by beatnote-gpu's `layout` tests, the functions by the twins).
/// Dimension 0 (sample 0) rotates the pixel's R2 sequence.
pub const DIM_PIXEL_ROTATION: u32 = 0;
/// Thin-lens position (first two of four).
pub const DIM_LENS: u32 = 1;

/// Light sampling at path vertex `vertex` (0: the camera ray's hit): emitter choice
/// and the point on it.
pub const fn dim_light(vertex: u32) -> u32 {
    2 + 2 * vertex
}

/// BSDF sampling (two numbers) and Russian roulette (third) at `vertex`.
pub const fn dim_bsdf(vertex: u32) -> u32 {
    3 + 2 * vertex
}

/// R2 low-discrepancy sequence (Roberts 2018), rotated per pixel.
pub const R2: [f32; 2] = [0.754_877_7, 0.569_840_3];

/// Sub-pixel sample position s of a pixel (twin of the offset `camera_sample` takes in
/// shaders/trace.wgsl).
pub fn jittered_offset(seed: [u32; 2], pixel: u32, s: u32) -> [f32; 2] {
    let r = random2(seed, pixel, 0, 0);
    let f = |x: f32| x - x.floor();
    [f(r[0] + s as f32 * R2[0]), f(r[1] + s as f32 * R2[1])]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_mean_and_spread() {
        let n = 20000;
        let xs: Vec<f32> = (0..n).map(|i| random2([7, 0], i, 3, 1)[0]).collect();
        let mean = xs.iter().sum::<f32>() / n as f32;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
        let mut hist = [0usize; 10];
        for x in &xs {
            hist[(x * 10.0) as usize] += 1;
        }
        // χ² with 9 dof; 27.9 is the 0.999 quantile.
        let e = n as f64 / 10.0;
        let chi2: f64 = hist.iter().map(|&o| (o as f64 - e).powi(2) / e).sum();
        assert!(chi2 < 27.9, "chi2 {chi2}");
    }

    #[test]
    fn seeds_decorrelate() {
        assert_ne!(random2([1, 0], 5, 0, 0), random2([2, 0], 5, 0, 0));
        assert_ne!(random2([1, 0], 5, 0, 0), random2([1, 1], 5, 0, 0));
    }
}
