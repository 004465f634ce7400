//! The static scene at one instant of a scene in motion ([`Scene::at_time`]): every
//! moving mesh, the camera and the lights riding with it placed by their trajectories
//! (`motion.rs`). Imports run one way: `instant` → `motion`, `types`.

use crate::motion::RigidMap;
use crate::types::{DeviceFrame, Geometry, Light, Scene};

impl Scene {
    /// The static scene at time `t_s`: every moving mesh, the camera and the lights
    /// riding with it placed where they are then (in f64, re-anchored at the camera
    /// as a loaded scene is). A scene without motion is returned as it is.
    pub fn at_time(&self, t_s: f64) -> Scene {
        let Some(motion) = &self.motion else {
            return self.clone();
        };
        let mut scene = self.clone();
        scene.motion = None;
        let camera_map = motion.camera.as_ref().map(|c| c.at(t_s));
        if let Some(map) = camera_map {
            let camera = &mut scene.camera;
            camera.position_m = map.point(camera.position_m);
            camera.look_at_m = map.point(camera.look_at_m);
            camera.up = map.vector(camera.up);
            for (light, &rides) in scene.lights.iter_mut().zip(&motion.lights_with_camera) {
                if !rides {
                    continue;
                }
                match light {
                    Light::Point { position_m, .. } => *position_m = map.point(*position_m),
                    Light::Spot {
                        position_m,
                        direction,
                        ..
                    } => {
                        *position_m = map.point(*position_m);
                        *direction = map.vector(*direction);
                    }
                }
            }
        }
        let maps: Vec<Option<RigidMap>> = motion
            .meshes
            .iter()
            .map(|m| m.as_ref().map(|m| m.at(t_s)))
            .collect();
        let old = &self.geometry;
        let frame = if camera_map.is_some() && !old.frame.is_identity() {
            DeviceFrame::of_camera(&scene.camera)
        } else {
            old.frame
        };
        let mut geometry = Geometry {
            frame,
            skipped_degenerate: old.skipped_degenerate,
            skipped_non_finite: old.skipped_non_finite,
            ..Geometry::default()
        };
        for (tri, &material) in old.triangles.iter().zip(&old.material_index) {
            match maps.get(material as usize).copied().flatten() {
                // Unmoved, in an unmoved frame: the very same f32 numbers.
                None if frame == old.frame => {
                    geometry.triangles.push(*tri);
                    geometry.material_index.push(material);
                }
                map => {
                    let world = tri.map(|v| old.frame.to_world(v.as_dvec3()));
                    let moved = match map {
                        Some(m) => world.map(|p| m.point(p)),
                        None => world,
                    };
                    geometry.push_world(moved, material);
                }
            }
        }
        scene.geometry = geometry;
        scene
    }
}
