// Series are compared sample by sample: indices read best.
#![allow(clippy::needless_range_loop)]

use super::*;

const WHEEL_R: usize = 8;

fn sensor() -> Target {
    Target::by_name("wheel_speed_R").unwrap()
}

/// Run `signals` on the series `x_k` (at t = k ms) of `wheel_speed_R`.
fn run<const N: usize>(signals: &[Signal], xs: &[Real]) -> ([Real; 4096], SignalBench<N>) {
    let mut bench: SignalBench<N> = SignalBench::new();
    for s in signals {
        bench.add(*s).unwrap();
    }
    let mut ys = [0.0; 4096];
    for (k, x) in xs.iter().enumerate() {
        let mut truth = [0.0; N_CHANNELS];
        truth[WHEEL_R] = *x;
        ys[k] = bench.apply_outputs(k as Real * 1e-3, &truth)[WHEEL_R];
    }
    (ys, bench)
}

fn ramp(n: usize) -> [Real; 4096] {
    let mut xs = [0.0; 4096];
    for (k, x) in xs.iter_mut().enumerate().take(n) {
        *x = 10.0 + k as Real * 0.5 + crate::real::sin(k as Real * 0.3);
    }
    xs
}

#[test]
fn names_find_inputs_and_sensors_but_not_the_clock() {
    assert_eq!(Target::by_name("u.T_R"), Some(Target::Input(1)));
    assert_eq!(Target::by_name("eta_F"), Some(Target::Input(2)));
    assert_eq!(
        Target::by_name("wheel_speed_R"),
        Some(Target::Output(WHEEL_R))
    );
    assert_eq!(Target::Output(WHEEL_R).name(), "wheel_speed_R");
    assert_eq!(Target::Input(1).name(), "u.T_R");
    assert_eq!(Target::by_name("time"), None);
    assert_eq!(Target::by_name("step"), None);
    assert_eq!(Target::by_name("wheel_sped_R"), None);
}

#[test]
fn every_effect_has_one_name_and_the_overrides_come_first() {
    let every = Effect::KINDS;
    assert_eq!(every.len(), Effect::NAMES.len());
    let mut seen = [false; 12];
    for e in every {
        assert!(!seen[e.index()], "{e:?} shares index {}", e.index());
        seen[e.index()] = true;
        assert_eq!(Effect::index_of(e.name()), Some(e.index()), "{e:?}");
        let listed = if e.is_override() {
            Effect::override_names()
        } else {
            Effect::fault_names()
        };
        assert!(listed.contains(&e.name()), "{e:?}");
    }
    assert_eq!(Effect::override_names(), ["replace", "add", "multiply"]);
    assert_eq!(Effect::StuckLast.name(), "stuck-last");
    assert_eq!(Effect::RateLimit(1.0).name(), "rate-limit");
    assert_eq!(Effect::index_of("rate_limit"), None);
}

#[test]
fn a_window_includes_its_start_and_excludes_its_end() {
    let s = Signal::new(
        sensor(),
        Effect::Replace(-1.0),
        Activation::window(0.010, 0.020),
    );
    let xs = ramp(30);
    let (ys, _) = run::<1>(&[s], &xs[..30]);
    for k in 0..30 {
        let t = k as Real * 1e-3;
        let inside = (0.010..0.020).contains(&t);
        assert_eq!(ys[k], if inside { -1.0 } else { xs[k] }, "k = {k}");
    }
}

#[test]
fn overrides_and_offset_gain_follow_their_formulas_in_the_order_added() {
    let on = Activation::from(0.0);
    let xs = ramp(20);
    let gain_then_offset = [
        Signal::new(sensor(), Effect::Gain(1.1), on),
        Signal::new(sensor(), Effect::Offset(-2.0), on),
    ];
    let (ys, _) = run::<2>(&gain_then_offset, &xs[..20]);
    let offset_then_gain = [gain_then_offset[1], gain_then_offset[0]];
    let (zs, _) = run::<2>(&offset_then_gain, &xs[..20]);
    let (ms, _) = run::<1>(
        &[Signal::new(sensor(), Effect::Multiply(3.0), on)],
        &xs[..20],
    );
    let (adds, _) = run::<1>(&[Signal::new(sensor(), Effect::Add(0.25), on)], &xs[..20]);
    for k in 0..20 {
        assert_eq!(ys[k], 1.1 * xs[k] - 2.0);
        assert_eq!(zs[k], 1.1 * (xs[k] - 2.0));
        assert_eq!(ms[k], 3.0 * xs[k]);
        assert_eq!(adds[k], xs[k] + 0.25);
    }
}

#[test]
fn stuck_last_holds_the_value_at_the_activation_instant() {
    let s = Signal::new(
        sensor(),
        Effect::StuckLast,
        Activation::window(0.005, 0.015),
    );
    let xs = ramp(25);
    let (ys, _) = run::<1>(&[s], &xs[..25]);
    for k in 0..25 {
        let expected = if (5..15).contains(&k) { xs[5] } else { xs[k] };
        assert_eq!(ys[k], expected, "k = {k}");
    }
}

#[test]
fn dropout_hold_keeps_the_last_delivered_value_zero_and_nan_replace_it() {
    let xs = ramp(12);
    let w = Activation::window(0.004, 0.008);
    let (hold, _) = run::<1>(
        &[Signal::new(sensor(), Effect::Dropout(Dropout::Hold), w)],
        &xs[..12],
    );
    let (zero, _) = run::<1>(
        &[Signal::new(sensor(), Effect::Dropout(Dropout::Zero), w)],
        &xs[..12],
    );
    let (nan, _) = run::<1>(
        &[Signal::new(sensor(), Effect::Dropout(Dropout::Nan), w)],
        &xs[..12],
    );
    for k in 0..12 {
        let out = (4..8).contains(&k);
        assert_eq!(hold[k], if out { xs[3] } else { xs[k] });
        assert_eq!(zero[k], if out { 0.0 } else { xs[k] });
        assert_eq!(nan[k].is_nan(), out);
    }
}

#[test]
fn a_delay_of_n_shifts_the_series_by_exactly_n_samples() {
    let xs = ramp(200);
    for n in [1u32, 7, 63] {
        let s = Signal::new(sensor(), Effect::Delay(n), Activation::from(0.0));
        let (ys, _) = run::<1>(&[s], &xs[..200]);
        for k in 0..200usize {
            let from = k.saturating_sub(n as usize);
            assert_eq!(ys[k], xs[from], "n = {n}, k = {k}");
        }
    }
    // Activated late, it already has its history.
    let s = Signal::new(sensor(), Effect::Delay(5), Activation::from(0.050));
    let (ys, _) = run::<1>(&[s], &xs[..200]);
    assert_eq!(ys[49], xs[49]);
    for k in 50..200 {
        assert_eq!(ys[k], xs[k - 5]);
    }
}

#[test]
fn noise_has_the_configured_standard_deviation_and_is_reproducible() {
    let sigma = 0.3;
    let s = Signal::new(
        sensor(),
        Effect::Noise {
            std_dev: sigma,
            seed: 42,
        },
        Activation::from(0.0),
    );
    let xs = ramp(4096);
    let (ys, mut bench) = run::<1>(&[s], &xs);
    let n = 4096.0;
    let errors = || ys.iter().zip(&xs).map(|(y, x)| y - x);
    let mean = errors().sum::<Real>() / n;
    let sd = crate::real::sqrt(errors().map(|e| (e - mean) * (e - mean)).sum::<Real>() / (n - 1.0));
    // Standard errors at n = 4096: σ/√n ≈ 0.0047 for the mean, σ/√(2n) ≈ 0.0033 for σ.
    assert!(
        mean.abs() < 4.0 * sigma / crate::real::sqrt(n),
        "mean {mean}"
    );
    assert!(
        (sd - sigma).abs() < 4.0 * sigma / crate::real::sqrt(2.0 * n),
        "sd {sd}"
    );
    // Reset gives back the same numbers, bit for bit.
    bench.reset();
    for k in 0..100 {
        let mut truth = [0.0; N_CHANNELS];
        truth[WHEEL_R] = xs[k];
        let y = bench.apply_outputs(k as Real * 1e-3, &truth)[WHEEL_R];
        assert_eq!(y.to_bits(), ys[k].to_bits());
    }
}

#[test]
fn quantisation_rounds_to_the_nearest_step() {
    let s = Signal::new(sensor(), Effect::Quantize(0.5), Activation::from(0.0));
    let (ys, _) = run::<1>(&[s], &[0.24, 0.25, 0.74, -0.26, 3.1]);
    assert_eq!(&ys[..5], &[0.0, 0.5, 0.5, -0.5, 3.0]);
}

#[test]
fn a_rate_limit_bounds_the_slope_and_starts_from_the_true_value() {
    // A step from 0 to 10 at k = 10; limited to 1000 units/s = 1 per ms from k = 5.
    let mut xs = [0.0; 40];
    for x in xs.iter_mut().skip(10) {
        *x = 10.0;
    }
    let s = Signal::new(sensor(), Effect::RateLimit(1000.0), Activation::from(0.005));
    let (ys, _) = run::<1>(&[s], &xs);
    for k in 0..40 {
        let expected = if k < 10 {
            0.0
        } else {
            ((k - 9) as Real).min(10.0)
        };
        assert!((ys[k] - expected).abs() < 1e-9, "k = {k}: {}", ys[k]);
    }
}

#[test]
fn input_signals_act_on_the_input_and_manual_ones_follow_the_host() {
    let mut bench: SignalBench<4> = SignalBench::new();
    let cut = bench
        .add(Signal::new(
            Target::by_name("T_R").unwrap(),
            Effect::Replace(0.0),
            Activation::Manual,
        ))
        .unwrap();
    let bumpy = bench
        .add(Signal::new(
            Target::by_name("eta_F").unwrap(),
            Effect::Add(0.01),
            Activation::from(0.0),
        ))
        .unwrap();
    let mut u = Input::rear_torque(300.0);
    bench.apply_input(0.0, &mut u);
    assert_eq!(u.torque, [0.0, 300.0]);
    assert_eq!(u.road_height, [0.01, 0.0]);
    assert_eq!(bench.active(), ActiveSet(1 << bumpy));
    bench.set_active(cut, true).unwrap();
    let mut u = Input::rear_torque(300.0);
    bench.apply_input(0.001, &mut u);
    assert_eq!(u.torque, [0.0, 0.0]);
    assert!(bench.active().contains(cut) && bench.active().contains(bumpy));
    // Output signals do not touch the input and vice versa.
    let truth = [1.0; N_CHANNELS];
    assert_eq!(bench.apply_outputs(0.001, &truth), truth);
    assert_eq!(bench.set_active(9, true), Err(SignalError::UnknownId));
}

#[test]
fn bad_signals_are_refused_and_a_full_bench_says_so() {
    let mut bench: SignalBench<1, 8> = SignalBench::new();
    let on = Activation::from(0.0);
    let refused = [
        Signal::new(Target::Output(0), Effect::Offset(1.0), on),
        Signal::new(Target::Input(6), Effect::Offset(1.0), on),
        Signal::new(sensor(), Effect::Offset(Real::NAN), on),
        Signal::new(sensor(), Effect::Delay(8), on),
        Signal::new(sensor(), Effect::Delay(0), on),
        Signal::new(sensor(), Effect::Quantize(0.0), on),
        Signal::new(sensor(), Effect::RateLimit(-1.0), on),
        Signal::new(
            sensor(),
            Effect::Noise {
                std_dev: -1.0,
                seed: 0,
            },
            on,
        ),
        Signal::new(Target::Input(0), Effect::Dropout(Dropout::Nan), on),
        Signal::new(sensor(), Effect::Gain(2.0), Activation::window(1.0, 1.0)),
        Signal::new(
            sensor(),
            Effect::Gain(2.0),
            Activation::window(Real::NAN, 1.0),
        ),
    ];
    for s in refused {
        assert!(bench.add(s).is_err(), "{s:?}");
    }
    assert_eq!(
        bench.add(Signal::new(sensor(), Effect::Delay(7), on)),
        Ok(0)
    );
    assert_eq!(
        bench.add(Signal::new(sensor(), Effect::Gain(2.0), on)),
        Err(SignalError::Full)
    );
    assert_eq!(bench.len(), 1);
}

#[test]
fn a_removed_signal_frees_its_slot_and_the_others_keep_theirs() {
    let mut bench: SignalBench<3, 8> = SignalBench::new();
    let on = Activation::from(0.0);
    let offset = |b| Signal::new(sensor(), Effect::Offset(b), on);
    assert_eq!(bench.add(offset(1.0)), Ok(0));
    assert_eq!(bench.add(offset(10.0)), Ok(1));
    assert_eq!(bench.add(offset(100.0)), Ok(2));
    assert_eq!(bench.remove(1), Ok(offset(10.0)));
    assert_eq!(bench.remove(1), Err(SignalError::UnknownId));
    assert_eq!(bench.len(), 2);
    let mut truth = [0.0; N_CHANNELS];
    truth[WHEEL_R] = 5.0;
    assert_eq!(bench.apply_outputs(0.0, &truth)[WHEEL_R], 106.0);
    assert_eq!(bench.active(), ActiveSet(0b101));
    // The free slot is taken again; slot order is the order of application.
    assert_eq!(
        bench.add(Signal::new(sensor(), Effect::Gain(2.0), on)),
        Ok(1)
    );
    assert_eq!(bench.get(1).map(|s| s.effect), Some(Effect::Gain(2.0)));
    assert_eq!(
        bench.apply_outputs(0.001, &truth)[WHEEL_R],
        (5.0 + 1.0) * 2.0 + 100.0
    );
    bench.clear();
    assert!(bench.is_empty());
    assert_eq!(bench.apply_outputs(0.002, &truth)[WHEEL_R], 5.0);
    assert_eq!(bench.active(), ActiveSet(0));
    assert_eq!(bench.add(offset(1.0)), Ok(0));
    assert_eq!(bench.is_switched_on(0), Some(false));
    assert_eq!(bench.is_switched_on(1), None);
}

#[test]
fn all_64_slots_act_and_leave_in_any_order() {
    let mut bench: SignalBench<64, 0> = SignalBench::new();
    let on = Activation::from(0.0);
    // Slot i adds i + 1 to the rear drive torque.
    for i in 0..64 {
        let add = Signal::new(Target::Input(1), Effect::Add((i + 1) as Real), on);
        assert_eq!(bench.add(add), Ok(i));
    }
    assert_eq!(
        bench.add(Signal::new(sensor(), Effect::Add(1.0), on)),
        Err(SignalError::Full)
    );
    for i in (0..64).step_by(2).rev() {
        bench.remove(i).unwrap();
    }
    assert_eq!(bench.len(), 32);
    let mut input = Input::default();
    bench.apply_input(0.0, &mut input);
    // The odd slots are left: 2 + 4 + … + 64.
    assert_eq!(input.torque[1], 1056.0);
    assert_eq!(bench.active(), ActiveSet(0xAAAA_AAAA_AAAA_AAAA));
    bench.remove(63).unwrap();
    let mut input = Input::default();
    bench.apply_input(0.001, &mut input);
    assert_eq!(input.torque[1], 1056.0 - 64.0);
}
