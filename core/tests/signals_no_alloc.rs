//! A signal bench never touches the heap: every effect, on inputs and on
//! sensors, around a real step, counted with a counting global allocator.

mod common;
use common::*;
use halfcar_core::signals::{Activation, Dropout, Effect, Signal, SignalBench, Target};
use halfcar_core::{Input, Plant, Simulator, StepConfig};

#[test]
fn applying_every_effect_around_a_step_does_not_allocate() {
    let model = default_model();
    let start = equilibrium_state(&model);
    let mut sim = Simulator::new(model, StepConfig::default(), start, Input::default()).unwrap();
    let wheel = Target::by_name("wheel_speed_R").unwrap();
    let torque = Target::by_name("T_R").unwrap();
    let on = Activation::window(0.02, 0.15);
    let effects = [
        Effect::Replace(1.0),
        Effect::Add(1.0),
        Effect::Multiply(0.5),
        Effect::StuckAt(3.0),
        Effect::StuckLast,
        Effect::Offset(0.1),
        Effect::Gain(1.1),
        Effect::Noise {
            std_dev: 0.2,
            seed: 1,
        },
        Effect::Dropout(Dropout::Hold),
        Effect::Dropout(Dropout::Nan),
        Effect::Delay(10),
        Effect::Quantize(0.25),
        Effect::RateLimit(100.0),
    ];
    let mut bench: SignalBench<16, 16> = SignalBench::new();
    for e in effects {
        bench.add(Signal::new(wheel, e, on)).unwrap();
    }
    let cut = bench
        .add(Signal::new(
            torque,
            Effect::Multiply(0.5),
            Activation::Manual,
        ))
        .unwrap();
    let mut seen_sum = 0.0;
    let counts = allocation_counter::measure(|| {
        for i in 0..200 {
            bench.set_active(cut, i >= 100).unwrap();
            let mut input = Input::rear_torque(300.0);
            bench.apply_input(sim.time(), &mut input);
            sim.step(&input).unwrap();
            let truth = sim.outputs().values(sim.state());
            let seen = bench.apply_outputs(sim.time(), &truth);
            seen_sum += seen[8];
            core::hint::black_box(bench.active());
        }
    });
    assert_eq!(
        counts.count_total, 0,
        "allocated {} times",
        counts.count_total
    );
    assert!(seen_sum.is_nan(), "the NaN dropout did act");
    assert!(bench.active().contains(cut));
}
