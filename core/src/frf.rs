//! Harmonic response of the linearized model (docs/model.md §8):
//! `H(jω) = C (jωI − A)⁻¹ B + D_y` applied to the input direction of an
//! `Excitation`, for every linear output channel at once.
//!
//! A road excitation of unit amplitude under a tire sets both `eta = 1` and
//! `η̇ = jω` there; responses are per metre of road (or per N·m of torque).
//! Phase is that of the output relative to the front road input (or to the
//! torque); with `RoadDelay` the rear input lags by `ω τ`.

use crate::coords::NU;
use crate::linear::{Linearization, NX, NY};
use crate::modal::cabs;
use nalgebra::{Complex, SMatrix, SVector};

/// The input direction of a harmonic response.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Excitation {
    /// The same road under both tires, in phase.
    RoadBoth,
    /// The road under the front tire, reaching the rear tire `delay` [s]
    /// later (wheelbase / speed).
    RoadDelay {
        /// Rear delay [s].
        delay: f64,
    },
    /// Road under the front tire only.
    RoadFront,
    /// Road under the rear tire only.
    RoadRear,
    /// Drive torque on the front wheel.
    TorqueFront,
    /// Drive torque on the rear wheel.
    TorqueRear,
}

/// Why a response could not be computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FrfError {
    /// Frequency or delay not finite, or frequency not positive.
    BadArgument,
    /// `jωI − A` is singular (`jω` is an eigenvalue of `A`).
    Singular,
}

impl core::fmt::Display for FrfError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            FrfError::BadArgument => "frequency must be finite and > 0, delay finite",
            FrfError::Singular => "jwI - A is singular at this frequency",
        })
    }
}

impl core::error::Error for FrfError {}

impl Excitation {
    /// Command-line names, in the order `from_name` knows them.
    pub const NAMES: [&'static str; 6] = [
        "road-both",
        "road-delay",
        "road-front",
        "road-rear",
        "torque-front",
        "torque-rear",
    ];

    /// Parse a name from `NAMES`; `road-delay` takes `delay` [s].
    pub fn from_name(name: &str, delay: f64) -> Option<Excitation> {
        Some(match name {
            "road-both" => Excitation::RoadBoth,
            "road-delay" => Excitation::RoadDelay { delay },
            "road-front" => Excitation::RoadFront,
            "road-rear" => Excitation::RoadRear,
            "torque-front" => Excitation::TorqueFront,
            "torque-rear" => Excitation::TorqueRear,
            _ => return None,
        })
    }

    /// Unit of the input amplitude.
    pub const fn unit(&self) -> &'static str {
        match self {
            Excitation::TorqueFront | Excitation::TorqueRear => "N*m",
            _ => "m",
        }
    }

    /// Complex input amplitudes `u` (order of `Input::to_array`) at `ω` [rad/s].
    pub fn input(&self, omega: f64) -> [Complex<f64>; NU] {
        let zero = Complex::new(0.0, 0.0);
        let one = Complex::new(1.0, 0.0);
        let jw = Complex::new(0.0, omega);
        let road = |front: Complex<f64>, rear: Complex<f64>| {
            [zero, zero, front, rear, jw * front, jw * rear]
        };
        match *self {
            Excitation::RoadBoth => road(one, one),
            Excitation::RoadDelay { delay } => {
                let (s, c) = libm::sincos(-omega * delay);
                road(one, Complex::new(c, s))
            }
            Excitation::RoadFront => road(one, zero),
            Excitation::RoadRear => road(zero, one),
            Excitation::TorqueFront => [one, zero, zero, zero, zero, zero],
            Excitation::TorqueRear => [zero, one, zero, zero, zero, zero],
        }
    }
}

/// Response of every channel of `linear::CHANNELS` to `excitation` at
/// `freq_hz` [Hz] (complex amplitude per unit input).
pub fn response(
    lin: &Linearization,
    excitation: &Excitation,
    freq_hz: f64,
) -> Result<[Complex<f64>; NY], FrfError> {
    if !(freq_hz.is_finite() && freq_hz > 0.0) {
        return Err(FrfError::BadArgument);
    }
    if let Excitation::RoadDelay { delay } = excitation {
        if !delay.is_finite() {
            return Err(FrfError::BadArgument);
        }
    }
    let omega = 2.0 * core::f64::consts::PI * freq_hz;
    let u = SVector::<Complex<f64>, NU>::from(excitation.input(omega));
    let cplx = |v: f64| Complex::new(v, 0.0);
    let mut m: SMatrix<Complex<f64>, NX, NX> = lin.a.map(|v| -cplx(v));
    for i in 0..NX {
        m[(i, i)] += Complex::new(0.0, omega);
    }
    let rhs = lin.b.map(cplx) * u;
    let x = m.lu().solve(&rhs).ok_or(FrfError::Singular)?;
    let y = lin.c.map(cplx) * x + lin.d.map(cplx) * u;
    if y.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err(FrfError::Singular);
    }
    Ok(core::array::from_fn(|i| y[i]))
}

/// Magnitude and phase [deg, in (−180, 180]] of a complex amplitude.
pub fn magnitude_phase(z: Complex<f64>) -> (f64, f64) {
    (cabs(z), libm::atan2(z.im, z.re).to_degrees())
}

/// Point `i` of an `n`-point logarithmic grid from `f_min` to `f_max`.
pub fn log_point(f_min: f64, f_max: f64, n: usize, i: usize) -> f64 {
    if n <= 1 {
        return f_min;
    }
    let t = i as f64 / (n - 1) as f64;
    f_min * libm::pow(f_max / f_min, t)
}
