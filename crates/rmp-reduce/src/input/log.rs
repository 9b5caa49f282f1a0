//! Logs as ROS 2 users record them: an MCAP file, a `.db3` file (rosbag2's
//! sqlite3 storage) or a rosbag2 bag directory (`metadata.yaml` beside one or
//! more storage files, split by size or duration, read in the order the
//! metadata lists them).
//!
//! [`LogInput::open`] tells them apart (a directory; the MCAP magic; the
//! SQLite header) and [`LogInput::read_messages`] delivers their messages as
//! [`crate::input::mcap`] does for one MCAP file: one at a time, filtered by topic
//! and log time, damage part-way reported rather than fatal. Memory is bounded
//! by the largest message (sqlite) or chunk (MCAP), never by the bag's size.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use rusqlite::{Connection, OpenFlags};

use crate::error::{ReduceError, Result};
use crate::input::mcap::{self as mcap_in, Flow, MsgRef, ReadFilter, ReadReport};

/// The bag metadata file of a rosbag2 directory.
pub const BAG_METADATA: &str = "metadata.yaml";
/// Largest `metadata.yaml` read: 16 MiB (a long split bag lists many files).
const METADATA_LIMIT: u64 = 16 << 20;
/// The first 16 bytes of every SQLite 3 database.
const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";

/// How one storage file is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// MCAP (rosbag2's default since Iron).
    Mcap,
    /// sqlite3 (`.db3`, the default before Iron).
    Sqlite,
}

/// A topic of the log: name, message type and serialization.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name.
    pub name: String,
    /// Message type as recorded (`sensor_msgs/msg/JointState`).
    pub type_name: String,
    /// Serialization (`cdr`).
    pub encoding: String,
}

/// An opened log: its storage files in reading order.
#[derive(Debug, Clone)]
pub struct LogInput {
    path: PathBuf,
    files: Vec<(PathBuf, Storage)>,
}

impl LogInput {
    /// Opens `path`: a bag directory, an MCAP file or a `.db3` file.
    ///
    /// # Errors
    /// [`ReduceError::Io`] when it cannot be read, [`ReduceError::MalformedLog`]
    /// when it is none of the three (or its metadata is unreadable).
    pub fn open(path: &Path) -> Result<Self> {
        let meta = std::fs::metadata(path).map_err(|e| ReduceError::io_at("open", path, e))?;
        let files = if meta.is_dir() {
            bag_files(path)?
        } else {
            vec![(path.to_path_buf(), storage_of(path)?)]
        };
        Ok(Self {
            path: path.to_path_buf(),
            files,
        })
    }

    /// The path it was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The storage files, in reading order.
    pub fn files(&self) -> &[(PathBuf, Storage)] {
        &self.files
    }

    /// Total size of the storage files (bytes), the unit of the progress.
    pub fn size(&self) -> u64 {
        self.files
            .iter()
            .map(|(p, _)| std::fs::metadata(p).map_or(0, |m| m.len()))
            .sum()
    }

    /// Every topic of the log, or `None` when it is not known before reading
    /// (an MCAP file without a readable summary, as in a log cut short).
    ///
    /// # Errors
    /// A storage file cannot be read, or is not a rosbag2 sqlite database.
    pub fn topics(&self) -> Result<Option<Vec<TopicInfo>>> {
        let mut all: BTreeMap<String, TopicInfo> = BTreeMap::new();
        for (path, storage) in &self.files {
            let topics = match storage {
                Storage::Mcap => {
                    let (mut file, size) = mcap_in::open_mcap(path)?;
                    let Some(summary) = mcap_in::read_summary(&mut file, size) else {
                        return Ok(None);
                    };
                    summary
                        .channels
                        .values()
                        .map(|c| TopicInfo {
                            name: c.topic.clone(),
                            type_name: c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
                            encoding: c.message_encoding.clone(),
                        })
                        .collect()
                }
                Storage::Sqlite => sqlite_topics(&open_sqlite(path)?.conn, path)?
                    .into_values()
                    .collect::<Vec<_>>(),
            };
            for t in topics {
                all.entry(t.name.clone()).or_insert(t);
            }
        }
        Ok(Some(all.into_values().collect()))
    }

    /// Delivers the messages that pass `filter` to `on_message`, file after
    /// file; within a file in log-time order (indexed MCAP, sqlite) or file
    /// order (MCAP without an index). Damage in one file is reported and the
    /// next file is still read.
    ///
    /// # Errors
    /// A file cannot be opened or is not a log, or `on_message` failed.
    pub fn read_messages(
        &self,
        filter: &ReadFilter,
        progress: mcap_in::Progress<'_>,
        mut on_message: impl FnMut(MsgRef<'_>) -> Result<Flow>,
    ) -> Result<ReadReport> {
        let total = self.size();
        let mut done = 0u64;
        let mut report = ReadReport {
            indexed: true,
            ..Default::default()
        };
        let mut damage = Vec::new();
        let mut stopped = false;
        for (path, storage) in &self.files {
            let size = std::fs::metadata(path).map_or(0, |m| m.len());
            let offset = report.messages;
            let mut deliver = |m: MsgRef<'_>| {
                let flow = on_message(MsgRef {
                    index: offset + m.index,
                    ..m
                })?;
                stopped |= flow == Flow::Stop;
                Ok(flow)
            };
            let mut file_progress = |d: u64, _: u64| progress(done + d.min(size), total);
            let r = match storage {
                Storage::Mcap => mcap_in::read_messages(path, filter, &mut file_progress, &mut deliver),
                Storage::Sqlite => read_sqlite(path, filter, &mut file_progress, &mut deliver),
            }
            .map_err(|e| {
                if self.files.len() > 1 {
                    e.context(path.display())
                } else {
                    e
                }
            })?;
            report.messages += r.messages;
            report.indexed &= r.indexed;
            if let Some(d) = r.damage {
                damage.push(if self.files.len() > 1 {
                    format!("{}: {d}", file_name(path))
                } else {
                    d
                });
            }
            done += size;
            progress(done, total);
            if stopped {
                break;
            }
        }
        report.damage = (!damage.is_empty()).then(|| damage.join("; "));
        Ok(report)
    }
}

/// A log's name for its output files: a bag directory's name, a file's stem
/// (`run.mcap` -> `run`, `bag_dir/` -> `bag_dir`).
pub fn log_stem(log: &Path) -> String {
    let name = if log.is_dir() { log.file_name() } else { log.file_stem() };
    name.map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "log".into())
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// The storage of one file, by its first bytes.
fn storage_of(path: &Path) -> Result<Storage> {
    let mut head = [0u8; 16];
    let mut file = File::open(path).map_err(|e| ReduceError::io_at("open", path, e))?;
    let mut got = 0;
    while got < head.len() {
        match file.read(&mut head[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(ReduceError::io_at("read", path, e)),
        }
    }
    if got >= 8 && head[..8] == *mcap::MAGIC {
        Ok(Storage::Mcap)
    } else if got == 16 && head == *SQLITE_MAGIC {
        Ok(Storage::Sqlite)
    } else {
        Err(ReduceError::MalformedLog(format!(
            "{} is not an MCAP file nor a rosbag2 .db3 (it starts with neither the MCAP magic bytes nor the SQLite header){}",
            path.display(),
            if got == 0 { "; it is empty" } else { "" }
        )))
    }
}

/// The storage files of a bag directory, as its `metadata.yaml` lists them
/// (without one: its `.mcap` and `.db3` files in split order).
fn bag_files(dir: &Path) -> Result<Vec<(PathBuf, Storage)>> {
    let meta_path = dir.join(BAG_METADATA);
    let names = if meta_path.is_file() {
        metadata_file_paths(&meta_path)?
    } else {
        storage_files_in(dir)?
    };
    let mut files = Vec::with_capacity(names.len());
    for name in names {
        let p = dir.join(&name);
        if !p.is_file() {
            return Err(ReduceError::MalformedLog(format!(
                "{} lists {name}, which is not in the bag directory",
                meta_path.display()
            )));
        }
        files.push((p.clone(), storage_of(&p)?));
    }
    Ok(files)
}

/// `relative_file_paths` of a rosbag2 `metadata.yaml`; compressed bags are
/// refused with the command that decompresses them.
fn metadata_file_paths(meta_path: &Path) -> Result<Vec<String>> {
    let bad = |why: String| ReduceError::MalformedLog(format!("{}: {why}", meta_path.display()));
    let size = std::fs::metadata(meta_path)
        .map_err(|e| ReduceError::io_at("stat", meta_path, e))?
        .len();
    if size > METADATA_LIMIT {
        return Err(bad(format!("{size} bytes, more than a bag's metadata can be")));
    }
    let text = std::fs::read_to_string(meta_path).map_err(|e| ReduceError::io_at("read", meta_path, e))?;
    // rosbag2 never writes anchors; refusing them rules out alias bombs
    if text
        .lines()
        .any(|l| l.contains(" &") || l.contains(": *") || l.contains("- *"))
    {
        return Err(bad("YAML anchors or aliases, which rosbag2 never writes".into()));
    }
    let docs = yaml_rust2::YamlLoader::load_from_str(&text).map_err(|e| bad(format!("not YAML: {e}")))?;
    let info = docs
        .first()
        .map(|d| &d["rosbag2_bagfile_information"])
        .filter(|i| !i.is_badvalue())
        .ok_or_else(|| bad("no rosbag2_bagfile_information: not a rosbag2 metadata file".into()))?;
    let compression = info["compression_format"].as_str().unwrap_or("");
    if !compression.is_empty() {
        let mode = info["compression_mode"].as_str().unwrap_or("?");
        return Err(bad(format!(
            "the bag is compressed ({compression}, mode {mode}); decompress it first: `ros2 bag decompress {}`",
            meta_path.parent().unwrap_or(Path::new(".")).display()
        )));
    }
    let paths = info["relative_file_paths"]
        .as_vec()
        .ok_or_else(|| bad("no relative_file_paths list".into()))?;
    let names: Vec<String> = paths
        .iter()
        .map(|p| {
            p.as_str()
                .map(str::to_string)
                .ok_or_else(|| bad("a relative_file_paths entry is not a string".into()))
        })
        .collect::<Result<_>>()?;
    if names.is_empty() {
        return Err(bad("relative_file_paths is empty: the bag has no storage file".into()));
    }
    if let Some(n) = names.iter().find(|n| {
        Path::new(n)
            .components()
            .any(|c| !matches!(c, std::path::Component::Normal(_)))
    }) {
        return Err(bad(format!("{n} is not a file inside the bag directory")));
    }
    Ok(names)
}

/// A directory's `.mcap` / `.db3` files ordered by their split index
/// (`bag_2.mcap` before `bag_10.mcap`).
fn storage_files_in(dir: &Path) -> Result<Vec<String>> {
    let entries = std::fs::read_dir(dir).map_err(|e| ReduceError::io_at("read directory", dir, e))?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".mcap") || n.ends_with(".db3"))
        .collect();
    if names.is_empty() {
        return Err(ReduceError::MalformedLog(format!(
            "{} is a directory without {BAG_METADATA} or any .mcap/.db3 file: not a rosbag2 bag",
            dir.display()
        )));
    }
    let split_index = |n: &str| -> (u64, String) {
        let stem = n.rsplit_once('.').map_or(n, |(s, _)| s);
        let digits = stem.rsplit_once('_').map_or("", |(_, d)| d);
        (digits.parse().unwrap_or(0), n.to_string())
    };
    names.sort_by_key(|n| split_index(n));
    Ok(names)
}

/// An open `.db3`. A file cut short (shorter than its header says) is read
/// from a copy padded with zero pages, so that SQLite opens it and every page
/// that was written stays readable; `truncation` says so.
struct Sqlite {
    conn: Connection,
    truncation: Option<String>,
    _padded: Option<tempfile::NamedTempFile>,
}

fn open_sqlite(path: &Path) -> Result<Sqlite> {
    let open = |p: &Path| {
        Connection::open_with_flags(p, OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX)
            .map_err(|e| ReduceError::MalformedLog(format!("{}: cannot open as SQLite: {e}", path.display())))
    };
    let size = std::fs::metadata(path)
        .map_err(|e| ReduceError::io_at("stat", path, e))?
        .len();
    let Some((expected, truncation)) = sqlite_truncation(path, size) else {
        return Ok(Sqlite {
            conn: open(path)?,
            truncation: None,
            _padded: None,
        });
    };
    let pad = || -> std::io::Result<tempfile::NamedTempFile> {
        let mut copy = tempfile::NamedTempFile::new()?;
        std::io::copy(&mut File::open(path)?, copy.as_file_mut())?;
        copy.as_file().set_len(expected)?;
        Ok(copy)
    };
    let padded = pad().map_err(|e| {
        ReduceError::io(
            format!(
                "{} is cut short ({truncation}); cannot copy it to read it",
                path.display()
            ),
            e,
        )
    })?;
    Ok(Sqlite {
        conn: open(padded.path())?,
        truncation: Some(truncation),
        _padded: Some(padded),
    })
}

fn not_a_bag(path: &Path, e: impl std::fmt::Display) -> ReduceError {
    ReduceError::MalformedLog(format!("{} is not a readable rosbag2 .db3: {e}", path.display()))
}

/// The `topics` table: id to topic.
fn sqlite_topics(conn: &Connection, path: &Path) -> Result<BTreeMap<i64, TopicInfo>> {
    let mut stmt = conn
        .prepare("SELECT id, name, type, serialization_format FROM topics")
        .map_err(|e| not_a_bag(path, e))?;
    let rows = stmt
        .query_map([], |r| {
            Ok((
                r.get::<_, i64>(0)?,
                TopicInfo {
                    name: r.get(1)?,
                    type_name: r.get(2)?,
                    encoding: r.get(3)?,
                },
            ))
        })
        .map_err(|e| not_a_bag(path, e))?;
    rows.collect::<rusqlite::Result<_>>().map_err(|e| not_a_bag(path, e))
}

/// The size the SQLite header gives and "truncated: N of M bytes", when the
/// file is shorter (a recording cut short; not for headers claiming more than
/// 64 times the file).
fn sqlite_truncation(path: &Path, size: u64) -> Option<(u64, String)> {
    let mut head = [0u8; 32];
    File::open(path).ok()?.read_exact(&mut head).ok()?;
    let page_size = match u16::from_be_bytes([head[16], head[17]]) {
        1 => 65_536,
        n => u64::from(n),
    };
    let pages = u64::from(u32::from_be_bytes([head[28], head[29], head[30], head[31]]));
    let expected = page_size * pages;
    (size < expected && expected / 64 <= size).then(|| (expected, format!("truncated: {size} of {expected} bytes")))
}

/// The messages of one `.db3` that pass `filter`, in timestamp order (in
/// recording order if the ordered query cannot start, as in a damaged file).
fn read_sqlite(
    path: &Path,
    filter: &ReadFilter,
    progress: mcap_in::Progress<'_>,
    on_message: &mut dyn FnMut(MsgRef<'_>) -> Result<Flow>,
) -> Result<ReadReport> {
    let mut report = ReadReport {
        indexed: true,
        ..Default::default()
    };
    let size = std::fs::metadata(path).map_or(0, |m| m.len());
    let Sqlite {
        conn,
        truncation,
        _padded,
    } = open_sqlite(path)?;
    let topics: BTreeMap<i64, TopicInfo> = sqlite_topics(&conn, path)?
        .into_iter()
        .filter(|(_, t)| filter.topics.as_ref().is_none_or(|f| f.contains(&t.name)))
        .collect();
    if topics.is_empty() {
        return Ok(report);
    }
    // the row ids run 1..=N: the largest gives the progress without a count
    // scan (none if it cannot be read)
    let last_id: i64 = conn
        .query_row("SELECT coalesce(max(id), 0) FROM messages", [], |r| r.get(0))
        .unwrap_or(0);
    let ids: Vec<String> = topics.keys().map(i64::to_string).collect();
    let select = format!(
        "SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({}) AND timestamp BETWEEN ?1 AND ?2",
        ids.join(",")
    );
    let to_i64 = |t: u64| i64::try_from(t).unwrap_or(i64::MAX);
    let bounds = [
        to_i64(filter.start.unwrap_or(0)),
        to_i64(filter.end.unwrap_or(u64::MAX)),
    ];
    let mut damage = None;
    for sql in [format!("{select} ORDER BY timestamp, id"), select] {
        damage = None;
        let mut stmt = match conn.prepare(&sql) {
            Ok(s) => s,
            Err(e) => {
                damage = Some(format!("cannot read the messages: {e}"));
                continue;
            }
        };
        let mut rows = match stmt.query(bounds) {
            Ok(r) => r,
            Err(e) => {
                damage = Some(format!("cannot read the messages: {e}"));
                continue;
            }
        };
        loop {
            let row = match rows.next() {
                Ok(Some(row)) => row,
                Ok(None) => break,
                Err(e) => {
                    damage = Some(format!("after {} messages: {e}", report.messages));
                    break;
                }
            };
            let fields = (|| -> rusqlite::Result<(i64, i64, &[u8])> {
                Ok((row.get(0)?, row.get(1)?, row.get_ref(2)?.as_blob()?))
            })();
            let (topic_id, timestamp, data) = match fields {
                Ok(f) => f,
                Err(e) => {
                    damage = Some(format!("message {} is malformed: {e}", report.messages));
                    break;
                }
            };
            let Some(topic) = topics.get(&topic_id) else { continue };
            let flow = on_message(MsgRef {
                topic: &topic.name,
                schema_name: &topic.type_name,
                schema_encoding: "ros2msg",
                schema_data: &[],
                message_encoding: &topic.encoding,
                log_time: u64::try_from(timestamp).unwrap_or(0),
                data,
                index: report.messages,
            })?;
            report.messages += 1;
            if report.messages.is_multiple_of(4096) && last_id > 0 {
                progress(
                    (size as f64 * (report.messages as f64 / last_id as f64).min(1.0)) as u64,
                    size,
                );
            }
            if flow == Flow::Stop {
                break;
            }
        }
        // the ordered query failed before its first message: try recording order
        if damage.is_none() || report.messages > 0 {
            break;
        }
    }
    report.damage = match (truncation, damage) {
        (Some(t), Some(d)) => Some(format!("{t}; {d}")),
        (t, d) => t.or(d),
    };
    progress(size, size);
    Ok(report)
}
