//! The `halfcar` command line, run as a user would.

use halfcar_suite::{halfcar, halfcar_json, temp_dir};

#[test]
fn standing_start_reaches_the_terminal_speed_and_writes_every_channel() {
    let dir = temp_dir("simulate");
    let v = halfcar_json(&[
        "simulate",
        "--json",
        "--out",
        dir.to_str().unwrap(),
        "--record-every",
        "10",
    ]);
    let t80 = v["time_to_80kmh_s"].as_f64().unwrap();
    let final_speed = v["final_speed_mps"].as_f64().unwrap();
    let terminal = v["terminal_speed_mps"].as_f64().unwrap();
    // Independent check: after 60 s the speed has converged to where the
    // drive torque equals bearing friction plus drag (a power balance).
    assert!(
        (final_speed - terminal).abs() < 1e-3 * terminal,
        "{final_speed} vs {terminal}"
    );
    // 300 N·m on 0.22 m is 1364 N on 142 kg: at least 0.102 s per m/s, so
    // 80 km/h (22.2 m/s) takes longer than 2.26 s even without losses.
    assert!(
        t80 > 22.22 * 142.0 / (300.0 / 0.22) && t80 < 6.0,
        "t80 = {t80}"
    );
    assert_eq!(v["steps"], 60000);
    assert_eq!(v["duration_s"], 60.0);
    assert!(v["wall_time_s"].as_f64().unwrap() > 0.0);
    let csv = std::fs::read_to_string(dir.join("simulate.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for name in halfcar_core::Outputs::CHANNELS.iter().map(|c| c.name) {
        assert!(
            header
                .split(',')
                .any(|h| h.starts_with(&format!("{name} ["))),
            "missing column {name}"
        );
    }
    assert_eq!(
        csv.lines().count(),
        1 + 1 + 6000,
        "header + initial row + every 10th step"
    );
}

#[test]
fn wings_slow_the_car_down_at_top_speed() {
    let dir = temp_dir("wings");
    let plain = halfcar_json(&[
        "simulate",
        "--json",
        "--duration",
        "20",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let winged = halfcar_json(&[
        "simulate",
        "--json",
        "--duration",
        "20",
        "--wings",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(winged["wings"], true);
    assert!(
        winged["terminal_speed_mps"].as_f64().unwrap()
            < plain["terminal_speed_mps"].as_f64().unwrap()
    );
    assert!(
        winged["final_speed_mps"].as_f64().unwrap() < plain["final_speed_mps"].as_f64().unwrap()
    );
}

#[test]
fn integrators_agree_on_the_standing_start() {
    let dir = temp_dir("integrators");
    let d = dir.to_str().unwrap();
    let rk4 = halfcar_json(&["simulate", "--json", "--duration", "4", "--out", d]);
    let euler = halfcar_json(&[
        "simulate",
        "--json",
        "--duration",
        "4",
        "--integrator",
        "semi-implicit-euler",
        "--dt",
        "1e-4",
        "--substeps",
        "1",
        "--out",
        d,
    ]);
    let a = rk4["time_to_80kmh_s"].as_f64().unwrap();
    let b = euler["time_to_80kmh_s"].as_f64().unwrap();
    assert!(
        (a - b).abs() < 5e-3,
        "rk4 {a} s vs semi-implicit Euler {b} s"
    );
}

#[test]
fn equilibrium_and_inspect_emit_the_documented_keys() {
    let v = halfcar_json(&["equilibrium", "--json"]);
    for key in [
        "q",
        "normal_forces",
        "stiffness_eigenvalues",
        "stable",
        "converged",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["converged"], true);
    assert_eq!(v["stable"], true);
    let q: Vec<String> = v["q"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.to_string())
        .collect();
    let inspect = halfcar_json(&["inspect", "--json", "--q", &q.join(",")]);
    for key in ["mass_matrix", "forces", "qdd", "sdot", "outputs"] {
        assert!(inspect.get(key).is_some(), "missing {key}");
    }
    assert_eq!(inspect["mass_matrix"].as_array().unwrap().len(), 11);
    // At the equilibrium the car is at rest: every acceleration vanishes.
    for a in inspect["qdd"].as_array().unwrap() {
        assert!(a.as_f64().unwrap().abs() < 1e-5, "qdd {a}");
    }
    for name in [
        "gravity",
        "suspension",
        "contact_normal",
        "drag",
        "wings",
        "velocity_terms",
    ] {
        assert!(
            inspect["forces"].get(name).is_some(),
            "missing force {name}"
        );
    }
}

#[test]
fn bad_arguments_fail_with_a_reason() {
    let cases: [(&[&str], &str); 5] = [
        (
            &["simulate", "--integrator", "leapfrog"],
            "unknown integrator",
        ),
        (&["simulate", "--dt=-1"], "dt"),
        (&["simulate", "--duration", "nan"], "duration"),
        (&["inspect", "--q", "1,2,3"], "11 comma-separated"),
        (
            &[
                "equilibrium",
                "--initial",
                "pi/2,0,0.25,0,0,0,0,0.22,0.22,pi,0",
            ],
            "does not touch the road",
        ),
    ];
    for (args, needle) in cases {
        let out = halfcar(args);
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle),
            "{args:?}: stderr {err:?} lacks {needle:?}"
        );
    }
}

/// A killed run leaves no file that looks complete: the CSV streams into a
/// hidden staging folder and appears only when the run ends; the previous
/// run's files are gone as soon as the next run starts; the next run in the
/// folder removes the killed one's staging folder.
#[test]
fn a_killed_run_leaves_no_complete_looking_file() {
    use std::time::{Duration, Instant};
    let dir = temp_dir("killed");
    let out = dir.to_str().unwrap();
    let short = ["simulate", "--duration", "0.2", "--no-plots", "--out", out];
    assert!(halfcar(&short).status.success());
    assert!(dir.join("simulate.csv").exists());

    let mut child = std::process::Command::new(halfcar_suite::halfcar_bin())
        .args(["simulate", "--duration", "3600", "--record-every", "50"])
        .args(["--no-plots", "--out", out])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait (bounded) until rows stream into the staging folder.
    let start = Instant::now();
    let staged = loop {
        let found = std::fs::read_dir(&dir).unwrap().flatten().find_map(|e| {
            let csv = e
                .path()
                .join(".simulate.csv.partial-".to_string() + &child.id().to_string());
            let name = e.file_name().into_string().unwrap_or_default();
            (name.starts_with(".partial-")
                && std::fs::metadata(&csv).is_ok_and(|m| m.len() > 100_000))
            .then_some(csv)
        });
        if let Some(csv) = found {
            break csv;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no rows streamed"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(
        !dir.join("simulate.csv").exists(),
        "the previous run's CSV is still there while another run writes"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !dir.join("simulate.csv").exists(),
        "a killed run left simulate.csv"
    );
    assert!(
        staged.exists(),
        "the partial rows stay in the hidden staging folder"
    );

    // The next run cleans up and writes a whole file.
    assert!(halfcar(&short).status.success());
    let csv = std::fs::read_to_string(dir.join("simulate.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 201, "header + 201 rows");
    let hidden: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(".partial-"))
        .collect();
    assert!(hidden.is_empty(), "stale staging folders: {hidden:?}");
}

/// A run that fails leaves neither its own partial files nor the previous
/// run's (which would look like its own).
#[test]
fn a_failed_run_leaves_no_files() {
    let dir = temp_dir("failed");
    let out = dir.to_str().unwrap();
    assert!(halfcar(&["simulate", "--duration", "0.2", "--out", out])
        .status
        .success());
    assert!(dir.join("simulate.csv").exists() && dir.join("speed.png").exists());
    // The linear model has no drag or bearing friction worth the name: the
    // standing start runs past the speed bound part-way and is refused.
    let failed = halfcar(&["simulate", "--linear", "--duration", "60", "--out", out]);
    assert!(!failed.status.success(), "a diverging run must fail");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with(".halfcar-outputs"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}
