//! `halfcar simulate`: the scenario run offline as fast as possible, with a
//! CSV of every channel and a summary (time to 80 km/h, final speed, …).

use super::common::{build_plant, ensure_dir, print_json, ModelArgs, PlantKind};
use crate::scenario::Scenario;
use crate::trace::Trace;
use anyhow::{bail, Result};
use halfcar_core::{Model, Plant};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// 80 km/h in m/s.
pub const SPEED_80_KMH: f64 = 80.0 / 3.6;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Simulated duration [s] (default: the scenario's).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Model step [s] (default: the scenario's, 0.001 built in).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Integrator: rk4, semi-implicit-euler, linearly-implicit-euler (default: the scenario's).
    #[arg(long)]
    pub integrator: Option<String>,
    /// Integrator substeps per step (default: the scenario's).
    #[arg(long)]
    pub substeps: Option<u32>,
    /// Output folder for the CSV time series (and pictures).
    #[arg(long, default_value = "out/simulate")]
    pub out: PathBuf,
    /// Record every N-th step in the CSV (1 = all).
    #[arg(long, default_value_t = 1)]
    pub record_every: u64,
    /// Print a JSON summary instead of text.
    #[arg(long)]
    pub json: bool,
    /// Do not draw the pictures (time series PNG/SVG, car at start and end).
    #[arg(long)]
    pub no_plots: bool,
    /// Run the model linearized at the static equilibrium instead (exact ZOH steps).
    #[arg(long)]
    pub linear: bool,
}

/// What a run produced.
pub struct RunResult {
    pub trace: Trace,
    /// First upward crossing of 80 km/h, interpolated within the step [s].
    pub time_to_80kmh: Option<f64>,
    pub final_speed: f64,
    pub steps: u64,
    pub wall_time: f64,
}

impl Args {
    /// The scenario these options select: `--scenario` (or the built-in
    /// one) with `--duration`, `--dt`, `--integrator`, `--substeps` overriding it.
    pub fn scenario(&self) -> Result<Scenario> {
        let mut s = self.model.scenario()?;
        if let Some(d) = self.duration {
            if !(d.is_finite() && d > 0.0) {
                bail!("--duration must be a positive number of seconds");
            }
            s.duration = d;
        }
        if let Some(dt) = self.dt {
            s.step.dt = dt;
        }
        if let Some(n) = self.substeps {
            s.step.substeps = n;
        }
        if let Some(name) = &self.integrator {
            s.step.integrator =
                crate::scenario::file::integrator_from_name(name).map_err(anyhow::Error::msg)?;
        }
        s.step.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
        if self.record_every == 0 {
            bail!("--record-every must be at least 1");
        }
        Ok(s)
    }
}

/// Drive `plant` through `scenario`, recording every `record_every`-th step.
pub fn run_plant(
    plant: &mut dyn Plant,
    model: &Model,
    scenario: &Scenario,
    record_every: u64,
) -> Result<RunResult> {
    let mut trace = Trace::new();
    let steps = scenario.steps();
    let start = Instant::now();
    let progress = crate::progress::bar(steps, &scenario.name);
    let mut time_to_80kmh = None;
    let mut input = scenario.input(model, plant.time(), plant.state());
    trace.push(plant.outputs(), plant.state(), &input);
    for i in 1..=steps {
        input = scenario.input(model, plant.time(), plant.state());
        let (t0, v0) = (plant.time(), plant.outputs().speed);
        plant
            .step(&input)
            .map_err(|e| anyhow::anyhow!("at t = {t0:.6} s: {e}"))?;
        let (t1, v1) = (plant.time(), plant.outputs().speed);
        if time_to_80kmh.is_none() && v0 < SPEED_80_KMH && v1 >= SPEED_80_KMH {
            time_to_80kmh = Some(t0 + (SPEED_80_KMH - v0) / (v1 - v0) * (t1 - t0));
        }
        if i % record_every == 0 || i == steps {
            trace.push(plant.outputs(), plant.state(), &input);
        }
        if i % 4096 == 0 {
            progress.set_position(i);
        }
    }
    progress.finish_and_clear();
    Ok(RunResult {
        trace,
        time_to_80kmh,
        final_speed: plant.outputs().speed,
        steps,
        wall_time: start.elapsed().as_secs_f64(),
    })
}

/// Speed at which drive torque `t_r` [N·m] on the rear axle is used up by
/// bearing friction on both wheels and aerodynamic drag, rolling without
/// slip: `T = 2 c_b (v/r0)³ + (c_d + wing drag) v² r0` [m/s].
pub fn terminal_speed(model: &Model, t_r: f64) -> f64 {
    let p = model.params();
    let c_drag = p.c_d + if p.wings { p.c_d_f + p.c_d_r } else { 0.0 };
    let residual = |v: f64| 2.0 * p.c_b * (v / p.r0).powi(3) + c_drag * v * v * p.r0 - t_r;
    let (mut lo, mut hi) = (0.0, 1000.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if residual(mid) > 0.0 {
            hi = mid
        } else {
            lo = mid
        }
    }
    0.5 * (lo + hi)
}

pub fn run(args: Args) -> Result<ExitCode> {
    let scenario = args.scenario()?;
    let params = args.model.params()?;
    let model = Model::new(params).map_err(|e| anyhow::anyhow!("invalid parameters: {e}"))?;
    let initial = scenario.initial_state(&model)?;
    let input0 = scenario.input(&model, 0.0, &initial);
    // --linear overrides the scenario's `model`.
    let kind = if args.linear {
        PlantKind::Linear
    } else {
        scenario.model
    };
    let mut plant = build_plant(kind, &model, &scenario, initial, input0)?;
    let result = run_plant(plant.as_mut(), &model, &scenario, args.record_every)?;
    ensure_dir(&args.out)?;
    let csv = args.out.join("simulate.csv");
    result.trace.write_csv(&csv)?;
    let plot_start = Instant::now();
    let pictures = if args.no_plots {
        Vec::new()
    } else {
        let road = |x: f64| scenario.road.height_and_slope(x).0;
        let wings = if scenario.wings {
            "wings on"
        } else {
            "wings off"
        };
        let note = match kind {
            PlantKind::Linear => format!("linear model, {wings}"),
            _ => wings.to_string(),
        };
        crate::plots::run_pictures(
            &model,
            &result.trace,
            &initial.q,
            &plant.state().q,
            &road,
            &args.out,
            &note,
        )?
    };
    let plot_time = plot_start.elapsed().as_secs_f64();
    let t_r = scenario.drive.torque(scenario.duration)[1];
    let terminal = terminal_speed(&model, t_r);
    let summary = json!({
        "scenario": scenario.name,
        "wings": scenario.wings,
        "integrator": scenario.step.integrator.name(),
        "plant": if kind == PlantKind::Linear { "linear" } else { "nonlinear" },
        "dt_s": scenario.step.dt,
        "duration_s": scenario.duration,
        "steps": result.steps,
        "time_to_80kmh_s": result.time_to_80kmh,
        "final_speed_mps": result.final_speed,
        "final_speed_kmh": result.final_speed * 3.6,
        "terminal_speed_mps": terminal,
        "wall_time_s": result.wall_time,
        "real_time_factor": scenario.duration / result.wall_time.max(1e-12),
        "csv": csv,
        "pictures": pictures,
        "plot_time_s": plot_time,
    });
    if args.json {
        print_json(&summary)?;
    } else {
        println!(
            "scenario        {} (wings {})",
            scenario.name,
            if scenario.wings { "on" } else { "off" }
        );
        println!(
            "integrator      {} at dt = {} s, {} steps",
            if kind == PlantKind::Linear {
                "linear model, exact zero-order hold"
            } else {
                scenario.step.integrator.name()
            },
            scenario.step.dt,
            result.steps
        );
        match result.time_to_80kmh {
            Some(t) => println!("0-80 km/h       {t:.3} s"),
            None => println!("0-80 km/h       not reached in {} s", scenario.duration),
        }
        println!(
            "final speed     {:.3} m/s ({:.1} km/h)",
            result.final_speed,
            result.final_speed * 3.6
        );
        println!(
            "terminal speed  {:.3} m/s (drive = bearings + drag)",
            terminal
        );
        println!(
            "wall time       {:.3} s ({:.0}x real time)",
            result.wall_time,
            scenario.duration / result.wall_time.max(1e-12)
        );
        println!("time series     {}", csv.display());
        if !pictures.is_empty() {
            println!(
                "pictures        {} files in {} ({plot_time:.2} s)",
                pictures.len(),
                args.out.display()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
