//! The model against an independent symbolic derivation of docs/model.md
//! (SymPy, Lagrange's equations): one state with both tires sliding.
// Coordinate-indexed loops over several arrays read clearer than iterators here.
#![allow(clippy::needless_range_loop)]

use halfcar_core::{ContactLaw, ContactRegime, Input, Model, Params, State, NQ};
use serde_json::Value;

fn array<const N: usize>(v: &Value) -> [f64; N] {
    let a = v.as_array().expect("array");
    assert_eq!(a.len(), N);
    core::array::from_fn(|i| a[i].as_f64().expect("number"))
}

fn reference() -> (State, Input, Value) {
    let text = include_str!("data/reference-state.json");
    let v: Value = serde_json::from_str(text).unwrap();
    let state = State {
        q: array(&v["q"]),
        qd: array(&v["qd"]),
        s: array(&v["s"]),
    };
    let input = Input::from_array(array(&v["u"]));
    (state, input, v)
}

fn rel_err(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale
}

#[test]
fn mass_matrix_matches_symbolic_derivation() {
    let (state, _, v) = reference();
    let model = Model::new(Params::default()).unwrap();
    let m = model.mass_matrix(&state.q).full();
    let scale = 142.0;
    for i in 0..NQ {
        let row: [f64; NQ] = array(&v["mass_matrix"][i]);
        for j in 0..NQ {
            assert!(
                rel_err(m[(i, j)], row[j], scale) < 1e-13,
                "M[{i}][{j}] = {} vs {}",
                m[(i, j)],
                row[j]
            );
        }
    }
}

#[test]
fn accelerations_and_anchor_rates_match_symbolic_derivation() {
    let (state, input, v) = reference();
    let model = Model::new(Params::default()).unwrap();
    let eval = model
        .evaluate(&state, &input, ContactLaw::Unilateral)
        .unwrap();
    assert!(
        eval.contacts
            .iter()
            .all(|c| c.regime == ContactRegime::Sliding),
        "reference has both tires sliding"
    );
    let qdd: [f64; NQ] = array(&v["qdd"]);
    let sdot: [f64; 2] = array(&v["sdot"]);
    for i in 0..NQ {
        let scale = qdd[i].abs().max(1.0);
        assert!(
            rel_err(eval.qdd[i], qdd[i], scale) < 1e-11,
            "qdd[{i}] = {} vs {}",
            eval.qdd[i],
            qdd[i]
        );
    }
    for i in 0..2 {
        assert!(
            rel_err(eval.sdot[i], sdot[i], sdot[i].abs()) < 1e-11,
            "sdot[{i}] = {} vs {}",
            eval.sdot[i],
            sdot[i]
        );
    }
}
