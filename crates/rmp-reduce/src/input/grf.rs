//! Force plates: an OpenSim external-loads table (`.mot`) to the total
//! measured ground reaction and its center of pressure.
//!
//! Each plate is a column prefix `P` (empty, `1_`, `l_`, ...) with the force
//! `Pground_force_vx/vy/vz` (N), its point of application
//! `Pground_force_px/py/pz` (m) and, if present, a free torque
//! `Pground_torque_x/y/z` (N m), all in the ground frame, as OpenSim's
//! `ExternalForce` reads them. The plates' wrench about the origin is
//! `F = sum F_i`, `M = sum (p_i x F_i + tau_i)`.
//!
//! The measured CoP is the point of the ground plane `n . x = h` (the plane
//! of the kinematic CoP, `n` opposite gravity) where the moment of the
//! reaction has no component in the plane:
//! `r_P = o + n x M_o / (n . F)` with `o = h n` and `M_o = M - o x F`.

use nalgebra::{Matrix3, Vector3};

use crate::error::{ReduceError, Result};
use crate::input::motion::MotionTable;

/// Below this normal force (N) the plates carry no one: no measured CoP.
pub const MIN_NORMAL_FORCE: f64 = 20.0;

/// The measured ground reaction at one instant, about the ground origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundWrench {
    /// Total force `F` (N).
    pub force: Vector3<f64>,
    /// Total moment about the origin `M` (N m).
    pub moment: Vector3<f64>,
}

impl GroundWrench {
    /// The same wrench in a frame rotated by `r` (`r` maps this frame's
    /// coordinates to the new frame's; the origin is shared).
    pub fn rotated(&self, r: &Matrix3<f64>) -> Self {
        Self {
            force: r * self.force,
            moment: r * self.moment,
        }
    }

    /// The CoP on the plane `n . x = h` (`n` a unit normal), `None` when the
    /// normal force `n . F` is below [`MIN_NORMAL_FORCE`].
    pub fn center_of_pressure(&self, n: &Vector3<f64>, h: f64) -> Option<Vector3<f64>> {
        let fn_ = n.dot(&self.force);
        if fn_.is_nan() || fn_ < MIN_NORMAL_FORCE {
            return None;
        }
        let o = n * h;
        let m_o = self.moment - o.cross(&self.force);
        Some(o + n.cross(&m_o) / fn_)
    }
}

/// One plate's columns.
#[derive(Debug, Clone)]
struct Plate {
    force: [usize; 3],
    point: [usize; 3],
    torque: Option<[usize; 3]>,
}

/// Every plate's wrench summed, at each row of the table.
#[derive(Debug, Clone)]
pub struct ForcePlates {
    /// The file, as messages name it.
    pub shown: String,
    /// The plates' prefixes, in column order (`""`, `"1_"`, ...).
    pub prefixes: Vec<String>,
    times: Vec<f64>,
    wrenches: Vec<GroundWrench>,
}

impl ForcePlates {
    /// The plates of an external-loads table.
    ///
    /// # Errors
    /// [`ReduceError::MalformedLog`] (naming the file and the column line)
    /// when it has no `ground_force_vx` column, or a plate lacks one of its
    /// force or point columns.
    pub fn from_table(table: &MotionTable) -> Result<Self> {
        let bad = |msg: String| ReduceError::MalformedLog(format!("{}:{}: {msg}", table.shown, table.names_line));
        let mut plates = Vec::new();
        let mut prefixes = Vec::new();
        for c in &table.columns {
            let Some(prefix) = c.strip_suffix("ground_force_vx") else {
                continue;
            };
            let find = |name: String| {
                table
                    .column(&name)
                    .ok_or_else(|| bad(format!("plate '{prefix}': no column {name}")))
            };
            let three = |stem: &str| -> Result<[usize; 3]> {
                Ok([
                    find(format!("{prefix}{stem}x"))?,
                    find(format!("{prefix}{stem}y"))?,
                    find(format!("{prefix}{stem}z"))?,
                ])
            };
            let force = three("ground_force_v")?;
            let point = three("ground_force_p")?;
            let has_torque = table.column(&format!("{prefix}ground_torque_x")).is_some();
            let torque = if has_torque {
                Some(three("ground_torque_")?)
            } else {
                None
            };
            plates.push(Plate { force, point, torque });
            prefixes.push(prefix.to_string());
        }
        if plates.is_empty() {
            return Err(bad(
                "no force plate: no column ground_force_vx (or P_ground_force_vx for a plate P)".into(),
            ));
        }
        let wrenches = (0..table.len())
            .map(|i| {
                let row = table.row(i);
                let v = |c: [usize; 3]| Vector3::new(row[c[0]], row[c[1]], row[c[2]]);
                let mut w = GroundWrench {
                    force: Vector3::zeros(),
                    moment: Vector3::zeros(),
                };
                for p in &plates {
                    let f = v(p.force);
                    w.force += f;
                    w.moment += v(p.point).cross(&f) + p.torque.map_or_else(Vector3::zeros, v);
                }
                w
            })
            .collect();
        Ok(Self {
            shown: table.shown.clone(),
            prefixes,
            times: table.times.clone(),
            wrenches,
        })
    }

    /// The wrench at time `t` (s), linear between rows; `None` outside the
    /// table's time span.
    pub fn at(&self, t: f64) -> Option<GroundWrench> {
        let (first, last) = (*self.times.first()?, *self.times.last()?);
        if !(first..=last).contains(&t) {
            return None;
        }
        let k = self.times.partition_point(|&x| x <= t);
        if k >= self.times.len() {
            return self.wrenches.last().copied();
        }
        let (t0, t1) = (self.times[k - 1], self.times[k]);
        let s = (t - t0) / (t1 - t0);
        let (a, b) = (&self.wrenches[k - 1], &self.wrenches[k]);
        Some(GroundWrench {
            force: a.force + (b.force - a.force) * s,
            moment: a.moment + (b.moment - a.moment) * s,
        })
    }

    /// The time span (s).
    pub fn span(&self) -> (f64, f64) {
        (self.times[0], self.times[self.times.len() - 1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> MotionTable {
        MotionTable::parse(text, "grf.mot").unwrap()
    }

    /// Two plates with vertical forces at points on the floor and no torque:
    /// the CoP is the force-weighted mean of the points (an independent
    /// closed form), and the total force the sum.
    #[test]
    fn two_plates_cop_is_the_weighted_mean_of_their_points() {
        let t = table(
            "nColumns=13\nendheader\ntime ground_force_vx ground_force_vy ground_force_vz ground_force_px ground_force_py ground_force_pz \
             l_ground_force_vx l_ground_force_vy l_ground_force_vz l_ground_force_px l_ground_force_py l_ground_force_pz\n\
             0 0 300 0 0.2 0 0.1 0 500 0 0.6 0 -0.1\n1 0 600 0 0.2 0 0.1 0 200 0 0.6 0 -0.1\n",
        );
        let plates = ForcePlates::from_table(&t).unwrap();
        assert_eq!(plates.prefixes, ["", "l_"]);
        let w = plates.at(0.0).unwrap();
        assert_eq!(w.force, Vector3::new(0.0, 800.0, 0.0));
        let cop = w.center_of_pressure(&Vector3::y(), 0.0).unwrap();
        let want = (Vector3::new(0.2, 0.0, 0.1) * 300.0 + Vector3::new(0.6, 0.0, -0.1) * 500.0) / 800.0;
        assert!((cop - want).norm() < 1e-12, "{cop:?} vs {want:?}");
        // half-way in time: the wrench is the mean of the rows'
        let mid = plates.at(0.5).unwrap();
        assert!((mid.force.y - 800.0).abs() < 1e-12);
        assert!(plates.at(1.5).is_none() && plates.at(-0.1).is_none());
    }

    /// A slanted force applied at a point above the plane, with a free
    /// torque about the normal: the CoP is where the line of action pierces
    /// the plane, and the moment there is along the normal only.
    #[test]
    fn slanted_force_and_free_torque() {
        let t = table(
            "endheader\ntime ground_force_vx ground_force_vy ground_force_vz ground_force_px ground_force_py ground_force_pz \
             ground_torque_x ground_torque_y ground_torque_z\n0 100 700 -50 0.4 0.05 0.1 0 3 0\n",
        );
        let w = ForcePlates::from_table(&t).unwrap().at(0.0).unwrap();
        let (n, h) = (Vector3::y(), -0.0075);
        let cop = w.center_of_pressure(&n, h).unwrap();
        // the line p + s F meets y = h at s = (h - p_y) / F_y
        let (p, f) = (Vector3::new(0.4, 0.05, 0.1), Vector3::new(100.0, 700.0, -50.0));
        let want = p + f * ((h - p.y) / f.y);
        assert!((cop - want).norm() < 1e-12, "{cop:?} vs {want:?}");
        let m_cop = w.moment - cop.cross(&w.force);
        assert!(n.cross(&m_cop).norm() < 1e-9, "tangential moment at the CoP: {m_cop:?}");
        assert!((m_cop.y - 3.0).abs() < 1e-9);
        // rotated to z up, the same point
        let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
        let z_up = w.rotated(&r).center_of_pressure(&Vector3::z(), h).unwrap();
        assert!((z_up - r * cop).norm() < 1e-12);
    }

    #[test]
    fn light_or_missing_plates() {
        let t = table("endheader\ntime ground_force_vx ground_force_vy ground_force_vz ground_force_px ground_force_py ground_force_pz\n0 0 10 0 0 0 0\n");
        let w = ForcePlates::from_table(&t).unwrap().at(0.0).unwrap();
        assert!(w.center_of_pressure(&Vector3::y(), 0.0).is_none());
        let t = table(
            "endheader\ntime 1_ground_force_vx 1_ground_force_vy 1_ground_force_vz 1_ground_force_px\n0 0 10 0 0\n",
        );
        let e = ForcePlates::from_table(&t).unwrap_err().to_string();
        assert!(
            e.starts_with("grf.mot:2: plate '1_': no column 1_ground_force_py"),
            "{e}"
        );
        let t = table("endheader\ntime fx\n0 1\n");
        let e = ForcePlates::from_table(&t).unwrap_err().to_string();
        assert!(e.contains("no force plate"), "{e}");
    }
}
