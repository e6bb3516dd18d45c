//! Colours: a perceptual heat map (inferno, from `colorous`) as a 256-entry table the
//! GPU shares, and a stable colour per node.

/// Colour of pixels whose ray hit nothing.
pub const BACKGROUND: [u8; 4] = [24, 24, 28, 255];

/// The heat map as 256 RGBA entries, low values dark, high values bright yellow.
pub fn colormap_lut() -> [[u8; 4]; 256] {
    let mut lut = [[0u8; 4]; 256];
    for (i, e) in lut.iter_mut().enumerate() {
        let c = colorous::INFERNO.eval_rational(i, 256);
        *e = [c.r, c.g, c.b, 255];
    }
    lut
}

/// A stable, well-spread colour for node `id` (an integer hash, so the GPU computes the
/// same one): distinct boxes get distinct colours.
pub fn node_colour(id: u32) -> [u8; 4] {
    let mut x = id.wrapping_add(0x9e37_79b9);
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    // Keep every channel above 64 so shaded faces stay visible on the dark background.
    let ch = |s: u32| (64 + ((x >> s) & 0xff) * 191 / 255) as u8;
    [ch(0), ch(8), ch(16), 255]
}
