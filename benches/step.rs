//! Cost of the nonlinear model: one evaluation, one step of each integrator
//! at dt = 1 ms, and the whole 60 s standing start. Figures, not pass/fail.
//!
//! `cargo bench --bench step`. Besides criterion's report, prints a summary
//! with the median ns per step and the real-time factor.

use criterion::{criterion_group, Criterion, Throughput};
use halfcar_core::{
    equilibrium, ContactLaw, Input, Integrator, Model, Params, Plant, Simulator, State, StepConfig,
};
use std::hint::black_box;
use std::time::Instant;

fn setup() -> (Model, State) {
    let model = Model::new(Params::default()).unwrap();
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    (model, eq.state)
}

/// A simulator 2 s into the standing start (rear tire sliding, moving).
fn moving(integrator: Integrator) -> Simulator {
    let (model, start) = setup();
    let config = StepConfig {
        integrator,
        ..StepConfig::default()
    };
    let mut sim = Simulator::new(model, config, start, Input::rear_torque(300.0)).unwrap();
    for _ in 0..2000 {
        sim.step(&Input::rear_torque(300.0)).unwrap();
    }
    sim
}

fn benches(c: &mut Criterion) {
    let (model, _) = setup();
    let sim = moving(Integrator::Rk4);
    let state = *sim.state();
    let mut g = c.benchmark_group("nonlinear");
    g.throughput(Throughput::Elements(1));
    g.bench_function("evaluate", |b| {
        b.iter(|| {
            model.evaluate(
                black_box(&state),
                black_box(&Input::rear_torque(300.0)),
                ContactLaw::Unilateral,
            )
        })
    });
    for integrator in Integrator::ALL {
        let mut sim = moving(integrator);
        g.bench_function(format!("step/{}", integrator.name()), |b| {
            b.iter(|| sim.step(black_box(&Input::rear_torque(300.0))))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("standing-start");
    g.sample_size(10);
    g.bench_function("60 s, rk4, 1 ms", |b| {
        b.iter(|| {
            let (model, start) = setup();
            let mut sim = Simulator::new(
                model,
                StepConfig::default(),
                start,
                Input::rear_torque(300.0),
            )
            .unwrap();
            for _ in 0..60_000 {
                sim.step(&Input::rear_torque(300.0)).unwrap();
            }
            sim.outputs().speed
        })
    });
    g.finish();
}

/// Median over `rounds` of the mean ns per step over `steps` steps.
fn median_ns_per_step(integrator: Integrator, steps: u32, rounds: usize) -> f64 {
    let mut sim = moving(integrator);
    let mut samples: Vec<f64> = (0..rounds)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..steps {
                let _ = black_box(sim.step(black_box(&Input::rear_torque(300.0))));
            }
            t.elapsed().as_nanos() as f64 / steps as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[rounds / 2]
}

fn summary() {
    println!("\nsummary (median of 31 rounds; dt = 1 ms)");
    println!(
        "{:<26} {:>12} {:>16}",
        "integrator", "ns/step", "real-time factor"
    );
    for integrator in Integrator::ALL {
        let steps = if integrator == Integrator::LinearlyImplicitEuler {
            200
        } else {
            5000
        };
        let ns = median_ns_per_step(integrator, steps, 31);
        println!("{:<26} {:>12.1} {:>16.0}", integrator.name(), ns, 1e6 / ns);
    }
}

criterion_group!(group, benches);

fn main() {
    group();
    Criterion::default().configure_from_args().final_summary();
    summary();
}
