//! The `oabvh` binary against SPEC.md: outputs, exit codes and error messages.

use oabvh::brute::brute_force_intersect;
use oabvh::rays::random_rays;
use oabvh::Counters;
use oabvh::Mesh;
use std::path::PathBuf;
use std::process::{Command, Output};

fn oabvh(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_oabvh"))
        .args(args)
        .output()
        .expect("runs")
}

fn teapot() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../oabvh/assets/teapot.obj")
        .display()
        .to_string()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("oabvh-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn build_json_has_the_spec_keys() {
    for (hull, builder) in [
        ("obb", "ploc"),
        ("aabb", "sah"),
        ("obb", "reference"),
        ("aabb", "lbvh"),
    ] {
        let out = oabvh(&[
            "build",
            &teapot(),
            "--json",
            "--hull",
            hull,
            "--builder",
            builder,
            "--threads",
            "1",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for key in [
            "triangles",
            "nodes",
            "leaves",
            "depth",
            "build_ms",
            "sah_cost",
            "hull",
            "builder",
            "threads",
        ] {
            assert!(v.get(key).is_some(), "missing {key}: {v}");
        }
        assert_eq!(v["triangles"], 992);
        assert_eq!(v["nodes"], 2 * 992 - 1);
        assert_eq!(v["hull"], hull);
        assert_eq!(v["builder"], builder);
        assert_eq!(v["threads"], 1);
        assert!(v["sah_cost"].as_f64().unwrap() > 1.0);
    }
}

/// `oabvh build --json` of the teapot with `extra` arguments, which must succeed.
fn teapot_build_json(extra: &[&str]) -> serde_json::Value {
    build_json(&teapot(), extra)
}

/// `oabvh build --json` of `mesh` with `extra` arguments, which must succeed.
fn build_json(mesh: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["build", "--json", mesh];
    args.extend_from_slice(extra);
    let out = oabvh(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `--ploc-radius` reaches the builder: the default is 8, and other radii build other
/// (valid) trees of the same mesh.
#[test]
fn ploc_radius_sets_the_search_window() {
    let sah = |extra: &[&str]| {
        let mut args = vec!["--hull", "aabb"];
        args.extend_from_slice(extra);
        let v = teapot_build_json(&args);
        (
            v["ploc_radius"].as_u64().unwrap(),
            v["sah_cost"].as_f64().unwrap(),
        )
    };
    let default = sah(&[]);
    assert_eq!(default, sah(&["--ploc-radius", "8"]));
    assert_eq!(default.0, 8);
    let narrow = sah(&["--ploc-radius", "1"]);
    let wide = sah(&["--ploc-radius", "64"]);
    assert_eq!((narrow.0, wide.0), (1, 64));
    assert!(
        narrow.1 != default.1 && wide.1 != default.1,
        "radii 1, 8 and 64 gave SAH costs {}, {} and {}",
        narrow.1,
        default.1,
        wide.1
    );
}

/// `--ploc-top-split` reaches the builder: the JSON reports it, 0 (clustering to the root)
/// and 1 (the split over single triangles) build other trees than the default, and values
/// outside 0 to 1 are refused with a message.
#[test]
fn ploc_top_split_reaches_the_builder() {
    let built = |extra: &[&str]| {
        let v = teapot_build_json(extra);
        (
            v["ploc_top_split"].as_f64().unwrap(),
            v["sah_cost"].as_f64().unwrap(),
        )
    };
    let default = built(&[]);
    assert_eq!(default.0, 0.5);
    assert_eq!(default, built(&["--ploc-top-split", "0.5"]));
    let (none, all) = (
        built(&["--ploc-top-split", "0"]),
        built(&["--ploc-top-split", "1"]),
    );
    assert_eq!((none.0, all.0), (0.0, 1.0));
    assert!(
        none.1 != default.1 && all.1 != default.1,
        "top splits 0, 0.5 and 1 gave SAH costs {}, {} and {}",
        none.1,
        default.1,
        all.1
    );
    let t = teapot();
    for bad in ["1.5", "-0.1", "half", "NaN"] {
        let flag = format!("--ploc-top-split={bad}");
        let out = oabvh(&["build", &t, &flag]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("from 0 to 1"), "{bad}: {err}");
    }
}

/// The library's clutter room (large walls over small triangles) written as an OBJ file
/// `name`; returns the mesh and the file's path.
fn room_file(name: &str) -> (oabvh::Mesh, String) {
    let mesh = oabvh::mesh::clutter_room(3000, 21);
    let mut obj: String = mesh
        .positions
        .iter()
        .map(|p| format!("v {} {} {}\n", p.x, p.y, p.z))
        .collect();
    for t in &mesh.triangles {
        obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    let room = tmp(name);
    std::fs::write(&room, obj).unwrap();
    (mesh, room.to_str().unwrap().to_string())
}

/// `--reinsert` reaches the builder: the JSON reports it, on the clutter room (where it
/// moves subtrees) 0 builds another tree than the default, and values outside 0 to 1
/// are refused with a message.
#[test]
fn reinsert_reaches_the_builder() {
    let (_, t) = room_file("reinsert-room.obj");
    let built = |extra: &[&str]| {
        let v = build_json(&t, extra);
        (
            v["reinsert"].as_f64().unwrap(),
            v["sah_cost"].as_f64().unwrap(),
        )
    };
    let (default, none) = (built(&[]), built(&["--reinsert", "0"]));
    assert_eq!((default.0, none.0), (0.2, 0.0));
    assert!(
        default.1 < none.1,
        "SAH cost {} with, {} without",
        default.1,
        none.1
    );
    for bad in ["1.5", "-0.1", "some", "NaN"] {
        let flag = format!("--reinsert={bad}");
        let out = oabvh(&["build", &t, &flag]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("from 0 to 1"), "{bad}: {err}");
    }
}

/// `--ploc-cluster` reaches the builder: the JSON reports it; clustering the room by
/// axis aligned boxes builds an oriented hierarchy over the axis aligned build's tree
/// (the same depth, a lower SAH cost than its boxes', another than the default's), and
/// an unknown value is refused with a message naming the choices.
#[test]
fn ploc_cluster_reaches_the_builder() {
    let (_, t) = room_file("cluster-room.obj");
    let default = build_json(&t, &[]);
    let boxes = build_json(&t, &["--ploc-cluster", "aabb"]);
    let aabb = build_json(&t, &["--hull", "aabb"]);
    assert_eq!(default["ploc_cluster"], "hull");
    assert_eq!(boxes["ploc_cluster"], "aabb");
    assert_eq!(boxes["hull"], "obb");
    assert_eq!(boxes["depth"], aabb["depth"]);
    let sah = |v: &serde_json::Value| v["sah_cost"].as_f64().unwrap();
    assert!(sah(&boxes) != sah(&default) && sah(&boxes) < sah(&aabb));
    let out = oabvh(&["build", &t, "--ploc-cluster", "boxes"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("expected hull or aabb"), "{err}");
}

/// `--preset` picks the whole build: the JSON reports the preset and the settings it
/// stands for, `--builder` and the stage flags change them, and an unknown name is bad
/// usage.
#[test]
fn presets_reach_the_builder() {
    let (_, t) = room_file("preset-room.obj");
    let balanced = build_json(&t, &[]);
    let fast = build_json(&t, &["--preset", "fast"]);
    let high = build_json(&t, &["--preset", "high-quality"]);
    assert_eq!(balanced["preset"], "balanced");
    assert_eq!(
        (&balanced["builder"], &balanced["hull"]),
        (&"ploc".into(), &"obb".into())
    );
    assert_eq!(fast["preset"], "fast");
    assert_eq!(fast["ploc_radius"], 2);
    assert_eq!(fast["ploc_cluster"], "aabb");
    assert_eq!(fast["ploc_top_split"], 0.25);
    assert_eq!(fast["reinsert"], 0.0);
    assert_eq!(high["builder"], "sbvh");
    // Spatial splits cut some of the room's triangles into pieces.
    assert!(
        high["references"].as_u64() > high["triangles"].as_u64(),
        "{high}"
    );
    for v in [&fast, &high] {
        assert_eq!(v["triangles"], balanced["triangles"]);
        assert!(v["sah_cost"] != balanced["sah_cost"], "{v}");
    }
    let changed = build_json(&t, &["--preset", "fast", "--ploc-radius", "8"]);
    assert_eq!(changed["ploc_radius"], 8);
    assert_eq!(changed["ploc_cluster"], "aabb");
    let out = oabvh(&["build", &t, "--preset", "slow"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("expected fast, balanced or high-quality"),
        "{err}"
    );
}

/// `--builder sbvh` cuts triangles within `--spatial-splits` (none for 0), traces
/// exactly as brute force, and its pieces survive a saved file.
#[test]
fn sbvh_cuts_within_its_budget_and_traces_exactly() {
    // The library's clutter room, where large walls over small triangles get cut.
    let (mesh, t) = room_file("room.obj");
    let n = mesh.len() as u64;
    let refs = |extra: &[&str]| {
        let mut args = vec!["--builder", "sbvh"];
        args.extend_from_slice(extra);
        let v = build_json(&t, &args);
        assert_eq!(v["triangles"], n);
        (
            v["spatial_splits"].as_f64().unwrap(),
            v["references"].as_u64().unwrap(),
        )
    };
    let (budget, cut) = refs(&[]);
    assert_eq!(budget, 0.3);
    assert!(
        cut > n && cut as f64 <= n as f64 * 1.3,
        "{cut} pieces of {n}"
    );
    assert_eq!(refs(&["--spatial-splits", "0"]), (0.0, n));
    for bad in ["4.5", "-1", "many", "NaN"] {
        let flag = format!("--spatial-splits={bad}");
        let out = oabvh(&["build", &t, "--builder", "sbvh", &flag]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("from 0 to 4"), "{bad}: {err}");
    }
    let rays = random_rays(&mesh, 2000, 4);
    let text: String = rays
        .iter()
        .map(|r| {
            let (o, d) = (r.origin, r.dir);
            format!("{} {} {} {} {} {}\n", o.x, o.y, o.z, d.x, d.y, d.z)
        })
        .collect();
    let ray_file = tmp("sbvh_rays.txt");
    std::fs::write(&ray_file, &text).unwrap();
    let bvh_file = tmp("room.oabvh");
    let split = ["--builder", "sbvh"];
    let mut args = vec!["build", &t, "-o", bvh_file.to_str().unwrap()];
    args.extend(split);
    assert!(oabvh(&args).status.success());
    let rays_arg = ray_file.to_str().unwrap();
    let mut args = vec!["trace", &t, "--rays", rays_arg];
    args.extend(split);
    let built = oabvh(&args);
    let saved = oabvh(&[
        "trace",
        &t,
        "--rays",
        rays_arg,
        "--bvh",
        bvh_file.to_str().unwrap(),
    ]);
    assert!(built.status.success() && saved.status.success());
    assert_eq!(built.stdout, saved.stdout);
    let tris = mesh.prepared_triangles();
    let lines = String::from_utf8(built.stdout).unwrap();
    let mut hits = 0;
    for (line, r) in lines.lines().zip(&rays) {
        let want = match brute_force_intersect(&tris, r, &mut Counters::default()) {
            Some(h) => {
                hits += 1;
                format!("{} {:e}", h.prim, h.t)
            }
            None => "-1 inf".into(),
        };
        let mut it = line.split(' ');
        let (p, t): (&str, f32) = (it.next().unwrap(), it.next().unwrap().parse().unwrap());
        assert_eq!(format!("{p} {t:e}"), want, "{line}");
    }
    assert_eq!(lines.lines().count(), rays.len());
    assert!(hits > 200 && hits < rays.len(), "{hits} hits");
}

#[test]
fn build_prints_a_summary() {
    let out = oabvh(&["build", &teapot()]);
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(
        s.contains("triangles  992") && s.contains("ploc+obb") && s.contains("SAH cost"),
        "{s}"
    );
}

#[test]
fn trace_matches_brute_force_and_reports_stats() {
    let mesh = Mesh::load(teapot()).unwrap();
    let rays = random_rays(&mesh, 3000, 9);
    let mut text = String::from("# ox oy oz dx dy dz [tmin tmax]\n\n");
    for (i, r) in rays.iter().enumerate() {
        let o = r.origin;
        let d = r.dir;
        if i % 3 == 0 {
            text += &format!(
                "{} {} {} {} {} {} 0.5 {}\n",
                o.x, o.y, o.z, d.x, d.y, d.z, 40.0
            );
        } else {
            text += &format!("{} {} {} {} {} {}\n", o.x, o.y, o.z, d.x, d.y, d.z);
        }
    }
    let ray_file = tmp("rays.txt");
    std::fs::write(&ray_file, &text).unwrap();
    let parsed = oabvh::io::parse_rays("rays", &text).unwrap();
    let tris = mesh.prepared_triangles();
    for (hull, traversal) in [
        ("obb", "wide"),
        ("aabb", "wide"),
        ("obb", "binary"),
        ("aabb", "binary"),
    ] {
        let out = oabvh(&[
            "trace",
            &teapot(),
            "--rays",
            ray_file.to_str().unwrap(),
            "--hull",
            hull,
            "--traversal",
            traversal,
            "--stats",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let lines: Vec<String> = String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(String::from)
            .collect();
        assert_eq!(lines.len(), rays.len());
        let mut hits = 0;
        for (line, r) in lines.iter().zip(&parsed) {
            let want = brute_force_intersect(&tris, r, &mut Counters::default());
            let mut it = line.split(' ');
            let prim: i64 = it.next().unwrap().parse().unwrap();
            let t: f32 = it.next().unwrap().parse().unwrap();
            match want {
                Some(h) => {
                    hits += 1;
                    assert_eq!(prim, h.prim as i64, "{line}");
                    assert_eq!(t, h.t, "{line}");
                }
                None => assert_eq!(line, "-1 inf"),
            }
        }
        assert!(hits > 500 && hits < rays.len());
        let stats: serde_json::Value =
            serde_json::from_str(String::from_utf8(out.stderr).unwrap().trim()).unwrap();
        for key in [
            "rays",
            "node_tests_per_ray",
            "tri_tests_per_ray",
            "build_ms",
            "trace_ms",
            "threads",
        ] {
            assert!(stats.get(key).is_some(), "missing {key}: {stats}");
        }
        assert_eq!(stats["rays"], rays.len());
        let want = if traversal == "wide" {
            "wide8"
        } else {
            "binary"
        };
        assert_eq!(stats["traversal"], want);
        assert!(
            stats["tri_tests_per_ray"].as_f64().unwrap() < 100.0,
            "{stats}"
        );
    }
}

#[test]
fn saved_hierarchy_traces_the_same() {
    let bvh_file = tmp("teapot.oabvh");
    let out = oabvh(&["build", &teapot(), "-o", bvh_file.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ray_file = tmp("one_ray.txt");
    std::fs::write(&ray_file, "0 20 0 0 -1 0\n0 0 30 0 0 -1\n").unwrap();
    let teapot_path = teapot();
    let png = tmp("refused.png");
    let a = oabvh(&["trace", &teapot_path, "--rays", ray_file.to_str().unwrap()]);
    let b = oabvh(&[
        "trace",
        &teapot_path,
        "--rays",
        ray_file.to_str().unwrap(),
        "--bvh",
        bvh_file.to_str().unwrap(),
    ]);
    assert!(a.status.success() && b.status.success());
    assert_eq!(a.stdout, b.stdout);
    assert!(!String::from_utf8_lossy(&a.stdout).starts_with("-1"));
    // The file says how it was built: build settings beside it are refused, not ignored.
    for flag in [
        ["--preset", "fast"],
        ["--builder", "sah"],
        ["--hull", "aabb"],
        ["--ploc-radius", "2"],
        ["--ploc-top-split", "0"],
        ["--reinsert", "0"],
        ["--ploc-cluster", "aabb"],
        ["--spatial-splits", "1"],
    ] {
        for cmd in ["trace", "render"] {
            let mut args = vec![cmd, &teapot_path];
            if cmd == "trace" {
                args.extend(["--rays", ray_file.to_str().unwrap()]);
            } else {
                args.extend(["-o", png.to_str().unwrap()]);
            }
            args.extend(["--bvh", bvh_file.to_str().unwrap()]);
            args.extend(flag);
            let out = oabvh(&args);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{cmd} {flag:?}: {err}");
            assert!(err.contains("--bvh") && err.contains(flag[0]), "{err}");
        }
    }
}

#[test]
fn errors_name_the_file_and_line_and_exit_1() {
    let ray_file = tmp("bad_rays.txt");
    std::fs::write(&ray_file, "0 0 0 1 0 0\n\n0 0 0 1 x 0\n").unwrap();
    let out = oabvh(&["trace", &teapot(), "--rays", ray_file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("bad_rays.txt:3:"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    let bad_mesh = tmp("bad.obj");
    std::fs::write(&bad_mesh, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 5\n").unwrap();
    let out = oabvh(&["build", bad_mesh.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("bad.obj:4:") && err.contains("out of range"),
        "{err}"
    );

    let out = oabvh(&["build", "/no/such/mesh.obj"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8(out.stderr)
        .unwrap()
        .contains("/no/such/mesh.obj"));
}

/// `build --json` describes the wide form the mesh is traced through: the corrugated roof's
/// oriented hierarchy rotates most wide nodes, an axis aligned one none, and the counts
/// agree with the library's.
#[test]
fn build_reports_the_wide_form() {
    let roof = tmp("wide-roof.obj");
    let path = roof.to_str().unwrap();
    assert_eq!(
        oabvh(&["generate", "roof", "-o", path]).status.code(),
        Some(0)
    );
    let mesh = Mesh::load(&roof).unwrap();
    for (hull, kind) in [
        ("obb", oabvh::HullKind::Obb),
        ("aabb", oabvh::HullKind::Aabb),
    ] {
        let v = build_json(path, &["--hull", hull]);
        let w = &v["wide"];
        let bvh = oabvh::build(&mesh, &oabvh::BuildOptions::balanced().with_hull(kind)).unwrap();
        let want = oabvh::WideBvh::from_bvh(&bvh).unwrap().stats();
        assert_eq!(w["nodes"], want.nodes, "{hull}: {w}");
        assert_eq!(w["rotated_nodes"], want.rotated_nodes, "{hull}: {w}");
        assert_eq!(w["leaves"], want.leaves, "{hull}: {w}");
        assert_eq!(w["memory_bytes"], want.bytes, "{hull}: {w}");
        let (nodes, rotated) = (want.nodes, want.rotated_nodes);
        match kind {
            oabvh::HullKind::Obb => assert!(2 * rotated > nodes, "{hull}: {w}"),
            oabvh::HullKind::Aabb => assert_eq!(rotated, 0, "{hull}: {w}"),
        }
        assert!(w["collapse_ms"].as_f64().unwrap() > 0.0, "{w}");
    }
}

/// `generate` writes the library's scene as OBJ, the same triangles for the same seed,
/// and a file it cannot write is an error that names it.
#[test]
fn generate_writes_the_scene_it_names() {
    for (scene, count, want) in [
        ("city", "60", oabvh::mesh::city(60, 4)),
        ("forest", "60", oabvh::mesh::box_forest(60, 4)),
        ("parts", "6", oabvh::mesh::machine_parts(6, 4)),
        (
            "roof",
            "1",
            oabvh::mesh::corrugated_roof(oabvh::mesh::RoofParams::default()),
        ),
    ] {
        let file = tmp(&format!("{scene}.obj"));
        let path = file.to_str().unwrap();
        let out = oabvh(&[
            "generate", scene, "--count", count, "--seed", "4", "-o", path,
        ]);
        assert_eq!(out.status.code(), Some(0), "{out:?}");
        let got = Mesh::load(&file).unwrap();
        assert_eq!(got.positions, want.positions, "{scene}");
        assert_eq!(got.triangles, want.triangles, "{scene}");
    }
    let big = tmp("too-many-parts.obj");
    let out = oabvh(&[
        "generate",
        "parts",
        "--count",
        "100001",
        "-o",
        big.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!big.exists(), "nothing is written for a refused count");
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("--count 100001: this scene takes at most 100000"),
        "{err}"
    );
    let out = oabvh(&["generate", "city", "-o", "/no/such/dir/city.obj"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("/no/such/dir/city.obj"), "{err}");
}

/// A reader that closes the pipe early (`oabvh bench … | head -1`) ends the process
/// quietly: no panic on the next line written.
#[cfg(unix)]
#[test]
fn a_closed_stdout_is_no_panic() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_oabvh"))
        .args(["bench", &teapot(), "--res", "8", "--builder", "ploc"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs");
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    // The pipe's read end is closed here, while the benchmark still has rows to print.
    assert!(first.contains("Standard ray sets"), "{first}");
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.status.success(), "it cannot have printed every row");
}

#[test]
fn bad_usage_exits_2() {
    assert_eq!(
        oabvh(&["build", &teapot(), "--hull", "sphere"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(oabvh(&["build"]).status.code(), Some(2));
    assert_eq!(
        oabvh(&["build", &teapot(), "--threads", "0"]).status.code(),
        Some(2)
    );
    assert_eq!(
        oabvh(&["build", &teapot(), "--ploc-radius", "0"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(oabvh(&["frobnicate"]).status.code(), Some(2));
}

fn png(path: &PathBuf) -> image::RgbaImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8()
}

const BACKGROUND: [u8; 4] = [24, 24, 28, 255];

#[test]
fn render_writes_each_mode_as_png() {
    let cases: &[&[&str]] = &[
        &["--mode", "normals"],
        &["--mode", "cost", "--climb-out", "--metric", "nodes"],
        &["--mode", "boxes", "--depth", "3", "--hull", "aabb"],
        &["--mode", "brute", "--triangles", "500"],
        &["--mode", "normals", "--root-path", "01", "--builder", "sah"],
        &[
            "--mode",
            "normals",
            "--camera",
            "inside",
            "--push-to-origin",
        ],
        &["--eye", "0,2,9", "--target", "0,0.5,0", "--fov", "40"],
    ];
    for (i, extra) in cases.iter().enumerate() {
        let out_path = tmp(&format!("render{i}.png"));
        let o = out_path.display().to_string();
        let mut args = vec!["render", "-o", &o, "--width", "120", "--height", "90"];
        args.extend_from_slice(extra);
        let out = oabvh(&args);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("Mrays/s"), "{text}");
        let img = png(&out_path);
        assert_eq!(img.dimensions(), (120, 90));
        let drawn = img.pixels().filter(|p| p.0 != BACKGROUND).count();
        assert!(drawn > 200, "{args:?}: only {drawn} pixels drawn");
    }
}

#[test]
fn render_json_reports_time_and_rate() {
    let out_path = tmp("r.png");
    let o = out_path.display().to_string();
    let out = oabvh(&[
        "render",
        &teapot(),
        "-o",
        &o,
        "--mode",
        "cost",
        "--width",
        "64",
        "--height",
        "64",
        "--json",
        "--root",
        "1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "render_ms",
        "mrays_per_s",
        "node_tests_per_ray",
        "tri_tests_per_ray",
        "device",
    ] {
        assert!(v.get(key).is_some(), "no {key} in {v}");
    }
    assert_eq!(v["root"], 1);
    assert_eq!(v["root_depth"], 1);
    assert!(v["mrays_per_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn render_errors_are_clear() {
    let o = tmp("bad.png").display().to_string();
    let cases: &[(&[&str], i32, &str)] = &[
        (&["--root", "99999999"], 1, "does not exist"),
        (
            &["--root-path", "0000000000000000000000000000000"],
            1,
            "is a leaf",
        ),
        (&["--triangles", "99999999"], 1, "has only"),
        (&["--camera", "sideways"], 1, "unknown camera"),
        (&["--eye", "1,2"], 2, "X,Y,Z"),
        (&["--mode", "shiny"], 2, "unknown mode"),
        (&["--fov", "0"], 1, "field of view"),
    ];
    for (extra, code, msg) in cases {
        let mut args = vec!["render", "-o", &o, "--width", "16", "--height", "16"];
        args.extend_from_slice(extra);
        let out = oabvh(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(*code), "{args:?}: {err}");
        assert!(err.contains(msg), "{args:?}: {err}");
    }
    let out = oabvh(&["render", "-o", "x.jpg"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("x.jpg"));
}

/// `--gpu` with no adapter (the dx12 backend, not built on Linux) is a clear error; its
/// image on an adapter is `render_gpu_matches_cpu` in `viewer.rs`.
#[test]
#[cfg(target_os = "linux")]
fn render_gpu_without_an_adapter_is_a_clear_error() {
    let o = tmp("no-adapter.png").display().to_string();
    let out = Command::new(env!("CARGO_BIN_EXE_oabvh"))
        .args([
            "render", "--gpu", "-o", &o, "--width", "16", "--height", "16",
        ])
        .env("WGPU_BACKEND", "dx12")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no GPU adapter") && err.contains("without --gpu"),
        "{err}"
    );
}

/// `bench --json` has the SPEC.md keys for every builder × hull and ray set, and its test
/// counts are the library's own on the same rays.
#[test]
fn bench_json_has_the_spec_keys_and_true_counts() {
    let out = oabvh(&[
        "bench",
        &teapot(),
        "--json",
        "--res",
        "16",
        "--threads",
        "2",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(
        arr.len(),
        10,
        "ploc, sah, sbvh, lbvh, reference × obb, aabb"
    );
    for e in arr {
        for k in [
            "mesh",
            "triangles",
            "builder",
            "hull",
            "build_ms",
            "sah_cost",
            "rays",
        ] {
            assert!(e.get(k).is_some(), "no {k} in {e}");
        }
        assert_eq!(e["triangles"], 992);
        assert!(e["references"].as_u64().is_some_and(|r| r >= 992), "{e}");
        // Every triangle's corners and number are stored at least once (40 bytes), and
        // no layout needs a kilobyte per triangle.
        assert!(
            e["memory_bytes"]
                .as_u64()
                .is_some_and(|b| (40 * 992..1000 * 992).contains(&b)),
            "{e}"
        );
        for set in ["primary", "inside", "diffuse"] {
            let r = &e["rays"][set];
            for k in [
                "count",
                "node_tests_per_ray",
                "tri_tests_per_ray",
                "mrays_per_s_1thread",
                "mrays_per_s_all",
            ] {
                assert!(r[k].as_f64().is_some_and(|x| x > 0.0), "{set}.{k} in {e}");
            }
        }
        assert_eq!(e["rays"]["primary"]["count"], 256);
    }
    let mesh = Mesh::load(teapot()).unwrap();
    let bvh = oabvh::build(
        &mesh,
        &oabvh::BuildOptions::new(oabvh::Builder::Sah, oabvh::HullKind::Aabb),
    )
    .unwrap();
    let rays = oabvh::rays::standard_rays("inside", &mesh, &bvh, 16).unwrap();
    // The default traversal is the wide form's.
    let wide = oabvh::WideBvh::from_bvh(&bvh).unwrap();
    let mut c = Counters::default();
    for r in &rays {
        wide.intersect_with(r, &mut c);
    }
    let e = arr
        .iter()
        .find(|e| e["builder"] == "sah" && e["hull"] == "aabb")
        .unwrap();
    assert_eq!(e["traversal"], "wide8");
    assert_eq!(e["memory_bytes"], wide.stats().bytes);
    assert_eq!(
        e["rays"]["inside"]["node_tests_per_ray"].as_f64().unwrap(),
        c.node_tests_per_ray()
    );
    assert_eq!(
        e["rays"]["inside"]["tri_tests_per_ray"].as_f64().unwrap(),
        c.tri_tests_per_ray()
    );
    // --traversal binary counts the binary hierarchy's tests.
    let out = oabvh(&[
        "bench",
        &teapot(),
        "--json",
        "--res",
        "16",
        "--builder",
        "sah",
        "--hull",
        "aabb",
        "--traversal",
        "binary",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut c = Counters::default();
    for r in &rays {
        bvh.intersect_with(r, Default::default(), &mut c);
    }
    assert_eq!(v[0]["traversal"], "binary");
    assert_eq!(v[0]["memory_bytes"], bvh.stats().bytes);
    assert_eq!(
        v[0]["rays"]["inside"]["node_tests_per_ray"]
            .as_f64()
            .unwrap(),
        c.node_tests_per_ray()
    );
    // The table names every configuration.
    let out = oabvh(&["bench", &teapot(), "--res", "8", "--builder", "ploc"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("ploc+obb") && text.contains("ploc+aabb") && !text.contains("sah+"),
        "{text}"
    );
    let out = oabvh(&["bench", "/nonexistent.obj"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent.obj"));
}
