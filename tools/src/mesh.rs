//! Indexed triangle meshes and the checks every generator runs on its output.

use std::collections::HashMap;

/// One named part: positions in metres (f64 while generating; written as f32) and
/// counter-clockwise (outward-facing) triangles.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    pub name: String,
    pub positions: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn new(name: impl Into<String>) -> Self {
        Mesh {
            name: name.into(),
            ..Default::default()
        }
    }

    /// Positions as written to the file.
    pub fn positions_f32(&self) -> Vec<[f32; 3]> {
        self.positions.iter().map(|p| p.map(|c| c as f32)).collect()
    }

    /// The triangle soup a loader sees: f32 positions widened back to f64 (exact).
    pub fn soup(&self) -> Vec<[[f64; 3]; 3]> {
        let p = self.positions_f32();
        self.triangles
            .iter()
            .map(|t| t.map(|i| p[i as usize].map(f64::from)))
            .collect()
    }

    /// Millimetres to metres (divides, so round numbers stay as close as f64 allows).
    pub fn mm_to_m(mut self) -> Self {
        for p in &mut self.positions {
            *p = p.map(|c| c / 1000.0);
        }
        self
    }
}

/// Topology and shape report of a triangle soup, with vertices identified by their exact
/// coordinates (so it judges what a renderer loading the file sees, not the indices).
#[derive(Debug, Clone, PartialEq)]
pub struct SoupReport {
    pub triangles: usize,
    pub vertices: usize,
    /// Directed edges whose reverse is missing (holes, or flipped neighbours).
    pub unmatched_edges: usize,
    /// Directed edges used by more than one triangle (non-manifold or flipped neighbours).
    pub repeated_edges: usize,
    /// Triangles with a repeated vertex or (numerically) zero area.
    pub degenerate: usize,
    /// Smallest 2·area / (longest edge)² over the triangles (1/√3·… for equilateral ≈ 0.87).
    pub min_shape: f64,
    /// Signed enclosed volume (m³): positive when the triangles face outwards.
    pub signed_volume: f64,
    pub bounds_min: [f64; 3],
    pub bounds_max: [f64; 3],
}

impl SoupReport {
    /// Every edge shared by exactly two triangles that traverse it in opposite directions.
    pub fn is_watertight(&self) -> bool {
        self.unmatched_edges == 0 && self.repeated_edges == 0
    }
}

/// Below this 2·area/longest² a triangle counts as degenerate (a sliver of 1e-9 relative
/// height; far below anything the generators make on purpose).
pub const DEGENERATE_SHAPE: f64 = 1e-9;

pub fn analyse_soup(soup: &[[[f64; 3]; 3]]) -> SoupReport {
    let mut ids: HashMap<[u64; 3], u32> = HashMap::new();
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    let mut degenerate = 0;
    let mut min_shape = f64::INFINITY;
    let mut volume = 0.0;
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for tri in soup {
        let mut v = [0u32; 3];
        for (slot, p) in v.iter_mut().zip(tri) {
            let next = ids.len() as u32;
            *slot = *ids.entry(p.map(f64::to_bits)).or_insert(next);
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        for e in 0..3 {
            *edges.entry((v[e], v[(e + 1) % 3])).or_default() += 1;
        }
        let [a, b, c] = *tri;
        let ab = sub(b, a);
        let ac = sub(c, a);
        let area2 = norm(cross(ab, ac));
        let longest = [ab, ac, sub(c, b)]
            .iter()
            .map(|e| dot(*e, *e))
            .fold(0.0, f64::max);
        let shape = if longest > 0.0 { area2 / longest } else { 0.0 };
        if v[0] == v[1] || v[1] == v[2] || v[0] == v[2] || shape < DEGENERATE_SHAPE {
            degenerate += 1;
        }
        min_shape = min_shape.min(shape);
        volume += dot(a, cross(b, c)) / 6.0;
    }
    let mut unmatched = 0;
    let mut repeated = 0;
    for (&(a, b), &n) in &edges {
        if n > 1 {
            repeated += 1;
        }
        if !edges.contains_key(&(b, a)) {
            unmatched += 1;
        }
    }
    SoupReport {
        triangles: soup.len(),
        vertices: ids.len(),
        unmatched_edges: unmatched,
        repeated_edges: repeated,
        degenerate,
        min_shape,
        signed_volume: volume,
        bounds_min: lo,
        bounds_max: hi,
    }
}

pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Mesh {
        let mut m = Mesh::new("cube");
        for i in 0..8u32 {
            m.positions
                .push([(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]);
        }
        // Outward quads (a, b, c, d) counter-clockwise seen from outside.
        let quads = [
            [0, 2, 3, 1], // z = 0, normal −z
            [4, 5, 7, 6], // z = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
        ];
        for [a, b, c, d] in quads {
            m.triangles.push([a, b, c]);
            m.triangles.push([a, c, d]);
        }
        m
    }

    #[test]
    fn unit_cube_is_watertight_and_outward() {
        let r = analyse_soup(&cube().soup());
        assert!(r.is_watertight(), "{r:?}");
        assert_eq!(r.degenerate, 0);
        assert!((r.signed_volume - 1.0).abs() < 1e-12);
    }

    #[test]
    fn missing_or_flipped_triangles_are_caught() {
        let mut m = cube();
        m.triangles.pop();
        assert!(!analyse_soup(&m.soup()).is_watertight());
        let mut m = cube();
        m.triangles[0].swap(1, 2);
        let r = analyse_soup(&m.soup());
        assert!(r.unmatched_edges > 0 && r.repeated_edges > 0);
    }
}
