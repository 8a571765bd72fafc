//! Shared helpers for the core's integration tests.
#![allow(dead_code)]

use halfcar_core::{equilibrium, ContactLaw, Input, Model, Params, State, NQ};

pub fn default_model() -> Model {
    Model::new(Params::default()).unwrap()
}

pub fn equilibrium_state(model: &Model) -> State {
    model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap()
        .state
}

/// Parameters with every damper, friction, drive and drag off; the tread
/// damping small (it cannot be zero) and friction huge so nothing slides.
pub fn conservative_params() -> Params {
    Params {
        c_c: 0.0,
        c_r: 0.0,
        c_tq: 0.0,
        c_s_f: 0.0,
        c_s_r: 0.0,
        c_b: 0.0,
        c_d: 0.0,
        c_x: 1e-6,
        mu: 1e6,
        ..Params::default()
    }
}

/// Gravity + elastic potential [J].
pub fn potential(model: &Model, state: &State) -> f64 {
    let eval = model
        .evaluate(state, &Input::default(), ContactLaw::Unilateral)
        .unwrap();
    let e = model.energy(state, &eval);
    e.gravity + e.elastic
}

/// Kinetic energy `½ q̇ᵀ M q̇` [J].
pub fn kinetic(model: &Model, state: &State) -> f64 {
    let eval = model
        .evaluate(state, &Input::default(), ContactLaw::Unilateral)
        .unwrap();
    model.energy(state, &eval).kinetic
}

/// Total mechanical energy [J].
pub fn energy(model: &Model, state: &State) -> f64 {
    let eval = model
        .evaluate(state, &Input::default(), ContactLaw::Unilateral)
        .unwrap();
    model.energy(state, &eval).total()
}

/// A small deterministic pseudo-random generator (xorshift) for test states.
pub struct Rng(pub u64);
impl Rng {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// A configuration near the equilibrium `q_eq`, perturbed by up to
    /// `angle` [rad] and `length` [m].
    pub fn near(&mut self, q_eq: &[f64; NQ], angle: f64, length: f64) -> [f64; NQ] {
        let units = halfcar_core::coords::COORD_UNITS;
        core::array::from_fn(|i| {
            let d = if units[i] == "m" { length } else { angle };
            q_eq[i] + self.uniform(-d, d)
        })
    }
}
