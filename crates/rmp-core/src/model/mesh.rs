//! Triangle meshes for mass properties: reading MuJoCo's mesh formats and a
//! mesh's volume, centre of mass and inertia the way MuJoCo's compiler
//! computes them (`mjCMesh::Process`, `ComputeVolume`, `ComputeInertia` in
//! `src/user/user_mesh.cc`).
//!
//! Readers follow MuJoCo's decoders, so that a file MuJoCo refuses is refused
//! here too, with a message naming the problem:
//! - **STL**: binary only (MuJoCo's `stl_decoder`: 1 to 200 000 triangles,
//!   the file exactly `84 + 50 n` bytes, coordinates within `2^30`); ASCII
//!   STL is refused as MuJoCo refuses it.
//! - **OBJ**: `v` and `f` lines (`f a`, `a/b`, `a//c`, `a/b/c`, negative
//!   indices), triangles and quads (split along the diagonal from the first
//!   corner), the faces of the first object or group only, as MuJoCo's
//!   `obj_decoder`.
//! - **MSH**: MuJoCo's binary format: four little-endian `i32` counts
//!   (vertices, normals, texture coordinates, faces), then the float arrays
//!   and the `i32` face indices, the file exactly that long.
//!
//! Coordinates are `f32`, as MuJoCo stores them. The convex hull (for
//! `inertia="convex"`; MuJoCo uses qhull) is built incrementally here: any
//! triangulation of the same hull gives the same volume integrals.

use std::path::Path;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::{Result, RmpError};

/// The largest mesh file read: 256 MiB (MuJoCo's STL limit of 200 000
/// triangles is 10 MB).
pub const MAX_MESH_BYTES: u64 = 256 << 20;

/// MuJoCo's `mjMINVAL`: areas and volumes below it count as zero.
const MJ_MINVAL: f64 = 1e-15;

/// A triangle mesh as read from a file: `f32` vertices and faces indexing them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex coordinates, in the file's units.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles, counter-clockwise seen from outside, as indices into `vertices`.
    pub faces: Vec<[u32; 3]>,
}

fn malformed(what: &str, problem: impl std::fmt::Display) -> RmpError {
    RmpError::MjcfParse(format!("mesh {what}: {problem}"))
}

/// Reads a mesh file, its format told by its extension (`.stl`, `.obj`,
/// `.msh`, any case).
///
/// # Errors
/// [`RmpError::Io`] when the file cannot be read (or is over
/// [`MAX_MESH_BYTES`]); [`RmpError::MjcfParse`] naming the file for an
/// unknown extension or malformed content.
pub fn read_mesh_file(path: &Path) -> Result<TriangleMesh> {
    use std::io::{ErrorKind, Read};
    let name = format!("'{}'", path.display());
    let io = |kind: ErrorKind, problem: String| RmpError::Io {
        kind,
        message: format!("cannot read mesh file {name}: {problem}"),
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let parse: fn(&[u8], &str) -> Result<TriangleMesh> = match ext.as_str() {
        "stl" => parse_stl,
        "obj" => parse_obj,
        "msh" => parse_msh,
        _ => {
            return Err(malformed(
                &name,
                "unknown format (rmp reads .stl, .obj and .msh meshes)",
            ))
        }
    };
    let meta = std::fs::metadata(path).map_err(|e| io(e.kind(), e.to_string()))?;
    if !meta.is_file() {
        return Err(io(ErrorKind::InvalidInput, "not a regular file".into()));
    }
    let too_large = || {
        io(
            ErrorKind::InvalidInput,
            format!("larger than {} MiB", MAX_MESH_BYTES >> 20),
        )
    };
    if meta.len() > MAX_MESH_BYTES {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_MESH_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| io(e.kind(), e.to_string()))?;
    if bytes.len() as u64 > MAX_MESH_BYTES {
        return Err(too_large());
    }
    parse(&bytes, &name)
}

/// Parses a binary STL file (`name` is how messages call it).
///
/// # Errors
/// [`RmpError::MjcfParse`]: ASCII STL, fewer than 1 or more than 200 000
/// triangles, a size other than `84 + 50 n` bytes, a coordinate that is not
/// finite or beyond `2^30`.
pub fn parse_stl(bytes: &[u8], name: &str) -> Result<TriangleMesh> {
    let err = |p: String| malformed(name, p);
    if bytes.len() < 84 {
        return Err(err(format!(
            "{} bytes is too short for a binary STL header",
            bytes.len()
        )));
    }
    let ascii = bytes.starts_with(b"solid") && !bytes[..84].contains(&0);
    let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    if ascii && (84 + 50 * count) != bytes.len() {
        return Err(err("ASCII STL; MuJoCo reads binary STL only".into()));
    }
    if !(1..=200_000).contains(&count) {
        return Err(err(format!(
            "{count} triangles; a binary STL has 1 to 200000 (as MuJoCo reads it)"
        )));
    }
    if bytes.len() != 84 + 50 * count {
        return Err(err(format!(
            "{} bytes, but {count} triangles take {} (truncated or not a binary STL)",
            bytes.len(),
            84 + 50 * count
        )));
    }
    let mut mesh = TriangleMesh::default();
    let mut index = std::collections::HashMap::new();
    for t in 0..count {
        let mut face = [0u32; 3];
        for (corner, slot) in face.iter_mut().enumerate() {
            let at = 84 + 50 * t + 12 * (corner + 1);
            let mut v = [0f32; 3];
            for (k, x) in v.iter_mut().enumerate() {
                let b = &bytes[at + 4 * k..at + 4 * k + 4];
                *x = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
            if v.iter().any(|x| !x.is_finite() || x.abs() > 1073741824.0) {
                return Err(err(format!("triangle {t}: vertex {v:?} is not finite or beyond 2^30")));
            }
            // Identical vertices (bit for bit) are one vertex, as MuJoCo merges them.
            let key = v.map(f32::to_bits);
            let next = mesh.vertices.len() as u32;
            *slot = *index.entry(key).or_insert_with(|| {
                mesh.vertices.push(v);
                next
            });
        }
        mesh.faces.push(face);
    }
    Ok(mesh)
}

/// Parses a Wavefront OBJ file (`name` is how messages call it).
///
/// # Errors
/// [`RmpError::MjcfParse`] naming the line: a number that does not parse or
/// is not finite, a face index of no vertex, a face of fewer than 3 or more
/// than 4 corners, text that is not UTF-8.
pub fn parse_obj(bytes: &[u8], name: &str) -> Result<TriangleMesh> {
    let text = std::str::from_utf8(bytes).map_err(|_| malformed(name, "not UTF-8 text"))?;
    let mut mesh = TriangleMesh::default();
    // Faces of the first object or group with faces: a later `o` or `g` ends it.
    let mut closed = false;
    let mut polygon: Vec<u32> = Vec::with_capacity(4);
    for (n, line) in text.lines().enumerate() {
        let err = |p: String| malformed(name, format!("line {}: {p}", n + 1));
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let mut v = [0f32; 3];
                for x in &mut v {
                    let word = words.next().ok_or_else(|| err("a vertex needs 3 coordinates".into()))?;
                    let value: f64 = word.parse().map_err(|_| err(format!("'{word}' is not a number")))?;
                    *x = value as f32;
                    if !x.is_finite() {
                        return Err(err(format!("'{word}' is not a finite coordinate")));
                    }
                }
                mesh.vertices.push(v);
            }
            Some("o" | "g") if !mesh.faces.is_empty() => closed = true,
            Some("f") if !closed => {
                polygon.clear();
                for word in words {
                    let first = word.split('/').next().unwrap_or_default();
                    let i: i64 = first
                        .parse()
                        .map_err(|_| err(format!("'{word}' is not a vertex index")))?;
                    let count = mesh.vertices.len() as i64;
                    // 1-based, or negative: counted back from the last vertex so far.
                    let index = if i > 0 { i - 1 } else { count + i };
                    if i == 0 || index < 0 || index >= count || index > u32::MAX as i64 {
                        return Err(err(format!("vertex index {i} names no vertex (there are {count})")));
                    }
                    polygon.push(index as u32);
                    if polygon.len() > 4 {
                        return Err(err(
                            "a face has more than 4 corners (MuJoCo reads triangles and quads)".into()
                        ));
                    }
                }
                match polygon.as_slice() {
                    [a, b, c] => mesh.faces.push([*a, *b, *c]),
                    [a, b, c, d] => {
                        mesh.faces.push([*a, *b, *c]);
                        mesh.faces.push([*a, *c, *d]);
                    }
                    _ => return Err(err("a face needs at least 3 corners".into())),
                }
            }
            _ => {}
        }
    }
    Ok(mesh)
}

/// Parses MuJoCo's binary MSH format (`name` is how messages call it).
///
/// # Errors
/// [`RmpError::MjcfParse`]: a missing header, counts MuJoCo refuses (fewer
/// than 4 vertices, negative, normals or texture coordinates not one per
/// vertex), a size that does not match the counts, a non-finite vertex, a
/// face index of no vertex.
pub fn parse_msh(bytes: &[u8], name: &str) -> Result<TriangleMesh> {
    let err = |p: String| malformed(name, p);
    if bytes.len() < 16 {
        return Err(err("missing header".into()));
    }
    let word = |i: usize| [bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]];
    let count = |k: usize| i32::from_le_bytes(word(4 * k)) as i64;
    let (nv, nn, nt, nf) = (count(0), count(1), count(2), count(3));
    if nv < 4 || nf < 0 || nn < 0 || nt < 0 || (nn > 0 && nn != nv) || (nt > 0 && nt != nv) {
        return Err(err(format!(
            "invalid sizes (vertices {nv}, normals {nn}, texture coordinates {nt}, faces {nf})"
        )));
    }
    let want = 16 + 4 * (3 * nv + 3 * nn + 2 * nt + 3 * nf);
    if bytes.len() as i64 != want {
        return Err(err(format!(
            "{} bytes, but its counts take {want} (truncated or corrupt)",
            bytes.len()
        )));
    }
    let mut mesh = TriangleMesh::default();
    for i in 0..nv as usize {
        let at = 16 + 12 * i;
        let v = [0, 1, 2].map(|k| f32::from_le_bytes(word(at + 4 * k)));
        if v.iter().any(|x| !x.is_finite()) {
            return Err(err(format!("vertex {i} is not finite: {v:?}")));
        }
        mesh.vertices.push(v);
    }
    let faces_at = (16 + 4 * (3 * nv + 3 * nn + 2 * nt)) as usize;
    for f in 0..nf as usize {
        let at = faces_at + 12 * f;
        let face = [0, 1, 2].map(|k| i32::from_le_bytes(word(at + 4 * k)));
        if face.iter().any(|&i| i < 0 || i as i64 >= nv) {
            return Err(err(format!("face {f} {face:?} names a vertex that does not exist")));
        }
        mesh.faces.push(face.map(|i| i as u32));
    }
    Ok(mesh)
}

/// How a mesh's inertia is computed (the mesh's `inertia` attribute).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum MeshInertia {
    /// MuJoCo's default: every tetrahedron (face and centroid) counted with
    /// a positive volume, right for convex meshes, too large for others.
    #[default]
    Legacy,
    /// Signed tetrahedra: the exact solid of a closed, consistently oriented mesh.
    Exact,
    /// A thin shell of uniform surface density.
    Shell,
    /// The solid convex hull of the vertices (MuJoCo computes it with qhull).
    Convex,
}

/// Where a mesh asset's vertices go: `v' = scale * R^T (v - refpos)`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MeshPlacement {
    /// `refpos`.
    pub refpos: Vector3<f64>,
    /// `R` of `refquat`.
    pub refrot: Matrix3<f64>,
    /// `scale`, per axis.
    pub scale: Vector3<f64>,
}

/// A mesh's mass properties at unit density, in the mesh frame after
/// placement: `measure` is its volume (its area for a shell), `com` its
/// centroid, and `moments` the principal moments about `com` along the
/// columns of `axes`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MeshProperties {
    pub measure: f64,
    pub com: Vector3<f64>,
    pub axes: Matrix3<f64>,
    pub moments: [f64; 3],
}

/// Centroid and area of a triangle.
fn triangle(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>, f64) {
    let center = (a + b + c) / 3.0;
    let n = (b - a).cross(&(c - a));
    let len = n.norm();
    if len < MJ_MINVAL {
        return (center, n, 0.0);
    }
    (center, n / len, 0.5 * len)
}

/// The mass properties of a mesh as MuJoCo's compiler computes them: the
/// vertices placed, then (volume) the tetrahedra from each face to the
/// area-weighted face centroid give the volume and CoM, the tetrahedra from
/// each face to the CoM the inertia (`legacy`: each volume taken positive);
/// (shell) the faces themselves. Errors say what MuJoCo says.
pub(crate) fn properties(
    mesh: &TriangleMesh,
    at: &MeshPlacement,
    kind: MeshInertia,
) -> std::result::Result<MeshProperties, String> {
    if mesh.vertices.len() < 4 {
        return Err("at least 4 vertices required".into());
    }
    let raw: Vec<Vector3<f64>> = mesh
        .vertices
        .iter()
        .map(|v| Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64))
        .collect();
    if mesh.faces.is_empty() && kind != MeshInertia::Convex {
        return Err("the mesh has no faces (only inertia=\"convex\" takes a point cloud)".into());
    }
    let mut faces: Vec<[usize; 3]> = Vec::with_capacity(mesh.faces.len());
    for (i, f) in mesh.faces.iter().enumerate() {
        if let Some(&bad) = f.iter().find(|&&k| k as usize >= raw.len()) {
            return Err(format!("in face {i}, vertex index {bad} does not exist"));
        }
        faces.push(f.map(|k| k as usize));
    }

    if kind == MeshInertia::Exact {
        // Two faces with the same directed edge face the same way across it.
        let mut edges: Vec<(usize, usize)> = Vec::with_capacity(3 * faces.len());
        for f in &faces {
            if triangle(&raw[f[0]], &raw[f[1]], &raw[f[2]]).2 > MJ_MINVAL.sqrt() {
                edges.extend([(f[0], f[1]), (f[1], f[2]), (f[2], f[0])]);
            }
        }
        edges.sort_unstable();
        if let Some(w) = edges.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!(
                "faces have inconsistent orientation (the faces with the vertices {} and {}); inertia=\"exact\" needs a consistently oriented surface",
                w[0].0 + 1,
                w[0].1 + 1
            ));
        }
    }
    if at.scale.x * at.scale.y * at.scale.z < 0.0 {
        // A mirroring scale turns the faces inside out: MuJoCo swaps their winding.
        for f in &mut faces {
            f.swap(1, 2);
        }
    }
    let v: Vec<Vector3<f64>> = raw
        .iter()
        .map(|p| (at.refrot.transpose() * (p - at.refpos)).component_mul(&at.scale))
        .collect();
    // The hull of the placed vertices, outward whatever the scale's sign.
    let hull = match kind {
        MeshInertia::Convex => convex_hull(&v)?,
        _ => Vec::new(),
    };
    if faces.is_empty() {
        faces.clone_from(&hull); // a point cloud: its hull is its surface
    }
    let tri = |f: &[usize; 3]| triangle(&v[f[0]], &v[f[1]], &v[f[2]]);

    let mut area = 0.0;
    let mut facecen = Vector3::zeros();
    for f in &faces {
        let (center, _, a) = tri(f);
        facecen += a * center;
        area += a;
    }
    if area < MJ_MINVAL {
        return Err("mesh surface area is too small".into());
    }
    facecen /= area;

    // Volume (or area) and centre of mass, of the hull for `Convex`.
    let solid = if kind == MeshInertia::Convex { &hull } else { &faces };
    let mut total = 0.0;
    let mut com = Vector3::zeros();
    for f in solid {
        let (center, normal, a) = tri(f);
        let mut w = match kind {
            MeshInertia::Shell => a,
            _ => (center - facecen).dot(&normal) * a / 3.0,
        };
        if kind == MeshInertia::Legacy {
            w = w.abs();
        }
        total += w;
        com += w * (center * 0.75 + facecen * 0.25);
    }
    if total < MJ_MINVAL {
        return Err(match kind {
            MeshInertia::Shell => "mesh surface area is too small".into(),
            _ if total < 0.0 => "mesh volume is negative (misoriented triangles)".into(),
            _ => "mesh volume is too small; try inertia=\"shell\"".into(),
        });
    }
    com /= total;

    // Second moments about the CoM: P_jk = sum w / C (2 sum_i x_ij x_ik + sum_{i != l} x_ij x_lk).
    let c = if kind == MeshInertia::Shell { 12.0 } else { 20.0 };
    let mut p = Matrix3::zeros();
    let mut measure = 0.0;
    for f in solid {
        let (d, e, g) = (v[f[0]] - com, v[f[1]] - com, v[f[2]] - com);
        let (center, normal, a) = triangle(&d, &e, &g);
        let mut w = match kind {
            MeshInertia::Shell => a,
            _ => center.dot(&normal) * a / 3.0,
        };
        if kind == MeshInertia::Legacy {
            w = w.abs();
        }
        measure += w;
        let sum = d + e + g;
        p += (w / c) * (d * d.transpose() + e * e.transpose() + g * g.transpose() + sum * sum.transpose());
    }
    let inertia = Matrix3::identity() * p.trace() - p;
    let eig = SymmetricEigen::new(inertia);
    let m = eig.eigenvalues;
    if m.min().is_nan() || m.min() <= 0.0 {
        return Err("eigenvalue of mesh inertia must be positive".into());
    }
    let violated = |a: f64, b: f64, c: f64| a + b < c * (1.0 - 1e-6) - 1e-9;
    if violated(m[0], m[1], m[2]) || violated(m[0], m[2], m[1]) || violated(m[1], m[2], m[0]) {
        return Err("eigenvalues of mesh inertia violate A + B >= C".into());
    }
    Ok(MeshProperties {
        measure,
        com,
        axes: eig.eigenvectors,
        moments: [m[0], m[1], m[2]],
    })
}

/// The convex hull of `points` as outward triangles (indices into `points`),
/// by quickhull: a first tetrahedron of extreme points; each face keeps the
/// points outside it (farther than a tolerance relative to the points'
/// extent); the farthest point of a face replaces the faces it sees (found
/// from that face across edges) by a fan from their horizon, and the points
/// of the replaced faces go to the new faces they are outside of. Points on
/// or within the hull are not vertices of it; any triangulation of the
/// hull's facets gives the same volume integrals.
fn convex_hull(points: &[Vector3<f64>]) -> std::result::Result<Vec<[usize; 3]>, String> {
    use std::collections::HashMap;
    let flat = || "the mesh's points are flat or collinear: its convex hull has no volume".to_string();
    let extent = points.iter().fold(0.0f64, |m, p| m.max(p.abs().max()));
    let eps = 1e-12 * extent.max(f64::MIN_POSITIVE);
    // The first tetrahedron: extreme in x, farthest from it, from their line, from their plane.
    let far = |from: &dyn Fn(&Vector3<f64>) -> f64| {
        (0..points.len())
            .map(|i| (i, from(&points[i])))
            .fold((0, -1.0), |best, x| if x.1 > best.1 { x } else { best })
    };
    let (a, _) = far(&|p| -p.x);
    let (b, dab) = far(&|p| (p - points[a]).norm());
    if dab <= eps {
        return Err(flat());
    }
    let ab = (points[b] - points[a]) / dab;
    let (c, dc) = far(&|p| (p - points[a]).cross(&ab).norm());
    if dc <= eps {
        return Err(flat());
    }
    let normal = ab.cross(&(points[c] - points[a])).normalize();
    let (d, dd) = far(&|p| (p - points[a]).dot(&normal).abs());
    if dd <= eps {
        return Err(flat());
    }
    struct Face {
        v: [usize; 3],
        n: Vector3<f64>,
        norm: f64,
        alive: bool,
        outside: Vec<usize>,
    }
    let height = |f: &Face, p: usize| {
        if f.norm > 0.0 {
            f.n.dot(&(points[p] - points[f.v[0]])) / f.norm
        } else {
            0.0
        }
    };
    let mut faces: Vec<Face> = Vec::new();
    let mut edges: HashMap<(usize, usize), usize> = HashMap::new();
    let add = |faces: &mut Vec<Face>, edges: &mut HashMap<(usize, usize), usize>, v: [usize; 3]| {
        let n = (points[v[1]] - points[v[0]]).cross(&(points[v[2]] - points[v[0]]));
        let id = faces.len();
        for k in 0..3 {
            edges.insert((v[k], v[(k + 1) % 3]), id);
        }
        faces.push(Face {
            v,
            n,
            norm: n.norm(),
            alive: true,
            outside: Vec::new(),
        });
        id
    };
    // Outward: the tetrahedron's fourth point is behind each face.
    let side = (points[d] - points[a]).dot(&normal);
    let tet = if side < 0.0 {
        [[a, b, c], [a, d, b], [b, d, c], [c, d, a]]
    } else {
        [[a, c, b], [a, b, d], [b, c, d], [c, a, d]]
    };
    let first: Vec<usize> = tet.into_iter().map(|f| add(&mut faces, &mut edges, f)).collect();
    // Each point goes to the first face it is outside of, if any.
    let assign = |faces: &mut Vec<Face>, candidates: &[usize], p: usize| {
        if let Some(&f) = candidates.iter().find(|&&f| height(&faces[f], p) > eps) {
            faces[f].outside.push(p);
        }
    };
    for p in (0..points.len()).filter(|p| ![a, b, c, d].contains(p)) {
        assign(&mut faces, &first, p);
    }
    let mut work: Vec<usize> = first;
    let (mut visible, mut horizon, mut stack, mut orphans, mut fresh) = (vec![], vec![], vec![], vec![], vec![]);
    let mut seen: HashMap<usize, bool> = HashMap::new();
    while let Some(start) = work.pop() {
        if !faces[start].alive || faces[start].outside.is_empty() {
            continue;
        }
        let apex = faces[start]
            .outside
            .iter()
            .copied()
            .fold((usize::MAX, f64::NEG_INFINITY), |best, p| {
                let h = height(&faces[start], p);
                if h > best.1 {
                    (p, h)
                } else {
                    best
                }
            });
        let apex = apex.0;
        // The faces the apex sees: a connected region around `start`.
        visible.clear();
        seen.clear();
        stack.clear();
        stack.push(start);
        seen.insert(start, true);
        while let Some(f) = stack.pop() {
            visible.push(f);
            let v = faces[f].v;
            for k in 0..3 {
                let Some(&g) = edges.get(&(v[(k + 1) % 3], v[k])) else {
                    return Err("internal: the hull so far is not closed".into());
                };
                if let std::collections::hash_map::Entry::Vacant(e) = seen.entry(g) {
                    let sees = height(&faces[g], apex) > eps;
                    e.insert(sees);
                    if sees {
                        stack.push(g);
                    }
                }
            }
        }
        horizon.clear();
        orphans.clear();
        for &f in &visible {
            let v = faces[f].v;
            for k in 0..3 {
                let (s, t) = (v[k], v[(k + 1) % 3]);
                let across = edges.get(&(t, s)).and_then(|g| seen.get(g)).copied();
                if across != Some(true) {
                    horizon.push((s, t));
                }
            }
        }
        for &f in &visible {
            faces[f].alive = false;
            orphans.append(&mut faces[f].outside);
            let v = faces[f].v;
            for k in 0..3 {
                edges.remove(&(v[k], v[(k + 1) % 3]));
            }
        }
        fresh.clear();
        for &(s, t) in &horizon {
            fresh.push(add(&mut faces, &mut edges, [s, t, apex]));
        }
        for &p in orphans.iter().filter(|&&p| p != apex) {
            assign(&mut faces, &fresh, p);
        }
        work.extend_from_slice(&fresh);
    }
    Ok(faces.into_iter().filter(|f| f.alive).map(|f| f.v).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points spread over a sphere (a golden-angle spiral) and some inside:
    /// every point is within the hull, the hull is closed (each edge once
    /// each way), Euler's `V - E + F = 2`, and its volume just under the
    /// sphere's.
    #[test]
    fn the_hull_of_a_sphere_cloud_is_closed_and_contains_every_point() {
        let n = 4000;
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let mut points: Vec<Vector3<f64>> = (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let t = golden * i as f64;
                Vector3::new(r * t.cos(), r * t.sin(), z)
            })
            .collect();
        points.extend((0..500).map(|i| Vector3::new(0.5, -0.3, 0.2) * ((i % 7) as f64 / 10.0)));
        let hull = convex_hull(&points).unwrap();
        let mut directed = std::collections::HashSet::new();
        for f in &hull {
            for k in 0..3 {
                assert!(directed.insert((f[k], f[(k + 1) % 3])), "an edge twice the same way");
            }
        }
        assert!(
            directed.iter().all(|&(s, t)| directed.contains(&(t, s))),
            "the hull is not closed"
        );
        let vertices: std::collections::HashSet<usize> = hull.iter().flatten().copied().collect();
        assert_eq!(
            vertices.len(),
            n,
            "every sphere point is a hull vertex, no inner point is"
        );
        assert_eq!(
            vertices.len() as i64 - (directed.len() / 2) as i64 + hull.len() as i64,
            2
        );
        let mut volume = 0.0;
        for f in &hull {
            let (p, q, r) = (points[f[0]], points[f[1]], points[f[2]]);
            let normal = (q - p).cross(&(r - p));
            volume += p.dot(&normal) / 6.0;
            for x in &points {
                assert!(
                    normal.dot(&(x - p)) <= 1e-12 * normal.norm(),
                    "a point outside the hull"
                );
            }
        }
        let sphere = 4.0 / 3.0 * std::f64::consts::PI;
        assert!(volume < sphere && volume > 0.998 * sphere, "{volume} vs {sphere}");
    }
}
