//! The in-process rows of the performance table (`benches/table.sh`):
//! one model evaluation, one RK4 step, one linear step, and the offline
//! `simulate` loop (CSV of every channel) per step and × real time, with
//! their ratios measured side by side in this run, and what formatting one
//! CSV row and writing its bytes cost on one thread. Figures, not
//! pass/fail.
//!
//! Prints one JSON object on stdout. `--quick`: fewer rounds and a shorter
//! offline run (to check that everything runs; the figures are rough).
//! The car and run come from `HALFCAR_PARAMS=FILE` / `HALFCAR_SCENARIO=FILE`
//! when set, else the built-in standing start.

use halfcar_core::record::{row, ROW_LEN};
use halfcar_core::{
    equilibrium, ContactLaw, Evaluation, Input, LinearPlant, Plant, Simulator, StepConfig,
};
use halfcar_sim::record::{append_csv_row, start_writeback, Recorder};
use halfcar_sim::run::plant_for;
use halfcar_sim::{Scenario, Sources};
use std::hint::black_box;
use std::io::Write;
use std::time::Instant;

#[path = "interleaved.rs"]
mod interleaved;
use interleaved::interleaved_medians;

/// What an offline run records.
#[derive(Clone, Copy)]
enum Recording<'a> {
    /// Nothing: the run loop alone (`simulate --record-every` beyond the run).
    Nothing,
    /// Every row to the bounded trace of the pictures, no CSV.
    Trace,
    /// As `halfcar simulate` does: a CSV of every channel streamed to the
    /// file, and the trace.
    CsvAndTrace(&'a std::path::Path),
}

/// Wall time [s] of the offline run of `scenario` for `duration` seconds
/// through the one run loop, recording `what`.
fn offline_run(setup: &halfcar_sim::Setup, duration: f64, what: Recording) -> f64 {
    let mut scenario: Scenario = setup.scenario.clone();
    scenario.duration = duration;
    let mut plant = plant_for(&setup.model, &scenario).expect("plant");
    let t = Instant::now();
    let mut recorder = match what {
        Recording::Nothing => None,
        Recording::Trace => Some(Recorder::new(scenario.steps(), 1).with_trace()),
        Recording::CsvAndTrace(path) => Some(
            Recorder::new(scenario.steps(), 1)
                .with_trace()
                .with_csv(path)
                .expect("CSV file"),
        ),
    };
    let mut observers: Vec<&mut dyn halfcar_sim::Observer> = Vec::new();
    if let Some(r) = recorder.as_mut() {
        observers.push(r);
    }
    halfcar_sim::run(&mut plant, &setup.model, &scenario, &mut observers).expect("run");
    if let Some(mut r) = recorder {
        r.finish().expect("CSV written");
    }
    t.elapsed().as_secs_f64()
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let setup = Sources::from_env()
        .load()
        .expect("parameter/scenario files");
    let (model, scenario) = (setup.model, setup.scenario.clone());
    let dt = scenario.step.dt;

    // The nonlinear model 2 s into the scenario (standing start: rear tire sliding).
    let start = scenario.initial_state(&model).expect("initial state");
    let mut sim = Simulator::new(
        model,
        scenario.step,
        start,
        scenario.input(&model, 0.0, &start),
    )
    .unwrap();
    while sim.time() < 2.0 {
        let input = scenario.input(&model, sim.time(), sim.state());
        sim.step(&input).unwrap();
    }
    let (state, input) = (*sim.state(), *sim.input());

    // The linear plant at the static equilibrium.
    let eq = model
        .equilibrium(&equilibrium::initial_position(), &Default::default())
        .unwrap();
    let lin = model.linearize(&eq.state).unwrap();
    let mut linear = LinearPlant::new(&lin, StepConfig::default(), eq.state, Input::default())
        .expect("linear plant");
    let linear_input = Input {
        torque: [0.0, 1.0],
        road_height: [1e-4, 0.0],
        road_rate: [0.0; 2],
    };

    // Formatting CSV rows as the writer thread does, on this thread alone:
    // 1000 rows of the run from 2 s on.
    let mut rows_sim = sim.clone();
    let rows: Vec<_> = (0..1000)
        .map(|_| {
            rows_sim.step(&input).unwrap();
            let state = rows_sim.state();
            row(&rows_sim.outputs().values(state), state, &input)
        })
        .collect();
    let mut text = Vec::with_capacity(1 << 20);
    let format_ns = interleaved_medians(
        &mut [&mut || {
            text.clear();
            for r in &rows {
                append_csv_row(&mut text, r);
            }
            black_box(&text);
        }],
        1,
        if quick { 5 } else { 51 },
    )[0] / rows.len() as f64;
    let row_bytes = text.len() as f64 / rows.len() as f64;

    let mut eval = Evaluation::default();
    let rounds = if quick { 21 } else { 201 };
    let ns = interleaved_medians(
        &mut [
            &mut || {
                let _ = black_box(sim.step(black_box(&input)));
            },
            &mut || {
                let _ = black_box(model.evaluate_into(
                    black_box(&state),
                    black_box(&input),
                    ContactLaw::Unilateral,
                    &mut eval,
                ));
            },
            &mut || {
                let _ = black_box(linear.step(black_box(&linear_input)));
            },
        ],
        1000,
        rounds,
    );
    let (rk4_ns, evaluate_ns, linear_ns) = (ns[0], ns[1], ns[2]);

    // Offline loop: the steady cost per step is the difference of a long
    // and a short run (start-up and file set-up cancel), best of `reps`.
    let dir = std::env::temp_dir().join(format!("halfcar-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    let csv = dir.join("simulate.csv");
    let (long, short, reps) = if quick {
        (4.0, 1.0, 3)
    } else {
        (scenario.duration.max(20.0), 10.0, 5)
    };
    let best = |duration: f64, what: Recording| {
        (0..reps)
            .map(|_| offline_run(&setup, duration, what))
            .fold(f64::INFINITY, f64::min)
    };
    let with_csv = Recording::CsvAndTrace(&csv);
    let (long_s, short_s) = (best(long, with_csv), best(short, with_csv));
    let csv_bytes = std::fs::metadata(&csv).map(|m| m.len()).unwrap_or(0);
    let (long_trace_s, short_trace_s) =
        (best(long, Recording::Trace), best(short, Recording::Trace));
    let (long_bare_s, short_bare_s) = (
        best(long, Recording::Nothing),
        best(short, Recording::Nothing),
    );
    // Writing the CSV's bytes to a new file as the writer does: a batch's
    // text at a time into the page cache, then its writeback started. On
    // this VM a page the guest has not touched for a while costs the host
    // a fault, so the same writes cost several times more in some runs than
    // in others; the best and the median of `reps` are given.
    let batches = ((long - short) / dt / rows.len() as f64).ceil() as usize;
    let mut write_ns: Vec<f64> = (0..reps)
        .map(|_| {
            let path = dir.join("write.csv");
            let mut file = std::fs::File::create(&path).expect("temporary file");
            let t = Instant::now();
            let mut written = 0;
            for _ in 0..batches {
                file.write_all(&text).expect("write");
                written += text.len() as u64;
                start_writeback(&file, written);
            }
            let ns = t.elapsed().as_secs_f64() * 1e9 / (batches * rows.len()) as f64;
            drop(file);
            let _ = std::fs::remove_file(&path);
            ns
        })
        .collect();
    write_ns.sort_by(f64::total_cmp);
    let (write_best_ns, write_median_ns) = (write_ns[0], write_ns[write_ns.len() / 2]);
    let _ = std::fs::remove_dir_all(&dir);
    let per_step = |l: f64, s: f64| (l - s) * 1e9 / ((long - short) / dt);
    let offline_ns = per_step(long_s, short_s);
    let offline_trace_ns = per_step(long_trace_s, short_trace_s);
    let offline_bare_ns = per_step(long_bare_s, short_bare_s);
    // With a CSV of every step, each step costs the loop and its row
    // (`offline_trace_ns`) on the run's thread, a row's formatting on the
    // writer and its helper, and the writing of its bytes on the writer:
    // on `cores` cores no schedule does better than the total spread over
    // all of them, nor than the run's thread (the best write is taken).
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    let bound_ns = ((offline_trace_ns + format_ns + write_best_ns) / cores)
        .max(offline_trace_ns)
        .max((format_ns + write_best_ns) / cores.min(2.0));

    let json = serde_json::json!({
        "quick": quick,
        "dt_s": dt,
        "rounds": rounds,
        "rk4_step_ns": rk4_ns,
        "evaluate_ns": evaluate_ns,
        "rk4_per_evaluate": rk4_ns / evaluate_ns,
        "linear_step_ns": linear_ns,
        "linear_kernel": linear.kernel().name(),
        "offline_duration_s": long,
        "offline_short_s": short,
        "offline_wall_s": long_s,
        "offline_real_time_factor": long / long_s,
        "offline_step_ns": offline_ns,
        "offline_per_rk4": offline_ns / rk4_ns,
        "offline_no_csv_step_ns": offline_trace_ns,
        "offline_no_csv_real_time_factor": long / long_trace_s,
        "offline_bare_step_ns": offline_bare_ns,
        "offline_bare_per_rk4": offline_bare_ns / rk4_ns,
        "cores": cores,
        "offline_csv_bound_step_ns": bound_ns,
        "offline_csv_bound_real_time_factor": dt * 1e9 / bound_ns,
        "csv_bytes_short_run": csv_bytes,
        "csv_row_format_ns": format_ns,
        "csv_row_write_best_ns": write_best_ns,
        "csv_row_write_median_ns": write_median_ns,
        "csv_row_bytes": row_bytes,
        "csv_numbers_per_row": ROW_LEN,
    });
    println!("{json}");
}
