//! Elapsed core-clock ticks from SysTick (a 24-bit down-counter; its wraps
//! are counted in the SysTick exception).
//!
//! On QEMU with `-icount shift=0` every instruction takes 1 ns of virtual
//! time and the mps2 boards clock SysTick from their 25 MHz SYSCLK, so one
//! tick is 40 instructions (the host test does that conversion).

use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_rt::exception;

const RELOAD: u32 = 0x00FF_FFFF;
static WRAPS: AtomicU32 = AtomicU32::new(0);

/// A running SysTick.
pub struct Clock {
    _syst: SYST,
}

impl Clock {
    /// Start SysTick from the core clock, counting from 0.
    pub fn start(mut syst: SYST) -> Clock {
        syst.disable_counter();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RELOAD);
        syst.clear_current();
        WRAPS.store(0, Ordering::SeqCst);
        syst.enable_interrupt();
        syst.enable_counter();
        Clock { _syst: syst }
    }

    /// Ticks since `start`.
    pub fn ticks(&self) -> u64 {
        loop {
            let wraps = WRAPS.load(Ordering::SeqCst);
            let current = SYST::get_current();
            if WRAPS.load(Ordering::SeqCst) == wraps {
                return u64::from(wraps) * u64::from(RELOAD + 1) + u64::from(RELOAD - current);
            }
        }
    }
}

#[exception]
fn SysTick() {
    WRAPS.fetch_add(1, Ordering::SeqCst);
}
