//! Shared inputs of the `rmp` benchmarks: the models to run (the shipped
//! humanoid plus every URDF in `RMP_BENCH_URDFS`), a fixed, seeded set of
//! random joint vectors (within limits) and base poses, the sole frames used
//! as contacts, and the timing loop of the side-by-side comparison with
//! Pinocchio (`src/bin/rmp_compare.rs`, mirrored by `compare/harness.cpp`).
//!
//! The criterion benchmarks live in `benches/rmp.rs`.
#![warn(missing_docs)]

use std::fmt::Write as _;
use std::path::Path;
use std::time::{Duration, Instant};

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use rmp_core::{BaseKind, Model, Se3};

/// Number of configurations a benchmark cycles through.
pub const CONFIGS: usize = 64;
/// Seed of the configuration generator (the same on every run and machine).
pub const SEED: u64 = 0x5E_ED0F_2009;

/// SplitMix64: a tiny, dependency-free, reproducible generator.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// One input of a per-configuration algorithm.
#[derive(Debug, Clone)]
pub struct Config {
    /// Joint vector in [`Model::joint_names`] order.
    pub q: Vec<f64>,
    /// Base pose `T0`.
    pub base: Se3,
}

/// `count` seeded random configurations: each joint uniform within its limits
/// (`[-pi, pi]` where unlimited), a uniformly random base rotation and a base
/// position in `[-1, 1]^3`.
pub fn random_configs(model: &Model, count: usize, seed: u64) -> Vec<Config> {
    let mut rng = SplitMix64::new(seed);
    (0..count)
        .map(|_| {
            let q = model
                .joints()
                .iter()
                .map(|j| {
                    let lo = if j.lower.is_finite() {
                        j.lower
                    } else {
                        -std::f64::consts::PI
                    };
                    let hi = if j.upper.is_finite() {
                        j.upper
                    } else {
                        std::f64::consts::PI
                    };
                    rng.range(lo, hi)
                })
                .collect();
            // Shoemake's uniform random unit quaternion.
            let (u1, u2, u3) = (rng.uniform(), rng.uniform(), rng.uniform());
            let tau = 2.0 * std::f64::consts::PI;
            let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
            let quat = Quaternion::new(
                b * (tau * u3).cos(),
                a * (tau * u2).sin(),
                a * (tau * u2).cos(),
                b * (tau * u3).sin(),
            );
            let p = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            Config {
                q,
                base: Se3::from_quaternion(&UnitQuaternion::from_quaternion(quat), p),
            }
        })
        .collect()
}

/// A model to benchmark, with its inputs.
#[derive(Debug)]
pub struct Case {
    /// Benchmark id: `humanoid`, or the URDF file stem.
    pub id: String,
    /// The model (floating base).
    pub model: Model,
    /// The configurations cycled through.
    pub configs: Vec<Config>,
    /// The two sole frames (left, right), when the model has recognizable ones.
    pub soles: Option<[usize; 2]>,
}

/// Frame-name pairs tried, in order, as the two soles (left, right).
const SOLE_NAMES: [(&str, &str); 6] = [
    ("left_sole", "right_sole"),
    ("left_sole_link", "right_sole_link"),
    ("l_sole", "r_sole"),
    ("l_ankle", "r_ankle"),
    ("leg_left_sole_fix_joint", "leg_right_sole_fix_joint"),
    // Unitree G1 (example-robot-data)
    ("left_ankle_roll_link", "right_ankle_roll_link"),
];

/// The two sole frames of a model, by the usual names.
pub fn find_soles(model: &Model) -> Option<[usize; 2]> {
    SOLE_NAMES
        .iter()
        .find_map(|(l, r)| Some([model.frame_id(l).ok()?, model.frame_id(r).ok()?]))
}

impl Case {
    /// A case from a model and its id, with [`CONFIGS`] seeded configurations.
    pub fn new(id: impl Into<String>, model: Model) -> Self {
        let configs = random_configs(&model, CONFIGS, SEED);
        let soles = find_soles(&model);
        Self {
            id: id.into(),
            model,
            configs,
            soles,
        }
    }

    /// Loads a floating-base model from a URDF file; the id is the file stem.
    ///
    /// # Errors
    /// The model's loading error, as text.
    pub fn from_urdf(path: &Path) -> Result<Self, String> {
        let id = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "urdf".into());
        let model = Model::from_urdf_file(path, BaseKind::Floating).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self::new(id, model))
    }
}

/// The benchmark cases: the shipped humanoid, then every URDF listed in the
/// colon-separated environment variable `RMP_BENCH_URDFS`. A URDF that fails
/// to load is reported on stderr and skipped.
pub fn cases() -> Vec<Case> {
    let mut out = vec![Case::new("humanoid", Model::humanoid())];
    if let Ok(list) = std::env::var("RMP_BENCH_URDFS") {
        for path in list.split(':').filter(|s| !s.is_empty()) {
            match Case::from_urdf(Path::new(path)) {
                Ok(case) => out.push(case),
                Err(e) => eprintln!("rmp benches: skipping {e}"),
            }
        }
    }
    out
}

/// The configurations as CSV: a header `q:<joint name>...,T00,...,T33`, then
/// one line per configuration (q in [`Model::joint_names`] order, the base
/// pose as its 4x4 homogeneous matrix, row-major). Numbers are printed in
/// Rust's shortest round-trip form, so a reader gets the same doubles.
pub fn configs_csv(model: &Model, configs: &[Config]) -> String {
    let mut s = String::new();
    let header: Vec<String> = model
        .joint_names()
        .map(|n| format!("q:{n}"))
        .chain((0..4).flat_map(|r| (0..4).map(move |c| format!("T{r}{c}"))))
        .collect();
    s.push_str(&header.join(","));
    s.push('\n');
    for c in configs {
        let m = c.base.to_matrix();
        let row: Vec<String> =
            c.q.iter()
                .copied()
                .chain((0..4).flat_map(|r| (0..4).map(move |k| m[(r, k)])))
                .map(|x| format!("{x:?}"))
                .collect();
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// Reads configurations written by [`configs_csv`], mapping joints by name.
///
/// # Errors
/// A message for a malformed file or a joint of `model` missing from it.
pub fn read_configs_csv(model: &Model, text: &str) -> Result<Vec<Config>, String> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().ok_or("empty configuration file")?.split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("column '{name}' missing"))
    };
    let q_cols: Vec<usize> = model
        .joint_names()
        .map(|n| col(&format!("q:{n}")))
        .collect::<Result<_, _>>()?;
    let t_cols: Vec<usize> = (0..12)
        .map(|k| col(&format!("T{}{}", k / 4, k % 4)))
        .collect::<Result<_, _>>()?;
    lines
        .map(|line| {
            let v: Vec<f64> = line
                .split(',')
                .map(|x| x.trim().parse::<f64>().map_err(|e| format!("'{x}': {e}")))
                .collect::<Result<_, _>>()?;
            if v.len() != header.len() {
                return Err(format!("a line has {} fields, the header {}", v.len(), header.len()));
            }
            let t = |r: usize, c: usize| v[t_cols[4 * r + c]];
            let rotation = Matrix3::from_fn(t);
            Ok(Config {
                q: q_cols.iter().map(|&k| v[k]).collect(),
                base: Se3::new(rotation, Vector3::new(t(0, 3), t(1, 3), t(2, 3))),
            })
        })
        .collect()
}

/// Timing of one algorithm: the median and minimum time per call over batches.
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    /// Median over batches of (batch time / calls per batch), nanoseconds.
    pub median_ns: f64,
    /// Minimum over batches, nanoseconds.
    pub min_ns: f64,
    /// Number of timed batches.
    pub batches: usize,
    /// Calls per batch.
    pub calls_per_batch: usize,
}

/// Parameters of [`time_per_call`]; the C++ harness uses the same numbers.
#[derive(Debug, Clone, Copy)]
pub struct TimingBudget {
    /// Warm-up time before calibration.
    pub warm_up: Duration,
    /// Target duration of one batch.
    pub batch: Duration,
    /// Total measurement time.
    pub measure: Duration,
    /// Fewest batches, whatever the time.
    pub min_batches: usize,
}

impl Default for TimingBudget {
    fn default() -> Self {
        Self {
            warm_up: Duration::from_millis(200),
            batch: Duration::from_millis(2),
            measure: Duration::from_millis(1000),
            min_batches: 31,
        }
    }
}

/// Times `f(i)` (call `i` of a batch; cycle through inputs with `i % len`):
/// warm up, choose the calls per batch so that a batch lasts about
/// `budget.batch`, then time batches until `budget.measure` has passed (at
/// least `budget.min_batches`). The same loop as `compare/harness.cpp`.
pub fn time_per_call(budget: &TimingBudget, mut f: impl FnMut(usize)) -> Timing {
    let start = Instant::now();
    let mut calls = 0usize;
    while start.elapsed() < budget.warm_up || calls < 8 {
        f(calls);
        calls += 1;
    }
    let per_call = start.elapsed().as_secs_f64() / calls as f64;
    let n = ((budget.batch.as_secs_f64() / per_call).ceil() as usize).max(1);
    let mut samples = Vec::new();
    let begin = Instant::now();
    let mut i = 0usize;
    while begin.elapsed() < budget.measure || samples.len() < budget.min_batches {
        let t = Instant::now();
        for _ in 0..n {
            f(i);
            i += 1;
        }
        samples.push(t.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    samples.sort_by(f64::total_cmp);
    Timing {
        median_ns: median(&samples),
        min_ns: samples[0],
        batches: samples.len(),
        calls_per_batch: n,
    }
}

/// The median of sorted samples.
pub fn median(sorted: &[f64]) -> f64 {
    let k = sorted.len();
    if k == 0 {
        return f64::NAN;
    }
    if k % 2 == 1 {
        sorted[k / 2]
    } else {
        0.5 * (sorted[k / 2 - 1] + sorted[k / 2])
    }
}

/// A `RESULT` line of the comparison protocol (also printed by the C++ harness).
pub fn result_line(side: &str, model: &str, algo: &str, t: &Timing) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "RESULT {side} {model} {algo} {:.3} {:.3} {} {}",
        t.median_ns, t.min_ns, t.batches, t.calls_per_batch
    );
    s
}
