//! `defmt::Format` on the core's public types (feature `defmt`), exercised
//! on the host: a test logger collects the raw frames and every number of
//! the logged state must appear in them, in order, as its exact bytes.
//! (That the same derives build for the target is checked in
//! tests/embedded_qemu.rs; this crate is run by tests/embedded_defmt.rs.)

use halfcar_core::{equilibrium, Input, Model, Params, Plant, Simulator, StepConfig, StepError};
use std::sync::Mutex;

static BYTES: Mutex<Vec<u8>> = Mutex::new(Vec::new());

#[defmt::global_logger]
struct TestLogger;

// SAFETY: the only test in this binary logs from one thread; write appends
// under a mutex.
unsafe impl defmt::Logger for TestLogger {
    fn acquire() {}
    unsafe fn flush() {}
    unsafe fn release() {}
    unsafe fn write(bytes: &[u8]) {
        BYTES
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend_from_slice(bytes);
    }
}

defmt::timestamp!("{=u32}", 0);

fn take() -> Vec<u8> {
    std::mem::take(&mut *BYTES.lock().unwrap())
}

/// True if every needle occurs in `haystack`, in order, without overlap.
fn contains_in_order(haystack: &[u8], needles: &[[u8; 8]]) -> bool {
    let mut at = 0;
    for needle in needles {
        match haystack[at..].windows(8).position(|w| w == needle) {
            Some(i) => at += i + 8,
            None => return false,
        }
    }
    true
}

#[test]
fn format_writes_the_exact_numbers_of_state_and_outputs() {
    let model = Model::new(Params::default()).unwrap();
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    let mut sim = Simulator::new(model, StepConfig::default(), eq.state, Input::default()).unwrap();
    for _ in 0..20 {
        sim.step(&Input::rear_torque(300.0)).unwrap();
    }
    let state = *sim.state();

    take();
    defmt::println!("{}", state);
    let frame = take();
    let numbers: Vec<[u8; 8]> = state
        .q
        .iter()
        .chain(&state.qd)
        .chain(&state.s)
        .map(|v| v.to_le_bytes())
        .collect();
    assert!(
        contains_in_order(&frame, &numbers),
        "the State frame ({} bytes) lacks its numbers",
        frame.len()
    );
    // A different state must not match (the check can fail).
    let mut other = state;
    other.q[1] += 1.0;
    let other_numbers: Vec<[u8; 8]> = other.q.iter().map(|v| v.to_le_bytes()).collect();
    assert!(!contains_in_order(&frame, &other_numbers));

    defmt::println!("{}", sim.outputs());
    let frame = take();
    let speed = sim.outputs().speed.to_le_bytes();
    assert!(
        contains_in_order(&frame, &[speed]),
        "Outputs frame lacks the speed"
    );

    let refused = sim.step(&Input::rear_torque(f64::NAN)).unwrap_err();
    assert!(matches!(refused, StepError::Input(_)));
    defmt::println!("{}", refused);
    assert!(!take().is_empty(), "StepError wrote nothing");
}
