//! Bode plots (MODEL.md analysis 8): magnitude on a logarithmic scale (not
//! dB) over phase, both against a logarithmic frequency axis.

use super::figure::{
    colour, log_tick, padded_range, save_png, text, ticks, Draw, DrawResult, Fonts,
};
use anyhow::{bail, Result};
use plotters::coord::Shift;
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

struct Bode<'a> {
    freq: &'a [f64],
    curves: Vec<Points>,
    title: &'a str,
    unit: &'a str,
}

impl Draw for Bode<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let fonts = Fonts::NORMAL;
        let area = root.titled(self.title, text(fonts.title))?;
        let (top, bottom) = area.split_vertically(area.dim_in_pixel().1 * 55 / 100);
        let f0 = self.freq.iter().copied().fold(f64::INFINITY, f64::min);
        let f1 = self.freq.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (f0, f1) = if f1 > f0 {
            (f0, f1)
        } else {
            (f0 / 2.0, f0 * 2.0)
        };

        let mags = self.curves.iter().flat_map(|c| c.1.iter().map(|p| p.1));
        let (m0, m1) = mags.fold((f64::INFINITY, f64::NEG_INFINITY), |r, v| {
            (r.0.min(v), r.1.max(v))
        });
        // Whole decades, so that both ends carry a labelled tick.
        let decade = |v: f64, up: bool| {
            10f64.powf(if up {
                v.log10().ceil()
            } else {
                v.log10().floor()
            })
        };
        let (m0, m1) = if m1 > m0 {
            (decade(m0, false), decade(m1, true))
        } else {
            (m0 / 10.0, m0 * 10.0)
        };
        let (m0, m1) = if m1 > m0 {
            (m0, m1)
        } else {
            (m0 / 10.0, m1 * 10.0)
        };
        let mut mag = ChartBuilder::on(&top)
            .margin(14)
            .margin_right(30)
            .x_label_area_size(fonts.label * 2 + fonts.tick)
            .y_label_area_size(fonts.label * 2 + fonts.tick * 4)
            .build_cartesian_2d((f0..f1).log_scale(), (m0..m1).log_scale())?;
        let mag_desc = format!("magnitude |H| [{}] (log scale)", self.unit);
        mag.configure_mesh()
            .x_desc("frequency f [Hz]")
            .y_desc(mag_desc)
            .label_style(text(fonts.tick))
            .axis_desc_style(text(fonts.label))
            .x_label_formatter(&log_tick)
            .y_label_formatter(&log_tick)
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(205, 205, 205))
            .draw()?;
        for (i, (label, m, _)) in self.curves.iter().enumerate() {
            let c = colour(i);
            mag.draw_series(LineSeries::new(m.iter().copied(), c.stroke_width(2)))?
                .label(label)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], c.stroke_width(3)));
        }
        mag.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(text(fonts.tick))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()?;

        let (p0, p1) = padded_range(
            self.curves.iter().flat_map(|c| c.2.iter().map(|p| p.1)),
            0.08,
        );
        let mut phase = ChartBuilder::on(&bottom)
            .margin(14)
            .margin_right(30)
            .x_label_area_size(fonts.label * 2 + fonts.tick)
            .y_label_area_size(fonts.label * 2 + fonts.tick * 4)
            .build_cartesian_2d((f0..f1).log_scale(), p0..p1)?;
        phase
            .configure_mesh()
            .x_desc("frequency f [Hz]")
            .y_desc("phase [deg]")
            .x_label_formatter(&log_tick)
            .y_label_formatter(&ticks(p1 - p0))
            .label_style(text(fonts.tick))
            .axis_desc_style(text(fonts.label))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(205, 205, 205))
            .draw()?;
        for (i, (_, _, p)) in self.curves.iter().enumerate() {
            phase.draw_series(LineSeries::new(
                p.iter().copied(),
                colour(i).stroke_width(2),
            ))?;
        }
        Ok(())
    }
}

/// Bode plot of `curves` over `freq_hz` as a PNG at `path`: magnitude
/// (log scale, in `magnitude_unit`) above phase [deg], log-frequency axis,
/// legend. Every curve must have one magnitude and one phase per frequency;
/// frequencies must be positive.
pub fn bode(
    freq_hz: &[f64],
    curves: &[BodeCurve],
    title: &str,
    magnitude_unit: &str,
    path: &Path,
) -> Result<()> {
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
    save_png(
        &Bode {
            freq: freq_hz,
            curves: prepared,
            title,
            unit: magnitude_unit,
        },
        path,
    )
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
