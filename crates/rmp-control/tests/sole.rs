//! Sole polygons from URDF collision geometry: a hand-written foot (a box
//! under a fixed sole frame, a sphere-footed one, bad files) and the G1 of
//! example-robot-data when it is installed.

use rmp_control::config::{ConfigError, FootConfig, StepConfig, StepParams};
use rmp_control::sole::sole_from_urdf;
use rmp_core::{BaseKind, Model, Se3};

/// A pelvis, two legs of one hinge each; the left foot a 0.2 x 0.1 x 0.04 m
/// box centred 3 cm ahead of the ankle and 4 cm below it, turned 90 degrees
/// about z (so its 0.2 m side lies along the foot's x); a `left_sole` frame
/// fixed 6 cm below the ankle, at the box's bottom; the right foot four
/// spheres of radius 1 cm and one higher sphere that is not on the sole.
fn urdf(left_collision: &str) -> String {
    format!(
        r#"<robot name="feet">
  <link name="pelvis"><inertial><mass value="10"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="left_foot">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    {left_collision}
  </link>
  <link name="left_sole"/>
  <link name="right_foot">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.12 0.03 -0.05"/><geometry><sphere radius="0.01"/></geometry></collision>
    <collision><origin xyz="0.12 -0.03 -0.05"/><geometry><sphere radius="0.01"/></geometry></collision>
    <collision><origin xyz="-0.05 0.025 -0.05"/><geometry><sphere radius="0.01"/></geometry></collision>
    <collision><origin xyz="-0.05 -0.025 -0.05"/><geometry><sphere radius="0.01"/></geometry></collision>
    <collision><origin xyz="0 0 0.02"/><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <joint name="left_ankle" type="revolute"><parent link="pelvis"/><child link="left_foot"/><origin xyz="0 0.1 -0.6"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="50" velocity="5"/></joint>
  <joint name="left_sole_joint" type="fixed"><parent link="left_foot"/><child link="left_sole"/><origin xyz="0 0 -0.06"/></joint>
  <joint name="right_ankle" type="revolute"><parent link="pelvis"/><child link="right_foot"/><origin xyz="0 -0.1 -0.6"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="50" velocity="5"/></joint>
</robot>"#
    )
}

const BOX: &str = r#"<collision><origin xyz="0.03 0 -0.04" rpy="0 0 1.5707963267948966"/><geometry><box size="0.1 0.2 0.04"/></geometry></collision>"#;

/// The polygon as a sorted list of rounded vertices (order-free comparison).
fn rounded(polygon: &[[f64; 2]]) -> Vec<[i64; 2]> {
    let mut v: Vec<[i64; 2]> = polygon
        .iter()
        .map(|p| [(p[0] * 1e6).round() as i64, (p[1] * 1e6).round() as i64])
        .collect();
    v.sort();
    v
}

#[test]
fn a_box_gives_its_bottom_rectangle_in_the_sole_frame_and_spheres_their_lowest_points() {
    let text = urdf(BOX);
    let model = Model::from_urdf_str(&text, BaseKind::Floating).unwrap();
    // The box's bottom is at z = -0.06 in left_foot: in left_sole it is the
    // frame's own plane, x in [-0.07, 0.13], y in [-0.05, 0.05].
    let sole = sole_from_urdf(&text, &model, "left_sole").unwrap();
    assert_eq!(
        rounded(&sole),
        rounded(&[[0.13, 0.05], [-0.07, 0.05], [-0.07, -0.05], [0.13, -0.05]])
    );
    // Read in the foot link's frame, the same rectangle (the fixed sole frame is a pure shift in z).
    assert_eq!(
        rounded(&sole_from_urdf(&text, &model, "left_foot").unwrap()),
        rounded(&sole)
    );
    // The right foot: the four low spheres' centres (the high one is no sole).
    let right = sole_from_urdf(&text, &model, "right_foot").unwrap();
    assert_eq!(
        rounded(&right),
        rounded(&[[0.12, 0.03], [0.12, -0.03], [-0.05, 0.025], [-0.05, -0.025]])
    );
    // A configuration without soles takes them from the file.
    let toml = r#"mass = 12.0
leg_length = 0.6
[left]
frame = "left_sole"
[right]
frame = "right_foot"
sole = [[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]]
"#;
    let config = StepConfig::from_toml_with_urdf(toml, &model, &text).unwrap();
    assert_eq!(rounded(&config.left.sole), rounded(&sole));
    assert_eq!(config.right.sole.len(), 4);
    assert_eq!(config.right.sole[0], [0.1, 0.05], "a given sole is kept");
}

#[test]
fn a_foot_without_usable_geometry_is_a_clear_error() {
    // No collision at all.
    let text = urdf("");
    let model = Model::from_urdf_str(&text, BaseKind::Floating).unwrap();
    let err = sole_from_urdf(&text, &model, "left_sole").unwrap_err();
    assert!(
        matches!(err, ConfigError::NoSoleGeometry(ref f, _) if f == "left_sole"),
        "{err}"
    );
    assert!(err.to_string().contains("no collision box or sphere"), "{err}");
    // A box standing on an edge (turned 45 degrees about x): no face is lowest.
    let text =
        urdf(r#"<collision><origin rpy="0.785398 0 0"/><geometry><box size="0.2 0.1 0.1"/></geometry></collision>"#);
    let model = Model::from_urdf_str(&text, BaseKind::Floating).unwrap();
    let err = sole_from_urdf(&text, &model, "left_sole").unwrap_err();
    assert!(err.to_string().contains("do not span a face"), "{err}");
    // A malformed box names its link.
    let text = urdf(r#"<collision><geometry><box size="0.2 -0.1 0.1"/></geometry></collision>"#);
    let model = Model::from_urdf_str(&text, BaseKind::Floating).unwrap();
    let err = sole_from_urdf(&text, &model, "left_sole").unwrap_err();
    assert!(
        matches!(err, ConfigError::Parse(ref m) if m.contains("left_foot") && m.contains("box size")),
        "{err}"
    );
    // An unknown frame.
    let err = sole_from_urdf(&text, &model, "nose").unwrap_err();
    assert_eq!(err, ConfigError::MissingFrame("nose".into()));
    // A configuration with no sole and no geometry.
    let text = urdf("");
    let model = Model::from_urdf_str(&text, BaseKind::Floating).unwrap();
    let foot = |frame: &str| FootConfig {
        frame: frame.into(),
        sole: Vec::new(),
    };
    let q = vec![0.0; model.nq()];
    let mut config = StepConfig {
        left: foot("left_sole"),
        right: foot("right_foot"),
        mass: 12.0,
        leg_length: 0.6,
        gravity: 9.81,
        params: StepParams::default(),
    };
    assert!(matches!(
        config.fill_soles_from_urdf(&text, &model),
        Err(ConfigError::NoSoleGeometry(..))
    ));
    // An empty sole without a robot file is a degenerate sole, not a panic.
    let err = StepConfig::from_model(
        &model,
        &q,
        &Se3::identity(),
        foot("left_sole"),
        foot("right_foot"),
        StepParams::default(),
    )
    .unwrap_err();
    assert!(matches!(err, ConfigError::DegenerateSole(..)), "{err}");
}

#[test]
fn a_non_convex_given_sole_is_an_error() {
    let toml = r#"mass = 12.0
leg_length = 0.6
[left]
frame = "left_sole"
sole = [[0.1, 0.05], [0.0, 0.0], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]]
[right]
frame = "right_foot"
sole = [[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]]
"#;
    assert_eq!(
        StepConfig::from_toml(toml).unwrap_err(),
        ConfigError::NonConvexSole("left_sole".into())
    );
}

/// example-robot-data's G1 URDF: `RMP_G1_URDF`, else the package in the
/// repository's `.venv` (as `scripts/test.sh` makes it).
fn g1_urdf() -> Option<std::path::PathBuf> {
    if let Ok(path) = std::env::var("RMP_G1_URDF") {
        return Some(path.into());
    }
    let lib = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv/lib");
    std::fs::read_dir(lib).ok()?.flatten().find_map(|python| {
        let path = python.path().join(
            "site-packages/cmeel.prefix/share/example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf",
        );
        path.exists().then_some(path)
    })
}

/// The G1's ankle links' four collision spheres give its soles (skipped,
/// saying so, without the file).
#[test]
fn the_g1_soles_are_its_four_spheres() {
    let Some(text) = g1_urdf().and_then(|p| std::fs::read_to_string(p).ok()) else {
        eprintln!("skipped: no G1 URDF (set RMP_G1_URDF or run scripts/test.sh, which installs example-robot-data)");
        return;
    };
    let model = Model::from_urdf_str(&text, BaseKind::Floating).unwrap();
    for frame in ["left_ankle_roll_link", "right_ankle_roll_link"] {
        let sole = sole_from_urdf(&text, &model, frame).unwrap();
        // The URDF's spheres: centres at (-0.05, +-0.025) and (0.12, +-0.03), 3 cm below the frame.
        assert_eq!(
            rounded(&sole),
            rounded(&[[-0.05, 0.025], [-0.05, -0.025], [0.12, 0.03], [0.12, -0.03]]),
            "{frame}"
        );
    }
}
