//! Streaming MCAP input with bounded memory.
//!
//! [`read_messages`] hands every message of the requested topics (and log-time
//! range) to a callback, one at a time:
//!
//! - **Indexed** when the file has a readable summary with chunk indexes: the
//!   summary's chunk indexes skip chunks that hold none of the requested topics
//!   or lie outside the time range, and messages come in log-time order
//!   (`mcap::sans_io::IndexedReader`); while the messages of one chunk are
//!   handled, the next is read, decompressed and CRC-checked on a second
//!   thread (on Unix).
//! - **Linear scan** otherwise (no summary, no chunk index, or a damaged
//!   footer, as in a log cut short): records are read front to back in file
//!   order (`mcap::sans_io::MessageReader`).
//!
//! Memory is bounded by the largest chunk or record (capped at
//! [`RECORD_LIMIT`]), never by the file size: each read request is also capped
//! at [`READ_CAP`] bytes, so a record that claims a huge length makes the reader
//! run into the end of the file instead of allocating what it claims.
//!
//! Damage part-way through (a truncated file, a bad chunk, a CRC mismatch) is
//! not an error: the messages before it have been delivered, and the damage is
//! returned in [`ReadReport::damage`] for the caller to report.

use std::collections::BTreeSet;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use mcap::sans_io::decompressor::{DecompressResult, Decompressor};
use mcap::sans_io::indexed_reader::{IndexedReadEvent, IndexedReader, IndexedReaderOptions, ReadOrder};
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::error::{ReduceError, Result};
use crate::input::mcap_records::{check_record, parse_channel, parse_message, parse_schema, Cursor};

/// Largest record or (de)compressed chunk accepted: 256 MiB.
pub const RECORD_LIMIT: usize = 256 << 20;
/// Largest single read handed to the sans-io readers: 4 MiB.
pub const READ_CAP: usize = 4 << 20;

/// Which messages to deliver.
#[derive(Debug, Clone, Default)]
pub struct ReadFilter {
    /// Topics to deliver; `None` for all.
    pub topics: Option<BTreeSet<String>>,
    /// Inclusive lower bound on the log time (ns).
    pub start: Option<u64>,
    /// Inclusive upper bound on the log time (ns).
    pub end: Option<u64>,
}

impl ReadFilter {
    fn accepts(&self, topic: &str, log_time: u64) -> bool {
        self.topics.as_ref().is_none_or(|t| t.contains(topic))
            && self.start.is_none_or(|s| log_time >= s)
            && self.end.is_none_or(|e| log_time <= e)
    }
}

/// One message, borrowed for the duration of the callback.
#[derive(Debug, Clone, Copy)]
pub struct MsgRef<'a> {
    /// Topic.
    pub topic: &'a str,
    /// Schema name (e.g. `sensor_msgs/msg/JointState`), empty if schemaless.
    pub schema_name: &'a str,
    /// Schema encoding (e.g. `ros2msg`).
    pub schema_encoding: &'a str,
    /// Schema data (a `.msg` text, a protobuf `FileDescriptorSet`, ...),
    /// empty if schemaless.
    pub schema_data: &'a [u8],
    /// Message encoding (e.g. `cdr`).
    pub message_encoding: &'a str,
    /// Log time (ns).
    pub log_time: u64,
    /// Serialized message.
    pub data: &'a [u8],
    /// 0-based index of this message among those delivered.
    pub index: u64,
}

/// What the callback wants next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keep reading.
    Continue,
    /// Stop reading now (not an error).
    Stop,
}

/// How a read went.
#[derive(Debug, Clone, Default)]
pub struct ReadReport {
    /// Messages delivered to the callback.
    pub messages: u64,
    /// Whether the summary's index was used.
    pub indexed: bool,
    /// The damage that ended the read early (truncation, corruption), if any.
    pub damage: Option<String>,
}

/// Progress callback: (bytes processed, file size).
pub type Progress<'a> = &'a mut dyn FnMut(u64, u64);

/// Checks that `path` exists, is readable and starts with the MCAP magic.
/// Returns the open file and its size.
pub fn open_mcap(path: &Path) -> Result<(File, u64)> {
    let mut file = File::open(path).map_err(|e| ReduceError::io_at("open", path, e))?;
    let meta = file.metadata().map_err(|e| ReduceError::io_at("stat", path, e))?;
    if meta.is_dir() {
        return Err(ReduceError::io_kind(
            std::io::ErrorKind::IsADirectory,
            format!("{} is a directory, not an MCAP file", path.display()),
        ));
    }
    let size = meta.len();
    let mut magic = [0u8; 8];
    let mut got = 0;
    while got < magic.len() {
        let n = file
            .read(&mut magic[got..])
            .map_err(|e| ReduceError::io_at("read", path, e))?;
        if n == 0 {
            break;
        }
        got += n;
    }
    if got < magic.len() || magic != mcap::MAGIC {
        return Err(ReduceError::MalformedLog(format!(
            "{} is not an MCAP file (it does not start with the MCAP magic bytes)",
            path.display()
        )));
    }
    file.seek(SeekFrom::Start(0))
        .map_err(|e| ReduceError::io_at("read", path, e))?;
    Ok((file, size))
}

/// Checks every record of the summary section (lengths within records, see
/// [`crate::input::mcap_records`]) before the `mcap` crate parses them. `false`
/// for no summary, a bad footer or a malformed record.
fn summary_is_sane(file: &mut File, size: u64) -> bool {
    // magic (8) | ... | footer record: opcode 0x02, length 20, summary start, summary offset start, crc | magic (8)
    const FOOTER: u64 = 1 + 8 + 20;
    if size < 8 + FOOTER + 8 {
        return false;
    }
    let footer_at = size - 8 - FOOTER;
    let mut footer = [0u8; FOOTER as usize + 8];
    if file
        .seek(SeekFrom::Start(footer_at))
        .and_then(|_| file.read_exact(&mut footer))
        .is_err()
    {
        return false;
    }
    if footer[0] != 0x02 || &footer[FOOTER as usize..] != mcap::MAGIC {
        return false;
    }
    let mut c = Cursor::new(&footer[9..]);
    let Some(summary_start) = c.u64() else {
        return false;
    };
    if summary_start == 0 {
        return false; // no summary section
    }
    if summary_start < 8 || summary_start > footer_at || footer_at - summary_start > RECORD_LIMIT as u64 {
        return false;
    }
    let mut section = vec![0u8; (footer_at - summary_start) as usize];
    if file
        .seek(SeekFrom::Start(summary_start))
        .and_then(|_| file.read_exact(&mut section))
        .is_err()
    {
        return false;
    }
    let mut c = Cursor::new(&section);
    while c.remaining() > 0 {
        let (Some(op), Some(len)) = (c.take(1), c.u64()) else {
            return false;
        };
        let Some(body) = usize::try_from(len).ok().and_then(|n| c.take(n)) else {
            return false;
        };
        if check_record(op[0], body).is_err() {
            return false;
        }
    }
    true
}

/// Reads the summary section, or `None` if there is none or it is unreadable
/// (as in a truncated file) or malformed.
pub fn read_summary(file: &mut File, size: u64) -> Option<mcap::Summary> {
    if !summary_is_sane(file, size) {
        return None;
    }
    file.seek(SeekFrom::Start(0)).ok()?;
    let mut reader = SummaryReader::new_with_options(
        SummaryReaderOptions::default()
            .with_file_size(size)
            .with_record_length_limit(RECORD_LIMIT),
    );
    while let Some(event) = reader.next_event() {
        match event {
            Ok(SummaryReadEvent::ReadRequest(need)) => {
                let buf = reader.insert(need.min(READ_CAP));
                let n = read_retrying(file, buf).ok()?;
                reader.notify_read(n);
            }
            Ok(SummaryReadEvent::SeekRequest(to)) => {
                let pos = file.seek(to).ok()?;
                reader.notify_seeked(pos);
            }
            Err(_) => return None,
        }
    }
    reader.finish()
}

fn read_retrying(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match file.read(buf) {
            Ok(n) => return Ok(n),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        }
    }
}

/// Delivers the messages of `path` that pass `filter` to `on_message`, in
/// log-time order when indexed, in file order otherwise.
///
/// Errors (returned as `Err`): the file cannot be opened or is not MCAP, or
/// `on_message` failed. Damage part-way is reported in [`ReadReport::damage`].
pub fn read_messages(
    path: &Path,
    filter: &ReadFilter,
    progress: Progress<'_>,
    mut on_message: impl FnMut(MsgRef<'_>) -> Result<Flow>,
) -> Result<ReadReport> {
    let (mut file, size) = open_mcap(path)?;
    if let Some(summary) = read_summary(&mut file, size) {
        if !summary.chunk_indexes.is_empty()
            && summary
                .chunk_indexes
                .iter()
                .all(|c| c.chunk_start_offset.saturating_add(c.chunk_length) <= size)
        {
            return read_indexed(&mut file, size, &summary, filter, progress, &mut on_message);
        }
    }
    file.seek(SeekFrom::Start(0))
        .map_err(|e| ReduceError::io_at("read", path, e))?;
    read_linear(&mut file, size, filter, progress, &mut on_message)
}

fn read_indexed(
    file: &mut File,
    size: u64,
    summary: &mcap::Summary,
    filter: &ReadFilter,
    progress: Progress<'_>,
    on_message: &mut dyn FnMut(MsgRef<'_>) -> Result<Flow>,
) -> Result<ReadReport> {
    let mut report = ReadReport {
        indexed: true,
        ..Default::default()
    };
    let mut options = IndexedReaderOptions::new()
        .with_order(ReadOrder::LogTime)
        .with_record_length_limit(RECORD_LIMIT);
    if let Some(topics) = &filter.topics {
        options = options.include_topics(topics.iter().cloned());
    }
    if let Some(start) = filter.start {
        options = options.starting_at(start);
    }
    if let Some(end) = filter.end {
        options = options.ending_at(end);
    }
    if let (Some(s), Some(e)) = (filter.start, filter.end) {
        if s > e {
            return Ok(report);
        }
    }
    let mut reader = match IndexedReader::new_with_options(summary, options) {
        Ok(r) => r,
        Err(e) => {
            report.damage = Some(format!("unusable chunk index: {e}"));
            return Ok(report);
        }
    };
    let expected_crc = Arc::new(AtomicU64::new(NO_CRC));
    let prefetched = Arc::new(Mutex::new(Prefetched::default()));
    for compression in [Compression::Zstd, Compression::Lz4] {
        let checking = CrcCheckingDecompressor {
            compression,
            expected_crc: Arc::clone(&expected_crc),
            decoder: ChunkDecoder::default(),
            prefetched: Arc::clone(&prefetched),
        };
        if let Err(e) = reader.add_decompressor(checking) {
            report.damage = Some(format!("cannot set up chunk decompression: {e}"));
            return Ok(report);
        }
    }
    // the chunk after the one being reduced is decompressed on a second thread
    std::thread::scope(|scope| {
        let mut prefetcher = Prefetcher::start(scope, file, summary, filter);
        let mut buffer = Vec::new();
        while let Some(event) = reader.next_event() {
            match event {
                Ok(IndexedReadEvent::ReadChunkRequest { offset, length }) => {
                    let end = offset.checked_add(length as u64);
                    if end.is_none_or(|e| e > size) || length > RECORD_LIMIT {
                        report.damage = Some(format!("chunk at byte {offset} runs past the end of the file"));
                        break;
                    }
                    buffer.resize(length, 0);
                    let read = file
                        .seek(SeekFrom::Start(offset))
                        .and_then(|_| file.read_exact(&mut buffer));
                    if let Err(e) = read {
                        report.damage = Some(format!("cannot read chunk at byte {offset}: {e}"));
                        break;
                    }
                    progress(offset.saturating_add(length as u64), size);
                    let index = summary
                        .chunk_indexes
                        .iter()
                        .find(|c| c.compressed_data_offset().ok() == Some(offset));
                    let mut start = offset;
                    if let Some(index) = index {
                        start = index.chunk_start_offset;
                        if index.uncompressed_size > RECORD_LIMIT as u64 {
                            report.damage = Some(format!(
                                "corrupt chunk at byte {start}: uncompressed size {} over the limit",
                                index.uncompressed_size
                            ));
                            break;
                        }
                        match stored_chunk_crc(file, index) {
                            Ok(crc) if index.compression.is_empty() => {
                                if let Err(e) = check_crc(crc, &buffer) {
                                    report.damage = Some(format!("corrupt chunk at byte {start}: {e}"));
                                    break;
                                }
                            }
                            Ok(crc) => {
                                expected_crc.store(crc.map_or(NO_CRC, u64::from), Ordering::Relaxed);
                                if let Some(p) = prefetcher.as_mut() {
                                    p.hand_over(offset, &prefetched);
                                }
                            }
                            Err(e) => {
                                report.damage = Some(format!("cannot read chunk at byte {start}: {e}"));
                                break;
                            }
                        }
                    }
                    // compressed chunks are decompressed once, here, by a
                    // CrcCheckingDecompressor that checks the CRC as it goes
                    let inserted = reader.insert_chunk_record_data(offset, &buffer);
                    expected_crc.store(NO_CRC, Ordering::Relaxed);
                    if let Err(e) = inserted {
                        report.damage = Some(format!("corrupt chunk at byte {start}: {e}"));
                        break;
                    }
                }
                Ok(IndexedReadEvent::Message { header, data }) => {
                    let Some(channel) = summary.channels.get(&header.channel_id) else {
                        report.damage = Some(format!("message references unknown channel {}", header.channel_id));
                        break;
                    };
                    // IndexedReader's topic filter lets everything through when
                    // none of the requested topics is in the log: filter again
                    if !filter.accepts(&channel.topic, header.log_time) {
                        continue;
                    }
                    let schema = channel.schema.as_deref();
                    let msg = MsgRef {
                        topic: &channel.topic,
                        schema_name: schema.map_or("", |s| s.name.as_str()),
                        schema_encoding: schema.map_or("", |s| s.encoding.as_str()),
                        schema_data: schema.map_or(&[][..], |s| &s.data),
                        message_encoding: &channel.message_encoding,
                        log_time: header.log_time,
                        data,
                        index: report.messages,
                    };
                    report.messages += 1;
                    if on_message(msg)? == Flow::Stop {
                        return Ok(report);
                    }
                }
                Err(e) => {
                    report.damage = Some(format!("corrupt data: {e}"));
                    break;
                }
            }
        }
        Ok(report)
    })
}

/// No CRC to check (the chunk's CRC is 0, "not computed" in the MCAP spec).
const NO_CRC: u64 = u64::MAX;

/// The CRC of a chunk's uncompressed records as stored in its header, which
/// `IndexedReader` never reads: corrupt compressed data could otherwise decode
/// into plausible garbage. `None` for a CRC of 0 ("not computed").
fn stored_chunk_crc(file: &mut File, index: &mcap::records::ChunkIndex) -> std::io::Result<Option<u32>> {
    let mut crc_bytes = [0u8; 4];
    file.seek(SeekFrom::Start(index.chunk_start_offset + CHUNK_CRC_AT))?;
    file.read_exact(&mut crc_bytes)?;
    Ok(stored_crc(crc_bytes))
}

/// Where a chunk record's CRC is, from the record's start: opcode (1),
/// length (8), start (8), end (8), uncompressed size (8), then the CRC (4).
const CHUNK_CRC_AT: u64 = 33;

/// A stored CRC's bytes: `None` for 0 ("not computed").
fn stored_crc(bytes: [u8; 4]) -> Option<u32> {
    let crc = u32::from_le_bytes(bytes);
    (crc != 0).then_some(crc)
}

/// `Err` naming both CRCs when `data`'s differs from `expected`.
fn check_crc(expected: Option<u32>, data: &[u8]) -> std::result::Result<(), String> {
    let Some(expected) = expected else {
        return Ok(());
    };
    let actual = crc32fast::hash(data);
    if actual != expected {
        return Err(format!("CRC mismatch (stored {expected:08x}, computed {actual:08x})"));
    }
    Ok(())
}

/// A chunk compression that rosbag2 and the MCAP writers use.
#[derive(Debug, Clone, Copy)]
enum Compression {
    Zstd,
    Lz4,
}

/// Decompresses a whole chunk in one call and checks its CRC over the output
/// in the same pass, so that each chunk is decompressed exactly once.
///
/// `IndexedReader` hands a decompressor the whole compressed chunk and an
/// output buffer of the chunk's uncompressed size; the CRC to expect is set
/// in `expected_crc` just before each chunk is inserted. The zstd context is
/// made once, for every chunk.
struct CrcCheckingDecompressor {
    compression: Compression,
    expected_crc: Arc<AtomicU64>,
    decoder: ChunkDecoder,
    /// The chunk's records, decompressed and CRC-checked by the
    /// [`Prefetcher`], if it has them; the buffer stays for reuse.
    prefetched: Arc<Mutex<Prefetched>>,
}

/// Decompresses whole chunks; the zstd context is made on the first zstd
/// chunk and kept.
#[derive(Default)]
struct ChunkDecoder {
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

impl ChunkDecoder {
    /// Decompresses `src` (`compression`) into `dst`; the bytes written.
    fn decode(&mut self, compression: Compression, src: &[u8], dst: &mut [u8]) -> std::result::Result<usize, String> {
        match compression {
            Compression::Zstd => {
                let context = match &mut self.zstd {
                    Some(context) => context,
                    None => self
                        .zstd
                        .insert(zstd::bulk::Decompressor::new().map_err(|e| format!("zstd: {e}"))?),
                };
                context.decompress_to_buffer(src, dst).map_err(|e| format!("zstd: {e}"))
            }
            Compression::Lz4 => {
                let mut decoder = lz4::Decoder::new(src).map_err(|e| format!("lz4: {e}"))?;
                let mut wrote = 0;
                while wrote < dst.len() {
                    match decoder.read(&mut dst[wrote..]) {
                        Ok(0) => break,
                        Ok(n) => wrote += n,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                        Err(e) => return Err(format!("lz4: {e}")),
                    }
                }
                Ok(wrote)
            }
        }
    }
}

impl Decompressor for CrcCheckingDecompressor {
    fn next_read_size(&self) -> usize {
        0
    }

    fn decompress(&mut self, src: &[u8], dst: &mut [u8]) -> mcap::McapResult<DecompressResult> {
        let fail = |m: String| Err(mcap::McapError::DecompressionError(m));
        if let Ok(mut p) = self.prefetched.lock() {
            if p.ready && p.data.len() == dst.len() {
                p.ready = false;
                dst.copy_from_slice(&p.data);
                return Ok(DecompressResult {
                    consumed: src.len(),
                    wrote: dst.len(),
                });
            }
        }
        if src.is_empty() {
            return fail(format!(
                "the chunk decompresses to fewer bytes than its index says ({} missing)",
                dst.len()
            ));
        }
        let wrote = match self.decoder.decode(self.compression, src, dst) {
            Ok(n) => n,
            Err(e) => return fail(e),
        };
        if wrote != dst.len() {
            return fail(format!("decompressed to {wrote} bytes, the index says {}", dst.len()));
        }
        let expected = self.expected_crc.load(Ordering::Relaxed);
        let expected = u32::try_from(expected).ok();
        if let Err(e) = check_crc(expected, dst) {
            return fail(e);
        }
        Ok(DecompressResult {
            consumed: src.len(),
            wrote,
        })
    }

    fn reset(&mut self) -> mcap::McapResult<()> {
        Ok(())
    }

    fn name(&self) -> &'static str {
        match self.compression {
            Compression::Zstd => "zstd",
            Compression::Lz4 => "lz4",
        }
    }
}

/// A chunk's records decompressed ahead of the reader, for the
/// [`CrcCheckingDecompressor`] to take.
#[derive(Debug, Default)]
struct Prefetched {
    /// `data` holds the records of the chunk being inserted, CRC-checked.
    ready: bool,
    data: Vec<u8>,
}

/// A compressed chunk the reader may ask for.
#[derive(Debug, Clone, Copy)]
struct ChunkJob {
    /// Where its compressed records start (the offset the reader asks for).
    offset: u64,
    /// Where the chunk record starts (its CRC is 33 bytes in).
    chunk_start: u64,
    compressed: usize,
    uncompressed: usize,
    compression: Compression,
}

/// Decompresses, on a second thread, the chunk the reader will most likely
/// ask for next (the next one in file order that the filter keeps) while
/// the messages of the current one are handled. A chunk asked for out of
/// that order, or one whose prefetch failed (a read error, bad data, a CRC
/// mismatch), is decompressed in line as without a prefetcher, so that what
/// the reader delivers and the damage it reports do not change.
struct Prefetcher {
    jobs: std::sync::mpsc::SyncSender<(ChunkJob, Vec<u8>)>,
    done: std::sync::mpsc::Receiver<(u64, Vec<u8>, bool)>,
    /// The chunk being decompressed ahead.
    pending: Option<u64>,
    /// The compressed chunks the filter keeps, in file order.
    chunks: Vec<ChunkJob>,
    /// A buffer for the next job.
    spare: Vec<u8>,
}

impl Prefetcher {
    /// Starts the thread on the first chunk; `None` when there is nothing to
    /// prefetch or the file cannot be shared (positional reads are Unix-only).
    fn start<'scope>(
        scope: &'scope std::thread::Scope<'scope, '_>,
        file: &File,
        summary: &mcap::Summary,
        filter: &ReadFilter,
    ) -> Option<Self> {
        let keeps_topic = |c: &mcap::records::ChunkIndex| {
            filter.topics.as_ref().is_none_or(|topics| {
                c.message_index_offsets
                    .keys()
                    .any(|id| summary.channels.get(id).is_some_and(|ch| topics.contains(&ch.topic)))
            })
        };
        let mut chunks: Vec<ChunkJob> = summary
            .chunk_indexes
            .iter()
            .filter(|c| filter.start.is_none_or(|s| c.message_end_time >= s))
            .filter(|c| filter.end.is_none_or(|e| c.message_start_time <= e))
            .filter(|c| keeps_topic(c))
            .filter_map(|c| {
                let compression = match c.compression.as_str() {
                    "zstd" => Compression::Zstd,
                    "lz4" => Compression::Lz4,
                    _ => return None,
                };
                Some(ChunkJob {
                    offset: c.compressed_data_offset().ok()?,
                    chunk_start: c.chunk_start_offset,
                    compressed: usize::try_from(c.compressed_size).ok().filter(|&n| n <= RECORD_LIMIT)?,
                    uncompressed: usize::try_from(c.uncompressed_size)
                        .ok()
                        .filter(|&n| n <= RECORD_LIMIT)?,
                    compression,
                })
            })
            .collect();
        chunks.sort_by_key(|c| c.offset);
        if chunks.is_empty() || !cfg!(unix) {
            return None;
        }
        let file = file.try_clone().ok()?;
        let (jobs, job_rx) = std::sync::mpsc::sync_channel::<(ChunkJob, Vec<u8>)>(1);
        let (done_tx, done) = std::sync::mpsc::sync_channel(1);
        std::thread::Builder::new()
            .name("rmp-prefetch".into())
            .spawn_scoped(scope, move || {
                let mut decoder = ChunkDecoder::default();
                let mut compressed = Vec::new();
                for (job, mut data) in job_rx {
                    let ok = decompress_ahead(&file, &job, &mut decoder, &mut compressed, &mut data).is_some();
                    if done_tx.send((job.offset, data, ok)).is_err() {
                        break;
                    }
                }
            })
            .ok()?;
        let mut p = Self {
            jobs,
            done,
            pending: None,
            chunks,
            spare: Vec::new(),
        };
        p.request(0);
        Some(p)
    }

    fn request(&mut self, index: usize) {
        if let Some(&job) = self.chunks.get(index) {
            if self.jobs.send((job, std::mem::take(&mut self.spare))).is_ok() {
                self.pending = Some(job.offset);
            }
        }
    }

    /// The reader asks for the chunk at `offset`: puts its prefetched records
    /// (if that is the chunk decompressed ahead, and it went well) in
    /// `slot`, then starts on the chunk after it.
    fn hand_over(&mut self, offset: u64, slot: &Mutex<Prefetched>) {
        let Ok(mut slot) = slot.lock() else { return };
        slot.ready = false;
        if let Some(pending) = self.pending.take() {
            if let Ok((at, data, ok)) = self.done.recv() {
                if pending == offset && at == offset {
                    self.spare = std::mem::replace(&mut slot.data, data);
                    slot.ready = ok;
                } else {
                    self.spare = data;
                }
            }
        }
        drop(slot);
        let next = self.chunks.partition_point(|c| c.offset <= offset);
        self.request(next);
    }
}

/// Reads, decompresses and CRC-checks `job` into `data` (`None` on any
/// failure: the reader then does it in line and reports what went wrong).
fn decompress_ahead(
    file: &File,
    job: &ChunkJob,
    decoder: &mut ChunkDecoder,
    compressed: &mut Vec<u8>,
    data: &mut Vec<u8>,
) -> Option<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileExt;
        let mut crc = [0u8; 4];
        file.read_exact_at(&mut crc, job.chunk_start.checked_add(CHUNK_CRC_AT)?)
            .ok()?;
        compressed.resize(job.compressed, 0);
        file.read_exact_at(compressed, job.offset).ok()?;
        data.resize(job.uncompressed, 0);
        let wrote = decoder.decode(job.compression, compressed, data).ok()?;
        (wrote == data.len()).then_some(())?;
        check_crc(stored_crc(crc), data).ok()
    }
    #[cfg(not(unix))]
    {
        let _ = (file, job, decoder, compressed, data);
        None
    }
}

/// A channel of the linear scan.
#[derive(Debug, Clone)]
struct ChannelInfo {
    topic: String,
    schema_name: String,
    schema_encoding: String,
    schema_data: std::sync::Arc<[u8]>,
    message_encoding: String,
}

fn read_linear(
    file: &mut File,
    size: u64,
    filter: &ReadFilter,
    progress: Progress<'_>,
    on_message: &mut dyn FnMut(MsgRef<'_>) -> Result<Flow>,
) -> Result<ReadReport> {
    let mut report = ReadReport::default();
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_record_length_limit(RECORD_LIMIT)
            .with_validate_chunk_crcs(true),
    );
    type SchemaInfo = (String, String, std::sync::Arc<[u8]>);
    let mut schemas: std::collections::HashMap<u16, SchemaInfo> = std::collections::HashMap::new();
    let mut channels: std::collections::HashMap<u16, ChannelInfo> = std::collections::HashMap::new();
    let mut pos: u64 = 0;
    let mut last_progress: u64 = 0;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let remaining = size.saturating_sub(pos);
                let want = need
                    .clamp(1, READ_CAP)
                    .min(usize::try_from(remaining).unwrap_or(usize::MAX).max(1));
                let buf = reader.insert(want);
                let n = match read_retrying(file, buf) {
                    Ok(n) => n,
                    Err(e) => {
                        reader.notify_read(0);
                        report.damage = Some(format!("read error at byte {pos}: {e}"));
                        break;
                    }
                };
                reader.notify_read(n);
                pos += n as u64;
                if pos - last_progress > (1 << 20) || n == 0 {
                    progress(pos, size);
                    last_progress = pos;
                }
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                // the records that matter are parsed here, with every length
                // checked; the others are skipped unparsed
                let bad = |what: &str| format!("corrupt {what} record near byte {pos}");
                match opcode {
                    0x03 => match parse_schema(data) {
                        Some((id, name, encoding, schema)) if check_record(opcode, data).is_ok() => {
                            schemas.insert(id, (name.to_string(), encoding.to_string(), schema.into()));
                        }
                        _ => {
                            report.damage = Some(bad("schema"));
                            break;
                        }
                    },
                    0x04 => match parse_channel(data) {
                        Some((id, schema_id, topic, encoding)) if check_record(opcode, data).is_ok() => {
                            let (schema_name, schema_encoding, schema_data) =
                                schemas.get(&schema_id).cloned().unwrap_or_default();
                            channels.insert(
                                id,
                                ChannelInfo {
                                    topic: topic.to_string(),
                                    schema_name,
                                    schema_encoding,
                                    schema_data,
                                    message_encoding: encoding.to_string(),
                                },
                            );
                        }
                        _ => {
                            report.damage = Some(bad("channel"));
                            break;
                        }
                    },
                    0x05 => {
                        let Some((channel_id, log_time, payload)) = parse_message(data) else {
                            report.damage = Some(bad("message"));
                            break;
                        };
                        let Some(channel) = channels.get(&channel_id) else {
                            report.damage = Some(format!(
                                "a message near byte {pos} references unknown channel {channel_id}"
                            ));
                            break;
                        };
                        if !filter.accepts(&channel.topic, log_time) {
                            continue;
                        }
                        let msg = MsgRef {
                            topic: &channel.topic,
                            schema_name: &channel.schema_name,
                            schema_encoding: &channel.schema_encoding,
                            schema_data: &channel.schema_data,
                            message_encoding: &channel.message_encoding,
                            log_time,
                            data: payload,
                            index: report.messages,
                        };
                        report.messages += 1;
                        if on_message(msg)? == Flow::Stop {
                            return Ok(report);
                        }
                    }
                    0x0F => break, // data end: every message has been read
                    _ => {}
                }
            }
            Err(e) => {
                let what = match e {
                    mcap::McapError::UnexpectedEof => "truncated: the file ends in the middle of a record".to_string(),
                    other => format!("corrupt data near byte {pos}: {other}"),
                };
                report.damage = Some(what);
                break;
            }
        }
    }
    progress(size, size);
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use std::io::Write;

    fn write_log(path: &Path, chunked: bool, n: u64) {
        let f = std::io::BufWriter::new(File::create(path).unwrap());
        let mut w = mcap::WriteOptions::new()
            .use_chunks(chunked)
            .chunk_size(Some(2048))
            .compression(Some(mcap::Compression::Zstd))
            .create(f)
            .unwrap();
        let s = w
            .add_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
            .unwrap();
        let a = w.add_channel(s, "/a", "cdr", &BTreeMap::new()).unwrap();
        let b = w.add_channel(s, "/b", "cdr", &BTreeMap::new()).unwrap();
        for i in 0..n {
            let ch = if i % 2 == 0 { a } else { b };
            let payload = format!("message number {i:06} with some padding to fill chunks");
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: 1000 + i,
                publish_time: 1000 + i,
            };
            w.write_to_known_channel(&header, payload.as_bytes()).unwrap();
        }
        w.finish().unwrap();
    }

    fn collect(path: &Path, filter: &ReadFilter) -> (Vec<(String, u64)>, ReadReport) {
        let mut out = Vec::new();
        let report = read_messages(path, filter, &mut |_, _| {}, |m| {
            out.push((m.topic.to_string(), m.log_time));
            Ok(Flow::Continue)
        })
        .unwrap();
        (out, report)
    }

    #[test]
    fn indexed_and_linear_agree_and_filter() {
        let dir = tempfile::tempdir().unwrap();
        for chunked in [true, false] {
            let p = dir.path().join(format!("log{chunked}.mcap"));
            write_log(&p, chunked, 400);
            let filter = ReadFilter {
                topics: Some(["/a".to_string()].into_iter().collect()),
                start: Some(1100),
                end: Some(1199),
            };
            let (got, report) = collect(&p, &filter);
            assert_eq!(report.indexed, chunked);
            assert!(report.damage.is_none());
            let want: Vec<_> = (1100..=1199)
                .filter(|t| (t - 1000) % 2 == 0)
                .map(|t| ("/a".to_string(), t))
                .collect();
            assert_eq!(got, want);
        }
    }

    /// A chunked log read whole (the prefetcher decompressing each next
    /// chunk ahead) delivers every message in order; with bytes flipped in
    /// the compressed data of a middle chunk, the prefetch of that chunk
    /// fails and the reader, decompressing it in line, delivers exactly the
    /// messages before it and names the chunk.
    #[test]
    fn prefetched_chunks_read_as_in_line_ones() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("log.mcap");
        write_log(&p, true, 400);
        let (got, report) = collect(&p, &ReadFilter::default());
        assert!(report.indexed && report.damage.is_none());
        let all: Vec<_> = (0..400u64)
            .map(|i| (if i % 2 == 0 { "/a" } else { "/b" }.to_string(), 1000 + i))
            .collect();
        assert_eq!(got, all);
        let mut bytes = std::fs::read(&p).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert!(
            summary.chunk_indexes.len() >= 6,
            "{} chunks",
            summary.chunk_indexes.len()
        );
        let victim = &summary.chunk_indexes[summary.chunk_indexes.len() / 2];
        let data = victim.compressed_data_offset().unwrap() as usize;
        for b in &mut bytes[data + 8..data + 24] {
            *b ^= 0x5A;
        }
        let bad = dir.path().join("bad.mcap");
        std::fs::write(&bad, &bytes).unwrap();
        let (got, report) = collect(&bad, &ReadFilter::default());
        let before: Vec<_> = all
            .iter()
            .filter(|(_, t)| *t < victim.message_start_time)
            .cloned()
            .collect();
        assert_eq!(got, before);
        let damage = report.damage.expect("damage reported");
        assert!(
            damage.starts_with(&format!("corrupt chunk at byte {}", victim.chunk_start_offset)),
            "{damage}"
        );
    }

    #[test]
    fn truncated_log_yields_prefix_and_damage() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("full.mcap");
        write_log(&p, true, 2000);
        let bytes = std::fs::read(&p).unwrap();
        let cut = dir.path().join("cut.mcap");
        File::create(&cut)
            .unwrap()
            .write_all(&bytes[..bytes.len() * 7 / 10])
            .unwrap();
        let (got, report) = collect(&cut, &ReadFilter::default());
        assert!(!report.indexed);
        assert!(
            report.damage.as_deref().unwrap_or("").contains("truncated"),
            "{:?}",
            report.damage
        );
        assert!(got.len() > 1000 && got.len() < 2000, "{}", got.len());
        // a prefix, in order, with no gaps
        for (i, (_, t)) in got.iter().enumerate() {
            assert_eq!(*t, 1000 + i as u64);
        }
    }

    #[test]
    fn not_mcap_and_huge_record_lengths() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("junk.mcap");
        std::fs::write(&p, b"definitely not an mcap file").unwrap();
        let err = read_messages(&p, &ReadFilter::default(), &mut |_, _| {}, |_| Ok(Flow::Continue)).unwrap_err();
        assert!(err.to_string().contains("not an MCAP file"), "{err}");
        // magic, then a record claiming 2^62 bytes
        let mut bytes = mcap::MAGIC.to_vec();
        bytes.push(0x01);
        bytes.extend((1u64 << 62).to_le_bytes());
        bytes.extend([0u8; 64]);
        std::fs::write(&p, &bytes).unwrap();
        let r = read_messages(&p, &ReadFilter::default(), &mut |_, _| {}, |_| Ok(Flow::Continue)).unwrap();
        assert_eq!(r.messages, 0);
        assert!(r.damage.is_some());
        // a record claiming 200 MiB (under the limit) in a tiny file: runs into EOF
        let mut bytes = mcap::MAGIC.to_vec();
        bytes.push(0x01);
        bytes.extend((200u64 << 20).to_le_bytes());
        bytes.extend([0u8; 64]);
        std::fs::write(&p, &bytes).unwrap();
        let r = read_messages(&p, &ReadFilter::default(), &mut |_, _| {}, |_| Ok(Flow::Continue)).unwrap();
        assert!(r.damage.unwrap().contains("truncated"));
    }

    #[test]
    fn missing_file_is_an_error() {
        let err = read_messages(
            Path::new("/nonexistent/x.mcap"),
            &ReadFilter::default(),
            &mut |_, _| {},
            |_| Ok(Flow::Continue),
        )
        .unwrap_err();
        assert!(format!("{err:#}").contains("cannot open /nonexistent/x.mcap"));
    }
}
