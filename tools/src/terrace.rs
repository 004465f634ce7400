//! Watertight "terraced" solids: a flat bottom at `z_bottom` and, over a planar region,
//! a piecewise-constant top height — a plate with raised squares, a key with grooves.
//!
//! The plan view is a constrained Delaunay triangulation (spade) of every boundary loop.
//! Each triangle is classified by its centroid (`classify`: material top height or none);
//! material triangles get a top face and a bottom face, and every triangulation edge
//! whose two sides differ gets the vertical wall between their heights. Tops, bottoms
//! and walls are built on the same triangulation vertices, so every edge is shared by
//! exactly two faces with opposite orientation — checked again by the callers' tests.

use std::collections::HashMap;

use anyhow::{Result, bail};
use spade::handles::FixedVertexHandle;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use crate::mesh::Mesh;

type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

/// Builds the solid. `loops` are closed polylines (any orientation, last point not
/// repeated) that together bound every region where `classify` changes value;
/// `classify(p)` is `Some(top_z)` (> `z_bottom`) where there is material above `p`.
pub fn terraced_solid(
    name: &str,
    loops: &[Vec<[f64; 2]>],
    z_bottom: f64,
    classify: impl Fn([f64; 2]) -> Option<f64>,
) -> Result<Mesh> {
    let cdt = plan_triangulation(loops)?;
    let top = face_tops(&cdt, z_bottom, classify)?;
    let mut solid = Lifted {
        cdt: &cdt,
        mesh: Mesh::new(name),
        ids: HashMap::new(),
    };
    solid.tops_and_bottoms(&top, z_bottom);
    solid.walls(&top, z_bottom);
    Ok(solid.mesh)
}

/// The constrained Delaunay triangulation of every loop's points and edges.
fn plan_triangulation(loops: &[Vec<[f64; 2]>]) -> Result<Cdt> {
    let mut cdt = Cdt::new();
    let mut inserted = 0usize;
    for lp in loops {
        if lp.len() < 3 {
            bail!("a boundary loop has fewer than 3 points");
        }
        let handles: Vec<FixedVertexHandle> = lp
            .iter()
            .map(|p| cdt.insert(Point2::new(p[0], p[1])))
            .collect::<Result<_, _>>()?;
        inserted += lp.len();
        for (i, &a) in handles.iter().enumerate() {
            let b = handles[(i + 1) % handles.len()];
            if !cdt.can_add_constraint(a, b) {
                bail!(
                    "boundary edge {:?} → {:?} crosses another boundary",
                    lp[i],
                    lp[(i + 1) % lp.len()]
                );
            }
            cdt.add_constraint(a, b);
        }
    }
    if cdt.num_vertices() != inserted {
        bail!(
            "boundary loops share or repeat points ({} distinct of {inserted})",
            cdt.num_vertices()
        );
    }
    Ok(cdt)
}

/// Material top of every inner face (indexed by face handle), from its centroid.
fn face_tops(
    cdt: &Cdt,
    z_bottom: f64,
    classify: impl Fn([f64; 2]) -> Option<f64>,
) -> Result<HashMap<usize, f64>> {
    let mut top: HashMap<usize, f64> = HashMap::new();
    for face in cdt.inner_faces() {
        let [a, b, c] = face.positions();
        let centroid = [(a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0];
        if let Some(z) = classify(centroid) {
            if z.partial_cmp(&z_bottom) != Some(std::cmp::Ordering::Greater) {
                bail!("top height {z} at {centroid:?} is not above the bottom {z_bottom}");
            }
            top.insert(face.fix().index(), z);
        }
    }
    Ok(top)
}

/// The solid as it is built on the plan's vertices: one mesh vertex per plan vertex
/// and height.
struct Lifted<'a> {
    cdt: &'a Cdt,
    mesh: Mesh,
    ids: HashMap<(usize, u64), u32>,
}

impl Lifted<'_> {
    /// The mesh vertex above plan vertex `h` at height `z`, added on first use.
    fn vertex(&mut self, h: FixedVertexHandle, z: f64) -> u32 {
        let (cdt, mesh) = (self.cdt, &mut self.mesh);
        *self.ids.entry((h.index(), z.to_bits())).or_insert_with(|| {
            let p = cdt.vertex(h).position();
            mesh.positions.push([p.x, p.y, z]);
            mesh.positions.len() as u32 - 1
        })
    }

    /// Every material face's top (facing up) and bottom (facing down).
    fn tops_and_bottoms(&mut self, top: &HashMap<usize, f64>, z_bottom: f64) {
        let cdt = self.cdt;
        for face in cdt.inner_faces() {
            let Some(&z) = top.get(&face.fix().index()) else {
                continue;
            };
            let [a, b, c] = face.vertices().map(|v| v.fix());
            let [pa, pb, pc] = face.positions();
            let ccw = (pb.x - pa.x) * (pc.y - pa.y) - (pb.y - pa.y) * (pc.x - pa.x) > 0.0;
            let (b, c) = if ccw { (b, c) } else { (c, b) };
            let t = [self.vertex(a, z), self.vertex(b, z), self.vertex(c, z)];
            self.mesh.triangles.push(t);
            let u = [
                self.vertex(a, z_bottom),
                self.vertex(c, z_bottom),
                self.vertex(b, z_bottom),
            ];
            self.mesh.triangles.push(u);
        }
    }

    /// The vertical wall along every edge whose two sides differ in height.
    fn walls(&mut self, top: &HashMap<usize, f64>, z_bottom: f64) {
        let height =
            |face: spade::handles::FaceHandle<'_, spade::handles::PossiblyOuterTag, _, _, _, _>| {
                face.as_inner()
                    .and_then(|f| top.get(&f.fix().index()).copied())
            };
        let cdt = self.cdt;
        for edge in cdt.undirected_edges() {
            let d = edge.as_directed();
            let left = height(d.face());
            let right = height(d.rev().face());
            let (l, r) = (left.unwrap_or(z_bottom), right.unwrap_or(z_bottom));
            if l == r {
                continue;
            }
            // Wall from `lo` to `hi`, facing the lower side; (a, b) runs with the higher
            // side on its left, so the outward normal (dy, −dx) points to the right.
            let (a, b, lo, hi) = if l > r {
                (d.from().fix(), d.to().fix(), r, l)
            } else {
                (d.to().fix(), d.from().fix(), l, r)
            };
            let (a_lo, b_lo) = (self.vertex(a, lo), self.vertex(b, lo));
            let (a_hi, b_hi) = (self.vertex(a, hi), self.vertex(b, hi));
            self.mesh.triangles.push([a_lo, b_lo, b_hi]);
            self.mesh.triangles.push([a_lo, b_hi, a_hi]);
        }
    }
}

/// Even-odd point-in-polygon test (the point is assumed off the boundary).
pub fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Axis-aligned rectangle as a counter-clockwise loop.
pub fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::analyse_soup;

    #[test]
    fn plate_with_a_boss_and_a_pocket_is_watertight() {
        let outer = rect(0.0, 0.0, 10.0, 6.0);
        let boss = rect(1.0, 1.0, 3.0, 3.0);
        let pocket = rect(5.0, 1.0, 9.0, 2.0);
        let hole = rect(5.0, 3.5, 6.0, 5.0);
        let loops = vec![outer.clone(), boss.clone(), pocket.clone(), hole.clone()];
        let mesh = terraced_solid("t", &loops, 0.0, |p| {
            if !inside(&outer, p) || inside(&hole, p) {
                None
            } else if inside(&boss, p) {
                Some(2.0)
            } else if inside(&pocket, p) {
                Some(0.5)
            } else {
                Some(1.0)
            }
        })
        .unwrap();
        let r = analyse_soup(&mesh.soup());
        assert!(r.is_watertight(), "{r:?}");
        assert_eq!(r.degenerate, 0);
        let expected = 60.0 - 1.5 + 4.0 * 1.0 - 4.0 * 0.5;
        assert!(
            (r.signed_volume - expected).abs() < 1e-4,
            "{}",
            r.signed_volume
        );
    }
}
