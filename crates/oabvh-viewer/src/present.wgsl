// Shows the shade pass's packed RGBA8 pixels on the window: one full-screen triangle,
// nearest-pixel scaling from the traced size to the window's.

struct Params {
    src_w: u32,
    src_h: u32,
    dst_w: u32,
    dst_h: u32,
    // 1 when the target is an sRGB format (it re-encodes, so decode first).
    srgb_target: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> pixels: array<u32>;

@vertex
fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

fn decode(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

@fragment
fn fs(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let x = min(u32(pos.x * f32(p.src_w) / f32(p.dst_w)), p.src_w - 1u);
    let y = min(u32(pos.y * f32(p.src_h) / f32(p.dst_h)), p.src_h - 1u);
    let w = pixels[y * p.src_w + x];
    var c = vec3<f32>(f32(w & 255u), f32((w >> 8u) & 255u), f32((w >> 16u) & 255u)) / 255.0;
    if (p.srgb_target != 0u) {
        c = decode(c);
    }
    return vec4<f32>(c, 1.0);
}
