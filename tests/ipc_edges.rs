//! The edges of the services with real processes: one model per prefix,
//! nobody else publishes states, input `seq` gaps and disorder are counted,
//! lock-step requests are bounded and every one is answered (also under a
//! seeded fuzz of random requests), clients talk to people unless asked for
//! JSON. No wall-clock timing is asserted; every wait is a bounded hang
//! guard and a watchdog aborts a stuck test.

use halfcar_hil::ipc::payload::{
    InputSample, StateSample, StepRequest, FLAG_INPUT_REJECTED, FLAG_LOCK_STEP,
    FLAG_REQUEST_REJECTED, MAX_STEPS_PER_REQUEST,
};
use halfcar_hil::ipc::services::{self, Names, StepClient};
use halfcar_suite::procs::*;
use std::time::Duration;

/// Send `req` and wait (bounded) for its answer.
fn call(client: &StepClient, req: StepRequest) -> StateSample {
    let pending = wait_until("room for a request", PATIENCE, || {
        client.send_copy(req).ok()
    });
    wait_until("the answer to a step request", PATIENCE, || {
        pending.receive().ok().flatten().map(|r| *r)
    })
}

/// A client of the lock-step service once the model answers.
fn step_client(node: &services::IpcNode, names: &Names) -> StepClient {
    let client = wait_until("the step service", PATIENCE, || {
        services::step_service(node, names)
            .ok()?
            .client_builder()
            .create()
            .ok()
    });
    // The server may not be there yet: ask for the state until it answers.
    wait_until("the lock-step model", PATIENCE, || {
        let pending = client.send_copy(StepRequest::default()).ok()?;
        let t0 = std::time::Instant::now();
        while t0.elapsed() < Duration::from_millis(200) {
            if let Ok(Some(r)) = pending.receive() {
                return Some(*r);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        None
    });
    client
}

#[test]
fn a_second_model_on_a_live_prefix_refuses_and_names_the_first() {
    let dog = Watchdog::new("second_model", Duration::from_secs(60));
    let prefix = unique_prefix("owner");
    let first = Proc::model(&dog, &prefix, &["--json", "--quiet"]);
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-observer").unwrap();
    let sub = wait_until("the state service", PATIENCE, || {
        services::state_service(&node, &names)
            .ok()?
            .subscriber_builder()
            .create()
            .ok()
    });
    wait_until("the first model to publish", PATIENCE, || {
        sub.receive().ok().flatten().map(|s| s.seq)
    });

    for extra in [&[][..], &["--lock-step"][..]] {
        let mut args = vec!["--json", "--quiet"];
        args.extend_from_slice(extra);
        let second = Proc::model(&dog, &prefix, &args);
        let (ok, out, err) = second.finish(PATIENCE);
        assert!(!ok, "a second model must not start: {out}");
        assert!(
            err.contains(&format!("pid {}", first.pid())) && err.contains(&prefix),
            "the refusal names the running model and the prefix: {err}"
        );
    }

    // Nobody else may publish states either.
    let fake = services::state_service(&node, &names)
        .unwrap()
        .publisher_builder()
        .create();
    assert!(fake.is_err(), "a second state publisher was admitted");

    first.signal(15);
    let report = first.json(PATIENCE);
    assert_eq!(
        report["inputs_accepted"], 0,
        "the refused models took nothing"
    );
}

#[test]
fn input_seq_gaps_are_lost_and_zero_or_backwards_seq_is_refused() {
    let dog = Watchdog::new("input_seq", Duration::from_secs(60));
    let prefix = unique_prefix("seq");
    let m = Proc::model(
        &dog,
        &prefix,
        &["--json", "--quiet", "--input-timeout", "10000"],
    );
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-driver").unwrap();
    let sub = wait_until("the state service", PATIENCE, || {
        services::state_service(&node, &names)
            .ok()?
            .subscriber_builder()
            .create()
            .ok()
    });
    let publisher = services::input_service(&node, &names)
        .unwrap()
        .publisher_builder()
        .create()
        .unwrap();
    let latest = |pred: &dyn Fn(&StateSample) -> bool| {
        wait_until("a matching state", PATIENCE, || {
            let mut found = None;
            while let Ok(Some(s)) = sub.receive() {
                if pred(&s) {
                    found = Some(*s);
                }
            }
            found
        })
    };
    latest(&|_| true);
    let send = |seq: u64, t_r: f64| {
        publisher
            .send_copy(InputSample {
                seq,
                torque: [0.0, t_r],
                ..Default::default()
            })
            .unwrap();
    };
    send(1, 10.0);
    latest(&|s| s.input_seq == 1);
    send(2, 20.0);
    latest(&|s| s.input_seq == 2);
    send(6, 60.0); // 3, 4, 5 lost
    let s = latest(&|s| s.input_seq == 6);
    assert_eq!(s.inputs_lost, 3);
    send(4, 40.0); // backwards
    send(6, 61.0); // repeated
    send(0, 0.0); // the scenario's number
    let s = latest(&|s| s.inputs_out_of_order >= 3);
    assert_eq!(
        (s.input_seq, s.input[1]),
        (6, 60.0),
        "refused inputs are not used"
    );
    send(7, 70.0);
    let s = latest(&|s| s.input_seq == 7);
    assert_eq!((s.inputs_lost, s.inputs_out_of_order), (3, 3));

    m.signal(15);
    let report = m.json(PATIENCE);
    assert_eq!(report["inputs_lost"], 3);
    assert_eq!(report["inputs_out_of_order"], 3);
    assert_eq!(report["inputs_accepted"], 4);
}

#[test]
fn lock_step_refuses_oversized_and_malformed_requests_and_reports_requests() {
    let dog = Watchdog::new("lock_step_bounds", Duration::from_secs(60));
    let prefix = unique_prefix("bounds");
    let m = Proc::model(&dog, &prefix, &["--lock-step", "--json", "--quiet"]);
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-lockstep").unwrap();
    let client = step_client(&node, &names);
    let input = |seq| InputSample {
        seq,
        torque: [0.0, 300.0],
        ..Default::default()
    };
    let r = call(
        &client,
        StepRequest {
            input: input(1),
            steps: 4_000_000_000,
            reserved: 0,
        },
    );
    assert_ne!(r.flags & FLAG_REQUEST_REJECTED, 0, "{r:?}");
    assert_eq!(r.step, 0, "a refused request takes no step");
    let r = call(
        &client,
        StepRequest {
            input: input(2),
            steps: 5,
            reserved: 1,
        },
    );
    assert_ne!(r.flags & FLAG_REQUEST_REJECTED, 0, "reserved must be 0");
    assert_eq!(r.step, 0);
    let r = call(
        &client,
        StepRequest {
            input: input(3),
            steps: MAX_STEPS_PER_REQUEST,
            reserved: 0,
        },
    );
    assert_eq!(r.flags & FLAG_REQUEST_REJECTED, 0);
    assert_eq!(
        r.step,
        u64::from(MAX_STEPS_PER_REQUEST),
        "the maximum is served"
    );
    assert_eq!((r.requests_served, r.requests_rejected), (4, 2), "{r:?}");

    m.signal(15);
    let report = m.json(PATIENCE);
    assert_eq!(report["mode"], "lock-step");
    assert_eq!(report["requests"], 4, "the probe and three requests");
    assert_eq!(report["requests_rejected"], 2);
    assert_eq!(report["steps"], MAX_STEPS_PER_REQUEST);
    assert_eq!(report["dt_s"], 0.001, "dt is the scenario's");
    assert!(report["wake_latency"].is_null(), "no clock in lock-step");
    assert!(report["rate_hz"].is_null());
    assert_eq!(report["step_compute"]["count"], 1);
}

#[test]
fn lock_step_model_stops_on_sigterm_while_busy() {
    let dog = Watchdog::new("lock_step_sigterm", Duration::from_secs(60));
    let prefix = unique_prefix("busy");
    let m = Proc::model(&dog, &prefix, &["--lock-step"]);
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-lockstep").unwrap();
    let client = step_client(&node, &names);
    let req = StepRequest {
        input: InputSample {
            seq: 1,
            torque: [0.0, 300.0],
            ..Default::default()
        },
        steps: MAX_STEPS_PER_REQUEST,
        reserved: 0,
    };
    // Keep the model busy, then stop it: it leaves between two steps.
    let first = call(&client, req);
    let _in_flight = client.send_copy(req).unwrap();
    m.signal(15);
    let (ok, out, err) = m.finish(PATIENCE);
    assert!(ok, "the model did not stop cleanly: {err}");
    // The human summary of a lock-step run counts requests, not periods.
    assert!(out.contains("requests") && out.contains("served"), "{out}");
    assert!(!out.contains("wake latency"), "{out}");
    assert!(first.step > 0);
}

/// A small xorshift generator: the fuzz cases are the same on every run.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
    fn float(&mut self) -> f64 {
        match self.next() % 8 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => f64::from_bits(self.next()),
            4 => 0.0,
            _ => (self.next() % 20_000) as f64 / 10.0 - 1000.0,
        }
    }
    fn small(&mut self) -> f64 {
        match self.next() % 6 {
            0 => self.float(),
            _ => ((self.next() % 2001) as f64 - 1000.0) * 1e-5,
        }
    }
}

#[test]
fn fuzzed_step_requests_are_all_answered_and_the_state_stays_finite() {
    let dog = Watchdog::new("lock_step_fuzz", Duration::from_secs(90));
    let prefix = unique_prefix("fuzz");
    let m = Proc::model(&dog, &prefix, &["--lock-step", "--json", "--quiet"]);
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-fuzz").unwrap();
    let client = step_client(&node, &names);
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let (mut accepted, mut refused) = (0u64, 0u64);
    let mut step = 0;
    for i in 0..400u64 {
        let steps = match rng.next() % 10 {
            0 => rng.next() as u32,
            1 => MAX_STEPS_PER_REQUEST + 1 + (rng.next() % 1000) as u32,
            2 => 0,
            _ => (rng.next() % 50) as u32,
        };
        let req = StepRequest {
            input: InputSample {
                seq: rng.next(),
                torque: [rng.float(), rng.float()],
                road_height: [rng.small(), rng.small()],
                road_rate: [rng.small(), rng.small()],
            },
            steps,
            reserved: if rng.next().is_multiple_of(8) {
                rng.next() as u32
            } else {
                0
            },
        };
        let r = call(&client, req);
        assert_ne!(r.flags & FLAG_LOCK_STEP, 0, "request {i}: {r:?}");
        assert_eq!(
            r.input_seq, req.input.seq,
            "request {i} got another's answer"
        );
        let refused_now = r.flags & (FLAG_REQUEST_REJECTED | FLAG_INPUT_REJECTED) != 0;
        if req.steps > MAX_STEPS_PER_REQUEST || req.reserved != 0 {
            assert_ne!(r.flags & FLAG_REQUEST_REJECTED, 0, "request {i}: {req:?}");
        }
        if refused_now {
            refused += 1;
            assert_eq!(r.step, step, "a refused request {i} took steps");
        } else {
            accepted += 1;
            assert!(r.step <= step + u64::from(req.steps));
        }
        step = r.step;
        let finite =
            r.q.iter().chain(&r.qd).chain(&r.s).all(|v| v.is_finite()) && r.time.is_finite();
        assert!(finite, "request {i} left a non-finite state: {r:?}");
    }
    assert!(
        accepted > 20 && refused > 100,
        "{accepted} accepted, {refused} refused"
    );
    m.signal(15);
    let report = m.json(PATIENCE);
    assert_eq!(report["requests"], 401, "every request was answered");
}

#[test]
fn clients_talk_to_people_and_say_when_no_model_is_there() {
    let dog = Watchdog::new("clients_human", Duration::from_secs(60));
    let prefix = unique_prefix("nobody");
    let monitor = Proc::halfcar(
        &dog,
        "monitor",
        &[
            "client",
            "--service-prefix",
            &prefix,
            "monitor",
            "--duration",
            "0.5",
            "--lost-after-ms",
            "100",
        ],
    );
    let (ok, out, err) = monitor.finish(PATIENCE);
    assert!(ok, "{err}");
    assert!(
        err.contains(&format!("no model on prefix `{prefix}`")),
        "{err}"
    );
    assert!(!err.contains("dead model node"), "{err}");
    assert!(
        serde_json::from_str::<serde_json::Value>(&out).is_err(),
        "JSON only with --json: {out}"
    );
    assert!(out.contains("received") && out.contains('0'), "{out}");

    let lock = Proc::halfcar(
        &dog,
        "lock-step client",
        &[
            "client",
            "--service-prefix",
            &prefix,
            "lock-step",
            "--timeout-ms",
            "300",
        ],
    );
    let (ok, _, err) = lock.finish(PATIENCE);
    assert!(!ok);
    assert!(
        err.contains(&format!("no model on prefix `{prefix}`")),
        "{err}"
    );
}
