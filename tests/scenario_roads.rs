//! Road profiles: the ISO 8608 random road has the statistics of its class,
//! repeats with its seed, and every road reaches the model as docs/model.md says
//! (`eta_k = eta(x_tk)`, `η̇_k = eta'(x_tk) ẋ_tk`).

use halfcar_core::{equilibrium, Model, Params, State};
use halfcar_sim::scenario::iso8608::{Class, RandomRoad, RandomSpec};
use halfcar_sim::scenario::{Road, Scenario};
use std::f64::consts::PI;

/// ISO 8608 geometric-mean `Gd(n0)` of each class [m³] at n0 = 0.1 cycles/m,
/// waviness 2, written out from the standard's table (A … H).
const ISO_GD_N0: [f64; 8] = [
    16e-6, 64e-6, 256e-6, 1024e-6, 4096e-6, 16384e-6, 65536e-6, 262144e-6,
];

/// Variance [m²] of the ISO spectrum `Gd0 (n/0.1)^-2` between `n1` and `n2`.
fn band_variance(gd0: f64, n1: f64, n2: f64) -> f64 {
    gd0 * 0.1 * 0.1 * (1.0 / n1 - 1.0 / n2)
}

/// The road sampled every `dx` over one period after the fade-in.
fn one_period(road: &RandomRoad) -> (Vec<f64>, f64) {
    let s = road.spec();
    let n = (s.length / s.dx).round() as usize;
    let dx = s.length / n as f64;
    let x0 = s.start + s.fade.max(0.0) + 3.0 * s.length; // well past the fade, third period
    let h = (0..n)
        .map(|i| road.height_and_slope(x0 + dx * i as f64).0)
        .collect();
    (h, dx)
}

/// Variance of the DFT bins `k` with `n1 ≤ k/L < n2` of one period, and the
/// band those bins stand for, `[(k1 − ½)/L, (k2 + ½)/L]`.
fn dft_band_variance(h: &[f64], dx: f64, n1: f64, n2: f64) -> (f64, f64, f64) {
    let n = h.len();
    let length = n as f64 * dx;
    let (first, last) = ((n1 * length).ceil() as usize, (n2 * length).ceil() as usize);
    let var = (first..last)
        .map(|k| {
            let (mut re, mut im) = (0.0, 0.0);
            for (j, hj) in h.iter().enumerate() {
                let a = 2.0 * PI * (k * j % n) as f64 / n as f64;
                re += hj * a.cos();
                im += hj * a.sin();
            }
            // A cosine of amplitude A has |X_k| = A n / 2 and variance A²/2.
            2.0 * (re * re + im * im) / (n as f64 * n as f64)
        })
        .sum();
    (
        var,
        (first as f64 - 0.5) / length,
        (last as f64 - 0.5) / length,
    )
}

fn spec(class: Class, seed: u64) -> RandomSpec {
    let mut s = RandomSpec::new(class, seed);
    s.length = 200.0; // Δn = 0.005 cycles/m: keeps the DFT small
    s.n_min = 0.02;
    s
}

#[test]
fn random_road_has_the_psd_and_rms_of_its_class() {
    let road = RandomRoad::generate(spec(Class::C, 7)).unwrap();
    let (h, dx) = one_period(&road);
    let gd0 = ISO_GD_N0[2];
    let mean = h.iter().sum::<f64>() / h.len() as f64;
    assert!(mean.abs() < 1e-9, "zero mean, got {mean}");
    let var = h.iter().map(|v| v * v).sum::<f64>() / h.len() as f64;
    let expected = band_variance(gd0, 0.02, 2.83);
    assert!(
        (var / expected - 1.0).abs() < 0.02,
        "rms {} vs {}",
        var.sqrt(),
        expected.sqrt()
    );
    // Octave bands follow Gd0 (n/n0)^-2 (each band's variance from the spectrum).
    let mut fitted = Vec::new();
    for (n1, n2) in [(0.05, 0.1), (0.1, 0.2), (0.4, 0.8), (1.0, 2.0)] {
        let (got, b1, b2) = dft_band_variance(&h, dx, n1, n2);
        let want = band_variance(gd0, b1, b2);
        assert!(
            (got / want - 1.0).abs() < 0.02,
            "band {b1}-{b2}: {got} vs {want}"
        );
        // Mean PSD over the band at its geometric centre (as a measured PSD
        // is reported); for n^-2 that equals Gd at the centre exactly.
        fitted.push(((b1 * b2).sqrt(), got / (b2 - b1)));
    }
    // Waviness from the first and last bands: close to 2.
    let (a, b) = (fitted[0], fitted[3]);
    let w = -(b.1 / a.1).ln() / (b.0 / a.0).ln();
    assert!((w - 2.0).abs() < 0.1, "waviness {w}");
    // And the class read back from Gd(n0): inside class C's band (×2 of the mean).
    let gd_at_n0 = a.1 * (a.0 / 0.1f64).powi(2);
    assert!(
        gd_at_n0 > gd0 / 2.0 && gd_at_n0 < gd0 * 2.0,
        "Gd(n0) = {gd_at_n0}"
    );
}

#[test]
fn each_class_is_four_times_the_variance_of_the_one_before() {
    for (i, class) in Class::ALL.into_iter().enumerate() {
        assert_eq!(class.gd_n0(), ISO_GD_N0[i], "{class:?}");
    }
    let var = |c| {
        let (h, _) = one_period(&RandomRoad::generate(spec(c, 3)).unwrap());
        h.iter().map(|v| v * v).sum::<f64>() / h.len() as f64
    };
    let (b, c, d) = (var(Class::B), var(Class::C), var(Class::D));
    assert!((c / b - 4.0).abs() < 1e-6 && (d / c - 4.0).abs() < 1e-6);
}

#[test]
fn same_seed_same_road_other_seed_other_road() {
    let a = RandomRoad::generate(spec(Class::C, 11)).unwrap();
    let b = RandomRoad::generate(spec(Class::C, 11)).unwrap();
    let c = RandomRoad::generate(spec(Class::C, 12)).unwrap();
    let xs: Vec<f64> = (0..2000).map(|i| 0.37 * i as f64).collect();
    let h = |r: &RandomRoad| -> Vec<f64> { xs.iter().map(|&x| r.height_and_slope(x).0).collect() };
    assert_eq!(h(&a), h(&b));
    let diff = h(&a)
        .iter()
        .zip(h(&c))
        .filter(|(p, q)| (*p - q).abs() > 1e-4)
        .count();
    assert!(
        diff > 1000,
        "seeds 11 and 12 differ at only {diff} of 2000 points"
    );
}

#[test]
fn random_road_starts_flat_is_continuous_and_its_slope_is_its_derivative() {
    let road = RandomRoad::generate(spec(Class::D, 5)).unwrap();
    let s = *road.spec();
    assert_eq!(road.height_and_slope(s.start - 0.1), (0.0, 0.0));
    let mut max_jump: f64 = 0.0;
    let step = 1e-3;
    for i in 0..20_000 {
        let x = s.start + i as f64 * step;
        let (h0, _) = road.height_and_slope(x);
        let (h1, _) = road.height_and_slope(x + step);
        max_jump = max_jump.max((h1 - h0).abs());
        // Slope: mid-segment value against the secant over a small interval.
        let xm = x + 0.5 * step;
        let (_, slope) = road.height_and_slope(xm);
        let secant =
            (road.height_and_slope(xm + 1e-7).0 - road.height_and_slope(xm - 1e-7).0) / 2e-7;
        assert!(
            (slope - secant).abs() < 1e-5 * (1.0 + slope.abs()),
            "x = {xm}"
        );
    }
    // Class D's steepest slopes are well below 1: a 1 mm step moves < 1 mm.
    assert!(max_jump < 1e-3, "jump {max_jump}");
    // The period wraps continuously.
    let end = s.start + s.length;
    let (a, b) = (
        road.height_and_slope(end - 1e-9).0,
        road.height_and_slope(end + 1e-9).0,
    );
    assert!((a - b).abs() < 1e-6);
}

#[test]
fn the_model_sees_the_road_under_each_tire_and_its_rate() {
    let model = Model::new(Params::default()).unwrap();
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    // The car at equilibrium, moved 3 m ahead and rolling at 12 m/s.
    let mut state: State = eq.state;
    state.q[1] += 3.0;
    state.qd[1] = 12.0;
    let (amp, lambda) = (0.02, 2.5);
    let mut scenario = Scenario::standing_start();
    scenario.road = Road::Sinusoid {
        amplitude: amp,
        wavelength: lambda,
        start: -100.0,
    };
    let input = scenario.input(&model, 0.0, &state);
    let (x, xdot) = model.tire_x(&state);
    for k in 0..2 {
        // The hub's x in the frame: x_f + hinge + link (docs/model.md kinematics).
        let q = &state.q;
        let (hx, beta, l) = if k == 0 {
            (0.40, q[10], 0.33)
        } else {
            (-0.45, q[9], 0.35)
        };
        let (th, hy) = (q[0], -0.03);
        let x_hub = q[1] + th.cos() * hx - th.sin() * hy + l * beta.cos();
        assert!((x[k] - x_hub).abs() < 1e-12);
        assert!((xdot[k] - 12.0).abs() < 1e-12);
        let phase = 2.0 * PI * (x_hub + 100.0) / lambda;
        assert!((input.road_height[k] - amp * phase.sin()).abs() < 1e-12);
        let rate = amp * 2.0 * PI / lambda * phase.cos() * 12.0;
        assert!((input.road_rate[k] - rate).abs() < 1e-10, "{k}");
    }
    assert_eq!(input.torque, [0.0, 300.0]);
}
