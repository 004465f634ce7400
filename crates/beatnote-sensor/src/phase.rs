//! Range-reduced phase of a path length, exact at any frequency and range (SPEC §3).
//!
//! f32 `sin(2π f L / c)` is wrong by ~1e-3 rad at 100 GHz and 20 m. Instead every
//! histogram position is split into parts whose phase is known exactly:
//!
//!   L = n₀·q + b·Δ + m̄     (q = [`PATH_QUANTUM_M`], n₀ and b integers, |m̄| ≲ Δ)
//!
//! and the phase in cycles is frac(n₀·frac(kq) + b·frac(kΔ)) + k·m̄ with k = f/c. The
//! two fractions are 64-bit fixed-point numbers computed once in f64, so the products
//! with the integers n₀ and b are exact integer multiplies (mod 2⁶⁴); only the small
//! residual k·m̄ is done in f32. The GPU does the same integer arithmetic
//! (`shaders/shared/phase.wgsl`), so this CPU twin is bit-for-bit comparable.

/// Path-length quantum of a histogram origin, metres: 2⁻²⁰ m ≈ 0.95 µm, so a u32
/// origin covers 4096 m of path. The quantum sets only where bins start, not accuracy.
pub const PATH_QUANTUM_M: f64 = 1.0 / (1u64 << 20) as f64;

/// Speed of light in vacuum, m/s.
pub const C_M_PER_S: f64 = 299_792_458.0;

/// Fraction of a cycle as a 64-bit fixed-point number (value = x / 2⁶⁴).
pub fn cycles_to_fixed(cycles: f64) -> u64 {
    let frac = cycles - cycles.floor();
    // 2⁶⁴·frac in two steps so the f64 mantissa is not the limit of the low word.
    let hi = (frac * 4294967296.0).floor();
    let lo = ((frac * 4294967296.0 - hi) * 4294967296.0).floor();
    ((hi as u64) << 32) | (lo as u64 & 0xffff_ffff)
}

/// Everything needed to evaluate the phase of one emitted line at any histogram
/// position. The device reads it as `Line` in shaders/shared/phase.wgsl
/// (`beatnote_gpu::layout::GpuLine`, whose layout beatnote-gpu's tests check).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseKey {
    /// frac(f·q/c) as 64-bit fixed point.
    pub per_quantum: u64,
    /// frac(f·Δ/c) as 64-bit fixed point, Δ the (f32) bin width.
    pub per_bin: u64,
    /// f/c in cycles per metre, for the small residual.
    pub per_metre: f32,
}

impl PhaseKey {
    pub fn new(frequency_hz: f64, bin_width_m: f32) -> Self {
        let k = frequency_hz / C_M_PER_S;
        Self {
            per_quantum: cycles_to_fixed(k * PATH_QUANTUM_M),
            per_bin: cycles_to_fixed(k * bin_width_m as f64),
            per_metre: k as f32,
        }
    }

    /// Phase in cycles, in [0, 1), of the path n₀·q + bin·Δ + residual_m. Exact twin
    /// of `phase_cycles` in WGSL: integer products wrap mod 2⁶⁴, then one f32 sum.
    pub fn cycles(&self, origin_quanta: u32, bin: u32, residual_m: f32) -> f32 {
        let fixed = (origin_quanta as u64)
            .wrapping_mul(self.per_quantum)
            .wrapping_add((bin as u64).wrapping_mul(self.per_bin));
        // The high word alone: an f32 near c then holds c to half an ulp of itself.
        let coarse = (fixed >> 32) as u32 as f32 * (1.0 / 4294967296.0);
        let c = coarse + self.per_metre * residual_m;
        c - c.floor()
    }
}

/// (cos, sin) of 2π·c for c in [0, 1), to ~1e-7 with plain f32 arithmetic: exact
/// quadrant reduction, then Taylor polynomials on |x| ≤ π/4. Twin of
/// `cos_sin_cycles` in WGSL, which replaces the built-ins because Vulkan lets them be
/// off by 2⁻¹¹ (µm-scale rings on a plane at 30 MHz on lavapipe).
pub fn cos_sin_cycles(c: f32) -> (f32, f32) {
    let q = (4.0 * c).round();
    let x = std::f32::consts::TAU * (c - 0.25 * q);
    let x2 = x * x;
    let s = x
        * (1.0
            + x2 * (-1.0 / 6.0
                + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362880.0)))));
    let co = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0))));
    match (q as i32) & 3 {
        0 => (co, s),
        1 => (-s, co),
        2 => (-co, -s),
        _ => (s, -co),
    }
}

/// arg(x + iy) in cycles, [0, 1): built-in atan2 refined by two Newton steps against
/// [`cos_sin_cycles`]. Twin of `arg_cycles` in WGSL.
pub fn arg_cycles(x: f32, y: f32) -> f32 {
    if x == 0.0 && y == 0.0 {
        return 0.0;
    }
    let mut c = y.atan2(x) * std::f32::consts::FRAC_1_PI * 0.5;
    for _ in 0..2 {
        c -= c.floor();
        let (cs, sn) = cos_sin_cycles(c);
        let t = (y * cs - x * sn) / (x * cs + y * sn);
        c += (t - t * t * t / 3.0) * std::f32::consts::FRAC_1_PI * 0.5;
    }
    c - c.floor()
}

/// Path change per degree of phase at `frequency_hz`: z₁° = c / (360 f) (paper Table 1).
pub fn path_per_degree_m(frequency_hz: f64) -> f64 {
    C_M_PER_S / (360.0 * frequency_hz)
}

/// f64 reference: phase in cycles of a path length given in f64, for tests.
pub fn cycles_f64(frequency_hz: f64, path_m: f64) -> f64 {
    let c = frequency_hz * path_m / C_M_PER_S;
    c - c.floor()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wrapped_diff(a: f64, b: f64) -> f64 {
        let d = a - b;
        d - d.round()
    }

    #[test]
    fn exact_at_100_ghz_and_20_m() {
        let f = 100e9;
        let bin = 1e-3f32;
        let key = PhaseKey::new(f, bin);
        // 20 m of path: origin just below, a few bins in, a residual inside the bin.
        let n0 = (19.99 / PATH_QUANTUM_M) as u32;
        for (b, r) in [(0u32, 0.0f32), (7, 3.3e-4), (12, 9.99e-4), (3, -2.5e-4)] {
            let path = n0 as f64 * PATH_QUANTUM_M + b as f64 * bin as f64 + r as f64;
            let ours = key.cycles(n0, b, r) as f64;
            let exact = cycles_f64(f, path);
            // 0.5 µm at 100 GHz is 1.7e-4 cycles; we are ~1e-7.
            assert!(
                wrapped_diff(ours, exact).abs() < 3e-7,
                "b={b} r={r}: {ours} vs {exact}"
            );
        }
    }

    #[test]
    fn naive_f32_would_fail_here() {
        // Guards the reason this module exists: plain f32 is off by far more than 0.5 µm.
        let f = 100e9;
        let path = 20.000123_f64;
        let naive = ((f / C_M_PER_S) as f32 * path as f32).fract() as f64;
        assert!(wrapped_diff(naive, cycles_f64(f, path)).abs() > 1.7e-4);
    }

    #[test]
    fn own_cos_sin_and_arg_are_accurate() {
        let mut worst = 0.0f64;
        let mut worst_arg = 0.0f64;
        for i in 0..100_000 {
            let c = i as f32 / 100_000.0;
            let (co, s) = cos_sin_cycles(c);
            let a = std::f64::consts::TAU * c as f64;
            worst = worst
                .max((co as f64 - a.cos()).abs())
                .max((s as f64 - a.sin()).abs());
            let back = arg_cycles(3.7 * a.cos() as f32, 3.7 * a.sin() as f32) as f64;
            worst_arg = worst_arg.max(wrapped_diff(back, c as f64).abs());
        }
        assert!(worst < 2e-7, "cos/sin error {worst:e}");
        assert!(worst_arg < 1e-7, "arg error {worst_arg:e} cycles");
        assert_eq!(arg_cycles(0.0, 0.0), 0.0);
    }

    #[test]
    fn fixed_point_round_trip() {
        for c in [0.0, 0.25, 0.5, 0.999_999_999, 1.0 / 3.0] {
            let x = cycles_to_fixed(c);
            assert!((x as f64 / 18446744073709551616.0 - c).abs() < 1e-15);
        }
    }
}
