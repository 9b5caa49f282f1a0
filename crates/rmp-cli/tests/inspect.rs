//! End-to-end tests of `rmp-cli inspect` and `rmp-cli simulate`.

mod common;

use common::*;
use rmp_core::algorithm::{center_of_mass, equimomental_ellipsoid};
use rmp_core::{Model, Se3, Workspace};

#[test]
fn inspect_shipped_humanoid_json_matches_rmp_core() {
    let o = run(&["inspect", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q = vec![0.0; model.nq()];
    assert_eq!(v["joints"].as_array().unwrap().len(), model.nq());
    assert_eq!(v["joints"][0]["name"], model.joint_names().next().unwrap());
    assert!((v["total_mass"].as_f64().unwrap() - model.total_mass()).abs() < 1e-12);
    let com = center_of_mass(&model, &mut ws, &q, &Se3::identity()).unwrap();
    let got: Vec<f64> = v["zero_pose"]["com"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!((got[2] - com.z).abs() < 1e-12 && (got[0] - com.x).abs() < 1e-12);
    let e = equimomental_ellipsoid(&model, &mut ws, &q, &Se3::identity()).unwrap();
    let a = &v["zero_pose"]["ellipsoid"]["semi_axes"];
    assert!((a[0].as_f64().unwrap() - e.semi_axes.x).abs() < 1e-12);
    let text = run(&["inspect"]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("28 in q") && text.contains("total mass") && text.contains("semi-axes"),
        "{text}"
    );
}

#[test]
fn inspect_fixed_base_and_a_urdf_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("two.urdf");
    std::fs::write(
        &p,
        r#"<robot name="two"><link name="a"><inertial><mass value="2"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
           <link name="b"><inertial><origin xyz="0 0 1"/><mass value="2"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
           <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#,
    )
    .unwrap();
    let o = run_path(&[
        "inspect".as_ref(),
        p.as_os_str(),
        "--json".as_ref(),
        "--fixed-base".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["base"], "fixed");
    assert_eq!(v["total_mass"].as_f64().unwrap(), 4.0);
    assert!((v["zero_pose"]["com"][2].as_f64().unwrap() - 0.5).abs() < 1e-12);
}

/// A kinematic stub (no `<inertial>` anywhere): the kinematic facts, and
/// "no mass" where the RMP would be; exit 0, nothing on stderr.
#[test]
fn inspect_a_massless_robot_prints_its_kinematics_and_says_it_has_no_mass() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("stub.urdf");
    std::fs::write(
        &p,
        r#"<robot name="stub"><link name="base"/><link name="arm"/><link name="tool"/>
           <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="2" effort="1" velocity="1"/></joint>
           <joint name="flange" type="fixed"><parent link="arm"/><child link="tool"/><origin xyz="0 0 0.4"/></joint></robot>"#,
    )
    .unwrap();
    let o = run_path(&["inspect".as_ref(), p.as_os_str()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stderr(&o), "");
    let text = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "model: stub",
        "2 bodies, 3 frames",
        "1 in q",
        "total mass: 0.0000 kg",
        "shoulder",
        "[-1.5000, 2.0000]",
        "no mass: no link has an <inertial>",
    ] {
        assert!(text.contains(needle), "{needle:?} not in {text}");
    }
    assert!(!text.contains("CoM (m)") && !text.contains("semi-axes"), "{text}");
    let o = run_path(&["inspect".as_ref(), p.as_os_str(), "--json".as_ref()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["massless"], true);
    assert!(v["zero_pose"].is_null());
    assert_eq!(v["joints"][0]["name"], "shoulder");
    assert_eq!(v["frames"].as_array().unwrap().len(), 3);
}

/// A non-physical link inertia: loaded as given, one warning line on stderr
/// naming the link; `--strict` refuses it (exit 1, one error line).
#[test]
fn inspect_warns_once_per_non_physical_link_and_strict_refuses() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cad.urdf");
    std::fs::write(
        &p,
        r#"<robot name="cad"><link name="a"><inertial><mass value="2"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
           <link name="b"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.3" ixy="0" ixz="0" iyz="0"/></inertial>
             <visual><geometry><box size="1 1 1"/></geometry><material name="m"><texture/></material></visual></link>
           <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#,
    )
    .unwrap();
    let o = run_path(&["inspect".as_ref(), p.as_os_str(), "--json".as_ref()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("warning: ")
            && err.contains("cad.urdf: link 'b': principal moments")
            && err.contains("triangle inequality"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["total_mass"].as_f64().unwrap(), 3.0);
    assert_eq!(v["warnings"][0]["link"], "b");
    assert!(v["warnings"][0]["message"]
        .as_str()
        .unwrap()
        .contains("triangle inequality"));
    let o = run_path(&["inspect".as_ref(), p.as_os_str(), "--strict".as_ref()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: ") && err.contains(&format!("non-physical inertia: {}: link 'b'", p.display())),
        "{err}"
    );
}

#[test]
fn inspect_model_takes_mjcf_and_urdf() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("two.xml");
    // Two unit-mass spheres 1 m apart, a hinge between them; a free joint on the torso.
    std::fs::write(
        &p,
        r#"<mujoco model="two"><worldbody><body name="torso"><freejoint/><geom size="0.1" mass="1"/>
           <body name="leg" pos="0 0 -1"><joint name="hip" axis="0 1 0" range="-30 30"/><geom size="0.1" mass="1"/></body>
           </body></worldbody></mujoco>"#,
    )
    .unwrap();
    let o = run_path(&["inspect".as_ref(), "--model".as_ref(), p.as_os_str(), "--json".as_ref()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["base"], "floating");
    assert_eq!(v["joints"][0]["name"], "hip");
    assert!((v["joints"][0]["upper"].as_f64().unwrap() - 30f64.to_radians()).abs() < 1e-12);
    assert_eq!(v["total_mass"].as_f64().unwrap(), 2.0);
    assert!((v["zero_pose"]["com"][2].as_f64().unwrap() + 0.5).abs() < 1e-12);
    let fixed = run_path(&[
        "inspect".as_ref(),
        "--model".as_ref(),
        p.as_os_str(),
        "--fixed-base".as_ref(),
    ]);
    assert!(
        String::from_utf8_lossy(&fixed.stdout).contains("fixed base"),
        "{}",
        stderr(&fixed)
    );
    let other = dir.path().join("other.txt");
    std::fs::write(&other, "<sdf/>").unwrap();
    let o = run_path(&["inspect".as_ref(), "--model".as_ref(), other.as_os_str()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("neither URDF"), "{}", stderr(&o));
}

#[test]
fn inspect_model_takes_an_opensim_model() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../rmp-py/tests/data/opensim/subject01_simbody_adjusted.osim");
    let o = run_path(&["inspect".as_ref(), "--model".as_ref(), p.as_os_str(), "--json".as_ref()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let model = Model::from_osim_file(&p).unwrap();
    assert_eq!(v["base"], "fixed");
    assert_eq!(v["joints"].as_array().unwrap().len(), 23);
    assert_eq!(v["joints"][3]["name"], "pelvis_tx");
    assert!((v["total_mass"].as_f64().unwrap() - model.total_mass()).abs() < 1e-12);
}

/// Malformed URDFs: exit 1, one line naming the problem, no panic.
#[test]
fn inspect_bad_urdfs_fail_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("malformed.urdf", "<robot name=\"x\"><link name=\"a\"></robot"),
        ("nan_mass.urdf", "<robot name=\"x\"><link name=\"a\"><inertial><mass value=\"nan\"/><inertia ixx=\"1\" iyy=\"1\" izz=\"1\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link></robot>"),
        ("not_utf8.urdf", "\u{0}\u{1}"),
        ("empty.urdf", ""),
    ];
    for (name, text) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        let o = run_path(&["inspect".as_ref(), p.as_os_str()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(err.starts_with("error: "), "{name}: {err}");
        // the file is named once, whichever option gave it
        assert_eq!(err.matches(name).count(), 1, "{name}: {err}");
        let o = run_path(&["inspect".as_ref(), "--model".as_ref(), p.as_os_str()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "--model {name}: {err}");
        assert_eq!(err.matches(name).count(), 1, "--model {name}: {err}");
    }
    // not XML at all, through the library's file loaders too
    let p = dir.path().join("prose.urdf");
    std::fs::write(&p, "this is not a robot\n").unwrap();
    for err in [
        Model::from_file(&p, None, false).unwrap_err(),
        Model::from_urdf_file(&p, rmp_core::BaseKind::Floating).unwrap_err(),
    ] {
        let text = err.to_string();
        assert!(text.contains(&p.display().to_string()), "{text}");
    }
    std::fs::write(dir.path().join("bin.urdf"), [0xff, 0xfe, 0x00]).unwrap();
    let o = run_path(&["inspect".as_ref(), dir.path().join("bin.urdf").as_os_str()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("not UTF-8"));
    let o = run(&["inspect", "/nonexistent/robot.urdf"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("cannot read URDF '/nonexistent/robot.urdf'"));
}

/// `simulate` reproduces the committed demo log (same topics, times and URDF,
/// joint positions equal to 1e-9: the leg IK converges to 1e-12, so the last
/// bits may follow the core's floating-point details), and the log has the
/// topics, rates and phases the demo promises.
#[test]
fn simulate_reproduces_the_demo_log() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo.mcap");
    let o = run_path(&["simulate".as_ref(), "-o".as_ref(), out.as_os_str()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let fresh = std::fs::read(&out).unwrap();
    assert!(fresh.len() < 2 << 20, "demo log under 2 MB");
    let stale = "data/demo.mcap is stale (the humanoid or the motion changed): regenerate it with \
                 `cargo run -p rmp-cli -- simulate -o crates/rmp-cli/data/demo.mcap`";
    let (a, b) = (read_all(&out), read_all(&demo()));
    assert_eq!(a.len(), b.len(), "{stale}");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((&x.0, &x.1, x.2), (&y.0, &y.1, y.2), "{stale}");
        if x.0 == "/joint_states" {
            let (jx, jy): (
                rmp_reduce::input::ros_msgs::JointState,
                rmp_reduce::input::ros_msgs::JointState,
            ) = (
                rmp_reduce::input::ros_msgs::decode(&x.3).unwrap(),
                rmp_reduce::input::ros_msgs::decode(&y.3).unwrap(),
            );
            assert_eq!(jx.name, jy.name, "{stale}");
            assert!(
                jx.position.iter().zip(&jy.position).all(|(p, q)| (p - q).abs() < 1e-9),
                "{stale}"
            );
        } else {
            assert_eq!(x.3, y.3, "{stale}");
        }
    }
    let msgs = read_all(&out);
    let js: Vec<u64> = msgs.iter().filter(|m| m.0 == "/joint_states").map(|m| m.2).collect();
    let tf: Vec<u64> = msgs.iter().filter(|m| m.0 == "/tf").map(|m| m.2).collect();
    assert_eq!(js.len(), 400);
    assert!(msgs
        .iter()
        .any(|m| m.0 == "/robot_description" && m.1 == "std_msgs/msg/String"));
    let js_dt = js[1] - js[0];
    let tf_dt = tf[1] - tf[0];
    assert_ne!(js_dt, tf_dt, "different rates");
    assert!(
        tf.iter().all(|t| !js.contains(t)),
        "different phase: no /tf at a joint-state time"
    );
    // names are not in model order
    let first: rmp_reduce::input::ros_msgs::JointState =
        rmp_reduce::input::ros_msgs::decode(&msgs.iter().find(|m| m.0 == "/joint_states").unwrap().3).unwrap();
    let model_names: Vec<String> = Model::humanoid().joint_names().map(str::to_string).collect();
    assert_ne!(first.name, model_names);
    let mut sorted = first.name.clone();
    sorted.sort();
    let mut want = model_names.clone();
    want.sort();
    assert_eq!(sorted, want);
}

/// `reduce --model x.osim` on a robot log: exit 1 saying that an OpenSim
/// model reduces motion tables (not a URDF parse error), and no output file.
#[test]
fn reduce_refuses_an_opensim_model_for_a_robot_log() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../rmp-py/tests/data/opensim/subject01_simbody_adjusted.osim");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.mcap");
    let demo = common::demo();
    let o = run_path(&[
        "reduce".as_ref(),
        demo.as_os_str(),
        "--model".as_ref(),
        p.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("OpenSim model (.osim) reduces OpenSim motion tables"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}
