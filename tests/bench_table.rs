//! `benches/table.sh --quick` runs end to end and prints every row of the
//! performance table with a number in it. Figures are not checked (no
//! wall-clock asserts in tests): only that each part ran and reported.

use halfcar_suite::{halfcar_bin, temp_dir};
use std::process::Command;

/// The rows the table must have (the start of each row's first cell).
const ROWS: [&str; 16] = [
    "one model evaluation",
    "one RK4 step at 1 ms",
    "offline `simulate` loop per step",
    "offline `simulate` 4 s run",
    "offline loop without CSV",
    "offline loop recording nothing",
    "formatting one CSV row",
    "writing one CSV row's bytes",
    "best `simulate` with a CSV of every channel",
    "one linear step",
    "1 kHz cyclictest wake-up p50",
    "1 kHz halfcar loop wake-up p50",
    "1 kHz loop wake-up p50 / cyclictest p50",
    "lock-step round trip, 1 step per request",
    "RK4 step on the firmware",
    "Measured ",
];

#[test]
#[cfg_attr(
    not(has_cyclictest),
    ignore = "needs cyclictest (apt-get install rt-tests) and python3"
)]
fn the_quick_table_prints_every_row_with_a_figure() {
    halfcar_bin(); // builds the binaries and the `table` example
    let out = temp_dir("bench-table");
    let run = Command::new("bash")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/benches/table.sh"))
        .arg("--quick")
        .env("HALFCAR_TABLE_NO_BUILD", "1")
        .env("OUT", &out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run benches/table.sh");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "table.sh failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    for row in ROWS {
        let line = stdout
            .lines()
            .find(|l| l.trim_start_matches("| ").starts_with(row))
            .unwrap_or_else(|| panic!("no row `{row}` in:\n{stdout}"));
        if row == "RK4 step on the firmware" {
            assert!(line.contains("skipped (--quick)"), "{line}");
            continue;
        }
        let value = line.split('|').nth(2).unwrap_or(line);
        // A number, not "not measured" or "n/a" (a quick run's differences
        // of short runs may come out negative on a loaded machine).
        let figure = value
            .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
            .filter_map(|t| t.parse::<f64>().ok())
            .next()
            .unwrap_or_else(|| panic!("no figure in row `{line}`"));
        assert!(figure.is_finite(), "{line}");
    }
}
