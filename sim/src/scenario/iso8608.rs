//! Random roads of the ISO 8608 classes A–H.
//!
//! ISO 8608 describes a road by its one-sided displacement power spectral
//! density `Gd(n) = Gd(n0) (n/n0)^(−w)` over the spatial frequency `n`
//! [cycles/m], with `n0 = 0.1 cycles/m` and waviness `w = 2`. A class is a
//! band of `Gd(n0)`: class A has the geometric mean 16e-6 m³ (upper bound
//! 32e-6 m³), and each later class is 4 times rougher (×4 on `Gd(n0)`, ×2 on
//! the height).
//!
//! The profile is a sum of cosines at `n_i = i / length` for every `n_i` in
//! `[n_min, n_max]`, with amplitudes `A_i = sqrt(2 Gd(n_i) Δn)` (so each
//! carries the variance `Gd(n_i) Δn` of its band) and phases drawn from a
//! ChaCha8 generator seeded by `seed`: the same seed gives the same road on
//! every machine. It is sampled once every `dx` over one period `length`
//! (the road repeats after that) and interpolated linearly. It begins at
//! `start` and fades in linearly over `fade` metres so that the car starts
//! on flat ground.

use super::road::RoadTable;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Reference spatial frequency of ISO 8608 [cycles/m].
pub const N0: f64 = 0.1;
/// Waviness exponent of the ISO 8608 classification.
pub const WAVINESS: f64 = 2.0;
/// Most samples per period (`length / dx`).
pub const MAX_SAMPLES: f64 = 1.0e7;
/// Most work of one generation, samples × cosines
/// (`length/dx × (n_max − n_min)·length`): each sample of each cosine is one
/// complex rotation, about 1 ns here, so the bound is about 2 s. The
/// defaults cost 20 000 × 2 819 ≈ 5.6e7.
pub const MAX_COST: f64 = 2.0e9;

/// An ISO 8608 road class.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    A,
    B,
    C,
    D,
    E,
    F,
    G,
    H,
}

impl Class {
    /// All classes, smoothest first.
    pub const ALL: [Class; 8] = [
        Class::A,
        Class::B,
        Class::C,
        Class::D,
        Class::E,
        Class::F,
        Class::G,
        Class::H,
    ];

    /// Parse `"A"` … `"H"` (either case).
    pub fn from_letter(text: &str) -> Option<Class> {
        let letters = ["A", "B", "C", "D", "E", "F", "G", "H"];
        letters
            .iter()
            .position(|l| l.eq_ignore_ascii_case(text.trim()))
            .map(|i| Class::ALL[i])
    }

    /// The class letter.
    pub fn letter(self) -> char {
        (b'A' + self as u8) as char
    }

    /// Geometric mean of the class's `Gd(n0)` band [m³]: 16e-6 × 4^index.
    pub fn gd_n0(self) -> f64 {
        16e-6 * 4f64.powi(self as i32)
    }

    /// Displacement PSD of the class at spatial frequency `n` [cycles/m] → [m³].
    pub fn psd(self, n: f64) -> f64 {
        self.gd_n0() * (n / N0).powf(-WAVINESS)
    }

    /// Height variance [m²] between spatial frequencies `n1 < n2`:
    /// `∫ Gd dn = Gd(n0) n0² (1/n1 − 1/n2)` for waviness 2.
    pub fn band_variance(self, n1: f64, n2: f64) -> f64 {
        self.gd_n0() * N0 * N0 * (1.0 / n1 - 1.0 / n2)
    }
}

/// Settings of a random road.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RandomSpec {
    pub class: Class,
    /// Seed of the phase generator.
    pub seed: u64,
    /// Where the road begins [m] (flat before).
    pub start: f64,
    /// Length of the linear fade-in [m] (0: none).
    pub fade: f64,
    /// Period: the road repeats after this distance [m]. Sets `Δn = 1/length`.
    pub length: f64,
    /// Lowest spatial frequency [cycles/m].
    pub n_min: f64,
    /// Highest spatial frequency [cycles/m].
    pub n_max: f64,
    /// Sample spacing [m].
    pub dx: f64,
}

impl RandomSpec {
    /// Defaults: begins at 1 m, 5 m fade-in, repeats every 1000 m, the
    /// ISO 8608 band 0.011–2.83 cycles/m, sampled every 5 cm.
    pub fn new(class: Class, seed: u64) -> RandomSpec {
        RandomSpec {
            class,
            seed,
            start: 1.0,
            fade: 5.0,
            length: 1000.0,
            n_min: 0.011,
            n_max: 2.83,
            dx: 0.05,
        }
    }

    /// Samples per period, `length / dx`.
    pub fn samples(&self) -> f64 {
        (self.length / self.dx).round().max(1.0)
    }

    /// Cosines in the sum, one per `1/length` in `[n_min, n_max]`.
    pub fn cosines(&self) -> f64 {
        ((self.n_max - self.n_min) * self.length).max(0.0).floor() + 1.0
    }

    /// Work of `RandomRoad::generate`: samples × cosines.
    pub fn cost(&self) -> f64 {
        self.samples() * self.cosines()
    }

    /// Check the settings; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let s = self;
        if !s.start.is_finite() {
            return Err("`start` must be finite".into());
        }
        if !(s.fade.is_finite() && s.fade >= 0.0) {
            return Err("`fade` must be >= 0".into());
        }
        if !(s.n_min.is_finite() && s.n_min > 0.0) {
            return Err("`n_min` must be > 0".into());
        }
        if !(s.n_max.is_finite() && s.n_max > s.n_min) {
            return Err("`n_max` must be greater than `n_min`".into());
        }
        if !(s.length.is_finite() && s.length * s.n_min >= 1.0) {
            return Err(format!(
                "`length` must be at least 1/n_min = {} m so that the lowest frequency is resolved",
                1.0 / s.n_min
            ));
        }
        if !(s.dx.is_finite() && s.dx > 0.0 && s.dx <= 0.25 / s.n_max) {
            return Err(format!(
                "`dx` must be > 0 and at most 1/(4 n_max) = {} m (4 samples per shortest wave)",
                0.25 / s.n_max
            ));
        }
        if s.length / s.dx > MAX_SAMPLES {
            return Err(format!(
                "`length`/`dx` = {:.3e} samples, more than the maximum of 1e7",
                s.length / s.dx
            ));
        }
        let cost = s.cost();
        if cost > MAX_COST {
            return Err(format!(
                "`length`, `n_min`, `n_max` and `dx` ask for {:.0} samples × {:.0} cosines = \
                 {cost:.3e} operations, more than the maximum of {MAX_COST:.0e} (about 2 s); \
                 use a shorter `length` (the road repeats after it), a narrower band or a larger `dx`",
                s.samples(),
                s.cosines()
            ));
        }
        Ok(())
    }
}

/// A generated random road (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct RandomRoad {
    spec: RandomSpec,
    /// One period, from 0 to `length` (its last sample equals the first).
    table: RoadTable,
}

impl RandomRoad {
    /// Generate the road of `spec`.
    pub fn generate(spec: RandomSpec) -> Result<RandomRoad, String> {
        spec.validate()?;
        let samples = (spec.length / spec.dx).round().max(1.0) as usize;
        let dx = spec.length / samples as f64;
        let dn = 1.0 / spec.length;
        // Cosine i stands for the band [(i − ½)Δn, (i + ½)Δn] clipped to
        // [n_min, n_max], and carries that band's exact variance, so the
        // bands tile [n_min, n_max] and the total variance is the integral
        // of Gd over it (a plain Gd(n_i)Δn overstates the steep low end).
        let first = (spec.n_min / dn - 0.5).ceil().max(1.0) as usize;
        let last = (spec.n_max / dn + 0.5).floor() as usize;
        let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
        let mut heights = vec![0.0; samples + 1];
        for i in first..=last {
            let lo = ((i as f64 - 0.5) * dn).max(spec.n_min);
            let hi = ((i as f64 + 0.5) * dn).min(spec.n_max);
            if hi <= lo {
                continue;
            }
            let amplitude = (2.0 * spec.class.band_variance(lo, hi)).sqrt();
            // A uniform phase in [0, 2π) from the top 53 bits.
            let phase = 2.0 * PI * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64);
            // cos(2π i j / samples + phase) by rotating a phasor, restarted
            // from exact values every 1024 samples to keep rounding small.
            let step = 2.0 * PI * i as f64 / samples as f64;
            let (rs, rc) = step.sin_cos();
            let (mut re, mut im) = (0.0, 0.0);
            for (j, h) in heights.iter_mut().enumerate().take(samples) {
                if j % 1024 == 0 {
                    let a = step * j as f64 + phase;
                    (im, re) = a.sin_cos();
                }
                *h += amplitude * re;
                (re, im) = (re * rc - im * rs, re * rs + im * rc);
            }
        }
        heights[samples] = heights[0];
        Ok(RandomRoad {
            spec,
            table: RoadTable::uniform(0.0, dx, heights),
        })
    }

    /// Largest |height| of the generated profile [m].
    pub fn max_abs_height(&self) -> f64 {
        self.table
            .points()
            .map(|(_, h)| h.abs())
            .fold(0.0, f64::max)
    }

    /// The settings it was generated from.
    pub fn spec(&self) -> &RandomSpec {
        &self.spec
    }

    /// Height [m] and slope [1] at `x` [m].
    pub fn height_and_slope(&self, x: f64) -> (f64, f64) {
        let s = &self.spec;
        let d = x - s.start;
        // Before the start (or x = NaN): flat.
        if d.is_nan() || d < 0.0 {
            return (0.0, 0.0);
        }
        let (h, slope) = self.table.height_and_slope(d.rem_euclid(s.length));
        if d < s.fade {
            let w = d / s.fade;
            (w * h, w * slope + h / s.fade)
        } else {
            (h, slope)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_letters_round_trip() {
        for c in Class::ALL {
            assert_eq!(Class::from_letter(&c.letter().to_string()), Some(c));
        }
        assert_eq!(Class::from_letter("c"), Some(Class::C));
        assert_eq!(Class::from_letter("I"), None);
    }

    #[test]
    fn bad_settings_are_refused() {
        let mut s = RandomSpec::new(Class::C, 1);
        s.dx = 1.0;
        assert!(RandomRoad::generate(s).unwrap_err().contains("`dx`"));
        let mut s = RandomSpec::new(Class::C, 1);
        s.length = 10.0;
        assert!(RandomRoad::generate(s).unwrap_err().contains("`length`"));
    }

    #[test]
    fn generation_cost_is_bounded_before_any_work() {
        // 1e7 samples × 2.5e6 cosines would be about 36 hours.
        let mut s = RandomSpec::new(Class::C, 1);
        s.length = 500_000.0;
        s.n_max = 5.0;
        let err = s.validate().unwrap_err();
        for key in ["`length`", "`n_max`", "`dx`", "2e9"] {
            assert!(err.contains(key), "{err}");
        }
        assert!(RandomSpec::new(Class::C, 1).cost() < MAX_COST / 10.0);
    }
}
