//! The state `z = (q, q̇, s)` and the input `u` of docs/model.md.

use crate::coords::{Axle, NQ, NS, NU};
use crate::real::Real;
use core::fmt;

/// Full state of the car: 24 numbers. Plain arrays so that it copies into
/// shared memory, a C struct or a log line unchanged.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct State {
    /// Generalized coordinates in docs/model.md order [rad or m].
    pub q: [Real; NQ],
    /// Generalized velocities [rad/s or m/s].
    pub qd: [Real; NQ],
    /// Tire contact anchors `(s_F, s_R)` [m].
    pub s: [Real; NS],
}

impl State {
    /// A state at rest at `q` with the anchors placed so that the tread is
    /// undeflected (`e = 0`), as at the start of a run.
    pub fn at_rest(model: &crate::Model, q: [Real; NQ]) -> State {
        let mut state = State {
            q,
            qd: [0.0; NQ],
            s: [0.0; NS],
        };
        state.s = model.relaxed_anchors(&state.q);
        state
    }

    /// Index of the first non-finite entry in `(q, q̇, s)` order, if any.
    #[inline]
    pub fn first_non_finite(&self) -> Option<usize> {
        if all_finite(&self.q) & all_finite(&self.qd) & all_finite(&self.s) {
            return None;
        }
        self.q
            .iter()
            .chain(&self.qd)
            .chain(&self.s)
            .position(|v| !v.is_finite())
    }
}

/// True if no entry is NaN or infinite. Branch-free over the entries (an
/// integer test of the exponent bits, which vectorizes), for the hot paths'
/// "is everything finite" check before looking for the culprit.
#[inline(always)]
pub(crate) fn all_finite(values: &[Real]) -> bool {
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    let mut special = false;
    for v in values {
        special |= v.to_bits() & EXPONENT == EXPONENT;
    }
    !special
}

/// Input `u` of docs/model.md: drive torques and the road under each tire.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Input {
    /// Drive torque `(T_F, T_R)` [N·m]; positive drives forward, negative brakes.
    pub torque: [Real; 2],
    /// Road height under each tire `(eta_F, eta_R)` [m].
    pub road_height: [Real; 2],
    /// Rate of the road height under each tire `(η̇_F, η̇_R)` [m/s].
    pub road_rate: [Real; 2],
}

impl Input {
    /// Rear-wheel drive with torque `t_r` [N·m] on a flat road.
    pub const fn rear_torque(t_r: Real) -> Input {
        Input {
            torque: [0.0, t_r],
            road_height: [0.0; 2],
            road_rate: [0.0; 2],
        }
    }

    /// As the vector `u = (T_F, T_R, eta_F, eta_R, η̇_F, η̇_R)`.
    pub const fn to_array(&self) -> [Real; NU] {
        [
            self.torque[0],
            self.torque[1],
            self.road_height[0],
            self.road_height[1],
            self.road_rate[0],
            self.road_rate[1],
        ]
    }

    /// From the vector `u = (T_F, T_R, eta_F, eta_R, η̇_F, η̇_R)`.
    pub const fn from_array(u: [Real; NU]) -> Input {
        Input {
            torque: [u[0], u[1]],
            road_height: [u[2], u[3]],
            road_rate: [u[4], u[5]],
        }
    }

    /// Torque on one axle [N·m].
    pub const fn torque_on(&self, axle: Axle) -> Real {
        self.torque[axle.index()]
    }

    /// Reject non-finite or out-of-range inputs; names the first culprit.
    pub fn check(&self, limits: &InputLimits) -> Result<(), InputError> {
        for (index, value) in self.to_array().into_iter().enumerate() {
            let limit = match index {
                0 | 1 => limits.max_torque,
                2 | 3 => limits.max_road_height,
                _ => limits.max_road_rate,
            };
            if !value.is_finite() {
                return Err(InputError {
                    index,
                    kind: InputErrorKind::NonFinite,
                });
            }
            if value.abs() > limit {
                return Err(InputError {
                    index,
                    kind: InputErrorKind::OutOfRange { limit },
                });
            }
        }
        Ok(())
    }
}

/// Largest magnitudes an input may have before it is rejected as absurd.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct InputLimits {
    /// |T_k| limit [N·m]. Default 5000 (a formula-student motor gives ≲ 1000 at the wheel).
    pub max_torque: Real,
    /// |eta_k| limit [m]. Default 1.
    pub max_road_height: Real,
    /// |η̇_k| limit [m/s]. Default 50.
    pub max_road_rate: Real,
}

impl Default for InputLimits {
    fn default() -> Self {
        InputLimits {
            max_torque: 5000.0,
            max_road_height: 1.0,
            max_road_rate: 50.0,
        }
    }
}

/// An input that was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct InputError {
    /// Index into `u` (`INPUT_NAMES[index]`).
    pub index: usize,
    /// What is wrong with it.
    pub kind: InputErrorKind,
}

/// Why an input was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum InputErrorKind {
    /// NaN or infinite.
    NonFinite,
    /// Larger in magnitude than the limit.
    OutOfRange {
        /// The limit it broke, in the input's unit.
        limit: Real,
    },
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = crate::coords::INPUT_NAMES
            .get(self.index)
            .copied()
            .unwrap_or("?");
        let unit = crate::coords::INPUT_UNITS
            .get(self.index)
            .copied()
            .unwrap_or("");
        match self.kind {
            InputErrorKind::NonFinite => write!(f, "input {name} is not finite"),
            InputErrorKind::OutOfRange { limit } => {
                write!(f, "input {name} exceeds its limit of {limit} {unit}")
            }
        }
    }
}

impl core::error::Error for InputError {}
