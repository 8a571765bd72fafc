//! The road evaluated at every integrator stage (`Simulator::step_on_road`)
//! against a high-accuracy reference (RK4 at 10 µs, 100 substeps per 1 ms
//! step) over a cosine bump and a sinusoid, and the client-given held road
//! input beside it.

mod common;
use common::*;
use halfcar_core::coords::{THETA_F, THETA_TF, THETA_TR, THETA_WF, THETA_WR, X_F};
use halfcar_core::road::{CosineBump, Flat, RoadSource, Sinusoid};
use halfcar_core::{Input, Model, Plant, Simulator, State, StepConfig};

const SPEED: f64 = 10.0;
const DURATION: f64 = 0.4;

/// The car at its static equilibrium, rolling at `SPEED`.
fn rolling(model: &Model) -> State {
    let mut state = equilibrium_state(model);
    let r0 = model.params().r0;
    state.qd[X_F] = SPEED;
    for i in [THETA_WF, THETA_WR, THETA_TF, THETA_TR] {
        state.qd[i] = -SPEED / r0;
    }
    state
}

/// Where the front tire is at the start [m].
fn front_x(model: &Model, state: &State) -> f64 {
    model.tire_x(state).0[0]
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Feed {
    /// `step_on_road`: the road at every stage.
    Stages,
    /// `step` with the road sampled from the state at the start of the step.
    Held,
}

/// Outputs every `dt` over `DURATION`: normal forces, speed, pitch, travel.
fn run(model: &Model, road: &dyn RoadSource, dt: f64, substeps: u32, feed: Feed) -> Vec<[f64; 6]> {
    let start = rolling(model);
    let config = StepConfig {
        dt,
        substeps,
        ..StepConfig::default()
    };
    let mut sim = Simulator::new(*model, config, start, sampled(model, road, &start)).unwrap();
    let steps = (DURATION / dt).round() as usize;
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        match feed {
            Feed::Stages => sim.step_on_road([0.0; 2], road).unwrap(),
            Feed::Held => {
                let input = sampled(model, road, sim.state());
                sim.step(&input).unwrap()
            }
        }
        let o = sim.outputs();
        out.push([
            o.normal_force[0],
            o.normal_force[1],
            o.speed,
            sim.state().q[THETA_F],
            o.suspension_travel[0],
            o.suspension_travel[1],
        ]);
    }
    out
}

/// The road under the tires at `state`, as a host fills the input.
fn sampled(model: &Model, road: &dyn RoadSource, state: &State) -> Input {
    let (x, v) = model.tire_x(state);
    let (hf, sf) = road.sample(x[0]);
    let (hr, sr) = road.sample(x[1]);
    Input {
        torque: [0.0; 2],
        road_height: [hf, hr],
        road_rate: [sf * v[0], sr * v[1]],
    }
}

/// Largest difference per channel between `a` (every `stride`-th sample of
/// the reference) and `b`.
fn max_errors(reference: &[[f64; 6]], stride: usize, b: &[[f64; 6]]) -> [f64; 6] {
    let mut e = [0.0f64; 6];
    for (k, row) in b.iter().enumerate() {
        let r = &reference[(k + 1) * stride - 1];
        for c in 0..6 {
            e[c] = e[c].max((row[c] - r[c]).abs());
        }
    }
    e
}

fn roads(model: &Model) -> [(&'static str, Box<dyn RoadSource>); 2] {
    let x0 = front_x(model, &rolling(model));
    [
        (
            "bump 3 cm x 0.5 m",
            Box::new(CosineBump {
                start: x0 + 0.5,
                length: 0.5,
                height: 0.03,
            }),
        ),
        (
            "sinusoid 1 cm, 1.5 m",
            Box::new(Sinusoid {
                amplitude: 0.01,
                wavelength: 1.5,
            }),
        ),
    ]
}

#[test]
fn road_at_every_stage_converges_to_the_reference() {
    let model = default_model();
    for (name, road) in roads(&model) {
        // Reference: 1 ms outputs from RK4 at 10 µs.
        let reference = run(&model, road.as_ref(), 1e-3, 100, Feed::Stages);
        let peak = reference.iter().map(|r| r[0].max(r[1])).fold(0.0, f64::max);
        let mut errors = Vec::new();
        for (dt_ms, stride) in [(4.0, 4), (2.0, 2), (1.0, 1)] {
            let dt: f64 = dt_ms * 1e-3;
            let e = max_errors(
                &reference,
                stride,
                &run(&model, road.as_ref(), dt, 1, Feed::Stages),
            );
            let held = max_errors(
                &reference,
                stride,
                &run(&model, road.as_ref(), dt, 1, Feed::Held),
            );
            println!(
                "{name}, dt {dt_ms} ms: max |F_n error| {:.2} N (road held per step: {:.1} N); speed {:.1e} m/s, pitch {:.1e} rad, travel {:.1e} m (peak F_n {peak:.0} N)",
                e[0].max(e[1]),
                held[0].max(held[1]),
                e[2],
                e[3],
                e[4].max(e[5])
            );
            errors.push((e[0].max(e[1]), held[0].max(held[1])));
        }
        let order = |a: f64, b: f64| (a / b).log2();
        println!(
            "{name}: observed order of the F_n error in dt: {:.2} (4 -> 2 ms), {:.2} (2 -> 1 ms)",
            order(errors[0].0, errors[1].0),
            order(errors[1].0, errors[2].0)
        );
        let (at_1ms, held_1ms) = errors[2];
        assert!(at_1ms <= 20.0, "{name}: F_n error {at_1ms} N at 1 ms");
        assert!(
            held_1ms > 5.0 * at_1ms,
            "{name}: the held road ({held_1ms} N) should be much worse than the road at every stage ({at_1ms} N)"
        );
        // The error falls with the step at better than first order.
        assert!(errors[1].0 < 0.5 * errors[0].0 && errors[2].0 < 0.5 * errors[1].0);
    }
}

#[test]
fn outputs_after_a_road_step_are_of_one_instant() {
    let model = default_model();
    let [(_, bump), _] = roads(&model);
    let start = rolling(&model);
    let mut sim = Simulator::new(
        model,
        StepConfig::default(),
        start,
        sampled(&model, bump.as_ref(), &start),
    )
    .unwrap();
    // 70 ms at 10 m/s: the front tire is in the middle of the bump.
    for _ in 0..70 {
        sim.step_on_road([0.0, 50.0], bump.as_ref()).unwrap();
        let now = sampled(&model, bump.as_ref(), sim.state());
        assert_eq!(sim.input().road_height, now.road_height);
        assert_eq!(sim.input().road_rate, now.road_rate);
        assert_eq!(sim.input().torque, [0.0, 50.0]);
    }
    assert!(
        sim.input().road_height[0] > 0.0,
        "the front tire is on the bump"
    );
}

#[test]
fn held_client_road_input_is_a_zero_order_hold_of_height_and_rate() {
    // A client-given road height h with rate 0 is held at every stage: the
    // same bits as a flat road profile at h sampled at every stage.
    let model = default_model();
    let start = rolling(&model);
    let h = 0.004;
    let held = Input {
        road_height: [h; 2],
        ..Input::default()
    };
    let mut a = Simulator::new(model, StepConfig::default(), start, held).unwrap();
    let mut b = a.clone();
    for _ in 0..300 {
        a.step(&held).unwrap();
        b.step_on_road([0.0; 2], &Flat(h)).unwrap();
        assert_eq!(a.state(), b.state());
        assert_eq!(a.outputs(), b.outputs());
    }
    assert!(a.state().q[halfcar_core::coords::Y_TF] > start.q[halfcar_core::coords::Y_TF]);
}
