//! The picture of `halfcar sweep`: one figure of merit against the swept
//! parameter, a line with a marker at each run.

use super::labels::{capitalised, with_unit};
use super::style::{
    colour, padded_range, save, Axis, Canvas, Chart, Draw, DrawResult, Rect, Series, Shape,
};
use anyhow::{bail, Result};
use halfcar_core::Params;
use plotters::prelude::*;
use std::path::Path;

/// Label and unit of each figure of merit of `halfcar sweep`, by name.
pub(crate) const FIGURE_LABELS: &[(&str, &str, &str)] = &[
    ("time_to_80kmh_s", "time to 80 km/h", "s"),
    ("final_speed_mps", "final speed", "m/s"),
    ("max_speed_mps", "highest speed", "m/s"),
    ("distance_m", "distance covered", "m"),
    ("max_pitch_deg", "largest pitch (nose up)", "deg"),
    ("min_pitch_deg", "smallest pitch", "deg"),
    ("min_normal_force_front_n", "lowest front tire load", "N"),
    ("min_normal_force_rear_n", "lowest rear tire load", "N"),
    ("max_normal_force_rear_n", "highest rear tire load", "N"),
];

/// `(label, unit)` of a figure of merit (its name when unknown).
fn figure_label(figure: &str) -> (String, String) {
    FIGURE_LABELS
        .iter()
        .find(|f| f.0 == figure)
        .map_or((figure.to_string(), String::new()), |f| {
            (f.1.to_string(), f.2.to_string())
        })
}

/// `(label, unit)` of a parameter: its one-line meaning and SI unit (the
/// name the user typed is in the file name and the CSV).
fn param_label(param: &str) -> (String, String) {
    match Params::FIELDS.iter().find(|f| f.name == param) {
        Some(f) => (f.doc.to_lowercase(), f.unit.to_string()),
        None => (param.to_string(), String::new()),
    }
}

struct SweepPicture {
    chart: Chart,
}

impl Draw for SweepPicture {
    fn size(&self) -> (u32, u32) {
        (1200, 700)
    }
    fn draw<DB: DrawingBackend>(&self, canvas: &mut Canvas<'_, DB>) -> DrawResult<DB> {
        let (w, h) = self.size();
        canvas.chart(Rect::new(0, 0, w as i32, h as i32), &self.chart)
    }
}

fn picture(param: &str, figure: &str, points: &[(f64, f64)]) -> SweepPicture {
    let (fl, fu) = figure_label(figure);
    let (pl, pu) = param_label(param);
    let x = padded_range(points.iter().map(|p| p.0), 0.05);
    let y = padded_range(points.iter().map(|p| p.1), 0.08);
    let title = capitalised(&format!("{fl} against {pl}"));
    let mut chart = Chart::new(
        title,
        Axis::linear(x, with_unit(&pl, &pu)),
        Axis::linear(y, with_unit(&fl, &fu)),
    );
    let c = colour(0);
    chart
        .shapes
        .push(Shape::Line(Series::data(points.to_vec(), c)));
    for &p in points {
        chart.shapes.push(Shape::Dot {
            centre: p,
            radius: 5,
            colour: c.to_rgba(),
        });
    }
    SweepPicture { chart }
}

/// Plot `points` (parameter value, figure) as a line with markers into
/// `png` (and an SVG beside it).
pub fn sweep_plot(png: &Path, param: &str, figure: &str, points: &[(f64, f64)]) -> Result<()> {
    if points.is_empty() {
        bail!("no run produced `{figure}`");
    }
    save(&picture(param, figure, points), png)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plots::style::render_rgb;

    #[test]
    fn every_figure_of_merit_has_a_label_and_the_title_is_human() {
        for f in halfcar_sim::run::FIGURES {
            assert!(FIGURE_LABELS.iter().any(|l| l.0 == f), "{f}");
        }
        let pts: Vec<(f64, f64)> = (0..5)
            .map(|i| (1000.0 + 250.0 * i as f64, 2.8222 + 0.0004 * i as f64))
            .collect();
        let (img, layout) = render_rgb(&picture("k_s_r", "time_to_80kmh_s", &pts));
        crate::plots::tests::check_readable("sweep", &img, &layout);
        let texts: Vec<&str> = layout.texts.iter().map(|t| t.text.as_str()).collect();
        assert!(
            texts.contains(&"Time to 80 km/h against rear suspension stiffness about the hinge"),
            "{texts:?}"
        );
        assert!(texts.contains(&"time to 80 km/h [s]"), "{texts:?}");
        assert!(!texts.iter().any(|t| t.contains("time_to")), "{texts:?}");
        // Ticks: "1000", not "1000.0"; every label of an axis has the same decimals.
        let p = &layout.plots[0];
        assert!(p.ticks[0].iter().any(|t| t.1 == "1000"), "{:?}", p.ticks[0]);
        let decimals = |s: &str| s.split('.').nth(1).map_or(0, str::len);
        for axis in &p.ticks[..2] {
            assert!(
                axis.iter().all(|t| decimals(&t.1) == decimals(&axis[0].1)),
                "{axis:?}"
            );
        }
    }
}
