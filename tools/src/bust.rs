//! A human-scale bust: head (≈ 23 cm chin to crown, with hair), neck and shoulders
//! (≈ 45 cm across), as a signed distance field displaced by deterministic detail —
//! hair strands, forehead and neck wrinkles and nasolabial folds (0.5–2 mm deep) and
//! clothing folds (5–20 mm) — polygonised by surface nets on a rectilinear grid that
//! is fine around the head and neck and coarser over the torso.
//!
//! Frame (metres): y up, the bust faces +z, the flat base is y = 0, the head's axis is
//! x = 0. Bounds ≈ x ±0.24, y 0…0.56, z −0.13…0.13.

use std::collections::HashMap;

use anyhow::{Result, ensure};
use serde::{Deserialize, Serialize};

use crate::detmath::{atan2, bump, cos, sin, smoothstep, value_noise};
use crate::mesh::Mesh;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BustParams {
    /// Grid spacing around the head and neck (|x| < 0.1 m, y > 0.27 m, z > 0), mm.
    pub fine_cell_mm: f64,
    /// Grid spacing elsewhere (the torso, the back), mm.
    pub coarse_cell_mm: f64,
    /// Seed of the noise in the hair and the clothing.
    pub seed: u64,
    /// Number of hair strands around the head.
    pub hair_strands: u32,
    /// Depth of the grooves between hair strands, mm.
    pub hair_depth_mm: f64,
    /// Depth of the forehead and neck wrinkles, mm (the nasolabial folds are twice this).
    pub wrinkle_depth_mm: f64,
    /// Peak-to-trough depth of the clothing folds, mm.
    pub fold_depth_mm: f64,
}

impl Default for BustParams {
    fn default() -> Self {
        BustParams {
            fine_cell_mm: 1.6,
            coarse_cell_mm: 4.0,
            seed: 1,
            hair_strands: 90,
            hair_depth_mm: 1.5,
            wrinkle_depth_mm: 0.8,
            fold_depth_mm: 12.0,
        }
    }
}

type V = [f64; 3];

fn len(v: V) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn sub(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn sphere(p: V, c: V, r: f64) -> f64 {
    len(sub(p, c)) - r
}

/// Inigo Quilez's ellipsoid bound (exact on the surface, good near it).
fn ellipsoid(p: V, c: V, r: V) -> f64 {
    let q = sub(p, c);
    let k0 = len([q[0] / r[0], q[1] / r[1], q[2] / r[2]]);
    let k1 = len([
        q[0] / (r[0] * r[0]),
        q[1] / (r[1] * r[1]),
        q[2] / (r[2] * r[2]),
    ]);
    if k1 == 0.0 {
        -r[0].min(r[1]).min(r[2])
    } else {
        k0 * (k0 - 1.0) / k1
    }
}

fn capsule(p: V, a: V, b: V, r: f64) -> f64 {
    let pa = sub(p, a);
    let ba = sub(b, a);
    let h = ((pa[0] * ba[0] + pa[1] * ba[1] + pa[2] * ba[2])
        / (ba[0] * ba[0] + ba[1] * ba[1] + ba[2] * ba[2]))
        .clamp(0.0, 1.0);
    len([pa[0] - ba[0] * h, pa[1] - ba[1] * h, pa[2] - ba[2] * h]) - r
}

/// Polynomial smooth minimum (blend radius k).
fn smin(a: f64, b: f64, k: f64) -> f64 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

fn smax(a: f64, b: f64, k: f64) -> f64 {
    -smin(-a, -b, k)
}

/// Distance from (x, y) to the segment a–b in the plane.
fn seg2(x: f64, y: f64, a: [f64; 2], b: [f64; 2]) -> f64 {
    let (px, py) = (x - a[0], y - a[1]);
    let (bx, by) = (b[0] - a[0], b[1] - a[1]);
    let h = ((px * bx + py * by) / (bx * bx + by * by)).clamp(0.0, 1.0);
    ((px - bx * h).powi(2) + (py - by * h).powi(2)).sqrt()
}

/// Centre of the skull in head coordinates (the head is built at z = 0, then moved
/// forward by `HEAD_Z`, ahead of the torso as a real head is).
const HEAD: V = [0.0, 0.445, 0.0];
const HEAD_Z: f64 = 0.015;
const MM: f64 = 1e-3;

/// The undisplaced shape (not yet cut at the base).
fn base(p: V) -> f64 {
    // Torso, shoulders, neck.
    let shoulders = capsule(p, [-0.165, 0.205, -0.008], [0.165, 0.205, -0.008], 0.06);
    let chest = ellipsoid(p, [0.0, 0.11, -0.01], [0.2, 0.17, 0.105]);
    let mut torso = smin(shoulders, chest, 0.06);
    for s in [-1.0, 1.0] {
        torso = smin(
            torso,
            ellipsoid(p, [s * 0.075, 0.165, 0.045], [0.07, 0.05, 0.05]),
            0.04,
        );
    }
    let neck = capsule(p, [0.0, 0.22, -0.015], [0.0, 0.39, 0.0], 0.056);
    let body = smin(torso, neck, 0.045);
    let hp = [p[0], p[1], p[2] - HEAD_Z];
    if sphere(hp, HEAD, 0.2) > 0.0 {
        body
    } else {
        smin(body, head(hp), 0.025)
    }
}

/// The head in head coordinates (skull centre `HEAD`, facing +z).
fn head(p: V) -> f64 {
    let mut h = ellipsoid(p, HEAD, [0.074, 0.105, 0.094]);
    h = smin(
        h,
        ellipsoid(p, [0.0, 0.385, 0.028], [0.056, 0.058, 0.066]),
        0.03,
    ); // jaw
    h = smin(
        h,
        ellipsoid(p, [0.0, 0.467, 0.07], [0.058, 0.013, 0.024]),
        0.012,
    ); // brow
    h = smin(
        h,
        ellipsoid(p, [0.0, 0.347, 0.071], [0.022, 0.016, 0.016]),
        0.012,
    ); // chin
    for s in [-1.0, 1.0] {
        h = smin(
            h,
            ellipsoid(p, [s * 0.046, 0.428, 0.062], [0.022, 0.016, 0.02]),
            0.015,
        ); // cheekbone
        h = smax(h, -sphere(p, [s * 0.031, 0.449, 0.093], 0.017), 0.008); // eye socket
        h = smin(h, sphere(p, [s * 0.031, 0.449, 0.072], 0.0125), 0.003); // eyeball
        let mut ear = ellipsoid(p, [s * 0.074, 0.44, -0.008], [0.011, 0.03, 0.019]);
        ear = smax(
            ear,
            -ellipsoid(p, [s * 0.084, 0.44, -0.005], [0.006, 0.02, 0.011]),
            0.003,
        );
        h = smin(h, ear, 0.006);
    }
    h = smin(
        h,
        capsule(p, [0.0, 0.463, 0.088], [0.0, 0.414, 0.113], 0.0095),
        0.012,
    ); // nose
    h = smin(
        h,
        ellipsoid(p, [0.0, 0.413, 0.1], [0.017, 0.009, 0.011]),
        0.006,
    ); // nostrils
    h = smin(
        h,
        ellipsoid(p, [0.0, 0.386, 0.087], [0.024, 0.0075, 0.012]),
        0.006,
    ); // upper lip
    h = smin(
        h,
        ellipsoid(p, [0.0, 0.373, 0.084], [0.021, 0.0075, 0.012]),
        0.006,
    ); // lower lip
    smax(
        h,
        -ellipsoid(p, [0.0, 0.3795, 0.098], [0.023, 0.0014, 0.012]),
        0.002,
    ) // mouth line
}

impl BustParams {
    /// Outward displacement of the surface, metres.
    fn detail(&self, p: V) -> f64 {
        let [x, y, z] = p;
        let hz = z - HEAD_Z; // head coordinates
        let mut d = 0.0;
        let two_pi = 2.0 * std::f64::consts::PI;
        // Hair: volume, and strands running from the crown down (grooves between them).
        if y > 0.35 {
            let phi = atan2(x, hz); // 0 facing the camera
            let (sp, cp) = (sin(phi), cos(phi));
            let hairline = 0.43 + 0.07 * cp + 0.045 * sp * sp;
            let m = smoothstep(hairline - 0.002, hairline + 0.006, y);
            if m > 0.0 {
                let rho = (x * x + hz * hz).sqrt();
                let polar = atan2(rho, y - HEAD[1]); // 0 at the crown
                let n = value_noise(self.seed, [x * 60.0, y * 60.0, z * 60.0]);
                let wobble = 0.04 * sin(6.0 * polar + 2.0 * phi) + 0.015 * n;
                let s = (phi + wobble) * self.hair_strands as f64 / two_pi;
                let a = sin(std::f64::consts::PI * s).abs();
                let ridge = 1.0 - (1.0 - a) * (1.0 - a); // rounded strands, sharp partings
                let fade = smoothstep(0.12, 0.5, polar);
                let volume = 0.003 + 0.003 * smoothstep(0.0, 0.5, cos(polar).max(0.0));
                d += m * (volume + self.hair_depth_mm * MM * (ridge - 1.0) * fade);
            }
        }
        let wr = self.wrinkle_depth_mm * MM;
        // Face: forehead wrinkles, frown lines, nasolabial folds.
        if hz > 0.045 && y > 0.36 && y < 0.5 && x.abs() < 0.06 {
            let u = (y - (0.474 + 2.0 * x * x)) / 0.0055;
            if u > 0.0 && u < 3.0 {
                let g = bump((u - u.floor() - 0.5) / 0.32);
                d -= wr * g * (1.0 - smoothstep(0.03, 0.05, x.abs()));
            }
            for s in [-1.0, 1.0] {
                d -= 0.7 * wr * bump((x - s * 0.0065) / 0.0028) * bump((y - 0.468) / 0.008);
                let dist = seg2(x, y, [s * 0.021, 0.418], [s * 0.032, 0.377]);
                d -= 2.0 * wr * bump(dist / 0.0035);
            }
        }
        // Neck: horizontal creases on its front.
        let rho_n = (x * x + (z + 0.013) * (z + 0.013)).sqrt(); // from the neck's axis
        if z > 0.0 && y > 0.28 && y < 0.335 && rho_n < 0.08 {
            let u = (y - 0.285) / 0.012;
            if u > 0.0 && u < 3.0 {
                let g = bump((u - u.floor() - 0.5) / 0.3);
                d -= 0.8 * wr * g * (1.0 - smoothstep(0.03, 0.05, x.abs()));
            }
        }
        // Clothing: a shirt over the torso with a collar, folds, placket and buttons.
        let below_collar = 1.0 - smoothstep(0.236, 0.246, y);
        let off_neck = smoothstep(0.066, 0.074, rho_n) * (1.0 - smoothstep(0.29, 0.3, y));
        let m = below_collar.max(off_neck);
        if m > 0.0 {
            let mut c = 0.003;
            c += 0.005 * bump((rho_n - 0.072) / 0.012) * bump((y - 0.245) / 0.02);
            let ax = x.abs();
            let n1 = value_noise(self.seed.wrapping_add(1), [x * 12.0, y * 12.0, z * 12.0]);
            let n2 = value_noise(self.seed.wrapping_add(2), [x * 9.0, y * 9.0, z * 9.0]);
            let n3 = value_noise(self.seed.wrapping_add(3), [x * 25.0, y * 25.0, z * 25.0]);
            let fa = sin(two_pi * (0.6 * ax + 0.8 * (0.26 - y)) / 0.07 + 1.5 * n1);
            let ea = smoothstep(0.04, 0.09, ax) * (1.0 - smoothstep(0.14, 0.2, 0.26 - y));
            let fb = sin(two_pi * (y + 0.015 * n2) / 0.055);
            let eb = 1.0 - smoothstep(0.08, 0.15, y);
            c += 0.5 * self.fold_depth_mm * MM * (ea * fa + eb * fb + 0.4 * n3) / 1.4;
            if z > 0.0 && y < 0.235 {
                c += 0.0025 * bump(x / 0.016);
                for yb in [0.035, 0.09, 0.145, 0.2] {
                    c += 0.003 * bump(((x * x + (y - yb) * (y - yb)).sqrt()) / 0.007);
                }
            }
            d += m * c;
        }
        d
    }

    fn sdf(&self, p: V) -> f64 {
        (base(p) - self.detail(p)).max(-p[1]) // flat base at y = 0
    }
}

/// Grid lines over [lo, hi]: spacing `fine` over [f0, f1], growing by at most 25 % a
/// step to `coarse` outside.
fn axis(lo: f64, hi: f64, f0: f64, f1: f64, fine: f64, coarse: f64) -> Vec<f64> {
    let n = ((f1 - f0) / fine).ceil().max(1.0) as usize;
    let h = (f1 - f0) / n as f64;
    let mut up: Vec<f64> = (0..=n).map(|i| f0 + h * i as f64).collect();
    let mut step = h;
    while *up.last().unwrap_or(&f1) < hi {
        step = (step * 1.25).min(coarse);
        let next = up[up.len() - 1] + step;
        up.push(next);
    }
    let mut down = Vec::new();
    let mut step = h;
    let mut at = f0;
    while at > lo {
        step = (step * 1.25).min(coarse);
        at -= step;
        down.push(at);
    }
    down.reverse();
    down.extend(up);
    down
}

/// Conservative Lipschitz bound of the displaced field (culling stays exact below it).
const LIPSCHITZ: f64 = 3.0;

struct Grid {
    xs: Vec<f64>,
    ys: Vec<f64>,
    zs: Vec<f64>,
    values: Vec<f32>,
    /// Leaf boxes evaluated at every point: (i0, j0, k0, i1, j1, k1), cells [i0, i1).
    leaves: Vec<[usize; 6]>,
}

impl Grid {
    fn idx(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.xs.len() * (j + self.ys.len() * k)
    }

    fn point(&self, i: usize, j: usize, k: usize) -> V {
        [self.xs[i], self.ys[j], self.zs[k]]
    }

    /// Fills `values` over the cell box: exact values near the surface, ±∞ (the sign)
    /// where the box is provably on one side.
    fn fill(&mut self, f: &impl Fn(V) -> f64, b: [usize; 6], cull: bool) {
        let [i0, j0, k0, i1, j1, k1] = b;
        let lo = self.point(i0, j0, k0);
        let hi = self.point(i1, j1, k1);
        let c = [
            (lo[0] + hi[0]) / 2.0,
            (lo[1] + hi[1]) / 2.0,
            (lo[2] + hi[2]) / 2.0,
        ];
        let half_diag = len(sub(hi, lo)) / 2.0;
        if cull {
            let v = f(c);
            if v.abs() > LIPSCHITZ * half_diag {
                let fill = if v < 0.0 {
                    f32::NEG_INFINITY
                } else {
                    f32::INFINITY
                };
                for k in k0..=k1 {
                    for j in j0..=j1 {
                        for i in i0..=i1 {
                            let n = self.idx(i, j, k);
                            if self.values[n].is_nan() {
                                self.values[n] = fill;
                            }
                        }
                    }
                }
                return;
            }
        }
        if i1 - i0 <= 2 && j1 - j0 <= 2 && k1 - k0 <= 2 {
            for k in k0..=k1 {
                for j in j0..=j1 {
                    for i in i0..=i1 {
                        let n = self.idx(i, j, k);
                        if !self.values[n].is_finite() {
                            self.values[n] = f(self.point(i, j, k)) as f32;
                        }
                    }
                }
            }
            self.leaves.push(b);
            return;
        }
        let split = |a: usize, b: usize| {
            if b - a > 2 {
                vec![(a, (a + b) / 2), ((a + b) / 2, b)]
            } else {
                vec![(a, b)]
            }
        };
        for (ka, kb) in split(k0, k1) {
            for (ja, jb) in split(j0, j1) {
                for (ia, ib) in split(i0, i1) {
                    self.fill(f, [ia, ja, ka, ib, jb, kb], cull);
                }
            }
        }
    }
}

/// Statistics of a generated bust.
#[derive(Debug, Clone, PartialEq)]
pub struct BustStats {
    pub grid_points: usize,
    pub evaluated_points: usize,
    pub skipped_degenerate: usize,
}

pub struct Bust {
    pub mesh: Mesh,
    pub stats: BustStats,
}

pub fn generate(p: &BustParams) -> Result<Bust> {
    generate_with(p, true)
}

/// `cull = false` evaluates the field at every grid point (the tests compare both).
pub fn generate_with(p: &BustParams, cull: bool) -> Result<Bust> {
    check_params(p)?;
    let f = |q: V| p.sdf(q);
    let grid = sample_field(p, &f, cull);
    let evaluated = grid.values.iter().filter(|v| v.is_finite()).count();
    let mut mesh = Mesh::new("bust");
    let (cell_vertex, crossing_cells) = surface_vertices(&grid, &f, &mut mesh);
    let skipped = surface_quads(&grid, &cell_vertex, &crossing_cells, &mut mesh);
    Ok(Bust {
        mesh,
        stats: BustStats {
            grid_points: grid.values.len(),
            evaluated_points: evaluated,
            skipped_degenerate: skipped,
        },
    })
}

/// The parameters' ranges: cell sizes, strands, detail depths.
fn check_params(p: &BustParams) -> Result<()> {
    ensure!(
        p.fine_cell_mm >= 0.25 && p.coarse_cell_mm >= p.fine_cell_mm && p.coarse_cell_mm <= 50.0,
        "cell sizes must satisfy 0.25 ≤ fine ≤ coarse ≤ 50 mm"
    );
    ensure!(p.hair_strands >= 1, "at least one hair strand");
    ensure!(
        (0.0..=5.0).contains(&p.hair_depth_mm)
            && (0.0..=5.0).contains(&p.wrinkle_depth_mm)
            && (0.0..=40.0).contains(&p.fold_depth_mm),
        "detail depths out of range (hair, wrinkles ≤ 5 mm, folds ≤ 40 mm)"
    );
    Ok(())
}

/// The grid, fine around the head and neck, with `f` sampled over it (see
/// [`Grid::fill`]).
fn sample_field(p: &BustParams, f: &impl Fn(V) -> f64, cull: bool) -> Grid {
    let (fine, coarse) = (p.fine_cell_mm * MM, p.coarse_cell_mm * MM);
    let mut grid = Grid {
        xs: axis(-0.26, 0.26, -0.1, 0.1, fine, coarse),
        ys: axis(-0.008, 0.58, 0.27, 0.58, fine, coarse),
        zs: axis(-0.15, 0.17, 0.0, 0.17, fine, coarse),
        values: Vec::new(),
        leaves: Vec::new(),
    };
    let (nx, ny, nz) = (grid.xs.len(), grid.ys.len(), grid.zs.len());
    grid.values = vec![f32::NAN; nx * ny * nz];
    grid.fill(f, [0, 0, 0, nx - 1, ny - 1, nz - 1], cull);
    grid
}

/// A cell's corners, offsets from its lowest one.
const CORNERS: [[usize; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [0, 1, 0],
    [1, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [0, 1, 1],
    [1, 1, 1],
];
/// A cell's edges, pairs of [`CORNERS`].
const EDGES: [[usize; 2]; 12] = [
    [0, 1],
    [2, 3],
    [4, 5],
    [6, 7],
    [0, 2],
    [1, 3],
    [4, 6],
    [5, 7],
    [0, 4],
    [1, 5],
    [2, 6],
    [3, 7],
];

/// One vertex per cell the surface crosses, pushed onto `mesh`: the vertex of each
/// cell (keyed by its lowest corner's [`Grid::idx`]) and the crossed cells in order.
fn surface_vertices(
    grid: &Grid,
    f: &impl Fn(V) -> f64,
    mesh: &mut Mesh,
) -> (HashMap<usize, u32>, Vec<(usize, usize, usize)>) {
    let mut cell_vertex: HashMap<usize, u32> = HashMap::new();
    let mut crossing_cells = Vec::new();
    for b in &grid.leaves {
        for k in b[2]..b[5] {
            for j in b[1]..b[4] {
                for i in b[0]..b[3] {
                    let vals = CORNERS.map(|c| grid.values[grid.idx(i + c[0], j + c[1], k + c[2])]);
                    let inside = vals.iter().filter(|v| **v < 0.0).count();
                    if inside == 0 || inside == 8 {
                        continue;
                    }
                    crossing_cells.push((i, j, k));
                    let q = cell_vertex_position(grid, f, (i, j, k), &vals);
                    cell_vertex.insert(grid.idx(i, j, k), mesh.positions.len() as u32);
                    mesh.positions.push(q);
                }
            }
        }
    }
    (cell_vertex, crossing_cells)
}

/// A crossed cell's vertex: the mean of its edge crossings (`vals` at its
/// [`CORNERS`]), then one Newton step onto the displaced surface, kept inside the cell.
fn cell_vertex_position(
    grid: &Grid,
    f: &impl Fn(V) -> f64,
    (i, j, k): (usize, usize, usize),
    vals: &[f32; 8],
) -> V {
    let corner = |c: usize| grid.point(i + CORNERS[c][0], j + CORNERS[c][1], k + CORNERS[c][2]);
    let mut acc = [0.0; 3];
    let mut n = 0.0;
    for [a, b2] in EDGES {
        let (va, vb) = (vals[a] as f64, vals[b2] as f64);
        if (va < 0.0) != (vb < 0.0) {
            let t = va / (va - vb);
            let (pa, pb) = (corner(a), corner(b2));
            for ax in 0..3 {
                acc[ax] += pa[ax] + t * (pb[ax] - pa[ax]);
            }
            n += 1.0;
        }
    }
    let q = acc.map(|a| a / n);
    newton_step(f, q, grid.point(i, j, k), grid.point(i + 1, j + 1, k + 1))
}

/// One Newton step of `q` onto `f`'s zero set, at most half the cell's shortest side and
/// clamped to the cell `[lo, hi]`; accepted only where it brings the point closer to the
/// surface (not at the base's sharp rim, where the gradient jumps).
fn newton_step(f: &impl Fn(V) -> f64, q: V, lo: V, hi: V) -> V {
    let h = (hi[0] - lo[0]).min(hi[1] - lo[1]).min(hi[2] - lo[2]);
    let e = 0.1 * h;
    let fq = f(q);
    let g = [
        (f([q[0] + e, q[1], q[2]]) - f([q[0] - e, q[1], q[2]])) / (2.0 * e),
        (f([q[0], q[1] + e, q[2]]) - f([q[0], q[1] - e, q[2]])) / (2.0 * e),
        (f([q[0], q[1], q[2] + e]) - f([q[0], q[1], q[2] - e])) / (2.0 * e),
    ];
    let g2 = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
    if g2 > 1e-12 {
        let s = fq / g2;
        let step = (s * s * g2).sqrt();
        let s = if step > 0.5 * h {
            s * 0.5 * h / step
        } else {
            s
        };
        let moved: V = std::array::from_fn(|ax| (q[ax] - s * g[ax]).clamp(lo[ax], hi[ax]));
        if f(moved).abs() < fq.abs() {
            return moved;
        }
    }
    q
}

/// One quad per grid edge the surface crosses, around the edge, facing outwards, split
/// into two triangles along its shorter diagonal; returns how many degenerate triangles
/// were left out.
fn surface_quads(
    grid: &Grid,
    cell_vertex: &HashMap<usize, u32>,
    crossing_cells: &[(usize, usize, usize)],
    mesh: &mut Mesh,
) -> usize {
    let mut skipped = 0;
    let value = |i: usize, j: usize, k: usize| grid.values[grid.idx(i, j, k)];
    for &(i, j, k) in crossing_cells {
        let v0 = value(i, j, k);
        for axis in 0..3 {
            let (i1, j1, k1) = match axis {
                0 => (i + 1, j, k),
                1 => (i, j + 1, k),
                _ => (i, j, k + 1),
            };
            let v1 = value(i1, j1, k1);
            if (v0 < 0.0) == (v1 < 0.0) {
                continue;
            }
            // The four cells around the edge, counter-clockwise about +axis.
            let cells = match axis {
                0 if j > 0 && k > 0 => [(i, j - 1, k - 1), (i, j, k - 1), (i, j, k), (i, j - 1, k)],
                1 if i > 0 && k > 0 => [(i - 1, j, k - 1), (i - 1, j, k), (i, j, k), (i, j, k - 1)],
                2 if i > 0 && j > 0 => [(i - 1, j - 1, k), (i, j - 1, k), (i, j, k), (i - 1, j, k)],
                _ => continue,
            };
            let mut q = cells.map(|(a, b, c)| cell_vertex[&grid.idx(a, b, c)]);
            if v0 >= 0.0 {
                q.reverse();
            }
            skipped += push_quad(mesh, q);
        }
    }
    skipped
}

/// The quad `q` as two triangles along its shorter diagonal; returns how many were
/// degenerate (left out).
fn push_quad(mesh: &mut Mesh, q: [u32; 4]) -> usize {
    let pos = |n: u32| mesh.positions[n as usize];
    let d02 = len(sub(pos(q[0]), pos(q[2])));
    let d13 = len(sub(pos(q[1]), pos(q[3])));
    let tris = if d02 <= d13 {
        [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
    } else {
        [[q[0], q[1], q[3]], [q[1], q[2], q[3]]]
    };
    let mut skipped = 0;
    for t in tris {
        let [a, b, c] = t.map(pos);
        let cr = crate::mesh::cross(sub(b, a), sub(c, a));
        if len(cr) > 1e-14 {
            mesh.triangles.push(t);
        } else {
            skipped += 1;
        }
    }
    skipped
}
