//! Mesh loading: the triangle numbering, and a clear error for every kind of bad input.

use oabvh::{InputError, Location, Mesh};

/// The input error a loader reports (every loader error is one).
fn input(e: oabvh::Error) -> InputError {
    e.input()
        .cloned()
        .unwrap_or_else(|| panic!("not an input error: {e}"))
}

fn obj(text: &str) -> Result<Mesh, InputError> {
    Mesh::from_obj_bytes("test.obj", text.as_bytes()).map_err(input)
}

fn ply(bytes: &[u8]) -> Result<Mesh, InputError> {
    Mesh::from_ply_bytes("test.ply", bytes).map_err(input)
}

fn line_of(e: &InputError) -> Option<usize> {
    match e.location {
        Some(Location::Line(l)) => Some(l),
        _ => None,
    }
}

#[test]
fn obj_polygons_become_fans_in_file_order() {
    let m = obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\n# a comment\nf 1 2 3 4\ng other\nusemtl x\nf 5/1/1 1/2/2 -3/3/3\nf 1 2 3 4 5\n").unwrap();
    assert_eq!(
        m.triangles,
        vec![
            [0, 1, 2],
            [0, 2, 3],
            [4, 0, 2],
            [0, 1, 2],
            [0, 2, 3],
            [0, 3, 4]
        ]
    );
}

#[test]
fn obj_negative_indices_count_back_from_last_vertex_read() {
    let m = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 5 5\nf -4 -3 -1\n").unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 1, 3]]);
}

#[test]
fn obj_degenerate_triangles_keep_their_numbers() {
    let m = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 1 1\nf 1 2 3\n").unwrap();
    assert_eq!(m.len(), 2);
}

#[test]
fn obj_errors_name_the_line() {
    let cases: [(&str, usize, &str); 9] = [
        ("v 0 0 0\nv 1 x 0\n", 2, "bad vertex coordinate"),
        ("v 0 0\nf 1 1 1\n", 1, "needs 3"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "out of range"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", 4, "index 0"),
        (
            "v 0 0 0\nv 1 0 0\nf -1 -2 -3\n",
            3,
            "before the first vertex",
        ),
        ("v 0 nan 0\n", 1, "not finite"),
        ("v 0 0 inf\n", 1, "not finite"),
        ("v 0 0 0\nv 1 0 0\n\nf 1 2\n", 4, "needs at least 3"),
        ("v 0 0 0\nf 1 a 1\n", 2, "bad face vertex"),
    ];
    for (text, line, what) in cases {
        let e = obj(text).expect_err(text);
        assert_eq!(line_of(&e), Some(line), "{text:?}: {e}");
        assert!(e.to_string().contains(what), "{text:?}: {e}");
        assert!(
            e.to_string().starts_with(&format!("test.obj:{line}: ")),
            "{e}"
        );
    }
}

#[test]
fn obj_forward_reference_too_far_names_its_line() {
    let e = obj("v 0 0 0\nf 1 2 9\nv 1 0 0\nv 0 1 0\n").unwrap_err();
    assert_eq!(line_of(&e), Some(2), "{e}");
}

#[test]
fn empty_mesh_is_an_error() {
    let e = obj("# nothing\nv 0 0 0\n").unwrap_err();
    assert!(e.to_string().contains("no triangles"), "{e}");
    let e = obj("").unwrap_err();
    assert!(e.to_string().contains("no triangles"), "{e}");
}

#[test]
fn missing_and_unknown_files_are_errors_naming_the_file() {
    let e = Mesh::load("/nonexistent/dir/mesh.obj").unwrap_err();
    assert!(
        e.to_string().starts_with("/nonexistent/dir/mesh.obj: "),
        "{e}"
    );
    let e = Mesh::load("/nonexistent/mesh.ply").unwrap_err();
    assert!(e.to_string().contains("mesh.ply"), "{e}");
    let e = Mesh::load("mesh.stl").unwrap_err();
    assert!(e.to_string().contains("unknown mesh format"), "{e}");
}

const PLY_ASCII: &str = "ply\nformat ascii 1.0\ncomment test\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n0 0 1 5\n4 0 1 2 3\n3 4 0 2\n";

#[test]
fn ply_ascii_fans_in_order() {
    let m = ply(PLY_ASCII.as_bytes()).unwrap();
    assert_eq!(m.positions.len(), 5);
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [4, 0, 2]]);
}

fn binary_ply(vertex_count_in_header: u64, verts: &[[f32; 3]], faces: &[&[u32]]) -> Vec<u8> {
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {vertex_count_in_header}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        faces.len()
    )
    .into_bytes();
    for v in verts {
        for c in v {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    for f in faces {
        b.push(f.len() as u8);
        for i in *f {
            b.extend_from_slice(&i.to_le_bytes());
        }
    }
    b
}

#[test]
fn ply_binary_little_endian() {
    let verts = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let m = ply(&binary_ply(4, &verts, &[&[0, 1, 2], &[0, 1, 2, 3]])).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.positions[3], oabvh::glam::Vec3::Z);
}

#[test]
fn ply_header_promising_billions_fails_fast_without_allocating() {
    let verts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let bytes = binary_ply(4_000_000_000, &verts, &[&[0, 1, 2]]);
    let t = std::time::Instant::now();
    let e = ply(&bytes).unwrap_err();
    assert!(t.elapsed().as_secs_f64() < 1.0);
    assert!(e.to_string().contains("4000000000"), "{e}");
    // A count that fits the byte budget but not the data: the reader stops at the end.
    let e = ply(&binary_ply(30, &verts, &[&[0, 1, 2]])).unwrap_err();
    assert!(e.to_string().starts_with("test.ply"), "{e}");
}

#[test]
fn ply_errors_name_the_element_or_line() {
    let verts = [[0.0, f32::NAN, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let e = ply(&binary_ply(3, &verts, &[&[0, 1, 2]])).unwrap_err();
    assert!(
        e.to_string().contains("vertex 0") && e.to_string().contains("not finite"),
        "{e}"
    );

    let verts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let e = ply(&binary_ply(3, &verts, &[&[0, 1, 2], &[0, 1, 7]])).unwrap_err();
    assert!(
        e.to_string().contains("face 1") && e.to_string().contains("out of range"),
        "{e}"
    );

    let e = ply(&binary_ply(3, &verts, &[&[0, 1]])).unwrap_err();
    assert!(
        e.to_string().contains("face 0") && e.to_string().contains("needs at least 3"),
        "{e}"
    );

    let bad_value = PLY_ASCII.replace("1 1 0 3", "1 zz 0 3");
    let e = ply(bad_value.as_bytes()).unwrap_err();
    assert!(matches!(e.location, Some(Location::Line(14))), "{e}");

    let bad_header = PLY_ASCII.replace("property float y", "property flaot y");
    let e = ply(bad_header.as_bytes()).unwrap_err();
    assert!(e.to_string().starts_with("test.ply"), "{e}");

    let no_faces = PLY_ASCII.replace("vertex_indices", "corners");
    let e = ply(no_faces.as_bytes()).unwrap_err();
    assert!(e.to_string().contains("vertex_indices"), "{e}");

    let no_z = PLY_ASCII.replace("property float z\n", "");
    let e = ply(no_z.as_bytes()).unwrap_err();
    assert!(e.to_string().contains("'z'"), "{e}");

    let truncated = &binary_ply(3, &verts, &[&[0, 1, 2]])[..150];
    assert!(ply(truncated).is_err());
    let e = ply(b"not a ply file\n").unwrap_err();
    assert!(e.to_string().starts_with("test.ply"), "{e}");
}

#[test]
fn error_messages_are_one_line() {
    let bad_value = PLY_ASCII.replace("1 1 0 3", "1 zz 0 3");
    let e = ply(bad_value.as_bytes()).unwrap_err().to_string();
    assert!(!e.contains('\n'), "{e}");
}

#[test]
fn generated_meshes_are_valid() {
    use oabvh::mesh::{corrugated_roof, random_soup, uv_sphere, RoofParams};
    for m in [
        uv_sphere(8, 12, 1.0, oabvh::glam::Vec3::ZERO),
        random_soup(100, 1, 1.0, 0.1),
        corrugated_roof(RoofParams::default()),
    ] {
        Mesh::new(m.name.clone(), m.positions.clone(), m.triangles.clone()).unwrap();
    }
    assert_eq!(
        uv_sphere(8, 12, 1.0, oabvh::glam::Vec3::ZERO).len(),
        2 * 12 * 7
    );
    let roof = corrugated_roof(RoofParams::default());
    let p = RoofParams::default();
    assert_eq!(
        roof.len() as u32,
        2 * p.waves * p.segments_per_wave * p.rows
    );
}

#[test]
fn embedded_mesh_is_the_teapot() {
    assert_eq!(Mesh::embedded().len(), 992);
}
