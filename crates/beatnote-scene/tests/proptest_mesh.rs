//! Property tests of the mesh loaders: random byte-level mutations of valid OBJ, glTF and
//! GLB files never make a parser panic (a panic caught by the loader's guard is
//! reported as `MeshError::ParserPanic`, which fails here too). A `ParserPanic` found
//! here means a check is missing in `mesh.rs`.

mod common;

use std::path::Path;

use beatnote_scene::MeshError;
use beatnote_scene::mesh::{MeshFormat, parse_mesh};
use common::{Bin, unit_triangle};
use proptest::prelude::*;

const OBJ: &str = "# a quad and a triangle\nmtllib m.mtl\no quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\n\
                   v 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1 4/1/1\ng tri\nv 2 0 0 1\n\
                   f -1 1 2\nl 1 2\n";

fn gltf_json() -> String {
    let mut bin = Bin::default();
    let (p, i) = unit_triangle(&mut bin);
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{p}}},"indices":{i}}}]}}],
        "nodes":[{{"mesh":0,"translation":[0,0,-2],"children":[1]}},{{"mesh":0,"scale":[2,2,2]}}],
        "scenes":[{{"nodes":[0]}}],"scene":0,
        "materials":[{{"pbrMetallicRoughness":{{"baseColorFactor":[0.5,0.5,0.5,1]}}}}]"#
    );
    bin.json(Some(&bin.data_uri()), &rest)
}

fn glb() -> Vec<u8> {
    let mut bin = Bin::default();
    let (p, i) = unit_triangle(&mut bin);
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{p}}},"indices":{i}}}]}}],
        "nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0"#
    );
    bin.glb(&bin.json(None, &rest))
}

/// Byte edits: overwrite, insert, delete, or set a little-endian u32 (GLB lengths,
/// counts) to an interesting value.
#[derive(Debug, Clone)]
enum Edit {
    Set(f64, u8),
    Insert(f64, Vec<u8>),
    Delete(f64, usize),
    U32(f64, u32),
    Truncate(f64),
}

fn edit() -> impl Strategy<Value = Edit> {
    let interesting = prop::sample::select(vec![
        0u32,
        1,
        2,
        3,
        4,
        12,
        0x7fff_ffff,
        0x8000_0000,
        u32::MAX,
        u32::MAX - 3,
    ]);
    let text = prop::sample::select(vec![
        "0",
        "-1",
        "9",
        "99999999999",
        "1e999",
        "nan",
        "/",
        "//",
        " ",
        "\n",
        "{",
        "}",
        "[",
        "]",
        ",",
        ":",
        "\"",
        "null",
        "true",
        "4294967295",
        "\"mode\":0,",
        "\"byteStride\":4,",
        "\"sparse\":{\"count\":1},",
        "\"uri\":\"x.bin\",",
        "%zz",
        "\u{0}",
    ]);
    prop_oneof![
        (0.0f64..1.0, any::<u8>()).prop_map(|(at, b)| Edit::Set(at, b)),
        (0.0f64..1.0, text).prop_map(|(at, t)| Edit::Insert(at, t.as_bytes().to_vec())),
        (0.0f64..1.0, prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(at, b)| Edit::Insert(at, b)),
        (0.0f64..1.0, 1usize..16).prop_map(|(at, n)| Edit::Delete(at, n)),
        (0.0f64..1.0, interesting).prop_map(|(at, v)| Edit::U32(at, v)),
        (0.0f64..1.0).prop_map(Edit::Truncate),
    ]
}

fn apply(bytes: &mut Vec<u8>, edit: &Edit) {
    let at = |f: f64| ((bytes.len() as f64) * f) as usize;
    match edit {
        Edit::Set(f, b) => {
            let i = at(*f);
            if let Some(x) = bytes.get_mut(i) {
                *x = *b;
            }
        }
        Edit::Insert(f, b) => {
            let i = at(*f);
            bytes.splice(i..i, b.iter().copied());
        }
        Edit::Delete(f, n) => {
            let i = at(*f);
            let end = (i + n).min(bytes.len());
            bytes.drain(i..end);
        }
        Edit::U32(f, v) => {
            // Aligned to 4 like GLB fields.
            let i = at(*f) / 4 * 4;
            if i + 4 <= bytes.len() {
                bytes[i..i + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
        Edit::Truncate(f) => {
            let i = at(*f);
            bytes.truncate(i);
        }
    }
}

/// `bytes` with `edits` applied in order.
fn mutated(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        apply(&mut bytes, e);
    }
    bytes
}

fn check(bytes: &[u8], format: MeshFormat, dir: &Path) -> Result<(), TestCaseError> {
    match parse_mesh(bytes, format, dir) {
        Err(e @ MeshError::ParserPanic { .. }) => Err(TestCaseError::fail(format!(
            "{format:?} parser panicked: {e}\non {:?}",
            String::from_utf8_lossy(bytes)
        ))),
        Err(e) => {
            prop_assert!(!e.to_string().is_empty());
            Ok(())
        }
        Ok(mesh) => {
            // Whatever loads is the scene loader's to filter; nothing to check but size.
            prop_assert!(mesh.triangles.len() < 1 << 20);
            Ok(())
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 768,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_obj_never_panics(edits in prop::collection::vec(edit(), 1..5)) {
        let dir = tempfile::tempdir().unwrap();
        common::write(dir.path(), "m.mtl", "newmtl a\nKd 0.2 0.4 0.6\n");
        check(&mutated(OBJ.as_bytes().to_vec(), &edits), MeshFormat::Obj, dir.path())?;
    }

    #[test]
    fn mutated_gltf_never_panics(edits in prop::collection::vec(edit(), 1..5)) {
        let dir = tempfile::tempdir().unwrap();
        check(&mutated(gltf_json().into_bytes(), &edits), MeshFormat::Gltf, dir.path())?;
    }

    #[test]
    fn mutated_glb_never_panics(edits in prop::collection::vec(edit(), 1..5)) {
        let dir = tempfile::tempdir().unwrap();
        check(&mutated(glb(), &edits), MeshFormat::Glb, dir.path())?;
    }
}

#[test]
fn the_unmutated_meshes_load() {
    let dir = tempfile::tempdir().unwrap();
    common::write(dir.path(), "m.mtl", "newmtl a\nKd 0.2 0.4 0.6\n");
    let obj = parse_mesh(OBJ.as_bytes(), MeshFormat::Obj, dir.path()).unwrap();
    assert_eq!(obj.triangles.len(), 3);
    let gltf = parse_mesh(gltf_json().as_bytes(), MeshFormat::Gltf, dir.path()).unwrap();
    assert_eq!(gltf.triangles.len(), 2);
    let glb = parse_mesh(&glb(), MeshFormat::Glb, dir.path()).unwrap();
    assert_eq!(glb.triangles.len(), 1);
}
