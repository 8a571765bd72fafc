//! The harmonic response against quasi-static geometry, against linearity
//! (the delayed road is the sum of the two single-tire responses), and
//! against the nonlinear model driven by small sinusoids.

use halfcar_core::coords::{THETA_F, X_F, Y_F};
use halfcar_core::frf::{self, Excitation};
use halfcar_core::linear::{channel_index, Linearization};
use halfcar_core::{equilibrium, Input, Model, Params, Plant, Simulator, State, StepConfig};
use nalgebra::{Complex, SMatrix, SVector};
use std::f64::consts::PI;

fn setup() -> (Model, State, Linearization) {
    let model = Model::new(Params::default()).unwrap();
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    let lin = model.linearize(&eq.state).unwrap();
    (model, eq.state, lin)
}

fn channel(name: &str) -> usize {
    channel_index(name).unwrap()
}

#[test]
fn slow_road_input_moves_the_car_as_a_rigid_body() {
    let (model, point, lin) = setup();
    let wheelbase = lin.wheelbase(&model);
    let (hub_x, _) = model.tire_x(&point);
    let f = 0.02; // Hz, far below the 2 Hz body modes
                  // both tires: the car follows the road
    let h = frf::response(&lin, &Excitation::RoadBoth, f).unwrap();
    assert!((h[channel("heave")] - Complex::new(1.0, 0.0)).norm() < 1e-3);
    assert!(h[channel("travel_F")].norm() < 1e-3 && h[channel("travel_R")].norm() < 1e-3);
    // front tire only: the car pitches about the rear contact
    let h = frf::response(&lin, &Excitation::RoadFront, f).unwrap();
    let pitch = h[channel("pitch")];
    assert!(
        (pitch.re - 1.0 / wheelbase).abs() < 1e-2 / wheelbase,
        "pitch {pitch} rad/m vs 1/L"
    );
    let lever = (point.q[X_F] - hub_x[1]) / wheelbase;
    let heave = h[channel("heave")];
    assert!(
        (heave.re - lever).abs() < 1e-2 * lever,
        "heave {heave} m/m vs {lever}"
    );
}

#[test]
fn delayed_road_is_the_front_response_plus_the_delayed_rear_response() {
    let (model, _, lin) = setup();
    let delay = lin.wheelbase(&model) / 12.0;
    for f in [0.3, 2.0, 9.0, 40.0] {
        let d = frf::response(&lin, &Excitation::RoadDelay { delay }, f).unwrap();
        let front = frf::response(&lin, &Excitation::RoadFront, f).unwrap();
        let rear = frf::response(&lin, &Excitation::RoadRear, f).unwrap();
        let w = 2.0 * PI * f;
        let lag = Complex::new((w * delay).cos(), -(w * delay).sin());
        for i in 0..d.len() {
            let want = front[i] + rear[i] * lag;
            assert!(
                (d[i] - want).norm() <= 1e-9 * want.norm().max(1e-12),
                "channel {i} at {f} Hz"
            );
        }
    }
}

#[test]
fn response_is_the_solution_of_the_state_equations() {
    // (jωI − A) X = B u and y = C X + D u, checked with real arithmetic.
    let (_, _, lin) = setup();
    let f = 3.7;
    let w = 2.0 * PI * f;
    let exc = Excitation::RoadFront;
    let y = frf::response(&lin, &exc, f).unwrap();
    // the 44×44 real form: [[−A, −ωI], [ωI, −A]] [Xr; Xi] = [B ur; B ui]
    let u = exc.input(w);
    let ur = SVector::<f64, 6>::from_fn(|i, _| u[i].re);
    let ui = SVector::<f64, 6>::from_fn(|i, _| u[i].im);
    let mut big = SMatrix::<f64, 44, 44>::zeros();
    for i in 0..22 {
        for j in 0..22 {
            big[(i, j)] = -lin.a[(i, j)];
            big[(22 + i, 22 + j)] = -lin.a[(i, j)];
        }
        big[(i, 22 + i)] = -w;
        big[(22 + i, i)] = w;
    }
    let mut rhs = SVector::<f64, 44>::zeros();
    rhs.fixed_rows_mut::<22>(0).copy_from(&(lin.b * ur));
    rhs.fixed_rows_mut::<22>(22).copy_from(&(lin.b * ui));
    let x = big.lu().solve(&rhs).unwrap();
    let yr = lin.c * x.fixed_rows::<22>(0) + lin.d * ur;
    let yi = lin.c * x.fixed_rows::<22>(22) + lin.d * ui;
    for i in 0..y.len() {
        let scale = y[i].norm().max(1e-12);
        assert!((y[i].re - yr[i]).abs() < 1e-9 * scale && (y[i].im - yi[i]).abs() < 1e-9 * scale);
    }
    assert!(frf::response(&lin, &exc, 0.0).is_err());
    assert!(frf::response(&lin, &exc, f64::NAN).is_err());
}

/// Complex amplitude per unit input of `signal` at `omega`, by least squares
/// on `[1, t, sin ωt, cos ωt]` (the trend absorbs a slow roll of the car).
fn fit(times: &[f64], signal: &[f64], omega: f64, amplitude: f64) -> Complex<f64> {
    let mut ata = SMatrix::<f64, 4, 4>::zeros();
    let mut atb = SVector::<f64, 4>::zeros();
    let t0 = times[0];
    for (&t, &y) in times.iter().zip(signal) {
        let row = SVector::<f64, 4>::new(1.0, t - t0, (omega * t).sin(), (omega * t).cos());
        ata += row * row.transpose();
        atb += row * y;
    }
    let c = ata.lu().solve(&atb).unwrap();
    // y = a sin ωt + b cos ωt = Re(H·A e^{jωt}) with an input A sin ωt
    Complex::new(c[2], c[3]) / amplitude
}

struct Case {
    excitation: Excitation,
    amplitude: f64,
    freqs: &'static [f64],
    outputs: &'static [&'static str],
}

/// Drive the nonlinear model with `amplitude·sin ωt` through `excitation`
/// and return the fitted response of each output.
fn nonlinear_response(model: &Model, point: &State, case: &Case, f: f64) -> Vec<Complex<f64>> {
    let w = 2.0 * PI * f;
    let dt = 2e-4;
    let config = StepConfig {
        dt,
        ..StepConfig::default()
    };
    let mut sim = Simulator::new(*model, config, *point, Input::default()).unwrap();
    let period = 1.0 / f;
    let settle = (2.0f64).max(4.0 * period);
    let window = (1.0 / period).ceil() * period;
    let steps = ((settle + window) / dt).round() as usize;
    let first = (settle / dt).round() as usize;
    let mut times = Vec::new();
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); case.outputs.len()];
    let a = case.amplitude;
    let input_at = |t: f64| {
        let road = |delay: f64| ((w * (t - delay)).sin() * a, (w * (t - delay)).cos() * a * w);
        let mut input = Input::default();
        match case.excitation {
            Excitation::RoadBoth => {
                let (h, r) = road(0.0);
                input.road_height = [h, h];
                input.road_rate = [r, r];
            }
            Excitation::RoadDelay { delay } => {
                let (hf, rf) = road(0.0);
                let (hr, rr) = road(delay);
                input.road_height = [hf, hr];
                input.road_rate = [rf, rr];
            }
            Excitation::RoadFront => {
                let (h, r) = road(0.0);
                input.road_height = [h, 0.0];
                input.road_rate = [r, 0.0];
            }
            Excitation::TorqueRear => input.torque = [0.0, (w * t).sin() * a],
            _ => unreachable!(),
        }
        input
    };
    for k in 0..steps {
        // sample the input mid-step: the hold then has no half-step lag
        sim.step(&input_at((k as f64 + 0.5) * dt)).unwrap();
        assert!(!sim.outputs().sliding.iter().any(|s| *s), "a tire slid");
        if k + 1 >= first {
            let t = sim.time();
            times.push(t);
            // forces with the road at the sample time (the step's input is
            // half a step old, which shows in the feed-through of eta)
            let eval = model
                .evaluate(
                    sim.state(),
                    &input_at(t),
                    halfcar_core::ContactLaw::Unilateral,
                )
                .unwrap();
            let o = halfcar_core::Outputs::new(model, sim.state(), &eval, t, 0);
            for (j, name) in case.outputs.iter().enumerate() {
                values[j].push(match *name {
                    "heave" => sim.state().q[Y_F],
                    "pitch" => sim.state().q[THETA_F],
                    "travel_F" => o.suspension_travel[0],
                    "travel_R" => o.suspension_travel[1],
                    "normal_force_F" => o.normal_force[0],
                    "normal_force_R" => o.normal_force[1],
                    other => panic!("no channel {other}"),
                });
            }
        }
    }
    values.iter().map(|v| fit(&times, v, w, a)).collect()
}

#[test]
fn nonlinear_model_driven_by_small_sinusoids_agrees_with_the_frf() {
    let (model, point, lin) = setup();
    let delay = lin.wheelbase(&model) / 10.0;
    let road = &[
        "heave",
        "pitch",
        "travel_F",
        "travel_R",
        "normal_force_F",
        "normal_force_R",
    ];
    let cases = [
        Case {
            excitation: Excitation::RoadBoth,
            amplitude: 1e-3,
            freqs: &[1.0, 2.2, 6.0, 17.0],
            outputs: road,
        },
        Case {
            excitation: Excitation::RoadDelay { delay },
            amplitude: 1e-3,
            freqs: &[2.2, 17.0],
            outputs: road,
        },
        Case {
            excitation: Excitation::RoadFront,
            amplitude: 1e-3,
            freqs: &[2.2, 17.0],
            outputs: road,
        },
        Case {
            excitation: Excitation::TorqueRear,
            amplitude: 5.0,
            freqs: &[2.2, 17.0],
            outputs: &["pitch", "normal_force_F", "normal_force_R"],
        },
    ];
    let mut worst: f64 = 0.0;
    for case in &cases {
        for &f in case.freqs {
            let h = frf::response(&lin, &case.excitation, f).unwrap();
            let nl = nonlinear_response(&model, &point, case, f);
            // scale: the largest response among outputs of the same unit
            for (j, name) in case.outputs.iter().enumerate() {
                let lin_h = h[channel(name)];
                let err = (nl[j] - lin_h).norm() / lin_h.norm();
                let (mag, ph) = frf::magnitude_phase(lin_h);
                let (mag_nl, ph_nl) = frf::magnitude_phase(nl[j]);
                println!(
                    "{:?} {f:5.1} Hz {name:15} linear {mag:.4e} {ph:7.2}°  nonlinear {mag_nl:.4e} {ph_nl:7.2}°  |Δ|/|H| {:.2e}",
                    case.excitation, err
                );
                worst = worst.max(err);
                assert!(
                    err < 2e-3,
                    "{:?} at {f} Hz, {name}: |ΔH|/|H| = {err:.3e}",
                    case.excitation
                );
            }
        }
    }
    println!("worst |H_nonlinear − H_linear| / |H_linear| = {worst:.2e}");
}
