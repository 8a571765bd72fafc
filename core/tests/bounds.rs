//! Divergence is an error, not a result: a step never returns a state
//! beyond `StepConfig::bounds`, names the entry and suggests a stable
//! substep; runs and steps are bounded; overturning and lift-off are
//! reported as events.

mod common;
use common::*;
use halfcar_core::bounds::{entry_name, stiffest_mode};
use halfcar_core::coords::{THETA_F, X_F, Y_F, Y_TF, Y_TR};
use halfcar_core::{
    modal, AnyPlant, Input, Integrator, Plant, PlantKind, Simulator, State, StepConfig, StepError,
    MAX_RUN_STEPS, NQ,
};

fn config(integrator: Integrator, dt: f64) -> StepConfig {
    StepConfig {
        dt,
        integrator,
        ..StepConfig::default()
    }
}

/// Step until refused (at most `n` steps); every accepted state is within
/// the bounds and every output finite.
fn run_until_refused(plant: &mut dyn Plant, input: &Input, n: usize) -> Option<StepError> {
    for _ in 0..n {
        let before = *plant.state();
        let outputs_before = *plant.outputs();
        match plant.step(input) {
            Ok(()) => {
                let bounds = plant.config().bounds;
                assert_eq!(bounds.check(plant.state()), None);
                let o = plant.outputs();
                let values = o.values(plant.state());
                assert!(
                    values.iter().all(|v| v.is_finite()),
                    "non-finite output {values:?}"
                );
            }
            Err(e) => {
                assert_eq!(*plant.state(), before, "a refused step changed the state");
                assert_eq!(*plant.outputs(), outputs_before);
                return Some(e);
            }
        }
    }
    None
}

#[test]
fn the_stiffest_mode_estimate_bounds_the_linear_model_from_above() {
    let model = default_model();
    let lin = model.linearize_at_equilibrium().unwrap();
    let lambdas = modal::eigenvalues(&lin.a).unwrap();
    let largest = lambdas
        .iter()
        .map(|l| (l.re * l.re + l.im * l.im).sqrt())
        .fold(0.0, f64::max);
    let estimate = stiffest_mode(model.params());
    println!("largest |lambda| of A {largest:.1} 1/s, estimate {estimate:.1} rad/s");
    assert!(estimate >= largest, "{estimate} < {largest}");
    assert!(
        estimate < 1.3 * largest,
        "too conservative: {estimate} vs {largest}"
    );
}

#[test]
fn a_diverging_rk4_step_is_refused_with_the_entry_and_a_stable_substep() {
    let model = default_model();
    let eq = equilibrium_state(&model);
    // `halfcar simulate --dt 1`: once gave a final speed of -7.5e35 m/s.
    for (integrator, dt) in [(Integrator::Rk4, 1.0), (Integrator::SemiImplicitEuler, 0.5)] {
        let mut sim = Simulator::new(model, config(integrator, dt), eq, Input::default()).unwrap();
        let e = run_until_refused(&mut sim, &Input::rear_torque(300.0), 100)
            .unwrap_or_else(|| panic!("{} at dt = {dt} ran 100 steps", integrator.name()));
        let StepError::OutOfBounds(oob) = e else {
            panic!("{e:?}")
        };
        assert!(oob.value.is_finite() && oob.value.abs() > oob.bound);
        let hint = oob
            .stability
            .expect("a step's refusal carries the stability limit");
        assert_eq!(hint.integrator, integrator);
        assert!(!hint.is_stable());
        assert!(hint.substeps as f64 >= dt / hint.stable_substep);
        let text = e.to_string();
        let (prefix, name, unit) = entry_name(oob.index);
        assert!(text.contains(&format!("{prefix}{name}")), "{text}");
        assert!(
            text.contains(unit) && text.contains("substeps >="),
            "{text}"
        );
        println!("{}: {text}", integrator.name());
    }
}

#[test]
fn the_suggested_substeps_make_the_same_dt_stable() {
    let model = default_model();
    let eq = equilibrium_state(&model);
    for integrator in [Integrator::Rk4, Integrator::SemiImplicitEuler] {
        let dt = 0.05;
        let cfg = config(integrator, dt);
        let hint = match cfg.validate_for(&model) {
            Err(StepError::Unstable(hint)) => hint,
            other => panic!("{other:?}"),
        };
        let stable = StepConfig {
            substeps: hint.substeps as u32,
            ..cfg
        };
        stable.validate_for(&model).unwrap();
        let mut sim = Simulator::new(model, stable, eq, Input::default()).unwrap();
        // 2 s of the standing start.
        assert!(run_until_refused(&mut sim, &Input::rear_torque(300.0), 40).is_none());
        assert!(sim.outputs().speed > 1.0);
    }
    // The default step is within the limit, and the A-stable method has none.
    StepConfig::default().validate_for(&model).unwrap();
    config(Integrator::LinearlyImplicitEuler, 0.05)
        .validate_for(&model)
        .unwrap();
}

#[test]
fn a_start_state_beyond_the_bounds_is_refused_by_both_plants() {
    let model = default_model();
    let eq = equilibrium_state(&model);
    let mut far = eq;
    far.q[Y_F] = -1e152;
    let e = Simulator::new(model, StepConfig::default(), far, Input::default()).unwrap_err();
    assert!(
        matches!(e, StepError::OutOfBounds(o) if o.index == Y_F && o.stability.is_none()),
        "{e:?}"
    );
    assert!(e.to_string().contains("q.y_f"), "{e}");
    for kind in PlantKind::ALL {
        let mut plant =
            AnyPlant::new(kind, &model, StepConfig::default(), eq, Input::default()).unwrap();
        let e = plant.reset(far, Input::default(), 0.0).unwrap_err();
        assert!(matches!(e, StepError::OutOfBounds(_)), "{kind:?}: {e:?}");
        assert_eq!(plant.state(), &eq);
        assert!(AnyPlant::new(kind, &model, StepConfig::default(), far, Input::default()).is_err());
    }
}

#[test]
fn the_linear_plant_refuses_to_leave_the_bounds() {
    let model = default_model();
    let eq = equilibrium_state(&model);
    let mut fast = eq;
    fast.qd[X_F] = 149.9;
    let mut plant = AnyPlant::new(
        PlantKind::Linear,
        &model,
        StepConfig::default(),
        fast,
        Input::default(),
    )
    .unwrap();
    let e = run_until_refused(&mut plant, &Input::rear_torque(5000.0), 10_000)
        .expect("5000 N·m from 149.9 m/s passes 150 m/s");
    assert!(
        matches!(e, StepError::OutOfBounds(o) if o.index == NQ + X_F),
        "{e:?}"
    );
}

#[test]
fn steps_and_runs_are_bounded() {
    for dt in [5e-324, 1e-8, 0.0, -1e-3, 2.0, f64::NAN] {
        assert!(
            matches!(
                config(Integrator::Rk4, dt).validate(),
                Err(StepError::Config(_))
            ),
            "dt = {dt:e} accepted"
        );
    }
    let tiny_substeps = StepConfig {
        dt: 1e-4,
        substeps: 10_000,
        ..StepConfig::default()
    };
    assert!(tiny_substeps.validate().is_err(), "a 1e-8 s substep");
    let c = StepConfig::default();
    assert_eq!(c.steps_for(3.0), Ok(3000));
    assert_eq!(c.steps_for(0.0), Ok(0));
    assert!(c.steps_for(f64::INFINITY).is_err());
    assert!(c.steps_for(-1.0).is_err());
    let long = config(Integrator::Rk4, 1e-7).steps_for(1e3);
    assert!(
        matches!(long, Err(StepError::TooManySteps { max, .. }) if max == MAX_RUN_STEPS),
        "{long:?}"
    );
}

#[test]
fn a_fall_from_two_metres_is_an_airborne_event() {
    let model = default_model();
    let mut state = equilibrium_state(&model);
    for i in [Y_F, Y_TF, Y_TR] {
        state.q[i] += 2.0;
    }
    let mut sim = Simulator::new(model, StepConfig::default(), state, Input::default()).unwrap();
    for _ in 0..1000 {
        sim.step(&Input::default()).unwrap();
    }
    let events = sim.events();
    let at = events.airborne_at.expect("airborne");
    assert!((at - 0.5).abs() < 2e-3, "airborne at {at}");
    assert!(!events.overturned());
}

#[test]
fn a_flip_in_the_air_is_an_overturn_event_and_a_reset_clears_it() {
    let model = default_model();
    let eq = equilibrium_state(&model);
    let mut state = eq;
    for i in [Y_F, Y_TF, Y_TR] {
        state.q[i] += 5.0;
    }
    state.qd[THETA_F] = 10.0;
    let mut plant = AnyPlant::new(
        PlantKind::Nonlinear,
        &model,
        StepConfig::default(),
        state,
        Input::default(),
    )
    .unwrap();
    assert!(!plant.events().any());
    for _ in 0..300 {
        plant.step(&Input::default()).unwrap();
    }
    let at = plant.events().overturned_at.expect("overturned");
    // 90° at 10 rad/s (the pitch rate barely changes in the air).
    assert!(at > 0.14 && at < 0.18, "overturned at {at}");
    plant.reset(eq, Input::default(), 0.0).unwrap();
    assert!(!plant.events().any());
    // Upside down from the start.
    let mut upside_down = state;
    upside_down.q[THETA_F] = std::f64::consts::PI;
    upside_down.qd = [0.0; NQ];
    let sim = Simulator::new(model, StepConfig::default(), upside_down, Input::default()).unwrap();
    assert_eq!(sim.events().overturned_at, Some(0.0));
}

#[test]
fn wild_starts_never_return_a_state_beyond_the_bounds() {
    let model = default_model();
    let mut rng = Lcg(7);
    let mut refused = 0;
    for _ in 0..200 {
        let state = State {
            q: std::array::from_fn(|_| rng.uniform(-1e3, 1e3)),
            qd: std::array::from_fn(|_| rng.uniform(-100.0, 100.0)),
            s: std::array::from_fn(|_| rng.uniform(-1e3, 1e3)),
        };
        let Ok(mut sim) = Simulator::new(model, StepConfig::default(), state, Input::default())
        else {
            refused += 1;
            continue;
        };
        run_until_refused(&mut sim, &Input::rear_torque(300.0), 20);
    }
    assert!(refused < 200, "every start refused");
}

struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}
