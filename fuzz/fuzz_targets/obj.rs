//! Any bytes → `parse_mesh` as OBJ (tobj behind the loader's checks). A panic anywhere aborts (libFuzzer's hook runs before the loader's `catch_unwind`).
#![no_main]

use beatnote_scene::mesh::{MeshFormat, parse_mesh};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // External files named by the input resolve against an empty folder.
    let dir = std::path::Path::new("/nonexistent/beatnote-fuzz");
    let _ = parse_mesh(data, MeshFormat::Obj, dir);
});
