//! The cost of `halfcar_step_signals` against `halfcar_step`, for
//! instruction counts under callgrind (printed, never asserted):
//!
//! ```sh
//! cargo build --release -p halfcar-ffi --example step_cost
//! valgrind --tool=callgrind --toggle-collect=halfcar_step_signals \
//!     target/release/examples/step_cost SENSORS INPUTS STEPS
//! valgrind --tool=callgrind --toggle-collect=halfcar_step \
//!     target/release/examples/step_cost SENSORS INPUTS STEPS
//! ```
//!
//! `SENSORS` offsets on sensors and `INPUTS` gains on the rear torque (at
//! most `HALFCAR_MAX_SIGNALS` together), then `STEPS` steps of each entry
//! point on its own simulation; it prints the wall-clock time per step of
//! each (one run, a loaded machine: compare the instruction counts).

use halfcar_ffi::*;
use std::time::Instant;

fn ok(status: HalfcarStatus, what: &str) {
    assert_eq!(status, HALFCAR_OK, "{what}");
}

fn sim(sensors: usize, inputs: usize) -> *mut HalfcarSim {
    let mut sim = std::ptr::null_mut();
    // SAFETY: valid pointers and NUL-terminated names throughout.
    unsafe {
        ok(
            halfcar_create(
                HALFCAR_PLANT_NONLINEAR,
                1e-3,
                std::ptr::null(),
                std::ptr::null(),
                0,
                &mut sim,
            ),
            "create",
        );
        ok(halfcar_equilibrium(sim), "equilibrium");
        let mut id = 0;
        for (n, target, effect, value) in [
            (sensors, c"pitch_rate", HALFCAR_EFFECT_OFFSET, 0.01),
            (inputs, c"u.T_R", HALFCAR_EFFECT_GAIN, 1.0),
        ] {
            for _ in 0..n {
                let end = f64::INFINITY;
                let status =
                    halfcar_signal_add(sim, target.as_ptr(), effect, value, 0, 0.0, end, &mut id);
                ok(status, "add a signal");
            }
        }
    }
    sim
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("SENSORS INPUTS STEPS: whole numbers"))
        .collect();
    let [sensors, inputs, steps] = args[..] else {
        panic!("usage: step_cost SENSORS INPUTS STEPS");
    };
    let input = HalfcarInput {
        torque: [0.0, 300.0],
        ..Default::default()
    };
    let (mut faulted, mut truth) = ([0.0; HALFCAR_N_OUTPUTS], [0.0; HALFCAR_N_OUTPUTS]);
    let (plain, signalled) = (sim(sensors, inputs), sim(sensors, inputs));
    let start = Instant::now();
    for _ in 0..steps {
        // SAFETY: a live handle.
        ok(unsafe { halfcar_step(plain, &input) }, "step");
    }
    let per_step = start.elapsed().as_nanos() as f64 / steps as f64;
    let start = Instant::now();
    for _ in 0..steps {
        let (f, t) = (faulted.as_mut_ptr(), truth.as_mut_ptr());
        // SAFETY: a live handle, buffers of HALFCAR_N_OUTPUTS doubles.
        ok(
            unsafe { halfcar_step_signals(signalled, &input, f, t, HALFCAR_N_OUTPUTS) },
            "step",
        );
    }
    let per_signalled = start.elapsed().as_nanos() as f64 / steps as f64;
    println!(
        "{sensors} sensor + {inputs} input signals, {steps} steps: halfcar_step {per_step:.0} ns, \
         halfcar_step_signals {per_signalled:.0} ns per step (ratio {:.2})",
        per_signalled / per_step
    );
    // SAFETY: live handles, destroyed once.
    unsafe {
        ok(halfcar_destroy(plain), "destroy");
        ok(halfcar_destroy(signalled), "destroy");
    }
}
