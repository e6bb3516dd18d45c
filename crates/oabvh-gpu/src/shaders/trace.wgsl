// One thread per pixel: the ray of the pixel through the hierarchy (or, in brute mode,
// through the first N triangles), written as a 32-byte record that the host (or the
// shade pass) turns into a colour. The same traversal as oabvh's `traverse.rs`: optional
// push-to-origin descent, ordered stack, conservative AABB/OBB slab tests, watertight
// triangle test, ties broken towards the smaller triangle number.
//
// STACK_SIZE is substituted by the host with the hierarchy's depth + 2, so the stack
// cannot overflow; hierarchies deeper than the cap are still traced, and a push that
// would overflow stops the ray and flags its record (`face` = OVERFLOW) instead.

const STACK_SIZE: u32 = {{STACK_SIZE}}u;
const MISS: u32 = 0xffffffffu;
const OVERFLOW: u32 = 0x80000000u;
const LEAF: u32 = 0x80000000u;
const UNTESTED: u32 = 0x80000000u;
const EPS: f32 = 5.9604645e-8;

// Which hull the node buffer holds: OBB nodes are four vec4 (axis0 + centre.x,
// axis1 + centre.y, axis2 + centre.z, half extents + link), AABB nodes two (min + link,
// max + spare). Link: inner nodes the first child; leaves LEAF | (count − 1) << 24 | first.
override HULL_OBB: bool = true;

struct Params {
    eye: vec3<f32>,
    width: u32,
    forward: vec3<f32>,
    height: u32,
    right: vec3<f32>,
    mode: u32,          // 0 closest hit (normals, cost), 1 boxes, 2 brute force
    up: vec3<f32>,
    root: u32,
    scene_center: vec3<f32>,
    push_to_origin: u32,
    scene_half: vec3<f32>,
    depth: u32,         // boxes: only this level below root (0xffffffff: all)
    tan_half_fov: f32,
    aspect: f32,
    brute_count: u32,
    _pad: u32,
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
@group(0) @binding(1) var<storage, read> nodes: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> tris: array<f32>;
@group(0) @binding(3) var<storage, read> prims: array<u32>;
@group(0) @binding(4) var<storage, read> mesh_tris: array<f32>;
@group(0) @binding(5) var<storage, read_write> records: array<Record>;
// Frame totals for the viewer's figures and colour scale: node tests (low, high word),
// triangle tests (low, high), largest node+tri, node, tri and hull counts, overflowed
// rays, rays that hit. Summed per workgroup first, so only one thread in 64 touches it.
@group(0) @binding(6) var<storage, read_write> totals: array<atomic<u32>, 10>;

var<workgroup> wg: array<atomic<u32>, 8>;

struct Ray {
    o: vec3<f32>,
    d: vec3<f32>,
    inv: vec3<f32>,
    o_lo: vec3<f32>,
    o_hi: vec3<f32>,
    pad: f32,
    kx: u32,
    ky: u32,
    kz: u32,
    shear: vec3<f32>,
    tmin: f32,
}

fn make_ray(o: vec3<f32>, d: vec3<f32>) -> Ray {
    var r: Ray;
    r.o = o;
    r.d = d;
    r.inv = vec3<f32>(1.0) / d;
    r.tmin = 0.0;
    let pad = 32.0 * EPS * (dot(abs(o - P.scene_center), vec3<f32>(1.0))
        + 3.0 * dot(abs(P.scene_half), vec3<f32>(1.0)));
    r.pad = pad;
    r.o_lo = o + vec3<f32>(pad);
    r.o_hi = o - vec3<f32>(pad);
    let a = abs(d);
    var kz = 2u;
    if (a.x > a.y) {
        if (a.x > a.z) { kz = 0u; }
    } else if (a.y > a.z) {
        kz = 1u;
    }
    var kx = (kz + 1u) % 3u;
    var ky = (kx + 1u) % 3u;
    if (d[kz] < 0.0) {
        let s = kx;
        kx = ky;
        ky = s;
    }
    r.kx = kx;
    r.ky = ky;
    r.kz = kz;
    r.shear = vec3<f32>(d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]);
    return r;
}

// Compare-selects as in the library: a NaN candidate leaves the accumulator unchanged.
fn fmax_(a: f32, b: f32) -> f32 { return select(b, a, a > b); }
fn fmin_(a: f32, b: f32) -> f32 { return select(b, a, a < b); }

// Entry distance if the ray meets the slab box [lo − o_lo, hi − o_hi]·inv before tmax,
// else −1 (entry distances are never negative: they start at tmin ≥ 0).
fn slab(t0: vec3<f32>, t1: vec3<f32>, tmin: f32, tmax: f32, k: f32) -> f32 {
    // Per axis the smaller and larger, keeping a NaN in place as slab_order does.
    let sw = t1 < t0;
    let tn = select(t0, t1, sw);
    let tf = select(t1, t0, sw);
    let near = fmax_(tn.x, fmax_(tn.y, fmax_(tn.z, tmin)));
    let far = fmin_(tf.x * k, fmin_(tf.y * k, fmin_(tf.z * k, tmax)));
    return select(-1.0, near, near <= far);
}

fn node_link(i: u32) -> u32 {
    if (HULL_OBB) {
        return bitcast<u32>(nodes[4u * i + 3u].w);
    }
    return bitcast<u32>(nodes[2u * i].w);
}

fn hull_test(r: Ray, i: u32, tmax: f32) -> f32 {
    if (HULL_OBB) {
        let r0 = nodes[4u * i];
        let r1 = nodes[4u * i + 1u];
        let r2 = nodes[4u * i + 2u];
        let hh = nodes[4u * i + 3u].xyz;
        let u = r.o - vec3<f32>(r0.w, r1.w, r2.w);
        let o = vec3<f32>(dot(r0.xyz, u), dot(r1.xyz, u), dot(r2.xyz, u));
        let dl = vec3<f32>(dot(r0.xyz, r.d), dot(r1.xyz, r.d), dot(r2.xyz, r.d));
        let h = hh + vec3<f32>(r.pad);
        let inv = vec3<f32>(1.0) / dl;
        return slab((-h - o) * inv, (h - o) * inv, r.tmin, tmax, 1.0);
    }
    let mn = nodes[2u * i].xyz;
    let mx = nodes[2u * i + 1u].xyz;
    // 1 + 2γ(3): Ize's widening of the far distance.
    let k = 1.0 + 2.0 * (3.0 * EPS) / (1.0 - 3.0 * EPS);
    return slab((mn - r.o_lo) * r.inv, (mx - r.o_hi) * r.inv, r.tmin, tmax, k);
}

fn contains_origin(r: Ray, i: u32) -> bool {
    if (HULL_OBB) {
        let r0 = nodes[4u * i];
        let r1 = nodes[4u * i + 1u];
        let r2 = nodes[4u * i + 2u];
        let hh = nodes[4u * i + 3u].xyz;
        let u = r.o - vec3<f32>(r0.w, r1.w, r2.w);
        return abs(dot(r0.xyz, u)) <= hh.x && abs(dot(r1.xyz, u)) <= hh.y
            && abs(dot(r2.xyz, u)) <= hh.z;
    }
    let mn = nodes[2u * i].xyz;
    let mx = nodes[2u * i + 1u].xyz;
    return all(r.o >= mn) && all(r.o <= mx);
}

fn vertex(buf_is_mesh: bool, tri: u32, v: u32) -> vec3<f32> {
    let b = 9u * tri + 3u * v;
    if (buf_is_mesh) {
        return vec3<f32>(mesh_tris[b], mesh_tris[b + 1u], mesh_tris[b + 2u]);
    }
    return vec3<f32>(tris[b], tris[b + 1u], tris[b + 2u]);
}

// Woop, Benthin and Wald's watertight test (without the library's f64 redo of exactly
// zero edge functions); the distance if tmin < t < tmax, else −1.
fn triangle(r: Ray, v0: vec3<f32>, v1: vec3<f32>, v2: vec3<f32>, tmax: f32) -> f32 {
    let a = v0 - r.o;
    let b = v1 - r.o;
    let c = v2 - r.o;
    let s = r.shear;
    let ax = a[r.kx] - s.x * a[r.kz];
    let ay = a[r.ky] - s.y * a[r.kz];
    let bx = b[r.kx] - s.x * b[r.kz];
    let by = b[r.ky] - s.y * b[r.kz];
    let cx = c[r.kx] - s.x * c[r.kz];
    let cy = c[r.ky] - s.y * c[r.kz];
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    if ((u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0)) {
        return -1.0;
    }
    let det = u + v + w;
    if (det == 0.0) {
        return -1.0;
    }
    let t = (u * (s.z * a[r.kz]) + v * (s.z * b[r.kz]) + w * (s.z * c[r.kz])) / det;
    return select(-1.0, t, t > r.tmin && t < tmax);
}

fn next_up(x: f32) -> f32 {
    // The next f32 above a positive finite x (hit distances are positive).
    return bitcast<f32>(bitcast<u32>(x) + 1u);
}

fn closest_hit(r: Ray) -> Record {
    var rec = Record(MISS, bitcast<f32>(0x7f800000u), 0u, 0u, 0u, 0u, 0u, 0u);
    let inf = bitcast<f32>(0x7f800000u);
    var best_t = inf;
    var best_p = MISS;
    var found = false;
    var at_nodes = 0u;
    var at_tris = 0u;
    var node = P.root;
    rec.node_tests = 1u;
    if (hull_test(r, node, inf) < 0.0) {
        return rec;
    }
    var stack_n: array<u32, STACK_SIZE>;
    var stack_t: array<f32, STACK_SIZE>;
    var sp = 0u;
    if (P.push_to_origin != 0u) {
        loop {
            let link = node_link(node);
            if ((link & LEAF) != 0u) { break; }
            let a = link;
            let b = link + 1u;
            if (sp >= STACK_SIZE) { rec.face = OVERFLOW; return rec; }
            if (contains_origin(r, a)) {
                stack_n[sp] = b | UNTESTED; stack_t[sp] = -inf; sp += 1u;
                node = a;
                continue;
            }
            if (contains_origin(r, b)) {
                stack_n[sp] = a | UNTESTED; stack_t[sp] = -inf; sp += 1u;
                node = b;
                continue;
            }
            break;
        }
    }
    loop {
        let link = node_link(node);
        var descend = false;
        if ((link & LEAF) != 0u) {
            let first = link & 0x00ffffffu;
            let count = ((link >> 24u) & 0x7fu) + 1u;
            let tmax = select(inf, next_up(best_t), found);
            for (var i = first; i < first + count; i += 1u) {
                rec.tri_tests += 1u;
                let t = triangle(r, vertex(false, i, 0u), vertex(false, i, 1u),
                    vertex(false, i, 2u), tmax);
                if (t >= 0.0) {
                    let p = prims[i];
                    if (!found || t < best_t || (t == best_t && p < best_p)) {
                        best_t = t;
                        best_p = p;
                        found = true;
                        at_nodes = rec.node_tests;
                        at_tris = rec.tri_tests;
                    }
                }
            }
        } else {
            let a = link;
            let b = link + 1u;
            rec.node_tests += 2u;
            let ta = hull_test(r, a, best_t);
            let tb = hull_test(r, b, best_t);
            if (ta >= 0.0 && tb >= 0.0) {
                if (sp >= STACK_SIZE) { rec.face = OVERFLOW; break; }
                if (ta <= tb) {
                    stack_n[sp] = b; stack_t[sp] = tb; sp += 1u;
                    node = a;
                } else {
                    stack_n[sp] = a; stack_t[sp] = ta; sp += 1u;
                    node = b;
                }
                descend = true;
            } else if (ta >= 0.0) {
                node = a;
                descend = true;
            } else if (tb >= 0.0) {
                node = b;
                descend = true;
            }
        }
        if (descend) { continue; }
        var resumed = false;
        while (sp > 0u) {
            sp -= 1u;
            let e = stack_n[sp];
            if ((e & UNTESTED) != 0u) {
                let id = e & ~UNTESTED;
                rec.node_tests += 1u;
                if (hull_test(r, id, best_t) >= 0.0) {
                    node = id;
                    resumed = true;
                    break;
                }
            } else if (stack_t[sp] <= best_t) {
                node = e;
                resumed = true;
                break;
            }
        }
        if (!resumed) { break; }
    }
    if (found) {
        rec.prim = best_p;
        rec.t = best_t;
        rec.node_after = rec.node_tests - at_nodes;
        rec.tri_after = rec.tri_tests - at_tris;
    }
    return rec;
}

// Boxes mode, as oabvh-render's boxes.rs: unpadded spans, NaN slabs ignored.
struct Span {
    near: f32,
    na: u32,
    far: f32,
    fa: u32,
}

fn slab_span(o: vec3<f32>, d: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>) -> Span {
    let inv = vec3<f32>(1.0) / d;
    let t0 = (lo - o) * inv;
    let t1 = (hi - o) * inv;
    let inf = bitcast<f32>(0x7f800000u);
    var s = Span(-inf, 0u, inf, 0u);
    for (var i = 0u; i < 3u; i += 1u) {
        let a = min(t0[i], t1[i]);
        let b = max(t0[i], t1[i]);
        if (a > s.near) { s.near = a; s.na = i; }
        if (b < s.far) { s.far = b; s.fa = i; }
    }
    return s;
}

fn hull_span(r: Ray, i: u32) -> Span {
    if (HULL_OBB) {
        let r0 = nodes[4u * i];
        let r1 = nodes[4u * i + 1u];
        let r2 = nodes[4u * i + 2u];
        let h = nodes[4u * i + 3u].xyz;
        let u = r.o - vec3<f32>(r0.w, r1.w, r2.w);
        let o = vec3<f32>(dot(r0.xyz, u), dot(r1.xyz, u), dot(r2.xyz, u));
        let d = vec3<f32>(dot(r0.xyz, r.d), dot(r1.xyz, r.d), dot(r2.xyz, r.d));
        return slab_span(o, d, -h, h);
    }
    return slab_span(r.o, r.d, nodes[2u * i].xyz, nodes[2u * i + 1u].xyz);
}

fn boxes(r: Ray) -> Record {
    let inf = bitcast<f32>(0x7f800000u);
    var rec = Record(MISS, inf, 0u, 0u, 0u, 0u, 0u, 0u);
    var stack_n: array<u32, STACK_SIZE>;
    var stack_l: array<u32, STACK_SIZE>;
    var sp = 1u;
    stack_n[0] = P.root;
    stack_l[0] = 0u;
    while (sp > 0u) {
        sp -= 1u;
        let node = stack_n[sp];
        let level = stack_l[sp];
        rec.node_tests += 1u;
        let s = hull_span(r, node);
        if (!(s.near <= s.far && s.far > r.tmin)) { continue; }
        let all_levels = P.depth == 0xffffffffu;
        if (all_levels || P.depth == level) {
            rec.hulls += 1u;
            var t = s.far;
            var face = s.fa;
            if (s.near > r.tmin) { t = s.near; face = s.na; }
            if (t < rec.t || (t == rec.t && node < rec.prim)) {
                rec.t = t;
                rec.prim = node;
                rec.face = face;
            }
        }
        let link = node_link(node);
        if ((link & LEAF) == 0u && (all_levels || level < P.depth)) {
            if (sp + 2u > STACK_SIZE) { rec.face = OVERFLOW; break; }
            stack_n[sp] = link + 1u; stack_l[sp] = level + 1u;
            stack_n[sp + 1u] = link; stack_l[sp + 1u] = level + 1u;
            sp += 2u;
        }
    }
    if (rec.hulls == 0u) { rec.prim = MISS; }
    return rec;
}

fn brute(r: Ray) -> Record {
    let inf = bitcast<f32>(0x7f800000u);
    var rec = Record(MISS, inf, 0u, 0u, 0u, 0u, 0u, 0u);
    var best_t = inf;
    for (var i = 0u; i < P.brute_count; i += 1u) {
        let t = triangle(r, vertex(true, i, 0u), vertex(true, i, 1u), vertex(true, i, 2u),
            select(inf, next_up(best_t), rec.prim != MISS));
        // Triangles come in number order, so a tie never replaces the smaller number.
        if (t >= 0.0 && (rec.prim == MISS || t < best_t)) {
            best_t = t;
            rec.prim = i;
        }
    }
    rec.tri_tests = P.brute_count;
    rec.t = best_t;
    return rec;
}

fn add64(lo: u32, v: u32) {
    let old = atomicAdd(&totals[lo], v);
    if (old + v < old) {
        atomicAdd(&totals[lo + 1u], 1u);
    }
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>,
        @builtin(local_invocation_index) li: u32) {
    if (li < 8u) {
        atomicStore(&wg[li], 0u);
    }
    workgroupBarrier();
    if (id.x < P.width && id.y < P.height) {
        let px = (2.0 * (f32(id.x) + 0.5) / f32(P.width) - 1.0) * P.tan_half_fov * P.aspect;
        let py = (1.0 - 2.0 * (f32(id.y) + 0.5) / f32(P.height)) * P.tan_half_fov;
        let d = normalize(P.forward + P.right * px + P.up * py);
        let r = make_ray(P.eye, d);
        var rec: Record;
        if (P.mode == 1u) {
            rec = boxes(r);
        } else if (P.mode == 2u) {
            rec = brute(r);
        } else {
            rec = closest_hit(r);
        }
        records[id.y * P.width + id.x] = rec;
        atomicAdd(&wg[0], rec.node_tests);
        atomicAdd(&wg[1], rec.tri_tests);
        atomicMax(&wg[2], rec.node_tests + rec.tri_tests);
        atomicMax(&wg[3], rec.node_tests);
        atomicMax(&wg[4], rec.tri_tests);
        atomicMax(&wg[5], rec.hulls);
        if (P.mode != 2u && (rec.face & OVERFLOW) != 0u) {
            atomicAdd(&wg[6], 1u);
        }
        if (rec.prim != MISS) {
            atomicAdd(&wg[7], 1u);
        }
    }
    workgroupBarrier();
    if (li == 0u) {
        add64(0u, atomicLoad(&wg[0]));
        add64(2u, atomicLoad(&wg[1]));
        atomicMax(&totals[4], atomicLoad(&wg[2]));
        atomicMax(&totals[5], atomicLoad(&wg[3]));
        atomicMax(&totals[6], atomicLoad(&wg[4]));
        atomicMax(&totals[7], atomicLoad(&wg[5]));
        atomicAdd(&totals[8], atomicLoad(&wg[6]));
        atomicAdd(&totals[9], atomicLoad(&wg[7]));
    }
}
