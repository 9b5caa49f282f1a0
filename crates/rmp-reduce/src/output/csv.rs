//! CSV output: the `/rmp/state` fields flattened, one row per sample, header
//! first. Numbers are written in Rust's shortest round-trip form.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::error::{ReduceError, Result};
use crate::fields::{csv_header, write_csv_row};
use crate::output::{AtomicFile, RunInfo, Sink};
use crate::record::RmpRecord;

/// Writes rows to a CSV file, atomically.
pub struct CsvSink {
    writer: BufWriter<File>,
    out: AtomicFile,
    line: Vec<u8>,
}

impl CsvSink {
    /// Starts writing `dest` (a temporary file until [`Sink::finish`]).
    ///
    /// # Errors
    /// The file cannot be created.
    pub fn create(dest: &Path) -> Result<Self> {
        let mut out = AtomicFile::create(dest)?;
        let file = out.take_file()?;
        let mut writer = BufWriter::new(file);
        writeln!(writer, "{}", csv_header().join(",")).map_err(|e| ReduceError::io_at("write", dest, e))?;
        Ok(Self {
            writer,
            out,
            line: Vec::with_capacity(1024),
        })
    }
}

impl Sink for CsvSink {
    type Output = ();

    fn write(&mut self, record: &RmpRecord, _frame: &str) -> Result<()> {
        self.line.clear();
        write_csv_row(record, &mut self.line);
        self.line.push(b'\n');
        self.writer
            .write_all(&self.line)
            .map_err(|e| ReduceError::io("writing CSV", e))?;
        Ok(())
    }

    fn finish(self, _info: &RunInfo) -> Result<()> {
        let CsvSink { writer, out, .. } = self;
        let file = writer
            .into_inner()
            .map_err(|e| ReduceError::io("flushing the CSV output", e.into_error()))?;
        out.commit(file)
    }
}
