//! Runtime CPU-feature dispatch for the linear step kernel.
//!
//! The kernel is `y = Σ_j col_j · z_j`, accumulated column by column from
//! `y = 0`: every row sees the same sequence of separate multiplies and adds
//! whatever the vector width, so a kernel vectorised across rows gives the
//! scalar code's bits (Rust never contracts `a * b + c` into an FMA).
//! The portable kernel is what `no_std` targets and the firmware run; on
//! x86_64 [`detect`] picks an AVX-512 or AVX build of the same code when the
//! CPU and the OS support it (cpuid and xgetbv, as
//! `std::is_x86_feature_detected!` does, without needing `std`).
//!
//! This is the only module of the core with `unsafe`: calling a
//! `#[target_feature]` function from code compiled without that feature, and
//! reading `xgetbv`. Each call is preceded by its check (cpuid, cached in an
//! atomic), so any [`Isa`] value is safe to pass: one this CPU lacks falls
//! back to the portable kernel.
#![allow(unsafe_code)]

/// An implementation of the linear step kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Isa {
    /// Plain Rust, compiled for the target's baseline features.
    #[default]
    Portable,
    /// The same code compiled with AVX (256-bit vectors), x86_64 only.
    Avx,
    /// The same code compiled with AVX-512F (512-bit vectors), x86_64 only.
    Avx512,
}

impl Isa {
    /// Short name (for benchmarks and logs).
    pub const fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx => "avx",
            Isa::Avx512 => "avx512",
        }
    }

    /// Whether this CPU can run the kernel `self`.
    pub fn is_supported(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx => x86::avx_usable(),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => x86::avx512_usable(),
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx | Isa::Avx512 => false,
        }
    }
}

/// The fastest kernel this CPU supports.
pub fn detect() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        if x86::avx512_usable() {
            return Isa::Avx512;
        }
        if x86::avx_usable() {
            return Isa::Avx;
        }
    }
    Isa::Portable
}

/// `y = Σ_j cols[j] · z[j]` with `z = (x, u)` (concatenated; columns beyond
/// its length are ignored), with the kernel `isa` (the portable one if this
/// CPU cannot run `isa`).
#[inline]
pub(crate) fn apply<const R: usize>(isa: Isa, cols: &[[f64; R]], x: &[f64], u: &[f64]) -> [f64; R] {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx => x86::apply_avx(cols, x, u),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => x86::apply_avx512(cols, x, u),
        _ => portable_kernel(cols, x, u),
    }
}

// Out of line, as the AVX kernel is: compiled on its own its register
// allocation does not depend on what the caller inlines around it.
#[inline(never)]
fn portable_kernel<const R: usize>(cols: &[[f64; R]], x: &[f64], u: &[f64]) -> [f64; R] {
    portable(cols, x, u)
}

/// The reference order of operations: column by column, each row a
/// multiply then an add.
#[inline(always)]
pub(crate) fn portable<const R: usize>(cols: &[[f64; R]], x: &[f64], u: &[f64]) -> [f64; R] {
    let mut y = [0.0; R];
    let add_column = |y: &mut [f64; R], col: &[f64; R], zj: f64| {
        for (yi, ci) in y.iter_mut().zip(col) {
            *yi += ci * zj;
        }
    };
    for (col, &zj) in cols.iter().zip(x) {
        add_column(&mut y, col, zj);
    }
    for (col, &zj) in cols.iter().skip(x.len()).zip(u) {
        add_column(&mut y, col, zj);
    }
    y
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use core::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
    use core::sync::atomic::{AtomicU8, Ordering};

    /// What the CPU and the OS support: 0 = not yet detected, then
    /// `DETECTED` with the `AVX` and `AVX512` bits.
    static FEATURES: AtomicU8 = AtomicU8::new(0);
    const DETECTED: u8 = 1;
    const AVX: u8 = 2;
    const AVX512: u8 = 4;

    fn features() -> u8 {
        match FEATURES.load(Ordering::Relaxed) {
            0 => {
                let f = DETECTED | probe();
                FEATURES.store(f, Ordering::Relaxed);
                f
            }
            f => f,
        }
    }

    /// AVX instructions exist and the OS saves the YMM registers.
    pub fn avx_usable() -> bool {
        features() & AVX != 0
    }

    /// AVX-512F instructions exist and the OS saves the ZMM and mask registers.
    pub fn avx512_usable() -> bool {
        features() & AVX512 != 0
    }

    fn probe() -> u8 {
        let max_leaf = __cpuid(0).eax;
        if max_leaf < 1 {
            return 0;
        }
        let ecx = __cpuid(1).ecx;
        let (osxsave, avx) = (ecx & (1 << 27) != 0, ecx & (1 << 28) != 0);
        if !(osxsave && avx) {
            return 0;
        }
        // SAFETY: cpuid says the OS enabled XSAVE (OSXSAVE), so `xgetbv` exists.
        let xcr0 = unsafe { xgetbv0() };
        // XMM (bit 1) and YMM (bit 2) state saved by the OS.
        if xcr0 & 0b110 != 0b110 {
            return 0;
        }
        // AVX-512F: leaf 7 EBX bit 16; opmask, ZMM_Hi256 and Hi16_ZMM state
        // (XCR0 bits 5 to 7) saved by the OS.
        let avx512f = max_leaf >= 7 && __cpuid_count(7, 0).ebx & (1 << 16) != 0;
        if avx512f && xcr0 & 0xe0 == 0xe0 {
            AVX | AVX512
        } else {
            AVX
        }
    }

    #[target_feature(enable = "xsave")]
    unsafe fn xgetbv0() -> u64 {
        _xgetbv(0)
    }

    #[target_feature(enable = "avx")]
    fn avx<const R: usize>(cols: &[[f64; R]], x: &[f64], u: &[f64]) -> [f64; R] {
        super::portable(cols, x, u)
    }

    #[target_feature(enable = "avx512f")]
    fn avx512<const R: usize>(cols: &[[f64; R]], x: &[f64], u: &[f64]) -> [f64; R] {
        super::portable(cols, x, u)
    }

    #[inline]
    pub fn apply_avx<const R: usize>(cols: &[[f64; R]], x: &[f64], u: &[f64]) -> [f64; R] {
        if avx_usable() {
            // SAFETY: the CPU has AVX and the OS saves its registers (checked
            // just above, cached after the first call).
            unsafe { avx(cols, x, u) }
        } else {
            super::portable(cols, x, u)
        }
    }

    #[inline]
    pub fn apply_avx512<const R: usize>(cols: &[[f64; R]], x: &[f64], u: &[f64]) -> [f64; R] {
        if avx512_usable() {
            // SAFETY: the CPU has AVX-512F and the OS saves its registers
            // (checked just above, cached after the first call).
            unsafe { avx512(cols, x, u) }
        } else {
            super::portable(cols, x, u)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_supported_kernel_gives_the_portable_bits() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..200 {
            let cols: [[f64; 26]; 28] = core::array::from_fn(|_| core::array::from_fn(|_| next()));
            let z: [f64; 28] = core::array::from_fn(|_| next() * 1e3);
            let reference = portable(&cols, &z, &[]);
            for isa in [Isa::Portable, Isa::Avx, Isa::Avx512] {
                if isa.is_supported() {
                    let y = apply(isa, &cols, &z[..22], &z[22..]);
                    assert!(y
                        .iter()
                        .zip(&reference)
                        .all(|(a, b)| a.to_bits() == b.to_bits()));
                }
            }
        }
    }
}
