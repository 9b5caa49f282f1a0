//! Mesh files and mesh inertia: the STL, OBJ and MSH readers on good and
//! malformed input (clear errors naming the file, never a panic), and the mass
//! properties of mesh geoms against closed forms (boxes, two boxes, a
//! tetrahedron) and against the primitive geoms they equal. (MuJoCo itself is
//! the oracle in `crates/rmp-py/tests/test_mjcf.py`.)

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Rotation3, Vector3};
use rmp_core::model::mesh::{parse_msh, parse_obj, parse_stl, read_mesh_file, TriangleMesh};
use rmp_core::{Model, RmpError};

/// A fresh directory for one test's files.
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rmp-mesh-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The 12 outward triangles of the box `[lo, hi]`.
fn box_triangles(lo: [f32; 3], hi: [f32; 3]) -> Vec<[[f32; 3]; 3]> {
    let corner = |i: usize| [0, 1, 2].map(|k| if (i >> k) & 1 == 1 { hi[k] } else { lo[k] });
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .map(|t| t.map(corner))
        .collect()
}

fn binary_stl(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out.extend((triangles.len() as u32).to_le_bytes());
    for t in triangles {
        out.extend([0u8; 12]);
        for v in t {
            for x in v {
                out.extend(x.to_le_bytes());
            }
        }
        out.extend([0u8; 2]);
    }
    out
}

fn msh(vertices: &[[f32; 3]], faces: &[[i32; 3]]) -> Vec<u8> {
    let mut out = Vec::new();
    for n in [vertices.len(), 0, 0, faces.len()] {
        out.extend((n as i32).to_le_bytes());
    }
    vertices.iter().flatten().for_each(|x| out.extend(x.to_le_bytes()));
    faces.iter().flatten().for_each(|i| out.extend(i.to_le_bytes()));
    out
}

fn parse_error(result: rmp_core::Result<TriangleMesh>, needles: &[&str]) {
    match result {
        Err(RmpError::MjcfParse(m)) => {
            for n in needles {
                assert!(m.contains(n), "'{n}' not in '{m}'");
            }
        }
        other => panic!("want a parse error with {needles:?}, got {other:?}"),
    }
}

#[test]
fn binary_stl_merges_identical_vertices() {
    let mesh = parse_stl(&binary_stl(&box_triangles([0.0; 3], [1.0, 2.0, 3.0])), "box.stl").unwrap();
    assert_eq!((mesh.vertices.len(), mesh.faces.len()), (8, 12));
    assert!(mesh.vertices.contains(&[1.0, 2.0, 3.0]));
}

#[test]
fn malformed_stl_is_a_clear_error() {
    let good = binary_stl(&box_triangles([0.0; 3], [1.0; 3]));
    parse_error(parse_stl(&good[..good.len() - 7], "'a.stl'"), &["'a.stl'", "truncated"]);
    parse_error(parse_stl(&good[..50], "'a.stl'"), &["too short"]);
    let mut past_the_end = good.clone();
    past_the_end[80..84].copy_from_slice(&13u32.to_le_bytes());
    parse_error(parse_stl(&past_the_end, "'a.stl'"), &["13 triangles take"]);
    past_the_end[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    parse_error(parse_stl(&past_the_end, "'a.stl'"), &["4294967295 triangles"]);
    let mut none = good[..84].to_vec();
    none[80..84].copy_from_slice(&0u32.to_le_bytes());
    parse_error(parse_stl(&none, "'a.stl'"), &["0 triangles"]);
    for bad in [f32::NAN, f32::INFINITY, 2e9] {
        let mut t = box_triangles([0.0; 3], [1.0; 3]);
        t[3][1][2] = bad;
        parse_error(
            parse_stl(&binary_stl(&t), "'a.stl'"),
            &["triangle 3", "not finite or beyond 2^30"],
        );
    }
    let ascii = b"solid cube\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\nendsolid cube\n";
    parse_error(parse_stl(ascii, "'a.stl'"), &["ASCII STL"]);
    parse_error(parse_stl(b"", "'a.stl'"), &["too short"]);
}

const CUBE_OBJ: &str = "# a unit cube, quads\no cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nvn 0 0 1\nvt 0 0\n\
    f 1/1/1 4/1/1 3/1/1 2/1/1\nf 5//1 6//1 7//1 8//1\nf 1 2 6 5\nf 2/1 3/1 7/1 6/1\nf -5 -1 -2 -6\nf 4 1 5 8\n";

#[test]
fn obj_reads_triangles_quads_and_every_index_form() {
    let mesh = parse_obj(CUBE_OBJ.as_bytes(), "cube.obj").unwrap();
    assert_eq!((mesh.vertices.len(), mesh.faces.len()), (8, 12));
    // `f -5 -1 -2 -6` is 4 8 7 3 (counted back from the 8th vertex)
    assert!(mesh.faces.contains(&[3, 7, 6]) && mesh.faces.contains(&[3, 6, 2]));
    // a second object's faces are not read (MuJoCo reads the first shape)
    let two = format!("{CUBE_OBJ}o other\nv 5 5 5\nf 1 2 9\n");
    assert_eq!(parse_obj(two.as_bytes(), "two.obj").unwrap().faces.len(), 12);
}

#[test]
fn malformed_obj_is_a_clear_error() {
    let cases: [(&str, &[&str]); 8] = [
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
            &["line 4", "index 4 names no vertex"],
        ),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", &["index 0"]),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 1 2\n", &["index -4"]),
        ("v 0 0 nan\n", &["line 1", "not a finite coordinate"]),
        ("v 0 0 1e60\n", &["not a finite coordinate"]),
        ("v 0 0\n", &["3 coordinates"]),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 2 2 0\nf 1 2 3 4 5\n",
            &["more than 4 corners"],
        ),
        ("v 0 0 0\nv 1 0 0\nf 1 2\nf x y z\n", &["line 3", "at least 3 corners"]),
    ];
    for (text, needles) in cases {
        parse_error(parse_obj(text.as_bytes(), "'a.obj'"), needles);
    }
    parse_error(parse_obj(&[0xff, 0xfe, 0x00], "'a.obj'"), &["not UTF-8"]);
}

#[test]
fn msh_round_trip_and_malformed() {
    let vertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let good = msh(&vertices, &faces);
    let mesh = parse_msh(&good, "t.msh").unwrap();
    assert_eq!(mesh.vertices, vertices.to_vec());
    assert_eq!(mesh.faces, vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]);
    parse_error(parse_msh(&good[..10], "'t.msh'"), &["missing header"]);
    parse_error(parse_msh(&good[..good.len() - 1], "'t.msh'"), &["truncated or corrupt"]);
    parse_error(
        parse_msh(&msh(&vertices[..3], &faces[..1]), "'t.msh'"),
        &["invalid sizes"],
    );
    parse_error(parse_msh(&msh(&vertices, &[[0, 1, 4]]), "'t.msh'"), &["face 0"]);
    let mut huge = good.clone();
    huge[12..16].copy_from_slice(&i32::MAX.to_le_bytes());
    parse_error(parse_msh(&huge, "'t.msh'"), &["truncated or corrupt"]);
    let mut nan = vertices;
    nan[2][1] = f32::NAN;
    parse_error(parse_msh(&msh(&nan, &faces), "'t.msh'"), &["vertex 2 is not finite"]);
}

#[test]
fn mesh_files_errors_name_the_file() {
    let dir = scratch("files");
    let e = read_mesh_file(&dir.join("missing.stl")).unwrap_err();
    assert!(
        matches!(&e, RmpError::Io { kind: std::io::ErrorKind::NotFound, message } if message.contains("missing.stl")),
        "{e:?}"
    );
    std::fs::write(dir.join("cube.ply"), "ply").unwrap();
    let e = read_mesh_file(&dir.join("cube.ply")).unwrap_err();
    assert!(
        e.to_string().contains("cube.ply") && e.to_string().contains("unknown format"),
        "{e}"
    );
    std::fs::write(dir.join("short.STL"), [0u8; 90]).unwrap();
    let e = read_mesh_file(&dir.join("short.STL")).unwrap_err();
    assert!(e.to_string().contains("short.STL"), "{e}");
}

// ---- mass properties ------------------------------------------------------

/// The one body's (mass, CoM, inertia about the CoM) of an MJCF body.
fn body(dir: &Path, assets: &str, geoms: &str) -> rmp_core::Result<(f64, Vector3<f64>, Matrix3<f64>)> {
    let xml = format!(
        r#"<mujoco><compiler angle="radian"/><asset>{assets}</asset><worldbody><body name="b">{geoms}</body></worldbody></mujoco>"#
    );
    let m = Model::from_mjcf_str(&xml, dir)?;
    let i = &m.bodies()[0].inertia;
    Ok((i.mass, i.com(), i.rotational_at_com()))
}

fn close(a: &(f64, Vector3<f64>, Matrix3<f64>), b: &(f64, Vector3<f64>, Matrix3<f64>), tol: f64, what: &str) {
    let scale = b.2.abs().max().max(1e-300);
    assert!((a.0 - b.0).abs() <= tol * b.0, "{what}: mass {} vs {}", a.0, b.0);
    assert!((a.1 - b.1).norm() <= tol, "{what}: CoM {} vs {}", a.1, b.1);
    assert!(
        (a.2 - b.2).abs().max() <= tol * scale,
        "{what}: inertia {} vs {}",
        a.2,
        b.2
    );
}

/// A box of half sides `h`, mass `m`, centre `c`: closed form.
fn solid_box(m: f64, h: [f64; 3], c: [f64; 3]) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let [x, y, z] = h.map(|s| s * s);
    (
        m,
        Vector3::from(c),
        Matrix3::from_diagonal(&Vector3::new(y + z, x + z, x + y)) * (m / 3.0),
    )
}

#[test]
fn a_box_mesh_is_the_solid_box() {
    let dir = scratch("box");
    std::fs::write(
        dir.join("box.stl"),
        binary_stl(&box_triangles([0.5, -1.0, 0.25], [1.5, 1.0, 1.0])),
    )
    .unwrap();
    let (h, c) = ([0.5, 1.0, 0.375], [1.0, 0.0, 0.625]);
    let volume = 8.0 * h[0] * h[1] * h[2];
    for inertia in ["", r#"inertia="legacy""#, r#"inertia="exact""#] {
        let asset = format!(r#"<mesh name="m" file="box.stl" {inertia}/>"#);
        let got = body(&dir, &asset, r#"<geom type="mesh" mesh="m" density="300"/>"#).unwrap();
        close(&got, &solid_box(300.0 * volume, h, c), 1e-12, inertia);
        let got = body(&dir, &asset, r#"<geom type="mesh" mesh="m" mass="7"/>"#).unwrap();
        close(&got, &solid_box(7.0, h, c), 1e-12, inertia);
    }
    // the mesh name defaults to the file's stem
    let got = body(&dir, r#"<mesh file="box.stl"/>"#, r#"<geom type="mesh" mesh="box"/>"#).unwrap();
    close(&got, &solid_box(1000.0 * volume, h, c), 1e-12, "default name");
    // the same box given inline
    let inline = r#"<mesh name="m" vertex="0.5 -1 0.25  1.5 -1 0.25  0.5 1 0.25  1.5 1 0.25  0.5 -1 1  1.5 -1 1  0.5 1 1  1.5 1 1"
        face="0 2 3  0 3 1  4 5 7  4 7 6  0 1 5  0 5 4  2 6 7  2 7 3  0 4 6  0 6 2  1 3 7  1 7 5"/>"#;
    let got = body(&dir, inline, r#"<geom type="mesh" mesh="m"/>"#).unwrap();
    close(&got, &solid_box(1000.0 * volume, h, c), 1e-12, "inline");
}

#[test]
fn scale_refpos_refquat_and_the_geom_pose_place_the_mesh() {
    // A box rotated and moved in its file; refpos/refquat undo that, scale
    // stretches it: the mesh geom is then the box primitive (closed forms in
    // tests/mjcf.rs, and MuJoCo in Python) at the geom's pose.
    let dir = scratch("placed");
    let r = Rotation3::from_euler_angles(0.3, -0.5, 0.9);
    let c = Vector3::new(0.2, -0.3, 0.4);
    let tris: Vec<[[f32; 3]; 3]> = box_triangles([-0.5, -0.25, -1.0], [0.5, 0.25, 1.0])
        .iter()
        .map(|t| {
            t.map(|v| {
                let p = r * Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64) + c;
                [p.x as f32, p.y as f32, p.z as f32]
            })
        })
        .collect();
    std::fs::write(dir.join("turned.stl"), binary_stl(&tris)).unwrap();
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&r);
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let asset = format!(
        r#"<mesh name="m" file="turned.stl" refpos="{} {} {}" refquat="{w} {x} {y} {z}" scale="2 -1 0.5"/>"#,
        c.x, c.y, c.z
    );
    let pose = r#"pos="0.1 0.2 0.3" euler="0.2 0.1 -0.4""#;
    let got = body(
        &dir,
        &asset,
        &format!(r#"<geom type="mesh" mesh="m" {pose} density="500"/>"#),
    )
    .unwrap();
    let want = body(
        &dir,
        "",
        &format!(r#"<geom type="box" size="1 0.25 0.5" {pose} density="500"/>"#),
    )
    .unwrap();
    // f32 vertices of a rotated box: agreement to float precision
    close(&got, &want, 1e-6, "placed mesh");
}

#[test]
fn exact_legacy_and_shell_differ_as_mujoco_defines_them() {
    // Two boxes touching along an edge region: not convex. Exact is their
    // union; legacy counts each face's tetrahedron positively (more).
    let dir = scratch("two");
    let mut tris = box_triangles([0.0, 0.0, 0.0], [1.0, 0.25, 0.5]);
    tris.extend(box_triangles([0.0, 0.5, 0.0], [0.25, 1.0, 0.5]));
    std::fs::write(dir.join("two.stl"), binary_stl(&tris)).unwrap();
    let exact = body(
        &dir,
        r#"<mesh name="m" file="two.stl" inertia="exact"/>"#,
        r#"<geom type="mesh" mesh="m" density="1"/>"#,
    )
    .unwrap();
    // the two boxes combined about their joint CoM (parallel axes)
    let (a, b) = (
        solid_box(0.125, [0.5, 0.125, 0.25], [0.5, 0.125, 0.25]),
        solid_box(0.0625, [0.125, 0.25, 0.25], [0.125, 0.75, 0.25]),
    );
    let m = a.0 + b.0;
    let com = (a.1 * a.0 + b.1 * b.0) / m;
    let shift = |x: &(f64, Vector3<f64>, Matrix3<f64>)| {
        let d = x.1 - com;
        x.2 + x.0 * (Matrix3::identity() * d.norm_squared() - d * d.transpose())
    };
    close(&exact, &(m, com, shift(&a) + shift(&b)), 1e-12, "exact");
    let legacy = body(
        &dir,
        r#"<mesh name="m" file="two.stl"/>"#,
        r#"<geom type="mesh" mesh="m" density="1"/>"#,
    )
    .unwrap();
    assert!(legacy.0 > m * 1.2, "legacy {} vs exact {m}", legacy.0);
    // A shell box: MuJoCo's thin-shell box (shellinertia on the primitive).
    std::fs::write(
        dir.join("box.stl"),
        binary_stl(&box_triangles([-0.5, -0.25, -1.0], [0.5, 0.25, 1.0])),
    )
    .unwrap();
    let shell = body(
        &dir,
        r#"<mesh name="m" file="box.stl" inertia="shell"/>"#,
        r#"<geom type="mesh" mesh="m" mass="3"/>"#,
    )
    .unwrap();
    let primitive = body(
        &dir,
        "",
        r#"<geom type="box" size="0.5 0.25 1" mass="3" shellinertia="true"/>"#,
    )
    .unwrap();
    close(&shell, &primitive, 1e-12, "shell");
}

#[test]
fn a_tetrahedron_mesh_matches_its_closed_form() {
    // Vertices 0, a e_x, b e_y, c e_z: volume abc/6, CoM (a, b, c)/4, and the
    // covariance about the origin rho abc/120 (1 + delta_ij) x_i x_j.
    let dir = scratch("tet");
    let (a, b, c) = (1.0, 2.0, 3.0);
    let asset = r#"<mesh name="t" vertex="0 0 0 1 0 0 0 2 0 0 0 3" face="0 2 1 0 1 3 0 3 2 1 2 3"/>"#;
    let got = body(&dir, asset, r#"<geom type="mesh" mesh="t" density="600"/>"#).unwrap();
    let (vol, rho) = (a * b * c / 6.0, 600.0);
    let mass = rho * vol;
    let com = Vector3::new(a, b, c) / 4.0;
    let x = [a, b, c];
    let cov = Matrix3::from_fn(|i, j| rho * a * b * c / 120.0 * if i == j { 2.0 * x[i] * x[i] } else { x[i] * x[j] });
    let about_origin = Matrix3::identity() * cov.trace() - cov;
    let about_com = about_origin - mass * (Matrix3::identity() * com.norm_squared() - com * com.transpose());
    close(&got, &(mass, com, about_com), 1e-12, "tetrahedron");
}

#[test]
fn mesh_errors_name_the_mesh_and_the_file() {
    let dir = scratch("errors");
    let err = |assets: &str, geoms: &str| body(&dir, assets, geoms).unwrap_err().to_string();
    let geom = r#"<geom type="mesh" mesh="m"/>"#;
    let e = err(r#"<mesh name="m" file="nope.stl"/>"#, geom);
    assert!(e.contains("nope.stl"), "{e}");
    let e = err("", geom);
    assert!(e.contains("mesh 'm'") && e.contains("no <mesh"), "{e}");
    let e = err(
        r#"<mesh name="m" vertex="0 0 0 1 0 0 0 1 0 1 1 0 2 2 0"/>"#,
        r#"<geom type="mesh" mesh="m"/>"#,
    );
    assert!(e.contains("no faces"), "{e}");
    let e = err(
        r#"<mesh name="m" vertex="0 0 0 1 0 0 0 1 0 1 1 0 2 2 0" inertia="convex"/>"#,
        geom,
    );
    assert!(e.contains("flat or collinear"), "{e}");
    let e = err(
        r#"<mesh name="m" file="a.stl" inertia="convex" maxhullvert="8"/>"#,
        geom,
    );
    assert!(e.contains("maxhullvert"), "{e}");
    let e = err(r#"<mesh name="m" file="a.stl" inertia="solid"/>"#, geom);
    assert!(e.contains("inertia"), "{e}");
    // a flat mesh has no volume; reversed faces a negative one
    let flat = r#"<mesh name="m" vertex="0 0 0 1 0 0 0 1 0 1 1 0" face="0 1 2 1 3 2"/>"#;
    assert!(err(flat, geom).contains("volume is too small"));
    let inside_out =
        r#"<mesh name="m" vertex="0 0 0 1 0 0 0 2 0 0 0 3" face="0 1 2 0 3 1 0 2 3 1 3 2" inertia="exact"/>"#;
    assert!(err(inside_out, geom).contains("negative"), "{}", err(inside_out, geom));
    let twisted = r#"<mesh name="m" vertex="0 0 0 1 0 0 0 2 0 0 0 3" face="0 2 1 0 1 3 0 3 2 1 3 2" inertia="exact"/>"#;
    assert!(err(twisted, geom).contains("inconsistent orientation"));
    let e = err(r#"<mesh name="m" vertex="0 0 0 1 0 0 0 2 0" face="0 1 2"/>"#, geom);
    assert!(e.contains("at least 4 vertices"), "{e}");
    let e = err(
        r#"<mesh name="m" vertex="0 0 0 1 0 0 0 2 0 0 0 3" face="0 1 7"/>"#,
        geom,
    );
    assert!(e.contains("vertex index 7"), "{e}");
    let e = err(
        r#"<mesh name="m" vertex="0 0 0 1 0 0 0 2 0 0 0 3" face="0 2 1 0 1 3 0 3 2 1 2 3"/>"#,
        r#"<geom type="mesh" mesh="m" shellinertia="true"/>"#,
    );
    assert!(e.contains("mesh asset"), "{e}");
}

#[test]
fn convex_inertia_is_the_hull_solid() {
    // Two separate boxes: their hull is the prism of height 0.5 over the
    // pentagon (0,0) (1,0) (1,0.25) (0.25,1) (0,1), whose area and centroid
    // follow from the shoelace formulas.
    let dir = scratch("convex");
    let mut tris = box_triangles([0.0, 0.0, 0.0], [1.0, 0.25, 0.5]);
    tris.extend(box_triangles([0.0, 0.5, 0.0], [0.25, 1.0, 0.5]));
    std::fs::write(dir.join("two.stl"), binary_stl(&tris)).unwrap();
    let pentagon = [(0.0, 0.0), (1.0, 0.0), (1.0, 0.25), (0.25, 1.0), (0.0, 1.0)];
    let (mut area2, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for k in 0..5 {
        let ((x0, y0), (x1, y1)) = (pentagon[k], pentagon[(k + 1) % 5]);
        let cross = x0 * y1 - x1 * y0;
        area2 += cross;
        cx += (x0 + x1) * cross;
        cy += (y0 + y1) * cross;
    }
    let (area, centroid) = (area2 / 2.0, Vector3::new(cx / (3.0 * area2), cy / (3.0 * area2), 0.25));
    let geom = r#"<geom type="mesh" mesh="m" density="2"/>"#;
    let got = body(&dir, r#"<mesh name="m" file="two.stl" inertia="convex"/>"#, geom).unwrap();
    assert!((got.0 - 2.0 * area * 0.5).abs() < 1e-12, "mass {}", got.0);
    assert!((got.1 - centroid).norm() < 1e-12, "CoM {} vs {centroid}", got.1);
    // the hull of the bare vertices (a point cloud) is the same solid
    let mut vertex = String::new();
    for t in &tris {
        for v in t {
            vertex += &format!("{} {} {} ", v[0], v[1], v[2]);
        }
    }
    let cloud = body(
        &dir,
        &format!(r#"<mesh name="m" vertex="{vertex}" inertia="convex"/>"#),
        geom,
    )
    .unwrap();
    close(&cloud, &got, 1e-12, "point cloud");
    // a convex mesh's hull is itself: the solid box
    std::fs::write(
        dir.join("box.stl"),
        binary_stl(&box_triangles([0.5, -1.0, 0.25], [1.5, 1.0, 1.0])),
    )
    .unwrap();
    let boxed = body(&dir, r#"<mesh name="m" file="box.stl" inertia="convex"/>"#, geom).unwrap();
    close(
        &boxed,
        &solid_box(2.0 * 1.5, [0.5, 1.0, 0.375], [1.0, 0.0, 0.625]),
        1e-12,
        "box hull",
    );
}
