//! A minimal glTF 2.0 binary (.glb) writer and the reader of its `asset` block.
//!
//! One buffer; per part one mesh with one indexed triangle primitive (POSITION as FLOAT
//! VEC3 with exact min/max, UNSIGNED_INT indices) and one node named after the part; one
//! material (grey Lambertian-ish: baseColorFactor = albedo, metallic 0, roughness 1).
//! The JSON is serialised from structs, so field order, and thus the bytes, are fixed.

use anyhow::{Context, Result, bail};
use serde::Serialize;

use crate::mesh::Mesh;

const MAGIC: u32 = 0x4654_6C67; // "glTF"
const CHUNK_JSON: u32 = 0x4E4F_534A; // "JSON"
const CHUNK_BIN: u32 = 0x004E_4942; // "BIN\0"
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const TRIANGLES: u32 = 4;

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct Root<'a> {
    asset: Asset<'a>,
    scene: u32,
    scenes: Vec<SceneJ>,
    nodes: Vec<Node<'a>>,
    meshes: Vec<MeshJ<'a>>,
    materials: Vec<Material<'a>>,
    accessors: Vec<Accessor>,
    buffer_views: Vec<BufferView>,
    buffers: Vec<Buffer>,
}

#[derive(Serialize)]
struct Asset<'a> {
    version: &'static str,
    generator: &'a str,
    /// The generator's parameters: what `ensure` compares to decide a file is current.
    extras: &'a serde_json::Value,
}

#[derive(Serialize)]
struct SceneJ {
    nodes: Vec<u32>,
}

#[derive(Serialize)]
struct Node<'a> {
    name: &'a str,
    mesh: u32,
}

#[derive(Serialize)]
struct MeshJ<'a> {
    name: &'a str,
    primitives: Vec<Primitive>,
}

#[derive(Serialize)]
struct Primitive {
    attributes: Attributes,
    indices: u32,
    material: u32,
    mode: u32,
}

#[derive(Serialize)]
struct Attributes {
    #[serde(rename = "POSITION")]
    position: u32,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct Material<'a> {
    name: &'a str,
    pbr_metallic_roughness: Pbr,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct Pbr {
    base_color_factor: [f32; 4],
    metallic_factor: f32,
    roughness_factor: f32,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct Accessor {
    buffer_view: u32,
    component_type: u32,
    count: u32,
    #[serde(rename = "type")]
    kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    min: Option<[f32; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max: Option<[f32; 3]>,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct BufferView {
    buffer: u32,
    byte_offset: u32,
    byte_length: u32,
    target: u32,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct Buffer {
    byte_length: u32,
}

/// The file's bytes. `generator` goes to `asset.generator`, `extras` to `asset.extras`.
pub fn glb_bytes(
    parts: &[&Mesh],
    material_name: &str,
    albedo: f32,
    generator: &str,
    extras: &serde_json::Value,
) -> Result<Vec<u8>> {
    let mut buffer = BinBuffer::default();
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    for (index, part) in parts.iter().enumerate() {
        let positions = checked_positions(part)?;
        buffer.push_positions(&positions);
        buffer.push_indices(&part.triangles);
        meshes.push(MeshJ {
            name: &part.name,
            primitives: vec![Primitive {
                attributes: Attributes {
                    position: 2 * index as u32,
                },
                indices: 2 * index as u32 + 1,
                material: 0,
                mode: TRIANGLES,
            }],
        });
        nodes.push(Node {
            name: &part.name,
            mesh: index as u32,
        });
    }
    let root = Root {
        asset: Asset {
            version: "2.0",
            generator,
            extras,
        },
        scene: 0,
        scenes: vec![SceneJ {
            nodes: (0..parts.len() as u32).collect(),
        }],
        nodes,
        meshes,
        materials: vec![Material {
            name: material_name,
            pbr_metallic_roughness: Pbr {
                base_color_factor: [albedo, albedo, albedo, 1.0],
                metallic_factor: 0.0,
                roughness_factor: 1.0,
            },
        }],
        accessors: buffer.accessors,
        buffer_views: buffer.views,
        buffers: vec![Buffer {
            byte_length: buffer.bin.len() as u32,
        }],
    };
    Ok(container(serde_json::to_vec(&root)?, buffer.bin))
}

/// A part's positions as written (f32), after checking that it has vertices and
/// triangles, every position is finite and every index names a vertex.
fn checked_positions(part: &Mesh) -> Result<Vec<[f32; 3]>> {
    if part.positions.is_empty() || part.triangles.is_empty() {
        bail!("part `{}` is empty", part.name);
    }
    let positions = part.positions_f32();
    if positions.iter().flatten().any(|c| !c.is_finite()) {
        bail!("part `{}` has a non-finite position", part.name);
    }
    let nv = positions.len() as u32;
    if let Some(bad) = part.triangles.iter().flatten().find(|&&i| i >= nv) {
        bail!(
            "part `{}`: index {bad} out of range ({nv} vertices)",
            part.name
        );
    }
    Ok(positions)
}

/// The binary chunk as it fills, with a view and an accessor for each array in it.
#[derive(Default)]
struct BinBuffer {
    bin: Vec<u8>,
    views: Vec<BufferView>,
    accessors: Vec<Accessor>,
}

impl BinBuffer {
    /// Appends `positions` (FLOAT VEC3, with their exact min and max).
    fn push_positions(&mut self, positions: &[[f32; 3]]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        let offset = self.bin.len() as u32;
        for p in positions {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
                self.bin.extend_from_slice(&p[a].to_le_bytes());
            }
        }
        self.push_view(offset, ARRAY_BUFFER);
        self.accessors.push(Accessor {
            buffer_view: self.views.len() as u32 - 1,
            component_type: FLOAT,
            count: positions.len() as u32,
            kind: "VEC3",
            min: Some(lo),
            max: Some(hi),
        });
    }

    /// Appends the triangles' indices (UNSIGNED_INT SCALAR).
    fn push_indices(&mut self, triangles: &[[u32; 3]]) {
        let offset = self.bin.len() as u32;
        for i in triangles.iter().flatten() {
            self.bin.extend_from_slice(&i.to_le_bytes());
        }
        self.push_view(offset, ELEMENT_ARRAY_BUFFER);
        self.accessors.push(Accessor {
            buffer_view: self.views.len() as u32 - 1,
            component_type: UNSIGNED_INT,
            count: 3 * triangles.len() as u32,
            kind: "SCALAR",
            min: None,
            max: None,
        });
    }

    /// A view of the bytes from `offset` to the end.
    fn push_view(&mut self, offset: u32, target: u32) {
        self.views.push(BufferView {
            buffer: 0,
            byte_offset: offset,
            byte_length: self.bin.len() as u32 - offset,
            target,
        });
    }
}

/// The .glb container: the header, the JSON chunk (padded with spaces) and the binary
/// chunk (padded with zeros).
fn container(mut json: Vec<u8>, mut bin: Vec<u8>) -> Vec<u8> {
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    for word in [MAGIC, 2, total as u32, json.len() as u32, CHUNK_JSON] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    out.extend_from_slice(&json);
    for word in [bin.len() as u32, CHUNK_BIN] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    out.extend_from_slice(&bin);
    out
}

/// `asset.extras` of a .glb file (`Null` when absent).
pub fn read_asset_extras(bytes: &[u8]) -> Result<serde_json::Value> {
    let word = |at: usize| -> Result<u32> {
        let b = bytes.get(at..at + 4).context("truncated .glb")?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    if word(0)? != MAGIC || word(4)? != 2 {
        bail!("not a glTF 2.0 binary file");
    }
    let len = word(12)? as usize;
    if word(16)? != CHUNK_JSON {
        bail!("first chunk is not JSON");
    }
    let json = bytes.get(20..20 + len).context("truncated JSON chunk")?;
    let root: serde_json::Value = serde_json::from_slice(json)?;
    Ok(root["asset"]["extras"].clone())
}
