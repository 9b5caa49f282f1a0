//! Bytes -> the mesh readers (binary STL, OBJ, MuJoCo's MSH). Each returns a
//! mesh or an error; a mesh's face indices name its vertices. Any panic,
//! abort, leak-sized allocation or hang is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rmp_core::model::mesh::{parse_msh, parse_obj, parse_stl, TriangleMesh};

fn check(mesh: TriangleMesh) {
    let n = mesh.vertices.len() as u32;
    assert!(mesh.faces.iter().flatten().all(|&i| i < n));
}

fuzz_target!(|data: &[u8]| {
    for parse in [parse_stl, parse_obj, parse_msh] {
        if let Ok(mesh) = parse(data, "fuzz") {
            check(mesh);
        }
    }
});
