//! `halfcar linearize`, `modes`, `frf` and `simulate --linear`, run as a user would.

use halfcar_suite::{halfcar, halfcar_json, temp_dir};

#[test]
fn modes_json_lists_ascending_frequencies_with_one_rigid_mode() {
    let v = halfcar_json(&["modes", "--json"]);
    let f: Vec<f64> = v["frequencies_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(f.len(), 11);
    assert_eq!(f[0], 0.0);
    assert!(f.windows(2).all(|w| w[0] <= w[1]), "{f:?}");
    assert!(f[1] > 0.5, "only one zero-frequency mode: {f:?}");
    assert_eq!(v["mode_shapes"].as_array().unwrap().len(), 11);
    let damped = v["damped"].as_array().unwrap();
    assert!(!damped.is_empty());
    for m in damped {
        let z = m["damping_ratio"].as_f64().unwrap();
        assert!(m["frequency_hz"].as_f64().unwrap() >= 0.0 && (0.0..=1.0).contains(&z));
    }
}

#[test]
fn linearize_writes_every_matrix_with_its_shape() {
    let dir = temp_dir("linearize");
    let v = halfcar_json(&["linearize", "--json", "--out", dir.to_str().unwrap()]);
    for (name, rows, cols) in [
        ("M", 11, 11),
        ("K", 11, 11),
        ("D", 11, 11),
        ("Bq", 11, 6),
        ("A", 22, 22),
        ("B", 22, 6),
        ("C", 19, 22),
        ("Dy", 19, 6),
        ("Ad", 22, 22),
        ("Bd", 22, 6),
    ] {
        let m = v[name]
            .as_array()
            .unwrap_or_else(|| panic!("{name} missing"));
        assert_eq!(
            (m.len(), m[0].as_array().unwrap().len()),
            (rows, cols),
            "{name}"
        );
        let csv = std::fs::read_to_string(dir.join(format!("{name}.csv"))).unwrap();
        assert_eq!(csv.lines().count(), rows + 1, "{name}.csv");
    }
}

#[test]
fn frf_writes_a_log_grid_with_magnitude_and_phase_columns() {
    let dir = temp_dir("frf");
    let out = halfcar(&[
        "frf",
        "--input",
        "road-delay",
        "--speed",
        "15",
        "--points",
        "50",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("frf_road-delay.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    for col in [
        "frequency [Hz]",
        "heave_mag [m/m]",
        "pitch_phase [deg]",
        "normal_force_F_mag [N/m]",
    ] {
        assert!(
            header.split(',').any(|h| h == col),
            "missing {col} in {header}"
        );
    }
    let f: Vec<f64> = lines
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(f.len(), 50);
    assert!((f[0] - 0.1).abs() < 1e-12 && (f[49] - 100.0).abs() < 1e-9);
    // bad requests fail with a message, not a panic
    for args in [
        &["frf", "--input", "road-delay"][..],
        &["frf", "--input", "potholes"][..],
        &["frf", "--output", "nothing"][..],
        &["frf", "--fmin", "10", "--fmax", "1"][..],
    ] {
        let out = halfcar(args);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("error"),
            "{args:?}"
        );
    }
}

#[test]
fn simulate_linear_runs_the_standing_start_on_the_linear_model() {
    let dir = temp_dir("simulate-linear");
    let args = [
        "simulate",
        "--json",
        "--duration",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ];
    let lin = halfcar_json(&[&args[..], &["--linear"]].concat());
    let nl = halfcar_json(&args);
    assert_eq!(lin["plant"], "linear");
    // one second in, drag and bearing friction are still small: both models
    // give nearly the same speed (rolling is exact in the linear model)
    let (a, b) = (
        lin["final_speed_mps"].as_f64().unwrap(),
        nl["final_speed_mps"].as_f64().unwrap(),
    );
    assert!((a - b).abs() < 0.02 * b, "linear {a} vs nonlinear {b}");
}
