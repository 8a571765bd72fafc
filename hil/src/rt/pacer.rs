//! The period grid and what happens when the loop falls behind it.
//!
//! Deadlines sit on a fixed grid `start + n·period` (absolute, so jitter
//! never accumulates). After each period the caller reports the time; if one
//! or more grid deadlines have already passed, that is one *overrun* and
//! the policy decides:
//! - `Skip`: drop the missed periods and wait for the next future deadline;
//!   simulated time falls behind the wall clock by the dropped periods.
//! - `CatchUp`: run the missed periods back to back, without sleeping, so
//!   that simulated time stays locked to the wall clock. A stall longer than
//!   `max_catch_up` periods is only caught up that far; the rest is dropped
//!   (counted as slipped) so that a frozen VM does not cause an endless burst.

/// What to do with missed periods.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum OverrunPolicy {
    /// Drop missed periods; simulated time slips.
    #[default]
    Skip,
    /// Run missed periods back to back; simulated time stays on the wall clock.
    CatchUp,
}

impl OverrunPolicy {
    /// Both policies.
    pub const ALL: [OverrunPolicy; 2] = [OverrunPolicy::Skip, OverrunPolicy::CatchUp];

    /// Name on the command line and in summaries.
    pub const fn name(self) -> &'static str {
        match self {
            OverrunPolicy::Skip => "skip",
            OverrunPolicy::CatchUp => "catch-up",
        }
    }
}

/// Counts kept by the pacer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct OverrunCounts {
    /// Times the loop found one or more deadlines already passed.
    pub overruns: u64,
    /// Grid periods that were missed in total (≥ `overruns`).
    pub missed_periods: u64,
    /// Missed periods that were not run (simulated time lost against the wall clock).
    pub slipped_periods: u64,
    /// Longest run of missed periods in one overrun.
    pub worst_missed: u64,
}

/// Fixed-period deadline grid with an overrun policy.
#[derive(Clone, Debug)]
pub struct Pacer {
    period_ns: u64,
    next_ns: u64,
    policy: OverrunPolicy,
    max_catch_up: u64,
    counts: OverrunCounts,
}

impl Pacer {
    /// First deadline one period after `start_ns`. `max_catch_up` limits a
    /// catch-up burst [periods].
    pub fn new(start_ns: u64, period_ns: u64, policy: OverrunPolicy, max_catch_up: u64) -> Pacer {
        Pacer {
            period_ns,
            next_ns: start_ns + period_ns,
            policy,
            max_catch_up,
            counts: OverrunCounts::default(),
        }
    }

    /// The deadline to wait for [ns, CLOCK_MONOTONIC].
    pub fn deadline(&self) -> u64 {
        self.next_ns
    }

    /// The period [ns].
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The period for the current deadline is done at `now_ns`: move to the
    /// next deadline and return how many extra periods to run right away
    /// (always 0 under `Skip`).
    pub fn advance(&mut self, now_ns: u64) -> u64 {
        self.next_ns += self.period_ns;
        if now_ns < self.next_ns {
            return 0;
        }
        // Deadlines next, next + p, … ≤ now have all passed.
        let missed = (now_ns - self.next_ns) / self.period_ns + 1;
        self.next_ns += missed * self.period_ns;
        self.counts.overruns += 1;
        self.counts.missed_periods += missed;
        self.counts.worst_missed = self.counts.worst_missed.max(missed);
        let run = match self.policy {
            OverrunPolicy::Skip => 0,
            OverrunPolicy::CatchUp => missed.min(self.max_catch_up),
        };
        self.counts.slipped_periods += missed - run;
        run
    }

    /// Overrun counts so far.
    pub fn counts(&self) -> OverrunCounts {
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 1_000_000; // 1 ms

    #[test]
    fn on_time_periods_keep_the_grid_and_count_nothing() {
        let mut p = Pacer::new(0, P, OverrunPolicy::Skip, 100);
        for n in 1..=10 {
            assert_eq!(p.deadline(), n * P);
            assert_eq!(p.advance(n * P + P / 2), 0);
        }
        assert_eq!(p.counts(), OverrunCounts::default());
    }

    #[test]
    fn a_stall_is_one_overrun_of_many_periods() {
        // Period 1 ends 3.5 periods late: deadlines 2, 3, 4 have passed.
        for (policy, run, slipped) in [(OverrunPolicy::Skip, 0, 3), (OverrunPolicy::CatchUp, 3, 0)]
        {
            let mut p = Pacer::new(0, P, policy, 100);
            assert_eq!(p.advance(4 * P + P / 2), run);
            assert_eq!(p.deadline(), 5 * P, "next deadline is the first future one");
            let c = p.counts();
            assert_eq!(
                (c.overruns, c.missed_periods, c.slipped_periods),
                (1, 3, slipped)
            );
        }
    }

    #[test]
    fn catch_up_is_bounded() {
        let mut p = Pacer::new(0, P, OverrunPolicy::CatchUp, 10);
        // A 500 ms freeze.
        assert_eq!(p.advance(500 * P), 10);
        let c = p.counts();
        assert_eq!(c.missed_periods, 499);
        assert_eq!(c.slipped_periods, 489);
        assert_eq!(p.deadline(), 501 * P);
    }
}
