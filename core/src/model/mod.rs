//! The car model of docs/model.md: a constant `Model` built once from validated
//! `Params`, and pure functions of `(state, input)` on it.
//!
//! The evaluation is staged like MuJoCo's `mj_forward`: position and velocity
//! kinematics (`kinematics`), the tire contacts (`contact`), the applied
//! loads of each force element (`forces`), then the mass matrix and the
//! accelerations (`dynamics`). `energy`, `outputs` and `points` (where the
//! bodies are, for drawings) read the same stages.
//! `Model::forward` is the one sequence of these stages; a caller chooses
//! what it keeps (everything, or only `q̈` and `ṡ` inside an integrator) and
//! how the force and mass stage is computed: the fused hot path (`fused`,
//! what every evaluation uses) or the per-element reference (`forces`, for
//! `element_force`, `evaluate_reference` and the checks between the two).
//!
//! Single precision later: the model code holds no scalar literals beyond
//! `0`, `0.5` and the like; the constants come from `Params` through `Model::new`.

mod contact;
mod dynamics;
mod energy;
mod forces;
mod fused;
mod kinematics;
mod points;

use crate::real::Real;
pub use contact::{Contact, ContactLaw, ContactRegime};
pub use dynamics::{DynamicsError, Evaluation, MassMatrix};
pub(crate) use dynamics::{Gripped, RoadUnder, Sampled};
pub use energy::Energy;
pub use forces::ForceElement;
pub(crate) use kinematics::Kinematics;
pub use points::BodyPoints;

use crate::coords::{Axle, NQ, NS};
use crate::params::{ParamError, Params};

/// Per-axle constants gathered from `Params` once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AxleConstants {
    pub hinge: [Real; 2],
    pub length: Real,
    pub k_s: Real,
    pub c_s: Real,
    pub psi_pre: Real,
}

/// A validated car model. Constant after construction; every evaluation
/// reads it and writes into caller-owned values, so one `Model` can serve
/// many simulations.
#[derive(Clone, Copy, Debug)]
pub struct Model {
    params: Params,
    axles: [AxleConstants; 2],
    /// Constants of the fused hot path.
    pub(crate) fused: fused::FusedConstants,
}

impl Model {
    /// Validate `params` and build the model.
    pub fn new(params: Params) -> Result<Model, ParamError> {
        params.validate()?;
        let axle = |hinge, length, k_s, c_s, psi_pre| AxleConstants {
            hinge,
            length,
            k_s,
            c_s,
            psi_pre,
        };
        Ok(Model {
            params,
            fused: fused::FusedConstants::new(&params),
            axles: [
                axle(
                    [params.h_f_x, params.h_f_y],
                    params.l_f,
                    params.k_s_f,
                    params.c_s_f,
                    params.psi_pre_f,
                ),
                axle(
                    [params.h_r_x, params.h_r_y],
                    params.l_r,
                    params.k_s_r,
                    params.c_s_r,
                    params.psi_pre_r,
                ),
            ],
        })
    }

    /// The parameters the model was built from.
    pub fn params(&self) -> &Params {
        &self.params
    }

    pub(crate) fn axle(&self, axle: Axle) -> &AxleConstants {
        &self.axles[axle.index()]
    }

    /// Anchors that make the tread deflection zero at `q`:
    /// `s_k = x_tk + r0 theta_tk`.
    pub fn relaxed_anchors(&self, q: &[Real; NQ]) -> [Real; NS] {
        let kin = Kinematics::new(self, q, &[0.0; NQ]);
        Axle::ALL.map(|axle| kin.axle(axle).hub[0] + self.params.r0 * q[axle.tire_angle()])
    }
}

impl Model {
    /// Horizontal position `x_tk` [m] and velocity `ẋ_tk` [m/s] of each tire
    /// centre (the hub's), `[front, rear]`: where a road profile is read.
    pub fn tire_x(&self, state: &crate::State) -> ([Real; 2], [Real; 2]) {
        let kin = Kinematics::new(self, &state.q, &state.qd);
        let f = kin.axle(Axle::Front);
        let r = kin.axle(Axle::Rear);
        ([f.hub[0], r.hub[0]], [f.hub_vel[0], r.hub_vel[0]])
    }
}
