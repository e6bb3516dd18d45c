//! `--a` and `--b`: a comma list of `key=value` pairs mapped onto the library's options.

use oabvh::build::ClusterBy;
use oabvh::{BuildOptions, Builder, HullKind, Preset, WideOptions};

/// The keys a settings list may hold.
pub const KEYS: &str = "preset, builder, hull, ploc_radius, cluster_by, top_split, reinsert, \
                        split_budget, max_leaf, tri_cost, rotation_cost";

/// One side of a comparison: how its hierarchy is built and collapsed.
#[derive(Clone, Debug)]
pub struct Settings {
    /// The list as given.
    pub text: String,
    /// The build.
    pub build: BuildOptions,
    /// The collapse into the wide form.
    pub wide: WideOptions,
}

impl Settings {
    /// Every option, resolved, on one line.
    pub fn describe(&self) -> String {
        let (b, w) = (&self.build, &self.wide);
        format!(
            "builder={} hull={} ploc_radius={} cluster_by={} top_split={} reinsert={} \
             split_budget={} max_leaf={} tri_cost={} rotation_cost={}",
            b.builder,
            b.hull,
            b.ploc.radius,
            b.ploc.cluster_by,
            b.top_split.fraction,
            b.top_split.reinsert,
            b.sbvh.split_budget,
            w.max_leaf,
            w.tri_cost,
            w.rotation_cost
        )
    }
}

/// Parses `preset=fast,hull=aabb,...`. The preset, wherever it is in the list, is the
/// starting point (balanced without one); the other keys change it in order.
pub fn parse(text: &str) -> Result<Settings, String> {
    let mut pairs = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (k, v) = item
            .split_once('=')
            .ok_or_else(|| format!("'{item}' is not key=value"))?;
        pairs.push((k.trim(), v.trim()));
    }
    let preset = match pairs.iter().rev().find(|(k, _)| *k == "preset") {
        Some((_, v)) => v.parse::<Preset>().map_err(|e| e.to_string())?,
        None => Preset::Balanced,
    };
    let mut s = Settings {
        text: text.to_string(),
        build: preset.options(),
        wide: WideOptions::default(),
    };
    for (k, v) in pairs {
        apply(&mut s, k, v).map_err(|e| format!("{k}={v}: {e}"))?;
    }
    Ok(s)
}

fn apply(s: &mut Settings, key: &str, v: &str) -> Result<(), String> {
    let (b, w) = (&mut s.build, &mut s.wide);
    match key {
        "preset" => {}
        "builder" => b.builder = v.parse::<Builder>().map_err(|e| e.to_string())?,
        "hull" => b.hull = v.parse::<HullKind>().map_err(|e| e.to_string())?,
        "cluster_by" => b.ploc.cluster_by = v.parse::<ClusterBy>().map_err(|e| e.to_string())?,
        "ploc_radius" => b.ploc.radius = number(v)?,
        "top_split" => b.top_split.fraction = number(v)?,
        "reinsert" => b.top_split.reinsert = number(v)?,
        "split_budget" => b.sbvh.split_budget = number(v)?,
        "max_leaf" => w.max_leaf = number(v)?,
        "tri_cost" => w.tri_cost = number(v)?,
        "rotation_cost" => w.rotation_cost = number(v)?,
        _ => return Err(format!("unknown key (expected one of {KEYS})")),
    }
    Ok(())
}

fn number<T: std::str::FromStr>(v: &str) -> Result<T, String> {
    v.parse()
        .map_err(|_| format!("'{v}' is not a valid number here"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preset_first_then_keys_in_order() {
        let s = parse("hull=aabb,preset=fast,ploc_radius=4,max_leaf=4").unwrap();
        assert_eq!(s.build.hull, HullKind::Aabb);
        assert_eq!(s.build.ploc.radius, 4);
        assert_eq!(s.build.ploc.cluster_by, ClusterBy::Aabb);
        let fast = oabvh::BuildOptions::fast();
        assert_eq!(s.build.top_split.fraction, fast.top_split.fraction);
        assert_eq!(s.build.top_split.reinsert, 0.0);
        assert_eq!(s.wide.max_leaf, 4);
        assert_eq!(parse("").unwrap().build.builder, Builder::Ploc);
    }

    #[test]
    fn bad_lists_are_refused() {
        assert!(parse("radius=4").unwrap_err().contains("unknown key"));
        assert!(parse("builder=bvh").is_err());
        assert!(parse("max_leaf=four").is_err());
        assert!(parse("fast").is_err());
    }
}
