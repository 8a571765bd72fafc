//! Static equilibrium and its stability (docs/model.md §8).
//!
//! Solve `Q(q, 0, s, 0) − b(q, 0) = 0` for the ten coordinates other than
//! `theta_wF` (held: it removes the free rolling direction), with the
//! anchors held where the tread is undeflected at the initial guess. While
//! iterating, the contacts are held closed and sticking (`ContactLaw::
//! ClosedSticking`), which removes the kink of the contact law at `p = 0`;
//! at the end both tires must really press on the road (`p > 0`).
//!
//! Newton's method with a finite-difference Jacobian, globalised by a
//! backtracking line search on `½‖r‖²`, with a hard iteration cap: every
//! start either converges or returns an error saying why.
//!
//! A converged point is an equilibrium of the car on its wheels only if
//! the frame is upright (`cos θ_f > 0`) and both tires press on the road.
//! The model has no roof or body contact, so it also balances upside down
//! on its wheels (e.g. from `θ_f = π`): that is refused as `Overturned`,
//! never reported as a (stable) rest state. A stall at the rounding floor
//! of the residual (`RoundingFloor`: huge coordinates or stiffnesses make
//! the absolute tolerance unreachable in f64) is told apart from a stall
//! far from any solution (`Stalled`).

use crate::coords::{Axle, NQ, THETA_F, THETA_WF};
use crate::model::{ContactLaw, Model};
use crate::state::{Input, State};
use core::fmt;
use nalgebra::{SMatrix, SVector, SymmetricEigen};

/// Number of unknowns: every coordinate but `theta_wF`.
const NE: usize = NQ - 1;

/// Settings of the equilibrium search.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct EquilibriumOptions {
    /// Newton iterations at most.
    pub max_iterations: u32,
    /// Converged when every residual entry is below this [N or N·m].
    pub tolerance: f64,
}

impl Default for EquilibriumOptions {
    fn default() -> Self {
        EquilibriumOptions {
            max_iterations: 200,
            tolerance: 1e-7,
        }
    }
}

/// A converged static equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    /// The equilibrium state (at rest, anchors held).
    pub state: State,
    /// Newton iterations used.
    pub iterations: u32,
    /// Largest residual entry at the solution [N or N·m].
    pub residual: f64,
    /// Tire normal forces `[front, rear]` [N].
    pub normal_forces: [f64; 2],
}

/// Why no equilibrium was found.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum EquilibriumError {
    /// The initial guess has a non-finite entry (index into `q`).
    NonFiniteGuess(usize),
    /// The iteration cap was reached; the last residual is given.
    NotConverged {
        /// Iterations done.
        iterations: u32,
        /// Largest residual entry then [N or N·m].
        residual: f64,
    },
    /// Newton's linear system became singular (a degenerate configuration).
    SingularJacobian {
        /// Iteration at which it happened.
        iteration: u32,
    },
    /// No step along the Newton direction reduced the residual.
    Stalled {
        /// Iteration at which it happened.
        iteration: u32,
        /// Largest residual entry then [N or N·m].
        residual: f64,
    },
    /// Converged, but a tire does not press on the road (`p ≤ 0`), so it is
    /// not an equilibrium of the unilateral contact.
    ContactOpen(Axle),
    /// Converged with the frame upside down (`cos θ_f < 0`): the model has
    /// no roof contact, so this balance on the wheels is not a rest state
    /// of the car.
    Overturned {
        /// Frame pitch there [rad].
        theta_f: f64,
    },
    /// Stalled at the rounding floor of the residual: f64 cannot resolve
    /// the forces of this configuration to the tolerance (coordinates of
    /// magnitude `|q|` are resolved to `ε|q|`, times the stiffnesses).
    RoundingFloor {
        /// Largest residual entry reached [N or N·m].
        residual: f64,
        /// Estimated rounding floor `max_i Σ_j |J_ij| ε max(|q_j|, 1)` [N or N·m].
        floor: f64,
        /// The tolerance asked for [N or N·m].
        tolerance: f64,
    },
    /// A residual became non-finite.
    NonFinite,
}

impl fmt::Display for EquilibriumError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            EquilibriumError::NonFiniteGuess(i) => write!(f, "initial guess q[{i}] is not finite"),
            EquilibriumError::NotConverged { iterations, residual } => {
                write!(f, "no equilibrium after {iterations} Newton iterations (largest residual {residual:.3e})")
            }
            EquilibriumError::SingularJacobian { iteration } => {
                write!(f, "Newton system singular at iteration {iteration} (degenerate configuration)")
            }
            EquilibriumError::Stalled { iteration, residual } => write!(
                f,
                "Newton stalled at iteration {iteration}: no step reduces the residual {residual:.3e} (a local minimum of the residual norm, far from an equilibrium: try another initial guess)"
            ),
            EquilibriumError::Overturned { theta_f } => write!(
                f,
                "converged to an overturned configuration (theta_f = {theta_f:.4} rad, the frame upside down): the model has no roof contact, so this is not a rest state of the car on its wheels; start nearer upright (|theta_f| < pi/2)"
            ),
            EquilibriumError::RoundingFloor { residual, floor, tolerance } => write!(
                f,
                "no equilibrium to the tolerance {tolerance:.1e}: Newton stopped at the residual {residual:.3e}, the rounding floor of this configuration (about {floor:.1e}: its coordinates and stiffnesses are so large that f64 cannot resolve the forces better); loosen the tolerance or check the parameters"
            ),
            EquilibriumError::ContactOpen(axle) => write!(
                f,
                "converged to a configuration where the {} tire does not touch the road",
                if axle == Axle::Front { "front" } else { "rear" }
            ),
            EquilibriumError::NonFinite => f.write_str("residual became non-finite"),
        }
    }
}

impl core::error::Error for EquilibriumError {}

/// the initial position of docs/model.md (§8.1): all angles 0 except `beta_R = π`,
/// `y_f = 0.25`, tire centres at 0.22 m.
pub fn initial_position() -> [f64; NQ] {
    let mut q = [0.0; NQ];
    q[crate::coords::BETA_R] = core::f64::consts::PI;
    q[crate::coords::Y_F] = 0.25;
    q[crate::coords::Y_TF] = 0.22;
    q[crate::coords::Y_TR] = 0.22;
    q
}

/// Map unknowns (every coordinate but `theta_wF`) to and from `q`.
fn unknown_to_coord(i: usize) -> usize {
    if i < THETA_WF {
        i
    } else {
        i + 1
    }
}

impl Model {
    /// The static equilibrium found from `initial_position()` with the
    /// default options: the start of every standard run and the point every
    /// linearization is made at.
    pub fn static_equilibrium(&self) -> Result<Equilibrium, EquilibriumError> {
        self.equilibrium(&initial_position(), &EquilibriumOptions::default())
    }
}

impl Model {
    /// Static generalized force `Q − b` at rest (`q̇ = 0`, `u = 0`) with the
    /// contact held closed and sticking.
    pub fn static_force(&self, q: &[f64; NQ], s: &[f64; 2]) -> [f64; NQ] {
        let state = State {
            q: *q,
            qd: [0.0; NQ],
            s: *s,
        };
        match self.evaluate(&state, &Input::default(), ContactLaw::ClosedSticking) {
            Ok(e) => e.net_force,
            Err(_) => [f64::NAN; NQ],
        }
    }

    fn residual(&self, q: &[f64; NQ], s: &[f64; 2]) -> SVector<f64, NE> {
        let f = self.static_force(q, s);
        SVector::from_fn(|i, _| f[unknown_to_coord(i)])
    }

    /// Find the static equilibrium from the guess `q0` (`theta_wF` is held
    /// at `q0[3]`).
    pub fn equilibrium(
        &self,
        q0: &[f64; NQ],
        options: &EquilibriumOptions,
    ) -> Result<Equilibrium, EquilibriumError> {
        if let Some(i) = q0.iter().position(|v| !v.is_finite()) {
            return Err(EquilibriumError::NonFiniteGuess(i));
        }
        let s = self.relaxed_anchors(q0);
        let mut q = *q0;
        let mut r = self.residual(&q, &s);
        let norm = |r: &SVector<f64, NE>| r.amax();
        for iteration in 0..options.max_iterations {
            if !r.iter().all(|v| v.is_finite()) {
                return Err(EquilibriumError::NonFinite);
            }
            if norm(&r) <= options.tolerance {
                return self.accept(q, s, iteration, norm(&r));
            }
            // Central-difference Jacobian of the residual.
            let mut jac = SMatrix::<f64, NE, NE>::zeros();
            for j in 0..NE {
                let c = unknown_to_coord(j);
                let h = 1e-6 * (1.0 + libm::fabs(q[c]));
                let (mut qp, mut qm) = (q, q);
                qp[c] += h;
                qm[c] -= h;
                jac.set_column(
                    j,
                    &((self.residual(&qp, &s) - self.residual(&qm, &s)) / (2.0 * h)),
                );
            }
            let step = jac
                .lu()
                .solve(&(-r))
                .ok_or(EquilibriumError::SingularJacobian { iteration })?;
            // Backtracking on ½‖r‖² (Armijo with the Newton direction).
            let merit = 0.5 * r.norm_squared();
            let mut lambda = 1.0;
            let accepted = loop {
                let mut trial = q;
                for j in 0..NE {
                    trial[unknown_to_coord(j)] += lambda * step[j];
                }
                let rt = self.residual(&trial, &s);
                if rt.iter().all(|v| v.is_finite())
                    && 0.5 * rt.norm_squared() <= (1.0 - 1e-4 * lambda) * merit
                {
                    break Some((trial, rt));
                }
                lambda *= 0.5;
                if lambda < 1e-12 {
                    break None;
                }
            };
            match accepted {
                Some((trial, rt)) => {
                    q = trial;
                    r = rt;
                }
                None => {
                    // Rounding noise of each residual entry from the
                    // resolution of the coordinates it depends on.
                    let floor = (0..NE)
                        .map(|i| {
                            (0..NE)
                                .map(|j| {
                                    let qj = libm::fabs(q[unknown_to_coord(j)]).max(1.0);
                                    libm::fabs(jac[(i, j)]) * f64::EPSILON * qj
                                })
                                .sum::<f64>()
                        })
                        .fold(0.0, f64::max);
                    let residual = norm(&r);
                    return Err(if residual <= 16.0 * floor {
                        EquilibriumError::RoundingFloor {
                            residual,
                            floor,
                            tolerance: options.tolerance,
                        }
                    } else {
                        EquilibriumError::Stalled {
                            iteration,
                            residual,
                        }
                    });
                }
            }
        }
        if norm(&r) <= options.tolerance {
            return self.accept(q, s, options.max_iterations, norm(&r));
        }
        Err(EquilibriumError::NotConverged {
            iterations: options.max_iterations,
            residual: norm(&r),
        })
    }

    fn accept(
        &self,
        q: [f64; NQ],
        s: [f64; 2],
        iterations: u32,
        residual: f64,
    ) -> Result<Equilibrium, EquilibriumError> {
        let state = State {
            q,
            qd: [0.0; NQ],
            s,
        };
        let eval = self
            .evaluate(&state, &Input::default(), ContactLaw::Unilateral)
            .map_err(|_| EquilibriumError::NonFinite)?;
        for axle in Axle::ALL {
            if eval.contacts[axle.index()].penetration <= 0.0 {
                return Err(EquilibriumError::ContactOpen(axle));
            }
        }
        // Both tires loaded, but the frame upside down on them.
        if libm::cos(q[THETA_F]) < 0.0 {
            return Err(EquilibriumError::Overturned {
                theta_f: q[THETA_F],
            });
        }
        let normal_forces = [eval.contacts[0].normal_force, eval.contacts[1].normal_force];
        Ok(Equilibrium {
            state,
            iterations,
            residual,
            normal_forces,
        })
    }

    /// Stiffness `K = −∂(Q − b)/∂q` over all 11 coordinates at rest at `state`
    /// (contacts closed and sticking, anchors held), by central differences.
    pub fn stiffness(&self, state: &State) -> SMatrix<f64, NQ, NQ> {
        let mut k = SMatrix::<f64, NQ, NQ>::zeros();
        for j in 0..NQ {
            let h = 1e-6 * (1.0 + libm::fabs(state.q[j]));
            let (mut qp, mut qm) = (state.q, state.q);
            qp[j] += h;
            qm[j] -= h;
            let (fp, fm) = (
                self.static_force(&qp, &state.s),
                self.static_force(&qm, &state.s),
            );
            for i in 0..NQ {
                k[(i, j)] = -(fp[i] - fm[i]) / (2.0 * h);
            }
        }
        k
    }
}

/// Stability verdict from the stiffness matrix. Meaningful at a point from
/// `Model::equilibrium`, which is upright with both tires loaded (it
/// refuses overturned and unloaded configurations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stability {
    /// Eigenvalues of the symmetric part of `K`, ascending (mixed units:
    /// only their signs are physical).
    pub eigenvalues: [f64; NQ],
    /// Index into `eigenvalues` of the rolling (zero) direction.
    pub rolling_index: usize,
    /// `‖K − Kᵀ‖ / ‖K‖`: should be ~0 (a conservative static problem).
    pub asymmetry: f64,
    /// True when every eigenvalue except the rolling one is positive.
    pub stable: bool,
}

impl Stability {
    /// Analyse `K`: the eigenvalue of smallest magnitude is the rolling
    /// direction; the rest decide stability.
    pub fn of(k: &SMatrix<f64, NQ, NQ>) -> Option<Stability> {
        let sym = (k + k.transpose()) * 0.5;
        let asymmetry = (k - k.transpose()).norm() / k.norm().max(f64::MIN_POSITIVE);
        let eig = SymmetricEigen::try_new(sym, 1e-14, 1000)?;
        let mut eigenvalues: [f64; NQ] = core::array::from_fn(|i| eig.eigenvalues[i]);
        eigenvalues.sort_unstable_by(|a, b| a.total_cmp(b));
        let rolling_index =
            (0..NQ).min_by(|&a, &b| eigenvalues[a].abs().total_cmp(&eigenvalues[b].abs()))?;
        let scale = eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let stable = eigenvalues
            .iter()
            .enumerate()
            .all(|(i, &v)| i == rolling_index || v > 1e-9 * scale);
        Some(Stability {
            eigenvalues,
            rolling_index,
            asymmetry,
            stable,
        })
    }
}
