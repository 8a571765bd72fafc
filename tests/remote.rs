//! The Zenoh bridge (`halfcar-bridge`, docs/remote.md) with real processes:
//! a model, its bridge (`serve`), and remote clients through `halfcar
//! client --zenoh`, a `mirror`, raw Zenoh sessions or Python. On
//! 127.0.0.1, and across two network namespaces joined by a veth pair
//! (root only). No wall-clock timing is asserted; every wait is a bounded
//! hang guard and a watchdog aborts a stuck test.

use halfcar_bridge::wire;
use halfcar_hil::ipc::payload::{
    InputSample, StateSample, StepRequest, FLAG_CLIENT_INPUT, FLAG_FAIL_SAFE,
};
use halfcar_hil::ipc::services::{self, Names, StateSubscriber};
use halfcar_suite::netns::NetPair;
use halfcar_suite::procs::*;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use zenoh::Wait;

fn bridge_bin() -> PathBuf {
    halfcar_suite::halfcar_bin().with_file_name("halfcar-bridge")
}

/// A TCP port for this test process (`n` < 8 tells tests apart); the
/// range 20000–56000 is outside Linux's ephemeral ports.
fn port(n: u32) -> u32 {
    20_000 + (std::process::id() % 4_500) * 8 + n
}

/// `halfcar-bridge serve` for `prefix` listening on `listen`, run through
/// `ip netns exec NS` when `ns` is given.
fn serve(dog: &Watchdog, ns: Option<&str>, prefix: &str, listen: &str, extra: &[&str]) -> Proc {
    let mut args = vec!["serve", "--service-prefix", prefix, "--listen", listen];
    args.extend_from_slice(&["--status-ms", "0", "--json"]);
    args.extend_from_slice(extra);
    let bridge = spawn_bridge(dog, "bridge", ns, &args);
    // Listening from here on (a mirror must find it when it starts).
    bridge.wait_for_stderr("serving", PATIENCE);
    bridge
}

/// A model on a fresh prefix (`tag`) with `model_args` and its bridge
/// listening on 127.0.0.1, port `port(n)`, with `bridge_args`: the
/// prefix, the bridge's endpoint, the model, the bridge.
fn served(
    dog: &Watchdog,
    tag: &str,
    n: u32,
    model_args: &[&str],
    bridge_args: &[&str],
) -> (String, String, Proc, Proc) {
    let prefix = unique_prefix(tag);
    let model = Proc::model(dog, &prefix, model_args);
    let endpoint = format!("tcp/127.0.0.1:{}", port(n));
    let bridge = serve(dog, None, &prefix, &endpoint, bridge_args);
    (prefix, endpoint, model, bridge)
}

/// `halfcar client` of the model `prefix` through the bridge at
/// `endpoint`, with `args` after.
fn remote_client<'a>(prefix: &'a str, endpoint: &'a str, args: &[&'a str]) -> Vec<&'a str> {
    let mut all = vec!["client", "--service-prefix", prefix, "--zenoh", endpoint];
    all.extend_from_slice(args);
    all
}

/// `halfcar-bridge mirror` of `remote` as local `local`, connected to `connect`.
fn mirror(dog: &Watchdog, ns: Option<&str>, remote: &str, local: &str, connect: &str) -> Proc {
    let args = [
        "mirror",
        "--remote-prefix",
        remote,
        "--local-prefix",
        local,
        "--connect",
        connect,
        "--status-ms",
        "0",
        "--json",
    ];
    let m = spawn_bridge(dog, "mirror", ns, &args);
    m.wait_for_stderr("ready:", PATIENCE);
    m
}

fn spawn_bridge(dog: &Watchdog, label: &str, ns: Option<&str>, args: &[&str]) -> Proc {
    match ns {
        Some(ns) => Proc::spawn(
            dog,
            label,
            Path::new("ip"),
            &NetPair::exec_args(ns, &bridge_bin(), args),
        ),
        None => {
            let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
            Proc::spawn(dog, label, &bridge_bin(), &args)
        }
    }
}

/// A subscriber to the model's own state, on this host (shared memory).
fn observe(prefix: &str) -> (services::IpcNode, StateSubscriber) {
    let names = Names::new(prefix).unwrap();
    let node = services::node("test-observer").unwrap();
    let sub = services::state_service(&node, &names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    (node, sub)
}

/// The newest sample that satisfies `pred`, waiting for one (bounded).
fn next_state(
    sub: &StateSubscriber,
    what: &str,
    pred: impl Fn(&StateSample) -> bool,
) -> StateSample {
    wait_until(what, PATIENCE, || {
        let mut found = None;
        while let Ok(Some(s)) = sub.receive() {
            if pred(&s) {
                found = Some(*s);
            }
        }
        found
    })
}

fn driving(torque: f64) -> impl Fn(&StateSample) -> bool {
    move |s| {
        s.flags & FLAG_CLIENT_INPUT != 0 && s.flags & FLAG_FAIL_SAFE == 0 && s.input[1] == torque
    }
}

fn fail_safe(s: &StateSample) -> bool {
    s.flags & FLAG_FAIL_SAFE != 0 && s.input[0..2] == [0.0, 0.0]
}

/// A drive client on the local prefix `prefix`, 200 Hz, rear torque `torque`.
fn drive(dog: &Watchdog, ns: Option<&str>, prefix: &str, torque: f64) -> Proc {
    let profile = format!("0:0,{torque}");
    let args = [
        "client",
        "--service-prefix",
        prefix,
        "drive",
        "--rate",
        "200",
        "--profile",
        &profile,
        "--duration",
        "60",
    ];
    match ns {
        Some(ns) => Proc::spawn(
            dog,
            "drive",
            Path::new("ip"),
            &NetPair::exec_args(ns, &halfcar_suite::halfcar_bin(), &args),
        ),
        None => Proc::halfcar(dog, "drive", &args),
    }
}

/// A raw Zenoh client session to `endpoint` (no scouting), as any remote peer.
fn zenoh_client(endpoint: &str) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    for (k, v) in [
        ("mode", "\"client\"".to_string()),
        ("scouting/multicast/enabled", "false".into()),
        ("connect/endpoints", format!("[\"{endpoint}\"]")),
    ] {
        c.insert_json5(k, &v).unwrap();
    }
    zenoh::open(c).wait().unwrap()
}

#[test]
fn a_remote_client_monitors_and_drives_through_the_bridge() {
    let dog = Watchdog::new("remote_monitor_drive", Duration::from_secs(90));
    let (prefix, endpoint, model, bridge) = served(
        &dog,
        "zmon",
        0,
        &["--json", "--quiet", "--input-timeout", "200"],
        &[],
    );
    let (_node, sub) = observe(&prefix);
    next_state(&sub, "the model to publish", |s| s.seq > 10);

    let monitor = Proc::halfcar(
        &dog,
        "remote monitor",
        &remote_client(
            &prefix,
            &endpoint,
            &["--json", "monitor", "--count", "300", "--quiet"],
        ),
    );
    let summary = monitor.json(PATIENCE);
    assert_eq!(summary["received"], 300, "{summary}");
    assert!(summary["last_time_s"].as_f64().unwrap() > 0.0, "{summary}");

    // The remote client's torque reaches the model, validated by its own gate.
    let driver = Proc::halfcar(
        &dog,
        "remote drive",
        &remote_client(
            &prefix,
            &endpoint,
            &["drive", "--profile", "0:0,150", "--duration", "60"],
        ),
    );
    next_state(&sub, "the remote torque in use", driving(150.0));
    driver.signal(15);
    let (ok, _, err) = driver.finish(PATIENCE);
    assert!(
        ok,
        "the remote drive client stops cleanly on SIGTERM: {err}"
    );
    // It stops: the input times out as for a local client.
    next_state(
        &sub,
        "the fail-safe after the remote client left",
        fail_safe,
    );

    bridge.signal(15);
    let counts = bridge.json(PATIENCE);
    assert!(
        counts["states_forwarded"].as_u64().unwrap() >= 300,
        "{counts}"
    );
    assert!(counts["inputs_forwarded"].as_u64().unwrap() > 0, "{counts}");
    assert_eq!(counts["inputs_refused"], 0, "{counts}");
    model.signal(15);
    let report = model.json(PATIENCE);
    assert_eq!(report["inputs_rejected"], 0, "{report}");
    assert!(
        report["fail_safe_entries"].as_u64().unwrap() >= 1,
        "{report}"
    );
}

#[test]
fn remote_lock_step_is_bit_identical_to_simulate() {
    let dog = Watchdog::new("remote_lock_step", Duration::from_secs(90));
    let dir = halfcar_suite::temp_dir("zlockstep");
    let (prefix, endpoint, model, bridge) =
        served(&dog, "zlock", 1, &["--lock-step", "--json", "--quiet"], &[]);
    let out = dir.display().to_string();
    let (ok, _, err) = Proc::halfcar(
        &dog,
        "simulate",
        &["simulate", "--duration", "0.3", "--out", &out],
    )
    .finish(PATIENCE);
    assert!(ok, "simulate failed: {err}");
    let expected = std::fs::read_to_string(dir.join("simulate.csv")).unwrap();
    assert_eq!(
        expected.lines().count(),
        302,
        "header + initial row + 300 steps"
    );

    let csv = dir.join("remote.csv");
    let csv_arg = csv.display().to_string();
    let summary = Proc::halfcar(
        &dog,
        "remote lock-step",
        &remote_client(
            &prefix,
            &endpoint,
            &["--json", "lock-step", "--steps", "300", "--csv", &csv_arg],
        ),
    )
    .json(PATIENCE);
    assert_eq!(summary["steps"], 300, "{summary}");
    let got = std::fs::read_to_string(&csv).unwrap();
    for (i, (a, b)) in got.lines().zip(expected.lines()).enumerate() {
        assert!(a == b, "line {i} differs from simulate's:\n{a}\n{b}");
    }
    assert_eq!(got.lines().count(), 302);

    bridge.signal(15);
    let counts = bridge.json(PATIENCE);
    // 300 steps and the client's first "current state" request(s).
    assert!(
        counts["steps"]["served"].as_u64().unwrap() >= 301,
        "{counts}"
    );
    assert_eq!(counts["steps"]["refused"], 0, "{counts}");
    model.signal(15);
    let _ = model.finish(PATIENCE);
}

#[test]
fn bad_payloads_are_refused_and_a_flood_is_rate_limited() {
    let dog = Watchdog::new("remote_flood", Duration::from_secs(90));
    let (prefix, endpoint, model, bridge) = served(
        &dog,
        "zflood",
        2,
        &["--json", "--quiet", "--input-timeout", "500"],
        &["--input-max-rate", "500"],
    );
    let (_node, sub) = observe(&prefix);
    let before = next_state(&sub, "the model to publish", |s| s.seq > 10);

    let z = zenoh_client(&endpoint);
    let key = format!("{prefix}/input");
    wait_until("the bridge to connect", PATIENCE, || {
        (z.info().routers_zid().wait().count() + z.info().peers_zid().wait().count() > 0)
            .then_some(())
    });
    let good = InputSample {
        seq: 1,
        torque: [0.0, 100.0],
        ..Default::default()
    };
    let bytes = wire::to_bytes(&good);
    // Too short, and the right size with another type's name: never reach the model.
    z.put(&key, bytes[..40].to_vec())
        .encoding(wire::encoding::<InputSample>())
        .wait()
        .unwrap();
    z.put(&key, bytes.clone())
        .encoding(wire::encoding::<StateSample>())
        .wait()
        .unwrap();
    // A malformed lock-step request is answered with the reason.
    let replies = z
        .get(format!("{prefix}/step"))
        .payload(vec![0u8; 10])
        .encoding(wire::encoding::<StepRequest>())
        .timeout(Duration::from_secs(5))
        .wait()
        .unwrap();
    let reply = replies.recv().expect("a reply to the malformed request");
    let err = reply.result().expect_err("refused");
    let why = String::from_utf8_lossy(&err.payload().to_bytes()).into_owned();
    assert!(why.contains("10 bytes") && why.contains("64"), "{why}");

    // A flood: 20 000 inputs as fast as this peer can put them; the last one
    // differs. Put with blocking congestion control: Zenoh's default for a
    // put drops samples on a congested link before they leave this peer (on
    // a loaded machine some hundreds of 20 000), and what is checked here is
    // the bridge's own accounting of every input that reaches it.
    const FLOOD: u64 = 20_000;
    let start = Instant::now();
    for seq in 1..=FLOOD {
        let torque = if seq == FLOOD { 123.0 } else { 100.0 };
        let input = InputSample {
            seq,
            torque: [0.0, torque],
            ..Default::default()
        };
        z.put(&key, wire::to_bytes(&input))
            .encoding(wire::encoding::<InputSample>())
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .wait()
            .unwrap();
    }
    // The newest input wins: the model ends up with the last one.
    let s = next_state(&sub, "the flood's last input", |s| s.input_seq == FLOOD);
    let elapsed = start.elapsed().as_secs_f64();
    assert_eq!(s.input[1], 123.0);
    assert_eq!(s.flags & FLAG_FAIL_SAFE, 0);
    eprintln!(
        "flood of {FLOOD} inputs in {elapsed:.2} s: model overruns {} before, {} after; inputs lost {}",
        before.overruns, s.overruns, s.inputs_lost
    );
    // Dropped inputs show as gaps in `seq` (the model counts them lost), never out of order.
    assert_eq!(s.inputs_out_of_order, 0, "{s:?}");
    drop(z);

    bridge.signal(15);
    let counts = bridge.json(PATIENCE);
    eprintln!("bridge counts: {counts}");
    let n = |k: &str| counts[k].as_u64().unwrap();
    assert_eq!(n("inputs_refused"), 2, "{counts}");
    assert_eq!(counts["steps"]["refused"], 1, "{counts}");
    assert_eq!(
        n("inputs_forwarded") + n("inputs_dropped_rate") + n("inputs_dropped_queue"),
        FLOOD,
        "every valid input is forwarded or counted as dropped: {counts}"
    );
    // At most 500 per second passed (plus the first one at once).
    let bound = (500.0 * elapsed).ceil() as u64 + 1;
    assert!(
        n("inputs_forwarded") <= bound,
        "{} > {bound}: {counts}",
        n("inputs_forwarded")
    );
    assert!(
        n("inputs_dropped_rate") + n("inputs_dropped_queue") > 0,
        "{counts}"
    );
    model.signal(15);
    let report = model.json(PATIENCE);
    assert_eq!(
        report["inputs_accepted"].as_u64(),
        Some(n("inputs_forwarded")),
        "{report}"
    );
    assert_eq!(report["inputs_rejected"], 0, "{report}");
}

#[test]
fn a_killed_bridge_means_fail_safe_and_a_restarted_one_recovers() {
    let dog = Watchdog::new("remote_kill_bridge", Duration::from_secs(120));
    let prefix = unique_prefix("zkill");
    let local = format!("{prefix}-far");
    let model = Proc::model(
        &dog,
        &prefix,
        &["--json", "--quiet", "--input-timeout", "100"],
    );
    let endpoint = format!("tcp/127.0.0.1:{}", port(3));
    let first = serve(&dog, None, &prefix, &endpoint, &[]);
    let m = mirror(&dog, None, &prefix, &local, &endpoint);
    let _driver = drive(&dog, None, &local, 140.0);
    let (_node, sub) = observe(&prefix);
    let s = next_state(&sub, "the remote torque in use", driving(140.0));
    let entries = s.fail_safe_entries;

    first.signal(9);
    let _ = first.finish(PATIENCE);
    let s = next_state(&sub, "the fail-safe without the bridge", fail_safe);
    assert_eq!(s.fail_safe_entries, entries + 1);

    // A new bridge (it cleans up what the killed one left); the mirror reconnects.
    let second = serve(&dog, None, &prefix, &endpoint, &[]);
    let s = next_state(&sub, "recovery through the new bridge", driving(140.0));
    assert_eq!(s.fail_safe_entries, entries + 1);
    assert_eq!(s.inputs_rejected, 0);

    second.signal(15);
    assert!(second.json(PATIENCE)["inputs_forwarded"].as_u64().unwrap() > 0);
    m.signal(15);
    let _ = m.finish(PATIENCE);
    model.signal(15);
    let _ = model.finish(PATIENCE);
}

#[test]
#[cfg_attr(
    not(has_netns),
    ignore = "needs root and `ip` (iproute2) for network namespaces: run as root, bash .ci/setup.d/50-remote.sh"
)]
fn across_a_veth_link_a_drop_means_fail_safe_and_recovery() {
    let dog = Watchdog::new("remote_netns", Duration::from_secs(120));
    let net = NetPair::create("ln");
    let prefix = unique_prefix("znet");
    let local = format!("{prefix}-far");
    let model = Proc::model(
        &dog,
        &prefix,
        &["--json", "--quiet", "--input-timeout", "100"],
    );
    let listen = format!("tcp/{}:7447", net.addr_a);
    let bridge = serve(&dog, Some(&net.a), &prefix, &listen, &[]);
    let m = mirror(&dog, Some(&net.b), &prefix, &local, &listen);
    let _driver = drive(&dog, Some(&net.b), &local, 140.0);
    let (_node, sub) = observe(&prefix);
    let s = next_state(&sub, "the torque from namespace b", driving(140.0));
    let entries = s.fail_safe_entries;

    // The link drops: inputs stop, the model goes fail-safe as for a silent local client.
    net.set_link(false);
    let s = next_state(&sub, "the fail-safe with the link down", fail_safe);
    assert_eq!(s.fail_safe_entries, entries + 1);
    // Longer than the link lease: Zenoh gives the session up and must reconnect.
    std::thread::sleep(Duration::from_millis(
        halfcar_bridge::zconfig::LINK_LEASE_MS + 1000,
    ));
    let s = next_state(&sub, "still fail-safe", |_| true);
    assert!(fail_safe(&s), "{s:?}");

    net.set_link(true);
    let s = next_state(&sub, "recovery with the link back", driving(140.0));
    assert_eq!(s.fail_safe_entries, entries + 1);

    m.signal(15);
    let mirrored = m.json(PATIENCE);
    assert!(
        mirrored["states_forwarded"].as_u64().unwrap() > 0,
        "{mirrored}"
    );
    bridge.signal(15);
    let _ = bridge.json(PATIENCE);
    model.signal(15);
    let report = model.json(PATIENCE);
    assert_eq!(report["inputs_rejected"], 0, "{report}");
}

#[test]
#[cfg_attr(
    not(has_py_zenoh),
    ignore = "needs python3 with the eclipse-zenoh package: bash .ci/setup.d/50-remote.sh"
)]
fn the_python_zenoh_client_reads_drives_and_steps() {
    let dog = Watchdog::new("remote_python", Duration::from_secs(90));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/python/halfcar_zenoh.py");
    let python = |args: &[&str]| {
        let mut a = vec![script.display().to_string()];
        a.extend(args.iter().map(|s| s.to_string()));
        Proc::spawn(&dog, "python zenoh client", Path::new("python3"), &a)
            .json(Duration::from_secs(30))
    };

    let (prefix, endpoint, model, bridge) = served(&dog, "zpy", 4, &["--json", "--quiet"], &[]);
    let out = python(&[
        "--connect",
        &endpoint,
        "--prefix",
        &prefix,
        "--count",
        "400",
        "--torque",
        "150",
        "--timeout",
        "20",
    ]);
    assert_eq!(out["received"], 400, "{out}");
    assert!(
        out["last"]["seq"].as_u64() > out["first"]["seq"].as_u64(),
        "{out}"
    );
    let load: f64 = out["last"]["normal_force"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .sum();
    assert!((1000.0..2500.0).contains(&load), "tire loads {load} N");
    assert_eq!(out["client_input_seen"], true, "{out}");
    bridge.signal(15);
    let _ = bridge.json(PATIENCE);
    model.signal(15);
    assert!(model.json(PATIENCE)["inputs_accepted"].as_u64().unwrap() > 0);

    let (prefix, endpoint, model, bridge) = served(
        &dog,
        "zpylock",
        5,
        &["--lock-step", "--json", "--quiet"],
        &[],
    );
    let out = python(&[
        "--connect",
        &endpoint,
        "--prefix",
        &prefix,
        "--lock-step",
        "100",
        "--torque",
        "200",
    ]);
    assert_eq!(out["last"]["step"], 100, "{out}");
    assert_eq!(out["last"]["torque"][1], 200.0, "{out}");
    bridge.signal(15);
    let _ = bridge.json(PATIENCE);
    model.signal(15);
    let _ = model.finish(PATIENCE);
}

#[test]
fn faults_are_set_and_cleared_through_the_bridge() {
    let dog = Watchdog::new("remote_control", Duration::from_secs(90));
    let (prefix, endpoint, model, bridge) = served(&dog, "zctl", 6, &["--json", "--quiet"], &[]);
    let (_node, sub) = observe(&prefix);
    next_state(&sub, "the model to publish", |s| s.seq > 10);
    let fault = |args: &[&str]| {
        let mut all = remote_client(&prefix, &endpoint, &["--json", "fault"]);
        all.extend_from_slice(args);
        halfcar_suite::halfcar(&all)
    };

    let out = fault(&[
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
    assert_eq!(ack["status"], "accepted", "{ack}");
    assert_eq!(ack["slot"], 0, "{ack}");
    // The model applies it: the published wheel speed is half the true one.
    let s = next_state(&sub, "the remote fault active", |s| {
        s.signals_active & 1 != 0 && s.channel_true("wheel_speed_F").unwrap() > 1.0
    });
    let (faulted, truth) = (
        s.channel("wheel_speed_F").unwrap(),
        s.channel_true("wheel_speed_F").unwrap(),
    );
    assert_eq!(faulted, 0.5 * truth, "{faulted} vs {truth}");
    // A refusal crosses with its reason (slot 0 has a time window, not a switch).
    let out = fault(&["switch", "0", "on"]);
    assert!(
        !out.status.success(),
        "switching a windowed signal is refused"
    );
    let out = fault(&["clear"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    next_state(&sub, "the fault cleared", |s| {
        s.signals_active == 0 && s.signal_changes >= 2
    });

    bridge.signal(15);
    let counts = bridge.json(PATIENCE);
    assert!(
        counts["control"]["served"].as_u64().unwrap() >= 3,
        "{counts}"
    );
    assert_eq!(counts["control"]["refused"], 0, "{counts}");
    model.signal(15);
    let _ = model.finish(PATIENCE);
}
