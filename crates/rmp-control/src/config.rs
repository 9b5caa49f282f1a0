//! The stepping configuration: one type made from the robot description.
//!
//! # Scaling
//! Every length of the stepping logic is a multiple of the leg length `l`
//! (the standing CoM height above the soles) and every time a multiple of
//! the LIPM's time constant `1/omega0 = sqrt(l / g)`, so the tuned values
//! carry over between robots of one shape: [`StepParams`] holds the
//! dimensionless numbers, [`StepConfig::resolve`] turns them into SI
//! ([`StepLimits`]): a length `L = L^ l`, a time `T = T^ / omega0`, a speed
//! `V = V^ sqrt(g l)`, a rate gain `k = k^ omega0` (1/s) and a stiffness
//! `k_p = k_p^ omega0^2` (1/s^2). The LIPM `x'' = omega0^2 (x - p)` is
//! invariant under exactly this change of units (`x = l x^`, `t = t^ /
//! omega0`), which is why these groups are the ones to hold fixed.
//!
//! The defaults are the values tuned on the Unitree G1 in
//! `examples/push_recovery.py` (`RmpTorque`), divided by its standing CoM
//! height taken as [`G1_REFERENCE_HEIGHT`] (m) and `omega0 = sqrt(g / l)`.
//!
//! rmp-core's [`Model`] keeps no collision geometry, so the sole polygons
//! are given by the caller ([`FootConfig::sole`]) or read from the URDF's
//! collision boxes and spheres ([`StepConfig::fill_soles_from_urdf`],
//! [`crate::sole`]); the joint limits belong to the torque loop, not to the
//! step planner.

use rmp_core::algorithm::{center_of_mass, forward_kinematics, frame_pose};
use rmp_core::{Model, Se3, Workspace};
use serde::{Deserialize, Serialize};

/// The G1 standing CoM height above its soles (m) that the defaults of
/// [`StepParams`] were divided by (approximate: the example's tuning ran
/// at the model's own height, about 0.7 m).
pub const G1_REFERENCE_HEIGHT: f64 = 0.70;

/// Standard gravity (m/s^2), the default of [`StepConfig::gravity`].
pub const STANDARD_GRAVITY: f64 = 9.81;

/// A sole polygon may have at most this many vertices (the planner's
/// buffers are fixed-size).
pub const MAX_SOLE_VERTICES: usize = 16;

/// One foot: its frame and its sole.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FootConfig {
    /// The foot frame's name in the model (its origin is the point the
    /// planner places; x forward, y left, z up when standing).
    pub frame: String,
    /// The sole's contact polygon in the foot frame's xy plane (m), convex,
    /// counter-clockwise or clockwise, 3 to [`MAX_SOLE_VERTICES`] vertices.
    /// Empty (or absent in TOML): read from the robot file's collision
    /// geometry by [`StepConfig::fill_soles_from_urdf`].
    #[serde(default)]
    pub sole: Vec<[f64; 2]>,
}

/// The dimensionless stepping parameters (see the module doc for the units:
/// `l` the leg length, `1/omega0` the LIPM time constant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StepParams {
    /// Hull scale (about its centroid) that the capture point must leave for
    /// the first step. 0.6: the step starts before the push has tipped the
    /// robot onto one sole (0.75 and 0.9 survived smaller pushes).
    pub first_trigger: f64,
    /// The same for a later step. 1.2: a step after a step only when the
    /// capture point is clearly outside the new support.
    pub next_trigger: f64,
    /// Time after a landing before another step may start (`1/omega0`):
    /// 0.1 s on the G1, the landed foot takes load first.
    pub dwell: f64,
    /// Sideways distance of the capture point from the CoM (`l`) beyond
    /// which the first step is a side step by the foot on its side: 5 cm.
    pub side_step: f64,
    /// Swing duration (`1/omega0`): 0.15 s (0.12 s stepped too short
    /// forward, 0.2 s landed late).
    pub swing_time: f64,
    /// Swing apex height above the straight line (`l`): 4 cm.
    pub swing_height: f64,
    /// How far the CoM is lowered below its standing height during a capture
    /// step's swing (`l`; a closing step keeps the height): 6 cm on the G1.
    /// The stance leg bends, so the swing leg reaches farther and the lower
    /// CoM (a larger `omega0`) is captured by a shorter step; the old
    /// MuJoCo loop survived 18 against 15.25 N s to the left with it.
    pub swing_drop: f64,
    /// Distance beyond the predicted touchdown capture point (`l`): 6 cm,
    /// the landed foot's CoP can then push the CoM back.
    pub step_margin: f64,
    /// Least lateral distance between the feet (`l`): 0.2 m, the legs do
    /// not collide and the feet never cross.
    pub min_width: f64,
    /// Largest lateral distance (`l`): 0.47 m, farther the stance ankle
    /// rolls past its limit.
    pub max_width: f64,
    /// Largest forward or backward reach from the stance foot (`l`): 0.35 m.
    pub max_reach: f64,
    /// Target depth below the floor (`l`): 1 cm, the foot lands firmly
    /// instead of hovering (0 landed late and fell).
    pub sink: f64,
    /// Weight of the angular momentum term in the capture point (1: the
    /// flywheel capture point of the planner's doc).
    pub spin_capture: f64,
    /// Lateral foot distance after a landing beyond which the other foot
    /// closes in (`l`): 0.45 m.
    pub close_width: f64,
    /// The closing step waits until the capture point is this near the
    /// landed foot sideways (`l`): 6 cm, else the CoM is still between the
    /// feet and the closing step leaves it on a far sole.
    pub close_reach: f64,
    /// Lateral distance the closing foot lands at (`l`): 0.24 m.
    pub close_to: f64,
    /// Largest fore-aft shift of a closing step (`l`): 4 cm, a diagonal
    /// closing swing crosses the stance leg.
    pub close_shift: f64,
    /// Downward speed after the swing's end until touchdown (`sqrt(g l)`):
    /// 0.2 m/s.
    pub touchdown_speed: f64,
    /// Fraction of the swing before which no touchdown is accepted (0.5:
    /// the lift-off's scuffs are not landings).
    pub min_swing_fraction: f64,
    /// Fraction of the swing up to which the target is re-planned every
    /// tick (0.5, not tuned: the example does not re-plan; later the leg is
    /// committed and a re-target would ask for large accelerations).
    pub replan_fraction: f64,
    /// Height of the sole above the floor under which a foot without a
    /// contact signal counts as touching (`l`): 5 mm.
    pub touchdown_height: f64,
    /// Downward speed under which such a foot counts as landed
    /// (`sqrt(g l)`): 0.05 m/s, the foot has stopped.
    pub touchdown_rest_speed: f64,
    /// Feedback rate of the swing path on the measured foot (`omega0`):
    /// 30 /s.
    pub swing_feedback: f64,
    /// Stiffness of the swing acceleration task (`omega0^2`): 1500 /s^2
    /// (400 /s^2 lagged 2.5 cm and landed late).
    pub swing_kp: f64,
    /// Damping of the swing acceleration task (`omega0`): 77 /s (about
    /// critical, `2 sqrt(kp)`).
    pub swing_kd: f64,
    /// Weight of the torque QP's CRB inertia rate task (see
    /// [`TorqueQp::set_inertia_target`](crate::TorqueQp::set_inertia_target)),
    /// relative to a CoM task of weight 1 per `(m/s^2)^2`, on `d^2 I_G/dt^2 /
    /// (M l)` (m/s^2: the acceleration of a point at radius `l`), so its SI
    /// weight is `inertia_weight / (M l)^2` per `(kg m^2/s^2)^2`.
    /// Default 0: off (not shown to help balance in the 1 kHz example; the
    /// CoM and `dk_G/dt` tasks already decide the motion).
    pub inertia_weight: f64,
    /// Stiffness of the inertia task (`omega0^2`): 25 /s^2, a 0.2 s time
    /// constant, slower than the posture's 100 /s^2.
    pub inertia_stiffness: f64,
    /// Damping of the inertia task (`omega0`): 10 /s (critical for 25).
    pub inertia_damping: f64,
}

impl Default for StepParams {
    fn default() -> Self {
        let l = G1_REFERENCE_HEIGHT;
        let omega = (STANDARD_GRAVITY / l).sqrt();
        let speed = (STANDARD_GRAVITY * l).sqrt();
        Self {
            first_trigger: 0.6,
            next_trigger: 1.2,
            dwell: 0.1 * omega,
            side_step: 0.05 / l,
            swing_time: 0.15 * omega,
            swing_height: 0.04 / l,
            swing_drop: 0.06 / l,
            step_margin: 0.06 / l,
            min_width: 0.2 / l,
            max_width: 0.47 / l,
            max_reach: 0.35 / l,
            sink: 0.01 / l,
            spin_capture: 1.0,
            close_width: 0.45 / l,
            close_reach: 0.06 / l,
            close_to: 0.24 / l,
            close_shift: 0.04 / l,
            touchdown_speed: 0.2 / speed,
            min_swing_fraction: 0.5,
            replan_fraction: 0.5,
            touchdown_height: 0.005 / l,
            touchdown_rest_speed: 0.05 / speed,
            swing_feedback: 30.0 / omega,
            swing_kp: 1500.0 / (omega * omega),
            swing_kd: 77.0 / omega,
            inertia_weight: 0.0,
            inertia_stiffness: 25.0 / (omega * omega),
            inertia_damping: 10.0 / omega,
        }
    }
}

/// The whole stepping configuration: the robot's feet, mass and leg length,
/// gravity and the dimensionless parameters. Serialisable (TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepConfig {
    /// The left foot (index 0; the robot faces its feet's +x).
    pub left: FootConfig,
    /// The right foot (index 1).
    pub right: FootConfig,
    /// The robot's total mass `M` (kg).
    pub mass: f64,
    /// The leg length `l` (m): the standing CoM height above the soles.
    pub leg_length: f64,
    /// Gravity `g` (m/s^2).
    #[serde(default = "standard_gravity")]
    pub gravity: f64,
    /// The dimensionless parameters.
    #[serde(default)]
    pub params: StepParams,
}

fn standard_gravity() -> f64 {
    STANDARD_GRAVITY
}

/// The stepping parameters in SI units (from [`StepConfig::resolve`]); each
/// field is the [`StepParams`] field of the same name times its unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLimits {
    /// `omega0 = sqrt(g / l)` (1/s).
    pub omega0: f64,
    /// `M` (kg).
    pub mass: f64,
    /// `l` (m).
    pub leg_length: f64,
    /// [`StepParams::first_trigger`] in SI (dimensionless).
    pub first_trigger: f64,
    /// [`StepParams::next_trigger`] in SI (dimensionless).
    pub next_trigger: f64,
    /// [`StepParams::dwell`] in SI (s).
    pub dwell: f64,
    /// [`StepParams::side_step`] in SI (m).
    pub side_step: f64,
    /// [`StepParams::swing_time`] in SI (s).
    pub swing_time: f64,
    /// [`StepParams::swing_height`] in SI (m).
    pub swing_height: f64,
    /// [`StepParams::swing_drop`] in SI (m).
    pub swing_drop: f64,
    /// [`StepParams::step_margin`] in SI (m).
    pub step_margin: f64,
    /// [`StepParams::min_width`] in SI (m).
    pub min_width: f64,
    /// [`StepParams::max_width`] in SI (m).
    pub max_width: f64,
    /// [`StepParams::max_reach`] in SI (m).
    pub max_reach: f64,
    /// [`StepParams::sink`] in SI (m).
    pub sink: f64,
    /// [`StepParams::spin_capture`] in SI (dimensionless).
    pub spin_capture: f64,
    /// [`StepParams::close_width`] in SI (m).
    pub close_width: f64,
    /// [`StepParams::close_reach`] in SI (m).
    pub close_reach: f64,
    /// [`StepParams::close_to`] in SI (m).
    pub close_to: f64,
    /// [`StepParams::close_shift`] in SI (m).
    pub close_shift: f64,
    /// [`StepParams::touchdown_speed`] in SI (m/s).
    pub touchdown_speed: f64,
    /// [`StepParams::min_swing_fraction`] in SI (dimensionless).
    pub min_swing_fraction: f64,
    /// [`StepParams::replan_fraction`] in SI (dimensionless).
    pub replan_fraction: f64,
    /// [`StepParams::touchdown_height`] in SI (m).
    pub touchdown_height: f64,
    /// [`StepParams::touchdown_rest_speed`] in SI (m/s).
    pub touchdown_rest_speed: f64,
    /// [`StepParams::swing_feedback`] in SI (1/s).
    pub swing_feedback: f64,
    /// [`StepParams::swing_kp`] in SI (1/s^2).
    pub swing_kp: f64,
    /// [`StepParams::swing_kd`] in SI (1/s).
    pub swing_kd: f64,
    /// [`StepParams::inertia_weight`] in SI (per `(kg m^2/s^2)^2`).
    pub inertia_weight: f64,
    /// [`StepParams::inertia_stiffness`] in SI (1/s^2).
    pub inertia_stiffness: f64,
    /// [`StepParams::inertia_damping`] in SI (1/s).
    pub inertia_damping: f64,
}

/// Why a stepping configuration is not usable; each names the parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The TOML text does not parse or does not have the expected fields.
    #[error("stepping configuration: {0}")]
    Parse(String),
    /// A foot frame that the model does not have.
    #[error("foot frame `{0}` is not in the model")]
    MissingFrame(String),
    /// A parameter is NaN or infinite.
    #[error("`{0}` is not finite")]
    NotFinite(String),
    /// A parameter that must be positive (or non-negative) is not.
    #[error("`{name}` must be {bound}, got {value}")]
    OutOfRange {
        /// The parameter.
        name: String,
        /// What it must be.
        bound: &'static str,
        /// What it is.
        value: f64,
    },
    /// Two parameters contradict each other (e.g. `min_width > max_width`).
    #[error("`{0}`: {1}")]
    Inconsistent(String, &'static str),
    /// A sole polygon with too few or too many vertices, zero area, or a
    /// repeated vertex.
    #[error("sole of `{0}` is degenerate: {1}")]
    DegenerateSole(String, &'static str),
    /// A sole polygon that is not convex.
    #[error("sole of `{0}` is not convex")]
    NonConvexSole(String),
    /// No sole polygon given and none to read from the robot file's
    /// collision geometry (the frame, why).
    #[error("no sole for `{0}` in the robot file: {1}")]
    NoSoleGeometry(String, String),
}

impl StepConfig {
    /// A configuration for `model` standing at `q` (base pose `base`): the
    /// mass from the model, the leg length the CoM's height above the lower
    /// foot frame, the feet checked to exist; then validated.
    pub fn from_model(
        model: &Model,
        q: &[f64],
        base: &Se3,
        left: FootConfig,
        right: FootConfig,
        params: StepParams,
    ) -> Result<Self, ConfigError> {
        let mut frames = [0; 2];
        for (slot, foot) in frames.iter_mut().zip([&left, &right]) {
            *slot = model
                .frame_id(&foot.frame)
                .map_err(|_| ConfigError::MissingFrame(foot.frame.clone()))?;
        }
        let mut ws = Workspace::new(model);
        let com = center_of_mass(model, &mut ws, q, base).map_err(|e| ConfigError::Parse(e.to_string()))?;
        forward_kinematics(model, &mut ws, q, base).map_err(|e| ConfigError::Parse(e.to_string()))?;
        let floor = frames
            .iter()
            .map(|&f| frame_pose(model, &ws, f).translation.z)
            .fold(f64::INFINITY, f64::min);
        let config = Self {
            left,
            right,
            mass: model.total_mass(),
            leg_length: com.z - floor,
            gravity: STANDARD_GRAVITY,
            params,
        };
        config.resolve()?;
        Ok(config)
    }

    /// Reads and validates a TOML configuration.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let config: Self = toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        config.resolve()?;
        Ok(config)
    }

    /// Reads a TOML configuration, fills the feet without a `sole` from the
    /// URDF text `urdf` of `model` ([`StepConfig::fill_soles_from_urdf`]),
    /// and validates it.
    pub fn from_toml_with_urdf(text: &str, model: &Model, urdf: &str) -> Result<Self, ConfigError> {
        let mut config: Self = toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        config.fill_soles_from_urdf(urdf, model)?;
        Ok(config)
    }

    /// Fills each foot whose `sole` is empty with the polygon of its
    /// collision geometry in the URDF text `urdf` of `model`
    /// ([`sole_from_urdf`](crate::sole::sole_from_urdf)), then validates.
    pub fn fill_soles_from_urdf(&mut self, urdf: &str, model: &Model) -> Result<(), ConfigError> {
        for foot in [&mut self.left, &mut self.right] {
            if foot.sole.is_empty() {
                foot.sole = crate::sole::sole_from_urdf(urdf, model, &foot.frame)?;
            }
        }
        self.resolve().map(|_| ())
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> Result<String, ConfigError> {
        toml::to_string(self).map_err(|e| ConfigError::Parse(e.to_string()))
    }

    /// Checks that the frames of `model` include both feet.
    pub fn check_frames(&self, model: &Model) -> Result<(), ConfigError> {
        for foot in [&self.left, &self.right] {
            model
                .frame_id(&foot.frame)
                .map_err(|_| ConfigError::MissingFrame(foot.frame.clone()))?;
        }
        Ok(())
    }

    /// Validates the configuration and converts it to SI units.
    pub fn resolve(&self) -> Result<StepLimits, ConfigError> {
        for foot in [&self.left, &self.right] {
            check_sole(foot)?;
        }
        positive("mass", self.mass)?;
        positive("leg_length", self.leg_length)?;
        positive("gravity", self.gravity)?;
        let p = &self.params;
        for (name, value) in [
            ("first_trigger", p.first_trigger),
            ("next_trigger", p.next_trigger),
            ("swing_time", p.swing_time),
            ("max_width", p.max_width),
            ("close_to", p.close_to),
        ] {
            positive(name, value)?;
        }
        for (name, value) in [
            ("dwell", p.dwell),
            ("side_step", p.side_step),
            ("swing_height", p.swing_height),
            ("swing_drop", p.swing_drop),
            ("step_margin", p.step_margin),
            ("min_width", p.min_width),
            ("max_reach", p.max_reach),
            ("sink", p.sink),
            ("spin_capture", p.spin_capture),
            ("close_width", p.close_width),
            ("close_reach", p.close_reach),
            ("close_shift", p.close_shift),
            ("touchdown_speed", p.touchdown_speed),
            ("min_swing_fraction", p.min_swing_fraction),
            ("replan_fraction", p.replan_fraction),
            ("touchdown_height", p.touchdown_height),
            ("touchdown_rest_speed", p.touchdown_rest_speed),
            ("swing_feedback", p.swing_feedback),
            ("swing_kp", p.swing_kp),
            ("swing_kd", p.swing_kd),
            ("inertia_weight", p.inertia_weight),
            ("inertia_stiffness", p.inertia_stiffness),
            ("inertia_damping", p.inertia_damping),
        ] {
            non_negative(name, value)?;
        }
        if p.min_width > p.max_width {
            return Err(ConfigError::Inconsistent("min_width".into(), "larger than max_width"));
        }
        for (name, value) in [
            ("min_swing_fraction", p.min_swing_fraction),
            ("replan_fraction", p.replan_fraction),
        ] {
            if value > 1.0 {
                return Err(ConfigError::OutOfRange {
                    name: name.into(),
                    bound: "at most 1",
                    value,
                });
            }
        }
        let l = self.leg_length;
        let omega0 = (self.gravity / l).sqrt();
        let speed = (self.gravity * l).sqrt();
        Ok(StepLimits {
            omega0,
            mass: self.mass,
            leg_length: l,
            first_trigger: p.first_trigger,
            next_trigger: p.next_trigger,
            dwell: p.dwell / omega0,
            side_step: p.side_step * l,
            swing_time: p.swing_time / omega0,
            swing_height: p.swing_height * l,
            swing_drop: p.swing_drop * l,
            step_margin: p.step_margin * l,
            min_width: p.min_width * l,
            max_width: p.max_width * l,
            max_reach: p.max_reach * l,
            sink: p.sink * l,
            spin_capture: p.spin_capture,
            close_width: p.close_width * l,
            close_reach: p.close_reach * l,
            close_to: p.close_to * l,
            close_shift: p.close_shift * l,
            touchdown_speed: p.touchdown_speed * speed,
            min_swing_fraction: p.min_swing_fraction,
            replan_fraction: p.replan_fraction,
            touchdown_height: p.touchdown_height * l,
            touchdown_rest_speed: p.touchdown_rest_speed * speed,
            swing_feedback: p.swing_feedback * omega0,
            swing_kp: p.swing_kp * omega0 * omega0,
            swing_kd: p.swing_kd * omega0,
            inertia_weight: p.inertia_weight / (self.mass * l).powi(2),
            inertia_stiffness: p.inertia_stiffness * omega0 * omega0,
            inertia_damping: p.inertia_damping * omega0,
        })
    }
}

fn finite(name: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::NotFinite(name.into()))
    }
}

pub(crate) fn positive(name: &str, value: f64) -> Result<(), ConfigError> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            name: name.into(),
            bound: "positive",
            value,
        })
    }
}

pub(crate) fn non_negative(name: &str, value: f64) -> Result<(), ConfigError> {
    finite(name, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            name: name.into(),
            bound: "non-negative",
            value,
        })
    }
}

/// A sole polygon is finite, has 3 to [`MAX_SOLE_VERTICES`] distinct
/// vertices, a positive area, and turns the same way at every vertex.
fn check_sole(foot: &FootConfig) -> Result<(), ConfigError> {
    let name = &foot.frame;
    let sole = &foot.sole;
    if sole.iter().flatten().any(|v| !v.is_finite()) {
        return Err(ConfigError::NotFinite(format!("{name}.sole")));
    }
    if sole.len() < 3 {
        return Err(ConfigError::DegenerateSole(name.clone(), "fewer than 3 vertices"));
    }
    if sole.len() > MAX_SOLE_VERTICES {
        return Err(ConfigError::DegenerateSole(
            name.clone(),
            "more than MAX_SOLE_VERTICES vertices",
        ));
    }
    let n = sole.len();
    let extent = sole
        .iter()
        .flatten()
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let tolerance = 1e-12 * extent * extent;
    let mut area2 = 0.0;
    let mut sign = 0.0;
    for i in 0..n {
        let (a, b, c) = (sole[i], sole[(i + 1) % n], sole[(i + 2) % n]);
        if a == b {
            return Err(ConfigError::DegenerateSole(name.clone(), "a repeated vertex"));
        }
        area2 += a[0] * b[1] - b[0] * a[1];
        let turn = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if turn.abs() <= tolerance {
            continue;
        }
        if sign != 0.0 && turn.signum() != sign {
            return Err(ConfigError::NonConvexSole(name.clone()));
        }
        sign = turn.signum();
    }
    if area2.abs() <= tolerance {
        return Err(ConfigError::DegenerateSole(name.clone(), "zero area"));
    }
    // Same turn everywhere but winding twice (a star) is not convex either.
    let mut angle = 0.0;
    for i in 0..n {
        let (a, b, c) = (sole[i], sole[(i + 1) % n], sole[(i + 2) % n]);
        let (u, w) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
        angle += (u[0] * w[1] - u[1] * w[0]).atan2(u[0] * w[0] + u[1] * w[1]);
    }
    if angle.abs() > 2.0 * std::f64::consts::PI + 1e-6 {
        return Err(ConfigError::NonConvexSole(name.clone()));
    }
    Ok(())
}
