//! Static equilibrium: residual, physics of the solution, stability, and
//! the behaviour from the source report's poor initial guesses.
// Coordinate-indexed loops over several arrays read clearer than iterators here.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use halfcar_core::coords::*;
use halfcar_core::{equilibrium, EquilibriumError, EquilibriumOptions, Stability, NQ};
use std::f64::consts::{FRAC_PI_2, PI};

#[test]
fn equilibrium_balances_the_weight_and_has_no_residual() {
    let model = default_model();
    let eq = model
        .equilibrium(
            &equilibrium::initial_position(),
            &EquilibriumOptions::default(),
        )
        .unwrap();
    let p = model.params();
    let weight = (p.m_f + 2.0 * (p.m_l + p.m_w + p.m_t)) * p.g;
    // Independent of the solver's own residual: the full net force (all 11
    // coordinates, unilateral contact) vanishes, and the tires carry the weight.
    let f = model.static_force(&eq.state.q, &eq.state.s);
    assert!(f.iter().all(|v| v.abs() < 1e-6), "net static force {f:?}");
    assert!((eq.normal_forces[0] + eq.normal_forces[1] - weight).abs() < 1e-6 * weight);
    // Moment balance about the frame centre fixes the split between the axles:
    // the rear hinge is further back, so the front carries more.
    assert!(eq.normal_forces[0] > eq.normal_forces[1]);
    assert!(eq.state.q[THETA_F].abs() < 0.01);
    assert!(eq.state.q[Y_F] < 0.25, "the car settles down");
    assert!(eq.iterations <= 10);
}

#[test]
fn equilibrium_is_stable_with_exactly_one_zero_stiffness_eigenvalue() {
    let model = default_model();
    let eq = equilibrium_state(&model);
    let k = model.stiffness(&eq);
    let st = Stability::of(&k).unwrap();
    let scale = st.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let near_zero = st
        .eigenvalues
        .iter()
        .filter(|v| v.abs() < 1e-9 * scale)
        .count();
    assert_eq!(near_zero, 1, "{:?}", st.eigenvalues);
    assert!(st.stable);
    assert!(
        st.asymmetry < 1e-8,
        "K should be symmetric at rest: {}",
        st.asymmetry
    );
    // The zero eigenvector is the rolling direction: x moves, wheels and tires turn by −Δx/r0.
    let r0 = model.params().r0;
    let mut roll = nalgebra::SVector::<f64, NQ>::zeros();
    roll[X_F] = 1.0;
    for i in [THETA_WF, THETA_WR, THETA_TF, THETA_TR] {
        roll[i] = -1.0 / r0;
    }
    let kr = k * roll;
    assert!(
        kr.amax() < 1e-6 * scale,
        "rolling costs no energy: K·roll = {kr}"
    );
}

#[test]
fn the_verdict_follows_the_signs_of_the_non_rolling_eigenvalues() {
    // K = Qᵀ diag(λ) Q with a random orthogonal Q: eigenvalues known exactly.
    let mut rng = Rng(3);
    let a = nalgebra::SMatrix::<f64, NQ, NQ>::from_fn(|_, _| rng.uniform(-1.0, 1.0));
    let q = a.qr().q();
    let mut lambdas = [1e3, 2e3, 5e3, 1e4, 3e4, 1e5, 4e5, 1e6, 2e6, 3e6, 0.0];
    let k = |l: &[f64; NQ]| {
        q.transpose()
            * nalgebra::SMatrix::<f64, NQ, NQ>::from_diagonal(&nalgebra::SVector::from(*l))
            * q
    };
    let st = Stability::of(&k(&lambdas)).unwrap();
    assert!(st.stable);
    assert!(st.eigenvalues[st.rolling_index].abs() < 1e-6);
    lambdas[3] = -1e4;
    let st = Stability::of(&k(&lambdas)).unwrap();
    assert!(
        !st.stable,
        "a negative stiffness direction must be unstable"
    );
    assert!((st.eigenvalues[0] + 1e4).abs() < 1e-6);
}

#[test]
fn poor_initial_guesses_converge_or_fail_clearly() {
    let model = default_model();
    let base = equilibrium::initial_position();
    let mut guesses = Vec::new();
    for pitch in [FRAC_PI_2, PI, -FRAC_PI_2] {
        let mut q = base;
        q[THETA_F] = pitch;
        guesses.push(q);
    }
    let mut high = base;
    high[Y_F] = 90.0;
    guesses.push(high);
    let mut high_all = base;
    high_all[Y_F] = 90.0;
    high_all[Y_TF] = 90.0;
    high_all[Y_TR] = 90.0;
    guesses.push(high_all);
    for q in guesses {
        let options = EquilibriumOptions {
            max_iterations: 100,
            ..Default::default()
        };
        match model.equilibrium(&q, &options) {
            Ok(eq) => {
                let f = model.static_force(&eq.state.q, &eq.state.s);
                assert!(
                    f.iter().all(|v| v.abs() < 1e-5),
                    "claimed equilibrium from {q:?} has net force {f:?}"
                );
                assert!(eq.normal_forces.iter().all(|n| *n > 0.0));
            }
            Err(e) => {
                let text = e.to_string();
                assert!(text.len() > 20, "unclear message {text:?}");
                if let EquilibriumError::NotConverged { iterations, .. } = e {
                    assert_eq!(iterations, 100);
                }
            }
        }
    }
    // Raising the car converges back to the same equilibrium.
    let eq = model
        .equilibrium(&high, &EquilibriumOptions::default())
        .unwrap();
    let reference = equilibrium_state(&model);
    for i in 0..NQ {
        assert!(
            (eq.state.q[i] - reference.q[i]).abs() < 1e-8,
            "{}: {} vs {}",
            COORD_NAMES[i],
            eq.state.q[i],
            reference.q[i]
        );
    }
}

#[test]
fn non_finite_guess_is_refused() {
    let model = default_model();
    let mut q = equilibrium::initial_position();
    q[4] = f64::NAN;
    assert_eq!(
        model.equilibrium(&q, &Default::default()).unwrap_err(),
        EquilibriumError::NonFiniteGuess(4)
    );
}

#[test]
fn an_upside_down_balance_is_refused_as_overturned_never_stable() {
    let model = default_model();
    // The frame turned by π with the links as at the start relative to it:
    // the model balances it on its wheels (no roof contact).
    let mut flipped = equilibrium::initial_position();
    flipped[THETA_F] = PI;
    flipped[BETA_F] = PI;
    flipped[BETA_R] = 2.0 * PI;
    let e = model
        .equilibrium(&flipped, &Default::default())
        .unwrap_err();
    assert!(
        matches!(e, EquilibriumError::Overturned { theta_f } if theta_f.cos() < 0.0),
        "{e:?}"
    );
    assert!(e.to_string().contains("overturned"), "{e}");
    // Only θ_f = π: the front tire ends in the air, or it is overturned.
    let mut pitched = equilibrium::initial_position();
    pitched[THETA_F] = PI;
    assert!(model.equilibrium(&pitched, &Default::default()).is_err());

    // Random starts: ±0.5 rad and ±0.5 m about the nominal start, the frame
    // pitch anywhere in ±4 rad. Whatever converges is upright and loaded.
    let base = equilibrium::initial_position();
    let mut rng = Rng(99);
    let (mut overturned, mut upright) = (0, 0);
    for _ in 0..300 {
        let mut q = rng.near(&base, 0.5, 0.5);
        q[THETA_F] = rng.uniform(-4.0, 4.0);
        match model.equilibrium(&q, &Default::default()) {
            Ok(eq) => {
                assert!(eq.state.q[THETA_F].cos() > 0.0, "from {q:?}");
                assert!(eq.normal_forces.iter().all(|n| *n > 0.0));
                upright += 1;
            }
            Err(EquilibriumError::Overturned { .. }) => overturned += 1,
            Err(_) => {}
        }
    }
    assert!(
        overturned > 0 && upright > 0,
        "{overturned} overturned, {upright} upright"
    );
}

#[test]
fn huge_tires_stall_at_the_rounding_floor_and_say_so() {
    // r0 = 1e6 m: the equilibrium lies at heights of 1e6 m, resolved to
    // 1.2e-10 m, times the contact stiffness 1.2e5 N/m: the residual
    // cannot go below ~1e-5 N, far above the tolerance 1e-7.
    let model = halfcar_core::Model::new(halfcar_core::Params {
        r0: 1e6,
        ..Default::default()
    })
    .unwrap();
    let e = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap_err();
    match e {
        EquilibriumError::RoundingFloor {
            residual, floor, ..
        } => {
            assert!(residual > 1e-7 && residual <= 16.0 * floor, "{e:?}");
        }
        other => panic!("{other:?}"),
    }
    let text = e.to_string();
    assert!(
        text.contains("rounding floor") && !text.contains("poor initial guess"),
        "{text}"
    );
}
