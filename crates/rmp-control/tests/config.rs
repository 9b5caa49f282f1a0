//! The stepping configuration: TOML round trip, the SI values of the
//! defaults against the constants tuned on the G1, the scaling with the leg
//! length, and one typed error for each kind of bad input.

mod step_common;

use rmp_control::config::{ConfigError, FootConfig, StepConfig, StepParams};
use rmp_core::{Model, Se3};
use step_common::{config, Rng};

#[test]
fn toml_round_trip_gives_the_same_config() {
    let mut original = config();
    original.params.swing_kp = 123.456789012345;
    original.left.sole[0] = [0.1234567890123, 0.03];
    let text = original.to_toml().unwrap();
    assert_eq!(StepConfig::from_toml(&text).unwrap(), original);
}

#[test]
fn omitted_parameters_take_their_defaults() {
    let text = r#"
mass = 35.0
leg_length = 0.7
[left]
frame = "l"
sole = [[0.1, 0.04], [-0.1, 0.04], [-0.1, -0.04], [0.1, -0.04]]
[right]
frame = "r"
sole = [[0.1, 0.04], [-0.1, 0.04], [-0.1, -0.04], [0.1, -0.04]]
[params]
swing_height = 0.1
"#;
    let c = StepConfig::from_toml(text).unwrap();
    assert_eq!(c.gravity, 9.81);
    assert_eq!(c.params.swing_height, 0.1);
    assert_eq!(c.params.swing_time, StepParams::default().swing_time);
}

#[test]
fn the_defaults_at_the_g1_height_are_the_tuned_constants() {
    // The values of examples/push_recovery.py's RmpTorque (s, m, m/s, 1/s, 1/s^2).
    let l = config().resolve().unwrap();
    let tuned = [
        (l.dwell, 0.1),
        (l.side_step, 0.05),
        (l.swing_time, 0.15),
        (l.swing_height, 0.04),
        (l.swing_drop, 0.06),
        (l.step_margin, 0.06),
        (l.min_width, 0.2),
        (l.max_width, 0.47),
        (l.max_reach, 0.35),
        (l.sink, 0.01),
        (l.close_width, 0.45),
        (l.close_reach, 0.06),
        (l.close_to, 0.24),
        (l.close_shift, 0.04),
        (l.touchdown_speed, 0.2),
        (l.swing_feedback, 30.0),
        (l.swing_kp, 1500.0),
        (l.swing_kd, 77.0),
        (l.first_trigger, 0.6),
        (l.next_trigger, 1.2),
    ];
    for (i, (got, want)) in tuned.iter().enumerate() {
        assert!((got - want).abs() <= 1e-12 * want, "entry {i}: {got} vs {want}");
    }
    assert!((l.omega0 - (9.81f64 / 0.7).sqrt()).abs() < 1e-15);
}

#[test]
fn lengths_scale_with_the_leg_and_times_with_its_square_root() {
    let small = config().resolve().unwrap();
    let mut c = config();
    c.leg_length *= 4.0;
    let big = c.resolve().unwrap();
    assert!((big.step_margin / small.step_margin - 4.0).abs() < 1e-12);
    assert!((big.max_reach / small.max_reach - 4.0).abs() < 1e-12);
    assert!((big.swing_time / small.swing_time - 2.0).abs() < 1e-12);
    assert!((big.touchdown_speed / small.touchdown_speed - 2.0).abs() < 1e-12);
    assert!((big.swing_kp / small.swing_kp - 0.25).abs() < 1e-12);
    assert!((big.swing_kd / small.swing_kd - 0.5).abs() < 1e-12);
    assert_eq!(big.first_trigger, small.first_trigger);
}

fn error_of(edit: impl FnOnce(&mut StepConfig)) -> ConfigError {
    let mut c = config();
    edit(&mut c);
    c.resolve().unwrap_err()
}

#[test]
fn every_invalid_config_gives_its_error() {
    let out_of_range = |e: ConfigError| match e {
        ConfigError::OutOfRange { name, .. } => name,
        other => panic!("{other:?}"),
    };
    assert_eq!(out_of_range(error_of(|c| c.params.swing_kp = -1.0)), "swing_kp");
    assert_eq!(out_of_range(error_of(|c| c.params.swing_time = 0.0)), "swing_time");
    assert_eq!(out_of_range(error_of(|c| c.mass = -35.0)), "mass");
    assert_eq!(
        out_of_range(error_of(|c| c.params.replan_fraction = 1.5)),
        "replan_fraction"
    );
    assert_eq!(
        error_of(|c| c.params.swing_kd = f64::NAN),
        ConfigError::NotFinite("swing_kd".into())
    );
    assert_eq!(
        error_of(|c| c.leg_length = f64::INFINITY),
        ConfigError::NotFinite("leg_length".into())
    );
    assert_eq!(
        error_of(|c| c.left.sole[1][0] = f64::NAN),
        ConfigError::NotFinite("left_sole.sole".into())
    );
    assert!(matches!(
        error_of(|c| c.params.min_width = 1.0),
        ConfigError::Inconsistent(name, _) if name == "min_width"
    ));
    // An arrow head: every vertex but one turns left.
    let arrow = vec![[0.1, 0.0], [-0.1, 0.05], [0.0, 0.0], [-0.1, -0.05]];
    assert_eq!(
        error_of(|c| c.right.sole = arrow),
        ConfigError::NonConvexSole("right_sole".into())
    );
    // A pentagram: the same turn at every vertex, wound twice.
    let star: Vec<[f64; 2]> = (0..5)
        .map(|k| {
            let a = 4.0 * std::f64::consts::PI * k as f64 / 5.0;
            [0.1 * a.cos(), 0.1 * a.sin()]
        })
        .collect();
    assert_eq!(
        error_of(|c| c.left.sole = star),
        ConfigError::NonConvexSole("left_sole".into())
    );
    let degenerate = |e: ConfigError| match e {
        ConfigError::DegenerateSole(name, _) => name,
        other => panic!("{other:?}"),
    };
    assert_eq!(degenerate(error_of(|c| c.left.sole.truncate(2))), "left_sole");
    let collinear = vec![[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]];
    assert_eq!(degenerate(error_of(|c| c.left.sole = collinear)), "left_sole");
    let repeated = vec![[0.0, 0.0], [0.1, 0.0], [0.1, 0.0], [0.0, 0.1]];
    assert_eq!(degenerate(error_of(|c| c.right.sole = repeated)), "right_sole");
    assert_eq!(
        degenerate(error_of(|c| c.right.sole = vec![[0.0, 0.0]; 17])),
        "right_sole"
    );
}

#[test]
fn toml_errors_are_typed() {
    let good = config().to_toml().unwrap();
    assert!(matches!(StepConfig::from_toml("mass = ["), Err(ConfigError::Parse(_))));
    let unknown = good.replace("[params]", "[params]\nswing_heigth = 0.1");
    assert!(matches!(StepConfig::from_toml(&unknown), Err(ConfigError::Parse(m)) if m.contains("swing_heigth")));
    let nan = good
        .replace("[params]", "[params]\nswing_kd = nan")
        .replacen("swing_kd = ", "#", 2);
    let nan = nan.replacen("#", "swing_kd = ", 1);
    assert_eq!(
        StepConfig::from_toml(&nan),
        Err(ConfigError::NotFinite("swing_kd".into()))
    );
    let negative = good.replace("mass = 35.0", "mass = -1.0");
    assert!(matches!(StepConfig::from_toml(&negative), Err(ConfigError::OutOfRange { name, .. }) if name == "mass"));
}

#[test]
fn random_bytes_and_mutated_toml_never_panic() {
    let good = config().to_toml().unwrap().into_bytes();
    let mut rng = Rng(0x5eed);
    for _ in 0..2000 {
        let mut bytes = good.clone();
        for _ in 0..1 + (rng.uniform() * 8.0) as usize {
            let i = (rng.uniform() * bytes.len() as f64) as usize;
            bytes[i] = (rng.uniform() * 256.0) as u8;
        }
        if let Ok(text) = std::str::from_utf8(&bytes) {
            let _ = StepConfig::from_toml(text);
        }
    }
}

#[test]
fn from_model_takes_the_mass_and_the_leg_length_and_checks_the_frames() {
    let model = Model::humanoid();
    let q = vec![0.0; model.nq()];
    let feet = |l: &str, r: &str| {
        (
            FootConfig {
                frame: l.into(),
                sole: step_common::sole(),
            },
            FootConfig {
                frame: r.into(),
                sole: step_common::sole(),
            },
        )
    };
    let (l, r) = feet("left_sole", "right_sole");
    let c = StepConfig::from_model(&model, &q, &Se3::identity(), l, r, StepParams::default()).unwrap();
    assert_eq!(c.mass, model.total_mass());
    assert!(c.leg_length > 0.3 && c.leg_length < 1.5, "{}", c.leg_length);
    c.check_frames(&model).unwrap();
    let (l, r) = feet("left_sole", "right_foot_typo");
    assert_eq!(
        StepConfig::from_model(&model, &q, &Se3::identity(), l, r, StepParams::default()),
        Err(ConfigError::MissingFrame("right_foot_typo".into()))
    );
}
