//! `halfcar sweep`: the scenario run once per value of one parameter, the
//! runs spread over the cores, with one summary table (`sweep.csv`, every
//! figure of merit per value) and a plot of the chosen figure against the
//! parameter (`sweep.png`).

use super::common::{build_plant, ensure_dir, parse_number, ModelArgs};
use super::simulate::SPEED_80_KMH;
use crate::paramfile::unknown_reason;
use crate::scenario::Scenario;
use anyhow::{anyhow, bail, Context, Result};
use halfcar_core::{Model, Params, Plant};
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
    #[arg(long)]
    pub duration: Option<f64>,
    /// Runs at once (default: every available core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output folder for sweep.csv and sweep.png.
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
}

/// The figures of merit of one run, in `FIGURES` order.
pub type Figures = [Option<f64>; FIGURES.len()];

/// Names of the figures of merit (units in the name).
pub const FIGURES: [&str; 9] = [
    "time_to_80kmh_s",
    "final_speed_mps",
    "max_speed_mps",
    "distance_m",
    "max_pitch_deg",
    "min_pitch_deg",
    "min_normal_force_front_n",
    "min_normal_force_rear_n",
    "max_normal_force_rear_n",
];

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
    Ok((0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect())
}

/// Run `scenario` with `model` to its end and measure every figure of merit.
/// Steps are counted on `progress`.
pub fn run_one(model: &Model, scenario: &Scenario, progress: &ProgressBar) -> Result<Figures> {
    let initial = scenario.initial_state(model)?;
    let input0 = scenario.input(model, 0.0, &initial);
    let mut plant = build_plant(scenario.model, model, scenario, initial, input0)?;
    let steps = scenario.steps();
    let mut time_to_80 = None;
    let mut max_speed = f64::NEG_INFINITY;
    let mut pitch = [f64::INFINITY, f64::NEG_INFINITY];
    let mut min_fn = [f64::INFINITY; 2];
    let mut max_fn_r = f64::NEG_INFINITY;
    let mut observe = |plant: &dyn Plant| {
        let o = plant.outputs();
        max_speed = max_speed.max(o.speed);
        let theta = plant.state().q[0];
        pitch = [pitch[0].min(theta), pitch[1].max(theta)];
        min_fn = [0, 1].map(|k| min_fn[k].min(o.normal_force[k]));
        max_fn_r = max_fn_r.max(o.normal_force[1]);
    };
    observe(plant.as_ref());
    for i in 1..=steps {
        let input = scenario.input(model, plant.time(), plant.state());
        let (t0, v0) = (plant.time(), plant.outputs().speed);
        plant
            .step(&input)
            .map_err(|e| anyhow!("at t = {t0:.6} s: {e}"))?;
        let (t1, v1) = (plant.time(), plant.outputs().speed);
        if time_to_80.is_none() && v0 < SPEED_80_KMH && v1 >= SPEED_80_KMH {
            time_to_80 = Some(t0 + (SPEED_80_KMH - v0) / (v1 - v0) * (t1 - t0));
        }
        observe(plant.as_ref());
        if i % 4096 == 0 {
            progress.inc(4096);
        }
    }
    progress.inc(steps % 4096);
    let deg = 180.0 / std::f64::consts::PI;
    Ok([
        time_to_80,
        Some(plant.outputs().speed),
        Some(max_speed),
        Some(plant.state().q[1] - initial.q[1]),
        Some(pitch[1] * deg),
        Some(pitch[0] * deg),
        Some(min_fn[0]),
        Some(min_fn[1]),
        Some(max_fn_r),
    ])
}

/// The base parameters with `name` set to `value`, validated.
fn with_value(base: &Params, name: &str, value: f64) -> Result<Params> {
    let mut p = *base;
    p.set(name, value)
        .map_err(|_| anyhow!("--param `{name}`: {}", unknown_reason(name)))?;
    p.validate()
        .map_err(|e| anyhow!("--param {name} = {value}: `{}` {}", e.field, e.reason))?;
    Ok(p)
}

pub fn run(args: Args) -> Result<ExitCode> {
    let (mut scenario, base) = args.model.resolve()?;
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration must be a positive number of seconds");
        }
        scenario.duration = d;
    }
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

    ensure_dir(&args.out)?;
    let csv_path = args.out.join("sweep.csv");
    write_csv(&csv_path, &args.param, &values, &results)?;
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
    let png = args.out.join("sweep.png");
    match plot(&png, &args.param, FIGURES[figure], &points) {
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
        assert!(parse_values(None, Some("1:2")).is_err());
        assert!(parse_values(None, Some("1:2:0")).is_err());
        assert!(parse_values(Some("a"), None).is_err());
    }
}
