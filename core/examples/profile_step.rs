//! Work for `valgrind --tool=callgrind`: `profile_step [MODE] [N]` runs N
//! (default 10 000) of one operation from the standing start's equilibrium.
//!
//! MODE is `step` (RK4 steps at 1 ms, the default), `evaluate` (one full
//! model evaluation), `reference` (the same through the per-element
//! reference path), `linear` (a `LinearPlant` step, kernel by CPU features)
//! or `linear-portable` (the same with the portable kernel). Instructions per operation: run with N and with 0 and
//! divide the difference of the totals by N (see docs/performance.md).
//! It also prints the wall time per operation on stderr.
use halfcar_core::linear::Isa;
use halfcar_core::{
    equilibrium, ContactLaw, Input, LinearPlant, Model, Params, Plant, Simulator, State, StepConfig,
};
use std::hint::black_box;

fn main() {
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_else(|| "step".into());
    let n: u32 = args.next().and_then(|a| a.parse().ok()).unwrap_or(10_000);
    let model = Model::new(Params::default()).unwrap();
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    let input = Input::rear_torque(300.0);
    let mut sim = Simulator::new(model, StepConfig::default(), eq.state, input).unwrap();
    // A moving state with the rear tire sliding (as in the benchmarks).
    for _ in 0..200 {
        sim.step(&input).unwrap();
    }
    let state: State = *sim.state();
    let start = std::time::Instant::now();
    match mode.as_str() {
        "step" => {
            for _ in 0..n {
                sim.step(black_box(&input)).unwrap();
            }
            println!("{}", sim.outputs().speed);
        }
        "evaluate" => {
            let mut acc = 0.0;
            for _ in 0..n {
                let e =
                    model.evaluate(black_box(&state), black_box(&input), ContactLaw::Unilateral);
                acc += e.unwrap().qdd[1];
            }
            println!("{acc}");
        }
        "reference" => {
            let mut acc = 0.0;
            for _ in 0..n {
                let e = model.evaluate_reference(
                    black_box(&state),
                    black_box(&input),
                    ContactLaw::Unilateral,
                );
                acc += e.unwrap().qdd[1];
            }
            println!("{acc}");
        }
        "linear" | "linear-portable" => {
            let lin = model.linearize(&eq.state).unwrap();
            let config = StepConfig::default();
            let mut plant = LinearPlant::new(&lin, config, eq.state, Input::default()).unwrap();
            if mode == "linear-portable" {
                plant.set_kernel(Isa::Portable);
            }
            for _ in 0..n {
                plant.step(black_box(&input)).unwrap();
            }
            println!("{}", plant.outputs().speed);
        }
        other => {
            panic!("unknown mode {other} (step, evaluate, reference, linear, linear-portable)")
        }
    }
    // Wall time per operation, for quick side-by-side runs (not for callgrind).
    let ns = start.elapsed().as_nanos() as f64 / f64::from(n.max(1));
    eprintln!("{mode}: {ns:.1} ns per operation");
}
