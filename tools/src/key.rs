//! A pin-tumbler (Yale-type) key: blade with V-shaped bitting cuts along its top edge,
//! longitudinal warding grooves in its front face, a round bow with a hole.
//!
//! Frame (metres in the file, millimetres in the parameters): the blade runs along +x
//! from the shoulder (x = 0) to the tip (x = blade length); its bottom edge is y = 0 and
//! its uncut top edge y = blade width; the front face is z = 0 and the back face
//! z = −thickness, so the grooves go from z = 0 down to −depth. The bow is at x < 0.

use anyhow::{Result, bail, ensure};
use serde::{Deserialize, Serialize};

use crate::detmath::sin_cos;
use crate::mesh::Mesh;
use crate::terrace::{inside, rect, terraced_solid};

/// One warding groove: a flat-bottomed channel along x.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Groove {
    /// Centre line height above the bottom edge, mm.
    pub y_mm: f64,
    pub width_mm: f64,
    pub depth_mm: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyParams {
    pub blade_length_mm: f64,
    pub blade_width_mm: f64,
    pub thickness_mm: f64,
    /// Depth of each bitting cut below the uncut top edge, shoulder to tip, mm.
    pub cut_depths_mm: Vec<f64>,
    /// Distance of the first cut's centre from the shoulder, mm.
    pub first_cut_mm: f64,
    pub cut_pitch_mm: f64,
    /// Included angle of the V cuts, degrees.
    pub cut_angle_deg: f64,
    /// Width of each cut's flat bottom, mm.
    pub cut_flat_mm: f64,
    pub grooves: Vec<Groove>,
    /// The grooves run from x = start to x = end, mm.
    pub groove_start_mm: f64,
    pub groove_end_mm: f64,
    /// Length of the ramp from the top edge down to the tip, mm.
    pub tip_ramp_mm: f64,
    /// Height of the tip's vertical end face top above the bottom edge, mm.
    pub tip_height_mm: f64,
    /// Height of the shoulder steps above and below the blade, mm.
    pub shoulder_mm: f64,
    pub bow_radius_mm: f64,
    pub hole_radius_mm: f64,
    /// Hole centre: this far from the bow centre, away from the blade, mm.
    pub hole_offset_mm: f64,
    /// Segments of the bow's arc and of the hole.
    pub bow_segments: u32,
    pub hole_segments: u32,
}

impl Default for KeyParams {
    fn default() -> Self {
        KeyParams {
            blade_length_mm: 30.0,
            blade_width_mm: 9.0,
            thickness_mm: 2.0,
            cut_depths_mm: vec![1.5, 0.3, 1.1, 0.6, 1.3, 0.9],
            first_cut_mm: 3.5,
            cut_pitch_mm: 4.0,
            cut_angle_deg: 90.0,
            cut_flat_mm: 0.5,
            grooves: vec![
                Groove {
                    y_mm: 2.0,
                    width_mm: 0.5,
                    depth_mm: 0.5,
                },
                Groove {
                    y_mm: 4.2,
                    width_mm: 0.35,
                    depth_mm: 0.35,
                },
                Groove {
                    y_mm: 6.2,
                    width_mm: 0.25,
                    depth_mm: 0.25,
                },
            ],
            groove_start_mm: 1.0,
            groove_end_mm: 25.0,
            tip_ramp_mm: 4.0,
            tip_height_mm: 4.5,
            shoulder_mm: 1.5,
            bow_radius_mm: 11.0,
            hole_radius_mm: 3.0,
            hole_offset_mm: 4.5,
            bow_segments: 96,
            hole_segments: 48,
        }
    }
}

/// What the figures and tests measure, in metres in the file's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeySidecar {
    pub units: String,
    pub frame: String,
    pub front_z_m: f64,
    pub back_z_m: f64,
    pub blade_top_y_m: f64,
    pub blade_bottom_y_m: f64,
    pub shoulder_x_m: f64,
    pub tip_x_m: f64,
    pub cuts: Vec<CutInfo>,
    pub grooves: Vec<GrooveInfo>,
    pub bounds_min_m: [f64; 3],
    pub bounds_max_m: [f64; 3],
    pub triangles: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CutInfo {
    pub x_m: f64,
    pub depth_m: f64,
    /// The cut's flat bottom, y.
    pub bottom_y_m: f64,
    pub flat_width_m: f64,
    /// Width of the V at the uncut top edge.
    pub top_width_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrooveInfo {
    pub y_min_m: f64,
    pub y_max_m: f64,
    pub x_min_m: f64,
    pub x_max_m: f64,
    /// Floor of the groove (the front face is z = 0).
    pub floor_z_m: f64,
}

pub struct Key {
    pub mesh: Mesh,
    pub sidecar: KeySidecar,
}

/// Millimetres to metres (a division, so round numbers stay round).
fn m(mm: f64) -> f64 {
    mm / 1000.0
}

impl KeyParams {
    fn half_top_width(&self, depth: f64) -> f64 {
        let (s, c) = sin_cos(self.cut_angle_deg.to_radians() / 2.0);
        self.cut_flat_mm / 2.0 + depth * s / c
    }

    fn check(&self) -> Result<()> {
        self.check_blade()?;
        self.check_cuts()?;
        self.check_grooves()?;
        self.check_bow()
    }

    /// The blade's size, the cuts' profile and the tip.
    fn check_blade(&self) -> Result<()> {
        let (l, w, t) = (self.blade_length_mm, self.blade_width_mm, self.thickness_mm);
        ensure!(
            l > 0.0 && w > 0.0 && t > 0.0,
            "blade dimensions must be positive"
        );
        ensure!(
            self.cut_angle_deg > 0.0 && self.cut_angle_deg < 170.0,
            "cut angle must be in (0, 170) degrees"
        );
        ensure!(self.cut_flat_mm > 0.0, "cut flat must be positive");
        ensure!(
            self.tip_ramp_mm > 0.0 && self.tip_ramp_mm < l,
            "tip ramp must be in (0, blade length)"
        );
        ensure!(
            self.tip_height_mm > 1.0 && self.tip_height_mm < w,
            "tip height must be in (1 mm, blade width)"
        );
        Ok(())
    }

    /// Every cut: not negative, clear of the shoulder, of its neighbours, of the grooves
    /// and of the tip ramp.
    fn check_cuts(&self) -> Result<()> {
        let (l, w) = (self.blade_length_mm, self.blade_width_mm);
        let groove_top = self
            .grooves
            .iter()
            .map(|g| g.y_mm + g.width_mm / 2.0)
            .fold(0.0, f64::max);
        let mut previous_end = 0.0;
        for (i, &d) in self.cut_depths_mm.iter().enumerate() {
            ensure!(d >= 0.0, "cut {i}: negative depth");
            let c = self.first_cut_mm + i as f64 * self.cut_pitch_mm;
            let hw = self.half_top_width(d);
            ensure!(
                c - hw > previous_end + 0.01,
                "cut {i} at {c} mm overlaps the shoulder or the previous cut"
            );
            previous_end = c + hw;
            ensure!(
                w - d > groove_top + 0.2,
                "cut {i} ({d} mm deep) reaches the grooves (top at {groove_top} mm)"
            );
        }
        ensure!(
            previous_end < l - self.tip_ramp_mm - 0.01,
            "the last cut runs into the tip ramp"
        );
        Ok(())
    }

    /// Every groove: its size, clear of the bottom edge, of its neighbours and of the
    /// tip, and its x range inside the blade.
    fn check_grooves(&self) -> Result<()> {
        let t = self.thickness_mm;
        let mut grooves = self.grooves.clone();
        grooves.sort_by(|a, b| a.y_mm.total_cmp(&b.y_mm));
        for (i, g) in grooves.iter().enumerate() {
            ensure!(
                g.width_mm > 0.0 && g.depth_mm > 0.0,
                "groove {i}: width and depth must be positive"
            );
            ensure!(
                g.depth_mm < t - 0.2,
                "groove {i} is deeper than the key allows"
            );
            ensure!(
                g.y_mm - g.width_mm / 2.0 > 0.3,
                "groove {i} is too close to the bottom edge"
            );
            if let Some(next) = grooves.get(i + 1) {
                ensure!(
                    next.y_mm - next.width_mm / 2.0 > g.y_mm + g.width_mm / 2.0 + 0.1,
                    "grooves overlap"
                );
            }
        }
        ensure!(
            self.groove_start_mm > 0.2 && self.groove_end_mm > self.groove_start_mm,
            "groove x range must be inside the blade"
        );
        // The groove ends must stay clear of the tip chamfer and ramp.
        let tip = self.tip_polyline();
        for g in &self.grooves {
            for y in [g.y_mm - g.width_mm / 2.0, g.y_mm + g.width_mm / 2.0] {
                let x_edge = x_at_height(&tip, y);
                ensure!(
                    self.groove_end_mm < x_edge - 0.3,
                    "groove at y = {} mm runs into the tip (edge at x = {x_edge:.2} mm)",
                    g.y_mm
                );
            }
        }
        Ok(())
    }

    /// The bow around the shoulder and the hole inside it.
    fn check_bow(&self) -> Result<()> {
        let w = self.blade_width_mm;
        let r = self.bow_radius_mm;
        let step = w / 2.0 + self.shoulder_mm;
        ensure!(
            r > step + 0.5,
            "bow radius must exceed half the shoulder height"
        );
        ensure!(
            self.hole_radius_mm > 0.0 && self.hole_offset_mm + self.hole_radius_mm < r - 1.0,
            "the hole must lie inside the bow with 1 mm to spare"
        );
        ensure!(
            self.hole_offset_mm - self.hole_radius_mm > -r + 1.0,
            "hole too close to the blade"
        );
        ensure!(
            self.bow_segments >= 8 && self.hole_segments >= 8,
            "too few segments"
        );
        Ok(())
    }

    /// Bottom-right chamfer, tip face and ramp: from (L − 1, 0) to (L − ramp, W).
    fn tip_polyline(&self) -> Vec<[f64; 2]> {
        let (l, w) = (self.blade_length_mm, self.blade_width_mm);
        vec![
            [l - 1.0, 0.0],
            [l, 1.0],
            [l, self.tip_height_mm],
            [l - self.tip_ramp_mm, w],
        ]
    }

    /// The outline, counter-clockwise, mm.
    fn outline(&self) -> Vec<[f64; 2]> {
        let w = self.blade_width_mm;
        let mut pts = vec![[0.0, 0.0]];
        pts.extend(self.tip_polyline());
        // Top edge, tip to shoulder, with the cuts.
        let f = self.cut_flat_mm / 2.0;
        for (i, &d) in self.cut_depths_mm.iter().enumerate().rev() {
            if d <= 0.0 {
                continue;
            }
            let c = self.first_cut_mm + i as f64 * self.cut_pitch_mm;
            let hw = self.half_top_width(d);
            pts.extend([[c + hw, w], [c + f, w - d], [c - f, w - d], [c - hw, w]]);
        }
        pts.push([0.0, w]);
        // Shoulder steps and the bow arc.
        let s = self.shoulder_mm;
        let (yc, r) = (w / 2.0, self.bow_radius_mm);
        let dy = w / 2.0 + s;
        let dx = (r * r - dy * dy).sqrt();
        let xa = -2.0; // where the shoulder's horizontal runs meet the arc
        let xc = xa - dx;
        pts.push([0.0, w + s]);
        pts.push([xa, w + s]);
        let a0 = (dy / r).asin_det();
        let a1 = 2.0 * std::f64::consts::PI - a0;
        let n = self.bow_segments;
        for k in 1..n {
            let a = a0 + (a1 - a0) * k as f64 / n as f64;
            let (sa, ca) = sin_cos(a);
            pts.push([xc + r * ca, yc + r * sa]);
        }
        pts.push([xa, -s]);
        pts.push([0.0, -s]);
        pts
    }

    fn bow_center(&self) -> [f64; 2] {
        let w = self.blade_width_mm;
        let dy = w / 2.0 + self.shoulder_mm;
        let r = self.bow_radius_mm;
        [-2.0 - (r * r - dy * dy).sqrt(), w / 2.0]
    }

    fn hole(&self) -> Vec<[f64; 2]> {
        let [xc, yc] = self.bow_center();
        let c = [xc - self.hole_offset_mm, yc];
        let n = self.hole_segments;
        (0..n)
            .map(|k| {
                let (s, co) = sin_cos(2.0 * std::f64::consts::PI * k as f64 / n as f64);
                [
                    c[0] + self.hole_radius_mm * co,
                    c[1] + self.hole_radius_mm * s,
                ]
            })
            .collect()
    }

    fn groove_rects(&self) -> Vec<Vec<[f64; 2]>> {
        self.grooves
            .iter()
            .map(|g| {
                rect(
                    self.groove_start_mm,
                    g.y_mm - g.width_mm / 2.0,
                    self.groove_end_mm,
                    g.y_mm + g.width_mm / 2.0,
                )
            })
            .collect()
    }
}

/// x of a monotone-in-y polyline at height y.
fn x_at_height(poly: &[[f64; 2]], y: f64) -> f64 {
    for s in poly.windows(2) {
        let (a, b) = (s[0], s[1]);
        if (a[1] - y) * (b[1] - y) <= 0.0 && a[1] != b[1] {
            return a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
        }
    }
    f64::NEG_INFINITY
}

/// asin on [−1, 1] through the deterministic atan2.
trait AsinDet {
    fn asin_det(self) -> f64;
}

impl AsinDet for f64 {
    fn asin_det(self) -> f64 {
        crate::detmath::atan2(self, (1.0 - self * self).sqrt())
    }
}

pub fn generate(p: &KeyParams) -> Result<Key> {
    p.check()?;
    let outline = p.outline();
    let hole = p.hole();
    let grooves = p.groove_rects();
    let t = p.thickness_mm;
    let mut loops = vec![outline.clone(), hole.clone()];
    loops.extend(grooves.iter().cloned());
    let mesh = terraced_solid("key", &loops, -t, |q| {
        if !inside(&outline, q) || inside(&hole, q) {
            return None;
        }
        for (g, r) in p.grooves.iter().zip(&grooves) {
            if inside(r, q) {
                return Some(-g.depth_mm);
            }
        }
        Some(0.0)
    })?
    .mm_to_m();
    if mesh.triangles.is_empty() {
        bail!("key mesh is empty");
    }
    let report = crate::mesh::analyse_soup(&mesh.soup());
    ensure!(
        report.is_watertight() && report.degenerate == 0 && report.signed_volume > 0.0,
        "internal error: the key mesh is not a closed outward solid: {report:?}"
    );
    let cuts = p
        .cut_depths_mm
        .iter()
        .enumerate()
        .map(|(i, &d)| CutInfo {
            x_m: m(p.first_cut_mm + i as f64 * p.cut_pitch_mm),
            depth_m: m(d),
            bottom_y_m: m(p.blade_width_mm - d),
            flat_width_m: m(p.cut_flat_mm),
            top_width_m: m(2.0 * p.half_top_width(d)),
        })
        .collect();
    let grooves = p
        .grooves
        .iter()
        .map(|g| GrooveInfo {
            y_min_m: m(g.y_mm - g.width_mm / 2.0),
            y_max_m: m(g.y_mm + g.width_mm / 2.0),
            x_min_m: m(p.groove_start_mm),
            x_max_m: m(p.groove_end_mm),
            floor_z_m: m(-g.depth_mm),
        })
        .collect();
    let sidecar = KeySidecar {
        units: "m".into(),
        frame: "the mesh file's frame, before the scene file's transform: blade along +x \
                from the shoulder (x = 0), bottom edge y = 0, front face z = 0 facing +z"
            .into(),
        front_z_m: 0.0,
        back_z_m: m(-t),
        blade_top_y_m: m(p.blade_width_mm),
        blade_bottom_y_m: 0.0,
        shoulder_x_m: 0.0,
        tip_x_m: m(p.blade_length_mm),
        cuts,
        grooves,
        bounds_min_m: report.bounds_min,
        bounds_max_m: report.bounds_max,
        triangles: mesh.triangles.len(),
    };
    Ok(Key { mesh, sidecar })
}
