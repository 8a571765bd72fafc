//! Fixed-step integrators for the nonlinear model, on `z = (q, q̇, s)`.
//!
//! - `Rk4`: classic fourth-order Runge–Kutta (the default).
//! - `SemiImplicitEuler`: symplectic Euler (`q̇` first, then `q` with the new
//!   `q̇`); first order, bounded energy error on conservative problems.
//! - `LinearlyImplicitEuler`: one Newton step of backward Euler,
//!   `(I − h J) Δz = h f(z)`, with `J = ∂f/∂z` by forward differences; for
//!   stiff parameter sets (it costs ~25 evaluations and a 24×24 LU a step).

use crate::coords::{NQ, NS, NZ};
use crate::model::{DynamicsError, Evaluation, Model, RoadUnder};
use crate::real::Real;
use crate::state::{Input, State};
use nalgebra::{SMatrix, SVector};

/// Which fixed-step method advances the nonlinear model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Integrator {
    /// Classic Runge–Kutta, 4th order.
    #[default]
    Rk4,
    /// Semi-implicit (symplectic) Euler, 1st order.
    SemiImplicitEuler,
    /// Linearly implicit (Rosenbrock) Euler, 1st order, L-stable.
    LinearlyImplicitEuler,
}

impl Integrator {
    /// All methods.
    pub const ALL: [Integrator; 3] = [
        Integrator::Rk4,
        Integrator::SemiImplicitEuler,
        Integrator::LinearlyImplicitEuler,
    ];

    /// Short name used on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Integrator::Rk4 => "rk4",
            Integrator::SemiImplicitEuler => "semi-implicit-euler",
            Integrator::LinearlyImplicitEuler => "linearly-implicit-euler",
        }
    }

    /// Parse a name from `name()` (also accepts `euler`, `implicit`).
    pub fn from_name(name: &str) -> Option<Integrator> {
        match name {
            "rk4" => Some(Integrator::Rk4),
            "semi-implicit-euler" | "euler" | "symplectic-euler" => {
                Some(Integrator::SemiImplicitEuler)
            }
            "linearly-implicit-euler" | "implicit" | "rosenbrock-euler" => {
                Some(Integrator::LinearlyImplicitEuler)
            }
            _ => None,
        }
    }
}

/// Time derivative of the state: `(q̇, q̈, ṡ)`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rate {
    pub qd: [Real; NQ],
    pub qdd: [Real; NQ],
    pub sdot: [Real; NS],
}

impl Rate {
    #[inline(always)]
    pub fn of(state: &State, eval: &Evaluation) -> Rate {
        Rate {
            qd: state.qd,
            qdd: eval.qdd,
            sdot: eval.sdot,
        }
    }
}

/// `state + h·rate`.
#[inline(always)]
fn advance(state: &State, h: Real, rate: &Rate) -> State {
    let mut out = *state;
    for i in 0..NQ {
        out.q[i] += h * rate.qd[i];
        out.qd[i] += h * rate.qdd[i];
    }
    for i in 0..NS {
        out.s[i] += h * rate.sdot[i];
    }
    out
}

// Inlined into each stage for speed; with `compact`, one out-of-line copy
// (the RK4 step's code shrinks by ~27 KB on a Cortex-M4F).
#[cfg_attr(not(feature = "compact"), inline(always))]
#[cfg_attr(feature = "compact", inline(never))]
fn rate<R: RoadUnder + ?Sized>(
    model: &Model,
    state: &State,
    input: &Input,
    road: &R,
) -> Result<Rate, DynamicsError> {
    let (qdd, sdot) = model.derivatives(state, input, road)?;
    Ok(Rate {
        qd: state.qd,
        qdd,
        sdot,
    })
}

/// Advance `state` by `h` with the torques of `input` held and the road
/// from `road` (the input's, held, or a profile sampled at every stage).
/// `first` is the rate at `state` if the caller already has it
/// (first-same-as-last reuse).
#[inline]
pub(crate) fn advance_by<R: RoadUnder + ?Sized>(
    method: Integrator,
    model: &Model,
    state: &State,
    input: &Input,
    road: &R,
    h: Real,
    first: Option<Rate>,
) -> Result<State, DynamicsError> {
    let k1 = match first {
        Some(k) => k,
        None => rate(model, state, input, road)?,
    };
    match method {
        Integrator::Rk4 => {
            let k2 = rate(model, &advance(state, 0.5 * h, &k1), input, road)?;
            let k3 = rate(model, &advance(state, 0.5 * h, &k2), input, road)?;
            let k4 = rate(model, &advance(state, h, &k3), input, road)?;
            let mut out = *state;
            let w = h / 6.0;
            for i in 0..NQ {
                out.q[i] += w * (k1.qd[i] + 2.0 * (k2.qd[i] + k3.qd[i]) + k4.qd[i]);
                out.qd[i] += w * (k1.qdd[i] + 2.0 * (k2.qdd[i] + k3.qdd[i]) + k4.qdd[i]);
            }
            for i in 0..NS {
                out.s[i] += w * (k1.sdot[i] + 2.0 * (k2.sdot[i] + k3.sdot[i]) + k4.sdot[i]);
            }
            Ok(out)
        }
        Integrator::SemiImplicitEuler => {
            let mut out = *state;
            for i in 0..NQ {
                out.qd[i] += h * k1.qdd[i];
                out.q[i] += h * out.qd[i];
            }
            for i in 0..NS {
                out.s[i] += h * k1.sdot[i];
            }
            Ok(out)
        }
        Integrator::LinearlyImplicitEuler => linearly_implicit(model, state, input, road, h, &k1),
    }
}

fn to_vector(state: &State) -> SVector<Real, NZ> {
    SVector::from_fn(|i, _| match i {
        i if i < NQ => state.q[i],
        i if i < 2 * NQ => state.qd[i - NQ],
        i => state.s[i - 2 * NQ],
    })
}

fn from_vector(z: &SVector<Real, NZ>) -> State {
    State {
        q: core::array::from_fn(|i| z[i]),
        qd: core::array::from_fn(|i| z[NQ + i]),
        s: core::array::from_fn(|i| z[2 * NQ + i]),
    }
}

fn rate_vector(r: &Rate) -> SVector<Real, NZ> {
    SVector::from_fn(|i, _| match i {
        i if i < NQ => r.qd[i],
        i if i < 2 * NQ => r.qdd[i - NQ],
        i => r.sdot[i - 2 * NQ],
    })
}

// Out of line: its 24×24 matrices (~14 KB) would otherwise sit in the frame
// of every step, whichever method it uses.
#[inline(never)]
fn linearly_implicit<R: RoadUnder + ?Sized>(
    model: &Model,
    state: &State,
    input: &Input,
    road: &R,
    h: Real,
    k1: &Rate,
) -> Result<State, DynamicsError> {
    let z = to_vector(state);
    let f0 = rate_vector(k1);
    let mut jac = SMatrix::<Real, NZ, NZ>::zeros();
    for j in 0..NZ {
        let step = 1e-7 * (1.0 + crate::real::fabs(z[j]));
        let mut zp = z;
        zp[j] += step;
        let fp = rate_vector(&rate(model, &from_vector(&zp), input, road)?);
        jac.set_column(j, &((fp - f0) / step));
    }
    let system = SMatrix::<Real, NZ, NZ>::identity() - jac * h;
    let delta = system
        .lu()
        .solve(&(f0 * h))
        .ok_or(DynamicsError::SingularSystem)?;
    Ok(from_vector(&(z + delta)))
}
