//! MJCF text -> `Model::from_mjcf_str` (includes resolved in an empty
//! temporary directory, so an `<include>` names a missing file) -> if it
//! builds, FK, CRB inertia (every frame), CoM and the ellipsoid at the zero
//! pose, floating and fixed. Any panic, abort, stack overflow, leak-sized
//! allocation (over libFuzzer's -rss_limit_mb / -malloc_limit_mb) or hang
//! (-timeout) is a bug. Seeded with the MJCF snippets of the core tests.
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use rmp_core::algorithm::{center_of_mass, crb_inertia, equimomental_ellipsoid, forward_kinematics};
use rmp_core::{BaseKind, InertiaFrame, Model, Se3, Workspace};

fn dir() -> &'static std::path::Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| tempfile::tempdir().expect("temp dir")).path()
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(model) = Model::from_mjcf_str(text, dir()) else {
        return;
    };
    for kind in [BaseKind::Floating, BaseKind::Fixed] {
        let model = model.clone().with_base_kind(kind);
        let mut ws = Workspace::new(&model);
        let q = vec![0.0; model.nq()];
        let base = Se3::identity();
        let _ = forward_kinematics(&model, &mut ws, &q, &base);
        for frame in [InertiaFrame::World, InertiaFrame::Base, InertiaFrame::Centroidal] {
            let _ = crb_inertia(&model, &mut ws, &q, &base, frame);
        }
        let _ = center_of_mass(&model, &mut ws, &q, &base);
        let _ = equimomental_ellipsoid(&model, &mut ws, &q, &base);
    }
});
