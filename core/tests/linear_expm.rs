//! The matrix exponential against closed forms and a Taylor series, and the
//! zero-order-hold discretization against closed forms and a fine RK4.

use halfcar_core::linear::{expm, zero_order_hold, NX};
use halfcar_core::{equilibrium, Model, Params, NU};
use nalgebra::{SMatrix, SVector};

/// Deterministic pseudo-random numbers in [−1, 1) (xorshift).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn rel_err<const N: usize>(a: &SMatrix<f64, N, N>, b: &SMatrix<f64, N, N>) -> f64 {
    (a - b).amax() / b.amax()
}

#[test]
fn diagonal_matrix_exponentiates_entrywise_at_every_pade_degree() {
    // Norms chosen to reach degrees 3, 5, 7, 9 and 13 with and without scaling.
    for scale in [0.01, 0.2, 0.9, 2.0, 5.0, 40.0, 300.0] {
        let d = [scale, -0.5 * scale, 0.25 * scale, -scale];
        let a = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from(d));
        let e = expm(&a).unwrap();
        for i in 0..4 {
            let exact = d[i].exp();
            assert!(
                ((e[(i, i)] - exact) / exact).abs() < 1e-13,
                "scale {scale}: {} vs {exact}",
                e[(i, i)]
            );
            for j in 0..4 {
                if i != j {
                    assert_eq!(e[(i, j)], 0.0);
                }
            }
        }
    }
}

#[test]
fn skew_matrix_gives_the_rotation() {
    for theta in [1e-3, 0.3, 1.0, 3.0, 10.0, 100.0] {
        let a = SMatrix::<f64, 2, 2>::new(0.0, -theta, theta, 0.0);
        let e = expm(&a).unwrap();
        let r = SMatrix::<f64, 2, 2>::new(theta.cos(), -theta.sin(), theta.sin(), theta.cos());
        // squaring amplifies roundoff roughly with the norm
        let tol = 1e-15 * (1.0 + theta) * 20.0;
        assert!(
            (e - r).amax() < tol,
            "theta {theta}: error {:e}",
            (e - r).amax()
        );
    }
}

#[test]
fn nilpotent_matrix_gives_its_finite_series() {
    for c in [0.1, 1.0, 7.0] {
        let mut n = SMatrix::<f64, 4, 4>::zeros();
        n[(0, 1)] = c;
        n[(1, 2)] = 2.0 * c;
        n[(2, 3)] = -c;
        n[(0, 3)] = 0.5 * c;
        let id = SMatrix::<f64, 4, 4>::identity();
        let exact = id + n + n * n / 2.0 + n * n * n / 6.0;
        assert!(rel_err(&expm(&n).unwrap(), &exact) < 1e-14, "c = {c}");
    }
}

#[test]
fn small_matrices_agree_with_the_taylor_series() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    for norm in [1e-3, 1e-2, 0.1, 0.5, 1.0] {
        for _ in 0..5 {
            let mut a = SMatrix::<f64, 6, 6>::from_fn(|_, _| rng.next());
            a *= norm / a.abs().row_sum().max();
            let mut term = SMatrix::<f64, 6, 6>::identity();
            let mut sum = term;
            for k in 1..40 {
                term = term * a / k as f64;
                sum += term;
            }
            assert!(
                rel_err(&expm(&a).unwrap(), &sum) < 2e-15 * 10.0,
                "norm {norm}"
            );
        }
    }
}

#[test]
fn exponential_of_minus_a_is_the_inverse() {
    let mut rng = Rng(12345);
    let a = SMatrix::<f64, NX, NX>::from_fn(|_, _| 3.0 * rng.next());
    let prod = expm(&a).unwrap() * expm(&(-a)).unwrap();
    let err = (prod - SMatrix::<f64, NX, NX>::identity()).amax();
    assert!(err < 1e-8, "e^A e^-A - I = {err:e}");
}

#[test]
fn non_finite_matrix_is_refused() {
    let mut a = SMatrix::<f64, 3, 3>::zeros();
    a[(1, 2)] = f64::NAN;
    assert!(expm(&a).is_err());
}

#[test]
fn zero_order_hold_of_decoupled_first_order_states_matches_closed_form() {
    // ẋ_i = a_i x_i + b_i u_(i mod 6): A_d = e^{a dt}, B_d = b (e^{a dt} − 1)/a.
    let dt = 1e-3;
    let mut a = SMatrix::<f64, NX, NX>::zeros();
    let mut b = SMatrix::<f64, NX, NU>::zeros();
    for i in 0..NX {
        a[(i, i)] = -(i as f64 + 1.0) * 150.0 + 925.0; // both signs, never 0, up to 2375/s
        b[(i, i % NU)] = 1.0 + i as f64;
    }
    let (ad, bd) = zero_order_hold(&a, &b, dt).unwrap();
    for i in 0..NX {
        let ai = a[(i, i)];
        let e = (ai * dt).exp();
        assert!((ad[(i, i)] - e).abs() < 1e-14 * e.max(1.0));
        let exact = b[(i, i % NU)] * (e - 1.0) / ai;
        assert!(
            ((bd[(i, i % NU)] - exact) / exact).abs() < 1e-12,
            "state {i}"
        );
    }
    // A = 0: pure integrators, B_d = B dt
    let (ad, bd) = zero_order_hold(&SMatrix::zeros(), &b, dt).unwrap();
    assert_eq!(ad, SMatrix::<f64, NX, NX>::identity());
    assert!((bd - b * dt).amax() < 1e-16);
}

#[test]
fn discrete_car_model_matches_a_fine_rk4_of_the_continuous_one() {
    let model = Model::new(Params::default()).unwrap();
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    let lin = model.linearize(&eq.state).unwrap();
    let dt = 1e-3;
    let (ad, bd) = zero_order_hold(&lin.a, &lin.b, dt).unwrap();
    let mut rng = Rng(777);
    let x0 = SVector::<f64, NX>::from_fn(|_, _| 1e-3 * rng.next());
    let u = SVector::<f64, NU>::from([3.0, -5.0, 1e-3, -2e-3, 0.05, 0.02]);
    let f = |x: &SVector<f64, NX>| lin.a * x + lin.b * u;
    let n = 2000;
    let h = dt / n as f64;
    let mut x = x0;
    for _ in 0..n {
        let k1 = f(&x);
        let k2 = f(&(x + k1 * (h / 2.0)));
        let k3 = f(&(x + k2 * (h / 2.0)));
        let k4 = f(&(x + k3 * h));
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    let exact = ad * x0 + bd * u;
    for i in 0..NX {
        let scale = x[i].abs().max((x - x0).amax() * 1e-3).max(1e-300);
        assert!(
            (exact[i] - x[i]).abs() / scale < 1e-9,
            "state {i}: ZOH {} vs RK4 {}",
            exact[i],
            x[i]
        );
    }
}
