//! Procedural scenes with known answers, for the tests and the transport benchmark:
//! built in code (no files), resolved [`Scene`]s ready for [`TransportSetup::new`].
//!
//! [`TransportSetup::new`]: crate::TransportSetup::new

use std::path::PathBuf;

use beatnote_scene::{
    Camera, Film, FilmOrigin, Geometry, Integrator, Lens, Light, Material, OutputPaths,
    PixelSampling, Scene,
};
use beatnote_sensor::{SensorConfig, Waveform};
use glam::{DVec3, Vec3};

/// Two triangles of the quad a, b, c, d (in order around it).
pub fn quad(a: Vec3, b: Vec3, c: Vec3, d: Vec3) -> Vec<[Vec3; 3]> {
    vec![[a, b, c], [a, c, d]]
}

/// The 12 triangles of the axis-aligned box [lo, hi].
pub fn cuboid(lo: Vec3, hi: Vec3) -> Vec<[Vec3; 3]> {
    let p = |x: bool, y: bool, z: bool| {
        Vec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    let (f, t) = (false, true);
    [
        quad(p(f, f, f), p(t, f, f), p(t, t, f), p(f, t, f)),
        quad(p(f, f, t), p(f, t, t), p(t, t, t), p(t, f, t)),
        quad(p(f, f, f), p(f, t, f), p(f, t, t), p(f, f, t)),
        quad(p(t, f, f), p(t, f, t), p(t, t, t), p(t, t, f)),
        quad(p(f, f, f), p(f, f, t), p(t, f, t), p(t, f, f)),
        quad(p(f, t, f), p(t, t, f), p(t, t, t), p(f, t, t)),
    ]
    .concat()
}

/// An icosphere of `radius` about `centre`: the icosahedron subdivided `levels` times
/// (20·4^levels triangles), vertices on the sphere (computed in f64).
pub fn icosphere(centre: DVec3, radius: f64, levels: u32) -> Vec<[Vec3; 3]> {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let v: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let faces = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<[DVec3; 3]> = faces.iter().map(|f| f.map(|i| v[i])).collect();
    for _ in 0..levels {
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (
                    (a + b).normalize(),
                    (b + c).normalize(),
                    (c + a).normalize(),
                );
                [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
            })
            .collect();
    }
    tris.iter()
        .map(|t| t.map(|p| (centre + radius * p).as_vec3()))
        .collect()
}

/// A height field over the unit square: 2·n² triangles, vertex (i, j) at
/// (i/n, height(i, j), j/n). Traversal tests use bumpy ones (shared edges and vertices
/// at many heights).
pub fn height_field(n: usize, height: impl Fn(usize, usize) -> f32) -> Vec<[Vec3; 3]> {
    let p = |i: usize, j: usize| Vec3::new(i as f32 / n as f32, height(i, j), j as f32 / n as f32);
    let mut tris = Vec::with_capacity(2 * n * n);
    for i in 0..n {
        for j in 0..n {
            tris.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
            tris.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
        }
    }
    tris
}

/// A square of side `size` at depth `z` (facing +z) split into about `triangles`
/// triangles (a grid), with a gentle ripple of `ripple_m` so the BVH is not flat.
pub fn grid_plane(z: f32, size: f32, triangles: usize, ripple_m: f32) -> Vec<[Vec3; 3]> {
    let n = ((triangles as f64 / 2.0).sqrt().ceil() as usize).max(1);
    let h = size / 2.0;
    let p = |i: usize, j: usize| {
        let x = -h + size * i as f32 / n as f32;
        let y = -h + size * j as f32 / n as f32;
        let r = ripple_m * ((x * 7.0).sin() * (y * 5.0).cos());
        Vec3::new(x, y, z + r)
    };
    let mut tris = Vec::with_capacity(2 * n * n);
    for i in 0..n {
        for j in 0..n {
            tris.extend(quad(p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)));
        }
    }
    tris
}

/// Camera at the origin looking down −z, 60° field of view, jittered sampling, one
/// isotropic 1 W point light at the camera, 1 mm bins, a 30 MHz homodyne sensor.
pub fn base_scene(width: u32, height: u32, spp: u32) -> Scene {
    Scene {
        source: None,
        seed: 1,
        camera: Camera {
            position_m: DVec3::ZERO,
            look_at_m: DVec3::new(0.0, 0.0, -1.0),
            up: DVec3::Y,
            fov_deg: 60.0,
            width_px: width,
            height_px: height,
            spp,
            sampling: PixelSampling::Jittered,
            lens: Lens::Pinhole,
        },
        integrator: Integrator::default(),
        lights: vec![Light::Point {
            position_m: DVec3::ZERO,
            power_w: 1.0,
        }],
        geometry: Geometry::default(),
        materials: Vec::new(),
        mesh_materials: Vec::new(),
        load_notes: Vec::new(),
        film: Film {
            bin_width_opl_m: 1e-3,
            temporal_bins: 64,
            origin: FilmOrigin::FirstHit,
        },
        sensor: SensorConfig::homodyne(Waveform::Sine, 30e6),
        output: OutputPaths {
            directory: PathBuf::from("out"),
            name: "scene".into(),
        },
        motion: None,
    }
}

/// Appends `triangles` with a new material; returns its index.
pub fn add_mesh(scene: &mut Scene, triangles: Vec<[Vec3; 3]>, material: Material) -> u32 {
    let m = scene.materials.len() as u32;
    scene.materials.push(material);
    scene
        .geometry
        .material_index
        .extend(std::iter::repeat_n(m, triangles.len()));
    scene.geometry.triangles.extend(triangles);
    m
}

/// Benchmark scene (a): a plane at 2 m with eight raised blocks (5–40 cm tall, 30 cm
/// wide), point light at the camera. The plane has `plane_triangles` triangles (2 for
/// the benchmark; more for the triangle-scaling runs).
pub fn blocks_plane(width: u32, height: u32, spp: u32, plane_triangles: usize) -> Scene {
    let mut s = base_scene(width, height, spp);
    let ripple = if plane_triangles > 2 { 1e-3 } else { 0.0 };
    add_mesh(
        &mut s,
        grid_plane(-2.0, 4.0, plane_triangles, ripple),
        Material::lambertian(0.5),
    );
    let mut blocks = Vec::new();
    for k in 0..8 {
        let x = -0.9 + 0.6 * (k % 4) as f32;
        let y = if k < 4 { -0.4 } else { 0.3 };
        let h = 0.05 + 0.05 * k as f32;
        blocks.extend(cuboid(
            Vec3::new(x - 0.15, y - 0.15, -2.0),
            Vec3::new(x + 0.15, y + 0.15, -2.0 + h),
        ));
    }
    add_mesh(&mut s, blocks, Material::lambertian(0.7));
    s
}

/// The camera inside a room: floor, ceiling and side walls reach 3 m behind it (their
/// triangles cross the camera plane), a back wall 5 m ahead (and one behind), two blocks, and a panel
/// made of two coincident quads of different albedo (exact ties: the lower triangle
/// order wins, and the two differ in the result if it does not). Camera looking a
/// little down and to the side, point light at the camera; direct light.
pub fn room_around_camera(width: u32, height: u32, spp: u32) -> Scene {
    let mut s = base_scene(width, height, spp);
    s.camera.look_at_m = DVec3::new(0.3, -0.4, -1.0);
    s.camera.fov_deg = 80.0;
    let v = Vec3::new;
    let (x0, x1, y0, y1, z_back, z_front) = (-2.0, 2.5, -1.2, 1.6, -5.0, 3.0);
    // The room's six faces; the one at z_front lies wholly behind the camera.
    let room = cuboid(v(x0, y0, z_back), v(x1, y1, z_front));
    add_mesh(&mut s, room, Material::lambertian(0.6));
    let mut blocks = cuboid(v(-0.8, y0, -3.0), v(-0.2, -0.6, -2.4));
    blocks.extend(cuboid(v(0.6, y0, -2.2), v(1.0, -0.9, -1.8)));
    add_mesh(&mut s, blocks, Material::lambertian(0.8));
    let panel = quad(
        v(0.2, -0.5, -3.5),
        v(1.4, -0.5, -3.5),
        v(1.4, 0.5, -3.0),
        v(0.2, 0.5, -3.0),
    );
    add_mesh(&mut s, panel.clone(), Material::lambertian(0.3));
    add_mesh(&mut s, panel, Material::lambertian(0.9));
    s
}

/// Benchmark scene (b): a Cornell box 2 m wide (x, y ∈ [−1, 1], z ∈ [−4.5, −2.5], open
/// toward the camera 2.5 m in front of it), white walls 0.7, the two side walls 0.5, two
/// white blocks; point light at the camera; 45° field of view.
pub fn cornell_box(width: u32, height: u32, spp: u32, max_bounces: u32) -> Scene {
    let mut s = base_scene(width, height, spp);
    s.camera.position_m = DVec3::new(0.0, 0.0, 0.0);
    s.camera.fov_deg = 45.0;
    s.lights = vec![Light::Point {
        position_m: DVec3::ZERO,
        power_w: 1.0,
    }];
    s.integrator = Integrator {
        max_bounces,
        rr_start_bounce: 3,
    };
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let (z0, z1) = (-2.5f32, -4.5f32);
    let white = Material::lambertian(0.7);
    let mut walls = Vec::new();
    walls.extend(quad(
        v(-1., -1., z0),
        v(1., -1., z0),
        v(1., -1., z1),
        v(-1., -1., z1),
    ));
    walls.extend(quad(
        v(-1., 1., z0),
        v(-1., 1., z1),
        v(1., 1., z1),
        v(1., 1., z0),
    ));
    walls.extend(quad(
        v(-1., -1., z1),
        v(1., -1., z1),
        v(1., 1., z1),
        v(-1., 1., z1),
    ));
    add_mesh(&mut s, walls, white);
    add_mesh(
        &mut s,
        quad(
            v(-1., -1., z0),
            v(-1., -1., z1),
            v(-1., 1., z1),
            v(-1., 1., z0),
        ),
        Material::lambertian(0.5),
    );
    add_mesh(
        &mut s,
        quad(v(1., -1., z0), v(1., 1., z0), v(1., 1., z1), v(1., -1., z1)),
        Material::lambertian(0.5),
    );
    let mut blocks = cuboid(v(-0.7, -1.0, -4.2), v(-0.1, 0.2, -3.6));
    blocks.extend(cuboid(v(0.15, -1.0, -3.5), v(0.7, -0.4, -2.95)));
    add_mesh(&mut s, blocks, white);
    s
}

/// SPEC §10.4: camera and light at the centre of a closed diffuse sphere (icosphere of
/// 20·4^levels triangles) of `radius` and `albedo`; 90° field of view.
pub fn furnace(radius: f64, albedo: f32, levels: u32, width: u32, spp: u32) -> Scene {
    let mut s = base_scene(width, width, spp);
    s.camera.fov_deg = 90.0;
    add_mesh(
        &mut s,
        icosphere(DVec3::ZERO, radius, levels),
        Material::lambertian(albedo),
    );
    s.film.bin_width_opl_m = radius * 1e-2;
    s.film.temporal_bins = 1000;
    s
}

/// Every length of `scene` (geometry, camera, lights, film) multiplied by `k`; light
/// powers by k² so that radiance is scale-invariant.
pub fn scaled(mut scene: Scene, k: f64) -> Scene {
    let kf = k as f32;
    // Device = R·(world − origin): scaling the device numbers and the origin by k
    // scales the world by k in any frame.
    scene.geometry.frame.origin_m *= k;
    for t in &mut scene.geometry.triangles {
        for v in t.iter_mut() {
            *v *= kf;
        }
    }
    scene.camera.position_m *= k;
    scene.camera.look_at_m *= k;
    if let Lens::ThinLens {
        aperture_diameter_m,
        focus_distance_m,
    } = &mut scene.camera.lens
    {
        *aperture_diameter_m *= k;
        *focus_distance_m *= k;
    }
    for l in &mut scene.lights {
        match l {
            Light::Point {
                position_m,
                power_w,
            }
            | Light::Spot {
                position_m,
                power_w,
                ..
            } => {
                *position_m *= k;
                *power_w *= k * k;
            }
        }
    }
    scene.film.bin_width_opl_m *= k;
    if let FilmOrigin::Fixed { start_opl_m } = &mut scene.film.origin {
        *start_opl_m *= k;
    }
    scene
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_is_closed_and_on_the_sphere() {
        let tris = icosphere(DVec3::new(1.0, 2.0, 3.0), 2.0, 2);
        assert_eq!(tris.len(), 320);
        for t in &tris {
            for v in t {
                let r = (v.as_dvec3() - DVec3::new(1.0, 2.0, 3.0)).length();
                assert!((r - 2.0).abs() < 1e-6);
            }
        }
        // Closed: every edge is shared by exactly two triangles.
        let mut edges = std::collections::HashMap::new();
        for t in &tris {
            for k in 0..3 {
                let (a, b) = (t[k].to_array(), t[(k + 1) % 3].to_array());
                let key = if a < b { (a, b) } else { (b, a) };
                let key = (key.0.map(f32::to_bits), key.1.map(f32::to_bits));
                *edges.entry(key).or_insert(0) += 1;
            }
        }
        assert!(edges.values().all(|&c| c == 2));
    }

    #[test]
    fn scenes_have_a_material_per_triangle() {
        for s in [
            blocks_plane(8, 8, 1, 2),
            blocks_plane(8, 8, 1, 1000),
            cornell_box(8, 8, 1, 4),
            furnace(1.0, 0.5, 1, 8, 1),
        ] {
            assert_eq!(s.geometry.triangles.len(), s.geometry.material_index.len());
            let m = s.materials.len() as u32;
            assert!(s.geometry.material_index.iter().all(|&i| i < m));
        }
        assert_eq!(
            blocks_plane(8, 8, 1, 2).geometry.triangles.len(),
            2 + 8 * 12
        );
        let n = blocks_plane(8, 8, 1, 1000).geometry.triangles.len();
        assert!((1000..1200).contains(&(n - 96)), "{n}");
    }
}
