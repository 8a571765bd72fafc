//! Every linear step kernel this CPU supports (the one chosen by CPU
//! features among them) gives exactly the bits of the portable kernel: the
//! same plant stepped each way over many random inputs, compared state by
//! state and output by output.

mod common;
use common::*;
use halfcar_core::linear::Isa;
use halfcar_core::{Input, LinearPlant, Plant, StepConfig};

#[test]
fn the_fastest_supported_kernel_is_chosen() {
    let model = default_model();
    let eq = equilibrium_state(&model);
    let lin = model.linearize(&eq).unwrap();
    let plant = LinearPlant::new(&lin, StepConfig::default(), eq, Input::default()).unwrap();
    println!("chosen kernel: {}", plant.kernel().name());
    #[cfg(target_arch = "x86_64")]
    let expected = if std::arch::is_x86_feature_detected!("avx512f") {
        Isa::Avx512
    } else if std::arch::is_x86_feature_detected!("avx") {
        Isa::Avx
    } else {
        Isa::Portable
    };
    #[cfg(not(target_arch = "x86_64"))]
    let expected = Isa::Portable;
    assert_eq!(plant.kernel(), expected);
}

#[test]
fn every_supported_kernel_steps_bit_identically_to_the_portable_one() {
    let vector = [Isa::Avx, Isa::Avx512];
    let supported: Vec<Isa> = vector.into_iter().filter(|k| k.is_supported()).collect();
    println!(
        "compared with the portable kernel: {:?}; not supported here: {:?}",
        supported,
        vector
            .iter()
            .filter(|k| !supported.contains(k))
            .collect::<Vec<_>>()
    );
    for isa in supported {
        compare_with_portable(isa);
    }
}

fn compare_with_portable(isa: Isa) {
    let model = default_model();
    let eq = equilibrium_state(&model);
    let lin = model.linearize(&eq).unwrap();
    let config = StepConfig::default();
    let mut dispatched = LinearPlant::new(&lin, config, eq, Input::default()).unwrap();
    assert!(dispatched.set_kernel(isa));
    let mut portable = dispatched.clone();
    assert!(portable.set_kernel(Isa::Portable));
    assert_eq!(portable.kernel(), Isa::Portable);
    let mut rng = Rng(0xfeed_beef);
    for step in 0..20_000 {
        // Random torques and road, held for a few steps at a time.
        let input = Input {
            // Zero mean: the car wanders but stays far inside the state bounds.
            torque: [rng.uniform(-200.0, 200.0), rng.uniform(-500.0, 500.0)],
            road_height: [rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02)],
            road_rate: [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
        };
        for _ in 0..1 + step % 3 {
            dispatched.step(&input).unwrap();
            portable.step(&input).unwrap();
        }
        let (a, b) = (dispatched.state(), portable.state());
        let bits = |s: &halfcar_core::State| {
            s.q.iter()
                .chain(&s.qd)
                .chain(&s.s)
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(a), bits(b), "{isa:?}: states differ at step {step}");
        if step % 97 == 0 {
            let (oa, ob) = (dispatched.outputs(), portable.outputs());
            let va = oa.values(a).map(f64::to_bits);
            let vb = ob.values(b).map(f64::to_bits);
            assert_eq!(va, vb, "{isa:?}: outputs differ at step {step}");
        }
    }
    // The run did move away from the equilibrium (not a comparison of zeros).
    assert!(dispatched.state().qd.iter().any(|v| v.abs() > 1e-3));
}
