//! `halfcar frf`: harmonic response `H(jω) = C (jωI − A)⁻¹ B + D_y` of the
//! linearized model on a logarithmic frequency grid, magnitude and phase,
//! written as CSV (and Bode plots).

use super::common::linear_model;
use super::common::{ensure_dir, print_json, AtomicCsv, ModelArgs};
use anyhow::{anyhow, bail, Result};
use halfcar_core::frf::{self, Excitation};
use halfcar_core::linear::{channel_index, CHANNELS};
use std::path::PathBuf;
use std::process::ExitCode;

/// Outputs shown when `--output` is not given.
pub const DEFAULT_OUTPUTS: &str = "heave,pitch,travel_F,travel_R,normal_force_F,normal_force_R";

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Input: road-both, road-delay (needs --speed), road-front, road-rear,
    /// torque-front, torque-rear.
    #[arg(long, default_value = "road-both")]
    pub input: String,
    /// Comma-separated output channels (any of the linear model's channels).
    #[arg(long, default_value = DEFAULT_OUTPUTS)]
    pub output: String,
    /// Forward speed for road-delay [m/s]: the rear tire sees the road wheelbase/V later.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Lowest frequency [Hz].
    #[arg(long, default_value_t = 0.1)]
    pub fmin: f64,
    /// Highest frequency [Hz].
    #[arg(long, default_value_t = 100.0)]
    pub fmax: f64,
    /// Points on the logarithmic grid.
    #[arg(long, default_value_t = 300)]
    pub points: usize,
    /// Output folder for frf_<input>.csv and the Bode plots (bode_<input>_<output>.png).
    #[arg(long, default_value = "out/frf")]
    pub out: PathBuf,
    /// Print the summary (peaks, files written) as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    if !(args.fmin.is_finite() && args.fmax.is_finite() && args.fmin > 0.0 && args.fmax > args.fmin)
    {
        bail!(
            "need 0 < --fmin < --fmax (finite, in Hz), not --fmin {} --fmax {}",
            args.fmin,
            args.fmax
        );
    }
    if !(2..=100_000).contains(&args.points) {
        bail!("--points must be between 2 and 100000, not {}", args.points);
    }
    let outputs: Vec<usize> = args
        .output
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|name| {
            channel_index(name).ok_or_else(|| {
                let all: Vec<&str> = CHANNELS.iter().map(|c| c.name).collect();
                anyhow!("unknown output `{name}` (choose from {})", all.join(", "))
            })
        })
        .collect::<Result<_>>()?;
    if outputs.is_empty() {
        bail!("--output names no channel");
    }
    let model = args.model.load()?.model;
    let lin = linear_model(&model)?;
    let wheelbase = lin.wheelbase(&model);
    let delay = match (args.input.as_str(), args.speed) {
        ("road-delay", None) => bail!("--input road-delay needs --speed V [m/s]"),
        (_, Some(v)) if !(v.is_finite() && v > 0.0) => {
            bail!("--speed must be a positive number of m/s, not {v}")
        }
        (_, Some(v)) => wheelbase / v,
        (_, None) => 0.0,
    };
    let excitation = Excitation::from_name(&args.input, delay).ok_or_else(|| {
        anyhow!(
            "unknown input `{}` (choose from {})",
            args.input,
            Excitation::NAMES.join(", ")
        )
    })?;
    let freqs: Vec<f64> = (0..args.points)
        .map(|i| frf::log_point(args.fmin, args.fmax, args.points, i))
        .collect();
    let mut mag = vec![Vec::with_capacity(freqs.len()); outputs.len()];
    let mut phase = vec![Vec::with_capacity(freqs.len()); outputs.len()];
    for &f in &freqs {
        let h = frf::response(&lin, &excitation, f).map_err(|e| anyhow!("at {f} Hz: {e}"))?;
        for (k, &o) in outputs.iter().enumerate() {
            let (m, p) = frf::magnitude_phase(h[o]);
            mag[k].push(m);
            phase[k].push(p);
        }
    }
    ensure_dir(&args.out)?;
    let path = args.out.join(format!("frf_{}.csv", args.input));
    let mut w = AtomicCsv::create(&path)?;
    let in_unit = excitation.unit();
    let mut header = vec!["frequency [Hz]".to_string()];
    for &o in &outputs {
        let c = CHANNELS[o];
        header.push(format!("{}_mag [{}/{in_unit}]", c.name, c.unit));
        header.push(format!("{}_phase [deg]", c.name));
    }
    w.write_record(&header)?;
    for (i, f) in freqs.iter().enumerate() {
        let mut rec = vec![format!("{f:e}")];
        for k in 0..outputs.len() {
            rec.push(format!("{:e}", mag[k][i]));
            rec.push(format!("{:.4}", phase[k][i]));
        }
        w.write_record(&rec)?;
    }
    w.finish()?;
    // One Bode picture per output (their units differ).
    let mut pictures = Vec::new();
    for (k, &o) in outputs.iter().enumerate() {
        let c = CHANNELS[o];
        let curve = crate::plots::BodeCurve {
            label: crate::plots::labels::label(c.name).to_string(),
            magnitude: mag[k].clone(),
            phase_deg: phase[k].clone(),
        };
        let picture = args.out.join(format!("bode_{}_{}.png", args.input, c.name));
        crate::plots::bode(
            &freqs,
            &[curve],
            &crate::plots::labels::response_title(c.name, &args.input),
            &crate::plots::labels::ratio_unit(c.unit, in_unit),
            &picture,
        )?;
        pictures.push(picture);
    }
    let peaks: Vec<(usize, f64)> = mag
        .iter()
        .map(|m| {
            m.iter()
                .enumerate()
                .fold((0, f64::MIN), |a, (i, &v)| if v > a.1 { (i, v) } else { a })
        })
        .collect();
    if args.json {
        let outputs_json: Vec<serde_json::Value> = outputs
            .iter()
            .zip(&peaks)
            .zip(&pictures)
            .map(|((&o, &(i, peak)), picture)| {
                serde_json::json!({
                    "output": CHANNELS[o].name,
                    "peak": peak,
                    "peak_unit": format!("{}/{in_unit}", CHANNELS[o].unit),
                    "peak_frequency_hz": freqs[i],
                    "picture": picture,
                })
            })
            .collect();
        return print_json(&serde_json::json!({
            "input": args.input,
            "fmin_hz": args.fmin,
            "fmax_hz": args.fmax,
            "points": args.points,
            "table": path,
            "pictures": pictures,
            "outputs": outputs_json,
        }))
        .map(|()| ExitCode::SUCCESS);
    }

    println!(
        "frequency response to {} ({} Hz to {} Hz, {} points{})",
        args.input,
        args.fmin,
        args.fmax,
        args.points,
        if matches!(excitation, Excitation::RoadDelay { .. }) {
            format!(
                ", rear delay {delay:.4} s = wheelbase {wheelbase:.4} m / {} m/s",
                args.speed.unwrap_or(0.0)
            )
        } else {
            String::new()
        }
    );
    for (k, &o) in outputs.iter().enumerate() {
        let (i, peak) = peaks[k];
        let c = CHANNELS[o];
        println!(
            "  {:>15}: peak {peak:.4e} {}/{in_unit} at {:.3} Hz",
            c.name, c.unit, freqs[i]
        );
    }
    println!("table           {}", path.display());
    for picture in &pictures {
        println!("picture         {}", picture.display());
    }
    Ok(ExitCode::SUCCESS)
}
