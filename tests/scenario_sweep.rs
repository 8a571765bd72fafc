//! `halfcar sweep` through the binary: one row per value, the same figures
//! as a single `simulate` run with that value, the same numbers whatever the
//! number of jobs, a PNG plot, clear errors, and no output on stderr when it
//! is not a terminal (the progress bar stays hidden).

use halfcar_suite::{halfcar, temp_dir};
use std::path::Path;

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).expect("sweep.csv");
    let headers = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect();
    (headers, rows)
}

fn sweep(out: &Path, extra: &[&str]) -> (Vec<String>, Vec<Vec<String>>) {
    let mut args = vec![
        "sweep",
        "--param",
        "k_s_r",
        "--values",
        "1100,1470,2000",
        "--duration",
        "4",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = halfcar(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        o.stderr.is_empty(),
        "quiet when stderr is not a terminal: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    read_csv(&out.join("sweep.csv"))
}

#[test]
fn each_row_matches_a_single_run_with_that_value() {
    let dir = temp_dir("sweep");
    let (headers, rows) = sweep(&dir.join("a"), &[]);
    assert_eq!(headers[0], "k_s_r");
    assert_eq!(headers.last().unwrap(), "error");
    assert_eq!(rows.len(), 3);
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    for (row, value) in rows.iter().zip(["1100", "1470", "2000"]) {
        assert_eq!(
            row[0].parse::<f64>().unwrap(),
            value.parse::<f64>().unwrap()
        );
        assert!(row[col("error")].is_empty());
        let params = dir.join(format!("p{value}.toml"));
        std::fs::write(&params, format!("k_s_r = {value}\n")).unwrap();
        let o = halfcar(&[
            "simulate",
            "--params",
            params.to_str().unwrap(),
            "--duration",
            "4",
            "--json",
            "--record-every",
            "1000",
            "--out",
            dir.join("sim").to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for key in ["time_to_80kmh_s", "final_speed_mps"] {
            let single = v[key].as_f64().unwrap();
            let swept: f64 = row[col(key)].parse().unwrap();
            assert!(
                (single - swept).abs() <= 1e-12 * single.abs(),
                "{key} at {value}: {single} vs {swept}"
            );
        }
    }
    // A stiffer rear spring pitches the car less under the launch.
    let pitch: Vec<f64> = rows
        .iter()
        .map(|r| r[col("max_pitch_deg")].parse().unwrap())
        .collect();
    assert!(pitch[0] > pitch[1] && pitch[1] > pitch[2], "{pitch:?}");
    let png = std::fs::read(dir.join("a").join("sweep.png")).expect("sweep.png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn one_job_or_many_give_the_same_table() {
    let dir = temp_dir("sweep-jobs");
    let (_, one) = sweep(&dir.join("one"), &["--jobs", "1"]);
    let (_, many) = sweep(&dir.join("many"), &["--jobs", "3"]);
    assert_eq!(one, many);
}

#[test]
fn a_range_gives_evenly_spaced_values_and_bad_input_is_refused() {
    let dir = temp_dir("sweep-range");
    let out = dir.join("r");
    let o = halfcar(&[
        "sweep",
        "--param",
        "c_d",
        "--range",
        "0.4:0.8:5",
        "--duration",
        "0.2",
        "--figure",
        "final_speed_mps",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, rows) = read_csv(&out.join("sweep.csv"));
    let values: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert_eq!(values.len(), 5);
    for (i, v) in values.iter().enumerate() {
        assert!((v - (0.4 + 0.1 * i as f64)).abs() < 1e-12, "{values:?}");
    }
    let fails = |args: &[&str], reason: &str| {
        let o = halfcar(args);
        assert!(!o.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(reason), "{args:?}: {err}");
    };
    fails(
        &["sweep", "--param", "k_sr", "--values", "1"],
        "did you mean `k_r` or `k_s_r`?",
    );
    fails(
        &["sweep", "--param", "m_f", "--values", "100,-1"],
        "m_f = -1: `m_f` must be > 0",
    );
    fails(
        &[
            "sweep", "--param", "m_f", "--values", "100", "--figure", "fun",
        ],
        "--figure `fun` is not one of",
    );
    fails(
        &["sweep", "--param", "m_f", "--range", "1:2"],
        "start:stop:count",
    );
    fails(&["sweep", "--param", "m_f"], "--values");
}
