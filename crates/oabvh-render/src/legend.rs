//! A colour legend drawn into the image: the heat map as a bar, its numeric scale, and
//! what it counts, in an 8×8 bitmap font (`font8x8`).

use crate::colormap::colormap_lut;
use image::{Rgba, RgbaImage};

/// What a heat map's colours mean: values 0 to `max` of `title`.
#[derive(Clone, Debug, PartialEq)]
pub struct Legend {
    /// What the colours count, e.g. "tests per ray".
    pub title: String,
    /// The value of the brightest colour.
    pub max: u32,
}

/// Where a legend lies in an image of the given size: (x, y, bar width, bar height,
/// glyph scale). The bar's left end shows 0 and its right end `max`.
pub fn legend_layout(width: u32, height: u32) -> (u32, u32, u32, u32, u32) {
    let scale = (width.min(height) / 400).clamp(1, 4);
    let bar_w = (width / 3).clamp(32.min(width), 512);
    let bar_h = 8 * scale;
    let margin = 6 * scale;
    let x = margin.min(width.saturating_sub(bar_w));
    // Title row, bar, label row, from the bottom margin up.
    let y = height.saturating_sub(margin + bar_h + 10 * scale);
    (x, y, bar_w, bar_h, scale)
}

fn glyph(c: char) -> [u8; 8] {
    let i = c as usize;
    if i < 128 {
        font8x8::legacy::BASIC_LEGACY[i]
    } else {
        font8x8::legacy::BASIC_LEGACY[b'?' as usize]
    }
}

/// Draws `text` with its top-left corner at (x, y), clipped to the image.
pub fn draw_text(img: &mut RgbaImage, x: i64, y: i64, text: &str, scale: u32, colour: [u8; 4]) {
    let s = scale as i64;
    for (k, c) in text.chars().enumerate() {
        let g = glyph(c);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 0 {
                    continue;
                }
                for dy in 0..s {
                    for dx in 0..s {
                        let px = x + (k as i64 * 8 + col) * s + dx;
                        let py = y + row as i64 * s + dy;
                        if px >= 0 && py >= 0 && px < img.width() as i64 && py < img.height() as i64
                        {
                            img.put_pixel(px as u32, py as u32, Rgba(colour));
                        }
                    }
                }
            }
        }
    }
}

/// Draws the legend in the image's lower left corner on a dark panel.
pub fn draw_legend(img: &mut RgbaImage, legend: &Legend) {
    let (w, h) = img.dimensions();
    let (x, y, bar_w, bar_h, scale) = legend_layout(w, h);
    let lut = colormap_lut();
    let max_label = legend.max.to_string();
    let text_w = 8 * scale * (legend.title.len() as u32 + 1);
    let panel_w = (bar_w + 8 * scale * (max_label.len() as u32 + 2)).max(text_w);
    // Panel: title above the bar, labels below it.
    let top = y.saturating_sub(10 * scale);
    let bottom = (y + bar_h + 10 * scale).min(h);
    for py in top..bottom {
        for px in x.saturating_sub(2 * scale)..(x + panel_w).min(w) {
            img.put_pixel(px, py, Rgba([0, 0, 0, 255]));
        }
    }
    let white = [235, 235, 235, 255];
    draw_text(
        img,
        x as i64,
        top as i64 + scale as i64,
        &legend.title,
        scale,
        white,
    );
    for i in 0..bar_w.min(w - x) {
        let idx = if bar_w > 1 {
            i * 255 / (bar_w - 1)
        } else {
            255
        };
        for j in 0..bar_h {
            if y + j < h {
                img.put_pixel(x + i, y + j, Rgba(lut[idx as usize]));
            }
        }
    }
    let ly = (y + bar_h + scale) as i64;
    draw_text(img, x as i64, ly, "0", scale, white);
    let mid = (legend.max / 2).to_string();
    let mid_x = x as i64 + bar_w as i64 / 2 - (mid.len() as i64 * 8 * scale as i64) / 2;
    if legend.max >= 4 {
        draw_text(img, mid_x, ly, &mid, scale, white);
    }
    let max_x = x as i64 + bar_w as i64 - (max_label.len() as i64 * 8 * scale as i64);
    draw_text(img, max_x, ly, &max_label, scale, white);
}
