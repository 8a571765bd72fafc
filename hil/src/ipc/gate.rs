//! Which input the loop applies: the scenario's, the latest valid client
//! input, or the fail-safe.
//!
//! - Until the first valid client input arrives, the scenario drives the car.
//! - A client input that is non-finite or beyond `InputLimits` is rejected
//!   and counted; the last valid one stays in use.
//! - If no valid input arrived for `timeout_ns` after one did, the gate is in
//!   fail-safe: torques zero, road height as last received, road rates zero
//!   (a held height does not move). The next valid input ends it.
//! - `seq` must count 1, 2, 3, …: a sample with `seq` 0 or not above the
//!   last one is refused and counted as out of order, except `seq` 1, which
//!   starts a new stream (a restarted client). A jump counts the skipped
//!   numbers as lost (e.g. overwritten in the input buffer before the model
//!   read them).
//!
//! Pure logic on plain numbers (no clock, no IPC), so it is tested directly.

use super::payload::InputSample;
use halfcar_core::{Input, InputLimits};

/// Where the input in use comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// No client has sent a valid input yet.
    Scenario,
    /// The latest valid client input.
    Client,
    /// Client inputs went stale: torques zero.
    FailSafe,
}

/// Input validation, latest-value hold and stale-input fail-safe.
#[derive(Clone, Debug)]
pub struct InputGate {
    limits: InputLimits,
    timeout_ns: u64,
    last: Option<(InputSample, u64)>,
    fail_safe: bool,
    /// Valid client inputs taken.
    pub accepted: u64,
    /// Client inputs refused.
    pub rejected: u64,
    /// Times the fail-safe was entered.
    pub fail_safe_entries: u64,
    /// Inputs skipped in the `seq` count (never seen by the model).
    pub lost: u64,
    /// Inputs refused for their `seq` (0, or not above the last).
    pub out_of_order: u64,
    last_seq: u64,
}

impl InputGate {
    /// A gate with `limits` that goes fail-safe `timeout_ns` after the last valid input.
    pub fn new(limits: InputLimits, timeout_ns: u64) -> InputGate {
        InputGate {
            limits,
            timeout_ns,
            last: None,
            fail_safe: false,
            accepted: 0,
            rejected: 0,
            fail_safe_entries: 0,
            lost: 0,
            out_of_order: 0,
            last_seq: 0,
        }
    }

    /// True if `sample` is finite and within the limits.
    pub fn is_valid(&self, sample: &InputSample) -> bool {
        sample.to_input().check(&self.limits).is_ok()
    }

    /// Offer a client input received at `now_ns`; returns whether it was taken.
    pub fn offer(&mut self, sample: &InputSample, now_ns: u64) -> bool {
        let seq = sample.seq;
        if seq == 0 || (seq <= self.last_seq && seq != 1) {
            self.out_of_order += 1;
            return false;
        }
        if seq > self.last_seq {
            self.lost += seq - self.last_seq - 1;
        }
        self.last_seq = seq;
        if !self.is_valid(sample) {
            self.rejected += 1;
            return false;
        }
        self.accepted += 1;
        self.last = Some((*sample, now_ns));
        true
    }

    /// The input to apply at `now_ns`, given the scenario's, and its source.
    pub fn select(&mut self, now_ns: u64, scenario: &Input) -> (Input, Source, u64) {
        let Some((sample, at)) = self.last else {
            return (*scenario, Source::Scenario, 0);
        };
        let stale = now_ns.saturating_sub(at) > self.timeout_ns;
        if stale && !self.fail_safe {
            self.fail_safe_entries += 1;
        }
        self.fail_safe = stale;
        let mut input = sample.to_input();
        if stale {
            input.torque = [0.0; 2];
            input.road_rate = [0.0; 2];
            (input, Source::FailSafe, sample.seq)
        } else {
            (input, Source::Client, sample.seq)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn torque(seq: u64, t_r: f64) -> InputSample {
        InputSample {
            seq,
            torque: [0.0, t_r],
            ..Default::default()
        }
    }

    #[test]
    fn scenario_until_a_client_speaks() {
        let mut g = InputGate::new(InputLimits::default(), 100 * MS);
        let scen = Input::rear_torque(300.0);
        assert_eq!(g.select(10 * MS, &scen), (scen, Source::Scenario, 0));
        assert!(g.offer(&torque(1, 50.0), 20 * MS));
        assert_eq!(
            g.select(21 * MS, &scen),
            (Input::rear_torque(50.0), Source::Client, 1)
        );
    }

    #[test]
    fn bad_input_is_counted_and_the_last_valid_kept() {
        let mut g = InputGate::new(InputLimits::default(), 100 * MS);
        let scen = Input::rear_torque(300.0);
        assert!(g.offer(&torque(1, 50.0), 0));
        for (seq, bad) in [(2, f64::NAN), (3, f64::INFINITY), (4, 1e9)] {
            assert!(!g.offer(&torque(seq, bad), MS));
        }
        let mut road = torque(5, 10.0);
        road.road_height[0] = f64::NAN;
        assert!(!g.offer(&road, MS));
        assert_eq!((g.accepted, g.rejected), (1, 4));
        assert_eq!(g.select(2 * MS, &scen).0, Input::rear_torque(50.0));
    }

    #[test]
    fn stale_input_goes_fail_safe_and_recovers() {
        let mut g = InputGate::new(InputLimits::default(), 100 * MS);
        let scen = Input::rear_torque(300.0);
        let mut sample = torque(1, 50.0);
        sample.road_height = [0.01, 0.02];
        sample.road_rate = [0.3, -0.4];
        g.offer(&sample, 0);
        assert_eq!(g.select(100 * MS, &scen).0.road_rate, [0.3, -0.4]);
        let (input, source, _) = g.select(101 * MS, &scen);
        assert_eq!(source, Source::FailSafe);
        assert_eq!(input.torque, [0.0, 0.0]);
        assert_eq!(input.road_height, [0.01, 0.02], "road height is held");
        assert_eq!(input.road_rate, [0.0, 0.0], "a held road does not move");
        g.select(150 * MS, &scen);
        assert_eq!(g.fail_safe_entries, 1, "one entry per stale spell");
        // Invalid inputs do not end the fail-safe.
        g.offer(&torque(2, f64::NAN), 160 * MS);
        assert_eq!(g.select(161 * MS, &scen).1, Source::FailSafe);
        g.offer(&torque(3, 70.0), 170 * MS);
        assert_eq!(
            g.select(171 * MS, &scen),
            (
                Input {
                    road_height: [0.0; 2],
                    ..Input::rear_torque(70.0)
                },
                Source::Client,
                3
            )
        );
        g.select(400 * MS, &scen);
        assert_eq!(g.fail_safe_entries, 2);
    }

    #[test]
    fn seq_gaps_are_lost_and_zero_or_backwards_seq_is_refused() {
        let mut g = InputGate::new(InputLimits::default(), 100 * MS);
        let scen = Input::default();
        assert!(!g.offer(&torque(0, 10.0), 0), "seq 0 is the scenario's");
        assert!(g.offer(&torque(1, 10.0), 0));
        assert!(g.offer(&torque(2, 11.0), 0));
        assert!(g.offer(&torque(6, 12.0), 0), "3, 4 and 5 were lost");
        assert_eq!(g.lost, 3);
        assert!(!g.offer(&torque(5, 13.0), 0), "backwards");
        assert!(!g.offer(&torque(6, 13.0), 0), "repeated");
        assert_eq!(g.out_of_order, 3);
        assert_eq!(
            g.select(MS, &scen),
            (Input::rear_torque(12.0), Source::Client, 6)
        );
        // A restarted client counts from 1 again.
        assert!(g.offer(&torque(1, 14.0), 2 * MS));
        assert!(g.offer(&torque(2, 15.0), 2 * MS));
        assert_eq!((g.lost, g.out_of_order, g.accepted), (3, 3, 5));
        // An invalid input still moves the count on (it arrived).
        assert!(!g.offer(&torque(3, f64::NAN), 2 * MS));
        assert!(g.offer(&torque(4, 1.0), 2 * MS));
        assert_eq!((g.lost, g.rejected), (3, 1));
    }
}
