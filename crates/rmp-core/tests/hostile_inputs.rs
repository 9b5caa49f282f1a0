//! Hostile URDF inputs through `Model::from_urdf_str`: each gets a clear error
//! (or a harmless parse) in bounded time and memory, never a panic, a stack
//! overflow or a huge allocation. The table of these cases is
//! `docs/robustness.md`; fuzzing is `fuzz/` (`scripts/fuzz.sh`), and the inputs
//! it found are replayed here from `tests/fuzz-regressions/urdf/`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use rmp_core::algorithm::crb_inertia_jacobian::{
    contact_constraint, contact_nullspace, crb_inertia_jacobian, crb_inertia_jacobian_double_support_explicit,
    crb_inertia_jacobian_with_contacts, DoubleSupport, DoubleSupportForm,
};
use rmp_core::algorithm::shaping::{InertiaShaper, ShapingOptions, ShapingTarget};
use rmp_core::algorithm::*;
use rmp_core::model::{MAX_URDF_BYTES, MAX_XML_DEPTH};
use rmp_core::{BaseKind, GeneralizedAcceleration, InertiaFrame, Model, RmpError, RobotState, Se3, Twist, Workspace};

const LINK: &str = r#"<link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>"#;

/// Parses `xml`, asserting it takes less than `limit`; returns the result.
fn parse_within(xml: &str, limit: Duration) -> Result<Model, RmpError> {
    let start = Instant::now();
    let result = Model::from_urdf_str(xml, BaseKind::Floating);
    let took = start.elapsed();
    assert!(took < limit, "took {took:?} (limit {limit:?})");
    result
}

fn parse_err(xml: &str) -> String {
    parse_within(xml, Duration::from_secs(2))
        .map(|_| ())
        .unwrap_err()
        .to_string()
}

/// Runs `f` on a thread with a small stack, so that any recursion over the
/// input's depth or length shows up as a stack overflow (which aborts the
/// test binary) instead of passing on the main thread's big stack.
fn on_small_stack<T: Send + 'static>(kib: usize, f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(kib << 10)
        .spawn(f)
        .unwrap()
        .join()
        .unwrap()
}

#[test]
fn billion_laughs_is_refused_before_any_expansion() {
    let mut xml = String::from("<?xml version=\"1.0\"?>\n<!DOCTYPE robot [\n  <!ENTITY lol \"lol\">\n");
    for i in 1..10 {
        let prev = if i == 1 {
            "lol".to_string()
        } else {
            format!("lol{}", i - 1)
        };
        xml += &format!("  <!ENTITY lol{i} \"{}\">\n", format!("&{prev};").repeat(10));
    }
    xml += &format!("]>\n<robot name=\"&lol9;\">{LINK}</robot>");
    let e = parse_err(&xml);
    assert!(
        e.contains("line 2") && e.contains("<!ENTITY") && e.contains("not supported"),
        "{e}"
    );
    // The quadratic-blowup variant: one big entity referenced many times.
    let big = "x".repeat(100_000);
    let refs = "&a;".repeat(10_000);
    let xml = format!("<!DOCTYPE robot [<!ENTITY a \"{big}\">]><robot name=\"{refs}\">{LINK}</robot>");
    assert!(parse_err(&xml).contains("<!ENTITY"));
    // Lower-case or parameter entities are refused the same way.
    let xml = format!("<!DOCTYPE robot [<!entity % p \"x\">]><robot name=\"r\">{LINK}</robot>");
    assert!(parse_err(&xml).contains("<!ENTITY"));
}

#[test]
fn external_entities_and_dtds_are_never_fetched() {
    // An external entity (XXE) is a declaration, so it is refused.
    let xml = format!(
        r#"<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY xxe SYSTEM "file:///etc/passwd">]><robot name="&xxe;">{LINK}</robot>"#
    );
    assert!(parse_err(&xml).contains("<!ENTITY"));
    // A reference to an undeclared entity is a parse error naming it as such.
    let xml = format!(r#"<robot name="&xxe;">{LINK}</robot>"#);
    let e = parse_err(&xml);
    assert!(e.contains("malformed URDF") && e.contains("entity"), "{e}");
    // An external DTD is ignored (not fetched): the robot parses.
    let xml = format!(
        r#"<?xml version="1.0"?><!DOCTYPE robot SYSTEM "http://example.invalid/robot.dtd"><robot name="r">{LINK}</robot>"#
    );
    let m = parse_within(&xml, Duration::from_secs(1)).unwrap();
    assert_eq!((m.name(), m.nq()), ("r", 0));
    // The five predefined entities and character references still work.
    let xml = format!(r#"<robot name="a&amp;b&lt;&#x41;">{LINK}</robot>"#);
    assert_eq!(parse_within(&xml, Duration::from_secs(1)).unwrap().name(), "a&b<A");
}

#[test]
fn oversized_text_is_refused_before_parsing() {
    // A 50 MB attribute: refused by the size cap without being parsed.
    let name = "x".repeat(50 << 20);
    let xml = format!("<robot name=\"{name}\">{LINK}</robot>");
    drop(name);
    let e = parse_err(&xml);
    assert!(
        e.contains(&format!("{} bytes", xml.len())) && e.contains("16 MiB"),
        "{e}"
    );
    assert_eq!(MAX_URDF_BYTES, 16 << 20);
    // Just over the cap, whatever the content.
    let xml = format!("<robot name=\"r\">{LINK}<!--{}--></robot>", " ".repeat(MAX_URDF_BYTES));
    assert!(parse_err(&xml).contains("over the limit"));
}

#[test]
fn a_large_attribute_under_the_cap_is_parsed_in_bounded_time() {
    let name = "n".repeat(1 << 20);
    let xml = format!("<robot name=\"{name}\">{LINK}</robot>");
    let m = parse_within(&xml, Duration::from_secs(10)).unwrap();
    assert_eq!(m.name().len(), 1 << 20);
    // Many attributes on one element: the XML layer refuses them with an error.
    let attrs: String = (0..100_000).map(|i| format!(" a{i}=\"1\"")).collect();
    let xml = format!("<robot name=\"r\"><link name=\"a\"{attrs}/></robot>");
    let e = parse_within(&xml, Duration::from_secs(10))
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("malformed URDF"), "{e}");
}

#[test]
fn deep_nesting_is_refused_without_recursing() {
    for (open, close) in [("<a>", "</a>"), ("<gazebo x='>'>", "</gazebo>")] {
        for n in [MAX_XML_DEPTH, 100_000] {
            let xml = format!("<robot name=\"r\">{LINK}{}{}</robot>", open.repeat(n), close.repeat(n));
            let e = on_small_stack(256, move || parse_err(&xml));
            assert!(
                e.contains(&format!("nested more than {MAX_XML_DEPTH} deep")) && e.contains("line 1"),
                "{e}"
            );
        }
    }
    // Inside a link, and unterminated (no closing tags at all).
    let xml = format!("<robot name=\"r\"><link name=\"a\">{}", "<visual>".repeat(1_000_000));
    assert!(on_small_stack(256, move || parse_err(&xml)).contains("nested more than"));
    // Just under the limit parses, on a small stack, even in a debug build.
    let n = MAX_XML_DEPTH - 2; // robot, then link, then n unknown tags
    let inertial =
        r#"<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>"#;
    let xml = format!(
        "<robot name=\"r\"><link name=\"a\">{inertial}{}{}</link></robot>",
        "<u>".repeat(n),
        "</u>".repeat(n)
    );
    let nq = on_small_stack(512, move || parse_within(&xml, Duration::from_secs(2)).unwrap().nq());
    assert_eq!(nq, 0);
    // Depth counting skips comments, CDATA, processing instructions and
    // self-closing tags, so none of these counts as nesting.
    let filler = "<!-- <a><a><a> --><![CDATA[<a><a>]]><?pi <a> ?><e/><f x='>>>'/>".repeat(MAX_XML_DEPTH * 2);
    let xml = format!("<robot name=\"r\">{LINK}<gazebo>{filler}</gazebo></robot>");
    assert_eq!(parse_within(&xml, Duration::from_secs(2)).unwrap().nq(), 0);
}

#[test]
fn empty_and_trivially_broken_inputs_are_parse_errors() {
    for xml in [
        "",
        " ",
        "\n\n",
        "<",
        "<robot",
        "<robot>",
        "</robot>",
        "<robot name='r'/>",
        "<robot name='r'></robot>",
        "<?xml version='1.0'?>",
        "\u{feff}",
        "<robot name='r'><link name='a'/>",
        "\0",
    ] {
        let e = parse_within(xml, Duration::from_secs(1)).map(|m| m.nq()).unwrap_err();
        assert!(
            matches!(e, RmpError::UrdfParse(_) | RmpError::InvalidModel(_)),
            "{xml:?}: {e:?}"
        );
        assert!(!e.to_string().is_empty());
    }
}

// ---------------------------------------------------------------------------
// NaN and inf in every numeric field rmp reads.

const ROBOT: &str = r#"<robot name="r">
  <link name="a"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><origin xyz="0 0 0.5" rpy="0 0 0"/><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <link name="c"/>
  <joint name="j" type="revolute"><origin xyz="0 0 1" rpy="0 0 0"/><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="m" type="revolute"><origin xyz="1 0 0" rpy="0 0 0"/><parent link="b"/><child link="c"/><axis xyz="1 0 0"/><mimic joint="j" multiplier="2" offset="0.5"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

/// `ROBOT` with the `k`-th number of attribute `attr` in the element that
/// `anchor` starts replaced by `value`.
fn with_value(anchor: &str, attr: &str, k: usize, value: &str) -> String {
    let at = ROBOT.find(anchor).unwrap_or_else(|| panic!("{anchor}"));
    let key = format!("{attr}=\"");
    let start = at + ROBOT[at..].find(&key).unwrap() + key.len();
    let end = start + ROBOT[start..].find('"').unwrap();
    let mut parts: Vec<&str> = ROBOT[start..end].split(' ').collect();
    parts[k] = value;
    format!("{}{}{}", &ROBOT[..start], parts.join(" "), &ROBOT[end..])
}

#[test]
fn non_finite_numbers_get_errors_naming_the_joint_or_link() {
    assert_eq!(Model::from_urdf_str(ROBOT, BaseKind::Floating).unwrap().nq(), 1);
    // (anchor, attribute, count of numbers, words the error must hold)
    let fields: &[(&str, &str, usize, &[&str])] = &[
        (r#"<joint name="j""#, "xyz", 3, &["joint 'j'", "non-finite origin"]),
        (r#"<joint name="j""#, "rpy", 3, &["joint 'j'", "non-finite origin"]),
        (r#"<axis xyz="0 0 1""#, "xyz", 3, &["joint 'j'", "axis"]),
        (r#"<link name="b""#, "value", 1, &["link 'b'", "finite"]),
        (r#"<link name="b""#, "ixx", 1, &["link 'b'", "finite"]),
        (r#"<link name="b""#, "ixy", 1, &["link 'b'", "finite"]),
        (r#"<link name="b""#, "ixz", 1, &["link 'b'", "finite"]),
        (r#"<link name="b""#, "iyy", 1, &["link 'b'", "finite"]),
        (r#"<link name="b""#, "iyz", 1, &["link 'b'", "finite"]),
        (r#"<link name="b""#, "izz", 1, &["link 'b'", "finite"]),
        (r#"<link name="b""#, "xyz", 3, &["link 'b'", "inertial origin"]),
        (r#"<link name="b""#, "rpy", 3, &["link 'b'", "inertial origin"]),
        (r#"<joint name="m""#, "xyz", 3, &["joint 'm'", "non-finite origin"]),
        (r#"<mimic"#, "multiplier", 1, &["joint 'm'", "multiplier"]),
        (r#"<mimic"#, "offset", 1, &["joint 'm'", "offset"]),
    ];
    let mut checked = 0;
    for bad in ["NaN", "nan", "inf", "-inf", "+infinity", "1e999", "-1e400"] {
        for &(anchor, attr, count, words) in fields {
            for k in 0..count {
                let xml = with_value(anchor, attr, k, bad);
                let e = Model::from_urdf_str(&xml, BaseKind::Floating)
                    .map(|m| m.nq())
                    .unwrap_err()
                    .to_string();
                for w in words {
                    assert!(e.contains(w), "{bad} in {anchor} {attr}[{k}]: {e}");
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 7 * 27);
}

#[test]
fn joint_limits_nan_is_an_error_and_infinities_mean_unlimited() {
    let limits = |m: &Model| (m.joints()[0].lower, m.joints()[0].upper);
    let anchor = r#"<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="m""#;
    for (attr, value, expect) in [
        ("lower", "NaN", Err("joint 'j': its lower limit is NaN")),
        ("upper", "nan", Err("joint 'j': its upper limit is NaN")),
        ("lower", "inf", Err("joint 'j': its lower limit is inf")),
        ("upper", "-inf", Err("joint 'j': its upper limit is -inf")),
        ("lower", "-inf", Ok((f64::NEG_INFINITY, 1.0))),
        ("upper", "1e999", Ok((-1.0, f64::INFINITY))),
        // effort and velocity are not used by rmp: a NaN there changes nothing.
        ("effort", "NaN", Ok((-1.0, 1.0))),
        ("velocity", "inf", Ok((-1.0, 1.0))),
    ] {
        let xml = with_value(anchor, attr, 0, value);
        match (Model::from_urdf_str(&xml, BaseKind::Floating), expect) {
            (Ok(m), Ok(l)) => assert_eq!(limits(&m), l, "{attr}={value}"),
            (Err(e), Err(words)) => assert!(e.to_string().contains(words), "{attr}={value}: {e}"),
            (got, want) => panic!("{attr}={value}: got {:?}, want {want:?}", got.map(|m| limits(&m))),
        }
    }
}

#[test]
fn finite_values_whose_sums_overflow_are_errors() {
    // Two joint origins of 1e308 in a row: the welded frame sits at inf.
    let xml = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="w1" type="fixed"><origin xyz="1e308 0 0"/><parent link="a"/><child link="b"/></joint>
      <joint name="w2" type="fixed"><origin xyz="1e308 0 0"/><parent link="b"/><child link="c"/></joint></robot>"#;
    let e = Model::from_urdf_str(xml, BaseKind::Floating)
        .map(|m| m.nq())
        .unwrap_err()
        .to_string();
    assert!(e.contains("joint 'w2'") && e.contains("overflows"), "{e}");
    // A huge mass offset by a welded joint: the body's inertia overflows.
    let xml = r#"<robot name="r"><link name="a"/>
      <link name="b"><inertial><mass value="1e300"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="w" type="fixed"><origin xyz="1e10 0 0"/><parent link="a"/><child link="b"/></joint></robot>"#;
    let e = Model::from_urdf_str(xml, BaseKind::Floating)
        .map(|m| m.nq())
        .unwrap_err()
        .to_string();
    assert!(e.contains("link 'b'") && e.contains("overflows"), "{e}");
    // Two finite masses whose sum overflows.
    let xml = r#"<robot name="r">
      <link name="a"><inertial><mass value="1.7e308"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <link name="b"><inertial><mass value="1.7e308"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>"#;
    let e = Model::from_urdf_str(xml, BaseKind::Floating)
        .map(|m| m.nq())
        .unwrap_err()
        .to_string();
    assert!(e.contains("overflows"), "{e}");
}

// ---------------------------------------------------------------------------
// A 20000-link chain through every algorithm.

fn chain(n: usize) -> String {
    let mut xml = String::with_capacity(n * 260);
    xml += r#"<robot name="chain"><link name="l0"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>"#;
    for i in 1..=n {
        let axis = ["1 0 0", "0 1 0", "0 0 1"][i % 3];
        xml += &format!(
            r#"<link name="l{i}"><inertial><mass value="0.1"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link><joint name="j{i}" type="continuous"><parent link="l{}"/><child link="l{i}"/><origin xyz="0 0 0.1"/><axis xyz="{axis}"/></joint>"#,
            i - 1
        );
    }
    xml + "</robot>"
}

#[test]
fn a_20000_link_chain_runs_every_algorithm_on_a_small_stack() {
    const N: usize = 20_000;
    // 512 KiB: far too little for any recursion over 20000 bodies.
    on_small_stack(512, || {
        let xml = chain(N);
        let model = Model::from_urdf_str(&xml, BaseKind::Floating).unwrap();
        assert_eq!((model.nq(), model.bodies().len()), (N, N + 1));
        let mut ws = Workspace::new(&model);
        let q: Vec<f64> = (0..N).map(|i| 1e-3 * ((i % 7) as f64 - 3.0)).collect();
        let z = vec![0.0; N];
        let base = Se3::from_translation(Vector3::new(0.0, 0.0, 0.5));
        let (tip, mid) = (
            model.frame_id(&format!("l{N}")).unwrap(),
            model.frame_id("l10000").unwrap(),
        );

        forward_kinematics(&model, &mut ws, &q, &base).unwrap();
        assert!(frame_pose(&model, &ws, tip).translation.iter().all(|x| x.is_finite()));
        for frame in [InertiaFrame::World, InertiaFrame::Base, InertiaFrame::Centroidal] {
            let i = crb_inertia(&model, &mut ws, &q, &base, frame).unwrap();
            assert!((i.mass - (1.0 + 0.1 * N as f64)).abs() < 1e-6);
            let j = crb_inertia_jacobian(&model, &mut ws, &q, &base, frame).unwrap();
            assert!(j.iter().all(|x| x.is_finite()));
            let j = crb_inertia_jacobian_with_contacts(&model, &mut ws, &q, &base, frame, &[tip]).unwrap();
            assert_eq!(j.ncols(), N);
        }
        assert!(center_of_mass(&model, &mut ws, &q, &base)
            .unwrap()
            .iter()
            .all(|x| x.is_finite()));
        assert_eq!(com_jacobian(&model, &mut ws, &q, &base).unwrap().ncols(), N + 6);
        // The dynamics' passes are loops too (the mass matrix, 20006^2, is left out).
        let gravity = Vector3::new(0.0, 0.0, -9.81);
        let rest = RobotState {
            q: &q,
            base,
            qdot: &z,
            v0: Twist::zeros(),
        };
        let still = GeneralizedAcceleration {
            qddot: &z,
            a0: Twist::zeros(),
        };
        let h = bias_forces(&model, &mut ws, &rest, &gravity).unwrap();
        assert!(h.len() == N + 6 && h.iter().all(|x| x.is_finite()));
        assert_eq!(frame_jacobian(&model, &mut ws, &q, &base, tip).unwrap().ncols(), N + 6);
        assert_eq!(
            centroidal_momentum_matrix(&model, &mut ws, &q, &base).unwrap().ncols(),
            N + 6
        );
        assert_eq!(mechanical_connection(&model, &mut ws, &q).unwrap().ncols(), N);
        let moving = RobotState {
            v0: Twist::new(0.0, 0.0, 0.1, 0.2, 0.0, 0.0),
            ..rest
        };
        assert!(spatial_momentum(&model, &mut ws, &moving)
            .unwrap()
            .iter()
            .all(|x| x.is_finite()));
        assert!(centroidal_momentum(&model, &mut ws, &moving)
            .unwrap()
            .iter()
            .all(|x| x.is_finite()));
        let dh = centroidal_momentum_rate(&model, &mut ws, &moving, &still).unwrap();
        assert!(dh.iter().all(|x| x.is_finite()));
        let cop = center_of_pressure(&model, &mut ws, &rest, &still, &Ground::default()).unwrap();
        assert!(cop.cop.iter().all(|x| x.is_finite()));
        let e = equimomental_ellipsoid(&model, &mut ws, &q, &base).unwrap();
        assert!(e.semi_axes.iter().all(|x| x.is_finite() && *x > 0.0));
        let com = center_of_mass(&model, &mut ws, &q, &base).unwrap();
        let s = rmp_state(
            &model,
            &mut ws,
            &q,
            &base,
            Some(&Vector3::new(com.x, com.y, 0.0)),
            &Ground::default(),
            None,
        )
        .unwrap();
        assert!(s.leg_length.is_finite());
        let rows = contact_constraint(&model, &mut ws, &q, &base, &[mid, tip])
            .unwrap()
            .nrows();
        assert_eq!(rows, 6);
        // Inertia shaping: a few iterations towards a nearby CoM, tip held.
        let target = ShapingTarget {
            inertia: None,
            com: Some(com + Vector3::new(0.01, 0.0, 0.0)),
            frame: InertiaFrame::World,
            weights: None,
        };
        let options = ShapingOptions {
            contacts: vec![tip],
            max_iters: 3,
            ..Default::default()
        };
        let mut shaper = InertiaShaper::new(&model, &target, options).unwrap();
        let res = shaper.solve(&model, &q, &base).unwrap();
        assert!(res.q.iter().all(|x| x.is_finite()) && res.iterations <= 3);
    });
}

#[test]
fn contact_nullspace_is_quadratic_in_the_joints_so_runs_on_a_shorter_chain() {
    // contact_nullspace returns a dense n x k basis from an n x n SVD, so a
    // 20000-joint chain would need 3.2 GB; it runs here on 300 joints, and
    // with it the double-support Jacobian, whose null-space form it serves.
    let model = Model::from_urdf_str(&chain(300), BaseKind::Floating).unwrap();
    let mut ws = Workspace::new(&model);
    let q = vec![0.01; 300];
    let (a, b) = (model.frame_id("l100").unwrap(), model.frame_id("l300").unwrap());
    let n = contact_nullspace(&model, &mut ws, &q, &Se3::identity(), &[a, b]).unwrap();
    assert_eq!((n.nrows(), n.ncols()), (300, 294));
    // Double support, eqs. 36-37: the last six joints as the dependent leg.
    let leg: Vec<usize> = (300 - 6..300).collect();
    let support = DoubleSupport {
        left: a,
        right: b,
        dependent_leg: &leg,
    };
    match crb_inertia_jacobian_double_support_explicit(
        &model,
        &mut ws,
        &q,
        &Se3::identity(),
        InertiaFrame::World,
        &support,
    ) {
        // The two contacts share the chain above `l100`: not eqs. 36-37's disjoint legs.
        Ok(j) => assert!(j.form == DoubleSupportForm::NullSpace && j.jacobian.ncols() == j.motion.ncols()),
        Err(e) => assert!(matches!(e, RmpError::InvalidInput(_)), "{e}"),
    }
}

// ---------------------------------------------------------------------------
// Inputs found by the fuzzer (`fuzz/fuzz_targets/urdf.rs`), replayed through the
// same path: parse, and if a model results, FK, CRB inertia and CoM at zero.

fn regressions(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fuzz-regressions")
        .join(target);
    let mut out: Vec<_> = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out.into_iter()
        .filter(|p| p.extension().is_none_or(|e| e != "md"))
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect()
}

/// The body of the `urdf` fuzz target.
fn urdf_path(bytes: &[u8]) {
    let Ok(text) = std::str::from_utf8(bytes) else { return };
    for kind in [BaseKind::Floating, BaseKind::Fixed] {
        let Ok(model) = Model::from_urdf_str(text, kind) else {
            continue;
        };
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
}

#[test]
fn fuzz_regressions_urdf() {
    for (path, bytes) in regressions("urdf") {
        let start = Instant::now();
        on_small_stack(1024, move || urdf_path(&bytes));
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "{} took {:?}",
            path.display(),
            start.elapsed()
        );
    }
}

/// The URDF pre-pass (namespace binding, reduction to the elements rmp reads)
/// on damaged text: every prefix of a real URDF with namespaces, and copies
/// with bytes overwritten by XML's special characters, give a model or an
/// error, never a panic.
#[test]
fn damaged_urdf_text_never_panics_in_the_pre_pass() {
    let xml = rmp_core::model::HUMANOID_URDF
        .replacen("<robot ", "<robot xmlns:xacro=\"urn:x\" ", 1)
        .replacen(
            "</robot>",
            "<gazebo:plugin a:b='>' c=\"<\"/><link name=\"extra\" xacro:x=\"1\"/></robot>",
            1,
        );
    let bytes = xml.as_bytes();
    let cut_points = (0..bytes.len()).step_by(331).chain(bytes.len() - 200..bytes.len());
    for cut in cut_points {
        if let Ok(text) = std::str::from_utf8(&bytes[..cut]) {
            let _ = std::panic::catch_unwind(|| Model::from_urdf_str(text, BaseKind::Floating))
                .unwrap_or_else(|_| panic!("panic on the first {cut} bytes"));
        }
    }
    let mut state = 0x9e3779b97f4a7c15u64;
    for round in 0..300 {
        let mut damaged = bytes.to_vec();
        for _ in 0..3 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let at = (state >> 8) as usize % damaged.len();
            damaged[at] = b"<>/:='\" x"[(state % 9) as usize];
        }
        if let Ok(text) = std::str::from_utf8(&damaged) {
            let _ = std::panic::catch_unwind(|| Model::from_urdf_str(text, BaseKind::Floating))
                .unwrap_or_else(|_| panic!("panic on damaged copy {round}"));
        }
    }
}
