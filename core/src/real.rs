//! The number the model computes in, and its elementary functions, in one
//! place.
//!
//! Every state, parameter, force, output, time and threshold of the step
//! path (`model/`, the integrator, the simulator, state, params, outputs,
//! grip, road, bounds, events, plant and the signal bench with its noise
//! generator) is a [`Real`], and those modules call `sin`, `cos`, `sqrt`,
//! `ln`, … only through this module (`core/tests/real_only.rs` keeps it
//! so). The host-side analyses (equilibrium, linearization and the linear
//! plant, modes, FRF) and the record row stay `f64` (docs/embedded.md).
//! Today `Real` is `f64` everywhere (host, firmware, FMU and C ABI agree
//! bit for bit). A single-precision build, for cores whose FPU has only
//! `f32` (Cortex-M4F), would change this module (the alias, `consts` and
//! the `libm` functions' `f32` twins) and not the model; what else it
//! needs is listed in docs/embedded.md.

/// The model's floating-point number.
pub type Real = f64;

/// Mathematical constants as [`Real`]s.
pub mod consts {
    pub use core::f64::consts::*;
}

/// `(sin x, cos x)`.
#[inline(always)]
pub fn sincos(x: Real) -> (Real, Real) {
    libm::sincos(x)
}

/// `sin x`.
#[inline(always)]
pub fn sin(x: Real) -> Real {
    libm::sin(x)
}

/// `cos x`.
#[inline(always)]
pub fn cos(x: Real) -> Real {
    libm::cos(x)
}

/// `√x`.
#[inline(always)]
pub fn sqrt(x: Real) -> Real {
    libm::sqrt(x)
}

/// `|x|`.
#[inline(always)]
pub fn fabs(x: Real) -> Real {
    libm::fabs(x)
}

/// `atan2(y, x)`.
#[inline(always)]
pub fn atan2(y: Real, x: Real) -> Real {
    libm::atan2(y, x)
}

/// `ln x`, the natural logarithm (`x > 0`).
#[inline(always)]
pub fn ln(x: Real) -> Real {
    libm::log(x)
}

/// `√(x² + y²)` without undue overflow.
#[inline(always)]
pub fn hypot(x: Real, y: Real) -> Real {
    libm::hypot(x, y)
}

/// `x` rounded to the nearest whole number, halves away from zero.
#[inline(always)]
pub fn round(x: Real) -> Real {
    libm::round(x)
}

/// The least whole number `≥ x`.
#[inline(always)]
pub fn ceil(x: Real) -> Real {
    libm::ceil(x)
}
