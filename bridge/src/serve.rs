//! The model-side bridge (`halfcar-bridge serve`): the model's iceoryx2
//! services carried to and from Zenoh, one thread per direction, each with
//! its own iceoryx2 node (ports are `!Send`). The model never waits for
//! the bridge: the state service overflows safely, inputs and lock-step
//! requests reach the model through the same services as local clients'.
//!
//! | thread | from | to | bound |
//! |---|---|---|---|
//! | state | iceoryx2 `<prefix>/state` (woken by `<prefix>/wakeup`) | Zenoh put on `<prefix>/state` | `--state-max-rate`, latest sample wins |
//! | input | Zenoh `<prefix>/input` (ring of `INPUT_QUEUE`, oldest dropped) | iceoryx2 `<prefix>/input` | `--input-max-rate`, latest input wins |
//! | step | Zenoh queryable `<prefix>/step` (queue of `STEP_QUEUE`) | iceoryx2 request-response `<prefix>/step` | one request at a time, `--step-timeout-ms` |
//! | control | Zenoh queryable `<prefix>/control` (queue of `STEP_QUEUE`) | iceoryx2 request-response `<prefix>/control` | one request at a time, `--step-timeout-ms` |

use crate::forward::RequestCounts;
use crate::forward::{requests_in, Counter, Pacing, Ring};
use crate::role::{express_publisher, finish, spawn, RoleArgs};
use crate::wire::{self, Keys};
use crate::zconfig::Mode;
use anyhow::{anyhow, Result};
use halfcar_hil::ipc::control::{ControlRequest, ControlResponse};
use halfcar_hil::ipc::payload::{InputSample, StateSample, StepRequest};
use halfcar_hil::ipc::services::{self, Names};
use halfcar_hil::rt::clock::now_ns;
use halfcar_hil::rt::signals;
use serde_json::json;
use std::sync::mpsc::{sync_channel, Receiver, TrySendError};
use std::sync::Arc;
use std::time::Duration;
use zenoh::Wait;

/// Inputs received from Zenoh and not yet handed to the model; more drop
/// the oldest, counted (`inputs_dropped_queue`).
pub const INPUT_QUEUE: usize = 64;
/// Lock-step requests waiting for the model; more are refused at once.
pub const STEP_QUEUE: usize = 8;
/// How often a thread looks at the stop flag when idle.
const IDLE: Duration = Duration::from_millis(50);

/// Options of `serve`.
#[derive(Clone, Debug, clap::Args)]
pub struct ServeArgs {
    /// Prefix of the model's iceoryx2 services (as given to `halfcar run`);
    /// also the prefix of the Zenoh key expressions.
    #[arg(long, default_value = services::DEFAULT_PREFIX)]
    pub service_prefix: String,
    #[command(flatten)]
    pub role: RoleArgs,
    /// Forward at most this many states per second [Hz] (the newest one
    /// each time), for slow links; default: every state.
    #[arg(long, value_name = "HZ")]
    pub state_max_rate: Option<f64>,
    /// Hand at most this many remote inputs per second to the model [Hz];
    /// faster inputs are dropped (the newest wins) and counted.
    #[arg(long, value_name = "HZ", default_value_t = 2000.0)]
    pub input_max_rate: f64,
}

/// What a `serve` did, shared by its threads.
#[derive(Debug, Default)]
pub struct Counts {
    pub states_forwarded: Counter,
    pub states_skipped: Counter,
    pub inputs_forwarded: Counter,
    pub inputs_dropped_rate: Counter,
    pub inputs_dropped_queue: Counter,
    pub inputs_refused: Counter,
    pub steps: RequestCounts,
    pub control: RequestCounts,
}

impl Counts {
    fn json(&self) -> serde_json::Value {
        json!({
            "states_forwarded": self.states_forwarded.get(),
            "states_skipped": self.states_skipped.get(),
            "inputs_forwarded": self.inputs_forwarded.get(),
            "inputs_dropped_rate": self.inputs_dropped_rate.get(),
            "inputs_dropped_queue": self.inputs_dropped_queue.get(),
            "inputs_refused": self.inputs_refused.get(),
            "steps": self.steps.json(),
            "control": self.control.json(),
        })
    }
}

/// Run the bridge until SIGINT/SIGTERM; returns the final counts as JSON.
pub fn serve(args: &ServeArgs) -> Result<serde_json::Value> {
    let names = Names::new(&args.service_prefix)?;
    let keys = Keys::new(&names)?;
    let state_pacing = match args.state_max_rate {
        Some(hz) => Pacing::max_rate(hz, "--state-max-rate")?,
        None => Pacing::Every,
    };
    let input_pacing = Pacing::max_rate(args.input_max_rate, "--input-max-rate")?;
    let step_timeout = args.role.step_timeout()?.as_nanos() as u64;
    let session = args.role.start(Mode::Peer)?;
    let counts = Arc::new(Counts::default());

    // Zenoh hands received inputs and queries to bounded queues; each is
    // emptied by a thread that owns the iceoryx2 port.
    // Inputs are checked on arrival, so a refused one is counted even when
    // a flood behind it would push it out of the queue.
    let input_rx = Arc::new(Ring::new(INPUT_QUEUE));
    let (c, ring) = (counts.clone(), input_rx.clone());
    let refusals = std::sync::Mutex::new(crate::forward::Complaints::new("input"));
    let input_sub = session
        .declare_subscriber(keys.input.clone())
        .callback(move |sample| {
            match wire::from_bytes::<InputSample>(&sample.payload().to_bytes(), sample.encoding()) {
                Ok(input) => {
                    if ring.push(input) {
                        c.inputs_dropped_queue.add(1);
                    }
                }
                Err(why) => {
                    c.inputs_refused.add(1);
                    refusals
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .complain(&format!("{}: {why}", sample.key_expr()));
                }
            }
        })
        .wait()
        .map_err(|e| anyhow!("cannot subscribe to Zenoh {}: {e}", keys.input))?;
    let (step_queryable, step_rx) = queue_queries(&session, &keys.step, &counts, |c| &c.steps)?;
    let (control_queryable, control_rx) =
        queue_queries(&session, &keys.control, &counts, |c| &c.control)?;
    let state_pub = express_publisher::<StateSample>(&session, &keys.state)?;

    let threads = vec![
        spawn("state", {
            let (names, counts) = (names.clone(), counts.clone());
            move || state_out(&names, state_pub, state_pacing, &counts)
        }),
        spawn("input", {
            let (names, counts) = (names.clone(), counts.clone());
            move || input_in(&names, input_rx, input_pacing, &counts)
        }),
        spawn("step", {
            let (names, counts, key) = (names.clone(), counts.clone(), keys.step.clone());
            move || {
                let node = services::node("halfcar-bridge-step")?;
                let client = services::step_service(&node, &names)?
                    .client_builder()
                    .create()
                    .map_err(|e| anyhow!("cannot create a client of {}: {e:?}", names.step))?;
                let silent = format!(
                    "no answer from the model on {} (is `halfcar run --lock-step --service-prefix {}` running?)",
                    names.step, names.prefix
                );
                requests_in::<StepRequest, StateSample>(
                    &client,
                    &key,
                    step_rx,
                    step_timeout,
                    &counts.steps,
                    &silent,
                )
            }
        }),
        spawn("control", {
            let (names, counts, key) = (names.clone(), counts.clone(), keys.control.clone());
            move || {
                let node = services::node("halfcar-bridge-control")?;
                let client = services::control_service(&node, &names)?
                    .client_builder()
                    .create()
                    .map_err(|e| anyhow!("cannot create a client of {}: {e:?}", names.control))?;
                let silent = format!("no answer from the model on {}", names.control);
                requests_in::<ControlRequest, ControlResponse>(
                    &client,
                    &key,
                    control_rx,
                    step_timeout,
                    &counts.control,
                    &silent,
                )
            }
        }),
    ];
    eprintln!(
        "halfcar-bridge: serving `{}` on Zenoh (listen {:?}, connect {:?})",
        names.prefix,
        if args.role.zenoh.listen.is_empty() {
            vec![crate::zconfig::DEFAULT_LISTEN.to_string()]
        } else {
            args.role.zenoh.listen.clone()
        },
        args.role.zenoh.connect
    );
    crate::status::watch(&session, args.role.status_ms, || counts.json(), &threads);
    let declared = (input_sub, step_queryable, control_queryable);
    finish(threads, declared, session, || counts.json())
}

/// Model states to Zenoh: wait on the wake-up event, forward what the pacing allows.
fn state_out(
    names: &Names,
    publisher: zenoh::pubsub::Publisher<'static>,
    mut pacing: Pacing,
    counts: &Counts,
) -> Result<()> {
    let node = services::node("halfcar-bridge-state")?;
    let sub = services::state_service(&node, names)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("cannot subscribe to {}: {e:?}", names.state))?;
    let listener = services::wakeup_service(&node, names)?
        .listener_builder()
        .create()
        .map_err(|e| anyhow!("cannot listen on {}: {e:?}", names.wakeup))?;
    let mut held: Option<StateSample> = None;
    while !signals::stop_requested() {
        let _ = listener.timed_wait(|_| {}, pacing.wait(IDLE));
        while let Ok(Some(sample)) = sub.receive() {
            if held.replace(*sample).is_some() {
                counts.states_skipped.add(1);
            }
        }
        if let Some(s) = held {
            if pacing.ready(now_ns()) {
                held = None;
                if publisher.put(wire::to_bytes(&s)).wait().is_ok() {
                    counts.states_forwarded.add(1);
                }
            }
        }
    }
    Ok(())
}

/// Remote inputs to the model's input service.
fn input_in(
    names: &Names,
    rx: Arc<Ring<InputSample>>,
    mut pacing: Pacing,
    counts: &Counts,
) -> Result<()> {
    let node = services::node("halfcar-bridge-input")?;
    let publisher = services::input_service(&node, names)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("cannot publish on {}: {e:?}", names.input))?;
    let mut held: Option<InputSample> = None;
    while !signals::stop_requested() {
        let wait = if held.is_some() {
            pacing.wait(IDLE)
        } else {
            IDLE
        };
        if let Some(input) = rx.pop(wait) {
            if held.replace(input).is_some() {
                counts.inputs_dropped_rate.add(1);
            }
        }
        if let Some(input) = held {
            if pacing.ready(now_ns()) {
                held = None;
                publisher
                    .send_copy(input)
                    .map_err(|e| anyhow!("cannot send on {}: {e:?}", names.input))?;
                counts.inputs_forwarded.add(1);
            }
        }
    }
    Ok(())
}

/// A Zenoh queryable on `key` whose queries wait in a queue of
/// `STEP_QUEUE`; one more is answered at once with an error and counted.
fn queue_queries(
    session: &zenoh::Session,
    key: &zenoh::key_expr::KeyExpr<'static>,
    counts: &Arc<Counts>,
    which: fn(&Counts) -> &RequestCounts,
) -> Result<(zenoh::query::Queryable<()>, Receiver<zenoh::query::Query>)> {
    let (tx, rx) = sync_channel::<zenoh::query::Query>(STEP_QUEUE);
    let c = counts.clone();
    let queryable = session
        .declare_queryable(key.clone())
        .callback(move |query| {
            if let Err(TrySendError::Full(q)) = tx.try_send(query) {
                which(&c).dropped_queue.add(1);
                let _ = q
                    .reply_err(format!("bridge busy: {STEP_QUEUE} requests queued"))
                    .wait();
            }
        })
        .wait()
        .map_err(|e| anyhow!("cannot declare Zenoh queryable {key}: {e}"))?;
    Ok((queryable, rx))
}
