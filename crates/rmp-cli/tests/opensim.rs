//! `rmp-cli reduce trial.mot --model subject.osim [--grf] [--speeds]` on
//! OpenSim's gait2392 walking data (crates/rmp-py/tests/data/opensim/),
//! checked against OpenSim's own outputs: the whole-body CoM of its
//! BodyKinematics analysis, and the force plates' CoP computed here from the
//! plates' columns.

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use common::{read_all, run_path, stderr};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../rmp-py/tests/data/opensim")
        .join(name)
}

/// An OpenSim table's column names and rows (read here, independently of rmp).
fn table(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().skip_while(|l| l.trim() != "endheader").skip(1);
    let names = lines.next().unwrap().split_whitespace().map(String::from).collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    (names, rows)
}

/// A CSV output's columns by name.
fn csv(path: &Path) -> HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut cols: HashMap<String, Vec<f64>> = names.iter().map(|n| (n.to_string(), Vec::new())).collect();
    for l in lines {
        for (n, v) in names.iter().zip(l.split(',')) {
            cols.get_mut(*n).unwrap().push(v.parse().unwrap());
        }
    }
    cols
}

fn reduce(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let mut all: Vec<&std::ffi::OsStr> = vec!["reduce".as_ref()];
    all.extend_from_slice(args);
    run_path(&all)
}

/// The committed model with the torso mass center the forward simulation
/// ran with (an earlier RRA adjustment: test_osim.py finds it from
/// OpenSim's torso point), written into `dir`.
fn simulated_model(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(data("subject01_simbody_adjusted.osim")).unwrap();
    let committed = "<mass_center>0.0052781399999999997 0.34551037000000001 0.033127570000000002</mass_center>";
    assert_eq!(text.matches(committed).count(), 1);
    let path = dir.join("simulated.osim");
    let simulated = "<mass_center>0.0065205 0.3455104 0.0331414</mass_center>";
    std::fs::write(&path, text.replace(committed, simulated)).unwrap();
    path
}

/// The forward-simulation trial: every row's CoM equals OpenSim's
/// BodyKinematics `center_of_mass` to 1e-6 m, turned to the Z-up world
/// (x, -z, y); the CoP lies on the ground plane z = 0; no force plates: the
/// measured fields are NaN.
#[test]
fn forward_trial_com_matches_opensim_in_the_z_up_world() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("forward.csv");
    let (model, motion) = (simulated_model(dir.path()), data("subject01_walk1_Kinematics_q.mot"));
    let o = reduce(&[
        motion.as_os_str(),
        "--model".as_ref(),
        model.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cols = csv(&out);
    let (names, rows) = table(&data("subject01_walk1_BodyKinematics_pos.sto"));
    let at = |n: &str| names.iter().position(|x| x == n).unwrap();
    let (cx, cy, cz) = (at("center_of_mass_X"), at("center_of_mass_Y"), at("center_of_mass_Z"));
    assert_eq!(cols["com_x"].len(), rows.len());
    for (i, r) in rows.iter().enumerate() {
        let (x, y, z) = (cols["com_x"][i], cols["com_y"][i], cols["com_z"][i]);
        let err = ((x - r[cx]).powi(2) + (y + r[cz]).powi(2) + (z - r[cy]).powi(2)).sqrt();
        assert!(err < 1e-6, "row {i}: CoM off by {err} m");
        assert_eq!(cols["cop_z"][i], 0.0);
        assert!(cols["measured_cop_x"][i].is_nan() && cols["measured_force_z"][i].is_nan());
    }
    let t0 = cols["timestamp_sec"][0] + cols["timestamp_nsec"][0] * 1e-9;
    assert!((t0 - 0.8).abs() < 1e-9, "first sample at {t0} s");
}

/// The RRA trial with its force plates, to MCAP, CSV and Parquet: the same
/// samples; at the rows where a plate row falls on a sample, the measured CoP
/// is the force-plate formula's (the plates' points lie on the plane
/// y = -0.0075 m of `--ground-height`), and the summary prints the CoP distance. `plot`
/// draws each output.
#[test]
fn rra_trial_with_force_plates_in_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let (model, motion, grf) = (
        data("subject01_simbody_adjusted.osim"),
        data("subject01_walk1_RRA_Kinematics_q.sto"),
        data("subject01_walk1_grf.mot"),
    );
    let mut stdout = String::new();
    for name in ["rra.csv", "rra.mcap", "rra.parquet"] {
        let out = dir.path().join(name);
        let o = reduce(&[
            motion.as_os_str(),
            "--model".as_ref(),
            model.as_os_str(),
            "--grf".as_ref(),
            grf.as_os_str(),
            "--angles".as_ref(),
            "deg".as_ref(),
            "--ground-height=-0.0075".as_ref(),
            "-o".as_ref(),
            out.as_os_str(),
        ]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert!(
            !stderr(&o).contains("2 pi"),
            "--angles deg: no unit warning: {}",
            stderr(&o)
        );
        stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        let png = dir.path().join(format!("{name}.png"));
        let p = run_path(&["plot".as_ref(), out.as_os_str(), "-o".as_ref(), png.as_os_str()]);
        assert!(p.status.success() && png.exists(), "plot {name}: {}", stderr(&p));
    }
    assert!(stdout.contains("kinematic CoP vs force plates: RMS"), "{stdout}");
    let cols = csv(&dir.path().join("rra.csv"));
    let n = cols["com_x"].len();
    assert_eq!(n, 300);
    let states = read_all(&dir.path().join("rra.mcap"))
        .into_iter()
        .filter(|m| m.0 == "/rmp/state")
        .count();
    assert_eq!(states, n);

    let (names, rows) = table(&grf);
    let at = |n: &str| names.iter().position(|x| x == n).unwrap();
    let mut checked = 0;
    let col = |name: &str| &cols[name];
    for i in 0..n {
        let t = col("timestamp_sec")[i] + col("timestamp_nsec")[i] * 1e-9;
        let Some(r) = rows.iter().find(|r| (r[0] - t).abs() < 1e-9) else {
            continue;
        };
        // the force-plate formula on the plates' plane y = h (every point on
        // it): x = sum(F_y p_x + tau_z) / F_y, z = sum(F_y p_z - tau_x) / F_y
        let (mut fy, mut px, mut pz) = (0.0, 0.0, 0.0);
        for plate in ["", "1_"] {
            let f = r[at(&format!("{plate}ground_force_vy"))];
            assert_eq!(r[at(&format!("{plate}ground_force_py"))], -0.0075);
            fy += f;
            px += f * r[at(&format!("{plate}ground_force_px"))] + r[at(&format!("{plate}ground_torque_z"))];
            pz += f * r[at(&format!("{plate}ground_force_pz"))] - r[at(&format!("{plate}ground_torque_x"))];
        }
        let (x, y) = (col("measured_cop_x")[i], col("measured_cop_y")[i]);
        assert!(
            (x - px / fy).abs() < 1e-9 && (y + pz / fy).abs() < 1e-9,
            "t = {t}: ({x}, {y})"
        );
        assert!((col("measured_cop_z")[i] + 0.0075).abs() < 1e-12);
        assert!((col("measured_force_z")[i] - fy).abs() < 1e-9);
        checked += 1;
    }
    assert!(checked >= 25, "{checked} samples on plate rows");
}

/// Measured speeds: the forward trial with its Kinematics_u.sto. Its header
/// says radians but it holds degrees per second: a warning, unless
/// `--angles deg`; the result's k_G then differs from the finite
/// differences' only by their error.
#[test]
fn speeds_file_and_its_unit_warning() {
    let dir = tempfile::tempdir().unwrap();
    let (model, motion, speeds) = (
        data("subject01_simbody_adjusted.osim"),
        data("subject01_walk1_Kinematics_q.mot"),
        data("subject01_walk1_Kinematics_u.sto"),
    );
    let run = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args: Vec<&std::ffi::OsStr> = vec![
            motion.as_os_str(),
            "--model".as_ref(),
            model.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ];
        args.extend(extra.iter().map(|s| std::ffi::OsStr::new(*s)));
        let o = reduce(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        (csv(&out), stderr(&o))
    };
    let speeds = speeds.to_str().unwrap();
    let (_, warned) = run("a.csv", &["--speeds", speeds]);
    assert!(warned.contains("degrees per second"), "{warned}");
    let (measured, quiet) = run("b.csv", &["--speeds", speeds, "--angles", "deg"]);
    assert!(!quiet.contains("degrees per second"), "{quiet}");
    let (differenced, _) = run("c.csv", &[]);
    // inside the trial (central differences), within the differences' error
    for i in 5..170 {
        let k = measured["angular_momentum_x"][i];
        let d = differenced["angular_momentum_x"][i];
        assert!((k - d).abs() < 0.05 * (1.0 + k.abs()), "row {i}: {k} vs {d}");
    }
}

/// Bad motions and options: one error line naming the file and line, exit
/// 1, no output left behind.
#[test]
fn malformed_motions_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.mcap");
    let model = data("subject01_simbody_adjusted.osim");
    let good = std::fs::read_to_string(data("subject01_walk1_ik.mot")).unwrap();
    let names_line = good.lines().position(|l| l.starts_with("time")).unwrap() + 1;
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    let mut ragged = lines.clone();
    ragged[names_line + 2].push_str("\t1.0");
    lines[names_line - 1] = lines[names_line - 1].replace("hip_flexion_r", "hip_flex_r");
    let cases = [
        (
            "ragged.mot",
            ragged.join("\n"),
            format!("ragged.mot:{}: 25 values", names_line + 3),
        ),
        (
            "unknown.mot",
            lines.join("\n"),
            format!("unknown.mot:{names_line}: column 'hip_flex_r' is no coordinate"),
        ),
        (
            "header.mot",
            good.replace("endheader", "end"),
            "no 'endheader' line".to_string(),
        ),
    ];
    for (name, text, want) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        let o = reduce(&[
            p.as_os_str(),
            "--model".as_ref(),
            model.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{name}");
        assert!(stderr(&o).contains(&want), "{name}: {}", stderr(&o));
        assert_eq!(stderr(&o).lines().filter(|l| l.starts_with("error")).count(), 1);
        assert!(!out.exists(), "{name}: output left behind");
    }
    // no model; force plates for a robot log
    let motion = data("subject01_walk1_ik.mot");
    let o = reduce(&[motion.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("needs its model: pass --model"), "{}", stderr(&o));
    let demo = common::demo();
    let grf = data("subject01_walk1_grf.mot");
    let o = reduce(&[
        demo.as_os_str(),
        "--grf".as_ref(),
        grf.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("--grf applies to OpenSim motion tables"),
        "{}",
        stderr(&o)
    );
    // a motion as its own force plates: no plate columns
    let o = reduce(&[
        motion.as_os_str(),
        "--model".as_ref(),
        model.as_os_str(),
        "--grf".as_ref(),
        motion.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no force plate"), "{}", stderr(&o));
    assert!(!out.exists());
}
