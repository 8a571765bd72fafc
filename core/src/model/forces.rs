//! Applied loads of every force element, and their projection onto the
//! generalized coordinates by virtual work.
//!
//! Each element writes *physical* loads into `Loads` (forces on points,
//! moments on bodies); `Loads::project` turns them into a generalized force
//! vector with the Jacobians of `kinematics`. Evaluating one element alone
//! and evaluating all of them share this one path.

use super::contact::Contact;
use super::kinematics::{dot, Kinematics, V2};
use super::Model;
use crate::coords::{Axle, NQ, THETA_F, X_F, Y_F};
use crate::real::Real;
use crate::state::Input;

/// One force element of docs/model.md, or the velocity-product terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ForceElement {
    /// Weight of the seven bodies.
    Gravity,
    /// Suspension spring, damper and bump/rebound stops (element 1).
    Suspension,
    /// Radial sidewall spring-damper, hub ↔ tire (element 2).
    SidewallRadial,
    /// Torsional sidewall spring-damper, wheel ↔ tire (element 3).
    SidewallTorsional,
    /// Unilateral normal contact (element 4).
    ContactNormal,
    /// Stick/slide longitudinal contact (element 5).
    ContactLongitudinal,
    /// Drive torque and its reaction on the frame (element 6).
    Drive,
    /// Cubic wheel bearing friction (element 7).
    Bearing,
    /// Aerodynamic drag at the frame centre (element 8).
    Drag,
    /// Wing downforce and drag (element 9); zero while the wings are off.
    Wings,
    /// Velocity-product (centrifugal/Coriolis) terms, entered as `−b(q, q̇)`.
    VelocityTerms,
}

impl ForceElement {
    /// Every element; their generalized forces add up to `Q − b`.
    pub const ALL: [ForceElement; 11] = [
        ForceElement::Gravity,
        ForceElement::Suspension,
        ForceElement::SidewallRadial,
        ForceElement::SidewallTorsional,
        ForceElement::ContactNormal,
        ForceElement::ContactLongitudinal,
        ForceElement::Drive,
        ForceElement::Bearing,
        ForceElement::Drag,
        ForceElement::Wings,
        ForceElement::VelocityTerms,
    ];

    /// Stable snake_case name (used as a key in machine-readable output).
    pub const fn name(self) -> &'static str {
        match self {
            ForceElement::Gravity => "gravity",
            ForceElement::Suspension => "suspension",
            ForceElement::SidewallRadial => "sidewall_radial",
            ForceElement::SidewallTorsional => "sidewall_torsional",
            ForceElement::ContactNormal => "contact_normal",
            ForceElement::ContactLongitudinal => "contact_longitudinal",
            ForceElement::Drive => "drive",
            ForceElement::Bearing => "bearing",
            ForceElement::Drag => "drag",
            ForceElement::Wings => "wings",
            ForceElement::VelocityTerms => "velocity_terms",
        }
    }
}

/// Loads on the bodies of one axle.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct AxleLoads {
    /// Force at the hub, also where the tire's horizontal loads go [N].
    pub hub: V2,
    /// Force at the link centre of mass [N].
    pub link_com: V2,
    /// Moment on the link [N·m].
    pub link_moment: Real,
    /// Moment on the wheel [N·m].
    pub wheel_moment: Real,
    /// Moment on the tire belt [N·m].
    pub tire_moment: Real,
    /// Vertical force on the tire belt [N].
    pub tire_vertical: Real,
}

/// Loads on the whole car.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Loads {
    /// Force at the frame centre of mass [N].
    pub frame_force: V2,
    /// Moment on the frame [N·m].
    pub frame_moment: Real,
    pub axles: [AxleLoads; 2],
}

/// Everything an element may read.
pub(crate) struct Context<'a> {
    pub model: &'a Model,
    pub q: &'a [Real; NQ],
    pub qd: &'a [Real; NQ],
    pub input: &'a Input,
    pub kin: &'a Kinematics,
    pub contacts: &'a [Contact; 2],
}

/// Bump/rebound stop moment for compression `psi` [N·m].
#[inline(always)]
pub(crate) fn stop_moment(k_bump: Real, psi_bump: Real, psi: Real) -> Real {
    if psi > psi_bump {
        k_bump * (psi - psi_bump)
    } else if psi < -psi_bump {
        k_bump * (psi + psi_bump)
    } else {
        0.0
    }
}

impl Loads {
    /// Add the loads of `element`.
    #[inline]
    pub fn add(&mut self, element: ForceElement, cx: &Context<'_>) {
        match element {
            ForceElement::Gravity => self.gravity(cx),
            ForceElement::Suspension => self.suspension(cx),
            ForceElement::SidewallRadial => self.sidewall_radial(cx),
            ForceElement::SidewallTorsional => self.sidewall_torsional(cx),
            ForceElement::ContactNormal => self.contact_normal(cx),
            ForceElement::ContactLongitudinal => self.contact_longitudinal(cx),
            ForceElement::Drive => self.drive(cx),
            ForceElement::Bearing => self.bearing(cx),
            ForceElement::Drag => self.drag(cx),
            ForceElement::Wings => self.wings(cx),
            ForceElement::VelocityTerms => self.velocity_terms(cx),
        }
    }

    /// Add the loads of every element (their sum is `Q − b`).
    #[inline(always)]
    pub fn add_all(&mut self, cx: &Context<'_>) {
        self.gravity(cx);
        self.suspension(cx);
        self.sidewall_radial(cx);
        self.sidewall_torsional(cx);
        self.contact_normal(cx);
        self.contact_longitudinal(cx);
        self.drive(cx);
        self.bearing(cx);
        self.drag(cx);
        self.wings(cx);
        self.velocity_terms(cx);
    }

    #[inline(always)]
    fn gravity(&mut self, cx: &Context<'_>) {
        let p = cx.model.params();
        self.frame_force[1] -= p.m_f * p.g;
        for a in &mut self.axles {
            a.link_com[1] -= p.m_l * p.g;
            a.hub[1] -= p.m_w * p.g;
            a.tire_vertical -= p.m_t * p.g;
        }
    }

    #[inline(always)]
    fn suspension(&mut self, cx: &Context<'_>) {
        let p = cx.model.params();
        for axle in Axle::ALL {
            let k = cx.model.axle(axle);
            let kin = cx.kin.axle(axle);
            let moment = k.k_s * (kin.psi + k.psi_pre)
                + k.c_s * kin.psi_dot
                + stop_moment(p.k_bump, p.psi_bump, kin.psi);
            let signed = axle.compression_sign() * moment;
            self.axles[axle.index()].link_moment -= signed;
            self.frame_moment += signed;
        }
    }

    #[inline(always)]
    fn sidewall_radial(&mut self, cx: &Context<'_>) {
        let p = cx.model.params();
        for axle in Axle::ALL {
            let kin = cx.kin.axle(axle);
            let i = axle.tire_height();
            let force = p.k_r * (kin.hub[1] - cx.q[i]) + p.c_r * (kin.hub_vel[1] - cx.qd[i]);
            let a = &mut self.axles[axle.index()];
            a.tire_vertical += force;
            a.hub[1] -= force;
        }
    }

    #[inline(always)]
    fn sidewall_torsional(&mut self, cx: &Context<'_>) {
        let p = cx.model.params();
        for axle in Axle::ALL {
            let (w, t) = (axle.wheel(), axle.tire_angle());
            let moment = p.k_tq * (cx.q[w] - cx.q[t]) + p.c_tq * (cx.qd[w] - cx.qd[t]);
            let a = &mut self.axles[axle.index()];
            a.tire_moment += moment;
            a.wheel_moment -= moment;
        }
    }

    #[inline(always)]
    fn contact_normal(&mut self, cx: &Context<'_>) {
        for (a, c) in self.axles.iter_mut().zip(cx.contacts) {
            a.tire_vertical += c.normal_force;
        }
    }

    #[inline(always)]
    fn contact_longitudinal(&mut self, cx: &Context<'_>) {
        let p = cx.model.params();
        // At the contact point x_t + r0 theta_t: the hub's x plus r0 on the belt.
        for (a, c) in self.axles.iter_mut().zip(cx.contacts) {
            a.hub[0] += c.longitudinal_force;
            a.tire_moment += p.r0 * c.longitudinal_force;
        }
    }

    #[inline(always)]
    fn drive(&mut self, cx: &Context<'_>) {
        for axle in Axle::ALL {
            let torque = cx.input.torque_on(axle);
            self.axles[axle.index()].wheel_moment -= torque;
            self.frame_moment += torque;
        }
    }

    #[inline(always)]
    fn bearing(&mut self, cx: &Context<'_>) {
        let p = cx.model.params();
        for axle in Axle::ALL {
            let omega = cx.qd[axle.wheel()] - cx.kin.axle(axle).beta_dot;
            let tau = p.c_b * omega * omega * omega;
            let a = &mut self.axles[axle.index()];
            a.wheel_moment -= tau;
            a.link_moment += tau;
        }
    }

    #[inline(always)]
    fn drag(&mut self, cx: &Context<'_>) {
        let p = cx.model.params();
        let v = cx.qd[X_F];
        self.frame_force[0] -= p.c_d * v * v.abs();
    }

    #[inline(always)]
    fn wings(&mut self, cx: &Context<'_>) {
        let p = cx.model.params();
        let v = cx.qd[X_F];
        if p.wings {
            let ahead = if v > 0.0 { v } else { 0.0 };
            for (w, c_l, c_d) in [
                ([p.w_f_x, p.w_f_y], p.c_l_f, p.c_d_f),
                ([p.w_r_x, p.w_r_y], p.c_l_r, p.c_d_r),
            ] {
                let arm = cx.kin.frame_vector(w);
                let force = [-c_d * v * v.abs(), -c_l * ahead * ahead];
                self.frame_force[0] += force[0];
                self.frame_force[1] += force[1];
                self.frame_moment += arm[0] * force[1] - arm[1] * force[0];
            }
        }
    }

    #[inline(always)]
    fn velocity_terms(&mut self, cx: &Context<'_>) {
        let p = cx.model.params();
        // −m·(J̇ q̇) of each point: centripetal accelerations of the
        // hinge about the frame centre and of the link about the hinge.
        let w2 = cx.kin.pitch_rate * cx.kin.pitch_rate;
        for axle in Axle::ALL {
            let kin = cx.kin.axle(axle);
            let l = cx.model.axle(axle).length;
            let b2 = kin.beta_dot * kin.beta_dot;
            let acc = |arm: Real| {
                [
                    -w2 * kin.a[0] - b2 * arm * kin.e[0],
                    -w2 * kin.a[1] - b2 * arm * kin.e[1],
                ]
            };
            let (link, hub) = (acc(0.5 * l), acc(l));
            let a = &mut self.axles[axle.index()];
            a.link_com[0] -= p.m_l * link[0];
            a.link_com[1] -= p.m_l * link[1];
            a.hub[0] -= (p.m_w + p.m_t) * hub[0];
            a.hub[1] -= p.m_w * hub[1];
        }
    }

    /// Generalized force of these loads (virtual work).
    #[inline(always)]
    pub fn project(&self, model: &Model, kin: &Kinematics) -> [Real; NQ] {
        let mut out = [0.0; NQ];
        out[THETA_F] = self.frame_moment;
        out[X_F] = self.frame_force[0];
        out[Y_F] = self.frame_force[1];
        for axle in Axle::ALL {
            let a = &self.axles[axle.index()];
            let k = kin.axle(axle);
            let l = model.axle(axle).length;
            let total = [a.hub[0] + a.link_com[0], a.hub[1] + a.link_com[1]];
            out[THETA_F] += dot(k.p, total);
            out[X_F] += total[0];
            out[Y_F] += total[1];
            out[axle.link()] = a.link_moment + l * (dot(k.n, a.hub) + 0.5 * dot(k.n, a.link_com));
            out[axle.wheel()] = a.wheel_moment;
            out[axle.tire_angle()] = a.tire_moment;
            out[axle.tire_height()] = a.tire_vertical;
        }
        out
    }
}
