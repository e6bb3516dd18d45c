//! # oabvh-viewer
//!
//! The viewer: fly through a mesh with W-A-S-D and the mouse while the GPU traces every
//! frame through the hierarchy, and inspect how its hulls fit — normals, traversal cost,
//! boxes only, brute force, one subtree at a time. winit 0.30 for the window, egui 0.37
//! for the panel, wgpu 30 (through `oabvh-gpu`) for the tracing.

#![warn(missing_docs)]

mod app;
pub mod camera;
mod loader;
mod present;
pub mod script;
mod ui;

use oabvh::{Builder, HullKind};
use std::path::PathBuf;

pub use app::run;

/// How to start the viewer.
#[derive(Clone, Debug)]
pub struct ViewerOptions {
    /// Mesh to open (the embedded teapot when none).
    pub mesh: Option<PathBuf>,
    /// Hull kind of the first build.
    pub hull: HullKind,
    /// Builder of the first build.
    pub builder: Builder,
    /// Render this many frames (once the mesh is ready), write `screenshot`, exit.
    pub frames: Option<u32>,
    /// Where screenshots go (with `frames`: the one written at the end).
    pub screenshot: Option<PathBuf>,
    /// Scripted input (see [`script`]).
    pub script: Option<PathBuf>,
    /// Window size in logical pixels.
    pub size: (u32, u32),
    /// Traced pixels per window pixel along each axis (default 1, or 0.5 on a software
    /// adapter such as lavapipe).
    pub resolution: Option<f32>,
}

impl Default for ViewerOptions {
    fn default() -> Self {
        Self {
            mesh: None,
            hull: HullKind::Obb,
            builder: Builder::Ploc,
            frames: None,
            screenshot: None,
            script: None,
            size: (1280, 720),
            resolution: None,
        }
    }
}
