//! What `serve` and `mirror` share: their common options, the start
//! (signal handlers, dead iceoryx2 nodes cleaned up, the Zenoh session),
//! their threads, and the end (threads joined, the session closed, the
//! first failure or the final counts).

use crate::zconfig::{Mode, ZenohArgs};
use anyhow::{anyhow, Result};
use halfcar_hil::ipc::services;
use halfcar_hil::rt::signals;
use std::thread::JoinHandle;
use std::time::Duration;
use zenoh::qos::CongestionControl;
use zenoh::Wait;

/// The options of both roles.
#[derive(Clone, Debug, clap::Args)]
pub struct RoleArgs {
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// Give up on a lock-step or control request not answered after this long [ms].
    #[arg(long, default_value_t = 5000.0)]
    pub step_timeout_ms: f64,
    /// Status line (peers, counts) every this many ms on stderr; 0: none.
    #[arg(long, default_value_t = 1000)]
    pub status_ms: u64,
    /// Print the final counts as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

impl RoleArgs {
    /// `--step-timeout-ms`, checked.
    pub fn step_timeout(&self) -> Result<Duration> {
        let ms = self.step_timeout_ms;
        if !(ms.is_finite() && ms > 0.0) {
            anyhow::bail!("--step-timeout-ms must be > 0, not {ms}");
        }
        Duration::try_from_secs_f64(ms / 1e3)
            .map_err(|_| anyhow::anyhow!("--step-timeout-ms {ms} is too long for a duration"))
    }

    /// Start a role: stop on SIGINT/SIGTERM, clean up the iceoryx2 nodes of
    /// dead processes (a killed bridge's), open the Zenoh session as `mode`.
    pub fn start(&self, mode: Mode) -> Result<zenoh::Session> {
        signals::install();
        let cleaned = services::cleanup_dead_nodes()?;
        if cleaned > 0 {
            eprintln!("halfcar-bridge: cleaned up {cleaned} dead iceoryx2 node(s)");
        }
        self.zenoh.open(mode)
    }
}

/// A Zenoh publisher of `T` on `key` that drops rather than queues on a
/// slow link (a late state or input is useless) and sends at once.
pub fn express_publisher<T: crate::wire::Plain>(
    session: &zenoh::Session,
    key: &zenoh::key_expr::KeyExpr<'static>,
) -> Result<zenoh::pubsub::Publisher<'static>> {
    session
        .declare_publisher(key.clone())
        .encoding(crate::wire::encoding::<T>())
        .congestion_control(CongestionControl::Drop)
        .express(true)
        .wait()
        .map_err(|e| anyhow!("cannot declare Zenoh publisher {key}: {e}"))
}

/// A role's thread `bridge-<name>`; its error is printed and stops the role.
pub fn spawn(
    name: &'static str,
    f: impl FnOnce() -> Result<()> + Send + 'static,
) -> JoinHandle<Result<()>> {
    std::thread::Builder::new()
        .name(format!("bridge-{name}"))
        .spawn(move || {
            let r = f();
            if let Err(e) = &r {
                eprintln!("halfcar-bridge: {name} thread: {e:#}");
                signals::request_stop();
            }
            r
        })
        .expect("spawn a bridge thread")
}

/// End a role: stop and join `threads`, drop `declared` (Zenoh
/// subscribers, queryables), close `session`; the first thread's error,
/// else `counts()`.
pub fn finish<D>(
    threads: Vec<JoinHandle<Result<()>>>,
    declared: D,
    session: zenoh::Session,
    counts: impl FnOnce() -> serde_json::Value,
) -> Result<serde_json::Value> {
    signals::request_stop();
    let mut failure = None;
    for t in threads {
        if let Err(e) = t.join().map_err(|_| anyhow!("a bridge thread panicked"))? {
            failure.get_or_insert(e);
        }
    }
    drop(declared);
    let _ = session.close().wait();
    match failure {
        Some(e) => Err(e),
        None => Ok(counts()),
    }
}
