//! Parameter and scenario files through the real `halfcar` binary: the
//! `params` template reads back as the defaults, overrides take effect in
//! the documented order, and bad files fail with the file, key and reason.

use halfcar_core::Params;
use halfcar_suite::{halfcar, temp_dir};
use std::path::Path;

fn stdout_ok(args: &[&str]) -> String {
    let out = halfcar(args);
    assert!(
        out.status.success(),
        "halfcar {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn stderr_failing(args: &[&str]) -> String {
    let out = halfcar(args);
    assert!(!out.status.success(), "halfcar {args:?} should fail");
    assert_eq!(out.status.code(), Some(1));
    String::from_utf8(out.stderr).unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

/// The value of `key = value` in a parameter file text.
fn value_of(text: &str, key: &str) -> f64 {
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("{key} = ")))
        .unwrap_or_else(|| panic!("no {key} in\n{text}"))
        .trim()
        .parse()
        .unwrap()
}

#[test]
fn the_params_template_lists_every_parameter_with_its_unit_and_reads_back() {
    let dir = temp_dir("params-template");
    let template = stdout_ok(&["params"]);
    let defaults = Params::default();
    for f in Params::FIELDS {
        assert_eq!(
            value_of(&template, f.name),
            defaults.get(f.name).unwrap(),
            "{}",
            f.name
        );
        assert!(
            template.contains(&format!("[{}]", f.unit)),
            "unit of {}",
            f.name
        );
    }
    assert!(template.contains("wings = false"));
    let file = write(&dir, "all.toml", &template);
    assert_eq!(stdout_ok(&["params", "--params", &file]), template);
}

#[test]
fn overrides_apply_in_order_defaults_scenario_params_then_command_line() {
    let dir = temp_dir("params-order");
    write(&dir, "scenario-params.toml", "k_s_r = 2000.0\nc_d = 0.7\n");
    let scenario = write(
        &dir,
        "s.toml",
        "duration = 0.1\ndt = 0.002\nparams = \"scenario-params.toml\"\n\
         [drive]\nkind = \"constant\"\ntorque = [0.0, 100.0]\n",
    );
    let cli = write(&dir, "cli.toml", "k_s_r = 2500\nwings = true\n");
    let merged = stdout_ok(&["params", "--scenario", &scenario, "--params", &cli]);
    assert_eq!(value_of(&merged, "k_s_r"), 2500.0);
    assert_eq!(value_of(&merged, "c_d"), 0.7);
    assert_eq!(value_of(&merged, "k_s_f"), Params::default().k_s_f);
    assert!(merged.contains("wings = true"));
    // simulate takes dt from the file and the duration from the flag.
    let out = dir.join("out");
    let json = stdout_ok(&[
        "simulate",
        "--scenario",
        &scenario,
        "--duration",
        "0.05",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["steps"], 25);
    assert_eq!(v["dt_s"], 0.002);
    assert_eq!(v["scenario"], "s");
}

#[test]
fn bad_parameter_files_name_the_file_the_key_and_the_reason() {
    let dir = temp_dir("params-bad");
    let cases = [
        (
            "typo.toml",
            "k_s_rr = 1600.0\n",
            "key `k_s_rr`: unknown parameter (did you mean `k_s_r`?)",
        ),
        ("negative.toml", "m_f = -5.0\n", "key `m_f`: must be > 0"),
        (
            "text.toml",
            "mu = \"high\"\n",
            "key `mu`: must be a number, not a string",
        ),
        (
            "angle.toml",
            "psi_pre_f = 3.0\n",
            "key `psi_pre_f`: must be an angle",
        ),
        ("syntax.toml", "k_s_r = = 3\n", "line 1"),
    ];
    for (name, text, reason) in cases {
        let file = write(&dir, name, text);
        for cmd in ["params", "simulate", "equilibrium"] {
            let err = stderr_failing(&[cmd, "--params", &file]);
            assert!(err.contains(name), "{cmd} {name}: {err}");
            assert!(err.contains(reason), "{cmd} {name}: {err}");
        }
    }
    let err = stderr_failing(&["params", "--params", "/no/such/file.toml"]);
    assert!(err.contains("/no/such/file.toml"), "{err}");
}

#[test]
fn bad_scenario_files_name_the_file_and_the_key() {
    let dir = temp_dir("scenario-bad");
    let drive = "[drive]\nkind = \"constant\"\ntorque = [0.0, 100.0]\n";
    let cases = [
        ("extra.toml", format!("duration = 1.0\ncolour = \"red\"\n{drive}"), "unknown field `colour`"),
        ("neg.toml", format!("duration = -1.0\n{drive}"), "key `duration`"),
        ("nodrive.toml", "duration = 1.0\n".to_string(), "missing field `drive`"),
        (
            "unsorted.toml",
            "duration = 1.0\n[drive]\nkind = \"table\"\nrows = [[1.0, 0.0, 1.0], [0.5, 0.0, 2.0]]\n"
                .to_string(),
            "key `drive`: `rows[1]`",
        ),
        (
            "road.toml",
            format!("duration = 1.0\n{drive}[road]\nkind = \"table\"\npoints = [[1.0, 0.0], [1.0, 0.1]]\n"),
            "key `road`: `points[1]`",
        ),
        (
            "class.toml",
            format!("duration = 1.0\n{drive}[road]\nkind = \"iso8608\"\nclass = \"Q\"\nseed = 1\n"),
            "`class` must be one of A to H",
        ),
        (
            "q.toml",
            format!("duration = 1.0\n{drive}[initial]\nkind = \"state\"\nq = [0.0, 1.0]\n"),
            "length 11",
        ),
        ("torque.toml", "duration = 1.0\n[drive]\nkind = \"constant\"\ntorque = [0.0, 9e9]\n".into(), "input limit"),
    ];
    for (name, text, reason) in cases {
        let file = write(&dir, name, &text);
        let err = stderr_failing(&["simulate", "--scenario", &file]);
        assert!(err.contains(name), "{name}: {err}");
        assert!(err.contains(reason), "{name}: {err}");
    }
}

#[test]
fn a_given_initial_state_is_where_the_run_starts() {
    let dir = temp_dir("scenario-state");
    // the initial position of docs/model.md (§8.1) raised by 2 cm (tires off the ground),
    // rolling forward at 5 m/s.
    let q = "[0.0, 0.0, 0.27, 0.0, 0.0, 0.0, 0.0, 0.24, 0.24, 3.141592653589793, 0.0]";
    let qd = "[0.0, 5.0, 0.0, -22.727272727272727, -22.727272727272727, -22.727272727272727, -22.727272727272727, 0.0, 0.0, 0.0, 0.0]";
    let file = write(
        &dir,
        "drop.toml",
        &format!(
            "duration = 0.2\n[initial]\nkind = \"state\"\nq = {q}\nqd = {qd}\n\
             [drive]\nkind = \"constant\"\ntorque = [0.0, 0.0]\n"
        ),
    );
    let out = dir.join("out");
    stdout_ok(&[
        "simulate",
        "--scenario",
        &file,
        "--out",
        out.to_str().unwrap(),
    ]);
    let mut reader = csv::Reader::from_path(out.join("simulate.csv")).unwrap();
    let headers = reader.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    let get = |i: usize, name: &str| rows[i][col(name)].parse::<f64>().unwrap();
    assert_eq!(get(0, "q.y_f [m]"), 0.27);
    assert_eq!(get(0, "q.y_tR [m]"), 0.24);
    assert_eq!(get(0, "qd.x_f [m/s]"), 5.0);
    // Anchors under the hubs (tread undeflected): front hub at
    // x = 0.40 + 0.33, rear at −0.45 − 0.35 (docs/model.md, theta_f = 0).
    assert!((get(0, "s.s_F [m]") - 0.73).abs() < 1e-12);
    assert!((get(0, "s.s_R [m]") + 0.80).abs() < 1e-12);
    // Off the ground at the start, on it before 2 cm of free fall (64 ms)
    // plus margin has passed.
    assert_eq!(get(0, "normal_force_F [N]"), 0.0);
    let landed = (0..rows.len()).find(|&i| get(i, "normal_force_R [N]") > 0.0);
    let t = get(landed.expect("lands"), "time [s]");
    assert!(t > 0.005 && t < 0.15, "lands at {t}");
}

#[test]
fn the_scenario_chooses_the_linear_model_and_linear_overrides_it() {
    let dir = temp_dir("scenario-linear");
    let body = "duration = 1.0\n[drive]\nkind = \"constant\"\ntorque = [0.0, 100.0]\n";
    let linear = write(&dir, "lin.toml", &format!("model = \"linear\"\n{body}"));
    let nonlinear = write(&dir, "nonlin.toml", body);
    let out = dir.join("out");
    let speed = |args: &[&str]| -> f64 {
        let mut all = vec![
            "simulate",
            "--json",
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ];
        all.extend_from_slice(args);
        let v: serde_json::Value = serde_json::from_str(&stdout_ok(&all)).unwrap();
        v["final_speed_mps"].as_f64().unwrap()
    };
    let from_file = speed(&["--scenario", &linear]);
    let from_flag = speed(&["--scenario", &nonlinear, "--linear"]);
    let full = speed(&["--scenario", &nonlinear]);
    assert_eq!(from_file, from_flag);
    // Both models accelerate the car; they are different models.
    assert!(from_file > 1.0 && full > 1.0);
    assert_ne!(from_file, full);
}
