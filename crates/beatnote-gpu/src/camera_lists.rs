//! Candidate lists for camera rays: for a direct-light render through a pinhole, each
//! packet of 8 neighbouring pixels gets, once per render, the triangles its camera rays
//! can hit (Weghorst, Hooper & Greenberg's first-hit culling, per packet). The tracer
//! then tests those few triangles in tie-key order instead of walking the BVH: the same
//! triangle test and tie rule, so the same hits bit for bit (tests/camera_lists.rs), at
//! a fraction of the loads and steps on lavapipe, where a BVH step is a chain of
//! lane-by-lane loads and votes.
//!
//! A list is conservative: a triangle is left out only when all three vertices lie
//! outside one face of the packet's pyramid of rays (or behind the camera) by more than
//! the rounding of the shader's ray and triangle arithmetic, so every triangle the
//! shader's test could report for a ray of the packet is in it.

use std::ops::Range;

use beatnote_transport::camera::CameraBasis;
use glam::{DMat3, DVec3};

use crate::geometry::{BvhRecords, RecordTriangle};

/// Pixels a packet holds: the lanes of one subgroup on lavapipe (`LANES_EIGHT`).
pub const PACKET_PIXELS: u32 = 8;

/// Texels of one candidate on the device: v0, v1, v2 (with the normal in their w
/// components) and (slot, material, source index, 0), as shaders/shared/lists.wgsl
/// reads them.
pub const CANDIDATE_TEXELS: usize = 4;

/// The lists are used when a packet has at most this many candidates on average. Not a
/// measured crossover: the scenes measured faster with lists have 3–8 candidates a
/// packet, the bust (92) keeps the BVH, and where between the two the BVH wins has not
/// been measured (docs/performance.md, "Measurements behind the code").
pub const MAX_MEAN_CANDIDATES: f64 = 24.0;

/// The binding of the lists in shared/lists.wgsl (after the wide BVH's 14 and 15).
pub const LISTS_BINDING: u32 = 16;

/// Candidates one packet's list may hold: each lane keeps its share of the list in
/// registers (`LIST_CAPACITY` in shaders/shared/lists.wgsl, sized per render by
/// [`shader_capacity`]).
pub const MAX_LIST_CAPACITY: usize = 128;

/// The shader's list capacity for lists of at most `longest` candidates: 8, else the
/// next multiple of 16 (at most 9 variants; the compile time grows with the capacity —
/// lavapipe lowers the dynamic index into the lane's share to a ladder of selects — so
/// none is much larger than the lists need: a power of two gave the key's 66 candidates
/// 128, which compiled 0.8 s longer than 80, docs/performance.md).
pub fn shader_capacity(longest: usize) -> u32 {
    let l = longest.clamp(8, MAX_LIST_CAPACITY);
    (if l <= 8 { 8 } else { l.next_multiple_of(16) }) as u32
}

/// Candidates the lists may hold in all (64 MiB on the device).
pub const MAX_CANDIDATES: usize = 1 << 20;

/// Packet × triangle plane tests the builder may spend on triangles that reach behind
/// the camera (they cannot be binned by projection).
const MAX_PLANE_TESTS: u64 = 1 << 26;

/// Error of the shader's arithmetic on a vertex, relative to its distance from the
/// camera: the triangle test works on v − origin (f32 values, so that difference rounds
/// once), then shears and multiplies; 1024 ulp (2^−24 each) is generous.
const POSITION_ULPS: f64 = 1024.0 / 16_777_216.0;
/// Relative error of a ray direction (the ndc arithmetic, normalize): ~1e-7, taken 100×.
const DIRECTION_ERROR: f64 = 1e-5;

/// The lists of one render, as the shader reads them: one header texel per packet
/// (first candidate texel, candidate count, 0, 0), then the candidates.
#[derive(Debug, Clone)]
pub struct CameraLists {
    pub texels: Vec<[u32; 4]>,
    /// Packets (pixels `range.start + 8k ..`).
    pub packets: u32,
    /// Candidates over all packets.
    pub candidates: usize,
}

impl CameraLists {
    /// Candidates per packet, on average.
    pub fn mean_candidates(&self) -> f64 {
        self.candidates as f64 / self.packets.max(1) as f64
    }

    /// Whether testing the lists is expected to beat the BVH.
    pub fn pay(&self) -> bool {
        self.mean_candidates() <= MAX_MEAN_CANDIDATES
    }

    /// The longest list (padding included).
    pub fn longest(&self) -> usize {
        self.texels[..self.packets as usize]
            .iter()
            .map(|t| t[1] as usize)
            .max()
            .unwrap_or(0)
    }
}

/// One triangle of the records: its slot, tie key, vertices and attributes.
struct Candidate {
    slot: u32,
    key: u32,
    triangle: RecordTriangle,
    material: u32,
    source: u32,
}

fn candidates_of(records: &BvhRecords) -> Vec<Candidate> {
    let mut out = Vec::new();
    for (r, rec) in records.records.iter().enumerate() {
        for k in 0..records.per_record {
            let triangle = rec.triangles[k];
            if triangle == RecordTriangle::default() {
                continue;
            }
            let attributes = records.attributes[r];
            out.push(Candidate {
                slot: (records.per_record * r + k) as u32,
                key: [rec.order0, rec.order1][k],
                triangle,
                material: attributes[2 * k],
                source: attributes[2 * k + 1],
            });
        }
    }
    out
}

/// The camera's frame as the shader's rays use it: a ray of ndc (x, y) heads along
/// fwd + x·right + y·up, so a point p = c + M·(d, a, b) lies on the ray of ndc (a/d, b/d).
struct Frame {
    origin: DVec3,
    to_local: DMat3,
    /// A bound on |to_local · e| / |e|.
    local_scale: f64,
}

impl Frame {
    fn new(camera: &CameraBasis) -> Self {
        let m = DMat3::from_cols(
            camera.forward.as_dvec3(),
            camera.right.as_dvec3(),
            camera.up.as_dvec3(),
        );
        let to_local = m.inverse();
        let local_scale = (to_local.x_axis.length_squared()
            + to_local.y_axis.length_squared()
            + to_local.z_axis.length_squared())
        .sqrt();
        Self {
            origin: camera.position.as_dvec3(),
            to_local,
            local_scale,
        }
    }

    /// The vertex in the camera's frame (depth, a, b) and the error it may have there.
    fn local(&self, v: [f32; 3]) -> (DVec3, f64) {
        let v = DVec3::from(v.map(f64::from));
        let q = self.to_local * (v - self.origin);
        let position_error = POSITION_ULPS * (v - self.origin).length();
        (
            q,
            position_error * self.local_scale + DIRECTION_ERROR * q.length(),
        )
    }
}

/// A rectangle of ndc, x to the right, y up.
#[derive(Clone, Copy)]
struct Rect {
    x: [f64; 2],
    y: [f64; 2],
}

/// The ndc rectangle of pixels `first ..= last` (row-major): their row's span, or the
/// full width when they wrap to the next row.
fn packet_rect(first: u32, last: u32, width: u32, height: u32) -> Rect {
    let (w, h) = (width as f64, height as f64);
    let (r0, r1) = (first / width, last / width);
    let x = if r0 == r1 {
        [
            2.0 * (first % width) as f64 / w - 1.0,
            2.0 * (last % width + 1) as f64 / w - 1.0,
        ]
    } else {
        [-1.0, 1.0]
    };
    Rect {
        x,
        y: [1.0 - 2.0 * (r1 + 1) as f64 / h, 1.0 - 2.0 * r0 as f64 / h],
    }
}

/// Some face of the pyramid of rays through `rect` (or the plane behind the camera) has
/// all three vertices outside it, each by more than its error.
fn outside(local: &[(DVec3, f64); 3], rect: Rect) -> bool {
    // Inside the face x ≥ x0 ⟺ a − x0·d ≥ 0; a vertex moved by its error e changes
    // a − x0·d by at most e·(1 + |x0|).
    let all_out = |f: &dyn Fn(DVec3) -> f64, slope: f64| {
        local.iter().all(|&(q, e)| f(q) < -e * (1.0 + slope.abs()))
    };
    all_out(&|q| q.x, 0.0)
        || all_out(&|q| q.y - rect.x[0] * q.x, rect.x[0])
        || all_out(&|q| rect.x[1] * q.x - q.y, rect.x[1])
        || all_out(&|q| q.z - rect.y[0] * q.x, rect.y[0])
        || all_out(&|q| rect.y[1] * q.x - q.z, rect.y[1])
}

/// The candidate lists of pixels `range` (packets of 8 from `range.start`) for camera
/// rays of `camera` (a pinhole) over `records`; None when a list would hold more than
/// [`MAX_LIST_CAPACITY`], all more than [`MAX_CANDIDATES`], or they would cost more than
/// [`MAX_PLANE_TESTS`] to build.
pub fn camera_lists(
    camera: &CameraBasis,
    records: &BvhRecords,
    range: Range<u32>,
) -> Option<CameraLists> {
    let (candidates, lists) = packet_lists(camera, records, range)?;
    if lists.iter().any(|l| l.len() > MAX_LIST_CAPACITY) {
        return None;
    }
    Some(lists_texels(&candidates, &lists))
}

/// Every triangle of `records` and, per packet, the indices of its candidates in
/// ascending tie key.
fn packet_lists(
    camera: &CameraBasis,
    records: &BvhRecords,
    range: Range<u32>,
) -> Option<(Vec<Candidate>, Vec<Vec<u32>>)> {
    let (width, height) = (camera.width, camera.height);
    let packets = (range.end - range.start).div_ceil(PACKET_PIXELS);
    let packet_pixels = |k: u32| {
        let first = range.start + k * PACKET_PIXELS;
        (first, (first + PACKET_PIXELS - 1).min(range.end - 1))
    };
    let frame = Frame::new(camera);
    let candidates = candidates_of(records);
    let mut lists: Vec<Vec<u32>> = vec![Vec::new(); packets as usize];
    let mut total = 0usize;
    let mut plane_tests = 0u64;
    let whole = Rect {
        x: [-1.0, 1.0],
        y: [-1.0, 1.0],
    };
    for (i, c) in candidates.iter().enumerate() {
        let t = &c.triangle;
        let local = [t.v0, t.v1, t.v2].map(|v| frame.local(v));
        if outside(&local, whole) {
            continue;
        }
        let mut push = |k: u32, lists: &mut Vec<Vec<u32>>| {
            let list = &mut lists[k as usize];
            if list.last() != Some(&(i as u32)) {
                list.push(i as u32);
                total += 1;
            }
        };
        if local.iter().all(|&(q, e)| q.x > 2.0 * e) {
            // In front of the camera: the projection's bounding box, widened by each
            // vertex's error (|Δ(a/d)| ≤ e·(1 + |a/d|)/(d − e)), binned by pixel.
            let mut x = [f64::INFINITY, f64::NEG_INFINITY];
            let mut y = x;
            for &(q, e) in &local {
                let (px, py) = (q.y / q.x, q.z / q.x);
                let (ex, ey) = (
                    e * (1.0 + px.abs()) / (q.x - e) + DIRECTION_ERROR,
                    e * (1.0 + py.abs()) / (q.x - e) + DIRECTION_ERROR,
                );
                x = [x[0].min(px - ex), x[1].max(px + ex)];
                y = [y[0].min(py - ey), y[1].max(py + ey)];
            }
            let (w, h) = (width as f64, height as f64);
            let c0 = ((x[0] + 1.0) * w / 2.0 - 1.0).ceil().max(0.0);
            let c1 = ((x[1] + 1.0) * w / 2.0).floor().min(w - 1.0);
            let r0 = ((1.0 - y[1]) * h / 2.0 - 1.0).ceil().max(0.0);
            let r1 = ((1.0 - y[0]) * h / 2.0).floor().min(h - 1.0);
            if c0 > c1 || r0 > r1 {
                continue;
            }
            let (c0, c1, r0, r1) = (c0 as u32, c1 as u32, r0 as u32, r1 as u32);
            for row in r0..=r1 {
                let lo = (row * width + c0).max(range.start);
                let hi = (row * width + c1).min(range.end - 1);
                if lo > hi {
                    continue;
                }
                for k in (lo - range.start) / PACKET_PIXELS..=(hi - range.start) / PACKET_PIXELS {
                    push(k, &mut lists);
                }
            }
        } else {
            // Reaches behind (or close to) the camera plane: the pyramid of every packet.
            plane_tests += packets as u64;
            if plane_tests > MAX_PLANE_TESTS {
                return None;
            }
            for k in 0..packets {
                let (first, last) = packet_pixels(k);
                if !outside(&local, packet_rect(first, last, width, height)) {
                    push(k, &mut lists);
                }
            }
        }
        if total > MAX_CANDIDATES {
            return None;
        }
    }
    for list in &mut lists {
        // Ascending tie key: the shader's strict `t < best.t` is then the BVH's tie rule.
        list.sort_by_key(|&i| candidates[i as usize].key);
        list.dedup();
    }
    Some((candidates, lists))
}

/// The device layout of `lists` (see [`CameraLists`]).
fn lists_texels(candidates: &[Candidate], lists: &[Vec<u32>]) -> CameraLists {
    let packets = lists.len() as u32;
    // Even lengths: the shader tests candidates in pairs (an all-zero triangle pads).
    let padded = |list: &Vec<u32>| list.len().next_multiple_of(2);
    let stored: usize = lists.iter().map(padded).sum();
    let mut texels = Vec::with_capacity(packets as usize + stored * CANDIDATE_TEXELS);
    let mut next = packets as usize;
    for list in lists {
        texels.push([next as u32, padded(list) as u32, 0, 0]);
        next += padded(list) * CANDIDATE_TEXELS;
    }
    let candidates_total = lists.iter().map(Vec::len).sum();
    for list in lists {
        for &i in list {
            let c = &candidates[i as usize];
            let t = &c.triangle;
            let texel =
                |v: [f32; 3], n: f32| [v[0].to_bits(), v[1].to_bits(), v[2].to_bits(), n.to_bits()];
            texels.push(texel(t.v0, t.n_x));
            texels.push(texel(t.v1, t.n_y));
            texels.push(texel(t.v2, t.n_z));
            texels.push([c.slot, c.material, c.source, 0]);
        }
        if list.len() % 2 == 1 {
            texels.extend([[0; 4]; CANDIDATE_TEXELS]);
        }
    }
    CameraLists {
        texels,
        packets,
        candidates: candidates_total,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use beatnote_bvh::SceneBvh;
    use beatnote_scene::Scene;
    use beatnote_transport::{TransportSetup, test_scenes};

    use crate::geometry::bvh_records;

    /// The tie keys of packet k's candidates.
    fn keys(lists: &CameraLists, records: &BvhRecords, k: usize) -> Vec<u32> {
        let [first, count, ..] = lists.texels[k];
        (0..count as usize)
            .map(|i| &lists.texels[first as usize + CANDIDATE_TEXELS * i..][..CANDIDATE_TEXELS])
            // The padding: all four texels zero.
            .filter(|t| t.iter().any(|x| *x != [0; 4]))
            .map(|t| {
                let slot = t[3][0] as usize;
                let (r, k) = (slot / records.per_record, slot % records.per_record);
                [records.records[r].order0, records.records[r].order1][k]
            })
            .collect()
    }

    /// Every triangle the CPU twin's traversal hits for a camera ray of a packet (pixel
    /// corners, centre and jittered offsets) is in that packet's list, which is in
    /// ascending key order; returns the mean list length.
    fn assert_conservative(name: &str, scene: &Scene, range: Range<u32>) -> f64 {
        let setup = TransportSetup::new(scene);
        let bvh =
            SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
        let records = bvh_records(&bvh);
        let lists = camera_lists(&setup.camera, &records, range.clone()).expect(name);
        let mut offsets = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]];
        offsets.extend((1..12).map(|i| {
            let f = |x: f64| (x.fract()) as f32;
            [f(0.754877666 * i as f64), f(0.569840291 * i as f64)]
        }));
        let mut hits = 0;
        for pixel in range.clone() {
            let k = ((pixel - range.start) / PACKET_PIXELS) as usize;
            let keys = keys(&lists, &records, k);
            assert!(
                keys.windows(2).all(|w| w[0] < w[1]),
                "{name}: packet {k} out of order"
            );
            for &offset in &offsets {
                let ray = setup.camera.ray(pixel, offset, [0.0, 0.0]);
                if let Some(hit) = bvh.closest_hit(ray.origin, ray.dir, 0.0, 3.0e38) {
                    hits += 1;
                    assert!(
                        keys.contains(&hit.triangle),
                        "{name}: pixel {pixel} offset {offset:?} hits triangle {} outside its packet's list {keys:?}",
                        hit.triangle
                    );
                }
            }
        }
        assert!(hits > 0, "{name}: nothing hit");
        lists.mean_candidates()
    }

    #[test]
    fn every_hit_of_a_packet_is_in_its_list() {
        let plane = test_scenes::blocks_plane(64, 48, 1, 2);
        let mean = assert_conservative("blocks plane", &plane, 0..64 * 48);
        assert!(mean < 8.0, "blocks plane: {mean} candidates a packet");
        // Triangles behind and across the camera plane, exact ties; a range that starts
        // mid-row (a shard), a width that wraps packets across rows.
        let room = test_scenes::room_around_camera(45, 31, 1);
        assert_conservative("room", &room, 0..45 * 31);
        assert_conservative("room, shard", &room, 13..45 * 31 - 5);
        // Far from the origin, small: the margins scale with the coordinates.
        let far = test_scenes::scaled(test_scenes::room_around_camera(45, 31, 1), 1e-3);
        assert_conservative("room, 1 mm scale", &far, 0..45 * 31);
        let mut moved = test_scenes::room_around_camera(45, 31, 1);
        let shift = glam::Vec3::new(3.0e3, -2.0e3, 1.0e3);
        for t in &mut moved.geometry.triangles {
            for v in t.iter_mut() {
                *v += shift;
            }
        }
        moved.camera.position_m += shift.as_dvec3();
        moved.camera.look_at_m += shift.as_dvec3();
        for l in &mut moved.lights {
            if let beatnote_scene::Light::Point { position_m, .. } = l {
                *position_m += shift.as_dvec3();
            }
        }
        assert_conservative("room, 3 km from the origin", &moved, 0..45 * 31);
    }

    #[test]
    fn the_shader_is_assembled_with_the_capacity_the_lists_need() {
        use crate::shaders::{Build, Lanes, TRACE};
        assert_eq!(shader_capacity(2), 8);
        assert_eq!(shader_capacity(8), 8);
        assert_eq!(shader_capacity(10), 16);
        assert_eq!(shader_capacity(17), 32);
        assert_eq!(shader_capacity(66), 80);
        assert_eq!(shader_capacity(MAX_LIST_CAPACITY), MAX_LIST_CAPACITY as u32);
        let lanes = Lanes::Subgroup { eight: true };
        let text = TRACE.source_with(lanes, None, Build::CameraLists { capacity: 16 });
        assert_eq!(text.matches("const LIST_CAPACITY: u32 = 16u;").count(), 1);
        assert!(!text.contains("const LIST_CAPACITY: u32 = 128u;"));
        TRACE
            .validate_with(lanes, None, Build::CameraLists { capacity: 16 })
            .unwrap();
    }

    #[test]
    fn a_list_past_its_capacity_gives_none() {
        // 2000 thin triangles stacked in front of one packet.
        let mut scene = test_scenes::base_scene(8, 1, 1);
        let tris = (0..2000)
            .map(|i| {
                let z = -1.0 - i as f32 * 1e-3;
                [
                    glam::Vec3::new(-1.0, -1.0, z),
                    glam::Vec3::new(1.0, -1.0, z),
                    glam::Vec3::new(0.0, 1.0, z),
                ]
            })
            .collect();
        test_scenes::add_mesh(&mut scene, tris, beatnote_scene::Material::lambertian(0.5));
        let setup = TransportSetup::new(&scene);
        let bvh =
            SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
        assert!(camera_lists(&setup.camera, &bvh_records(&bvh), 0..8).is_none());
    }

    #[test]
    fn packet_rects_cover_their_pixels() {
        // 10 px wide: pixels 8..15 wrap from row 0 to row 1.
        let r = packet_rect(0, 7, 10, 4);
        assert_eq!(r.x, [-1.0, 2.0 * 8.0 / 10.0 - 1.0]);
        assert_eq!(r.y, [0.5, 1.0]);
        let r = packet_rect(8, 15, 10, 4);
        assert_eq!(r.x, [-1.0, 1.0]);
        assert_eq!(r.y, [0.0, 1.0]);
    }
}
