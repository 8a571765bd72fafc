//! Status codes (every entry point returns one) and the per-thread message
//! that says exactly what went wrong, like `errno` + `strerror`.

use std::cell::RefCell;
use std::ffi::{c_char, CStr};

/// Result of a call: `HALFCAR_OK` (0) or one of the errors below.
pub type HalfcarStatus = i32;

/// Success.
pub const HALFCAR_OK: HalfcarStatus = 0;
/// A required pointer argument was null.
pub const HALFCAR_NULL_POINTER: HalfcarStatus = 1;
/// A number was NaN or infinite.
pub const HALFCAR_NON_FINITE: HalfcarStatus = 2;
/// A parameter name is unknown or a parameter set was refused.
pub const HALFCAR_INVALID_PARAMETER: HalfcarStatus = 3;
/// Another argument is out of range (an index, a kind, `dt`, a count).
pub const HALFCAR_INVALID_ARGUMENT: HalfcarStatus = 4;
/// No static equilibrium was found.
pub const HALFCAR_NO_EQUILIBRIUM: HalfcarStatus = 5;
/// The step was refused (input out of range, non-finite result); the
/// simulation is unchanged.
pub const HALFCAR_STEP_REFUSED: HalfcarStatus = 6;
/// A caller buffer is too small for the result.
pub const HALFCAR_BUFFER_TOO_SMALL: HalfcarStatus = 7;
/// The feature is not available in this build (e.g. the linear plant).
pub const HALFCAR_UNSUPPORTED: HalfcarStatus = 8;
/// An internal error (a Rust panic, caught at the boundary). A bug.
pub const HALFCAR_INTERNAL_ERROR: HalfcarStatus = 9;
/// A state beyond the core's physical bounds: a step whose result would
/// leave them (the integration diverged; the message names the quantity
/// and a stable step) or a reset to such a state. Nothing changed.
pub const HALFCAR_OUT_OF_BOUNDS: HalfcarStatus = 10;
/// The handle is not live: destroyed already (detected for the 4096 most
/// recently destroyed handles) or not made by `halfcar_create`.
pub const HALFCAR_INVALID_HANDLE: HalfcarStatus = 11;

/// A failed call: its status and a message naming what is wrong.
#[derive(Debug)]
pub(crate) struct Error {
    pub status: HalfcarStatus,
    pub message: String,
}

impl Error {
    pub fn new(status: HalfcarStatus, message: impl Into<String>) -> Error {
        Error {
            status,
            message: message.into(),
        }
    }
}

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

pub(crate) fn set_last_error(message: &str) {
    LAST_ERROR.with(|m| {
        let mut m = m.borrow_mut();
        m.clear();
        m.push_str(message);
    });
}

pub(crate) fn last_error() -> String {
    LAST_ERROR.with(|m| m.borrow().clone())
}

/// Static, NUL-terminated description of a status code.
pub(crate) fn message(status: HalfcarStatus) -> &'static CStr {
    match status {
        HALFCAR_OK => c"ok",
        HALFCAR_NULL_POINTER => c"a required pointer argument is null",
        HALFCAR_NON_FINITE => c"a number is NaN or infinite",
        HALFCAR_INVALID_PARAMETER => c"invalid parameter",
        HALFCAR_INVALID_ARGUMENT => c"invalid argument",
        HALFCAR_NO_EQUILIBRIUM => c"no static equilibrium found",
        HALFCAR_STEP_REFUSED => c"step refused; the simulation is unchanged",
        HALFCAR_BUFFER_TOO_SMALL => c"buffer too small",
        HALFCAR_UNSUPPORTED => c"not supported by this build",
        HALFCAR_INTERNAL_ERROR => c"internal error (a bug in halfcar)",
        HALFCAR_OUT_OF_BOUNDS => c"state beyond the physical bounds; the simulation is unchanged",
        HALFCAR_INVALID_HANDLE => c"not a live handle (destroyed already?)",
        _ => c"unknown status code",
    }
}

/// Run `body` at the C boundary: catch any panic, record the message of an
/// error for `halfcar_last_error`, return the status.
pub(crate) fn guard(body: impl FnOnce() -> Result<(), Error>) -> HalfcarStatus {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)) {
        Ok(Ok(())) => HALFCAR_OK,
        Ok(Err(e)) => {
            set_last_error(&e.message);
            e.status
        }
        Err(_) => {
            set_last_error("internal error: a panic was caught at the C boundary");
            HALFCAR_INTERNAL_ERROR
        }
    }
}

/// Copy `text` with a terminating NUL into `buf` of `len` bytes.
///
/// # Safety
/// `buf` must be null or valid for `len` bytes of writes.
pub(crate) unsafe fn copy_out(text: &str, buf: *mut c_char, len: usize) -> Result<(), Error> {
    if buf.is_null() {
        return Err(Error::new(HALFCAR_NULL_POINTER, "buf is null"));
    }
    let bytes = text.as_bytes();
    if len < bytes.len() + 1 {
        return Err(Error::new(
            HALFCAR_BUFFER_TOO_SMALL,
            format!("buffer of {len} bytes, {} needed", bytes.len() + 1),
        ));
    }
    // SAFETY: the caller gives `len` writable bytes; we write len(text)+1 ≤ len.
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf.cast::<u8>(), bytes.len());
        *buf.add(bytes.len()) = 0;
    }
    Ok(())
}
