//! Triangles no shadow ray can be blocked by, which the baked shadow test
//! (`occluded_baked`) leaves out. Two kinds, both decided exactly from the scene:
//!
//! - **Hull faces with every light on the scene's side.** Let H be the closed half-space,
//!   bounded by triangle T's plane, that holds every vertex of the scene and every light.
//!   A shadow ray runs from a point on a surface (in H, lifted off it toward the side its
//!   ray came from, which is H's side) to a light point in H, and stops short of it, so it
//!   stays in H and meets T's plane at most where it starts: it never crosses T. The
//!   walls, floor and ceiling of a room lit from inside; every face of a closed convex
//!   enclosure (the furnace sphere); a box's face resting on the floor.
//! - **Faces of a closed convex solid that turn their back on every light.** A segment
//!   that meets a closed convex solid and ends at a light point outside it leaves the
//!   solid through a face whose plane has that light point strictly on its outer side, and
//!   that face stays in the test. A face with every light point on or inside its plane is
//!   never the way out, so it can go: of a box lit by one point light, the three or more
//!   faces turned away from it. Every light must be outside the solid (for a triangle
//!   light, beyond one of its face planes), or the rule is not used for that solid.
//!
//! In the point-lit Cornell box, 24 of its 34 triangles: 10 wall triangles and 14 of the
//! blocks'; its shadow test is 10 triangles instead of 34.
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
    let vertices: Vec<DVec3> = (bvh.triangles.iter())
        .flat_map(|t| [t.v0, t.v1, t.v2])
        .chain(setup.emitters.iter().flat_map(|e| [e.v0, e.v1, e.v2]))
        .map(f64_point)
        .collect();
    // Each light's points: a point light's position, a triangle light's corners.
    let lights: Vec<Vec<DVec3>> = (setup.lights.iter())
        .map(|l| vec![f64_point(l.position)])
        .chain((setup.emitters.iter()).map(|e| [e.v0, e.v1, e.v2].map(f64_point).to_vec()))
        .collect();
    let light_points: Vec<DVec3> = lights.iter().flatten().copied().collect();
    let scale = (vertices.iter().chain(&light_points))
        .map(|p| p.abs().max_element())
        .fold(0.0, f64::max);
    let tolerance = ON_PLANE_FRACTION * scale;
    let planes: Vec<Option<Plane>> = bvh.triangles.iter().map(Plane::of).collect();
    let mut free: Vec<bool> = (planes.iter())
        .map(|plane| {
            plane.as_ref().is_some_and(|p| {
                let all = vertices.iter().chain(&light_points);
                p.one_side(all, tolerance).is_some()
            })
        })
        .collect();
    for solid in closed_components(bvh) {
        // Outward normals: every vertex of the solid on the inner side of every face
        // (convex), and every light beyond some face (outside it).
        let corners: Vec<DVec3> = (solid.iter())
            .flat_map(|&t| bvh.triangles[t].vertices().map(|v| v.as_dvec3()))
            .collect();
        let mut outward = Vec::with_capacity(solid.len());
        for &t in &solid {
            let Some(p) = planes[t] else { break };
            match p.one_side(corners.iter(), tolerance) {
                Some(Side::Below) => outward.push(p),
                Some(Side::Above) => outward.push(p.flipped()),
                None => break, // not convex
            }
        }
        if outward.len() < solid.len() {
            continue;
        }
        let outside = |light: &Vec<DVec3>| {
            (outward.iter()).any(|p| light.iter().all(|&q| p.height(q) > tolerance))
        };
        if !lights.iter().all(outside) {
            continue;
        }
        for (&t, p) in solid.iter().zip(&outward) {
            if light_points.iter().all(|&q| p.height(q) <= tolerance) {
                free[t] = true;
            }
        }
    }
    free
}

fn f64_point(v: [f32; 3]) -> DVec3 {
    DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

/// A triangle's plane: unit normal and a point on it.
#[derive(Clone, Copy)]
struct Plane {
    normal: DVec3,
    point: DVec3,
}

#[derive(Clone, Copy, PartialEq)]
enum Side {
    Below,
    Above,
}

impl Plane {
    /// None for a degenerate triangle (it hits nothing: its test stays as it is).
    fn of(t: &beatnote_bvh::GpuTriangle) -> Option<Self> {
        let [v0, v1, v2] = [t.v0, t.v1, t.v2].map(f64_point);
        let normal = (v1 - v0).cross(v2 - v0).try_normalize()?;
        Some(Self { normal, point: v0 })
    }

    fn flipped(self) -> Self {
        Self {
            normal: -self.normal,
            ..self
        }
    }

    fn height(&self, p: DVec3) -> f64 {
        self.normal.dot(p - self.point)
    }

    /// The side of the plane every point lies on (within `tolerance`); Below when all lie
    /// on it; None when some lie on each side.
    fn one_side<'a>(
        &self,
        points: impl Iterator<Item = &'a DVec3>,
        tolerance: f64,
    ) -> Option<Side> {
        let (mut below, mut above) = (false, false);
        for &p in points {
            let h = self.height(p);
            below |= h < -tolerance;
            above |= h > tolerance;
            if below && above {
                return None;
            }
        }
        Some(if above { Side::Above } else { Side::Below })
    }
}

/// The triangle sets (connected through shared vertices, exactly equal f32) in which
/// every edge is shared by exactly two triangles: closed surfaces.
fn closed_components(bvh: &SceneBvh) -> Vec<Vec<usize>> {
    use std::collections::HashMap;
    let key = |v: [f32; 3]| v.map(f32::to_bits);
    let mut vertex_ids: HashMap<[u32; 3], usize> = HashMap::new();
    let corners: Vec<[usize; 3]> = (bvh.triangles.iter())
        .map(|t| {
            [t.v0, t.v1, t.v2].map(|v| {
                let next = vertex_ids.len();
                *vertex_ids.entry(key(v)).or_insert(next)
            })
        })
        .collect();
    // Union-find over vertices.
    let mut parent: Vec<usize> = (0..vertex_ids.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for c in &corners {
        for k in 1..3 {
            let (a, b) = (root(&mut parent, c[0]), root(&mut parent, c[k]));
            parent[a] = b;
        }
    }
    let mut sets: HashMap<usize, Vec<usize>> = HashMap::new();
    for (t, c) in corners.iter().enumerate() {
        sets.entry(root(&mut parent, c[0])).or_default().push(t);
    }
    let mut solids: Vec<Vec<usize>> = (sets.into_values())
        .filter(|set| {
            let mut edges: HashMap<(usize, usize), u32> = HashMap::new();
            for &t in set {
                let c = corners[t];
                for (a, b) in [(c[0], c[1]), (c[1], c[2]), (c[2], c[0])] {
                    *edges.entry((a.min(b), a.max(b))).or_default() += 1;
                }
            }
            set.len() >= 4 && edges.values().all(|&n| n == 2)
        })
        .collect();
    solids.sort();
    solids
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
    fn the_cornell_box_keeps_only_the_block_faces_that_face_its_light() {
        let scene = test_scenes::cornell_box(8, 8, 1, 4);
        let bvh = bvh(&scene);
        let free = shadow_free_triangles(&bvh, &TransportSetup::new(&scene));
        assert_eq!(free.len(), 34);
        for (t, &f) in bvh.triangles.iter().zip(&free) {
            let [v0, v1, v2] = t.vertices();
            let on = |axis: usize, c: f32| [v0, v1, v2].iter().all(|v| v[axis] == c);
            // The light is at the origin, in front of the open box: the faces of the
            // blocks turned toward it (block 1: x = -0.1, z = -3.6; block 2: its top
            // y = -0.4, x = 0.15, z = -2.95) are the only ones a shadow ray can leave a
            // block through; walls, feet and the other faces cannot block.
            let facing_light = (on(0, -0.1) && v0.x < 0.0)
                || (on(2, -3.6) && v0.x < 0.0)
                || (on(1, -0.4) && v0.x > 0.0)
                || (on(0, 0.15) && v0.x > 0.0)
                || (on(2, -2.95) && v0.x > 0.0);
            assert_eq!(f, !facing_light, "triangle {:?}", t.vertices());
        }
        assert_eq!(count(&free), 24);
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
        // The blocks keep the faces turned to it (block 1: x = -0.1, z = -4.2; block 2:
        // its top, x = 0.15, z = -3.5), 10 triangles, and the back wall its 2.
        assert_eq!(count(&free), 22);
    }

    #[test]
    fn a_solid_that_holds_a_light_or_is_open_keeps_its_faces() {
        let blocks = |scene: &beatnote_scene::Scene| {
            let bvh = bvh(scene);
            let free = shadow_free_triangles(&bvh, &TransportSetup::new(scene));
            // Block 1's triangles off the floor (its feet are hull faces).
            (bvh.triangles.iter().zip(free))
                .filter(|(t, _)| {
                    let v = t.vertices();
                    v.iter().all(|p| p.x <= -0.1 && p.x >= -0.7) && !v.iter().all(|p| p.y == -1.0)
                })
                .map(|(_, f)| f)
                .collect::<Vec<bool>>()
        };
        let mut scene = test_scenes::cornell_box(8, 8, 1, 4);
        assert_eq!(
            count(&blocks(&scene)),
            6,
            "lit from outside: 3 faces turned away"
        );
        // The light inside block 1: any face can be in the way out.
        if let beatnote_scene::Light::Point { position_m, .. } = &mut scene.lights[0] {
            *position_m = glam::DVec3::new(-0.4, -0.4, -3.9);
        }
        let inside = blocks(&scene);
        assert_eq!((inside.len(), count(&inside)), (10, 0));
        // Block 1 without its top: not closed, no rule for it.
        let mut open = test_scenes::cornell_box(8, 8, 1, 4);
        let top: Vec<usize> = (0..open.geometry.triangles.len())
            .filter(|&i| open.geometry.triangles[i].iter().all(|v| v.y == 0.2))
            .collect();
        assert_eq!(top.len(), 2);
        for &i in top.iter().rev() {
            open.geometry.triangles.remove(i);
            open.geometry.material_index.remove(i);
        }
        let open_free = blocks(&open);
        assert_eq!((open_free.len(), count(&open_free)), (8, 0));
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
