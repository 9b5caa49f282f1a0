//! The reduction allocates nothing per sample, counted by a global
//! allocator on the reducing thread over whole reductions (read, decode,
//! interpolate, differentiate, reduce in blocks through `rmp-core`'s batch
//! path, write CSV) of logs of N and 2N samples. What does allocate is a run's setup (the model, the log's
//! summary, the reader, the output file) and the first samples (buffers
//! reaching their size).

// A global allocator is an `unsafe impl`: the one place the workspace's
// `unsafe_code = "deny"` gives way, to count allocations in tests.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use rmp_reduce::demo::{write_demo, SimOptions};
use rmp_reduce::output::csv::CsvSink;
use rmp_reduce::record::BLOCK;
use rmp_reduce::{reduce_log, ReduceOptions, RmpRecord, RunInfo, Sink};

/// Counts allocations and reallocations made on a thread while it counts.
struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    // try_with: a thread being torn down has no locals left
    let _ = COUNTING.try_with(|on| {
        if on.get() {
            let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        }
    });
}

// SAFETY: every call is passed on to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A sink that writes the CSV file and notes the allocation count at each
/// record, to say where allocations happen if there are any.
struct Noting {
    csv: CsvSink,
    at_write: Vec<u64>,
}

impl Sink for Noting {
    type Output = Vec<u64>;

    fn write(&mut self, record: &RmpRecord, frame: &str) -> rmp_reduce::Result<()> {
        let n = ALLOCATIONS.with(Cell::get);
        // the list has its room reserved before counting starts
        self.at_write.push(n);
        self.csv.write(record, frame)
    }

    fn finish(self, info: &RunInfo) -> rmp_reduce::Result<Vec<u64>> {
        self.csv.finish(info)?;
        Ok(self.at_write)
    }
}

/// (allocations of the whole reduction, records written, the count at each record).
fn count_reduction(log: &Path, out: &Path) -> (u64, u64, Vec<u64>) {
    let opts = ReduceOptions::new(log);
    let at_write = Vec::with_capacity(10_000);
    ALLOCATIONS.with(|n| n.set(0));
    COUNTING.with(|c| c.set(true));
    let result = reduce_log(
        &opts,
        || {
            Ok(Noting {
                csv: CsvSink::create(out)?,
                at_write,
            })
        },
        &mut |_, _| {},
        &mut |w| panic!("warning: {w}"),
    );
    COUNTING.with(|c| c.set(false));
    let (at_write, summary) = result.expect("the demo log reduces");
    (ALLOCATIONS.with(Cell::get), summary.info.samples, at_write)
}

/// Chunks of an MCAP file, from its summary.
fn chunks(log: &Path) -> u64 {
    let (mut file, size) = rmp_reduce::input::mcap::open_mcap(log).unwrap();
    let summary = rmp_reduce::input::mcap::read_summary(&mut file, size).expect("a summary");
    summary.chunk_indexes.len() as u64
}

/// The demo motion for 8 s and 16 s (800 and 1600 samples; one MCAP chunk
/// and two; full blocks of [`BLOCK`] samples and a last partial one): not
/// one allocation between consecutive records after the tenth, the second
/// chunk's load and every block's batch call included; the totals differ only by what the log's summary costs per
/// chunk index (the `mcap` crate's `ChunkIndex` holds a map and a string,
/// the reader copies them): at most 8 per chunk, against five or more per
/// sample before the pipeline reused its buffers.
#[test]
fn allocations_do_not_grow_with_the_samples() {
    let dir = tempfile::tempdir().unwrap();
    let mut runs = Vec::new();
    for seconds in [8.0, 16.0] {
        let log = dir.path().join(format!("demo_{seconds}.mcap"));
        let opts = SimOptions {
            duration: seconds,
            ..SimOptions::default()
        };
        write_demo(&log, &opts).unwrap();
        let (total, samples, at_write) = count_reduction(&log, &dir.path().join("out.csv"));
        // allocations between consecutive records, after the first ten
        let steady: u64 = at_write.windows(2).skip(10).map(|w| w[1] - w[0]).sum();
        runs.push((samples, chunks(&log), total, steady));
    }
    let [(n, chunks_short, short, steady_short), (n2, chunks_long, long, steady_long)] = runs[..] else {
        unreachable!()
    };
    assert!(n >= 790 && n2 >= 2 * n - 10, "{n} and {n2} samples");
    assert!(n % BLOCK as u64 != 0, "{n} samples: the last block is not partial");
    assert!(
        chunks_long > chunks_short && chunks_long >= 2,
        "{chunks_short} and {chunks_long} chunks"
    );
    assert!(short > 100, "the counter sees the setup's allocations: {short}");
    assert_eq!(
        (steady_short, steady_long),
        (0, 0),
        "allocations between records (after the first ten): {steady_short} in {n} samples, {steady_long} in {n2}"
    );
    assert!(
        long >= short && long - short <= 8 * (chunks_long - chunks_short),
        "{short} allocations reducing {n} samples ({chunks_short} chunks), {long} reducing {n2} ({chunks_long} chunks)"
    );
}
