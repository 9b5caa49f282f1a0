//! Hostile inputs through the `rmp-cli` binary, each run under a 2 GB
//! address-space limit (so a length-driven multi-GB allocation aborts the
//! process and fails the test): malformed URDFs for `inspect`, and MCAP logs
//! with huge record sizes, CDR lengths past the buffer, mismatched JointState
//! arrays, non-monotonic times and NaN values for `reduce`. Every case gets
//! exit 0 (bad samples skipped and counted), 1 (one clear line) or 3
//! (damaged log, partial output): never 101 (panic), never a signal.
//!
//! The inputs the fuzzer found (`fuzz/`, `scripts/fuzz.sh`) are replayed from
//! `tests/fuzz-regressions/` through the same code paths as the fuzz targets.
//! The table of cases is `docs/robustness.md`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use rmp_reduce::input::ros_msgs::{self, schemas, type_names};

const LIMIT_BYTES: u64 = 2_000_000_000;
const T0: u64 = 1_700_000_000_000_000_000;
const DT: u64 = 10_000_000; // 100 Hz

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_rmp-cli")
}

/// Runs `rmp-cli args` with its address space limited to 2 GB.
fn run_limited(args: &[&str]) -> Output {
    let start = Instant::now();
    let mut cmd = if Path::new("/usr/bin/prlimit").exists() || which("prlimit") {
        let mut c = Command::new("prlimit");
        c.arg(format!("--as={LIMIT_BYTES}")).arg("--").arg(bin());
        c
    } else {
        let mut c = Command::new("sh");
        c.arg("-c")
            .arg(format!("ulimit -v {}; exec \"$0\" \"$@\"", LIMIT_BYTES / 1024))
            .arg(bin());
        c
    };
    let out = cmd.args(args).output().expect("run rmp-cli");
    assert!(
        start.elapsed() < Duration::from_secs(60),
        "rmp-cli {args:?} took {:?}",
        start.elapsed()
    );
    out
}

fn which(tool: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(tool).is_file()))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit 1 with exactly one line on stderr, `error: ...`, and no panic.
fn assert_one_line_error(o: &Output, what: &str) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{what}: status {:?}, stderr: {err}", o.status);
    assert_eq!(err.lines().count(), 1, "{what}: {err}");
    assert!(err.starts_with("error: ") && !err.contains("panicked"), "{what}: {err}");
    err
}

/// Neither a panic (101) nor a signal (None) nor an allocation failure.
fn assert_no_crash(o: &Output, what: &str) {
    let err = stderr(o);
    assert!(
        matches!(o.status.code(), Some(0 | 1 | 3)),
        "{what}: status {:?}, stderr: {err}",
        o.status
    );
    assert!(
        !err.contains("panicked") && !err.contains("memory allocation"),
        "{what}: {err}"
    );
}

// ---------------------------------------------------------------- inspect

const GOOD: &str = r#"<robot name="r">
  <link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j" type="revolute"><origin xyz="0 0 1"/><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

fn malformed_urdfs() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let mut bomb = String::from("<?xml version=\"1.0\"?><!DOCTYPE robot [<!ENTITY l0 \"lol\">");
    for i in 1..10 {
        bomb += &format!("<!ENTITY l{i} \"{}\">", format!("&l{};", i - 1).repeat(10));
    }
    bomb += "]><robot name=\"&l9;\"><link name=\"a\"/></robot>";
    let nested = format!(
        "<robot name=\"r\"><link name=\"a\"/>{}{}</robot>",
        "<x>".repeat(100_000),
        "</x>".repeat(100_000)
    );
    vec![
        ("empty file", Vec::new(), "malformed URDF"),
        ("not XML", b"hello, world".to_vec(), "malformed URDF"),
        (
            "truncated XML",
            GOOD.as_bytes()[..GOOD.len() / 2].to_vec(),
            "malformed URDF",
        ),
        ("not UTF-8", b"<robot name=\"\xff\xfe\"/>".to_vec(), "not UTF-8"),
        ("billion laughs", bomb.into_bytes(), "<!ENTITY"),
        (
            "external entity",
            br#"<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]><robot name="&x;"><link name="a"/></robot>"#
                .to_vec(),
            "<!ENTITY",
        ),
        ("100k nested elements", nested.into_bytes(), "nested more than 100 deep"),
        (
            "over 16 MiB",
            format!(
                "<robot name=\"r\"><link name=\"a\"/><!--{}--></robot>",
                " ".repeat(17 << 20)
            )
            .into_bytes(),
            "16 MiB",
        ),
        ("no links", b"<robot name=\"r\"/>".to_vec(), "no links"),
        (
            "NaN origin",
            GOOD.replace("0 0 1\"/><parent", "0 NaN 1\"/><parent").into_bytes(),
            "joint 'j' has a non-finite origin",
        ),
        (
            "inf mass",
            GOOD.replace("value=\"2\"", "value=\"inf\"").into_bytes(),
            "link 'b'",
        ),
        (
            "NaN limit",
            GOOD.replace("upper=\"1\"", "upper=\"nan\"").into_bytes(),
            "joint 'j': its upper limit is NaN",
        ),
        (
            "zero axis",
            GOOD.replace("xyz=\"0 0 1\"/><limit", "xyz=\"0 0 0\"/><limit")
                .into_bytes(),
            "axis",
        ),
        (
            "negative mass",
            GOOD.replace("value=\"2\"", "value=\"-2\"").into_bytes(),
            "negative",
        ),
        (
            "missing child link",
            GOOD.replace("<child link=\"b\"/>", "<child link=\"zz\"/>").into_bytes(),
            "child link 'zz'",
        ),
        (
            "cycle",
            GOOD.replace(
                "</robot>",
                "<joint name=\"k\" type=\"fixed\"><parent link=\"b\"/><child link=\"a\"/></joint></robot>",
            )
            .into_bytes(),
            "cycle",
        ),
        (
            // planar joints load; a floating joint below a link with mass does not
            "unsupported joint",
            GOOD.replace("revolute", "floating").into_bytes(),
            "Floating",
        ),
        (
            "unknown joint type",
            GOOD.replace("revolute", "wobbly").into_bytes(),
            "wobbly",
        ),
    ]
}

#[test]
fn inspect_malformed_urdfs_one_line_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    for (what, bytes, words) in malformed_urdfs() {
        let path = dir.path().join("bad.urdf");
        std::fs::write(&path, &bytes).unwrap();
        for json in [false, true] {
            let mut args = vec!["inspect", path.to_str().unwrap()];
            if json {
                args.push("--json");
            }
            let o = run_limited(&args);
            let err = assert_one_line_error(&o, what);
            assert!(err.contains(words), "{what}: {err}");
            assert!(err.contains("bad.urdf"), "{what}: the file is named: {err}");
            assert!(o.stdout.is_empty(), "{what}: nothing on stdout");
        }
    }
    // not a file at all
    let o = run_limited(&["inspect", dir.path().to_str().unwrap()]);
    assert_one_line_error(&o, "a directory");
    let o = run_limited(&["inspect", "/nonexistent/robot.urdf"]);
    assert!(assert_one_line_error(&o, "missing file").contains("/nonexistent/robot.urdf"));
}

#[test]
fn inspect_a_20000_link_chain() {
    let n = 20_000;
    let mut xml = String::from(r#"<robot name="chain"><link name="l0"/>"#);
    for i in 1..=n {
        xml += &format!(
            r#"<link name="l{i}"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link><joint name="j{i}" type="continuous"><parent link="l{}"/><child link="l{i}"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/></joint>"#,
            i - 1
        );
    }
    xml += "</robot>";
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.urdf");
    std::fs::write(&path, xml).unwrap();
    let o = run_limited(&["inspect", path.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["joints"].as_array().unwrap().len(), n);
    assert!((v["total_mass"].as_f64().unwrap() - n as f64).abs() < 1e-6);
}

// ---------------------------------------------------------------- MCAP logs

/// What to put in a log: `n` joint states of the shipped humanoid at 100 Hz,
/// and (unless `None`) a base pose stream.
#[derive(Clone, Copy, PartialEq)]
enum Base {
    None,
    Tf,
    PoseStamped,
    Odometry,
}

struct LogSpec {
    n: usize,
    base: Base,
    chunked: bool,
}

fn humanoid_names() -> Vec<String> {
    rmp_core::Model::humanoid().joint_names().map(str::to_string).collect()
}

fn joint_state(i: usize, names: &[String]) -> ros_msgs::JointState {
    let t = T0 + i as u64 * DT;
    ros_msgs::JointState {
        header: ros_msgs::Header {
            stamp: ros_msgs::Time::from_nanos(t),
            frame_id: String::new(),
        },
        name: names.to_vec(),
        position: (0..names.len())
            .map(|k| 0.1 * ((i as f64) * 0.05 + k as f64).sin())
            .collect(),
        velocity: Vec::new(),
        effort: Vec::new(),
    }
}

fn pose(i: usize) -> ros_msgs::Pose {
    ros_msgs::Pose {
        position: ros_msgs::Vector3 {
            x: 0.001 * i as f64,
            y: 0.0,
            z: 0.68,
        },
        orientation: ros_msgs::Quaternion::default(),
    }
}

fn base_message(base: Base, i: usize, t: u64) -> Vec<u8> {
    let stamp = ros_msgs::Time::from_nanos(t);
    let p = pose(i);
    match base {
        Base::Tf => ros_msgs::encode(&ros_msgs::TfMessage {
            transforms: vec![ros_msgs::TransformStamped {
                header: ros_msgs::Header {
                    stamp,
                    frame_id: "world".into(),
                },
                child_frame_id: "pelvis".into(),
                transform: ros_msgs::Transform {
                    translation: p.position,
                    rotation: p.orientation,
                },
            }],
        }),
        Base::PoseStamped => ros_msgs::encode(&ros_msgs::PoseStamped {
            header: ros_msgs::Header {
                stamp,
                frame_id: "world".into(),
            },
            pose: p,
        }),
        Base::Odometry => ros_msgs::encode(&ros_msgs::Odometry {
            header: ros_msgs::Header {
                stamp,
                frame_id: "odom".into(),
            },
            child_frame_id: "pelvis".into(),
            pose: ros_msgs::PoseWithCovariance {
                pose: p,
                covariance: ros_msgs::Covariance36([0.0; 36]),
            },
            twist: Default::default(),
        }),
        Base::None => unreachable!(),
    }
    .unwrap()
}

/// Writes the log; `joint(i, bytes)` and `pose(i, bytes)` may tamper with
/// each encoded message (or clear it to drop the message).
fn write_log(
    path: &Path,
    spec: &LogSpec,
    joint: &mut dyn FnMut(usize, &mut Vec<u8>),
    base_hook: &mut dyn FnMut(usize, &mut Vec<u8>),
) {
    let names = humanoid_names();
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .use_chunks(spec.chunked)
        .chunk_size(Some(4096))
        .compression(spec.chunked.then_some(mcap::Compression::Zstd))
        .create(file)
        .unwrap();
    let qos = BTreeMap::new();
    let js_schema = w
        .add_schema(type_names::JOINT_STATE, "ros2msg", schemas::joint_state().as_bytes())
        .unwrap();
    let js_ch = w.add_channel(js_schema, "/joint_states", "cdr", &qos).unwrap();
    let base_ch = match spec.base {
        Base::None => None,
        Base::Tf => {
            let s = w
                .add_schema(type_names::TF_MESSAGE, "ros2msg", schemas::tf_message().as_bytes())
                .unwrap();
            Some(w.add_channel(s, "/tf", "cdr", &qos).unwrap())
        }
        Base::PoseStamped => {
            let s = w
                .add_schema(type_names::POSE_STAMPED, "ros2msg", schemas::pose_stamped().as_bytes())
                .unwrap();
            Some(w.add_channel(s, "/base_pose", "cdr", &qos).unwrap())
        }
        Base::Odometry => {
            let s = w
                .add_schema(type_names::ODOMETRY, "ros2msg", schemas::odometry().as_bytes())
                .unwrap();
            Some(w.add_channel(s, "/base_pose", "cdr", &qos).unwrap())
        }
    };
    let header = |channel_id, i: usize, t| mcap::records::MessageHeader {
        channel_id,
        sequence: i as u32,
        log_time: t,
        publish_time: t,
    };
    // poses from one period before the first joint state to one after the last,
    // offset by 3 ms
    for i in 0..spec.n + 2 {
        let t_pose = (T0 + i as u64 * DT).saturating_sub(DT - 3_000_000);
        if let Some(ch) = base_ch {
            let mut bytes = base_message(spec.base, i, t_pose);
            base_hook(i, &mut bytes);
            if !bytes.is_empty() {
                w.write_to_known_channel(&header(ch, i, t_pose), &bytes).unwrap();
            }
        }
        if i < spec.n {
            let t = T0 + i as u64 * DT;
            let mut bytes = ros_msgs::encode(&joint_state(i, &names)).unwrap();
            joint(i, &mut bytes);
            if !bytes.is_empty() {
                w.write_to_known_channel(&header(js_ch, i, t), &bytes).unwrap();
            }
        }
    }
    w.finish().unwrap();
}

fn no_tamper(_: usize, _: &mut Vec<u8>) {}

fn urdf_file(dir: &Path) -> PathBuf {
    let p = dir.join("humanoid.urdf");
    std::fs::write(&p, rmp_core::model::HUMANOID_URDF).unwrap();
    p
}

/// `rmp-cli reduce LOG --urdf humanoid -o OUT.csv [extra]` under the limit.
fn reduce_csv(dir: &Path, log: &Path, extra: &[&str]) -> (Output, PathBuf) {
    let out = dir.join("out.csv");
    let _ = std::fs::remove_file(&out);
    let urdf = urdf_file(dir);
    let mut args = vec![
        "reduce",
        log.to_str().unwrap(),
        "--urdf",
        urdf.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    (run_limited(&args), out)
}

/// The CSV's rows, every field but the force plates' (NaN without them, by
/// definition) parsed; asserts that every number is finite (no NaN leaked
/// into the output).
fn csv_rows(path: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().expect("a CSV header");
    assert!(header.contains("mass"), "{header}");
    let measured: Vec<bool> = header.split(',').map(|h| h.starts_with("measured_")).collect();
    lines
        .map(|l| {
            l.split(',')
                .zip(&measured)
                .filter(|(_, m)| !**m)
                .filter_map(|(f, _)| f.parse::<f64>().ok())
                .inspect(|x| assert!(x.is_finite(), "non-finite value in output row: {l}"))
                .collect()
        })
        .collect()
}

/// A message's skip count from the summary line, e.g. "3 NaN/inf in a joint state".
fn skipped(err: &str, reason: &str) -> u64 {
    let Some(at) = err.find(reason) else { return 0 };
    err[..at]
        .trim_end()
        .rsplit([' ', '('])
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

/// Little-endian JointState CDR: offsets of the header fields, as laid out by
/// the rules (4-byte encapsulation header first).
const NAME_COUNT_AT: usize = 4 + 16; // after stamp (8) and frame_id "" (4 + 1, padded to 16)

#[test]
fn cdr_lengths_past_the_buffer_are_skipped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("cdr.mcap");
    write_log(
        &log,
        &LogSpec {
            n: 60,
            base: Base::None,
            chunked: true,
        },
        &mut |i, b| {
            let put = |b: &mut Vec<u8>, at: usize, v: u32| b[at..at + 4].copy_from_slice(&v.to_le_bytes());
            match i {
                10 => put(b, NAME_COUNT_AT, u32::MAX),        // 4 G names
                12 => put(b, NAME_COUNT_AT + 4, 0xFFFF_FFF0), // first name: 4 GB string
                14 => put(b, NAME_COUNT_AT, 0x1000_0000),     // 268 M names, each would be a String
                16 => {
                    // position count: decode, then patch the count that follows the names
                    let js: ros_msgs::JointState = ros_msgs::decode(b).unwrap();
                    let names_len: usize = js.name.iter().map(|n| (4 + n.len() + 1).div_ceil(4) * 4).sum();
                    put(b, NAME_COUNT_AT + 4 + names_len, 0x7FFF_FFFF);
                }
                18 => b.truncate(b.len() / 2), // cut short
                20 => b.truncate(3),           // shorter than the encapsulation header
                22 => b[1] = 0x07,             // XCDR2: unsupported encapsulation
                24 => b[4 + 8..4 + 12].copy_from_slice(&u32::MAX.to_le_bytes()), // frame_id length
                _ => {}
            }
        },
        &mut no_tamper,
    );
    let (o, out) = reduce_csv(dir.path(), &log, &["--fixed-base"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert_eq!(skipped(&err, "corrupt JointState (bad CDR)"), 8, "{err}");
    assert!(err.contains("first: /joint_states message #10"), "{err}");
    assert_eq!(csv_rows(&out).len(), 52);
}

#[test]
fn joint_state_arrays_of_mismatched_lengths_and_bad_names() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("lengths.mcap");
    let names = humanoid_names();
    write_log(
        &log,
        &LogSpec {
            n: 40,
            base: Base::None,
            chunked: false,
        },
        &mut |i, b| {
            let mut js: ros_msgs::JointState = ros_msgs::decode(b).unwrap();
            match i {
                5 => {
                    js.position.pop();
                } // fewer positions than names
                7 => js.position.extend([0.0; 5]), // more positions than names
                9 => js.position.clear(),          // no positions
                11 => {
                    js.name.pop();
                    js.position.pop();
                } // a URDF joint missing after the first message: it keeps its latest value
                13 => js.name[1] = js.name[0].clone(), // a duplicate name
                15 => {
                    js.velocity = vec![0.0; 3];
                } // velocity of the wrong length: differentiated instead
                17 => {
                    js.name.push("not_in_urdf".into());
                    js.position.push(1.0);
                } // an extra joint: ignored
                _ => {}
            }
            *b = ros_msgs::encode(&js).unwrap();
        },
        &mut no_tamper,
    );
    let (o, out) = reduce_csv(dir.path(), &log, &["--fixed-base"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert_eq!(skipped(&err, "JointState arrays of mismatched lengths"), 3, "{err}");
    assert!(!err.contains("URDF joints missing"), "{err}");
    assert_eq!(skipped(&err, "duplicate joint names in a JointState"), 1, "{err}");
    assert!(
        err.contains("not_in_urdf"),
        "the extra joint is named in a warning: {err}"
    );
    assert_eq!(csv_rows(&out).len(), 36);
    // the first message lacking a URDF joint is an error naming it
    let log2 = dir.path().join("missing.mcap");
    write_log(
        &log2,
        &LogSpec {
            n: 10,
            base: Base::None,
            chunked: false,
        },
        &mut |_, b| {
            let mut js: ros_msgs::JointState = ros_msgs::decode(b).unwrap();
            js.name.pop();
            js.position.pop();
            *b = ros_msgs::encode(&js).unwrap();
        },
        &mut no_tamper,
    );
    let (o, out) = reduce_csv(dir.path(), &log2, &["--fixed-base"]);
    let err = assert_one_line_error(&o, "missing joint");
    assert!(err.contains(names.last().unwrap()), "{err}");
    assert!(!out.exists(), "no output left behind");
}

#[test]
fn non_monotonic_timestamps_are_skipped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("time.mcap");
    write_log(
        &log,
        &LogSpec {
            n: 50,
            base: Base::Tf,
            chunked: true,
        },
        &mut |i, b| {
            let mut js: ros_msgs::JointState = ros_msgs::decode(b).unwrap();
            let stamp = |t: u64| ros_msgs::Time::from_nanos(t);
            match i {
                20 => js.header.stamp = stamp(T0 + 5 * DT),  // back in time
                21 => js.header.stamp = stamp(T0 + 19 * DT), // equal to an earlier one
                30 => js.header.stamp = ros_msgs::Time { sec: -5, nanosec: 0 }, // invalid: log time is used
                31 => {
                    js.header.stamp = ros_msgs::Time {
                        sec: 1,
                        nanosec: 2_000_000_000,
                    }
                } // invalid nanosec
                _ => {}
            }
            *b = ros_msgs::encode(&js).unwrap();
        },
        &mut |i, b| {
            // a pose stamped before its predecessor
            if i == 40 {
                let mut tf: ros_msgs::TfMessage = ros_msgs::decode(b).unwrap();
                tf.transforms[0].header.stamp = ros_msgs::Time::from_nanos(T0);
                *b = ros_msgs::encode(&tf).unwrap();
            }
        },
    );
    let (o, out) = reduce_csv(dir.path(), &log, &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert_eq!(skipped(&err, "non-increasing timestamp"), 2, "{err}");
    assert!(err.contains("not later than the previous one"), "{err}");
    let rows = csv_rows(&out);
    assert_eq!(rows.len(), 48);
}

#[test]
fn nan_in_joint_states_and_every_base_pose_type_never_reaches_the_output() {
    let dir = tempfile::tempdir().unwrap();
    for base in [Base::Tf, Base::PoseStamped, Base::Odometry] {
        let log = dir.path().join("nan.mcap");
        write_log(
            &log,
            &LogSpec {
                n: 60,
                base,
                chunked: true,
            },
            &mut |i, b| {
                let mut js: ros_msgs::JointState = ros_msgs::decode(b).unwrap();
                match i {
                    10 => js.position[3] = f64::NAN,
                    11 => js.position[0] = f64::INFINITY,
                    12 => {
                        js.velocity = vec![0.0; js.name.len()];
                        js.velocity[2] = f64::NEG_INFINITY;
                    }
                    _ => {}
                }
                *b = ros_msgs::encode(&js).unwrap();
            },
            &mut |i, b| {
                if i == 40 {
                    // NaN in the pose: patch the first f64 after the header fields
                    let nan = f64::NAN.to_le_bytes();
                    let at = b.len()
                        - match base {
                            Base::Tf => 56,          // translation.x of the only transform
                            Base::PoseStamped => 56, // position.x
                            _ => 0,
                        };
                    if base == Base::Odometry {
                        let mut od: ros_msgs::Odometry = ros_msgs::decode(b).unwrap();
                        od.pose.pose.orientation.w = f64::NAN;
                        *b = ros_msgs::encode(&od).unwrap();
                    } else {
                        b[at..at + 8].copy_from_slice(&nan);
                    }
                }
            },
        );
        let extra: &[&str] = if base == Base::Tf {
            &[]
        } else {
            &["--base-topic", "/base_pose"]
        };
        let (o, out) = reduce_csv(dir.path(), &log, extra);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(0), "{err}");
        assert_eq!(skipped(&err, "NaN/inf in a joint state"), 3, "{err}");
        assert!(err.contains("1 base pose(s) with NaN/inf"), "{err}");
        let rows = csv_rows(&out); // asserts every value is finite
        assert_eq!(rows.len(), 57, "{err}");
    }
}

#[test]
fn every_joint_state_bad_is_an_error_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("allnan.mcap");
    write_log(
        &log,
        &LogSpec {
            n: 20,
            base: Base::None,
            chunked: true,
        },
        &mut |_, b| {
            let mut js: ros_msgs::JointState = ros_msgs::decode(b).unwrap();
            js.position[0] = f64::NAN;
            *b = ros_msgs::encode(&js).unwrap();
        },
        &mut no_tamper,
    );
    let (o, out) = reduce_csv(dir.path(), &log, &["--fixed-base"]);
    let err = assert_one_line_error(&o, "all NaN");
    assert!(
        err.contains("no sample could be reduced") && err.contains("20 NaN/inf"),
        "{err}"
    );
    assert!(!out.exists());
}

// ---------------------------------------------------------------- MCAP records claiming huge sizes

/// A chunked log of `n` joint states (zstd, 4 KiB chunks), with or without
/// chunk indexes in its summary, and no summary CRC (so an edit of the summary
/// is not caught by it).
fn chunked_log(dir: &Path, n: usize, chunk_indexes: bool) -> Vec<u8> {
    let log = dir.join("chunked.mcap");
    let names = humanoid_names();
    let file = std::io::BufWriter::new(std::fs::File::create(&log).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(4096))
        .emit_chunk_indexes(chunk_indexes)
        .calculate_summary_section_crc(false)
        .create(file)
        .unwrap();
    let s = w
        .add_schema(type_names::JOINT_STATE, "ros2msg", schemas::joint_state().as_bytes())
        .unwrap();
    let ch = w.add_channel(s, "/joint_states", "cdr", &BTreeMap::new()).unwrap();
    for i in 0..n {
        let t = T0 + i as u64 * DT;
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&header, &ros_msgs::encode(&joint_state(i, &names)).unwrap())
            .unwrap();
    }
    w.finish().unwrap();
    drop(w);
    std::fs::read(&log).unwrap()
}

/// (opcode, offset) of every top-level record from `at` to the footer.
fn records_from(bytes: &[u8], mut at: usize) -> Vec<(u8, usize)> {
    let mut out = Vec::new();
    while at + 9 <= bytes.len() - 8 {
        out.push((bytes[at], at));
        if bytes[at] == 0x02 {
            break;
        }
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
    }
    out
}

/// Reduces the tampered bytes; exit 0 (all `n` samples), 3 (fewer, and a
/// "truncated or corrupt" warning) or 1 (one line, no output); never a crash.
fn reduce_tampered(dir: &Path, bytes: &[u8], n: usize, what: &str) -> Option<i32> {
    let log = dir.join("tampered.mcap");
    std::fs::write(&log, bytes).unwrap();
    let (o, out) = reduce_csv(dir, &log, &["--fixed-base"]);
    assert_no_crash(&o, what);
    let err = stderr(&o);
    eprintln!(
        "{what}: exit {:?}: {}",
        o.status.code(),
        err.trim_end().lines().last().unwrap_or("")
    );
    match o.status.code() {
        Some(0) => assert_eq!(csv_rows(&out).len(), n, "{what}: {err}"),
        Some(3) => {
            assert!(err.contains("truncated or corrupt"), "{what}: {err}");
            assert!(csv_rows(&out).len() < n, "{what}");
        }
        _ => {
            assert_one_line_error(&o, what);
            assert!(!out.exists(), "{what}: no output left behind");
        }
    }
    o.status.code()
}

#[test]
fn chunk_records_claiming_huge_sizes_in_a_linear_scan() {
    // No chunk index: the reader walks the chunk records themselves.
    let dir = tempfile::tempdir().unwrap();
    let n = 300;
    let good = chunked_log(dir.path(), n, false);
    let header_len = u64::from_le_bytes(good[9..17].try_into().unwrap()) as usize;
    let chunks: Vec<usize> = records_from(&good, 8 + 9 + header_len)
        .into_iter()
        .filter(|r| r.0 == 0x06)
        .map(|r| r.1)
        .collect();
    assert!(chunks.len() >= 4, "{}", chunks.len());
    let chunk = chunks[chunks.len() / 2];
    // Chunk record: opcode (1), record length (8), message start/end time (8 + 8),
    // uncompressed size (8), uncompressed CRC (4), compression (4 + len), records length (8).
    let comp_len = u32::from_le_bytes(good[chunk + 37..chunk + 41].try_into().unwrap()) as usize;
    assert_eq!(&good[chunk + 41..chunk + 41 + comp_len], b"zstd");
    let cases: Vec<(&str, usize, Vec<u8>)> = vec![
        (
            "chunk record length 2^62",
            chunk + 1,
            (1u64 << 62).to_le_bytes().to_vec(),
        ),
        (
            "chunk record length u64::MAX",
            chunk + 1,
            u64::MAX.to_le_bytes().to_vec(),
        ),
        (
            "chunk uncompressed size 2^62",
            chunk + 25,
            (1u64 << 62).to_le_bytes().to_vec(),
        ),
        (
            "chunk uncompressed size 1 GiB",
            chunk + 25,
            (1u64 << 30).to_le_bytes().to_vec(),
        ),
        (
            "chunk uncompressed size 200 MiB",
            chunk + 25,
            (200u64 << 20).to_le_bytes().to_vec(),
        ),
        (
            "chunk records length 2^62",
            chunk + 41 + comp_len,
            (1u64 << 62).to_le_bytes().to_vec(),
        ),
        (
            "chunk compression name 4 G",
            chunk + 37,
            u32::MAX.to_le_bytes().to_vec(),
        ),
    ];
    for (what, at, value) in cases {
        let mut bytes = good.clone();
        bytes[at..at + value.len()].copy_from_slice(&value);
        let code = reduce_tampered(dir.path(), &bytes, n, what);
        assert_eq!(code, Some(3), "{what}: the chunks before the damage are reduced");
    }
}

#[test]
fn chunk_indexes_and_footers_claiming_huge_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let n = 300;
    let good = chunked_log(dir.path(), n, true);
    let summary = mcap::Summary::read(&good).unwrap().unwrap();
    assert!(summary.chunk_indexes.len() >= 4, "{}", summary.chunk_indexes.len());
    // footer: opcode (1), length (8), summary start (8), summary offset start (8), CRC (4); magic (8)
    let footer = good.len() - 8 - 29;
    assert_eq!(good[footer], 0x02);
    let summary_start = u64::from_le_bytes(good[footer + 9..footer + 17].try_into().unwrap()) as usize;
    let indexes: Vec<usize> = records_from(&good, summary_start)
        .into_iter()
        .filter(|r| r.0 == 0x08)
        .map(|r| r.1 + 9)
        .collect();
    let body = indexes[indexes.len() / 2];
    // ChunkIndex: start/end time (8 + 8), chunk start (8), chunk length (8),
    // message index offsets (u32 byte length + entries), message index length (8),
    // compression (4 + len), compressed size (8), uncompressed size (8).
    let map_len = u32::from_le_bytes(good[body + 32..body + 36].try_into().unwrap()) as usize;
    let after = body + 36 + map_len + 8;
    let comp_len = u32::from_le_bytes(good[after..after + 4].try_into().unwrap()) as usize;
    let sizes = after + 4 + comp_len;
    let u64s = |v: u64| v.to_le_bytes().to_vec();
    let cases: Vec<(&str, usize, Vec<u8>)> = vec![
        ("index chunk start 2^62", body + 16, u64s(1 << 62)),
        ("index chunk length 2^62", body + 24, u64s(1 << 62)),
        ("index chunk length u64::MAX", body + 24, u64s(u64::MAX)),
        (
            "index message-index map 4 GB",
            body + 32,
            u32::MAX.to_le_bytes().to_vec(),
        ),
        ("index compression name 4 G", after, u32::MAX.to_le_bytes().to_vec()),
        ("index compressed size 2^62", sizes, u64s(1 << 62)),
        ("index compressed size 1 GiB", sizes, u64s(1 << 30)),
        ("index uncompressed size 2^62", sizes + 8, u64s(1 << 62)),
        ("index uncompressed size 1 GiB", sizes + 8, u64s(1 << 30)),
        ("footer summary start past the end", footer + 9, u64s(u64::MAX - 7)),
        ("footer summary start 0", footer + 9, u64s(0)),
        ("footer summary offset start 2^62", footer + 17, u64s(1 << 62)),
    ];
    for (what, at, value) in cases {
        let mut bytes = good.clone();
        bytes[at..at + value.len()].copy_from_slice(&value);
        reduce_tampered(dir.path(), &bytes, n, what);
    }
}

#[test]
fn bare_records_claiming_huge_sizes() {
    let dir = tempfile::tempdir().unwrap();
    for (what, opcode, len) in [
        ("header 2^62", 0x01u8, 1u64 << 62),
        ("chunk u64::MAX", 0x06, u64::MAX),
        ("message 255 MiB", 0x05, 255 << 20),
        ("schema 2^40", 0x03, 1 << 40),
    ] {
        let mut bytes = mcap::MAGIC.to_vec();
        bytes.push(opcode);
        bytes.extend(len.to_le_bytes());
        bytes.extend([0xAB; 256]);
        let log = dir.path().join("bare.mcap");
        std::fs::write(&log, &bytes).unwrap();
        let (o, out) = reduce_csv(dir.path(), &log, &["--fixed-base"]);
        let err = assert_one_line_error(&o, what);
        assert!(err.contains("no joint states"), "{what}: {err}");
        assert!(!out.exists(), "{what}");
    }
}

/// An unchunked log with the length prefix of the first schema's name (or the
/// first channel's topic) set to `len`: a string running far past its record.
fn log_with_bad_string_length(dir: &Path, record: u8, len: u32) -> PathBuf {
    let log = dir.join(format!("string-{record}-{len:x}.mcap"));
    write_log(
        &log,
        &LogSpec {
            n: 30,
            base: Base::None,
            chunked: false,
        },
        &mut no_tamper,
        &mut no_tamper,
    );
    let mut bytes = std::fs::read(&log).unwrap();
    // top-level records after the header: opcode (1), length (8), body
    let header_len = u64::from_le_bytes(bytes[9..17].try_into().unwrap()) as usize;
    let mut at = 8 + 9 + header_len;
    while bytes[at] != record {
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
    }
    // schema: id (u16), then name; channel: id, schema id (u16 each), then topic
    let offset = at + 9 + if record == 0x03 { 2 } else { 4 };
    bytes[offset..offset + 4].copy_from_slice(&len.to_le_bytes());
    std::fs::write(&log, &bytes).unwrap();
    log
}

#[test]
fn schema_and_channel_records_with_huge_string_lengths() {
    let dir = tempfile::tempdir().unwrap();
    for record in [0x03u8, 0x04] {
        // Lengths the 2 GB limit can hold: a clean error under the limit.
        for len in [1u32 << 20, 1 << 28, 1 << 30] {
            let log = log_with_bad_string_length(dir.path(), record, len);
            let (o, out) = reduce_csv(dir.path(), &log, &["--fixed-base"]);
            let err = assert_one_line_error(&o, &format!("record {record:#x}, string length {len:#x}"));
            assert!(err.contains("damaged"), "{err}");
            assert!(!out.exists());
        }
        // 2-4 GiB: a clean error without a memory limit too (and under one:
        // the test below).
        for len in [0x7FFF_FFFFu32, u32::MAX] {
            let log = log_with_bad_string_length(dir.path(), record, len);
            let out = dir.path().join("unlimited.csv");
            let urdf = urdf_file(dir.path());
            let o = Command::new(bin())
                .args([
                    "reduce",
                    log.to_str().unwrap(),
                    "--urdf",
                    urdf.to_str().unwrap(),
                    "-o",
                    out.to_str().unwrap(),
                    "--fixed-base",
                ])
                .output()
                .unwrap();
            let err = assert_one_line_error(&o, &format!("record {record:#x}, string length {len:#x}, no limit"));
            assert!(err.contains("damaged"), "{err}");
        }
    }
}

/// Found by this suite: the `mcap` crate parses record strings with `binrw`
/// 0.15.2, whose `Vec<u8>` reader reserves the claimed length before reading
/// (`helpers::count`, `reserve_exact(n)`; upstream jam1garner/binrw#369), so a
/// 4 GiB schema name reserved 4 GiB and, under an address-space limit below
/// ~4.3 GB, aborted (exit 134). Fixed in rmp-cli by checking every record's
/// length prefixes before anything parses it (`mcap_records`, d33dac9). The
/// input is `tests/fuzz-regressions/reduce/schema-name-length-4g.mcap`.
#[test]
fn schema_string_length_4g_under_a_2gb_address_space_limit() {
    let dir = tempfile::tempdir().unwrap();
    for (path, _) in regressions("reduce") {
        let (o, _) = reduce_csv(dir.path(), &path, &["--fixed-base"]);
        assert_no_crash(&o, &path.display().to_string());
    }
    for record in [0x03u8, 0x04] {
        let log = log_with_bad_string_length(dir.path(), record, u32::MAX);
        let (o, _) = reduce_csv(dir.path(), &log, &["--fixed-base"]);
        assert_no_crash(&o, &format!("record {record:#x}"));
    }
}

/// The same inside a chunk of an indexed log: an uncompressed chunk whose CRC
/// is 0 ("not computed", so nothing catches the edit) holding a Schema or
/// Channel record with a 4 GiB string; read through the chunk index.
#[test]
fn huge_string_lengths_inside_an_unchecked_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("chunks.mcap");
    let names = humanoid_names();
    let file = std::io::BufWriter::new(std::fs::File::create(&log).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(None)
        .chunk_size(Some(4096))
        .create(file)
        .unwrap();
    let s = w
        .add_schema(type_names::JOINT_STATE, "ros2msg", schemas::joint_state().as_bytes())
        .unwrap();
    let ch = w.add_channel(s, "/joint_states", "cdr", &BTreeMap::new()).unwrap();
    for i in 0..50 {
        let t = T0 + i as u64 * DT;
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&header, &ros_msgs::encode(&joint_state(i as usize, &names)).unwrap())
            .unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let good = std::fs::read(&log).unwrap();
    let summary = mcap::Summary::read(&good).unwrap().unwrap();
    let first = summary.chunk_indexes[0].chunk_start_offset as usize;
    assert_eq!(good[first], 0x06);
    let comp_len = u32::from_le_bytes(good[first + 37..first + 41].try_into().unwrap()) as usize;
    assert_eq!(comp_len, 0, "uncompressed chunks");
    let records = first + 41 + 8; // records length (u64), then the records
    for record in [0x03u8, 0x04] {
        let mut bytes = good.clone();
        bytes[first + 33..first + 37].copy_from_slice(&0u32.to_le_bytes()); // CRC: not computed
        let mut at = records;
        while bytes[at] != record {
            at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        }
        let offset = at + 9 + if record == 0x03 { 2 } else { 4 };
        bytes[offset..offset + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        let bad = dir.path().join("bad-chunk.mcap");
        std::fs::write(&bad, &bytes).unwrap();
        let (o, _) = reduce_csv(dir.path(), &bad, &["--fixed-base"]);
        assert_no_crash(&o, &format!("record {record:#x} in a chunk"));
    }
}

#[test]
fn random_bytes_after_the_magic_never_crash() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("random.mcap");
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    for round in 0..8 {
        let mut bytes = mcap::MAGIC.to_vec();
        for _ in 0..(1000 + round * 3000) {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            bytes.push(state as u8);
        }
        if round % 2 == 1 {
            bytes.extend(mcap::MAGIC); // a trailing magic, as if there were a footer
        }
        std::fs::write(&log, &bytes).unwrap();
        let (o, out) = reduce_csv(dir.path(), &log, &[]);
        assert_no_crash(&o, "random bytes");
        assert_ne!(o.status.code(), Some(0));
        assert!(!out.exists(), "no output left behind");
    }
}

// ---------------------------------------------------------------- fuzz regressions

fn regressions(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fuzz-regressions")
        .join(target);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    paths.retain(|p| p.extension().is_none_or(|e| e != "md"));
    paths.sort();
    paths
        .into_iter()
        .map(|p| (p.clone(), std::fs::read(&p).unwrap()))
        .collect()
}

/// The bodies of the `cdr_*` fuzz targets.
fn cdr_path<T>(data: &[u8])
where
    T: serde::de::DeserializeOwned + serde::Serialize,
{
    if let Ok(msg) = ros_msgs::decode::<T>(data) {
        let bytes = ros_msgs::encode(&msg).expect("a decoded message re-encodes");
        let back = ros_msgs::decode::<T>(&bytes).expect("a re-encoded message decodes");
        assert_eq!(
            ros_msgs::encode(&back).unwrap(),
            bytes,
            "CDR round trip changed the message"
        );
    }
}

#[test]
fn fuzz_regressions_cdr() {
    for (path, data) in regressions("cdr_joint_state") {
        eprintln!("{}", path.display());
        cdr_path::<ros_msgs::JointState>(&data);
        // the reducer's in-place reader reads whatever decode reads, the same way
        let view = ros_msgs::JointStateView::parse(&data);
        if let Ok(msg) = ros_msgs::decode::<ros_msgs::JointState>(&data) {
            let v = view.expect("the view parses whatever decode reads");
            let names: Vec<&str> = v.names().map(|n| n.expect("UTF-8")).collect();
            assert_eq!(
                names,
                msg.name.iter().map(String::as_str).collect::<Vec<_>>(),
                "{}",
                path.display()
            );
        }
    }
    for (path, data) in regressions("cdr_tf_message") {
        cdr_path::<ros_msgs::TfMessage>(&data);
        // the reducer's in-place reader reads exactly what decode reads
        let view = ros_msgs::TfMessageView::parse(&data);
        match ros_msgs::decode::<ros_msgs::TfMessage>(&data) {
            Ok(msg) => {
                let v = view.expect("the view parses whatever decode reads");
                let frames: Vec<(&str, &str)> = v.transforms().map(|t| (t.frame_id, t.child_frame_id)).collect();
                let want: Vec<(&str, &str)> = (msg.transforms.iter())
                    .map(|t| (t.header.frame_id.as_str(), t.child_frame_id.as_str()))
                    .collect();
                assert_eq!(frames, want, "{}", path.display());
            }
            Err(_) => assert!(view.is_err(), "the view reads what decode refuses: {}", path.display()),
        }
    }
    for (_, data) in regressions("cdr_pose_stamped") {
        cdr_path::<ros_msgs::PoseStamped>(&data);
    }
    for (_, data) in regressions("cdr_odometry") {
        cdr_path::<ros_msgs::Odometry>(&data);
        let _ = ros_msgs::decode::<ros_msgs::OdometryPose>(&data);
    }
    for (_, data) in regressions("cdr_string") {
        cdr_path::<ros_msgs::RosString>(&data);
    }
}

/// The body of the `reduced` fuzz target (the reader of `rmp-cli plot`):
/// never a panic; `invalid-descriptor-set-label-panic.mcap`, whose
/// `/rmp/state` schema made prost-reflect panic while it labelled its error,
/// is refused naming the schema.
#[test]
fn fuzz_regressions_reduced() {
    let dir = tempfile::tempdir().unwrap();
    let regressions = regressions("reduced");
    assert!(!regressions.is_empty());
    for (path, data) in regressions {
        let file = dir.path().join("out.rmp");
        std::fs::write(&file, &data).unwrap();
        let columns = ["com_x", "semi_axis_z", "coord_r1", "flight"];
        let read = rmp_reduce::input::reduced::read_columns(&file, &columns);
        if path.ends_with("invalid-descriptor-set-label-panic.mcap") {
            let Err(err) = read else {
                panic!("{}: an invalid schema is refused", path.display())
            };
            let err = err.to_string();
            assert!(
                err.contains("schema is not a valid protobuf FileDescriptorSet"),
                "{err}"
            );
        } else if let Ok(read) = read {
            assert!(read.columns.iter().all(|c| c.len() == read.stamps.len()));
        }
    }
}

/// The body of the `reduce` fuzz target, through the binary under the memory
/// limit (exit 0, 1 or 3; no output left behind on failure).
#[test]
fn fuzz_regressions_reduce() {
    let dir = tempfile::tempdir().unwrap();
    for (path, data) in regressions("reduce") {
        let log = dir.path().join("in.mcap");
        std::fs::write(&log, &data).unwrap();
        let out = dir.path().join("out.rmp.mcap");
        let _ = std::fs::remove_file(&out);
        let urdf = urdf_file(dir.path());
        let o = run_limited(&[
            "reduce",
            log.to_str().unwrap(),
            "--urdf",
            urdf.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        let what = path.display().to_string();
        assert_no_crash(&o, &what);
        if o.status.code() == Some(1) {
            assert_one_line_error(&o, &what);
            assert!(!out.exists(), "{what}: no output left behind");
        }
    }
}
