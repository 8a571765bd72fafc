//! Position and velocity kinematics: hinge, link and hub points of each axle.
//!
//! With `a = R(theta_f) h` (frame centre → hinge) and `e` the link
//! direction, the hub is `W = r_f + a + l e` and the link centre
//! `r_f + a + (l/2) e`. Their Jacobians have columns `perp(a)` for
//! `theta_f`, the identity for `(x_f, y_f)` and `l·perp(e)` (or `l/2`)
//! for `beta`, where `perp(v) = (−v.y, v.x)`.

use super::Model;
use crate::coords::{Axle, NQ, THETA_F, X_F, Y_F};
use crate::real::Real;

/// 2-vector helpers on plain arrays (the hot path stays free of generic code).
pub(crate) type V2 = [Real; 2];

#[inline(always)]
pub(crate) fn perp(v: V2) -> V2 {
    [-v[1], v[0]]
}
#[inline(always)]
pub(crate) fn dot(a: V2, b: V2) -> Real {
    a[0] * b[0] + a[1] * b[1]
}

/// Kinematics of one axle.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct AxleKinematics {
    /// Frame centre of mass → hinge, inertial axes [m].
    pub a: V2,
    /// `perp(a)`: hinge velocity per unit pitch rate [m/rad].
    pub p: V2,
    /// Link direction (unit).
    pub e: V2,
    /// `perp(e)`.
    pub n: V2,
    /// Hub (wheel centre) position [m].
    pub hub: V2,
    /// Hub velocity [m/s].
    pub hub_vel: V2,
    /// Link angular rate [rad/s].
    pub beta_dot: Real,
    /// Suspension compression angle `psi` [rad] (positive = bump).
    pub psi: Real,
    /// Compression rate [rad/s].
    pub psi_dot: Real,
}

/// Kinematics of the whole car at one `(q, q̇)`.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Kinematics {
    pub pitch_sin: Real,
    pub pitch_cos: Real,
    pub pitch_rate: Real,
    pub axles: [AxleKinematics; 2],
}

impl Kinematics {
    #[inline(always)]
    pub fn new(model: &Model, q: &[Real; NQ], qd: &[Real; NQ]) -> Kinematics {
        let (s, c) = crate::real::sincos(q[THETA_F]);
        Kinematics {
            pitch_sin: s,
            pitch_cos: c,
            pitch_rate: qd[THETA_F],
            axles: [
                axle(model, Axle::Front, s, c, q, qd),
                axle(model, Axle::Rear, s, c, q, qd),
            ],
        }
    }

    #[inline(always)]
    pub fn axle(&self, axle: Axle) -> &AxleKinematics {
        &self.axles[axle.index()]
    }

    /// Hub (tire contact) x [m] and x-velocity [m/s] of each axle, `[front, rear]`.
    #[inline]
    pub fn hub_x(&self) -> ([Real; 2], [Real; 2]) {
        let [f, r] = &self.axles;
        ([f.hub[0], r.hub[0]], [f.hub_vel[0], r.hub_vel[0]])
    }

    /// A point fixed in the frame at `w` (frame coordinates), relative to
    /// the frame centre, in inertial axes: `R(theta_f) w`.
    #[inline(always)]
    pub fn frame_vector(&self, w: V2) -> V2 {
        let (s, c) = (self.pitch_sin, self.pitch_cos);
        [c * w[0] - s * w[1], s * w[0] + c * w[1]]
    }
}

/// Kinematics of one axle at pitch `(sin, cos)`.
#[inline(always)]
fn axle(
    model: &Model,
    axle: Axle,
    s: Real,
    c: Real,
    q: &[Real; NQ],
    qd: &[Real; NQ],
) -> AxleKinematics {
    let k = model.axle(axle);
    let h = k.hinge;
    let a = [c * h[0] - s * h[1], s * h[0] + c * h[1]];
    let p = perp(a);
    let beta = q[axle.link()];
    let beta_dot = qd[axle.link()];
    let theta_dot = qd[THETA_F];
    // sincos of the small angle from the link's neutral direction (0 or π):
    // no argument reduction for beta_R ≈ π, and sin/cos(β) = ±sin/cos(β − β0).
    let (sb, cb) = match axle {
        Axle::Front => crate::real::sincos(beta),
        Axle::Rear => {
            let (s, c) = crate::real::sincos(beta - crate::real::consts::PI);
            (-s, -c)
        }
    };
    let e = [cb, sb];
    let n = [-sb, cb];
    let l = k.length;
    let sign = axle.compression_sign();
    AxleKinematics {
        a,
        p,
        e,
        n,
        hub: [q[X_F] + a[0] + l * e[0], q[Y_F] + a[1] + l * e[1]],
        hub_vel: [
            qd[X_F] + theta_dot * p[0] + beta_dot * l * n[0],
            qd[Y_F] + theta_dot * p[1] + beta_dot * l * n[1],
        ],
        beta_dot,
        psi: sign * (beta - q[THETA_F] - axle.link_neutral()),
        psi_dot: sign * (beta_dot - theta_dot),
    }
}
