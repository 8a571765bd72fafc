//! A run kept in memory for pictures: the columns of the record row
//! (`halfcar_core::record::COLUMNS`), bounded whatever the duration.
//!
//! Up to `MAX_ROWS` rows are kept as they are. A longer run is thinned by
//! the envelope method: consecutive rows are grouped in buckets, and each
//! bucket is kept as two rows, the minimum and the maximum of every column
//! over it (time is increasing, so these carry the bucket's first and last
//! time). A line drawn through them covers the same band as the full data.

use halfcar_core::record::{Column, COLUMNS, ROW_LEN};

/// Rows kept as they are; longer runs are thinned to at most this many.
pub const MAX_ROWS: usize = 1 << 16;

/// Columns of a run.
#[derive(Clone, Debug)]
pub struct Trace {
    /// Column names (`time`, output channels, `q.*`, `qd.*`, `s.*`, `u.*`).
    pub names: Vec<String>,
    /// SI unit of each column.
    pub units: Vec<String>,
    /// The data, one vector per column (complete after `finish`).
    pub columns: Vec<Vec<f64>>,
    /// Rows not yet moved into `columns` (kept whole: up to `PENDING`).
    pending: Vec<[f64; ROW_LEN]>,
    thinning: Option<Thinning>,
}

/// Rows collected before they are moved into the columns together: one
/// copy per row, then each column extended by a run of values, costs a
/// third of pushing every value to its column as the row comes.
const PENDING: usize = 64;

/// The bucket being filled while thinning.
#[derive(Clone, Debug)]
struct Thinning {
    /// Rows per bucket.
    size: u64,
    /// Rows in the current bucket.
    count: u64,
    lo: [f64; ROW_LEN],
    hi: [f64; ROW_LEN],
}

impl Default for Trace {
    fn default() -> Self {
        Trace::new()
    }
}

/// Full name of a record column (`q.theta_f`, `speed`, …).
pub fn column_name(c: &Column) -> String {
    format!("{}{}", c.group.prefix(), c.name)
}

impl Trace {
    /// An empty trace with the record columns, keeping every row.
    pub fn new() -> Trace {
        Trace {
            names: COLUMNS.iter().map(column_name).collect(),
            units: COLUMNS.iter().map(|c| c.unit.to_string()).collect(),
            columns: vec![Vec::new(); ROW_LEN],
            pending: Vec::new(),
            thinning: None,
        }
    }

    /// An empty trace for a run of `rows` rows, thinned to at most
    /// `MAX_ROWS` (memory is bounded for any `rows`).
    pub fn bounded(rows: u64) -> Trace {
        let mut t = Trace::new();
        let kept = if rows <= MAX_ROWS as u64 {
            rows as usize
        } else {
            let size = rows.div_ceil(MAX_ROWS as u64 / 2);
            t.thinning = Some(Thinning {
                size,
                count: 0,
                lo: [0.0; ROW_LEN],
                hi: [0.0; ROW_LEN],
            });
            2 * rows.div_ceil(size) as usize
        };
        for c in &mut t.columns {
            c.reserve_exact(kept.min(MAX_ROWS + 2));
        }
        t
    }

    /// Append one record row (in `columns` after `finish`).
    pub fn push(&mut self, row: &[f64; ROW_LEN]) {
        let Some(th) = self.thinning.as_mut() else {
            if self.pending.capacity() == 0 {
                self.pending.reserve_exact(PENDING);
            }
            self.pending.push(*row);
            if self.pending.len() == PENDING {
                self.move_pending();
            }
            return;
        };
        if th.count == 0 {
            th.lo = *row;
            th.hi = *row;
        } else {
            for ((lo, hi), v) in th.lo.iter_mut().zip(&mut th.hi).zip(row) {
                // NaN stays visible: min/max would drop it.
                if v.is_nan() || *v < *lo {
                    *lo = *v;
                }
                if v.is_nan() || *v > *hi {
                    *hi = *v;
                }
            }
        }
        th.count += 1;
        if th.count == th.size {
            self.flush();
        }
    }

    /// Move the last rows into the columns, or close a partly filled
    /// bucket (call once after the last row).
    pub fn finish(&mut self) {
        self.move_pending();
        self.flush();
    }

    fn move_pending(&mut self) {
        for (i, col) in self.columns.iter_mut().enumerate() {
            col.extend(self.pending.iter().map(|r| r[i]));
        }
        self.pending.clear();
    }

    fn flush(&mut self) {
        let Some(th) = self.thinning.as_mut() else {
            return;
        };
        if th.count == 0 {
            return;
        }
        let (lo, hi, single) = (th.lo, th.hi, th.count == 1);
        th.count = 0;
        for (i, col) in self.columns.iter_mut().enumerate() {
            col.push(lo[i]);
            if !single {
                col.push(hi[i]);
            }
        }
    }

    /// True when rows were thinned (a run longer than `MAX_ROWS`).
    pub fn is_thinned(&self) -> bool {
        self.thinning.is_some()
    }

    /// Number of rows kept.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// True when no row was kept.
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
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, v: f64) -> [f64; ROW_LEN] {
        let mut r = [0.0; ROW_LEN];
        r[0] = t;
        r[2] = v;
        r
    }

    #[test]
    fn short_runs_are_kept_whole() {
        // Fewer rows than are moved at once, and many times as many plus a
        // few (the last ones moved by `finish`).
        for n in [10, 7 * PENDING + 5] {
            let mut t = Trace::bounded(n as u64);
            for i in 0..n {
                t.push(&row(i as f64, (i * i) as f64));
            }
            t.finish();
            assert!(!t.is_thinned());
            assert_eq!(t.len(), n);
            assert_eq!(
                t.column("speed").unwrap(),
                (0..n).map(|i| (i * i) as f64).collect::<Vec<_>>()
            );
            assert!(t.columns.iter().all(|c| c.len() == n));
        }
    }

    #[test]
    fn long_runs_keep_their_envelope_in_bounded_memory() {
        let n = 10 * MAX_ROWS as u64 + 7;
        let mut t = Trace::bounded(n);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..n {
            let v = (i as f64 * 0.37).sin() * (1.0 + (i % 1000) as f64);
            lo = lo.min(v);
            hi = hi.max(v);
            t.push(&row(i as f64, v));
        }
        t.finish();
        assert!(t.is_thinned());
        assert!(t.len() <= MAX_ROWS + 2, "{} rows", t.len());
        let speed = t.column("speed").unwrap();
        let (klo, khi) = speed
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        assert_eq!((klo, khi), (lo, hi), "the extremes survive thinning");
        let time = t.column("time").unwrap();
        assert_eq!((time[0], *time.last().unwrap()), (0.0, (n - 1) as f64));
        assert!(time.windows(2).all(|w| w[0] <= w[1]), "time stays ordered");
    }
}
