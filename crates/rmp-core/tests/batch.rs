//! The batch calls (`rmp_core::batch`) against the single-configuration
//! calls, configuration by configuration, on seeded random states of every
//! kind of model: the shipped humanoid (floating and fixed base), a URDF of
//! mimic, prismatic and skew-axis joints, OpenSim's gait2392 (coupled
//! joints) and an MJCF of ball joints. Batches of 0, 1, a remainder (not a
//! multiple of the lane count) and several full chunks.
//!
//! The batch path does, lane by lane, the single calls' floating-point
//! operations in their order, so the results are compared bit for bit
//! (through `Debug`, which prints every `f64` in its shortest round-trip
//! form, so that NaN fields of a flight state compare too); a mismatch
//! reports the largest distance in ulps.

mod common;
use common::*;
use rmp_core::algorithm::{center_of_mass, crb_inertia, forward_kinematics, rmp_sample, Ground};
use rmp_core::batch::{
    center_of_mass_batch, crb_inertia_batch, forward_kinematics_batch, rmp_sample_batch, BatchMotion, BatchWorkspace,
    Continuity, LANES,
};
use rmp_core::{BaseKind, GeneralizedAcceleration, InertiaFrame, Model, RmpError, RobotState, Se3, Twist, Workspace};

/// Revolute joints about a skew axis and mimic joints (one behind a fixed
/// joint), a prismatic joint along a skew axis.
const MIMIC_URDF: &str = r#"<robot name="mimic">
  <link name="base"><inertial><mass value="2"/><origin xyz="0 0 0.1"/><inertia ixx="0.1" iyy="0.2" izz="0.15" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="a"><inertial><mass value="1"/><origin xyz="0.2 0 0"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><mass value="0.5"/><origin xyz="0 0.1 0.05"/><inertia ixx="0.01" iyy="0.01" izz="0.005" ixy="0.001" ixz="0" iyz="0"/></inertial></link>
  <link name="c"><inertial><mass value="0.7"/><origin xyz="0 0 -0.2"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="d"><inertial><mass value="0.3"/><origin xyz="0.05 0 0"/><inertia ixx="0.003" iyy="0.002" izz="0.002" ixy="0" ixz="0.0005" iyz="0"/></inertial></link>
  <link name="e"><inertial><mass value="0.4"/><origin xyz="0 0 -0.15"/><inertia ixx="0.004" iyy="0.004" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0.1 0 0.2" rpy="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.4 0 0" rpy="0 0.2 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/><mimic joint="ja" multiplier="-2" offset="0.3"/></joint>
  <joint name="jc" type="prismatic"><parent link="base"/><child link="c"/><origin xyz="0 0.1 0"/><axis xyz="0 0.6 0.8"/><limit lower="-0.2" upper="0.2" effort="1" velocity="1"/></joint>
  <joint name="jd" type="fixed"><parent link="c"/><child link="d"/><origin xyz="0 0 -0.3" rpy="0.3 0 0"/></joint>
  <joint name="je" type="revolute"><parent link="d"/><child link="e"/><origin xyz="0.1 0 0"/><axis xyz="0.6 0 0.8"/><limit lower="-2" upper="2" effort="1" velocity="1"/><mimic joint="ja" multiplier="0.5"/></joint>
</robot>"#;

const GAIT2392: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../rmp-py/tests/data/opensim/subject01_simbody_adjusted.osim"
));

const WALKER: &str = include_str!("data/ball_walker.xml");

fn models() -> Vec<(&'static str, Model)> {
    vec![
        ("humanoid", Model::humanoid()),
        ("humanoid fixed", Model::humanoid().with_base_kind(BaseKind::Fixed)),
        ("mimic", Model::from_urdf_str(MIMIC_URDF, BaseKind::Floating).unwrap()),
        ("gait2392", Model::from_osim_str(GAIT2392).unwrap()),
        ("ball walker", Model::from_mjcf_str(WALKER, ".").unwrap()),
    ]
}

/// Batch sizes: none, one, a remainder, a remainder after full chunks.
const SIZES: [usize; 4] = [0, 1, LANES - 3, 3 * LANES + 5];

/// The number of doubles between `a` and `b` (both finite).
fn ulps(a: f64, b: f64) -> u64 {
    let key = |x: f64| {
        let bits = x.to_bits() as i64;
        if bits < 0 {
            i64::MIN - bits
        } else {
            bits
        }
    };
    key(a).abs_diff(key(b))
}

/// `a` and `b` have the same bits (their `Debug` forms agree); else panics
/// with the largest ulp distance over the numbers `values` gives.
fn assert_same<T: std::fmt::Debug>(a: &T, b: &T, values: impl Fn(&T) -> Vec<f64>, what: &str) {
    if format!("{a:?}") != format!("{b:?}") {
        let worst = values(a).iter().zip(values(b)).map(|(x, y)| ulps(*x, y)).max();
        panic!("{what}: batch and single call differ, by up to {worst:?} ulps\n{a:?}\n{b:?}");
    }
}

fn pose_values(t: &Se3) -> Vec<f64> {
    t.rotation.iter().chain(t.translation.iter()).copied().collect()
}

fn inertia_values(i: &rmp_core::SpatialInertia) -> Vec<f64> {
    i.rotational
        .iter()
        .chain(i.first_moment.iter())
        .chain([&i.mass])
        .copied()
        .collect()
}

/// `n` random configurations: `q` row-major, base poses.
fn configs(rng: &mut Rng, model: &Model, n: usize) -> (Vec<f64>, Vec<Se3>) {
    let mut qs = Vec::new();
    let mut bases = Vec::new();
    for _ in 0..n {
        qs.extend(rng.q(model));
        bases.push(rng.base());
    }
    (qs, bases)
}

#[test]
fn forward_kinematics_equals_the_single_call_bit_for_bit() {
    let mut rng = Rng(0x9E37_79B9);
    for (name, model) in models() {
        let mut batch = BatchWorkspace::new(&model, 64);
        let mut ws = Workspace::new(&model);
        let nq = model.nq();
        for n in SIZES {
            let (qs, bases) = configs(&mut rng, &model, n);
            forward_kinematics_batch(&model, &mut batch, &qs, &bases).unwrap();
            assert_eq!(batch.len(), n);
            for k in 0..n {
                forward_kinematics(&model, &mut ws, &qs[k * nq..(k + 1) * nq], &bases[k]).unwrap();
                for (i, single) in ws.world_from_body.iter().enumerate() {
                    let what = format!("{name}, N = {n}, configuration {k}, body {i}");
                    assert_same(&batch.world_from_body(k, i), single, pose_values, &what);
                }
            }
        }
    }
}

#[test]
fn com_and_crb_inertia_equal_the_single_calls_bit_for_bit() {
    let mut rng = Rng(0x51_7CC1);
    for (name, model) in models() {
        let mut batch = BatchWorkspace::new(&model, 64);
        let mut ws = Workspace::new(&model);
        let nq = model.nq();
        for n in SIZES {
            let (qs, bases) = configs(&mut rng, &model, n);
            let coms = center_of_mass_batch(&model, &mut batch, &qs, &bases).unwrap().to_vec();
            assert_eq!(coms.len(), n);
            for (k, com) in coms.iter().enumerate() {
                let single = center_of_mass(&model, &mut ws, &qs[k * nq..(k + 1) * nq], &bases[k]).unwrap();
                let values = |v: &nalgebra::Vector3<f64>| v.iter().copied().collect();
                assert_same(com, &single, values, &format!("{name}, N = {n}, CoM {k}"));
            }
            for frame in [InertiaFrame::World, InertiaFrame::Base, InertiaFrame::Centroidal] {
                let inertias = crb_inertia_batch(&model, &mut batch, &qs, &bases, frame)
                    .unwrap()
                    .to_vec();
                assert_eq!(inertias.len(), n);
                for (k, inertia) in inertias.iter().enumerate() {
                    let single = crb_inertia(&model, &mut ws, &qs[k * nq..(k + 1) * nq], &bases[k], frame).unwrap();
                    let what = format!("{name}, N = {n}, {frame:?} inertia {k}");
                    assert_same(inertia, &single, inertia_values, &what);
                }
            }
        }
    }
}

/// Random rates and accelerations for `n` configurations.
struct Motion {
    qs: Vec<f64>,
    bases: Vec<Se3>,
    qdot: Vec<f64>,
    v0: Vec<Twist>,
    qddot: Vec<f64>,
    a0: Vec<Twist>,
}

impl Motion {
    fn random(rng: &mut Rng, model: &Model, n: usize) -> Self {
        let (qs, bases) = configs(rng, model, n);
        let mut rates = || (0..n * model.nqdot()).map(|_| rng.symmetric()).collect::<Vec<f64>>();
        let (qdot, qddot) = (rates(), rates());
        let mut twists = || (0..n).map(|_| rng.twist(0.5)).collect::<Vec<Twist>>();
        let (v0, a0) = (twists(), twists());
        Self {
            qs,
            bases,
            qdot,
            v0,
            qddot,
            a0,
        }
    }

    fn batch(&self) -> BatchMotion<'_> {
        BatchMotion {
            q: &self.qs,
            bases: &self.bases,
            qdot: &self.qdot,
            v0: &self.v0,
            qddot: &self.qddot,
            a0: &self.a0,
        }
    }
}

#[test]
fn rmp_samples_equal_the_single_calls_bit_for_bit() {
    let mut rng = Rng(0xC0FF_EE11);
    for (name, model) in models() {
        let mut batch = BatchWorkspace::new(&model, 64);
        let mut ws = Workspace::new(&model);
        let (nq, nqdot) = (model.nq(), model.nqdot());
        // Gait2392's ground is Y up (its gravity); the others Z up. The
        // heights put the ground below the robot: some samples push, others fly.
        let ground = match model.gravity() {
            Some(g) => Ground {
                gravity: g,
                normal: -g,
                height: -1.0,
            },
            None => Ground::flat(-1.0),
        };
        for n in SIZES {
            let m = Motion::random(&mut rng, &model, n);
            let first = rmp_sample(
                &model,
                &mut ws,
                &RobotState {
                    q: &m.qs[..nq.min(m.qs.len())],
                    base: Se3::identity(),
                    qdot: &m.qdot[..nqdot.min(m.qdot.len())],
                    v0: Twist::zeros(),
                },
                &GeneralizedAcceleration {
                    qddot: &m.qddot[..nqdot.min(m.qddot.len())],
                    a0: Twist::zeros(),
                },
                &ground,
                None,
            )
            .ok()
            .map(|s| s.state);
            for continuity in [Continuity::Independent, Continuity::Sequence(first.as_ref())] {
                let samples = rmp_sample_batch(&model, &mut batch, &m.batch(), &ground, continuity)
                    .unwrap()
                    .to_vec();
                assert_eq!(samples.len(), n);
                assert!(m.batch().get(&model, n).is_none(), "no row past the end");
                let mut previous = match continuity {
                    Continuity::Independent => None,
                    Continuity::Sequence(p) => p.copied(),
                };
                for (k, sample) in samples.iter().enumerate() {
                    let state = RobotState {
                        q: &m.qs[k * nq..(k + 1) * nq],
                        base: m.bases[k],
                        qdot: &m.qdot[k * nqdot..(k + 1) * nqdot],
                        v0: m.v0[k],
                    };
                    let acceleration = GeneralizedAcceleration {
                        qddot: &m.qddot[k * nqdot..(k + 1) * nqdot],
                        a0: m.a0[k],
                    };
                    // BatchMotion::get gives the same row
                    let (row, row_acceleration) = m.batch().get(&model, k).expect("a row of the batch");
                    assert!(row.q == state.q && row.qdot == state.qdot && row.v0 == state.v0);
                    assert!(row.base == state.base && row_acceleration.qddot == acceleration.qddot);
                    assert!(row_acceleration.a0 == acceleration.a0);
                    let single =
                        rmp_sample(&model, &mut ws, &state, &acceleration, &ground, previous.as_ref()).unwrap();
                    let values = |s: &rmp_core::algorithm::RmpSample| {
                        let mut v: Vec<f64> = s.state.coordinates().to_vec();
                        v.extend(
                            s.momentum
                                .iter()
                                .chain(s.momentum_rate.iter())
                                .chain(s.state.com.iter()),
                        );
                        v.extend(s.state.angular_velocity.iter().flat_map(|w| w.iter().copied()));
                        v
                    };
                    let what = format!("{name}, N = {n}, {continuity:?}, sample {k}");
                    assert_same(sample, &single, values, &what);
                    if matches!(continuity, Continuity::Sequence(_)) {
                        previous = Some(single.state);
                    }
                }
            }
        }
    }
}

#[test]
fn bad_batches_are_typed_errors_naming_the_configuration() {
    let model = Model::humanoid();
    let nq = model.nq();
    let mut batch = BatchWorkspace::new(&model, 10);
    let mut rng = Rng(7);
    let (mut qs, bases) = configs(&mut rng, &model, 10);
    // Too many configurations for the workspace.
    let (more, more_bases) = configs(&mut rng, &model, 11);
    let e = forward_kinematics_batch(&model, &mut batch, &more, &more_bases).unwrap_err();
    assert!(matches!(&e, RmpError::Shape(m) if m.contains("at most 10")), "{e}");
    // q of the wrong length.
    let e = center_of_mass_batch(&model, &mut batch, &qs[1..], &bases).unwrap_err();
    assert!(matches!(&e, RmpError::Shape(m) if m.contains("qs must hold 10")), "{e}");
    // NaN in configuration 7, a non-finite base in configuration 3.
    qs[7 * nq + 2] = f64::NAN;
    let e = crb_inertia_batch(&model, &mut batch, &qs, &bases, InertiaFrame::World).unwrap_err();
    assert!(
        matches!(&e, RmpError::InvalidInput(m) if m.starts_with("configuration 7: q[2]")),
        "{e}"
    );
    qs[7 * nq + 2] = 0.0;
    let mut bad_bases = bases.clone();
    bad_bases[3].translation.x = f64::INFINITY;
    let e = crb_inertia_batch(&model, &mut batch, &qs, &bad_bases, InertiaFrame::World).unwrap_err();
    assert!(
        matches!(&e, RmpError::InvalidInput(m) if m.starts_with("configuration 3: base")),
        "{e}"
    );
    // A workspace made for another model.
    let other = Model::from_urdf_str(MIMIC_URDF, BaseKind::Floating).unwrap();
    let e = forward_kinematics_batch(&other, &mut batch, &qs[..other.nq()], &bases[..1]).unwrap_err();
    assert!(matches!(&e, RmpError::Shape(m) if m.contains("another model")), "{e}");
    // Rates of the wrong length, a non-finite acceleration in configuration 4.
    let mut m = Motion::random(&mut rng, &model, 10);
    let ground = Ground::flat(-1.0);
    let short = BatchMotion {
        qdot: &m.qdot[1..],
        ..m.batch()
    };
    let e = rmp_sample_batch(&model, &mut batch, &short, &ground, Continuity::Independent).unwrap_err();
    assert!(
        matches!(&e, RmpError::Shape(msg) if msg.starts_with("qdot must hold 10 rows")),
        "{e}"
    );
    m.a0[4][1] = f64::NAN;
    let e = rmp_sample_batch(&model, &mut batch, &m.batch(), &ground, Continuity::Independent).unwrap_err();
    assert!(
        matches!(&e, RmpError::InvalidInput(msg) if msg.starts_with("configuration 4: base acceleration")),
        "{e}"
    );
    // A bad quaternion of a ball joint.
    let walker = Model::from_mjcf_str(WALKER, ".").unwrap();
    let mut wb = BatchWorkspace::new(&walker, 4);
    let (mut wq, wbases) = configs(&mut rng, &walker, 2);
    wq[walker.nq()] = 3.0;
    let e = forward_kinematics_batch(&walker, &mut wb, &wq, &wbases).unwrap_err();
    assert!(
        matches!(&e, RmpError::InvalidInput(msg) if msg.starts_with("configuration 1: ") && msg.contains("unit quaternion")),
        "{e}"
    );
}

#[test]
fn a_massless_robot_has_no_com_in_a_batch_either() {
    let urdf = r#"<robot name="ghost"><link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let model = Model::from_urdf_str(urdf, BaseKind::Floating).unwrap();
    let mut batch = BatchWorkspace::new(&model, 2);
    let (qs, bases) = (vec![0.1, 0.2], vec![Se3::identity(); 2]);
    let e = center_of_mass_batch(&model, &mut batch, &qs, &bases).unwrap_err();
    assert!(matches!(e, RmpError::Undefined(_)), "{e}");
    let e = crb_inertia_batch(&model, &mut batch, &qs, &bases, InertiaFrame::Centroidal).unwrap_err();
    assert!(
        matches!(&e, RmpError::Undefined(m) if m.starts_with("configuration 0")),
        "{e}"
    );
    assert_eq!(
        crb_inertia_batch(&model, &mut batch, &qs, &bases, InertiaFrame::World).unwrap()[1].mass,
        0.0
    );
}
