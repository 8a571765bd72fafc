//! Timing of the linear model: one `LinearPlant` step (goal < 100 ns
//! median) with the kernel chosen by CPU features and with the portable one,
//! linearization, ZOH discretization, a full modal analysis and one FRF
//! point; then the dispatched / portable step ratio measured side by side
//! (interleaved rounds in this run). Run: `cargo bench --bench linear`
//! (`HALFCAR_PARAMS=FILE` selects another car, as for the other benchmarks).

use criterion::{criterion_group, criterion_main, Criterion};
use halfcar_core::frf::{self, Excitation};
use halfcar_core::linear::{zero_order_hold, Isa};
use halfcar_core::{equilibrium, modal, Input, LinearPlant, Plant, StepConfig};
use std::hint::black_box;

#[path = "interleaved.rs"]
mod interleaved;
use interleaved::interleaved_medians;

fn benches(c: &mut Criterion) {
    let model = halfcar_sim::Sources::from_env()
        .load()
        .expect("parameter file")
        .model;
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    let lin = model.linearize(&eq.state).unwrap();
    let config = StepConfig::default();

    let mut plant = LinearPlant::new(&lin, config, eq.state, Input::default()).unwrap();
    // A road step without drive torque: the response stays bounded however
    // many steps criterion takes (a torque would spin the wheels of the
    // drag-free linear car past their bound in a long run).
    let input = Input {
        torque: [0.0; 2],
        road_height: [1e-4, 0.0],
        road_rate: [0.0; 2],
    };
    c.bench_function("linear/step (22 states, 6 inputs)", |b| {
        b.iter(|| plant.step(black_box(&input)).unwrap())
    });
    let mut portable = plant.clone();
    portable.set_kernel(Isa::Portable);
    c.bench_function("linear/step, portable kernel", |b| {
        b.iter(|| portable.step(black_box(&input)).unwrap())
    });
    side_by_side(&plant, &input);
    c.bench_function("linear/step + read outputs and energy", |b| {
        b.iter(|| {
            plant.step(black_box(&input)).unwrap();
            black_box(plant.outputs().speed)
        })
    });
    c.bench_function("linear/linearize at the equilibrium", |b| {
        b.iter(|| black_box(model.linearize(black_box(&eq.state)).unwrap()))
    });
    c.bench_function("linear/zero-order hold (28x28 expm)", |b| {
        b.iter(|| black_box(zero_order_hold(black_box(&lin.a), &lin.b, config.dt).unwrap()))
    });
    c.bench_function("linear/linearize + discretize (LinearPlant::new)", |b| {
        b.iter(|| {
            let lin = model.linearize(black_box(&eq.state)).unwrap();
            black_box(LinearPlant::new(&lin, config, eq.state, Input::default()).unwrap())
        })
    });
    c.bench_function("linear/modal analysis (undamped + damped + labels)", |b| {
        b.iter(|| black_box(modal::analyse(black_box(&lin)).unwrap()))
    });
    c.bench_function("linear/frf one frequency (all channels)", |b| {
        b.iter(|| black_box(frf::response(black_box(&lin), &Excitation::RoadBoth, 2.0).unwrap()))
    });
}

/// Median ns per step of every kernel this CPU supports, over 201
/// interleaved rounds of 2000 steps (short rounds: fewer of them hit by
/// other processes), and each one's ratio to the portable kernel.
fn side_by_side(plant: &LinearPlant, input: &Input) {
    let kernels: Vec<Isa> = [Isa::Portable, Isa::Avx, Isa::Avx512]
        .into_iter()
        .filter(|k| k.is_supported())
        .collect();
    let mut plants: Vec<LinearPlant> = kernels
        .iter()
        .map(|&k| {
            let mut p = plant.clone();
            p.set_kernel(k);
            p
        })
        .collect();
    let mut work: Vec<Box<dyn FnMut() + '_>> = plants
        .iter_mut()
        .map(|p| Box::new(move || p.step(black_box(input)).unwrap()) as Box<dyn FnMut()>)
        .collect();
    let mut refs: Vec<&mut dyn FnMut()> = work.iter_mut().map(|w| &mut **w as _).collect();
    let ns = interleaved_medians(&mut refs, 2_000, 201);
    println!("\nlinear step side by side (median of 201 interleaved rounds of 2000 steps):");
    for (k, t) in kernels.iter().zip(&ns) {
        println!(
            "  {:8} kernel {t:6.1} ns, {:.2}x the portable kernel",
            k.name(),
            t / ns[0]
        );
    }
    println!(
        "  detected: {}\n",
        halfcar_core::linear::dispatch::detect().name()
    );
}

criterion_group!(linear, benches);
criterion_main!(linear);
