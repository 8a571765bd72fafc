//! Matrix exponential by scaling and squaring with Padé approximants
//! (Higham, "The scaling and squaring method for the matrix exponential
//! revisited", SIAM J. Matrix Anal. Appl. 26(4), 2005, Algorithm 2.3), and
//! the exact zero-order-hold discretization built on it.
//!
//! nalgebra's `Matrix::exp` needs `std`; this works on the stack, without
//! allocation, for any fixed size.

use super::NX;
use crate::coords::NU;
use nalgebra::{Const, DimMin, SMatrix};

/// Why the exponential could not be computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ExpmError {
    /// The matrix has a non-finite entry.
    NonFinite,
    /// The Padé denominator `V − U` was singular (does not happen for finite
    /// input after scaling; reported rather than assumed).
    SingularDenominator,
}

impl core::fmt::Display for ExpmError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ExpmError::NonFinite => f.write_str("matrix exponential: non-finite entry"),
            ExpmError::SingularDenominator => {
                f.write_str("matrix exponential: Padé denominator is singular")
            }
        }
    }
}

impl core::error::Error for ExpmError {}

/// Largest 1-norm for which Padé degree 3, 5, 7, 9, 13 is accurate to unit
/// roundoff (Higham 2005, Table 2.3).
const THETA: [(usize, f64); 5] = [
    (3, 1.495_585_217_958_292e-2),
    (5, 2.539_398_330_063_23e-1),
    (7, 9.504_178_996_162_932e-1),
    (9, 2.097_847_961_257_068),
    (13, 5.371_920_351_148_152),
];

const B3: [f64; 4] = [120.0, 60.0, 12.0, 1.0];
const B5: [f64; 6] = [30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0];
const B7: [f64; 8] = [
    17_297_280.0,
    8_648_640.0,
    1_995_840.0,
    277_200.0,
    25_200.0,
    1_512.0,
    56.0,
    1.0,
];
const B9: [f64; 10] = [
    17_643_225_600.0,
    8_821_612_800.0,
    2_075_673_600.0,
    302_702_400.0,
    30_270_240.0,
    2_162_160.0,
    110_880.0,
    3_960.0,
    90.0,
    1.0,
];
const B13: [f64; 14] = [
    64_764_752_532_480_000.0,
    32_382_376_266_240_000.0,
    7_771_770_303_897_600.0,
    1_187_353_796_428_800.0,
    129_060_195_264_000.0,
    10_559_470_521_600.0,
    670_442_572_800.0,
    33_522_128_640.0,
    1_323_241_920.0,
    40_840_800.0,
    960_960.0,
    16_380.0,
    182.0,
    1.0,
];

/// Maximum absolute column sum.
pub fn norm1<const N: usize>(a: &SMatrix<f64, N, N>) -> f64 {
    a.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `e^A` for a square matrix `A`.
pub fn expm<const N: usize>(a: &SMatrix<f64, N, N>) -> Result<SMatrix<f64, N, N>, ExpmError>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    if a.iter().any(|v| !v.is_finite()) {
        return Err(ExpmError::NonFinite);
    }
    let id = SMatrix::<f64, N, N>::identity();
    let norm = norm1(a);
    let a2 = a * a;
    // Low degrees without scaling: U = A·Σ b_odd A^(k−1), V = Σ b_even A^k.
    for &(m, theta) in &THETA[..4] {
        if norm <= theta {
            let b: &[f64] = match m {
                3 => &B3,
                5 => &B5,
                7 => &B7,
                _ => &B9,
            };
            let mut u = id * b[1];
            let mut v = id * b[0];
            let mut power = id;
            for k in 1..=m / 2 {
                power *= a2;
                u += power * b[2 * k + 1];
                v += power * b[2 * k];
            }
            return pade_ratio(&(a * u), &v);
        }
    }
    // Degree 13 on A / 2^s, then square s times.
    let s = if norm > THETA[4].1 {
        libm::ceil(libm::log2(norm / THETA[4].1)) as i32
    } else {
        0
    };
    let scale = libm::exp2(-s as f64);
    let a1 = a * scale;
    let a2 = a2 * (scale * scale);
    let a4 = a2 * a2;
    let a6 = a4 * a2;
    let b = &B13;
    let u_inner =
        a6 * (a6 * b[13] + a4 * b[11] + a2 * b[9]) + a6 * b[7] + a4 * b[5] + a2 * b[3] + id * b[1];
    let u = a1 * u_inner;
    let v =
        a6 * (a6 * b[12] + a4 * b[10] + a2 * b[8]) + a6 * b[6] + a4 * b[4] + a2 * b[2] + id * b[0];
    let mut r = pade_ratio(&u, &v)?;
    for _ in 0..s {
        r = r * r;
    }
    if r.iter().any(|v| !v.is_finite()) {
        return Err(ExpmError::NonFinite);
    }
    Ok(r)
}

/// `(V − U)⁻¹ (V + U)`.
fn pade_ratio<const N: usize>(
    u: &SMatrix<f64, N, N>,
    v: &SMatrix<f64, N, N>,
) -> Result<SMatrix<f64, N, N>, ExpmError>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let mut r = v + u;
    if (v - u).lu().solve_mut(&mut r) {
        Ok(r)
    } else {
        Err(ExpmError::SingularDenominator)
    }
}

/// Exact zero-order-hold discretization of `ẋ = A x + B u` over `dt`:
/// `x[k+1] = A_d x[k] + B_d u[k]` with `A_d = e^{A dt}` and
/// `B_d = ∫₀^dt e^{Aτ} dτ B`, both read from the exponential of the
/// augmented matrix `[[A, B], [0, 0]]·dt` (Van Loan 1978).
pub fn zero_order_hold(
    a: &SMatrix<f64, NX, NX>,
    b: &SMatrix<f64, NX, NU>,
    dt: f64,
) -> Result<(SMatrix<f64, NX, NX>, SMatrix<f64, NX, NU>), ExpmError> {
    if !dt.is_finite() {
        return Err(ExpmError::NonFinite);
    }
    let mut aug = SMatrix::<f64, { NX + NU }, { NX + NU }>::zeros();
    aug.fixed_view_mut::<NX, NX>(0, 0).copy_from(&(a * dt));
    aug.fixed_view_mut::<NX, NU>(0, NX).copy_from(&(b * dt));
    let e = expm(&aug)?;
    Ok((
        e.fixed_view::<NX, NX>(0, 0).into_owned(),
        e.fixed_view::<NX, NU>(0, NX).into_owned(),
    ))
}
