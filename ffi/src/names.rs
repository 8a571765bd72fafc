//! Names and units of the coordinates, inputs and output channels as
//! static C strings (made once, valid for the life of the program).

use halfcar_core::coords::{COORD_NAMES, COORD_UNITS, INPUT_NAMES, INPUT_UNITS};
use halfcar_core::Outputs;
use std::ffi::{c_char, CString};
use std::sync::OnceLock;

/// Every table, NUL-terminated.
struct Tables {
    coord_names: Vec<CString>,
    coord_units: Vec<CString>,
    input_names: Vec<CString>,
    input_units: Vec<CString>,
    channel_names: Vec<CString>,
    channel_units: Vec<CString>,
}

fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let c = |items: &mut dyn Iterator<Item = &str>| -> Vec<CString> {
            items.map(|s| CString::new(s).unwrap_or_default()).collect()
        };
        Tables {
            coord_names: c(&mut COORD_NAMES.iter().copied()),
            coord_units: c(&mut COORD_UNITS.iter().copied()),
            input_names: c(&mut INPUT_NAMES.iter().copied()),
            input_units: c(&mut INPUT_UNITS.iter().copied()),
            channel_names: c(&mut Outputs::CHANNELS.iter().map(|ch| ch.name)),
            channel_units: c(&mut Outputs::CHANNELS.iter().map(|ch| ch.unit)),
        }
    })
}

fn entry(table: &[CString], index: usize) -> *const c_char {
    table.get(index).map_or(std::ptr::null(), |s| s.as_ptr())
}

/// Name of coordinate `index` of `q` and `qd` (`0 ≤ index < HALFCAR_NQ`:
/// `theta_f`, `x_f`, `y_f`, ...), a static string; NULL out of range.
#[no_mangle]
pub extern "C" fn halfcar_coordinate_name(index: usize) -> *const c_char {
    std::panic::catch_unwind(|| entry(&tables().coord_names, index)).unwrap_or(std::ptr::null())
}

/// SI unit of coordinate `index` (`rad` or `m`; its rate is per second),
/// a static string; NULL out of range.
#[no_mangle]
pub extern "C" fn halfcar_coordinate_unit(index: usize) -> *const c_char {
    std::panic::catch_unwind(|| entry(&tables().coord_units, index)).unwrap_or(std::ptr::null())
}

/// Name of input `index` (`0 ≤ index < HALFCAR_NU`: `T_F`, `T_R`,
/// `eta_F`, `eta_R`, `eta_dot_F`, `eta_dot_R`, the fields of
/// `HalfcarInput` in order), a static string; NULL out of range.
#[no_mangle]
pub extern "C" fn halfcar_input_name(index: usize) -> *const c_char {
    std::panic::catch_unwind(|| entry(&tables().input_names, index)).unwrap_or(std::ptr::null())
}

/// SI unit of input `index`, a static string; NULL out of range.
#[no_mangle]
pub extern "C" fn halfcar_input_unit(index: usize) -> *const c_char {
    std::panic::catch_unwind(|| entry(&tables().input_units, index)).unwrap_or(std::ptr::null())
}

/// Name of output channel `index` (`0 ≤ index < HALFCAR_N_OUTPUTS`, the
/// order of `halfcar_get_outputs`), a static string; NULL out of range.
#[no_mangle]
pub extern "C" fn halfcar_channel_name(index: usize) -> *const c_char {
    std::panic::catch_unwind(|| entry(&tables().channel_names, index)).unwrap_or(std::ptr::null())
}

/// SI unit of output channel `index` (`1` for flags and counts), a static
/// string; NULL out of range.
#[no_mangle]
pub extern "C" fn halfcar_channel_unit(index: usize) -> *const c_char {
    std::panic::catch_unwind(|| entry(&tables().channel_units, index)).unwrap_or(std::ptr::null())
}
