//! Counter-based random numbers: a pure function of (seed, pixel, sample, dimension).
//! Twin of shaders/shared/random.wgsl (bit-exact).

/// PCG4D (Jarzynski & Olano, JCGT 2020).
pub fn pcg4d(v: [u32; 4]) -> [u32; 4] {
    let mut v = v.map(|x| x.wrapping_mul(1664525).wrapping_add(1013904223));
    v[0] = v[0].wrapping_add(v[1].wrapping_mul(v[3]));
    v[1] = v[1].wrapping_add(v[2].wrapping_mul(v[0]));
    v[2] = v[2].wrapping_add(v[0].wrapping_mul(v[1]));
    v[3] = v[3].wrapping_add(v[1].wrapping_mul(v[2]));
    v = v.map(|x| x ^ (x >> 16));
    v[0] = v[0].wrapping_add(v[1].wrapping_mul(v[3]));
    v[1] = v[1].wrapping_add(v[2].wrapping_mul(v[0]));
    v[2] = v[2].wrapping_add(v[0].wrapping_mul(v[1]));
    v[3] = v[3].wrapping_add(v[1].wrapping_mul(v[2]));
    v
}

/// Top 24 bits as a uniform f32 in [0, 1).
pub fn to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16777216.0)
}

/// The seed as the two u32 words the shaders receive: (lo, hi).
pub fn seed_words(seed: u64) -> [u32; 2] {
    [seed as u32, (seed >> 32) as u32]
}

pub fn random2(seed: [u32; 2], pixel: u32, sample: u32, dim: u32) -> [f32; 2] {
    let h = pcg4d([pixel, sample, dim ^ seed[1], seed[0]]);
    [to_unit(h[0]), to_unit(h[1])]
}

/// Four uniforms for (pixel, sample, dimension). Twin of `random4` in random.wgsl.
pub fn random4(seed: [u32; 2], pixel: u32, sample: u32, dim: u32) -> [f32; 4] {
    pcg4d([pixel, sample, dim ^ seed[1], seed[0]]).map(to_unit)
}

/// Dimensions of a sample's random numbers. Keep in sync with shaders/trace.wgsl.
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

/// Sub-pixel sample position s of a pixel (twin of `sample_offset` in trace.wgsl).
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
