//! Peak stack use by painting: fill the free stack with a pattern, run, then
//! find the lowest word that is no longer the pattern.
//!
//! cortex-m-rt puts the stack at the top of RAM (`_stack_start`, growing
//! down) and everything static below `__sheap`; the free stack is between.

use core::ptr::{addr_of, read_volatile, write_volatile};

const PAINT: u32 = 0xCCCC_CCCC;
/// Words below the current stack pointer left alone while painting (the
/// painting loop's own frame lives above the stack pointer, this is margin).
const MARGIN_WORDS: usize = 16;

extern "C" {
    static _stack_start: u32;
    static __sheap: u32;
}

fn bounds() -> (*mut u32, *mut u32) {
    // Only the addresses of the linker symbols are taken, never their values.
    (
        addr_of!(__sheap) as *mut u32,
        addr_of!(_stack_start) as *mut u32,
    )
}

/// Paint every free stack word below the current stack pointer.
#[inline(never)]
pub fn paint() {
    let (bottom, _) = bounds();
    let sp = cortex_m::register::msp::read() as *mut u32;
    let end = sp.wrapping_sub(MARGIN_WORDS);
    let mut p = bottom;
    while p < end {
        // SAFETY: [__sheap, sp - margin) is RAM that nothing uses: below
        // the live stack and above every static.
        unsafe { write_volatile(p, PAINT) };
        p = p.wrapping_add(1);
    }
}

/// Bytes of stack used since the start (the high-water mark), counted from
/// the top of RAM: the deepest word that lost its paint.
#[inline(never)]
pub fn peak() -> usize {
    let (bottom, top) = bounds();
    let mut p = bottom;
    // SAFETY: reads of RAM between the statics and the top of the stack.
    while p < top && unsafe { read_volatile(p) } == PAINT {
        p = p.wrapping_add(1);
    }
    top as usize - p as usize
}
