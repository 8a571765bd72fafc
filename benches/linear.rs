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
    let input = Input {
        torque: [0.0, 1.0],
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
    side_by_side(&mut plant, &mut portable, &input);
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

/// Median ns per step of each plant over 201 interleaved rounds of 2000
/// steps (short rounds: fewer of them hit by other processes).
fn side_by_side(dispatched: &mut LinearPlant, portable: &mut LinearPlant, input: &Input) {
    let mut samples = [Vec::new(), Vec::new()];
    for _ in 0..201 {
        for (plant, s) in [&mut *dispatched, &mut *portable]
            .into_iter()
            .zip(&mut samples)
        {
            let t = std::time::Instant::now();
            for _ in 0..2_000 {
                plant.step(black_box(input)).unwrap();
            }
            s.push(t.elapsed().as_nanos() as f64 / 2_000.0);
        }
    }
    let [d, p] = samples.map(|mut s| {
        s.sort_by(f64::total_cmp);
        s[100]
    });
    println!(
        "\nlinear step side by side (median of 201 interleaved rounds): {} kernel {d:.1} ns, portable {p:.1} ns, ratio {:.2}\n",
        dispatched.kernel().name(),
        d / p
    );
}

criterion_group!(linear, benches);
criterion_main!(linear);
