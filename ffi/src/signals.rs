//! Overrides and faults for C hosts: the core's `SignalBench` behind a
//! handle (docs/testing.md has every formula).
//!
//! Each C signal lives in a bench of its own, applied in the order of the
//! ids, each on the value the ones before left: exactly one `SignalBench`
//! with the signals in that order (its documented order), and clearing one
//! signal leaves the others' ids, bits and memory as they were.

use crate::status::{Error, HALFCAR_INVALID_ARGUMENT, HALFCAR_NON_FINITE};
use halfcar_core::signals::{Activation, Dropout, Effect, Signal, SignalBench, Target};
use halfcar_core::{Input, N_CHANNELS};

/// Most signals on one simulation (ids `0 … HALFCAR_MAX_SIGNALS − 1`).
pub const HALFCAR_MAX_SIGNALS: usize = 16;
/// Length of a delay line: a delay of `n` steps needs `1 ≤ n < 64`.
pub const HALFCAR_DELAY_LINE: usize = 64;

/// What a signal does (`value` of `halfcar_signal_add` is its parameter).
pub type HalfcarEffect = u32;
/// Override: `y = value`.
pub const HALFCAR_EFFECT_REPLACE: HalfcarEffect = 0;
/// Override: `y = x + value`.
pub const HALFCAR_EFFECT_ADD: HalfcarEffect = 1;
/// Override: `y = value · x`.
pub const HALFCAR_EFFECT_MULTIPLY: HalfcarEffect = 2;
/// Fault, stuck at a value: `y = value`.
pub const HALFCAR_EFFECT_STUCK: HalfcarEffect = 3;
/// Fault, stuck at the value at activation (`value` unused, 0).
pub const HALFCAR_EFFECT_STUCK_LAST: HalfcarEffect = 4;
/// Fault, offset: `y = x + value`.
pub const HALFCAR_EFFECT_OFFSET: HalfcarEffect = 5;
/// Fault, gain: `y = value · x`.
pub const HALFCAR_EFFECT_GAIN: HalfcarEffect = 6;
/// Fault, Gaussian noise of standard deviation `value` ≥ 0 from `seed`.
pub const HALFCAR_EFFECT_NOISE: HalfcarEffect = 7;
/// Fault, dropout holding the last value delivered (`value` unused, 0).
pub const HALFCAR_EFFECT_DROPOUT_HOLD: HalfcarEffect = 8;
/// Fault, dropout to 0 (`value` unused, 0).
pub const HALFCAR_EFFECT_DROPOUT_ZERO: HalfcarEffect = 9;
/// Fault, dropout to NaN, sensors only (`value` unused, 0).
pub const HALFCAR_EFFECT_DROPOUT_NAN: HalfcarEffect = 10;
/// Fault, delay by `value` steps (a whole number, `1 ≤ value < 64`).
pub const HALFCAR_EFFECT_DELAY: HalfcarEffect = 11;
/// Fault, quantisation to steps of `value` > 0: `y = value · round(x / value)`.
pub const HALFCAR_EFFECT_QUANTIZE: HalfcarEffect = 12;
/// Fault, rate limit of `value` > 0 units per second.
pub const HALFCAR_EFFECT_RATE_LIMIT: HalfcarEffect = 13;

/// One signal's bench.
type Bench = SignalBench<1, HALFCAR_DELAY_LINE>;

/// The signals of one simulation.
#[derive(Clone, Debug, Default)]
pub(crate) struct Signals {
    slots: [Option<Bench>; HALFCAR_MAX_SIGNALS],
    /// The input signals' benches as the last `apply_input` found them,
    /// for `undo_input` (sensor signals act after the step only).
    before_input: [Option<Bench>; HALFCAR_MAX_SIGNALS],
}

/// The bench holds a signal on an input.
fn on_input(bench: &Bench) -> bool {
    matches!(bench.get(0), Some(s) if matches!(s.target, Target::Input(_)))
}

fn invalid(message: String) -> Error {
    Error::new(HALFCAR_INVALID_ARGUMENT, message)
}

/// The core effect of `kind` with parameter `value` and `seed`.
pub(crate) fn effect(kind: HalfcarEffect, value: f64, seed: u64) -> Result<Effect, Error> {
    if !value.is_finite() {
        return Err(Error::new(
            HALFCAR_NON_FINITE,
            format!("value = {value} is not finite"),
        ));
    }
    let unused = |effect: Effect| {
        if value == 0.0 {
            Ok(effect)
        } else {
            Err(invalid(format!(
                "value = {value}: the {} effect takes no value (pass 0)",
                effect.name()
            )))
        }
    };
    Ok(match kind {
        HALFCAR_EFFECT_REPLACE => Effect::Replace(value),
        HALFCAR_EFFECT_ADD => Effect::Add(value),
        HALFCAR_EFFECT_MULTIPLY => Effect::Multiply(value),
        HALFCAR_EFFECT_STUCK => Effect::StuckAt(value),
        HALFCAR_EFFECT_STUCK_LAST => unused(Effect::StuckLast)?,
        HALFCAR_EFFECT_OFFSET => Effect::Offset(value),
        HALFCAR_EFFECT_GAIN => Effect::Gain(value),
        HALFCAR_EFFECT_NOISE => Effect::Noise {
            std_dev: value,
            seed,
        },
        HALFCAR_EFFECT_DROPOUT_HOLD => unused(Effect::Dropout(Dropout::Hold))?,
        HALFCAR_EFFECT_DROPOUT_ZERO => unused(Effect::Dropout(Dropout::Zero))?,
        HALFCAR_EFFECT_DROPOUT_NAN => unused(Effect::Dropout(Dropout::Nan))?,
        HALFCAR_EFFECT_DELAY => {
            if value.fract() != 0.0 || !(1.0..HALFCAR_DELAY_LINE as f64).contains(&value) {
                return Err(invalid(format!(
                    "value = {value}: a delay is a whole number of steps, 1 to {}",
                    HALFCAR_DELAY_LINE - 1
                )));
            }
            Effect::Delay(value as u32)
        }
        HALFCAR_EFFECT_QUANTIZE => Effect::Quantize(value),
        HALFCAR_EFFECT_RATE_LIMIT => Effect::RateLimit(value),
        _ => return Err(invalid(format!("unknown effect {kind}"))),
    })
}

impl Signals {
    /// Add a signal on `target` (a name) active for `start ≤ t < end`;
    /// returns its id, the lowest free one.
    pub fn add(
        &mut self,
        target: &str,
        effect: Effect,
        start: f64,
        end: f64,
    ) -> Result<usize, Error> {
        let on = Target::by_name(target).ok_or_else(|| {
            invalid(format!(
                "target `{target}` is no input (T_F, T_R, eta_F, …, or u.T_F, …) \
                 and no sensor channel (halfcar_output_name; not time or step)"
            ))
        })?;
        if start.is_nan() || end.is_nan() || start.is_infinite() {
            return Err(Error::new(
                HALFCAR_NON_FINITE,
                format!("the window start = {start} s, end = {end} s must be numbers, start finite (end may be +infinity)"),
            ));
        }
        let id = self.slots.iter().position(Option::is_none).ok_or_else(|| {
            invalid(format!(
                "no room for another signal: {HALFCAR_MAX_SIGNALS} are in use (clear one)"
            ))
        })?;
        let mut bench = SignalBench::new();
        bench
            .add(Signal::new(on, effect, Activation::window(start, end)))
            .map_err(|e| {
                invalid(format!(
                    "{} on `{target}` from {start} s to {end} s: {e}",
                    effect.name()
                ))
            })?;
        self.slots[id] = Some(bench);
        Ok(id)
    }

    /// Remove signal `id`.
    pub fn clear(&mut self, id: usize) -> Result<(), Error> {
        match self.slots.get_mut(id) {
            Some(slot @ Some(_)) => {
                *slot = None;
                Ok(())
            }
            _ => Err(invalid(format!("no signal with id {id}"))),
        }
    }

    /// Forget every signal's memory (held values, delay lines, noise back
    /// to its seed), as at the start of a run.
    pub fn restart(&mut self) {
        for bench in self.slots.iter_mut().flatten() {
            bench.reset();
        }
    }

    /// Remove every signal.
    pub fn clear_all(&mut self) {
        *self = Signals::default();
    }

    /// Bit `id` set: signal `id` was active in its last sample.
    pub fn active(&self) -> u64 {
        self.slots
            .iter()
            .enumerate()
            .filter(|(_, s)| s.as_ref().is_some_and(|b| b.active().contains(0)))
            .fold(0, |bits, (id, _)| bits | 1 << id)
    }

    /// The input signals on `input` for the step starting at `time` [s];
    /// what they remembered before is kept for `undo_input`.
    pub fn apply_input(&mut self, time: f64, input: &mut Input) {
        for (bench, before) in self.slots.iter_mut().zip(&mut self.before_input) {
            match bench {
                Some(b) if on_input(b) => {
                    *before = Some(b.clone());
                    b.apply_input(time, input);
                }
                _ => *before = None,
            }
        }
    }

    /// Undo the last `apply_input` (its step was refused): the input
    /// signals remember what they did before it, as the sensor ones do.
    pub fn undo_input(&mut self) {
        for (bench, before) in self.slots.iter_mut().zip(&mut self.before_input) {
            if let Some(b) = before.take() {
                *bench = Some(b);
            }
        }
    }

    /// The faulted sensor values for the true ones `truth` at `time` [s].
    pub fn apply_outputs(&mut self, time: f64, truth: &[f64; N_CHANNELS]) -> [f64; N_CHANNELS] {
        let mut seen = *truth;
        for bench in self.slots.iter_mut().flatten() {
            seen = bench.apply_outputs(time, &seen);
        }
        seen
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chained_single_benches_act_as_one_bench_in_id_order() {
        let wheel = Target::by_name("wheel_speed_R").unwrap();
        let mut one: SignalBench<2> = SignalBench::new();
        one.add(Signal::new(wheel, Effect::Gain(2.0), Activation::from(0.0)))
            .unwrap();
        one.add(Signal::new(
            wheel,
            Effect::Offset(1.0),
            Activation::window(1.0, 2.0),
        ))
        .unwrap();
        let mut chained = Signals::default();
        chained
            .add("wheel_speed_R", Effect::Gain(2.0), 0.0, f64::INFINITY)
            .unwrap();
        chained
            .add("wheel_speed_R", Effect::Offset(1.0), 1.0, 2.0)
            .unwrap();
        let mut truth = [0.0; N_CHANNELS];
        for k in 0..30 {
            let t = 0.1 * k as f64;
            truth[8] = t * 10.0;
            assert_eq!(
                chained.apply_outputs(t, &truth),
                one.apply_outputs(t, &truth)
            );
            assert_eq!(chained.active(), one.active().0);
        }
        chained.clear(0).unwrap();
        assert_eq!(
            chained.active(),
            0,
            "signal 1 is outside its window at 2.9 s"
        );
        assert!(chained.clear(0).is_err());
        assert_eq!(
            chained
                .add("pitch_rate", Effect::Add(1.0), 0.0, 1.0)
                .unwrap(),
            0,
            "the freed id is taken again"
        );
    }
}
