//! `halfcar equilibrium`: static equilibrium, stiffness eigenvalues, verdict.

use super::common::{ensure_dir, parse_list, print_json, ModelArgs};
use anyhow::Result;
use halfcar_core::coords::{COORD_NAMES, COORD_UNITS};
use halfcar_core::{equilibrium, EquilibriumOptions, Stability, NQ};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Initial guess q0,...,q10 in docs/model.md order [rad, m] (pi, pi/2, 2*pi accepted).
    /// Default: the initial position of docs/model.md.
    #[arg(long, allow_hyphen_values = true)]
    pub initial: Option<String>,
    /// Newton iterations at most.
    #[arg(long, default_value_t = 200)]
    pub max_iterations: u32,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Output folder for the picture of the car in the equilibrium pose (`equilibrium.png`).
    #[arg(long, default_value = "out/equilibrium")]
    pub out: PathBuf,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let model = args.model.load()?.model;
    let q0: [f64; NQ] = match &args.initial {
        Some(text) => parse_list(text, "--initial")?,
        None => equilibrium::initial_position(),
    };
    let options = EquilibriumOptions {
        max_iterations: args.max_iterations,
        ..Default::default()
    };
    match model.equilibrium(&q0, &options) {
        Ok(eq) => {
            let k = model.stiffness(&eq.state);
            let stability = Stability::of(&k);
            let eig: Vec<f64> = stability
                .map(|s| s.eigenvalues.to_vec())
                .unwrap_or_default();
            let stable = stability.is_some_and(|s| s.stable);
            let picture = match Some(&args.out) {
                Some(dir) => {
                    ensure_dir(dir)?;
                    let path = dir.join("equilibrium.png");
                    let wings = if model.params().wings {
                        "wings on"
                    } else {
                        "wings off"
                    };
                    let title = format!("Static equilibrium ({wings})");
                    crate::plots::car_pose(&model, &eq.state.q, &title, &path)?;
                    Some(path)
                }
                None => None,
            };
            if args.json {
                print_json(&json!({
                    "converged": true,
                    "q": eq.state.q,
                    "s": eq.state.s,
                    "coordinates": COORD_NAMES,
                    "units": COORD_UNITS,
                    "normal_forces": eq.normal_forces,
                    "stiffness_eigenvalues": eig,
                    "rolling_eigenvalue_index": stability.map(|s| s.rolling_index),
                    "stiffness_asymmetry": stability.map(|s| s.asymmetry),
                    "stable": stable,
                    "iterations": eq.iterations,
                    "residual": eq.residual,
                    "picture": picture,
                }))?;
            } else {
                println!("static equilibrium after {} Newton iterations (largest residual {:.2e} N or N*m)", eq.iterations, eq.residual);
                for i in 0..NQ {
                    println!(
                        "  {:>9} = {:>14.9} {}",
                        COORD_NAMES[i], eq.state.q[i], COORD_UNITS[i]
                    );
                }
                println!(
                    "tire normal forces: front {:.2} N, rear {:.2} N (total {:.2} N)",
                    eq.normal_forces[0],
                    eq.normal_forces[1],
                    eq.normal_forces[0] + eq.normal_forces[1]
                );
                println!("stiffness eigenvalues (mixed N/m and N*m/rad: only signs are physical):");
                for (i, v) in eig.iter().enumerate() {
                    let tag = if stability.is_some_and(|s| s.rolling_index == i) {
                        "  <- rolling direction"
                    } else {
                        ""
                    };
                    println!("  {v:>16.6e}{tag}");
                }
                println!("verdict: {}", if stable { "STABLE" } else { "UNSTABLE" });
                if let Some(path) = &picture {
                    println!("picture: {}", path.display());
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            if args.json {
                print_json(&json!({ "converged": false, "error": e.to_string(), "initial": q0 }))?;
            }
            eprintln!("halfcar: equilibrium not found: {e}");
            Ok(ExitCode::FAILURE)
        }
    }
}
