//! End-to-end tests of `rmp-cli reduce` through the built binary, with values
//! checked against independent computations from `rmp-core`.

mod common;

use std::collections::BTreeSet;
use std::path::Path;

use common::*;
use nalgebra::Vector3;
use rmp_core::algorithm::{center_of_mass, crb_inertia};
use rmp_core::spatial::exp_so3;
use rmp_core::{InertiaFrame, Model, Se3, Workspace};
use rmp_reduce::demo::SumoMotion;
use sha2::{Digest, Sha256};

const T0: u64 = 1_700_000_000_000_000_000;

fn secs_since_start(log_time: u64) -> f64 {
    (log_time - T0) as f64 * 1e-9
}

fn files_in(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

/// SHA-256 of the demo log reduced to CSV by the binary built from commit
/// b80be34, before the pipeline reused its buffers and read `/tf` in place.
/// A deliberate change of the reduction's numbers changes it, with the
/// reason in its commit.
const DEMO_CSV_SHA256: &str = "4dbf00440d841367737c91ed8cc7873165d70dbf66d5c072348b8a03b5ce1420";

/// The reduction of the demo is bit for bit the reference's: every number
/// of every row, in the same shortest round-trip text.
#[test]
fn demo_csv_is_byte_identical_to_the_reference() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo.csv");
    let o = run_path(&["reduce".as_ref(), demo().as_os_str(), "-o".as_ref(), out.as_os_str()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let digest: String = Sha256::digest(std::fs::read(&out).unwrap())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(digest, DEMO_CSV_SHA256);
}

/// The demo reduced to MCAP: one state per joint state, at its log time, and
/// a scene at most 60 times a second (the default `--scene-rate`), with the CoM, mass and centroidal inertia of `rmp-core` at that
/// sample's joints and the analytic pelvis pose (the log's /tf is at another
/// rate and phase, so this also checks the pose interpolation), and the CoP
/// within 3 mm of an independent finite-difference reference.
#[test]
fn demo_to_mcap_matches_rmp_core() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo.rmp.mcap");
    let o = run_path(&["reduce".as_ref(), demo().as_os_str(), "-o".as_ref(), out.as_os_str()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("wrote 400 samples"), "{}", stderr(&o));

    let model = Model::humanoid();
    let input = joint_states(&demo(), &model);
    assert_eq!(input.len(), 400);
    let all = read_all(&out);
    let scenes: Vec<_> = all.iter().filter(|(t, ..)| t == "/rmp/scene").collect();
    // 100 Hz joint states, scenes at least 1/60 s apart: every second sample
    assert_eq!(scenes.len(), 200);
    assert!(scenes.iter().all(|(_, s, ..)| s == "foxglove.SceneUpdate"));
    let states = states(&out);
    assert_eq!(states.len(), 400);
    let times: Vec<u64> = states.iter().map(|(lt, _)| *lt).collect();
    assert_eq!(
        times,
        input.keys().copied().collect::<Vec<_>>(),
        "one state per joint state, at its log time"
    );

    let mut ws = Workspace::new(&model);
    let mut motion = SumoMotion::new().unwrap();
    let mut worst_com: f64 = 0.0;
    let mut worst_cop: f64 = 0.0;
    for (i, (lt, s)) in states.iter().enumerate() {
        let q = &input[lt];
        let t = secs_since_start(*lt);
        let base = SumoMotion::pelvis(t);
        let com = center_of_mass(&model, &mut ws, q, &base).unwrap();
        worst_com = worst_com.max((v3(&s["com"]) - com).norm());
        assert!((s["mass"].as_f64().unwrap() - model.total_mass()).abs() < 1e-12);
        let ig = crb_inertia(&model, &mut ws, q, &base, InertiaFrame::Centroidal)
            .unwrap()
            .rotational_at_com();
        let got = &s["inertia"];
        for (key, (r, c)) in [
            ("xx", (0, 0)),
            ("xy", (0, 1)),
            ("xz", (0, 2)),
            ("yy", (1, 1)),
            ("yz", (1, 2)),
            ("zz", (2, 2)),
        ] {
            let g = got[key].as_f64().unwrap();
            assert!(
                (g - ig[(r, c)]).abs() < 1e-5 * ig.norm(),
                "inertia {key} at {t}: {g} vs {}",
                ig[(r, c)]
            );
        }
        assert_eq!(s["timestamp"]["sec"].as_u64().unwrap(), lt / 1_000_000_000);
        assert_eq!(s["timestamp"]["nsec"].as_u64().unwrap(), lt % 1_000_000_000);
        assert_eq!(s["coordinates"].as_array().unwrap().len(), 11);
        // the CoP against an independent reference (5 ms central differences of the analytic motion)
        if i % 10 == 5 || !(2..=397).contains(&i) {
            let (cop_ref, _) = reference_cop(
                &model,
                &mut |t| motion.joints(t).unwrap(),
                &SumoMotion::pelvis,
                t,
                0.005,
            );
            let cop = v3(&s["cop"]);
            assert!(cop.z.abs() < 1e-12);
            let err = (Vector3::new(cop.x, cop.y, 0.0) - Vector3::new(cop_ref.x, cop_ref.y, 0.0)).norm();
            let tol = if (2..=397).contains(&i) { 0.003 } else { 0.01 };
            assert!(err < tol, "CoP at t = {t}: {cop:?} vs reference {cop_ref:?} ({err} m)");
            worst_cop = worst_cop.max(err);
            // and it lies between the feet (the support polygon)
            assert!(cop.y.abs() < 0.2 && cop.x.abs() < 0.2, "CoP {cop:?} outside the feet");
        }
    }
    assert!(worst_com < 1e-5, "CoM error {worst_com} m (pose interpolation)");
    assert!(worst_cop > 0.0);
    // the leg and the 11 coordinates are consistent with com/cop
    let (_, s) = &states[200];
    let leg = v3(&s["com"]) - v3(&s["cop"]);
    assert!((s["leg_length"].as_f64().unwrap() - leg.norm()).abs() < 1e-9);
    let c: Vec<f64> = s["coordinates"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!((c[6] - leg.norm()).abs() < 1e-9);
    assert!((c[7] - (leg.z / leg.norm()).asin()).abs() < 1e-9);
    assert!((c[9] - s["cop"]["x"].as_f64().unwrap()).abs() < 1e-12);

    // metadata: tool version, URDF digest, topics
    let meta = metadata(&out);
    let digest: String = Sha256::digest(rmp_core::model::HUMANOID_URDF.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(meta["urdf_sha256"], digest);
    assert!(meta["tool"].starts_with("rmp-cli "));
    assert_eq!(meta["urdf_source"], "/robot_description");
    assert!(meta["topics_used"].contains("/joint_states") && meta["topics_used"].contains("/tf"));
    assert_eq!(meta["world_frame"], "world");
    assert_eq!(meta["samples"], "400");
    // scene: ellipsoid sphere sized twice the semi-axes, at the CoM, in the world frame
    // (protobuf, decoded by prost with the official foxglove types)
    use prost::Message;
    let at = scenes
        .iter()
        .find(|(_, _, lt, _)| *lt == states[200].0)
        .expect("a scene at sample 200");
    let scene = foxglove::messages::SceneUpdate::decode(at.3.as_slice()).unwrap();
    let e = &scene.entities[0];
    assert_eq!(e.frame_id, "world");
    let xyz = |v: Option<foxglove::messages::Vector3>| {
        let v = v.unwrap();
        nalgebra::Vector3::new(v.x, v.y, v.z)
    };
    let semi = v3(&states[200].1["ellipsoid"]["semi_axes"]);
    assert!((xyz(e.spheres[0].size) - 2.0 * semi).norm() < 1e-12);
    assert!((xyz(e.spheres[0].pose.and_then(|p| p.position)) - v3(&states[200].1["com"])).norm() < 1e-12);
    let p = e.lines[0].points[0];
    assert!((nalgebra::Vector3::new(p.x, p.y, p.z) - v3(&states[200].1["cop"])).norm() < 1e-12);
}

/// CSV: header first, one row per sample, the same numbers as the MCAP.
#[test]
fn demo_to_csv_matches_mcap() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("out.csv");
    let mcap_out = dir.path().join("out.mcap");
    let o = run_path(&[
        "reduce".as_ref(),
        demo().as_os_str(),
        "-o".as_ref(),
        csv.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "--quiet prints nothing: {}", stderr(&o));
    let o = run_path(&[
        "reduce".as_ref(),
        demo().as_os_str(),
        "-o".as_ref(),
        mcap_out.as_os_str(),
        "--format".as_ref(),
        "mcap".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(0));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "timestamp_sec");
    let raw: Vec<Vec<String>> = lines.map(|l| l.split(',').map(str::to_string).collect()).collect();
    let rows: Vec<Vec<f64>> = raw
        .iter()
        .map(|r| r.iter().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 400);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let states = states(&mcap_out);
    for ((row, r), (lt, s)) in rows.iter().zip(&raw).zip(&states) {
        assert_eq!(r[col("log_time")].parse::<u64>().unwrap(), *lt);
        assert_eq!(r[col("timestamp_sec")].parse::<u64>().unwrap(), lt / 1_000_000_000);
        assert_eq!(r[col("timestamp_nsec")].parse::<u64>().unwrap(), lt % 1_000_000_000);
        // (serde_json's default float parser may be 1 ulp off)
        let same = |a: f64, b: &serde_json::Value| (a - b.as_f64().unwrap()).abs() <= 1e-15 * a.abs().max(1.0);
        assert!(same(row[col("com_x")], &s["com"]["x"]));
        assert!(same(row[col("cop_y")], &s["cop"]["y"]));
        assert!(same(row[col("inertia_zz")], &s["inertia"]["zz"]));
        assert!(same(row[col("semi_axis_x")], &s["ellipsoid"]["semi_axes"]["x"]));
        assert!(same(row[col("orientation_w")], &s["ellipsoid"]["orientation"]["w"]));
        assert!(same(row[col("coord_phi")], &s["coordinates"][8]));
        assert!(same(row[col("theta")], &s["theta"]));
    }
}

/// `--state-encoding json` writes the same states as the default protobuf
/// (every field, NaN as null), each channel with its own schema encoding.
#[test]
fn json_and_protobuf_states_agree() {
    let dir = tempfile::tempdir().unwrap();
    let (proto, json) = (dir.path().join("p.mcap"), dir.path().join("j.mcap"));
    for (out, extra) in [(&proto, None), (&json, Some("json"))] {
        let mut args: Vec<std::ffi::OsString> = vec!["reduce".into(), demo().into(), "-o".into(), out.into()];
        if let Some(e) = extra {
            args.extend(["--state-encoding".into(), e.into()]);
        }
        let args: Vec<&std::ffi::OsStr> = args.iter().map(AsRef::as_ref).collect();
        let o = run_path(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let encoding = |path: &Path| {
        let bytes = std::fs::read(path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let channel = summary
            .channels
            .values()
            .find(|c| c.topic == "/rmp/state")
            .unwrap()
            .clone();
        let schema = channel.schema.as_ref().unwrap();
        (
            channel.message_encoding.clone(),
            schema.name.clone(),
            schema.encoding.clone(),
        )
    };
    assert_eq!(
        encoding(&proto),
        ("protobuf".into(), "rmp.State".into(), "protobuf".into())
    );
    assert_eq!(
        encoding(&json),
        ("json".into(), "rmp.State".into(), "jsonschema".into())
    );
    let (p, j) = (states(&proto), states(&json));
    assert_eq!(p.len(), 400);
    assert_eq!(p, j);
    assert!(std::fs::metadata(&proto).unwrap().len() < std::fs::metadata(&json).unwrap().len());
}

/// `--urdf` overrides /robot_description: a heavier pelvis shows in the mass.
#[test]
fn urdf_option_is_used() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = rmp_core::model::HUMANOID_URDF.replacen("<mass value=\"6\"/>", "<mass value=\"8\"/>", 1);
    assert_ne!(urdf, rmp_core::model::HUMANOID_URDF);
    let path = dir.path().join("heavy.urdf");
    std::fs::write(&path, &urdf).unwrap();
    let out = dir.path().join("o.mcap");
    let o = run_path(&[
        "reduce".as_ref(),
        demo().as_os_str(),
        "--urdf".as_ref(),
        path.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s = states(&out);
    let want = Model::humanoid().total_mass() + 2.0;
    assert!((s[0].1["mass"].as_f64().unwrap() - want).abs() < 1e-9);
    assert!(metadata(&out)["urdf_source"].starts_with("--urdf"));
}

// ------------------------------------------------------------------ hand-made logs

/// A test motion (no IK): analytic joints and base.
fn q_of(t: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|j| 0.2 * ((1.0 + 0.1 * j as f64) * t + j as f64).sin())
        .collect()
}

fn qd_of(t: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|j| 0.2 * (1.0 + 0.1 * j as f64) * ((1.0 + 0.1 * j as f64) * t + j as f64).cos())
        .collect()
}

fn base_of(t: f64) -> Se3 {
    Se3::new(
        exp_so3(&Vector3::new(0.05 * (2.0 * t).sin(), 0.1 * t, 0.2 * (1.3 * t).cos())),
        Vector3::new(0.3 * t, 0.05 * (3.0 * t).sin(), 0.68 + 0.02 * (2.0 * t).cos()),
    )
}

struct Spec {
    n: usize,
    joint_dt: f64,
    pose_dt: f64,
    pose_phase: f64,
    base: &'static str, // "tf", "pose", "odom", "none"
    velocity: bool,
    extra_joint: bool,
    drop_joint: Option<usize>,
    chunked: bool,
    description: bool,
    compression: Option<mcap::Compression>,
}

impl Default for Spec {
    fn default() -> Self {
        Spec {
            n: 200,
            joint_dt: 0.01,
            pose_dt: 1.0 / 60.0,
            pose_phase: 0.0037,
            base: "tf",
            velocity: false,
            extra_joint: false,
            drop_joint: None,
            chunked: true,
            description: true,
            compression: Some(mcap::Compression::Zstd),
        }
    }
}

fn ns(t: f64) -> u64 {
    (T0 as i64 + (t * 1e9).round() as i64) as u64
}

/// Writes a log; `tamper(i, bytes)` may alter joint-state message `i`.
fn write_log(path: &Path, spec: &Spec, tamper: &mut dyn FnMut(usize, &mut Vec<u8>)) -> Vec<String> {
    let model = Model::humanoid();
    let mut names: Vec<String> = model.joint_names().map(str::to_string).collect();
    names.reverse(); // any order
    let n = names.len();
    let mut w = LogWriter::create_with(path, spec.chunked, spec.compression);
    if spec.description {
        w.robot_description(T0 - 1_000_000, rmp_core::model::HUMANOID_URDF);
    }
    let t_end = spec.n as f64 * spec.joint_dt;
    let mut pose_t = -spec.pose_dt + spec.pose_phase;
    let mut events: Vec<(f64, usize)> = (0..spec.n).map(|i| (i as f64 * spec.joint_dt, i)).collect();
    if spec.base != "none" {
        while pose_t < t_end + spec.pose_dt {
            events.push((pose_t, usize::MAX));
            pose_t += spec.pose_dt;
        }
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (t, i) in events {
        if i == usize::MAX {
            let pose = base_of(t);
            match spec.base {
                "tf" => w.tf(ns(t), "odom", "pelvis", &pose),
                "pose" => w.pose_stamped("/base_pose", ns(t), "odom", &pose),
                "odom" => w.odometry("/odom", ns(t), "odom", "pelvis", &pose),
                _ => {}
            }
            continue;
        }
        // model order -> published (reversed) order
        let qm = q_of(t, n);
        let qdm = qd_of(t, n);
        let model_names: Vec<String> = model.joint_names().map(str::to_string).collect();
        let mut pub_names = names.clone();
        let mut q: Vec<f64> = pub_names
            .iter()
            .map(|nm| qm[model_names.iter().position(|m| m == nm).unwrap()])
            .collect();
        let mut qd: Vec<f64> = pub_names
            .iter()
            .map(|nm| qdm[model_names.iter().position(|m| m == nm).unwrap()])
            .collect();
        if let Some(k) = spec.drop_joint {
            pub_names.remove(k);
            q.remove(k);
            qd.remove(k);
        }
        if spec.extra_joint {
            pub_names.push("gripper_finger".into());
            q.push(0.01);
            qd.push(0.0);
        }
        let msg = rmp_reduce::input::ros_msgs::JointState {
            header: rmp_reduce::input::ros_msgs::Header {
                stamp: rmp_reduce::input::ros_msgs::Time::from_nanos(ns(t)),
                frame_id: String::new(),
            },
            name: pub_names,
            position: q,
            velocity: if spec.velocity { qd } else { Vec::new() },
            effort: Vec::new(),
        };
        let mut bytes = rmp_reduce::input::ros_msgs::encode(&msg).unwrap();
        tamper(i, &mut bytes);
        w.raw(
            "/joint_states",
            rmp_reduce::input::ros_msgs::type_names::JOINT_STATE,
            ns(t),
            &bytes,
        );
    }
    w.finish();
    names
}

fn reduce(log: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<&std::ffi::OsStr> = vec!["reduce".as_ref(), log.as_os_str(), "-o".as_ref(), out.as_os_str()];
    args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
    run_path(&args)
}

/// CoM at every sample equals rmp-core's at the analytic state, whatever the
/// base source; one warning names the unknown joint.
#[test]
fn base_sources_and_extra_joint() {
    let dir = tempfile::tempdir().unwrap();
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    for (base, extra) in [
        ("tf", vec![]),
        ("pose", vec!["--base-topic", "/base_pose"]),
        ("odom", vec!["--base-topic", "/odom"]),
    ] {
        let log = dir.path().join(format!("{base}.mcap"));
        write_log(
            &log,
            &Spec {
                base,
                extra_joint: true,
                chunked: base != "pose",
                ..Default::default()
            },
            &mut |_, _| {},
        );
        let out = dir.path().join(format!("{base}.out.mcap"));
        let o = reduce(&log, &out, &extra);
        assert_eq!(o.status.code(), Some(0), "{base}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(
            err.matches("gripper_finger").count(),
            1,
            "one warning naming the extra joint: {err}"
        );
        let states = states(&out);
        assert_eq!(states.len(), 200, "{base}: {err}");
        let mut worst: f64 = 0.0;
        for (lt, s) in &states {
            let t = secs_since_start(*lt);
            let com = center_of_mass(&model, &mut ws, &q_of(t, model.nq()), &base_of(t)).unwrap();
            worst = worst.max((v3(&s["com"]) - com).norm());
        }
        assert!(worst < 2e-5, "{base}: CoM error {worst}");
        assert_eq!(metadata(&out)["world_frame"], "odom");
    }
}

/// lz4 and uncompressed chunks (rosbag2 writes either) give the same states as zstd.
#[test]
fn chunk_compressions_agree() {
    let dir = tempfile::tempdir().unwrap();
    let mut results = Vec::new();
    for (name, compression) in [
        ("zstd", Some(mcap::Compression::Zstd)),
        ("lz4", Some(mcap::Compression::Lz4)),
        ("none", None),
    ] {
        let log = dir.path().join(format!("{name}.mcap"));
        write_log(
            &log,
            &Spec {
                n: 120,
                compression,
                ..Default::default()
            },
            &mut |_, _| {},
        );
        let out = dir.path().join(format!("{name}.out.mcap"));
        let o = reduce(&log, &out, &[]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
        results.push(states(&out));
    }
    assert_eq!(results[0].len(), 120);
    assert_eq!(results[0], results[1]);
    assert_eq!(results[0], results[2]);
}

/// Measured velocities are used; the CoP agrees with the reference either way.
#[test]
fn velocity_from_the_log_or_differentiated() {
    let dir = tempfile::tempdir().unwrap();
    let model = Model::humanoid();
    let mut cops = Vec::new();
    for velocity in [true, false] {
        let log = dir.path().join(format!("v{velocity}.mcap"));
        write_log(
            &log,
            &Spec {
                velocity,
                ..Default::default()
            },
            &mut |_, _| {},
        );
        let out = dir.path().join(format!("v{velocity}.csv"));
        let o = reduce(&log, &out, &[]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let text = std::fs::read_to_string(&out).unwrap();
        let header: Vec<String> = text.lines().next().unwrap().split(',').map(str::to_string).collect();
        let cx = header.iter().position(|h| h == "cop_x").unwrap();
        let rows: Vec<Vec<f64>> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        cops.push(
            rows.iter()
                .map(|r| {
                    (
                        r[0] as u64 * 1_000_000_000 + r[1] as u64,
                        Vector3::new(r[cx], r[cx + 1], 0.0),
                    )
                })
                .collect::<Vec<_>>(),
        );
    }
    let n = model.nq();
    for k in [3usize, 50, 100, 150, 196] {
        let (lt, with_v) = cops[0][k];
        let (_, without_v) = cops[1][k];
        let t = secs_since_start(lt);
        let (reference, _) = reference_cop(&model, &mut |t| q_of(t, n), &base_of, t, 0.002);
        let reference = Vector3::new(reference.x, reference.y, 0.0);
        assert!(
            (with_v - reference).norm() < 0.005,
            "t {t}: measured velocity {with_v:?} vs {reference:?}"
        );
        assert!(
            (without_v - reference).norm() < 0.005,
            "t {t}: differentiated {without_v:?} vs {reference:?}"
        );
    }
}

#[test]
fn robot_description_missing_without_urdf_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("nodesc.mcap");
    write_log(
        &log,
        &Spec {
            description: false,
            n: 20,
            ..Default::default()
        },
        &mut |_, _| {},
    );
    let out = dir.path().join("x.mcap");
    let o = reduce(&log, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--urdf") && err.contains("/robot_description"), "{err}");
    // (the log has no /robot_description: nothing else may be read as one)
    assert!(!err.contains("has type"), "{err}");
    assert!(!out.exists());
    // with --urdf it works
    let urdf = dir.path().join("h.urdf");
    std::fs::write(&urdf, rmp_core::model::HUMANOID_URDF).unwrap();
    let o = reduce(&log, &out, &["--urdf", urdf.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn missing_joints_name_them() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("missing.mcap");
    let names = write_log(
        &log,
        &Spec {
            drop_joint: Some(3),
            n: 20,
            ..Default::default()
        },
        &mut |_, _| {},
    );
    let out = dir.path().join("x.mcap");
    let o = reduce(&log, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains(&names[3]) && err.contains("missing"), "{err}");
    assert!(!out.exists());
}

/// One sample with NaN and one with a corrupt CDR length (4 G names): both
/// skipped and counted, the rest reduced; under a 1 GB address-space limit,
/// so a length-driven allocation would abort the process.
#[test]
fn nan_and_corrupt_cdr_are_skipped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("bad.mcap");
    write_log(
        &log,
        &Spec {
            n: 100,
            ..Default::default()
        },
        &mut |i, bytes| {
            if i == 40 {
                // the name count follows the header: 4 (encapsulation) + 8 (stamp) + 4 (frame_id len) + 1 (NUL) -> aligned to 20
                bytes[4 + 16..4 + 20].copy_from_slice(&u32::MAX.to_le_bytes());
            }
            if i == 60 {
                // first position value -> NaN: find it by decoding and re-encoding
                let mut js: rmp_reduce::input::ros_msgs::JointState =
                    rmp_reduce::input::ros_msgs::decode(bytes).unwrap();
                js.position[5] = f64::NAN;
                *bytes = rmp_reduce::input::ros_msgs::encode(&js).unwrap();
            }
            if i == 70 {
                // a string length far past the end
                let len_at = 4 + 20;
                bytes[len_at..len_at + 4].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
            }
            if i == 80 {
                // fewer positions than names
                let mut js: rmp_reduce::input::ros_msgs::JointState =
                    rmp_reduce::input::ros_msgs::decode(bytes).unwrap();
                js.position.pop();
                *bytes = rmp_reduce::input::ros_msgs::encode(&js).unwrap();
            }
            if i == 90 {
                // the stamp of the previous sample (non-increasing time)
                let mut js: rmp_reduce::input::ros_msgs::JointState =
                    rmp_reduce::input::ros_msgs::decode(bytes).unwrap();
                js.header.stamp = rmp_reduce::input::ros_msgs::Time::from_nanos(ns(0.89));
                *bytes = rmp_reduce::input::ros_msgs::encode(&js).unwrap();
            }
        },
    );
    let out = dir.path().join("bad.csv");
    let cmd = format!(
        "ulimit -v 1000000; exec '{}' reduce '{}' -o '{}'",
        bin(),
        log.display(),
        out.display()
    );
    let o = std::process::Command::new("sh").arg("-c").arg(&cmd).output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("2 corrupt JointState"), "{err}");
    assert!(err.contains("1 NaN/inf"), "{err}");
    assert!(err.contains("1 JointState arrays of mismatched lengths"), "{err}");
    assert!(err.contains("1 non-increasing timestamp"), "{err}");
    assert!(
        err.contains("first: /joint_states message #"),
        "context names the message: {err}"
    );
    let rows: Vec<u64> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(rows.len(), 95);
    for bad in [40, 60, 70, 80, 90] {
        assert!(!rows.contains(&ns(bad as f64 * 0.01)), "sample {bad} was skipped");
    }
}

/// A log cut at 70% of its size: exit 3, "truncated" and the number of
/// messages recovered, and a state for (nearly) every joint state readable
/// before the cut. (The mcap crate's in-memory reader, used here as the
/// reference, drops the partial last chunk; the streaming reduce may recover
/// a few more messages from it.)
#[test]
fn truncated_log_exit_3_with_partial_output() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(demo()).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 7 / 10]).unwrap();
    let readable = read_prefix(&cut);
    let readable_js = readable.iter().filter(|(t, ..)| t == "/joint_states").count();
    let readable_used = readable
        .iter()
        .filter(|(t, ..)| t == "/joint_states" || t == "/tf")
        .count();
    assert!(readable_js > 100 && readable_js < 400, "{readable_js}");
    let out = dir.path().join("cut.rmp.mcap");
    let o = reduce(&cut, &out, &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("truncated"), "{err}");
    let recovered: usize = err
        .split("recovered ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no message count in: {err}"));
    assert!(
        recovered >= readable_used && recovered < 400 + 242,
        "recovered {recovered}, readable {readable_used}"
    );
    let n = states(&out).len();
    assert!(
        n + 3 >= readable_js && n < 400,
        "{n} states for {readable_js} readable joint states"
    );
    // the states are the first n joint states of the log, in order
    let model = Model::humanoid();
    let first: Vec<u64> = joint_states(&demo(), &model).keys().copied().take(n).collect();
    assert_eq!(states(&out).iter().map(|(t, _)| *t).collect::<Vec<_>>(), first);
}

/// Bytes flipped inside a chunk of an indexed log: the chunks before the
/// damage are reduced, exit 3.
#[test]
fn corrupt_chunk_mid_file() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("ok.mcap");
    write_log(
        &log,
        &Spec {
            n: 600,
            ..Default::default()
        },
        &mut |_, _| {},
    );
    let mut bytes = std::fs::read(&log).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(summary.chunk_indexes.len() >= 4, "{}", summary.chunk_indexes.len());
    let victim = &summary.chunk_indexes[summary.chunk_indexes.len() / 2];
    let at = (victim.chunk_start_offset + victim.chunk_length / 2) as usize;
    for b in &mut bytes[at..at + 64] {
        *b ^= 0x5A;
    }
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let out = dir.path().join("bad.rmp.mcap");
    let o = reduce(&bad, &out, &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("truncated or corrupt"), "{err}");
    let n = states(&out).len();
    assert!(n > 100 && n < 600, "{n}");
}

/// Schema and Channel records whose string lengths claim up to 4 GiB, in
/// the data section (unchunked log) and in the summary section (chunked
/// log), under a 1 GB address-space limit: never allocated. Damage in the
/// data section before any message is an error (exit 1, one line); a bad
/// summary is ignored for a linear scan of the intact data (exit 0).
#[test]
fn huge_string_lengths_in_schema_and_channel_records() {
    let dir = tempfile::tempdir().unwrap();
    let run_limited = |log: &Path, out: &Path| {
        let cmd = format!(
            "ulimit -v 1000000; exec '{}' reduce '{}' -o '{}'",
            bin(),
            log.display(),
            out.display()
        );
        std::process::Command::new("sh").arg("-c").arg(&cmd).output().unwrap()
    };
    // offsets of the first Schema (0x03) and Channel (0x04) record at or after `from`
    let find = |bytes: &[u8], from: usize, op: u8| -> usize {
        let mut at = from;
        while bytes[at] != op {
            at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        }
        at
    };
    for chunked in [false, true] {
        let log = dir.path().join(format!("log{chunked}.mcap"));
        write_log(
            &log,
            &Spec {
                n: 50,
                chunked,
                ..Default::default()
            },
            &mut |_, _| {},
        );
        let good = std::fs::read(&log).unwrap();
        let start = if chunked {
            // the summary section, from the footer
            u64::from_le_bytes(good[good.len() - 8 - 20..good.len() - 8 - 12].try_into().unwrap()) as usize
        } else {
            8 + 9 + u64::from_le_bytes(good[9..17].try_into().unwrap()) as usize
        };
        for (op, field) in [(0x03u8, 2usize), (0x04, 4)] {
            for len in [u32::MAX, 0x7FFF_FFFF, 1 << 28] {
                let mut bytes = good.clone();
                let at = find(&bytes, start, op) + 9 + field;
                bytes[at..at + 4].copy_from_slice(&len.to_le_bytes());
                let bad = dir.path().join("bad.mcap");
                std::fs::write(&bad, &bytes).unwrap();
                let out = dir.path().join("bad.csv");
                let o = run_limited(&bad, &out);
                let err = stderr(&o);
                assert!(!err.contains("memory allocation"), "{err}");
                if chunked {
                    assert_eq!(o.status.code(), Some(0), "summary {op:#x} {len:#x}: {err}");
                    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), 51);
                } else {
                    assert_eq!(o.status.code(), Some(1), "data {op:#x} {len:#x}: {err}");
                    assert_eq!(err.lines().count(), 1, "{err}");
                    assert!(err.contains("corrupt"), "{err}");
                    assert!(!out.exists());
                }
            }
        }
    }
}

#[test]
fn missing_file_not_mcap_and_random_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.mcap");
    let o = reduce(&dir.path().join("nope.mcap"), &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(stderr(&o).lines().count(), 1);
    assert!(stderr(&o).contains("cannot open"), "{}", stderr(&o));

    let text = dir.path().join("text.mcap");
    std::fs::write(&text, "this is not a log\n").unwrap();
    let o = reduce(&text, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("not an MCAP file"), "{}", stderr(&o));

    // random bytes, also after a valid magic
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut random = |n: usize| -> Vec<u8> {
        (0..n)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 24) as u8
            })
            .collect()
    };
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, random(100_000)).unwrap();
    let o = reduce(&junk, &out, &[]);
    assert_ne!(o.status.code(), Some(0));
    assert!(o.status.code().is_some_and(|c| c != 101), "no panic");
    let mut magic = mcap::MAGIC.to_vec();
    magic.extend(random(100_000));
    std::fs::write(&junk, magic).unwrap();
    let o = reduce(&junk, &out, &["--urdf", "/nonexistent.urdf"]);
    assert!(o.status.code().is_some_and(|c| c == 1), "{}", stderr(&o));
    let o = reduce(&junk, &out, &[]);
    assert!(o.status.code().is_some_and(|c| c != 0 && c != 101), "{}", stderr(&o));
    assert_eq!(
        files_in(dir.path()),
        ["junk.mcap", "text.mcap"].map(String::from).into_iter().collect(),
        "no output left"
    );
}

#[test]
fn start_end_filter() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("w.mcap");
    let start = format!("{}", T0 + 1_000_000_000);
    let end = format!("{}s", (T0 + 2_000_000_000) as f64 * 1e-9);
    let o = run_path(&[
        "reduce".as_ref(),
        demo().as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--start".as_ref(),
        start.as_ref(),
        "--end".as_ref(),
        end.as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s = states(&out);
    assert!(s.first().unwrap().0 >= T0 + 1_000_000_000 && s.last().unwrap().0 <= T0 + 2_000_000_000);
    assert!((99..=102).contains(&s.len()), "{}", s.len());
}

#[test]
fn fixed_base_needs_no_pose() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("fixed.mcap");
    write_log(
        &log,
        &Spec {
            base: "none",
            n: 50,
            ..Default::default()
        },
        &mut |_, _| {},
    );
    let out = dir.path().join("f.mcap");
    let o = reduce(&log, &out, &[]);
    assert_eq!(o.status.code(), Some(1), "a floating base needs a pose");
    assert!(stderr(&o).contains("no base pose"), "{}", stderr(&o));
    let o = reduce(&log, &out, &["--fixed-base"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    for (lt, s) in states(&out) {
        let t = secs_since_start(lt);
        let com = center_of_mass(&model, &mut ws, &q_of(t, model.nq()), &Se3::identity()).unwrap();
        assert!((v3(&s["com"]) - com).norm() < 1e-12);
    }
}

/// Frames that tf never connects: one line naming the frames and what tf has.
#[test]
fn unconnected_frames_are_explained() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.mcap");
    let o = run_path(&[
        "reduce".as_ref(),
        demo().as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--world-frame".as_ref(),
        "map".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("never connects base frame 'pelvis' to 'map'") && err.contains("world -> pelvis"),
        "{err}"
    );
    assert!(!out.exists());
    let o = run_path(&[
        "reduce".as_ref(),
        demo().as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--base-frame".as_ref(),
        "left_thigh".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("not rigidly attached"), "{}", stderr(&o));
}

#[test]
fn help_lists_exit_codes() {
    for args in [vec!["--help"], vec!["reduce", "--help"]] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("Exit codes"), "{text}");
        for code in ["0  success", "1  error", "2  usage", "3  the log is truncated"] {
            assert!(text.contains(code), "{code} missing from {args:?} help");
        }
    }
    let o = run(&["reduce"]);
    assert_eq!(o.status.code(), Some(2), "usage error");
}

/// A robot whose link inertia is not physical reduces, with the load warning
/// printed once on stderr; `--strict` refuses it (exit 1, naming the link).
#[test]
fn load_warnings_and_strict() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("bad_inertia.urdf");
    // Ixx + Iyy < Izz: no rigid body has it (the triangle inequality).
    let text = rmp_core::model::HUMANOID_URDF.replacen(
        r#"<inertia ixx="0.0314" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.037"/>"#,
        r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.05"/>"#,
        1,
    );
    assert_ne!(
        text,
        rmp_core::model::HUMANOID_URDF,
        "the inertia to break is in the URDF"
    );
    std::fs::write(&urdf, text).unwrap();
    let out = dir.path().join("out.csv");
    let log = demo();
    let args = |strict: bool| {
        let mut a: Vec<&std::ffi::OsStr> = vec![
            "reduce".as_ref(),
            log.as_os_str(),
            "--urdf".as_ref(),
            urdf.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ];
        if strict {
            a.push("--strict".as_ref());
        }
        a
    };
    let o = run_path(&args(false));
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("triangle inequality").count(), 1, "{err}");
    assert!(out.exists());
    std::fs::remove_file(&out).unwrap();
    let o = run_path(&args(true));
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("triangle inequality") && err.lines().count() == 1, "{err}");
    assert!(!out.exists(), "a refused run writes nothing");
}

/// `--model` takes MJCF: joint states named as the MJCF joints, the base from
/// `/tf` at the top-level body; the CoM equals the model's at each sample.
#[test]
fn mjcf_model_reduces() {
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join("two.xml");
    std::fs::write(
        &xml,
        r#"<mujoco model="two"><worldbody><body name="torso" pos="0 0 1"><freejoint/><geom size="0.1" mass="2"/>
           <body name="leg" pos="0 0 -0.5"><joint name="hip" axis="0 1 0"/><geom size="0.1" mass="1"/></body>
           </body></worldbody></mujoco>"#,
    )
    .unwrap();
    let model = Model::from_mjcf_file(&xml).unwrap();
    let log = dir.path().join("log.mcap");
    let mut w = LogWriter::create(&log, true);
    let names = vec!["hip".to_string()];
    for i in 0..50u64 {
        let t = i as f64 * 0.01;
        let base = Se3::from_translation(nalgebra::Vector3::new(0.0, 0.0, 1.0));
        w.tf(i * 10_000_000, "world", "torso", &base);
        w.joint_state(i * 10_000_000, &names, &[0.2 * t], None);
    }
    w.finish();
    let out = dir.path().join("out.mcap");
    let o = run_path(&[
        "reduce".as_ref(),
        log.as_os_str(),
        "--model".as_ref(),
        xml.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(metadata(&out)["urdf_source"].starts_with("--model"));
    let s = states(&out);
    assert!(s.len() >= 40, "{} states", s.len());
    let mut ws = rmp_core::Workspace::new(&model);
    let base = Se3::from_translation(nalgebra::Vector3::new(0.0, 0.0, 1.0));
    for (k, (_, state)) in s.iter().enumerate().step_by(10) {
        let t = state["timestamp"]["nsec"].as_f64().unwrap() * 1e-9 + state["timestamp"]["sec"].as_f64().unwrap();
        let com = rmp_core::algorithm::center_of_mass(&model, &mut ws, &[0.2 * t], &base).unwrap();
        assert!((v3(&state["com"]) - com).norm() < 1e-9, "sample {k}");
        assert_eq!(state["mass"].as_f64(), Some(3.0));
    }
}

/// A jump: standing, then the base accelerating down at 1.5 g (in exact free
/// fall the reaction is zero, the knife edge of the definition). Those samples
/// are reduced as flight (CSV `flight` 1, `nan` CoP and leg; the ellipsoid as
/// usual) and counted in the summary, not skipped.
#[test]
fn flight_samples_are_reduced_not_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let model = Model::humanoid();
    let names: Vec<String> = model.joint_names().map(str::to_string).collect();
    let q = vec![0.0; model.nq()];
    let log = dir.path().join("jump.mcap");
    let mut w = LogWriter::create(&log, true);
    w.robot_description(0, rmp_core::model::HUMANOID_URDF);
    let (z0, t_jump) = (1.0, 0.5);
    let z = |t: f64| {
        if t < t_jump {
            z0
        } else {
            z0 - 0.75 * G * (t - t_jump).powi(2)
        }
    };
    let n = 100u64;
    for i in 0..n {
        let t = i as f64 * 0.01;
        w.tf(
            i * 10_000_000,
            "world",
            "pelvis",
            &Se3::from_translation(Vector3::new(0.0, 0.0, z(t))),
        );
        w.joint_state(i * 10_000_000, &names, &q, None);
    }
    w.finish();
    let out = dir.path().join("jump.csv");
    let o = run_path(&["reduce".as_ref(), log.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len() as u64, n, "every sample is written");
    let flying: Vec<&Vec<&str>> = rows.iter().filter(|r| r[col("flight")] == "1").collect();
    // every sample clear of the take-off (the differences there mix both phases)
    for (i, r) in rows.iter().enumerate() {
        let t = i as f64 * 0.01;
        if (t - t_jump).abs() > 0.03 {
            assert_eq!(r[col("flight")], if t > t_jump { "1" } else { "0" }, "sample at {t} s");
        }
    }
    assert!(flying.len() >= 46, "{} flight samples", flying.len());
    for r in &flying {
        for name in ["cop_x", "cop_y", "leg_length", "theta", "phi", "tilt_x", "coord_x_cop"] {
            assert_eq!(r[col(name)], "nan", "{name}");
        }
        assert!(r[col("semi_axis_x")].parse::<f64>().unwrap() > 0.0);
    }
    let standing = &rows[10];
    assert_eq!(standing[col("flight")], "0");
    assert!(standing[col("cop_x")].parse::<f64>().unwrap().is_finite());
    assert!(err.contains(&format!("({} in flight)", flying.len())), "{err}");
}

/// `--scene-rate`: 0 writes no scene channel at all, a rate above the
/// joint-state rate one scene per sample, 25 Hz on the 100 Hz demo one scene
/// every 4 samples; `/rmp/state` keeps every sample.
#[test]
fn scene_rate_decimates_the_scene_only() {
    let dir = tempfile::tempdir().unwrap();
    for (rate, scenes) in [("0", 0usize), ("1000", 400), ("25", 100)] {
        let out = dir.path().join(format!("demo-{rate}.mcap"));
        let o = run_path(&[
            "reduce".as_ref(),
            demo().as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--scene-rate".as_ref(),
            rate.as_ref(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let all = read_all(&out);
        assert_eq!(
            all.iter().filter(|(t, ..)| t == "/rmp/scene").count(),
            scenes,
            "rate {rate}"
        );
        assert_eq!(
            all.iter().filter(|(t, ..)| t == "/rmp/state").count(),
            400,
            "rate {rate}"
        );
    }
    let out = dir.path().join("negative.mcap");
    let o = run_path(&[
        "reduce".as_ref(),
        demo().as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--scene-rate".as_ref(),
        "-1".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("scene rate"), "{}", stderr(&o));
    assert!(!out.exists());
}

/// File errors name the file and the problem once, on one line.
#[test]
fn file_errors_say_it_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.mcap");
    let missing = dir.path().join("no_robot.urdf");
    let log = demo();
    for (args, problem) in [
        (vec!["--model".as_ref(), missing.as_os_str()], "No such file"),
        (vec!["--model".as_ref(), dir.path().as_os_str()], "directory"),
    ] {
        let mut all: Vec<&std::ffi::OsStr> = vec!["reduce".as_ref(), log.as_os_str(), "-o".as_ref(), out.as_os_str()];
        all.extend(args);
        let o = run_path(&all);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert_eq!(err.matches(problem).count(), 1, "{err}");
    }
}
