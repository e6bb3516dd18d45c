use crate::bvh::HullKind;
use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

/// Which algorithm builds the hierarchy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Builder {
    /// PLOC: Morton-sorted clusters, windowed nearest-neighbour search, mutual pairs merge.
    Ploc,
    /// Exact agglomerative clustering: every cluster searches all others. Quadratic per
    /// round; for small meshes and as the quality reference.
    Reference,
    /// Top-down binned SAH over triangle centroids: the conventional baseline.
    Sah,
    /// Top-down binned SAH with spatial splits (Stich et al. 2009): a node may also be
    /// divided by a plane that cuts the triangles crossing it, which then sit in several
    /// leaves as pieces ([`BuildOptions::spatial_splits`]).
    Sbvh,
    /// Linear BVH: Morton order split at the codes' highest differing bit, no cost
    /// evaluated. The fastest build, the weakest hierarchy.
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

    /// The lower-case name used on the command line and in JSON.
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
        f.write_str(self.name())
    }
}

impl FromStr for Builder {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "ploc" => Ok(Builder::Ploc),
            "reference" => Ok(Builder::Reference),
            "sah" => Ok(Builder::Sah),
            "sbvh" => Ok(Builder::Sbvh),
            "lbvh" => Ok(Builder::Lbvh),
            _ => Err(format!(
                "unknown builder '{s}' (expected ploc, reference, sah, sbvh or lbvh)"
            )),
        }
    }
}

/// What the clustering builders (PLOC, the reference) compare when a cluster picks its
/// partner ([`BuildOptions::ploc_cluster`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ClusterBy {
    /// The merged hull of the kind being built (the default): an oriented build pairs
    /// clusters by the area of their merged oriented boxes.
    #[default]
    Hull,
    /// The merged axis aligned boxes; the hulls are then fitted to that tree, each to its
    /// node's whole set (for axis aligned builds the same as [`ClusterBy::Hull`]).
    Aabb,
}

impl ClusterBy {
    /// The name `--ploc-cluster` takes and the JSON reports.
    pub fn name(self) -> &'static str {
        match self {
            ClusterBy::Hull => "hull",
            ClusterBy::Aabb => "aabb",
        }
    }
}

impl fmt::Display for ClusterBy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ClusterBy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "hull" => Ok(ClusterBy::Hull),
            "aabb" => Ok(ClusterBy::Aabb),
            _ => Err(format!("unknown clustering '{s}' (expected hull or aabb)")),
        }
    }
}

/// The default [`BuildOptions::ploc_top_split`].
const TOP_DEFAULT: f32 = 0.25;

/// The default [`BuildOptions::reinsert`].
const REINSERT_DEFAULT: f32 = 0.2;

/// The default [`BuildOptions::block_split`].
const BLOCK_SPLIT_DEFAULT: usize = 0;

/// The default [`BuildOptions::spatial_splits`].
const SPATIAL_DEFAULT: f32 = 0.3;

/// A callback told the fraction of the build done, from 0 to 1.
pub type Progress = Arc<dyn Fn(f32) + Send + Sync>;

/// How to build a hierarchy.
#[derive(Clone)]
pub struct BuildOptions {
    /// The algorithm.
    pub builder: Builder,
    /// The hull type.
    pub hull: HullKind,
    /// PLOC: how many neighbours on each side, in Morton order, a cluster looks at.
    pub ploc_radius: usize,
    /// PLOC: clustering stops when this fraction of the triangle count is left as
    /// clusters (at most 1), and the tree above them is split top-down by binned SAH over
    /// their boxes; 0 clusters all the way to the root. The default, 0.25 (clusters of
    /// four triangles on average), traced the shared meshes' diffuse rays 1.07–1.13× and
    /// the corrugated roof's 1.24× as fast as 0, at the same OBB build time on dragon.
    pub ploc_top_split: f32,
    /// PLOC: at most this fraction of the nodes of the top split's tree (0 to 1) are
    /// taken out and put back where their boxes add the least area, those whose
    /// siblings leave the most of their parent's box unexplained first, until a batch of
    /// moves saves less than 0.01 % of the cost; where the first batch saves under 1 %
    /// or all of them under 2 %, the tree is kept as split (the bunny, dragon). 0
    /// reinserts none, and without a top split there is none. The default, 0.2, lowered
    /// the SAH cost of sponza's default hierarchy from 70.2 to 61.2 and sibenik's from
    /// 48.9 to 45.2; 0.5 lowers them 0.6–1.3 % further at 1.18–1.24× the build time,
    /// no faster to trace (README, What each lever did).
    pub reinsert: f32,
    /// PLOC and the reference builder: what a cluster's partner is chosen by. The
    /// default, [`ClusterBy::Hull`], pairs oriented builds by their merged oriented
    /// boxes; [`ClusterBy::Aabb`] clusters by axis aligned boxes and fits the oriented
    /// hulls to that tree afterwards: 0.65–0.76× the default's build time on the shared
    /// meshes at the same SAH cost within 0.7 %, traced 0.96–1.05× as fast there, but the
    /// corrugated roof's rays only 0.80–0.94× as fast (README, What each lever did).
    pub ploc_cluster: ClusterBy,
    /// PLOC: every subtree of at most this many triangles (up to 64; below 3 none) is
    /// rebuilt top-down by a full-sweep SAH that counts each side's triangles in blocks
    /// of four, so that the wide form's leaves are full blocks. 16 takes the wide form's
    /// leaves from 76–81 % to 88–89 % full on sponza and the bunny and traces diffuse
    /// rays 1.01–1.09× as fast on the shared meshes (the corrugated roof's 0.95–0.97×),
    /// at 1.13–1.28× the build time; so the default, 0, does none (README, How it
    /// works).
    pub block_split: usize,
    /// SBVH: spatial splits may add at most this fraction of the triangle count as pieces
    /// of cut triangles (at most 4; 0 makes it a plain binned SAH build). The default,
    /// 0.3, needs 3–7 % fewer node and triangle tests per diffuse ray than 0.1 on the
    /// architectural scenes (sponza 7 %), and 1 at most 0.6 % fewer than 0.3.
    pub spatial_splits: f32,
    /// OBB: a node keeps the axis aligned frame unless an oriented one has at most this
    /// fraction of its surface area.
    pub obb_keep_aabb_ratio: f32,
    /// Reference builder: refuse meshes with more triangles than this (it is quadratic).
    pub reference_max_triangles: usize,
    /// Called now and then with the fraction done.
    pub progress: Option<Progress>,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            builder: Builder::Ploc,
            hull: HullKind::Obb,
            ploc_radius: 8,
            ploc_top_split: TOP_DEFAULT,
            spatial_splits: SPATIAL_DEFAULT,
            reinsert: REINSERT_DEFAULT,
            ploc_cluster: ClusterBy::Hull,
            block_split: BLOCK_SPLIT_DEFAULT,
            obb_keep_aabb_ratio: 0.9,
            reference_max_triangles: 20_000,
            progress: None,
        }
    }
}

impl fmt::Debug for BuildOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("BuildOptions")
            .field("builder", &self.builder)
            .field("hull", &self.hull)
            .field("ploc_radius", &self.ploc_radius)
            .field("ploc_top_split", &self.ploc_top_split)
            .field("spatial_splits", &self.spatial_splits)
            .field("reinsert", &self.reinsert)
            .field("ploc_cluster", &self.ploc_cluster)
            .field("block_split", &self.block_split)
            .field("obb_keep_aabb_ratio", &self.obb_keep_aabb_ratio)
            .field("reference_max_triangles", &self.reference_max_triangles)
            .finish_non_exhaustive()
    }
}

impl BuildOptions {
    /// Options for a builder and hull, everything else default.
    pub fn new(builder: Builder, hull: HullKind) -> Self {
        Self {
            builder,
            hull,
            ..Self::default()
        }
    }

    /// PLOC: how many clusters are left to the top-down split for `n` triangles (1: none).
    pub(crate) fn top_clusters(&self, n: usize) -> usize {
        let f = if self.ploc_top_split.is_finite() {
            self.ploc_top_split.clamp(0.0, 1.0)
        } else {
            0.0
        };
        ((n as f64 * f as f64).ceil() as usize).clamp(1, n.max(1))
    }

    /// SBVH: how many pieces spatial splits may add for `n` triangles.
    pub(crate) fn spatial_budget(&self, n: usize) -> usize {
        let f = if self.spatial_splits.is_finite() {
            self.spatial_splits.clamp(0.0, 4.0)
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
