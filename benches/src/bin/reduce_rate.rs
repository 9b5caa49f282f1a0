//! The single-threaded reduction rate of a log against the bare math:
//!
//! ```text
//! target/release/reduce_rate LOG.mcap [rounds]
//! ```
//!
//! Per round (default 5), on one thread: `rmp_sample` as many times as the
//! log has samples (seeded random configurations of the log's robot, as the
//! criterion group `reduce_mcap` does), the same samples by
//! `rmp_sample_batch` in blocks of [`BLOCK`] (what the reducer calls), then
//! `rmp_reduce::reduce_log` of the log with its records discarded (read,
//! decode, interpolate, differentiate, reduce), then with them written to a
//! CSV file. Prints the best round of each in samples per second, the
//! 1-minute load average at each round, and each rate as a share of
//! `rmp_sample`'s (median of the rounds' ratios: each round's runs share
//! their minute).

use std::hint::black_box;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use rmp_core::algorithm::{rmp_sample, Ground};
use rmp_core::batch::{rmp_sample_batch, BatchMotion, BatchWorkspace, Continuity};
use rmp_core::{BaseKind, GeneralizedAcceleration, Model, RobotState, Twist, Workspace};
use rmp_reduce::output::csv::CsvSink;
use rmp_reduce::pipeline::robot_description_from_log;
use rmp_reduce::record::BLOCK;
use rmp_reduce::{reduce_log, ReduceOptions, RmpRecord, RunInfo, Sink};

/// A sink that drops every record.
struct Discard;

impl Sink for Discard {
    type Output = ();

    fn write(&mut self, record: &RmpRecord, _: &str) -> rmp_reduce::Result<()> {
        black_box(record);
        Ok(())
    }

    fn finish(self, _: &RunInfo) -> rmp_reduce::Result<()> {
        Ok(())
    }
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn run(log: &Path, rounds: usize) -> anyhow::Result<()> {
    let model = Model::from_urdf_str(&robot_description_from_log(log)?, BaseKind::Floating)?;
    let opts = ReduceOptions::new(log);
    let dir = tempfile::tempdir()?;
    let csv = dir.path().join("out.csv");
    let samples = reduce_log(&opts, || Ok(Discard), &mut |_, _| {}, &mut |_| {})?
        .1
        .info
        .samples;
    let configs = rmp_benches::random_configs(&model, rmp_benches::CONFIGS, rmp_benches::SEED);
    let (qd, qdd) = (vec![0.1; model.nqdot()], vec![0.2; model.nqdot()]);
    let v0 = Twist::new(0.01, -0.02, 0.03, 0.1, 0.0, 0.05);
    let ground = Ground::flat(-1.0);
    let mut ws = Workspace::new(&model);
    let mut bare = || -> anyhow::Result<f64> {
        let t0 = Instant::now();
        for k in 0..samples as usize {
            let c = &configs[k % configs.len()];
            let state = RobotState {
                q: &c.q,
                base: c.base,
                qdot: &qd,
                v0,
            };
            let acceleration = GeneralizedAcceleration { qddot: &qdd, a0: v0 };
            black_box(rmp_sample(&model, &mut ws, &state, &acceleration, &ground, None)?);
        }
        Ok(t0.elapsed().as_secs_f64())
    };
    // the configurations in rows, as many as one block takes
    let rows = configs.len().min(BLOCK);
    let qs: Vec<f64> = configs[..rows].iter().flat_map(|c| c.q.iter().copied()).collect();
    let bases: Vec<_> = configs[..rows].iter().map(|c| c.base).collect();
    let (qds, qdds) = (vec![0.1; rows * model.nqdot()], vec![0.2; rows * model.nqdot()]);
    let twists = vec![v0; rows];
    let mut batch = BatchWorkspace::new(&model, rows);
    let mut batched = || -> anyhow::Result<f64> {
        let t0 = Instant::now();
        let mut left = samples as usize;
        while left > 0 {
            let n = left.min(rows);
            let (nq, nqdot) = (model.nq(), model.nqdot());
            let motion = BatchMotion {
                q: &qs[..n * nq],
                bases: &bases[..n],
                qdot: &qds[..n * nqdot],
                v0: &twists[..n],
                qddot: &qdds[..n * nqdot],
                a0: &twists[..n],
            };
            black_box(rmp_sample_batch(
                &model,
                &mut batch,
                &motion,
                &ground,
                Continuity::Independent,
            )?);
            left -= n;
        }
        Ok(t0.elapsed().as_secs_f64())
    };
    let timed = |make: &dyn Fn() -> anyhow::Result<()>| -> anyhow::Result<f64> {
        let t0 = Instant::now();
        make()?;
        Ok(t0.elapsed().as_secs_f64())
    };
    let discard = || -> anyhow::Result<()> {
        reduce_log(&opts, || Ok(Discard), &mut |_, _| {}, &mut |_| {})?;
        Ok(())
    };
    let to_csv = || -> anyhow::Result<()> {
        reduce_log(&opts, || CsvSink::create(&csv), &mut |_, _| {}, &mut |_| {})?;
        Ok(())
    };
    let (mut t_bare, mut t_batch, mut t_discard, mut t_csv, mut loads) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..rounds {
        loads.push(load_average());
        t_bare.push(bare()?);
        t_batch.push(batched()?);
        t_discard.push(timed(&discard)?);
        t_csv.push(timed(&to_csv)?);
    }
    let n = samples as f64;
    let best = |t: &[f64]| t.iter().copied().fold(f64::INFINITY, f64::min);
    let share = |t: &[f64]| median(t_bare.iter().zip(t).map(|(b, r)| b / r).collect());
    println!(
        "{}: {samples} samples, {} (nq {}); 1-min load average at each round: {}",
        log.display(),
        model.name(),
        model.nq(),
        loads.join(", ")
    );
    println!("| one thread | best [s] | samples/s | of rmp_sample (median of rounds) |");
    println!("| --- | ---: | ---: | ---: |");
    println!(
        "| rmp_sample | {:.4} | {:.0} | 100 % |",
        best(&t_bare),
        n / best(&t_bare)
    );
    for (name, t) in [
        ("rmp_sample_batch, blocks of the reducer's size", &t_batch),
        ("reduce_log, records discarded", &t_discard),
        ("reduce_log, CSV file", &t_csv),
    ] {
        println!(
            "| {name} | {:.4} | {:.0} | {:.0} % |",
            best(t),
            n / best(t),
            100.0 * share(t)
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(log) = args.first() else {
        eprintln!("usage: reduce_rate LOG.mcap [rounds]");
        return ExitCode::FAILURE;
    };
    let rounds = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    match run(Path::new(log), rounds) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("reduce_rate: {e:#}");
            ExitCode::FAILURE
        }
    }
}
