//! Tire–road contact: unilateral normal spring-damper and the stick/slide
//! tread with its anchor state (docs/model.md §4.4 and §4.5).

use super::kinematics::AxleKinematics;
use crate::params::Params;
use crate::real::Real;

/// How the contact law is applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ContactLaw {
    /// docs/model.md as written: the tire may lift off and slide.
    #[default]
    Unilateral,
    /// Contact held closed and sticking: `F_n = k_c p + c_c ṗ` of any sign,
    /// `F_x = F*`, anchors held. Smooth; used for the equilibrium search and
    /// the linearization.
    ClosedSticking,
}

/// What a tire is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ContactRegime {
    /// Off the ground (`F_n = 0`): the tread relaxes.
    #[default]
    Airborne,
    /// On the ground within the friction limit: the anchor is held.
    Sticking,
    /// On the friction limit: the anchor slides.
    Sliding,
}

/// The state of one tire contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Contact {
    /// Penetration `p = r0 − (y_t − eta)` [m].
    pub penetration: Real,
    /// Penetration rate `ṗ` [m/s].
    pub penetration_rate: Real,
    /// Normal force on the tire, up [N].
    pub normal_force: Real,
    /// Tread deflection `e = x_t + r0 theta_t − s` [m].
    pub tread_deflection: Real,
    /// Contact-point material velocity `v_c = ẋ_t + r0 θ̇_t` [m/s] (0 when rolling).
    pub slip_velocity: Real,
    /// Longitudinal force on the tire at the contact point, +x [N].
    pub longitudinal_force: Real,
    /// Anchor rate `ṡ` [m/s].
    pub anchor_rate: Real,
    /// Airborne, sticking or sliding.
    pub regime: ContactRegime,
}

impl Contact {
    /// Evaluate the contact of the tire with height `y_t`, rate `y_t_dot`,
    /// belt angle `theta_t`, rate `theta_t_dot` and anchor `s` over a road at
    /// `eta` moving at `eta_dot` with friction coefficient `mu`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(crate) fn new(
        p: &Params,
        law: ContactLaw,
        kin: &AxleKinematics,
        y_t: Real,
        y_t_dot: Real,
        theta_t: Real,
        theta_t_dot: Real,
        s: Real,
        eta: Real,
        eta_dot: Real,
        mu: Real,
    ) -> Contact {
        let penetration = p.r0 - (y_t - eta);
        let penetration_rate = -(y_t_dot - eta_dot);
        let tread_deflection = kin.hub[0] + p.r0 * theta_t - s;
        let slip_velocity = kin.hub_vel[0] + p.r0 * theta_t_dot;
        let trial = -(p.k_x * tread_deflection + p.c_x * slip_velocity);
        let elastic = p.k_c * penetration + p.c_c * penetration_rate;
        let mut c = Contact {
            penetration,
            penetration_rate,
            tread_deflection,
            slip_velocity,
            ..Contact::default()
        };
        match law {
            ContactLaw::ClosedSticking => {
                c.normal_force = elastic;
                c.longitudinal_force = trial;
                c.regime = ContactRegime::Sticking;
            }
            ContactLaw::Unilateral => {
                c.normal_force = if penetration > 0.0 {
                    if elastic > 0.0 {
                        elastic
                    } else {
                        0.0
                    }
                } else {
                    0.0
                };
                if c.normal_force <= 0.0 {
                    c.anchor_rate = slip_velocity + (p.k_x / p.c_x) * tread_deflection;
                } else if trial.abs() <= mu * c.normal_force {
                    c.longitudinal_force = trial;
                    c.regime = ContactRegime::Sticking;
                } else {
                    c.longitudinal_force = (mu * c.normal_force).copysign(trial);
                    c.anchor_rate =
                        slip_velocity + (p.k_x * tread_deflection + c.longitudinal_force) / p.c_x;
                    c.regime = ContactRegime::Sliding;
                }
            }
        }
        c
    }

    /// True when the tire slides on the road.
    pub fn is_sliding(&self) -> bool {
        self.regime == ContactRegime::Sliding
    }
}
