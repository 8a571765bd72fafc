//! Physical bounds of the state, and the stability limit of the fixed-step
//! integrators: a diverging integration is refused as an error, never
//! returned as a result.
//!
//! Every step checks each of the 24 state entries against a bound (one
//! comparison per entry per substep, the same pass that catches NaN); the
//! defaults are far beyond anything a formula-student car does, so only a
//! diverging integration or a state outside the model's range meets them.
//! Inside the bounds every force, acceleration and energy of the model is
//! finite (the largest spring force is `k · bound`).
//!
//! The stiffest mode `ω_max` [rad/s] of a parameter set is estimated once,
//! from the parameters alone (no linearization, so a reset stays cheap), by
//! Gershgorin's theorem on `M⁻¹K` of the lumped tire, hub and wheel: each
//! body's own stiffness plus its couplings, over its own mass or inertia.
//! With the link inertia neglected this bounds the linearized model's
//! largest `|λ|` from above (checked against the eigenvalues of `A` in
//! `core/tests/bounds.rs`): at the defaults 728 rad/s against 647.
//!
//! - tire vertical: `(2 k_r + k_c) / m_t`
//! - hub vertical: `(2 k_r + (k_s + k_bump) / l²) / m_w` (the larger axle)
//! - tire rotation: `(2 k_tq + k_x r0²) / J_t`
//! - wheel rotation: `2 k_tq / J_w`
//!
//! A method with step `h` is stable on a mode `λ` when `h λ` lies in its
//! stability region: RK4's contains the left half-disc of radius 2.61
//! (2.83 on the imaginary axis, 2.79 on the real axis), semi-implicit
//! Euler is stable for `h ω < 2` undamped and `h ω < 1.8` up to a damping
//! ratio of 0.1 (the tire modes have ≈ 0.05); the linearly implicit Euler
//! is A-stable on the linearization (no limit). The tread relaxation of a
//! tire off the road (`k_x / c_x` [1/s], 333 at the defaults) is left out
//! of `ω_max`: it acts only while airborne and a small `c_x` (energy
//! checks) makes it arbitrarily stiff; a divergence it causes still meets
//! the bounds, and the hint of a diverged anchor uses `max(ω_max, k_x/c_x)`.

use crate::coords::{
    BETA_F, BETA_R, COORD_NAMES, COORD_RATE_UNITS, COORD_UNITS, NQ, NZ, THETA_F, X_F, Y_F, Y_TF,
    Y_TR,
};
use crate::integrator::Integrator;
use crate::params::Params;
use crate::real::Real;
use crate::state::State;
use core::fmt;

/// Largest magnitudes of the state entries; a step that would leave them is
/// refused (`StepError::OutOfBounds`), and so is a start state beyond them.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StateBounds {
    /// `|ẋ_f|`, `|ẏ_f|`, `|ẏ_tk|` [m/s]. Default 150 (540 km/h; the car's
    /// top speed is ≈ 35 m/s).
    pub max_speed: Real,
    /// `|θ̇_wk|`, `|θ̇_tk|` [rad/s]. Default 3000 (660 m/s of tread at
    /// `r0` = 0.22 m; bearing friction holds a free wheel under the largest
    /// input torque, 5000 N·m, below 630 rad/s).
    pub max_wheel_rate: Real,
    /// `|θ̇_f|`, `|β̇_k|` [rad/s]. Default 500 (a road rate of 50 m/s, the
    /// input limit, moves a link at ≈ 150 rad/s).
    pub max_body_rate: Real,
    /// `|x_f|`, `|s_k|` [m]. Default 1e7 (10 000 km).
    pub max_distance: Real,
    /// `|y_f|`, `|y_tk|` [m] from the road datum. Default 1e4.
    pub max_height: Real,
    /// `|θ_wk|`, `|θ_tk|` [rad] (they grow while driving). Default 1e8
    /// (22 000 km of rolling at `r0` = 0.22 m).
    pub max_wheel_angle: Real,
    /// `|θ_f|`, `|β_k|` [rad] (never wrapped). Default 1000.
    pub max_body_angle: Real,
}

impl Default for StateBounds {
    fn default() -> Self {
        StateBounds {
            max_speed: 150.0,
            max_wheel_rate: 3000.0,
            max_body_rate: 500.0,
            max_distance: 1e7,
            max_height: 1e4,
            max_wheel_angle: 1e8,
            max_body_angle: 1e3,
        }
    }
}

impl StateBounds {
    /// The bound of each entry of `(q, q̇, s)`, in that order.
    pub fn limits(&self) -> [Real; NZ] {
        core::array::from_fn(|i| match i {
            i if i < NQ => match i {
                THETA_F | BETA_F | BETA_R => self.max_body_angle,
                X_F => self.max_distance,
                Y_F | Y_TF | Y_TR => self.max_height,
                _ => self.max_wheel_angle,
            },
            i if i < 2 * NQ => match i - NQ {
                THETA_F | BETA_F | BETA_R => self.max_body_rate,
                X_F | Y_F | Y_TF | Y_TR => self.max_speed,
                _ => self.max_wheel_rate,
            },
            _ => self.max_distance,
        })
    }

    /// Every bound finite and positive.
    pub fn is_valid(&self) -> bool {
        self.limits().iter().all(|v| v.is_finite() && *v > 0.0)
    }

    /// The first entry of `state` beyond its bound, or `None`.
    pub fn check(&self, state: &State) -> Option<OutOfBounds> {
        first_violation(&self.limits(), state)
            .map(|index| OutOfBounds::at(index, state, &self.limits()))
    }
}

/// Index in `(q, q̇, s)` order of the first entry that is NaN or beyond its
/// limit. One branch-free pass; the index is searched only on failure.
#[inline(always)]
pub(crate) fn first_violation(limits: &[Real; NZ], state: &State) -> Option<usize> {
    let mut bad = false;
    for i in 0..NQ {
        bad |= !within(state.q[i], limits[i]);
        bad |= !within(state.qd[i], limits[NQ + i]);
    }
    for i in 0..state.s.len() {
        bad |= !within(state.s[i], limits[2 * NQ + i]);
    }
    if !bad {
        return None;
    }
    (0..NZ).find(|&i| !within(entry(state, i), limits[i]))
}

/// `|v| ≤ bound`; false for NaN.
#[inline(always)]
fn within(v: Real, bound: Real) -> bool {
    v.abs() <= bound
}

/// Entry `i` of `(q, q̇, s)`.
pub(crate) fn entry(state: &State, i: usize) -> Real {
    match i {
        i if i < NQ => state.q[i],
        i if i < 2 * NQ => state.qd[i - NQ],
        i => state.s[i - 2 * NQ],
    }
}

/// Name of state entry `i` as in the recorded columns (`q.y_f`, `qd.x_f`,
/// `s.s_F`) and its unit.
pub fn entry_name(i: usize) -> (&'static str, &'static str, &'static str) {
    match i {
        i if i < NQ => ("q.", COORD_NAMES[i], COORD_UNITS[i]),
        i if i < 2 * NQ => ("qd.", COORD_NAMES[i - NQ], COORD_RATE_UNITS[i - NQ]),
        i if i < NZ => ("s.", crate::coords::ANCHOR_NAMES[i - 2 * NQ], "m"),
        _ => ("", "?", ""),
    }
}

/// A finite state entry beyond its bound.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct OutOfBounds {
    /// Index in `(q, q̇, s)` order (`entry_name` names it).
    pub index: usize,
    /// Its value, in its unit.
    pub value: Real,
    /// The bound it broke, in its unit.
    pub bound: Real,
    /// Set when a step produced it: the integrator's stability limit.
    pub stability: Option<StabilityHint>,
}

impl OutOfBounds {
    pub(crate) fn at(index: usize, state: &State, limits: &[Real; NZ]) -> OutOfBounds {
        OutOfBounds {
            index,
            value: entry(state, index),
            bound: limits[index],
            stability: None,
        }
    }

    /// Full name of the entry (`qd.x_f`).
    pub fn name(&self) -> (&'static str, &'static str) {
        let (prefix, name, _) = entry_name(self.index);
        (prefix, name)
    }
}

impl fmt::Display for OutOfBounds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (prefix, name, unit) = entry_name(self.index);
        write!(
            f,
            "{prefix}{name} = {:.4e} {unit} is beyond its bound of {} {unit}",
            self.value, self.bound
        )?;
        match self.stability {
            Some(hint) if hint.substep > hint.stable_substep => write!(
                f,
                ": the integration diverged; {hint}"
            ),
            Some(hint) => write!(
                f,
                " ({} at a substep of {} s is within its stability limit of {:.3e} s, so the motion itself left the model's range: check inputs and parameters)",
                hint.integrator.name(),
                hint.substep,
                hint.stable_substep
            ),
            None => Ok(()),
        }
    }
}

/// The stability limit of a fixed-step method on a parameter set.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StabilityHint {
    /// The method.
    pub integrator: Integrator,
    /// The substep in use `dt / substeps` [s].
    pub substep: Real,
    /// The largest stable substep at the stiffest mode [s] (infinite for
    /// an A-stable method).
    pub stable_substep: Real,
    /// Substeps per step that make the substep stable with the same `dt`.
    pub substeps: u64,
    /// The stiffest mode `ω_max` [rad/s] (for a diverged anchor, at least
    /// the tread relaxation rate `k_x / c_x` [1/s]).
    pub omega_max: Real,
}

impl fmt::Display for StabilityHint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} is stable up to a substep of {:.3e} s here (stiffest mode about {:.0} 1/s), the substep is {} s: use substeps >= {} or a dt that small",
            self.integrator.name(),
            self.stable_substep,
            self.omega_max,
            self.substep,
            self.substeps
        )
    }
}

/// The estimate `ω_max` [rad/s] of the stiffest mode of `params` (module
/// docs): an upper bound of the linearized model's largest `|λ|`.
pub fn stiffest_mode(p: &Params) -> Real {
    let sq = |v: Real| v * v;
    let tire_vertical = (2.0 * p.k_r + p.k_c) / p.m_t;
    let hub = |k_s: Real, l: Real| (2.0 * p.k_r + (k_s + p.k_bump) / sq(l)) / p.m_w;
    let hub_vertical = hub(p.k_s_f, p.l_f).max(hub(p.k_s_r, p.l_r));
    let tire_rotation = (2.0 * p.k_tq + p.k_x * sq(p.r0)) / p.j_t;
    let wheel_rotation = 2.0 * p.k_tq / p.j_w;
    crate::real::sqrt(
        tire_vertical
            .max(hub_vertical)
            .max(tire_rotation)
            .max(wheel_rotation),
    )
}

impl Integrator {
    /// `h · |λ|` up to which the method is stable on any damped mode
    /// (module docs); `None` for the A-stable linearly implicit Euler.
    pub const fn stability_radius(self) -> Option<Real> {
        match self {
            Integrator::Rk4 => Some(2.6),
            Integrator::SemiImplicitEuler => Some(1.8),
            Integrator::LinearlyImplicitEuler => None,
        }
    }

    /// The largest stable substep [s] for the stiffest mode `omega_max`
    /// [rad/s] (infinite for an A-stable method).
    pub fn stable_substep(self, omega_max: Real) -> Real {
        match self.stability_radius() {
            Some(r) if omega_max > 0.0 => r / omega_max,
            _ => Real::INFINITY,
        }
    }
}

impl StabilityHint {
    /// The hint for `integrator` at step `dt` [s] with `substeps`, for the
    /// stiffest mode `omega_max` [rad/s].
    pub fn new(integrator: Integrator, dt: Real, substeps: u32, omega_max: Real) -> StabilityHint {
        let stable_substep = integrator.stable_substep(omega_max);
        let needed = crate::real::ceil(dt / stable_substep);
        StabilityHint {
            integrator,
            substep: dt / substeps as Real,
            stable_substep,
            substeps: if needed.is_finite() && needed >= 1.0 {
                needed as u64
            } else {
                1
            },
            omega_max,
        }
    }

    /// True when the substep is within the stability limit.
    pub fn is_stable(&self) -> bool {
        self.substep <= self.stable_substep
    }
}
