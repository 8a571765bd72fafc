//! docs/model.md describes the model's interface: its tables of coordinates,
//! state layout, inputs, output channels, recorded row and linear outputs
//! must equal the tables in the code, and every parameter it names in a
//! "parameters" column must exist in `Params::FIELDS` with the same unit.

use halfcar_core::coords::{COORD_NAMES, COORD_UNITS, INPUT_NAMES, INPUT_UNITS, NQ, NS, NZ};
use halfcar_core::record::{COLUMNS, ROW_LEN};
use halfcar_core::{linear, Outputs, Params};

fn doc() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/model.md");
    std::fs::read_to_string(path).expect("docs/model.md")
}

/// Split a table line into its cells. A `|` inside a code span or escaped as
/// `\|` does not end a cell.
fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|');
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    let mut out = Vec::new();
    let mut cell = String::new();
    let mut in_code = false;
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '`' => {
                in_code = !in_code;
                cell.push(c);
            }
            '\\' if chars.peek() == Some(&'|') => {
                cell.push('|');
                chars.next();
            }
            '|' if !in_code => out.push(std::mem::take(&mut cell)),
            _ => cell.push(c),
        }
    }
    out.push(cell);
    out.into_iter().map(|c| c.trim().to_string()).collect()
}

/// A markdown table: header cells and body rows (the `|---|` line dropped).
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn parse(lines: &[&str]) -> Table {
        let mut lines = lines.iter().filter(|l| l.trim_start().starts_with('|'));
        let header = cells(lines.next().expect("a table header"));
        let rows: Vec<Vec<String>> = lines
            .map(|l| cells(l))
            .filter(|r| !r.iter().all(|c| c.chars().all(|ch| ch == '-' || ch == ':')))
            .collect();
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(r.len(), header.len(), "row {i} of {header:?}: {r:?}");
        }
        Table { header, rows }
    }

    fn column(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h.eq_ignore_ascii_case(name))
            .unwrap_or_else(|| panic!("no column `{name}` in {:?}", self.header))
    }

    /// The cells of column `name`, one per row.
    fn get(&self, name: &str) -> Vec<&str> {
        let c = self.column(name);
        self.rows.iter().map(|r| r[c].as_str()).collect()
    }
}

/// The table between `<!-- tag:begin -->` and `<!-- tag:end -->`.
fn marked_table(doc: &str, tag: &str) -> Table {
    let begin = format!("<!-- {tag}:begin -->");
    let end = format!("<!-- {tag}:end -->");
    let block = doc
        .split(begin.as_str())
        .nth(1)
        .and_then(|rest| rest.split(end.as_str()).next())
        .unwrap_or_else(|| panic!("{begin} … {end} markers in docs/model.md"));
    Table::parse(&block.lines().collect::<Vec<_>>())
}

/// Every markdown table of the document, in order.
fn all_tables(doc: &str) -> Vec<Table> {
    let lines: Vec<&str> = doc.lines().collect();
    let mut tables = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim_start().starts_with('|') {
            let start = i;
            while i < lines.len() && lines[i].trim_start().starts_with('|') {
                i += 1;
            }
            tables.push(Table::parse(&lines[start..i]));
        } else {
            i += 1;
        }
    }
    tables
}

/// `` `name` `` → `name`; anything else is an error.
fn code(cell: &str) -> &str {
    cell.strip_prefix('`')
        .and_then(|c| c.strip_suffix('`'))
        .filter(|c| !c.contains('`'))
        .unwrap_or_else(|| panic!("expected one code span, found `{cell}`"))
}

fn index(cell: &str) -> usize {
    cell.parse()
        .unwrap_or_else(|_| panic!("expected an index, found `{cell}`"))
}

/// `a–b` (en dash or hyphen) as an inclusive range.
fn range(cell: &str) -> (usize, usize) {
    let (a, b) = cell
        .split_once('–')
        .or_else(|| cell.split_once('-'))
        .unwrap_or_else(|| panic!("expected a range a–b, found `{cell}`"));
    (index(a.trim()), index(b.trim()))
}

/// Check an `index | name | … | unit` table against the code's names and units.
fn assert_named_table(table: &Table, what: &str, names: &[&str], units: &[&str]) {
    let idx: Vec<usize> = table.get("index").into_iter().map(index).collect();
    let doc_names: Vec<&str> = table.get("name").into_iter().map(code).collect();
    let doc_units = table.get("unit");
    assert_eq!(idx, (0..names.len()).collect::<Vec<_>>(), "{what}: indices");
    assert_eq!(doc_names, names, "{what}: names, in order");
    assert_eq!(doc_units, units, "{what}: units, in order");
}

#[test]
fn coordinate_table_matches_coords() {
    let doc = doc();
    assert_named_table(
        &marked_table(&doc, "coords"),
        "coordinates",
        &COORD_NAMES,
        &COORD_UNITS,
    );
}

#[test]
fn state_layout_matches_q_qd_s() {
    let doc = doc();
    let t = marked_table(&doc, "state");
    let ranges: Vec<(usize, usize)> = t.get("entries").into_iter().map(range).collect();
    let parts: Vec<&str> = t.get("part").into_iter().map(code).collect();
    assert_eq!(
        ranges,
        [(0, NQ - 1), (NQ, 2 * NQ - 1), (2 * NQ, 2 * NQ + NS - 1)]
    );
    assert_eq!(parts, ["q", "q̇", "s"]);
    assert_eq!(NZ, 2 * NQ + NS);
    assert_eq!(NZ, 24, "the doc says 24 state entries");
}

#[test]
fn input_table_matches_coords() {
    let doc = doc();
    assert_named_table(
        &marked_table(&doc, "inputs"),
        "inputs",
        &INPUT_NAMES,
        &INPUT_UNITS,
    );
}

#[test]
fn channel_table_matches_outputs_channels() {
    let doc = doc();
    let names: Vec<&str> = Outputs::CHANNELS.iter().map(|c| c.name).collect();
    let units: Vec<&str> = Outputs::CHANNELS.iter().map(|c| c.unit).collect();
    assert_named_table(
        &marked_table(&doc, "channels"),
        "output channels",
        &names,
        &units,
    );
}

#[test]
fn linear_output_table_matches_linear_channels() {
    let doc = doc();
    let t = marked_table(&doc, "linear");
    let rows: Vec<usize> = t.get("row").into_iter().map(index).collect();
    let names: Vec<&str> = t.get("name").into_iter().map(code).collect();
    let expected: Vec<&str> = linear::CHANNELS.iter().map(|c| c.name).collect();
    let units: Vec<&str> = linear::CHANNELS.iter().map(|c| c.unit).collect();
    assert_eq!(rows, (0..linear::NY).collect::<Vec<_>>());
    assert_eq!(names, expected);
    assert_eq!(t.get("unit"), units);
}

#[test]
fn row_layout_matches_record_columns() {
    let doc = doc();
    let t = marked_table(&doc, "row");
    let mut next = 0;
    for (cols, prefix) in t.get("columns").into_iter().zip(t.get("prefix")) {
        let (a, b) = range(cols);
        assert_eq!(a, next, "row groups must be contiguous");
        let prefix = if prefix == "(none)" { "" } else { code(prefix) };
        for (i, c) in COLUMNS.iter().enumerate().take(b + 1).skip(a) {
            assert_eq!(c.group.prefix(), prefix, "column {i} ({})", c.name);
        }
        next = b + 1;
    }
    assert_eq!(next, ROW_LEN, "the row table must cover every column");
    assert!(doc.contains(&format!("ROW_LEN = {ROW_LEN}")));
}

#[test]
fn every_parameter_named_in_the_doc_exists_with_its_unit() {
    let doc = doc();
    let mut used = std::collections::BTreeSet::new();
    let mut checked = 0;
    for table in all_tables(&doc) {
        let Some(col) = table
            .header
            .iter()
            .position(|h| h.eq_ignore_ascii_case("parameters"))
        else {
            continue;
        };
        for row in &table.rows {
            let cell = &row[col];
            if cell.starts_with('—') {
                continue; // no parameters (the text after it names inputs)
            }
            // `name` [unit], `name` [unit], …
            for item in cell.split("], ") {
                let item = item.trim_end_matches(']');
                let (name, unit) = item.split_once(" [").unwrap_or_else(|| {
                    panic!("expected `name` [unit], found `{item}` in `{cell}`")
                });
                let name = code(name);
                let field = Params::FIELDS
                    .iter()
                    .find(|f| f.name == name)
                    .unwrap_or_else(|| panic!("`{name}` is not in Params::FIELDS"));
                assert_eq!(unit, field.unit, "unit of `{name}`");
                used.insert(field.name);
                checked += 1;
            }
        }
    }
    assert!(checked > 0, "no \"parameters\" column found");
    let missing: Vec<&str> = Params::FIELDS
        .iter()
        .map(|f| f.name)
        .filter(|n| !used.contains(n))
        .collect();
    assert!(
        missing.is_empty(),
        "parameters no body or force element of docs/model.md uses: {missing:?}"
    );
}
