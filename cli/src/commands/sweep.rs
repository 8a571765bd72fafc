//! `halfcar sweep`: the scenario run once per value of one parameter, the
//! runs spread over the cores, with one summary table (`sweep.csv`, every
//! figure of merit per value) and a plot of the chosen figure against the
//! parameter (`sweep.png`).

use super::common::{parse_number, ModelArgs};
use crate::progress::Progress;
use anyhow::{anyhow, bail, Context, Result};
use halfcar_core::{Model, Params};
use halfcar_sim::output::Staged;
use halfcar_sim::paramfile::unknown_reason;
use halfcar_sim::run::{plant_for, Extremes, Figures, FIGURES};
use halfcar_sim::scenario::Overrides;
use halfcar_sim::Scenario;
use indicatif::ProgressBar;
use rayon::prelude::*;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug, Clone)]
#[command(group(clap::ArgGroup::new("set").required(true).args(["values", "range"])))]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Parameter to vary (a name from `halfcar params`, e.g. k_s_r).
    #[arg(long)]
    pub param: String,
    /// Values to try, comma-separated, e.g. 1200,1470,1800.
    #[arg(long, allow_hyphen_values = true)]
    pub values: Option<String>,
    /// Evenly spaced values `start:stop:count`, both ends included.
    #[arg(long, allow_hyphen_values = true)]
    pub range: Option<String>,
    /// Figure of merit to print and plot (all of them go to the CSV).
    #[arg(long, default_value = "time_to_80kmh_s")]
    pub figure: String,
    /// Simulated duration of each run [s] (default: the scenario's).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Runs at once (default: every available core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output folder for sweep.csv and sweep.png.
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
}

/// Parse `--values` or `--range` into the list of values.
pub fn parse_values(values: Option<&str>, range: Option<&str>) -> Result<Vec<f64>> {
    if let Some(list) = values {
        let out: Vec<f64> = list
            .split(',')
            .filter(|s| !s.trim().is_empty())
            .map(|s| parse_number(s).context("in --values"))
            .collect::<Result<_>>()?;
        if out.is_empty() {
            bail!("--values needs at least one number");
        }
        return Ok(out);
    }
    let text = range.ok_or_else(|| anyhow!("give --values or --range"))?;
    let parts: Vec<&str> = text.split(':').collect();
    let [a, b, n] = parts[..] else {
        bail!("--range must be start:stop:count, got `{text}`");
    };
    let (a, b) = (
        parse_number(a).context("in --range")?,
        parse_number(b).context("in --range")?,
    );
    let n: usize = n
        .trim()
        .parse()
        .ok()
        .filter(|n| (1..=100_000).contains(n))
        .ok_or_else(|| {
            anyhow!("--range count must be a whole number from 1 to 100000, got `{n}`")
        })?;
    if n == 1 {
        return Ok(vec![a]);
    }
    // start + i·step, rounded to the decimals that start, stop and step
    // need, so 0.8:1.8:6 gives 1.2, not 1.2000000000000002.
    let step = (b - a) / (n - 1) as f64;
    let places = decimals(a).max(decimals(b)).max(decimals(step));
    Ok((0..n)
        .map(|i| round_to(a + step * i as f64, places))
        .collect())
}

/// Most decimals `range_values` keeps (beyond, a value is printed as computed).
const MAX_DECIMALS: usize = 12;

/// Decimals `x` needs, at most `MAX_DECIMALS`: 0.25 needs 2, 1/3 needs them all.
fn decimals(x: f64) -> usize {
    (0..=MAX_DECIMALS)
        .find(|&d| (round_to(x, d) - x).abs() <= 1e-12 * x.abs().max(1e-300))
        .unwrap_or(MAX_DECIMALS)
}

/// `x` rounded to `places` decimals, as the `f64` nearest to that decimal.
fn round_to(x: f64, places: usize) -> f64 {
    format!("{x:.places$}").parse().unwrap_or(x)
}

/// Run `scenario` with `model` to its end and measure every figure of merit.
/// Steps are counted on `progress`.
pub fn run_one(model: &Model, scenario: &Scenario, progress: &ProgressBar) -> Result<Figures> {
    let mut plant = plant_for(model, scenario)?;
    let mut extremes = Extremes::default();
    let mut shown = Progress::shared(progress);
    let result = halfcar_sim::run(
        &mut plant,
        model,
        scenario,
        &mut [&mut extremes, &mut shown],
    );
    shown.finish();
    result?;
    Ok(extremes.figures())
}

/// `--param wings`: the wings are a switch, not a number.
fn refuse_switch(name: &str) -> Result<()> {
    if name == "wings" {
        bail!(
            "--param wings: the wings are a switch (on or off), not a number to sweep; \
             run the sweep once without and once with --wings"
        );
    }
    Ok(())
}

/// The base parameters with `name` set to `value`, validated.
fn with_value(base: &Params, name: &str, value: f64) -> Result<Params> {
    refuse_switch(name)?;
    let mut p = *base;
    p.set(name, value)
        .map_err(|_| anyhow!("--param `{name}`: {}", unknown_reason(name)))?;
    p.validate()
        .map_err(|e| anyhow!("--param {name} = {value}: `{}` {}", e.field, e.reason))?;
    Ok(p)
}

pub fn run(args: Args) -> Result<ExitCode> {
    let setup = args.model.load()?;
    let (mut scenario, base) = (setup.scenario, *setup.model.params());
    scenario.apply(&Overrides {
        duration: args.duration,
        ..Overrides::default()
    })?;
    refuse_switch(&args.param)?;
    if base.get(&args.param).is_none() {
        bail!("--param `{}`: {}", args.param, unknown_reason(&args.param));
    }
    let figure = FIGURES
        .iter()
        .position(|f| *f == args.figure)
        .ok_or_else(|| {
            anyhow!(
                "--figure `{}` is not one of {}",
                args.figure,
                FIGURES.join(", ")
            )
        })?;
    let values = parse_values(args.values.as_deref(), args.range.as_deref())?;
    // Refuse bad values before any run starts.
    let models: Vec<Model> = values
        .iter()
        .map(|&v| {
            let p = with_value(&base, &args.param, v)?;
            Model::new(p).map_err(|e| anyhow!("--param {} = {v}: {e}", args.param))
        })
        .collect::<Result<_>>()?;
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("cannot start the worker threads")?;
    let progress = crate::progress::bar(scenario.steps() * values.len() as u64, "sweep");
    let results: Vec<Result<Figures>> = pool.install(|| {
        models
            .par_iter()
            .map(|m| run_one(m, &scenario, &progress))
            .collect()
    });
    progress.finish_and_clear();

    let out = Staged::begin(&args.out)?;
    write_csv(&out.path("sweep.csv"), &args.param, &values, &results)?;
    let csv_path = out.final_path("sweep.csv");
    println!(
        "sweep of {} over {} values, scenario {} ({} s each), {} jobs",
        args.param,
        values.len(),
        scenario.name,
        scenario.duration,
        jobs
    );
    println!("{:>16}  {}", args.param, args.figure);
    let mut failed = 0;
    for (v, r) in values.iter().zip(&results) {
        match r {
            Ok(f) => match f[figure] {
                Some(x) => println!("{v:>16}  {x:.6}"),
                None => println!("{v:>16}  (not reached)"),
            },
            Err(e) => {
                failed += 1;
                println!("{v:>16}  run failed: {e:#}")
            }
        }
    }
    println!("table           {}", csv_path.display());
    let points: Vec<(f64, f64)> = values
        .iter()
        .zip(&results)
        .filter_map(|(v, r)| r.as_ref().ok().and_then(|f| f[figure]).map(|y| (*v, y)))
        .collect();
    let plotted = plot(
        &out.path("sweep.png"),
        &args.param,
        FIGURES[figure],
        &points,
    );
    let png = out.final_path("sweep.png");
    out.commit()?;
    match plotted {
        Ok(()) => println!("plot            {}", png.display()),
        Err(e) => eprintln!("halfcar: warning: no plot: {e:#}"),
    }
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        eprintln!("halfcar: {failed} of {} runs failed", values.len());
        ExitCode::FAILURE
    })
}

/// Plot `points` (parameter value, figure) as a line with markers into `png`.
pub fn plot(png: &std::path::Path, param: &str, figure: &str, points: &[(f64, f64)]) -> Result<()> {
    crate::plots::sweep_plot(png, param, figure, points)
}

/// One row per value: the value, every figure (empty when not reached or
/// failed), and the error of a failed run.
fn write_csv(
    path: &std::path::Path,
    param: &str,
    values: &[f64],
    results: &[Result<Figures>],
) -> Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut header = vec![param.to_string()];
    header.extend(FIGURES.iter().map(|s| s.to_string()));
    header.push("error".into());
    w.write_record(&header)?;
    for (v, r) in values.iter().zip(results) {
        let mut row = vec![format!("{v:?}")];
        match r {
            Ok(f) => {
                row.extend(
                    f.iter()
                        .map(|x| x.map(|x| format!("{x:?}")).unwrap_or_default()),
                );
                row.push(String::new());
            }
            Err(e) => {
                row.extend(FIGURES.iter().map(|_| String::new()));
                row.push(format!("{e:#}"));
            }
        }
        w.write_record(&row)?;
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_and_ranges_parse() {
        assert_eq!(parse_values(Some("1, 2,3"), None).unwrap(), [1.0, 2.0, 3.0]);
        assert_eq!(
            parse_values(None, Some("1000:2000:5")).unwrap(),
            [1000.0, 1250.0, 1500.0, 1750.0, 2000.0]
        );
        assert_eq!(parse_values(None, Some("-1:1:1")).unwrap(), [-1.0]);
        let v = parse_values(None, Some("0.8:1.8:6")).unwrap();
        assert_eq!(v, [0.8, 1.0, 1.2, 1.4, 1.6, 1.8]);
        assert_eq!(format!("{}", v[2]), "1.2");
        let v = parse_values(None, Some("1e-5:3e-5:3")).unwrap();
        assert_eq!(v, [1e-5, 2e-5, 3e-5]);
        let v = parse_values(None, Some("0:1:4")).unwrap();
        assert!((v[1] - 1.0 / 3.0).abs() < 1e-11, "{v:?}");
        assert!(refuse_switch("wings")
            .unwrap_err()
            .to_string()
            .contains("--wings"));
        assert!(parse_values(None, Some("1:2")).is_err());
        assert!(parse_values(None, Some("1:2:0")).is_err());
        assert!(parse_values(Some("a"), None).is_err());
    }
}
