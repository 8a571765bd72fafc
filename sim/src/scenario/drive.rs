//! Drive torque per axle over time: constant, or a time table.

use std::sync::Arc;

/// How a drive table fills the time between its rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TableMode {
    /// Linear interpolation between rows.
    #[default]
    Linear,
    /// Each row's torques hold until the next row's time.
    Steps,
}

impl TableMode {
    /// Name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            TableMode::Linear => "linear",
            TableMode::Steps => "steps",
        }
    }
}

/// One row of a drive table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveRow {
    /// Time [s].
    pub time: f64,
    /// Torques `(T_F, T_R)` [N·m].
    pub torque: [f64; 2],
}

/// Drive torque per axle over time.
#[derive(Clone, Debug, PartialEq)]
pub enum Drive {
    /// Constant `(T_F, T_R)` [N·m].
    Constant([f64; 2]),
    /// A time table; before the first row the first row's torques hold, after
    /// the last row the last row's. Build it with `Drive::table`.
    Table {
        rows: Arc<[DriveRow]>,
        mode: TableMode,
    },
}

impl Drive {
    /// A checked table: at least one row, finite values, strictly increasing times.
    pub fn table(rows: Vec<DriveRow>, mode: TableMode) -> Result<Drive, String> {
        if rows.is_empty() {
            return Err("`rows` needs at least one [t, T_F, T_R] row".into());
        }
        for (i, r) in rows.iter().enumerate() {
            if !(r.time.is_finite() && r.torque.iter().all(|t| t.is_finite())) {
                return Err(format!("`rows[{i}]` must be finite"));
            }
            if i > 0 && r.time <= rows[i - 1].time {
                return Err(format!(
                    "`rows[{i}]`: time {} s must be later than the previous row's {} s",
                    r.time,
                    rows[i - 1].time
                ));
            }
        }
        Ok(Drive::Table {
            rows: rows.into(),
            mode,
        })
    }

    /// Torques `(T_F, T_R)` at `time` [N·m].
    pub fn torque(&self, time: f64) -> [f64; 2] {
        match self {
            Drive::Constant(t) => *t,
            Drive::Table { rows, mode } => {
                // Index of the first row later than `time`.
                let i = rows.partition_point(|r| r.time <= time);
                if i == 0 {
                    return rows[0].torque;
                }
                if i == rows.len() {
                    return rows[i - 1].torque;
                }
                let (a, b) = (&rows[i - 1], &rows[i]);
                match mode {
                    TableMode::Steps => a.torque,
                    TableMode::Linear => {
                        let w = (time - a.time) / (b.time - a.time);
                        [0, 1].map(|k| a.torque[k] + w * (b.torque[k] - a.torque[k]))
                    }
                }
            }
        }
    }

    /// The largest |torque| the drive ever asks for [N·m].
    pub fn max_abs_torque(&self) -> f64 {
        match self {
            Drive::Constant(t) => t[0].abs().max(t[1].abs()),
            Drive::Table { rows, .. } => rows
                .iter()
                .flat_map(|r| r.torque)
                .fold(0.0, |m, t| m.max(t.abs())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<DriveRow> {
        vec![
            DriveRow {
                time: 1.0,
                torque: [0.0, 100.0],
            },
            DriveRow {
                time: 3.0,
                torque: [-50.0, 300.0],
            },
        ]
    }

    #[test]
    fn linear_table_interpolates_and_holds_its_ends() {
        let d = Drive::table(rows(), TableMode::Linear).unwrap();
        assert_eq!(d.torque(0.0), [0.0, 100.0]);
        assert_eq!(d.torque(2.0), [-25.0, 200.0]);
        assert_eq!(d.torque(3.0), [-50.0, 300.0]);
        assert_eq!(d.torque(10.0), [-50.0, 300.0]);
    }

    #[test]
    fn step_table_holds_until_the_next_row() {
        let d = Drive::table(rows(), TableMode::Steps).unwrap();
        assert_eq!(d.torque(0.5), [0.0, 100.0]);
        assert_eq!(d.torque(2.999), [0.0, 100.0]);
        assert_eq!(d.torque(3.0), [-50.0, 300.0]);
    }

    #[test]
    fn unsorted_or_empty_tables_are_refused() {
        let mut r = rows();
        r.swap(0, 1);
        assert!(Drive::table(r, TableMode::Linear)
            .unwrap_err()
            .contains("rows[1]"));
        assert!(Drive::table(vec![], TableMode::Steps).is_err());
    }
}
