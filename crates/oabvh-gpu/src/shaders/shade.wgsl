// Records to colours, as oabvh-render's shade.rs (integer arithmetic where it can be, so
// both compute the same bytes). Writes one packed RGBA8 word per pixel.

struct Params {
    forward: vec3<f32>,
    width: u32,
    right: vec3<f32>,
    height: u32,
    up: vec3<f32>,
    mode: u32,          // 0 normals, 1 cost, 2 boxes, 3 brute
    tan_half_fov: f32,
    aspect: f32,
    metric: u32,        // 0 all, 1 nodes, 2 triangles
    climb_out: u32,
    single_depth: u32,
    scale_max: u32,
    _pad0: u32,
    _pad1: u32,
}

struct Record {
    prim: u32,
    t: f32,
    node_tests: u32,
    tri_tests: u32,
    node_after: u32,
    tri_after: u32,
    hulls: u32,
    face: u32,
}

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> records: array<Record>;
@group(0) @binding(2) var<storage, read> mesh_tris: array<f32>;
@group(0) @binding(3) var<storage, read> lut: array<u32, 256>;
@group(0) @binding(4) var<storage, read_write> pixels: array<u32>;

const MISS: u32 = 0xffffffffu;
const BACKGROUND: vec3<u32> = vec3<u32>(24u, 24u, 28u);
const RED: vec3<u32> = vec3<u32>(255u, 32u, 32u);

fn pack(c: vec3<u32>) -> u32 {
    return c.x | (c.y << 8u) | (c.z << 16u) | (255u << 24u);
}

fn unpack(w: u32) -> vec3<u32> {
    return vec3<u32>(w & 255u, (w >> 8u) & 255u, (w >> 16u) & 255u);
}

fn vertex(tri: u32, v: u32) -> vec3<f32> {
    let b = 9u * tri + 3u * v;
    return vec3<f32>(mesh_tris[b], mesh_tris[b + 1u], mesh_tris[b + 2u]);
}

fn node_colour(id: u32) -> vec3<u32> {
    var x = id + 0x9e3779b9u;
    x ^= x >> 16u;
    x *= 0x7feb352du;
    x ^= x >> 15u;
    x *= 0x846ca68bu;
    x ^= x >> 16u;
    let c = vec3<u32>(x & 255u, (x >> 8u) & 255u, (x >> 16u) & 255u);
    return vec3<u32>(64u) + c * 191u / 255u;
}

fn shade(r: Record, dir: vec3<f32>) -> vec3<u32> {
    if (P.mode == 0u || P.mode == 3u) {
        if (r.prim == MISS) { return BACKGROUND; }
        let v0 = vertex(r.prim, 0u);
        var n = cross(vertex(r.prim, 1u) - v0, vertex(r.prim, 2u) - v0);
        let len = length(n);
        n = select(vec3<f32>(0.0), n / len, len > 0.0);
        if (dot(n, dir) > 0.0) { n = -n; }
        return vec3<u32>(clamp((n * 0.5 + 0.5) * 255.0 + 0.5, vec3<f32>(0.0), vec3<f32>(255.0)));
    }
    if (P.mode == 2u && P.single_depth != 0u) {
        if (r.prim == MISS) { return BACKGROUND; }
        let shades = array<u32, 3>(256u, 208u, 160u);
        return node_colour(r.prim) * shades[min(r.face, 2u)] / 256u;
    }
    var v = r.hulls;
    var after = 0u;
    if (P.mode == 1u) {
        if (P.metric == 0u) { v = r.node_tests + r.tri_tests; after = r.node_after + r.tri_after; }
        if (P.metric == 1u) { v = r.node_tests; after = r.node_after; }
        if (P.metric == 2u) { v = r.tri_tests; after = r.tri_after; }
    }
    if (P.mode == 2u && v == 0u) { return BACKGROUND; }
    let m = max(P.scale_max, 1u);
    // (min(v, m)·255 + m/2) / m without 32-bit overflow for m up to 2^24.
    let vm = min(v, m);
    let idx = min((vm * 255u + m / 2u) / m, 255u);
    let c = unpack(lut[idx]);
    if (P.climb_out != 0u && after > 0u && v > 0u) {
        let a = min(after, v);
        return (c * (v - a) + RED * a) / v;
    }
    return c;
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= P.width || id.y >= P.height) { return; }
    let px = (2.0 * (f32(id.x) + 0.5) / f32(P.width) - 1.0) * P.tan_half_fov * P.aspect;
    let py = (1.0 - 2.0 * (f32(id.y) + 0.5) / f32(P.height)) * P.tan_half_fov;
    let d = normalize(P.forward + P.right * px + P.up * py);
    let i = id.y * P.width + id.x;
    pixels[i] = pack(shade(records[i], d));
}
