//! Eigenmodes of the linearized model (docs/model.md §8), on all eleven
//! coordinates (`theta_wF` is not pinned).
//!
//! - Undamped: `K φ = ω² M φ` through the Cholesky factor `M = L Lᵀ` and the
//!   symmetric eigenproblem of `L⁻¹ K_s L⁻ᵀ` (`K_s` the symmetric part of
//!   the finite-difference `K`). Shapes are mass-normalised (`φᵀ M φ = 1`).
//!   The eigenvalue of smallest magnitude is the rolling direction, reported
//!   as a rigid mode at 0 Hz.
//! - Damped: eigenvalues `λ` of `A` (real Schur form with an explicit
//!   tolerance and iteration cap), damped frequency `Im λ / 2π`, natural
//!   frequency `|λ| / 2π`, damping ratio `−Re λ / |λ|`. The two eigenvalues of
//!   smallest magnitude are the rolling mode (a double zero: position and
//!   velocity along the rolling direction) and are reported once, as rigid.
//!
//! Each mode carries its kinetic-energy fractions per coordinate,
//! `f_i = Re(φ̄_i (M φ)_i) / φᴴ M φ` (they sum to 1; off-diagonal mass
//! coupling can make a small one negative), which label it.

use crate::coords::NQ;
use crate::linear::{Linearization, NX};
use nalgebra::{Complex, SMatrix, SVector, Schur, SymmetricEigen};

/// What each coordinate's motion means, for mode labels.
pub const COORD_LABELS: [&str; NQ] = [
    "body pitch",
    "body surge",
    "body heave",
    "front wheel spin",
    "rear wheel spin",
    "front tire spin",
    "rear tire spin",
    "front tire hop",
    "rear tire hop",
    "rear suspension",
    "front suspension",
];

/// One undamped mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UndampedMode {
    /// Eigenvalue `ω²` [1/s²] as computed (≈ 0 for the rigid mode).
    pub omega_squared: f64,
    /// Frequency `ω / 2π` [Hz]; exactly 0 for the rigid mode.
    pub frequency_hz: f64,
    /// Mass-normalised shape over the 11 coordinates (largest energy entry positive).
    pub shape: [f64; NQ],
    /// Kinetic-energy fraction per coordinate (sums to 1).
    pub energy_fraction: [f64; NQ],
    /// The rolling direction (zero frequency).
    pub rigid: bool,
}

/// What kind of eigenvalue a damped mode has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DampedKind {
    /// A complex pair `σ ± jω_d` (reported once, `ω_d > 0`).
    Oscillatory,
    /// A real eigenvalue (overdamped motion; damping ratio 1 by the formula).
    Real,
    /// The rolling direction: the double zero eigenvalue.
    Rigid,
}

/// One damped mode (eigenvalue of `A`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DampedMode {
    /// Eigenvalue `λ` [1/s].
    pub eigenvalue: Complex<f64>,
    /// Damped frequency `Im λ / 2π` [Hz] (0 for real and rigid modes).
    pub frequency_hz: f64,
    /// Undamped natural frequency `|λ| / 2π` [Hz] (0 for the rigid mode).
    pub natural_frequency_hz: f64,
    /// Damping ratio `−Re λ / |λ|` (0 for the rigid mode).
    pub damping_ratio: f64,
    /// Kinetic-energy fraction per coordinate of the eigenvector's position part.
    pub energy_fraction: [f64; NQ],
    /// Oscillatory, real or rigid.
    pub kind: DampedKind,
}

/// Why a modal analysis failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ModalError {
    /// `M` is not positive definite.
    MassNotPositiveDefinite,
    /// The symmetric eigensolver did not converge within its cap.
    SymmetricEigenFailed,
    /// The real Schur decomposition of `A` did not converge within its cap.
    SchurFailed,
}

impl core::fmt::Display for ModalError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ModalError::MassNotPositiveDefinite => "mass matrix is not positive definite",
            ModalError::SymmetricEigenFailed => "symmetric eigenvalue iteration did not converge",
            ModalError::SchurFailed => "Schur decomposition of A did not converge",
        })
    }
}

impl core::error::Error for ModalError {}

/// `|z|` (num-complex's `norm` needs std).
pub(crate) fn cabs(z: Complex<f64>) -> f64 {
    libm::hypot(z.re, z.im)
}

/// The three coordinates with the largest energy fractions, largest first.
pub fn dominant(fraction: &[f64; NQ]) -> [(usize, f64); 3] {
    let mut idx: [usize; NQ] = core::array::from_fn(|i| i);
    idx.sort_unstable_by(|&a, &b| fraction[b].total_cmp(&fraction[a]));
    core::array::from_fn(|k| (idx[k], fraction[idx[k]]))
}

fn fractions_real(mass: &SMatrix<f64, NQ, NQ>, phi: &SVector<f64, NQ>) -> [f64; NQ] {
    let mphi = mass * phi;
    let total = phi.dot(&mphi);
    core::array::from_fn(|i| phi[i] * mphi[i] / total)
}

/// Undamped modes, ascending in `ω²` with the rigid mode first.
pub fn undamped(lin: &Linearization) -> Result<[UndampedMode; NQ], ModalError> {
    let chol = lin
        .mass
        .cholesky()
        .ok_or(ModalError::MassNotPositiveDefinite)?;
    let l = chol.l();
    let ks = (lin.stiffness + lin.stiffness.transpose()) * 0.5;
    // S = L⁻¹ K_s L⁻ᵀ
    let linv_k = l
        .solve_lower_triangular(&ks)
        .ok_or(ModalError::MassNotPositiveDefinite)?;
    let s = l
        .solve_lower_triangular(&linv_k.transpose())
        .ok_or(ModalError::MassNotPositiveDefinite)?;
    let s = (s + s.transpose()) * 0.5;
    let eig = SymmetricEigen::try_new(s, 1e-14, 1000).ok_or(ModalError::SymmetricEigenFailed)?;
    let mut order: [usize; NQ] = core::array::from_fn(|i| i);
    order.sort_unstable_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let rigid = (0..NQ)
        .min_by(|&a, &b| {
            eig.eigenvalues[a]
                .abs()
                .total_cmp(&eig.eigenvalues[b].abs())
        })
        .unwrap_or(0);
    let lt = l.transpose();
    let mut modes = [UndampedMode {
        omega_squared: 0.0,
        frequency_hz: 0.0,
        shape: [0.0; NQ],
        energy_fraction: [0.0; NQ],
        rigid: false,
    }; NQ];
    // rigid mode first, then the rest ascending
    let mut slot = 1;
    for &k in &order {
        let v: SVector<f64, NQ> = eig.eigenvectors.column(k).into_owned();
        let mut phi = lt
            .solve_upper_triangular(&v)
            .ok_or(ModalError::MassNotPositiveDefinite)?;
        let fraction = fractions_real(&lin.mass, &phi);
        let lead = dominant(&fraction)[0].0;
        if phi[lead] < 0.0 {
            phi = -phi;
        }
        let w2 = eig.eigenvalues[k];
        let mode = UndampedMode {
            omega_squared: w2,
            frequency_hz: if k == rigid {
                0.0
            } else {
                libm::sqrt(w2.max(0.0)) / (2.0 * core::f64::consts::PI)
            },
            shape: core::array::from_fn(|i| phi[i]),
            energy_fraction: fraction,
            rigid: k == rigid,
        };
        if k == rigid {
            modes[0] = mode;
        } else {
            modes[slot] = mode;
            slot += 1;
        }
    }
    Ok(modes)
}

/// Eigenvalues of `A`. Tries tighter tolerances first; `None` if none converge.
pub fn eigenvalues(a: &SMatrix<f64, NX, NX>) -> Option<SVector<Complex<f64>, NX>> {
    for (eps, cap) in [(1e-14, 500), (1e-12, 2000), (1e-10, 5000)] {
        if let Some(schur) = Schur::try_new(*a, eps, cap) {
            return Some(schur.complex_eigenvalues());
        }
    }
    None
}

/// Eigenvector position part for `λ` by two steps of inverse iteration.
fn position_shape(
    a: &SMatrix<f64, NX, NX>,
    lambda: Complex<f64>,
) -> Option<SVector<Complex<f64>, NQ>> {
    let shift = lambda + Complex::new(1.0, 1.0) * (1e-9 * cabs(lambda) + 1e-12);
    let mut m: SMatrix<Complex<f64>, NX, NX> = a.map(|v| Complex::new(v, 0.0));
    for i in 0..NX {
        m[(i, i)] -= shift;
    }
    let lu = m.lu();
    let mut v = SVector::<Complex<f64>, NX>::from_element(Complex::new(1.0, 0.0));
    for _ in 0..2 {
        v = lu.solve(&v)?;
        let n = v.norm();
        if !(n.is_finite() && n > 0.0) {
            return None;
        }
        v /= Complex::new(n, 0.0);
    }
    Some(v.fixed_rows::<NQ>(0).into_owned())
}

fn fractions_complex(mass: &SMatrix<f64, NQ, NQ>, phi: &SVector<Complex<f64>, NQ>) -> [f64; NQ] {
    let mc = mass.map(|v| Complex::new(v, 0.0));
    let mphi = mc * phi;
    let parts: [f64; NQ] = core::array::from_fn(|i| (phi[i].conj() * mphi[i]).re);
    let total: f64 = parts.iter().sum();
    core::array::from_fn(|i| parts[i] / total)
}

/// Damped modes: the rigid (rolling) mode first, then ascending in natural frequency.
pub fn damped(lin: &Linearization) -> Result<heapless::Vec<DampedMode, NX>, ModalError> {
    let lambdas = eigenvalues(&lin.a).ok_or(ModalError::SchurFailed)?;
    let mut by_size: [usize; NX] = core::array::from_fn(|i| i);
    by_size.sort_unstable_by(|&a, &b| cabs(lambdas[a]).total_cmp(&cabs(lambdas[b])));
    let rolling = Linearization::rolling_direction(lin.outputs.r0());
    let mut out: heapless::Vec<DampedMode, NX> = heapless::Vec::new();
    // Capacity NX is never exceeded: at most one entry per eigenvalue.
    let _ = out.push(DampedMode {
        eigenvalue: Complex::new(0.0, 0.0),
        frequency_hz: 0.0,
        natural_frequency_hz: 0.0,
        damping_ratio: 0.0,
        energy_fraction: fractions_real(&lin.mass, &SVector::from(rolling)),
        kind: DampedKind::Rigid,
    });
    let two_pi = 2.0 * core::f64::consts::PI;
    for &k in &by_size[2..] {
        let l = lambdas[k];
        if l.im < 0.0 {
            continue;
        }
        let kind = if l.im > 0.0 {
            DampedKind::Oscillatory
        } else {
            DampedKind::Real
        };
        let energy_fraction = position_shape(&lin.a, l)
            .map(|phi| fractions_complex(&lin.mass, &phi))
            .unwrap_or([f64::NAN; NQ]);
        let _ = out.push(DampedMode {
            eigenvalue: l,
            frequency_hz: l.im / two_pi,
            natural_frequency_hz: cabs(l) / two_pi,
            damping_ratio: -l.re / cabs(l),
            energy_fraction,
            kind,
        });
    }
    Ok(out)
}

/// Both analyses.
#[derive(Clone, Debug, PartialEq)]
pub struct Modes {
    /// Undamped modes (rigid first, then ascending).
    pub undamped: [UndampedMode; NQ],
    /// Damped modes (rigid first, then ascending in natural frequency).
    pub damped: heapless::Vec<DampedMode, NX>,
}

/// Undamped and damped modes of `lin`.
pub fn analyse(lin: &Linearization) -> Result<Modes, ModalError> {
    Ok(Modes {
        undamped: undamped(lin)?,
        damped: damped(lin)?,
    })
}
