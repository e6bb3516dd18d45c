//! Closest-hit and any-hit traversal of a [`WideBvh`]: the ray is rotated into each node's
//! frame once, its eight child boxes are slab-tested together (one AVX2 register, with
//! fused multiply-adds, where the CPU has AVX2 and FMA, else two SSE groups of four), hit
//! children are visited nearest first, anything farther than the best hit is skipped, and
//! leaves are tested four triangles at a time
//! ([`TriBlock::intersect`](super::TriBlock::intersect)).
//!
//! Conservative like the binary tests: every slab is widened by the ray's padding
//! ([`PreparedRay::padded_for`]), 32ε of the distance to the scene, which covers the
//! rounding of the scene-centred origin, of the rotation and of the slab distances
//! themselves (a few ε of that distance, either way they are computed), so a ray grazing
//! an edge is never lost.

use super::blocks::lanes_of;
use super::lanes::F4;
use super::{decode, FrameColumns, WideBvh, WideNode, GROUPS, LANES, LEAF, WIDTH};
use crate::geom::{slab_pad, Hit, PreparedRay, Ray};
use crate::traverse::{Closest, Counters, Stack};
use glam::Vec3A;
use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicU8, Ordering};

/// The identity's columns, for the axis aligned traversal (which never reads them).
const AXES: FrameColumns = [Vec3A::X, Vec3A::Y, Vec3A::Z];

/// Direction components smaller than this are replaced by it, so that 1/d is finite and
/// the slab distances are never 0·∞ = NaN; a nearly parallel ray then gets huge but
/// correctly ordered slab distances, which keeps the test conservative.
const TINY: f32 = 1e-30;

/// d with components smaller than [`TINY`] replaced by it, all lanes at once.
#[inline(always)]
fn safe_dir(d: Vec3A) -> Vec3A {
    let tiny = d.abs().cmplt(Vec3A::splat(TINY));
    Vec3A::select(tiny, Vec3A::splat(TINY), d)
}

/// 1/[`safe_dir`].
#[inline(always)]
fn safe_inv(d: Vec3A) -> Vec3A {
    Vec3A::ONE / safe_dir(d)
}

/// The ray in scene-centred coordinates, as every node's test needs it.
struct Local {
    /// Origin minus the hierarchy's origin.
    o: Vec3A,
    /// 1/d (with tiny components replaced) for the axis aligned case.
    inv: Vec3A,
    /// Each component of the origin and of the direction in all lanes.
    o_splat: [Vec3A; 3],
    d_splat: [Vec3A; 3],
    /// Slab padding.
    pad: f32,
    tmin: f32,
    /// For the fused slab test of axis aligned nodes: per axis, the byte offsets into a
    /// node's planes of the row a ray enters a box by (the lower where the direction is
    /// positive, the upper where negative) and of the one it leaves by, and their terms
    /// `(o + pad)·inv` (lower plane) or `(o − pad)·inv` (upper), so the test needs no min
    /// and max of the two distances.
    row_bytes: [[usize; 2]; 3],
    c_entry: Vec3A,
    c_exit: Vec3A,
}

/// The ray's origin and 1/direction in node `n`'s frame (the baseline's; the AVX2 path
/// rotates with fused multiply-adds). The rotation sums `c₀·x + c₁·y + c₂·z` in the order
/// of a row's dot product, so it rounds the same.
#[inline(always)]
fn in_frame<const ROTATE: bool>(cols: &FrameColumns, l: &Local) -> (Vec3A, Vec3A) {
    if ROTATE {
        let [c0, c1, c2] = *cols;
        let o = c0 * l.o_splat[0] + c1 * l.o_splat[1] + c2 * l.o_splat[2];
        let d = c0 * l.d_splat[0] + c1 * l.d_splat[1] + c2 * l.d_splat[2];
        (o, safe_inv(d))
    } else {
        (l.o, l.inv)
    }
}

/// Slab test of a node's children: a bit mask of children hit, and their entry distances.
/// With `AVX`, all eight lanes at once (only called where the CPU has AVX2); the same
/// operations in the same order, so the same answers bit for bit.
#[inline(always)]
fn test_node<const ROTATE: bool, const AVX: bool>(
    n: &WideNode,
    cols: &FrameColumns,
    l: &Local,
    tmax: f32,
) -> (u32, [f32; WIDTH]) {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        return test_node_avx::<ROTATE>(n, cols, l, tmax);
    }
    let (o, inv) = in_frame::<ROTATE>(cols, l);
    let mut mask = 0u32;
    let mut dist = [0f32; WIDTH];
    for g in 0..GROUPS {
        let mut near = F4::splat(l.tmin);
        let mut far = F4::splat(tmax);
        for a in 0..3 {
            let inv_a = F4::splat(inv[a]);
            // Slabs widened by the padding: lo − pad − o and hi + pad − o.
            let t0 = F4::load(&n.planes[a][g])
                .sub(F4::splat(o[a] + l.pad))
                .mul(inv_a);
            let t1 = F4::load(&n.planes[a + 3][g])
                .sub(F4::splat(o[a] - l.pad))
                .mul(inv_a);
            near = near.max(t0.min(t1));
            far = far.min(t0.max(t1));
        }
        mask |= near.le_mask(far) << (4 * g);
        dist[4 * g..4 * g + 4].copy_from_slice(&near.to_array());
    }
    (mask & ((1u32 << n.len) - 1), dist)
}

/// [`test_node`] on one 256-bit register of eight lanes, with fused multiply-adds: the
/// ray is rotated as `c₀·x + c₁·y + c₂·z` with two of them, and each slab distance is
/// one, `p·(1/d) − (o ± pad)·(1/d)` (the second term once per ray for axis aligned
/// hierarchies, per node for rotated ones). That rounds differently from the baseline's
/// `(p − (o ± pad))·(1/d)` — by 2ε|o ± pad| more in plane terms, well inside the padding
/// — so the two may differ on which boxes a grazing ray enters, never on the hits. For
/// axis aligned nodes the plane a ray enters by is known per ray from the direction's
/// sign, so each axis takes two minimum/maximum operations instead of four (the same
/// hits, fewer instructions). Only for rays whose `(|o|₁ + pad)/`[`TINY`] is finite (see
/// [`FMA_REACH`]).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn test_node_avx<const ROTATE: bool>(
    n: &WideNode,
    cols: &FrameColumns,
    l: &Local,
    tmax: f32,
) -> (u32, [f32; WIDTH]) {
    use std::arch::x86_64::*;
    const _: () = assert!(WIDTH == 8 && GROUPS == 2);
    // The slab distances' (o ± pad)·(1/d) terms of the two planes tested per axis: the
    // lower and upper for rotated nodes, the entry and exit plane for axis aligned ones.
    let (inv, c0, c1) = if ROTATE {
        // SAFETY: only reached from `traverse_avx`, which runs where the CPU has AVX2 and
        // FMA; the operands are registers.
        let (o, d) = unsafe {
            let [c0, c1, c2]: [__m128; 3] = cols.map(Into::into);
            let [ox, oy, oz]: [__m128; 3] = l.o_splat.map(Into::into);
            let [dx, dy, dz]: [__m128; 3] = l.d_splat.map(Into::into);
            let o = _mm_fmadd_ps(c2, oz, _mm_fmadd_ps(c1, oy, _mm_mul_ps(c0, ox)));
            let d = _mm_fmadd_ps(c2, dz, _mm_fmadd_ps(c1, dy, _mm_mul_ps(c0, dx)));
            (Vec3A::from(o), Vec3A::from(d))
        };
        // (o ± pad)·(1/d) by multiplications: divisions of their own would compete with
        // 1/d for the divider's throughput.
        let d = safe_dir(d);
        let pad = Vec3A::splat(l.pad);
        let inv = Vec3A::ONE / d;
        (inv, (o + pad) * inv, (o - pad) * inv)
    } else {
        (l.inv, l.c_entry, l.c_exit)
    };
    let mut dist = [0f32; WIDTH];
    // SAFETY: as above; each plane row is eight contiguous f32 (two groups of four) at a
    // 32-byte boundary of the 64-byte aligned node (the byte offsets are rows 0–5 times a
    // row's 32 bytes, inside `planes`), and the store writes the eight floats of `dist`.
    let mask = unsafe {
        let near = _mm256_set1_ps(l.tmin);
        let far = _mm256_set1_ps(tmax);
        let (near, far) = if ROTATE {
            let (mut near, mut far) = (near, far);
            for a in 0..3 {
                let inv_a = _mm256_set1_ps(inv[a]);
                let p0 = _mm256_load_ps(n.planes[a].as_ptr().cast::<f32>());
                let p1 = _mm256_load_ps(n.planes[a + 3].as_ptr().cast::<f32>());
                let t0 = _mm256_fmsub_ps(p0, inv_a, _mm256_set1_ps(c0[a]));
                let t1 = _mm256_fmsub_ps(p1, inv_a, _mm256_set1_ps(c1[a]));
                near = _mm256_max_ps(near, _mm256_min_ps(t0, t1));
                far = _mm256_min_ps(far, _mm256_max_ps(t0, t1));
            }
            (near, far)
        } else {
            // Each axis's entry and exit plane rows, read at the ray's byte offsets into
            // the node, written out per axis: a loop over row numbers would have them
            // rescaled at every visit, and not be unrolled once its body grows.
            let base = n.planes.as_ptr().cast::<u8>();
            let slab = |a: usize| {
                let [entry, exit] = l.row_bytes[a];
                let inv_a = _mm256_set1_ps(inv[a]);
                let p0 = _mm256_load_ps(base.add(entry).cast::<f32>());
                let p1 = _mm256_load_ps(base.add(exit).cast::<f32>());
                (
                    _mm256_fmsub_ps(p0, inv_a, _mm256_set1_ps(c0[a])),
                    _mm256_fmsub_ps(p1, inv_a, _mm256_set1_ps(c1[a])),
                )
            };
            let (x0, x1) = slab(0);
            let (y0, y1) = slab(1);
            let (z0, z1) = slab(2);
            // The entry plane's distance is the smaller (the padding, 2·pad·|1/d| between
            // the two, exceeds their rounding), so no min and max.
            (
                _mm256_max_ps(_mm256_max_ps(_mm256_max_ps(near, x0), y0), z0),
                _mm256_min_ps(_mm256_min_ps(_mm256_min_ps(far, x1), y1), z1),
            )
        };
        _mm256_storeu_ps(dist.as_mut_ptr(), near);
        _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(near, far)) as u32
    };
    // No lane mask: lanes beyond `len` hold NaN planes, and NaN reaches `near` and `far`
    // (min and max return their second operand, the slab distance, when either is NaN),
    // so the ordered comparison fails there.
    (mask, dist)
}

/// What the traversal needs of its stack. `push` gives `None` when the stack is full,
/// and the traversal then gives up (the dispatch reruns the ray with the unbounded one).
trait WideStack {
    fn new() -> Self;
    fn push(&mut self, e: (u32, f32)) -> Option<()>;
    fn pop(&mut self) -> Option<(u32, f32)>;
    /// Pushes the first `k` of eight entries given as two vectors of four
    /// `[child, distance bits]` pairs each.
    #[cfg(target_arch = "x86_64")]
    fn push8(&mut self, e: [std::arch::x86_64::__m256i; 2], k: usize) -> Option<()>;
}

/// Entries of the fixed stack. A node visit pushes at most seven (writing eight, see
/// [`WideStack::push8`]), and only children of nodes on the current path are on the
/// stack, so this covers any hierarchy up to 17 wide levels deep, and a ray rarely needs
/// a fraction of it.
const FIXED: usize = 128;

/// The fast stack: fixed size, no spill check on pop; its length lives in a register.
/// Entries are `[child, distance bits]`, a layout [`WideStack::push8`]'s vector stores
/// can rely on (a tuple's is unspecified). One uninitialised array written through a
/// pointer, because the compiler clears an array of `MaybeUninit` entries for every ray.
struct FixedStack {
    e: MaybeUninit<[[u32; 2]; FIXED]>,
    len: usize,
}

impl WideStack for FixedStack {
    #[inline(always)]
    fn new() -> Self {
        let mut s = MaybeUninit::<Self>::uninit();
        // SAFETY: `len` is written and `e` may stay uninitialised (it is a MaybeUninit).
        unsafe {
            std::ptr::addr_of_mut!((*s.as_mut_ptr()).len).write(0);
            s.assume_init()
        }
    }
    #[inline(always)]
    fn push(&mut self, e: (u32, f32)) -> Option<()> {
        if self.len == FIXED {
            return None;
        }
        // SAFETY: `len < FIXED`, so the entry lies inside the array.
        unsafe {
            self.e
                .as_mut_ptr()
                .cast::<[u32; 2]>()
                .add(self.len)
                .write([e.0, e.1.to_bits()])
        };
        self.len += 1;
        Some(())
    }
    #[inline(always)]
    fn pop(&mut self) -> Option<(u32, f32)> {
        self.len = self.len.checked_sub(1)?;
        // SAFETY: entries below the old length were written by `push`.
        let [child, t] = unsafe { self.e.as_ptr().cast::<[u32; 2]>().add(self.len).read() };
        Some((child, f32::from_bits(t)))
    }
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn push8(&mut self, e: [std::arch::x86_64::__m256i; 2], k: usize) -> Option<()> {
        use std::arch::x86_64::*;
        if self.len + 8 > FIXED {
            return None;
        }
        // SAFETY: the eight entries from `len` lie inside the array; only called from
        // the AVX2 traversal.
        unsafe {
            let p = self
                .e
                .as_mut_ptr()
                .cast::<[u32; 2]>()
                .add(self.len)
                .cast::<__m256i>();
            _mm256_storeu_si256(p, e[0]);
            _mm256_storeu_si256(p.add(1), e[1]);
        }
        self.len += k;
        Some(())
    }
}

/// The unbounded stack, for the rare ray that fills the fixed one.
impl WideStack for Stack {
    #[inline(always)]
    fn new() -> Self {
        Stack::new()
    }
    #[inline(always)]
    fn push(&mut self, e: (u32, f32)) -> Option<()> {
        Stack::push(self, e);
        Some(())
    }
    #[inline(always)]
    fn pop(&mut self) -> Option<(u32, f32)> {
        Stack::pop(self)
    }
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn push8(&mut self, e: [std::arch::x86_64::__m256i; 2], k: usize) -> Option<()> {
        // SAFETY: two 32-byte vectors are 64 bytes, eight [child, distance bits] pairs,
        // and every bit pattern is a valid u32.
        let all: [[u32; 2]; 8] = unsafe { std::mem::transmute(e) };
        for &[child, t] in &all[..k] {
            Stack::push(self, (child, f32::from_bits(t)));
        }
        Some(())
    }
}

/// The order in which a node's hit children are visited: by ascending key, the entry
/// distance's bits as an integer (which orders non-negative floats) without the lowest
/// three (so that eight lanes can carry their lane number in them) and kept above
/// `i32::MIN` (which −0.0 would reach); ties go to the lower lane. Only the order
/// depends on it: the distances pushed are exact (so negative entry distances, possible
/// with `tmin < 0`, may be visited out of order, which costs time, never a hit).
#[inline(always)]
fn visit_key(near: f32, lane: usize) -> i32 {
    ((near.to_bits() as i32) & !7).max(i32::MIN + 8) | lane as i32
}

/// [`visit_key`]'s order of a node's hit children with AVX2 and no data-dependent branch:
/// the keys (missed lanes get `i32::MIN`) sorted in descending order by a 19-comparator
/// network (Knuth's for eight), and the nearest found apart by a horizontal minimum,
/// which is shorter and on the way to the next node. Returns the nearest child and the
/// eight `[child, distance bits]` pairs farthest first, of which the first `k − 1` are to
/// be pushed for `k` hit children.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn order_avx(
    n: &WideNode,
    near: &[f32; WIDTH],
    mask: u32,
) -> (u32, [std::arch::x86_64::__m256i; 2]) {
    use std::arch::x86_64::*;
    // SAFETY: only reached from `traverse_avx` (AVX2); loads read the node's eight
    // references and the eight distances.
    unsafe {
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let hit = _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(mask as i32), bit), bit);
        let d = _mm256_loadu_ps(near.as_ptr());
        // The distance part is kept above i32::MIN (which -0.0 and the tiniest negative
        // distances would reach), so every hit key is above every missed one.
        let keys = _mm256_or_si256(
            _mm256_max_epi32(
                _mm256_and_si256(_mm256_castps_si256(d), _mm256_set1_epi32(!7)),
                _mm256_set1_epi32(i32::MIN + 8),
            ),
            lanes,
        );
        let keys = _mm256_blendv_epi8(_mm256_set1_epi32(i32::MIN), keys, hit);
        // The nearest: the smallest hit key, by a horizontal minimum (shorter than the
        // sort, and on the path to the next node).
        let missed_high = _mm256_blendv_epi8(_mm256_set1_epi32(i32::MAX), keys, hit);
        let m = _mm256_min_epi32(
            missed_high,
            _mm256_shuffle_epi32::<0b01_00_11_10>(missed_high),
        );
        let m = _mm256_min_epi32(m, _mm256_shuffle_epi32::<0b10_11_00_01>(m));
        let m = _mm256_min_epi32(m, _mm256_permute2x128_si256::<0x01>(m, m));
        let first = (_mm256_cvtsi256_si32(m) & 7) as usize;
        // Descending sort network; each layer: partner lanes, then max to the lower and
        // min to the higher position of each pair.
        let mut v = keys;
        macro_rules! layer {
            ($p:expr, $imm:literal) => {
                let p = $p;
                v = _mm256_blend_epi32::<$imm>(_mm256_max_epi32(v, p), _mm256_min_epi32(v, p));
            };
        }
        layer!(_mm256_shuffle_epi32::<0b01_00_11_10>(v), 0xCC);
        layer!(_mm256_permute2x128_si256::<0x01>(v, v), 0xF0);
        layer!(_mm256_shuffle_epi32::<0b10_11_00_01>(v), 0xAA);
        layer!(
            _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(0, 1, 4, 5, 2, 3, 6, 7)),
            0x30
        );
        layer!(
            _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(0, 4, 2, 6, 1, 5, 3, 7)),
            0x50
        );
        layer!(
            _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(0, 2, 1, 4, 3, 6, 5, 7)),
            0x54
        );
        let idx = _mm256_and_si256(v, _mm256_set1_epi32(7));
        let child = _mm256_permutevar8x32_epi32(_mm256_loadu_si256(n.child.as_ptr().cast()), idx);
        let dist = _mm256_permutevar8x32_epi32(_mm256_castps_si256(d), idx);
        let lo = _mm256_unpacklo_epi32(child, dist);
        let hi = _mm256_unpackhi_epi32(child, dist);
        (
            n.child[first],
            [
                _mm256_permute2x128_si256::<0x20>(lo, hi),
                _mm256_permute2x128_si256::<0x31>(lo, hi),
            ],
        )
    }
}

/// Asks the cache for the child that the first `pushed` of `entries` (the pairs
/// [`order_avx`] gives) put on top of the stack, the second nearest, which is visited
/// next after the nearest's subtree: its node (and frame, for rotated hierarchies) or its
/// first leaf block. It pays where the nodes and blocks exceed the caches and costs
/// nothing measurable where they fit (docs/levers.md).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn prefetch_pushed(
    w: &WideBvh,
    entries: [std::arch::x86_64::__m256i; 2],
    pushed: usize,
    rotate: bool,
) {
    // SAFETY: two 32-byte vectors are eight [child, distance bits] pairs, and every bit
    // pattern is a valid u32.
    let all: [[u32; 2]; WIDTH] = unsafe { std::mem::transmute(entries) };
    let c = all[pushed - 1][0];
    // Addresses are only formed (wrapping), never dereferenced: a prefetch cannot fault.
    if c & LEAF == 0 {
        let node = w.nodes.as_ptr().wrapping_add(c as usize);
        crate::memory::prefetch_bytes(node, std::mem::size_of::<WideNode>());
        if rotate {
            let frame = w.frames.as_ptr().wrapping_add(c as usize);
            crate::memory::prefetch_bytes(frame, std::mem::size_of::<FrameColumns>());
        }
    } else if let Err((first, _)) = decode(c) {
        crate::memory::prefetch_bytes(
            w.blocks.as_ptr().wrapping_add(first as usize),
            std::mem::size_of::<super::TriBlock>(),
        );
    }
}

/// Rays whose origin lies farther than this (|o − c|₁ plus the padding, c the
/// hierarchy's origin) take the baseline test: `(o ± pad)/`[`TINY`] must stay finite for
/// the fused one.
const FMA_REACH: f32 = 1e8;

/// After a test of node `n` that hit the children in `mask` (not empty) at distances
/// `near`: the child to visit next, the nearest, having pushed the others, in the order
/// of [`visit_key`], farthest first; `None` if the stack filled up.
#[inline(always)]
fn descend<S: WideStack, const ROTATE: bool, const AVX: bool>(
    w: &WideBvh,
    n: &WideNode,
    mut mask: u32,
    near: &[f32; WIDTH],
    stack: &mut S,
) -> Option<u32> {
    // One hit child is taken without touching the stack.
    if mask & (mask - 1) == 0 {
        // `& 7`: a node's mask has bits only in its eight lanes.
        return Some(n.child[mask.trailing_zeros() as usize & (WIDTH - 1)]);
    }
    #[cfg(target_arch = "x86_64")]
    if AVX {
        let (next, entries) = order_avx(n, near, mask);
        let pushed = mask.count_ones() as usize - 1;
        prefetch_pushed(w, entries, pushed, ROTATE);
        stack.push8(entries, pushed)?;
        return Some(next);
    }
    // Only the AVX2 path prefetches (from `w`).
    #[cfg(not(target_arch = "x86_64"))]
    let _ = w;
    let mut order = [(0i32, 0f32, 0u32); WIDTH];
    let mut k = 0;
    while mask != 0 {
        let lane = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        // Insertion sort, largest key first.
        let e = (visit_key(near[lane], lane), near[lane], n.child[lane]);
        let mut j = k;
        while j > 0 && order[j - 1].0 < e.0 {
            order[j] = order[j - 1];
            j -= 1;
        }
        order[j] = e;
        k += 1;
    }
    for &(_, t, cr) in &order[..k - 1] {
        stack.push((cr, t))?;
    }
    Some(order[k - 1].2)
}

/// [`Local::row_bytes`] for a ray with 1/direction `inv`: from the signs' bit mask by
/// integer arithmetic, which takes fewer instructions per ray than indexing `inv` per
/// axis in a mapped array.
#[inline(always)]
fn row_bytes(inv: Vec3A) -> [[usize; 2]; 3] {
    const ROW: usize = std::mem::size_of::<[[f32; 4]; GROUPS]>();
    let positive = inv.cmpgt(Vec3A::ZERO).bitmask() as usize;
    let rows = |a: usize| {
        let p = (positive >> a) & 1;
        // Entering by the lower plane (row a) where the direction is positive.
        [(a + 3 * (1 - p)) * ROW, (a + 3 * p) * ROW]
    };
    [rows(0), rows(1), rows(2)]
}

/// One ray's traversal with stack `S` and slab padding `pad`
/// ([`PreparedRay::padded_for`]'s); `None` if `S` filled up (nothing is counted then).
#[inline(always)]
fn traverse<
    S: WideStack,
    const ROTATE: bool,
    const ANY: bool,
    const AVX: bool,
    const COUNT: bool,
>(
    w: &WideBvh,
    ray: &Ray,
    pad: f32,
    out: &mut Counters,
) -> Option<Option<Hit>> {
    // Counted locally, so the counts stay in registers, and added to `out` at the end
    // (only with `COUNT`: without, `out` is a scratch value nobody reads).
    let mut c = Counters {
        rays: 1,
        ..Counters::default()
    };
    let o = Vec3A::from(ray.origin - w.origin);
    let d = Vec3A::from(ray.dir);
    let inv = safe_inv(d);
    let c_lo = (o + Vec3A::splat(pad)) * inv;
    let c_hi = (o - Vec3A::splat(pad)) * inv;
    let l = Local {
        o,
        inv,
        o_splat: [o.x, o.y, o.z].map(Vec3A::splat),
        d_splat: [d.x, d.y, d.z].map(Vec3A::splat),
        pad,
        tmin: ray.tmin,
        row_bytes: row_bytes(inv),
        c_entry: Vec3A::select(inv.cmpgt(Vec3A::ZERO), c_lo, c_hi),
        c_exit: Vec3A::select(inv.cmpgt(Vec3A::ZERO), c_hi, c_lo),
    };
    // The root is tested before the rest of the ray is prepared (the triangle test's
    // constants, the stack, the best hit): many rays, most primary rays of a camera
    // outside the mesh among them, hit none of its children and end here.
    let root_node = &w.nodes[0];
    if COUNT {
        c.node_tests += root_node.len as u64;
    }
    let cols = if ROTATE { &w.frames[0] } else { &AXES };
    let (mask, near) = test_node::<ROTATE, AVX>(root_node, cols, &l, ray.tmax);
    if mask == 0 {
        if COUNT {
            out.add(&c);
        }
        return Some(None);
    }
    let r = &PreparedRay::new(ray).with_pad(pad);
    let mut stack = S::new();
    // The root's nearest child is not pushed: writing it into the empty stack would
    // have the compiler clear the whole array for every ray.
    let mut root = Some((
        descend::<S, ROTATE, AVX>(w, root_node, mask, &near, &mut stack)?,
        ray.tmin,
    ));
    let mut best = Closest::new(ray);
    'pop: while let Some((popped, t)) = root.take().or_else(|| stack.pop()) {
        if t > best.hit.t {
            continue;
        }
        let mut cur = popped;
        // Descend until a leaf.
        while cur & LEAF == 0 {
            // SAFETY (here and for the frames, blocks and triangle numbers below): every
            // `WideBvh` has had its links checked (`WideBvh::check_links`): `cur`, a
            // node's child reference for a lane it uses or the root, is a node; frames
            // are one per node where rotated; a leaf's blocks are in range, with four
            // triangle numbers each. Unchecked because the bounds checks would be a
            // noticeable share of the instructions per ray.
            let n = unsafe { w.nodes.get_unchecked(cur as usize) };
            if COUNT {
                c.node_tests += n.len as u64;
            }
            // The rotation lives apart from the node (never read for axis aligned ones).
            let cols = if ROTATE {
                // SAFETY: as above.
                unsafe { w.frames.get_unchecked(cur as usize) }
            } else {
                &AXES
            };
            let (mask, near) = test_node::<ROTATE, AVX>(n, cols, &l, best.hit.t);
            if mask == 0 {
                continue 'pop;
            }
            cur = descend::<S, ROTATE, AVX>(w, n, mask, &near, &mut stack)?;
        }
        let Err((first, count)) = decode(cur) else {
            unreachable!("the loop above ends at a leaf")
        };
        for k in 0..count.div_ceil(LANES as u32) {
            let b = (first + k) as usize;
            // Lanes beyond the leaf are empty (NaN) and never hit; only the count needs them.
            if COUNT {
                c.tri_tests += lanes_of(k, count).count_ones() as u64;
            }
            // SAFETY: as above.
            let (mut hit, ts) = unsafe { w.blocks.get_unchecked(b) }.intersect(r, best.limit());
            while hit != 0 {
                // `& 3`: a block's hits have bits only in its four lanes.
                let lane = hit.trailing_zeros() as usize & (LANES - 1);
                hit &= hit - 1;
                // SAFETY: as above.
                let prim = unsafe { *w.prim_ids.get_unchecked(b * LANES + lane) };
                if ANY {
                    if COUNT {
                        out.add(&c);
                    }
                    return Some(Some(Hit { prim, t: ts[lane] }));
                }
                best.offer(prim, ts[lane], &c);
            }
        }
    }
    let hit = best.finish(&mut c);
    if COUNT {
        out.add(&c);
    }
    Some(hit)
}

/// Whether the traversal takes the AVX2 path: [`AVX_UNKNOWN`] until [`set_avx`] or the
/// first ray settles it, so that a ray reads one byte instead of the CPU's feature flags.
static AVX_PATH: AtomicU8 = AtomicU8::new(AVX_UNKNOWN);
const AVX_UNKNOWN: u8 = 0;
const AVX_ON: u8 = 1;
const AVX_OFF: u8 = 2;

use crate::cpu::avx2_traversal as cpu_has_avx;

/// Lets the wide traversal use AVX2 and FMA where the CPU has them (the default) or keeps
/// it to the SSE baseline, for tests and comparisons: both return the same hits; the
/// counts differ only where a grazing ray enters a box one path's rounding skips.
#[cfg_attr(not(feature = "testing"), allow(dead_code))]
pub fn set_avx(allowed: bool) {
    let path = if allowed && cpu_has_avx() {
        AVX_ON
    } else {
        AVX_OFF
    };
    AVX_PATH.store(path, Ordering::Relaxed);
}

/// Whether to take the AVX2 path: [`AVX_PATH`], settled by the first ray unless
/// [`set_avx`] settled it before (a compare-exchange, so a ray racing a `set_avx` never
/// overwrites its choice).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn avx_path() -> bool {
    match AVX_PATH.load(Ordering::Relaxed) {
        AVX_ON => true,
        AVX_OFF => false,
        _ => {
            let path = if cpu_has_avx() { AVX_ON } else { AVX_OFF };
            // Where `set_avx` got there first, its choice stands.
            let settled = AVX_PATH
                .compare_exchange(AVX_UNKNOWN, path, Ordering::Relaxed, Ordering::Relaxed)
                .unwrap_or_else(|chosen| chosen);
            settled == AVX_ON
        }
    }
}

/// The traversal compiled for AVX2, FMA, POPCNT and BMI (the node test on eight lanes at
/// once; POPCNT counts the hit children in one instruction instead of six; BMI clears a
/// mask's lowest bit in one and shifts by any register; every CPU with AVX2 has BMI1,
/// BMI2 and LZCNT, and one reported without them takes the baseline). The ray is prepared
/// within this function (by the inlined [`traverse`], after the root's test) rather than
/// by the caller, so that its constants stay in this function's registers and stack
/// instead of being built and copied through two calls. `None` for a ray too far from the
/// scene for the fused test (see [`FMA_REACH`]), which the baseline then traces.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,popcnt,bmi1,bmi2,lzcnt")]
fn traverse_avx<const ROTATE: bool, const ANY: bool, const COUNT: bool>(
    w: &WideBvh,
    ray: &Ray,
    c: &mut Counters,
) -> Option<Option<Hit>> {
    let pad = slab_pad(ray.origin, &w.bounds);
    if (ray.origin - w.origin).abs().element_sum() + pad >= FMA_REACH {
        return None;
    }
    Some(
        traverse::<FixedStack, ROTATE, ANY, true, COUNT>(w, ray, pad, c).unwrap_or_else(|| {
            traverse::<Stack, ROTATE, ANY, true, COUNT>(w, ray, pad, c)
                .expect("the unbounded stack never fills")
        }),
    )
}

impl WideBvh {
    /// The AVX2 traversal where it runs, else [`WideBvh::baseline`]. Kept small, so that
    /// a ray on the AVX2 path does not pay the baseline's frame (the registers it saves,
    /// its stack).
    #[inline(always)]
    fn dispatch<const ANY: bool, const COUNT: bool>(
        &self,
        ray: &Ray,
        c: &mut Counters,
    ) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if avx_path() {
            // SAFETY: `avx_path` is true only where the CPU has AVX2, FMA, POPCNT, BMI1, BMI2 and LZCNT.
            let fused = unsafe {
                if self.rotated() {
                    traverse_avx::<true, ANY, COUNT>(self, ray, c)
                } else {
                    traverse_avx::<false, ANY, COUNT>(self, ray, c)
                }
            };
            if let Some(hit) = fused {
                return hit;
            }
        }
        self.baseline::<ANY, COUNT>(ray, c)
    }

    /// The SSE baseline traversal (CPUs without AVX2, [`set_avx`]`(false)`, rays too far
    /// from the scene for the fused test).
    #[inline(never)]
    fn baseline<const ANY: bool, const COUNT: bool>(
        &self,
        ray: &Ray,
        c: &mut Counters,
    ) -> Option<Hit> {
        let pad = slab_pad(ray.origin, &self.bounds);
        let fixed = if self.rotated() {
            traverse::<FixedStack, true, ANY, false, COUNT>(self, ray, pad, c)
        } else {
            traverse::<FixedStack, false, ANY, false, COUNT>(self, ray, pad, c)
        };
        fixed.unwrap_or_else(|| {
            if self.rotated() {
                traverse::<Stack, true, ANY, false, COUNT>(self, ray, pad, c)
            } else {
                traverse::<Stack, false, ANY, false, COUNT>(self, ray, pad, c)
            }
            .expect("the unbounded stack never fills")
        })
    }

    /// The closest hit with `tmin < t < tmax`; ties go to the smaller triangle number.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.dispatch::<false, false>(ray, &mut Counters::default())
    }

    /// [`WideBvh::intersect`], adding the work done to `counters` (a node visit counts
    /// one test per child box).
    pub fn intersect_with(&self, ray: &Ray, counters: &mut Counters) -> Option<Hit> {
        self.dispatch::<false, true>(ray, counters)
    }

    /// Whether anything is hit with `tmin < t < tmax` (shadow rays).
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.dispatch::<true, false>(ray, &mut Counters::default())
            .is_some()
    }
}
