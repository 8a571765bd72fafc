//! The fixed-step API: a `Simulator` owns one state and advances it by `dt`
//! per call, writing its outputs; `Plant` is the interface it shares with the
//! linearized model so that hosts and benchmarks can swap one for the other.
//!
//! Guarantees: `step` never allocates, never panics and never reads a clock.
//! If it returns `Err`, the state, time and outputs are exactly as before.
//! A step never returns a state beyond `StepConfig::bounds` (a diverging
//! integration is refused as `StepError::OutOfBounds`, naming the entry
//! and the integrator's stability limit), so every output is finite.
//! Outputs are assembled when first asked for after a step (from the
//! evaluation the step already made), so callers that read them only every
//! few steps do not pay for the rest.

use crate::bounds::{first_violation, stiffest_mode, OutOfBounds, StabilityHint, StateBounds};
use crate::coords::{Axle, NQ, NZ, THETA_F};
use crate::events::Events;
use crate::grip::{GripSource, Nominal};
use crate::integrator::{advance_by, Integrator, Rate};
use crate::model::{ContactLaw, DynamicsError, Evaluation, Gripped, Model, RoadUnder, Sampled};
use crate::outputs::Outputs;
use crate::real::Real;
use crate::road::RoadSource;
use crate::state::{Input, InputError, InputLimits, State};
use core::cell::OnceCell;
use core::fmt;

/// Step settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StepConfig {
    /// Step [s]: each `step()` advances time by this much. Default 1 ms.
    pub dt: Real,
    /// Integrator substeps per step (≥ 1); the input is held across them.
    pub substeps: u32,
    /// Method for the nonlinear model (the linear model is exact per step).
    pub integrator: Integrator,
    /// Inputs beyond these are refused.
    pub limits: InputLimits,
    /// States beyond these are refused (a start state, or a step's result).
    pub bounds: StateBounds,
}

/// Smallest step and substep [s]: a smaller one only adds rounding (the
/// stiffest mode of the defaults has a period of ≈ 9 ms) and makes a
/// second of simulated time cost more than ten million steps.
pub const MIN_DT: Real = 1e-7;
/// Largest step [s] (the linear plant is exact at any step; the explicit
/// integrators are bounded further by `StepConfig::validate_for`).
pub const MAX_DT: Real = 1.0;
/// Most substeps per step.
pub const MAX_SUBSTEPS: u32 = 10_000;
/// Most steps of one run (`StepConfig::steps_for`): 1e9 steps are 11.6
/// days of simulated time at 1 kHz and ≈ 10 minutes of RK4 steps here.
pub const MAX_RUN_STEPS: u64 = 1_000_000_000;

impl Default for StepConfig {
    fn default() -> Self {
        StepConfig {
            dt: 1e-3,
            substeps: 1,
            integrator: Integrator::Rk4,
            limits: InputLimits::default(),
            bounds: StateBounds::default(),
        }
    }
}

impl StepConfig {
    /// Check the settings, independently of the model and the method:
    /// `MIN_DT ≤ dt ≤ MAX_DT` (1e-7 … 1 s), `1 ≤ substeps ≤ MAX_SUBSTEPS`,
    /// substep `dt / substeps ≥ MIN_DT`, limits and bounds finite and > 0.
    pub fn validate(&self) -> Result<(), StepError> {
        if !(self.dt.is_finite() && self.dt >= MIN_DT && self.dt <= MAX_DT) {
            return Err(StepError::Config(
                "dt must be finite and between 1e-7 s and 1 s",
            ));
        }
        if self.substeps == 0 || self.substeps > MAX_SUBSTEPS {
            return Err(StepError::Config("substeps must be between 1 and 10000"));
        }
        if self.substep() < MIN_DT {
            return Err(StepError::Config(
                "the substep dt / substeps must be at least 1e-7 s",
            ));
        }
        let l = &self.limits;
        if [l.max_torque, l.max_road_height, l.max_road_rate]
            .iter()
            .any(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err(StepError::Config("input limits must be finite and > 0"));
        }
        if !self.bounds.is_valid() {
            return Err(StepError::Config("state bounds must be finite and > 0"));
        }
        Ok(())
    }

    /// `validate`, then the method's stability limit on `model`: the
    /// substep of RK4 at most 2.6 / ω_max, of semi-implicit Euler 1.8 /
    /// ω_max (ω_max from `bounds::stiffest_mode`; ≈ 3.6 ms and 2.5 ms at the
    /// defaults); the linearly implicit Euler has none. A substep beyond it
    /// diverges within a few steps. `StepError::Unstable` says how many
    /// substeps would do.
    pub fn validate_for(&self, model: &Model) -> Result<(), StepError> {
        self.validate()?;
        let hint = self.stability(model);
        if hint.is_stable() {
            Ok(())
        } else {
            Err(StepError::Unstable(hint))
        }
    }

    /// The stability limit of this method and substep on `model`.
    pub fn stability(&self, model: &Model) -> StabilityHint {
        StabilityHint::new(
            self.integrator,
            self.dt,
            self.substeps,
            stiffest_mode(model.params()),
        )
    }

    /// Steps of a run of `duration` [s]: `round(duration / dt)`, refused
    /// beyond `MAX_RUN_STEPS` (a tiny `dt` would otherwise mean a run that
    /// never ends) or for a negative or non-finite duration.
    pub fn steps_for(&self, duration: Real) -> Result<u64, StepError> {
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(StepError::Config("the duration must be finite and >= 0"));
        }
        let steps = crate::real::round(duration / self.dt);
        if steps > MAX_RUN_STEPS as Real {
            return Err(StepError::TooManySteps {
                steps,
                max: MAX_RUN_STEPS,
            });
        }
        Ok(steps as u64)
    }

    /// Integrator step `dt / substeps` [s].
    pub fn substep(&self) -> Real {
        self.dt / self.substeps as Real
    }
}

/// Why a step was refused. The plant is unchanged after any of these.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StepError {
    /// The input is non-finite or out of range.
    Input(InputError),
    /// The step would produce a non-finite state; index in `(q, q̇, s)` order.
    NonFiniteState(usize),
    /// The model could not be evaluated.
    Dynamics(DynamicsError),
    /// Bad step settings or initial state.
    Config(&'static str),
    /// A finite state entry beyond `StepConfig::bounds`: from a step (the
    /// integration diverged, or the motion left the model's range; with the
    /// method's stability limit) or given as a start state.
    OutOfBounds(OutOfBounds),
    /// The substep exceeds the method's stability limit on this model
    /// (`StepConfig::validate_for`).
    Unstable(StabilityHint),
    /// A run would take more than `max` steps (`StepConfig::steps_for`).
    TooManySteps {
        /// Steps it would take.
        steps: Real,
        /// The limit, `MAX_RUN_STEPS`.
        max: u64,
    },
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::Input(e) => write!(f, "input refused: {e}"),
            StepError::NonFiniteState(i) => {
                write!(f, "step refused: state entry {i} would become non-finite")
            }
            StepError::Dynamics(e) => write!(f, "step refused: {e}"),
            StepError::Config(why) => write!(f, "invalid configuration: {why}"),
            StepError::OutOfBounds(e) if e.stability.is_some() => {
                write!(f, "step refused: {e}")
            }
            StepError::OutOfBounds(e) => write!(f, "state refused: {e}"),
            StepError::Unstable(hint) => write!(f, "unstable step: {hint}"),
            StepError::TooManySteps { steps, max } => write!(
                f,
                "a run of {steps:e} steps is longer than the limit of {max} steps (raise dt or shorten the run)"
            ),
        }
    }
}

impl core::error::Error for StepError {}

impl From<DynamicsError> for StepError {
    fn from(e: DynamicsError) -> Self {
        StepError::Dynamics(e)
    }
}

/// A model that advances by fixed steps: the nonlinear `Simulator` or the
/// linearized `LinearPlant`. States and outputs are absolute values.
pub trait Plant {
    /// Advance one step `dt` with `input` held. On `Err` nothing changes.
    fn step(&mut self, input: &Input) -> Result<(), StepError>;
    /// Current state.
    fn state(&self) -> &State;
    /// Outputs at the current state (with the input of the last step).
    fn outputs(&self) -> &Outputs;
    /// Simulated time [s].
    fn time(&self) -> Real {
        self.outputs().time
    }
    /// Step settings.
    fn config(&self) -> &StepConfig;
    /// Events since the start or the last reset (overturned, airborne).
    /// The linear plant has none: its tires never leave the road.
    fn events(&self) -> Events {
        Events::default()
    }
}

/// The nonlinear model advanced by a fixed-step integrator.
#[derive(Clone, Debug)]
pub struct Simulator {
    model: Model,
    config: StepConfig,
    state: State,
    start_time: Real,
    steps: u64,
    /// Input of the last step.
    last_input: Input,
    /// Friction coefficient `μ` [1] under each tire in `evals[current]`.
    grip: [Real; 2],
    /// Evaluation at `state` with `last_input` (`evals[current]`), and a
    /// scratch for the next one: double-buffered, so a step copies neither.
    evals: [Evaluation; 2],
    current: usize,
    /// Outputs at `state`, assembled on first request.
    outputs: OnceCell<Outputs>,
    /// `config.bounds` per entry of `(q, q̇, s)`.
    limits: [Real; NZ],
    /// Stiffest mode [rad/s], for the stability hint of a refused step.
    omega_max: Real,
    events: Events,
}

/// Refuse a start state: NaN/infinite entries, then entries beyond the bounds.
pub(crate) fn check_start(state: &State, bounds: &StateBounds) -> Result<(), StepError> {
    if let Some(i) = state.first_non_finite() {
        return Err(StepError::NonFiniteState(i));
    }
    match bounds.check(state) {
        Some(e) => Err(StepError::OutOfBounds(e)),
        None => Ok(()),
    }
}

impl Simulator {
    /// Start at `state` (time 0) with the input `input` in effect.
    pub fn new(
        model: Model,
        config: StepConfig,
        state: State,
        input: Input,
    ) -> Result<Simulator, StepError> {
        config.validate()?;
        check_start(&state, &config.bounds)?;
        input.check(&config.limits).map_err(StepError::Input)?;
        let eval = model.evaluate(&state, &input, ContactLaw::Unilateral)?;
        let mut events = Events::default();
        events.observe(
            0.0,
            state.q[THETA_F],
            [eval.contacts[0].normal_force, eval.contacts[1].normal_force],
        );
        Ok(Simulator {
            limits: config.bounds.limits(),
            omega_max: stiffest_mode(model.params()),
            events,
            model,
            config,
            state,
            start_time: 0.0,
            steps: 0,
            last_input: input,
            grip: [model.params().mu; 2],
            evals: [eval, eval],
            current: 0,
            outputs: OnceCell::new(),
        })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Replace the state (and restart the clock at `time`), e.g. after a reset.
    pub fn reset(&mut self, state: State, input: Input, time: Real) -> Result<(), StepError> {
        let fresh = Simulator::new(self.model, self.config, state, input)?;
        if !time.is_finite() {
            return Err(StepError::Config("time must be finite"));
        }
        let mut events = Events::default();
        let eval = &fresh.evals[fresh.current];
        events.observe(
            time,
            state.q[THETA_F],
            [eval.contacts[0].normal_force, eval.contacts[1].normal_force],
        );
        *self = Simulator {
            start_time: time,
            events,
            ..fresh
        };
        Ok(())
    }

    /// The input of the last step (the one in use), or the initial input.
    pub fn input(&self) -> &Input {
        &self.last_input
    }

    /// The friction coefficient `μ` [1] under each tire `[front, rear]` at
    /// the current state, as the grip of the last step gave it (the car's
    /// `Params::mu` after `new`, `reset` and every step without a grip).
    pub fn grip(&self) -> [Real; 2] {
        self.grip
    }

    /// The evaluation at the current state with the last input.
    pub fn evaluation(&self) -> &Evaluation {
        &self.evals[self.current]
    }

    /// The stiffest mode `ω_max` [rad/s] of the model (`bounds::stiffest_mode`).
    pub fn stiffest_mode(&self) -> Real {
        self.omega_max
    }

    /// Why `next` (entry `index` NaN or beyond its bound) is refused.
    #[cold]
    #[inline(never)]
    fn refusal(&self, next: &State, index: usize) -> StepError {
        let mut e = OutOfBounds::at(index, next, &self.limits);
        if !e.value.is_finite() {
            return StepError::NonFiniteState(index);
        }
        let c = &self.config;
        // An anchor diverges through the tread relaxation k_x / c_x of a
        // tire off the road (left out of ω_max, `bounds` module docs).
        let p = self.model.params();
        let rate = if index >= 2 * NQ {
            self.omega_max.max(p.k_x / p.c_x)
        } else {
            self.omega_max
        };
        e.stability = Some(StabilityHint::new(c.integrator, c.dt, c.substeps, rate));
        StepError::OutOfBounds(e)
    }
}

impl Simulator {
    /// Advance one step `dt` with the drive torques `torque` [N·m] held and
    /// the road taken from the profile `road`, sampled at every integrator
    /// stage under each tire (see the `road` module). Afterwards `input()`
    /// holds the torques and the road under the tires at the new state, and
    /// the outputs are all of that instant. On `Err` nothing changes.
    pub fn step_on_road<R: RoadSource + ?Sized>(
        &mut self,
        torque: [Real; 2],
        road: &R,
    ) -> Result<(), StepError> {
        self.step_on_road_with_grip(torque, road, &Nominal)
    }

    /// As [`step_on_road`](Self::step_on_road), with the friction
    /// coefficient under each tire from `grip` at its contact x at every
    /// integrator stage (the `grip` module) instead of `Params::mu`.
    pub fn step_on_road_with_grip<R: RoadSource + ?Sized, G: GripSource + ?Sized>(
        &mut self,
        torque: [Real; 2],
        road: &R,
        grip: &G,
    ) -> Result<(), StepError> {
        // The current evaluation's kinematics are those of `self.state`.
        let kin = &self.evals[self.current].kin;
        let at_start = road_input(torque, road, &kin.hub_x());
        at_start
            .check(&self.config.limits)
            .map_err(StepError::Input)?;
        let profile = Gripped {
            road: &Sampled(road),
            grip,
        };
        let next = self.integrate(&at_start, &profile)?;
        let at_end = road_input(torque, road, &self.model.tire_x(&next));
        self.commit(next, &at_end, grip)
    }

    /// [`Plant::step`] with the friction coefficient under each tire from
    /// `grip` at its contact x at every integrator stage (the `grip`
    /// module) instead of `Params::mu`; torques and road from `input`, held.
    /// This is the step of a client-driven run (lock-step, real time) on a
    /// scenario with a grip profile. On `Err` nothing changes.
    pub fn step_with_grip<G: GripSource + ?Sized>(
        &mut self,
        input: &Input,
        grip: &G,
    ) -> Result<(), StepError> {
        input.check(&self.config.limits).map_err(StepError::Input)?;
        let next = self.integrate(input, &Gripped { road: input, grip })?;
        self.commit(next, input, grip)
    }

    /// The state after one step from the current one: torques of `input`
    /// held, the road and grip from `road`. `input` must be what `road`
    /// gives at the current state, so that the last evaluation can serve as
    /// the first stage.
    #[inline(always)]
    fn integrate<R: RoadUnder + ?Sized>(
        &self,
        input: &Input,
        road: &R,
    ) -> Result<State, StepError> {
        let h = self.config.substep();
        let method = self.config.integrator;
        // First-same-as-last: the evaluation that produced the outputs is the
        // first stage of this step when the input and the grip under the
        // tires did not change.
        let current = &self.evals[self.current];
        let same = self.last_input == *input && self.same_grip(current, road);
        let mut first = same.then(|| Rate::of(&self.state, current));
        let mut next = self.state;
        for _ in 0..self.config.substeps {
            next = advance_by(method, &self.model, &next, input, road, h, first.take())?;
            if let Some(i) = first_violation(&self.limits, &next) {
                return Err(self.refusal(&next, i));
            }
        }
        Ok(next)
    }

    /// Whether `road` gives the tires the grip that the current evaluation
    /// used (bit for bit).
    #[inline(always)]
    fn same_grip<R: RoadUnder + ?Sized>(&self, eval: &Evaluation, road: &R) -> bool {
        let grip = grip_under(&self.model, eval, road);
        (grip[0].to_bits() == self.grip[0].to_bits())
            & (grip[1].to_bits() == self.grip[1].to_bits())
    }

    /// Evaluate at `next` with `input` and the grip `grip`, and make it the
    /// current state.
    #[inline(always)]
    fn commit<G: GripSource + ?Sized>(
        &mut self,
        next: State,
        input: &Input,
        grip: &G,
    ) -> Result<(), StepError> {
        let scratch = 1 - self.current;
        let road = Gripped { road: input, grip };
        self.model.evaluate_on(
            &next,
            input,
            &road,
            ContactLaw::Unilateral,
            &mut self.evals[scratch],
        )?;
        self.grip = grip_under(&self.model, &self.evals[scratch], &road);
        self.outputs = OnceCell::new();
        self.current = scratch;
        self.state = next;
        self.steps += 1;
        self.last_input = *input;
        let contacts = &self.evals[scratch].contacts;
        let normal = [contacts[0].normal_force, contacts[1].normal_force];
        let time = self.time();
        self.events.observe(time, next.q[THETA_F], normal);
        Ok(())
    }
}

/// The friction coefficient `μ` [1] that `road` gives each tire of `eval`.
#[inline(always)]
fn grip_under<R: RoadUnder + ?Sized>(model: &Model, eval: &Evaluation, road: &R) -> [Real; 2] {
    let nominal = model.params().mu;
    let (x, _) = eval.kin.hub_x();
    [road.mu(x[0], nominal), road.mu(x[1], nominal)]
}

/// The input with `torque` and the road under the tires whose contacts are
/// at `x` [m] moving at `x_dot` [m/s] (`[front, rear]`).
fn road_input<R: RoadSource + ?Sized>(
    torque: [Real; 2],
    road: &R,
    (x, x_dot): &([Real; 2], [Real; 2]),
) -> Input {
    let mut input = Input {
        torque,
        ..Input::default()
    };
    for axle in Axle::ALL {
        let k = axle.index();
        let (eta, eta_dot) = Sampled(road).under(axle, x[k], x_dot[k]);
        input.road_height[k] = eta;
        input.road_rate[k] = eta_dot;
    }
    input
}

impl Plant for Simulator {
    fn step(&mut self, input: &Input) -> Result<(), StepError> {
        self.step_with_grip(input, &Nominal)
    }

    fn events(&self) -> Events {
        self.events
    }

    fn state(&self) -> &State {
        &self.state
    }

    fn outputs(&self) -> &Outputs {
        self.outputs.get_or_init(|| {
            Outputs::new(
                &self.model,
                &self.state,
                &self.evals[self.current],
                self.time(),
                self.steps,
            )
        })
    }

    fn time(&self) -> Real {
        self.start_time + self.steps as Real * self.config.dt
    }

    fn config(&self) -> &StepConfig {
        &self.config
    }
}
