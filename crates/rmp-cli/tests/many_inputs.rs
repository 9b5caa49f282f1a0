//! `rmp-cli reduce A B C -o OUT_DIR/`: several logs in parallel, one output
//! each, a summary table, and the exit code of the worst outcome.

mod common;

use std::path::Path;

use common::*;

fn reduce_many(inputs: &[&Path], out_dir: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<&std::ffi::OsStr> = vec!["reduce".as_ref()];
    args.extend(inputs.iter().map(|p| p.as_os_str()));
    args.extend(["-o".as_ref(), out_dir.as_os_str()]);
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    run_path(&args)
}

/// The table row of `log` (whitespace-split cells).
fn row(stdout: &str, log: &Path) -> Vec<String> {
    let log = log.display().to_string();
    let line = stdout
        .lines()
        .find(|l| l.starts_with(&log))
        .unwrap_or_else(|| panic!("no row for {log} in:\n{stdout}"));
    line.split_whitespace().map(str::to_string).collect()
}

#[test]
fn several_logs_in_parallel_each_its_output_and_a_table() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(demo()).unwrap();
    let a = dir.path().join("a.mcap");
    std::fs::write(&a, &bytes).unwrap();
    // a bag directory holding the demo: its output is named after the directory
    let bag = dir.path().join("bag_run");
    std::fs::create_dir(&bag).unwrap();
    std::fs::write(bag.join("bag_run_0.mcap"), &bytes).unwrap();
    let out = dir.path().join("out");
    let o = reduce_many(&[&a, &bag], &out, &["--jobs", "2", "--format", "csv"]);
    let (stdout, err) = (String::from_utf8_lossy(&o.stdout).into_owned(), stderr(&o));
    assert_eq!(o.status.code(), Some(0), "{err}");
    let (csv_a, csv_bag) = (out.join("a.rmp.csv"), out.join("bag_run.rmp.csv"));
    for r in [row(&stdout, &a), row(&stdout, &bag)] {
        assert_eq!(r[1..4], ["ok", "400", "0"], "{stdout}");
    }
    // each output is exactly what a run of its own writes
    let single = dir.path().join("single.csv");
    let o = run_path(&["reduce".as_ref(), a.as_os_str(), "-o".as_ref(), single.as_os_str()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let expected = std::fs::read(&single).unwrap();
    assert!(expected.len() > 10_000);
    assert_eq!(std::fs::read(&csv_a).unwrap(), expected);
    assert_eq!(std::fs::read(&csv_bag).unwrap(), expected);
    // one input into a directory given with a trailing slash
    let one = dir.path().join("one/");
    let o = run_path(&["reduce".as_ref(), a.as_os_str(), "-o".as_ref(), one.as_os_str()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(one.join("a.rmp.mcap").is_file());
}

#[test]
fn a_failing_log_does_not_stop_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(demo()).unwrap();
    let good = dir.path().join("good.mcap");
    std::fs::write(&good, &bytes).unwrap();
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, b"not a log").unwrap();
    let missing = dir.path().join("missing.db3");
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let out = dir.path().join("out");

    let o = reduce_many(&[&good, &bad, &missing, &cut], &out, &["--jobs", "2"]);
    let (stdout, err) = (String::from_utf8_lossy(&o.stdout).into_owned(), stderr(&o));
    assert_eq!(o.status.code(), Some(1), "some failed: {err}");
    assert_eq!(row(&stdout, &good)[1], "ok", "{stdout}");
    assert_eq!(row(&stdout, &bad)[1], "FAILED", "{stdout}");
    assert_eq!(row(&stdout, &missing)[1], "FAILED", "{stdout}");
    assert_eq!(row(&stdout, &cut)[1], "truncated", "{stdout}");
    let cut_samples: u64 = row(&stdout, &cut)[2].parse().unwrap();
    assert!(cut_samples > 100 && cut_samples < 400, "{stdout}");
    // each failure named on stderr
    for failed in [&bad, &missing] {
        let line = err.lines().find(|l| l.contains(&failed.display().to_string()));
        assert!(line.is_some_and(|l| l.starts_with("error: ")), "{err}");
    }
    assert!(err.contains("2 of 4 logs failed"), "{err}");
    assert!(out.join("good.rmp.mcap").is_file() && out.join("cut.rmp.mcap").is_file());
    assert!(!out.join("bad.rmp.mcap").exists() && !out.join("missing.rmp.mcap").exists());
    let leftovers: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert_eq!(leftovers.len(), 2, "no temporary file left behind");

    // truncated but none failed: 3
    let o = reduce_many(&[&good, &cut], &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
}

#[test]
fn inputs_that_would_share_an_output_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = (dir.path().join("x"), dir.path().join("y"));
    std::fs::create_dir_all(&x).unwrap();
    std::fs::create_dir_all(&y).unwrap();
    let bytes = std::fs::read(demo()).unwrap();
    std::fs::write(x.join("run.mcap"), &bytes).unwrap();
    std::fs::write(y.join("run.mcap"), &bytes).unwrap();
    let out = dir.path().join("out");
    let o = reduce_many(&[&x.join("run.mcap"), &y.join("run.mcap")], &out, &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("would both be written to"), "{err}");
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0, "nothing written");
    // --jobs 0 is a usage error
    let o = reduce_many(&[&x.join("run.mcap")], &out, &["--jobs", "0"]);
    assert_eq!(o.status.code(), Some(2));
}
