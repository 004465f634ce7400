//! Direction sampling and BSDFs, in f32 exactly as shaders/shared/sampling.wgsl computes
//! them (twin, same operation order). Directions are unit vectors; `wo` points away from
//! the surface toward where the path came from, `wi` away from it toward the next vertex;
//! `n` is the geometric normal on the side of `wo`.
//!
//! - Lambertian: f = ρ/π, cosine-weighted hemisphere sampling (concentric disc, Malley).
//! - Mirror: δ reflection with reflectance ρ.
//! - GGX (Trowbridge–Reitz): α = roughness², Smith height-correlated G₂, Schlick Fresnel
//!   with F₀ = ρ; sampled from the distribution of visible normals (Heitz, JCGT 2018), so
//!   the sample weight f·cos/pdf = F·G₂/G₁ ≤ 1.

use glam::Vec3;

use crate::SurfaceMaterial;

pub const INV_PI: f32 = std::f32::consts::FRAC_1_PI;
const PI: f32 = std::f32::consts::PI;

/// Material kinds as shaders/shared/sampling.wgsl numbers them (checked by beatnote-gpu's
/// `layout` tests).
pub const KIND_LAMBERTIAN: u32 = 0;
pub const KIND_MIRROR: u32 = 1;
pub const KIND_GGX: u32 = 2;

/// Smallest GGX α: keeps D finite in f32 (roughness 0.01).
pub const MIN_GGX_ALPHA: f32 = 1e-4;

/// Shirley–Chiu concentric map of [0,1)² onto the unit disc.
pub fn concentric_disk(u: [f32; 2]) -> [f32; 2] {
    let ox = 2.0 * u[0] - 1.0;
    let oy = 2.0 * u[1] - 1.0;
    if ox == 0.0 && oy == 0.0 {
        return [0.0, 0.0];
    }
    let (r, theta) = if ox.abs() > oy.abs() {
        (ox, (PI / 4.0) * (oy / ox))
    } else {
        (oy, PI / 2.0 - (PI / 4.0) * (ox / oy))
    };
    [r * theta.cos(), r * theta.sin()]
}

/// Cosine-weighted direction about +z: pdf = z/π.
pub fn cosine_hemisphere(u: [f32; 2]) -> Vec3 {
    let d = concentric_disk(u);
    let z = (1.0 - d[0] * d[0] - d[1] * d[1]).max(0.0).sqrt();
    Vec3::new(d[0], d[1], z)
}

/// Orthonormal basis (t, b) completing `n` (Duff et al., JCGT 2017).
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// A local direction (z along `n`) in world space.
pub fn to_world(v: Vec3, t: Vec3, b: Vec3, n: Vec3) -> Vec3 {
    v.x * t + v.y * b + v.z * n
}

pub fn to_local(v: Vec3, t: Vec3, b: Vec3, n: Vec3) -> Vec3 {
    Vec3::new(v.dot(t), v.dot(b), v.dot(n))
}

/// GGX normal distribution D(h), `z` = cos θ_h.
pub fn ggx_d(alpha: f32, z: f32) -> f32 {
    let a2 = alpha * alpha;
    let d = z * z * (a2 - 1.0) + 1.0;
    a2 / (PI * d * d)
}

/// Smith Λ for GGX, `z` = cos θ of the direction.
pub fn ggx_lambda(alpha: f32, z: f32) -> f32 {
    let z2 = z * z;
    let tan2 = (1.0 - z2).max(0.0) / z2;
    0.5 * ((1.0 + alpha * alpha * tan2).sqrt() - 1.0)
}

/// A visible normal for `wo` (local, wo.z > 0): Heitz 2018.
pub fn ggx_sample_vndf(wo: Vec3, alpha: f32, u: [f32; 2]) -> Vec3 {
    let vh = Vec3::new(alpha * wo.x, alpha * wo.y, wo.z).normalize();
    let lensq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if lensq > 0.0 {
        Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt()
    } else {
        Vec3::X
    };
    let t2 = vh.cross(t1);
    let r = u[0].sqrt();
    let phi = 2.0 * PI * u[1];
    let p1 = r * phi.cos();
    let p2s = r * phi.sin();
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2s;
    let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
    Vec3::new(alpha * nh.x, alpha * nh.y, nh.z.max(1e-6)).normalize()
}

/// Schlick's Fresnel with normal-incidence reflectance `f0`.
pub fn schlick(f0: f32, cos: f32) -> f32 {
    let m = (1.0 - cos).clamp(0.0, 1.0);
    let m2 = m * m;
    f0 + (1.0 - f0) * (m2 * m2 * m)
}

/// Solid-angle pdf of `ggx_sample` choosing local `wi` for local `wo`.
pub fn ggx_pdf(alpha: f32, wo: Vec3, wi: Vec3) -> f32 {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return 0.0;
    }
    let h = (wo + wi).normalize();
    ggx_d(alpha, h.z) / (4.0 * wo.z * (1.0 + ggx_lambda(alpha, wo.z)))
}

/// BRDF value and sampling pdf of material `m` for local `wo`, `wi` (z along n).
pub fn eval(m: &SurfaceMaterial, wo: Vec3, wi: Vec3) -> (f32, f32) {
    match m.kind {
        KIND_LAMBERTIAN => (m.albedo * INV_PI, wi.z.max(0.0) * INV_PI),
        KIND_GGX => {
            if wi.z <= 0.0 || wo.z <= 0.0 {
                return (0.0, 0.0);
            }
            let h = (wo + wi).normalize();
            let d = ggx_d(m.alpha, h.z);
            let lo = ggx_lambda(m.alpha, wo.z);
            let li = ggx_lambda(m.alpha, wi.z);
            let f = schlick(m.albedo, wo.dot(h));
            (
                d * f / ((1.0 + lo + li) * 4.0 * wo.z * wi.z),
                d / (4.0 * wo.z * (1.0 + lo)),
            )
        }
        _ => (0.0, 0.0),
    }
}

/// A sampled continuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BsdfSample {
    /// Local direction (z along n).
    pub wi: Vec3,
    /// f·cos θ_i / pdf.
    pub weight: f32,
    /// Solid-angle pdf (0 for a δ reflection).
    pub pdf: f32,
}

/// Samples `wi` for local `wo`; None when the sample leaves below the surface.
pub fn sample(m: &SurfaceMaterial, wo: Vec3, u: [f32; 2]) -> Option<BsdfSample> {
    match m.kind {
        KIND_MIRROR => Some(BsdfSample {
            wi: Vec3::new(-wo.x, -wo.y, wo.z),
            weight: m.albedo,
            pdf: 0.0,
        }),
        KIND_GGX => {
            let h = ggx_sample_vndf(wo, m.alpha, u);
            let oh = wo.dot(h);
            let wi = 2.0 * oh * h - wo;
            if wi.z <= 0.0 {
                return None;
            }
            let lo = ggx_lambda(m.alpha, wo.z);
            let li = ggx_lambda(m.alpha, wi.z);
            Some(BsdfSample {
                wi,
                weight: schlick(m.albedo, oh) * (1.0 + lo) / (1.0 + lo + li),
                pdf: ggx_d(m.alpha, h.z) / (4.0 * wo.z * (1.0 + lo)),
            })
        }
        _ => {
            let wi = cosine_hemisphere(u);
            Some(BsdfSample {
                wi,
                weight: m.albedo,
                pdf: wi.z * INV_PI,
            })
        }
    }
}

/// Veach's power heuristic (β = 2) for the strategy with pdf `a` against `b`.
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let a2 = a * a;
    a2 / (a2 + b * b)
}

/// Barycentrics (of v0, v1) of a uniform point on a triangle.
pub fn triangle_barycentrics(u: [f32; 2]) -> [f32; 2] {
    let su = u[0].sqrt();
    [1.0 - su, u[1] * su]
}

/// Hermite step of x from e0 (0) to e1 (1), e0 ≤ e1; a step when they are equal.
pub fn falloff_step(e0: f32, e1: f32, x: f32) -> f32 {
    if x >= e1 {
        return 1.0;
    }
    if x <= e0 {
        return 0.0;
    }
    let t = (x - e0) / (e1 - e0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chi2::{Chi2Test, SIGNIFICANCE};
    use crate::random::random4;

    fn uniforms(n: u32, dim: u32) -> impl Iterator<Item = [f32; 4]> {
        (0..n).map(move |i| random4([0x5eed, 3], i, 7, dim))
    }

    fn ggx(alpha: f32) -> SurfaceMaterial {
        SurfaceMaterial {
            kind: KIND_GGX,
            albedo: 1.0,
            alpha,
            emission_w_m2_sr: 0.0,
        }
    }

    #[test]
    fn basis_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.4, 0.866).normalize(),
            Vec3::new(1e-8, 0.0, -1.0).normalize(),
        ] {
            let (t, b) = basis(n);
            for (x, y) in [(t, b), (t, n), (b, n)] {
                assert!(x.dot(y).abs() < 1e-6);
            }
            for v in [t, b] {
                assert!((v.length() - 1.0).abs() < 1e-6);
            }
            assert!(t.cross(b).dot(n) > 0.999);
        }
    }

    #[test]
    fn concentric_disk_stays_in_the_disc_and_covers_it_uniformly() {
        let mut quadrants = [0u32; 4];
        let n = 40_000;
        for u in uniforms(n, 1) {
            let [x, y] = concentric_disk([u[0], u[1]]);
            assert!(x * x + y * y <= 1.0 + 1e-6);
            quadrants[((x > 0.0) as usize) * 2 + (y > 0.0) as usize] += 1;
        }
        for q in quadrants {
            assert!((q as f64 - n as f64 / 4.0).abs() < 4.0 * (n as f64 * 0.1875).sqrt());
        }
    }

    #[test]
    fn cosine_sampling_passes_chi2() {
        let test = Chi2Test::hemisphere(10, 20);
        let samples: Vec<Option<Vec3>> = uniforms(400_000, 2)
            .map(|u| Some(cosine_hemisphere([u[0], u[1]])))
            .collect();
        let r = test.run(&samples, |w| (w.z.max(0.0) as f64) / std::f64::consts::PI);
        assert!(r.p_value > SIGNIFICANCE, "{r:?}");
        // And the test can fail: a uniform-hemisphere pdf is rejected.
        let r = test.run(&samples, |w| {
            if w.z > 0.0 {
                1.0 / std::f64::consts::TAU
            } else {
                0.0
            }
        });
        assert!(r.p_value < 1e-6, "a wrong pdf must be rejected: {r:?}");
    }

    #[test]
    fn lambertian_sample_matches_eval() {
        let m = SurfaceMaterial {
            kind: KIND_LAMBERTIAN,
            albedo: 0.7,
            alpha: 1.0,
            emission_w_m2_sr: 0.0,
        };
        let wo = Vec3::new(0.2, 0.1, 0.97).normalize();
        for u in uniforms(100, 3) {
            let s = sample(&m, wo, [u[0], u[1]]).unwrap();
            let (f, pdf) = eval(&m, wo, s.wi);
            assert!((pdf - s.pdf).abs() <= 1e-6 * pdf.max(1e-3));
            if pdf > 1e-3 {
                assert!((f * s.wi.z / pdf - s.weight).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn ggx_vndf_sampling_passes_chi2() {
        let mut cases = 0;
        for roughness in [0.3f32, 0.6, 1.0] {
            let alpha = roughness * roughness;
            let m = ggx(alpha);
            for theta_o in [0.0f32, 40.0, 80.0] {
                let t = theta_o.to_radians();
                let wo = Vec3::new(t.sin(), 0.0, t.cos());
                let test = Chi2Test::hemisphere(12, 24);
                let samples: Vec<Option<Vec3>> = uniforms(300_000, 4 + cases)
                    .map(|u| sample(&m, wo, [u[0], u[1]]).map(|s| s.wi))
                    .collect();
                let r = test.run(&samples, |wi| ggx_pdf(alpha, wo, wi) as f64);
                assert!(
                    r.p_value > SIGNIFICANCE,
                    "roughness {roughness}, θo {theta_o}°: {r:?}"
                );
                cases += 1;
            }
        }
        // The test can fail: the pdf of a different roughness is rejected.
        let wo = Vec3::new(0.5, 0.0, 0.866);
        let samples: Vec<Option<Vec3>> = uniforms(300_000, 99)
            .map(|u| sample(&ggx(0.36), wo, [u[0], u[1]]).map(|s| s.wi))
            .collect();
        let r = Chi2Test::hemisphere(12, 24).run(&samples, |wi| ggx_pdf(0.3, wo, wi) as f64);
        assert!(r.p_value < 1e-6, "a wrong pdf must be rejected: {r:?}");
    }

    #[test]
    fn ggx_sample_weight_is_f_cos_over_pdf_and_eval_agrees() {
        let mut m = ggx(0.25);
        m.albedo = 0.8;
        let wo = Vec3::new(0.3, -0.2, 0.93).normalize();
        for u in uniforms(2000, 5) {
            let Some(s) = sample(&m, wo, [u[0], u[1]]) else {
                continue;
            };
            let (f, pdf) = eval(&m, wo, s.wi);
            assert!((pdf - s.pdf).abs() <= 2e-4 * pdf, "pdf {pdf} vs {}", s.pdf);
            let w = f * s.wi.z / pdf;
            assert!(
                (w - s.weight).abs() <= 2e-4 * w.max(1e-3),
                "{w} vs {}",
                s.weight
            );
            assert!(s.weight <= 1.0 + 1e-5);
        }
    }

    #[test]
    fn ggx_distribution_is_normalised_and_white_furnace_loses_little() {
        // ∫ D(h) cos θ_h dω_h = 1, and for F = 1 the directional albedo is < 1 but
        // close to it for smooth surfaces (single scattering loses energy at high α).
        for alpha in [0.05f32, 0.3, 1.0] {
            let mut albedo = 0.0f64;
            let wo = Vec3::new(0.6, 0.0, 0.8);
            let int_d = crate::chi2::adaptive_simpson(
                &|theta: f64| {
                    let (st, ct) = theta.sin_cos();
                    ggx_d(alpha, ct as f32) as f64 * ct * st * std::f64::consts::TAU
                },
                0.0,
                std::f64::consts::FRAC_PI_2,
                1e-9,
                12,
            );
            let m = ggx(alpha);
            let samples = 200_000;
            for u in uniforms(samples, 6) {
                if let Some(s) = sample(&m, wo, [u[0], u[1]]) {
                    albedo += s.weight as f64 / samples as f64;
                }
            }
            // The directional albedo ∫ f cos dω by quadrature, against the sample mean.
            let e = Chi2Test::hemisphere(16, 32)
                .expected(|wi| (eval(&m, wo, wi).0 * wi.z.max(0.0)) as f64)
                .iter()
                .take(16 * 32)
                .sum::<f64>();
            assert!((int_d - 1.0).abs() < 1e-4, "α {alpha}: ∫D cos = {int_d}");
            assert!(e < 1.0 && e > 0.3, "α {alpha}: albedo {e}");
            assert!(
                (albedo - e).abs() < 4e-3,
                "α {alpha}: albedo {albedo} vs {e}"
            );
        }
    }

    #[test]
    fn triangle_points_are_uniform() {
        let mut below = 0;
        let n = 20_000;
        for u in uniforms(n, 8) {
            let [b0, b1] = triangle_barycentrics([u[0], u[1]]);
            assert!(b0 >= 0.0 && b1 >= 0.0 && b0 + b1 <= 1.0 + 1e-6);
            // The sub-triangle b0 > 1/2 holds a quarter of the area.
            below += (b0 > 0.5) as u32;
        }
        let p = below as f64 / n as f64;
        assert!(
            (p - 0.25).abs() < 4.0 * (0.1875f64 / n as f64).sqrt(),
            "{p}"
        );
    }
}
