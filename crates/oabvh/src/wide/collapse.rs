//! Binary → 8-wide: the SAH-optimal choice of leaves and children (a dynamic programme
//! over the binary hierarchy), one frame per node, exact boxes.
//!
//! Each binary node's subtree has a least SAH cost for every number of child slots 1 to 8
//! it may fill in a wide node — one slot as a leaf (its box's area times its blocks times
//! `tri_cost`) or as a wide node of its own (its area, plus its children spread over
//! eight slots), or more slots by splitting its two children's between them — computed
//! bottom-up with the split that gives it, then read top-down (the optimal collapse of
//! Ylitie, Karras and Laine, "Efficient Incoherent Ray Traversal on GPUs Through
//! Compressed Wide BVHs", 2017, with leaves counted in blocks). It fills more of a wide
//! node's slots than a greedy collapse that opens each node's largest inner descendants
//! until it has eight, and its hierarchies trace faster (docs/levers.md).

use super::{
    leaf_ref, FrameColumns, TriBlock, WideBvh, WideNode, WideOptions, WideParts, GROUPS, LANES,
    MAX_LEAF, MAX_TRIANGLES, WIDTH,
};
use crate::bvh::{Bvh, Hulls};
use crate::geom::rotations::{Frame, IDENTITY};
use crate::geom::Aabb;
use crate::memory::{advise_untouched, huge_vec, huge_vec_of};
use glam::{DVec3, Vec3, Vec3A};
use rayon::prelude::*;

/// Largest subtree whose frame-choice estimate scans its vertices rather than bounding
/// it by its children's hulls.
const SCAN_ESTIMATE: u32 = 4;

/// Per binary node: its range of stored triangles, whether it becomes one leaf, (for
/// oriented hierarchies) the exact axis aligned box of its triangles, and how it fills
/// several slots.
type LeafChoice = (Vec<(u32, u32)>, Vec<bool>, Vec<Aabb>, Vec<Split>);

/// How a binary node's subtree fills k = 2..=8 child slots of a wide node: byte 0 has bit
/// k − 1 set where it takes one slot (itself, as a leaf or a wide node of its own); byte
/// k − 1 is the best split j of its children over the k slots (j for the first child,
/// k − j for the second).
type Split = [u8; WIDTH];

/// Subtrees whose descendants number at most this are one task of the parallel leaf
/// choice.
const LEAF_CHOICE_TASK: usize = 1 << 15;

/// Per binary node: its range of stored triangles (subtrees are contiguous in leaf order)
/// and whether it becomes one leaf, and its spread over 2 to 8 slots, by the SAH with a
/// wide node costing 1 and a block of up to four triangles `tri_cost` (see the module
/// documentation); children before parents. Refuses a hierarchy laid out
/// otherwise (a child before its parent, or a subtree's triangles not one run), which the
/// pass and the collapse rely on. The boxes (min/max, exact in f32) let nodes whose frame
/// is the identity skip scanning their triangles.
///
/// In the depth-first layout `oabvh::build` makes, each subtree's descendants fill one
/// run of node numbers, so the large subtrees' runs are done in parallel, then the few
/// nodes above them; any other layout (or a run whose nodes point outside it) takes the
/// sequential pass, which gives the same answers or the error.
fn leaf_choice(bvh: &Bvh, areas: &[f32], opts: &WideOptions) -> Result<LeafChoice, String> {
    leaf_choice_by(bvh, areas, opts, LEAF_CHOICE_TASK)
}

/// [`leaf_choice`] with tasks of at most `task` descendants.
fn leaf_choice_by(
    bvh: &Bvh,
    areas: &[f32],
    opts: &WideOptions,
    task: usize,
) -> Result<LeafChoice, String> {
    let n = bvh.nodes.len();
    let mut range = huge_vec_of(n, (0u32, 0u32));
    // Written only for nodes that are not leaves (a small share: most nodes lie inside
    // leaves): zeroed pages, not a pass over them.
    let mut split = vec![[0u8; WIDTH]; n];
    advise_untouched(&split);
    let mut leaf = vec![false; n];
    let oriented = matches!(bvh.hulls, Hulls::Obb(_));
    let mut boxes = if oriented {
        huge_vec_of(n, Aabb::EMPTY)
    } else {
        Vec::new()
    };
    let pass = ChoicePass {
        bvh,
        areas,
        opts,
        oriented,
    };
    let runs = descendant_runs(&bvh.nodes, task);
    // The runs' two subtree roots each and their costs, in node order.
    let done: Option<Vec<(usize, Costs)>> = (!runs.is_empty())
        .then(|| {
            // Disjoint slices of the four arrays, one per run.
            let mut parts = Vec::with_capacity(runs.len());
            let (mut r, mut l, mut sp) = (&mut range[..], &mut leaf[..], &mut split[..]);
            let mut b = &mut boxes[..];
            let mut at = 0;
            for &(a, e) in &runs {
                let skip = a - at;
                let (_, rest_r) = std::mem::take(&mut r).split_at_mut(skip);
                let (_, rest_l) = std::mem::take(&mut l).split_at_mut(skip);
                let (_, rest_s) = std::mem::take(&mut sp).split_at_mut(skip);
                let (part_r, rest_r) = rest_r.split_at_mut(e - a);
                let (part_l, rest_l) = rest_l.split_at_mut(e - a);
                let (part_s, rest_s) = rest_s.split_at_mut(e - a);
                let part_b = if oriented {
                    let (_, rest_b) = std::mem::take(&mut b).split_at_mut(skip);
                    let (part_b, rest_b) = rest_b.split_at_mut(e - a);
                    b = rest_b;
                    part_b
                } else {
                    &mut []
                };
                (r, l, sp) = (rest_r, rest_l, rest_s);
                at = e;
                parts.push(Choices {
                    off: a,
                    range: part_r,
                    split: part_s,
                    leaf: part_l,
                    boxes: part_b,
                });
            }
            parts
                .into_par_iter()
                .map(|mut p| {
                    let a = p.off;
                    Ok([
                        (a, pass.post_order(&mut p, a, &[])?),
                        (a + 1, pass.post_order(&mut p, a + 1, &[])?),
                    ])
                })
                .collect::<Result<Vec<_>, String>>()
                .ok()
                .map(|d| d.into_iter().flatten().collect())
        })
        .flatten();
    let mut all = Choices {
        off: 0,
        range: &mut range,
        split: &mut split,
        leaf: &mut leaf,
        boxes: &mut boxes,
    };
    // The nodes above the runs; or, where a run failed (a layout other than the one
    // `oabvh::build` makes), every node again, which gives the error.
    pass.post_order(&mut all, 0, done.as_deref().unwrap_or(&[]))?;
    if range.first() != Some(&(0, bvh.triangles.len() as u32)) {
        return Err("wide hierarchy: the root does not hold every stored triangle".into());
    }
    Ok((range, leaf, boxes, split))
}

/// The runs of node numbers holding the descendants of the largest subtrees with at
/// most `task` descendants, in order, if the hierarchy is laid out depth
/// first with siblings adjacent (node i's children at `first`, `first + 1`, the left
/// child's descendants next, then the right's); empty for a small hierarchy or any
/// other layout.
fn descendant_runs(nodes: &[crate::bvh::Node], task: usize) -> Vec<(usize, usize)> {
    let n = nodes.len();
    if n <= 2 * task {
        return Vec::new();
    }
    let mut runs = Vec::new();
    // (node, its descendants' run)
    let mut todo = vec![(0usize, 1usize, n)];
    while let Some((i, a, e)) = todo.pop() {
        if nodes[i].is_leaf() {
            if a != e {
                return Vec::new();
            }
            continue;
        }
        if e - a <= task {
            runs.push((a, e));
            continue;
        }
        let (l, r) = (a, a + 1);
        if nodes[i].first as usize != a || r >= e {
            return Vec::new();
        }
        // The right child's descendants start where the left's end.
        let split = if nodes[r].is_leaf() {
            e
        } else {
            nodes[r].first as usize
        };
        if !(a + 2..=e).contains(&split) {
            return Vec::new();
        }
        todo.push((l, a + 2, split));
        todo.push((r, split, e));
    }
    runs.sort_unstable();
    runs
}

/// The leaf choice's per-node results for the node numbers from `off` on.
struct Choices<'a> {
    off: usize,
    range: &'a mut [(u32, u32)],
    /// Only for nodes that are not leaves.
    split: &'a mut [Split],
    leaf: &'a mut [bool],
    /// Empty for axis aligned hierarchies.
    boxes: &'a mut [Aabb],
}

/// What the leaf choice of one node reads.
struct ChoicePass<'a> {
    bvh: &'a Bvh,
    areas: &'a [f32],
    opts: &'a WideOptions,
    oriented: bool,
}

/// Why binary node `i` cannot be collapsed.
fn layout_error(i: usize) -> String {
    format!(
        "wide hierarchy: binary node {i}'s children are out of range or come before it, or \
         its triangles are not stored in one run (the layout `oabvh::build` makes)"
    )
}

/// A subtree's least SAH cost in 1 to 8 slots.
type Costs = [f32; WIDTH];

impl ChoicePass<'_> {
    /// The subtree under `root` in post-order (children first), each node's children's
    /// costs on a stack, so that no cost is stored per node; subtrees whose roots are
    /// in `done` (by node number) were chosen already and have the costs given. Returns
    /// `root`'s cost. It cannot run away on a hierarchy whose nodes share children:
    /// `choose` checks that each node's triangles are its children's runs end to end, so
    /// below any node that passes there are no more paths to leaves than triangles in
    /// its run, and the first node that fails ends the walk.
    fn post_order(
        &self,
        p: &mut Choices,
        root: usize,
        done: &[(usize, Costs)],
    ) -> Result<Costs, String> {
        let mut todo = vec![(root, false)];
        let mut costs: Vec<Costs> = Vec::new();
        while let Some((i, expanded)) = todo.pop() {
            if let Ok(d) = done.binary_search_by_key(&i, |d| d.0) {
                costs.push(done[d].1);
                continue;
            }
            let node = self.bvh.nodes[i];
            if node.is_leaf() {
                costs.push(self.choose(p, i, None)?);
            } else if expanded {
                let cr = costs.pop().expect("the second child's cost");
                let cl = costs.pop().expect("the first child's cost");
                costs.push(self.choose(p, i, Some((cl, cr)))?);
            } else {
                let f = node.first as usize;
                // Children after their parent (so the walk ends) and inside `p`.
                if f <= i || f + 1 >= p.off + p.range.len() {
                    return Err(layout_error(i));
                }
                todo.push((i, true));
                todo.push((f + 1, false));
                // A first child that is a binary leaf (half the nodes are) is chosen now
                // rather than pushed: its cost goes first on the stack either way.
                if self.bvh.nodes[f].is_leaf() && done.is_empty() {
                    costs.push(self.choose(p, f, None)?);
                } else {
                    todo.push((f, false));
                }
            }
        }
        Ok(costs.pop().expect("the root's cost"))
    }

    /// Node `i`'s range, box, leaf choice and (if not a leaf) spread, from its children's
    /// in `p` and their costs `kids`; returns its costs.
    fn choose(
        &self,
        p: &mut Choices,
        i: usize,
        kids: Option<(Costs, Costs)>,
    ) -> Result<Costs, String> {
        let (bvh, opts) = (self.bvh, self.opts);
        let node = bvh.nodes[i];
        let k = i - p.off;
        let (f, g) = (node.first as usize, node.first as usize + 1);
        let span = p.off..p.off + p.range.len();
        p.range[k] = if node.is_leaf() {
            let (s, e) = (node.first, node.first + node.count);
            if self.oriented {
                let tris = bvh.bounded().get(s as usize..e as usize).unwrap_or(&[]);
                p.boxes[k] = Aabb::from_points(tris.iter().flatten());
            }
            (s, e)
        } else if f > i
            && span.contains(&f)
            && span.contains(&g)
            && p.range[f - p.off].1 == p.range[g - p.off].0
        {
            let (f, g) = (f - p.off, g - p.off);
            if self.oriented {
                p.boxes[k] = p.boxes[f].union(&p.boxes[g]);
            }
            (p.range[f].0, p.range[g].1)
        } else {
            return Err(layout_error(i));
        };
        let sa = self.areas[i];
        let count = p.range[k].1 - p.range[k].0;
        let as_leaf = opts.tri_cost * count.div_ceil(LANES as u32) as f32 * sa;
        let fits = count <= opts.max_leaf;
        // Where the leaf costs no more than the node's own area (one block at `tri_cost`
        // ≤ 1: most small subtrees), a wide node of its own, which costs that area and
        // more, cannot win: a leaf, without the spread below.
        let (cl, cr) = match kids {
            Some(kids) if !(fits && as_leaf <= sa) => kids,
            _ => {
                p.leaf[k] = true;
                return Ok([as_leaf; WIDTH]);
            }
        };
        // The children spread over s + 1 slots (index s): j to the first child and
        // s + 1 − j to the second, best j first (the smallest on ties).
        let mut spread = [f32::INFINITY; WIDTH];
        let mut split = [0u8; WIDTH];
        for s in 1..WIDTH {
            for j in 1..=s {
                // Without a branch: which j wins is data, and mispredicted.
                let c = cl[j - 1] + cr[s - j];
                let better = c < spread[s];
                spread[s] = if better { c } else { spread[s] };
                split[s] = if better { j as u8 } else { split[s] };
            }
        }
        let spread = |slots: usize| spread[slots - 1];
        // In one slot: a leaf, or a wide node of its own over eight slots.
        let inner = sa + spread(WIDTH);
        if fits && as_leaf <= inner {
            // A leaf is never spread over several slots, though the SAH often says two
            // smaller leaves cost less: it counts a block by its box's area whatever its
            // fill, and spread leaves make more, emptier blocks, which trace slower
            // (see `WideOptions::tri_cost`).
            p.leaf[k] = true;
            return Ok([as_leaf; WIDTH]);
        }
        let mut cost = [inner; WIDTH];
        for slots in 2..=WIDTH {
            if inner <= spread(slots) {
                split[0] |= 1 << (slots - 1);
            } else {
                cost[slots - 1] = spread(slots);
            }
        }
        p.split[k] = split;
        p.leaf[k] = false;
        Ok(cost)
    }
}

/// A wide node's children as chosen: binary nodes, and for leaves their triangles.
struct Opened {
    kids: [u32; WIDTH],
    len: usize,
    /// Each leaf child's stored triangles; empty for inner children.
    spans: [(u32, u32); WIDTH],
}

/// What a wide node is made of, before fitting: its binary node and its children's.
struct Plan {
    bin: u32,
    kids: [u32; WIDTH],
    len: usize,
    refs: [u32; WIDTH],
}

pub(super) fn collapse(bvh: &Bvh, opts: &WideOptions) -> Result<WideBvh, String> {
    if !(1..=MAX_LEAF).contains(&opts.max_leaf) {
        return Err(format!(
            "wide hierarchy: leaves of at most {} triangles were asked for (1 to {MAX_LEAF})",
            opts.max_leaf
        ));
    }
    if !(opts.rotation_cost >= 0.0 && opts.rotation_cost.is_finite()) {
        return Err(format!(
            "wide hierarchy: rotation cost {} (a fraction of a visit: finite and ≥ 0)",
            opts.rotation_cost
        ));
    }
    if !(opts.tri_cost >= 0.0 && opts.tri_cost.is_finite()) {
        return Err(format!(
            "wide hierarchy: triangle block cost {} (finite and ≥ 0)",
            opts.tri_cost
        ));
    }
    if bvh.triangles.len() >= MAX_TRIANGLES {
        return Err(format!(
            "wide hierarchy: {} triangles; at most {} are supported",
            bvh.triangles.len(),
            MAX_TRIANGLES - 1
        ));
    }
    if let Some((i, n)) = bvh
        .nodes
        .iter()
        .enumerate()
        .find(|(_, n)| n.count > MAX_LEAF)
    {
        return Err(format!(
            "wide hierarchy: binary leaf {i} holds {} triangles; at most {MAX_LEAF} are supported",
            n.count
        ));
    }
    let mut areas: Vec<f32> = huge_vec(bvh.nodes.len());
    (0..bvh.nodes.len())
        .into_par_iter()
        .map(|i| bvh.hulls.surface_area(i))
        .collect_into_vec(&mut areas);
    let (ranges, leaf, boxes, split) = leaf_choice(bvh, &areas, opts)?;
    let (plans, block_src) = plan(bvh, &leaf, &ranges, &split);
    let fill = |(slots, n): &BlockSrc| {
        let mut block = TriBlock::EMPTY;
        let mut prims = [u32::MAX; LANES];
        for (lane, &i) in slots[..*n as usize].iter().enumerate() {
            block.set(lane, &bvh.triangles[i as usize]);
            prims[lane] = bvh.prim_ids[i as usize];
        }
        (block, prims)
    };
    // The outputs are tens of megabytes on large meshes: huge pages where they can be.
    let mut blocks: Vec<TriBlock> = huge_vec(block_src.len());
    let mut prim_ids: Vec<[u32; LANES]> = huge_vec(block_src.len());
    block_src
        .par_iter()
        .map(fill)
        .unzip_into_vecs(&mut blocks, &mut prim_ids);
    // Where the build split triangles, what each lane's boxes bound (for validation).
    let pieces: Vec<[Vec3; 3]> = if bvh.pieces.is_empty() {
        Vec::new()
    } else {
        block_src
            .par_iter()
            .flat_map_iter(|&(slots, n)| {
                (0..LANES).map(move |lane| match lane < n as usize {
                    true => bvh.pieces[slots[lane] as usize],
                    false => [Vec3::ZERO; 3],
                })
            })
            .collect()
    };
    let origin = bvh.bounds.center();
    let (nodes, frames) = fit_nodes(bvh, origin, plans, &ranges, &boxes, opts.rotation_cost);
    WideBvh::checked(WideParts {
        frames,
        nodes,
        pieces,
        prim_ids: prim_ids.into_flattened(),
        blocks,
        bounds: bvh.bounds,
        origin,
        hull: bvh.hull_kind(),
    })
}

/// A leaf block's stored triangles (in the binary hierarchy's order) and how many.
type BlockSrc = ([u32; LANES], u32);

/// The stored triangles of binary leaf range `s..e` that a wide leaf keeps: all of them,
/// or where the build split triangles, the first of each triangle's pieces (the leaf
/// tests whole triangles, and its box bounds every piece in the range).
fn leaf_slots(bvh: &Bvh, s: u32, e: u32) -> Vec<u32> {
    let mut kept: Vec<u32> = Vec::with_capacity((e - s) as usize);
    for i in s..e {
        let prim = bvh.prim_ids[i as usize];
        if bvh.pieces.is_empty() || !kept.iter().any(|&k| bvh.prim_ids[k as usize] == prim) {
            kept.push(i);
        }
    }
    kept
}

/// The wide nodes' children (binary nodes, as the SAH's split table spreads each wide
/// node's subtree over its eight slots) and each leaf block's stored triangles.
fn plan(
    bvh: &Bvh,
    leaf: &[bool],
    ranges: &[(u32, u32)],
    split: &[Split],
) -> (Vec<Plan>, Vec<BlockSrc>) {
    // Binary node b's subtree over `slots` slots, appended to `o`. Each step down leaves
    // fewer slots, so this recurses at most eight deep.
    fn spread(bvh: &Bvh, leaf: &[bool], split: &[Split], b: u32, slots: usize, o: &mut Opened) {
        let s = &split[b as usize];
        if slots == 1 || leaf[b as usize] || s[0] & (1 << (slots - 1)) != 0 {
            o.kids[o.len] = b;
            o.len += 1;
        } else {
            let j = s[slots - 1] as usize;
            let first = bvh.nodes[b as usize].first;
            spread(bvh, leaf, split, first, j, o);
            spread(bvh, leaf, split, first + 1, slots - j, o);
        }
    }

    // Topology, root first; a root that is a leaf becomes a node with one leaf child.
    // Breadth first: a node's number, handed out when its parent is planned, is its
    // position in `plans`, and siblings are adjacent in memory. Level by level: each
    // level's nodes choose their children in parallel (the random reads of the binary
    // hierarchy), then numbers and blocks are handed out in order, as a queue would.
    let open = |b: u32| -> Opened {
        let mut o = Opened {
            kids: [b; WIDTH],
            len: 1,
            spans: [(0, 0); WIDTH],
        };
        if !leaf[b as usize] {
            let first = bvh.nodes[b as usize].first;
            let j = split[b as usize][WIDTH - 1] as usize;
            o.len = 0;
            spread(bvh, leaf, split, first, j, &mut o);
            spread(bvh, leaf, split, first + 1, WIDTH - j, &mut o);
        }
        for k in 0..o.len {
            let c = o.kids[k] as usize;
            // Inner children are marked by an empty span.
            o.spans[k] = if leaf[c] { ranges[c] } else { (0, 0) };
        }
        o
    };
    let mut plans: Vec<Plan> = Vec::new();
    let mut next = 1u32;
    // Each block's stored triangles, blocks handed out leaf by leaf as leaves are met.
    let mut block_src: Vec<BlockSrc> = Vec::new();
    let mut level = vec![0u32];
    while !level.is_empty() {
        let opened: Vec<Opened> = level
            .par_iter()
            .with_min_len(256)
            .map(|&b| open(b))
            .collect();
        let mut below = Vec::new();
        for (&b, o) in level.iter().zip(&opened) {
            let mut refs = [0u32; WIDTH];
            for ((r, &(s, e)), &kid) in refs.iter_mut().zip(&o.spans).zip(&o.kids).take(o.len) {
                *r = if s < e {
                    let kept = leaf_slots(bvh, s, e);
                    let r = leaf_ref(block_src.len() as u32, kept.len() as u32);
                    block_src.extend(kept.chunks(LANES).map(|c| {
                        let mut slots = [0; LANES];
                        slots[..c.len()].copy_from_slice(c);
                        (slots, c.len() as u32)
                    }));
                    r
                } else {
                    below.push(kid);
                    next += 1;
                    next - 1
                };
            }
            plans.push(Plan {
                bin: b,
                kids: o.kids,
                len: o.len,
                refs,
            });
        }
        level = below;
    }
    (plans, block_src)
}

/// Interval of a set of points along the frame's axes, containing their exact frame
/// coordinates (`to_frame`, as validation evaluates them).
///
/// Computed in f32 SIMD: `p − c` rounds by ε|p − c| per component and each dot product
/// by γ₃ Σ|rᵢ dᵢ| ≤ 3.0001ε|p − c|₁ (unit rows), so every coordinate is within 4.01ε of
/// the largest |p − c|₁ of its exact value, and turning the bounds into f32 planes rounds
/// by ε more. Widening by 8ε of that magnitude covers all of it.
fn scan(frame: &Frame, c: Vec3, tris: &[[Vec3; 3]]) -> (DVec3, DVec3) {
    // Columns of the rotation, so each vertex costs three vertical multiply-adds.
    let [r0, r1, r2] = *frame;
    let col = |a: usize| Vec3A::new(r0[a], r1[a], r2[a]);
    let (c0, c1, c2) = (col(0), col(1), col(2));
    let c = Vec3A::from(c);
    let mut lo = Vec3A::INFINITY;
    let mut hi = Vec3A::NEG_INFINITY;
    // Componentwise largest |p − c|: its sum bounds every |p − c|₁.
    let mut big = Vec3A::ZERO;
    for t in tris {
        for &v in t {
            let d = Vec3A::from(v) - c;
            let f = c0 * d.x + c1 * d.y + c2 * d.z;
            lo = lo.min(f);
            hi = hi.max(f);
            big = big.max(d.abs());
        }
    }
    let pad = Vec3A::splat(8.0 * crate::geom::EPS * big.element_sum() + f32::MIN_POSITIVE);
    ((lo - pad).as_dvec3(), (hi + pad).as_dvec3())
}

/// Nodes (in breadth-first order) that the frame rule's first estimate always costs:
/// with every [`SAMPLE`]-th node below, enough to come within 0.2 % of the exact ratio at
/// a tenth of its cost, measured (docs/levers.md).
const SAMPLE_TOP: usize = 4096;
/// The estimate costs every this many of the nodes below them.
const SAMPLE: usize = 16;
/// How far below the threshold the estimate must fall to settle it.
const SAMPLE_MARGIN: f64 = 0.01;

fn area(lo: DVec3, hi: DVec3) -> f64 {
    let e = (hi - lo).max(DVec3::ZERO);
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// Each node's frame: the identity for axis aligned hierarchies; for oriented ones the
/// candidate (the binary node's own box, the axis aligned frame, each child's) whose
/// estimated child boxes have the least total area — unless, summed over the hierarchy,
/// the axis aligned frame's areas are within `rotation_cost` of the chosen frames'
/// (`Σ identity < (1 + rotation_cost)·Σ chosen`): then every node takes the identity,
/// and the traversal skips rotating the ray. The estimated visits grow by that ratio at
/// most, while a rotated visit costs about 20 % more (see [`WideOptions::rotation_cost`]).
fn choose_frames(
    bvh: &Bvh,
    origin: Vec3,
    plans: &[Plan],
    ranges: &[(u32, u32)],
    rotation_cost: f32,
) -> Vec<Frame> {
    choose_frames_by(
        bvh,
        origin,
        plans,
        ranges,
        rotation_cost,
        SAMPLE_TOP,
        SAMPLE,
    )
    .0
}

/// [`choose_frames`] with the first estimate costing the first `top` plans and every
/// `step`-th after them; also says whether that estimate settled it.
fn choose_frames_by(
    bvh: &Bvh,
    origin: Vec3,
    plans: &[Plan],
    ranges: &[(u32, u32)],
    rotation_cost: f32,
    top: usize,
    step: usize,
) -> (Vec<Frame>, bool) {
    let Hulls::Obb(h) = &bvh.hulls else {
        return (vec![IDENTITY; plans.len()], false);
    };
    let tris = bvh.bounded();
    let sub = |b: u32| {
        let (s, e) = ranges[b as usize];
        &tris[s as usize..e as usize]
    };
    // Per node: the chosen frame, its estimated area sum and the identity's.
    let choose = |p: &Plan| -> (Frame, f64, f64) {
        let kids = &p.kids[..p.len];
        let mut frames: Vec<Frame> = vec![h[p.bin as usize].axes, IDENTITY];
        frames.extend(kids.iter().map(|&k| h[k as usize].axes));
        let estimate = |f: &Frame, k: u32| -> (DVec3, DVec3) {
            let (s, e) = ranges[k as usize];
            let node = bvh.nodes[k as usize];
            if e - s <= SCAN_ESTIMATE || node.is_leaf() {
                return scan(f, origin, sub(k));
            }
            let mut lo = DVec3::INFINITY;
            let mut hi = DVec3::NEG_INFINITY;
            for g in [node.first, node.first + 1] {
                let b = &h[g as usize];
                for a in 0..3 {
                    let (l, u) = b.interval(f[a]);
                    let o = f[a].dot(origin) as f64;
                    lo[a] = lo[a].min(l as f64 - o);
                    hi[a] = hi[a].max(u as f64 - o);
                }
            }
            (lo, hi)
        };
        let cost = |f: &Frame| -> f64 {
            kids.iter()
                .map(|&k| {
                    let (l, u) = estimate(f, k);
                    area(l, u)
                })
                .sum()
        };
        // Children often share a frame (the identity, mostly): each distinct frame is
        // costed once.
        let mut costs: Vec<f64> = Vec::with_capacity(frames.len());
        for (i, f) in frames.iter().enumerate() {
            let c = match frames[..i].iter().position(|g| g == f) {
                Some(j) => costs[j],
                None => cost(f),
            };
            costs.push(c);
        }
        let best = (0..frames.len())
            .min_by(|&a, &b| costs[a].total_cmp(&costs[b]))
            .unwrap_or(1);
        (frames[best], costs[best], costs[1])
    };
    // The sums are dominated by the top levels' large boxes, which come first in
    // breadth-first order: all of those and every SAMPLE-th node below them (weighted
    // by SAMPLE) estimate the ratio; only where it falls near the threshold, or frames
    // are kept, is every node costed.
    let threshold = 1.0 + rotation_cost as f64;
    if plans.len() > 4 * top {
        let (first, rest) = plans.split_at(top);
        let sum = |it: &[Plan], step: usize| {
            it.par_iter()
                .step_by(step)
                .map(|p| {
                    let (_, b, i) = choose(p);
                    (b * step as f64, i * step as f64)
                })
                .reduce(|| (0.0, 0.0), |x, y| (x.0 + y.0, x.1 + y.1))
        };
        let (tb, ti) = sum(first, 1);
        let (rb, ri) = sum(rest, step);
        if ti + ri < (1.0 - SAMPLE_MARGIN) * threshold * (tb + rb) {
            return (vec![IDENTITY; plans.len()], true);
        }
    }
    let chosen: Vec<(Frame, f64, f64)> = plans.par_iter().map(choose).collect();
    let (best, identity) = chosen
        .iter()
        .fold((0.0, 0.0), |(b, i), c| (b + c.1, i + c.2));
    if identity < threshold * best {
        return (vec![IDENTITY; plans.len()], false);
    }
    (chosen.into_iter().map(|c| c.0).collect(), false)
}

/// The wide nodes of `plans`, centred on `origin`: each child's box fitted exactly to its
/// triangles in its node's frame. `boxes` (oriented hierarchies) are the binary nodes'
/// exact axis aligned boxes.
fn fit_nodes(
    bvh: &Bvh,
    origin: Vec3,
    plans: Vec<Plan>,
    ranges: &[(u32, u32)],
    boxes: &[Aabb],
    rotation_cost: f32,
) -> (Vec<WideNode>, Vec<FrameColumns>) {
    let frames = choose_frames(bvh, origin, &plans, ranges, rotation_cost);
    let tris = bvh.bounded();
    let sub = |b: u32| {
        let (s, e) = ranges[b as usize];
        &tris[s as usize..e as usize]
    };
    let mut nodes = huge_vec(plans.len());
    plans
        .par_iter()
        .zip(frames.par_iter())
        .map(|(p, rot)| {
            let kids = &p.kids[..p.len];
            // In the identity frame, a box's frame coordinates are p − origin, which f64
            // holds exactly: the exact axis aligned box, shifted, is the exact fit.
            let shifted = |bx: &Aabb| {
                (
                    bx.min.as_dvec3() - origin.as_dvec3(),
                    bx.max.as_dvec3() - origin.as_dvec3(),
                )
            };
            let bounds: Vec<(DVec3, DVec3)> = match &bvh.hulls {
                // Axis aligned hierarchies: the children's own boxes, exact already.
                Hulls::Aabb(h) => kids.iter().map(|&k| shifted(&h[k as usize])).collect(),
                Hulls::Obb(_) if *rot == IDENTITY => {
                    kids.iter().map(|&k| shifted(&boxes[k as usize])).collect()
                }
                Hulls::Obb(_) => kids.iter().map(|&k| scan(rot, origin, sub(k))).collect(),
            };
            let mut node = WideNode {
                planes: [[[0.0; 4]; GROUPS]; 6],
                child: [0; WIDTH],
                len: p.len as u32,
            };
            for (k, (lo, hi)) in bounds.iter().enumerate() {
                for a in 0..3 {
                    node.set_plane(a, k, round_down(lo[a]));
                    node.set_plane(3 + a, k, round_up(hi[a]));
                }
                node.child[k] = p.refs[k];
            }
            // Unused lanes: NaN planes, which the AVX2 test never reports as hit (see
            // `WideNode::planes`).
            for k in p.len..WIDTH {
                for p in 0..6 {
                    node.set_plane(p, k, f32::NAN);
                }
            }
            node
        })
        .collect_into_vec(&mut nodes);
    // Columns only where some node is rotated; none for an axis aligned hierarchy.
    let cols = if frames.iter().any(|f| *f != IDENTITY) {
        frames
            .par_iter()
            .map(|f| super::transpose(f).map(Vec3A::from))
            .collect()
    } else {
        Vec::new()
    };
    (nodes, cols)
}

/// The largest f32 ≤ x.
fn round_down(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x {
        f.next_down()
    } else {
        f
    }
}

/// The smallest f32 ≥ x.
fn round_up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x {
        f.next_up()
    } else {
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::Node;
    use crate::mesh::{corrugated_roof, random_soup, Mesh, RoofParams};
    use crate::{build, BuildOptions, Builder, HullKind};

    /// The builder and hull pairs the tests collapse.
    const KINDS: [(Builder, HullKind); 3] = [
        (Builder::Ploc, HullKind::Obb),
        (Builder::Ploc, HullKind::Aabb),
        (Builder::Sah, HullKind::Aabb),
    ];

    fn areas(bvh: &Bvh) -> Vec<f32> {
        (0..bvh.nodes.len())
            .map(|i| bvh.hulls.surface_area(i))
            .collect()
    }

    /// The parallel leaf choice (tasks of a few hundred nodes, so that even the teapot
    /// splits into many) gives what the sequential pass gives, node for node.
    #[test]
    fn parallel_leaf_choice_matches_the_sequential_pass() {
        let opts = WideOptions::default();
        for mesh in [Mesh::embedded(), random_soup(6000, 7, 10.0, 0.5)] {
            for (b, h) in KINDS {
                let bvh = build(&mesh, &BuildOptions::new(b, h)).unwrap();
                let a = areas(&bvh);
                let seq = leaf_choice_by(&bvh, &a, &opts, usize::MAX / 4).unwrap();
                for task in [64, 500] {
                    let runs = descendant_runs(&bvh.nodes, task);
                    assert!(runs.len() > 4, "{b}+{h}: {} runs of ≤ {task}", runs.len());
                    let par = leaf_choice_by(&bvh, &a, &opts, task).unwrap();
                    assert!(par == seq, "{b}+{h}, tasks of {task}");
                }
            }
        }
    }

    /// The collapse's SAH cost (each wide node its binary node's area, each leaf its area
    /// times its blocks times `tri_cost`) equals the least cost over every way of choosing
    /// leaves and children, found by enumerating all of them on small hierarchies.
    #[test]
    fn collapse_is_sah_optimal() {
        /// Least cost of node `n` in one slot, and whether it is a leaf, by enumeration.
        fn best(bvh: &Bvh, a: &[f32], o: &WideOptions, n: u32) -> (f64, bool) {
            let node = bvh.nodes[n as usize];
            let count = count(bvh, n);
            let as_leaf = (o.tri_cost * count.div_ceil(4) as f32 * a[n as usize]) as f64;
            if node.is_leaf() {
                return (as_leaf, true);
            }
            let inner = a[n as usize] as f64
                + cuts(bvh, a, o, node.first)
                    .iter()
                    .flat_map(|l| {
                        cuts(bvh, a, o, node.first + 1)
                            .into_iter()
                            .map(move |r| (l.clone(), r))
                    })
                    .filter(|(l, r)| l.len() + r.len() <= WIDTH)
                    .map(|(l, r)| {
                        l.iter()
                            .chain(&r)
                            .map(|&c| best(bvh, a, o, c).0)
                            .sum::<f64>()
                    })
                    .fold(f64::INFINITY, f64::min);
            if count <= o.max_leaf && as_leaf <= inner {
                (as_leaf, true)
            } else {
                (inner, false)
            }
        }
        /// Every set of at most eight nodes that `n` may be replaced by: itself, or (if it
        /// is not a leaf) a set for each child.
        fn cuts(bvh: &Bvh, a: &[f32], o: &WideOptions, n: u32) -> Vec<Vec<u32>> {
            let mut out = vec![vec![n]];
            if !best(bvh, a, o, n).1 {
                let f = bvh.nodes[n as usize].first;
                for l in cuts(bvh, a, o, f) {
                    for r in cuts(bvh, a, o, f + 1) {
                        if l.len() + r.len() <= WIDTH {
                            out.push([l.clone(), r].concat());
                        }
                    }
                }
            }
            out
        }
        fn count(bvh: &Bvh, n: u32) -> u32 {
            let node = bvh.nodes[n as usize];
            if node.is_leaf() {
                node.count
            } else {
                count(bvh, node.first) + count(bvh, node.first + 1)
            }
        }
        let mut checked = 0;
        for seed in 0..6 {
            let mesh = random_soup(14 + 2 * seed as usize, seed, 4.0, 1.5);
            for (b, h) in KINDS {
                let bvh = build(&mesh, &BuildOptions::new(b, h)).unwrap();
                let a = areas(&bvh);
                for (max_leaf, tri_cost) in [(4, 1.0), (8, 1.0), (8, 0.3), (2, 3.0)] {
                    let o = WideOptions {
                        max_leaf,
                        tri_cost,
                        ..Default::default()
                    };
                    let (ranges, leaf, _, split) = leaf_choice(&bvh, &a, &o).unwrap();
                    let (plans, _) = plan(&bvh, &leaf, &ranges, &split);
                    let got: f64 = plans
                        .iter()
                        .map(|p| {
                            let root_leaf = p.len == 1 && leaf[p.kids[0] as usize];
                            let own = if root_leaf {
                                0.0
                            } else {
                                a[p.bin as usize] as f64
                            };
                            own + p.kids[..p.len]
                                .iter()
                                .filter(|&&k| leaf[k as usize])
                                .map(|&k| best(&bvh, &a, &o, k).0)
                                .sum::<f64>()
                        })
                        .sum();
                    let want = best(&bvh, &a, &o, 0).0;
                    assert!(
                        (got - want).abs() <= 1e-5 * want,
                        "{b}+{h}, seed {seed}, leaves ≤ {max_leaf}, block cost {tri_cost}: \
                         collapse costs {got}, the best {want}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 72);
    }

    /// A node inside a parallel run that points outside it makes the pass fall back to
    /// the sequential one, which refuses the hierarchy with the same error.
    #[test]
    fn a_broken_layout_is_refused_either_way() {
        let mesh = random_soup(6000, 3, 10.0, 0.5);
        let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Aabb)).unwrap();
        let a = areas(&bvh);
        let opts = WideOptions::default();
        let runs = descendant_runs(&bvh.nodes, 500);
        let (s, e) = runs[runs.len() / 2];
        let mut broken = bvh.clone();
        let inner = (s..e).find(|&i| !broken.nodes[i].is_leaf()).unwrap();
        // Its children become two nodes near the root, outside the run.
        broken.nodes[inner].first = 1;
        let seq = leaf_choice_by(&broken, &a, &opts, usize::MAX / 4).unwrap_err();
        let par = leaf_choice_by(&broken, &a, &opts, 500).unwrap_err();
        assert_eq!(par, seq);
        assert!(
            par.contains(&format!("binary node {inner}'s children")),
            "{par}"
        );
    }

    /// A hierarchy whose inner nodes share children (a node with two parents, which
    /// `Bvh::validate` refuses but a caller may still hand over) is refused promptly,
    /// however many paths the sharing makes.
    #[test]
    fn shared_children_are_refused() {
        let mesh = random_soup(3000, 11, 10.0, 0.5);
        let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Aabb)).unwrap();
        let opts = WideOptions::default();
        let a = areas(&bvh);
        // A ladder 60 levels deep whose two rungs share their children: 2^60 paths.
        let mut dag = bvh.clone();
        let levels = 60;
        dag.nodes[0] = Node { first: 1, count: 0 };
        for l in 0..levels {
            for side in 0..2 {
                dag.nodes[2 * l + 1 + side] = if l + 1 == levels {
                    Node {
                        first: side as u32,
                        count: 1,
                    }
                } else {
                    Node {
                        first: 2 * l as u32 + 3,
                        count: 0,
                    }
                };
            }
        }
        for task in [usize::MAX / 4, 200] {
            let e = leaf_choice_by(&dag, &a, &opts, task).unwrap_err();
            assert!(e.contains("not stored in one run"), "{e}");
        }
        assert!(WideBvh::new(&dag, &opts).is_err());
    }

    /// The frame rule's sampled first estimate settles an axis aligned case and leaves
    /// an oriented one to the exact sums, and either way gives the exact rule's frames.
    #[test]
    fn sampled_frame_rule_agrees_with_the_exact_one() {
        let opts = WideOptions::default();
        let roof = corrugated_roof(RoofParams::default());
        for (mesh, settles) in [(random_soup(6000, 5, 10.0, 0.5), true), (roof, false)] {
            let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
            let a = areas(&bvh);
            let (ranges, leaf, _, split) = leaf_choice(&bvh, &a, &opts).unwrap();
            let (plans, _) = plan(&bvh, &leaf, &ranges, &split);
            let c = bvh.bounds.center();
            let rc = opts.rotation_cost;
            let (exact, by_sample) = choose_frames_by(&bvh, c, &plans, &ranges, rc, plans.len(), 1);
            assert!(!by_sample);
            let (sampled, by_sample) = choose_frames_by(&bvh, c, &plans, &ranges, rc, 16, 8);
            assert_eq!(by_sample, settles, "{}", mesh.name);
            assert!(sampled == exact, "{}", mesh.name);
            assert_eq!(
                exact.iter().all(|f| *f == IDENTITY),
                settles,
                "{}",
                mesh.name
            );
        }
    }
}
