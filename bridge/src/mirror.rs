//! The client-side bridge (`halfcar-bridge mirror`): a remote model's
//! Zenoh keys offered as local iceoryx2 services under a local prefix, so
//! every local tool — `halfcar client monitor|drive|lock-step`,
//! `halfcar record`, `halfcar view`, the Python iceoryx2 client — works on
//! a remote model unchanged. States come in (the wake-up event is raised
//! for each), local inputs and lock-step requests go out.
//!
//! | thread | from | to |
//! |---|---|---|
//! | state | Zenoh `<remote>/state` (queue of `STATE_QUEUE`) | iceoryx2 `<local>/state` + `<local>/wakeup` |
//! | requests | iceoryx2 `<local>/input`, `<local>/step`, `<local>/control` | Zenoh put `<remote>/input`, queries `<remote>/step`, `<remote>/control` |

use crate::forward::{self, Complaints, Counter, RequestCounts};
use crate::role::{express_publisher, finish, spawn, RoleArgs};
use crate::wire::{self, Keys};
use crate::zconfig::Mode;
use anyhow::{anyhow, Result};
use halfcar_hil::ipc::control::{ControlRequest, ControlResponse};
use halfcar_hil::ipc::payload::{InputSample, StateSample, StepRequest};
use halfcar_hil::ipc::services::{self, Names};
use halfcar_hil::rt::clock::now_ns;
use halfcar_hil::rt::signals;
use iceoryx2::prelude::PortFactory;
use serde_json::json;
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::Arc;
use std::time::Duration;
use zenoh::Wait;

/// States received from Zenoh and not yet published locally; more are
/// dropped and counted.
pub const STATE_QUEUE: usize = 256;
/// Node name of the mirror's state publisher.
pub const MIRROR_NODE: &str = "halfcar-bridge-mirror";

/// Options of `mirror`.
#[derive(Clone, Debug, clap::Args)]
pub struct MirrorArgs {
    /// Prefix of the remote model's services (its `--service-prefix`).
    #[arg(long, default_value = services::DEFAULT_PREFIX)]
    pub remote_prefix: String,
    /// Prefix of the local iceoryx2 services to offer (default: the remote prefix).
    #[arg(long)]
    pub local_prefix: Option<String>,
    #[command(flatten)]
    pub role: RoleArgs,
}

#[derive(Debug, Default)]
struct Counts {
    states_forwarded: Counter,
    states_refused: Counter,
    states_dropped_queue: Counter,
    inputs_forwarded: Counter,
    steps: RequestCounts,
    control: RequestCounts,
}

impl Counts {
    fn json(&self) -> serde_json::Value {
        json!({
            "states_forwarded": self.states_forwarded.get(),
            "states_refused": self.states_refused.get(),
            "states_dropped_queue": self.states_dropped_queue.get(),
            "inputs_forwarded": self.inputs_forwarded.get(),
            "steps": self.steps.json(),
            "control": self.control.json(),
        })
    }
}

/// Run the mirror until SIGINT/SIGTERM; returns the final counts as JSON.
pub fn mirror(args: &MirrorArgs) -> Result<serde_json::Value> {
    let remote = Names::new(&args.remote_prefix)?;
    let local = Names::new(args.local_prefix.as_deref().unwrap_or(&args.remote_prefix))?;
    let keys = Keys::new(&remote)?;
    let step_timeout = args.role.step_timeout()?;
    let session = args.role.start(Mode::Client)?;
    let counts = Arc::new(Counts::default());

    let (state_tx, state_rx) = sync_channel::<zenoh::sample::Sample>(STATE_QUEUE);
    let c = counts.clone();
    let state_sub = session
        .declare_subscriber(keys.state.clone())
        .callback(move |sample| {
            if let Err(TrySendError::Full(_)) = state_tx.try_send(sample) {
                c.states_dropped_queue.add(1);
            }
        })
        .wait()
        .map_err(|e| anyhow!("cannot subscribe to Zenoh {}: {e}", keys.state))?;
    let input_pub = express_publisher::<InputSample>(&session, &keys.input)?;

    let (ready_tx, ready_rx) = sync_channel::<()>(2);
    let threads = vec![
        spawn("state", {
            let (local, counts, ready) = (local.clone(), counts.clone(), ready_tx.clone());
            move || state_in(&local, state_rx, &counts, ready)
        }),
        spawn("requests", {
            let (local, counts, session) = (local.clone(), counts.clone(), session.clone());
            move || {
                requests_out(
                    &local,
                    &session,
                    &keys,
                    input_pub,
                    step_timeout,
                    &counts,
                    ready_tx,
                )
            }
        }),
    ];
    // Both threads have their ports (or one failed and said why).
    let ready = ready_rx.iter().take(2).count() == 2;
    if ready {
        eprintln!(
            "halfcar-bridge: ready: remote `{}` (connect {:?}) offered locally as `{}`",
            remote.prefix, args.role.zenoh.connect, local.prefix
        );
        crate::status::watch(&session, args.role.status_ms, || counts.json(), &threads);
    }
    finish(threads, state_sub, session, || counts.json())
}

/// Remote states to the local state service, a wake-up for each.
fn state_in(
    local: &Names,
    rx: Receiver<zenoh::sample::Sample>,
    counts: &Counts,
    ready: SyncSender<()>,
) -> Result<()> {
    let node = services::node(MIRROR_NODE)?;
    let service = services::state_service(&node, local)?;
    let publisher = service.publisher_builder().create().map_err(|e| {
        let others = service.dynamic_config().number_of_publishers();
        anyhow!(
            "cannot publish on {} ({others} publisher(s) already: a model, replay or mirror \
             on this host owns it; choose another --local-prefix): {e:?}",
            local.state
        )
    })?;
    let notifier = services::wakeup_service(&node, local)?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("cannot notify on {}: {e:?}", local.wakeup))?;
    let _ = ready.send(());
    let mut refusals = Complaints::new("state");
    while !signals::stop_requested() {
        let sample = match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(s) => s,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        match wire::from_bytes::<StateSample>(&sample.payload().to_bytes(), sample.encoding()) {
            Ok(state) => {
                if publisher.send_copy(state).is_ok() {
                    counts.states_forwarded.add(1);
                }
                let _ = notifier.notify();
            }
            Err(why) => {
                counts.states_refused.add(1);
                refusals.complain(&why.to_string());
            }
        }
    }
    Ok(())
}

/// Local inputs, lock-step and control requests to the remote bridge. Spins while
/// requests keep coming, sleeps 100 µs between polls after 1 ms without
/// one (as the model's lock-step loop does).
fn requests_out(
    local: &Names,
    session: &zenoh::Session,
    keys: &Keys,
    input_pub: zenoh::pubsub::Publisher<'static>,
    step_timeout: Duration,
    counts: &Counts,
    ready: SyncSender<()>,
) -> Result<()> {
    let node = services::node("halfcar-bridge-mirror-requests")?;
    let inputs = services::input_service(&node, local)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("cannot subscribe to {}: {e:?}", local.input))?;
    let steps = services::step_service(&node, local)?
        .server_builder()
        .create()
        .map_err(|e| {
            anyhow!(
                "cannot serve {} (a lock-step model on this host owns it? choose another --local-prefix): {e:?}",
                local.step
            )
        })?;
    let control = services::control_service(&node, local)?
        .server_builder()
        .create()
        .map_err(|e| {
            anyhow!(
                "cannot serve {} (a model on this host owns it?): {e:?}",
                local.control
            )
        })?;
    let _ = ready.send(());
    let mut last_work = now_ns();
    while !signals::stop_requested() {
        let mut worked = false;
        while let Ok(Some(input)) = inputs.receive() {
            worked = true;
            if input_pub.put(wire::to_bytes(&*input)).wait().is_ok() {
                counts.inputs_forwarded.add(1);
            }
        }
        worked |= forward::request_out::<StepRequest, StateSample>(
            &steps,
            session,
            &keys.step,
            step_timeout,
            &counts.steps,
        )?;
        worked |= forward::request_out::<ControlRequest, ControlResponse>(
            &control,
            session,
            &keys.control,
            step_timeout,
            &counts.control,
        )?;
        let now = now_ns();
        if worked {
            last_work = now;
        } else if now - last_work > 1_000_000 {
            std::thread::sleep(Duration::from_micros(100));
        } else {
            std::hint::spin_loop();
        }
    }
    Ok(())
}
