//! Where the bodies are: the points a drawing or a viewer of the car reads,
//! from the same kinematics the dynamics use (nothing is re-derived).

use super::{Kinematics, Model};
use crate::coords::{Axle, NQ, THETA_F, X_F, Y_F};
use crate::real::Real;

/// Positions of the car's points at one `q`, inertial axes [m]. Per-axle
/// arrays are `[front, rear]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyPoints {
    /// Frame pitch `theta_f` [rad].
    pub pitch: Real,
    /// Frame centre of mass `r_f`.
    pub frame_centre: [Real; 2],
    /// Link hinges on the frame `H_k = r_f + R(theta_f) h_k`.
    pub hinge: [[Real; 2]; 2],
    /// Link centres of mass `H_k + (l_k/2) e_k`.
    pub link_centre: [[Real; 2]; 2],
    /// Hubs (wheel centres) `W_k = H_k + l_k e_k`.
    pub hub: [[Real; 2]; 2],
    /// Tire belt centres `T_k = (W_k.x, y_tk)`.
    pub tire_centre: [[Real; 2]; 2],
    /// Lowest point of each undeformed tire `(W_k.x, y_tk − r0)`: where it
    /// meets a road at height `eta_k` when the penetration is zero.
    pub contact: [[Real; 2]; 2],
    /// Wing points `P_k = r_f + R(theta_f) w_k` (also when the wings are off).
    pub wing: [[Real; 2]; 2],
}

impl BodyPoints {
    /// A point fixed in the frame at `w` (frame coordinates), in inertial
    /// coordinates: `r_f + R(theta_f) w` [m].
    pub fn frame_point(&self, w: [Real; 2]) -> [Real; 2] {
        let (s, c) = crate::real::sincos(self.pitch);
        [
            self.frame_centre[0] + c * w[0] - s * w[1],
            self.frame_centre[1] + s * w[0] + c * w[1],
        ]
    }
}

impl Model {
    /// The points of every body at `q` (read-only; for drawings and viewers).
    pub fn body_points(&self, q: &[Real; NQ]) -> BodyPoints {
        let kin = Kinematics::new(self, q, &[0.0; NQ]);
        let r_f = [q[X_F], q[Y_F]];
        let p = self.params();
        let at = |v: [Real; 2]| [r_f[0] + v[0], r_f[1] + v[1]];
        let per_axle = |f: &dyn Fn(Axle) -> [Real; 2]| Axle::ALL.map(f);
        let hub = per_axle(&|a| kin.axle(a).hub);
        let tire_centre = per_axle(&|a| [hub[a.index()][0], q[a.tire_height()]]);
        BodyPoints {
            pitch: q[THETA_F],
            frame_centre: r_f,
            hinge: per_axle(&|a| at(kin.axle(a).a)),
            link_centre: per_axle(&|a| {
                let k = kin.axle(a);
                let half = 0.5 * self.axle(a).length;
                at([k.a[0] + half * k.e[0], k.a[1] + half * k.e[1]])
            }),
            hub,
            tire_centre,
            contact: per_axle(&|a| {
                let t = tire_centre[a.index()];
                [t[0], t[1] - p.r0]
            }),
            wing: [
                at(kin.frame_vector([p.w_f_x, p.w_f_y])),
                at(kin.frame_vector([p.w_r_x, p.w_r_y])),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{equilibrium, Params};

    #[test]
    fn points_follow_the_kinematics_of_the_spec() {
        let model = Model::new(Params::default()).unwrap();
        let mut q = equilibrium::initial_position();
        q[THETA_F] = 0.1;
        q[X_F] = 2.0;
        q[crate::coords::BETA_F] = 0.2;
        let b = model.body_points(&q);
        let p = model.params();
        // Hinge H_F = r_f + R(theta_f) h_F, hub W_F = H_F + l_F (cos, sin) beta_F.
        let (s, c) = (crate::real::sin(0.1), crate::real::cos(0.1));
        let h = [
            2.0 + c * p.h_f_x - s * p.h_f_y,
            0.25 + s * p.h_f_x + c * p.h_f_y,
        ];
        assert!((b.hinge[0][0] - h[0]).abs() < 1e-12 && (b.hinge[0][1] - h[1]).abs() < 1e-12);
        let w = [
            h[0] + p.l_f * crate::real::cos(0.2),
            h[1] + p.l_f * crate::real::sin(0.2),
        ];
        assert!((b.hub[0][0] - w[0]).abs() < 1e-12 && (b.hub[0][1] - w[1]).abs() < 1e-12);
        assert_eq!(b.tire_centre[1], [b.hub[1][0], q[crate::coords::Y_TR]]);
        assert!((b.contact[1][1] - (0.22 - p.r0)).abs() < 1e-15);
        let mid = b.link_centre[0];
        assert!((mid[0] - 0.5 * (h[0] + w[0])).abs() < 1e-12);
        let wing = b.frame_point([p.w_r_x, p.w_r_y]);
        assert!((wing[0] - b.wing[1][0]).abs() < 1e-15 && (wing[1] - b.wing[1][1]).abs() < 1e-15);
    }
}
