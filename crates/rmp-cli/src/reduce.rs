//! `rmp-cli reduce`: a ROS 2 MCAP log to an RMP trajectory, through
//! [`rmp_reduce::reduce_log`], with a progress bar and a summary.

use std::io::IsTerminal;

use anyhow::{bail, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rmp_reduce::figures::FiguresSink;
use rmp_reduce::mcap_out::McapOptions;
use rmp_reduce::{default_output, describe_skips, reduce_log, FileSink, OutputFormat, ReduceOptions, ThreadedSink};

use crate::cli::ReduceArgs;
use crate::exit::Status;

/// Runs `reduce` from the command line.
pub fn run(args: &ReduceArgs) -> Result<Status> {
    let format = match (args.format, &args.output) {
        (Some(f), _) => f.into(),
        (None, Some(p)) => OutputFormat::of_path(p),
        (None, None) => OutputFormat::Mcap,
    };
    let output = args.output.clone().unwrap_or_else(|| default_output(&args.log, format));
    if let (Ok(a), Ok(b)) = (std::fs::canonicalize(&args.log), std::fs::canonicalize(&output)) {
        if a == b {
            bail!("the output {} would overwrite the input log", output.display());
        }
    }
    let opts = ReduceOptions {
        log: args.log.clone(),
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
    };
    let bar = if args.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template("{spinner} reducing [{bar:40}] {bytes}/{total_bytes} ({eta})") {
            b.set_style(style.progress_chars("=> "));
        }
        b
    };
    let mcap = McapOptions {
        scene_rate: args.scene_rate,
        ..McapOptions::default()
    };
    // encoding and compression on a thread of their own, beside the math
    let make_sink = || {
        Ok(FiguresSink::new(ThreadedSink::spawn(FileSink::create(
            &output, format, &mcap,
        )?)?))
    };
    let bar_p = bar.clone();
    let mut progress = move |done: u64, total: u64| {
        bar_p.set_length(total);
        bar_p.set_position(done);
    };
    let bar_w = bar.clone();
    let mut warn = move |w: String| bar_w.suspend(|| eprintln!("warning: {w}"));
    let result = reduce_log(&opts, make_sink, &mut progress, &mut warn);
    bar.finish_and_clear();
    let (((), figures), summary) = result?;
    if !args.quiet {
        eprintln!(
            "rmp-cli: wrote {} samples ({} in flight) to {} in {:.2} s (skipped: {})",
            summary.info.samples,
            summary.info.flight_samples,
            output.display(),
            summary.elapsed.as_secs_f64(),
            describe_skips(&summary.skipped)
        );
        print!("{figures}");
    }
    if let Some(d) = &summary.damage {
        eprintln!(
            "warning: {} is truncated or corrupt part-way ({d}); recovered {} messages on the topics used before the damage, wrote {} samples",
            args.log.display(),
            summary.messages,
            summary.info.samples
        );
        return Ok(Status::Truncated);
    }
    Ok(Status::Ok)
}
