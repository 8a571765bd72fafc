//! The command line at its edges, run as a user would: negative numbers
//! reach the command and are refused with their value, inputs beyond the
//! limits, switches given as parameters, files given to the wrong option,
//! and the default output folders of every command.

use halfcar_suite::{halfcar, temp_dir};

/// Run `halfcar args`; it must fail; returns stderr.
fn refused(args: &[&str]) -> String {
    let out = halfcar(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "halfcar {args:?} succeeded: {err}");
    err
}

#[test]
fn negative_numbers_are_refused_with_their_value_not_as_unknown_arguments() {
    for args in [
        &["simulate", "--duration", "-1"][..],
        &["simulate", "--dt", "-1"],
        &["run", "--rate", "-1"],
        &["run", "--spin-us", "-1", "--duration", "0.1"],
        &["client", "monitor", "--duration", "-1"],
        &["client", "drive", "--rate", "-1"],
        &["frf", "--fmin", "-1"],
        &[
            "sweep",
            "--param",
            "k_s_r",
            "--values",
            "1",
            "--duration",
            "-1",
        ],
        &["simulate", "--substeps", "-1"],
        &["equilibrium", "--max-iterations", "-1"],
    ] {
        let err = refused(args);
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
        assert!(
            err.contains("-1"),
            "{args:?}: the error names the value: {err}"
        );
    }
}

#[test]
fn inspect_checks_the_input_against_the_limits() {
    let q = "0,0,0.5,0,0,0,0,0.2,0.2,0,0";
    let err = refused(&["inspect", "--q", q, "--u", "0,9000,0,0,0,0"]);
    assert!(err.contains("9000") && err.contains("5000"), "{err}");
}

#[test]
fn sweeping_the_wings_says_they_are_a_switch() {
    let err = refused(&["sweep", "--param", "wings", "--values", "0,1"]);
    assert!(err.contains("switch") && err.contains("--wings"), "{err}");
    assert!(!err.contains("did you mean"), "{err}");
}

#[test]
fn files_given_to_the_wrong_option_get_a_hint_and_refusals_name_the_file() {
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/standing-start.toml");
    let err = refused(&["simulate", "--params", scenario, "--duration", "0.01"]);
    assert!(
        err.contains("scenario file") && err.contains("--scenario"),
        "{err}"
    );
    let params = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/stiff-rear.toml");
    let err = refused(&["simulate", "--scenario", params]);
    assert!(
        err.contains("parameter file") && err.contains("--params"),
        "{err}"
    );

    let dir = temp_dir("cli-edges");
    let file = dir.join("waves.toml");
    std::fs::write(
        &file,
        "duration = 1.0\n[drive]\nkind = \"constant\"\ntorque = [0.0, 300.0]\n\
         [road]\nkind = \"sinusoid\"\namplitude = 2.0\nwavelength = 3.0\n",
    )
    .unwrap();
    let err = refused(&["simulate", "--scenario", file.to_str().unwrap()]);
    for part in ["waves.toml", "`road`", "`amplitude` = 2", "1 m"] {
        assert!(err.contains(part), "{part}: {err}");
    }
}

#[test]
fn every_command_that_writes_has_a_default_folder_under_out() {
    for (cmd, folder) in [
        ("simulate", "out/simulate"),
        ("sweep", "out/sweep"),
        ("modes", "out/modes"),
        ("equilibrium", "out/equilibrium"),
        ("frf", "out/frf"),
    ] {
        let out = halfcar(&[cmd, "--help"]);
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(
            help.contains(&format!("[default: {folder}")),
            "{cmd} --help: {help}"
        );
    }
}
