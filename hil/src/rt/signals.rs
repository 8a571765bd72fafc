//! A process-wide stop flag raised by SIGINT (Ctrl-C) and SIGTERM.
//!
//! iceoryx2 nodes are created with their own signal handling disabled, so
//! this is the only handler: the loop polls `stop_requested()` each cycle
//! and leaves through the normal path, which releases the shared memory.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Install the handlers for SIGINT and SIGTERM (idempotent).
pub fn install() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            libc::sigemptyset(&mut action.sa_mask);
            action.sa_flags = libc::SA_RESTART;
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

/// True once SIGINT or SIGTERM arrived (or `request_stop` was called).
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Raise the flag from inside the process (end of `--duration`, fatal error).
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}
