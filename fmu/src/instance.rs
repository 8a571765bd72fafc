//! One FMU instance in Rust terms: the FMI 2.0 co-simulation state machine
//! around a `Simulator`, free of any C types (the `fmi2` module wraps it).
//!
//! The simulation starts at the static equilibrium of the parameters given
//! before `fmi2ExitInitializationMode` (or when an output is first read in
//! initialization mode). `do_step` advances by whole model steps `dt`.

use crate::variables::{real, Real, WINGS_VR};
use halfcar_core::{equilibrium, Input, Model, Params, Plant, Simulator, StepConfig, NQ, NU};

/// FMI 2.0 co-simulation states (the ones that matter here).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Stepping with `fmi2DoStep`.
    Stepping,
    /// After `fmi2Terminate`.
    Terminated,
}

/// An error for the importer's log; the call returns `fmi2Error`.
pub type Failure = String;

/// The instance.
#[derive(Debug)]
pub struct Instance {
    mode: Mode,
    params: Params,
    dt: f64,
    input: [f64; NU],
    start_time: f64,
    sim: Option<Simulator>,
}

impl Default for Instance {
    fn default() -> Self {
        Instance::new()
    }
}

impl Instance {
    /// A fresh instance: default parameters, zero inputs, time 0.
    pub fn new() -> Instance {
        Instance {
            mode: Mode::Instantiated,
            params: Params::default(),
            dt: StepConfig::default().dt,
            input: [0.0; NU],
            start_time: 0.0,
            sim: None,
        }
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// `fmi2SetupExperiment`: the start time.
    pub fn setup(&mut self, start_time: f64) -> Result<(), Failure> {
        if self.mode != Mode::Instantiated {
            return Err("fmi2SetupExperiment is allowed only after fmi2Instantiate".into());
        }
        if !start_time.is_finite() {
            return Err(format!("startTime {start_time} is not finite"));
        }
        self.start_time = start_time;
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Result<(), Failure> {
        if self.mode != Mode::Instantiated {
            return Err(
                "fmi2EnterInitializationMode is allowed only once, after instantiation".into(),
            );
        }
        self.mode = Mode::Initialization;
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: settle at the equilibrium and start.
    pub fn exit_initialization(&mut self) -> Result<(), Failure> {
        if self.mode != Mode::Initialization {
            return Err("fmi2ExitInitializationMode outside initialization mode".into());
        }
        self.build()?;
        self.mode = Mode::Stepping;
        Ok(())
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Result<(), Failure> {
        self.mode = Mode::Terminated;
        Ok(())
    }

    /// `fmi2Reset`: back to a fresh instance.
    pub fn reset(&mut self) {
        *self = Instance::new();
    }

    fn input(&self) -> Input {
        Input::from_array(self.input)
    }

    /// Build the simulator at the static equilibrium, if not yet built.
    fn build(&mut self) -> Result<&Simulator, Failure> {
        if self.sim.is_none() {
            let model = Model::new(self.params).map_err(|e| e.to_string())?;
            let eq = model
                .equilibrium(&equilibrium::initial_position(), &Default::default())
                .map_err(|e| format!("no static equilibrium: {e}"))?;
            let config = StepConfig {
                dt: self.dt,
                ..StepConfig::default()
            };
            let mut sim =
                Simulator::new(model, config, eq.state, self.input()).map_err(|e| e.to_string())?;
            sim.reset(eq.state, self.input(), self.start_time)
                .map_err(|e| e.to_string())?;
            self.sim = Some(sim);
        }
        Ok(self.sim.as_ref().expect("built above"))
    }

    fn parameters_settable(&self) -> Result<(), Failure> {
        match self.mode {
            Mode::Instantiated | Mode::Initialization => Ok(()),
            _ => Err("fixed parameters can only be set before fmi2ExitInitializationMode".into()),
        }
    }

    /// `fmi2SetReal` of one variable.
    pub fn set_real(&mut self, vr: u32, value: f64) -> Result<(), Failure> {
        let var = real(vr).ok_or_else(|| format!("no Real variable with value reference {vr}"))?;
        if !value.is_finite() {
            return Err(format!(
                "value {value} for value reference {vr} is not finite"
            ));
        }
        match var {
            Real::Input(i) => {
                if self.mode == Mode::Terminated {
                    return Err("inputs cannot be set after fmi2Terminate".into());
                }
                self.input[i] = value;
            }
            Real::Dt => {
                self.parameters_settable()?;
                StepConfig {
                    dt: value,
                    ..StepConfig::default()
                }
                .validate()
                .map_err(|e| e.to_string())?;
                self.dt = value;
                self.sim = None;
            }
            Real::Param(i) => {
                self.parameters_settable()?;
                let mut params = self.params;
                params
                    .set(Params::FIELDS[i].name, value)
                    .map_err(|e| e.to_string())?;
                self.params = params;
                self.sim = None;
            }
            Real::Channel(_) | Real::State(_) => {
                return Err(format!(
                    "value reference {vr} is an output and cannot be set"
                ))
            }
        }
        Ok(())
    }

    /// `fmi2GetReal` of one variable.
    pub fn get_real(&mut self, vr: u32) -> Result<f64, Failure> {
        let var = real(vr).ok_or_else(|| format!("no Real variable with value reference {vr}"))?;
        Ok(match var {
            Real::Input(i) => self.input[i],
            Real::Dt => self.dt,
            Real::Param(i) => self.params.get(Params::FIELDS[i].name).unwrap_or(f64::NAN),
            Real::Channel(i) => {
                let sim = self.outputs_available()?;
                sim.outputs().values(sim.state())[i]
            }
            Real::State(i) => {
                let sim = self.outputs_available()?;
                let s = sim.state();
                match i {
                    i if i < NQ => s.q[i],
                    i if i < 2 * NQ => s.qd[i - NQ],
                    i => s.s[i - 2 * NQ],
                }
            }
        })
    }

    fn outputs_available(&mut self) -> Result<&Simulator, Failure> {
        if self.mode == Mode::Instantiated {
            return Err("outputs are available from initialization mode on".into());
        }
        self.build()
    }

    /// `fmi2SetBoolean` of one variable.
    pub fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), Failure> {
        if vr != WINGS_VR {
            return Err(format!("no Boolean variable with value reference {vr}"));
        }
        self.parameters_settable()?;
        self.params.wings = value;
        self.sim = None;
        Ok(())
    }

    /// `fmi2GetBoolean` of one variable.
    pub fn get_boolean(&self, vr: u32) -> Result<bool, Failure> {
        if vr != WINGS_VR {
            return Err(format!("no Boolean variable with value reference {vr}"));
        }
        Ok(self.params.wings)
    }

    /// Simulated time [s] (the start time before the simulation exists).
    pub fn time(&self) -> f64 {
        self.sim.as_ref().map_or(self.start_time, |s| s.time())
    }

    /// `fmi2DoStep`: advance from `t` by `h`, a whole number of steps `dt`,
    /// with the inputs held. On a refused model step the state stays at the
    /// last good step and the error says when.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), Failure> {
        if self.mode != Mode::Stepping {
            return Err("fmi2DoStep is allowed only after fmi2ExitInitializationMode".into());
        }
        if !(t.is_finite() && h.is_finite() && h > 0.0) {
            return Err(format!("bad communication step: t = {t}, h = {h}"));
        }
        let dt = self.dt;
        let ratio = h / dt;
        let n = ratio.round();
        if n < 1.0 || (ratio - n).abs() > 1e-9 * n {
            return Err(format!(
                "communicationStepSize {h} s is not a whole multiple of dt = {dt} s"
            ));
        }
        let now = self.time();
        if (t - now).abs() > 1e-9 * (1.0 + now.abs()) + 1e-6 * dt {
            return Err(format!(
                "currentCommunicationPoint {t} s, but the FMU is at {now} s"
            ));
        }
        let input = self.input();
        let sim = self.sim.as_mut().ok_or("no simulation (internal error)")?;
        for _ in 0..n as u64 {
            sim.step(&input)
                .map_err(|e| format!("at t = {} s: {e}", sim.time()))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_state_machine_refuses_out_of_order_calls() {
        let mut fmu = Instance::new();
        assert!(
            fmu.do_step(0.0, 1e-3).is_err(),
            "step before initialization"
        );
        assert!(fmu.get_real(102).is_err(), "outputs before initialization");
        fmu.set_real(1, 300.0).unwrap();
        assert!(fmu.set_real(1, f64::NAN).is_err());
        assert!(fmu.set_real(102, 1.0).is_err(), "outputs cannot be set");
        fmu.enter_initialization().unwrap();
        fmu.exit_initialization().unwrap();
        assert!(
            fmu.set_real(1000, 2e-3).is_err(),
            "dt is fixed after initialization"
        );
        assert!(fmu.do_step(0.0, 1.5e-3).is_err(), "not a multiple of dt");
        assert!(fmu.do_step(1.0, 1e-3).is_err(), "wrong communication point");
        fmu.do_step(0.0, 1e-2).unwrap();
        assert!((fmu.time() - 1e-2).abs() < 1e-15);
        assert!(
            fmu.get_real(102).unwrap() > 0.0,
            "speed after 10 ms of 300 N·m"
        );
    }
}
