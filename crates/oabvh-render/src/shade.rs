//! From records to colours. Integer arithmetic wherever possible so that the GPU's shade
//! pass (`oabvh-gpu`) computes the same bytes.

use crate::colormap::{colormap_lut, node_colour, BACKGROUND};
use crate::legend::{draw_legend, Legend};
use crate::mode::{CostMetric, Mode, RenderOptions};
use crate::record::{Frame, PixelRecord, MISS};
use crate::scene::Scene;
use image::RgbaImage;
use oabvh::glam::Vec3;
use rayon::prelude::*;

/// The colour of the tests made after the closest hit was found (climb-out).
pub const CLIMB_OUT_RED: [u8; 4] = [255, 32, 32, 255];

/// Brightness (of 256) of a box face by the box axis it is normal to.
pub const FACE_SHADE: [u32; 3] = [256, 208, 160];

/// Everything shading needs besides the record: the mode and the colour scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadeParams {
    /// What pixels show.
    pub mode: Mode,
    /// Which tests the cost map counts.
    pub metric: CostMetric,
    /// Tint climbing-out tests red.
    pub climb_out: bool,
    /// Boxes mode shows one depth (node colours) rather than a count (heat map).
    pub single_depth: bool,
    /// The value of the brightest colour (≥ 1).
    pub scale_max: u32,
}

/// The value a heat map shows for a record.
pub fn heat_value(p: &ShadeParams, r: &PixelRecord) -> (u32, u32) {
    match p.mode {
        Mode::Boxes => (r.hulls, 0),
        _ => match p.metric {
            CostMetric::All => (r.node_tests + r.tri_tests, r.node_after + r.tri_after),
            CostMetric::Nodes => (r.node_tests, r.node_after),
            CostMetric::Triangles => (r.tri_tests, r.tri_after),
        },
    }
}

impl ShadeParams {
    /// Parameters for a traced frame: the scale is the options' fixed one or the frame's
    /// largest value.
    pub fn for_frame(opts: &RenderOptions, frame: &Frame) -> Self {
        let mut p = Self {
            mode: opts.mode,
            metric: opts.metric,
            climb_out: opts.climb_out,
            single_depth: opts.depth.is_some(),
            scale_max: 1,
        };
        p.scale_max = match opts.scale_max {
            Some(m) => (m.round() as u32).max(1),
            None => frame
                .records
                .iter()
                .map(|r| heat_value(&p, r).0)
                .max()
                .unwrap_or(0)
                .max(1),
        };
        p
    }

    /// Whether the image has a heat map and so a legend.
    pub fn has_legend(&self) -> bool {
        matches!(self.mode, Mode::Cost) || (self.mode == Mode::Boxes && !self.single_depth)
    }
}

fn mix(a: [u8; 4], b: [u8; 4], num: u32, den: u32) -> [u8; 4] {
    let f = |x: u8, y: u8| ((x as u32 * (den - num) + y as u32 * num) / den) as u8;
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), 255]
}

/// The colour of one pixel. `dir` is the pixel's ray direction and `normals` the unit
/// geometric normals by mesh triangle number.
pub fn shade_pixel(
    p: &ShadeParams,
    lut: &[[u8; 4]; 256],
    normals: &[Vec3],
    r: &PixelRecord,
    dir: Vec3,
) -> [u8; 4] {
    match p.mode {
        Mode::Normals | Mode::Brute => {
            if r.prim == MISS {
                return BACKGROUND;
            }
            let mut n = normals.get(r.prim as usize).copied().unwrap_or(Vec3::ZERO);
            if n.dot(dir) > 0.0 {
                n = -n;
            }
            let c = |x: f32| ((x * 0.5 + 0.5) * 255.0 + 0.5).clamp(0.0, 255.0) as u8;
            [c(n.x), c(n.y), c(n.z), 255]
        }
        Mode::Boxes if p.single_depth => {
            if r.prim == MISS {
                return BACKGROUND;
            }
            let c = node_colour(r.prim);
            let s = FACE_SHADE[(r.face as usize).min(2)];
            let f = |x: u8| (x as u32 * s / 256) as u8;
            [f(c[0]), f(c[1]), f(c[2]), 255]
        }
        Mode::Boxes | Mode::Cost => {
            let (v, after) = heat_value(p, r);
            if p.mode == Mode::Boxes && v == 0 {
                return BACKGROUND;
            }
            let m = p.scale_max;
            let idx = ((v.min(m) as u64 * 255 + m as u64 / 2) / m as u64) as usize;
            let c = lut[idx.min(255)];
            if p.climb_out && after > 0 && v > 0 {
                mix(c, CLIMB_OUT_RED, after.min(v), v)
            } else {
                c
            }
        }
    }
}

/// The legend of a shaded frame, if its mode has a heat map.
pub fn legend_for(p: &ShadeParams) -> Option<Legend> {
    if !p.has_legend() {
        return None;
    }
    let title = match (p.mode, p.metric) {
        (Mode::Boxes, _) => "hulls pierced",
        (_, CostMetric::All) => "node+tri tests",
        (_, CostMetric::Nodes) => "node tests",
        (_, CostMetric::Triangles) => "tri tests",
    };
    Some(Legend {
        title: title.to_string(),
        max: p.scale_max,
    })
}

/// Shades a traced frame into an image, with the legend where the mode has one.
pub fn shade(scene: &Scene, opts: &RenderOptions, frame: &Frame) -> RgbaImage {
    let p = ShadeParams::for_frame(opts, frame);
    let mut img = shade_with(scene, opts, frame, &p);
    if opts.legend {
        if let Some(l) = legend_for(&p) {
            draw_legend(&mut img, &l);
        }
    }
    img
}

/// Shades a frame with given parameters, without a legend.
pub fn shade_with(
    scene: &Scene,
    opts: &RenderOptions,
    frame: &Frame,
    p: &ShadeParams,
) -> RgbaImage {
    let lut = colormap_lut();
    let (w, h) = (frame.width, frame.height);
    let mut img = RgbaImage::new(w, h);
    img.par_chunks_mut(4 * w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for x in 0..w {
                let r = frame.at(x, y as u32);
                let dir = opts.camera.ray(x, y as u32, w, h).dir;
                let c = shade_pixel(p, &lut, &scene.normals, r, dir);
                row[4 * x as usize..4 * x as usize + 4].copy_from_slice(&c);
            }
        });
    img
}
