//! Binned SAH (Wald 2007) over boxes: the box centres are binned along each axis and the
//! boundary between bins with the least `count · area` on its two sides is chosen. Used
//! by PLOC's top split (over clusters) and by the spatial split builder (over pieces).

use glam::Vec3A;

/// Bins per axis at large nodes (fewer at small ones, see [`best`]): 64, because the
/// node tests per ray kept falling from 8 bins up to 64, measured (docs/levers.md).
const BINS: usize = 64;

/// What is binned: a box, and how many triangles it stands for.
pub(crate) trait Binned {
    fn lo(&self) -> Vec3A;
    fn hi(&self) -> Vec3A;
    fn count(&self) -> u32;
}

/// A box as two SIMD vectors, growing: the unit of the binned costs.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bounds {
    pub lo: Vec3A,
    pub hi: Vec3A,
}

impl Bounds {
    /// The empty box: its infinities give way to whatever it grows by.
    pub const EMPTY: Bounds = Bounds {
        lo: Vec3A::INFINITY,
        hi: Vec3A::NEG_INFINITY,
    };

    /// Grows the box to hold the box `lo`–`hi`.
    #[inline(always)]
    pub fn grow(&mut self, lo: Vec3A, hi: Vec3A) {
        self.lo = self.lo.min(lo);
        self.hi = self.hi.max(hi);
    }

    /// The box of both.
    #[inline(always)]
    pub fn union(&self, o: &Bounds) -> Bounds {
        Bounds {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    /// Half the surface area (0 when empty), the unit of [`Choice::cost`].
    #[inline(always)]
    pub fn half_area(&self) -> f32 {
        let e = (self.hi - self.lo).max(Vec3A::ZERO);
        e.x * e.y + e.y * e.z + e.z * e.x
    }
}

/// A bin: the box of its items and their triangle count.
#[derive(Clone, Copy)]
struct Bin {
    b: Bounds,
    count: u32,
}

impl Bin {
    const EMPTY: Bin = Bin {
        b: Bounds::EMPTY,
        count: 0,
    };

    #[inline(always)]
    fn add(&mut self, o: &Bin) {
        self.b.grow(o.b.lo, o.b.hi);
        self.count += o.count;
    }
}

/// The best split found: its cost (Σ count · half area over the two sides), where it is,
/// and the two sides' boxes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Choice {
    pub cost: f32,
    axis: usize,
    boundary: u32,
    grid: Grid,
    /// The boxes (lo, hi) of the items going first and of the others.
    pub sides: [Bounds; 2],
}

impl Choice {
    /// Whether an item goes first.
    #[inline(always)]
    pub(crate) fn first<T: Binned>(&self, t: &T) -> bool {
        self.grid.bin(t.lo(), t.hi())[self.axis] < self.boundary
    }
}

/// Where items fall among `N` bins per axis over their centres' range (of `lo + hi`,
/// twice the centre, which is exact).
#[derive(Clone, Copy, Debug)]
struct Grid {
    /// The lowest `lo + hi`, its range, the bins per unit and the last bin.
    origin: Vec3A,
    ext: Vec3A,
    scale: Vec3A,
    top: Vec3A,
}

impl Grid {
    fn new<const N: usize, T: Binned>(items: &[T]) -> Self {
        let (mut lo, mut hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        for c in items.iter() {
            let c2 = c.lo() + c.hi();
            lo = lo.min(c2);
            hi = hi.max(c2);
        }
        let ext = hi - lo;
        Grid {
            origin: lo,
            ext,
            scale: Vec3A::select(ext.cmpgt(Vec3A::ZERO), N as f32 / ext, Vec3A::ZERO),
            top: Vec3A::splat((N - 1) as f32),
        }
    }

    /// A box's bin on all three axes at once (truncated towards zero).
    #[inline(always)]
    fn bin(&self, lo: Vec3A, hi: Vec3A) -> glam::UVec3 {
        ((lo + hi - self.origin) * self.scale)
            .min(self.top)
            .as_uvec3()
    }
}

/// The best binned split of `items`, or `None` where none separates them (all centres in
/// one bin).
pub(crate) fn best<T: Binned>(items: &[T]) -> Option<Choice> {
    // Bins for up to as many items (at most BINS): at the small nodes, which are most
    // nodes, clearing and sweeping 64 bins cost more than the binning.
    match items.len() {
        0..=4 => best_in::<4, T>(items),
        5..=16 => best_in::<16, T>(items),
        _ => best_in::<BINS, T>(items),
    }
}

/// [`best`] with `N` bins per axis.
pub(crate) fn best_in<const N: usize, T: Binned>(items: &[T]) -> Option<Choice> {
    let grid = Grid::new::<N, T>(items);
    if items.len() <= SPARSE_MAX {
        best_sparse(items, grid)
    } else {
        best_dense::<N, T>(items, grid)
    }
}

/// [`best_in`] by clearing, filling and sweeping all `N` bins of each axis.
fn best_dense<const N: usize, T: Binned>(items: &[T], grid: Grid) -> Option<Choice> {
    let mut bins = [[Bin::EMPTY; N]; 3];
    for c in items.iter() {
        let b = Bin {
            b: Bounds {
                lo: c.lo(),
                hi: c.hi(),
            },
            count: c.count(),
        };
        let k = grid.bin(b.b.lo, b.b.hi);
        for axis in 0..3 {
            bins[axis][k[axis] as usize].add(&b);
        }
    }
    let mut best: Option<Choice> = None;
    for (axis, bins) in bins.iter().enumerate() {
        if grid.ext[axis] <= 0.0 {
            continue;
        }
        // Everything from bin k on.
        let mut right = [Bin::EMPTY; N];
        let mut acc = Bin::EMPTY;
        for k in (1..N).rev() {
            acc.add(&bins[k]);
            right[k] = acc;
        }
        let mut left = Bin::EMPTY;
        for k in 1..N {
            left.add(&bins[k - 1]);
            let r = &right[k];
            if left.count == 0 || r.count == 0 {
                continue;
            }
            let cost = left.count as f32 * left.b.half_area() + r.count as f32 * r.b.half_area();
            if best.is_none_or(|b| cost < b.cost) {
                best = Some(Choice {
                    cost,
                    axis,
                    boundary: k as u32,
                    grid,
                    sides: [left.b, r.b],
                });
            }
        }
    }
    best
}

/// Up to this many items, [`best_in`] sweeps only the bins they occupy.
const SPARSE_MAX: usize = 16;

/// [`best_in`]'s choice, found by sweeping only the occupied bins, in order: every
/// boundary between two consecutive occupied bins splits the items alike and costs the
/// same (the bins between are empty, and boxes grow by exact minima and maxima), and the
/// dense sweep keeps the first of equal costs, the boundary just after the lower bin. So
/// the same choice, bit for bit, without clearing and sweeping all the bins of a small
/// node (most nodes are small).
fn best_sparse<T: Binned>(items: &[T], grid: Grid) -> Option<Choice> {
    let n = items.len();
    // Each item's bins (all three axes) and its bin entry, computed once.
    let mut all = [(glam::UVec3::ZERO, Bin::EMPTY); SPARSE_MAX];
    for (e, c) in all.iter_mut().zip(items) {
        let b = Bounds {
            lo: c.lo(),
            hi: c.hi(),
        };
        *e = (
            grid.bin(b.lo, b.hi),
            Bin {
                b,
                count: c.count(),
            },
        );
    }
    let mut keyed = [(0u32, Bin::EMPTY); SPARSE_MAX];
    let mut best: Option<Choice> = None;
    for axis in 0..3 {
        if grid.ext[axis] <= 0.0 {
            continue;
        }
        for (e, (k, bin)) in keyed.iter_mut().zip(&all[..n]) {
            *e = (k[axis], *bin);
        }
        let keyed = &mut keyed[..n];
        keyed.sort_unstable_by_key(|e| e.0);
        // Everything from item i on, for the boundaries at the starts of bins.
        let mut right = [Bin::EMPTY; SPARSE_MAX];
        let mut acc = Bin::EMPTY;
        for i in (0..n).rev() {
            acc.add(&keyed[i].1);
            right[i] = acc;
        }
        let mut left = Bin::EMPTY;
        for i in 0..n {
            if i > 0 && keyed[i].0 != keyed[i - 1].0 {
                let r = &right[i];
                if left.count > 0 && r.count > 0 {
                    let cost =
                        left.count as f32 * left.b.half_area() + r.count as f32 * r.b.half_area();
                    if best.is_none_or(|b| cost < b.cost) {
                        best = Some(Choice {
                            cost,
                            axis,
                            boundary: keyed[i - 1].0 + 1,
                            grid,
                            sides: [left.b, r.b],
                        });
                    }
                }
            }
            left.add(&keyed[i].1);
        }
    }
    best
}

/// Puts the items `choice` sends first before the others; returns how many go first.
pub(crate) fn partition<T: Binned>(items: &mut [T], choice: &Choice) -> usize {
    let mut i = 0;
    for j in 0..items.len() {
        if choice.first(&items[j]) {
            items.swap(i, j);
            i += 1;
        }
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    struct Item(Vec3A, Vec3A, u32);

    impl Binned for Item {
        fn lo(&self) -> Vec3A {
            self.0
        }
        fn hi(&self) -> Vec3A {
            self.1
        }
        fn count(&self) -> u32 {
            self.2
        }
    }

    /// The occupied-bin sweep makes the dense sweep's choice, bit for bit: on random
    /// boxes, on boxes whose centres often share a bin or coincide (ties), on flat axes.
    #[test]
    fn sparse_sweep_equals_dense_sweep() {
        let mut rng = Rng::new(11);
        let mut compared = 0;
        for round in 0..3000 {
            let n = 2 + round % (SPARSE_MAX - 1);
            let spacing = [4.0, 64.0, 1e6][round % 3];
            let items: Vec<Item> = (0..n)
                .map(|_| {
                    let mut p = || (rng.f32() * spacing).floor() / spacing;
                    let c = Vec3A::new(p(), if round % 5 == 0 { 0.5 } else { p() }, p());
                    let h = Vec3A::new(rng.f32(), rng.f32(), rng.f32()) * 0.1;
                    Item(c - h, c + h, 1 + (round % 3) as u32)
                })
                .collect();
            let key = |c: &Choice| {
                (
                    c.cost.to_bits(),
                    c.axis,
                    c.boundary,
                    c.sides.map(|b| (b.lo.to_array(), b.hi.to_array())),
                )
            };
            let (g32, g4) = (Grid::new::<32, _>(&items), Grid::new::<4, _>(&items));
            for (dense, grid) in [
                (best_dense::<32, _>(&items, g32), g32),
                (best_dense::<4, _>(&items, g4), g4),
            ] {
                let sparse = best_sparse(&items, grid);
                assert_eq!(
                    dense.as_ref().map(key),
                    sparse.as_ref().map(key),
                    "round {round}"
                );
                compared += dense.is_some() as u32;
            }
        }
        assert!(compared > 4000, "only {compared} splits compared");
    }
}
