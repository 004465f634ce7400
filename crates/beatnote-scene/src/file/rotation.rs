//! What a `rotation_deg` key means (about X, then Y, then Z, degrees) and a `[[mesh]]`
//! entry's whole transform: shared by the mesh and keyframe tables, which import it
//! and not each other.

use glam::{DMat3, DMat4, DVec3};

/// `T · Rz · Ry · Rx · S`: scale, then rotate about X, Y, Z (degrees), then translate.
pub(crate) fn entry_transform(scale: DVec3, rotation_deg: DVec3, translation: DVec3) -> DMat4 {
    let rotation = xyz_rotation(rotation_deg);
    DMat4::from_translation(translation) * DMat4::from_mat3(rotation) * DMat4::from_scale(scale)
}

/// `Rz · Ry · Rx`: the rotation every `rotation_deg` key means (about X, then Y, then Z,
/// degrees).
pub(super) fn xyz_rotation(degrees: DVec3) -> DMat3 {
    axis_rotation(degrees.z, 2) * axis_rotation(degrees.y, 1) * axis_rotation(degrees.x, 0)
}

/// Right-handed rotation about axis 0/1/2 (x/y/z). Multiples of 90° are exact, so an
/// axis-aligned scene stays exactly axis-aligned (the analytic tests rely on that).
fn axis_rotation(degrees: f64, axis: usize) -> DMat3 {
    let (s, c) = match degrees.rem_euclid(360.0) {
        0.0 => (0.0, 1.0),
        90.0 => (1.0, 0.0),
        180.0 => (0.0, -1.0),
        270.0 => (-1.0, 0.0),
        _ => degrees.to_radians().sin_cos(),
    };
    match axis {
        0 => DMat3::from_cols(DVec3::X, DVec3::new(0.0, c, s), DVec3::new(0.0, -s, c)),
        1 => DMat3::from_cols(DVec3::new(c, 0.0, -s), DVec3::Y, DVec3::new(s, 0.0, c)),
        _ => DMat3::from_cols(DVec3::new(c, s, 0.0), DVec3::new(-s, c, 0.0), DVec3::Z),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_rotations_match_glam_and_are_exact_at_right_angles() {
        for deg in [12.5, -37.0, 200.0] {
            let r = f64::to_radians(deg);
            assert!(axis_rotation(deg, 0).abs_diff_eq(DMat3::from_rotation_x(r), 1e-15));
            assert!(axis_rotation(deg, 1).abs_diff_eq(DMat3::from_rotation_y(r), 1e-15));
            assert!(axis_rotation(deg, 2).abs_diff_eq(DMat3::from_rotation_z(r), 1e-15));
        }
        let m = entry_transform(DVec3::ONE, DVec3::new(-90.0, 0.0, 0.0), DVec3::ZERO);
        assert_eq!(m.transform_point3(DVec3::Y), DVec3::new(0.0, 0.0, -1.0));
    }
}
