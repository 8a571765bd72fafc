//! `LinearPlant`: the linearized model behind the `Plant` step API.
//!
//! Each step is the exact zero-order-hold update `x ← A_d x + B_d u` (the
//! input held over the step, as the nonlinear `Simulator` holds it), so
//! `StepConfig::substeps` and `integrator` do not apply. States and outputs
//! are absolute: equilibrium plus deviation; the anchors stay at the
//! equilibrium's and the tires never slide or lift off.
//!
//! Energy is that of the linear model: `kinetic = ½ δq̇ᵀ M δq̇`,
//! `gravity = V_g0 + ∇V_g·δq`, `elastic = V_e0 − ∇V_g·δq + ½ δqᵀ K δq`
//! (the subscript 0 values are the nonlinear model's at the equilibrium), so
//! the total is `E0 + ½ δq̇ᵀ M δq̇ + ½ δqᵀ K δq`, conserved by the linear
//! dynamics when damping and inputs are zero.

use super::expm::zero_order_hold;
use super::linearize::{Linearization, OutputMap, NY};
use super::NX;
use crate::coords::{NQ, NU};
use crate::model::Energy;
use crate::outputs::Outputs;
use crate::simulator::{Plant, StepConfig, StepError};
use crate::state::{Input, State};
use nalgebra::{SMatrix, SVector};

/// Largest allowed difference between an initial state's anchors and the
/// equilibrium's [m]: the linear model has no anchor states.
pub const ANCHOR_TOLERANCE: f64 = 1e-9;

/// The linearized model advanced by exact zero-order-hold steps.
#[derive(Clone, Debug)]
pub struct LinearPlant {
    ad: SMatrix<f64, NX, NX>,
    bd: SMatrix<f64, NX, NU>,
    map: OutputMap,
    mass: SMatrix<f64, NQ, NQ>,
    stiffness: SMatrix<f64, NQ, NQ>,
    y0: [f64; NY],
    energy0: Energy,
    gravity_gradient: SVector<f64, NQ>,
    point: State,
    config: StepConfig,
    x: SVector<f64, NX>,
    state: State,
    outputs: Outputs,
    start_time: f64,
    steps: u64,
}

impl LinearPlant {
    /// Discretize `lin` at `config.dt` and start at the absolute `state`
    /// (time 0) with `input` in effect. `state.s` must equal the
    /// equilibrium's anchors.
    pub fn new(
        lin: &Linearization,
        config: StepConfig,
        state: State,
        input: Input,
    ) -> Result<LinearPlant, StepError> {
        config.validate()?;
        if let Some(i) = state.first_non_finite() {
            return Err(StepError::NonFiniteState(i));
        }
        if state
            .s
            .iter()
            .zip(&lin.point.s)
            .any(|(a, b)| libm::fabs(a - b) > ANCHOR_TOLERANCE)
        {
            return Err(StepError::Config(
                "the linear model holds the tire anchors at the equilibrium: the initial anchors must equal them",
            ));
        }
        input.check(&config.limits).map_err(StepError::Input)?;
        let (ad, bd) = zero_order_hold(&lin.a, &lin.b, config.dt)
            .map_err(|_| StepError::Config("cannot discretize the linear model"))?;
        let mut plant = LinearPlant {
            ad,
            bd,
            map: lin.outputs,
            mass: lin.mass,
            stiffness: lin.stiffness,
            y0: lin.y0,
            energy0: lin.energy0,
            gravity_gradient: SVector::from(lin.gravity_gradient),
            point: lin.point,
            config,
            x: lin.deviation(&state),
            state,
            outputs: Outputs::default(),
            start_time: 0.0,
            steps: 0,
        };
        plant.outputs = plant.outputs_at(&plant.x, &input, 0.0, 0);
        Ok(plant)
    }

    /// The deviation `x = (δq, δq̇)` from the equilibrium.
    pub fn deviation(&self) -> &SVector<f64, NX> {
        &self.x
    }

    /// Discrete matrices `(A_d, B_d)` at the step `dt`.
    pub fn discrete(&self) -> (&SMatrix<f64, NX, NX>, &SMatrix<f64, NX, NU>) {
        (&self.ad, &self.bd)
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    #[inline]
    fn outputs_at(&self, x: &SVector<f64, NX>, input: &Input, time: f64, step: u64) -> Outputs {
        let u = SVector::<f64, NU>::from(input.to_array());
        let dy = self.map.eval(x, &u);
        let y: [f64; NY] = core::array::from_fn(|i| self.y0[i] + dy[i]);
        let dq = x.fixed_rows::<NQ>(0);
        let dv = x.fixed_rows::<NQ>(NQ);
        let lift = self.gravity_gradient.dot(&dq);
        let energy = Energy {
            kinetic: 0.5 * dv.dot(&(self.mass * dv)),
            gravity: self.energy0.gravity + lift,
            elastic: self.energy0.elastic - lift + 0.5 * dq.dot(&(self.stiffness * dq)),
        };
        Outputs {
            time,
            step,
            speed: y[0],
            accel: [y[1], y[2]],
            pitch_accel: y[3],
            pitch_rate: y[4],
            wheel_speed: [y[5], y[6]],
            wheel_surface_speed: [y[7], y[8]],
            suspension_angle: [y[9], y[10]],
            suspension_travel: [y[11], y[12]],
            normal_force: [y[13], y[14]],
            longitudinal_force: [y[15], y[16]],
            sliding: [false; 2],
            energy,
        }
    }
}

impl Plant for LinearPlant {
    fn step(&mut self, input: &Input) -> Result<(), StepError> {
        input.check(&self.config.limits).map_err(StepError::Input)?;
        let u = SVector::<f64, NU>::from(input.to_array());
        let next = self.ad * self.x + self.bd * u;
        if let Some(i) = next.iter().position(|v| !v.is_finite()) {
            // index in (q, q̇, s) order
            return Err(StepError::NonFiniteState(i));
        }
        let steps = self.steps + 1;
        let time = self.start_time + steps as f64 * self.config.dt;
        self.outputs = self.outputs_at(&next, input, time, steps);
        for i in 0..NQ {
            self.state.q[i] = self.point.q[i] + next[i];
            self.state.qd[i] = next[NQ + i];
        }
        self.x = next;
        self.steps = steps;
        Ok(())
    }

    fn state(&self) -> &State {
        &self.state
    }

    fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    fn config(&self) -> &StepConfig {
        &self.config
    }
}
