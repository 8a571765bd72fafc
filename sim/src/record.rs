//! Recording an offline run (`Recorder`): record rows
//! (`halfcar_core::record`) streamed to a CSV file and an MCAP recording
//! as the run goes, and a bounded `Trace` for the pictures.
//!
//! The CSV is formatted and written by a thread of its own (`batch`), fed
//! with batches of rows through a bounded channel (the run waits only when
//! the writer is a whole queue behind), so the run and the formatting share
//! the machine's cores. Formatting costs two to three times the model step,
//! so a helper thread formats part of each large batch while the writer
//! writes the previous batch and formats the rest (`CsvSink`): when the run
//! waits for the writer, both cores work. Memory is bounded whatever the
//! duration. The header
//! is `name [unit]` per column; every number is written in the shortest
//! form that reads back to the same bits (integers without a fraction, e.g.
//! the step count; others as `zmij` prints them, e.g. `0.001`, `1.5e-7`;
//! `NaN`, `inf`, `-inf`), so equal text means equal bits.

use crate::batch::{Batched, Delivery, Sink, Sizes};
use crate::output::temporary_beside;
use crate::recording::layout::FlagBit;
use crate::recording::{Item, LogClock, McapRecorder, StateRecord, Written};
use crate::run::Observer;
use crate::trace::{column_name, Trace};
use anyhow::{anyhow, Context, Result};
use halfcar_core::record::{row, COLUMNS, ROW_LEN};
use halfcar_core::{AnyPlant, Input, Plant};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;
use std::time::Duration;

/// Rows per batch handed to the writer thread, batches in flight at most.
const SIZES: Sizes = Sizes {
    batch: 1024,
    in_flight: 4,
    idle: Duration::from_secs(1),
};

/// The CSV header line (without the newline).
pub fn csv_header() -> String {
    COLUMNS
        .iter()
        .map(|c| format!("{} [{}]", column_name(c), c.unit))
        .collect::<Vec<_>>()
        .join(",")
}

/// Append one row as a CSV line to `text`.
pub fn append_csv_row(text: &mut Vec<u8>, row: &[f64]) {
    let mut float = zmij::Buffer::new();
    let mut int = itoa::Buffer::new();
    for (i, &v) in row.iter().enumerate() {
        if i > 0 {
            text.push(b',');
        }
        text.extend_from_slice(number(v, &mut float, &mut int).as_bytes());
    }
    text.push(b'\n');
}

/// The text of one value: a whole number below 2^53 without a fraction
/// (keeping `-0` apart from `0`), anything else in its shortest form.
fn number<'a>(v: f64, float: &'a mut zmij::Buffer, int: &'a mut itoa::Buffer) -> &'a str {
    const EXACT: f64 = 9_007_199_254_740_992.0; // 2^53
                                                // `as` truncates: a cast both ways, not a call of `trunc`.
    if v.abs() < EXACT && (v as i64) as f64 == v && !(v == 0.0 && v.is_sign_negative()) {
        int.format(v as i64)
    } else if v.is_finite() {
        float.format_finite(v)
    } else if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

/// Rows below which a batch is formatted on the writer thread alone (the
/// small batches of a live run's CSV are not worth a hand-over).
const SPLIT_ROWS: usize = 256;

type Rows = Vec<[f64; ROW_LEN]>;

/// A thread of its own that formats the rows it is given, for as long as
/// the CSV is written. Long-lived, so the scheduler spreads it and the
/// writer over the cores (a thread started per batch stayed on the
/// writer's core, cache-hot, and the halves ran one after the other).
struct Helper {
    work: Option<SyncSender<(Rows, Vec<u8>)>>,
    done: Receiver<(Rows, Vec<u8>)>,
    thread: Option<JoinHandle<()>>,
}

impl Helper {
    /// `None` if no thread could be started (the writer then formats all).
    fn start() -> Option<Helper> {
        let (work, todo) = sync_channel::<(Rows, Vec<u8>)>(1);
        let (give, done) = sync_channel(1);
        let thread = std::thread::Builder::new()
            .name("halfcar-csv-2".into())
            .spawn(move || {
                for (rows, mut text) in todo {
                    text.clear();
                    append_csv_rows(&mut text, &rows);
                    if give.send((rows, text)).is_err() {
                        break;
                    }
                }
            })
            .ok()?;
        Some(Helper {
            work: Some(work),
            done,
            thread: Some(thread),
        })
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        self.work = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Writes record rows as CSV lines on the writer thread (and its helper).
///
/// A large batch is formatted in two parts, the last `share / SHARES` of
/// its rows on the helper, and written to the file while the next batch is
/// formatted: the writer writes the previous batch's text while the helper
/// formats its part of this one, then formats its own part. The share
/// follows the two threads' work (the writer's part includes the writes,
/// 0.2 to 8 ns per byte on this VM, from a fifth of a row's formatting to
/// several times it): one step more to the helper when its part was ready
/// before the writer's, one less when the writer had to wait for it. A
/// live run's file (`run --csv`, `client monitor --csv`) therefore trails
/// the run by up to one batch more, until `idle` (a second without a
/// batch) or the next batch writes it.
struct CsvSink {
    out: std::io::BufWriter<std::fs::File>,
    shown: String,
    helper: Option<Helper>,
    /// The helper's rows and text, when it does not have them.
    rows: Rows,
    spare: Vec<u8>,
    /// The text of the last batch, not written yet: the writer's part and
    /// the helper's.
    pending: [Vec<u8>; 2],
    /// The helper's share of a batch [1 / SHARES].
    share: usize,
    /// Bytes written so far [B].
    written: u64,
}

/// The unit of the helper's share of a batch, and its bounds.
const SHARES: usize = 64;
const SHARE_RANGE: std::ops::RangeInclusive<usize> = 8..=56;

fn append_csv_rows(text: &mut Vec<u8>, rows: &[[f64; ROW_LEN]]) {
    for r in rows {
        append_csv_row(text, r);
    }
}

impl CsvSink {
    /// A sink appending to `out` (`shown` in errors), `written` bytes in.
    fn new(out: std::io::BufWriter<std::fs::File>, shown: String, written: u64) -> CsvSink {
        CsvSink {
            out,
            shown,
            helper: Helper::start(),
            rows: Vec::new(),
            spare: Vec::new(),
            pending: Default::default(),
            share: SHARES / 2,
            written,
        }
    }

    /// Write the pending text to the file and start its writeback.
    fn write_pending(&mut self) -> Result<()> {
        for text in &mut self.pending {
            self.out
                .write_all(text)
                .with_context(|| format!("cannot write {}", self.shown))?;
            self.written += text.len() as u64;
            text.clear();
        }
        self.out
            .flush()
            .with_context(|| format!("cannot write {}", self.shown))?;
        start_writeback(self.out.get_ref(), self.written);
        Ok(())
    }

    /// Hand the last part of `rows` to the helper; returns where its part
    /// starts, `None` if this thread is to format them all (few rows, or
    /// no helper).
    fn hand_over(&mut self, rows: &[[f64; ROW_LEN]]) -> Option<usize> {
        if rows.len() < SPLIT_ROWS {
            return None;
        }
        let split = rows.len() - rows.len() * self.share / SHARES;
        let theirs = &rows[split..];
        let handed = self.helper.as_ref().is_some_and(|h| {
            let mut part = std::mem::take(&mut self.rows);
            part.clear();
            part.extend_from_slice(theirs);
            let text = std::mem::take(&mut self.spare);
            h.work
                .as_ref()
                .is_some_and(|w| w.send((part, text)).is_ok())
        });
        if !handed {
            self.helper = None;
        }
        handed.then_some(split)
    }

    /// The helper's text of its part of the batch, `theirs`, into
    /// `pending[1]`, and the next share; formats the part here if the
    /// helper stopped.
    fn take_back(&mut self, theirs: &[[f64; ROW_LEN]]) {
        let Some(helper) = self.helper.as_ref() else {
            return;
        };
        let (back, early) = match helper.done.try_recv() {
            Ok(back) => (Ok(back), true),
            Err(_) => (helper.done.recv(), false),
        };
        match back {
            Ok((part, text)) => {
                self.rows = part;
                self.spare = std::mem::replace(&mut self.pending[1], text);
                self.share = if early {
                    self.share + 1
                } else {
                    self.share - 1
                }
                .clamp(*SHARE_RANGE.start(), *SHARE_RANGE.end());
            }
            // It stopped: this thread does its part too.
            Err(_) => {
                self.helper = None;
                append_csv_rows(&mut self.pending[1], theirs);
            }
        }
    }
}

impl Sink for CsvSink {
    type Item = [f64; ROW_LEN];
    type Done = ();

    fn write(&mut self, rows: &[[f64; ROW_LEN]]) -> Result<()> {
        let split = self.hand_over(rows);
        self.write_pending()?;
        let (mine, theirs) = rows.split_at(split.unwrap_or(rows.len()));
        append_csv_rows(&mut self.pending[0], mine);
        if split.is_some() {
            self.take_back(theirs);
        } else {
            // Nothing runs beside the writes: no reason to hold them back.
            self.write_pending()?;
        }
        Ok(())
    }

    fn idle(&mut self) -> Result<()> {
        self.write_pending()
    }

    fn finish(mut self) -> Result<()> {
        self.write_pending()?;
        self.out
            .get_ref()
            .sync_data()
            .with_context(|| format!("cannot write {}", self.shown))
    }
}

/// Ask the kernel to start writing `file`'s first `end` bytes to disk now,
/// without waiting, so that the `sync_data` that completes the file has
/// only the tail left to wait for (it took 20 ms for the 56 MB of a 60 s
/// run when the whole file was left to it). Only whole pages: a page under
/// writeback cannot be written to until the disk has it, so the partial
/// last page, which the next batch appends to, is left alone (including it
/// made those appends wait ~10 ms each). Advisory: where it fails or does
/// not exist, `sync_data` still does all the work.
pub fn start_writeback(file: &std::fs::File, end: u64) {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        // SAFETY: `sysconf` and `sync_file_range` only read their integer
        // arguments; the descriptor is open while `file` is borrowed.
        unsafe {
            let page = u64::try_from(libc::sysconf(libc::_SC_PAGESIZE))
                .unwrap_or(4096)
                .max(1);
            let whole = (end / page * page) as libc::off64_t;
            if whole > 0 {
                libc::sync_file_range(file.as_raw_fd(), 0, whole, libc::SYNC_FILE_RANGE_WRITE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (file, end);
}

/// A CSV file of record rows, written by its own thread (`batch`, losing
/// nothing) under a temporary name and renamed to `path` by `finish` (so
/// it never looks complete before it is).
pub struct CsvRows {
    path: PathBuf,
    writer: Option<Batched<CsvSink>>,
}

impl CsvRows {
    /// Start a CSV at `path` (header written at once).
    pub fn create(path: &Path) -> Result<CsvRows> {
        let tmp = temporary_beside(path);
        let file = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot write {}", path.display()))?;
        let mut out = std::io::BufWriter::with_capacity(1 << 16, file);
        let header = format!("{}\n", csv_header());
        out.write_all(header.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
        let sink = CsvSink::new(out, path.display().to_string(), header.len() as u64);
        Ok(CsvRows {
            path: path.to_path_buf(),
            writer: Some(Batched::start(
                "halfcar-csv",
                sink,
                Delivery::Blocking,
                SIZES,
            )?),
        })
    }

    /// Append one row.
    pub fn push(&mut self, row: &[f64; ROW_LEN]) -> Result<()> {
        match self.writer.as_mut() {
            Some(w) => w.push(*row),
            None => Err(anyhow!("{} is finished", self.path.display())),
        }
    }

    /// Write the last rows, wait for the writer and put the file in place.
    pub fn finish(mut self) -> Result<PathBuf> {
        if let Some(w) = self.writer.take() {
            w.finish()?;
        }
        let tmp = temporary_beside(&self.path);
        std::fs::rename(&tmp, &self.path)
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        Ok(self.path.clone())
    }
}

impl Drop for CsvRows {
    fn drop(&mut self) {
        if let Some(mut w) = self.writer.take() {
            // Not finished: stop the writer and leave no file behind.
            w.abandon();
            let _ = std::fs::remove_file(temporary_beside(&self.path));
        }
    }
}

/// Records the start and every `every`-th step (and the last) of an
/// offline run, the same rows to each output it was given: a CSV, an MCAP
/// recording (both written on threads of their own, losing nothing), and
/// a bounded trace for the pictures.
pub struct Recorder {
    every: u64,
    last: u64,
    seq: u64,
    csv: Option<CsvRows>,
    mcap: Option<McapRecorder>,
    /// What the pictures read (`with_trace`).
    pub trace: Option<Trace>,
}

/// What a `Recorder` wrote.
#[derive(Clone, Debug, Default)]
pub struct RecorderFiles {
    /// The CSV.
    pub csv: Option<PathBuf>,
    /// The MCAP recording.
    pub mcap: Option<Written>,
}

impl Recorder {
    /// Record every `every`-th of `steps` steps (≥ 1), to nothing yet.
    pub fn new(steps: u64, every: u64) -> Recorder {
        Recorder {
            every: every.max(1),
            last: steps,
            seq: 0,
            csv: None,
            mcap: None,
            trace: None,
        }
    }

    /// Also to a CSV at `path`.
    pub fn with_csv(mut self, path: &Path) -> Result<Recorder> {
        self.csv = Some(CsvRows::create(path)?);
        Ok(self)
    }

    /// Also to an MCAP recording at `path` with the run's `metadata` and
    /// the meaning of the `flags` bits (docs/recording.md).
    pub fn with_mcap(
        mut self,
        path: &Path,
        metadata: &BTreeMap<String, String>,
        flags: &[FlagBit],
    ) -> Result<Recorder> {
        self.mcap = Some(McapRecorder::create(
            path,
            metadata,
            flags,
            LogClock::Simulated,
            Delivery::Blocking,
        )?);
        Ok(self)
    }

    /// Also keep a bounded trace (at most `trace::MAX_ROWS` rows, thinned).
    pub fn with_trace(mut self) -> Recorder {
        self.trace = Some(Trace::bounded(self.last / self.every + 2));
        self
    }

    fn record(&mut self, plant: &AnyPlant, input: &Input) -> Result<()> {
        let state = plant.state();
        let r = row(&plant.outputs().values(state), state, input);
        if let Some(csv) = self.csv.as_mut() {
            csv.push(&r)?;
        }
        if let Some(mcap) = self.mcap.as_mut() {
            self.seq += 1;
            mcap.push(Item::State(StateRecord::offline(self.seq, r)))?;
        }
        if let Some(trace) = self.trace.as_mut() {
            trace.push(&r);
        }
        Ok(())
    }

    /// Finish the trace and the files; what was written.
    pub fn finish(&mut self) -> Result<RecorderFiles> {
        if let Some(trace) = self.trace.as_mut() {
            trace.finish();
        }
        Ok(RecorderFiles {
            csv: self.csv.take().map(CsvRows::finish).transpose()?,
            mcap: self.mcap.take().map(McapRecorder::finish).transpose()?,
        })
    }
}

impl Observer for Recorder {
    fn start(&mut self, plant: &AnyPlant, input: &Input) -> Result<()> {
        self.record(plant, input)
    }

    fn step(&mut self, step: u64, plant: &AnyPlant, input: &Input) -> Result<()> {
        if step.is_multiple_of(self.every) || step == self.last {
            self.record(plant, input)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_to_the_same_bits() {
        let values = [
            0.0,
            -0.0,
            1.0,
            -3.0,
            60000.0,
            0.001,
            1e-7,
            -2.5e-300,
            1.234_567_890_123_456_7e20,
            f64::MIN_POSITIVE,
            f64::MAX,
            9_007_199_254_740_993.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            std::f64::consts::PI,
        ];
        let mut line = Vec::new();
        append_csv_row(&mut line, &values);
        let text = String::from_utf8(line).unwrap();
        assert!(text.starts_with("0,-0.0,1,-3,60000,0.001,1e-7,"), "{text}");
        for (field, v) in text.trim_end().split(',').zip(values) {
            let back: f64 = field.parse().unwrap();
            assert!(
                back.to_bits() == v.to_bits() || (v.is_nan() && back.is_nan()),
                "{v:e} written as {field}"
            );
        }
    }

    #[test]
    fn a_csv_split_across_threads_keeps_every_row_in_order() {
        let dir = std::env::temp_dir().join(format!("halfcar-csv-split-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("rows.csv");
        // Full batches (split in two) and a short last one (not split).
        let rows: Vec<[f64; ROW_LEN]> = (0..2 * SIZES.batch + SPLIT_ROWS / 2)
            .map(|i| std::array::from_fn(|c| i as f64 + c as f64 / 7.0))
            .collect();
        let mut csv = CsvRows::create(&path).unwrap();
        for r in &rows {
            csv.push(r).unwrap();
        }
        assert_eq!(csv.finish().unwrap(), path);
        let mut expected = format!("{}\n", csv_header()).into_bytes();
        for r in &rows {
            append_csv_row(&mut expected, r);
        }
        let written = std::fs::read(&path).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(written.len(), expected.len());
        assert!(
            written == expected,
            "the rows differ from one thread's text"
        );
    }

    /// A sink on a new file in a folder of its own, with `helper`.
    fn new_sink(name: &str, helper: Option<Helper>) -> (CsvSink, PathBuf) {
        let dir = std::env::temp_dir().join(format!("halfcar-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("rows.csv");
        let file = std::fs::File::create(&path).unwrap();
        let mut sink = CsvSink::new(std::io::BufWriter::new(file), "rows.csv".into(), 0);
        sink.helper = helper;
        (sink, path)
    }

    /// Write batches of `sizes` rows through `sink`; after every batch too
    /// small to split, and after an idle call, the file holds everything
    /// handed over. Returns the file and the text one thread writes.
    fn write_batches(mut sink: CsvSink, path: &Path, sizes: &[usize]) -> (Vec<u8>, Vec<u8>) {
        let mut expected = Vec::new();
        let mut next = 0usize;
        for (k, &n) in sizes.iter().enumerate() {
            let rows: Vec<[f64; ROW_LEN]> = (next..next + n)
                .map(|i| std::array::from_fn(|c| (i * ROW_LEN + c) as f64 / 3.0))
                .collect();
            next += n;
            sink.write(&rows).unwrap();
            append_csv_rows(&mut expected, &rows);
            let on_disk = || std::fs::metadata(path).unwrap().len() as usize;
            if n < SPLIT_ROWS {
                assert_eq!(on_disk(), expected.len(), "batch {k} of {n} rows");
            }
            if k == 3 {
                sink.idle().unwrap();
                assert_eq!(on_disk(), expected.len(), "after an idle period");
            }
        }
        sink.finish().unwrap();
        let written = std::fs::read(path).unwrap();
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
        (written, expected)
    }

    /// Large batches (split, written one batch late) between small ones
    /// (written at once), an idle period, and enough large ones for the
    /// helper's share to move away from a half.
    const BATCHES: [usize; 20] = [
        1024, 5, 1024, 1024, 255, 256, 3000, 1, 1024, 1024, 1024, 1024, 1024, 1024, 1024, 1024,
        1024, 1024, 1024, 1024,
    ];

    #[test]
    fn batches_of_every_size_are_written_whole_and_in_order() {
        assert_eq!(
            SPLIT_ROWS, 256,
            "BATCHES straddles the split at 255 and 256"
        );
        let (sink, path) = new_sink("csv-sizes", Helper::start());
        assert!(sink.helper.is_some());
        let (written, expected) = write_batches(sink, &path, &BATCHES);
        assert!(
            written == expected,
            "the file differs from one thread's text"
        );
    }

    #[test]
    fn a_helper_that_stops_mid_run_loses_nothing() {
        // A helper that takes its first part and stops without answering.
        let (work, todo) = sync_channel::<(Rows, Vec<u8>)>(1);
        let (give, done) = sync_channel(1);
        let thread = std::thread::spawn(move || {
            let _first = todo.recv();
            drop(give);
        });
        let helper = Helper {
            work: Some(work),
            done,
            thread: Some(thread),
        };
        let (sink, path) = new_sink("csv-helper-stops", Some(helper));
        let (written, expected) = write_batches(sink, &path, &BATCHES);
        assert!(
            written == expected,
            "the file differs from one thread's text"
        );
        // And none at all.
        let (sink, path) = new_sink("csv-no-helper", None);
        let (written, expected) = write_batches(sink, &path, &BATCHES);
        assert!(
            written == expected,
            "the file differs from one thread's text"
        );
    }
}
