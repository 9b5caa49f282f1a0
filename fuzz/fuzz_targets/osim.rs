//! OpenSim model text -> `Model::from_osim_str` -> if it builds, FK, CRB
//! inertia (every frame), CoM, the ellipsoid and the momentum rate (coupled
//! joints' second derivatives) at the zero pose. Any panic, abort, stack
//! overflow, leak-sized allocation (over libFuzzer's -rss_limit_mb /
//! -malloc_limit_mb) or hang (-timeout) is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rmp_core::algorithm::{
    center_of_mass, centroidal_momentum_rate, crb_inertia, equimomental_ellipsoid, forward_kinematics,
};
use rmp_core::{GeneralizedAcceleration, InertiaFrame, Model, RobotState, Se3, Twist, Workspace};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(model) = Model::from_osim_str(text) else {
        return;
    };
    let mut ws = Workspace::new(&model);
    let q = vec![0.0; model.nq()];
    let ones = vec![1.0; model.nq()];
    let base = Se3::identity();
    let _ = forward_kinematics(&model, &mut ws, &q, &base);
    for frame in [InertiaFrame::World, InertiaFrame::Base, InertiaFrame::Centroidal] {
        let _ = crb_inertia(&model, &mut ws, &q, &base, frame);
    }
    let _ = center_of_mass(&model, &mut ws, &q, &base);
    let _ = equimomental_ellipsoid(&model, &mut ws, &q, &base);
    let moving = RobotState {
        q: &q,
        base,
        qdot: &ones,
        v0: Twist::zeros(),
    };
    let accelerating = GeneralizedAcceleration {
        qddot: &ones,
        a0: Twist::zeros(),
    };
    let _ = centroidal_momentum_rate(&model, &mut ws, &moving, &accelerating);
});
