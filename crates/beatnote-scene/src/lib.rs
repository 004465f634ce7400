//! Scene description and loading: the TOML scene file (versioned, strict), meshes
//! from glTF 2.0 and OBJ, and the resolved [`Scene`] the renderer consumes.

mod error;
mod file;
mod instant;
pub mod mesh;
pub mod motion;
pub mod types;

pub use error::{Location, SceneError};
pub use file::{
    MAX_BOUNCES, MaterialReport, SUPPORTED_VERSIONS, load_scene, load_scene_with_materials,
    parse_scene_str, read_scene_text,
};
pub use mesh::{ColourToAlbedo, FileMaterial, MeshData, MeshError, load_mesh};
pub use motion::{Keyframe, Motion, Path as MotionPath, RigidMap, Trajectory};
pub use types::*;
