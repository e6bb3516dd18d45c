//! The visual modes (docs/design.md, "Rendering") and everything else that decides what
//! an image shows.

use crate::scene::Scene;
use oabvh::rays::Camera;
use oabvh::TraceOptions;
use std::fmt;
use std::str::FromStr;

/// What a pixel shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mode {
    /// The geometric normal of the closest hit, turned to face the viewer, as RGB.
    Normals,
    /// A heat map of the tests each ray made, with a legend.
    Cost,
    /// Only the hulls, no triangles, no early termination: how much space they fill.
    Boxes,
    /// Brute-force tracing of the first N triangles, shaded as [`Mode::Normals`].
    Brute,
}

impl Mode {
    /// All modes, in the order menus list them.
    pub const ALL: [Mode; 4] = [Mode::Normals, Mode::Cost, Mode::Boxes, Mode::Brute];

    /// The lower-case name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Normals => "normals",
            Mode::Cost => "cost",
            Mode::Boxes => "boxes",
            Mode::Brute => "brute",
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Mode::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown mode '{s}' (expected normals, cost, boxes or brute)"))
    }
}

/// Which tests the cost heat map counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum CostMetric {
    /// Node tests plus triangle tests.
    #[default]
    All,
    /// Ray–hull tests only.
    Nodes,
    /// Ray–triangle tests only.
    Triangles,
}

impl CostMetric {
    /// The lower-case name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CostMetric::All => "all",
            CostMetric::Nodes => "nodes",
            CostMetric::Triangles => "triangles",
        }
    }
}

impl FromStr for CostMetric {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "all" => Ok(CostMetric::All),
            "nodes" => Ok(CostMetric::Nodes),
            "triangles" | "tris" => Ok(CostMetric::Triangles),
            _ => Err(format!(
                "unknown cost metric '{s}' (expected all, nodes or triangles)"
            )),
        }
    }
}

/// Everything that decides an image besides the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// The pinhole camera.
    pub camera: Camera,
    /// What pixels show.
    pub mode: Mode,
    /// Which tests the cost map counts.
    pub metric: CostMetric,
    /// Cost mode: tint the tests made after the closest hit was found red.
    pub climb_out: bool,
    /// Boxes mode: show only hulls this many levels below the traced root.
    pub depth: Option<u32>,
    /// Brute mode: how many triangles (the first N in mesh order).
    pub brute_triangles: u32,
    /// Subtree root and push-to-origin phase.
    pub trace: TraceOptions,
    /// Fixed top of the colour scale (default: the image's largest value).
    pub scale_max: Option<f32>,
    /// Draw the colour legend into cost and boxes images.
    pub legend: bool,
}

impl RenderOptions {
    /// Defaults for a scene: the standard `primary` camera, all triangles for brute force,
    /// the whole hierarchy, legend on.
    pub fn new(scene: &Scene, width: u32, height: u32, mode: Mode) -> Self {
        Self {
            width,
            height,
            camera: Camera::primary(&scene.bvh.bounds),
            mode,
            metric: CostMetric::All,
            climb_out: false,
            depth: None,
            brute_triangles: scene.mesh_triangles.len() as u32,
            trace: TraceOptions::default(),
            scale_max: None,
            legend: true,
        }
    }

    /// Checks the options against the scene: a sane size, a root that exists, a triangle
    /// count within the mesh.
    pub fn check(&self, scene: &Scene) -> Result<(), crate::RenderError> {
        let err = |m: String| Err(crate::RenderError(m));
        if self.width == 0 || self.height == 0 || self.width > 16384 || self.height > 16384 {
            return err(format!(
                "image size {}x{} is outside 1..=16384",
                self.width, self.height
            ));
        }
        let nodes = scene.bvh.nodes.len();
        if self.trace.root as usize >= nodes {
            return err(format!(
                "root node {} does not exist (the hierarchy has nodes 0..{})",
                self.trace.root,
                nodes.saturating_sub(1)
            ));
        }
        if !(self.camera.vfov_degrees > 0.0 && self.camera.vfov_degrees < 180.0) {
            return err(format!(
                "field of view {}° is outside (0, 180)",
                self.camera.vfov_degrees
            ));
        }
        if self.camera.eye == self.camera.target || !self.camera.eye.is_finite() {
            return err("the camera's eye and target must differ and be finite".into());
        }
        Ok(())
    }
}
