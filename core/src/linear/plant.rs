//! `LinearPlant`: the linearized model behind the `Plant` step API.
//!
//! Each step is the exact zero-order-hold update `x ← A_d x + B_d u` (the
//! input held over the step, as the nonlinear `Simulator` holds it), so
//! `StepConfig::substeps` and `integrator` do not apply. States and outputs
//! are absolute: equilibrium plus deviation; the anchors stay at the
//! equilibrium's and the tires never slide or lift off.
//!
//! The outputs are computed when first asked for after a step (`outputs()`),
//! not in `step()`: they cost about as much as the state update, and callers
//! that step several times between reads (lock-step batches, decimated
//! recording) need not pay for them. The result is the same either way.
//!
//! Energy is that of the linear model: `kinetic = ½ δq̇ᵀ M δq̇`,
//! `gravity = V_g0 + ∇V_g·δq`, `elastic = V_e0 − ∇V_g·δq + ½ δqᵀ K δq`
//! (the subscript 0 values are the nonlinear model's at the equilibrium), so
//! the total is `E0 + ½ δq̇ᵀ M δq̇ + ½ δqᵀ K δq`, conserved by the linear
//! dynamics when damping and inputs are zero.

use super::dispatch::{self, Isa};
use super::expm::zero_order_hold;
use super::linearize::{Linearization, OutputMap, NY};
use super::NX;
use crate::coords::{NQ, NU, NZ};
use crate::model::Energy;
use crate::outputs::Outputs;
use crate::simulator::{Plant, StepConfig, StepError};
use crate::state::{Input, State};
use core::cell::OnceCell;
use nalgebra::{SMatrix, SVector};

/// Largest allowed difference between an initial state's anchors and the
/// equilibrium's [m]: the linear model has no anchor states.
pub const ANCHOR_TOLERANCE: f64 = 1e-9;

/// Rows of the step kernel: the 22 new states, then the three frame
/// accelerations at the new state, then one zero row (an even count
/// vectorizes without a remainder).
const ROWS: usize = NX + 4;
/// Columns: `(x, u)`.
const COLS: usize = NX + NU;

/// `[A_d B_d]` with the acceleration rows folded in
/// (`acc = A_acc (A_d x + B_d u) + B_acc u`), stored by column so that the
/// product is 28 fixed-length multiply-adds that the compiler vectorizes
/// (with AVX where the CPU has it: `dispatch`).
#[derive(Clone, Debug)]
struct Kernel {
    cols: [[f64; ROWS]; COLS],
    /// Implementation, chosen by CPU features (all give the same bits).
    isa: Isa,
}

impl Kernel {
    fn new(ad: &SMatrix<f64, NX, NX>, bd: &SMatrix<f64, NX, NU>, map: &OutputMap) -> Kernel {
        let (ax, au) = map.acceleration_rows();
        let acc_x = ax * ad;
        let acc_u = ax * bd + au;
        let mut cols = [[0.0; ROWS]; COLS];
        for (j, col) in cols.iter_mut().enumerate() {
            for (i, v) in col.iter_mut().enumerate().take(NX + 3) {
                *v = match (i < NX, j < NX) {
                    (true, true) => ad[(i, j)],
                    (true, false) => bd[(i, j - NX)],
                    (false, true) => acc_x[(i - NX, j)],
                    (false, false) => acc_u[(i - NX, j - NX)],
                };
            }
        }
        Kernel {
            cols,
            isa: dispatch::detect(),
        }
    }

    /// `[A_d B_d; acc] (x, u)` with `x` the first `NX` entries of `z`.
    #[inline]
    fn apply(&self, x: &[f64], u: &[f64; NU]) -> [f64; ROWS] {
        dispatch::apply(self.isa, &self.cols, x, u)
    }
}

/// `½ vᵀ S v` for a symmetric 11×11 `S` stored by column.
#[inline]
fn quadratic(s: &[[f64; 12]; NQ], v: &[f64; NQ]) -> f64 {
    let mut sv = [0.0; 12];
    for (col, &vj) in s.iter().zip(v) {
        for (a, c) in sv.iter_mut().zip(col) {
            *a += c * vj;
        }
    }
    0.5 * sv.iter().zip(v).map(|(a, b)| a * b).sum::<f64>()
}

fn by_column(m: &SMatrix<f64, NQ, NQ>) -> [[f64; 12]; NQ] {
    let sym = (m + m.transpose()) * 0.5;
    core::array::from_fn(|j| core::array::from_fn(|i| if i < NQ { sym[(i, j)] } else { 0.0 }))
}

/// Refuse a state whose anchors differ from the equilibrium's.
fn check_anchors(state: &State, point: &State) -> Result<(), StepError> {
    if state
        .s
        .iter()
        .zip(&point.s)
        .any(|(a, b)| libm::fabs(a - b) > ANCHOR_TOLERANCE)
    {
        return Err(StepError::Config(
            "the linear model holds the tire anchors at the equilibrium: the initial anchors must equal them",
        ));
    }
    Ok(())
}

/// The linearized model advanced by exact zero-order-hold steps.
#[derive(Clone, Debug)]
pub struct LinearPlant {
    ad: SMatrix<f64, NX, NX>,
    bd: SMatrix<f64, NX, NU>,
    kernel: Kernel,
    mass_cols: [[f64; 12]; NQ],
    stiffness_cols: [[f64; 12]; NQ],
    gravity: [f64; NQ],
    /// `x` followed by the last input.
    z: [f64; COLS],
    accel: [f64; 3],
    map: OutputMap,
    y0: [f64; NY],
    energy0: Energy,
    point: State,
    config: StepConfig,
    /// `config.bounds` as one limit per `(q, q̇, s)` entry.
    limits: [f64; NZ],
    state: State,
    /// Outputs at the current state, computed on first request.
    outputs: OnceCell<Outputs>,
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
        check_anchors(&state, &lin.point)?;
        input.check(&config.limits).map_err(StepError::Input)?;
        let (ad, bd) = zero_order_hold(&lin.a, &lin.b, config.dt)
            .map_err(|_| StepError::Config("cannot discretize the linear model"))?;
        let mut plant = LinearPlant {
            kernel: Kernel::new(&ad, &bd, &lin.outputs),
            ad,
            bd,
            mass_cols: by_column(&lin.mass),
            stiffness_cols: by_column(&lin.stiffness),
            gravity: lin.gravity_gradient,
            z: [0.0; COLS],
            accel: [0.0; 3],
            map: lin.outputs,
            y0: lin.y0,
            energy0: lin.energy0,
            point: lin.point,
            limits: config.bounds.limits(),
            config,
            state,
            outputs: OnceCell::new(),
            start_time: 0.0,
            steps: 0,
        };
        plant.start(state, input, 0.0);
        Ok(plant)
    }

    /// Restart at the absolute `state` with `input` in effect, the clock at
    /// `time` [s]. `state.s` must equal the equilibrium's anchors. On `Err`
    /// nothing changes.
    pub fn reset(&mut self, state: State, input: Input, time: f64) -> Result<(), StepError> {
        if let Some(i) = state.first_non_finite() {
            return Err(StepError::NonFiniteState(i));
        }
        if !time.is_finite() {
            return Err(StepError::Config("time must be finite"));
        }
        check_anchors(&state, &self.point)?;
        input.check(&self.config.limits).map_err(StepError::Input)?;
        self.start(state, input, time);
        Ok(())
    }

    /// Set the deviation, input and clock from a checked `state`.
    fn start(&mut self, state: State, input: Input, time: f64) {
        let x: [f64; NX] = core::array::from_fn(|i| {
            if i < NQ {
                state.q[i] - self.point.q[i]
            } else {
                state.qd[i - NQ]
            }
        });
        let u = input.to_array();
        self.z[..NX].copy_from_slice(&x);
        self.z[NX..].copy_from_slice(&u);
        let (ax, au) = self.map.acceleration_rows();
        let acc = ax * SVector::<f64, NX>::from(x) + au * SVector::<f64, NU>::from(u);
        self.accel = [acc[0], acc[1], acc[2]];
        self.state = state;
        self.outputs = OnceCell::new();
        self.start_time = time;
        self.steps = 0;
    }

    /// The deviation `x = (δq, δq̇)` from the equilibrium.
    pub fn deviation(&self) -> SVector<f64, NX> {
        SVector::from_fn(|i, _| self.z[i])
    }

    /// Discrete matrices `(A_d, B_d)` at the step `dt`.
    pub fn discrete(&self) -> (&SMatrix<f64, NX, NX>, &SMatrix<f64, NX, NU>) {
        (&self.ad, &self.bd)
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The step kernel in use: the fastest this CPU supports, chosen in `new`.
    pub fn kernel(&self) -> Isa {
        self.kernel.isa
    }

    /// Use the kernel `isa` if this CPU supports it (returns whether it
    /// does; else nothing changes). Every kernel gives the same bits, so
    /// this only matters to benchmarks and to the tests that prove it.
    pub fn set_kernel(&mut self, isa: Isa) -> bool {
        let ok = isa.is_supported();
        if ok {
            self.kernel.isa = isa;
        }
        ok
    }

    /// Outputs of `z = (x, u)` with accelerations `acc`.
    #[inline]
    fn outputs_of(&self, z: &[f64; COLS], acc: [f64; 3], time: f64, step: u64) -> Outputs {
        let dy = self.map.eval_with_accelerations(z, acc);
        let y: [f64; NY] = core::array::from_fn(|i| self.y0[i] + dy[i]);
        let dq: &[f64; NQ] = z[..NQ].try_into().unwrap_or(&[0.0; NQ]);
        let dv: &[f64; NQ] = z[NQ..NX].try_into().unwrap_or(&[0.0; NQ]);
        let lift: f64 = self.gravity.iter().zip(dq).map(|(g, d)| g * d).sum();
        let energy = Energy {
            kinetic: quadratic(&self.mass_cols, dv),
            gravity: self.energy0.gravity + lift,
            elastic: self.energy0.elastic - lift + quadratic(&self.stiffness_cols, dq),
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
        let u = input.to_array();
        let next = self.kernel.apply(&self.z[..NX], &u);
        let mut state = self.state;
        for i in 0..NQ {
            state.q[i] = self.point.q[i] + next[i];
            state.qd[i] = next[NQ + i];
        }
        // NaN or beyond the bounds (index in (q, q̇, s) order): refused, as
        // by the nonlinear plant, so that every output stays finite.
        if let Some(i) = crate::bounds::first_violation(&self.limits, &state) {
            let e = crate::bounds::OutOfBounds::at(i, &state, &self.limits);
            return Err(if e.value.is_finite() {
                StepError::OutOfBounds(e)
            } else {
                StepError::NonFiniteState(i)
            });
        }
        self.z[..NX].copy_from_slice(&next[..NX]);
        self.z[NX..].copy_from_slice(&u);
        self.accel = [next[NX], next[NX + 1], next[NX + 2]];
        self.outputs = OnceCell::new();
        self.state = state;
        self.steps += 1;
        Ok(())
    }

    fn state(&self) -> &State {
        &self.state
    }

    fn outputs(&self) -> &Outputs {
        self.outputs.get_or_init(|| {
            let time = self.start_time + self.steps as f64 * self.config.dt;
            self.outputs_of(&self.z, self.accel, time, self.steps)
        })
    }

    fn time(&self) -> f64 {
        self.start_time + self.steps as f64 * self.config.dt
    }

    fn config(&self) -> &StepConfig {
        &self.config
    }
}
