//! The fixed-step API: a `Simulator` owns one state and advances it by `dt`
//! per call, writing its outputs; `Plant` is the interface it shares with the
//! linearized model so that hosts and benchmarks can swap one for the other.
//!
//! Guarantees: `step` never allocates, never panics and never reads a clock.
//! If it returns `Err`, the state, time and outputs are exactly as before.
//! Outputs are assembled when first asked for after a step (from the
//! evaluation the step already made), so callers that read them only every
//! few steps do not pay for the rest.

use crate::coords::Axle;
use crate::integrator::{advance_by, Integrator, Rate};
use crate::model::{ContactLaw, DynamicsError, Evaluation, Model, RoadUnder, Sampled};
use crate::outputs::Outputs;
use crate::road::RoadSource;
use crate::state::{Input, InputError, InputLimits, State};
use core::cell::OnceCell;
use core::fmt;

/// Step settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StepConfig {
    /// Step [s]: each `step()` advances time by this much. Default 1 ms.
    pub dt: f64,
    /// Integrator substeps per step (≥ 1); the input is held across them.
    pub substeps: u32,
    /// Method for the nonlinear model (the linear model is exact per step).
    pub integrator: Integrator,
    /// Inputs beyond these are refused.
    pub limits: InputLimits,
}

impl Default for StepConfig {
    fn default() -> Self {
        StepConfig {
            dt: 1e-3,
            substeps: 1,
            integrator: Integrator::Rk4,
            limits: InputLimits::default(),
        }
    }
}

impl StepConfig {
    /// Check the settings: `0 < dt ≤ 1 s`, `1 ≤ substeps ≤ 10000`.
    pub fn validate(&self) -> Result<(), StepError> {
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 1.0) {
            return Err(StepError::Config("dt must be finite, > 0 and <= 1 s"));
        }
        if self.substeps == 0 || self.substeps > 10_000 {
            return Err(StepError::Config("substeps must be between 1 and 10000"));
        }
        let l = &self.limits;
        if [l.max_torque, l.max_road_height, l.max_road_rate]
            .iter()
            .any(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err(StepError::Config("input limits must be finite and > 0"));
        }
        Ok(())
    }

    /// Integrator step `dt / substeps` [s].
    pub fn substep(&self) -> f64 {
        self.dt / self.substeps as f64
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
    fn time(&self) -> f64 {
        self.outputs().time
    }
    /// Step settings.
    fn config(&self) -> &StepConfig;
}

/// The nonlinear model advanced by a fixed-step integrator.
#[derive(Clone, Debug)]
pub struct Simulator {
    model: Model,
    config: StepConfig,
    state: State,
    start_time: f64,
    steps: u64,
    /// Input of the last step.
    last_input: Input,
    /// Evaluation at `state` with `last_input` (`evals[current]`), and a
    /// scratch for the next one: double-buffered, so a step copies neither.
    evals: [Evaluation; 2],
    current: usize,
    /// Outputs at `state`, assembled on first request.
    outputs: OnceCell<Outputs>,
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
        if let Some(i) = state.first_non_finite() {
            return Err(StepError::NonFiniteState(i));
        }
        input.check(&config.limits).map_err(StepError::Input)?;
        let eval = model.evaluate(&state, &input, ContactLaw::Unilateral)?;
        Ok(Simulator {
            model,
            config,
            state,
            start_time: 0.0,
            steps: 0,
            last_input: input,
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
    pub fn reset(&mut self, state: State, input: Input, time: f64) -> Result<(), StepError> {
        let fresh = Simulator::new(self.model, self.config, state, input)?;
        if !time.is_finite() {
            return Err(StepError::Config("time must be finite"));
        }
        *self = Simulator {
            start_time: time,
            ..fresh
        };
        Ok(())
    }

    /// The input of the last step (the one in use), or the initial input.
    pub fn input(&self) -> &Input {
        &self.last_input
    }

    /// The evaluation at the current state with the last input.
    pub fn evaluation(&self) -> &Evaluation {
        &self.evals[self.current]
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
        torque: [f64; 2],
        road: &R,
    ) -> Result<(), StepError> {
        // The current evaluation's kinematics are those of `self.state`.
        let kin = &self.evals[self.current].kin;
        let at_start = road_input(torque, road, &kin.hub_x());
        at_start
            .check(&self.config.limits)
            .map_err(StepError::Input)?;
        let next = self.integrate(&at_start, &Sampled(road))?;
        let at_end = road_input(torque, road, &self.model.tire_x(&next));
        self.commit(next, &at_end)
    }

    /// The state after one step from the current one: torques of `input`
    /// held, the road from `road`. `input` must be what `road` gives at the
    /// current state, so that the last evaluation can serve as the first stage.
    #[inline(always)]
    fn integrate<R: RoadUnder + ?Sized>(
        &self,
        input: &Input,
        road: &R,
    ) -> Result<State, StepError> {
        let h = self.config.substep();
        let method = self.config.integrator;
        // First-same-as-last: the evaluation that produced the outputs is the
        // first stage of this step when the input did not change.
        let mut first =
            (self.last_input == *input).then(|| Rate::of(&self.state, &self.evals[self.current]));
        let mut next = self.state;
        for _ in 0..self.config.substeps {
            next = advance_by(method, &self.model, &next, input, road, h, first.take())?;
            if let Some(i) = next.first_non_finite() {
                return Err(StepError::NonFiniteState(i));
            }
        }
        Ok(next)
    }

    /// Evaluate at `next` with `input` and make it the current state.
    #[inline(always)]
    fn commit(&mut self, next: State, input: &Input) -> Result<(), StepError> {
        let scratch = 1 - self.current;
        self.model.evaluate_into(
            &next,
            input,
            ContactLaw::Unilateral,
            &mut self.evals[scratch],
        )?;
        self.outputs = OnceCell::new();
        self.current = scratch;
        self.state = next;
        self.steps += 1;
        self.last_input = *input;
        Ok(())
    }
}

/// The input with `torque` and the road under the tires whose contacts are
/// at `x` [m] moving at `x_dot` [m/s] (`[front, rear]`).
fn road_input<R: RoadSource + ?Sized>(
    torque: [f64; 2],
    road: &R,
    (x, x_dot): &([f64; 2], [f64; 2]),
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
        input.check(&self.config.limits).map_err(StepError::Input)?;
        let next = self.integrate(input, input)?;
        self.commit(next, input)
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

    fn time(&self) -> f64 {
        self.start_time + self.steps as f64 * self.config.dt
    }

    fn config(&self) -> &StepConfig {
        &self.config
    }
}
