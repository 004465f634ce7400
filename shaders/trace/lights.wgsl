// Next-event estimation (part of trace.wgsl's stage): a path vertex, its shadow rays to
// every point and spot light and to one emissive triangle chosen by power (MIS).

fn pick_emitter(u: f32) -> u32 {
    var lo = 0u;
    var hi = params.emitter_count - 1u;
    while lo < hi {
        loop_iterations += 1u;
        let mid = (lo + hi) / 2u;
        if u < emitters[mid].cdf {
            hi = mid;
        } else {
            lo = mid + 1u;
        }
    }
    return lo;
}

struct Vertex {
    point: vec3<f32>,
    n: vec3<f32>,
    lift: vec3<f32>,
    frame: Basis,
    // Toward the previous vertex, local.
    wo: vec3<f32>,
    mat: Material,
}

fn make_vertex(hit: SurfaceHit, dir: vec3<f32>) -> Vertex {
    let frame = make_basis(hit.normal);
    return Vertex(
        hit.point,
        hit.normal,
        hit.normal * surface_offset(hit.point),
        frame,
        to_local(-dir, frame),
        material_at(hit.material),
    );
}

// Next-event estimation to delta light l from vertex x (nothing when `valid` is false);
// `shadow` false skips the shadow ray (light 0 at a pinhole camera, seen from the camera
// ray's own hit: the shadow segment is the camera ray's own, reversed, so nothing can
// block it; the proof is at beatnote_transport::TransportSetup::light0_at_camera).
// Every lane reaches the shadow ray (packets).
fn delta_light(l: u32, shadow: bool, x: Vertex, valid: bool, t0: f32, tail: f32, scale: f32) {
    let light = light_at(l);
    let to_light = light.position - x.point;
    let dist = length(to_light);
    var lit = valid && dist > 0.0;
    // A lane without a light sample still traces a well-formed ray (packets).
    let wi = select(vec3<f32>(0.0, 0.0, 1.0), to_light / dist, lit);
    let cos_i = dot(x.n, wi);
    lit = lit && cos_i > 0.0;
    var fall = 1.0;
    let spot = HAS_SPOT && light.cos_cutoff > -1.5;
    if spot {
        fall = falloff_step(light.cos_cutoff, light.cos_beam, dot(light.direction, -wi));
        lit = lit && fall > 0.0;
    }
    // Packets: every lane reaches the shadow ray, wanted or not.
    if shadow || PATH_PACKETS {
        let blocked = occluded(x.point + x.lift, wi, dist * (1.0 - 1.0e-6), lit && shadow);
        lit = lit && !blocked;
    }
    if !lit {
        return;
    }
    let f = bsdf_eval(x.mat, x.wo, to_local(wi, x.frame)).x;
    var weight = f * light.intensity_w_sr * cos_i / (dist * dist);
    if spot {
        weight *= fall;
    }
    contribute(t0, tail, dist, weight * scale);
}

// Next-event estimation to one emissive triangle chosen by power (MIS with BSDF sampling).
// Every lane reaches the shadow ray (packets); nothing when `valid` is false.
fn area_light(u: vec4<f32>, x: Vertex, valid: bool, t0: f32, tail: f32, scale: f32) {
    let e = emitters[pick_emitter(u.x)];
    let b = triangle_barycentrics(u.yz);
    let y = b.x * e.v0 + b.y * e.v1 + (1.0 - b.x - b.y) * e.v2;
    let to = y - x.point;
    let dist2 = dot(to, to);
    let dist = sqrt(dist2);
    let wi = to / dist;
    let cos_i = dot(x.n, wi);
    let cos_l = abs(dot(normalize(cross(e.v1 - e.v0, e.v2 - e.v0)), wi));
    let facing = valid && cos_i > 0.0 && cos_l > 0.0;
    let fp = bsdf_eval(x.mat, x.wo, to_local(wi, x.frame));
    let t_max = dist * (1.0 - 1.0e-6) - surface_offset(y) / cos_l;
    let wanted = facing && fp.x > 0.0 && t_max > 0.0;
    if !PATH_PACKETS && !wanted {
        return;
    }
    if occluded(x.point + x.lift, wi, t_max, wanted) || !wanted {
        return;
    }
    let light_pdf = e.radiance_w_m2_sr / params.emitter_power * dist2 / cos_l;
    let w = fp.x * cos_i * e.radiance_w_m2_sr / light_pdf * power_heuristic(light_pdf, fp.y);
    contribute(t0, tail, dist, w * scale);
}

// Every light from vertex x (nothing when `valid` is false, but every lane reaches the
// shadow rays); vertex 0 is the camera ray's hit.
fn next_event(pixel: u32, s: u32, v: u32, x: Vertex, valid_vertex: bool, t0: f32, tail: f32, scale: f32) {
    let valid = valid_vertex && !(HAS_MIRROR && x.mat.kind == KIND_MIRROR);
    if LIGHT_COUNT > 0u {
        delta_light(0u, !(LIGHT0_AT_CAMERA && v == 0u), x, valid, t0, tail, scale);
    }
    // Guarded by a constant: lavapipe runs a loop's body once even when no lane enters
    // it, and this one holds a shadow ray.
    if LIGHT_COUNT > 1u {
        for (var l = 1u; l < LIGHT_COUNT; l++) {
            loop_iterations += 1u;
            delta_light(l, true, x, valid, t0, tail, scale);
        }
    }
    if !valid && !PATH_PACKETS {
        return;
    }
    if HAS_EMITTERS {
        area_light(random4(params.seed, pixel, s, dim_light(v)), x, valid, t0, tail, scale);
    }
}
