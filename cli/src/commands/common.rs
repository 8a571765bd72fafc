//! Options and helpers shared by the subcommands.

use anyhow::{bail, Context, Result};
use halfcar_core::{Integrator, PlantKind};
use halfcar_sim::scenario::Overrides;
use halfcar_sim::{Setup, Sources};
use std::path::{Path, PathBuf};

/// Options that choose the car (and, for commands that run one, the scenario).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ModelArgs {
    /// Switch the wings on (docs/model.md, element 9).
    #[arg(long)]
    pub wings: bool,
    /// Parameter file (TOML, `name = value` in SI units) overriding the
    /// defaults of docs/model.md; `halfcar params` prints a template.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Scenario file (TOML): duration, step, drive, road, start state;
    /// default: the built-in 300 N·m standing start (examples/standing-start.toml).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
}

impl ModelArgs {
    /// The files and switches these options name.
    pub fn sources(&self) -> Sources {
        Sources {
            params: self.params.clone(),
            scenario: self.scenario.clone(),
            wings: self.wings,
        }
    }

    /// Read the scenario and the parameters (once) and build the model.
    pub fn load(&self) -> Result<Setup> {
        self.sources().load()
    }
}

/// Step settings a command may put over the scenario's.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct StepArgs {
    /// Model step [s] (default: the scenario's, 0.001 built in); a run may take
    /// at most 1e9 steps (duration / dt).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Integrator: rk4, semi-implicit-euler, linearly-implicit-euler (default: the scenario's).
    #[arg(long, value_parser = parse_integrator)]
    pub integrator: Option<Integrator>,
    /// Integrator substeps per step (default: the scenario's).
    #[arg(long, allow_negative_numbers = true)]
    pub substeps: Option<u32>,
}

impl StepArgs {
    /// These options as scenario overrides.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            dt: self.dt,
            integrator: self.integrator,
            substeps: self.substeps,
            ..Overrides::default()
        }
    }
}

/// The model linearized at its static equilibrium.
pub fn linear_model(model: &halfcar_core::Model) -> Result<halfcar_core::Linearization> {
    model
        .linearize_at_equilibrium()
        .map_err(|e| anyhow::anyhow!("cannot linearize: {e}"))
}

/// `--integrator` values.
pub fn parse_integrator(name: &str) -> Result<Integrator, String> {
    halfcar_sim::scenario::file::integrator_from_name(name)
}

/// `--model` values: nonlinear or linear.
pub fn parse_plant(name: &str) -> Result<PlantKind, String> {
    PlantKind::from_name(name).ok_or_else(|| {
        let all: Vec<&str> = PlantKind::ALL.iter().map(|k| k.name()).collect();
        format!("`{name}` is not a model; use one of {}", all.join(", "))
    })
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

/// A CSV file written under a hidden temporary name beside `path` and
/// renamed into place by `finish`, so that a killed or failed command never
/// leaves a truncated file that looks whole.
pub struct AtomicCsv {
    writer: csv::Writer<std::fs::File>,
    tmp: PathBuf,
    path: PathBuf,
    done: bool,
}

impl AtomicCsv {
    /// Start writing `path`.
    pub fn create(path: &Path) -> Result<AtomicCsv> {
        let tmp = halfcar_sim::output::temporary_beside(path);
        let writer = csv::Writer::from_path(&tmp)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(AtomicCsv {
            writer,
            tmp,
            path: path.to_path_buf(),
            done: false,
        })
    }

    /// Append one record.
    pub fn write_record<I, T>(&mut self, record: I) -> Result<()>
    where
        I: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        self.writer
            .write_record(record)
            .with_context(|| format!("cannot write {}", self.path.display()))
    }

    /// Flush and move the file into place.
    pub fn finish(mut self) -> Result<()> {
        self.writer
            .flush()
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        std::fs::rename(&self.tmp, &self.path)
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        self.done = true;
        Ok(())
    }
}

impl Drop for AtomicCsv {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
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
