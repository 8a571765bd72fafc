//! Undamped and damped modes: orthogonality, the single rigid rolling mode,
//! and the damped analysis (Schur of A) against the undamped one
//! (symmetric eigenproblem) when the damping is switched off.

use halfcar_core::coords::{NQ, Y_F};
use halfcar_core::linear::Linearization;
use halfcar_core::modal::{self, DampedKind};
use halfcar_core::{equilibrium, Model, Params};
use nalgebra::{SMatrix, SVector};

fn linearize(params: Params) -> (Model, Linearization) {
    let model = Model::new(params).unwrap();
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    (model, model.linearize(&eq.state).unwrap())
}

#[test]
fn undamped_shapes_are_mass_normalised_and_diagonalise_k() {
    let (_, lin) = linearize(Params::default());
    let modes = modal::undamped(&lin).unwrap();
    let phi = SMatrix::<f64, NQ, NQ>::from_fn(|i, k| modes[k].shape[i]);
    let gm = phi.transpose() * lin.mass * phi;
    assert!(
        (gm - SMatrix::<f64, NQ, NQ>::identity()).amax() < 1e-10,
        "ΦᵀMΦ = {gm}"
    );
    let ks = (lin.stiffness + lin.stiffness.transpose()) * 0.5;
    let gk = phi.transpose() * ks * phi;
    let top = modes[NQ - 1].omega_squared;
    for i in 0..NQ {
        for j in 0..NQ {
            let want = if i == j { modes[i].omega_squared } else { 0.0 };
            assert!((gk[(i, j)] - want).abs() < 1e-9 * top, "ΦᵀKΦ[{i},{j}]");
        }
        // K φ = ω² M φ directly
        let v = SVector::<f64, NQ>::from(modes[i].shape);
        let r = ks * v - lin.mass * v * modes[i].omega_squared;
        assert!(r.amax() < 1e-8 * top, "mode {i} residual {r}");
        let f: f64 = modes[i].energy_fraction.iter().sum();
        assert!((f - 1.0).abs() < 1e-12);
    }
}

#[test]
fn exactly_one_rigid_mode_the_rolling_direction() {
    let (model, lin) = linearize(Params::default());
    let modes = modal::undamped(&lin).unwrap();
    assert_eq!(modes.iter().filter(|m| m.rigid).count(), 1);
    assert!(modes[0].rigid && modes[0].frequency_hz == 0.0);
    let top = modes[NQ - 1].omega_squared;
    assert!(modes[0].omega_squared.abs() < 1e-9 * top);
    // ascending, every elastic mode above 1 Hz
    for k in 1..NQ {
        assert!(modes[k].frequency_hz > 1.0);
        assert!(k == 1 || modes[k].frequency_hz >= modes[k - 1].frequency_hz);
    }
    // the rigid shape is the rolling direction (cosine in the mass metric)
    let r = SVector::<f64, NQ>::from(Linearization::rolling_direction(model.params().r0));
    let v = SVector::<f64, NQ>::from(modes[0].shape);
    let cos = (v.transpose() * lin.mass * r)[0].abs()
        / ((v.transpose() * lin.mass * v)[0] * (r.transpose() * lin.mass * r)[0]).sqrt();
    assert!(cos > 1.0 - 1e-9, "cos = {cos}");
}

#[test]
fn heave_mode_frequency_matches_a_two_spring_estimate() {
    // Body on the series combination of suspension (wheel rate k_s/l² per
    // axle) and tire (k_c; the radial sidewall k_r in series is stiffer).
    let (model, lin) = linearize(Params::default());
    let p = model.params();
    let series = |a: f64, b: f64| a * b / (a + b);
    let tire = series(p.k_c, p.k_r);
    let k = series(p.k_s_f / (p.l_f * p.l_f), tire) + series(p.k_s_r / (p.l_r * p.l_r), tire);
    let estimate = (k / p.m_f).sqrt() / (2.0 * std::f64::consts::PI);
    let modes = modal::undamped(&lin).unwrap();
    let heave = modes
        .iter()
        .find(|m| modal::dominant(&m.energy_fraction)[0].0 == Y_F)
        .expect("a heave mode");
    // the estimate ignores the links' and wheels' share of the moving mass
    let rel = (heave.frequency_hz - estimate).abs() / estimate;
    assert!(
        rel < 0.1,
        "heave {} Hz vs estimate {estimate} Hz",
        heave.frequency_hz
    );
}

#[test]
fn damped_modes_without_damping_have_the_undamped_frequencies() {
    let mut p = Params::default();
    for name in ["c_c", "c_r", "c_tq", "c_s_f", "c_s_r", "c_b", "c_d"] {
        p.set(name, 0.0).unwrap();
    }
    p.set("c_x", 1e-9).unwrap();
    let (_, lin) = linearize(p);
    let undamped = modal::undamped(&lin).unwrap();
    let damped = modal::damped(&lin).unwrap();
    assert_eq!(damped.len(), NQ, "one rigid + ten oscillatory pairs");
    assert_eq!(damped[0].kind, DampedKind::Rigid);
    for k in 1..NQ {
        assert_eq!(damped[k].kind, DampedKind::Oscillatory);
        let (fd, fu) = (damped[k].frequency_hz, undamped[k].frequency_hz);
        assert!(
            (fd - fu).abs() < 1e-6 * fu,
            "mode {k}: damped {fd} Hz vs undamped {fu} Hz"
        );
        assert!(damped[k].damping_ratio.abs() < 1e-6);
    }
}

#[test]
fn damped_modes_of_the_car_are_stable_and_account_for_every_eigenvalue() {
    let (_, lin) = linearize(Params::default());
    let damped = modal::damped(&lin).unwrap();
    let lambdas = modal::eigenvalues(&lin.a).unwrap();
    let mut count = 2; // rigid: double zero
    for m in damped.iter().skip(1) {
        count += if m.kind == DampedKind::Oscillatory {
            2
        } else {
            1
        };
        assert!(m.eigenvalue.re < 0.0, "unstable or undamped mode {m:?}");
        assert!(m.damping_ratio > 0.0 && m.damping_ratio <= 1.0);
        let f: f64 = m.energy_fraction.iter().sum();
        assert!((f - 1.0).abs() < 1e-9, "fractions sum {f}");
        // it is an eigenvalue: det(A − λI) small relative to its neighbours
        assert!(lambdas
            .iter()
            .any(|l| (l - m.eigenvalue).norm() < 1e-12 * m.eigenvalue.norm()));
    }
    assert_eq!(count, 22);
    // the two dropped eigenvalues are the rolling double zero, far below the rest
    let mut sizes: Vec<f64> = lambdas.iter().map(|l| l.norm()).collect();
    sizes.sort_by(f64::total_cmp);
    assert!(sizes[1] < 1e-4 * sizes[2], "{sizes:?}");
}
