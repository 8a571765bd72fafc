//! Bode plots (docs/model.md analysis 8): magnitude on a logarithmic scale
//! (not dB) over phase, both against a logarithmic frequency axis labelled
//! at every decade.

use super::style::{
    colour, decade_range, padded_range, save, Axis, Canvas, Chart, Draw, DrawResult, LegendEntry,
    Rect, Series, Shape,
};
use anyhow::{bail, Result};
use plotters::prelude::*;
use std::path::Path;

/// One frequency response: magnitude and phase at each frequency.
#[derive(Clone, Debug, PartialEq)]
pub struct BodeCurve {
    /// Legend text.
    pub label: String,
    /// |H| in the unit given to [`bode`] (drawn on a log scale; values ≤ 0
    /// or non-finite are left out).
    pub magnitude: Vec<f64>,
    /// Phase [deg]. Unwrapped for display: a jump of more than 180°
    /// between neighbouring points is removed by adding multiples of 360°.
    pub phase_deg: Vec<f64>,
}

/// Remove jumps of more than 180° between neighbours (multiples of 360°).
fn unwrap_deg(phase: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(phase.len());
    let mut offset = 0.0;
    let mut prev: Option<f64> = None;
    for &p in phase {
        if let (Some(q), true) = (prev, p.is_finite()) {
            let d = p + offset - q;
            offset -= 360.0 * (d / 360.0).round();
        }
        let v = p + offset;
        if v.is_finite() {
            prev = Some(v);
        }
        out.push(v);
    }
    out
}

/// A curve ready to draw: label, `(f, |H|)` and `(f, phase)` points.
type Points = (String, Vec<(f64, f64)>, Vec<(f64, f64)>);

pub(crate) struct Bode<'a> {
    freq: &'a [f64],
    curves: Vec<Points>,
    title: &'a str,
    unit: &'a str,
}

impl Bode<'_> {
    /// The magnitude chart (with the title and legend) and the phase chart.
    fn charts(&self) -> [Chart; 2] {
        let f0 = self.freq.iter().copied().fold(f64::INFINITY, f64::min);
        let f1 = self.freq.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let f = decade_range([f0, f1]);
        let m = decade_range(self.curves.iter().flat_map(|c| c.1.iter().map(|p| p.1)));
        let freq = "frequency [Hz]";
        let mut mag = Chart::new(
            self.title,
            Axis::log(f, freq),
            Axis::log(m, format!("magnitude [{}] (log scale)", self.unit)),
        );
        let p = padded_range(
            self.curves.iter().flat_map(|c| c.2.iter().map(|p| p.1)),
            0.08,
        );
        let mut phase = Chart::new("", Axis::log(f, freq), Axis::linear(p, "phase [deg]"));
        for (i, (label, m, p)) in self.curves.iter().enumerate() {
            let s = Series::data(m.clone(), colour(i));
            mag.legend.push(LegendEntry::of(label, &s));
            mag.shapes.push(Shape::Line(s));
            phase
                .shapes
                .push(Shape::Line(Series::data(p.clone(), colour(i))));
        }
        [mag, phase]
    }
}

impl Draw for Bode<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 900)
    }

    fn draw<DB: DrawingBackend>(&self, canvas: &mut Canvas<'_, DB>) -> DrawResult<DB> {
        let [mag, phase] = self.charts();
        let (w, h) = (self.size().0 as i32, self.size().1 as i32);
        let split = h * 56 / 100;
        canvas.chart(Rect::new(0, 0, w, split), &mag)?;
        canvas.chart(Rect::new(0, split, w, h), &phase)
    }
}

/// Bode plot of `curves` over `freq_hz` as a PNG at `path` (and an SVG
/// beside it): magnitude (log scale, in `magnitude_unit`) above phase
/// [deg], log-frequency axis, legend. Every curve must have one magnitude and one phase per frequency;
/// frequencies must be positive.
pub fn bode(
    freq_hz: &[f64],
    curves: &[BodeCurve],
    title: &str,
    magnitude_unit: &str,
    path: &Path,
) -> Result<()> {
    save(&picture(freq_hz, curves, title, magnitude_unit)?, path)?;
    Ok(())
}

/// The checked picture of [`bode`].
pub(crate) fn picture<'a>(
    freq_hz: &'a [f64],
    curves: &[BodeCurve],
    title: &'a str,
    magnitude_unit: &'a str,
) -> Result<Bode<'a>> {
    if freq_hz.len() < 2 {
        bail!(
            "a Bode plot needs at least 2 frequencies, got {}",
            freq_hz.len()
        );
    }
    if let Some(f) = freq_hz.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
        bail!("Bode plot frequencies must be positive and finite, found {f}");
    }
    if curves.is_empty() {
        bail!("a Bode plot needs at least one curve");
    }
    let mut prepared = Vec::new();
    for c in curves {
        if c.magnitude.len() != freq_hz.len() || c.phase_deg.len() != freq_hz.len() {
            bail!(
                "Bode curve `{}` has {} magnitudes and {} phases for {} frequencies",
                c.label,
                c.magnitude.len(),
                c.phase_deg.len(),
                freq_hz.len()
            );
        }
        let mag: Vec<(f64, f64)> = freq_hz
            .iter()
            .zip(&c.magnitude)
            .filter(|(_, m)| m.is_finite() && **m > 0.0)
            .map(|(f, m)| (*f, *m))
            .collect();
        let phase: Vec<(f64, f64)> = freq_hz
            .iter()
            .zip(unwrap_deg(&c.phase_deg))
            .filter(|(_, p)| p.is_finite())
            .map(|(f, p)| (*f, p))
            .collect();
        prepared.push((c.label.clone(), mag, phase));
    }
    if prepared.iter().all(|c| c.1.is_empty()) {
        bail!("no Bode curve has a positive finite magnitude to draw");
    }
    Ok(Bode {
        freq: freq_hz,
        curves: prepared,
        title,
        unit: magnitude_unit,
    })
}

#[cfg(test)]
mod tests {
    use super::unwrap_deg;

    #[test]
    fn phase_unwrap_removes_full_turns_only() {
        let u = unwrap_deg(&[170.0, -175.0, -160.0, 179.0]);
        let want = [170.0, 185.0, 200.0, 179.0 + 0.0];
        // -160 -> 200; then 179 is a jump of -21 (< 180): kept.
        for (a, b) in u.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{u:?}");
        }
        assert_eq!(
            unwrap_deg(&[-10.0, -90.0, -170.0]),
            vec![-10.0, -90.0, -170.0]
        );
    }
}
