//! What a build is asked for: a preset, the builder and hull, and advanced settings
//! grouped by the stage they belong to.

use crate::bvh::HullKind;
use crate::error::Error;
use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

/// Which algorithm builds the hierarchy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Builder {
    /// PLOC (Meister and Bittner 2018): Morton-sorted clusters, a windowed
    /// nearest-neighbour search, mutual pairs merge; the tree above the last clusters is
    /// split top-down ([`TopSplitConfig`]).
    Ploc,
    /// Exact agglomerative clustering (Walter et al. 2008): every cluster searches all
    /// others. Quadratic per round; for small meshes and as the quality reference.
    Reference,
    /// Top-down binned SAH over triangle centroids (Wald 2007): the conventional baseline.
    Sah,
    /// Binned SAH with spatial splits (Stich et al. 2009): a node may also be divided by
    /// a plane that cuts the triangles crossing it, which then sit in several leaves as
    /// pieces ([`SbvhConfig`]).
    Sbvh,
    /// Linear BVH (Lauterbach et al. 2009): Morton order split at the codes' highest
    /// differing bit, no cost evaluated. The fastest build, the weakest hierarchy.
    Lbvh,
}

impl Builder {
    /// Every builder, in the order the tools list them (the default first).
    pub const ALL: [Builder; 5] = [
        Builder::Ploc,
        Builder::Sah,
        Builder::Sbvh,
        Builder::Lbvh,
        Builder::Reference,
    ];

    /// The lower-case name, as [`FromStr`] reads it.
    pub fn name(self) -> &'static str {
        match self {
            Builder::Ploc => "ploc",
            Builder::Reference => "reference",
            Builder::Sah => "sah",
            Builder::Sbvh => "sbvh",
            Builder::Lbvh => "lbvh",
        }
    }
}

impl fmt::Display for Builder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl FromStr for Builder {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        Builder::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| {
                Error::Unsupported(format!(
                    "unknown builder '{s}' (expected ploc, reference, sah, sbvh or lbvh)"
                ))
            })
    }
}

/// What the clustering builders (PLOC, the reference) compare when a cluster picks its
/// partner.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ClusterBy {
    /// The merged hull of the kind being built: an oriented build pairs clusters by the
    /// area of their merged oriented boxes.
    #[default]
    Hull,
    /// The merged axis aligned boxes; the hulls are then fitted to that tree, each to its
    /// node's whole set (for axis aligned builds the same as [`ClusterBy::Hull`]).
    Aabb,
}

impl ClusterBy {
    /// The lower-case name, as [`FromStr`] reads it.
    pub fn name(self) -> &'static str {
        match self {
            ClusterBy::Hull => "hull",
            ClusterBy::Aabb => "aabb",
        }
    }
}

impl fmt::Display for ClusterBy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl FromStr for ClusterBy {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "hull" => Ok(ClusterBy::Hull),
            "aabb" => Ok(ClusterBy::Aabb),
            _ => Err(Error::Unsupported(format!(
                "unknown clustering '{s}' (expected hull or aabb)"
            ))),
        }
    }
}

/// The named starting points of [`BuildOptions`], from the quickest build to the
/// hierarchy that traces fastest.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Preset {
    /// [`BuildOptions::fast`].
    Fast,
    /// [`BuildOptions::balanced`], the default.
    #[default]
    Balanced,
    /// [`BuildOptions::high_quality`].
    HighQuality,
}

impl Preset {
    /// Every preset, quickest build first.
    pub const ALL: [Preset; 3] = [Preset::Fast, Preset::Balanced, Preset::HighQuality];

    /// The name [`FromStr`] reads: `fast`, `balanced` or `high-quality`.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Fast => "fast",
            Preset::Balanced => "balanced",
            Preset::HighQuality => "high-quality",
        }
    }

    /// The options this preset stands for.
    pub fn options(self) -> BuildOptions {
        match self {
            Preset::Fast => BuildOptions::fast(),
            Preset::Balanced => BuildOptions::balanced(),
            Preset::HighQuality => BuildOptions::high_quality(),
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl FromStr for Preset {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                Error::Unsupported(format!(
                    "unknown preset '{s}' (expected fast, balanced or high-quality)"
                ))
            })
    }
}

/// PLOC's clustering stage (Meister and Bittner 2018).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct PlocConfig {
    /// How many neighbours on each side, in Morton order, a cluster compares when it
    /// picks its partner (at least 1). Larger finds better partners and builds slower.
    pub radius: usize,
    /// What a cluster's partner is chosen by (PLOC and the reference builder).
    pub cluster_by: ClusterBy,
}

impl Default for PlocConfig {
    fn default() -> Self {
        Self {
            radius: 8,
            cluster_by: ClusterBy::Hull,
        }
    }
}

/// PLOC's top split: clustering stops early and the tree above the last clusters is
/// built top-down by binned SAH over their boxes, then improved by reinsertion (Bittner,
/// Hapala and Havran 2013).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct TopSplitConfig {
    /// Clustering stops when this fraction of the triangle count is left as clusters (0
    /// to 1); 0 clusters all the way to the root and leaves nothing to split.
    pub fraction: f32,
    /// At most this fraction of the split tree's nodes (0 to 1) are taken out and put
    /// back where their boxes add the least area, until a batch of moves no longer pays;
    /// 0 reinserts none.
    pub reinsert: f32,
}

impl Default for TopSplitConfig {
    fn default() -> Self {
        Self {
            fraction: 0.5,
            reinsert: 0.2,
        }
    }
}

/// The spatial splits of [`Builder::Sbvh`] (Stich et al. 2009).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct SbvhConfig {
    /// Spatial splits may add at most this fraction of the triangle count as pieces of
    /// cut triangles (0 to 4; 0 makes it a plain binned SAH build).
    pub split_budget: f32,
}

impl Default for SbvhConfig {
    fn default() -> Self {
        Self { split_budget: 0.3 }
    }
}

/// The exact agglomerative builder, [`Builder::Reference`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct ReferenceConfig {
    /// Meshes with more triangles than this are refused: the builder is quadratic per
    /// round.
    pub max_triangles: usize,
}

impl Default for ReferenceConfig {
    fn default() -> Self {
        Self {
            max_triangles: 20_000,
        }
    }
}

/// A callback told the fraction of the build done, from 0 to 1.
pub type Progress = Arc<dyn Fn(f32) + Send + Sync>;

/// How to build a hierarchy: start from a preset ([`BuildOptions::fast`],
/// [`BuildOptions::balanced`], [`BuildOptions::high_quality`]), change the hull or the
/// builder if need be, and reach the stage settings only for experiments.
///
/// ```
/// use oabvh::{BuildOptions, HullKind};
/// let mut opts = BuildOptions::fast().with_hull(HullKind::Aabb);
/// opts.ploc.radius = 4;
/// # let _ = opts;
/// ```
#[derive(Clone)]
#[non_exhaustive]
pub struct BuildOptions {
    /// The algorithm.
    pub builder: Builder,
    /// The hull type.
    pub hull: HullKind,
    /// PLOC's clustering (and the reference builder's choice of partner).
    pub ploc: PlocConfig,
    /// PLOC's top-down split of the tree above its last clusters.
    pub top_split: TopSplitConfig,
    /// SBVH's spatial splits.
    pub sbvh: SbvhConfig,
    /// The reference builder's size limit.
    pub reference: ReferenceConfig,
    /// Called now and then with the fraction done.
    pub progress: Option<Progress>,
}

impl Default for BuildOptions {
    /// [`BuildOptions::balanced`].
    fn default() -> Self {
        Self::balanced()
    }
}

impl fmt::Debug for BuildOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("BuildOptions")
            .field("builder", &self.builder)
            .field("hull", &self.hull)
            .field("ploc", &self.ploc)
            .field("top_split", &self.top_split)
            .field("sbvh", &self.sbvh)
            .field("reference", &self.reference)
            .finish_non_exhaustive()
    }
}

impl BuildOptions {
    /// The default: PLOC with oriented boxes, clustered by their merged oriented boxes,
    /// with a top split and reinsertion.
    pub fn balanced() -> Self {
        Self {
            builder: Builder::Ploc,
            hull: HullKind::Obb,
            ploc: PlocConfig::default(),
            top_split: TopSplitConfig::default(),
            sbvh: SbvhConfig::default(),
            reference: ReferenceConfig::default(),
            progress: None,
        }
    }

    /// A quicker build for scenes rebuilt often: PLOC with a search radius of 2,
    /// clustered by axis aligned boxes (oriented hulls, where asked for, fitted to that
    /// tree afterwards), the top split over a quarter of the triangles (the balanced
    /// preset's half costs build time) and no reinsertion. The top split stays:
    /// clustering to the root instead saves little build time and leaves a tree that
    /// needs up to a third more tests per ray (docs/levers.md).
    pub fn fast() -> Self {
        let mut o = Self::balanced();
        o.ploc = PlocConfig {
            radius: 2,
            cluster_by: ClusterBy::Aabb,
        };
        o.top_split = TopSplitConfig {
            fraction: 0.25,
            reinsert: 0.0,
        };
        o
    }

    /// The fewest tests per ray, for the slowest build: binned SAH with spatial splits
    /// (Stich et al. 2009) and oriented boxes.
    pub fn high_quality() -> Self {
        Self {
            builder: Builder::Sbvh,
            ..Self::balanced()
        }
    }

    /// The balanced settings for a chosen builder and hull.
    pub fn new(builder: Builder, hull: HullKind) -> Self {
        Self {
            builder,
            hull,
            ..Self::balanced()
        }
    }

    /// The same options with another hull type.
    pub fn with_hull(self, hull: HullKind) -> Self {
        Self { hull, ..self }
    }

    /// The same options with another builder.
    pub fn with_builder(self, builder: Builder) -> Self {
        Self { builder, ..self }
    }

    /// The same options, with `progress` told the fraction done now and then.
    pub fn with_progress(self, progress: Progress) -> Self {
        Self {
            progress: Some(progress),
            ..self
        }
    }

    /// PLOC: how many clusters are left to the top-down split for `n` triangles (1: none).
    pub(crate) fn top_clusters(&self, n: usize) -> usize {
        let f = if self.top_split.fraction.is_finite() {
            self.top_split.fraction.clamp(0.0, 1.0)
        } else {
            0.0
        };
        ((n as f64 * f as f64).ceil() as usize).clamp(1, n.max(1))
    }

    /// SBVH: how many pieces spatial splits may add for `n` triangles.
    pub(crate) fn spatial_budget(&self, n: usize) -> usize {
        let f = if self.sbvh.split_budget.is_finite() {
            self.sbvh.split_budget.clamp(0.0, 4.0)
        } else {
            0.0
        };
        (n as f64 * f as f64) as usize
    }

    pub(crate) fn report(&self, fraction: f32) {
        if let Some(p) = &self.progress {
            p(fraction.clamp(0.0, 1.0));
        }
    }
}
