//! The linearization against docs/model.md's force laws, against finite
//! differences of the nonlinear outputs and energy, and against small-input
//! runs of the nonlinear model; and the `LinearPlant` step contract.

#![allow(clippy::needless_range_loop)]

use halfcar_core::coords::*;
use halfcar_core::linear::{Linearization, CHANNELS, NX, NY};
use halfcar_core::{
    equilibrium, ContactLaw, Input, LinearPlant, Model, Outputs, Params, Plant, Simulator, State,
    StepConfig, StepError,
};
use nalgebra::{SMatrix, SVector};

fn setup() -> (Model, State, Linearization) {
    let model = Model::new(Params::default()).unwrap();
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    let lin = model.linearize(&eq.state).unwrap();
    (model, eq.state, lin)
}

#[test]
fn stiffness_and_damping_are_symmetric_and_spare_the_rolling_direction() {
    let (model, _, lin) = setup();
    for (name, m) in [("K", lin.stiffness), ("D", lin.damping)] {
        let asym = (m - m.transpose()).amax() / m.amax();
        assert!(asym < 1e-8, "{name} asymmetry {asym:e}");
        let r = SVector::<f64, NQ>::from(Linearization::rolling_direction(model.params().r0));
        let residual = (m * r).amax() / (m.amax() * r.amax());
        assert!(residual < 1e-8, "{name} r = {residual:e} (relative)");
    }
    // K has exactly one (near-)zero eigenvalue; the other ten are positive.
    let eig = ((lin.stiffness + lin.stiffness.transpose()) * 0.5).symmetric_eigenvalues();
    let big = eig.amax();
    let small: Vec<f64> = eig
        .iter()
        .copied()
        .filter(|v| v.abs() < 1e-8 * big)
        .collect();
    assert_eq!(small.len(), 1, "eigenvalues {eig}");
    assert!(eig.iter().all(|v| *v > -1e-8 * big));
}

#[test]
fn damping_and_input_matrices_match_the_force_laws_of_model_md() {
    let (model, _, lin) = setup();
    let p = *model.params();
    let d = &lin.damping;
    let close = |a: f64, b: f64, what: &str| {
        assert!(
            (a - b).abs() <= 1e-6 * b.abs().max(1.0),
            "{what}: {a} vs {b}"
        )
    };
    for axle in Axle::ALL {
        let (w, t, h) = (axle.wheel(), axle.tire_angle(), axle.tire_height());
        // tire height: radial sidewall damper + contact damper
        close(d[(h, h)], p.c_r + p.c_c, "D[y_t, y_t]");
        // wheel: torsional sidewall only (bearing friction is cubic: 0 at rest)
        close(d[(w, w)], p.c_tq, "D[theta_w, theta_w]");
        close(d[(w, t)], -p.c_tq, "D[theta_w, theta_t]");
        // tire belt: torsional sidewall + tread damper at radius r0
        close(
            d[(t, t)],
            p.c_tq + p.c_x * p.r0 * p.r0,
            "D[theta_t, theta_t]",
        );
        close(d[(X_F, t)], p.c_x * p.r0, "D[x_f, theta_t]");
        // inputs: drive torque on wheel and frame, road through the contact
        let b = &lin.input;
        let k = axle.index();
        for i in 0..NQ {
            let torque = if i == w {
                -1.0
            } else if i == THETA_F {
                1.0
            } else {
                0.0
            };
            close(b[(i, k)], torque, "B_q torque");
            let height = if i == h { p.k_c } else { 0.0 };
            close(b[(i, 2 + k)], height, "B_q road height");
            let rate = if i == h { p.c_c } else { 0.0 };
            close(b[(i, 4 + k)], rate, "B_q road rate");
        }
    }
    // both treads act on x_f
    close(d[(X_F, X_F)], 2.0 * p.c_x, "D[x_f, x_f]");
}

/// Nonlinear outputs (closed-sticking law) as the channels of `CHANNELS`.
fn nonlinear_channels(model: &Model, state: &State, input: &Input) -> [f64; NY] {
    let eval = model
        .evaluate(state, input, ContactLaw::ClosedSticking)
        .unwrap();
    let o = Outputs::new(model, state, &eval, 0.0, 0);
    let all = o.values(state);
    core::array::from_fn(|i| {
        if CHANNELS[i].name == "heave" {
            state.q[Y_F]
        } else {
            let j = Outputs::CHANNELS
                .iter()
                .position(|c| c.name == CHANNELS[i].name)
                .unwrap();
            all[j]
        }
    })
}

#[test]
fn output_matrices_match_finite_differences_of_the_nonlinear_outputs() {
    let (model, point, lin) = setup();
    let y0 = nonlinear_channels(&model, &point, &Input::default());
    for i in 0..NY {
        assert!(
            (lin.y0[i] - y0[i]).abs() < 1e-9 * y0[i].abs().max(1.0),
            "y0 {}",
            CHANNELS[i].name
        );
    }
    // Columns of C: perturb one state; columns of D: one input.
    let h = 1e-6;
    let mut c_fd = SMatrix::<f64, NY, NX>::zeros();
    for j in 0..NX {
        let (mut sp, mut sm) = (point, point);
        if j < NQ {
            sp.q[j] += h;
            sm.q[j] -= h;
        } else {
            sp.qd[j - NQ] += h;
            sm.qd[j - NQ] -= h;
        }
        let (yp, ym) = (
            nonlinear_channels(&model, &sp, &Input::default()),
            nonlinear_channels(&model, &sm, &Input::default()),
        );
        for i in 0..NY {
            c_fd[(i, j)] = (yp[i] - ym[i]) / (2.0 * h);
        }
    }
    let mut d_fd = SMatrix::<f64, NY, NU>::zeros();
    for j in 0..NU {
        let (mut up, mut um) = ([0.0; NU], [0.0; NU]);
        up[j] = h;
        um[j] = -h;
        let (yp, ym) = (
            nonlinear_channels(&model, &point, &Input::from_array(up)),
            nonlinear_channels(&model, &point, &Input::from_array(um)),
        );
        for i in 0..NY {
            d_fd[(i, j)] = (yp[i] - ym[i]) / (2.0 * h);
        }
    }
    for (i, channel) in CHANNELS.iter().enumerate().take(NY) {
        let scale = c_fd.row(i).amax().max(d_fd.row(i).amax());
        let err = (lin.c.row(i) - c_fd.row(i))
            .amax()
            .max((lin.d.row(i) - d_fd.row(i)).amax());
        assert!(
            err <= 1e-5 * scale,
            "{}: error {err:e} of {scale:e}",
            channel.name
        );
    }
}

#[test]
fn quadratic_energy_matches_the_nonlinear_potential_near_the_equilibrium() {
    // V(q0 + δq) − V(q0) = ½ δqᵀ K δq + O(δ³) (the static force vanishes at q0).
    let (model, point, lin) = setup();
    let energy = |s: &State| {
        let e = model
            .evaluate(s, &Input::default(), ContactLaw::Unilateral)
            .unwrap();
        model.energy(s, &e)
    };
    let v0 = energy(&point);
    for seed in 1..6u64 {
        let mut x = seed.wrapping_mul(0x9e3779b97f4a7c15);
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        let dq = SVector::<f64, NQ>::from_fn(|_, _| 1e-5 * rnd());
        let mut s = point;
        for i in 0..NQ {
            s.q[i] += dq[i];
        }
        let dv = energy(&s).total() - v0.total();
        let quad = 0.5 * dq.dot(&(lin.stiffness * dq));
        assert!(
            (dv - quad).abs() < 2e-3 * quad.abs(),
            "ΔV {dv:e} vs ½δqᵀKδq {quad:e}"
        );
    }
}

#[test]
fn acceleration_rows_of_a_match_the_nonlinear_accelerations() {
    // q̈ of the nonlinear model at a small offset vs the A rows.
    let (model, point, lin) = setup();
    let mut x = SVector::<f64, NX>::zeros();
    for i in 0..NX {
        x[i] = 1e-7 * ((i * 7919) % 13) as f64 - 6e-7;
    }
    let s = lin.absolute(&x);
    let qdd = model
        .evaluate(&s, &Input::default(), ContactLaw::ClosedSticking)
        .unwrap()
        .qdd;
    let lin_qdd = lin.a * x;
    let q0dd = model
        .evaluate(&point, &Input::default(), ContactLaw::ClosedSticking)
        .unwrap()
        .qdd;
    for i in 0..NQ {
        let want = qdd[i] - q0dd[i];
        assert!(
            (lin_qdd[NQ + i] - want).abs() < 1e-4 * want.abs() + 1e-9,
            "q̈[{i}]: linear {} vs nonlinear {want}",
            lin_qdd[NQ + i]
        );
    }
}

/// Run the nonlinear (RK4, unilateral contact) and the linear model side by
/// side from the equilibrium with a constant input; the largest deviation
/// error of each named channel relative to that channel's peak deviation.
fn compare_runs(input: Input, seconds: f64, channels: &[&str]) -> Vec<(String, f64, f64)> {
    let (model, point, lin) = setup();
    let config = StepConfig::default();
    // RK4 substeps make the nonlinear run's discretization error negligible
    // (it would otherwise show as a first-order mismatch).
    let fine = StepConfig {
        substeps: 8,
        ..config
    };
    let mut nl = Simulator::new(model, fine, point, Input::default()).unwrap();
    let mut li = LinearPlant::new(&lin, config, point, Input::default()).unwrap();
    let idx: Vec<usize> = channels
        .iter()
        .map(|n| Outputs::CHANNELS.iter().position(|c| c.name == *n).unwrap())
        .collect();
    let base = nl.outputs().values(nl.state());
    let mut peak = vec![0.0f64; idx.len()];
    let mut err = vec![0.0f64; idx.len()];
    for _ in 0..(seconds / config.dt) as usize {
        nl.step(&input).unwrap();
        li.step(&input).unwrap();
        assert!(!nl.outputs().sliding.iter().any(|s| *s));
        let (a, b) = (
            nl.outputs().values(nl.state()),
            li.outputs().values(li.state()),
        );
        for (k, &j) in idx.iter().enumerate() {
            peak[k] = peak[k].max((a[j] - base[j]).abs());
            err[k] = err[k].max((a[j] - b[j]).abs());
        }
    }
    channels
        .iter()
        .zip(peak.iter().zip(&err))
        .map(|(n, (p, e))| (n.to_string(), *e / *p, *p))
        .collect()
}

/// Channels that the road and torque inputs drive at first order.
const PRIMARY: [&str; 7] = [
    "pitch",
    "pitch_rate",
    "accel_y",
    "travel_F",
    "travel_R",
    "normal_force_F",
    "normal_force_R",
];
/// Every continuous channel (first order or not).
const ALL: [&str; 13] = [
    "pitch",
    "pitch_rate",
    "accel_y",
    "travel_F",
    "travel_R",
    "normal_force_F",
    "normal_force_R",
    "long_force_F",
    "long_force_R",
    "speed",
    "wheel_speed_F",
    "wheel_speed_R",
    "accel_x",
];

fn scaled(input: &Input, k: f64) -> Input {
    Input::from_array(input.to_array().map(|v| v * k))
}

/// The linear model must reproduce the first-order part: the mismatch of
/// every channel is second order, so halving the input divides it by ~4
/// (≥ 3 here), while the response itself only halves. For the road inputs
/// the longitudinal channels are second order themselves (at rest the
/// links are near horizontal, so the hub's x moves with δβ²), which is why
/// only this scaling, not a percentage, is asserted for them.
fn check_small_input(input: Input, primary: &[&str], tolerance: f64) {
    let full = compare_runs(input, 1.5, &ALL);
    let half = compare_runs(scaled(&input, 0.5), 1.5, &ALL);
    for ((name, rel, peak), (_, rel_h, peak_h)) in full.iter().zip(&half) {
        let (err, err_h) = (rel * peak, rel_h * peak_h);
        if primary.contains(&name.as_str()) {
            assert!(
                *rel < tolerance,
                "{name}: error {:.3}% of peak {peak:e}",
                rel * 100.0
            );
        }
        if err > 1e-9 * peak.max(1.0) {
            assert!(
                err / err_h > 3.0,
                "{name}: mismatch {err:e} -> {err_h:e} when the input halves (not second order)"
            );
        }
    }
}

#[test]
fn one_millimetre_road_step_agrees_with_the_nonlinear_model() {
    for input in [
        Input {
            road_height: [1e-3, 0.0],
            ..Input::default()
        },
        Input {
            road_height: [1e-3, 1e-3],
            ..Input::default()
        },
        Input {
            road_height: [0.0, -1e-3],
            ..Input::default()
        },
    ] {
        check_small_input(input, &PRIMARY, 0.005);
    }
}

#[test]
fn one_newton_metre_torque_step_agrees_with_the_nonlinear_model() {
    let primary = [
        "pitch",
        "pitch_rate",
        "travel_F",
        "travel_R",
        "normal_force_F",
        "normal_force_R",
        "long_force_F",
        "long_force_R",
        "speed",
        "wheel_speed_R",
        "accel_x",
    ];
    check_small_input(Input::rear_torque(1.0), &primary, 0.005);
}

#[test]
fn linear_plant_starts_at_the_equilibrium_outputs_and_stays_there_without_input() {
    let (model, point, lin) = setup();
    let config = StepConfig::default();
    let nl = Simulator::new(model, config, point, Input::default()).unwrap();
    let mut li = LinearPlant::new(&lin, config, point, Input::default()).unwrap();
    let (a, b) = (
        nl.outputs().values(nl.state()),
        li.outputs().values(li.state()),
    );
    for i in 0..a.len() {
        assert!(
            (a[i] - b[i]).abs() <= 1e-9 * a[i].abs().max(1.0),
            "{}: {} vs {}",
            Outputs::CHANNELS[i].name,
            a[i],
            b[i]
        );
    }
    for _ in 0..1000 {
        li.step(&Input::default()).unwrap();
    }
    assert_eq!(li.state().s, point.s);
    for i in 0..NQ {
        assert!((li.state().q[i] - point.q[i]).abs() < 1e-9);
    }
    assert!((li.time() - 1.0).abs() < 1e-12);
}

#[test]
fn linear_plant_refuses_bad_input_and_mismatched_anchors_without_changing() {
    let (_, point, lin) = setup();
    let config = StepConfig::default();
    let mut li = LinearPlant::new(&lin, config, point, Input::default()).unwrap();
    li.step(&Input::rear_torque(10.0)).unwrap();
    let (state, outputs) = (*li.state(), *li.outputs());
    for bad in [
        Input::rear_torque(f64::NAN),
        Input::rear_torque(1e6),
        Input {
            road_rate: [0.0, f64::INFINITY],
            ..Input::default()
        },
    ] {
        assert!(matches!(li.step(&bad), Err(StepError::Input(_))));
        assert_eq!(*li.state(), state);
        assert_eq!(*li.outputs(), outputs);
    }
    let mut moved = point;
    moved.s[0] += 1e-3;
    assert!(matches!(
        LinearPlant::new(&lin, config, moved, Input::default()),
        Err(StepError::Config(_))
    ));
    let bad_dt = StepConfig { dt: 0.0, ..config };
    assert!(LinearPlant::new(&lin, bad_dt, point, Input::default()).is_err());
}

#[test]
fn linear_plant_step_does_not_allocate() {
    let (_, point, lin) = setup();
    let mut li = LinearPlant::new(&lin, StepConfig::default(), point, Input::default()).unwrap();
    let input = Input {
        torque: [0.0, 5.0],
        road_height: [1e-3, 0.0],
        road_rate: [0.01, 0.0],
    };
    let info = allocation_counter::measure(|| {
        for _ in 0..100 {
            li.step(&input).unwrap();
        }
    });
    assert_eq!(info.count_total, 0);
}

#[test]
fn linear_energy_is_conserved_without_damping_and_input() {
    let mut p = Params::default();
    for name in ["c_c", "c_r", "c_tq", "c_s_f", "c_s_r", "c_b", "c_d"] {
        p.set(name, 0.0).unwrap();
    }
    p.set("c_x", 1e-9).unwrap();
    let model = Model::new(p).unwrap();
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    let lin = model.linearize(&eq.state).unwrap();
    let mut start = eq.state;
    start.q[Y_F] += 2e-3;
    start.qd[THETA_F] = 0.05;
    let mut li = LinearPlant::new(&lin, StepConfig::default(), start, Input::default()).unwrap();
    let e0 = li.outputs().energy.total();
    let swing = li.outputs().energy.kinetic + (li.outputs().energy.elastic - lin.energy0.elastic);
    let mut worst = 0.0f64;
    for _ in 0..3000 {
        li.step(&Input::default()).unwrap();
        worst = worst.max((li.outputs().energy.total() - e0).abs());
    }
    assert!(
        worst < 1e-6 * swing.abs(),
        "energy drift {worst:e} J of {swing:e} J"
    );
}

#[test]
#[ignore = "prints the linear/nonlinear comparison, checks nothing: \
            cargo test --release -p halfcar-core --test linear_model print_comparison -- --ignored --nocapture"]
fn print_comparison() {
    let mut channels = ALL.to_vec();
    channels.push("energy_total");
    for input in [
        Input {
            road_height: [1e-3, 0.0],
            ..Input::default()
        },
        Input {
            road_height: [1e-3, 1e-3],
            ..Input::default()
        },
        Input::rear_torque(1.0),
    ] {
        println!("{input:?}");
        for (name, rel, peak) in compare_runs(input, 1.5, &channels) {
            println!("  {name:16} {:8.3}% of {peak:.3e}", rel * 100.0);
        }
    }
}
