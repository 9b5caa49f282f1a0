//! URDF text -> `Model::from_urdf_str` (floating and fixed base) -> if it
//! builds, FK, CRB inertia (every frame), CoM and the ellipsoid at the zero
//! pose. Any panic, abort, stack overflow, leak-sized allocation (over
//! libFuzzer's -rss_limit_mb / -malloc_limit_mb) or hang (-timeout) is a bug.
//! Replayed in the normal suite by crates/rmp-core/tests/hostile_inputs.rs
//! (`fuzz_regressions_urdf`) from tests/fuzz-regressions/urdf/.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rmp_core::algorithm::{
    center_of_mass, crb_inertia, equimomental_ellipsoid, forward_kinematics,
};
use rmp_core::{BaseKind, InertiaFrame, Model, Se3, Workspace};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for kind in [BaseKind::Floating, BaseKind::Fixed] {
        let Ok(model) = Model::from_urdf_str(text, kind) else {
            continue;
        };
        let mut ws = Workspace::new(&model);
        let q = vec![0.0; model.nq()];
        let base = Se3::identity();
        let _ = forward_kinematics(&model, &mut ws, &q, &base);
        for frame in [
            InertiaFrame::World,
            InertiaFrame::Base,
            InertiaFrame::Centroidal,
        ] {
            let _ = crb_inertia(&model, &mut ws, &q, &base, frame);
        }
        let _ = center_of_mass(&model, &mut ws, &q, &base);
        let _ = equimomental_ellipsoid(&model, &mut ws, &q, &base);
    }
});
