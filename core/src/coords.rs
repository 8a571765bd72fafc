//! Generalized coordinates, inputs and axles: the index order is part of the
//! interface (docs/model.md §2 and §5).

use crate::real::Real;

/// Number of generalized coordinates.
pub const NQ: usize = 11;
/// Number of tire contact anchors (one per axle).
pub const NS: usize = 2;
/// Number of inputs.
pub const NU: usize = 6;
/// Length of the full state `z = (q, q̇, s)`.
pub const NZ: usize = 2 * NQ + NS;

/// Frame pitch angle [rad], positive nose up.
pub const THETA_F: usize = 0;
/// Frame centre of mass, horizontal [m].
pub const X_F: usize = 1;
/// Frame centre of mass, height [m].
pub const Y_F: usize = 2;
/// Front wheel rotation [rad].
pub const THETA_WF: usize = 3;
/// Rear wheel rotation [rad].
pub const THETA_WR: usize = 4;
/// Front tire belt rotation [rad].
pub const THETA_TF: usize = 5;
/// Rear tire belt rotation [rad].
pub const THETA_TR: usize = 6;
/// Front tire centre height [m].
pub const Y_TF: usize = 7;
/// Rear tire centre height [m].
pub const Y_TR: usize = 8;
/// Rear suspension link angle from +x [rad] (≈ π).
pub const BETA_R: usize = 9;
/// Front suspension link angle from +x [rad] (≈ 0).
pub const BETA_F: usize = 10;

/// Names of the coordinates, in order.
pub const COORD_NAMES: [&str; NQ] = [
    "theta_f", "x_f", "y_f", "theta_wF", "theta_wR", "theta_tF", "theta_tR", "y_tF", "y_tR",
    "beta_R", "beta_F",
];
/// Units of the coordinates, in order.
pub const COORD_UNITS: [&str; NQ] = [
    "rad", "m", "m", "rad", "rad", "rad", "rad", "m", "m", "rad", "rad",
];
/// Units of the generalized velocities, in order.
pub const COORD_RATE_UNITS: [&str; NQ] = [
    "rad/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad/s", "m/s", "m/s", "rad/s", "rad/s",
];
/// Names of the tire contact anchors, in order.
pub const ANCHOR_NAMES: [&str; NS] = ["s_F", "s_R"];
/// Names of the inputs, in order.
pub const INPUT_NAMES: [&str; NU] = ["T_F", "T_R", "eta_F", "eta_R", "eta_dot_F", "eta_dot_R"];
/// Units of the inputs, in order.
pub const INPUT_UNITS: [&str; NU] = ["N*m", "N*m", "m", "m", "m/s", "m/s"];

/// One of the two axles. `Axle::ALL` iterates front then rear, which is
/// also the order of every per-axle array (`[front, rear]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Axle {
    /// Front axle (`F`).
    Front = 0,
    /// Rear axle (`R`), the driven one by default.
    Rear = 1,
}

impl Axle {
    /// Front, then rear.
    pub const ALL: [Axle; 2] = [Axle::Front, Axle::Rear];

    /// Index into `[front, rear]` arrays.
    pub const fn index(self) -> usize {
        self as usize
    }
    /// Wheel rotation coordinate.
    pub const fn wheel(self) -> usize {
        match self {
            Axle::Front => THETA_WF,
            Axle::Rear => THETA_WR,
        }
    }
    /// Tire belt rotation coordinate.
    pub const fn tire_angle(self) -> usize {
        match self {
            Axle::Front => THETA_TF,
            Axle::Rear => THETA_TR,
        }
    }
    /// Tire centre height coordinate.
    pub const fn tire_height(self) -> usize {
        match self {
            Axle::Front => Y_TF,
            Axle::Rear => Y_TR,
        }
    }
    /// Suspension link angle coordinate.
    pub const fn link(self) -> usize {
        match self {
            Axle::Front => BETA_F,
            Axle::Rear => BETA_R,
        }
    }
    /// Sign that turns `beta − theta_f − beta_0` into the compression angle `psi`.
    pub(crate) const fn compression_sign(self) -> Real {
        match self {
            Axle::Front => 1.0,
            Axle::Rear => -1.0,
        }
    }
    /// Link angle at zero compression relative to the frame [rad].
    pub(crate) const fn link_neutral(self) -> Real {
        match self {
            Axle::Front => 0.0,
            Axle::Rear => crate::real::consts::PI,
        }
    }
    /// "F" or "R".
    pub const fn suffix(self) -> &'static str {
        match self {
            Axle::Front => "F",
            Axle::Rear => "R",
        }
    }
}
