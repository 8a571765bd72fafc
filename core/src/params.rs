//! Physical parameters of the car (plain SI data) and their validation.
//!
//! `Params::default()` is the car of docs/model.md. Every scalar is also reachable
//! by its name (`Params::get`, `Params::set`, `Params::FIELDS`), which is how
//! parameter files and sweeps address it; vectors are given as `_x`/`_y` pairs.

use crate::real::Real;
use core::fmt;

/// Why a parameter set was rejected: the field and the rule it broke.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ParamError {
    /// Name of the offending field, as in `Params::FIELDS`.
    pub field: &'static str,
    /// What is wrong with it.
    pub reason: &'static str,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "parameter `{}` {}", self.field, self.reason)
    }
}

impl core::error::Error for ParamError {}

/// What a parameter must satisfy to be accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// Finite and > 0.
    Positive,
    /// Finite and ≥ 0.
    NonNegative,
    /// Finite, any sign.
    Finite,
    /// Finite and |value| < π/2 (an angle that must stay well inside a half turn).
    SmallAngle,
}

/// Description of one named scalar parameter.
#[derive(Clone, Copy, Debug)]
pub struct FieldInfo {
    /// Name used in files and on the command line.
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// One-line meaning.
    pub doc: &'static str,
    /// Validation rule.
    pub rule: Rule,
}

/// Upper bound on any magnitude: values beyond it are rejected as absurd.
pub const ABSURD: Real = 1.0e9;

macro_rules! params {
    ($( $(#[$m:meta])* $field:ident : $ty:tt = $default:expr, $unit:literal, $rule:ident, $doc:literal; )*) => {
        /// Parameters of the car model. Units are SI; see each field.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Params {
            $( #[doc = concat!($doc, " [", $unit, "]")] $(#[$m])* pub $field: params!(@ty $ty), )*
            /// Wings on (`true`) or off (`false`, the default).
            pub wings: bool,
        }

        impl Default for Params {
            fn default() -> Self {
                Params { $( $field: $default, )* wings: false }
            }
        }

        impl Params {
            /// Every named scalar, in declaration order.
            pub const FIELDS: &'static [FieldInfo] = &[
                $( params!(@info $field $ty $unit $rule $doc), )*
            ];

            fn slot(&mut self, name: &str) -> Option<&mut Real> {
                $( params!(@slot self name $field $ty); )*
                None
            }
        }
    };
    (@ty Real) => { Real };
    (@info $field:ident Real $unit:literal $rule:ident $doc:literal) => {
        FieldInfo { name: stringify!($field), unit: $unit, doc: $doc, rule: Rule::$rule }
    };
    (@slot $s:ident $name:ident $field:ident Real) => {
        if $name == stringify!($field) { return Some(&mut $s.$field); }
    };
}

params! {
    g: Real = 9.81, "m/s^2", NonNegative, "Gravity";
    m_f: Real = 118.0, "kg", Positive, "Frame (with driver) mass";
    j_f: Real = 65.0, "kg*m^2", Positive, "Frame pitch inertia about its centre of mass";
    h_f_x: Real = 0.40, "m", Finite, "Front hinge in frame coordinates, x";
    h_f_y: Real = -0.03, "m", Finite, "Front hinge in frame coordinates, y";
    h_r_x: Real = -0.45, "m", Finite, "Rear hinge in frame coordinates, x";
    h_r_y: Real = -0.03, "m", Finite, "Rear hinge in frame coordinates, y";
    l_f: Real = 0.33, "m", Positive, "Front link length";
    l_r: Real = 0.35, "m", Positive, "Rear link length";
    m_l: Real = 2.0, "kg", Positive, "Link mass (each)";
    j_l: Real = 0.02, "kg*m^2", Positive, "Link inertia (each)";
    m_w: Real = 6.0, "kg", Positive, "Wheel mass: rim, hub, upright share (each)";
    j_w: Real = 0.08, "kg*m^2", Positive, "Wheel inertia (each)";
    m_t: Real = 4.0, "kg", Positive, "Tire belt mass (each)";
    j_t: Real = 0.15, "kg*m^2", Positive, "Tire belt inertia (each)";
    r0: Real = 0.22, "m", Positive, "Unloaded tire radius, also the rolling radius";
    k_c: Real = 1.2e5, "N/m", Positive, "Contact stiffness";
    c_c: Real = 150.0, "N*s/m", NonNegative, "Contact damping";
    k_r: Real = 1.0e6, "N/m", Positive, "Radial sidewall stiffness";
    c_r: Real = 200.0, "N*s/m", NonNegative, "Radial sidewall damping";
    k_tq: Real = 2.0e4, "N*m/rad", Positive, "Torsional sidewall stiffness";
    c_tq: Real = 10.0, "N*m*s/rad", NonNegative, "Torsional sidewall damping";
    k_x: Real = 2.0e5, "N/m", Positive, "Longitudinal tread stiffness";
    c_x: Real = 600.0, "N*s/m", Positive, "Longitudinal tread damping (sets tread relaxation, must be > 0)";
    mu: Real = 1.6, "1", NonNegative, "Tire-road friction coefficient";
    k_s_f: Real = 1450.0, "N*m/rad", Positive, "Front suspension stiffness about the hinge";
    k_s_r: Real = 1470.0, "N*m/rad", Positive, "Rear suspension stiffness about the hinge";
    c_s_f: Real = 70.0, "N*m*s/rad", NonNegative, "Front suspension damping";
    c_s_r: Real = 70.0, "N*m*s/rad", NonNegative, "Rear suspension damping";
    psi_pre_f: Real = 0.140, "rad", SmallAngle, "Front spring preload angle";
    psi_pre_r: Real = 0.134, "rad", SmallAngle, "Rear spring preload angle";
    psi_bump: Real = 0.12, "rad", Positive, "Bump/rebound stop angle";
    k_bump: Real = 3.0e4, "N*m/rad", NonNegative, "Bump/rebound stop stiffness";
    c_b: Real = 2.0e-5, "N*m*s^3", NonNegative, "Wheel bearing friction (tau = c_b * omega^3)";
    c_d: Real = 0.63, "N*s^2/m^2", NonNegative, "Aerodynamic drag of the car";
    w_f_x: Real = 0.85, "m", Finite, "Front wing position in frame coordinates, x";
    w_f_y: Real = -0.17, "m", Finite, "Front wing position in frame coordinates, y";
    c_l_f: Real = 0.8, "N*s^2/m^2", NonNegative, "Front wing downforce coefficient";
    c_d_f: Real = 0.10, "N*s^2/m^2", NonNegative, "Front wing drag coefficient";
    w_r_x: Real = -0.80, "m", Finite, "Rear wing position in frame coordinates, x";
    w_r_y: Real = 0.75, "m", Finite, "Rear wing position in frame coordinates, y";
    c_l_r: Real = 1.2, "N*s^2/m^2", NonNegative, "Rear wing downforce coefficient";
    c_d_r: Real = 0.25, "N*s^2/m^2", NonNegative, "Rear wing drag coefficient";
}

impl Params {
    /// The value of the scalar called `name` (see `FIELDS`), or `None`.
    pub fn get(&self, name: &str) -> Option<Real> {
        let mut copy = *self;
        copy.slot(name).map(|v| *v)
    }

    /// Set the scalar called `name`. The new set is *not* validated here:
    /// call `validate()` (or build a `Model`) once all changes are made.
    pub fn set(&mut self, name: &str, value: Real) -> Result<(), ParamError> {
        match self.slot(name) {
            Some(slot) => {
                *slot = value;
                Ok(())
            }
            None => Err(ParamError {
                field: "(unknown)",
                reason: "is not a parameter name",
            }),
        }
    }

    /// Check every field against its rule, and the few rules that involve
    /// several fields. The first violation is returned.
    pub fn validate(&self) -> Result<(), ParamError> {
        for info in Self::FIELDS {
            let value = self.get(info.name).unwrap_or(Real::NAN);
            let fail = |reason| {
                Err(ParamError {
                    field: info.name,
                    reason,
                })
            };
            if !value.is_finite() {
                return fail("must be finite");
            }
            if value.abs() > ABSURD {
                return fail("is absurdly large (|value| > 1e9)");
            }
            match info.rule {
                Rule::Positive if value <= 0.0 => return fail("must be > 0"),
                Rule::NonNegative if value < 0.0 => return fail("must be >= 0"),
                Rule::SmallAngle if value.abs() >= crate::real::consts::FRAC_PI_2 => {
                    return fail("must be an angle with |value| < pi/2 rad")
                }
                _ => {}
            }
        }
        if self.psi_bump >= crate::real::consts::FRAC_PI_2 {
            return Err(ParamError {
                field: "psi_bump",
                reason: "must be < pi/2 rad",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_named_access_round_trips() {
        let mut p = Params::default();
        assert_eq!(p.validate(), Ok(()));
        for info in Params::FIELDS {
            let v = p.get(info.name).unwrap();
            p.set(info.name, v * 2.0 + 1.0).unwrap();
            assert_eq!(p.get(info.name), Some(v * 2.0 + 1.0), "{}", info.name);
        }
        assert_eq!(p.get("h_r_y"), Some(-0.03 * 2.0 + 1.0));
        assert_eq!(p.h_r_y, -0.03 * 2.0 + 1.0);
        assert!(p.set("no_such", 1.0).is_err());
    }

    #[test]
    fn bad_values_name_the_field() {
        let cases: [(&str, Real, &str); 5] = [
            ("m_f", -1.0, "must be > 0"),
            ("c_s_r", -0.1, "must be >= 0"),
            ("k_r", Real::NAN, "must be finite"),
            ("c_x", 0.0, "must be > 0"),
            ("psi_pre_f", 2.0, "must be an angle with |value| < pi/2 rad"),
        ];
        for (name, value, reason) in cases {
            let mut p = Params::default();
            p.set(name, value).unwrap();
            assert_eq!(
                p.validate(),
                Err(ParamError {
                    field: name,
                    reason
                })
            );
        }
    }
}
