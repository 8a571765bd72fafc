//! Options and helpers shared by the subcommands.

use crate::scenario::Scenario;
use anyhow::{bail, Context, Result};
use halfcar_core::{Model, Params};
use std::path::{Path, PathBuf};

/// Options that choose the car (and, for commands that run one, the scenario).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ModelArgs {
    /// Switch the wings on (MODEL.md element 9).
    #[arg(long)]
    pub wings: bool,
    /// Parameter file (TOML, `name = value` in SI units) overriding the
    /// MODEL.md defaults; `halfcar params` prints a template.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Scenario file (TOML): duration, step, drive, road, start state;
    /// default: the built-in 300 N·m standing start (examples/standing-start.toml).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
}

impl ModelArgs {
    /// The scenario and the parameters these options select. Parameters:
    /// MODEL.md defaults, then the scenario's `params` file, then `--params`.
    /// Wings are on if `--wings`, the scenario or a parameter file says so.
    pub fn resolve(&self) -> Result<(Scenario, Params)> {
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
        Ok((scenario, params))
    }

    /// The same options from the environment, for programs without a
    /// command line of their own (benchmarks): `HALFCAR_PARAMS=FILE`,
    /// `HALFCAR_SCENARIO=FILE`, `HALFCAR_WINGS=1`.
    pub fn from_env() -> ModelArgs {
        let path = |name| {
            std::env::var_os(name)
                .filter(|v| !v.is_empty())
                .map(PathBuf::from)
        };
        ModelArgs {
            wings: std::env::var("HALFCAR_WINGS").is_ok_and(|v| v == "1" || v == "true"),
            params: path("HALFCAR_PARAMS"),
            scenario: path("HALFCAR_SCENARIO"),
        }
    }

    /// The scenario these options select (`--scenario`, or the built-in one).
    pub fn scenario(&self) -> Result<Scenario> {
        Ok(self.resolve()?.0)
    }

    /// The parameters these options select.
    pub fn params(&self) -> Result<Params> {
        Ok(self.resolve()?.1)
    }

    /// The validated model.
    pub fn model(&self) -> Result<Model> {
        let params = self.params()?;
        Model::new(params).map_err(|e| anyhow::anyhow!("invalid parameters: {e}"))
    }
}

/// Parse one number; also accepts `pi`, `-pi`, `pi/N`, `N*pi`, `N/M*pi`.
pub fn parse_number(text: &str) -> Result<f64> {
    let t = text.trim();
    if let Ok(v) = t.parse::<f64>() {
        if !v.is_finite() {
            bail!("`{text}` is not a finite number");
        }
        return Ok(v);
    }
    let (sign, body) = match t.strip_prefix('-') {
        Some(rest) => (-1.0, rest),
        None => (1.0, t),
    };
    let pi = std::f64::consts::PI;
    let value = if body == "pi" {
        Some(pi)
    } else if let Some(d) = body.strip_prefix("pi/") {
        d.parse::<f64>().ok().map(|d| pi / d)
    } else if let Some(f) = body.strip_suffix("*pi") {
        f.parse::<f64>().ok().map(|f| f * pi)
    } else {
        None
    };
    match value {
        Some(v) if v.is_finite() => Ok(sign * v),
        _ => bail!("`{text}` is not a number (plain, or pi, pi/N, N*pi)"),
    }
}

/// Parse a comma-separated list of exactly `N` numbers named `what`.
pub fn parse_list<const N: usize>(text: &str, what: &str) -> Result<[f64; N]> {
    let items: Vec<&str> = text.split(',').filter(|s| !s.trim().is_empty()).collect();
    if items.len() != N {
        bail!(
            "{what} needs {N} comma-separated numbers, got {}",
            items.len()
        );
    }
    let mut out = [0.0; N];
    for (slot, item) in out.iter_mut().zip(items) {
        *slot = parse_number(item).with_context(|| format!("in {what}"))?;
    }
    Ok(out)
}

/// Create `dir` (and parents) if needed.
pub fn ensure_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))
}

/// Print `value` as pretty JSON on stdout.
pub fn print_json(value: &serde_json::Value) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_pi_forms_parse() {
        let pi = std::f64::consts::PI;
        assert_eq!(parse_number("0.25").unwrap(), 0.25);
        assert_eq!(parse_number("pi").unwrap(), pi);
        assert_eq!(parse_number("-pi/2").unwrap(), -pi / 2.0);
        assert_eq!(parse_number("2*pi").unwrap(), 2.0 * pi);
        assert!(parse_number("nan").is_err());
        assert!(parse_number("inf").is_err());
        assert!(parse_number("abc").is_err());
        assert!(parse_list::<3>("1,2", "q").is_err());
        assert_eq!(parse_list::<3>("1, 2,pi", "q").unwrap(), [1.0, 2.0, pi]);
    }
}

/// Which model advances the car.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlantKind {
    /// The full nonlinear model of MODEL.md.
    #[default]
    Nonlinear,
    /// The model linearized at the static equilibrium (exact zero-order hold).
    Linear,
}

/// Build the plant that runs `scenario` from `initial` with the input `input0` in effect.
pub fn build_plant(
    kind: PlantKind,
    model: &halfcar_core::Model,
    scenario: &crate::scenario::Scenario,
    initial: halfcar_core::State,
    input0: halfcar_core::Input,
) -> Result<Box<dyn halfcar_core::Plant + Send>> {
    match kind {
        PlantKind::Nonlinear => {
            let sim = halfcar_core::Simulator::new(*model, scenario.step, initial, input0)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            Ok(Box::new(sim))
        }
        PlantKind::Linear => {
            let lin = super::linearize::linear_model(model)?;
            let plant = halfcar_core::LinearPlant::new(&lin, scenario.step, initial, input0)
                .map_err(|e| anyhow::anyhow!("linear model: {e}"))?;
            Ok(Box::new(plant))
        }
    }
}
