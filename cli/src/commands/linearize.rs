//! `halfcar linearize`: the linearized model at the static equilibrium —
//! `M, D, K, B_q`, the first-order `A, B`, outputs `C, D_y` and the exact
//! zero-order-hold `A_d, B_d` — as one CSV per matrix or as JSON.

use super::common::{ensure_dir, linear_model, print_json, AtomicCsv, ModelArgs};
use anyhow::{anyhow, Result};
use halfcar_core::coords::{COORD_NAMES, INPUT_NAMES};
use halfcar_core::linear::{zero_order_hold, CHANNELS, NX};
use halfcar_core::NQ;
use nalgebra::{Dim, Matrix, RawStorage};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Step for the discrete matrices A_d, B_d [s].
    #[arg(long, default_value_t = 1e-3)]
    pub dt: f64,
    /// Print every matrix as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Folder for one CSV per matrix (default out/linearize unless --json).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Names of the linear states `x = (δq, δq̇)`.
pub fn state_names() -> Vec<String> {
    let mut v: Vec<String> = COORD_NAMES.iter().map(|n| format!("dq.{n}")).collect();
    v.extend(COORD_NAMES.iter().map(|n| format!("dqd.{n}")));
    v
}

/// One matrix file: stem, rows, row names, column names, meaning.
type MatrixFile<'a> = (
    &'a str,
    Vec<Vec<f64>>,
    &'a Vec<String>,
    &'a Vec<String>,
    &'a str,
);

fn rows<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(m: &Matrix<f64, R, C, S>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn write_matrix(
    path: &Path,
    rows: &[Vec<f64>],
    row_names: &[String],
    col_names: &[String],
) -> Result<()> {
    let mut w = AtomicCsv::create(path)?;
    let mut header = vec![String::from("row")];
    header.extend(col_names.iter().cloned());
    w.write_record(&header)?;
    for (name, row) in row_names.iter().zip(rows) {
        let mut rec = vec![name.clone()];
        rec.extend(row.iter().map(|v| format!("{v:e}")));
        w.write_record(&rec)?;
    }
    w.finish()?;
    Ok(())
}

pub fn run(args: Args) -> Result<ExitCode> {
    let model = args.model.load()?.model;
    let lin = linear_model(&model)?;
    if !(args.dt.is_finite() && args.dt > 0.0 && args.dt <= 1.0) {
        anyhow::bail!("--dt must be > 0 and <= 1 s");
    }
    let (ad, bd) = zero_order_hold(&lin.a, &lin.b, args.dt).map_err(|e| anyhow!("{e}"))?;
    let coords: Vec<String> = COORD_NAMES.iter().map(|s| s.to_string()).collect();
    let inputs: Vec<String> = INPUT_NAMES.iter().map(|s| s.to_string()).collect();
    let outputs: Vec<String> = CHANNELS.iter().map(|c| c.name.to_string()).collect();
    let states = state_names();
    let matrices: Vec<MatrixFile> = vec![
        ("M", rows(&lin.mass), &coords, &coords, "mass matrix"),
        (
            "D",
            rows(&lin.damping),
            &coords,
            &coords,
            "damping -d(Q-b)/dqd",
        ),
        (
            "K",
            rows(&lin.stiffness),
            &coords,
            &coords,
            "stiffness -d(Q-b)/dq",
        ),
        (
            "Bq",
            rows(&lin.input),
            &coords,
            &inputs,
            "second-order input dQ/du",
        ),
        ("A", rows(&lin.a), &states, &states, "first-order system"),
        ("B", rows(&lin.b), &states, &inputs, "first-order input"),
        ("C", rows(&lin.c), &outputs, &states, "output"),
        ("Dy", rows(&lin.d), &outputs, &inputs, "feedthrough"),
        (
            "Ad",
            rows(&ad),
            &states,
            &states,
            "zero-order hold A_d = exp(A dt)",
        ),
        ("Bd", rows(&bd), &states, &inputs, "zero-order hold B_d"),
    ];
    let out = match (&args.out, args.json) {
        (Some(dir), _) => Some(dir.clone()),
        (None, false) => Some(PathBuf::from("out/linearize")),
        (None, true) => None,
    };
    if let Some(dir) = &out {
        ensure_dir(dir)?;
        for (stem, m, r, c, _) in &matrices {
            write_matrix(&dir.join(format!("{stem}.csv")), m, r, c)?;
        }
    }
    if args.json {
        let mut v = json!({
            "equilibrium": { "q": lin.point.q, "s": lin.point.s },
            "dt_s": args.dt,
            "coordinates": coords,
            "states": states,
            "inputs": inputs,
            "outputs": outputs,
            "output_units": CHANNELS.iter().map(|c| c.unit).collect::<Vec<_>>(),
            "outputs_at_equilibrium": lin.y0,
        });
        for (stem, m, _, _, _) in &matrices {
            v[*stem] = json!(m);
        }
        print_json(&v)?;
    } else {
        println!("linearized at the static equilibrium: {NX} states (dq, dqd over {NQ} coordinates), {} inputs, {} outputs", inputs.len(), outputs.len());
        for (stem, m, _, _, what) in &matrices {
            println!("  {stem:>3}  {}x{}  {what}", m.len(), m[0].len());
        }
        if let Some(dir) = &out {
            println!("CSV files in {}", dir.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
