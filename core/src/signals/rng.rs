//! A small seeded random source that gives the same numbers on every
//! target: SplitMix64 expands the seed into the state of xoshiro256++, and
//! Box–Muller turns its uniform numbers into standard normal ones. Integer
//! arithmetic plus the elementary functions of [`crate::real`] only, so a
//! host, the C ABI, the FMU and the firmware draw bit-identical sequences
//! from the same seed. The state stays integer; the conversion to a
//! [`Real`] takes as many bits as `Real` has mantissa digits (53 for `f64`),
//! so it is exact at either precision.

use crate::real::Real;

/// Random bits per uniform number: `Real`'s mantissa digits, so that every
/// value `k / 2^BITS`, `1 ≤ k ≤ 2^BITS`, is a `Real` exactly.
const BITS: u32 = Real::MANTISSA_DIGITS;

/// SplitMix64 step (Steele, Lea, Flood 2014): the recommended seeder of xoshiro.
const fn splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// xoshiro256++ 1.0 (Blackman, Vigna 2019) with a Box–Muller normal cache.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rng {
    s: [u64; 4],
    spare: Option<Real>,
}

impl Rng {
    /// The generator for `seed` (any value, 0 included).
    pub const fn new(seed: u64) -> Rng {
        let mut x = seed;
        let s = [
            splitmix64(&mut x),
            splitmix64(&mut x),
            splitmix64(&mut x),
            splitmix64(&mut x),
        ];
        Rng { s, spare: None }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in `(0, 1]` with `BITS` random bits (53 for `f64`; never 0,
    /// so `ln` is finite).
    pub fn uniform(&mut self) -> Real {
        ((self.next_u64() >> (u64::BITS - BITS)) + 1) as Real * (1.0 / (1u64 << BITS) as Real)
    }

    /// Standard normal (mean 0, standard deviation 1) by Box–Muller:
    /// `z0 = √(−2 ln u1) cos(2π u2)`, `z1 = √(−2 ln u1) sin(2π u2)`; `z1` is
    /// kept for the next call.
    pub fn normal(&mut self) -> Real {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = crate::real::sqrt(-2.0 * crate::real::ln(u1));
        let phi = 2.0 * crate::real::consts::PI * u2;
        self.spare = Some(r * crate::real::sin(phi));
        r * crate::real::cos(phi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xoshiro_matches_its_reference_from_a_known_state() {
        // xoshiro256++ from the state (1, 2, 3, 4), worked out by hand from
        // the published algorithm: the first is rotl(1 + 4, 23) + 1.
        let mut r = Rng {
            s: [1, 2, 3, 4],
            spare: None,
        };
        assert_eq!(r.next_u64(), 41943041);
        assert_eq!(r.next_u64(), 58720359);
        assert_eq!(r.next_u64(), 3588806011781223);
    }

    #[test]
    fn uniform_takes_the_top_53_bits_plus_one_over_2_to_the_53() {
        // The first output from (1, 2, 3, 4) is 41943041 = 2^25 + 2^23 + 1
        // (above); its top 53 of 64 bits are 2^14 + 2^12 = 20480.
        let mut r = Rng {
            s: [1, 2, 3, 4],
            spare: None,
        };
        assert_eq!(r.uniform(), 20481.0 / 9_007_199_254_740_992.0);
    }

    #[test]
    fn the_same_seed_gives_the_same_sequence_and_others_differ() {
        let (mut a, mut b, mut c) = (Rng::new(7), Rng::new(7), Rng::new(8));
        for _ in 0..100 {
            let x = a.normal();
            assert_eq!(x.to_bits(), b.normal().to_bits());
            assert_ne!(x.to_bits(), c.normal().to_bits());
        }
    }

    #[test]
    fn normals_have_mean_zero_and_unit_variance() {
        let mut r = Rng::new(2026);
        let n = 200_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let z = r.normal();
            sum += z;
            sq += z * z;
        }
        let mean = sum / n as Real;
        let var = sq / n as Real - mean * mean;
        // Standard errors: 1/√n ≈ 0.0022 for the mean, √(2/n) ≈ 0.0032 for the variance.
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.015, "variance {var}");
    }
}
