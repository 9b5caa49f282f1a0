//! `rmp-cli reduce`: ROS 2 logs (and OpenSim motion tables) to RMP trajectories, through
//! [`rmp_reduce::reduce_log`], with a progress bar and a summary. One log is
//! reduced with its encoding on a writer thread and its figures printed;
//! several are reduced in parallel (`--jobs`), one log per thread, and
//! summed up in a table.

use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use rmp_reduce::figures::FiguresSink;
use rmp_reduce::input::log::{log_stem, LogInput};
use rmp_reduce::output::mcap::McapOptions;
use rmp_reduce::{
    default_output, describe_skips, reduce_log, FileSink, OutputFormat, ReduceError, ReduceOptions, ReduceSummary,
    ThreadedSink,
};

use crate::cli::ReduceArgs;
use crate::exit::Status;

/// One input and where its trajectory goes.
struct Job {
    log: PathBuf,
    output: PathBuf,
    /// Bytes of the log's storage files (0 if unreadable), for the progress.
    size: u64,
}

/// Runs `reduce` from the command line.
pub fn run(args: &ReduceArgs) -> Result<Status> {
    let out_dir = args
        .output
        .as_ref()
        .filter(|o| args.logs.len() > 1 || o.is_dir() || o.as_os_str().to_string_lossy().ends_with(['/', '\\']));
    let format = match (args.format, &args.output) {
        (Some(f), _) => f.into(),
        (None, Some(p)) if out_dir.is_none() => OutputFormat::of_path(p),
        _ => OutputFormat::Mcap,
    };
    let jobs = plan(args, out_dir.map(PathBuf::as_path), format)?;
    let mcap = McapOptions {
        scene_rate: args.scene_rate,
        state_encoding: args.state_encoding.into(),
        ..McapOptions::default()
    };
    match jobs.as_slice() {
        [job] => run_one(args, job, format, &mcap),
        _ => run_many(args, &jobs, format, &mcap),
    }
}

/// Each input's output; refuses an output that overwrites an input or
/// another input's output.
fn plan(args: &ReduceArgs, out_dir: Option<&Path>, format: OutputFormat) -> Result<Vec<Job>> {
    if let Some(dir) = out_dir {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the output directory {}", dir.display()))?;
    }
    let mut by_output: HashMap<PathBuf, &Path> = HashMap::new();
    let mut jobs = Vec::with_capacity(args.logs.len());
    for log in &args.logs {
        let output = match (out_dir, &args.output) {
            (Some(dir), _) => dir.join(format!("{}.{}", log_stem(log), format.extension())),
            (None, Some(o)) => o.clone(),
            (None, None) => default_output(log, format),
        };
        if let (Ok(a), Ok(b)) = (std::fs::canonicalize(log), std::fs::canonicalize(&output)) {
            if a == b {
                bail!("the output {} would overwrite the input log", output.display());
            }
        }
        if let Some(other) = by_output.insert(output.clone(), log) {
            bail!(
                "{} and {} would both be written to {} (inputs with the same name: give them their own -o runs)",
                other.display(),
                log.display(),
                output.display()
            );
        }
        let size = LogInput::open(log).map_or(0, |l| l.size());
        jobs.push(Job {
            log: log.clone(),
            output,
            size,
        });
    }
    Ok(jobs)
}

fn options(args: &ReduceArgs, log: &Path) -> ReduceOptions {
    ReduceOptions {
        log: log.to_path_buf(),
        model: args.model.clone(),
        joints_topics: args.joints_topics.clone(),
        base_topic: args.base_topic.clone(),
        base_frame: args.base_frame.clone(),
        world_frame: args.world_frame.clone(),
        fixed_base: args.fixed_base,
        strict: args.strict,
        ground_height: args.ground_height,
        start: args.start,
        end: args.end,
        tool: format!("rmp-cli {}", env!("CARGO_PKG_VERSION")),
        grf: args.grf.clone(),
        speeds: args.speeds.clone(),
        angles: args.angles,
    }
}

fn progress_bar(quiet: bool, total: u64, template: &str) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(template) {
        b.set_style(style.progress_chars("=> "));
    }
    b
}

/// One log: encoding on a writer thread beside the math, figures printed.
fn run_one(args: &ReduceArgs, job: &Job, format: OutputFormat, mcap: &McapOptions) -> Result<Status> {
    let bar = progress_bar(
        args.quiet,
        0,
        "{spinner} reducing [{bar:40}] {bytes}/{total_bytes} ({eta})",
    );
    let make_sink = || {
        Ok(FiguresSink::new(ThreadedSink::spawn(FileSink::create(
            &job.output,
            format,
            mcap,
        )?)?))
    };
    let bar_p = bar.clone();
    let mut progress = move |done: u64, total: u64| {
        bar_p.set_length(total);
        bar_p.set_position(done);
    };
    let bar_w = bar.clone();
    let mut warn = move |w: String| bar_w.suspend(|| eprintln!("warning: {w}"));
    let result = reduce_log(&options(args, &job.log), make_sink, &mut progress, &mut warn);
    bar.finish_and_clear();
    let (((), figures), summary) = result?;
    if !args.quiet {
        eprintln!(
            "rmp-cli: wrote {} samples ({} in flight) to {} in {:.2} s (skipped: {})",
            summary.info.samples,
            summary.info.flight_samples,
            job.output.display(),
            summary.elapsed.as_secs_f64(),
            describe_skips(&summary.skipped)
        );
        print!("{figures}");
    }
    if let Some(d) = &summary.damage {
        eprintln!(
            "warning: {} is truncated or corrupt part-way ({d}); recovered {} messages on the topics used before the damage, wrote {} samples",
            job.log.display(),
            summary.messages,
            summary.info.samples
        );
        return Ok(Status::Truncated);
    }
    Ok(Status::Ok)
}

/// Several logs, `--jobs` at a time, one progress bar over all their bytes; a
/// failing log does not stop the others.
fn run_many(args: &ReduceArgs, jobs: &[Job], format: OutputFormat, mcap: &McapOptions) -> Result<Status> {
    let threads = args
        .jobs
        .map_or_else(
            || std::thread::available_parallelism().map_or(1, |n| n.get()),
            usize::from,
        )
        .min(jobs.len());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    let total = jobs.iter().map(|j| j.size).sum();
    let bar = progress_bar(
        args.quiet,
        total,
        "{spinner} reducing {msg} [{bar:40}] {bytes}/{total_bytes} ({eta})",
    );
    let finished = std::sync::atomic::AtomicUsize::new(0);
    bar.set_message(format!("0/{} logs", jobs.len()));
    let outcomes: Vec<(Result<ReduceSummary, ReduceError>, f64)> = pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let started = Instant::now();
                let mut counted = 0u64;
                let mut progress = |done: u64, _: u64| {
                    let done = done.min(job.size);
                    if done > counted {
                        bar.inc(done - counted);
                        counted = done;
                    }
                };
                let name = job.log.display().to_string();
                let mut warn = |w: String| bar.suspend(|| eprintln!("warning: {name}: {w}"));
                let result = reduce_log(
                    &options(args, &job.log),
                    || FileSink::create(&job.output, format, mcap),
                    &mut progress,
                    &mut warn,
                )
                .map(|((), summary)| summary);
                bar.inc(job.size - counted);
                let n = finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                bar.set_message(format!("{n}/{} logs", jobs.len()));
                (result, started.elapsed().as_secs_f64())
            })
            .collect()
    });
    bar.finish_and_clear();
    if !args.quiet {
        print!("{}", summary_table(jobs, &outcomes));
    }
    let mut status = Status::Ok;
    for (job, (result, _)) in jobs.iter().zip(&outcomes) {
        match result {
            Err(e) => {
                let (log, e) = (job.log.display().to_string(), e.to_string());
                if e.contains(&log) {
                    eprintln!("error: {e}");
                } else {
                    eprintln!("error: {log}: {e}");
                }
                status = Status::Failed;
            }
            Ok(s) if s.damage.is_some() && status == Status::Ok => status = Status::Truncated,
            Ok(_) => {}
        }
    }
    let failed = outcomes.iter().filter(|(r, _)| r.is_err()).count();
    if failed > 0 {
        eprintln!("rmp-cli: {failed} of {} logs failed", jobs.len());
    }
    Ok(status)
}

/// One row per log: status, samples, skipped, seconds, and the output or
/// the error.
fn summary_table(jobs: &[Job], outcomes: &[(Result<ReduceSummary, ReduceError>, f64)]) -> String {
    let rows: Vec<[String; 6]> = jobs
        .iter()
        .zip(outcomes)
        .map(|(job, (result, seconds))| {
            let log = job.log.display().to_string();
            match result {
                Ok(s) => [
                    log,
                    if s.damage.is_some() { "truncated" } else { "ok" }.to_string(),
                    s.info.samples.to_string(),
                    s.skipped.values().sum::<u64>().to_string(),
                    format!("{seconds:.2}"),
                    job.output.display().to_string(),
                ],
                Err(e) => [
                    log,
                    "FAILED".into(),
                    "-".into(),
                    "-".into(),
                    format!("{seconds:.2}"),
                    e.to_string(),
                ],
            }
        })
        .collect();
    let header = ["log", "status", "samples", "skipped", "seconds", "output / error"].map(String::from);
    let mut width = [0usize; 5];
    for row in std::iter::once(&header).chain(&rows) {
        for (w, cell) in width.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = String::new();
    for row in std::iter::once(&header).chain(&rows) {
        out.push_str(&format!(
            "{:<w0$}  {:<w1$}  {:>w2$}  {:>w3$}  {:>w4$}  {}\n",
            row[0],
            row[1],
            row[2],
            row[3],
            row[4],
            row[5],
            w0 = width[0],
            w1 = width[1],
            w2 = width[2],
            w3 = width[3],
            w4 = width[4]
        ));
    }
    out
}
