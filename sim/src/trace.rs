//! A recorded time series: every output channel, the state and the input of
//! each recorded step, stored by column, written as CSV.

use anyhow::{Context, Result};
use halfcar_core::coords::{COORD_NAMES, COORD_UNITS, INPUT_NAMES, INPUT_UNITS};
use halfcar_core::{Input, Outputs, State};
use std::path::Path;

/// Columns of a run.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// Column names (`time`, output channels, `q.*`, `qd.*`, `s.*`, `u.*`).
    pub names: Vec<String>,
    /// SI unit of each column.
    pub units: Vec<String>,
    /// The data, one vector per column.
    pub columns: Vec<Vec<f64>>,
}

impl Trace {
    /// An empty trace with the standard columns.
    pub fn new() -> Trace {
        let mut names = Vec::new();
        let mut units = Vec::new();
        for c in Outputs::CHANNELS {
            names.push(c.name.to_string());
            units.push(c.unit.to_string());
        }
        for (n, u) in COORD_NAMES.iter().zip(COORD_UNITS) {
            names.push(format!("q.{n}"));
            units.push(u.to_string());
        }
        for (n, u) in COORD_NAMES.iter().zip(COORD_UNITS) {
            names.push(format!("qd.{n}"));
            units.push(format!("{u}/s"));
        }
        for n in ["s_F", "s_R"] {
            names.push(format!("s.{n}"));
            units.push("m".into());
        }
        for (n, u) in INPUT_NAMES.iter().zip(INPUT_UNITS) {
            names.push(format!("u.{n}"));
            units.push(u.to_string());
        }
        let columns = vec![Vec::new(); names.len()];
        Trace {
            names,
            units,
            columns,
        }
    }

    /// Append one row.
    pub fn push(&mut self, outputs: &Outputs, state: &State, input: &Input) {
        let row = outputs
            .values(state)
            .into_iter()
            .chain(state.q)
            .chain(state.qd)
            .chain(state.s)
            .chain(input.to_array());
        for (col, v) in self.columns.iter_mut().zip(row) {
            col.push(v);
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// True when no row was recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// Write as CSV with a header `name [unit]`.
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        let mut w = csv::Writer::from_path(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        let header: Vec<String> = self
            .names
            .iter()
            .zip(&self.units)
            .map(|(n, u)| format!("{n} [{u}]"))
            .collect();
        w.write_record(&header)?;
        let mut row = Vec::with_capacity(self.names.len());
        for i in 0..self.len() {
            row.clear();
            row.extend(self.columns.iter().map(|c| format!("{}", c[i])));
            w.write_record(&row)?;
        }
        w.flush()?;
        Ok(())
    }
}
