//! Scenes in motion (SPEC §13): how meshes, the camera and the lights riding with it move
//! over time. The static scene at one instant ([`Scene::at_time`](crate::Scene::at_time))
//! is built in `instant.rs`, which imports this module and the scene's types; this
//! module imports neither.
//!
//! Every motion is a rigid map of the pose written in the file (its pose at t = 0 for
//! constant velocities; the keyframes move it from there): p ↦ R(t)·(p − pivot) + pivot +
//! offset(t). A scene without motion has `Scene::motion == None` and never reaches this
//! code.

use glam::{DQuat, DVec3};

/// A rigid map p ↦ `rotation`·(p − `pivot_m`) + `pivot_m` + `offset_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidMap {
    pub rotation: DQuat,
    pub pivot_m: DVec3,
    pub offset_m: DVec3,
}

impl RigidMap {
    pub const IDENTITY: Self = Self {
        rotation: DQuat::IDENTITY,
        pivot_m: DVec3::ZERO,
        offset_m: DVec3::ZERO,
    };

    pub fn point(&self, p: DVec3) -> DVec3 {
        self.rotation * (p - self.pivot_m) + self.pivot_m + self.offset_m
    }

    pub fn vector(&self, v: DVec3) -> DVec3 {
        self.rotation * v
    }
}

/// One keyframe: at `time_s` the thing is moved by `offset_m` and turned by `rotation`
/// (about its pivot) from its pose in the file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keyframe {
    pub time_s: f64,
    pub offset_m: DVec3,
    pub rotation: DQuat,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Path {
    /// Constant velocity and spin from the file's pose at t = 0 (before 0 too).
    Constant {
        velocity_m_s: DVec3,
        /// Axis × rate, radians per second (the file gives degrees per second).
        angular_velocity_rad_s: DVec3,
    },
    /// At least two keyframes in increasing time: the offset interpolated linearly,
    /// the rotation spherically; held before the first and after the last.
    Keyframes(Vec<Keyframe>),
}

/// How one thing moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The point rotations turn about (world, metres): a mesh's `pivot_m` (default its
    /// `translation_m`), the camera's position.
    pub pivot_m: DVec3,
    pub path: Path,
}

impl Trajectory {
    /// The map from the file's pose to the pose at time `t_s`.
    pub fn at(&self, t_s: f64) -> RigidMap {
        let (rotation, offset_m) = match &self.path {
            Path::Constant {
                velocity_m_s,
                angular_velocity_rad_s,
            } => (
                DQuat::from_scaled_axis(*angular_velocity_rad_s * t_s),
                *velocity_m_s * t_s,
            ),
            Path::Keyframes(keys) => {
                let last = keys.len() - 1;
                if t_s <= keys[0].time_s {
                    (keys[0].rotation, keys[0].offset_m)
                } else if t_s >= keys[last].time_s {
                    (keys[last].rotation, keys[last].offset_m)
                } else {
                    let i = keys.partition_point(|k| k.time_s <= t_s) - 1;
                    let (a, b) = (keys[i], keys[i + 1]);
                    let u = (t_s - a.time_s) / (b.time_s - a.time_s);
                    (
                        a.rotation.slerp(b.rotation, u),
                        a.offset_m.lerp(b.offset_m, u),
                    )
                }
            }
        };
        RigidMap {
            rotation,
            pivot_m: self.pivot_m,
            offset_m,
        }
    }

    /// An upper bound on how fast a point at most `reach_m` from the pivot moves, m/s
    /// (keyframes: the fastest segment).
    pub fn max_speed_m_s(&self, reach_m: f64) -> f64 {
        match &self.path {
            Path::Constant {
                velocity_m_s,
                angular_velocity_rad_s,
            } => velocity_m_s.length() + angular_velocity_rad_s.length() * reach_m,
            Path::Keyframes(keys) => keys
                .windows(2)
                .map(|w| {
                    let dt = w[1].time_s - w[0].time_s;
                    let turn = w[0].rotation.angle_between(w[1].rotation);
                    ((w[1].offset_m - w[0].offset_m).length() + turn * reach_m) / dt
                })
                .fold(0.0, f64::max),
        }
    }
}

impl Trajectory {
    /// The same motion seen after the world is moved by p ↦ `rotation`·p + `translation_m`
    /// ([`Scene::rigidly_moved`]).
    pub fn rigidly_moved(&self, rotation: DQuat, translation_m: DVec3) -> Trajectory {
        let path = match &self.path {
            Path::Constant {
                velocity_m_s,
                angular_velocity_rad_s,
            } => Path::Constant {
                velocity_m_s: rotation * *velocity_m_s,
                angular_velocity_rad_s: rotation * *angular_velocity_rad_s,
            },
            Path::Keyframes(keys) => Path::Keyframes(
                keys.iter()
                    .map(|k| Keyframe {
                        time_s: k.time_s,
                        offset_m: rotation * k.offset_m,
                        rotation: rotation * k.rotation * rotation.inverse(),
                    })
                    .collect(),
            ),
        };
        Trajectory {
            pivot_m: rotation * self.pivot_m + translation_m,
            path,
        }
    }
}

/// What moves in a scene (`Scene::motion`; None: nothing does).
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Per `[[mesh]]` entry (its material index): None for a mesh that stays put.
    pub meshes: Vec<Option<Trajectory>>,
    pub camera: Option<Trajectory>,
    /// Per light: true when it rides with the camera (a light without `position_m`, or
    /// `moves_with_camera = true`).
    pub lights_with_camera: Vec<bool>,
    /// Traces per frame exposure (`[motion] substeps`); None: chosen from the speeds.
    pub substeps: Option<u32>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_motion_moves_and_spins_about_the_pivot() {
        let t = Trajectory {
            pivot_m: DVec3::new(1.0, 0.0, 0.0),
            path: Path::Constant {
                velocity_m_s: DVec3::new(0.0, 0.0, -2.0),
                angular_velocity_rad_s: DVec3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            },
        };
        let m = t.at(1.0);
        let p = m.point(DVec3::new(2.0, 0.0, 0.0));
        assert!((p - DVec3::new(1.0, 1.0, -2.0)).length() < 1e-12, "{p}");
        assert_eq!(
            t.at(0.0).point(DVec3::new(2.0, 3.0, 4.0)),
            DVec3::new(2.0, 3.0, 4.0)
        );
        assert!((t.max_speed_m_s(1.0) - (2.0 + std::f64::consts::FRAC_PI_2)).abs() < 1e-12);
    }

    #[test]
    fn keyframes_interpolate_and_hold_at_the_ends() {
        let key = |time_s: f64, x: f64, deg: f64| Keyframe {
            time_s,
            offset_m: DVec3::new(x, 0.0, 0.0),
            rotation: DQuat::from_rotation_z(deg.to_radians()),
        };
        let t = Trajectory {
            pivot_m: DVec3::ZERO,
            path: Path::Keyframes(vec![key(0.0, 0.0, 0.0), key(2.0, 4.0, 90.0)]),
        };
        let mid = t.at(1.0);
        assert!((mid.offset_m.x - 2.0).abs() < 1e-12);
        assert!((mid.rotation.angle_between(DQuat::IDENTITY) - 45f64.to_radians()).abs() < 1e-12);
        assert_eq!(t.at(-1.0).offset_m, DVec3::ZERO);
        assert_eq!(t.at(5.0).offset_m.x, 4.0);
        // Fastest segment: 4 m / 2 s plus 90° / 2 s at 1 m.
        assert!((t.max_speed_m_s(1.0) - (2.0 + std::f64::consts::FRAC_PI_4)).abs() < 1e-12);
    }
}
