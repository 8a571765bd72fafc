//! Which car and which run a command names, read once: parameters are the
//! defaults of docs/model.md, then the scenario's `params` file, then
//! `--params`; wings are on if `--wings`, the scenario or a parameter file
//! says so.

use crate::scenario::Scenario;
use anyhow::{anyhow, Result};
use halfcar_core::{Model, Params};
use std::path::PathBuf;

/// The files and switches that choose the car and the run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sources {
    /// Parameter file (TOML) over the defaults.
    pub params: Option<PathBuf>,
    /// Scenario file (TOML); `None`: the built-in standing start.
    pub scenario: Option<PathBuf>,
    /// Switch the wings on.
    pub wings: bool,
}

/// A scenario and the validated car it runs.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The run.
    pub scenario: Scenario,
    /// The car.
    pub model: Model,
}

impl Sources {
    /// The same choices from the environment, for programs without a
    /// command line of their own (benchmarks): `HALFCAR_PARAMS=FILE`,
    /// `HALFCAR_SCENARIO=FILE`, `HALFCAR_WINGS=1`.
    pub fn from_env() -> Sources {
        let path = |name| {
            std::env::var_os(name)
                .filter(|v| !v.is_empty())
                .map(PathBuf::from)
        };
        Sources {
            wings: std::env::var("HALFCAR_WINGS").is_ok_and(|v| v == "1" || v == "true"),
            params: path("HALFCAR_PARAMS"),
            scenario: path("HALFCAR_SCENARIO"),
        }
    }

    /// Read the files (each once) and build the model.
    pub fn load(&self) -> Result<Setup> {
        let mut scenario = match &self.scenario {
            Some(path) => Scenario::from_file(path)?,
            None => Scenario::standing_start(),
        };
        let mut params = Params::default();
        for file in [&scenario.params_file, &self.params].into_iter().flatten() {
            params = crate::paramfile::apply_file(&params, file)?;
        }
        let wings = self.wings || scenario.wings || params.wings;
        scenario.wings = wings;
        params.wings = wings;
        let model = Model::new(params).map_err(|e| anyhow!("invalid parameters: {e}"))?;
        Ok(Setup { scenario, model })
    }
}

impl Setup {
    /// The parameters of the car.
    pub fn params(&self) -> &Params {
        self.model.params()
    }
}
