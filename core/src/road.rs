//! The road under the tires, and how it reaches the model.
//!
//! The contact law reads the road height `eta_k` [m] under each tire and its
//! rate `η̇_k` [m/s]. There are two ways to give them:
//!
//! - **Client-given** ([`Plant::step`](crate::Plant::step) with an
//!   [`Input`]): `eta_k` and `η̇_k` are inputs, held constant over the step and
//!   every substep (a zero-order hold of both; the contact sees `η = eta_k`
//!   and `η̇ = η̇_k` at every integrator stage). This is what a HIL client that
//!   streams road heights gets, and what the C ABI, the FMU and the firmware
//!   use. A road sampled from the state at the start of a step then lags the
//!   car by up to one step.
//! - **A road profile** ([`Simulator::step_on_road`](crate::Simulator::step_on_road)
//!   with a [`RoadSource`]): the integrator samples the profile at every
//!   stage of every substep at each tire's contact x (the hub's x, `x_tk`):
//!   `η = eta(x_tk)`, `η̇ = eta'(x_tk) ẋ_tk` (the normal force stays vertical:
//!   small slopes). The outputs after the step use the road at the new state,
//!   so every output is of one instant.
//!
//! A `RoadSource` is a plain `no_std` trait: no allocation, no clock; a
//! host's scenario road (a table, ISO 8608 noise, a bump) implements
//! `sample`. Both tires run over the same profile, so the wheelbase delay
//! comes out by itself.

use crate::real::Real;

/// A road profile `eta(x)` along the track.
///
/// `sample` must be cheap and pure (it is called 8 times per RK4 step, twice
/// per stage), finite for every finite `x`, and consistent: `slope` is the
/// derivative of `height` (`dη/dx`), or the model sees a road rate that does
/// not match the heights it drives over.
pub trait RoadSource {
    /// Road height `eta` [m] (up, ground at 0) and slope `dη/dx` [m/m] at the
    /// horizontal position `x` [m].
    fn sample(&self, x: Real) -> (Real, Real);
}

impl<R: RoadSource + ?Sized> RoadSource for &R {
    #[inline]
    fn sample(&self, x: Real) -> (Real, Real) {
        (**self).sample(x)
    }
}

/// A flat road at the given height [m].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Flat(pub Real);

impl RoadSource for Flat {
    #[inline]
    fn sample(&self, _x: Real) -> (Real, Real) {
        (self.0, 0.0)
    }
}

/// A single cosine bump: `eta = h/2 (1 − cos(2π (x − start)/length))` for
/// `start ≤ x ≤ start + length`, 0 elsewhere (height and slope continuous).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CosineBump {
    /// Where the bump starts [m].
    pub start: Real,
    /// Its length along x [m].
    pub length: Real,
    /// Its height `h` [m].
    pub height: Real,
}

impl RoadSource for CosineBump {
    fn sample(&self, x: Real) -> (Real, Real) {
        let u = (x - self.start) / self.length;
        if !(0.0..=1.0).contains(&u) {
            return (0.0, 0.0);
        }
        let w = 2.0 * crate::real::consts::PI;
        let (s, c) = crate::real::sincos(w * u);
        (
            0.5 * self.height * (1.0 - c),
            0.5 * self.height * w * s / self.length,
        )
    }
}

/// A sinusoidal road `eta = a sin(2π x / wavelength)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sinusoid {
    /// Amplitude `a` [m].
    pub amplitude: Real,
    /// Wavelength [m].
    pub wavelength: Real,
}

impl RoadSource for Sinusoid {
    fn sample(&self, x: Real) -> (Real, Real) {
        let k = 2.0 * crate::real::consts::PI / self.wavelength;
        let (s, c) = crate::real::sincos(k * x);
        (self.amplitude * s, self.amplitude * k * c)
    }
}
