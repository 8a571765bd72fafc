//! Bad inputs, bad states and bad parameters give errors, never panics or
//! non-finite states, and a refused step changes nothing.

mod common;
use common::*;
use halfcar_core::params::Rule;
use halfcar_core::{
    Input, InputErrorKind, Params, Plant, Simulator, State, StepConfig, StepError, NQ,
};
use proptest::prelude::*;

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e3f64..1e3,
        1 => prop::num::f64::ANY,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-1e300),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn any_input_is_stepped_or_refused_without_change(u in prop::array::uniform6(any_f64())) {
        let model = default_model();
        let start = equilibrium_state(&model);
        let mut sim = Simulator::new(model, StepConfig::default(), start, Input::default()).unwrap();
        sim.step(&Input::rear_torque(300.0)).unwrap();
        let (before, outputs_before) = (*sim.state(), *sim.outputs());
        let input = Input::from_array(u);
        let valid = input.check(&StepConfig::default().limits).is_ok();
        match sim.step(&input) {
            Ok(()) => {
                prop_assert!(valid);
                prop_assert!(sim.state().first_non_finite().is_none());
            }
            Err(e) => {
                if valid {
                    // A valid but violent input may still be refused by the state check.
                    prop_assert!(matches!(e, StepError::NonFiniteState(_) | StepError::OutOfBounds(_) | StepError::Dynamics(_)));
                }
                prop_assert_eq!(*sim.state(), before);
                prop_assert_eq!(*sim.outputs(), outputs_before);
            }
        }
    }

    #[test]
    fn wild_finite_states_never_panic_or_go_non_finite(
        q in prop::array::uniform11(-1e4f64..1e4),
        qd in prop::array::uniform11(-1e4f64..1e4),
        s in prop::array::uniform2(-1e4f64..1e4),
    ) {
        let model = default_model();
        let state = State { q, qd, s };
        if let Ok(mut sim) = Simulator::new(model, StepConfig::default(), state, Input::default()) {
            for _ in 0..5 {
                let before = *sim.state();
                match sim.step(&Input::rear_torque(300.0)) {
                    Ok(()) => prop_assert!(sim.state().first_non_finite().is_none()),
                    Err(_) => { prop_assert_eq!(*sim.state(), before); break; }
                }
            }
        }
    }

    #[test]
    fn any_bad_parameter_is_named(index in 0..Params::FIELDS.len(), bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-1.0), Just(0.0), Just(1e12)]) {
        let info = Params::FIELDS[index];
        let mut p = Params::default();
        p.set(info.name, bad).unwrap();
        let should_fail = !bad.is_finite() || bad.abs() > 1e9 || match info.rule {
            Rule::Positive => bad <= 0.0,
            Rule::NonNegative => bad < 0.0,
            Rule::Finite | Rule::SmallAngle => false,
        };
        match halfcar_core::Model::new(p) {
            Err(e) => prop_assert_eq!(e.field, info.name),
            Ok(_) => prop_assert!(!should_fail, "{} = {} accepted", info.name, bad),
        }
    }
}

#[test]
fn refused_inputs_say_which_and_why() {
    let model = default_model();
    let mut sim = Simulator::new(
        model,
        StepConfig::default(),
        equilibrium_state(&model),
        Input::default(),
    )
    .unwrap();
    let e = sim
        .step(&Input {
            road_rate: [0.0, f64::NAN],
            ..Input::default()
        })
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "input refused: input eta_dot_R is not finite"
    );
    let e = sim.step(&Input::rear_torque(1e6)).unwrap_err();
    match e {
        StepError::Input(ie) => {
            assert_eq!(ie.index, 1);
            assert!(matches!(ie.kind, InputErrorKind::OutOfRange { limit } if limit == 5000.0));
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn bad_configurations_are_refused() {
    let model = default_model();
    let start = equilibrium_state(&model);
    for dt in [0.0, -1e-3, f64::NAN, 10.0] {
        let c = StepConfig {
            dt,
            ..StepConfig::default()
        };
        assert!(matches!(
            Simulator::new(model, c, start, Input::default()),
            Err(StepError::Config(_))
        ));
    }
    let c = StepConfig {
        substeps: 0,
        ..StepConfig::default()
    };
    assert!(matches!(
        Simulator::new(model, c, start, Input::default()),
        Err(StepError::Config(_))
    ));
    let mut bad = start;
    bad.qd[3] = f64::NAN;
    assert_eq!(
        Simulator::new(model, StepConfig::default(), bad, Input::default()).unwrap_err(),
        StepError::NonFiniteState(NQ + 3)
    );
}
