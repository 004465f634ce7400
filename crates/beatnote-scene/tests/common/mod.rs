//! Fixture builders shared by the integration tests: a valid base scene, and glTF
//! buffers/documents (JSON, embedded base64, GLB) written by hand so every byte is known.

#![allow(dead_code)]

use std::path::Path;

/// A valid scene without meshes. Line numbers matter: tests assert on them.
pub const BASE: &str = r#"version = 1
seed = 7

[camera]
position_m = [0.0, 0.0, 0.0]
look_at_m = [0.0, 0.0, -1.0]
fov_deg = 40.0
resolution = [64, 48]
spp = 1
sampling = "center"

[[light]]
type = "point"
power_w = 1.0

[film]
bin_width_opl_m = 1e-3
temporal_bins = 256

[sensor]
type = "homodyne"
waveform = "sine"
frequencies_hz = [30e6]
"#;

/// `BASE` with `from` (which must occur exactly once) replaced by `to`.
pub fn base_with(from: &str, to: &str) -> String {
    assert_eq!(
        BASE.matches(from).count(),
        1,
        "`{from}` must occur once in BASE"
    );
    BASE.replace(from, to)
}

/// The message of the error `text` must give, parsed as `scene.toml` in `dir`.
pub fn scene_error_in(dir: &Path, text: &str) -> String {
    beatnote_scene::parse_scene_str(text, dir, "scene.toml")
        .expect_err("the scene must not parse")
        .to_string()
}

pub fn write(dir: &Path, name: &str, contents: impl AsRef<[u8]>) {
    std::fs::write(dir.join(name), contents).unwrap();
}

pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = u32::from_be_bytes([0, b[0], b[1], b[2]]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// One glTF buffer with its views and accessors.
#[derive(Default)]
pub struct Bin {
    pub bytes: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
}

impl Bin {
    fn view(&mut self, data: &[u8]) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        self.views.push(format!(
            r#"{{"buffer":0,"byteOffset":{},"byteLength":{}}}"#,
            self.bytes.len(),
            data.len()
        ));
        self.bytes.extend_from_slice(data);
        self.views.len() - 1
    }

    /// A float VEC3 POSITION accessor (with the min/max the spec requires); its index.
    pub fn positions(&mut self, p: &[[f32; 3]]) -> usize {
        let data: Vec<u8> = p.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&data);
        let bound = |f: fn(f32, f32) -> f32, init: f32| {
            let mut b = [init; 3];
            for v in p {
                for k in 0..3 {
                    b[k] = f(b[k], v[k]);
                }
            }
            format!("[{},{},{}]", b[0], b[1], b[2])
        };
        self.accessors.push(format!(
            r#"{{"bufferView":{view},"componentType":5126,"count":{},"type":"VEC3","min":{},"max":{}}}"#,
            p.len(),
            bound(f32::min, f32::INFINITY),
            bound(f32::max, f32::NEG_INFINITY)
        ));
        self.accessors.len() - 1
    }

    /// An unsigned-short SCALAR index accessor; its index.
    pub fn indices(&mut self, i: &[u16]) -> usize {
        let data: Vec<u8> = i.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&data);
        self.accessors.push(format!(
            r#"{{"bufferView":{view},"componentType":5123,"count":{},"type":"SCALAR"}}"#,
            i.len()
        ));
        self.accessors.len() - 1
    }

    /// A complete glTF JSON document: `rest` supplies meshes, nodes, scenes, ... (no
    /// leading comma); `uri` is the buffer's URI (`None` for a GLB's BIN chunk).
    pub fn json(&self, uri: Option<&str>, rest: &str) -> String {
        let uri = uri.map_or(String::new(), |u| format!(r#","uri":"{u}""#));
        format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":{}{uri}}}],"bufferViews":[{}],"accessors":[{}],{rest}}}"#,
            self.bytes.len(),
            self.views.join(","),
            self.accessors.join(",")
        )
    }

    /// The buffer as a `data:` URI, for a self-contained `.gltf`.
    pub fn data_uri(&self) -> String {
        format!(
            "data:application/octet-stream;base64,{}",
            base64(&self.bytes)
        )
    }

    /// A binary glTF: header, JSON chunk (space padded), BIN chunk (zero padded).
    pub fn glb(&self, json: &str) -> Vec<u8> {
        let mut json = json.as_bytes().to_vec();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bytes.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }
}

/// The unit right triangle in the XY plane, indexed.
pub fn unit_triangle(bin: &mut Bin) -> (usize, usize) {
    let p = bin.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let i = bin.indices(&[0, 1, 2]);
    (p, i)
}
