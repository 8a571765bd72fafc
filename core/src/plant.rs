//! `AnyPlant`: the nonlinear `Simulator` or the `LinearPlant`, chosen at run
//! time without a heap (`no_std`, no `alloc`): the one plant factory of the
//! host loop, the C ABI and the FMU.

use crate::events::Events;
use crate::grip::GripSource;
use crate::linear::{LinearPlant, LinearizeError};
use crate::model::Model;
use crate::outputs::Outputs;
use crate::real::Real;
use crate::simulator::{check_start, Plant, Simulator, StepConfig, StepError};
use crate::state::{Input, State};
use core::fmt;

/// Which model advances the car.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PlantKind {
    /// The full nonlinear model, advanced by a fixed-step integrator.
    #[default]
    Nonlinear,
    /// The model linearized at the static equilibrium, advanced by exact
    /// zero-order-hold steps.
    Linear,
}

impl PlantKind {
    /// Both kinds.
    pub const ALL: [PlantKind; 2] = [PlantKind::Nonlinear, PlantKind::Linear];

    /// Name used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            PlantKind::Nonlinear => "nonlinear",
            PlantKind::Linear => "linear",
        }
    }

    /// Parse a name from `name()`.
    pub fn from_name(name: &str) -> Option<PlantKind> {
        PlantKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// Why a plant could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PlantError {
    /// Bad step settings, initial state or input.
    Step(StepError),
    /// The linear model could not be built (no equilibrium, or the
    /// linearization failed).
    Linearize(LinearizeError),
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::Step(e) => e.fmt(f),
            PlantError::Linearize(e) => write!(f, "cannot build the linear model: {e}"),
        }
    }
}

impl core::error::Error for PlantError {}

impl From<StepError> for PlantError {
    fn from(e: StepError) -> Self {
        PlantError::Step(e)
    }
}

/// The nonlinear or the linear plant, behind one `Plant`.
#[derive(Clone, Debug)]
// The linear plant holds its discrete matrices inline (no heap in `no_std`);
// a caller that needs a small handle boxes the whole `AnyPlant`.
#[allow(clippy::large_enum_variant)]
pub enum AnyPlant {
    /// `PlantKind::Nonlinear`.
    Nonlinear(Simulator),
    /// `PlantKind::Linear`.
    Linear(LinearPlant),
}

impl AnyPlant {
    /// Build a plant of `kind` for `model` starting at `state` (time 0) with
    /// `input` in effect. The linear kind linearizes at the static
    /// equilibrium and needs `state.s` equal to the equilibrium's anchors.
    pub fn new(
        kind: PlantKind,
        model: &Model,
        config: StepConfig,
        state: State,
        input: Input,
    ) -> Result<AnyPlant, PlantError> {
        Ok(match kind {
            PlantKind::Nonlinear => {
                AnyPlant::Nonlinear(Simulator::new(*model, config, state, input)?)
            }
            PlantKind::Linear => {
                check_start(&state, &config.bounds)?;
                let lin = model
                    .linearize_at_equilibrium()
                    .map_err(PlantError::Linearize)?;
                AnyPlant::Linear(LinearPlant::new(&lin, config, state, input)?)
            }
        })
    }

    /// Which kind this is.
    pub fn kind(&self) -> PlantKind {
        match self {
            AnyPlant::Nonlinear(_) => PlantKind::Nonlinear,
            AnyPlant::Linear(_) => PlantKind::Linear,
        }
    }

    /// Restart at `state` with `input` in effect, the clock at `time` [s].
    /// On `Err` nothing changes.
    pub fn reset(&mut self, state: State, input: Input, time: Real) -> Result<(), StepError> {
        check_start(&state, &self.config().bounds)?;
        match self {
            AnyPlant::Nonlinear(p) => p.reset(state, input, time),
            AnyPlant::Linear(p) => p.reset(state, input, time),
        }
    }

    /// [`Plant::step`] with the friction coefficient under each tire from
    /// `grip` (the `grip` module): the nonlinear plant reads it at each
    /// tire's contact x at every integrator stage
    /// ([`Simulator::step_with_grip`]); the linear plant has no friction
    /// limit (its tires always stick) and steps as `Plant::step`.
    #[inline]
    pub fn step_with_grip<G: GripSource + ?Sized>(
        &mut self,
        input: &Input,
        grip: &G,
    ) -> Result<(), StepError> {
        match self {
            AnyPlant::Nonlinear(p) => p.step_with_grip(input, grip),
            AnyPlant::Linear(p) => p.step(input),
        }
    }

    /// Steps taken since the start (or the last reset).
    pub fn steps(&self) -> u64 {
        match self {
            AnyPlant::Nonlinear(p) => p.steps(),
            AnyPlant::Linear(p) => p.steps(),
        }
    }
}

impl Plant for AnyPlant {
    #[inline]
    fn step(&mut self, input: &Input) -> Result<(), StepError> {
        match self {
            AnyPlant::Nonlinear(p) => p.step(input),
            AnyPlant::Linear(p) => p.step(input),
        }
    }

    fn state(&self) -> &State {
        match self {
            AnyPlant::Nonlinear(p) => p.state(),
            AnyPlant::Linear(p) => p.state(),
        }
    }

    fn outputs(&self) -> &Outputs {
        match self {
            AnyPlant::Nonlinear(p) => p.outputs(),
            AnyPlant::Linear(p) => p.outputs(),
        }
    }

    fn time(&self) -> Real {
        match self {
            AnyPlant::Nonlinear(p) => p.time(),
            AnyPlant::Linear(p) => p.time(),
        }
    }

    fn config(&self) -> &StepConfig {
        match self {
            AnyPlant::Nonlinear(p) => p.config(),
            AnyPlant::Linear(p) => p.config(),
        }
    }

    fn events(&self) -> Events {
        match self {
            AnyPlant::Nonlinear(p) => p.events(),
            AnyPlant::Linear(p) => p.events(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Params;

    #[test]
    fn both_kinds_step_from_the_equilibrium_and_reset() {
        let model = Model::new(Params::default()).unwrap();
        let eq = model.static_equilibrium().unwrap().state;
        for kind in PlantKind::ALL {
            assert_eq!(PlantKind::from_name(kind.name()), Some(kind));
            let mut plant =
                AnyPlant::new(kind, &model, StepConfig::default(), eq, Input::default()).unwrap();
            assert_eq!(plant.kind(), kind);
            for _ in 0..50 {
                plant.step(&Input::rear_torque(300.0)).unwrap();
            }
            assert!(plant.outputs().speed > 0.0, "{kind:?} did not move");
            let moved = *plant.state();
            plant.reset(eq, Input::default(), 1.5).unwrap();
            assert_eq!(plant.state(), &eq);
            assert_eq!((plant.time(), plant.steps()), (1.5, 0));
            // Stepping again from the reset gives the same state as the first run.
            for _ in 0..50 {
                plant.step(&Input::rear_torque(300.0)).unwrap();
            }
            assert_eq!(plant.state(), &moved);
        }
    }
}
