//! One recorded row of a run: every output channel, then `q`, `q̇`, `s` and
//! the input `u` in use. It is the column order of `halfcar simulate`'s CSV,
//! of a client's CSV and of the published state, written here once.

use crate::coords::{
    ANCHOR_NAMES, COORD_NAMES, COORD_RATE_UNITS, COORD_UNITS, INPUT_NAMES, INPUT_UNITS, NQ, NS, NU,
};
use crate::outputs::{Outputs, N_CHANNELS};
use crate::state::{Input, State};

/// Columns of a row.
pub const ROW_LEN: usize = N_CHANNELS + 2 * NQ + NS + NU;

/// Which part of the row a column belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// An output channel (`Outputs::CHANNELS`).
    Output,
    /// A generalized coordinate `q`.
    Position,
    /// A generalized velocity `q̇`.
    Velocity,
    /// A tire contact anchor `s`.
    Anchor,
    /// An input `u`.
    Input,
}

impl Group {
    /// Prefix of the column names of this group: `""`, `q.`, `qd.`, `s.`, `u.`.
    pub const fn prefix(self) -> &'static str {
        match self {
            Group::Output => "",
            Group::Position => "q.",
            Group::Velocity => "qd.",
            Group::Anchor => "s.",
            Group::Input => "u.",
        }
    }
}

/// One column: its group, its name within the group and its SI unit. The
/// full name is `prefix + name` (e.g. `q.theta_f`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Column {
    /// Part of the row.
    pub group: Group,
    /// Name within the group.
    pub name: &'static str,
    /// SI unit (`1` for flags and counts).
    pub unit: &'static str,
}

/// Every column, in row order.
pub const COLUMNS: [Column; ROW_LEN] = {
    let blank = Column {
        group: Group::Output,
        name: "",
        unit: "",
    };
    let mut cols = [blank; ROW_LEN];
    let mut i = 0;
    while i < N_CHANNELS {
        let c = Outputs::CHANNELS[i];
        cols[i] = Column {
            group: Group::Output,
            name: c.name,
            unit: c.unit,
        };
        i += 1;
    }
    let mut j = 0;
    while j < NQ {
        cols[N_CHANNELS + j] = Column {
            group: Group::Position,
            name: COORD_NAMES[j],
            unit: COORD_UNITS[j],
        };
        cols[N_CHANNELS + NQ + j] = Column {
            group: Group::Velocity,
            name: COORD_NAMES[j],
            unit: COORD_RATE_UNITS[j],
        };
        j += 1;
    }
    let mut k = 0;
    while k < NS {
        cols[N_CHANNELS + 2 * NQ + k] = Column {
            group: Group::Anchor,
            name: ANCHOR_NAMES[k],
            unit: "m",
        };
        k += 1;
    }
    let mut u = 0;
    while u < NU {
        cols[N_CHANNELS + 2 * NQ + NS + u] = Column {
            group: Group::Input,
            name: INPUT_NAMES[u],
            unit: INPUT_UNITS[u],
        };
        u += 1;
    }
    cols
};

/// Index of the column whose full name (`prefix + name`) is `full`.
pub fn column_index(full: &str) -> Option<usize> {
    COLUMNS.iter().position(|c| {
        full.strip_prefix(c.group.prefix())
            .is_some_and(|rest| rest == c.name)
    })
}

/// The row of `channels` (output values in `Outputs::CHANNELS` order),
/// `state` and `input`.
#[inline]
pub fn row(channels: &[f64; N_CHANNELS], state: &State, input: &Input) -> [f64; ROW_LEN] {
    let mut row = [0.0; ROW_LEN];
    let parts: [&[f64]; 5] = [channels, &state.q, &state.qd, &state.s, &input.to_array()];
    let mut i = 0;
    for part in parts {
        row[i..i + part.len()].copy_from_slice(part);
        i += part.len();
    }
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_in_row_order_and_found_by_full_name() {
        assert_eq!(column_index("time"), Some(0));
        assert_eq!(column_index("q.theta_f"), Some(N_CHANNELS));
        assert_eq!(column_index("qd.x_f"), Some(N_CHANNELS + NQ + 1));
        assert_eq!(COLUMNS[N_CHANNELS + NQ + 1].unit, "m/s");
        assert_eq!(column_index("s.s_R"), Some(N_CHANNELS + 2 * NQ + 1));
        assert_eq!(column_index("u.eta_dot_R"), Some(ROW_LEN - 1));
        assert_eq!(column_index("theta_f"), None);
        let mut state = State {
            q: [0.0; NQ],
            qd: [0.0; NQ],
            s: [0.0; NS],
        };
        state.q[0] = 2.5;
        state.s[1] = 4.5;
        let mut channels = [0.0; N_CHANNELS];
        channels[0] = 1.5;
        let input = Input {
            road_rate: [0.0, 3.5],
            ..Input::default()
        };
        let r = row(&channels, &state, &input);
        assert_eq!(r[0], 1.5);
        assert_eq!(r[column_index("q.theta_f").unwrap()], 2.5);
        assert_eq!(r[column_index("s.s_R").unwrap()], 4.5);
        assert_eq!(r[ROW_LEN - 1], 3.5);
    }
}
