//! Total mechanical energy: kinetic, gravity and the potential of every
//! spring (docs/model.md "Inputs and outputs"). Conserved when every damper,
//! friction, drive and drag is off and no tire slides.

use super::contact::Contact;
use super::kinematics::Kinematics;
use super::{Evaluation, Model};
use crate::coords::{Axle, Y_F};
use crate::real::Real;
use crate::state::State;

/// Energy split by kind [J].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Energy {
    /// `½ q̇ᵀ M q̇`.
    pub kinetic: Real,
    /// `Σ m g y` over the seven bodies (ground at y = 0).
    pub gravity: Real,
    /// Suspension springs and stops, sidewalls, contact and tread springs.
    pub elastic: Real,
}

impl Energy {
    /// Kinetic + gravity + elastic [J].
    pub fn total(&self) -> Real {
        self.kinetic + self.gravity + self.elastic
    }
}

impl Model {
    /// Gravity plus elastic potential at `state` with the contacts given [J].
    pub(crate) fn potential(
        &self,
        state: &State,
        kin: &Kinematics,
        contacts: &[Contact; 2],
    ) -> (Real, Real) {
        let p = self.params();
        let q = &state.q;
        let mut gravity = p.m_f * p.g * q[Y_F];
        let mut elastic = 0.0;
        for axle in Axle::ALL {
            let k = kin.axle(axle);
            let c = self.axle(axle);
            let link_com_y = k.hub[1] - 0.5 * c.length * k.e[1];
            gravity +=
                p.g * (p.m_l * link_com_y + p.m_w * k.hub[1] + p.m_t * q[axle.tire_height()]);
            let spring = k.psi + c.psi_pre;
            elastic += 0.5 * c.k_s * spring * spring;
            let beyond = k.psi.abs() - p.psi_bump;
            if beyond > 0.0 {
                elastic += 0.5 * p.k_bump * beyond * beyond;
            }
            let radial = k.hub[1] - q[axle.tire_height()];
            let twist = q[axle.wheel()] - q[axle.tire_angle()];
            elastic += 0.5 * p.k_r * radial * radial + 0.5 * p.k_tq * twist * twist;
            let contact = &contacts[axle.index()];
            if contact.penetration > 0.0 {
                elastic += 0.5 * p.k_c * contact.penetration * contact.penetration;
            }
            elastic += 0.5 * p.k_x * contact.tread_deflection * contact.tread_deflection;
        }
        (gravity, elastic)
    }

    /// Energy of the evaluated state.
    pub fn energy(&self, state: &State, eval: &Evaluation) -> Energy {
        let mv = eval.mass.mul(&state.qd);
        let kinetic = 0.5 * state.qd.iter().zip(&mv).map(|(a, b)| a * b).sum::<Real>();
        let (gravity, elastic) = self.potential(state, &eval.kin, &eval.contacts);
        Energy {
            kinetic,
            gravity,
            elastic,
        }
    }
}
