//! The integrators' hot path: generalized forces written directly from the
//! kinematics (the Jacobian products of `forces::Loads::project` fused into
//! each force law), the mass-matrix entries from precomputed constants, and
//! the structured solve, as a code generator would emit them.
//!
//! `forces` stays the readable reference (one element at a time, physical
//! loads projected by virtual work); `core/tests/hot_path.rs` checks that
//! both agree to ~1e-12 at random states, tires lifted or sliding and
//! suspensions beyond their stops included. Rounding differs from the
//! reference only in the order of additions and in identities such as
//! `|R(theta) h|² = |h|²`.
//!
//! Every constant is derived from `Params` in `FusedConstants::new`; the code
//! holds no numeric literal but `0`, so a single-precision build needs only a
//! different scalar type (`f64` → a type alias) here and in `kinematics`.

use super::contact::Contact;
use super::forces::stop_moment;
use super::kinematics::Kinematics;
use super::Model;
use crate::coords::{Axle, NQ, THETA_F, THETA_WF, X_F, Y_F};
use crate::params::Params;
use crate::real::Real;
use crate::state::{Input, State};

/// Per-axle constants of the fused equations [SI].
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct AxleFused {
    /// Link length `l` [m].
    l: Real,
    /// Mass moving with the hub horizontally: link, wheel and tire [kg].
    mass_x: Real,
    /// Mass moving with the hub vertically: link and wheel [kg].
    mass_y: Real,
    /// First moment about the hinge of what moves with the link along x,
    /// `l (m_l/2 + m_w + m_t)` [kg·m].
    moment_x: Real,
    /// Same along y, `l (m_l/2 + m_w)` [kg·m].
    moment_y: Real,
    /// `m_t l` [kg·m] and `m_t l²` [kg·m²]: the tire follows the hub only in x.
    tire_l: Real,
    tire_l2: Real,
    /// Link inertia about the hinge without the tire, `J_l + l² (m_l/4 + m_w)` [kg·m²].
    link_inertia: Real,
    /// Weight of link and wheel, `(m_l + m_w) g` [N].
    weight_y: Real,
}

/// Constants of the hot path, derived once in `Model::new`.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct FusedConstants {
    axles: [AxleFused; 2],
    /// Constant part of `M[theta_f, theta_f]`: `J_f + Σ (m_l + m_w) |h_k|²` [kg·m²].
    pitch_inertia: Real,
    /// `M[x_f, x_f]`, `M[y_f, y_f]` (constant) [kg].
    mass_x: Real,
    mass_y: Real,
    /// Frame weight `m_f g` [N].
    frame_weight: Real,
    /// Tire weight `m_t g` [N].
    tire_weight: Real,
    /// Reciprocal of the constant diagonal of `M` on `theta_wF … y_tR`.
    inv_diagonal: [Real; 6],
}

impl FusedConstants {
    pub(crate) fn new(p: &Params) -> FusedConstants {
        let half = 0.5;
        let axle = |l: Real| AxleFused {
            l,
            mass_x: p.m_l + p.m_w + p.m_t,
            mass_y: p.m_l + p.m_w,
            moment_x: l * (half * p.m_l + p.m_w + p.m_t),
            moment_y: l * (half * p.m_l + p.m_w),
            tire_l: p.m_t * l,
            tire_l2: p.m_t * l * l,
            link_inertia: p.j_l + l * l * (half * half * p.m_l + p.m_w),
            weight_y: (p.m_l + p.m_w) * p.g,
        };
        let front = axle(p.l_f);
        let rear = axle(p.l_r);
        let h2 = |x: Real, y: Real| x * x + y * y;
        FusedConstants {
            axles: [front, rear],
            pitch_inertia: p.j_f + (p.m_l + p.m_w) * (h2(p.h_f_x, p.h_f_y) + h2(p.h_r_x, p.h_r_y)),
            mass_x: p.m_f + front.mass_x + rear.mass_x,
            mass_y: p.m_f + front.mass_y + rear.mass_y,
            frame_weight: p.m_f * p.g,
            tire_weight: p.m_t * p.g,
            inv_diagonal: [p.j_w, p.j_w, p.j_t, p.j_t, p.m_t, p.m_t].map(|d| 1.0 / d),
        }
    }
}

/// The mass matrix in its structure: `[[A, B], [Bᵀ, D]]` on
/// `(theta_f, x_f, y_f | link F, link R)` with `D` diagonal, plus the
/// constant diagonal of the wheel and tire coordinates.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct MassBlock {
    /// Upper triangle of `A`: `a00, a01, a02, a11, a12, a22`.
    pub a: [Real; 6],
    /// Coupling column of each link `[front, rear]` to `(theta_f, x_f, y_f)`.
    pub b: [[Real; 3]; 2],
    /// Link diagonal `[front, rear]`.
    pub d: [Real; 2],
}

impl MassBlock {
    /// Solve `M x = rhs`: eliminate the two links (Schur complement),
    /// invert the remaining 3×3 by its adjugate, back-substitute; the
    /// constant diagonal by its reciprocals. `None` unless `M` is positive
    /// definite.
    #[inline(always)]
    pub fn solve(&self, model: &Model, rhs: &[Real; NQ]) -> Option<[Real; NQ]> {
        let c = &model.fused;
        let (a, b, d) = (&self.a, &self.b, &self.d);
        let inv_d = [1.0 / d[0], 1.0 / d[1]];
        let r_link = [rhs[Axle::Front.link()], rhs[Axle::Rear.link()]];
        // Schur complement S = A − Σ b bᵀ / d and the reduced right-hand side.
        let mut s = *a;
        let mut y = [rhs[THETA_F], rhs[X_F], rhs[Y_F]];
        for k in 0..2 {
            let (bk, w) = (&b[k], inv_d[k]);
            let wb = [bk[0] * w, bk[1] * w, bk[2] * w];
            s[0] -= wb[0] * bk[0];
            s[1] -= wb[0] * bk[1];
            s[2] -= wb[0] * bk[2];
            s[3] -= wb[1] * bk[1];
            s[4] -= wb[1] * bk[2];
            s[5] -= wb[2] * bk[2];
            y[0] -= wb[0] * r_link[k];
            y[1] -= wb[1] * r_link[k];
            y[2] -= wb[2] * r_link[k];
        }
        // S⁻¹ = adj(S) / det(S): one division on the critical path of an
        // integrator stage, where an LDLᵀ would chain three.
        let c00 = s[3] * s[5] - s[4] * s[4];
        let c01 = s[2] * s[4] - s[1] * s[5];
        let c02 = s[1] * s[4] - s[2] * s[3];
        let c11 = s[0] * s[5] - s[2] * s[2];
        let c12 = s[1] * s[2] - s[0] * s[4];
        let c22 = s[0] * s[3] - s[1] * s[1];
        let det = s[0] * c00 + s[1] * c01 + s[2] * c02;
        // Positive definite iff the leading minors s00, c22, det are > 0
        // (Sylvester; NaN fails too), and so are the link diagonals.
        let positive = d[0] > 0.0 && d[1] > 0.0 && s[0] > 0.0 && c22 > 0.0 && det > 0.0;
        if !positive {
            return None;
        }
        let inv_det = 1.0 / det;
        let x0 = (c00 * y[0] + c01 * y[1] + c02 * y[2]) * inv_det;
        let x1 = (c01 * y[0] + c11 * y[1] + c12 * y[2]) * inv_det;
        let x2 = (c02 * y[0] + c12 * y[1] + c22 * y[2]) * inv_det;
        let mut x = [0.0; NQ];
        x[THETA_F] = x0;
        x[X_F] = x1;
        x[Y_F] = x2;
        for axle in Axle::ALL {
            let (k, bk) = (axle.index(), &b[axle.index()]);
            x[axle.link()] = (r_link[k] - (bk[0] * x0 + bk[1] * x1 + bk[2] * x2)) * inv_d[k];
        }
        for (i, w) in c.inv_diagonal.iter().enumerate() {
            x[THETA_WF + i] = rhs[THETA_WF + i] * w;
        }
        Some(x)
    }

    /// The same matrix as `MassMatrix` (for `Evaluation`).
    #[inline(always)]
    pub fn mass_matrix(&self, p: &Params) -> super::MassMatrix {
        let mut m = nalgebra::SMatrix::<Real, 5, 5>::zeros();
        let a = &self.a;
        let upper = [
            (0, 0, a[0]),
            (0, 1, a[1]),
            (0, 2, a[2]),
            (1, 1, a[3]),
            (1, 2, a[4]),
            (2, 2, a[5]),
        ];
        for (i, j, v) in upper {
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
        for axle in Axle::ALL {
            let (k, col) = (axle.index(), super::dynamics::dense_link(axle));
            for i in 0..3 {
                m[(i, col)] = self.b[k][i];
                m[(col, i)] = self.b[k][i];
            }
            m[(col, col)] = self.d[k];
        }
        super::MassMatrix {
            dense: m,
            diagonal: [p.j_w, p.j_w, p.j_t, p.j_t, p.m_t, p.m_t],
        }
    }
}

/// `Q − b` and the mass matrix at `(state, input)` with the kinematics and
/// contacts of the earlier stages, in one pass.
#[inline(always)]
pub(crate) fn force_and_mass(
    model: &Model,
    state: &State,
    input: &Input,
    kin: &Kinematics,
    contacts: &[Contact; 2],
) -> ([Real; NQ], MassBlock) {
    let p = model.params();
    let c = &model.fused;
    let (q, qd) = (&state.q, &state.qd);
    let w2 = kin.pitch_rate * kin.pitch_rate;
    let v = qd[X_F];
    let mut f = [0.0; NQ];
    let drag = p.c_d * v * v.abs();
    f[X_F] = -drag;
    f[Y_F] = -c.frame_weight;
    let mut m = MassBlock {
        a: [c.pitch_inertia, 0.0, 0.0, c.mass_x, 0.0, c.mass_y],
        ..MassBlock::default()
    };
    for axle in Axle::ALL {
        let k = axle.index();
        let (ax, consts, kk) = (model.axle(axle), &c.axles[k], kin.axle(axle));
        let contact = &contacts[k];
        let (a, e, n) = (kk.a, kk.e, kk.n);
        let (w, t, yt, link) = (
            axle.wheel(),
            axle.tire_angle(),
            axle.tire_height(),
            axle.link(),
        );
        // Element laws (forces::Loads for the physics).
        let sign = axle.compression_sign();
        let suspension = sign
            * (ax.k_s * (kk.psi + ax.psi_pre)
                + ax.c_s * kk.psi_dot
                + stop_moment(p.k_bump, p.psi_bump, kk.psi));
        let radial = p.k_r * (kk.hub[1] - q[yt]) + p.c_r * (kk.hub_vel[1] - qd[yt]);
        let twist = p.k_tq * (q[w] - q[t]) + p.c_tq * (qd[w] - qd[t]);
        let omega = qd[w] - kk.beta_dot;
        let bearing = p.c_b * omega * omega * omega;
        let torque = input.torque[k];
        let fx = contact.longitudinal_force;
        // Centripetal accelerations: hinge about the frame centre, w² a;
        // link about the hinge, β̇² e (per unit length).
        let b2 = kk.beta_dot * kk.beta_dot;
        let acc = [w2 * a[0], w2 * a[1]];
        // Resultant on link + hub (+ tire along x), weight and inertia included.
        let gx = fx + consts.mass_x * acc[0] + consts.moment_x * b2 * e[0];
        let gy = consts.mass_y * acc[1] + consts.moment_y * b2 * e[1] - consts.weight_y - radial;
        // Jacobian transposes: hinge column perp(a) for theta_f, l·n for beta.
        f[THETA_F] += suspension + torque + (a[0] * gy - a[1] * gx);
        f[X_F] += gx;
        f[Y_F] += gy;
        f[link] = bearing - suspension
            + n[0] * (consts.l * fx + consts.moment_x * acc[0] + consts.tire_l2 * b2 * e[0])
            + n[1] * (consts.moment_y * (acc[1] - p.g) - consts.l * radial);
        f[w] = -(twist + torque + bearing);
        f[t] = twist + p.r0 * fx;
        f[yt] = radial + contact.normal_force - c.tire_weight;
        // Mass matrix: p = perp(a), so p·p = |h|² (in the constant), p_x = −a_y.
        m.a[0] += p.m_t * a[1] * a[1];
        m.a[1] -= consts.mass_x * a[1];
        m.a[2] += consts.mass_y * a[0];
        m.b[k] = [
            consts.moment_y * (a[0] * e[0] + a[1] * e[1]) + consts.tire_l * a[1] * e[1],
            consts.moment_x * n[0],
            consts.moment_y * n[1],
        ];
        m.d[k] = consts.link_inertia + consts.tire_l2 * n[0] * n[0];
    }
    if p.wings {
        let ahead = if v > 0.0 { v } else { 0.0 };
        for (wing, c_l, c_d) in [
            ([p.w_f_x, p.w_f_y], p.c_l_f, p.c_d_f),
            ([p.w_r_x, p.w_r_y], p.c_l_r, p.c_d_r),
        ] {
            let arm = kin.frame_vector(wing);
            let force = [-c_d * v * v.abs(), -c_l * ahead * ahead];
            f[X_F] += force[0];
            f[Y_F] += force[1];
            f[THETA_F] += arm[0] * force[1] - arm[1] * force[0];
        }
    }
    (f, m)
}
