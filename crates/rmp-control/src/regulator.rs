//! [`BalanceRegulator`]: the desired RMP motion for balance.
//!
//! From the measured CoM `c`, its velocity `cd`, the centroidal angular
//! momentum `k_G` and the support points (the contact frames' origins, or
//! points fixed in frames given by [`BalanceRegulator::set_support_points`],
//! e.g. a sole's corners), with the pendulum frequency `omega0 = sqrt(g / z)`
//! (`z` the CoM height over the support points' mean height):
//!
//! ```text
//! xi   = c + cd / omega0                       instantaneous capture point (x, y)
//! xi*  = support centre + nominal CoM offset   target (the support points' mean; offset at the first call)
//! p    = xi + (k_xi / omega0) (xi - xi*)       CoP that drives xi -> xi* at rate k_xi
//! p_c  = p clamped to the support box          (support points' bounding box grown by cop_margin)
//! cmp  = p_c + h_s (p - p_c)                   centroidal moment pivot (h_s: hip strategy)
//! cdd  = omega0^2 (c - cmp)                    horizontal CoM acceleration (LIPM with CMP)
//! kd*  = M g [p_c,y - cmp_y, cmp_x - p_c,x, 0] the moment that puts the CMP there
//! cdd_z = K_z (z_nom - z) - D_z cd_z           height hold
//! ```
//!
//! The commands are one `horizon` (the controller tick) ahead:
//! `com_velocity = cd + horizon cdd`, `angular_momentum = k_G + horizon
//! (kd* - D_k k_G)`; the level-3 target is the CRB inertia at the first call.
//! On the kinematic model (each command realized) the horizontal CoM obeys
//! `(s + omega0)(s + k_xi) = 0` while the CoP is inside the support: it
//! returns to `xi*` without overshoot.

use nalgebra::{Dim, Dyn, Matrix, Matrix3, RawStorage, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::motion::{DesiredMotion, MAX_FRAME_MOTIONS};
use rmp_core::algorithm::{
    center_of_mass_from_kinematics, centroidal_momentum_matrix_from_kinematics, com_jacobian_from_kinematics,
    crb_inertia_from_kinematics, forward_kinematics, frame_pose, InertiaFrame,
};
use rmp_core::validate::{check_finite, check_vector};
use rmp_core::{Model, Result, RmpError, Se3, Twist, Workspace};

/// Gains of a [`BalanceRegulator`], with their units (TOML: every field
/// optional, the defaults below).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegulatorGains {
    /// `k_xi` (1/s): rate at which the capture point returns to its target. Default 3.
    pub capture_point_gain: f64,
    /// `K_z` (1/s^2): CoM height stiffness. Default 100.
    pub height_stiffness: f64,
    /// `D_z` (1/s): CoM height damping. Default 20.
    pub height_damping: f64,
    /// `D_k` (1/s): damping of the centroidal angular momentum toward 0. Default 5.
    pub angular_momentum_damping: f64,
    /// `h_s` (dimensionless, 0 to 1): the share of the CoP beyond the support
    /// that angular momentum makes up (the hip strategy); 0: none. Default 1.
    pub hip_strategy: f64,
    /// How far (m) the CoP may go beyond the bounding box of the support
    /// points (with the contact frames' origins, about half a foot's width;
    /// 0 with a sole's corners). Default 0.05.
    pub cop_margin: f64,
    /// `g` (m/s^2). Default 9.81.
    pub gravity: f64,
    /// How far ahead (s) the commands are: the controller tick. Default 0.002.
    pub horizon: f64,
}

impl Default for RegulatorGains {
    fn default() -> Self {
        Self {
            capture_point_gain: 3.0,
            height_stiffness: 100.0,
            height_damping: 20.0,
            angular_momentum_damping: 5.0,
            hip_strategy: 1.0,
            cop_margin: 0.05,
            gravity: 9.81,
            horizon: 0.002,
        }
    }
}

/// The nominal state, from the first call.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Nominal {
    /// CoM height over the mean contact height (m).
    height: f64,
    /// CoM offset from the support centre (m, x and y).
    offset: Vector2<f64>,
    /// Centroidal rotational CRB inertia (kg m^2).
    inertia: Matrix3<f64>,
}

/// Makes a [`DesiredMotion`] for balance from the measured state (see the module docs).
///
/// # Example
/// ```
/// use rmp_control::{BalanceRegulator, RegulatorGains};
/// use rmp_core::{Model, Se3, Twist};
/// let model = Model::humanoid();
/// let feet = [model.frame_id("left_sole")?, model.frame_id("right_sole")?];
/// let mut regulator = BalanceRegulator::new(&model, &feet, RegulatorGains::default())?;
/// let (q, qd) = (vec![0.0; model.nq()], vec![0.0; model.nq()]);
/// let base = Se3::identity();
/// // At rest, where it started: nothing to do.
/// let desired = regulator.desired(&q, &base, &qd, &Twist::zeros())?;
/// assert!(desired.com_velocity.norm() < 1e-12);
/// // Pushed forward at 0.3 m/s: it asks the CoM to slow down.
/// let push = Twist::new(0.0, 0.0, 0.0, 0.3, 0.0, 0.0);
/// let desired = regulator.desired(&q, &base, &qd, &push)?;
/// assert!(desired.com_velocity.x < 0.3);
/// # Ok::<(), rmp_core::RmpError>(())
/// ```
#[derive(Debug, Clone)]
pub struct BalanceRegulator {
    model: Model,
    ws: Workspace,
    /// Support points: (frame, position in that frame).
    support: Vec<(usize, Vector3<f64>)>,
    gains: RegulatorGains,
    nominal: Option<Nominal>,
    /// How far below its nominal height the CoM is held (m).
    height_drop: f64,
    capture_point: Vector3<f64>,
    desired: DesiredMotion,
}

impl BalanceRegulator {
    /// A regulator for `model` standing on the frames `contacts` (indices of
    /// [`Model::frames`], at least one).
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for no contacts or bad gains (negative,
    /// not finite; `gravity` and `horizon` must be positive, `hip_strategy`
    /// within 0 and 1) and for a robot with ball joints; [`RmpError::UnknownFrame`].
    pub fn new(model: &Model, contacts: &[usize], gains: RegulatorGains) -> Result<Self> {
        let bad = |m: String| Err(RmpError::InvalidInput(m));
        crate::check_one_velocity_per_coordinate(model)?;
        if contacts.is_empty() {
            return bad("the balance regulator needs at least one contact".into());
        }
        if let Some(&c) = contacts.iter().find(|&&c| c >= model.frames().len()) {
            return Err(RmpError::UnknownFrame(format!("#{c}")));
        }
        let g = &gains;
        for (name, value) in [
            ("capture_point_gain", g.capture_point_gain),
            ("height_stiffness", g.height_stiffness),
            ("height_damping", g.height_damping),
            ("angular_momentum_damping", g.angular_momentum_damping),
            ("hip_strategy", g.hip_strategy),
            ("cop_margin", g.cop_margin),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return bad(format!("{name} must be finite and >= 0, got {value}"));
            }
        }
        if g.hip_strategy > 1.0 {
            return bad(format!("hip_strategy must be within 0 and 1, got {}", g.hip_strategy));
        }
        for (name, value) in [("gravity", g.gravity), ("horizon", g.horizon)] {
            if !(value.is_finite() && value > 0.0) {
                return bad(format!("{name} must be positive and finite, got {value}"));
            }
        }
        if model.total_mass() <= 0.0 {
            return bad("the balance regulator needs a robot with mass".into());
        }
        Ok(Self {
            model: model.clone(),
            ws: Workspace::new(model),
            support: contacts.iter().map(|&c| (c, Vector3::zeros())).collect(),
            gains,
            nominal: None,
            height_drop: 0.0,
            capture_point: Vector3::zeros(),
            desired: DesiredMotion::at_rest(Vector3::zeros()),
        })
    }

    /// Replaces the support points (by default the contact frames' origins)
    /// by `points`: each a frame (index of [`Model::frames`]) and a point in
    /// that frame (m), e.g. the corners of each sole in its foot's frame, or
    /// the stance foot's alone during a step. The nominal state is kept (the
    /// CoM target is then the new points' mean plus the nominal offset);
    /// [`BalanceRegulator::reset`] records it anew.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for no points or a non-finite one;
    /// [`RmpError::UnknownFrame`].
    pub fn set_support_points(&mut self, points: &[(usize, Vector3<f64>)]) -> Result<()> {
        if points.is_empty() {
            return Err(RmpError::InvalidInput(
                "the balance regulator needs at least one support point".into(),
            ));
        }
        for (k, (f, p)) in points.iter().enumerate() {
            if *f >= self.model.frames().len() {
                return Err(RmpError::UnknownFrame(format!("#{f}")));
            }
            if !p.iter().all(|x| x.is_finite()) {
                // The name is formatted only for the error: a step's support change allocates nothing.
                check_finite(&format!("support point {k}"), p.as_slice())?;
            }
        }
        self.support.clear();
        self.support.extend_from_slice(points);
        Ok(())
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The gains.
    pub fn gains(&self) -> &RegulatorGains {
        &self.gains
    }

    /// Forgets the nominal state: the next call records it anew.
    pub fn reset(&mut self) {
        self.nominal = None;
    }

    /// Holds the CoM `drop` (m, `>= 0`) below its nominal height from the
    /// next call on (0: the nominal height), as a capture step's swing asks
    /// ([`crate::config::StepParams::swing_drop`]).
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for a negative or non-finite `drop`.
    pub fn set_height_drop(&mut self, drop: f64) -> Result<()> {
        if !(drop.is_finite() && drop >= 0.0) {
            return Err(RmpError::InvalidInput(format!(
                "the CoM height drop must be finite and >= 0 m, got {drop}"
            )));
        }
        self.height_drop = drop;
        Ok(())
    }

    /// The capture point of the last call (m, world; at the support points' mean height).
    pub fn capture_point(&self) -> Vector3<f64> {
        self.capture_point
    }

    /// The desired motion at the measured state. The first call (or the first
    /// after [`BalanceRegulator::reset`]) records the nominal CoM height, CoM
    /// offset from the support centre and CRB inertia.
    ///
    /// # Errors
    /// As [`forward_kinematics`]; [`RmpError::Shape`] / [`RmpError::InvalidInput`]
    /// for `qd`, `base_twist`; [`RmpError::Undefined`] when the CoM is not
    /// above the contacts.
    pub fn desired(&mut self, q: &[f64], base: &Se3, qd: &[f64], base_twist: &Twist) -> Result<&DesiredMotion> {
        let model = &self.model;
        forward_kinematics(model, &mut self.ws, q, base)?;
        check_vector("qd", qd, model.nq())?;
        check_finite("base_twist", base_twist.as_slice())?;
        let floating = model.is_floating();
        let c = center_of_mass_from_kinematics(model, &self.ws)?;
        let inertia = crb_inertia_from_kinematics(model, &self.ws, InertiaFrame::Centroidal)?.rotational;
        let jcom = com_jacobian_from_kinematics(model, &mut self.ws)?;
        let cd = Vector3::from_fn(|r, _| row_times_velocity(jcom, r, floating, base_twist, qd));
        let ag = centroidal_momentum_matrix_from_kinematics(model, &mut self.ws)?;
        let k = Vector3::from_fn(|r, _| row_times_velocity(ag, r, floating, base_twist, qd));

        let (mut lo, mut hi) = (Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY));
        let (mut centre, mut ground) = (Vector2::zeros(), 0.0);
        for (f, local) in &self.support {
            let p = frame_pose(model, &self.ws, *f).transform_point(local);
            let xy = p.xy();
            lo = lo.inf(&xy);
            hi = hi.sup(&xy);
            centre += xy;
            ground += p.z;
        }
        let count = self.support.len() as f64;
        centre /= count;
        ground /= count;
        let z = c.z - ground;
        if z <= 0.0 {
            return Err(RmpError::Undefined(format!(
                "the CoM is {:.3} m above the support points' mean height: no pendulum to balance",
                z
            )));
        }
        let nominal = *self.nominal.get_or_insert(Nominal {
            height: z,
            offset: c.xy() - centre,
            inertia,
        });

        let g = &self.gains;
        let omega = (g.gravity / z).sqrt();
        let xi = c.xy() + cd.xy() / omega;
        let target = centre + nominal.offset;
        let p = xi + (xi - target) * (g.capture_point_gain / omega);
        let margin = Vector2::repeat(g.cop_margin);
        let p_c = p.sup(&(lo - margin)).inf(&(hi + margin));
        let cmp = p_c + (p - p_c) * g.hip_strategy;
        let cdd = (c.xy() - cmp) * (omega * omega);
        let weight = model.total_mass() * g.gravity;
        let kd = Vector3::new(weight * (p_c.y - cmp.y), weight * (cmp.x - p_c.x), 0.0);
        let height = nominal.height - self.height_drop;
        let cdd_z = g.height_stiffness * (height - z) - g.height_damping * cd.z;

        let h = g.horizon;
        self.capture_point = Vector3::new(xi.x, xi.y, ground);
        self.desired = DesiredMotion {
            com: Vector3::new(target.x, target.y, ground + height),
            com_velocity: cd + Vector3::new(cdd.x, cdd.y, cdd_z) * h,
            angular_momentum: k + (kd - k * g.angular_momentum_damping) * h,
            crb_inertia: Some(nominal.inertia),
            frame_motions: [None; MAX_FRAME_MOTIONS],
        };
        Ok(&self.desired)
    }
}

/// Row `r` of a `(6 + n)`-column Jacobian times `[v0; qd]` (`v0` only with a floating base).
fn row_times_velocity<R: Dim, S: RawStorage<f64, R, Dyn>>(
    m: &Matrix<f64, R, Dyn, S>,
    r: usize,
    floating: bool,
    v0: &Twist,
    qd: &[f64],
) -> f64 {
    let base: f64 = if floating {
        (0..6).map(|j| m[(r, j)] * v0[j]).sum()
    } else {
        0.0
    };
    base + qd.iter().enumerate().map(|(j, v)| m[(r, 6 + j)] * v).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pushed forward at `v` with `k_xi = 0`, `h_s = 0`: `p = xi`, clamped to the support box, and
    /// `com_velocity.x = v + h omega0^2 (c_x - p_c,x)`, with `omega0` from the support points' height.
    #[test]
    fn support_points_set_the_cop_clamp_and_the_ground() {
        let model = Model::humanoid();
        let soles = [
            model.frame_id("left_sole").unwrap(),
            model.frame_id("right_sole").unwrap(),
        ];
        let gains = RegulatorGains {
            capture_point_gain: 0.0,
            hip_strategy: 0.0,
            cop_margin: 0.0,
            ..RegulatorGains::default()
        };
        let (q, qd, base) = (vec![0.0; model.nq()], vec![0.0; model.nq()], Se3::identity());
        let mut ws = Workspace::new(&model);
        forward_kinematics(&model, &mut ws, &q, &base).unwrap();
        let c = center_of_mass_from_kinematics(&model, &ws).unwrap();
        let [l, r] = soles.map(|f| frame_pose(&model, &ws, f).translation);
        let (sole_x, sole_z) = (l.x.max(r.x), 0.5 * (l.z + r.z));
        let (v, h, g) = (0.3, gains.horizon, gains.gravity);
        let push = Twist::new(0.0, 0.0, 0.0, v, 0.0, 0.0);

        // The soles' origins: the capture point is ahead of them, the CoP held at the front one.
        let mut reg = BalanceRegulator::new(&model, &soles, gains.clone()).unwrap();
        reg.desired(&q, &base, &qd, &Twist::zeros()).unwrap();
        let omega2 = g / (c.z - sole_z);
        let want = v + h * omega2 * (c.x - sole_x);
        assert!((reg.desired(&q, &base, &qd, &push).unwrap().com_velocity.x - want).abs() < 1e-12);

        // Corners 1 m ahead of and behind each sole, 0.1 m below: the capture point is inside.
        let corners: Vec<_> = soles
            .iter()
            .flat_map(|&f| [-1.0, 1.0].map(|dx| (f, Vector3::new(dx, 0.0, -0.1))))
            .collect();
        reg.set_support_points(&corners).unwrap();
        reg.desired(&q, &base, &qd, &Twist::zeros()).unwrap();
        let omega = (g / (c.z - sole_z + 0.1)).sqrt();
        let xi = c.x + v / omega;
        let want = v + h * omega * omega * (c.x - xi);
        assert!((reg.desired(&q, &base, &qd, &push).unwrap().com_velocity.x - want).abs() < 1e-12);
        assert!((reg.capture_point().x - xi).abs() < 1e-12);
        assert!((reg.capture_point().z - (sole_z - 0.1)).abs() < 1e-12);

        assert!(matches!(reg.set_support_points(&[]), Err(RmpError::InvalidInput(_))));
        let far = model.frames().len();
        assert!(matches!(
            reg.set_support_points(&[(far, Vector3::zeros())]),
            Err(RmpError::UnknownFrame(_))
        ));
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            reg.set_support_points(&[(soles[0], nan)]),
            Err(RmpError::InvalidInput(_))
        ));
    }
}
