//! CSV output: the `/rmp/state` fields flattened, one row per sample, header
//! first. Numbers are written in Rust's shortest round-trip form.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};

use crate::output::{AtomicFile, RunInfo, Sink};
use crate::rmp_state::{RmpRecord, COORDINATE_NAMES};

/// The CSV header columns.
pub fn header() -> Vec<String> {
    let mut h: Vec<String> = [
        "timestamp_sec",
        "timestamp_nsec",
        "log_time",
        "mass",
        "com_x",
        "com_y",
        "com_z",
        "cop_x",
        "cop_y",
        "cop_z",
        "inertia_xx",
        "inertia_xy",
        "inertia_xz",
        "inertia_yy",
        "inertia_yz",
        "inertia_zz",
        "semi_axis_x",
        "semi_axis_y",
        "semi_axis_z",
        "orientation_x",
        "orientation_y",
        "orientation_z",
        "orientation_w",
        "leg_length",
        "theta",
        "phi",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    h.extend(COORDINATE_NAMES.iter().map(|c| format!("coord_{c}")));
    h.extend(
        [
            "angular_momentum_x",
            "angular_momentum_y",
            "angular_momentum_z",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    h
}

/// Writes one CSV row for `r` into `line` (without the newline).
pub fn format_row(r: &RmpRecord, line: &mut String) {
    line.clear();
    let i = &r.inertia;
    let _ = write!(
        line,
        "{},{},{}",
        r.stamp / 1_000_000_000,
        r.stamp % 1_000_000_000,
        r.log_time
    );
    let q = &r.orientation;
    let values = [
        r.mass,
        r.com.x,
        r.com.y,
        r.com.z,
        r.cop.x,
        r.cop.y,
        r.cop.z,
        i[(0, 0)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 1)],
        i[(1, 2)],
        i[(2, 2)],
        r.semi_axes.x,
        r.semi_axes.y,
        r.semi_axes.z,
        q.i,
        q.j,
        q.k,
        q.w,
        r.leg_length,
        r.theta,
        r.phi,
    ];
    for v in values
        .iter()
        .chain(r.coordinates.iter())
        .chain(r.angular_momentum.iter())
    {
        let _ = write!(line, ",{v}");
    }
}

/// Writes rows to a CSV file, atomically.
pub struct CsvSink {
    writer: BufWriter<File>,
    out: AtomicFile,
    line: String,
}

impl CsvSink {
    /// Starts writing `dest` (a temporary file until [`Sink::finish`]).
    ///
    /// # Errors
    /// The file cannot be created.
    pub fn create(dest: &Path) -> Result<Self> {
        let mut out = AtomicFile::create(dest)?;
        let file = out.take_file().context("output file")?;
        let mut writer = BufWriter::new(file);
        writeln!(writer, "{}", header().join(",")).context("writing the CSV header")?;
        Ok(Self {
            writer,
            out,
            line: String::with_capacity(1024),
        })
    }
}

impl Sink for CsvSink {
    fn write(&mut self, record: &RmpRecord, _frame: &str) -> Result<()> {
        format_row(record, &mut self.line);
        self.line.push('\n');
        self.writer
            .write_all(self.line.as_bytes())
            .context("writing CSV")?;
        Ok(())
    }

    fn finish(self: Box<Self>, _info: &RunInfo) -> Result<()> {
        let CsvSink { writer, out, .. } = *self;
        let file = writer
            .into_inner()
            .map_err(|e| e.into_error())
            .context("flushing the CSV output")?;
        out.commit(file)
    }
}
