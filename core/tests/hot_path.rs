//! The integrators' fused hot path (`Model::evaluate`) against the
//! per-element reference path (`Model::evaluate_reference`): the same
//! generalized force, accelerations and anchor rates to rounding, at random
//! states with tires sticking, sliding and off the ground, suspensions
//! beyond their bump and rebound stops, wings on and off, both contact laws.

mod common;
use common::*;
use halfcar_core::coords::{COORD_NAMES, NQ};
use halfcar_core::{ContactLaw, ContactRegime, ForceElement, Input, Model, Params, State};

/// Relative agreement required, on the scale of the terms that add up.
const TOL: f64 = 1e-12;

#[derive(Default)]
struct Seen {
    airborne: usize,
    sliding: usize,
    sticking: usize,
    beyond_stop: usize,
    worst_force: f64,
    worst_qdd: f64,
    worst_sdot: f64,
}

fn random_state(rng: &mut Rng, eq: &State) -> (State, Input) {
    let angle = [0.02, 0.1, 0.3][(rng.uniform(0.0, 3.0) as usize).min(2)];
    let mut q = rng.near(&eq.q, angle, 0.02);
    // Lift a tire off the road now and then (r0 = 0.22 above a road at 0).
    for yt in [7, 8] {
        q[yt] = eq.q[yt] + rng.uniform(-0.02, 0.03);
    }
    let qd: [f64; NQ] = core::array::from_fn(|i| match i {
        1 => rng.uniform(-5.0, 40.0),
        3..=6 => rng.uniform(-150.0, 20.0),
        _ => rng.uniform(-3.0, 3.0),
    });
    let mut state = State::at_rest(&default_model(), q);
    state.qd = qd;
    // Deflect the tread up to ±10 mm: past the friction limit it slides.
    for s in &mut state.s {
        *s += rng.uniform(-0.01, 0.01);
    }
    let input = Input {
        torque: [rng.uniform(-300.0, 300.0), rng.uniform(-500.0, 1000.0)],
        road_height: [rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01)],
        road_rate: [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)],
    };
    (state, input)
}

fn compare(model: &Model, state: &State, input: &Input, law: ContactLaw, seen: &mut Seen) {
    let Ok(reference) = model.evaluate_reference(state, input, law) else {
        panic!("reference evaluation failed at {state:?}")
    };
    let hot = model
        .evaluate(state, input, law)
        .expect("hot path evaluation");
    // Scale of each generalized force: the sum of the magnitudes of its terms.
    let mut scale = [0.0; NQ];
    for el in ForceElement::ALL {
        let f = model.element_force(el, state, input, law);
        for i in 0..NQ {
            scale[i] += f[i].abs();
        }
    }
    // Scale of each acceleration: what those force magnitudes would cause alone.
    let inv = reference.mass.full().try_inverse().expect("M invertible");
    let mut scale_qdd = [0.0; NQ];
    for i in 0..NQ {
        for j in 0..NQ {
            scale_qdd[i] += (inv[(i, j)] * scale[j]).abs();
        }
    }
    for i in 0..NQ {
        let e = (hot.net_force[i] - reference.net_force[i]).abs() / scale[i].max(1e-300);
        seen.worst_force = seen.worst_force.max(e);
        assert!(
            e <= TOL,
            "Q - b [{}]: hot {} vs reference {} (scale {}) at {state:?} {input:?} {law:?}",
            COORD_NAMES[i],
            hot.net_force[i],
            reference.net_force[i],
            scale[i]
        );
        let e = (hot.qdd[i] - reference.qdd[i]).abs() / scale_qdd[i].max(1e-300);
        seen.worst_qdd = seen.worst_qdd.max(e);
        assert!(
            e <= TOL,
            "qdd[{}]: hot {} vs reference {} (scale {}) at {state:?} {input:?} {law:?}",
            COORD_NAMES[i],
            hot.qdd[i],
            reference.qdd[i],
            scale_qdd[i]
        );
    }
    // The mass matrices agree entry by entry.
    let (mh, mr) = (hot.mass.full(), reference.mass.full());
    for i in 0..NQ {
        for j in 0..NQ {
            assert!(
                (mh[(i, j)] - mr[(i, j)]).abs() <= TOL * (mr[(i, i)] * mr[(j, j)]).sqrt(),
                "M[{i}][{j}]: {} vs {}",
                mh[(i, j)],
                mr[(i, j)]
            );
        }
    }
    // Contacts are the same code on the same kinematics: the same bits.
    assert_eq!(hot.contacts, reference.contacts);
    for k in 0..2 {
        let c = &reference.contacts[k];
        // ṡ = v_c + (k_x e + F_x)/c_x: its terms set the scale.
        let p = model.params();
        let s = c.slip_velocity.abs()
            + (p.k_x * c.tread_deflection.abs() + c.longitudinal_force.abs()) / p.c_x;
        let e = (hot.sdot[k] - reference.sdot[k]).abs() / s.max(1e-300);
        seen.worst_sdot = seen.worst_sdot.max(e);
        assert!(
            e <= TOL,
            "sdot[{k}]: {} vs {}",
            hot.sdot[k],
            reference.sdot[k]
        );
        match c.regime {
            ContactRegime::Airborne => seen.airborne += 1,
            ContactRegime::Sliding => seen.sliding += 1,
            ContactRegime::Sticking => seen.sticking += 1,
        }
    }
    let psi = halfcar_core::Outputs::new(model, state, &reference, 0.0, 0).suspension_angle;
    if psi.iter().any(|p| p.abs() > model.params().psi_bump) {
        seen.beyond_stop += 1;
    }
}

#[test]
fn hot_path_equals_reference_path_at_random_states() {
    let plain = default_model();
    let winged = Model::new(Params {
        wings: true,
        ..Params::default()
    })
    .unwrap();
    let eq = equilibrium_state(&plain);
    let mut rng = Rng(0x0ddba11);
    let mut seen = Seen::default();
    for model in [plain, winged] {
        for law in [ContactLaw::Unilateral, ContactLaw::ClosedSticking] {
            for _ in 0..500 {
                let (state, input) = random_state(&mut rng, &eq);
                compare(&model, &state, &input, law, &mut seen);
            }
        }
    }
    println!(
        "worst relative differences: Q - b {:.1e}, qdd {:.1e}, sdot {:.1e}",
        seen.worst_force, seen.worst_qdd, seen.worst_sdot
    );
    assert!(
        seen.airborne >= 100,
        "too few lifted tires ({})",
        seen.airborne
    );
    assert!(
        seen.sliding >= 100,
        "too few sliding tires ({})",
        seen.sliding
    );
    assert!(
        seen.sticking >= 100,
        "too few sticking tires ({})",
        seen.sticking
    );
    assert!(
        seen.beyond_stop >= 100,
        "too few states beyond a stop ({})",
        seen.beyond_stop
    );
}

#[test]
fn hot_path_mass_matrix_matches_the_reference_assembly() {
    // `evaluate` stores the fused path's M; `mass_matrix` assembles it body
    // by body. Far from the equilibrium too (any angles).
    let model = default_model();
    let mut rng = Rng(11);
    for _ in 0..300 {
        let q: [f64; NQ] = core::array::from_fn(|_| rng.uniform(-10.0, 10.0));
        let state = State::at_rest(&model, q);
        let hot = model
            .evaluate(&state, &Input::default(), ContactLaw::ClosedSticking)
            .unwrap()
            .mass
            .full();
        let reference = model.mass_matrix(&q).full();
        assert_eq!(hot, hot.transpose());
        for i in 0..NQ {
            for j in 0..NQ {
                let scale = (reference[(i, i)] * reference[(j, j)]).sqrt();
                assert!((hot[(i, j)] - reference[(i, j)]).abs() <= TOL * scale);
            }
        }
    }
}
