//! Triangles no shadow ray can be blocked by: faces of the scene's hull that have every
//! light on the scene's side. The baked shadow test (`occluded_baked`) leaves them out.
//!
//! Why that is exact: let H be the closed half-space, bounded by triangle T's plane, that
//! holds every vertex of the scene and every light. A shadow ray runs from a point on a
//! surface (in H, lifted off it toward the side its ray came from, which is H's side) to a
//! light point in H, and stops short of it, so it stays in H and meets T's plane at most
//! where it starts: it never crosses T. The walls, floor and ceiling of a room lit from
//! inside are such faces, and so is every face of a closed convex enclosure (the furnace
//! sphere), and a box's face resting on the floor. In the Cornell box 14 of its 34
//! triangles: the shadow test is then 20 triangles instead of 34.
//!
//! Where the BVH and the baked test could answer differently: a ray that starts within
//! f32 rounding of T's plane (a path vertex in the corner where a wall meets the floor)
//! can cross it by rounding, and the BVH reports a hit there that no exact computation
//! would; the baked test does not.

use beatnote_bvh::SceneBvh;
use beatnote_transport::TransportSetup;
use glam::DVec3;

/// Coordinates closer to a plane than this fraction of the scene's largest coordinate
/// count as on it: f32 vertices of one flat wall are coplanar only to their rounding
/// (2⁻²⁴), so this is 17 of those steps, and 1/3 of the tracer's surface offset (3e-6 of the
/// coordinates' magnitude), which already ignores anything nearer a ray's origin.
const ON_PLANE_FRACTION: f64 = 1.0e-6;

/// For each triangle of `bvh` (in its order, the records' key), whether no shadow ray of
/// `setup` can be blocked by it (see the module doc).
pub fn shadow_free_triangles(bvh: &SceneBvh, setup: &TransportSetup) -> Vec<bool> {
    let d = |v: [f32; 3]| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
    let vertices: Vec<DVec3> = bvh
        .triangles
        .iter()
        .flat_map(|t| [t.v0, t.v1, t.v2])
        .chain(setup.emitters.iter().flat_map(|e| [e.v0, e.v1, e.v2]))
        .map(d)
        .collect();
    let lights: Vec<DVec3> = setup.lights.iter().map(|l| d(l.position)).collect();
    let scale = vertices
        .iter()
        .chain(&lights)
        .map(|p| p.abs().max_element())
        .fold(0.0, f64::max);
    let tolerance = ON_PLANE_FRACTION * scale;
    bvh.triangles
        .iter()
        .map(|t| {
            let [v0, v1, v2] = [t.v0, t.v1, t.v2].map(d);
            let Some(normal) = (v1 - v0).cross(v2 - v0).try_normalize() else {
                return false; // degenerate: hits nothing anyway, keep the test as it is
            };
            let side = |p: &DVec3| normal.dot(*p - v0);
            let (mut below, mut above) = (false, false);
            for s in vertices.iter().chain(&lights).map(side) {
                below |= s < -tolerance;
                above |= s > tolerance;
                if below && above {
                    return false;
                }
            }
            true
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use beatnote_transport::test_scenes;

    fn bvh(scene: &beatnote_scene::Scene) -> SceneBvh {
        SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap()
    }

    fn free(scene: &beatnote_scene::Scene) -> Vec<bool> {
        shadow_free_triangles(&bvh(scene), &TransportSetup::new(scene))
    }

    fn count(v: &[bool]) -> usize {
        v.iter().filter(|&&f| f).count()
    }

    #[test]
    fn the_cornell_box_walls_and_the_blocks_feet_are_free() {
        let scene = test_scenes::cornell_box(8, 8, 1, 4);
        let bvh = bvh(&scene);
        let free = shadow_free_triangles(&bvh, &TransportSetup::new(&scene));
        assert_eq!(free.len(), 34);
        for (t, &f) in bvh.triangles.iter().zip(&free) {
            let [v0, v1, v2] = t.vertices();
            // Walls: on x = ±1, y = ±1 or z = -4.5; the blocks' bottoms: on y = -1.
            let on = |axis: usize, c: f32| [v0, v1, v2].iter().all(|v| v[axis] == c);
            let wall = on(0, -1.0) || on(0, 1.0) || on(1, -1.0) || on(1, 1.0) || on(2, -4.5);
            assert_eq!(f, wall, "triangle {:?}", t.vertices());
        }
        assert_eq!(count(&free), 14);
    }

    #[test]
    fn a_light_behind_a_wall_keeps_that_wall() {
        let mut scene = test_scenes::cornell_box(8, 8, 1, 4);
        // Behind the back wall (z = -4.5): that wall can block it, the others cannot.
        if let beatnote_scene::Light::Point { position_m, .. } = &mut scene.lights[0] {
            position_m.z = -5.0;
        }
        let bvh = bvh(&scene);
        let free = shadow_free_triangles(&bvh, &TransportSetup::new(&scene));
        for (t, &f) in bvh.triangles.iter().zip(&free) {
            if t.vertices().iter().all(|v| v.z == -4.5) {
                assert!(!f, "the back wall is between the light and the box");
            }
        }
        assert_eq!(count(&free), 12);
    }

    #[test]
    fn every_face_of_a_lit_enclosure_is_free_and_an_open_one_is_not() {
        let furnace = test_scenes::furnace(1.0, 0.5, 1, 8, 1);
        let f = free(&furnace);
        assert_eq!(
            count(&f),
            f.len(),
            "inside a convex sphere nothing occludes"
        );
        // A lone flat mesh lit from one side has nothing on the other: free. Lights on
        // both sides of it: either could be blocked.
        let mut plane = test_scenes::blocks_plane(8, 8, 1, 1);
        let lit_plane = free(&plane);
        assert!(lit_plane.iter().any(|&f| f), "the ground under the blocks");
        assert!(!lit_plane.iter().all(|&f| f), "the blocks' sides");
        for axis in 0..3 {
            for sign in [-100.0, 100.0] {
                let mut position_m = glam::DVec3::ZERO;
                position_m[axis] = sign;
                plane.lights.push(beatnote_scene::Light::Point {
                    position_m,
                    power_w: 1.0,
                });
            }
        }
        assert_eq!(
            count(&free(&plane)),
            0,
            "lights all around: every face can block"
        );
    }
}
