//! The set of pictures a run writes (`halfcar simulate`).

use super::{car_pose_on_road, time_series_with};
use anyhow::Result;
use halfcar_core::{Model, NQ};
use halfcar_sim::trace::Trace;
use std::path::{Path, PathBuf};

/// Time series of `trace` (see [`super::time_series`]) and the car at the
/// start (`car_start.png`/`.svg`) and at the end (`car_end.png`/`.svg`) of the run on
/// `road(x)`, in `out_dir`; `note` (e.g. "wings on") goes into every title.
pub fn run_pictures(
    model: &Model,
    trace: &Trace,
    start: &[f64; NQ],
    end: &[f64; NQ],
    road: &dyn Fn(f64) -> f64,
    out_dir: &Path,
    note: &str,
) -> Result<Vec<PathBuf>> {
    let mut files = time_series_with(&[("", trace)], out_dir, "", note)?;
    let t_end = trace
        .column("time")
        .and_then(|t| t.last().copied())
        .unwrap_or(0.0);
    let suffix = if note.is_empty() {
        String::new()
    } else {
        format!(" — {note}")
    };
    for (name, q, title) in [
        (
            "car_start.png",
            start,
            format!("Car at the start of the run, t = 0 s{suffix}"),
        ),
        (
            "car_end.png",
            end,
            format!("Car at the end of the run, t = {t_end:.3} s{suffix}"),
        ),
    ] {
        let path = out_dir.join(name);
        car_pose_on_road(model, q, road, &title, &path)?;
        files.push(path.with_extension("svg"));
        files.push(path);
    }
    Ok(files)
}
