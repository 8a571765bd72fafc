//! Signals with overrides and faults: what a HIL bench does to the wires
//! between the car and the controller.
//!
//! A [`SignalBench`] holds up to `N` [`Signal`]s. Each one acts on one
//! *target* — an input `u` (torques, road) or an output channel (the
//! sensors of `Outputs::CHANNELS`) — with one [`Effect`]: an override
//! (`replace`, `add`, `multiply`, as CarSim's import variables) or a fault
//! (stuck-at, offset, gain, noise, dropout, delay, quantisation, rate limit,
//! as Simulink Fault Analyzer's). It is active in a time window or while its
//! host says so (an event of a test, a command of a client).
//!
//! A host calls it twice per step, at fixed points:
//!
//! 1. [`SignalBench::apply_input`] on the input, at the time the step
//!    starts, before `Plant::step`: the plant is driven with what the
//!    bench made of the input;
//! 2. [`SignalBench::apply_outputs`] on the output channel values the step
//!    produced, at the time the step ends: it returns the *faulted* values
//!    (what the controller sees) and leaves the true ones in the plant.
//!
//! Within each call, signals act in slot order (a signal takes the lowest
//! free slot, so without removals that is the order they were added), each
//! on the value the previous ones left, so a gain then an offset is `k x + b`.
//! Every signal sees every sample, active or not (a delay line fills, a rate
//! limiter follows), so what it does on activation depends only on the
//! series, never on when the host happened to look. [`SignalBench::active`]
//! is the bit set of the signals active in their last sample, for the
//! published state. The formulas of each effect are those of
//! [`Effect`] and docs/testing.md.
//!
//! Guarantees: no allocation (capacity `N` and the delay line length `D`
//! are in the type), no panic, no clock, the same numbers on every target
//! (an integer PRNG, module [`rng`], and the elementary functions of
//! [`crate::real`]).
//!
//! ```
//! use halfcar_core::signals::{Activation, Effect, Signal, SignalBench, Target};
//! use halfcar_core::{Input, N_CHANNELS};
//! let mut bench: SignalBench<4> = SignalBench::new();
//! let wheel = Target::by_name("wheel_speed_R").unwrap();
//! bench.add(Signal::new(wheel, Effect::Offset(2.0), Activation::window(1.0, 2.0))).unwrap();
//! let mut input = Input::rear_torque(300.0);
//! bench.apply_input(1.5, &mut input);
//! let mut truth = [0.0; N_CHANNELS];
//! truth[8] = 40.0;
//! let seen = bench.apply_outputs(1.5, &truth);
//! assert_eq!(seen[8], 42.0);
//! assert!(bench.active().contains(0));
//! ```

pub mod rng;

use crate::coords::{INPUT_NAMES, NU};
use crate::outputs::{Outputs, N_CHANNELS};
use crate::real::Real;
use crate::state::Input;
use core::fmt;
use rng::Rng;

/// What a signal acts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Target {
    /// Input `u[i]` in `coords::INPUT_NAMES` order (`T_F`, `T_R`, `eta_F`, …).
    Input(usize),
    /// Output channel `i` of `Outputs::CHANNELS` (not `time` or `step`).
    Output(usize),
}

impl Target {
    /// `u.<input>` (or a bare input name such as `T_R`) or an output
    /// channel name such as `wheel_speed_R`.
    pub fn by_name(name: &str) -> Option<Target> {
        let bare = name.strip_prefix("u.").unwrap_or(name);
        if let Some(i) = INPUT_NAMES.iter().position(|n| *n == bare) {
            return Some(Target::Input(i));
        }
        match Outputs::channel_index(name) {
            Some(i) if i >= FIRST_SENSOR => Some(Target::Output(i)),
            _ => None,
        }
    }

    /// The name: `u.T_R` for inputs, the channel name for outputs.
    pub fn name(&self) -> &'static str {
        const U_NAMES: [&str; NU] = [
            "u.T_F",
            "u.T_R",
            "u.eta_F",
            "u.eta_R",
            "u.eta_dot_F",
            "u.eta_dot_R",
        ];
        match *self {
            Target::Input(i) => U_NAMES.get(i).copied().unwrap_or("?"),
            Target::Output(i) => Outputs::CHANNELS.get(i).map_or("?", |c| c.name),
        }
    }

    fn is_valid(&self) -> bool {
        match *self {
            Target::Input(i) => i < NU,
            Target::Output(i) => (FIRST_SENSOR..N_CHANNELS).contains(&i),
        }
    }
}

/// `time` and `step` are the clock, not sensors: no signal acts on them.
const FIRST_SENSOR: usize = 2;

/// What a dropped-out signal reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Dropout {
    /// The last value delivered before the dropout (the previous sample's output).
    Hold,
    /// Zero.
    Zero,
    /// NaN (outputs only: the plant refuses a NaN input).
    Nan,
}

/// What a signal does to its target's value `x_k` at sample `k` while
/// active; `y_k` is what it passes on. Units are the target's.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Effect {
    /// Override: `y = v`.
    Replace(Real),
    /// Override: `y = x + v`.
    Add(Real),
    /// Override: `y = v x`.
    Multiply(Real),
    /// Fault, stuck at a value: `y = v`.
    StuckAt(Real),
    /// Fault, stuck at the value at activation: `y_k = x_a`, `a` the first
    /// active sample.
    StuckLast,
    /// Fault, offset: `y = x + b`.
    Offset(Real),
    /// Fault, gain: `y = k x`.
    Gain(Real),
    /// Fault, white Gaussian noise: `y_k = x_k + σ n_j`, `n_j` the `j`-th
    /// standard normal of the generator seeded with `seed`, `j` counting
    /// active samples from 0.
    Noise {
        /// Standard deviation `σ` ≥ 0, in the target's unit.
        std_dev: Real,
        /// Seed of the generator (`rng::Rng::new`).
        seed: u64,
    },
    /// Fault, dropout: `y` is the last value delivered before activation
    /// (`Hold`: `y_k = y_{a−1}`), `0` or NaN.
    Dropout(Dropout),
    /// Fault, delay by `n` samples: `y_k = x_{k−n}` (before `n` samples
    /// exist, the first one), `1 ≤ n < D`.
    Delay(u32),
    /// Fault, quantisation to steps of `q > 0`: `y = q · round(x / q)`
    /// (halves away from zero).
    Quantize(Real),
    /// Fault, rate limit `r > 0` [unit/s]: `y_k = y_{k−1} + clamp(x_k −
    /// y_{k−1}, −r Δt, r Δt)`, `Δt = t_k − t_{k−1}`.
    RateLimit(Real),
}

// Evaluated here, so that the order check of `Effect::KINDS` runs with
// this crate's build.
const _: [Effect; 12] = Effect::KINDS;

impl Effect {
    /// Every effect's name as in test files (`replace`, `stuck-last`,
    /// `rate-limit`, …): the overrides first, then the faults, in the
    /// order of the variants (the control service's codes, from 1).
    pub const NAMES: [&'static str; 12] = [
        "replace",
        "add",
        "multiply",
        "stuck",
        "stuck-last",
        "offset",
        "gain",
        "noise",
        "dropout",
        "delay",
        "quantize",
        "rate-limit",
    ];
    /// How many of `NAMES` are overrides.
    const OVERRIDES: usize = 3;

    /// One of each effect, zero parameters (a dropout holds), in `NAMES`
    /// order: `KINDS[i].index() == i`, which the build checks.
    pub const KINDS: [Effect; 12] = {
        let kinds = [
            Effect::Replace(0.0),
            Effect::Add(0.0),
            Effect::Multiply(0.0),
            Effect::StuckAt(0.0),
            Effect::StuckLast,
            Effect::Offset(0.0),
            Effect::Gain(0.0),
            Effect::Noise {
                std_dev: 0.0,
                seed: 0,
            },
            Effect::Dropout(Dropout::Hold),
            Effect::Delay(0),
            Effect::Quantize(0.0),
            Effect::RateLimit(0.0),
        ];
        let mut i = 0;
        while i < kinds.len() {
            assert!(kinds[i].index() == i, "KINDS is out of NAMES order");
            i += 1;
        }
        kinds
    };

    /// Position of the effect's name in `NAMES`.
    pub const fn index(&self) -> usize {
        match self {
            Effect::Replace(_) => 0,
            Effect::Add(_) => 1,
            Effect::Multiply(_) => 2,
            Effect::StuckAt(_) => 3,
            Effect::StuckLast => 4,
            Effect::Offset(_) => 5,
            Effect::Gain(_) => 6,
            Effect::Noise { .. } => 7,
            Effect::Dropout(_) => 8,
            Effect::Delay(_) => 9,
            Effect::Quantize(_) => 10,
            Effect::RateLimit(_) => 11,
        }
    }

    /// Name as in test files (`NAMES`).
    pub const fn name(&self) -> &'static str {
        Self::NAMES[self.index()]
    }

    /// Position of `name` in `NAMES` (`None`: no such effect).
    pub fn index_of(name: &str) -> Option<usize> {
        Self::NAMES.iter().position(|n| *n == name)
    }

    /// The names of the overrides (`replace`, `add`, `multiply`).
    pub fn override_names() -> &'static [&'static str] {
        &Self::NAMES[..Self::OVERRIDES]
    }

    /// The names of the faults (`stuck` to `rate-limit`).
    pub fn fault_names() -> &'static [&'static str] {
        &Self::NAMES[Self::OVERRIDES..]
    }

    /// An override (`replace`, `add`, `multiply`) rather than a fault.
    pub const fn is_override(&self) -> bool {
        self.index() < Self::OVERRIDES
    }
}

/// When a signal is active.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Activation {
    /// For samples at times `start ≤ t < end` [s] (`end` may be infinite).
    Window {
        /// First time [s].
        start: Real,
        /// End time [s], excluded.
        end: Real,
    },
    /// While the host says so ([`SignalBench::set_active`]); off at first.
    Manual,
}

impl Activation {
    /// Active for `start ≤ t < end` [s].
    pub const fn window(start: Real, end: Real) -> Activation {
        Activation::Window { start, end }
    }

    /// Active from `start` [s] on.
    pub const fn from(start: Real) -> Activation {
        Activation::Window {
            start,
            end: Real::INFINITY,
        }
    }
}

/// One override or fault on one target.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Signal {
    /// What it acts on.
    pub target: Target,
    /// What it does.
    pub effect: Effect,
    /// When.
    pub activation: Activation,
}

impl Signal {
    /// A signal.
    pub const fn new(target: Target, effect: Effect, activation: Activation) -> Signal {
        Signal {
            target,
            effect,
            activation,
        }
    }
}

/// Slot of a signal in its bench (from 0; the lowest free one when it was
/// added, so the order added if none was removed); also its bit in
/// [`ActiveSet`].
pub type SignalId = usize;

/// Which signals were active in their last sample: bit `id` set for
/// signal `id`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ActiveSet(pub u64);

impl ActiveSet {
    /// Signal `id` is active.
    pub const fn contains(&self, id: SignalId) -> bool {
        id < 64 && self.0 & (1 << id) != 0
    }
}

/// Why a signal was refused, or an id unknown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SignalError {
    /// The bench already holds `N` signals.
    Full,
    /// No such input, or an output that is not a sensor (`time`, `step`).
    BadTarget,
    /// A parameter out of its range; says which rule.
    BadParameter(&'static str),
    /// No signal with this id.
    UnknownId,
}

impl fmt::Display for SignalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SignalError::Full => f.write_str("no room for another signal"),
            SignalError::BadTarget => {
                f.write_str("no such input or sensor channel (time and step cannot be faulted)")
            }
            SignalError::BadParameter(why) => f.write_str(why),
            SignalError::UnknownId => f.write_str("no signal with this id"),
        }
    }
}

impl core::error::Error for SignalError {}

/// One signal and what it remembers between samples.
#[derive(Clone, Copy, Debug)]
struct Slot<const D: usize> {
    signal: Signal,
    manual: bool,
    /// Active in the last sample.
    active: bool,
    /// Value held by `StuckLast` and `Dropout(Hold)`.
    held: Real,
    /// Output and time of the last sample, once there is one.
    last: Option<(Real, Real)>,
    rng: Rng,
    /// Delay line: the last `filled` inputs, the newest at `head`.
    ring: [Real; D],
    head: usize,
    filled: usize,
}

impl<const D: usize> Slot<D> {
    fn new(signal: Signal) -> Slot<D> {
        let seed = match signal.effect {
            Effect::Noise { seed, .. } => seed,
            _ => 0,
        };
        Slot {
            signal,
            manual: false,
            active: false,
            held: 0.0,
            last: None,
            rng: Rng::new(seed),
            ring: [0.0; D],
            head: 0,
            filled: 0,
        }
    }

    fn holds(&self, time: Real) -> bool {
        match self.signal.activation {
            Activation::Window { start, end } => start <= time && time < end,
            Activation::Manual => self.manual,
        }
    }

    /// The signal's output for input `x` at `time`; updates its memory.
    fn sample(&mut self, time: Real, x: Real) -> Real {
        let active = self.holds(time);
        let rising = active && !self.active;
        if let Effect::Delay(_) = self.signal.effect {
            if D > 0 {
                self.head = (self.head + 1) % D;
                self.ring[self.head] = x;
                self.filled = (self.filled + 1).min(D);
            }
        }
        let y = if !active {
            x
        } else {
            match self.signal.effect {
                Effect::Replace(v) | Effect::StuckAt(v) => v,
                Effect::Add(v) | Effect::Offset(v) => x + v,
                Effect::Multiply(k) | Effect::Gain(k) => k * x,
                Effect::StuckLast => {
                    if rising {
                        self.held = x;
                    }
                    self.held
                }
                Effect::Noise { std_dev, .. } => x + std_dev * self.rng.normal(),
                Effect::Dropout(Dropout::Hold) => {
                    if rising {
                        self.held = self.last.map_or(x, |(y, _)| y);
                    }
                    self.held
                }
                Effect::Dropout(Dropout::Zero) => 0.0,
                Effect::Dropout(Dropout::Nan) => Real::NAN,
                Effect::Delay(n) => {
                    // `filled ≥ 1` here; the oldest sample stands in until `n` exist.
                    let back = (n as usize).min(self.filled.saturating_sub(1));
                    let at = (self.head + D - back) % D.max(1);
                    self.ring.get(at).copied().unwrap_or(x)
                }
                Effect::Quantize(q) => q * crate::real::round(x / q),
                Effect::RateLimit(r) => match self.last {
                    Some((y0, t0)) => {
                        let step = r * (time - t0).max(0.0);
                        // `Real::clamp`'s results without its panic path,
                        // whose message formats floats (~10 KB of flash).
                        let change = x - y0;
                        y0 + if change < -step {
                            -step
                        } else if change > step {
                            step
                        } else {
                            change
                        }
                    }
                    None => x,
                },
            }
        };
        self.active = active;
        self.last = Some((y, time));
        y
    }
}

/// Up to `N ≤ 64` overrides and faults, each with a delay line of `D`
/// samples (a `Delay(n)` needs `n < D`; `D = 0` allows no delay). Memory:
/// about `N · (8 D + 120)` bytes with `Real = f64`, all inline.
#[derive(Clone, Debug)]
pub struct SignalBench<const N: usize, const D: usize = 64> {
    slots: [Option<Slot<D>>; N],
    /// Bit `i` set: slot `i` holds a signal. The per-sample calls visit
    /// only these: testing all 64 slots of a 512-sample bench, each in a
    /// page of its own, cost ~115 ns per step even with none occupied.
    occupied: u64,
}

impl<const N: usize, const D: usize> Default for SignalBench<N, D> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize, const D: usize> SignalBench<N, D> {
    const FITS_THE_ACTIVE_SET: () = assert!(N <= 64, "an ActiveSet has 64 bits");

    /// An empty bench.
    pub const fn new() -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::FITS_THE_ACTIVE_SET;
        SignalBench {
            slots: [const { None }; N],
            occupied: 0,
        }
    }

    /// Number of signals (occupied slots).
    pub const fn len(&self) -> usize {
        self.occupied.count_ones() as usize
    }

    /// No signals.
    pub const fn is_empty(&self) -> bool {
        self.occupied == 0
    }

    /// Call `f` on every occupied slot, in ascending order (the order of
    /// their ids), without touching the free ones.
    #[inline]
    fn for_each_slot(&mut self, mut f: impl FnMut(&mut Slot<D>)) {
        let mut bits = self.occupied;
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if let Some(Some(slot)) = self.slots.get_mut(i) {
                f(slot);
            }
        }
    }

    /// Add a signal after checking it, in the lowest free slot; returns its
    /// id (its slot, and its bit in `active()`).
    pub fn add(&mut self, signal: Signal) -> Result<SignalId, SignalError> {
        check(&signal, D)?;
        let (id, slot) = self
            .slots
            .iter_mut()
            .enumerate()
            .find(|(_, s)| s.is_none())
            .ok_or(SignalError::Full)?;
        *slot = Some(Slot::new(signal));
        self.occupied |= 1 << id;
        Ok(id)
    }

    /// Remove signal `id`; its slot is free for the next `add`.
    pub fn remove(&mut self, id: SignalId) -> Result<Signal, SignalError> {
        let slot = self
            .slots
            .get_mut(id)
            .and_then(Option::take)
            .ok_or(SignalError::UnknownId)?;
        self.occupied &= !(1 << id);
        Ok(slot.signal)
    }

    /// Remove every signal.
    pub fn clear(&mut self) {
        for slot in &mut self.slots {
            *slot = None;
        }
        self.occupied = 0;
    }

    /// A `Manual` signal's switch (`Some(on)`), for any signal `id` in the bench.
    pub fn is_switched_on(&self, id: SignalId) -> Option<bool> {
        self.slots.get(id)?.as_ref().map(|s| s.manual)
    }

    /// The signal `id`.
    pub fn get(&self, id: SignalId) -> Option<&Signal> {
        self.slots.get(id)?.as_ref().map(|s| &s.signal)
    }

    /// Switch a `Manual` signal on or off (from the next sample on). For a
    /// windowed signal the flag is kept but has no effect.
    pub fn set_active(&mut self, id: SignalId, on: bool) -> Result<(), SignalError> {
        let slot = self
            .slots
            .get_mut(id)
            .and_then(Option::as_mut)
            .ok_or(SignalError::UnknownId)?;
        slot.manual = on;
        Ok(())
    }

    /// Forget every signal's memory (held values, delay lines, generators
    /// back to their seeds, manual flags off), as at the start of a run.
    pub fn reset(&mut self) {
        self.for_each_slot(|slot| *slot = Slot::new(slot.signal));
    }

    /// The signals active in their last sample.
    pub fn active(&self) -> ActiveSet {
        let (mut active, mut bits) = (0u64, self.occupied);
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if let Some(Some(slot)) = self.slots.get(i) {
                if slot.active {
                    active |= 1 << i;
                }
            }
        }
        ActiveSet(active)
    }

    /// Apply the input signals to `input` for the step starting at `time`
    /// [s]; call once per step, before `Plant::step`.
    pub fn apply_input(&mut self, time: Real, input: &mut Input) {
        let mut u = input.to_array();
        self.for_each_slot(|slot| {
            if let Target::Input(i) = slot.signal.target {
                if let Some(x) = u.get_mut(i) {
                    *x = slot.sample(time, *x);
                }
            }
        });
        *input = Input::from_array(u);
    }

    /// The sensor values a controller sees for the true output channel
    /// values `truth` (in `Outputs::CHANNELS` order) of the sample at
    /// `time` [s]; call once per step, after `Plant::step`.
    pub fn apply_outputs(&mut self, time: Real, truth: &[Real; N_CHANNELS]) -> [Real; N_CHANNELS] {
        let mut seen = *truth;
        self.for_each_slot(|slot| {
            if let Target::Output(i) = slot.signal.target {
                if let Some(x) = seen.get_mut(i) {
                    *x = slot.sample(time, *x);
                }
            }
        });
        seen
    }
}

/// Check a signal for a bench with delay lines of `d` samples.
pub fn check(signal: &Signal, d: usize) -> Result<(), SignalError> {
    let bad = |why| Err(SignalError::BadParameter(why));
    if !signal.target.is_valid() {
        return Err(SignalError::BadTarget);
    }
    match signal.effect {
        Effect::Replace(v)
        | Effect::Add(v)
        | Effect::Multiply(v)
        | Effect::StuckAt(v)
        | Effect::Offset(v)
        | Effect::Gain(v)
            if !v.is_finite() =>
        {
            return bad("the value must be finite");
        }
        Effect::Noise { std_dev, .. } if !(std_dev.is_finite() && std_dev >= 0.0) => {
            return bad("the standard deviation must be finite and >= 0");
        }
        Effect::Quantize(q) if !(q.is_finite() && q > 0.0) => {
            return bad("the quantisation step must be finite and > 0");
        }
        Effect::RateLimit(r) if !(r.is_finite() && r > 0.0) => {
            return bad("the rate limit must be finite and > 0");
        }
        Effect::Delay(n) if n == 0 || n as usize >= d => {
            return bad("the delay must be at least 1 and below the delay line length");
        }
        Effect::Dropout(Dropout::Nan) if matches!(signal.target, Target::Input(_)) => {
            return bad("an input cannot drop out to NaN (the plant refuses it)");
        }
        _ => {}
    }
    if let Activation::Window { start, end } = signal.activation {
        if !(start.is_finite() && end > start) {
            return bad("the window needs a finite start before its end");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
