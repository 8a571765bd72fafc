//! Events of a run that are results, not errors: the car overturned, or it
//! left the road with both tires. The simulation goes on (the model stays
//! finite), but what follows is outside what it models (no roof or body
//! contact), so hosts put these into summaries and state flags.
//!
//! Each event is latched with the time it first happened, until a reset.
//! Checking costs two comparisons per step (a cosine only while the frame
//! is pitched beyond ±90°).

use crate::real::consts::FRAC_PI_2;
use crate::real::Real;

/// Both tires off the road for longer than this [s] is the `airborne`
/// event: 0.5 s is a free fall of 1.2 m; a bump or kerb lifts a wheel for
/// tens of milliseconds.
pub const AIRBORNE_TIME: Real = 0.5;

/// Events since the start or the last reset.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Events {
    /// Time [s] at which the frame first pitched beyond ±90° (upside down:
    /// `cos θ_f < 0`).
    pub overturned_at: Option<Real>,
    /// Time [s] at which both tires had first been off the road (no normal
    /// force) for `AIRBORNE_TIME`.
    pub airborne_at: Option<Real>,
    /// Since when both tires are off the road [s], if they are.
    off_road_since: Option<Real>,
}

impl Events {
    /// Bit of `bits()`: overturned.
    pub const OVERTURNED: u32 = 1;
    /// Bit of `bits()`: airborne.
    pub const AIRBORNE: u32 = 2;

    /// The frame has been upside down.
    pub fn overturned(&self) -> bool {
        self.overturned_at.is_some()
    }

    /// Both tires have been off the road for `AIRBORNE_TIME`.
    pub fn airborne(&self) -> bool {
        self.airborne_at.is_some()
    }

    /// Any event.
    pub fn any(&self) -> bool {
        self.overturned() || self.airborne()
    }

    /// As flags `OVERTURNED | AIRBORNE`.
    pub fn bits(&self) -> u32 {
        (if self.overturned() {
            Self::OVERTURNED
        } else {
            0
        }) | (if self.airborne() { Self::AIRBORNE } else { 0 })
    }

    /// Names of the events that happened, for summaries.
    pub fn names(&self) -> impl Iterator<Item = &'static str> {
        [
            self.overturned().then_some("overturned"),
            self.airborne().then_some("airborne"),
        ]
        .into_iter()
        .flatten()
    }

    /// Record the state at `time` [s]: frame pitch `theta_f` [rad] and the
    /// tire normal forces [N].
    #[inline]
    pub(crate) fn observe(&mut self, time: Real, theta_f: Real, normal_forces: [Real; 2]) {
        if self.overturned_at.is_none()
            && theta_f.abs() > FRAC_PI_2
            && crate::real::cos(theta_f) < 0.0
        {
            self.overturned_at = Some(time);
        }
        if normal_forces[0] <= 0.0 && normal_forces[1] <= 0.0 {
            let since = *self.off_road_since.get_or_insert(time);
            if self.airborne_at.is_none() && time - since >= AIRBORNE_TIME {
                self.airborne_at = Some(time);
            }
        } else {
            self.off_road_since = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_latch_with_their_first_time() {
        let mut e = Events::default();
        e.observe(0.0, 0.1, [100.0, 100.0]);
        assert!(!e.any());
        // Off the road for less than AIRBORNE_TIME, then down again.
        e.observe(1.0, 0.1, [0.0, 0.0]);
        e.observe(1.4, 0.1, [0.0, 0.0]);
        e.observe(1.5, 0.1, [0.0, 10.0]);
        e.observe(1.6, 0.1, [0.0, 0.0]);
        assert!(!e.airborne());
        e.observe(2.1, 0.1, [0.0, 0.0]);
        assert_eq!(e.airborne_at, Some(2.1));
        // Pitched past 90°, and a full turn back upright is not upside down.
        e.observe(2.2, 2.0 * crate::real::consts::PI, [1.0, 1.0]);
        assert!(!e.overturned());
        e.observe(2.3, -2.0, [1.0, 1.0]);
        e.observe(2.4, 0.0, [1.0, 1.0]);
        assert_eq!(e.overturned_at, Some(2.3));
        assert_eq!(e.bits(), Events::OVERTURNED | Events::AIRBORNE);
        assert_eq!(e.names().count(), 2);
    }
}
