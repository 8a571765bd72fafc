//! Replaying a recording (docs/recording.md): the recorded state published
//! on the state service and the wake-up event, as a model would, at the
//! recorded pace (MCAP `log_time` differences), `speed` times faster, or as
//! fast as possible. Clients, recorders and the live view cannot tell it
//! from a model, except that inputs go nowhere.
//!
//! A replay refuses to start while anything else publishes on the state
//! service of its prefix (a model or another replay).

use crate::ipc::services::{self, Names};
use crate::recording::state_sample;
use crate::rt::clock::{now_ns, sleep_until};
use crate::rt::signals;
use anyhow::{anyhow, bail, Result};
use halfcar_sim::recording::read_states;
use iceoryx2::prelude::PortFactory;
use std::path::Path;

/// Node name of a replay.
pub const REPLAY_NODE: &str = "halfcar-replay";

/// How fast to replay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pace {
    /// `factor` times the recorded pace (1: as recorded).
    Speed(f64),
    /// As fast as possible.
    Max,
}

/// What a replay did.
#[derive(Clone, Debug, Default)]
pub struct ReplayReport {
    /// Samples published.
    pub published: u64,
    /// Samples that could not be published.
    pub publish_failures: u64,
    /// Recorded time span [s] (first to last `log_time`).
    pub recorded_s: f64,
    /// Wall-clock time of the replay [s].
    pub wall_s: f64,
    /// Simulated time of the last sample [s].
    pub last_time: f64,
    /// Stopped early (signal or `stop`).
    pub stopped: bool,
    /// Why the file ended early, if it did (a killed recorder).
    pub truncated: Option<String>,
}

/// Publish the state of the recording at `path` on `names`. `progress` is
/// called about every 0.5 s with the last sample published.
pub fn replay(
    path: &Path,
    names: &Names,
    pace: Pace,
    mut progress: impl FnMut(&crate::ipc::payload::StateSample),
) -> Result<ReplayReport> {
    if let Pace::Speed(f) = pace {
        if !(f.is_finite() && f > 0.0) {
            bail!("--speed must be a positive number, not {f}");
        }
    }
    signals::install();
    let cleaned = services::cleanup_dead_nodes()?;
    if cleaned > 0 {
        eprintln!("halfcar: cleaned up {cleaned} dead iceoryx2 node(s)");
    }
    let node = services::node(REPLAY_NODE)?;
    let state = services::state_service(&node, names)?;
    let others = state.dynamic_config().number_of_publishers();
    if others > 0 {
        bail!(
            "{} already has a publisher ({others}): a model or another replay is running \
             with this prefix; stop it or replay under another --service-prefix",
            names.state
        );
    }
    let publisher = state.publisher_builder().create().map_err(|e| {
        anyhow!(
            "cannot publish on {} (does a model own it?): {e:?}",
            names.state
        )
    })?;
    let wakeup = services::wakeup_service(&node, names)?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("cannot create the wake-up notifier: {e:?}"))?;

    let mut report = ReplayReport::default();
    let start = now_ns();
    let mut first_log: Option<u64> = None;
    let mut last_log = 0;
    let mut last_progress = start;
    let (_, truncated) = read_states(path, |m| {
        if signals::stop_requested() {
            report.stopped = true;
            return Ok(false);
        }
        let t0 = *first_log.get_or_insert(m.log_time);
        last_log = m.log_time;
        if let Pace::Speed(f) = pace {
            let due = start + ((m.log_time.saturating_sub(t0)) as f64 / f) as u64;
            if due > now_ns() {
                sleep_until(due);
            }
        }
        let mut sample = state_sample(&m.state);
        sample.monotonic_ns = now_ns();
        let sent = match publisher.loan_uninit() {
            Ok(slot) => slot.write_payload(sample).send().is_ok(),
            Err(_) => false,
        };
        if sent {
            report.published += 1;
        } else {
            report.publish_failures += 1;
        }
        let _ = wakeup.notify();
        report.last_time = sample.time;
        let now = now_ns();
        if now - last_progress >= 500_000_000 {
            last_progress = now;
            progress(&sample);
        }
        Ok(true)
    })?;
    report.truncated = truncated;
    report.recorded_s = last_log.saturating_sub(first_log.unwrap_or(0)) as f64 * 1e-9;
    report.wall_s = (now_ns() - start) as f64 * 1e-9;
    Ok(report)
}
