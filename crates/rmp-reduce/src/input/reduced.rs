//! Reading an rmp output back: an MCAP file's `/rmp/state` messages, a CSV
//! file or a Parquet file (feature `parquet`), told apart by their first
//! bytes, to the chosen columns as `f64` arrays (for `rmp-cli plot`).
//!
//! Columns are named as in the CSV header ([`csv_header`]): `com_x`,
//! `semi_axis_z`, `flight`, ... in every format. Flags read as `1.0` / `0.0`,
//! JSON `null` and CSV `nan` as NaN. Protobuf states are decoded through the
//! schema the file carries, JSON ones by name. Only the chosen columns are kept, so
//! memory grows with their number, not with the file's width. Extra columns
//! (a `log` column added by a fleet run, say) are ignored.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use prost_reflect::{DescriptorPool, DynamicMessage, MessageDescriptor, Value as ProtoValue};
use serde_json::Value;

use crate::error::{ReduceError, Result};
use crate::fields::{csv_header, Field, Shape, FIELDS};
use crate::input::mcap::{self as mcap_in, Flow, ReadFilter};
use crate::output::mcap::STATE_TOPIC;

/// The formats of an rmp output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReducedFormat {
    /// MCAP with `/rmp/state` messages (protobuf or JSON).
    Mcap,
    /// CSV with the [`csv_header`] columns.
    Csv,
    /// Parquet with the [`csv_header`] columns.
    Parquet,
}

/// Columns of an rmp output.
#[derive(Debug, Clone)]
pub struct Reduced {
    /// The file's format.
    pub format: ReducedFormat,
    /// Sample times (ns), one per row.
    pub stamps: Vec<u64>,
    /// The chosen columns, in the order asked, each with one value per row.
    pub columns: Vec<Vec<f64>>,
    /// The run's provenance ([`RunInfo::to_map`](crate::RunInfo::to_map)
    /// keys); empty for CSV, which has none.
    pub metadata: BTreeMap<String, String>,
    /// Damage that ended an MCAP read early (the rows before it are kept).
    pub damage: Option<String>,
}

/// The value columns (every CSV column but the times), with the field and
/// component each comes from.
fn value_columns() -> Vec<(String, &'static Field, usize)> {
    let names = csv_header();
    let fields = FIELDS.iter().flat_map(|f| (0..f.shape.count()).map(move |k| (f, k)));
    names
        .into_iter()
        .skip(3)
        .zip(fields)
        .map(|(n, (f, k))| (n, f, k))
        .collect()
}

fn not_rmp(path: &Path, why: impl std::fmt::Display) -> ReduceError {
    ReduceError::MalformedLog(format!("{} is not an rmp output: {why}", path.display()))
}

/// Reads the columns `names` (CSV names) of the rmp output at `path`.
///
/// # Errors
/// The file cannot be read; it is not an rmp MCAP, CSV or Parquet output (or
/// Parquet without the `parquet` feature); it lacks one of `names`; a value
/// does not parse; `names` holds a name that is no rmp column.
pub fn read_columns(path: &Path, names: &[&str]) -> Result<Reduced> {
    let known = value_columns();
    for n in names {
        if !known.iter().any(|(k, _, _)| k == n) {
            return Err(ReduceError::InvalidOptions(format!(
                "'{n}' is not a column of the rmp outputs"
            )));
        }
    }
    let mut file = File::open(path).map_err(|e| ReduceError::io_at("open", path, e))?;
    if file.metadata().is_ok_and(|m| m.is_dir()) {
        return Err(ReduceError::io_kind(
            std::io::ErrorKind::IsADirectory,
            format!("{} is a directory, not an rmp output", path.display()),
        ));
    }
    let mut head = Vec::with_capacity(16);
    (&mut file)
        .take(16)
        .read_to_end(&mut head)
        .map_err(|e| ReduceError::io_at("read", path, e))?;
    if head.starts_with(mcap::MAGIC) {
        read_mcap(path, names, &known)
    } else if head.starts_with(b"PAR1") {
        read_parquet(path, file, names)
    } else if head.starts_with(b"timestamp_sec,") {
        file.seek(SeekFrom::Start(0))
            .map_err(|e| ReduceError::io_at("read", path, e))?;
        read_csv(path, file, names)
    } else {
        Err(not_rmp(
            path,
            "it is neither MCAP nor Parquet, nor CSV with the rmp header (timestamp_sec,...)",
        ))
    }
}

fn read_csv(path: &Path, file: File, names: &[&str]) -> Result<Reduced> {
    let mut lines = BufReader::new(file).lines();
    let header = match lines.next() {
        Some(Ok(h)) => h,
        Some(Err(e)) => return Err(ReduceError::io_at("read", path, e)),
        None => return Err(not_rmp(path, "it is empty")),
    };
    let header: Vec<&str> = header.split(',').collect();
    let position = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| not_rmp(path, format!("its CSV header has no column '{name}'")))
    };
    let sec = position("timestamp_sec")?;
    let nsec = position("timestamp_nsec")?;
    let wanted: Vec<usize> = names.iter().map(|n| position(n)).collect::<Result<_>>()?;
    let mut out = Reduced {
        format: ReducedFormat::Csv,
        stamps: Vec::new(),
        columns: vec![Vec::new(); names.len()],
        metadata: BTreeMap::new(),
        damage: None,
    };
    for (i, line) in lines.enumerate() {
        let line = line.map_err(|e| ReduceError::io_at("read", path, e))?;
        let line_no = i + 2;
        if line.is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != header.len() {
            return Err(ReduceError::MalformedLog(format!(
                "{} line {line_no}: {} cells where the header has {}",
                path.display(),
                cells.len(),
                header.len()
            )));
        }
        let bad = |c: usize| {
            ReduceError::MalformedLog(format!(
                "{} line {line_no}: column '{}' holds '{}', not a number",
                path.display(),
                header[c],
                cells[c]
            ))
        };
        let s: u64 = cells[sec].parse().map_err(|_| bad(sec))?;
        let ns: u64 = cells[nsec].parse().map_err(|_| bad(nsec))?;
        out.stamps.push(stamp(s, ns).ok_or_else(|| bad(sec))?);
        for (col, &c) in out.columns.iter_mut().zip(&wanted) {
            col.push(cells[c].parse::<f64>().map_err(|_| bad(c))?);
        }
    }
    Ok(out)
}

/// `sec` s + `nsec` ns in ns, if it fits.
fn stamp(sec: u64, nsec: u64) -> Option<u64> {
    sec.checked_mul(1_000_000_000)?.checked_add(nsec)
}

/// One `/rmp/state` message, decoded.
enum StateMessage {
    Json(Value),
    Protobuf(DynamicMessage),
}

impl StateMessage {
    /// The sample time (ns), if the message has a valid one.
    fn stamp(&self) -> Option<u64> {
        match self {
            Self::Json(msg) => {
                let time = |key: &str| msg.get("timestamp").and_then(|t| t.get(key)).and_then(Value::as_u64);
                stamp(time("sec")?, time("nsec")?)
            }
            Self::Protobuf(msg) => {
                let ts = msg.get_field_by_name("timestamp")?;
                let ts = ts.as_message()?;
                let sec = ts.get_field_by_name("seconds")?.as_i64()?;
                let nsec = ts.get_field_by_name("nanos")?.as_i32()?;
                if !(0..1_000_000_000).contains(&nsec) {
                    return None;
                }
                stamp(u64::try_from(sec).ok()?, nsec as u64)
            }
        }
    }

    /// The value of component `k` of `field`: flags as `1.0` / `0.0`, JSON
    /// `null` as NaN.
    fn value(&self, field: &Field, k: usize) -> Option<f64> {
        match self {
            Self::Json(msg) => json_value(msg, field, k),
            Self::Protobuf(msg) => protobuf_value(msg, field, k),
        }
    }
}

fn json_value(msg: &Value, field: &Field, k: usize) -> Option<f64> {
    let mut v = msg;
    if let Some(g) = field.group {
        v = v.get(g)?;
    }
    v = v.get(field.name)?;
    let v = match field.shape {
        Shape::Scalar | Shape::Flag => v,
        Shape::Array(_) => v.get(k)?,
        shape => v.get(shape.components()[k])?,
    };
    match v {
        Value::Null => Some(f64::NAN),
        Value::Bool(b) => Some(if *b { 1.0 } else { 0.0 }),
        other => other.as_f64(),
    }
}

fn protobuf_value(msg: &DynamicMessage, field: &Field, k: usize) -> Option<f64> {
    let number = |v: &ProtoValue| match v {
        ProtoValue::F64(x) => Some(*x),
        ProtoValue::Bool(b) => Some(if *b { 1.0 } else { 0.0 }),
        _ => None,
    };
    let group;
    let parent = match field.group {
        Some(g) => {
            group = msg.get_field_by_name(g)?;
            group.as_message()?
        }
        None => msg,
    };
    let v = parent.get_field_by_name(field.name)?;
    match field.shape {
        Shape::Scalar | Shape::Flag => number(&v),
        Shape::Array(_) => number(v.as_list()?.get(k)?),
        shape => number(&*v.as_message()?.get_field_by_name(shape.components()[k])?),
    }
}

/// The message type of a protobuf `/rmp/state` channel, from its schema (a
/// `FileDescriptorSet`) and schema name; kept while the schema stays the same.
#[derive(Default)]
struct ProtobufSchema {
    data: Vec<u8>,
    message: Option<MessageDescriptor>,
}

impl ProtobufSchema {
    fn message(&mut self, path: &Path, name: &str, data: &[u8]) -> Result<MessageDescriptor> {
        if let Some(m) = self
            .message
            .as_ref()
            .filter(|m| self.data == data && m.full_name() == name)
        {
            return Ok(m.clone());
        }
        // prost-reflect 0.16 panics (an index out of bounds while labelling
        // its error) on some invalid descriptor sets: such a schema is one
        // more that is not a descriptor set.
        let decoded = std::panic::catch_unwind(|| DescriptorPool::decode(data)).map_err(|_| {
            not_rmp(
                path,
                format!("its {STATE_TOPIC} schema is not a valid protobuf FileDescriptorSet"),
            )
        })?;
        let pool = decoded.map_err(|e| {
            not_rmp(
                path,
                format!("its {STATE_TOPIC} schema is not a protobuf FileDescriptorSet ({e})"),
            )
        })?;
        let message = pool
            .get_message_by_name(name)
            .ok_or_else(|| not_rmp(path, format!("its {STATE_TOPIC} schema does not define '{name}'")))?;
        self.data = data.to_vec();
        self.message = Some(message.clone());
        Ok(message)
    }
}

fn read_mcap(path: &Path, names: &[&str], known: &[(String, &'static Field, usize)]) -> Result<Reduced> {
    let wanted: Vec<(&'static Field, usize)> = names
        .iter()
        .filter_map(|n| known.iter().find(|(k, _, _)| k == n).map(|(_, f, k)| (*f, *k)))
        .collect();
    let mut out = Reduced {
        format: ReducedFormat::Mcap,
        stamps: Vec::new(),
        columns: vec![Vec::new(); names.len()],
        metadata: mcap_metadata(path)?,
        damage: None,
    };
    let filter = ReadFilter {
        topics: Some(BTreeSet::from([STATE_TOPIC.to_string()])),
        ..ReadFilter::default()
    };
    let mut schema = ProtobufSchema::default();
    let report = mcap_in::read_messages(path, &filter, &mut |_, _| {}, |m| {
        let at = || format!("{} {STATE_TOPIC} message {}", path.display(), m.index + 1);
        let malformed = |e: &dyn std::fmt::Display| ReduceError::MalformedLog(format!("{}: {e}", at()));
        let msg = match m.message_encoding {
            "json" => StateMessage::Json(serde_json::from_slice(m.data).map_err(|e| malformed(&e))?),
            "protobuf" => {
                let desc = schema.message(path, m.schema_name, m.schema_data)?;
                StateMessage::Protobuf(DynamicMessage::decode(desc, m.data).map_err(|e| malformed(&e))?)
            }
            other => {
                return Err(not_rmp(
                    path,
                    format!("its {STATE_TOPIC} is encoded as '{other}', not protobuf or json"),
                ))
            }
        };
        let t = msg
            .stamp()
            .ok_or_else(|| ReduceError::MalformedLog(format!("{}: no valid timestamp", at())))?;
        out.stamps.push(t);
        for ((field, k), (col, name)) in wanted.iter().zip(out.columns.iter_mut().zip(names)) {
            let v = msg
                .value(field, *k)
                .ok_or_else(|| ReduceError::MalformedLog(format!("{}: no number for {name}", at())))?;
            col.push(v);
        }
        Ok(Flow::Continue)
    })?;
    if out.stamps.is_empty() {
        return Err(match report.damage {
            Some(d) => not_rmp(path, format!("no {STATE_TOPIC} message could be read ({d})")),
            None => not_rmp(path, format!("it has no {STATE_TOPIC} messages")),
        });
    }
    out.damage = report.damage;
    Ok(out)
}

/// The `rmp` metadata record of an MCAP output (empty if it has none or the
/// summary is damaged: the states are what counts).
fn mcap_metadata(path: &Path) -> Result<BTreeMap<String, String>> {
    let (mut file, size) = mcap_in::open_mcap(path)?;
    let Some(summary) = mcap_in::read_summary(&mut file, size) else {
        return Ok(BTreeMap::new());
    };
    let Some(index) = summary.metadata_indexes.iter().find(|i| i.name == "rmp") else {
        return Ok(BTreeMap::new());
    };
    // opcode (1 byte), length (8), body
    if index.length < 9 || index.offset.saturating_add(index.length) > size || index.length > 1 << 24 {
        return Ok(BTreeMap::new());
    }
    let mut record = vec![0u8; index.length as usize];
    let read = file
        .seek(SeekFrom::Start(index.offset))
        .and_then(|_| file.read_exact(&mut record));
    if read.is_err() {
        return Ok(BTreeMap::new());
    }
    Ok(match mcap::parse_record(record[0], &record[9..]) {
        Ok(mcap::records::Record::Metadata(m)) => m.metadata,
        _ => BTreeMap::new(),
    })
}

#[cfg(feature = "parquet")]
fn read_parquet(path: &Path, file: File, names: &[&str]) -> Result<Reduced> {
    use arrow_array::cast::AsArray;
    use arrow_array::types::{Float32Type, Float64Type, Int64Type, UInt64Type};
    use arrow_array::Array;
    use arrow_schema::DataType;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ProjectionMask;

    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| not_rmp(path, e))?;
    let metadata = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .into_iter()
        .flatten()
        .filter_map(|kv| {
            let key = kv.key.strip_prefix(crate::output::parquet::METADATA_PREFIX)?;
            Some((key.to_string(), kv.value.clone().unwrap_or_default()))
        })
        .collect();
    let schema = builder.schema().clone();
    let index = |name: &str| {
        schema
            .index_of(name)
            .map_err(|_| not_rmp(path, format!("its Parquet schema has no column '{name}'")))
    };
    let all: Vec<&str> = ["timestamp_sec", "timestamp_nsec"]
        .into_iter()
        .chain(names.iter().copied())
        .collect();
    let indices: Vec<usize> = all.iter().map(|n| index(n)).collect::<Result<_>>()?;
    let mask = ProjectionMask::roots(builder.parquet_schema(), indices.iter().copied());
    let reader = builder
        .with_projection(mask)
        .build()
        .map_err(|e| ReduceError::MalformedLog(format!("{}: {e}", path.display())))?;
    let mut out = Reduced {
        format: ReducedFormat::Parquet,
        stamps: Vec::new(),
        columns: vec![Vec::new(); names.len()],
        metadata,
        damage: None,
    };
    let bad_type = |name: &str, t: &DataType| not_rmp(path, format!("its column '{name}' is {t}, not a number"));
    for batch in reader {
        let batch = batch.map_err(|e| ReduceError::MalformedLog(format!("{}: {e}", path.display())))?;
        let column = |name: &str| {
            batch
                .column_by_name(name)
                .ok_or_else(|| not_rmp(path, format!("its Parquet schema has no column '{name}'")))
        };
        let ints = |name: &str| -> Result<Vec<Option<u64>>> {
            let c = column(name)?;
            Ok(match c.data_type() {
                DataType::Int64 => c
                    .as_primitive::<Int64Type>()
                    .iter()
                    .map(|v| v.and_then(|v| u64::try_from(v).ok()))
                    .collect(),
                DataType::UInt64 => c.as_primitive::<UInt64Type>().iter().collect(),
                t => return Err(bad_type(name, t)),
            })
        };
        let (secs, nsecs) = (ints("timestamp_sec")?, ints("timestamp_nsec")?);
        for (row, (s, ns)) in secs.into_iter().zip(nsecs).enumerate() {
            let t = match (s, ns) {
                (Some(s), Some(ns)) => stamp(s, ns),
                _ => None,
            };
            out.stamps.push(t.ok_or_else(|| {
                ReduceError::MalformedLog(format!("{}: row {} has no valid timestamp", path.display(), row + 1))
            })?);
        }
        for (col, name) in out.columns.iter_mut().zip(names) {
            let c = column(name)?;
            let nan = f64::NAN;
            match c.data_type() {
                DataType::Float64 => col.extend(c.as_primitive::<Float64Type>().iter().map(|v| v.unwrap_or(nan))),
                DataType::Float32 => {
                    col.extend(c.as_primitive::<Float32Type>().iter().map(|v| v.map_or(nan, f64::from)))
                }
                DataType::Int64 => col.extend(
                    c.as_primitive::<Int64Type>()
                        .iter()
                        .map(|v| v.map_or(nan, |v| v as f64)),
                ),
                DataType::Boolean => col.extend(
                    c.as_boolean()
                        .iter()
                        .map(|v| v.map_or(nan, |b| if b { 1.0 } else { 0.0 })),
                ),
                t => return Err(bad_type(name, t)),
            }
        }
    }
    Ok(out)
}

#[cfg(not(feature = "parquet"))]
fn read_parquet(path: &Path, _file: File, _names: &[&str]) -> Result<Reduced> {
    Err(ReduceError::InvalidOptions(format!(
        "{}: reading Parquet needs rmp-reduce's `parquet` feature",
        path.display()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The value columns are the CSV's, each with the component it names.
    #[test]
    fn value_columns_name_their_components() {
        let cols = value_columns();
        assert_eq!(cols.len() + 3, csv_header().len());
        let find = |n: &str| cols.iter().find(|(k, _, _)| k == n).map(|(_, f, k)| (f.name, *k));
        assert_eq!(find("semi_axis_z"), Some(("semi_axes", 2)));
        assert_eq!(find("inertia_yz"), Some(("inertia", 4)));
        assert_eq!(find("coord_r2"), Some(("coordinates", 1)));
        assert_eq!(find("flight"), Some(("flight", 0)));
    }

    /// The demo log reduced to each format (MCAP with protobuf and with
    /// JSON states) reads back as the records the reduction made, bit for bit
    /// (NaN as NaN), with the run's provenance.
    #[test]
    fn every_format_reads_back_the_records() {
        use crate::output::mcap::{McapOptions, StateEncoding};
        use crate::{reduce_log, reduce_to_records, FileSink, OutputFormat, ReduceOptions};
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../rmp-cli/data/demo.mcap");
        let opts = ReduceOptions::new(&demo);
        let (collected, _) = reduce_to_records(&opts, &mut |_| {}).unwrap();
        let records = collected.records;
        let names: Vec<String> = value_columns().into_iter().map(|(n, _, _)| n).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let dir = tempfile::tempdir().unwrap();
        let json = McapOptions {
            state_encoding: StateEncoding::Json,
            ..McapOptions::default()
        };
        let mut formats = vec![
            (OutputFormat::Mcap, "out.mcap", McapOptions::default()),
            (OutputFormat::Mcap, "json.mcap", json),
            (OutputFormat::Csv, "out.csv", McapOptions::default()),
        ];
        if cfg!(feature = "parquet") {
            formats.push((OutputFormat::Parquet, "out.parquet", McapOptions::default()));
        }
        for (format, name, mcap) in formats {
            let path = dir.path().join(name);
            reduce_log(
                &opts,
                || FileSink::create(&path, format, &mcap),
                &mut |_, _| {},
                &mut |_| {},
            )
            .unwrap();
            let got = read_columns(&path, &names).unwrap();
            assert_eq!(got.damage, None);
            assert_eq!(got.stamps.len(), records.len(), "{name}");
            if format != OutputFormat::Csv {
                assert_eq!(got.metadata.get("samples"), Some(&records.len().to_string()), "{name}");
            }
            let mut values = [0.0; crate::fields::MAX_COMPONENTS];
            for (row, r) in records.iter().enumerate() {
                assert_eq!(got.stamps[row], r.stamp);
                let mut c = 0;
                for f in FIELDS {
                    (f.values)(r, &mut values);
                    for v in &values[..f.shape.count()] {
                        let g = got.columns[c][row];
                        assert!(
                            g.to_bits() == v.to_bits() || (g.is_nan() && v.is_nan()),
                            "{name} row {row} {}: {g} vs {v}",
                            names[c]
                        );
                        c += 1;
                    }
                }
            }
        }
    }

    #[test]
    fn not_an_output_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let text = dir.path().join("notes.txt");
        std::fs::write(&text, "hello\n").unwrap();
        let err = read_columns(&text, &["com_x"]).unwrap_err().to_string();
        assert!(err.contains("is not an rmp output"), "{err}");
        let csv = dir.path().join("other.csv");
        std::fs::write(&csv, "timestamp_sec,timestamp_nsec,x\n1,2,3\n").unwrap();
        let err = read_columns(&csv, &["com_x"]).unwrap_err().to_string();
        assert!(err.contains("no column 'com_x'"), "{err}");
        let err = read_columns(&csv, &["nonsense"]).unwrap_err().to_string();
        assert!(err.contains("'nonsense' is not a column"), "{err}");
        let err = read_columns(dir.path(), &["com_x"]).unwrap_err().to_string();
        assert!(err.contains("is a directory"), "{err}");
    }

    /// A protobuf `/rmp/state` whose schema is no descriptor set, or does not
    /// define the schema's message, or a message that does not decode: each
    /// named.
    #[test]
    fn a_bad_protobuf_state_is_named() {
        use crate::output::protobuf::{state_descriptor_set, STATE_MESSAGE};
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, schema_name: &str, schema: &[u8], data: &[u8]| {
            let path = dir.path().join(name);
            let mut w = mcap::Writer::new(std::io::BufWriter::new(File::create(&path).unwrap())).unwrap();
            let s = w.add_schema(schema_name, "protobuf", schema).unwrap();
            let c = w.add_channel(s, STATE_TOPIC, "protobuf", &BTreeMap::new()).unwrap();
            let header = mcap::records::MessageHeader {
                channel_id: c,
                sequence: 0,
                log_time: 1,
                publish_time: 1,
            };
            w.write_to_known_channel(&header, data).unwrap();
            w.finish().unwrap();
            path
        };
        let good = state_descriptor_set();
        let cases = [
            (
                write("junk.mcap", STATE_MESSAGE, b"\xff\xff\xff", b""),
                "is not a protobuf FileDescriptorSet",
            ),
            (
                write("other.mcap", "rmp.Other", &good, b""),
                "does not define 'rmp.Other'",
            ),
            (
                write("cut.mcap", STATE_MESSAGE, &good, b"\x0a\x40"),
                "/rmp/state message 1",
            ),
        ];
        for (path, want) in cases {
            let err = read_columns(&path, &["com_x"]).unwrap_err().to_string();
            assert!(err.contains(want), "{err}");
        }
    }
}
