//! Recording a run: record rows (`halfcar_core::record`) streamed to a CSV
//! file as the run goes, and a bounded `Trace` for the pictures.
//!
//! The CSV is formatted and written by a thread of its own, fed with
//! batches of rows through a bounded channel (the run waits only when the
//! writer is a whole queue behind), so the run and the formatting share the
//! machine's cores. Memory is bounded whatever the duration. The header is
//! `name [unit]` per column; every number is written in the shortest form
//! that reads back to the same bits (integers without a fraction, e.g. the
//! step count; others as `ryu` prints them, e.g. `0.001`, `1.5e-7`; `NaN`,
//! `inf`, `-inf`), so equal text means equal bits.

use crate::output::temporary_beside;
use crate::run::Observer;
use crate::trace::{column_name, Trace};
use anyhow::{anyhow, Context, Result};
use halfcar_core::record::{row, COLUMNS, ROW_LEN};
use halfcar_core::{AnyPlant, Input, Plant};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

/// Rows per batch handed to the writer thread.
const BATCH: usize = 1024;
/// Batches in flight at most.
const IN_FLIGHT: usize = 4;

/// The CSV header line (without the newline).
pub fn csv_header() -> String {
    COLUMNS
        .iter()
        .map(|c| format!("{} [{}]", column_name(c), c.unit))
        .collect::<Vec<_>>()
        .join(",")
}

/// Write one row as a CSV line.
pub fn write_csv_row(out: &mut impl Write, row: &[f64]) -> std::io::Result<()> {
    let mut float = ryu::Buffer::new();
    let mut int = itoa::Buffer::new();
    for (i, &v) in row.iter().enumerate() {
        if i > 0 {
            out.write_all(b",")?;
        }
        out.write_all(number(v, &mut float, &mut int).as_bytes())?;
    }
    out.write_all(b"\n")
}

/// The text of one value: a whole number below 2^53 without a fraction
/// (keeping `-0` apart from `0`), anything else in ryu's shortest form.
fn number<'a>(v: f64, float: &'a mut ryu::Buffer, int: &'a mut itoa::Buffer) -> &'a str {
    const EXACT: f64 = 9_007_199_254_740_992.0; // 2^53
    if v == v.trunc() && v.abs() < EXACT && !(v == 0.0 && v.is_sign_negative()) {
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

/// A CSV file of record rows, written by its own thread under a temporary
/// name and renamed to `path` by `finish` (so it never looks complete
/// before it is).
pub struct CsvRows {
    path: PathBuf,
    batch: Vec<[f64; ROW_LEN]>,
    to_writer: Option<SyncSender<Vec<[f64; ROW_LEN]>>>,
    spare: Receiver<Vec<[f64; ROW_LEN]>>,
    writer: Option<JoinHandle<Result<()>>>,
}

impl CsvRows {
    /// Start a CSV at `path` (header written at once).
    pub fn create(path: &Path) -> Result<CsvRows> {
        let tmp = temporary_beside(path);
        let file = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot write {}", path.display()))?;
        let mut out = std::io::BufWriter::with_capacity(1 << 16, file);
        writeln!(out, "{}", csv_header())
            .with_context(|| format!("cannot write {}", path.display()))?;
        let (to_writer, rows) = sync_channel::<Vec<[f64; ROW_LEN]>>(IN_FLIGHT);
        let (give_back, spare) = sync_channel(IN_FLIGHT + 1);
        let shown = path.display().to_string();
        let writer = std::thread::Builder::new()
            .name("halfcar-csv".into())
            .spawn(move || -> Result<()> {
                for mut batch in rows {
                    for r in &batch {
                        write_csv_row(&mut out, r)
                            .with_context(|| format!("cannot write {shown}"))?;
                    }
                    batch.clear();
                    let _ = give_back.try_send(batch);
                }
                out.flush()
                    .with_context(|| format!("cannot write {shown}"))?;
                out.get_ref()
                    .sync_data()
                    .with_context(|| format!("cannot write {shown}"))?;
                Ok(())
            })
            .context("cannot start the CSV writer thread")?;
        Ok(CsvRows {
            path: path.to_path_buf(),
            batch: Vec::with_capacity(BATCH),
            to_writer: Some(to_writer),
            spare,
            writer: Some(writer),
        })
    }

    /// Append one row.
    pub fn push(&mut self, row: &[f64; ROW_LEN]) -> Result<()> {
        self.batch.push(*row);
        if self.batch.len() == BATCH {
            self.send()?;
        }
        Ok(())
    }

    fn send(&mut self) -> Result<()> {
        let next = self
            .spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let full = std::mem::replace(&mut self.batch, next);
        let sent = self
            .to_writer
            .as_ref()
            .is_some_and(|tx| tx.send(full).is_ok());
        if !sent {
            // The writer stopped: its error says why.
            return Err(self
                .join()
                .err()
                .unwrap_or_else(|| anyhow!("the CSV writer stopped")));
        }
        Ok(())
    }

    fn join(&mut self) -> Result<()> {
        self.to_writer = None;
        match self.writer.take() {
            Some(w) => w
                .join()
                .map_err(|_| anyhow!("the CSV writer thread panicked"))?,
            None => Ok(()),
        }
    }

    /// Write the last rows, wait for the writer and put the file in place.
    pub fn finish(mut self) -> Result<PathBuf> {
        if !self.batch.is_empty() {
            self.send()?;
        }
        self.join()?;
        let tmp = temporary_beside(&self.path);
        std::fs::rename(&tmp, &self.path)
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        Ok(self.path.clone())
    }
}

impl Drop for CsvRows {
    fn drop(&mut self) {
        if self.writer.is_some() {
            // Not finished: stop the writer and leave no file behind.
            let _ = self.join();
            let _ = std::fs::remove_file(temporary_beside(&self.path));
        }
    }
}

/// Records the start and every `every`-th step (and the last) of a run:
/// CSV rows (if a file was given) and a bounded trace.
pub struct Recorder {
    every: u64,
    last: u64,
    csv: Option<CsvRows>,
    /// What the pictures read.
    pub trace: Trace,
}

impl Recorder {
    /// Record every `every`-th of `steps` steps (≥ 1), to `csv` if given.
    pub fn new(steps: u64, every: u64, csv: Option<&Path>) -> Result<Recorder> {
        let every = every.max(1);
        Ok(Recorder {
            every,
            last: steps,
            csv: csv.map(CsvRows::create).transpose()?,
            trace: Trace::bounded(steps / every + 2),
        })
    }

    fn record(&mut self, plant: &AnyPlant, input: &Input) -> Result<()> {
        let state = plant.state();
        let r = row(&plant.outputs().values(state), state, input);
        if let Some(csv) = self.csv.as_mut() {
            csv.push(&r)?;
        }
        self.trace.push(&r);
        Ok(())
    }

    /// Finish the CSV; returns its path.
    pub fn finish(&mut self) -> Result<Option<PathBuf>> {
        self.trace.finish();
        self.csv.take().map(CsvRows::finish).transpose()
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
        write_csv_row(&mut line, &values).unwrap();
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
}
