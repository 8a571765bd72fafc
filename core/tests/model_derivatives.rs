//! The hand-derived parts of the model against finite differences:
//! the conservative forces are minus the gradient of the potential energy,
//! the velocity terms are the Christoffel terms of `M(q)`, and `M(q)` is
//! symmetric positive definite everywhere.
// Coordinate-indexed loops over several arrays read clearer than iterators here.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use halfcar_core::coords::*;
use halfcar_core::{ContactLaw, ForceElement, Input, Params, State, NQ};

/// Central difference of `f` along coordinate `j` at `q`.
fn fd<F: Fn(&[f64; NQ]) -> f64>(f: F, q: &[f64; NQ], j: usize, h: f64) -> f64 {
    let (mut qp, mut qm) = (*q, *q);
    qp[j] += h;
    qm[j] -= h;
    (f(&qp) - f(&qm)) / (2.0 * h)
}

#[test]
fn static_forces_are_minus_the_potential_gradient() {
    let model = default_model();
    let eq = equilibrium_state(&model);
    let mut rng = Rng(0x5eed);
    let mut cases = 0;
    let mut beyond_stop = 0;
    // Also push the suspension beyond its bump and rebound stops.
    for (angle, length) in [(0.02, 0.005), (0.05, 0.01), (0.3, 0.02)] {
        for _ in 0..20 {
            let q = rng.near(&eq.q, angle, length);
            let state = State {
                q,
                qd: [0.0; NQ],
                s: eq.s,
            };
            let eval = model
                .evaluate(&state, &Input::default(), ContactLaw::Unilateral)
                .unwrap();
            // Held-closed contact and the unilateral potential agree while both tires press.
            if eval.contacts.iter().any(|c| c.penetration <= 0.0) {
                continue;
            }
            cases += 1;
            let psi = halfcar_core::Outputs::new(&model, &state, &eval, 0.0, 0).suspension_angle;
            if psi.iter().any(|p| p.abs() > model.params().psi_bump) {
                beyond_stop += 1;
            }
            let force = model.static_force(&q, &eq.s);
            for j in 0..NQ {
                let grad = fd(
                    |qq| {
                        potential(
                            &model,
                            &State {
                                q: *qq,
                                qd: [0.0; NQ],
                                s: eq.s,
                            },
                        )
                    },
                    &q,
                    j,
                    1e-7,
                );
                let scale = force[j].abs().max(1.0);
                assert!(
                    (force[j] + grad).abs() / scale < 1e-5,
                    "coordinate {} at {q:?}: Q = {}, -dV/dq = {}",
                    COORD_NAMES[j],
                    force[j],
                    -grad
                );
            }
        }
    }
    assert!(cases >= 30, "too few admissible states ({cases})");
    assert!(
        beyond_stop >= 5,
        "too few states beyond a bump/rebound stop ({beyond_stop})"
    );
}

#[test]
fn bump_stops_engage_in_the_tested_states() {
    // Guard for the test above: some tested states must be beyond a stop,
    // or the stop law would go unchecked.
    let model = default_model();
    let eq = equilibrium_state(&model);
    let mut q = eq.q;
    q[BETA_F] += 0.35; // front link far into bump
    let with_stop = model.static_force(&q, &eq.s)[BETA_F];
    let p = Params {
        k_bump: 0.0,
        ..Params::default()
    };
    let no_stop = halfcar_core::Model::new(p).unwrap().static_force(&q, &eq.s)[BETA_F];
    assert!(
        (with_stop - no_stop).abs() > 100.0,
        "bump stop has no effect: {with_stop} vs {no_stop}"
    );
}

#[test]
fn velocity_terms_are_the_christoffel_terms_of_the_mass_matrix() {
    let model = default_model();
    let eq = equilibrium_state(&model);
    let mut rng = Rng(42);
    for _ in 0..20 {
        let q = rng.near(&eq.q, 0.5, 0.1);
        let qd: [f64; NQ] = core::array::from_fn(|_| rng.uniform(-5.0, 5.0));
        let state = State { q, qd, s: eq.s };
        let minus_b = model.element_force(
            ForceElement::VelocityTerms,
            &state,
            &Input::default(),
            ContactLaw::Unilateral,
        );
        let m = |qq: &[f64; NQ], i: usize, j: usize| model.mass_matrix(qq).full()[(i, j)];
        let h = 1e-6;
        for i in 0..NQ {
            // b_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k
            let mut b = 0.0;
            for j in 0..NQ {
                for k in 0..NQ {
                    let dmij_dqk = fd(|qq| m(qq, i, j), &q, k, h);
                    let dmjk_dqi = fd(|qq| m(qq, j, k), &q, i, h);
                    b += (dmij_dqk - 0.5 * dmjk_dqi) * qd[j] * qd[k];
                }
            }
            let scale = b.abs().max(1e-3);
            assert!(
                (minus_b[i] + b).abs() / scale < 1e-5,
                "b[{i}]: model {} vs christoffel {}",
                -minus_b[i],
                b
            );
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_at_random_states() {
    let model = default_model();
    let mut rng = Rng(7);
    for _ in 0..500 {
        let q: [f64; NQ] = core::array::from_fn(|_| rng.uniform(-10.0, 10.0));
        let m = model.mass_matrix(&q).full();
        assert_eq!(m, m.transpose(), "M not symmetric at {q:?}");
        let eig = m.symmetric_eigen().eigenvalues;
        assert!(eig.min() > 0.0, "M not positive definite at {q:?}: {eig}");
    }
}

#[test]
fn generalized_forces_add_up_to_the_net_force() {
    let model = default_model();
    let eq = equilibrium_state(&model);
    let mut rng = Rng(99);
    let p = Params {
        wings: true,
        ..Params::default()
    };
    let winged = halfcar_core::Model::new(p).unwrap();
    for m in [model, winged] {
        for _ in 0..20 {
            let q = rng.near(&eq.q, 0.05, 0.01);
            let qd: [f64; NQ] = core::array::from_fn(|_| rng.uniform(-3.0, 3.0));
            let state = State { q, qd, s: eq.s };
            let input = Input {
                torque: [rng.uniform(-50.0, 50.0), rng.uniform(0.0, 300.0)],
                road_height: [0.001, -0.002],
                road_rate: [0.1, 0.0],
            };
            let eval = m.evaluate(&state, &input, ContactLaw::Unilateral).unwrap();
            let mut sum = [0.0; NQ];
            for el in ForceElement::ALL {
                let f = m.element_force(el, &state, &input, ContactLaw::Unilateral);
                for i in 0..NQ {
                    sum[i] += f[i];
                }
            }
            for i in 0..NQ {
                assert!(
                    (sum[i] - eval.net_force[i]).abs() <= 1e-9 * eval.net_force[i].abs().max(1.0)
                );
            }
            // M q̈ reproduces the net force.
            let mqdd = eval.mass.mul(&eval.qdd);
            for i in 0..NQ {
                assert!(
                    (mqdd[i] - eval.net_force[i]).abs() <= 1e-8 * eval.net_force[i].abs().max(1.0)
                );
            }
        }
    }
}

#[test]
fn wings_push_down_and_drag_only_when_on_and_moving() {
    let eq = equilibrium_state(&default_model());
    let mut state = eq;
    state.qd[X_F] = 20.0;
    let off = default_model();
    let on = halfcar_core::Model::new(Params {
        wings: true,
        ..Params::default()
    })
    .unwrap();
    let f_off = off.element_force(
        ForceElement::Wings,
        &state,
        &Input::default(),
        ContactLaw::Unilateral,
    );
    let f_on = on.element_force(
        ForceElement::Wings,
        &state,
        &Input::default(),
        ContactLaw::Unilateral,
    );
    assert!(f_off.iter().all(|v| *v == 0.0));
    let p = Params::default();
    let v2 = 400.0;
    assert!((f_on[Y_F] + (p.c_l_f + p.c_l_r) * v2).abs() < 1e-9);
    assert!((f_on[X_F] + (p.c_d_f + p.c_d_r) * v2).abs() < 1e-9);
    state.qd[X_F] = -20.0; // backwards: drag reverses, no downforce
    let back = on.element_force(
        ForceElement::Wings,
        &state,
        &Input::default(),
        ContactLaw::Unilateral,
    );
    assert!(back[Y_F].abs() < 1e-12 && back[X_F] > 0.0);
}
