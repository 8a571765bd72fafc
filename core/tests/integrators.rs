//! Fixed-step integrators against physics and a high-accuracy reference.

mod common;
use common::*;
use halfcar_core::coords::*;
use halfcar_core::{ContactLaw, Input, Integrator, Model, Plant, Simulator, State, StepConfig};

/// Conservative car, at its equilibrium, given a heave, pitch and forward
/// kick with the wheels rolling, so every coordinate moves but the tires
/// stay on the ground.
fn kicked(model: &Model) -> State {
    let mut s = equilibrium_state(model);
    let v = 5.0;
    s.qd[X_F] = v;
    s.qd[Y_F] = 0.15;
    s.qd[THETA_F] = 0.3;
    for i in [THETA_WF, THETA_WR, THETA_TF, THETA_TR] {
        s.qd[i] = -v / model.params().r0;
    }
    s.qd[BETA_F] = 0.5;
    s
}

fn run(
    model: Model,
    method: Integrator,
    dt: f64,
    state: State,
    duration: f64,
) -> (Vec<f64>, State) {
    let config = StepConfig {
        dt,
        integrator: method,
        ..StepConfig::default()
    };
    let mut sim = Simulator::new(model, config, state, Input::default()).unwrap();
    let mut energies = vec![sim.outputs().energy.total()];
    let steps = (duration / dt).round() as usize;
    for _ in 0..steps {
        sim.step(&Input::default()).unwrap();
        let o = sim.outputs();
        assert!(
            o.normal_force.iter().all(|f| *f > 0.0),
            "a tire left the ground: the energy check needs contact"
        );
        energies.push(o.energy.total());
    }
    (energies, *sim.state())
}

#[test]
fn rk4_conserves_energy_with_dissipation_off() {
    let model = Model::new(conservative_params()).unwrap();
    let state = kicked(&model);
    let (e, _) = run(model, Integrator::Rk4, 1e-4, state, 2.0);
    let kinetic0 = kinetic(&model, &state);
    let drift = e.iter().map(|v| (v - e[0]).abs()).fold(0.0, f64::max);
    println!("RK4 dt = 0.1 ms, 2 s: max |E - E0| = {drift:.3e} J of kinetic {kinetic0:.1} J ({:.2e} relative)", drift / kinetic0);
    assert!(drift / kinetic0 < 1e-7, "RK4 energy drift {drift} J");
}

#[test]
fn semi_implicit_euler_energy_error_stays_bounded() {
    let model = Model::new(conservative_params()).unwrap();
    let state = kicked(&model);
    let (e, _) = run(model, Integrator::SemiImplicitEuler, 1e-4, state, 4.0);
    let kinetic0 = kinetic(&model, &state);
    let half = e.len() / 2;
    let err = |s: &[f64]| s.iter().map(|v| (v - e[0]).abs()).fold(0.0, f64::max);
    let (first, second) = (err(&e[..half]), err(&e[half..]));
    println!("semi-implicit Euler dt = 0.1 ms: max |dE| first 2 s {first:.3e} J, last 2 s {second:.3e} J (kinetic {kinetic0:.1} J)");
    // Bounded: small, and no secular growth from the first half to the second.
    assert!(first / kinetic0 < 1e-2, "energy error too large: {first}");
    assert!(
        second < 2.0 * first,
        "energy error grows: {first} -> {second}"
    );
}

/// Error at 0.2 s of `method` at `dt` against RK4 at `dt/64`.
fn error(method: Integrator, dt: f64, model: Model, state: State, reference: &State) -> f64 {
    let (_, end) = run(model, method, dt, state, 0.2);
    // Over q and q̇: symplectic Euler's positions are second-order accurate
    // (it is leapfrog with velocities offset by half a step); its velocities are not.
    end.q
        .iter()
        .chain(&end.qd)
        .zip(reference.q.iter().chain(&reference.qd))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn integrators_converge_at_their_order() {
    let model = Model::new(conservative_params()).unwrap();
    let state = kicked(&model);
    let (_, reference) = run(model, Integrator::Rk4, 1e-3 / 64.0, state, 0.2);
    for (method, order, dt) in [
        (Integrator::Rk4, 4.0, 2.5e-4),
        // First-order methods reach their asymptotic regime only once h·ω ≪ 1
        // and h·ω²·t ≪ 1 for the ~600 rad/s tire modes.
        (Integrator::SemiImplicitEuler, 1.0, 6.25e-6),
        (Integrator::LinearlyImplicitEuler, 1.0, 6.25e-6),
    ] {
        let e1 = error(method, dt, model, state, &reference);
        let e2 = error(method, dt / 2.0, model, state, &reference);
        let observed = (e1 / e2).log2();
        println!(
            "{}: error {e1:.3e} at dt, {e2:.3e} at dt/2: order {observed:.2}",
            method.name()
        );
        assert!(
            (observed - order).abs() < 0.5,
            "{} converges at order {observed}, expected {order}",
            method.name()
        );
    }
}

#[test]
fn rk4_at_1ms_matches_an_adaptive_high_accuracy_reference_on_the_standing_start() {
    use ode_solvers::{Dop853, SVector as OVec, System};
    type Z = OVec<f64, 24>;
    struct Car(Model);
    fn unpack(z: &Z) -> State {
        State {
            q: core::array::from_fn(|i| z[i]),
            qd: core::array::from_fn(|i| z[NQ + i]),
            s: [z[22], z[23]],
        }
    }
    impl System<f64, Z> for Car {
        fn system(&self, _t: f64, z: &Z, dz: &mut Z) {
            let s = unpack(z);
            let e = self
                .0
                .evaluate(&s, &Input::rear_torque(300.0), ContactLaw::Unilateral)
                .unwrap();
            for i in 0..NQ {
                dz[i] = s.qd[i];
                dz[NQ + i] = e.qdd[i];
            }
            dz[22] = e.sdot[0];
            dz[23] = e.sdot[1];
        }
    }
    let model = default_model();
    let start = equilibrium_state(&model);
    let duration = 4.0;
    let z0 = Z::from_iterator(start.q.iter().chain(&start.qd).chain(&start.s).copied());
    let mut solver = Dop853::new(Car(model), 0.0, duration, 0.01, z0, 1e-11, 1e-11);
    solver.integrate().expect("reference integration");
    let (times, states) = solver.results().get();

    let mut sim = Simulator::new(
        model,
        StepConfig::default(),
        start,
        Input::rear_torque(300.0),
    )
    .unwrap();
    let mut worst_speed: f64 = 0.0;
    let mut worst_x: f64 = 0.0;
    for (t, z) in times.iter().zip(states) {
        while sim.time() < t - 1e-9 {
            sim.step(&Input::rear_torque(300.0)).unwrap();
        }
        let reference = unpack(z);
        worst_speed = worst_speed.max((sim.state().qd[X_F] - reference.qd[X_F]).abs());
        worst_x = worst_x.max((sim.state().q[X_F] - reference.q[X_F]).abs());
    }
    println!("RK4 dt = 1 ms vs Dop853 (tol 1e-11) over {duration} s: max speed error {worst_speed:.3e} m/s, max x_f error {worst_x:.3e} m");
    assert!(worst_speed < 1e-3, "speed error {worst_speed} m/s");
    assert!(worst_x < 1e-3, "position error {worst_x} m");
}
