//! Lock-step over iceoryx2 equals the offline run, bit for bit: a client
//! process steps a `run --lock-step` model process with the scenario's
//! inputs; its CSV must be byte-identical to `halfcar simulate`'s (`{}` of an
//! f64 round-trips, so equal text is equal bits).

use halfcar_suite::procs::*;
use std::time::Duration;

#[test]
fn lock_step_run_is_bit_identical_to_simulate() {
    let dog = Watchdog::new(
        "lock_step_run_is_bit_identical_to_simulate",
        Duration::from_secs(60),
    );
    let dir = halfcar_suite::temp_dir("lockstep");
    let prefix = unique_prefix("lockstep");
    let model = Proc::model(&dog, &prefix, &["--lock-step", "--json", "--quiet"]);
    let out = dir.display().to_string();
    let offline = Proc::halfcar(
        &dog,
        "simulate",
        &["simulate", "--duration", "0.8", "--out", &out],
    );
    let (ok, _, err) = offline.finish(PATIENCE);
    assert!(ok, "simulate failed: {err}");
    let expected = std::fs::read_to_string(dir.join("simulate.csv")).unwrap();
    let rows: Vec<&str> = expected.lines().collect();
    assert_eq!(rows.len(), 802, "header + initial row + 800 steps");

    for batch in ["1", "7"] {
        let csv = dir.join(format!("lock-{batch}.csv"));
        let client = Proc::halfcar(
            &dog,
            "lock-step client",
            &[
                "client",
                "--service-prefix",
                &prefix,
                "--json",
                "lock-step",
                "--steps",
                "400",
                "--batch",
                batch,
                "--csv",
                &csv.display().to_string(),
            ],
        );
        let summary = client.json(PATIENCE);
        assert_eq!(summary["steps"], 400);
        let got = std::fs::read_to_string(&csv).unwrap();
        let lines: Vec<&str> = got.lines().collect();
        if batch == "1" {
            // Every step recorded: steps 0..=400, line for line.
            assert_eq!(lines.len(), 402);
            for (i, (a, b)) in lines.iter().zip(&rows).enumerate() {
                assert!(
                    a == b,
                    "line {i} differs from simulate's (batch 1):\n{a}\n{b}"
                );
            }
        } else {
            // Every 7th step recorded (the flat-road standing start has a
            // constant input, so holding it over a batch changes nothing):
            // each recorded row equals simulate's row of the same step.
            // The second client continues at step 400, where the first left off.
            let step_col = rows[0]
                .split(',')
                .position(|h| h.starts_with("step "))
                .unwrap();
            let mut checked = 0;
            for line in lines.iter().skip(1) {
                let step: usize = line.split(',').nth(step_col).unwrap().parse().unwrap();
                assert_eq!(
                    *line,
                    rows[1 + step],
                    "row of step {step} differs (batch 7)"
                );
                checked += 1;
            }
            assert_eq!(checked, 1 + 400usize.div_ceil(7));
        }
    }
    // The model counts from where the first client left off: stop it cleanly.
    model.signal(15);
    let summary = model.json(PATIENCE);
    assert_eq!(summary["mode"], "lock-step");
    assert_eq!(summary["steps"], 800, "two clients of 400 steps each");
    assert_eq!(summary["inputs_rejected"], 0);
}
