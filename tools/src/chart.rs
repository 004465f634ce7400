//! Depth-resolution chart: a back plate with raised square elements, one column per
//! height and one row per lateral size (smallest at the bottom).
//!
//! Frame (metres): the plate is centred on the origin in x and y, its front face is
//! z = 0 (facing +z) and its back face z = −plate thickness; an element of height h
//! rises from z = 0 to z = h.

use anyhow::{Result, ensure};
use serde::{Deserialize, Serialize};

use crate::mesh::Mesh;
use crate::terrace::{inside, rect, terraced_solid};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChartParams {
    /// Lateral sizes (square side), µm: one row each, bottom to top.
    pub sizes_um: Vec<f64>,
    /// Heights above the plate, µm: one column each, left to right.
    pub heights_um: Vec<f64>,
    /// Clear space between neighbouring elements, mm.
    pub gap_mm: f64,
    /// Plate border around the grid, mm.
    pub margin_mm: f64,
    pub plate_thickness_mm: f64,
}

impl Default for ChartParams {
    fn default() -> Self {
        ChartParams {
            sizes_um: vec![50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0],
            heights_um: vec![50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0],
            gap_mm: 3.0,
            margin_mm: 5.0,
            plate_thickness_mm: 3.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChartSidecar {
    pub units: String,
    pub frame: String,
    pub plate_min_m: [f64; 3],
    pub plate_max_m: [f64; 3],
    /// The plate's front face, from which heights are measured.
    pub plate_front_z_m: f64,
    pub elements: Vec<Element>,
    pub triangles: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Element {
    pub id: usize,
    /// Row (size index, 0 = smallest, at the bottom) and column (height index, 0 = lowest, left).
    pub row: usize,
    pub column: usize,
    pub center_m: [f64; 2],
    /// Side of the square.
    pub size_m: f64,
    pub height_m: f64,
    pub top_z_m: f64,
}

pub struct Chart {
    pub mesh: Mesh,
    pub sidecar: ChartSidecar,
}

/// Millimetres to metres (a division, so round numbers stay round).
fn m(mm: f64) -> f64 {
    mm / 1000.0
}

/// Element centres and the plate, mm, plate centred on the origin.
struct Layout {
    half_w: f64,
    half_h: f64,
    /// (row, column, cx, cy, size, height), mm.
    elements: Vec<(usize, usize, f64, f64, f64, f64)>,
}

fn layout(p: &ChartParams) -> Result<Layout> {
    ensure!(
        !p.sizes_um.is_empty() && !p.heights_um.is_empty(),
        "sizes and heights must not be empty"
    );
    ensure!(
        p.sizes_um.iter().all(|&s| s > 0.0),
        "sizes must be positive"
    );
    ensure!(
        p.heights_um.iter().all(|&h| h > 0.0),
        "heights must be positive"
    );
    ensure!(
        p.gap_mm > 0.0 && p.margin_mm > 0.0 && p.plate_thickness_mm > 0.0,
        "gap, margin and thickness must be positive"
    );
    let sizes: Vec<f64> = p.sizes_um.iter().map(|s| s * 1e-3).collect();
    let max_size = sizes.iter().copied().fold(0.0, f64::max);
    let n_cols = p.heights_um.len();
    let width = 2.0 * p.margin_mm + n_cols as f64 * max_size + (n_cols - 1) as f64 * p.gap_mm;
    let height =
        2.0 * p.margin_mm + sizes.iter().sum::<f64>() + (sizes.len() - 1) as f64 * p.gap_mm;
    let (half_w, half_h) = (width / 2.0, height / 2.0);
    let mut elements = Vec::new();
    let mut y = -half_h + p.margin_mm;
    for (row, &s) in sizes.iter().enumerate() {
        let cy = y + s / 2.0;
        for (col, &h) in p.heights_um.iter().enumerate() {
            let cx = -half_w + p.margin_mm + max_size / 2.0 + col as f64 * (max_size + p.gap_mm);
            elements.push((row, col, cx, cy, s, h * 1e-3));
        }
        y += s + p.gap_mm;
    }
    Ok(Layout {
        half_w,
        half_h,
        elements,
    })
}

pub fn generate(p: &ChartParams) -> Result<Chart> {
    let lay = layout(p)?;
    let plate = rect(-lay.half_w, -lay.half_h, lay.half_w, lay.half_h);
    let squares: Vec<(Vec<[f64; 2]>, f64)> = lay
        .elements
        .iter()
        .map(|&(_, _, cx, cy, s, h)| {
            (
                rect(cx - s / 2.0, cy - s / 2.0, cx + s / 2.0, cy + s / 2.0),
                h,
            )
        })
        .collect();
    let mut loops = vec![plate.clone()];
    loops.extend(squares.iter().map(|(r, _)| r.clone()));
    let mesh = terraced_solid("chart", &loops, -p.plate_thickness_mm, |q| {
        if !inside(&plate, q) {
            return None;
        }
        for (r, h) in &squares {
            // Squares are axis-aligned: a box test is exact and cheap.
            if q[0] > r[0][0] && q[0] < r[2][0] && q[1] > r[0][1] && q[1] < r[2][1] {
                return Some(*h);
            }
        }
        Some(0.0)
    })?
    .mm_to_m();
    let report = crate::mesh::analyse_soup(&mesh.soup());
    ensure!(
        report.is_watertight() && report.degenerate == 0 && report.signed_volume > 0.0,
        "internal error: the chart mesh is not a closed outward solid: {report:?}"
    );
    let elements = lay
        .elements
        .iter()
        .enumerate()
        .map(|(id, &(row, column, cx, cy, s, h))| Element {
            id,
            row,
            column,
            center_m: [m(cx), m(cy)],
            size_m: m(s),
            height_m: m(h),
            top_z_m: m(h),
        })
        .collect();
    let sidecar = ChartSidecar {
        units: "m".into(),
        frame: "the mesh file's frame, before the scene file's transform: plate centred on \
                the origin in x and y, front face z = 0 facing +z; rows are sizes (row 0, the \
                smallest, at the bottom, −y), columns are heights (column 0, the lowest, at −x)"
            .into(),
        plate_min_m: [m(-lay.half_w), m(-lay.half_h), m(-p.plate_thickness_mm)],
        plate_max_m: [m(lay.half_w), m(lay.half_h), 0.0],
        plate_front_z_m: 0.0,
        elements,
        triangles: mesh.triangles.len(),
    };
    Ok(Chart { mesh, sidecar })
}
