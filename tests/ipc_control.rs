//! The control service against a real `halfcar run`: a client adds a
//! rear wheel-speed dropout, the published state marks it active and
//! carries the held (faulted) and the true wheel speed, the client clears
//! it and the sensor reads true again; every change is in the run's JSON
//! with its model time. Refused requests get their reason code and change
//! nothing. No wall-clock timing is asserted; every wait is bounded.

use halfcar_core::Outputs;
use halfcar_hil::ipc::control::*;
use halfcar_hil::ipc::payload::{StateSample, FLAG_SIGNAL_ACTIVE};
use halfcar_hil::ipc::services::{self, ControlClient, Names, StateSubscriber};
use halfcar_suite::procs::*;
use std::time::Duration;

struct Control {
    client: ControlClient,
    seq: u64,
}

impl Control {
    /// A client, once the model's server is there (a request sent before
    /// would be lost).
    fn open(node: &services::IpcNode, names: &Names) -> Control {
        let service = services::control_service(node, names).unwrap();
        let client = service.client_builder().create().unwrap();
        wait_until("the model's control server", PATIENCE, || {
            services::has_control_server(&service).then_some(())
        });
        Control { client, seq: 0 }
    }

    fn call(&mut self, mut req: ControlRequest) -> ControlResponse {
        self.seq += 1;
        req.seq = self.seq;
        let pending = self.client.send_copy(req).unwrap();
        let r = wait_until("a control response", PATIENCE, || {
            pending.receive().ok().flatten().map(|r| *r)
        });
        assert_eq!(r.seq, self.seq, "the response echoes the request");
        r
    }

    fn add(&mut self, signal: SignalSpec) -> ControlResponse {
        self.call(ControlRequest {
            command: CMD_ADD,
            signal,
            ..Default::default()
        })
    }

    fn command(&mut self, command: u32, slot: u32, on: u32) -> ControlResponse {
        self.call(ControlRequest {
            command,
            slot,
            on,
            ..Default::default()
        })
    }
}

fn channel(name: &str) -> usize {
    Outputs::channel_index(name).unwrap()
}

fn sensor(name: &str, effect: &str, value: f64) -> SignalSpec {
    SignalSpec {
        target_kind: TARGET_OUTPUT,
        target_index: channel(name) as u32,
        effect: effect_code(effect).unwrap(),
        activation: ACTIVATION_MANUAL,
        value,
        on: 1,
        ..Default::default()
    }
}

/// Samples until one satisfies `pred`; returns it and the ones before.
fn collect_until(
    sub: &StateSubscriber,
    what: &str,
    pred: impl Fn(&StateSample) -> bool,
) -> (StateSample, Vec<StateSample>) {
    let mut seen = Vec::new();
    let last = wait_until(what, PATIENCE, || {
        while let Ok(Some(s)) = sub.receive() {
            if pred(&s) {
                return Some(*s);
            }
            seen.push(*s);
        }
        None
    });
    (last, seen)
}

#[test]
fn a_client_drops_out_the_rear_wheel_speed_sees_faulted_and_true_and_clears_it() {
    let dog = Watchdog::new("control_dropout", Duration::from_secs(60));
    let prefix = unique_prefix("control");
    let model = Proc::model(&dog, &prefix, &["--json", "--quiet"]);
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-control").unwrap();
    let sub = services::state_service(&node, &names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let mut control = Control::open(&node, &names);
    let wheel = channel("wheel_speed_R");
    // The car is launching (300 N·m): the rear wheel speeds up.
    collect_until(&sub, "the launch to start", |s| s.outputs_true[wheel] > 5.0);

    let mut dropout = sensor("wheel_speed_R", "dropout", 0.0);
    dropout.mode = 0; // hold
    let ack = control.add(dropout);
    assert_eq!(ack.status, 0, "{ack:?}");
    assert_eq!(ack.slot, 0);
    assert_eq!(ack.occupied, 1);
    assert_eq!(ack.changes, 1);
    assert_eq!(decode(&ack.signals[0]), decode(&dropout));
    let (added_at, added_step) = (ack.time, ack.step);

    // Active from the next step on: the sensor holds, the truth goes on.
    let (first, _) = collect_until(&sub, "the dropout to act", |s| s.signals_active & 1 != 0);
    assert!(first.step > added_step, "acts from the step after the ack");
    assert!(first.flags & FLAG_SIGNAL_ACTIVE != 0);
    assert_eq!(first.signal_changes, 1);
    let held = first.outputs[wheel];
    let (later, during) = collect_until(&sub, "the wheel to speed up", |s| {
        s.outputs_true[wheel] > held + 2.0
    });
    for s in during
        .iter()
        .chain([&later])
        .filter(|s| s.step >= first.step)
    {
        assert_eq!(
            s.outputs[wheel], held,
            "the faulted sensor holds at step {}",
            s.step
        );
        assert_eq!(s.signals_active, 1);
        for (i, (seen, truth)) in s.outputs.iter().zip(&s.outputs_true).enumerate() {
            if i != wheel {
                assert_eq!(seen, truth, "channel {i} is not faulted");
            }
        }
    }
    assert!(later.outputs_true[wheel] > later.outputs[wheel] + 2.0);

    let ack = control.command(CMD_CLEAR, 0, 0);
    assert_eq!((ack.status, ack.occupied, ack.changes), (0, 0, 2));
    let (clean, _) = collect_until(&sub, "the sensor to read true", |s| {
        s.step > ack.step && s.signal_changes == 2
    });
    assert_eq!(clean.signals_active, 0);
    assert_eq!(clean.flags & FLAG_SIGNAL_ACTIVE, 0);
    assert_eq!(clean.outputs, clean.outputs_true);

    model.signal(15);
    let report = model.json(PATIENCE);
    let changes = report["signals"]["changes"].as_array().unwrap();
    assert_eq!(changes.len(), 2, "{report}");
    assert_eq!(changes[0]["command"], "add");
    assert_eq!(changes[0]["status"], "accepted");
    assert_eq!(changes[0]["time_s"], added_at);
    assert_eq!(changes[0]["signal"]["signal"], "wheel_speed_R");
    assert_eq!(changes[0]["signal"]["kind"], "dropout");
    assert_eq!(changes[1]["command"], "clear");
    assert_eq!(changes[1]["time_s"], ack.time);
    assert_eq!(report["signals"]["control_refused"], 0);
}

#[test]
fn refused_requests_name_their_reason_and_change_nothing() {
    let dog = Watchdog::new("control_refused", Duration::from_secs(60));
    let prefix = unique_prefix("control-refused");
    let model = Proc::model(&dog, &prefix, &["--json", "--quiet"]);
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-control").unwrap();
    let mut control = Control::open(&node, &names);
    let gyro = sensor("pitch_rate", "offset", 0.02);

    let before = control.command(CMD_LIST, 0, 0);
    assert_eq!((before.status, before.occupied, before.changes), (0, 0, 0));
    let refused = |r: &ControlResponse, why: Reason, what: &str| {
        assert_eq!(Reason::from_code(r.status), Some(why), "{what}: {r:?}");
        assert_eq!(r.slot, NO_SLOT, "{what}");
    };
    // Bad target: `time` is the clock, not a sensor; no input 6.
    let r = control.add(SignalSpec {
        target_index: 0,
        ..gyro
    });
    refused(&r, Reason::BadTarget, "time");
    let r = control.add(SignalSpec {
        target_kind: TARGET_INPUT,
        target_index: 6,
        ..gyro
    });
    refused(&r, Reason::BadTarget, "input 6");
    // Bad parameters.
    refused(
        &control.add(sensor("pitch_rate", "quantize", 0.0)),
        Reason::BadValue,
        "quantize 0",
    );
    refused(
        &control.add(sensor("pitch_rate", "offset", f64::INFINITY)),
        Reason::BadValue,
        "offset inf",
    );
    refused(
        &control.add(SignalSpec {
            mode: 512,
            ..sensor("pitch_rate", "delay", 0.0)
        }),
        Reason::BadMode,
        "delay 512",
    );
    refused(
        &control.add(SignalSpec { effect: 0, ..gyro }),
        Reason::BadEffect,
        "effect 0",
    );
    refused(
        &control.command(CMD_REMOVE, 3, 0),
        Reason::UnknownSlot,
        "remove 3",
    );
    // `slot` comes before `on` on the wire: the empty slot decides (a
    // full slot with on = 2 is `bad-on`, below).
    refused(
        &control.command(CMD_SWITCH, 3, 2),
        Reason::UnknownSlot,
        "switch 3 with on = 2",
    );
    refused(&control.command(9, 0, 0), Reason::BadCommand, "command 9");
    let after = control.command(CMD_LIST, 0, 0);
    assert_eq!((after.occupied, after.changes), (0, 0), "nothing changed");

    // A full bench: 64 manual signals (off: the car is not disturbed).
    let off = SignalSpec { on: 0, ..gyro };
    for slot in 0..64 {
        let r = control.add(off);
        assert_eq!((r.status, r.slot), (0, slot), "add {slot}");
    }
    let full = control.add(off);
    refused(&full, Reason::BenchFull, "65th");
    assert_eq!(full.occupied, u64::MAX);
    assert_eq!(full.changes, 64, "the refusal is no change");
    // A window cannot be switched; a manual one can.
    let r = control.command(CMD_REMOVE, 5, 0);
    assert_eq!((r.status, r.slot), (0, 5));
    let windowed = SignalSpec {
        activation: ACTIVATION_WINDOW,
        on: 0,
        start: 0.0,
        end: 1e9,
        ..gyro
    };
    assert_eq!(control.add(windowed).slot, 5, "the free slot is reused");
    refused(
        &control.command(CMD_SWITCH, 5, 1),
        Reason::NotManual,
        "switch a window",
    );
    refused(&control.command(CMD_SWITCH, 6, 2), Reason::BadOn, "on = 2");
    let r = control.command(CMD_SWITCH, 6, 1);
    assert_eq!((r.status, r.signals[6].on), (0, 1));

    // The command line: an ack in JSON, a refusal with exit status 1.
    let cli = |args: &[&str]| {
        let mut all = vec!["client", "--service-prefix", &prefix, "--json", "fault"];
        all.extend_from_slice(args);
        halfcar_suite::halfcar(&all)
    };
    let out = cli(&["clear"]);
    assert!(out.status.success());
    let out = cli(&[
        "add",
        "--signal",
        "wheel_speed_F",
        "--kind",
        "gain",
        "--value",
        "0.5",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ack: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(ack["status"], "accepted");
    assert_eq!(ack["slot"], 0);
    assert_eq!(ack["signals"][0]["kind"], "gain");
    let out = cli(&["switch", "0", "on"]);
    assert!(!out.status.success());
    let ack: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(ack["status"], "not-manual");
    let out = cli(&[
        "add",
        "--signal",
        "wheel_sped_F",
        "--kind",
        "gain",
        "--value",
        "2",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--signal `wheel_sped_F`"), "{err}");
    let out = cli(&[
        "add",
        "--signal",
        "wheel_speed_F",
        "--kind",
        "noise",
        "--std-dev",
        "1",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seed"));

    model.signal(15);
    let report = model.json(PATIENCE);
    let signals = &report["signals"];
    // 9 refused + 1 full + 2 switch refusals above, 1 from the command line.
    assert_eq!(signals["control_refused"], 13, "{signals}");
    let changes = signals["changes"].as_array().unwrap();
    let refusals: Vec<&str> = changes
        .iter()
        .filter(|c| c["status"] != "accepted")
        .map(|c| c["status"].as_str().unwrap())
        .collect();
    assert_eq!(
        refusals,
        [
            "bad-target",
            "bad-target",
            "bad-value",
            "bad-value",
            "bad-mode",
            "bad-effect",
            "unknown-slot",
            "unknown-slot",
            "bad-command",
            "bench-full",
            "not-manual",
            "bad-on",
            "not-manual",
        ]
    );
}

#[test]
fn run_starts_with_a_test_files_faults_on_the_bench() {
    use halfcar_hil::ipc::payload::{InputSample, StepRequest};
    let dog = Watchdog::new("run_signals", Duration::from_secs(60));
    let prefix = unique_prefix("run-signals");
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/tests/launch-wheel-speed-dropout.toml"
    );
    // A rear wheel-speed dropout (hold) for 1.0 <= t < 1.5 s, stepped in lock-step.
    let args = [
        "--lock-step",
        "--json",
        "--quiet",
        "--scenario",
        file,
        "--signals",
        file,
    ];
    let model = Proc::model(&dog, &prefix, &args);
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-run-signals").unwrap();
    let client = services::step_service(&node, &names)
        .unwrap()
        .client_builder()
        .create()
        .unwrap();
    let ask = |steps: u32, input: InputSample, limit: Duration| -> Option<StateSample> {
        let pending = client
            .send_copy(StepRequest {
                input,
                steps,
                reserved: 0,
            })
            .unwrap();
        let end = std::time::Instant::now() + limit;
        while std::time::Instant::now() < end {
            if let Ok(Some(r)) = pending.receive() {
                return Some(*r);
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        None
    };
    // A request sent before the model's server is there is lost: ask for
    // the current state (no step) until one is answered.
    let start = wait_until("the lock-step server", PATIENCE, || {
        ask(0, InputSample::default(), Duration::from_millis(50))
    });
    // The file's constant drive on a flat road, held.
    let input = InputSample::from_input(1, &halfcar_core::Input::from_array(start.input));
    assert_eq!(input.torque, [0.0, 300.0]);
    let wheel = channel("wheel_speed_R");
    let mut last = start;
    let mut held = None;
    for k in 1..=1600 {
        let s = ask(1, input, PATIENCE).expect("an answer");
        assert_eq!(s.step, k);
        let t = s.time;
        // The window starts at the sample at t = 1.0 s (within rounding of the step sums).
        if (1.0 - 1e-9..1.5 - 1e-9).contains(&t) {
            assert_eq!(s.signals_active, 1, "t = {t}");
            let h = *held.get_or_insert(last.outputs[wheel]);
            assert_eq!(s.outputs[wheel], h, "the sensor holds at t = {t}");
            if t > 1.49 {
                assert!(
                    s.outputs_true[wheel] > h + 10.0,
                    "the wheel sped up meanwhile"
                );
            }
        } else {
            assert_eq!(s.signals_active, 0, "t = {t}");
            assert_eq!(s.outputs, s.outputs_true, "t = {t}");
        }
        last = s;
    }
    assert!(held.is_some(), "the window was reached");
    model.signal(15);
    let report = model.json(PATIENCE);
    assert_eq!(report["steps"], 1600);
    assert_eq!(report["signals"]["active_at_end"], 0);

    // A bad file stops the run before it starts, naming the file.
    let out = halfcar_suite::halfcar(&[
        "run",
        "--service-prefix",
        &unique_prefix("run-signals-bad"),
        "--signals",
        concat!(env!("CARGO_MANIFEST_DIR"), "/examples/bump.toml.missing"),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bump.toml.missing"));
}
