//! The GPU strategy's BVH ([`crate::Strategy::Gpu`]): obvhs's compressed wide BVH
//! (CWBVH: eight children a node, their boxes quantised to a byte a plane; Ylitie,
//! Karras & Laine, HPG 2017) in one storage buffer, and its triangles in leaf order in
//! another, traversed one ray per invocation by `traverse_wide` in
//! shaders/shared/geometry.wgsl. On a GPU with caches in front of storage buffers an
//! 80-byte node decides eight children at once, where a BVH2 step decides two; nothing
//! depends on the subgroup size.
//!
//! Same answers as the CPU twin (`beatnote_bvh::SceneBvh`): the triangles are the twin's
//! (same f32 vertices, the same `cross(v1 − v0, v2 − v0)`), keyed by their index in the
//! twin's order, and the traversal keeps the tie rule and the culling margin of the
//! BVH2 traversal, so the visiting order cannot change which triangle wins. The
//! quantised boxes hold the exact ones (obvhs rounds outwards); the shader widens them
//! by a slack that covers the rounding of quantising and decoding.

use std::time::Duration;

use beatnote_bvh::{GpuTriangle, SceneBvh};
use obvhs::{
    BvhBuildParams,
    cwbvh::{CwBvh, builder::build_cwbvh_from_tris},
    triangle::Triangle,
};

use crate::geometry::record_triangle;
use crate::{GpuContext, GpuError};

/// Entries of the shader's node-group stack: `WIDE_STACK_SIZE` in shaders/shared/wide.wgsl
/// (checked by the `layout` tests). (A group is pushed at most once a level: the tree's
/// depth bounds the stack.)
pub const WIDE_STACK_SIZE: usize = 32;

/// Words of a node on the device (obvhs's `CwBvhNode`, 80 bytes, as five texels).
pub const NODE_WORDS: usize = 20;
/// Words of a triangle on the device: v0, v1, v2 with cross(v1 − v0, v2 − v0) in their
/// fourth words, then (tie key, material, source index, 0).
pub const TRIANGLE_WORDS: usize = 16;

/// The wide BVH as the shader reads it.
#[derive(Clone, Debug, Default)]
pub struct WideBvh {
    pub nodes: Vec<[u32; NODE_WORDS]>,
    pub triangles: Vec<[u32; TRIANGLE_WORDS]>,
    /// Levels of nodes on the deepest path (the stack holds at most one group a level).
    pub depth: usize,
}

/// Builds the wide BVH over `bvh`'s triangles (in the twin's order, so that a leaf's
/// primitive index is the tie key).
pub fn wide_bvh(bvh: &SceneBvh) -> WideBvh {
    if bvh.triangles.is_empty() {
        return WideBvh::default();
    }
    let tris: Vec<Triangle> = bvh
        .triangles
        .iter()
        .map(|t| Triangle {
            v0: t.v0.into(),
            v1: t.v1.into(),
            v2: t.v2.into(),
        })
        .collect();
    // Spatial splits off: every triangle in exactly one leaf (obvhs's medium build;
    // leaves of up to 3 triangles).
    let params = BvhBuildParams {
        pre_split: false,
        ..BvhBuildParams::medium_build()
    };
    let cw = build_cwbvh_from_tris(&tris, params, &mut Duration::default());
    let nodes = cw
        .nodes
        .iter()
        .map(|n| bytemuck::cast::<_, [u32; NODE_WORDS]>(*n))
        .collect();
    let triangles = cw
        .primitive_indices
        .iter()
        .map(|&key| {
            // The records' triangle (the same bits as the CPU twin's), then its keys.
            let tested: [u32; 12] = bytemuck::cast(record_triangle(bvh, key));
            let t = &bvh.triangles[key as usize];
            let mut words = [0; TRIANGLE_WORDS];
            words[..12].copy_from_slice(&tested);
            words[12..15].copy_from_slice(&[key, t.material, t.source_index]);
            words
        })
        .collect();
    WideBvh {
        depth: depth(&cw),
        nodes,
        triangles,
    }
}

/// Levels of inner nodes on the deepest path from the root.
fn depth(cw: &CwBvh) -> usize {
    let mut deepest = 0;
    let mut todo = vec![(0usize, 1usize)];
    while let Some((i, d)) = todo.pop() {
        deepest = deepest.max(d);
        let node = &cw.nodes[i];
        let mut inner = 0;
        for slot in 0..8 {
            if node.imask & (1 << slot) != 0 {
                todo.push((node.child_base_idx as usize + inner, d + 1));
                inner += 1;
            }
        }
    }
    deepest
}

/// The wide BVH on the device, bound by the GPU strategy's builds of the stages that
/// traverse (after their other bindings: the CPU-adapter builds declare the two
/// bindings but never use them, so their layouts end before).
#[derive(Clone)]
pub(crate) struct WideGeometry {
    pub nodes: wgpu::Buffer,
    pub triangles: wgpu::Buffer,
    node_count: u32,
    pub bytes: u64,
    /// Taken from the device's [`WideMemo`], not built for this stage.
    pub reused: bool,
}

/// The wide BVH a device built last, with the triangles it was built from: a render of
/// the same triangles (the bench's sweep, a Python session, the figures, a shard after
/// another) reuses it instead of building and uploading it again. One entry: a device
/// holds at most one scene's wide BVH it is not rendering.
#[derive(Default)]
pub(crate) struct WideMemo {
    entry: Option<(Vec<GpuTriangle>, WideGeometry)>,
}

impl WideMemo {
    /// The kept wide BVH if it was built from exactly `triangles` (bit for bit).
    fn get(&self, triangles: &[GpuTriangle]) -> Option<WideGeometry> {
        let (kept, geometry) = self.entry.as_ref()?;
        let same = bytemuck::cast_slice::<GpuTriangle, u8>(kept)
            == bytemuck::cast_slice::<GpuTriangle, u8>(triangles);
        same.then(|| WideGeometry {
            reused: true,
            ..geometry.clone()
        })
    }
}

impl WideGeometry {
    /// `bvh`'s wide BVH when `used` (the GPU strategy), else None: the device's kept one
    /// when it was built from the same triangles ([`WideMemo`]), else built and kept.
    pub fn for_stage(
        ctx: &GpuContext,
        bvh: &SceneBvh,
        used: bool,
    ) -> Result<Option<Self>, GpuError> {
        if !used {
            return Ok(None);
        }
        let mut memo = ctx.wide_built.lock().expect("wide BVH memo");
        if let Some(kept) = memo.get(&bvh.triangles) {
            return Ok(Some(kept));
        }
        // Another scene: free the kept one's device memory before building this one.
        memo.entry = None;
        let geometry = Self::build(ctx, bvh)?;
        memo.entry = Some((bvh.triangles.clone(), geometry.clone()));
        Ok(Some(geometry))
    }

    fn build(ctx: &GpuContext, bvh: &SceneBvh) -> Result<Self, GpuError> {
        let wide = wide_bvh(bvh);
        if wide.depth > WIDE_STACK_SIZE {
            return Err(GpuError::TooLarge(format!(
                "the scene's wide BVH is {} levels deep and the GPU strategy's stack holds {WIDE_STACK_SIZE}: \
                 simplify or split its densest mesh, or use the CPU-adapter strategy (--strategy cpu-adapter)",
                wide.depth
            )));
        }
        let bytes = (wide.triangles.len() * TRIANGLE_WORDS * 4)
            .max(wide.nodes.len() * NODE_WORDS * 4) as u64;
        if bytes > ctx.max_binding_bytes() {
            return Err(GpuError::TooLarge(format!(
                "the scene's {} triangles need {} MiB of storage and the device binds at most {} MiB",
                wide.triangles.len(),
                bytes >> 20,
                ctx.max_binding_bytes() >> 20
            )));
        }
        let nodes = crate::passes::storage(ctx, "wide_nodes", &wide.nodes, 1);
        let triangles = crate::passes::storage(ctx, "wide_triangles", &wide.triangles, 1);
        Ok(Self {
            bytes: nodes.size() + triangles.size(),
            nodes,
            triangles,
            node_count: wide.nodes.len() as u32,
            reused: false,
        })
    }
}

/// The shader's `scene_node_count()`: the wide BVH's nodes when the stage traverses it,
/// else the BVH2 records' (0 for an empty scene).
pub(crate) fn scene_node_count(
    records: &crate::geometry::GeometryRecords,
    wide: Option<&WideGeometry>,
) -> u32 {
    wide.map_or(records.records, |w| w.node_count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn grid(n: usize) -> Vec<[Vec3; 3]> {
        beatnote_transport::test_scenes::height_field(n, |i, j| ((i + 2 * j) % 3) as f32 * 0.1)
    }

    #[test]
    fn every_triangle_is_in_exactly_one_leaf_keyed_by_its_twin_index() {
        for tris in [grid(1)[..1].to_vec(), grid(1), grid(9)] {
            let bvh = SceneBvh::build(&tris, &vec![3; tris.len()]).unwrap();
            let wide = wide_bvh(&bvh);
            let mut keys: Vec<u32> = wide.triangles.iter().map(|t| t[12]).collect();
            keys.sort_unstable();
            assert_eq!(keys, (0..bvh.triangles.len() as u32).collect::<Vec<_>>());
            for t in &wide.triangles {
                let twin = &bvh.triangles[t[12] as usize];
                assert_eq!(t[0], twin.v0[0].to_bits());
                assert_eq!(t[10], twin.v2[2].to_bits());
                assert_eq!((t[13], t[14]), (3, twin.source_index));
            }
            assert!(wide.depth >= 1 && wide.depth <= WIDE_STACK_SIZE);
        }
    }

    #[test]
    fn an_empty_scene_has_no_nodes() {
        let wide = wide_bvh(&SceneBvh::build(&[], &[]).unwrap());
        assert!(wide.nodes.is_empty() && wide.triangles.is_empty());
    }
}
