//! Parquet output: the CSV's columns, with the CSV's names and in its order
//! ([`csv_header`]), as typed Arrow columns for pandas, polars and DuckDB.
//!
//! - `timestamp_sec`, `timestamp_nsec`, `log_time`: `int64` (a time past
//!   `i64::MAX` ns, the year 2262, is an error rather than a wrapped value);
//! - every number: `float64`, NaN where the CSV writes `nan` (the CoP and leg
//!   of a flight sample), never null;
//! - flags (`flight`): `boolean`, where the CSV writes `0` / `1`.
//!
//! Each column carries its field's description and its unit as Arrow field
//! metadata (`description`, `unit`: `m`, `rad`, `1` for dimensionless, none
//! for the flag). The run's provenance ([`RunInfo::to_map`], the keys of the
//! MCAP output's `rmp` metadata record prefixed with `rmp.`) is both the
//! file's key-value metadata and the embedded Arrow schema's metadata, which
//! is what `pyarrow.parquet.read_table(...).schema.metadata` shows. That
//! schema is written when the run is over, so the writer does not embed the
//! one it starts with.
//!
//! Memory stays bounded whatever the log's length: states are buffered
//! [`BATCH_ROWS`] at a time in Arrow builders, and the writer holds at most
//! one row group ([`ROW_GROUP_ROWS`] rows) of encoded, zstd-compressed pages.
//! The file is written to a temporary name and renamed at the end
//! ([`AtomicFile`]): a failed run leaves nothing behind.

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::builder::{BooleanBuilder, Float64Builder, Int64Builder, StringBuilder};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field as ArrowField, Schema, SchemaRef};
use parquet::arrow::arrow_writer::ArrowWriterOptions;
use parquet::arrow::{encode_arrow_schema, ArrowWriter, ARROW_SCHEMA_META_KEY};
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;

use crate::error::{ReduceError, Result};
use crate::fields::{csv_header, Shape, Unit, FIELDS, MAX_COMPONENTS};
use crate::output::{AtomicFile, RunInfo, Sink};
use crate::record::RmpRecord;

/// Rows per row group: 64 Ki, a few MB of compressed columns.
pub const ROW_GROUP_ROWS: usize = 1 << 16;

/// Rows buffered in the Arrow builders before they go to the encoder.
pub const BATCH_ROWS: usize = 8192;

/// The zstd level. Measured on a 600 s, 500 Hz demo log (300 000 rows), against
/// level 3: a file 8 % larger, the run 1.5x faster (the writer thread is the
/// slower side at 3) and 20 MB less memory (the writer keeps one zstd context
/// per column).
const ZSTD_LEVEL: i32 = 1;

/// The prefix of the provenance keys in the file's key-value metadata.
pub const METADATA_PREFIX: &str = "rmp.";

/// One column's values while they are buffered.
enum Column {
    Int(Int64Builder),
    Float(Float64Builder),
    Flag(BooleanBuilder),
    /// The label column: one value on every row.
    Label(StringBuilder, String),
}

impl Column {
    fn finish(&mut self) -> ArrayRef {
        match self {
            Self::Int(b) => Arc::new(b.finish()),
            Self::Float(b) => Arc::new(b.finish()),
            Self::Flag(b) => Arc::new(b.finish()),
            Self::Label(b, _) => Arc::new(b.finish()),
        }
    }
}

/// The Arrow schema of the Parquet output: [`csv_header`]'s columns, typed.
pub fn schema() -> Schema {
    let names = csv_header();
    let mut names = names.into_iter();
    let mut fields = Vec::with_capacity(names.len());
    let times = [
        ("Sample time, whole seconds (s)", "s"),
        ("Sample time, nanoseconds past the second (ns)", "ns"),
        ("Log time of the source joint-state message (ns)", "ns"),
    ];
    for (description, unit) in times {
        let name = names.next().unwrap_or_default();
        fields.push(described(
            ArrowField::new(name, DataType::Int64, false),
            description,
            Unit::All(unit),
            0,
        ));
    }
    for f in FIELDS {
        let data_type = if f.shape == Shape::Flag {
            DataType::Boolean
        } else {
            DataType::Float64
        };
        for k in 0..f.shape.count() {
            let name = names.next().unwrap_or_default();
            fields.push(described(
                ArrowField::new(name, data_type.clone(), false),
                f.description,
                f.unit,
                k,
            ));
        }
    }
    Schema::new(fields)
}

/// `field` with its `description` and the `unit` of its component `k` as
/// Arrow field metadata.
fn described(field: ArrowField, description: &str, unit: Unit, k: usize) -> ArrowField {
    let mut metadata = HashMap::from([("description".to_string(), description.to_string())]);
    if let Some(unit) = unit.of(k) {
        metadata.insert("unit".to_string(), unit.to_string());
    }
    field.with_metadata(metadata)
}

/// A constant string column before the others, naming each row's source
/// when many outputs make one dataset (`log`: the log's name).
#[derive(Debug, Clone)]
pub struct Label {
    /// Column name.
    pub column: String,
    /// Its value on every row.
    pub value: String,
}

/// Writes rows to a Parquet file, atomically.
pub struct ParquetSink {
    writer: ArrowWriter<File>,
    out: AtomicFile,
    dest: PathBuf,
    schema: SchemaRef,
    columns: Vec<Column>,
    rows: usize,
}

impl ParquetSink {
    /// Starts writing `dest` (a temporary file until [`Sink::finish`]).
    ///
    /// # Errors
    /// The file cannot be created.
    pub fn create(dest: &Path) -> Result<Self> {
        Self::create_labelled(dest, None)
    }

    /// As [`Self::create`], with a [`Label`] column first when given.
    ///
    /// # Errors
    /// The file cannot be created; the label's column name is one of the
    /// CSV's.
    pub fn create_labelled(dest: &Path, label: Option<Label>) -> Result<Self> {
        let mut fields: Vec<ArrowField> = schema().fields().iter().map(|f| f.as_ref().clone()).collect();
        let mut props = WriterProperties::builder();
        if let Some(l) = &label {
            if fields.iter().any(|f| f.name() == &l.column) {
                return Err(ReduceError::InvalidOptions(format!(
                    "the label column '{}' is already an output column",
                    l.column
                )));
            }
            let field = described(
                ArrowField::new(&l.column, DataType::Utf8, false),
                "The source of the row",
                Unit::None,
                0,
            );
            fields.insert(0, field);
            // one value throughout: a dictionary of one entry
            props = props.set_column_dictionary_enabled(ColumnPath::from(l.column.as_str()), true);
        }
        let mut out = AtomicFile::create(dest)?;
        let file = out.take_file()?;
        let schema = Arc::new(Schema::new(fields));
        let level = ZstdLevel::try_new(ZSTD_LEVEL).map_err(|e| parquet_err(dest, e))?;
        let props = props
            .set_compression(Compression::ZSTD(level))
            .set_max_row_group_row_count(Some(ROW_GROUP_ROWS))
            // measured values rarely repeat: plain encoding, zstd does the rest
            .set_dictionary_enabled(false)
            .build();
        // the Arrow schema is embedded by `finish`, with the run's provenance
        let options = ArrowWriterOptions::new()
            .with_properties(props)
            .with_skip_arrow_metadata(true);
        let writer =
            ArrowWriter::try_new_with_options(file, schema.clone(), options).map_err(|e| parquet_err(dest, e))?;
        let mut label = label;
        let columns = schema
            .fields()
            .iter()
            .map(|f| match f.data_type() {
                DataType::Int64 => Column::Int(Int64Builder::with_capacity(BATCH_ROWS)),
                DataType::Boolean => Column::Flag(BooleanBuilder::with_capacity(BATCH_ROWS)),
                DataType::Utf8 => {
                    Column::Label(StringBuilder::new(), label.take().map(|l| l.value).unwrap_or_default())
                }
                _ => Column::Float(Float64Builder::with_capacity(BATCH_ROWS)),
            })
            .collect();
        Ok(Self {
            writer,
            out,
            dest: dest.to_path_buf(),
            schema,
            columns,
            rows: 0,
        })
    }

    /// Hands the buffered rows to the encoder.
    fn flush_batch(&mut self) -> Result<()> {
        if self.rows == 0 {
            return Ok(());
        }
        let arrays: Vec<ArrayRef> = self.columns.iter_mut().map(Column::finish).collect();
        let batch = RecordBatch::try_new(self.schema.clone(), arrays)
            .map_err(|e| ReduceError::Output(format!("Parquet output {}: {e}", self.dest.display())))?;
        self.writer.write(&batch).map_err(|e| parquet_err(&self.dest, e))?;
        self.rows = 0;
        Ok(())
    }
}

fn parquet_err(dest: &Path, e: impl std::fmt::Display) -> ReduceError {
    ReduceError::Output(format!("Parquet output {}: {e}", dest.display()))
}

/// `t` (ns) as Parquet's signed 64-bit integer.
fn signed(t: u64, what: &str) -> Result<i64> {
    i64::try_from(t)
        .map_err(|_| ReduceError::Output(format!("{what} {t} ns is past the int64 range of the Parquet output")))
}

impl Sink for ParquetSink {
    type Output = ();

    fn write(&mut self, record: &RmpRecord, _frame: &str) -> Result<()> {
        let times = [
            signed(record.stamp / 1_000_000_000, "the sample time")?,
            signed(record.stamp % 1_000_000_000, "the sample time")?,
            signed(record.log_time, "the log time")?,
        ];
        let mut columns = self.columns.iter_mut().peekable();
        if let Some(Column::Label(b, value)) = columns.next_if(|c| matches!(c, Column::Label(..))) {
            b.append_value(&*value);
        }
        for t in times {
            if let Some(Column::Int(b)) = columns.next() {
                b.append_value(t);
            }
        }
        let mut values = [0.0; MAX_COMPONENTS];
        for f in FIELDS {
            (f.values)(record, &mut values);
            for v in &values[..f.shape.count()] {
                match columns.next() {
                    Some(Column::Float(b)) => b.append_value(*v),
                    Some(Column::Flag(b)) => b.append_value(*v != 0.0),
                    _ => {
                        return Err(ReduceError::Output(
                            "the Parquet columns do not match the fields".into(),
                        ))
                    }
                }
            }
        }
        self.rows += 1;
        if self.rows == BATCH_ROWS {
            self.flush_batch()?;
        }
        Ok(())
    }

    fn finish(mut self, info: &RunInfo) -> Result<()> {
        self.flush_batch()?;
        let provenance: HashMap<String, String> = info
            .to_map()
            .into_iter()
            .map(|(k, v)| (format!("{METADATA_PREFIX}{k}"), v))
            .collect();
        let schema = Schema::new_with_metadata(self.schema.fields().clone(), provenance.clone());
        self.writer.append_key_value_metadata(KeyValue::new(
            ARROW_SCHEMA_META_KEY.to_string(),
            encode_arrow_schema(&schema),
        ));
        let mut provenance: Vec<(String, String)> = provenance.into_iter().collect();
        provenance.sort();
        for (k, v) in provenance {
            self.writer.append_key_value_metadata(KeyValue::new(k, v));
        }
        let ParquetSink { writer, out, dest, .. } = self;
        let file = writer.into_inner().map_err(|e| parquet_err(&dest, e))?;
        out.commit(file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::{Array, BooleanArray, Float64Array, Int64Array, RecordBatchReader};
    use nalgebra::{Matrix3, UnitQuaternion, Vector2, Vector3};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

    /// A record whose every value differs from the others' (`k` its index).
    fn record(k: u64) -> RmpRecord {
        let x = k as f64;
        RmpRecord {
            log_time: 1_700_000_000_000_000_000 + 10_000_000 * k,
            stamp: 1_700_000_000_000_000_000 + 10_000_000 * k + 7,
            mass: 49.25,
            com: Vector3::new(0.1 + x, -0.2, 0.68),
            measured_force: nalgebra::Vector3::repeat(f64::NAN),
            measured_cop: nalgebra::Vector3::repeat(f64::NAN),
            cop: if k % 3 == 2 {
                Vector3::from_element(f64::NAN)
            } else {
                Vector3::new(0.01 * x, 1e-7, 0.0)
            },
            inertia: Matrix3::new(3.0, 0.1, 0.2, 0.1, 2.5, -0.3, 0.2, -0.3, 1.0 + x),
            semi_axes: Vector3::new(0.5, 0.25, 0.125 * x),
            axes: Matrix3::identity(),
            orientation: UnitQuaternion::identity(),
            moment_gap: 0.25,
            leg_length: 0.68 - x * 1e-3,
            theta: 1.5,
            phi: f64::NAN,
            tilt: Vector2::new(0.07, -0.02 * x),
            coordinates: std::array::from_fn(|i| i as f64 * 0.5 - x / 3.0),
            angular_momentum: Vector3::new(-1.5, 2.0, 1e300),
            angular_velocity: Vector3::new(0.5, -0.25, x),
            flight: k % 3 == 2,
        }
    }

    fn read_back(path: &Path) -> (SchemaRef, Vec<RecordBatch>, Vec<KeyValue>, usize) {
        let file = File::open(path).unwrap();
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
        let meta = builder.metadata().clone();
        let kv = meta.file_metadata().key_value_metadata().cloned().unwrap_or_default();
        let reader = builder.build().unwrap();
        let schema = reader.schema();
        let batches: Vec<RecordBatch> = reader.map(|b| b.unwrap()).collect();
        (schema, batches, kv, meta.num_row_groups())
    }

    /// Every cell reads back as the CSV row writes it: the same column names
    /// in the same order, the same numbers bit for bit (NaN where the CSV has
    /// `nan`), the flag as a boolean; row groups of `ROW_GROUP_ROWS`; zstd.
    #[test]
    fn reads_back_as_the_csv_rows() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.parquet");
        let n = ROW_GROUP_ROWS + BATCH_ROWS + 5;
        let mut sink = ParquetSink::create(&path).unwrap();
        for k in 0..n as u64 {
            sink.write(&record(k), "world").unwrap();
        }
        assert!(!path.exists(), "nothing under the final name before finish");
        // streaming: the first row group is on disk, the rest within one group
        assert_eq!(sink.writer.flushed_row_groups().len(), 1);
        assert!(sink.writer.in_progress_rows() + sink.rows <= ROW_GROUP_ROWS);
        let info = RunInfo {
            robot: "rmp_humanoid".into(),
            samples: n as u64,
            ..RunInfo::default()
        };
        sink.finish(&info).unwrap();

        let (schema, batches, kv, row_groups) = read_back(&path);
        let names: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
        assert_eq!(names, csv_header());
        assert_eq!(row_groups, 2);
        let meta = parquet::file::reader::SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
        let column = parquet::file::reader::FileReader::metadata(&meta)
            .row_group(0)
            .column(5)
            .compression();
        assert!(matches!(column, Compression::ZSTD(_)), "{column:?}");
        let kv: HashMap<String, Option<String>> = kv.into_iter().map(|e| (e.key, e.value)).collect();
        assert_eq!(kv["rmp.robot"].as_deref(), Some("rmp_humanoid"));
        assert_eq!(kv["rmp.samples"].as_deref(), Some(n.to_string().as_str()));
        // the embedded Arrow schema alone (what pyarrow shows) has them too,
        // and each column's unit
        let embedded = KeyValue::new(ARROW_SCHEMA_META_KEY.to_string(), kv[ARROW_SCHEMA_META_KEY].clone());
        let arrow = parquet::arrow::parquet_to_arrow_schema(
            parquet::file::reader::FileReader::metadata(&meta)
                .file_metadata()
                .schema_descr(),
            Some(&vec![embedded]),
        )
        .unwrap();
        assert_eq!(arrow.metadata()["rmp.robot"], "rmp_humanoid");
        assert_eq!(arrow.metadata()["rmp.samples"], n.to_string());
        let unit = |name: &str| arrow.field_with_name(name).unwrap().metadata().get("unit").cloned();
        let expected = [
            ("timestamp_sec", Some("s")),
            ("log_time", Some("ns")),
            ("com_x", Some("m")),
            ("inertia_xy", Some("kg m^2")),
            ("orientation_w", Some("1")),
            ("coord_r1", Some("m")),
            ("coord_alpha", Some("rad")),
            ("coord_r_l", Some("m")),
            ("coord_phi", Some("rad")),
            ("coord_y_cop", Some("m")),
            ("angular_momentum_z", Some("N m s")),
            ("flight", None),
        ];
        for (name, want) in expected {
            assert_eq!(unit(name).as_deref(), want, "{name}");
        }

        let mut row = 0u64;
        let mut line = Vec::new();
        for batch in &batches {
            for i in 0..batch.num_rows() {
                line.clear();
                crate::fields::write_csv_row(&record(row), &mut line);
                let cells: Vec<String> = String::from_utf8(line.clone())
                    .unwrap()
                    .split(',')
                    .map(String::from)
                    .collect();
                assert_eq!(cells.len(), batch.num_columns());
                for (c, cell) in cells.iter().enumerate() {
                    let col = batch.column(c);
                    assert_eq!(col.null_count(), 0);
                    let got = if let Some(a) = col.as_any().downcast_ref::<Int64Array>() {
                        a.value(i).to_string()
                    } else if let Some(a) = col.as_any().downcast_ref::<BooleanArray>() {
                        u8::from(a.value(i)).to_string()
                    } else {
                        let v = col.as_any().downcast_ref::<Float64Array>().unwrap().value(i);
                        if v.is_nan() {
                            "nan".into()
                        } else {
                            v.to_string()
                        }
                    };
                    assert_eq!(&got, cell, "row {row} column {}", names[c]);
                }
                row += 1;
            }
        }
        assert_eq!(row, n as u64);
    }

    /// No row: a valid file with the schema and no rows.
    /// A label column comes first, the same value on every row, the other
    /// columns as without it; a label named like an output column is refused.
    #[test]
    fn label_column_names_every_row() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("labelled.parquet");
        let label = Label {
            column: "log".into(),
            value: "robot_a/run1.mcap".into(),
        };
        let mut sink = ParquetSink::create_labelled(&path, Some(label)).unwrap();
        let n = BATCH_ROWS + 3;
        for k in 0..n as u64 {
            sink.write(&record(k), "world").unwrap();
        }
        sink.finish(&RunInfo::default()).unwrap();
        let (schema, batches, _, _) = read_back(&path);
        let names: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
        assert_eq!(names[0], "log");
        assert_eq!(names[1..], csv_header()[..]);
        let mut rows = 0;
        for b in &batches {
            let logs = b.column(0).as_any().downcast_ref::<arrow_array::StringArray>().unwrap();
            assert!(logs.iter().all(|v| v == Some("robot_a/run1.mcap")));
            let com_x = b.column(names.iter().position(|c| c == "com_x").unwrap());
            let com_x = com_x.as_any().downcast_ref::<Float64Array>().unwrap();
            for (i, v) in com_x.values().iter().enumerate() {
                assert_eq!(*v, 0.1 + (rows + i) as f64);
            }
            rows += b.num_rows();
        }
        assert_eq!(rows, n);
        let clash = Label {
            column: "com_x".into(),
            value: String::new(),
        };
        let err = ParquetSink::create_labelled(&dir.path().join("x.parquet"), Some(clash))
            .err()
            .unwrap();
        assert!(err.to_string().contains("com_x"), "{err}");
        assert!(!dir.path().join("x.parquet").exists());
    }

    #[test]
    fn empty_output_is_valid() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("empty.parquet");
        ParquetSink::create(&path).unwrap().finish(&RunInfo::default()).unwrap();
        let (schema, batches, _, _) = read_back(&path);
        assert_eq!(schema.fields().len(), csv_header().len());
        assert_eq!(batches.iter().map(RecordBatch::num_rows).sum::<usize>(), 0);
    }

    /// A sink dropped without finishing leaves no file; a time past int64 is
    /// an error, not a wrapped value.
    #[test]
    fn failure_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.parquet");
        let mut sink = ParquetSink::create(&path).unwrap();
        let mut r = record(0);
        r.log_time = u64::MAX;
        let err = sink.write(&r, "world").unwrap_err().to_string();
        assert!(err.contains("log time") && err.contains("int64"), "{err}");
        drop(sink);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
