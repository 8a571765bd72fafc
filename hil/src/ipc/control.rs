//! The control service `<prefix>/control`: clients add, remove, clear,
//! switch and list the overrides and faults of a running model
//! (request-response, [`ControlRequest`] → [`ControlResponse`]).
//!
//! Payloads follow the rules of `payload`: `#[repr(C)]`, only
//! `u64`/`f64`/`u32`, explicit type names; docs/ipc.md lists every field
//! and offset (asserted below). A signal travels as a [`SignalSpec`]:
//! target, effect (its code derived from `Effect::NAMES`: [`code_of`],
//! [`effect_of_code`]) with its parameters, activation. [`check_request`]
//! checks every field of a request in wire order ([`decode`] those of its
//! signal) and names the first bad one with a [`Reason`]; a field the
//! command or effect does not use must be 0. [`Bench`](crate::server::cycle::Bench)
//! holds at most [`MAX_SIGNALS`] signals; the loop serves at most
//! [`CONTROL_REQUESTS_PER_PERIOD`] requests per period (the rest wait in
//! iceoryx2's queue for the next one).

use halfcar_core::coords::NU;
use halfcar_core::signals::{
    self, Activation, Dropout, Effect, Signal, SignalError, SignalId, Target,
};
use halfcar_core::{Outputs, N_CHANNELS};
use halfcar_sim::testing::file::{DELAY_LINE, MAX_SIGNALS};
use iceoryx2::prelude::ZeroCopySend;
use std::fmt;

/// Control requests the loop serves per period (clocked) or per poll
/// (lock-step); more wait for the next one.
pub const CONTROL_REQUESTS_PER_PERIOD: usize = 4;

/// `ControlRequest::command`: add `signal` in the lowest free slot.
pub const CMD_ADD: u32 = 1;
/// `ControlRequest::command`: remove the signal in `slot`.
pub const CMD_REMOVE: u32 = 2;
/// `ControlRequest::command`: remove every signal.
pub const CMD_CLEAR: u32 = 3;
/// `ControlRequest::command`: switch the manual signal in `slot` on (`on` = 1) or off (0).
pub const CMD_SWITCH: u32 = 4;
/// `ControlRequest::command`: change nothing, answer with the table.
pub const CMD_LIST: u32 = 5;

/// `SignalSpec::target_kind`: an empty slot (in a response's table).
pub const TARGET_NONE: u32 = 0;
/// `SignalSpec::target_kind`: input `u[target_index]` (`T_F, T_R, eta_F, eta_R, eta_dot_F, eta_dot_R`).
pub const TARGET_INPUT: u32 = 1;
/// `SignalSpec::target_kind`: output channel `target_index` of `Outputs::CHANNELS` (2 and up: not time, step).
pub const TARGET_OUTPUT: u32 = 2;

/// `SignalSpec::activation`: active for `start ≤ t < end` [s].
pub const ACTIVATION_WINDOW: u32 = 1;
/// `SignalSpec::activation`: active while switched on (`on`, `CMD_SWITCH`).
pub const ACTIVATION_MANUAL: u32 = 2;

/// Effects by code (`SignalSpec::effect`, from 1): the core's names in their order.
pub const EFFECTS: [&str; Effect::NAMES.len()] = Effect::NAMES;

/// The wire code of `effect` (`SignalSpec::effect`): its position in
/// `Effect::NAMES`, from 1. The one rule of effect codes: [`encode`] writes
/// it, [`effect_of_code`] reads it back.
pub const fn code_of(effect: &Effect) -> u32 {
    effect.index() as u32 + 1
}

/// The effect a wire code names, with zero parameters (`None`: no effect
/// has this code).
pub fn effect_of_code(code: u32) -> Option<Effect> {
    let index = usize::try_from(code.checked_sub(1)?).ok()?;
    Effect::KINDS.get(index).copied()
}

/// What `SignalSpec::mode` means for a dropout: `Dropout` kinds by mode.
const DROPOUT_OF_MODE: [Dropout; 3] = [Dropout::Hold, Dropout::Zero, Dropout::Nan];

/// One signal on the wire (the effect codes are in docs/ipc.md). Which
/// parameter fields an effect uses:
///
/// | effect | `value` | `seed` | `mode` |
/// |---|---|---|---|
/// | replace, add, multiply, stuck, offset, gain | `v`, `v`, `v`, `v`, `b`, `k` (finite) | 0 | 0 |
/// | stuck-last | 0 | 0 | 0 |
/// | noise | `σ ≥ 0` | the seed | 0 |
/// | dropout | 0 | 0 | 0 hold, 1 zero, 2 NaN (sensors only) |
/// | delay | 0 | 0 | steps `n`, 1 ≤ n < 512 |
/// | quantize | step `q > 0` | 0 | 0 |
/// | rate-limit | rate `r > 0` [unit/s] | 0 | 0 |
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("halfcar::SignalSpec")]
#[repr(C)]
pub struct SignalSpec {
    /// `TARGET_*`.
    pub target_kind: u32,
    /// Index of the input or output channel.
    pub target_index: u32,
    /// Effect code, 1-based index into `EFFECTS`.
    pub effect: u32,
    /// `ACTIVATION_*`.
    pub activation: u32,
    /// The effect's number, in the target's unit (table above).
    pub value: f64,
    /// Seed of the noise generator.
    pub seed: u64,
    /// Dropout kind or delay steps (table above).
    pub mode: u32,
    /// Manual: 1 on from the start (or now), 0 off. Window: 0.
    pub on: u32,
    /// Window start [s] (finite); 0 for manual.
    pub start: f64,
    /// Window end [s], after `start`, may be +∞; 0 for manual.
    pub end: f64,
}

/// A request to the control service. Fields a command does not use must be 0.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("halfcar::ControlRequest")]
#[repr(C)]
pub struct ControlRequest {
    /// The client's number, echoed in the response.
    pub seq: u64,
    /// `CMD_*`.
    pub command: u32,
    /// Slot for `CMD_REMOVE` and `CMD_SWITCH`.
    pub slot: u32,
    /// `CMD_SWITCH`: 1 on, 0 off.
    pub on: u32,
    /// Must be 0.
    pub reserved: u32,
    /// `CMD_ADD`: the signal.
    pub signal: SignalSpec,
}

/// `ControlResponse::slot` when no slot is concerned.
pub const NO_SLOT: u32 = u32::MAX;

/// The answer to every request: accepted or why not, and the bench after it.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("halfcar::ControlResponse")]
#[repr(C)]
pub struct ControlResponse {
    /// The request's `seq`.
    pub seq: u64,
    /// 0 accepted, else a `Reason` code.
    pub status: u32,
    /// The slot added, removed or switched (`NO_SLOT`: none).
    pub slot: u32,
    /// Model time of the last sample [s]: the change acts from the step that
    /// starts here (its input at this time, its sensors at the next sample).
    pub time: f64,
    /// Model steps taken so far; the change acts from step `step + 1`.
    pub step: u64,
    /// Signals active in the last sample (bit per slot).
    pub active: u64,
    /// Slots in use after the request (bit per slot).
    pub occupied: u64,
    /// Accepted changes so far, this one included (`StateSample::signal_changes`).
    pub changes: u64,
    /// The bench after the request, slot by slot (`target_kind` 0: empty;
    /// `on`: a manual signal's switch).
    pub signals: [SignalSpec; MAX_SIGNALS],
}

impl ControlResponse {
    /// All zeros, no slot.
    pub const ZERO: ControlResponse = ControlResponse {
        seq: 0,
        status: 0,
        slot: NO_SLOT,
        time: 0.0,
        step: 0,
        active: 0,
        occupied: 0,
        changes: 0,
        signals: [SignalSpec {
            target_kind: 0,
            target_index: 0,
            effect: 0,
            activation: 0,
            value: 0.0,
            seed: 0,
            mode: 0,
            on: 0,
            start: 0.0,
            end: 0.0,
        }; MAX_SIGNALS],
    };
}

/// Why a request was refused (`ControlResponse::status`): the first check
/// that fails, in the order of docs/ipc.md (every field in wire order,
/// then what the bench allows).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Reason {
    /// `command` is not a `CMD_*`.
    BadCommand = 1,
    /// `reserved`, or a field the command does not use, is not 0.
    BadReserved = 2,
    /// `target_kind`/`target_index`: no such input or sensor (time and step cannot be faulted).
    BadTarget = 3,
    /// `effect` is not an effect's code (1 to `EFFECTS.len()`).
    BadEffect = 4,
    /// `value` out of its range for the effect, or not 0 where unused.
    BadValue = 5,
    /// `seed` not 0 for an effect other than noise.
    BadSeed = 6,
    /// `mode`: dropout not 0–2 (NaN on an input), delay not 1–511, or not 0 where unused.
    BadMode = 7,
    /// `activation` not 1 or 2.
    BadActivation = 8,
    /// `start`/`end`: a window needs a finite start before its end; 0 for manual.
    BadWindow = 9,
    /// `on` not 0 or 1, or not 0 for a window.
    BadOn = 10,
    /// The bench holds `MAX_SIGNALS` signals already.
    BenchFull = 11,
    /// `slot`: no signal there.
    UnknownSlot = 12,
    /// `CMD_SWITCH` on a signal with a time window.
    NotManual = 13,
}

impl Reason {
    /// Every reason, by code from 1.
    pub const ALL: [Reason; 13] = [
        Reason::BadCommand,
        Reason::BadReserved,
        Reason::BadTarget,
        Reason::BadEffect,
        Reason::BadValue,
        Reason::BadSeed,
        Reason::BadMode,
        Reason::BadActivation,
        Reason::BadWindow,
        Reason::BadOn,
        Reason::BenchFull,
        Reason::UnknownSlot,
        Reason::NotManual,
    ];

    /// The code on the wire.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The reason of `code` (`None` for 0, accepted, and unknown codes).
    pub fn from_code(code: u32) -> Option<Reason> {
        Reason::ALL.iter().copied().find(|r| r.code() == code)
    }

    /// A short name (`bad-value`).
    pub const fn name(self) -> &'static str {
        match self {
            Reason::BadCommand => "bad-command",
            Reason::BadReserved => "bad-reserved",
            Reason::BadTarget => "bad-target",
            Reason::BadEffect => "bad-effect",
            Reason::BadValue => "bad-value",
            Reason::BadSeed => "bad-seed",
            Reason::BadMode => "bad-mode",
            Reason::BadActivation => "bad-activation",
            Reason::BadWindow => "bad-window",
            Reason::BadOn => "bad-on",
            Reason::BenchFull => "bench-full",
            Reason::UnknownSlot => "unknown-slot",
            Reason::NotManual => "not-manual",
        }
    }
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let why = match self {
            Reason::BadCommand => "`command` must be 1 (add) to 5 (list)",
            Reason::BadReserved => "`reserved` and the fields the command does not use must be 0",
            Reason::BadTarget => {
                "`target_kind`/`target_index`: no such input or sensor (time and step cannot be faulted)"
            }
            Reason::BadEffect => {
                return write!(
                    f,
                    "{} ({}): `effect` must be 1 to {}",
                    self.name(),
                    self.code(),
                    EFFECTS.len()
                )
            }
            Reason::BadValue => "`value` is out of range for the effect (or not 0 where unused)",
            Reason::BadSeed => "`seed` must be 0 for an effect other than noise",
            Reason::BadMode => {
                "`mode`: dropout 0 hold, 1 zero, 2 NaN (sensors only); delay 1 to 511 steps; else 0"
            }
            Reason::BadActivation => "`activation` must be 1 (window) or 2 (manual)",
            Reason::BadWindow => {
                "`start`/`end`: a window needs a finite start before its end; manual: both 0"
            }
            Reason::BadOn => "`on` must be 0 or 1, and 0 for a window",
            Reason::BenchFull => {
                return write!(
                    f,
                    "{} ({}): the bench holds {MAX_SIGNALS} signals already",
                    self.name(),
                    self.code()
                )
            }
            Reason::UnknownSlot => "`slot`: no signal in this slot",
            Reason::NotManual => "`slot`: only a manual signal can be switched",
        };
        write!(f, "{} ({}): {why}", self.name(), self.code())
    }
}

impl std::error::Error for Reason {}

/// The effect code of `name` (`EFFECTS`), from 1.
pub fn effect_code(name: &str) -> Option<u32> {
    Effect::KINDS.get(Effect::index_of(name)?).map(code_of)
}

/// A signal and its initial switch from the wire, every field checked in
/// wire order: the first bad field decides (docs/ipc.md).
pub fn decode(spec: &SignalSpec) -> Result<(Signal, bool), Reason> {
    let i = spec.target_index as usize;
    let target = match spec.target_kind {
        TARGET_INPUT if i < NU => Target::Input(i),
        TARGET_OUTPUT if (2..N_CHANNELS).contains(&i) => Target::Output(i),
        _ => return Err(Reason::BadTarget),
    };
    let kind = effect_of_code(spec.effect).ok_or(Reason::BadEffect)?;
    let manual = match spec.activation {
        ACTIVATION_WINDOW => false,
        ACTIVATION_MANUAL => true,
        _ => return Err(Reason::BadActivation),
    };
    let v = spec.value;
    let value_ok = match kind {
        Effect::Replace(_)
        | Effect::Add(_)
        | Effect::Multiply(_)
        | Effect::StuckAt(_)
        | Effect::Offset(_)
        | Effect::Gain(_) => v.is_finite(),
        Effect::Noise { .. } => v.is_finite() && v >= 0.0,
        Effect::Quantize(_) | Effect::RateLimit(_) => v.is_finite() && v > 0.0,
        Effect::StuckLast | Effect::Dropout(_) | Effect::Delay(_) => v == 0.0,
    };
    if !value_ok {
        return Err(Reason::BadValue);
    }
    if !matches!(kind, Effect::Noise { .. }) && spec.seed != 0 {
        return Err(Reason::BadSeed);
    }
    let mode = spec.mode;
    let effect = match kind {
        Effect::Dropout(_) => match DROPOUT_OF_MODE.get(mode as usize) {
            Some(Dropout::Nan) if matches!(target, Target::Input(_)) => None,
            found => found.map(|d| Effect::Dropout(*d)),
        },
        Effect::Delay(_) => {
            (mode > 0 && (mode as usize) < DELAY_LINE).then_some(Effect::Delay(mode))
        }
        _ if mode != 0 => None,
        Effect::Replace(_) => Some(Effect::Replace(v)),
        Effect::Add(_) => Some(Effect::Add(v)),
        Effect::Multiply(_) => Some(Effect::Multiply(v)),
        Effect::StuckAt(_) => Some(Effect::StuckAt(v)),
        Effect::StuckLast => Some(Effect::StuckLast),
        Effect::Offset(_) => Some(Effect::Offset(v)),
        Effect::Gain(_) => Some(Effect::Gain(v)),
        Effect::Noise { .. } => Some(Effect::Noise {
            std_dev: v,
            seed: spec.seed,
        }),
        Effect::Quantize(_) => Some(Effect::Quantize(v)),
        Effect::RateLimit(_) => Some(Effect::RateLimit(v)),
    }
    .ok_or(Reason::BadMode)?;
    let on = match (manual, spec.on) {
        (false, 0) => false,
        (true, 0 | 1) => spec.on == 1,
        _ => return Err(Reason::BadOn),
    };
    let activation = if manual {
        if spec.start != 0.0 || spec.end != 0.0 {
            return Err(Reason::BadWindow);
        }
        Activation::Manual
    } else {
        if !(spec.start.is_finite() && spec.end > spec.start) {
            return Err(Reason::BadWindow);
        }
        Activation::window(spec.start, spec.end)
    };
    let signal = Signal::new(target, effect, activation);
    // The core's own check agrees with the rules above; map it anyway.
    signals::check(&signal, DELAY_LINE).map_err(|e| match e {
        SignalError::BadTarget => Reason::BadTarget,
        SignalError::Full => Reason::BenchFull,
        SignalError::UnknownId => Reason::UnknownSlot,
        SignalError::BadParameter(_) => Reason::BadValue,
    })?;
    Ok((signal, on))
}

/// The wire form of `signal` with its manual switch `on`.
pub fn encode(signal: &Signal, on: bool) -> SignalSpec {
    let (target_kind, target_index) = match signal.target {
        Target::Input(i) => (TARGET_INPUT, i as u32),
        Target::Output(i) => (TARGET_OUTPUT, i as u32),
    };
    let (value, seed, mode) = match signal.effect {
        Effect::Replace(v)
        | Effect::Add(v)
        | Effect::Multiply(v)
        | Effect::StuckAt(v)
        | Effect::Offset(v)
        | Effect::Gain(v)
        | Effect::Quantize(v)
        | Effect::RateLimit(v) => (v, 0, 0),
        Effect::StuckLast => (0.0, 0, 0),
        Effect::Noise { std_dev, seed } => (std_dev, seed, 0),
        Effect::Dropout(d) => (0.0, 0, dropout_mode(d)),
        Effect::Delay(n) => (0.0, 0, n),
    };
    let (activation, on, start, end) = match signal.activation {
        Activation::Window { start, end } => (ACTIVATION_WINDOW, 0, start, end),
        Activation::Manual => (ACTIVATION_MANUAL, on as u32, 0.0, 0.0),
    };
    SignalSpec {
        target_kind,
        target_index,
        effect: code_of(&signal.effect),
        activation,
        value,
        seed,
        mode,
        on,
        start,
        end,
    }
}

/// The wire mode of a dropout kind (`DROPOUT_OF_MODE`).
fn dropout_mode(d: Dropout) -> u32 {
    DROPOUT_OF_MODE.iter().position(|k| *k == d).unwrap_or(0) as u32
}

/// What a checked request asks of the bench.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// `CMD_ADD`: the signal and its initial switch.
    Add(Signal, bool),
    /// `CMD_REMOVE`: the slot, which holds a signal.
    Remove(SignalId),
    /// `CMD_CLEAR`.
    Clear,
    /// `CMD_SWITCH`: the slot, which holds a signal, and on (true) or off.
    Switch(SignalId, bool),
    /// `CMD_LIST`.
    List,
}

/// Check a request field by field in wire order — `command`, `slot`, `on`,
/// `reserved`, `signal` (its own fields in wire order, [`decode`]) — the
/// first bad field deciding (docs/ipc.md); `holds(slot)` says whether the
/// bench has a signal in `slot`. A field the command does not use must be
/// 0. What only the bench can judge (`bench-full`, `not-manual`) is left
/// to the caller, after this.
pub fn check_request(
    req: &ControlRequest,
    holds: impl Fn(SignalId) -> bool,
) -> Result<Command, Reason> {
    let unused = |zero: bool| {
        if zero {
            Ok(())
        } else {
            Err(Reason::BadReserved)
        }
    };
    let slot = req.slot as SignalId;
    let uses_slot = matches!(req.command, CMD_REMOVE | CMD_SWITCH);
    if !matches!(
        req.command,
        CMD_ADD | CMD_REMOVE | CMD_CLEAR | CMD_SWITCH | CMD_LIST
    ) {
        return Err(Reason::BadCommand);
    }
    if uses_slot {
        if !holds(slot) {
            return Err(Reason::UnknownSlot);
        }
    } else {
        unused(req.slot == 0)?;
    }
    if req.command == CMD_SWITCH {
        if req.on > 1 {
            return Err(Reason::BadOn);
        }
    } else {
        unused(req.on == 0)?;
    }
    unused(req.reserved == 0)?;
    Ok(match req.command {
        CMD_ADD => {
            let (signal, on) = decode(&req.signal)?;
            Command::Add(signal, on)
        }
        command => {
            unused(req.signal == SignalSpec::default())?;
            match command {
                CMD_REMOVE => Command::Remove(slot),
                CMD_SWITCH => Command::Switch(slot, req.on == 1),
                CMD_CLEAR => Command::Clear,
                _ => Command::List,
            }
        }
    })
}

/// The name of a wire target, for messages (`wheel_speed_R`, `u.T_R`, `?`).
pub fn target_name(spec: &SignalSpec) -> &'static str {
    let i = spec.target_index as usize;
    match spec.target_kind {
        TARGET_INPUT if i < NU => Target::Input(i).name(),
        TARGET_OUTPUT if i < N_CHANNELS => Outputs::CHANNELS[i].name,
        _ => "?",
    }
}

/// The name of a command (`add`, …, `?` for an unknown code).
pub const fn command_name(command: u32) -> &'static str {
    match command {
        CMD_ADD => "add",
        CMD_REMOVE => "remove",
        CMD_CLEAR => "clear",
        CMD_SWITCH => "switch",
        CMD_LIST => "list",
        _ => "?",
    }
}

/// A signal in words: `dropout (hold) on wheel_speed_R, 1 <= t < 2 s`,
/// `offset 0.02 on pitch_rate, manual (on)`.
pub fn describe(spec: &SignalSpec) -> String {
    let kind = effect_of_code(spec.effect);
    let params = match kind {
        Some(Effect::StuckLast) => String::new(),
        Some(Effect::Noise { .. }) => format!(" sigma {} seed {}", spec.value, spec.seed),
        Some(Effect::Dropout(_)) => match DROPOUT_OF_MODE.get(spec.mode as usize) {
            Some(Dropout::Hold) => " (hold)",
            Some(Dropout::Zero) => " (zero)",
            Some(Dropout::Nan) => " (nan)",
            None => " (?)",
        }
        .to_string(),
        Some(Effect::Delay(_)) => format!(" {} steps", spec.mode),
        _ => format!(" {}", spec.value),
    };
    let effect = kind.map_or("?", |k| k.name());
    let when = match spec.activation {
        ACTIVATION_WINDOW if spec.end == f64::INFINITY => format!("t >= {} s", spec.start),
        ACTIVATION_WINDOW => format!("{} <= t < {} s", spec.start, spec.end),
        _ => format!("manual ({})", if spec.on == 1 { "on" } else { "off" }),
    };
    format!("{effect}{params} on {}, {when}", target_name(spec))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    #[test]
    fn layouts_match_the_documented_offsets() {
        // docs/ipc.md lists these.
        assert_eq!(offset_of!(SignalSpec, effect), 8);
        assert_eq!(offset_of!(SignalSpec, value), 16);
        assert_eq!(offset_of!(SignalSpec, seed), 24);
        assert_eq!(offset_of!(SignalSpec, mode), 32);
        assert_eq!(offset_of!(SignalSpec, on), 36);
        assert_eq!(offset_of!(SignalSpec, start), 40);
        assert_eq!(offset_of!(SignalSpec, end), 48);
        assert_eq!(size_of::<SignalSpec>(), 56);
        assert_eq!(offset_of!(ControlRequest, command), 8);
        assert_eq!(offset_of!(ControlRequest, slot), 12);
        assert_eq!(offset_of!(ControlRequest, on), 16);
        assert_eq!(offset_of!(ControlRequest, signal), 24);
        assert_eq!(size_of::<ControlRequest>(), 80);
        assert_eq!(offset_of!(ControlResponse, status), 8);
        assert_eq!(offset_of!(ControlResponse, slot), 12);
        assert_eq!(offset_of!(ControlResponse, time), 16);
        assert_eq!(offset_of!(ControlResponse, step), 24);
        assert_eq!(offset_of!(ControlResponse, active), 32);
        assert_eq!(offset_of!(ControlResponse, occupied), 40);
        assert_eq!(offset_of!(ControlResponse, changes), 48);
        assert_eq!(offset_of!(ControlResponse, signals), 56);
        assert_eq!(size_of::<ControlResponse>(), 56 + 64 * 56);
        assert_eq!(align_of::<ControlResponse>(), 8);
    }

    fn wheel(effect: &str, value: f64) -> SignalSpec {
        SignalSpec {
            target_kind: TARGET_OUTPUT,
            target_index: Outputs::channel_index("wheel_speed_R").unwrap() as u32,
            effect: effect_code(effect).unwrap(),
            activation: ACTIVATION_WINDOW,
            value,
            start: 1.0,
            end: f64::INFINITY,
            ..Default::default()
        }
    }

    #[test]
    fn every_effect_round_trips_through_the_wire() {
        let on = Activation::Manual;
        let w = Activation::window(0.5, 2.0);
        let t = Target::Output(8);
        let u = Target::Input(1);
        for (signal, on) in [
            (Signal::new(u, Effect::Replace(-3.0), w), false),
            (Signal::new(u, Effect::Add(2.0), on), true),
            (Signal::new(t, Effect::Multiply(0.5), w), false),
            (Signal::new(t, Effect::StuckAt(4.0), w), false),
            (Signal::new(t, Effect::StuckLast, on), false),
            (Signal::new(t, Effect::Offset(1e-3), w), false),
            (Signal::new(t, Effect::Gain(1.1), w), false),
            (
                Signal::new(
                    t,
                    Effect::Noise {
                        std_dev: 0.2,
                        seed: 99,
                    },
                    w,
                ),
                false,
            ),
            (Signal::new(t, Effect::Dropout(Dropout::Nan), w), false),
            (Signal::new(u, Effect::Dropout(Dropout::Zero), w), false),
            (Signal::new(t, Effect::Delay(511), on), true),
            (Signal::new(t, Effect::Quantize(0.25), w), false),
            (Signal::new(t, Effect::RateLimit(10.0), w), false),
        ] {
            let wire = encode(&signal, on);
            assert_eq!(decode(&wire), Ok((signal, on)), "{wire:?}");
            assert_eq!(EFFECTS[wire.effect as usize - 1], signal.effect.name());
        }
    }

    #[test]
    fn each_bad_field_is_refused_with_its_reason() {
        let good = wheel("offset", 2.0);
        assert!(decode(&good).is_ok());
        let cases: [(SignalSpec, Reason); 15] = [
            (
                SignalSpec {
                    target_index: 0,
                    ..good
                },
                Reason::BadTarget,
            ), // time
            (
                SignalSpec {
                    target_index: 26,
                    ..good
                },
                Reason::BadTarget,
            ),
            (
                SignalSpec {
                    target_kind: 3,
                    ..good
                },
                Reason::BadTarget,
            ),
            (SignalSpec { effect: 13, ..good }, Reason::BadEffect),
            (
                SignalSpec {
                    value: f64::NAN,
                    ..good
                },
                Reason::BadValue,
            ),
            (wheel("noise", -1.0), Reason::BadValue),
            (wheel("quantize", 0.0), Reason::BadValue),
            (wheel("stuck-last", 1.0), Reason::BadValue),
            (SignalSpec { seed: 1, ..good }, Reason::BadSeed),
            (
                SignalSpec {
                    mode: 512,
                    ..wheel("delay", 0.0)
                },
                Reason::BadMode,
            ),
            (SignalSpec { mode: 1, ..good }, Reason::BadMode),
            (
                SignalSpec {
                    activation: 0,
                    ..good
                },
                Reason::BadActivation,
            ),
            (
                SignalSpec {
                    start: 3.0,
                    end: 3.0,
                    ..good
                },
                Reason::BadWindow,
            ),
            (SignalSpec { on: 1, ..good }, Reason::BadOn),
            (
                SignalSpec {
                    target_kind: TARGET_INPUT,
                    target_index: 1,
                    mode: 2,
                    ..wheel("dropout", 0.0)
                },
                Reason::BadMode,
            ),
        ];
        for (spec, why) in cases {
            assert_eq!(decode(&spec).map(|_| ()), Err(why), "{spec:?}");
        }
        let manual = SignalSpec {
            activation: ACTIVATION_MANUAL,
            start: 0.0,
            end: 0.0,
            on: 2,
            ..good
        };
        assert_eq!(decode(&manual).map(|_| ()), Err(Reason::BadOn));
        // A valid `on` (36) lets `start` (40) decide.
        assert_eq!(
            decode(&SignalSpec {
                start: 1.0,
                on: 1,
                ..manual
            })
            .map(|_| ()),
            Err(Reason::BadWindow)
        );
        for r in Reason::ALL {
            assert_eq!(Reason::from_code(r.code()), Some(r));
        }
        assert_eq!(Reason::from_code(0), None);
    }

    #[test]
    fn the_first_bad_field_in_wire_order_decides() {
        let good = wheel("offset", 2.0);
        let nan = f64::NAN;
        let cases = [
            // target_kind/target_index (0, 4) before effect (8)
            (
                SignalSpec {
                    target_index: 0,
                    effect: 0,
                    ..good
                },
                Reason::BadTarget,
            ),
            // effect (8) before activation (12)
            (
                SignalSpec {
                    effect: 13,
                    activation: 0,
                    ..good
                },
                Reason::BadEffect,
            ),
            // activation (12) before value (16)
            (
                SignalSpec {
                    activation: 0,
                    value: nan,
                    ..good
                },
                Reason::BadActivation,
            ),
            // value (16) before seed (24)
            (
                SignalSpec {
                    value: nan,
                    seed: 1,
                    ..good
                },
                Reason::BadValue,
            ),
            // seed (24) before mode (32)
            (
                SignalSpec {
                    seed: 1,
                    mode: 7,
                    ..wheel("dropout", 0.0)
                },
                Reason::BadSeed,
            ),
            // mode (32) before on (36)
            (
                SignalSpec {
                    mode: 1,
                    on: 1,
                    ..good
                },
                Reason::BadMode,
            ),
            // on (36) before start/end (40, 48)
            (
                SignalSpec {
                    on: 1,
                    start: 3.0,
                    end: 3.0,
                    ..good
                },
                Reason::BadOn,
            ),
        ];
        for (spec, why) in cases {
            assert_eq!(decode(&spec).map(|_| ()), Err(why), "{spec:?}");
        }
    }

    /// `check_request` with slots 0 to 3 holding a signal.
    fn check(req: &ControlRequest) -> Result<Command, Reason> {
        check_request(req, |slot| slot < 4)
    }

    #[test]
    fn fields_a_command_does_not_use_must_be_zero() {
        let add = ControlRequest {
            command: CMD_ADD,
            signal: wheel("gain", 2.0),
            ..Default::default()
        };
        assert!(matches!(check(&add), Ok(Command::Add(_, false))));
        for bad in [
            ControlRequest { slot: 1, ..add },
            ControlRequest { on: 1, ..add },
            ControlRequest { reserved: 1, ..add },
        ] {
            assert_eq!(check(&bad), Err(Reason::BadReserved), "{bad:?}");
        }
        let clear = ControlRequest {
            command: CMD_CLEAR,
            ..Default::default()
        };
        assert_eq!(check(&clear), Ok(Command::Clear));
        assert_eq!(
            check(&ControlRequest { on: 1, ..clear }),
            Err(Reason::BadReserved)
        );
        assert_eq!(
            check(&ControlRequest {
                signal: wheel("gain", 2.0),
                ..clear
            }),
            Err(Reason::BadReserved)
        );
        let switch = ControlRequest {
            command: CMD_SWITCH,
            slot: 2,
            on: 1,
            ..Default::default()
        };
        assert_eq!(check(&switch), Ok(Command::Switch(2, true)));
        assert_eq!(
            check(&ControlRequest {
                command: CMD_REMOVE,
                on: 0,
                ..switch
            }),
            Ok(Command::Remove(2))
        );
        assert_eq!(
            check(&ControlRequest {
                command: CMD_LIST,
                slot: 0,
                on: 0,
                ..switch
            }),
            Ok(Command::List)
        );
        assert_eq!(
            check(&ControlRequest {
                command: 9,
                ..clear
            }),
            Err(Reason::BadCommand)
        );
    }

    #[test]
    fn the_first_bad_request_field_in_wire_order_decides() {
        let switch = ControlRequest {
            command: CMD_SWITCH,
            slot: 2,
            ..Default::default()
        };
        let remove = ControlRequest {
            command: CMD_REMOVE,
            ..switch
        };
        let add = ControlRequest {
            command: CMD_ADD,
            signal: wheel("gain", 2.0),
            ..Default::default()
        };
        let bad_signal = SignalSpec {
            effect: 0,
            ..add.signal
        };
        let cases = [
            // command (8) before slot (12)
            (
                ControlRequest {
                    command: 0,
                    slot: 9,
                    ..remove
                },
                Reason::BadCommand,
            ),
            // slot (12) before on (16): an empty slot, then a used one
            (
                ControlRequest {
                    slot: 9,
                    on: 2,
                    ..switch
                },
                Reason::UnknownSlot,
            ),
            (
                ControlRequest {
                    slot: 9,
                    on: 1,
                    ..remove
                },
                Reason::UnknownSlot,
            ),
            (
                ControlRequest {
                    slot: 1,
                    on: 1,
                    ..add
                },
                Reason::BadReserved,
            ),
            // slot (12) before reserved (20)
            (
                ControlRequest {
                    slot: 9,
                    reserved: 1,
                    ..remove
                },
                Reason::UnknownSlot,
            ),
            // on (16) before reserved (20) and the signal (24)
            (
                ControlRequest {
                    on: 2,
                    reserved: 1,
                    ..switch
                },
                Reason::BadOn,
            ),
            (
                ControlRequest {
                    on: 2,
                    signal: add.signal,
                    ..switch
                },
                Reason::BadOn,
            ),
            // reserved (20) before signal (24)
            (
                ControlRequest {
                    reserved: 1,
                    signal: bad_signal,
                    ..add
                },
                Reason::BadReserved,
            ),
            // the signal last of the request's fields, in its own wire order
            (
                ControlRequest {
                    signal: bad_signal,
                    ..add
                },
                Reason::BadEffect,
            ),
        ];
        for (req, why) in cases {
            assert_eq!(check(&req), Err(why), "{req:?}");
        }
    }

    #[test]
    fn the_documented_effect_codes_are_the_derived_ones() {
        // docs/ipc.md, `SignalSpec`'s `effect` row: `1 replace, 2 add, …`.
        let doc = include_str!("../../../docs/ipc.md");
        let row = doc
            .lines()
            .find(|l| l.starts_with("| 8 | `effect` | u32 |"))
            .expect("docs/ipc.md has the `effect` row of SignalSpec");
        let list = row.split('|').nth(4).unwrap();
        let list = list.split(" (").next().unwrap();
        let documented: Vec<(u32, &str)> = list
            .split(',')
            .map(|entry| {
                let (code, name) = entry.trim().split_once(' ').unwrap();
                (code.parse().unwrap(), name)
            })
            .collect();
        assert_eq!(documented.len(), EFFECTS.len(), "{row}");
        for (code, name) in documented {
            let effect = effect_of_code(code).unwrap_or_else(|| panic!("no effect {code}"));
            assert_eq!(effect.name(), name, "code {code}");
            assert_eq!(code_of(&effect), code);
        }
        assert_eq!(effect_of_code(0), None);
        assert_eq!(effect_of_code(EFFECTS.len() as u32 + 1), None);
    }

    #[test]
    fn no_effect_code_is_written_as_a_number() {
        // Outside these tests, a `SignalSpec`'s `effect` is read only through
        // `effect_of_code` and written only from `code_of`, so no literal
        // code (`8 =>`, `effect == 9`) can disagree with `Effect::NAMES`
        // (`signal` is the core's `Signal`, whose `effect` is an `Effect`).
        let source = include_str!("control.rs");
        let code = &source[..source.find("#[cfg(test)]").unwrap()];
        let mut found = Vec::new();
        for (n, line) in code.lines().enumerate() {
            let line = line.split("//").next().unwrap();
            for (at, _) in line.match_indices(".effect") {
                let rest = &line[at + ".effect".len()..];
                if rest.starts_with(|c: char| c.is_alphanumeric() || c == '_') {
                    continue; // another name, such as `.effects`
                }
                let before = &line[..at];
                let through_code = ["effect_of_code(spec", "match signal", "code_of(&signal"]
                    .iter()
                    .any(|form| before.ends_with(form));
                if !through_code {
                    found.push(format!("control.rs:{}: {}", n + 1, line.trim()));
                }
            }
        }
        assert!(
            found.is_empty(),
            "effect codes read or written directly:\n{}",
            found.join("\n")
        );
    }

    /// The Python client's copy of the names and codes
    /// (examples/python/halfcar_payloads.py: Python cannot read them from
    /// here) is the one written here.
    #[test]
    fn the_python_client_has_the_same_names_and_codes() {
        let py = include_str!("../../../examples/python/halfcar_payloads.py");
        let list = |name: &str| -> Vec<&str> {
            let start = py
                .find(&format!("\n{name} = ["))
                .unwrap_or_else(|| panic!("halfcar_payloads.py: no list {name}"));
            let body = &py[start..];
            let body = &body[body.find('[').unwrap() + 1..body.find(']').unwrap()];
            body.split('"').skip(1).step_by(2).collect()
        };
        assert_eq!(list("EFFECTS"), EFFECTS, "EFFECTS");
        let reasons: Vec<&str> = std::iter::once("accepted")
            .chain(Reason::ALL.iter().map(|r| r.name()))
            .collect();
        assert_eq!(list("REASONS"), reasons, "REASONS (by code from 0)");
        let channels: Vec<&str> = Outputs::CHANNELS.iter().map(|c| c.name).collect();
        assert_eq!(list("CHANNELS"), channels, "CHANNELS");
        assert!(
            py.contains(&format!(
                "CMD_ADD, CMD_REMOVE, CMD_CLEAR, CMD_SWITCH, CMD_LIST = {CMD_ADD}, {CMD_REMOVE}, \
                 {CMD_CLEAR}, {CMD_SWITCH}, {CMD_LIST}\n"
            )),
            "the CMD_ codes"
        );
        assert!(
            py.contains(&format!("\nMAX_SIGNALS = {MAX_SIGNALS}\n")),
            "MAX_SIGNALS"
        );
    }
}
