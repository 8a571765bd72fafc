//! CSV of received or published state samples, with exactly the columns and
//! number formatting of `halfcar simulate` (`{}` of an `f64` round-trips, so
//! equal text means equal bits).

use super::payload::{csv_header, StateSample};
use anyhow::{Context, Result};
use std::path::Path;

/// A CSV file of state samples.
pub struct SampleCsv {
    writer: csv::Writer<std::fs::File>,
    row: Vec<String>,
}

impl SampleCsv {
    /// Create `path` and write the header.
    pub fn create(path: &Path) -> Result<SampleCsv> {
        let mut writer = csv::Writer::from_path(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        writer.write_record(csv_header())?;
        Ok(SampleCsv {
            writer,
            row: Vec::new(),
        })
    }

    /// Append one sample.
    pub fn write(&mut self, sample: &StateSample) -> Result<()> {
        self.row.clear();
        self.row.extend(sample.row().iter().map(|v| format!("{v}")));
        self.writer.write_record(&self.row)?;
        Ok(())
    }

    /// Flush to disk.
    pub fn flush(&mut self) -> Result<()> {
        self.writer.flush()?;
        Ok(())
    }
}
