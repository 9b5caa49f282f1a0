//! The RMP figures of a whole run: min, mean and max of the reduced
//! quantities, printed by `rmp-cli reduce` when it is done.

use std::fmt;

use crate::error::Result;
use crate::output::{RunInfo, Sink};
use crate::record::RmpRecord;

/// The quantities summarized, with their units.
const QUANTITIES: [(&str, &str); 12] = [
    ("CoM x", "m"),
    ("CoM y", "m"),
    ("CoM z", "m"),
    ("CoP x", "m"),
    ("CoP y", "m"),
    ("leg length r_l", "m"),
    ("leg elevation theta", "rad"),
    // as the CSV and Parquet columns and the plot's legend name them
    ("semi_axis_x", "m"),
    ("semi_axis_y", "m"),
    ("semi_axis_z", "m"),
    ("|k_G|", "N m s"),
    ("Izz centroidal", "kg m^2"),
];

/// Running min / sum / max of the figures the CLI prints (CoM height, leg
/// length, semi-axes, |k_G|, ...).
#[derive(Debug, Clone)]
pub struct Figures {
    count: usize,
    flight: usize,
    /// Samples with a value of each quantity (the CoP and leg have none in flight).
    counts: [usize; 12],
    mass: f64,
    min: [f64; 12],
    max: [f64; 12],
    sum: [f64; 12],
    /// Distance between the kinematic and the measured CoP: samples, sum of
    /// squares, max.
    cop_gap: (usize, f64, f64),
}

impl Default for Figures {
    fn default() -> Self {
        Self {
            count: 0,
            flight: 0,
            counts: [0; 12],
            mass: 0.0,
            min: [f64::INFINITY; 12],
            max: [f64::NEG_INFINITY; 12],
            sum: [0.0; 12],
            cop_gap: (0, 0.0, 0.0),
        }
    }
}

impl Figures {
    /// Adds one reduced state.
    pub fn observe(&mut self, r: &RmpRecord) {
        let values = [
            r.com.x,
            r.com.y,
            r.com.z,
            r.cop.x,
            r.cop.y,
            r.leg_length,
            r.theta,
            r.semi_axes.x,
            r.semi_axes.y,
            r.semi_axes.z,
            r.angular_momentum.norm(),
            r.inertia[(2, 2)],
        ];
        for (k, v) in values.into_iter().enumerate().filter(|(_, v)| !v.is_nan()) {
            self.min[k] = self.min[k].min(v);
            self.max[k] = self.max[k].max(v);
            self.sum[k] += v;
            self.counts[k] += 1;
        }
        let gap = (r.cop - r.measured_cop).norm();
        if !gap.is_nan() {
            self.cop_gap.0 += 1;
            self.cop_gap.1 += gap * gap;
            self.cop_gap.2 = self.cop_gap.2.max(gap);
        }
        self.mass = r.mass;
        self.count += 1;
        self.flight += usize::from(r.flight);
    }
}

impl Figures {
    /// The RMS and the largest distance (m) between the kinematic CoP and
    /// the force plates' CoP, and the number of samples with both; `None`
    /// when no sample has both.
    pub fn cop_distance(&self) -> Option<(f64, f64, usize)> {
        let (n, sq, max) = self.cop_gap;
        (n > 0).then(|| ((sq / n as f64).sqrt(), max, n))
    }
}

impl fmt::Display for Figures {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.count == 0 {
            return writeln!(f, "no RMP samples");
        }
        let flight = match self.flight {
            0 => String::new(),
            n => format!(", {n} in flight"),
        };
        writeln!(f, "RMP over {} samples (mass {:.3} kg{flight}):", self.count, self.mass)?;
        writeln!(f, "  {:<26} {:>10} {:>10} {:>10}", "", "min", "mean", "max")?;
        for (k, (name, unit)) in QUANTITIES.iter().enumerate() {
            let label = format!("{name} [{unit}]");
            if self.counts[k] == 0 {
                writeln!(f, "  {label:<26} {:>10} {:>10} {:>10}", "-", "-", "-")?;
                continue;
            }
            let mean = self.sum[k] / self.counts[k] as f64;
            writeln!(
                f,
                "  {label:<26} {:>10.4} {mean:>10.4} {:>10.4}",
                self.min[k], self.max[k]
            )?;
        }
        if let Some((rms, max, n)) = self.cop_distance() {
            writeln!(
                f,
                "  kinematic CoP vs force plates: RMS {rms:.4} m, max {max:.4} m over {n} samples"
            )?;
        }
        Ok(())
    }
}

/// A [`Sink`] that passes every state on to `inner` and keeps its
/// [`Figures`], given back with the inner sink's output.
pub struct FiguresSink<S> {
    /// Where the states go.
    pub inner: S,
    /// The running figures.
    pub figures: Figures,
}

impl<S: Sink> FiguresSink<S> {
    /// Figures of what goes into `inner`.
    pub fn new(inner: S) -> Self {
        Self {
            inner,
            figures: Figures::default(),
        }
    }
}

impl<S: Sink> Sink for FiguresSink<S> {
    type Output = (S::Output, Figures);

    fn write(&mut self, record: &RmpRecord, frame: &str) -> Result<()> {
        self.figures.observe(record);
        self.inner.write(record, frame)
    }

    fn finish(self, info: &RunInfo) -> Result<Self::Output> {
        Ok((self.inner.finish(info)?, self.figures))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, UnitQuaternion, Vector3};

    fn record(com_z: f64, izz: f64) -> RmpRecord {
        RmpRecord {
            log_time: 0,
            stamp: 0,
            mass: 2.0,
            com: Vector3::new(0.0, 0.0, com_z),
            measured_force: nalgebra::Vector3::repeat(f64::NAN),
            measured_cop: nalgebra::Vector3::repeat(f64::NAN),
            cop: Vector3::zeros(),
            inertia: Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, izz)),
            semi_axes: Vector3::new(0.1, 0.3, 0.2),
            axes: Matrix3::identity(),
            orientation: UnitQuaternion::identity(),
            moment_gap: 0.5,
            leg_length: com_z,
            theta: 1.5,
            phi: 0.0,
            tilt: nalgebra::Vector2::zeros(),
            coordinates: [0.0; 11],
            angular_momentum: Vector3::new(3.0, 4.0, 0.0),
            angular_velocity: Vector3::zeros(),
            flight: false,
        }
    }

    #[test]
    fn min_mean_max_over_the_run() {
        let mut f = Figures::default();
        f.observe(&record(0.5, 1.0));
        f.observe(&record(0.7, 3.0));
        let text = f.to_string();
        let row = |name: &str| {
            text.lines()
                .find(|l| l.trim_start().starts_with(name))
                .unwrap()
                .split_whitespace()
                .rev()
                .take(3)
                .collect::<Vec<_>>()
        };
        assert_eq!(row("CoM z"), ["0.7000", "0.6000", "0.5000"]);
        assert_eq!(row("Izz"), ["3.0000", "2.0000", "1.0000"]);
        // Semi-axes axis by axis (not sorted by size), |k_G| as a norm.
        assert_eq!(row("semi_axis_x"), ["0.1000", "0.1000", "0.1000"]);
        assert_eq!(row("semi_axis_y"), ["0.3000", "0.3000", "0.3000"]);
        assert_eq!(row("semi_axis_z"), ["0.2000", "0.2000", "0.2000"]);
        assert_eq!(row("|k_G|"), ["5.0000", "5.0000", "5.0000"]);
        assert!(text.starts_with("RMP over 2 samples (mass 2.000 kg)"));
        assert_eq!(Figures::default().to_string(), "no RMP samples\n");
    }

    /// The semi-axes' rows are named as the CSV / Parquet columns of the
    /// same values.
    #[test]
    fn semi_axes_are_named_as_their_columns() {
        let header = crate::fields::csv_header();
        let semi_axes: Vec<&str> = QUANTITIES
            .iter()
            .map(|(name, _)| *name)
            .filter(|n| n.starts_with("semi"))
            .collect();
        assert_eq!(semi_axes, ["semi_axis_x", "semi_axis_y", "semi_axis_z"]);
        for name in semi_axes {
            assert!(header.iter().any(|h| h == name), "{name} is no output column");
        }
    }

    /// The CoP distance: RMS and max over the samples with both CoPs.
    #[test]
    fn cop_distance_to_the_force_plates() {
        let mut f = Figures::default();
        f.observe(&record(0.5, 1.0));
        assert!(f.cop_distance().is_none() && !f.to_string().contains("force plates"));
        for gap in [0.03, 0.04] {
            let mut r = record(0.5, 1.0);
            r.measured_cop = Vector3::new(gap, 0.0, 0.0);
            f.observe(&r);
        }
        let (rms, max, n) = f.cop_distance().unwrap();
        assert_eq!(n, 2);
        assert!((rms - (0.0025f64 / 2.0).sqrt()).abs() < 1e-15 && max == 0.04);
        assert!(
            f.to_string().contains("RMS 0.0354 m, max 0.0400 m over 2 samples"),
            "{f}"
        );
    }

    /// A flight sample counts, but its NaN leg and CoP stay out of their figures.
    #[test]
    fn flight_samples_leave_the_leg_figures_alone() {
        let mut f = Figures::default();
        f.observe(&record(0.5, 1.0));
        let mut flying = record(0.7, 3.0);
        flying.flight = true;
        flying.cop = Vector3::repeat(f64::NAN);
        flying.leg_length = f64::NAN;
        flying.theta = f64::NAN;
        f.observe(&flying);
        let text = f.to_string();
        assert!(
            text.starts_with("RMP over 2 samples (mass 2.000 kg, 1 in flight)"),
            "{text}"
        );
        let leg = text.lines().find(|l| l.contains("leg length")).unwrap();
        assert_eq!(leg.split_whitespace().rev().take(3).collect::<Vec<_>>(), ["0.5000"; 3]);
        let com = text.lines().find(|l| l.contains("CoM z")).unwrap();
        assert!(com.ends_with("0.5000     0.6000     0.7000"), "{com}");
    }
}
