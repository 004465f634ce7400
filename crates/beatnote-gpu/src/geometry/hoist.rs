//! How the records are filled: the obvhs tree walked top down, each record taking the
//! largest triangles left below it.

use beatnote_bvh::SceneBvh;
use glam::Vec3A;
use obvhs::aabb::Aabb;

use super::{BvhRecords, MAX_RECORD_TRIANGLES, REF_NONE, Record, RecordTriangle, record_triangle};

fn triangle_box(bvh: &SceneBvh, i: u32) -> Aabb {
    Aabb::from_points(&bvh.triangles[i as usize].vertices().map(Vec3A::from))
}
/// Top-down hoisting over the obvhs tree: every record takes the largest (by area)
/// triangles still left in its obvhs subtree, then its two children are built from what
/// is left. Big triangles (walls, floors) are tested near the root, where every ray
/// passes, and the boxes below stay tight around what remains. (Bottom-up, keeping the
/// smaller of the children's spares and passing the larger up, a Cornell box packet took
/// 14.4 steps per bounce ray and 7.1 per shadow ray; top-down, 12.7 and 6.6.)
pub(super) struct Hoister<'a> {
    bvh: &'a SceneBvh,
    /// Triangles a record takes.
    per_record: usize,
    /// obvhs node → its parent (`NONE` for the root).
    parent: Vec<u32>,
    /// obvhs node → the largest triangle not yet placed in its subtree (`NONE`: empty).
    largest: Vec<u32>,
    /// Triangle → the obvhs leaf holding it.
    leaf_of: Vec<u32>,
    placed: Vec<bool>,
    area: Vec<f32>,
}

const NONE: u32 = u32::MAX;

impl<'a> Hoister<'a> {
    pub(super) fn new(bvh: &'a SceneBvh, per_record: usize) -> Self {
        let area = bvh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.vertices();
                (b - a).cross(c - a).length()
            })
            .collect();
        let mut h = Self {
            bvh,
            per_record,
            parent: vec![NONE; bvh.nodes.len()],
            largest: vec![NONE; bvh.nodes.len()],
            leaf_of: vec![NONE; bvh.triangles.len()],
            placed: vec![false; bvh.triangles.len()],
            area,
        };
        // Children before parents: reverse preorder.
        let mut order = Vec::with_capacity(bvh.nodes.len());
        let mut todo = vec![0u32];
        while let Some(n) = todo.pop() {
            order.push(n);
            let node = &bvh.nodes[n as usize];
            if node.prim_count == 0 {
                for c in [node.first_index, node.first_index + 1] {
                    h.parent[c as usize] = n;
                    todo.push(c);
                }
            } else {
                for i in node.first_index..node.first_index + node.prim_count {
                    h.leaf_of[i as usize] = n;
                }
            }
        }
        for &n in order.iter().rev() {
            h.largest[n as usize] = h.recount(n);
        }
        h
    }

    /// The larger of two triangles (`NONE` loses); equal areas go to the lower index, so
    /// the records do not depend on anything but the tree.
    fn larger(&self, a: u32, b: u32) -> u32 {
        match (a, b) {
            (NONE, _) => b,
            (_, NONE) => a,
            _ if self.area[b as usize] > self.area[a as usize]
                || (self.area[b as usize] == self.area[a as usize] && b < a) =>
            {
                b
            }
            _ => a,
        }
    }

    /// `largest` of node n from its children (inner) or its triangles (leaf).
    fn recount(&self, n: u32) -> u32 {
        let node = &self.bvh.nodes[n as usize];
        if node.prim_count == 0 {
            self.larger(
                self.largest[node.first_index as usize],
                self.largest[node.first_index as usize + 1],
            )
        } else {
            (node.first_index..node.first_index + node.prim_count)
                .filter(|&i| !self.placed[i as usize])
                .fold(NONE, |best, i| self.larger(best, i))
        }
    }

    /// Places the largest triangle left under node n and updates the nodes above it.
    fn take(&mut self, n: u32) -> u32 {
        let t = self.largest[n as usize];
        self.placed[t as usize] = true;
        let mut m = self.leaf_of[t as usize];
        while m != NONE {
            let now = self.recount(m);
            if now == self.largest[m as usize] {
                break;
            }
            self.largest[m as usize] = now;
            m = self.parent[m as usize];
        }
        t
    }

    /// The records of what is left under obvhs node n (preorder, so a record's first
    /// child follows it): its reference and the bounds of its triangles, or None.
    pub(super) fn build(&mut self, n: u32, out: &mut BvhRecords) -> Option<(u32, Aabb)> {
        if self.largest[n as usize] == NONE {
            return None;
        }
        let node = self.bvh.nodes[n as usize];
        let inner = node.prim_count == 0;
        let (a, b) = (node.first_index, node.first_index + 1);
        if inner && self.largest[a as usize] == NONE {
            return self.build(b, out);
        }
        if inner && self.largest[b as usize] == NONE {
            return self.build(a, out);
        }
        if !inner {
            let mut left: Vec<u32> = (node.first_index..node.first_index + node.prim_count)
                .filter(|&i| !self.placed[i as usize])
                .collect();
            return self.build_set(&mut left, out);
        }
        let me = out.records.len();
        out.records.push(Record::default());
        out.attributes.push([0; 4]);
        let mut placed = Vec::with_capacity(self.per_record);
        while placed.len() < self.per_record && self.largest[n as usize] != NONE {
            placed.push(self.take(n));
        }
        let (c0, c1) = (self.build(a, out), self.build(b, out));
        Some(self.finish(me, &placed, c0, c1, out))
    }

    /// The records of the triangles `set` left in a leaf: the largest placed first, the
    /// rest halved at the median along the longest axis of their centroids (balanced,
    /// so a leaf adds at most log2 of its size to the traversal stack).
    fn build_set(&mut self, set: &mut [u32], out: &mut BvhRecords) -> Option<(u32, Aabb)> {
        if set.is_empty() {
            return None;
        }
        let take = self.per_record.min(set.len());
        for k in 0..take {
            let top = set[k..]
                .iter()
                .fold(set[k], |best, &i| self.larger(best, i));
            let at = k + set[k..].iter().position(|&i| i == top).unwrap();
            set.swap(k, at);
            self.placed[top as usize] = true;
        }
        let me = out.records.len();
        out.records.push(Record::default());
        out.attributes.push([0; 4]);
        let (placed, rest) = set.split_at_mut(take);
        let placed = placed.to_vec();
        let centroid = |i: u32| triangle_box(self.bvh, i).center();
        let bounds = rest
            .iter()
            .fold(Aabb::INVALID, |mut b, &i| *b.extend(centroid(i)));
        let axis = bounds.diagonal().max_position();
        rest.sort_by(|&i, &j| {
            centroid(i)[axis]
                .total_cmp(&centroid(j)[axis])
                .then(i.cmp(&j))
        });
        let (l, r) = rest.split_at_mut(rest.len().div_ceil(2));
        let c0 = self.build_set(l, out);
        let c1 = self.build_set(r, out);
        Some(self.finish(me, &placed, c0, c1, out))
    }

    /// Writes record `me` (triangles `placed`, children c0 and c1): its reference and
    /// bounds.
    fn finish(
        &self,
        me: usize,
        placed: &[u32],
        c0: Option<(u32, Aabb)>,
        c1: Option<(u32, Aabb)>,
        out: &mut BvhRecords,
    ) -> (u32, Aabb) {
        let mut bounds = placed
            .iter()
            .fold(Aabb::INVALID, |b, &t| b.union(&triangle_box(self.bvh, t)));
        let mut triangles = [RecordTriangle::default(); MAX_RECORD_TRIANGLES];
        let mut order = [0u32; MAX_RECORD_TRIANGLES];
        for (k, &t) in placed.iter().enumerate() {
            triangles[k] = record_triangle(self.bvh, t);
            order[k] = t;
            let tri = &self.bvh.triangles[t as usize];
            out.attributes[me][2 * k..2 * k + 2].copy_from_slice(&[tri.material, tri.source_index]);
        }
        let mut child = |c: Option<(u32, Aabb)>| match c {
            Some((r, b)) => {
                bounds = bounds.union(&b);
                (r, b.min.into(), b.max.into())
            }
            None => (REF_NONE, [0.0; 3], [0.0; 3]),
        };
        let (r0, min0, max0) = child(c0);
        let (r1, min1, max1) = child(c1);
        out.records[me] = Record {
            c0_min: min0,
            c0_ref: r0,
            c0_max: max0,
            c1_ref: r1,
            c1_min: min1,
            order0: order[0],
            c1_max: max1,
            order1: order[1],
            triangles,
        };
        (me as u32, bounds)
    }
}
