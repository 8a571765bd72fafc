//! `halfcar modes`: undamped modes (`K φ = ω² M φ`, mass-normalised shapes)
//! and damped modes (eigenvalues of `A`) at the static equilibrium, each
//! labelled by the coordinates that carry most of its kinetic energy.

use super::common::linear_model;
use super::common::{ensure_dir, print_json, AtomicCsv, ModelArgs};
use anyhow::{anyhow, Result};
use halfcar_core::coords::COORD_NAMES;
use halfcar_core::modal::{self, DampedKind, COORD_LABELS};
use halfcar_core::NQ;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Output folder for modes.csv, damped.csv and the mode-shape pictures.
    #[arg(long, default_value = "out/modes")]
    pub out: PathBuf,
}

/// "body heave + body pitch": coordinates with at least 15 % of the kinetic
/// energy (at least the largest one).
pub fn label(fraction: &[f64; NQ]) -> String {
    if fraction.iter().any(|f| !f.is_finite()) {
        return "?".into();
    }
    let top = modal::dominant(fraction);
    let parts: Vec<&str> = top
        .iter()
        .enumerate()
        .filter(|(k, (_, f))| *k == 0 || *f >= 0.15)
        .map(|(_, (i, _))| COORD_LABELS[*i])
        .collect();
    parts.join(" + ")
}

fn kind_name(kind: DampedKind) -> &'static str {
    match kind {
        DampedKind::Oscillatory => "oscillatory",
        DampedKind::Real => "real (overdamped)",
        DampedKind::Rigid => "rigid (rolling)",
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    let model = args.model.load()?.model;
    let lin = linear_model(&model)?;
    let modes = modal::analyse(&lin).map_err(|e| anyhow!("modal analysis failed: {e}"))?;
    let labels: Vec<String> = modes
        .undamped
        .iter()
        .map(|m| {
            if m.rigid {
                "rolling (rigid)".into()
            } else {
                label(&m.energy_fraction)
            }
        })
        .collect();
    let damped_labels: Vec<String> = modes
        .damped
        .iter()
        .map(|m| {
            if m.kind == DampedKind::Rigid {
                "rolling (rigid)".into()
            } else {
                label(&m.energy_fraction)
            }
        })
        .collect();

    {
        let dir = &args.out;
        ensure_dir(dir)?;
        let path = dir.join("modes.csv");
        let mut w = AtomicCsv::create(&path)?;
        let mut header = vec![
            "mode".to_string(),
            "frequency [Hz]".into(),
            "omega_squared [1/s^2]".into(),
            "rigid".into(),
            "label".into(),
        ];
        header.extend(COORD_NAMES.iter().map(|n| format!("shape.{n}")));
        header.extend(COORD_NAMES.iter().map(|n| format!("energy.{n}")));
        w.write_record(&header)?;
        for (k, m) in modes.undamped.iter().enumerate() {
            let mut rec = vec![
                k.to_string(),
                m.frequency_hz.to_string(),
                m.omega_squared.to_string(),
                m.rigid.to_string(),
                labels[k].clone(),
            ];
            rec.extend(m.shape.iter().map(|v| format!("{v:e}")));
            rec.extend(m.energy_fraction.iter().map(|v| format!("{v:.6}")));
            w.write_record(&rec)?;
        }
        w.finish()?;
        let path = dir.join("damped.csv");
        let mut w = AtomicCsv::create(&path)?;
        let mut header = vec![
            "mode".to_string(),
            "kind".into(),
            "frequency [Hz]".into(),
            "natural_frequency [Hz]".into(),
            "damping_ratio [1]".into(),
            "re [1/s]".into(),
            "im [1/s]".into(),
            "label".into(),
        ];
        header.extend(COORD_NAMES.iter().map(|n| format!("energy.{n}")));
        w.write_record(&header)?;
        for (k, m) in modes.damped.iter().enumerate() {
            let mut rec = vec![
                k.to_string(),
                kind_name(m.kind).into(),
                m.frequency_hz.to_string(),
                m.natural_frequency_hz.to_string(),
                m.damping_ratio.to_string(),
                m.eigenvalue.re.to_string(),
                m.eigenvalue.im.to_string(),
                damped_labels[k].clone(),
            ];
            rec.extend(m.energy_fraction.iter().map(|v| format!("{v:.6}")));
            w.write_record(&rec)?;
        }
        w.finish()?;
        // One picture per undamped mode: the point that moves most moves 5 cm.
        for (k, m) in modes.undamped.iter().enumerate() {
            crate::plots::mode_shape(
                &model,
                &lin.point.q,
                &m.shape,
                0.05,
                &format!("Mode {k}: {:.2} Hz, {}", m.frequency_hz, labels[k]),
                &dir.join(format!("mode_{k:02}.png")),
            )?;
        }
    }

    if args.json {
        print_json(&json!({
            "coordinates": COORD_NAMES,
            "frequencies_hz": modes.undamped.iter().map(|m| m.frequency_hz).collect::<Vec<_>>(),
            "mode_shapes": modes.undamped.iter().map(|m| m.shape.to_vec()).collect::<Vec<_>>(),
            "labels": labels,
            "undamped": modes.undamped.iter().zip(&labels).map(|(m, l)| json!({
                "frequency_hz": m.frequency_hz,
                "omega_squared": m.omega_squared,
                "rigid": m.rigid,
                "label": l,
                "shape": m.shape,
                "energy_fraction": m.energy_fraction,
            })).collect::<Vec<_>>(),
            "damped": modes.damped.iter().zip(&damped_labels).map(|(m, l)| json!({
                "kind": kind_name(m.kind),
                "frequency_hz": m.frequency_hz,
                "natural_frequency_hz": m.natural_frequency_hz,
                "damping_ratio": m.damping_ratio,
                "eigenvalue": [m.eigenvalue.re, m.eigenvalue.im],
                "label": l,
                "energy_fraction": m.energy_fraction,
            })).collect::<Vec<_>>(),
        }))?;
    } else {
        println!("undamped modes (K phi = w^2 M phi, all 11 coordinates):");
        println!("  {:>2}  {:>10}  label", "#", "f [Hz]");
        for (k, m) in modes.undamped.iter().enumerate() {
            println!("  {k:>2}  {:>10.4}  {}", m.frequency_hz, labels[k]);
        }
        println!("damped modes (eigenvalues of A):");
        println!(
            "  {:>2}  {:>10}  {:>10}  {:>7}  label",
            "#", "f_d [Hz]", "f_n [Hz]", "zeta"
        );
        for (k, m) in modes.damped.iter().enumerate() {
            println!(
                "  {k:>2}  {:>10.4}  {:>10.4}  {:>7.4}  {}",
                m.frequency_hz, m.natural_frequency_hz, m.damping_ratio, damped_labels[k]
            );
        }
        {
            let dir = &args.out;
            println!("tables in {}", dir.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
