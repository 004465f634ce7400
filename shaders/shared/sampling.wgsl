// Direction sampling and BSDFs (Lambertian, mirror, GGX with visible-normal sampling).
// CPU twin: crates/beatnote-transport/src/sampling.rs (same operations in the same
// order). `wo` points from the surface toward the previous vertex, `wi` toward the next;
// local frames have z along the geometric normal on the side of `wo`.

// Host twin: beatnote_transport::sampling::KIND_*.
const KIND_LAMBERTIAN: u32 = 0u;
const KIND_MIRROR: u32 = 1u;
const KIND_GGX: u32 = 2u;

// Material kinds present (pipeline specialisation; a kind absent is compiled out).
override HAS_GGX: bool = true;
override HAS_MIRROR: bool = true;

const PI: f32 = 3.14159265358979;
const INV_PI: f32 = 0.31830988618;

// Host twin: beatnote_transport::SurfaceMaterial.
struct Material {
    kind: u32,
    albedo: f32,
    // GGX α = roughness².
    alpha: f32,
    emission_w_m2_sr: f32,
}

// Shirley–Chiu concentric map of [0,1)² onto the unit disc.
fn concentric_disk(u: vec2<f32>) -> vec2<f32> {
    let ox = 2.0 * u.x - 1.0;
    let oy = 2.0 * u.y - 1.0;
    if ox == 0.0 && oy == 0.0 {
        return vec2<f32>(0.0);
    }
    var r = oy;
    var theta = PI / 2.0 - (PI / 4.0) * (ox / oy);
    if abs(ox) > abs(oy) {
        r = ox;
        theta = (PI / 4.0) * (oy / ox);
    }
    return vec2<f32>(r * cos(theta), r * sin(theta));
}

// Cosine-weighted direction about +z: pdf = z/π.
fn cosine_hemisphere(u: vec2<f32>) -> vec3<f32> {
    let d = concentric_disk(u);
    let z = sqrt(max(1.0 - d.x * d.x - d.y * d.y, 0.0));
    return vec3<f32>(d.x, d.y, z);
}

struct Basis {
    t: vec3<f32>,
    b: vec3<f32>,
    n: vec3<f32>,
}

// Orthonormal basis completing n (Duff et al., JCGT 2017).
fn make_basis(n: vec3<f32>) -> Basis {
    let sign = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    return Basis(
        vec3<f32>(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        vec3<f32>(b, sign + n.y * n.y * a, -n.y),
        n,
    );
}

fn to_world(v: vec3<f32>, f: Basis) -> vec3<f32> {
    return v.x * f.t + v.y * f.b + v.z * f.n;
}

fn to_local(v: vec3<f32>, f: Basis) -> vec3<f32> {
    return vec3<f32>(dot(v, f.t), dot(v, f.b), dot(v, f.n));
}

fn ggx_d(alpha: f32, z: f32) -> f32 {
    let a2 = alpha * alpha;
    let d = z * z * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

fn ggx_lambda(alpha: f32, z: f32) -> f32 {
    let z2 = z * z;
    let tan2 = max(1.0 - z2, 0.0) / z2;
    return 0.5 * (sqrt(1.0 + alpha * alpha * tan2) - 1.0);
}

// A visible normal for wo (local, wo.z > 0): Heitz, JCGT 2018.
fn ggx_sample_vndf(wo: vec3<f32>, alpha: f32, u: vec2<f32>) -> vec3<f32> {
    let vh = normalize(vec3<f32>(alpha * wo.x, alpha * wo.y, wo.z));
    let lensq = vh.x * vh.x + vh.y * vh.y;
    var t1 = vec3<f32>(1.0, 0.0, 0.0);
    if lensq > 0.0 {
        t1 = vec3<f32>(-vh.y, vh.x, 0.0) / sqrt(lensq);
    }
    let t2 = cross(vh, t1);
    let r = sqrt(u.x);
    let phi = 2.0 * PI * u.y;
    let p1 = r * cos(phi);
    let p2s = r * sin(phi);
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * sqrt(max(1.0 - p1 * p1, 0.0)) + s * p2s;
    let nh = p1 * t1 + p2 * t2 + sqrt(max(1.0 - p1 * p1 - p2 * p2, 0.0)) * vh;
    return normalize(vec3<f32>(alpha * nh.x, alpha * nh.y, max(nh.z, 1e-6)));
}

fn schlick(f0: f32, cos_theta: f32) -> f32 {
    let m = clamp(1.0 - cos_theta, 0.0, 1.0);
    let m2 = m * m;
    return f0 + (1.0 - f0) * (m2 * m2 * m);
}

fn ggx_pdf(alpha: f32, wo: vec3<f32>, wi: vec3<f32>) -> f32 {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return 0.0;
    }
    let h = normalize(wo + wi);
    return ggx_d(alpha, h.z) / (4.0 * wo.z * (1.0 + ggx_lambda(alpha, wo.z)));
}

// (BRDF value, sampling pdf) for local wo, wi.
fn bsdf_eval(m: Material, wo: vec3<f32>, wi: vec3<f32>) -> vec2<f32> {
    if m.kind == KIND_LAMBERTIAN {
        return vec2<f32>(m.albedo * INV_PI, max(wi.z, 0.0) * INV_PI);
    }
    if HAS_GGX && m.kind == KIND_GGX {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return vec2<f32>(0.0);
        }
        let h = normalize(wo + wi);
        let d = ggx_d(m.alpha, h.z);
        let lo = ggx_lambda(m.alpha, wo.z);
        let li = ggx_lambda(m.alpha, wi.z);
        let f = schlick(m.albedo, dot(wo, h));
        return vec2<f32>(d * f / ((1.0 + lo + li) * 4.0 * wo.z * wi.z), d / (4.0 * wo.z * (1.0 + lo)));
    }
    return vec2<f32>(0.0);
}

struct BsdfSample {
    // Local direction.
    wi: vec3<f32>,
    // f·cos θ_i / pdf.
    weight: f32,
    // Solid-angle pdf (0 for a δ reflection).
    pdf: f32,
    // False when the sample leaves below the surface.
    ok: bool,
}

fn bsdf_sample(m: Material, wo: vec3<f32>, u: vec2<f32>) -> BsdfSample {
    if HAS_MIRROR && m.kind == KIND_MIRROR {
        return BsdfSample(vec3<f32>(-wo.x, -wo.y, wo.z), m.albedo, 0.0, true);
    }
    if HAS_GGX && m.kind == KIND_GGX {
        let h = ggx_sample_vndf(wo, m.alpha, u);
        let oh = dot(wo, h);
        let wi = 2.0 * oh * h - wo;
        if wi.z <= 0.0 {
            return BsdfSample(wi, 0.0, 0.0, false);
        }
        let lo = ggx_lambda(m.alpha, wo.z);
        let li = ggx_lambda(m.alpha, wi.z);
        return BsdfSample(
            wi,
            schlick(m.albedo, oh) * (1.0 + lo) / (1.0 + lo + li),
            ggx_d(m.alpha, h.z) / (4.0 * wo.z * (1.0 + lo)),
            true,
        );
    }
    let wi = cosine_hemisphere(u);
    return BsdfSample(wi, m.albedo, wi.z * INV_PI, true);
}

fn power_heuristic(a: f32, b: f32) -> f32 {
    let a2 = a * a;
    return a2 / (a2 + b * b);
}

// Barycentrics (of v0, v1) of a uniform point on a triangle.
fn triangle_barycentrics(u: vec2<f32>) -> vec2<f32> {
    let su = sqrt(u.x);
    return vec2<f32>(1.0 - su, u.y * su);
}

// Hermite step from e0 (0) to e1 (1), e0 ≤ e1; a hard step when they are equal.
fn falloff_step(e0: f32, e1: f32, x: f32) -> f32 {
    if x >= e1 {
        return 1.0;
    }
    if x <= e0 {
        return 0.0;
    }
    let t = (x - e0) / (e1 - e0);
    return t * t * (3.0 - 2.0 * t);
}
