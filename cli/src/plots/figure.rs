//! What every picture shares: one drawing routine rendered to PNG or SVG,
//! colours, font sizes, axis ranges and legend placement.

use super::{ensure_font, FONT};
use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Result of drawing on a backend `DB`.
pub(crate) type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A picture that can be drawn on any plotters backend.
pub(crate) trait Draw {
    /// Size in pixels (PNG) or SVG user units.
    fn size(&self) -> (u32, u32);
    /// Draw on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Render `picture` as a PNG at `path`.
pub(crate) fn save_png(picture: &impl Draw, path: &Path) -> Result<()> {
    ensure_font()?;
    let root = BitMapBackend::new(path, picture.size()).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    picture
        .draw(&root)
        .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
    root.present()
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))?;
    Ok(())
}

/// Render `picture` as an SVG at `path`.
pub(crate) fn save_svg(picture: &impl Draw, path: &Path) -> Result<()> {
    ensure_font()?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, picture.size()).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        picture
            .draw(&root)
            .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// Line colours, in order (Tableau 10, readable on white).
pub(crate) const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// The `i`-th palette colour (cycling).
pub(crate) fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Font sizes [px] for titles, axis descriptions and tick labels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fonts {
    pub title: u32,
    pub label: u32,
    pub tick: u32,
}

impl Fonts {
    pub const NORMAL: Fonts = Fonts {
        title: 26,
        label: 20,
        tick: 16,
    };
    pub const SMALL: Fonts = Fonts {
        title: 22,
        label: 18,
        tick: 15,
    };
}

/// Text style of the picture font at `size` px.
pub(crate) fn text(size: u32) -> TextStyle<'static> {
    (FONT, size).into_font().color(&BLACK)
}

/// Tick label formatter for a linear axis spanning `span`: enough decimals
/// for about ten ticks, and no "-0.0".
pub(crate) fn ticks(span: f64) -> impl Fn(&f64) -> String {
    let decimals = if span > 0.0 && span.is_finite() {
        (-(span / 8.0).log10().floor()).clamp(0.0, 8.0) as usize
    } else {
        1
    };
    move |v: &f64| {
        let text = format!("{v:.decimals$}");
        if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
            text[1..].to_string()
        } else {
            text
        }
    }
}

/// Tick label of a logarithmic axis: plain for 1e-3..1e4, else `1e-5`.
pub(crate) fn log_tick(v: &f64) -> String {
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let text = format!("{v:.4}");
        let text = text.trim_end_matches('0');
        text.trim_end_matches('.').to_string()
    } else {
        format!("{v:.0e}")
    }
}

/// `[lo, hi]` of the finite values, padded by `pad` of the span; a constant
/// or empty series gets a small range around its value.
pub(crate) fn padded_range(values: impl IntoIterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let d = (lo.abs() * 1e-3).max(1e-9);
        return (lo - d, hi + d);
    }
    (lo - pad * span, hi + pad * span)
}

/// The legend corner that covers the fewest data points: each line's points
/// are normalised to the axis ranges and counted in a box of 40 % × 35 % of
/// the plot at each corner.
pub(crate) fn legend_corner<'a>(
    lines: impl IntoIterator<Item = &'a [(f64, f64)]>,
    x: (f64, f64),
    y: (f64, f64),
) -> SeriesLabelPosition {
    // upper-right, upper-left, lower-right, lower-left
    let mut count = [0usize; 4];
    for line in lines {
        for &(px, py) in line {
            let u = (px - x.0) / (x.1 - x.0);
            let v = (py - y.0) / (y.1 - y.0);
            let right = u > 0.6;
            let left = u < 0.4;
            let top = v > 0.65;
            let bottom = v < 0.35;
            count[0] += (right && top) as usize;
            count[1] += (left && top) as usize;
            count[2] += (right && bottom) as usize;
            count[3] += (left && bottom) as usize;
        }
    }
    let best = (0..4).min_by_key(|&i| count[i]).unwrap_or(0);
    match best {
        0 => SeriesLabelPosition::UpperRight,
        1 => SeriesLabelPosition::UpperLeft,
        2 => SeriesLabelPosition::LowerRight,
        _ => SeriesLabelPosition::LowerLeft,
    }
}
