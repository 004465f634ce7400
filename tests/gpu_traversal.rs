//! The WGSL BVH traversal against obvhs's CPU `ray_traverse` (an independent oracle:
//! its own tree and its own Möller–Trumbore test) on thousands of random rays.

mod common;

use std::time::Duration;

use beatnote_bvh::SceneBvh;
use glam::Vec3;
use obvhs::{
    BvhBuildParams,
    bvh2::builder::build_bvh2_from_tris,
    ray::{Ray, RayHit},
    triangle::Triangle,
};

fn bumpy_grid(n: usize) -> Vec<[Vec3; 3]> {
    beatnote_transport::test_scenes::height_field(n, |i, j| {
        (((i * 7 + j * 13) % 5) as f32 * 0.05) + 0.01 * (i as f32 * 0.7).sin()
    })
}

use beatnote_gpu::traverse::{RecordLayout, Tracing};

#[test]
fn gpu_traversal_matches_obvhs_from_the_texture() {
    for tracing in [Tracing::PerRay, Tracing::Packets] {
        for per_record in [1, 2] {
            traversal_matches_obvhs(40, Some(RecordLayout::Texture), per_record, tracing);
        }
    }
}

#[test]
fn gpu_traversal_matches_obvhs_from_the_uniform_buffer() {
    // 450 triangles: 3600 texels with one triangle a record, 2475 with two, within the
    // uniform buffer's 4096.
    for tracing in [Tracing::PerRay, Tracing::Packets] {
        for per_record in [1, 2] {
            traversal_matches_obvhs(15, Some(RecordLayout::Uniform), per_record, tracing);
            traversal_matches_obvhs(15, Some(RecordLayout::Texture), per_record, tracing);
        }
    }
}

/// The GPU strategy's wide BVH (one ray per invocation, storage buffers) finds obvhs's
/// hits too, on a small and a larger grid (deeper trees, full eight-child nodes).
#[test]
fn wide_traversal_matches_obvhs() {
    for grid in [8, 40] {
        traversal_matches_obvhs(grid, None, 1, Tracing::Wide);
    }
}

/// Every triangle baked into the shader (what path tracing in small enclosures runs)
/// finds obvhs's hits too, in either slot numbering.
#[test]
fn baked_traversal_matches_obvhs() {
    for per_record in [1, 2] {
        traversal_matches_obvhs(8, None, per_record, Tracing::Baked);
    }
}

#[test]
fn a_bvh_too_large_for_the_uniform_buffer_is_refused_or_placed_in_the_texture() {
    let ctx = common::gpu();
    let tris = bumpy_grid(40);
    let bvh = SceneBvh::build(&tris, &vec![0; tris.len()]).unwrap();
    let rays = [(Vec3::new(0.5, 2.0, 0.5), -Vec3::Y)];
    let err = beatnote_gpu::traverse::closest_hits(
        &ctx,
        &bvh,
        &rays,
        Some(RecordLayout::Uniform),
        None,
        Tracing::PerRay,
    )
    .unwrap_err();
    assert!(err.to_string().contains("uniform buffer"), "{err}");
    // The automatic choice takes the texture and hits.
    let hits =
        beatnote_gpu::traverse::closest_hits(&ctx, &bvh, &rays, None, None, Tracing::Packets)
            .unwrap();
    assert!(hits[0].is_some());
}

fn traversal_matches_obvhs(
    grid: usize,
    layout: Option<RecordLayout>,
    per_record: usize,
    tracing: Tracing,
) {
    let ctx = common::gpu();
    let tris = bumpy_grid(grid);
    let bvh = SceneBvh::build(&tris, &vec![0; tris.len()]).unwrap();
    let otris: Vec<Triangle> = tris
        .iter()
        .map(|t| Triangle {
            v0: t[0].into(),
            v1: t[1].into(),
            v2: t[2].into(),
        })
        .collect();
    let obvh = build_bvh2_from_tris(
        &otris,
        BvhBuildParams::medium_build(),
        &mut Duration::default(),
    );

    let mut rnd = common::xorshift(0x2545f4914f6cdd1du64);
    let rays: Vec<(Vec3, Vec3)> = (0..8192)
        .map(|_| {
            let o = Vec3::new(rnd() * 1.6 - 0.3, 0.5 + rnd(), rnd() * 1.6 - 0.3);
            let target = Vec3::new(rnd(), rnd() * 0.25, rnd());
            (o, (target - o).normalize())
        })
        .collect();
    let gpu_hits =
        beatnote_gpu::traverse::closest_hits(&ctx, &bvh, &rays, layout, Some(per_record), tracing)
            .unwrap();
    let mut hits = 0;
    let mut edge_cases = 0;
    for (i, ((o, d), ours)) in rays.iter().zip(&gpu_hits).enumerate() {
        let mut oh = RayHit::none();
        let theirs = obvh
            .ray_traverse(Ray::new_inf((*o).into(), (*d).into()), &mut oh, |r, id| {
                otris[obvh.primitive_indices[id] as usize].intersect(r)
            })
            .then(|| (oh.t, obvh.primitive_indices[oh.primitive_id as usize]));
        match (ours, theirs) {
            (Some((t, tri)), Some((t_ref, tri_ref))) => {
                hits += 1;
                if *tri == tri_ref {
                    assert!(
                        (t - t_ref).abs() <= 2e-6 * t_ref,
                        "ray {i}: t {t} vs {t_ref}"
                    );
                } else {
                    // Within rounding of a shared edge either neighbour is right: they
                    // must be adjacent and the hit must lie on (next to) that edge.
                    let (a, b) = (tris[*tri as usize], tris[tri_ref as usize]);
                    let shared = a.iter().filter(|v| b.contains(v)).count();
                    assert!(
                        shared >= 1,
                        "ray {i}: non-adjacent triangles {tri} vs {tri_ref}"
                    );
                    assert!(
                        (t - t_ref).abs() <= 1e-4 * t_ref,
                        "ray {i}: t {t} vs {t_ref}"
                    );
                    edge_cases += 1;
                }
            }
            (None, None) => {}
            (a, b) => panic!("ray {i} o={o} d={d}: GPU {a:?}, obvhs {b:?}"),
        }
    }
    assert!(hits > 6000, "most test rays must hit ({hits})");
    assert!(
        edge_cases < hits / 100,
        "{edge_cases} of {hits} hits picked another triangle"
    );
}

#[test]
fn gpu_traversal_of_empty_scene_misses() {
    let ctx = common::gpu();
    let bvh = SceneBvh::build(&[], &[]).unwrap();
    for tracing in [Tracing::Packets, Tracing::Wide] {
        let hits = beatnote_gpu::traverse::closest_hits(
            &ctx,
            &bvh,
            &[(Vec3::ZERO, Vec3::Z)],
            None,
            None,
            tracing,
        )
        .unwrap();
        assert_eq!(hits, vec![None], "{tracing:?}");
    }
}

/// Rays exactly parallel to two axes, running along a face of the unit cube (and so along
/// the faces of the boxes around it) meet the edge of the face ahead of them: the slab test
/// must not end the parallel axes' slab at t = 0 there ((bmax − o)·1e30 = 0), on the GPU
/// (both tracings, both layouts) or in the CPU twin.
#[test]
fn rays_running_along_a_box_face_hit_the_edge_ahead() {
    let ctx = common::gpu();
    let corner = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let mut tris = Vec::new();
    for axis in 0..3 {
        for side in [0.0, 1.0] {
            let at = |u: f32, v: f32| {
                let mut p = [0.0; 3];
                p[axis] = side;
                p[(axis + 1) % 3] = u;
                p[(axis + 2) % 3] = v;
                corner(p[0], p[1], p[2])
            };
            tris.push([at(0.0, 0.0), at(1.0, 0.0), at(1.0, 1.0)]);
            tris.push([at(0.0, 0.0), at(1.0, 1.0), at(0.0, 1.0)]);
        }
    }
    let bvh = SceneBvh::build(&tris, &vec![0; tris.len()]).unwrap();
    let mut rays = Vec::new();
    for face_axis in 0..3 {
        for side in [0.0, 1.0] {
            for travel in (0..3).filter(|&a| a != face_axis) {
                let third = 3 - face_axis - travel;
                let mut o = [0.0f32; 3];
                o[face_axis] = side;
                o[travel] = -1.0;
                o[third] = 0.5;
                let mut d = [0.0f32; 3];
                d[travel] = 1.0;
                rays.push((Vec3::from(o), Vec3::from(d)));
            }
        }
    }
    for (o, d) in &rays {
        let cpu = bvh.closest_hit(*o, *d, 0.0, f32::INFINITY);
        assert!(
            cpu.is_some_and(|h| (h.t - 1.0).abs() < 1e-6),
            "CPU twin, o={o} d={d}: {cpu:?}"
        );
    }
    for layout in [RecordLayout::Texture, RecordLayout::Uniform] {
        for tracing in [
            Tracing::PerRay,
            Tracing::Packets,
            Tracing::Baked,
            Tracing::Wide,
        ] {
            for per_record in [1, 2] {
                let hits = beatnote_gpu::traverse::closest_hits(
                    &ctx,
                    &bvh,
                    &rays,
                    Some(layout),
                    Some(per_record),
                    tracing,
                )
                .unwrap();
                for ((o, d), hit) in rays.iter().zip(&hits) {
                    assert!(
                        hit.is_some_and(|(t, _)| (t - 1.0).abs() < 1e-6),
                        "{layout:?} {per_record} {tracing:?}, o={o} d={d}: {hit:?}"
                    );
                }
            }
        }
    }
}
