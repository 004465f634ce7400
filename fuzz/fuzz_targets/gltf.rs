//! Any bytes → `parse_mesh` as glTF or GLB (the GLB container check included). A panic anywhere aborts (libFuzzer's hook runs before the loader's `catch_unwind`).
#![no_main]

use beatnote_scene::mesh::{MeshFormat, parse_mesh};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // External files named by the input resolve against an empty folder.
    let dir = std::path::Path::new("/nonexistent/beatnote-fuzz");
    // Both entries on the same bytes: `.gltf` (JSON, or a GLB recognised by its magic)
    // and `.glb` (the container checked first).
    let _ = parse_mesh(data, MeshFormat::Gltf, dir);
    let _ = parse_mesh(data, MeshFormat::Glb, dir);
});
