//! What tracing one pixel yields, before shading: the same layout on the CPU and the GPU.

use bytemuck::{Pod, Zeroable};
use std::time::Duration;

/// `prim` of a ray that hit nothing.
pub const MISS: u32 = u32::MAX;

/// The outcome of one pixel's ray. 32 bytes, laid out as the GPU writes it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PixelRecord {
    /// Mesh triangle hit ([`MISS`] if none); in boxes mode the nearest hull's node.
    pub prim: u32,
    /// Distance of the hit (boxes mode: of the nearest hull surface), +∞ on a miss.
    pub t: f32,
    /// Ray–hull tests.
    pub node_tests: u32,
    /// Ray–triangle tests.
    pub tri_tests: u32,
    /// Ray–hull tests made after the closest hit had been found.
    pub node_after: u32,
    /// Ray–triangle tests made after the closest hit had been found.
    pub tri_after: u32,
    /// Boxes mode: hulls the ray passes through (at the chosen depth).
    pub hulls: u32,
    /// Boxes mode: the box axis (0, 1, 2) of the nearest hull surface.
    pub face: u32,
}

impl PixelRecord {
    /// A ray that found nothing and did no work.
    pub const EMPTY: PixelRecord = PixelRecord {
        prim: MISS,
        t: f32::INFINITY,
        node_tests: 0,
        tri_tests: 0,
        node_after: 0,
        tri_after: 0,
        hulls: 0,
        face: 0,
    };
}

/// Timing and work of one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Time spent tracing (no building, no shading, no file output).
    pub elapsed: Duration,
    /// Rays traced.
    pub rays: u64,
    /// Ray–hull tests in all.
    pub node_tests: u64,
    /// Ray–triangle tests in all.
    pub tri_tests: u64,
}

impl FrameStats {
    /// Millions of rays per second.
    pub fn mrays_per_s(&self) -> f64 {
        self.rays as f64 / self.elapsed.as_secs_f64().max(1e-9) / 1e6
    }

    /// Node plus triangle tests per ray.
    pub fn tests_per_ray(&self) -> f64 {
        (self.node_tests + self.tri_tests) as f64 / self.rays.max(1) as f64
    }
}

/// A traced image: one record per pixel, row by row from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels' records.
    pub records: Vec<PixelRecord>,
    /// What it cost.
    pub stats: FrameStats,
}

impl Frame {
    /// A frame from records, summing their work.
    pub fn from_records(
        width: u32,
        height: u32,
        records: Vec<PixelRecord>,
        elapsed: Duration,
    ) -> Self {
        let stats = FrameStats {
            elapsed,
            rays: records.len() as u64,
            node_tests: records.iter().map(|r| r.node_tests as u64).sum(),
            tri_tests: records.iter().map(|r| r.tri_tests as u64).sum(),
        };
        Self {
            width,
            height,
            records,
            stats,
        }
    }

    /// The record of pixel (x, y).
    pub fn at(&self, x: u32, y: u32) -> &PixelRecord {
        &self.records[(y * self.width + x) as usize]
    }
}
