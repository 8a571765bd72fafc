//! `halfcar simulate`: the scenario run offline as fast as possible, with a
//! CSV of every channel and a summary (time to 80 km/h, final speed, …).

use super::common::{print_json, ModelArgs, StepArgs};
use crate::progress::Progress;
use anyhow::Result;
use halfcar_core::{Plant, PlantKind};
use halfcar_hil::recording::STATE_FLAGS;
use halfcar_sim::output::Staged;
use halfcar_sim::record::Recorder;
use halfcar_sim::recording::run_metadata;
use halfcar_sim::run::{plant_for, terminal_speed, Crossing, SPEED_80_KMH};
use halfcar_sim::scenario::Overrides;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub step: StepArgs,
    /// Simulated duration [s] (default: the scenario's).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Output folder for the CSV time series (and pictures). Files appear
    /// when the run is complete; the previous run's files there are removed
    /// when a run starts.
    #[arg(long, default_value = "out/simulate")]
    pub out: PathBuf,
    /// Record every N-th step in the CSV (1 = all).
    #[arg(long, default_value_t = 1)]
    pub record_every: u64,
    /// Also record the same rows to this MCAP file, with the run's metadata
    /// (docs/recording.md).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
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

pub fn run(args: Args) -> Result<ExitCode> {
    if args.record_every == 0 {
        anyhow::bail!("--record-every must be at least 1");
    }
    let mut setup = args.model.load()?;
    let overrides = Overrides {
        duration: args.duration,
        // --linear overrides the scenario's `model`.
        model: args.linear.then_some(PlantKind::Linear),
        ..args.step.overrides()
    };
    setup.scenario.apply(&overrides)?;
    let (scenario, model) = (&setup.scenario, &setup.model);
    let mut plant = plant_for(model, scenario)?;
    let initial = *plant.state();
    let kind = plant.kind();
    if kind == PlantKind::Linear {
        eprintln!(
            "halfcar: note: the linear model holds for small motions about the static \
             equilibrium at rest; a run that goes far from it (a standing start) leaves \
             its validity, and a step beyond the state bounds is refused{}",
            if scenario.wings {
                "; the wings make no force at rest, so they do not change it"
            } else {
                ""
            }
        );
    }

    let out = Staged::begin(&args.out)?;
    let csv_name = "simulate.csv";
    let steps = scenario.steps();
    let mut recorder = Recorder::new(steps, args.record_every).with_csv(&out.path(csv_name))?;
    if let Some(path) = &args.record {
        let meta = run_metadata("simulate", &setup, &args.model.sources(), &[])?;
        recorder = recorder.with_mcap(path, &meta, &STATE_FLAGS)?;
    }
    if !args.no_plots {
        // Only the pictures read the trace.
        recorder = recorder.with_trace();
    }
    let mut crossing = Crossing::new(SPEED_80_KMH);
    let mut progress = Progress::new(steps, &scenario.name);
    // The run's wall time ends when its files are written (the writer
    // threads may be batches behind the loop), not when the loop ends.
    let started = Instant::now();
    let stats = halfcar_sim::run(
        &mut plant,
        model,
        scenario,
        &mut [&mut recorder, &mut crossing, &mut progress],
    )?;
    progress.finish();
    let recording = recorder.finish()?.mcap;
    let wall_time = started.elapsed().as_secs_f64();
    let final_speed = plant.outputs().speed;
    let events = plant.events();

    let plot_start = Instant::now();
    if let Some(trace) = &recorder.trace {
        let road = |x: f64| scenario.road.height_and_slope(x).0;
        let note = match (kind, scenario.wings) {
            (PlantKind::Linear, true) => "linear model, wings on",
            (PlantKind::Linear, false) => "linear model, wings off",
            (_, true) => "wings on",
            (_, false) => "wings off",
        };
        crate::plots::run_pictures(
            model,
            trace,
            &initial.q,
            &plant.state().q,
            &road,
            out.staging_dir(),
            note,
        )?;
    }
    let plot_time = plot_start.elapsed().as_secs_f64();
    let csv = out.final_path(csv_name);
    let files = out.commit()?;
    let pictures: Vec<&PathBuf> = files.iter().filter(|f| **f != csv).collect();
    let t_r = scenario.drive.torque(scenario.duration)[1];
    // Drag and bearing friction vanish in the linear model at rest.
    let terminal = (kind == PlantKind::Nonlinear).then(|| terminal_speed(model, t_r));
    let real_time_factor = scenario.duration / wall_time.max(1e-12);
    let summary = json!({
        "scenario": scenario.name,
        "wings": scenario.wings,
        "integrator": scenario.step.integrator.name(),
        "plant": kind.name(),
        "dt_s": scenario.step.dt,
        "duration_s": scenario.duration,
        "steps": stats.steps,
        "time_to_80kmh_s": crossing.time,
        "final_speed_mps": final_speed,
        "final_speed_kmh": final_speed * 3.6,
        "terminal_speed_mps": terminal,
        "wall_time_s": wall_time,
        "real_time_factor": real_time_factor,
        "csv": csv,
        "pictures": pictures,
        "plot_time_s": plot_time,
        "events": events.names().collect::<Vec<_>>(),
        "overturned_at_s": events.overturned_at,
        "airborne_at_s": events.airborne_at,
        "recording": recording.as_ref().map(|w| json!({
            "file": w.path, "states": w.states, "chunks": w.chunks, "bytes": w.bytes,
        })),
    });
    if args.json {
        print_json(&summary)?;
        return Ok(ExitCode::SUCCESS);
    }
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
        stats.steps
    );
    match crossing.time {
        Some(t) => println!("0-80 km/h       {t:.3} s"),
        None => println!("0-80 km/h       not reached in {} s", scenario.duration),
    }
    println!(
        "final speed     {:.3} m/s ({:.1} km/h)",
        final_speed,
        final_speed * 3.6
    );
    match terminal {
        Some(v) => println!("terminal speed  {v:.3} m/s (drive = bearings + drag)"),
        None => println!("terminal speed  not defined for the linear model (no drag at rest)"),
    }
    println!(
        "wall time       {wall_time:.3} s ({real_time_factor:.0}x real time; the run and its files, \
         without the pictures)"
    );
    if let Some(t) = events.overturned_at {
        println!("WARNING         the car overturned (frame beyond ±90°) at t = {t:.3} s");
    }
    if let Some(t) = events.airborne_at {
        println!("WARNING         both tires off the road for 0.5 s at t = {t:.3} s");
    }
    println!("time series     {}", csv.display());
    if let Some(w) = &recording {
        println!(
            "recording       {} ({} samples, {} bytes)",
            w.path.display(),
            w.states,
            w.bytes
        );
    }
    if !pictures.is_empty() {
        println!(
            "pictures        {} files in {} ({plot_time:.2} s)",
            pictures.len(),
            args.out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
