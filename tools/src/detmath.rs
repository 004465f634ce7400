//! Bit-reproducible elementary functions.
//!
//! The generators promise the same bytes for the same parameters on every platform, so
//! they never call the platform's `sin`, `cos` or `atan2` (libm implementations differ in
//! the last bit). Everything here is built from IEEE-754 `+ - * /`, `sqrt`, `floor` and
//! `round`, which are exactly specified; Rust does not contract `a * b + c` into FMA.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_6, PI};

/// π/2 split so that `k * HI` is exact for |k| < 2^20 (fdlibm's pio2_1 / pio2_1t).
const PIO2_HI: f64 = 1.570_796_326_734_125_6;
const PIO2_LO: f64 = 6.077_100_506_506_192e-11;

/// Taylor kernels on |r| ≤ π/4 (error < 1e-17).
fn sin_kernel(r: f64) -> f64 {
    let r2 = r * r;
    let mut s = 1.0 / 355_687_428_096_000.0; // 1/17!
    for n in [15.0_f64, 13.0, 11.0, 9.0, 7.0, 5.0, 3.0] {
        // s = 1/n! - r2 * s
        s = 1.0 / factorial(n) - r2 * s;
    }
    r * (1.0 - r2 * s)
}

fn cos_kernel(r: f64) -> f64 {
    let r2 = r * r;
    let mut c = 1.0 / 6_402_373_705_728_000.0; // 1/18!
    for n in [16.0_f64, 14.0, 12.0, 10.0, 8.0, 6.0, 4.0, 2.0] {
        c = 1.0 / factorial(n) - r2 * c;
    }
    1.0 - r2 * c
}

fn factorial(n: f64) -> f64 {
    let mut f = 1.0;
    let mut k = 2.0;
    while k <= n {
        f *= k;
        k += 1.0;
    }
    f
}

/// (sin x, cos x), accurate to ~1e-16 for |x| < 1e5.
pub fn sin_cos(x: f64) -> (f64, f64) {
    let k = (x / FRAC_PI_2).round();
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let (s, c) = (sin_kernel(r), cos_kernel(r));
    match (k as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

pub fn sin(x: f64) -> f64 {
    sin_cos(x).0
}

pub fn cos(x: f64) -> f64 {
    sin_cos(x).1
}

/// atan on [0, ∞).
fn atan_pos(t: f64) -> f64 {
    if t > 1.0 {
        return FRAC_PI_2 - atan_pos(1.0 / t);
    }
    // tan(π/12) = 2 − √3: reduce t to |u| ≤ 0.268 with atan t = π/6 + atan((√3 t − 1)/(t + √3)).
    let sqrt3 = 3.0_f64.sqrt();
    let (offset, u) = if t > 2.0 - sqrt3 {
        (FRAC_PI_6, (sqrt3 * t - 1.0) / (t + sqrt3))
    } else {
        (0.0, t)
    };
    let u2 = u * u;
    let mut s = 0.0;
    let mut n = 27.0;
    while n >= 3.0 {
        // Σ (−1)^m u^(2m) / (2m + 1), m ≥ 1, in Horner form.
        s = 1.0 / n - u2 * s;
        n -= 2.0;
    }
    offset + u * (1.0 - u2 * s)
}

/// Four-quadrant arctangent, in (−π, π]; `atan2(0, 0) = 0`.
pub fn atan2(y: f64, x: f64) -> f64 {
    if x == 0.0 && y == 0.0 {
        return 0.0;
    }
    let a = if x.abs() >= y.abs() {
        atan_pos(y.abs() / x.abs())
    } else {
        FRAC_PI_2 - atan_pos(x.abs() / y.abs())
    };
    let a = if x < 0.0 { PI - a } else { a };
    if y < 0.0 { -a } else { a }
}

/// 0 below `e0`, 1 above `e1`, C¹ cubic in between (`e0 < e1`).
pub fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Compact bump: (1 − t²)² for |t| < 1, else 0 (C¹, peak 1 at 0).
pub fn bump(t: f64) -> f64 {
    if t.abs() >= 1.0 {
        0.0
    } else {
        let s = 1.0 - t * t;
        s * s
    }
}

/// SplitMix64 finaliser.
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) from a seed and a lattice point.
pub fn hash01(seed: u64, i: i64, j: i64, k: i64) -> f64 {
    let mut h = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
    h = mix64(h ^ (i as u64));
    h = mix64(h ^ (j as u64).rotate_left(21));
    h = mix64(h ^ (k as u64).rotate_left(42));
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Smooth value noise in [−1, 1] with unit lattice spacing (quintic fade, trilinear).
pub fn value_noise(seed: u64, p: [f64; 3]) -> f64 {
    let fl = p.map(f64::floor);
    let f = [p[0] - fl[0], p[1] - fl[1], p[2] - fl[2]];
    let w = f.map(|t| t * t * t * (t * (t * 6.0 - 15.0) + 10.0));
    let (i, j, k) = (fl[0] as i64, fl[1] as i64, fl[2] as i64);
    let mut acc = 0.0;
    for dk in 0..2 {
        for dj in 0..2 {
            for di in 0..2 {
                let wx = if di == 1 { w[0] } else { 1.0 - w[0] };
                let wy = if dj == 1 { w[1] } else { 1.0 - w[1] };
                let wz = if dk == 1 { w[2] } else { 1.0 - w[2] };
                acc += wx * wy * wz * hash01(seed, i + di, j + dj, k + dk);
            }
        }
    }
    2.0 * acc - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trig_matches_std_closely() {
        let mut x = -40.0;
        while x < 40.0 {
            let (s, c) = sin_cos(x);
            assert!((s - x.sin()).abs() < 4e-16 * (1.0 + x.abs()), "sin {x}");
            assert!((c - x.cos()).abs() < 4e-16 * (1.0 + x.abs()), "cos {x}");
            x += 0.013_7;
        }
        for i in -50..=50 {
            for j in -50..=50 {
                let (y, x) = (i as f64 * 0.37, j as f64 * 0.29);
                assert!((atan2(y, x) - y.atan2(x)).abs() < 1e-15, "atan2({y}, {x})");
            }
        }
    }

    #[test]
    fn noise_is_bounded_and_continuous() {
        for n in 0..2000 {
            let p = [n as f64 * 0.173, n as f64 * 0.071 - 3.0, 1.5];
            let v = value_noise(7, p);
            assert!((-1.0..=1.0).contains(&v));
            let q = [p[0] + 1e-7, p[1], p[2]];
            assert!((value_noise(7, q) - v).abs() < 1e-5);
        }
    }
}
