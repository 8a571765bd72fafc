//! Road grip along the road: the friction coefficient `μ(x)` under each tire.
//!
//! The contact law limits a tire's longitudinal force to `μ F_n`
//! (docs/model.md §4.5). Without a grip source `μ` is the car's
//! `Params::mu` everywhere. With one, the integrator reads it at every
//! stage of every substep at each tire's contact x (the hub's x, `x_tk`, as
//! the road height), so the front and the rear tire meet a patch a
//! wheelbase apart and a μ-jump takes effect within the stage that crosses
//! it. Both ways of giving the road take a grip source:
//!
//! - [`Simulator::step_with_grip`](crate::Simulator::step_with_grip)
//!   (or [`AnyPlant::step_with_grip`](crate::AnyPlant::step_with_grip)):
//!   torques and road heights from a client (`Input`), grip from the source;
//! - [`Simulator::step_on_road_with_grip`](crate::Simulator::step_on_road_with_grip):
//!   road and grip both from profiles.
//!
//! [`Plant::step`](crate::Plant::step) and `Simulator::step_on_road` are the
//! same steps with [`Nominal`]: bit for bit what they were before grip
//! profiles existed. The linear model has no friction limit (its tires
//! always stick) and takes no grip.
//!
//! A `GripSource` is a `no_std` trait like `RoadSource`; [`Patches`] and
//! [`GripTable`] are ready-made profiles over borrowed slices (a firmware
//! can keep them in `static`s), which the host's scenario files build on.

use crate::real::Real;
use core::fmt;

/// A friction-coefficient profile `μ(x)` along the road.
///
/// `mu` must be cheap and pure (it is called twice per integrator stage)
/// and give a finite `μ ≥ 0` for every finite `x`. A non-finite `μ` makes
/// the step fail as a non-finite derivative; nothing changes then.
pub trait GripSource {
    /// Friction coefficient `μ` [1] at the horizontal position `x` [m];
    /// `nominal` is the car's `Params::mu`, for profiles that keep it
    /// outside their features.
    fn mu(&self, x: Real, nominal: Real) -> Real;
}

impl<G: GripSource + ?Sized> GripSource for &G {
    #[inline(always)]
    fn mu(&self, x: Real, nominal: Real) -> Real {
        (**self).mu(x, nominal)
    }
}

/// The car's own `Params::mu` everywhere: what `Plant::step` uses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Nominal;

impl GripSource for Nominal {
    #[inline(always)]
    fn mu(&self, _x: Real, nominal: Real) -> Real {
        nominal
    }
}

/// One `μ` [1] everywhere, whatever the car's parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uniform(pub Real);

impl GripSource for Uniform {
    #[inline(always)]
    fn mu(&self, _x: Real, _nominal: Real) -> Real {
        self.0
    }
}

/// A stretch of road `start ≤ x < end` [m] with friction coefficient `mu` [1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patch {
    /// Where the patch begins [m] (inside it).
    pub start: Real,
    /// Where it ends [m] (outside it); `f64::INFINITY`: to the end of the road.
    pub end: Real,
    /// Friction coefficient on the patch [1].
    pub mu: Real,
}

/// Patches of other grip on a road of `outside` grip (`None`: the car's
/// `Params::mu`). The patches are sorted by `start` and do not overlap
/// (`validate`); a lookup is a binary search, `O(log n)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patches<'a> {
    /// `μ` [1] off the patches; `None`: the nominal (car's) `μ`.
    pub outside: Option<Real>,
    /// The patches, sorted by `start`, not overlapping.
    pub patches: &'a [Patch],
}

impl Patches<'_> {
    /// Check the profile: every `μ` finite and ≥ 0, every `start` finite,
    /// `end > start` (finite or `+∞`), sorted by `start` and not overlapping
    /// (`start` of one ≥ `end` of the one before).
    pub fn validate(&self) -> Result<(), GripError> {
        if let Some(mu) = self.outside {
            check_mu(mu, None)?;
        }
        for (i, p) in self.patches.iter().enumerate() {
            let at = Some(i);
            check_mu(p.mu, at)?;
            if !p.start.is_finite() {
                return Err(GripError::new(at, GripProblem::NonFiniteStart(p.start)));
            }
            if p.end.is_nan() || p.end <= p.start {
                return Err(GripError::new(at, GripProblem::EmptyPatch(p.start, p.end)));
            }
            if i > 0 {
                let before = self.patches[i - 1];
                if p.start < before.end {
                    return Err(GripError::new(
                        at,
                        GripProblem::Overlap {
                            start: p.start,
                            previous_end: before.end,
                        },
                    ));
                }
            }
        }
        Ok(())
    }
}

impl GripSource for Patches<'_> {
    #[inline]
    fn mu(&self, x: Real, nominal: Real) -> Real {
        // The last patch starting at or before x, if x is before its end
        // (a NaN x is on no patch).
        let i = self.patches.partition_point(|p| p.start <= x);
        match i.checked_sub(1).map(|j| &self.patches[j]) {
            Some(p) if x < p.end => p.mu,
            _ => self.outside.unwrap_or(nominal),
        }
    }
}

/// `μ` [1] at points `x` [m], interpolated linearly between them and held
/// beyond the ends. `x` is non-decreasing; two points at the same `x` make
/// a step there (the second value holds from that `x` on), more than two
/// are refused. A lookup is a binary search, `O(log n)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GripTable<'a> {
    /// Positions [m], non-decreasing, at least one.
    pub x: &'a [Real],
    /// `μ` [1] at each position, as many as `x`.
    pub mu: &'a [Real],
}

impl GripTable<'_> {
    /// Check the table: at least one point, as many `μ` as `x`, `x` finite
    /// and non-decreasing with at most two points per `x`, `μ` finite and ≥ 0.
    pub fn validate(&self) -> Result<(), GripError> {
        if self.x.is_empty() {
            return Err(GripError::new(None, GripProblem::Empty));
        }
        if self.x.len() != self.mu.len() {
            return Err(GripError::new(
                None,
                GripProblem::Lengths(self.x.len(), self.mu.len()),
            ));
        }
        for (i, (&x, &mu)) in self.x.iter().zip(self.mu).enumerate() {
            let at = Some(i);
            if !x.is_finite() {
                return Err(GripError::new(at, GripProblem::NonFiniteX(x)));
            }
            check_mu(mu, at)?;
            if i > 0 && x < self.x[i - 1] {
                return Err(GripError::new(
                    at,
                    GripProblem::Unsorted {
                        x,
                        previous: self.x[i - 1],
                    },
                ));
            }
            if i > 1 && x == self.x[i - 2] {
                return Err(GripError::new(at, GripProblem::ThirdAtX(x)));
            }
        }
        Ok(())
    }
}

impl GripSource for GripTable<'_> {
    #[inline]
    fn mu(&self, x: Real, _nominal: Real) -> Real {
        let (xs, mus) = (self.x, self.mu);
        let n = xs.len();
        // First point beyond x: 0 before the table (or a NaN x), n after it.
        let i = xs.partition_point(|&xi| xi <= x);
        if i == 0 {
            return mus[0];
        }
        if i == n {
            return mus[n - 1];
        }
        // xs[i-1] ≤ x < xs[i], so the interval has a length.
        let (x0, x1) = (xs[i - 1], xs[i]);
        mus[i - 1] + (mus[i] - mus[i - 1]) * ((x - x0) / (x1 - x0))
    }
}

fn check_mu(mu: Real, at: Option<usize>) -> Result<(), GripError> {
    if mu.is_finite() && mu >= 0.0 {
        Ok(())
    } else {
        Err(GripError::new(at, GripProblem::Mu(mu)))
    }
}

/// Why a grip profile is refused: the entry (patch or point index; `None`:
/// the profile as a whole or its `outside` value) and the problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GripError {
    /// Index of the patch or point, if the problem is in one.
    pub index: Option<usize>,
    /// What is wrong.
    pub problem: GripProblem,
}

impl GripError {
    fn new(index: Option<usize>, problem: GripProblem) -> GripError {
        GripError { index, problem }
    }
}

/// What is wrong with a grip profile (the values as given).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GripProblem {
    /// A `μ` that is negative or not finite.
    Mu(Real),
    /// A patch whose start is not finite.
    NonFiniteStart(Real),
    /// A patch whose end is not after its start `(start, end)`.
    EmptyPatch(Real, Real),
    /// A patch that starts before the previous one ends.
    Overlap {
        /// Its start [m].
        start: Real,
        /// The end of the patch before [m].
        previous_end: Real,
    },
    /// A table without points.
    Empty,
    /// A table with `(x, μ)` of different lengths.
    Lengths(usize, usize),
    /// A table position that is not finite.
    NonFiniteX(Real),
    /// A table position below the one before.
    Unsorted {
        /// The position [m].
        x: Real,
        /// The position before [m].
        previous: Real,
    },
    /// A third point at the same position.
    ThirdAtX(Real),
}

impl fmt::Display for GripProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            GripProblem::Mu(mu) => write!(f, "mu = {mu} must be finite and >= 0"),
            GripProblem::NonFiniteStart(s) => write!(f, "start = {s} m must be finite"),
            GripProblem::EmptyPatch(s, e) => {
                write!(f, "end = {e} m must be greater than start = {s} m")
            }
            GripProblem::Overlap {
                start,
                previous_end,
            } => write!(
                f,
                "start = {start} m is before the previous patch's end = {previous_end} m \
                 (patches must be sorted by start and not overlap)"
            ),
            GripProblem::Empty => f.write_str("needs at least one point"),
            GripProblem::Lengths(x, mu) => write!(f, "{x} positions but {mu} values of mu"),
            GripProblem::NonFiniteX(x) => write!(f, "x = {x} m must be finite"),
            GripProblem::Unsorted { x, previous } => write!(
                f,
                "x = {x} m is less than the previous x = {previous} m (sort the table)"
            ),
            GripProblem::ThirdAtX(x) => write!(
                f,
                "a third point at x = {x} m (two points at one x make a step; more are ambiguous)"
            ),
        }
    }
}

impl fmt::Display for GripError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.index {
            Some(i) => write!(f, "entry {i}: {}", self.problem),
            None => self.problem.fmt(f),
        }
    }
}

impl core::error::Error for GripError {}

#[cfg(test)]
mod tests {
    use super::*;

    const NOMINAL: Real = 1.6;

    #[test]
    fn patches_hold_their_mu_on_start_to_end_and_the_outside_elsewhere() {
        let list = [
            Patch {
                start: 10.0,
                end: 12.0,
                mu: 0.4,
            },
            Patch {
                start: 30.0,
                end: Real::INFINITY,
                mu: 0.2,
            },
        ];
        let car = Patches {
            outside: None,
            patches: &list,
        };
        car.validate().unwrap();
        for (x, mu) in [
            (-5.0, NOMINAL),
            (9.999, NOMINAL),
            (10.0, 0.4),
            (11.9, 0.4),
            (12.0, NOMINAL),
            (29.0, NOMINAL),
            (30.0, 0.2),
            (1e9, 0.2),
            (Real::NAN, NOMINAL),
        ] {
            assert_eq!(car.mu(x, NOMINAL), mu, "x = {x}");
        }
        let wet = Patches {
            outside: Some(0.9),
            ..car
        };
        assert_eq!(wet.mu(0.0, NOMINAL), 0.9);
        assert_eq!(wet.mu(10.5, NOMINAL), 0.4);
    }

    #[test]
    fn bad_patches_name_the_entry_and_the_problem() {
        let p = |start, end, mu| Patch { start, end, mu };
        let cases: [(&[Patch], GripError); 4] = [
            (
                &[p(0.0, 1.0, -0.1)],
                GripError::new(Some(0), GripProblem::Mu(-0.1)),
            ),
            (
                &[p(0.0, 1.0, 1.0), p(2.0, 2.0, 1.0)],
                GripError::new(Some(1), GripProblem::EmptyPatch(2.0, 2.0)),
            ),
            (
                &[p(0.0, 5.0, 1.0), p(4.0, 6.0, 1.0)],
                GripError::new(
                    Some(1),
                    GripProblem::Overlap {
                        start: 4.0,
                        previous_end: 5.0,
                    },
                ),
            ),
            (
                &[p(Real::NEG_INFINITY, 5.0, 1.0)],
                GripError::new(Some(0), GripProblem::NonFiniteStart(Real::NEG_INFINITY)),
            ),
        ];
        for (patches, want) in cases {
            let got = Patches {
                outside: None,
                patches,
            }
            .validate();
            assert_eq!(got, Err(want));
        }
        let nan_outside = Patches {
            outside: Some(Real::NAN),
            patches: &[],
        };
        assert!(nan_outside.validate().is_err());
    }

    #[test]
    fn a_table_interpolates_holds_its_ends_and_steps_at_a_repeated_x() {
        let x = [0.0, 10.0, 30.0, 30.0];
        let mu = [1.6, 1.0, 1.0, 0.4];
        let t = GripTable { x: &x, mu: &mu };
        t.validate().unwrap();
        for (at, want) in [
            (-1.0, 1.6),
            (0.0, 1.6),
            (5.0, 1.3),
            (10.0, 1.0),
            (29.999, 1.0),
            (30.0, 0.4),
            (100.0, 0.4),
        ] {
            let got = t.mu(at, NOMINAL);
            assert!((got - want).abs() < 1e-15, "x = {at}: {got} != {want}");
        }
        let one = GripTable {
            x: &[3.0],
            mu: &[0.7],
        };
        assert_eq!((one.mu(-9.0, NOMINAL), one.mu(9.0, NOMINAL)), (0.7, 0.7));
    }

    #[test]
    fn bad_tables_name_the_point_and_the_problem() {
        let check = |x: &[Real], mu: &[Real]| GripTable { x, mu }.validate();
        assert_eq!(
            check(&[], &[]),
            Err(GripError::new(None, GripProblem::Empty))
        );
        assert_eq!(
            check(&[0.0, 1.0], &[1.0]),
            Err(GripError::new(None, GripProblem::Lengths(2, 1)))
        );
        assert_eq!(
            check(&[0.0, 2.0, 1.0], &[1.0; 3]),
            Err(GripError::new(
                Some(2),
                GripProblem::Unsorted {
                    x: 1.0,
                    previous: 2.0
                }
            ))
        );
        assert_eq!(
            check(&[1.0, 1.0, 1.0], &[1.0; 3]),
            Err(GripError::new(Some(2), GripProblem::ThirdAtX(1.0)))
        );
        assert_eq!(
            check(&[0.0, 1.0], &[1.0, Real::INFINITY]),
            Err(GripError::new(Some(1), GripProblem::Mu(Real::INFINITY)))
        );
        assert!(matches!(
            check(&[Real::NAN], &[1.0]),
            Err(GripError {
                index: Some(0),
                problem: GripProblem::NonFiniteX(x)
            }) if x.is_nan()
        ));
    }
}
