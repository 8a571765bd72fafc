//! What a run does: how long, with which step, from which state, with which
//! drive torque and on which road. The built-in default is the standing
//! start of the source report.

use anyhow::{Context, Result};
use halfcar_core::{equilibrium, Input, Model, State, StepConfig};

/// How the run starts.
#[derive(Clone, Debug, PartialEq)]
pub enum Initial {
    /// At the static equilibrium found from MODEL.md "initial position 1".
    Equilibrium,
    /// At a given state.
    State(State),
}

/// Drive torque per axle over time.
#[derive(Clone, Debug, PartialEq)]
pub enum Drive {
    /// Constant `(T_F, T_R)` [N·m].
    Constant([f64; 2]),
}

impl Drive {
    /// Torques `(T_F, T_R)` at `time` [N·m].
    pub fn torque(&self, _time: f64) -> [f64; 2] {
        match self {
            Drive::Constant(t) => *t,
        }
    }
}

/// Road height profile `eta(x)`.
#[derive(Clone, Debug, PartialEq)]
pub enum Road {
    /// `eta = 0`.
    Flat,
}

impl Road {
    /// Height [m] and slope `d eta/dx` [1] at `x` [m].
    pub fn height_and_slope(&self, _x: f64) -> (f64, f64) {
        match self {
            Road::Flat => (0.0, 0.0),
        }
    }
}

/// One run.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Short name for reports.
    pub name: String,
    /// Simulated duration [s].
    pub duration: f64,
    /// Step settings (dt, substeps, integrator, input limits).
    pub step: StepConfig,
    /// Wings on.
    pub wings: bool,
    /// Start state.
    pub initial: Initial,
    /// Drive torque.
    pub drive: Drive,
    /// Road profile.
    pub road: Road,
}

impl Scenario {
    /// The source report's run: 300 N·m on the rear wheel from the
    /// equilibrium, flat road, 60 s at 1 ms with RK4.
    pub fn standing_start() -> Scenario {
        Scenario {
            name: "standing-start".into(),
            duration: 60.0,
            step: StepConfig::default(),
            wings: false,
            initial: Initial::Equilibrium,
            drive: Drive::Constant([0.0, 300.0]),
            road: Road::Flat,
        }
    }

    /// Number of steps to cover `duration`.
    pub fn steps(&self) -> u64 {
        (self.duration / self.step.dt).round().max(0.0) as u64
    }

    /// The state the run starts from.
    pub fn initial_state(&self, model: &Model) -> Result<State> {
        match &self.initial {
            Initial::State(s) => Ok(*s),
            Initial::Equilibrium => {
                let eq = model
                    .equilibrium(&equilibrium::initial_position(), &Default::default())
                    .map_err(|e| anyhow::anyhow!("{e}"))
                    .context("cannot start from the static equilibrium")?;
                Ok(eq.state)
            }
        }
    }

    /// Input for the step that starts at `time` in `state`: the drive torque
    /// and the road under each tire, `eta_k = eta(x_tk)`, `η̇_k = eta'(x_tk) ẋ_tk`.
    pub fn input(&self, model: &Model, time: f64, state: &State) -> Input {
        let (x, xdot) = model.tire_x(state);
        let mut input = Input {
            torque: self.drive.torque(time),
            ..Input::default()
        };
        for k in 0..2 {
            let (h, slope) = self.road.height_and_slope(x[k]);
            input.road_height[k] = h;
            input.road_rate[k] = slope * xdot[k];
        }
        input
    }
}
