//! Scene-file text (any bytes, read as UTF-8 lossily) → `parse_scene_str`. Never panics;
//! an error must be located (`scene.toml:line:col: field: …`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    // Meshes named by the input resolve against an empty folder: no file is read.
    let dir = std::path::Path::new("/nonexistent/beatnote-fuzz");
    if let Err(e) = beatnote_scene::parse_scene_str(&text, dir, "scene.toml") {
        let location = e.location().expect("every parse error is located");
        assert!(location.line >= 1 && location.column >= 1);
        let field = e.field().expect("every parse error names a field");
        assert!(!field.is_empty());
        assert!(e.to_string().starts_with(&format!(
            "scene.toml:{}:{}: {field}: ",
            location.line, location.column
        )));
    }
});
