//! The run that the firmware makes and the host repeats bit for bit: the
//! static equilibrium (`Model::static_equilibrium`), then the standing
//! start (300 N·m on the rear wheel, flat road, RK4 at 1 ms) for `STEPS`.
//!
//! `no_std` and dependent on `halfcar-core` alone, so the same file is the
//! firmware's logic and (through `#[path]`) the host test's reference.

use halfcar_core::{Input, Model, Params, Plant, Simulator, State, StepConfig};

/// Steps of the standing start (3 s of simulated time at 1 ms).
pub const STEPS: u32 = 3000;

/// Rear drive torque of the standing start [N·m].
pub const REAR_TORQUE: f64 = 300.0;

/// Where the run stopped, if it did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// The default parameters were refused.
    Params,
    /// No static equilibrium was found.
    Equilibrium,
    /// The simulator refused the start state.
    Start,
    /// The step with this index was refused.
    Step(u32),
}

/// The default model and its static equilibrium state.
#[inline(never)]
pub fn equilibrium() -> Result<(Model, State), Failure> {
    let model = Model::new(Params::default()).map_err(|_| Failure::Params)?;
    let eq = model
        .static_equilibrium()
        .map_err(|_| Failure::Equilibrium)?;
    Ok((model, eq.state))
}

/// `steps` RK4 steps of the standing start from `start`; the final state.
#[inline(never)]
pub fn standing_start(model: Model, start: State, steps: u32) -> Result<State, Failure> {
    let input = Input::rear_torque(REAR_TORQUE);
    let mut sim =
        Simulator::new(model, StepConfig::default(), start, input).map_err(|_| Failure::Start)?;
    // Through `dyn Plant`, as a HIL loop holds it (and so that the step is
    // one function with its own frame).
    let plant: &mut dyn Plant = &mut sim;
    for i in 0..steps {
        plant.step(&input).map_err(|_| Failure::Step(i))?;
    }
    Ok(*plant.state())
}

/// The state as its 24 numbers in `(q, q̇, s)` order.
pub fn values(state: &State) -> impl Iterator<Item = f64> + '_ {
    state.q.iter().chain(&state.qd).chain(&state.s).copied()
}

/// FNV-1a (64 bit) over the little-endian bytes of every `f64::to_bits` of
/// the state: equal checksums mean (barring a collision) equal bits.
pub fn checksum(state: &State) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for v in values(state) {
        for byte in v.to_bits().to_le_bytes() {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    hash
}
