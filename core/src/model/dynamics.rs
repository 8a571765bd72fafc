//! Mass matrix and accelerations: `M(q) q̈ = Q − b`, plus the anchor rates.
//!
//! `M` has a dense 5×5 block on `(theta_f, x_f, y_f, beta_R, beta_F)` and a
//! constant diagonal on the six wheel/tire coordinates (`J_w, J_w, J_t, J_t,
//! m_t, m_t`), so the solve is six divisions and one 5×5 Cholesky.
//!
//! `Model::forward` runs the stages once for every kind of evaluation; see
//! the `model` module for its variants.

use super::contact::{Contact, ContactLaw};
use super::forces::{Context, ForceElement, Loads};
use super::kinematics::{dot, Kinematics};
use super::Model;
use crate::coords::{Axle, BETA_F, BETA_R, NQ, NS, THETA_F, THETA_WF, X_F, Y_F};
use crate::grip::{GripSource, Nominal};
use crate::real::Real;
use crate::road::RoadSource;
use crate::state::{Input, State};
use core::fmt;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Coordinates of the dense block, in block order.
pub(crate) const DENSE: [usize; 5] = [THETA_F, X_F, Y_F, BETA_R, BETA_F];
/// Position of an axle's link angle inside the dense block.
pub(crate) const fn dense_link(axle: Axle) -> usize {
    match axle {
        Axle::Front => 4,
        Axle::Rear => 3,
    }
}

/// The mass matrix `M(q)` in its block form.
#[derive(Clone, Copy, Debug, Default)]
pub struct MassMatrix {
    /// Block on `(theta_f, x_f, y_f, beta_R, beta_F)`.
    pub dense: SMatrix<Real, 5, 5>,
    /// Diagonal on coordinates 3..9 (`theta_wF` … `y_tR`).
    pub diagonal: [Real; 6],
}

impl MassMatrix {
    pub(crate) fn new(model: &Model, kin: &Kinematics) -> MassMatrix {
        let p = model.params();
        let mut m = SMatrix::<Real, 5, 5>::zeros();
        m[(0, 0)] = p.j_f;
        m[(1, 1)] = p.m_f;
        m[(2, 2)] = p.m_f;
        let (ml, mw, mt) = (p.m_l, p.m_w, p.m_t);
        for axle in Axle::ALL {
            let k = kin.axle(axle);
            let l = model.axle(axle).length;
            let b = dense_link(axle);
            // first moment of link + wheel about the hinge, per unit length
            let mh = 0.5 * ml + mw;
            m[(0, 0)] += (ml + mw) * dot(k.p, k.p) + mt * k.p[0] * k.p[0];
            m[(0, 1)] += (ml + mw + mt) * k.p[0];
            m[(0, 2)] += (ml + mw) * k.p[1];
            m[(1, 1)] += ml + mw + mt;
            m[(2, 2)] += ml + mw;
            m[(0, b)] = l * (mh * dot(k.p, k.n) + mt * k.p[0] * k.n[0]);
            m[(1, b)] = l * (mh + mt) * k.n[0];
            m[(2, b)] = l * mh * k.n[1];
            m[(b, b)] = p.j_l + l * l * (0.25 * ml + mw + mt * k.n[0] * k.n[0]);
        }
        for i in 0..5 {
            for j in 0..i {
                m[(i, j)] = m[(j, i)];
            }
        }
        MassMatrix {
            dense: m,
            diagonal: [p.j_w, p.j_w, p.j_t, p.j_t, p.m_t, p.m_t],
        }
    }

    /// The full 11×11 matrix.
    pub fn full(&self) -> SMatrix<Real, NQ, NQ> {
        let mut m = SMatrix::<Real, NQ, NQ>::zeros();
        for (i, &gi) in DENSE.iter().enumerate() {
            for (j, &gj) in DENSE.iter().enumerate() {
                m[(gi, gj)] = self.dense[(i, j)];
            }
        }
        for (i, d) in self.diagonal.iter().enumerate() {
            m[(THETA_WF + i, THETA_WF + i)] = *d;
        }
        m
    }

    /// Solve `M x = rhs`. `None` if `M` is not positive definite.
    ///
    /// The link angles couple only to `(theta_f, x_f, y_f)`, so the dense
    /// block `[[A, B], [Bᵀ, D]]` has a diagonal `D`: eliminate the links
    /// (Schur complement `A − B D⁻¹ Bᵀ`, 3×3 Cholesky), then back-substitute.
    #[inline]
    pub fn solve(&self, rhs: &[Real; NQ]) -> Option<[Real; NQ]> {
        let m = &self.dense;
        let d = [m[(3, 3)], m[(4, 4)]];
        if !(d[0] > 0.0 && d[1] > 0.0) {
            return None;
        }
        let r2 = [rhs[DENSE[3]], rhs[DENSE[4]]];
        let mut schur = Matrix3::zeros();
        let mut r1 = Vector3::zeros();
        for i in 0..3 {
            r1[i] = rhs[DENSE[i]] - m[(i, 3)] * r2[0] / d[0] - m[(i, 4)] * r2[1] / d[1];
            for j in 0..3 {
                schur[(i, j)] =
                    m[(i, j)] - m[(i, 3)] * m[(j, 3)] / d[0] - m[(i, 4)] * m[(j, 4)] / d[1];
            }
        }
        let x1 = schur.cholesky()?.solve(&r1);
        let mut x = [0.0; NQ];
        for i in 0..3 {
            x[DENSE[i]] = x1[i];
        }
        for k in 0..2 {
            let coupling = m[(0, 3 + k)] * x1[0] + m[(1, 3 + k)] * x1[1] + m[(2, 3 + k)] * x1[2];
            x[DENSE[3 + k]] = (r2[k] - coupling) / d[k];
        }
        for (i, d) in self.diagonal.iter().enumerate() {
            x[THETA_WF + i] = rhs[THETA_WF + i] / d;
        }
        Some(x)
    }

    /// `M v`.
    pub fn mul(&self, v: &[Real; NQ]) -> [Real; NQ] {
        let block = SVector::<Real, 5>::from_fn(|i, _| v[DENSE[i]]);
        let mb = self.dense * block;
        let mut out = [0.0; NQ];
        for (i, &gi) in DENSE.iter().enumerate() {
            out[gi] = mb[i];
        }
        for (i, d) in self.diagonal.iter().enumerate() {
            out[THETA_WF + i] = v[THETA_WF + i] * d;
        }
        out
    }
}

/// Why the accelerations could not be computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DynamicsError {
    /// The mass matrix lost positive definiteness (only with absurd states).
    SingularMassMatrix,
    /// The implicit integrator's linear system `I − h J` is singular.
    SingularSystem,
    /// An acceleration or anchor rate came out non-finite; the index is in
    /// `(q̈, ṡ)` order.
    NonFinite(usize),
}

impl fmt::Display for DynamicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DynamicsError::SingularMassMatrix => {
                f.write_str("mass matrix is not positive definite")
            }
            DynamicsError::SingularSystem => f.write_str("implicit step: I - h*J is singular"),
            DynamicsError::NonFinite(i) => write!(f, "derivative {i} of (qdd, sdot) is not finite"),
        }
    }
}

impl core::error::Error for DynamicsError {}

/// Every stage of one model evaluation at `(state, input)`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Evaluation {
    pub(crate) kin: Kinematics,
    /// Tire contacts `[front, rear]`.
    pub contacts: [Contact; 2],
    /// Mass matrix.
    pub mass: MassMatrix,
    /// `Q − b`: every applied generalized force minus the velocity terms.
    pub net_force: [Real; NQ],
    /// Accelerations `q̈`.
    pub qdd: [Real; NQ],
    /// Anchor rates `ṡ` [m/s].
    pub sdot: [Real; NS],
}

impl Model {
    /// The tire contacts at `state` over the road `road`.
    #[inline(always)]
    pub(crate) fn contacts<R: RoadUnder + ?Sized>(
        &self,
        kin: &Kinematics,
        state: &State,
        road: &R,
        law: ContactLaw,
    ) -> [Contact; 2] {
        [
            self.contact(Axle::Front, kin, state, road, law),
            self.contact(Axle::Rear, kin, state, road, law),
        ]
    }

    #[inline(always)]
    fn contact<R: RoadUnder + ?Sized>(
        &self,
        axle: Axle,
        kin: &Kinematics,
        state: &State,
        road: &R,
        law: ContactLaw,
    ) -> Contact {
        let (i, t, k) = (axle.tire_height(), axle.tire_angle(), axle.index());
        let kk = kin.axle(axle);
        let (eta, eta_dot) = road.under(axle, kk.hub[0], kk.hub_vel[0]);
        let mu = road.mu(kk.hub[0], self.params().mu);
        Contact::new(
            self.params(),
            law,
            kk,
            state.q[i],
            state.qd[i],
            state.q[t],
            state.qd[t],
            state.s[k],
            eta,
            eta_dot,
            mu,
        )
    }

    /// Generalized force of one element at `(state, input)` [N or N·m per coordinate].
    pub fn element_force(
        &self,
        element: ForceElement,
        state: &State,
        input: &Input,
        law: ContactLaw,
    ) -> [Real; NQ] {
        let kin = Kinematics::new(self, &state.q, &state.qd);
        let contacts = self.contacts(&kin, state, input, law);
        let cx = Context {
            model: self,
            q: &state.q,
            qd: &state.qd,
            input,
            kin: &kin,
            contacts: &contacts,
        };
        let mut loads = Loads::default();
        loads.add(element, &cx);
        loads.project(self, &kin)
    }

    /// The mass matrix at `q`.
    pub fn mass_matrix(&self, q: &[Real; NQ]) -> MassMatrix {
        MassMatrix::new(self, &Kinematics::new(self, q, &[0.0; NQ]))
    }

    /// Evaluate the model: kinematics, contacts, forces, `M`, `q̈` and `ṡ`.
    pub fn evaluate(
        &self,
        state: &State,
        input: &Input,
        law: ContactLaw,
    ) -> Result<Evaluation, DynamicsError> {
        let mut eval = Evaluation::default();
        self.evaluate_into(state, input, law, &mut eval)?;
        Ok(eval)
    }

    /// As `evaluate`, writing into caller-owned `out` (no large return copy).
    /// On error `out` holds partial results.
    #[inline]
    pub fn evaluate_into(
        &self,
        state: &State,
        input: &Input,
        law: ContactLaw,
        out: &mut Evaluation,
    ) -> Result<(), DynamicsError> {
        // The car's μ, through the type the simulator's plain step commits
        // with, so that both share one copy of the evaluation.
        let road = Gripped {
            road: input,
            grip: &Nominal,
        };
        self.evaluate_on(state, input, &road, law, out)
    }

    /// As `evaluate_into`, with the road (and grip) under the tires from `road`.
    #[inline]
    pub(crate) fn evaluate_on<R: RoadUnder + ?Sized>(
        &self,
        state: &State,
        input: &Input,
        road: &R,
        law: ContactLaw,
        out: &mut Evaluation,
    ) -> Result<(), DynamicsError> {
        self.forward(Path::Fused, state, input, road, law, out)
    }

    /// The same evaluation through the readable reference path: each force
    /// element's physical loads projected by virtual work (as
    /// [`Model::element_force`]), `M` assembled body by body and solved with
    /// a Cholesky factorization. Agrees with [`Model::evaluate`] to rounding
    /// (~1e-12 relative); for checks and inspection, not for stepping.
    pub fn evaluate_reference(
        &self,
        state: &State,
        input: &Input,
        law: ContactLaw,
    ) -> Result<Evaluation, DynamicsError> {
        let mut eval = Evaluation::default();
        self.forward(Path::Reference, state, input, input, law, &mut eval)?;
        Ok(eval)
    }

    /// Only `(q̈, ṡ)`: the integrators' inner evaluation, with the torques
    /// of `input` and the road from `road`.
    #[inline(always)]
    pub(crate) fn derivatives<R: RoadUnder + ?Sized>(
        &self,
        state: &State,
        input: &Input,
        road: &R,
    ) -> Result<([Real; NQ], [Real; NS]), DynamicsError> {
        let mut rates = Rates::default();
        let law = ContactLaw::Unilateral;
        self.forward(Path::Fused, state, input, road, law, &mut rates)?;
        Ok((rates.qdd, rates.sdot))
    }

    /// The forward pipeline, the one sequence of stages behind every
    /// evaluation (MuJoCo's `mj_forwardSkip`): kinematics → contacts →
    /// generalized force and mass matrix (by `path`) → `q̈`, `ṡ` → finiteness.
    /// `sink` decides what is kept: an [`Evaluation`] keeps every stage, the
    /// integrators' [`Rates`] only `(q̈, ṡ)`, and the stages they skip are
    /// neither stored nor (for `M`) converted.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn forward<S: Sink, R: RoadUnder + ?Sized>(
        &self,
        path: Path,
        state: &State,
        input: &Input,
        road: &R,
        law: ContactLaw,
        sink: &mut S,
    ) -> Result<(), DynamicsError> {
        let kin = Kinematics::new(self, &state.q, &state.qd);
        let contacts = self.contacts(&kin, state, road, law);
        let qdd = match path {
            Path::Fused => {
                let (net_force, block) =
                    super::fused::force_and_mass(self, state, input, &kin, &contacts);
                if S::KEEP_STAGES {
                    let mass = block.mass_matrix(self.params());
                    sink.stages(&kin, &contacts, &mass, &net_force);
                }
                block.solve(self, &net_force)
            }
            Path::Reference => {
                let net_force = self.net_force_by_elements(state, input, &kin, &contacts);
                let mass = MassMatrix::new(self, &kin);
                if S::KEEP_STAGES {
                    sink.stages(&kin, &contacts, &mass, &net_force);
                }
                mass.solve(&net_force)
            }
        }
        .ok_or(DynamicsError::SingularMassMatrix)?;
        let sdot = [contacts[0].anchor_rate, contacts[1].anchor_rate];
        sink.rates(&qdd, &sdot);
        check_finite(&qdd, &sdot)
    }

    /// `Q − b` as the sum of every element's projected loads.
    #[inline(always)]
    fn net_force_by_elements(
        &self,
        state: &State,
        input: &Input,
        kin: &Kinematics,
        contacts: &[Contact; 2],
    ) -> [Real; NQ] {
        let cx = Context {
            model: self,
            q: &state.q,
            qd: &state.qd,
            input,
            kin,
            contacts,
        };
        let mut loads = Loads::default();
        loads.add_all(&cx);
        loads.project(self, kin)
    }
}

/// Where the contacts stage of [`Model::forward`] reads the road under a
/// tire: `(eta, η̇)` [m, m/s] for the tire of `axle` whose contact is at
/// `x` [m] moving at `x_dot` [m/s] (see the `road` module), and the
/// friction coefficient `μ` [1] there (see the `grip` module); by default
/// the car's, `nominal`.
pub(crate) trait RoadUnder {
    fn under(&self, axle: Axle, x: Real, x_dot: Real) -> (Real, Real);
    #[inline(always)]
    fn mu(&self, _x: Real, nominal: Real) -> Real {
        nominal
    }
}

/// A road with the grip of `grip` instead of the car's `μ`.
pub(crate) struct Gripped<'a, R: ?Sized, G: ?Sized> {
    pub road: &'a R,
    pub grip: &'a G,
}

impl<R: RoadUnder + ?Sized, G: GripSource + ?Sized> RoadUnder for Gripped<'_, R, G> {
    #[inline(always)]
    fn under(&self, axle: Axle, x: Real, x_dot: Real) -> (Real, Real) {
        self.road.under(axle, x, x_dot)
    }
    #[inline(always)]
    fn mu(&self, x: Real, nominal: Real) -> Real {
        self.grip.mu(x, nominal)
    }
}

/// Client-given road: the input's values, held whatever the state.
impl RoadUnder for Input {
    #[inline(always)]
    fn under(&self, axle: Axle, _x: Real, _x_dot: Real) -> (Real, Real) {
        let k = axle.index();
        (self.road_height[k], self.road_rate[k])
    }
}

/// A road profile sampled at the contact: `η = eta(x)`, `η̇ = eta'(x) ẋ`.
pub(crate) struct Sampled<'a, R: ?Sized>(pub &'a R);

impl<R: RoadSource + ?Sized> RoadUnder for Sampled<'_, R> {
    #[inline(always)]
    fn under(&self, _axle: Axle, x: Real, x_dot: Real) -> (Real, Real) {
        let (height, slope) = self.0.sample(x);
        (height, slope * x_dot)
    }
}

/// How the force and mass stage of [`Model::forward`] is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Path {
    /// Fused generalized forces, precomputed constants, structured solve
    /// (`fused`): the hot path.
    Fused,
    /// Per-element loads and the virtual-work projection (`forces`).
    Reference,
}

/// What a pass of [`Model::forward`] keeps.
pub(crate) trait Sink {
    /// Whether kinematics, contacts, `M` and `Q − b` are kept.
    const KEEP_STAGES: bool;
    /// The stages before the accelerations (called only if `KEEP_STAGES`).
    fn stages(
        &mut self,
        kin: &Kinematics,
        contacts: &[Contact; 2],
        mass: &MassMatrix,
        net_force: &[Real; NQ],
    );
    /// `q̈` and `ṡ` (before the finiteness check).
    fn rates(&mut self, qdd: &[Real; NQ], sdot: &[Real; NS]);
}

impl Sink for Evaluation {
    const KEEP_STAGES: bool = true;
    #[inline(always)]
    fn stages(
        &mut self,
        kin: &Kinematics,
        contacts: &[Contact; 2],
        mass: &MassMatrix,
        net_force: &[Real; NQ],
    ) {
        self.kin = *kin;
        self.contacts = *contacts;
        self.mass = *mass;
        self.net_force = *net_force;
    }
    #[inline(always)]
    fn rates(&mut self, qdd: &[Real; NQ], sdot: &[Real; NS]) {
        self.qdd = *qdd;
        self.sdot = *sdot;
    }
}

/// Only the rates `(q̈, ṡ)`: what an integrator stage needs.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Rates {
    pub qdd: [Real; NQ],
    pub sdot: [Real; NS],
}

impl Sink for Rates {
    const KEEP_STAGES: bool = false;
    #[inline(always)]
    fn stages(&mut self, _: &Kinematics, _: &[Contact; 2], _: &MassMatrix, _: &[Real; NQ]) {}
    #[inline(always)]
    fn rates(&mut self, qdd: &[Real; NQ], sdot: &[Real; NS]) {
        self.qdd = *qdd;
        self.sdot = *sdot;
    }
}

/// `Ok` if every entry is finite, else the index of the first one that is
/// not. One branch in the common case (the tests are combined without
/// short-circuit).
#[inline(always)]
fn check_finite(qdd: &[Real; NQ], sdot: &[Real; NS]) -> Result<(), DynamicsError> {
    if crate::state::all_finite(qdd) & crate::state::all_finite(sdot) {
        return Ok(());
    }
    first_non_finite(qdd, sdot)
}

#[cold]
#[inline(never)]
fn first_non_finite(qdd: &[Real; NQ], sdot: &[Real; NS]) -> Result<(), DynamicsError> {
    for (i, v) in qdd.iter().chain(sdot).enumerate() {
        if !v.is_finite() {
            return Err(DynamicsError::NonFinite(i));
        }
    }
    Ok(())
}
