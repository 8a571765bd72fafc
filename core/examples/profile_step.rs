//! 10 000 RK4 steps of the standing start, for `valgrind --tool=callgrind`.
use halfcar_core::{equilibrium, Input, Model, Params, Plant, Simulator, StepConfig};
fn main() {
    let model = Model::new(Params::default()).unwrap();
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    let mut sim = Simulator::new(
        model,
        StepConfig::default(),
        eq.state,
        Input::rear_torque(300.0),
    )
    .unwrap();
    let n: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    for _ in 0..n {
        sim.step(&Input::rear_torque(300.0)).unwrap();
    }
    println!("{}", sim.outputs().speed);
}
