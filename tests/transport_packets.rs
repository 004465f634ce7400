//! Packet traversal (direct-light renders trace neighbouring pixels' rays together, path
//! tracing its shadow rays, sharing every BVH record fetch) and the GPU strategy's wide
//! BVH give exactly the answer of one ray at a time: the same triangle and the same
//! bits, also where two triangles are hit at the same distance (the tie rule), with
//! lanes past the end of a tile running as ghosts or without a path, and whatever the
//! tiling.

mod common;
mod transport_common;

use beatnote_bvh::SceneBvh;
use beatnote_gpu::shaders::Lanes;
use beatnote_gpu::traverse::{RecordLayout, Tracing, closest_hits};
use beatnote_gpu::{RenderOptions, RenderResult};
use beatnote_scene::Scene;
use beatnote_transport::test_scenes;
use glam::Vec3;
use transport_common::*;

/// A unit grid of 2·n² triangles at heights that make shared edges and vertices.
fn grid(n: usize) -> Vec<[Vec3; 3]> {
    test_scenes::height_field(n, |i, j| ((i * 3 + j * 5) % 4) as f32 * 0.125)
}

/// Rays aimed at grid vertices and edge midpoints (where neighbouring triangles are hit
/// at the same distance), from origins above the grid; 1000 rays: not a multiple of 8,
/// so the last packet has ghost lanes.
fn tie_rays(n: usize) -> Vec<(Vec3, Vec3)> {
    let mut rnd = common::xorshift(0x9e3779b97f4a7c15u64);
    (0..1000)
        .map(|k| {
            let (i, j) = ((k * 7) % (n + 1), (k * 13) % (n + 1));
            let mut target = Vec3::new(i as f32 / n as f32, 0.0, j as f32 / n as f32);
            if k % 3 == 1 && i < n {
                target.x += 0.5 / n as f32;
            }
            target.y = ((i * 3 + j * 5) % 4) as f32 * 0.125;
            let o = Vec3::new(rnd() * 1.4 - 0.2, 1.5 + rnd(), rnd() * 1.4 - 0.2);
            // Some rays straight down: their hits on shared edges tie exactly.
            let o = if k % 4 == 0 {
                Vec3::new(target.x, 2.0, target.z)
            } else {
                o
            };
            (o, (target - o).normalize())
        })
        .collect()
}

#[test]
fn packets_and_baked_triangles_give_the_per_ray_answer_bit_for_bit_and_so_does_the_cpu_twin() {
    let ctx = common::gpu();
    assert!(
        matches!(ctx.lanes, Lanes::Subgroup { .. }),
        "lavapipe has subgroups of 8: the packet path must be the one under test"
    );
    let n = 12;
    let tris = grid(n);
    let bvh = SceneBvh::build(&tris, &vec![0; tris.len()]).unwrap();
    let rays = tie_rays(n);
    for (layout, per_record) in [
        (RecordLayout::Uniform, 1),
        (RecordLayout::Uniform, 2),
        (RecordLayout::Texture, 1),
        (RecordLayout::Texture, 2),
    ] {
        let per = Some(per_record);
        let per_ray = closest_hits(&ctx, &bvh, &rays, Some(layout), per, Tracing::PerRay).unwrap();
        let packets = closest_hits(&ctx, &bvh, &rays, Some(layout), per, Tracing::Packets).unwrap();
        // Every triangle baked in, tested in tie-key order: the same tie rule decides.
        let baked = closest_hits(&ctx, &bvh, &rays, Some(layout), per, Tracing::Baked).unwrap();
        // The GPU strategy's wide BVH: another tree, another order, the same tie rule.
        let wide = closest_hits(&ctx, &bvh, &rays, None, None, Tracing::Wide).unwrap();
        let bits = |h: &Option<(f32, u32)>| h.map(|(t, id)| (t.to_bits(), id));
        let mut ties = 0;
        for (k, (o, d)) in rays.iter().enumerate() {
            for (how, hits) in [("packets", &packets), ("baked", &baked), ("wide", &wide)] {
                assert_eq!(
                    bits(&per_ray[k]),
                    bits(&hits[k]),
                    "{layout:?} ray {k}: per ray {:?}, {how} {:?}",
                    per_ray[k],
                    hits[k]
                );
            }
            let cpu = bvh.closest_hit(*o, *d, 0.0, 3.0e38).map(|h| {
                (
                    h.t.to_bits(),
                    bvh.triangles[h.triangle as usize].source_index,
                )
            });
            assert_eq!(
                bits(&per_ray[k]),
                cpu,
                "{layout:?} ray {k}: GPU vs CPU twin"
            );
            // Count rays that really tie: another triangle is hit at the same distance.
            if let Some((t, id)) = per_ray[k] {
                let others = tris.iter().enumerate().filter(|&(i, tri)| {
                    i as u32 != id
                        && beatnote_bvh::intersect_watertight(
                            *o,
                            *d,
                            0.0,
                            3.0e38,
                            &beatnote_bvh::GpuTriangle {
                                v0: tri[0].into(),
                                material: 0,
                                v1: tri[1].into(),
                                source_index: i as u32,
                                v2: tri[2].into(),
                                _pad: 0,
                            },
                        )
                        .is_some_and(|h| h.t == t)
                });
                ties += (others.count() > 0) as usize;
            }
        }
        assert!(ties > 50, "the test must exercise exact ties ({ties})");
    }
}

/// Renders `scene` with packets in each tiling and asserts the output and the ray count
/// equal those of the one-lane build; returns the one-lane render.
fn assert_packets_match_one_lane(
    scene: &Scene,
    tiles: &[Option<u32>],
    samples_per_pass: u32,
) -> RenderResult {
    let ctx = common::gpu();
    let single = ctx.with_lanes(Lanes::Single);
    let reference = gpu_render(&single, scene, RenderOptions::default());
    for &tile in tiles {
        let options = RenderOptions {
            tile_pixels: tile,
            samples_per_pass: Some(samples_per_pass),
            ..Default::default()
        };
        let packets = gpu_render(&ctx, scene, options);
        assert!(
            bits(&packets) == bits(&reference),
            "tile {tile:?}: packets changed the output"
        );
        assert_eq!(packets.stats.rays, reference.stats.rays, "tile {tile:?}");
    }
    reference
}

#[test]
fn a_direct_render_with_packets_equals_the_one_lane_render_whatever_the_tiling() {
    let scene = shadowed_scene();
    assert!(
        scene.integrator.max_bounces == 1,
        "the packet path is direct light"
    );
    let reference =
        assert_packets_match_one_lane(&scene, &[None, Some(37), Some(64), Some(100)], 4);
    assert!(
        reference.stats.rays > reference.stats.paths,
        "shadow rays were traced"
    );
}

#[test]
fn a_path_traced_render_with_packets_equals_the_one_lane_render_whatever_the_tiling() {
    // Mirror, GGX, an area light (its shadow rays too), a spot away from the camera,
    // a thin lens, roulette; 19×13 px, so tiles end inside a subgroup.
    let mut scene = every_path_box_with_spot(19, 13, 5, 4);
    scene.integrator.rr_start_bounce = 2;
    let reference = assert_packets_match_one_lane(&scene, &[None, Some(37), Some(100)], 2);
    assert!(
        reference.stats.rays > 2 * reference.stats.paths,
        "bounce and shadow rays were traced"
    );
}
