//! Binned SAH (Wald 2007) over boxes: the box centres are binned along each axis and the
//! boundary between bins with the least `count · area` on its two sides is chosen. Used
//! by PLOC's top split (over clusters) and by the spatial split builder (over pieces).

use glam::Vec3A;

/// Bins per axis at large nodes (fewer at small ones, see [`best`]): split over single
/// triangles, sponza's diffuse rays needed 75.5, 71.3, 63.4 and 62.7 node tests per ray
/// with 8, 16, 32 and 64 bins.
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
    pub const EMPTY: Bounds = Bounds {
        lo: Vec3A::INFINITY,
        hi: Vec3A::NEG_INFINITY,
    };

    #[inline(always)]
    pub fn grow(&mut self, lo: Vec3A, hi: Vec3A) {
        self.lo = self.lo.min(lo);
        self.hi = self.hi.max(hi);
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
    /// Twice the lowest centre, the bins' scale and the last bin (of `lo + hi`).
    origin: Vec3A,
    scale: Vec3A,
    top: Vec3A,
    /// The boxes (lo, hi) of the items going first and of the others.
    pub sides: [Bounds; 2],
}

impl Choice {
    /// Whether an item goes first.
    #[inline(always)]
    fn first<T: Binned>(&self, t: &T) -> bool {
        let k = ((t.lo() + t.hi() - self.origin) * self.scale)
            .min(self.top)
            .as_uvec3();
        k[self.axis] < self.boundary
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
    let (mut lo, mut hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
    for c in items.iter() {
        let c2 = c.lo() + c.hi();
        lo = lo.min(c2);
        hi = hi.max(c2);
    }
    let ext = hi - lo;
    let scale = Vec3A::select(ext.cmpgt(Vec3A::ZERO), N as f32 / ext, Vec3A::ZERO);
    let top = Vec3A::splat((N - 1) as f32);
    let mut bins = [[Bin::EMPTY; N]; 3];
    for c in items.iter() {
        let b = Bin {
            b: Bounds {
                lo: c.lo(),
                hi: c.hi(),
            },
            count: c.count(),
        };
        // Bin coordinates on all three axes at once (truncated towards zero).
        let k = ((b.b.lo + b.b.hi - lo) * scale).min(top).as_uvec3();
        for axis in 0..3 {
            bins[axis][k[axis] as usize].add(&b);
        }
    }
    let mut best: Option<Choice> = None;
    for (axis, bins) in bins.iter().enumerate() {
        if ext[axis] <= 0.0 {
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
                    origin: lo,
                    scale,
                    top,
                    sides: [left.b, r.b],
                });
            }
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
