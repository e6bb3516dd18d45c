//! The hierarchy in GPU buffers.
//!
//! Nodes hold the hulls of themselves (children are tested by reading their own
//! entries, which sit side by side): an OBB node is 64 bytes — three vec4 with an axis and
//! one coordinate of the centre each, then the half extents and the link word — and an
//! AABB node 32 bytes — min and link, max and a spare word. The link of an inner node is
//! its first child; of a leaf, `LEAF | (count − 1) << 24 | first triangle`. Triangles are
//! 36 bytes (nine f32), once in leaf order for the traversal and once in mesh order for
//! brute force and shading; leaf-order prim ids are 4 bytes each.

use crate::context::{Gpu, GpuError};
use oabvh::glam::Vec3;
use oabvh::layout::Hulls;
use oabvh::HullKind;
use oabvh_render::Scene;
use wgpu::util::DeviceExt;

/// Bytes per OBB node on the GPU.
pub const OBB_NODE_BYTES: usize = 64;
/// Bytes per AABB node on the GPU.
pub const AABB_NODE_BYTES: usize = 32;
/// The deepest hierarchy whose traversal stack is sized to fit it; deeper ones are
/// traced with this stack and any ray that would overflow it is flagged.
pub const MAX_STACK: u32 = 256;

const LEAF: u32 = 1 << 31;

/// A scene's buffers on one device.
pub struct GpuScene {
    /// Node hulls and links.
    pub nodes: wgpu::Buffer,
    /// Leaf-order triangles.
    pub tris: wgpu::Buffer,
    /// Leaf-order mesh triangle numbers.
    pub prims: wgpu::Buffer,
    /// Mesh-order triangles.
    pub mesh_tris: wgpu::Buffer,
    /// The hull kind (selects the shader variant).
    pub hull: HullKind,
    /// Traversal stack entries the shader gets: the hierarchy's depth + 2, capped.
    pub stack_size: u32,
    /// Bytes uploaded in all.
    pub bytes: u64,
    /// Scene bounds (for the rays' padding).
    pub bounds: oabvh::Aabb,
}

fn link(n: &oabvh::layout::Node, i: usize, name: &str) -> Result<u32, GpuError> {
    if !n.is_leaf() {
        return Ok(n.first);
    }
    if n.count > 128 || n.first >= 1 << 24 {
        return Err(GpuError::TooLarge(format!(
            "{name}: leaf node {i} holds triangles {}..{} (the GPU layout allows 128 per leaf and 2^24 in all)",
            n.first,
            n.first + n.count
        )));
    }
    Ok(LEAF | (n.count - 1) << 24 | n.first)
}

fn flat(tris: &[[Vec3; 3]]) -> Vec<f32> {
    tris.iter()
        .flat_map(|t| t.iter().flat_map(|v| v.to_array()))
        .collect()
}

impl GpuScene {
    /// Uploads a scene, checking every buffer against the device's limits first; `name`
    /// (the mesh file) appears in errors.
    pub fn upload(gpu: &Gpu, scene: &Scene, name: &str) -> Result<Self, GpuError> {
        let bvh = &scene.bvh;
        let mut words: Vec<f32> = Vec::new();
        match &bvh.hulls {
            Hulls::Obb(h) => {
                words.reserve(h.len() * 16);
                for (i, (b, n)) in h.iter().zip(&bvh.nodes).enumerate() {
                    let l = f32::from_bits(link(n, i, name)?);
                    words.extend_from_slice(&[b.axes[0].x, b.axes[0].y, b.axes[0].z, b.center.x]);
                    words.extend_from_slice(&[b.axes[1].x, b.axes[1].y, b.axes[1].z, b.center.y]);
                    words.extend_from_slice(&[b.axes[2].x, b.axes[2].y, b.axes[2].z, b.center.z]);
                    words.extend_from_slice(&[b.half.x, b.half.y, b.half.z, l]);
                }
            }
            Hulls::Aabb(h) => {
                words.reserve(h.len() * 8);
                for (i, (b, n)) in h.iter().zip(&bvh.nodes).enumerate() {
                    let l = f32::from_bits(link(n, i, name)?);
                    words.extend_from_slice(&[b.min.x, b.min.y, b.min.z, l]);
                    words.extend_from_slice(&[b.max.x, b.max.y, b.max.z, 0.0]);
                }
            }
        }
        let tris = flat(&bvh.triangles);
        let mesh_tris = flat(&scene.mesh_triangles);
        let limit = gpu.storage_limit();
        let check = |what: &str, bytes: u64| {
            if bytes > limit {
                Err(GpuError::TooLarge(format!(
                    "{name}: its {what} need {bytes} bytes, more than the {limit} bytes one storage buffer may hold on {}; render it on the CPU (without --gpu)",
                    gpu.info.name
                )))
            } else {
                Ok(())
            }
        };
        check("nodes", words.len() as u64 * 4)?;
        check("triangles", tris.len() as u64 * 4)?;
        check("prim ids", bvh.prim_ids.len() as u64 * 4)?;
        let make = |label: &str, bytes: &[u8]| {
            // Empty bindings are invalid; a 16-byte stub stands in (never read).
            let stub = [0u8; 16];
            gpu.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: if bytes.is_empty() { &stub } else { bytes },
                    usage: wgpu::BufferUsages::STORAGE,
                })
        };
        let depth = scene.depths.iter().copied().max().unwrap_or(0);
        let (nodes, tris_b, prims, mesh_b) = gpu.checked("uploading the scene", || {
            (
                make("nodes", bytemuck::cast_slice(&words)),
                make("triangles", bytemuck::cast_slice(&tris)),
                make("prim ids", bytemuck::cast_slice(&bvh.prim_ids)),
                make("mesh triangles", bytemuck::cast_slice(&mesh_tris)),
            )
        })?;
        Ok(Self {
            nodes,
            tris: tris_b,
            prims,
            mesh_tris: mesh_b,
            hull: bvh.hull_kind(),
            stack_size: (depth + 2).min(MAX_STACK),
            bytes: (words.len() + tris.len() + mesh_tris.len() + bvh.prim_ids.len()) as u64 * 4,
            bounds: bvh.bounds,
        })
    }

    /// Bytes per node in this scene's layout.
    pub fn node_bytes(&self) -> usize {
        match self.hull {
            HullKind::Obb => OBB_NODE_BYTES,
            HullKind::Aabb => AABB_NODE_BYTES,
        }
    }
}
