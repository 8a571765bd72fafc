//! The one figure style: fonts, colours, line widths, margins, tick
//! positions and labels, legends, and how lines are thinned and clipped.
//! Every picture is a set of [`Chart`]s drawn by [`Canvas::chart`]; all text
//! and every axis is drawn here (plotters is used for its primitives only),
//! and everything drawn is written into a [`Layout`] that the tests read.
//!
//! Rules the charts follow:
//! - axis titles are horizontal, above their axis (no rotated text);
//! - nothing is drawn outside the plot area: lines are clipped to it;
//! - a legend goes into a corner (or the middle of an edge) of the plot
//!   area that holds no data, or above the plot area when none is free;
//! - lines longer than the plot is wide are thinned to the first, last,
//!   lowest and highest point of each pixel column (the envelope), so a
//!   thinned line draws the same pixels as the full one.

use super::{ensure_font, FONT};
use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Result of drawing on a backend `DB`.
pub(crate) type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A value drawn on a backend `DB`, or its error.
pub(crate) type Drawn<DB, T> =
    std::result::Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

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

/// Reference lines (levels, markers without a trace of their own).
pub(crate) const REFERENCE: RGBColor = RGBColor(110, 110, 110);
const TEXT: RGBColor = RGBColor(0, 0, 0);
const GRID: RGBColor = RGBColor(225, 225, 225);
const GRID_MINOR: RGBColor = RGBColor(242, 242, 242);
const AXIS: RGBColor = RGBColor(120, 120, 120);
const LEGEND_BORDER: RGBColor = RGBColor(170, 170, 170);
/// Width of a data line [px].
pub(crate) const LINE_WIDTH: u32 = 2;
/// Dash and gap of a dashed line [px].
const DASH: (f64, f64) = (10.0, 6.0);

/// Font sizes [px] for titles, axis titles and tick labels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fonts {
    pub title: u32,
    pub label: u32,
    pub tick: u32,
}

impl Fonts {
    pub const NORMAL: Fonts = Fonts {
        title: 24,
        label: 19,
        tick: 16,
    };
    pub const SMALL: Fonts = Fonts {
        title: 21,
        label: 17,
        tick: 15,
    };
}

/// Which file a picture is drawn for (they differ only in how lines and
/// circles are made: the bitmap rasterizer needs help with sharp turns).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Target {
    Png,
    Svg,
}

/// A pixel rectangle, `x0 <= x < x1`, `y0 <= y < y1` (backend pixels).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Rect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl Rect {
    pub fn new(x0: i32, y0: i32, x1: i32, y1: i32) -> Rect {
        Rect { x0, y0, x1, y1 }
    }
    pub fn width(&self) -> i32 {
        self.x1 - self.x0
    }
    pub fn height(&self) -> i32 {
        self.y1 - self.y0
    }
    /// Whether the point lies inside (edges included).
    pub fn contains(&self, p: (f64, f64)) -> bool {
        p.0 >= self.x0 as f64
            && p.0 <= self.x1 as f64
            && p.1 >= self.y0 as f64
            && p.1 <= self.y1 as f64
    }
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    /// Grown by `d` px on every side.
    pub fn grow(&self, d: i32) -> Rect {
        Rect::new(self.x0 - d, self.y0 - d, self.x1 + d, self.y1 + d)
    }
}

/// One piece of text as laid out by the font.
#[cfg_attr(not(test), allow(dead_code))] // read by the tests
#[derive(Clone, Debug)]
pub(crate) struct TextBox {
    pub text: String,
    pub rect: Rect,
}

/// One chart as drawn (pixels).
#[cfg_attr(not(test), allow(dead_code))] // read by the tests
#[derive(Clone, Debug, Default)]
pub(crate) struct PlotLayout {
    /// The plot area: every line and shape lies inside.
    pub area: Rect,
    /// Pixel positions along every data line and shape, at most 1 px apart.
    pub data: Vec<(f64, f64)>,
    /// The same for reference lines (levels, markers).
    pub reference: Vec<(f64, f64)>,
    /// The legend box.
    pub legend: Option<Rect>,
    /// Labels placed in the plot area.
    pub labels: Vec<Rect>,
    /// Tick values and their labels: x, left y, right y.
    pub ticks: [Vec<(f64, String)>; 3],
    /// Logarithmic x and y axes.
    pub log: (bool, bool),
    /// The ranges mapped onto the plot area (log10 of the values on a log
    /// axis; widened for equal scaling): pixel x = area.x0 + (x − x0)/(x1 − x0)·width.
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
}

/// What a picture drew where.
#[derive(Clone, Debug, Default)]
pub(crate) struct Layout {
    pub texts: Vec<TextBox>,
    pub plots: Vec<PlotLayout>,
}

/// One axis.
#[derive(Clone, Debug)]
pub(crate) struct Axis {
    /// `(lo, hi)`; for a log axis positive values, widened to whole decades.
    pub range: (f64, f64),
    /// Title with unit, e.g. "time [s]".
    pub title: String,
    pub log: bool,
}

impl Axis {
    pub fn linear(range: (f64, f64), title: impl Into<String>) -> Axis {
        Axis {
            range,
            title: title.into(),
            log: false,
        }
    }
    pub fn log(range: (f64, f64), title: impl Into<String>) -> Axis {
        Axis {
            range,
            title: title.into(),
            log: true,
        }
    }
    /// The range the axis maps linearly (log10 for a log axis).
    fn mapped(&self) -> (f64, f64) {
        if self.log {
            (
                self.range.0.log10().floor(),
                self.range
                    .1
                    .log10()
                    .ceil()
                    .max(self.range.0.log10().floor() + 1.0),
            )
        } else {
            self.range
        }
    }
}

/// A line through data points.
#[derive(Clone, Debug)]
pub(crate) struct Series {
    pub points: Vec<(f64, f64)>,
    pub colour: RGBAColor,
    pub width: u32,
    pub dashed: bool,
    /// Data (legend must not cover it) or a reference line (levels).
    pub data: bool,
}

impl Series {
    /// A solid data line in the standard width.
    pub fn data(points: Vec<(f64, f64)>, colour: RGBColor) -> Series {
        Series {
            points,
            colour: colour.to_rgba(),
            width: LINE_WIDTH,
            dashed: false,
            data: true,
        }
    }
    /// A dashed grey reference line.
    pub fn reference(points: Vec<(f64, f64)>) -> Series {
        Series {
            points,
            colour: REFERENCE.to_rgba(),
            width: LINE_WIDTH,
            dashed: true,
            data: false,
        }
    }
}

/// What a chart holds, drawn in order.
#[derive(Clone, Debug)]
pub(crate) enum Shape {
    Line(Series),
    /// A filled polygon (data coordinates), not counted as data.
    Fill(Vec<(f64, f64)>, RGBAColor),
    /// A circle of `radius` (x units) drawn as a ring `width` px wide.
    Ring {
        centre: (f64, f64),
        radius: f64,
        width: u32,
        colour: RGBAColor,
    },
    /// A filled dot of `radius` px.
    Dot {
        centre: (f64, f64),
        radius: u32,
        colour: RGBAColor,
    },
    /// Text on a white background, its top-left corner `offset` px from a
    /// data point; mirrored to the left of the point when it would leave
    /// the plot, and kept inside it vertically.
    Label {
        at: (f64, f64),
        text: String,
        colour: RGBColor,
        /// Pixel offset from the point.
        offset: (i32, i32),
    },
}

/// One legend line.
#[derive(Clone, Debug)]
pub(crate) struct LegendEntry {
    pub label: String,
    pub colour: RGBAColor,
    pub width: u32,
    pub dashed: bool,
}

impl LegendEntry {
    pub fn new(
        label: impl Into<String>,
        colour: RGBAColor,
        width: u32,
        dashed: bool,
    ) -> LegendEntry {
        LegendEntry {
            label: label.into(),
            colour,
            width,
            dashed,
        }
    }
    /// The entry of a series.
    pub fn of(label: impl Into<String>, s: &Series) -> LegendEntry {
        LegendEntry::new(label, s.colour, s.width, s.dashed)
    }
}

/// One set of axes with its contents.
#[derive(Clone, Debug)]
pub(crate) struct Chart {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    /// A right-hand axis showing the left value times a factor, and its title.
    pub y2: Option<(f64, String)>,
    pub shapes: Vec<Shape>,
    pub legend: Vec<LegendEntry>,
    /// One x unit as many pixels as one y unit (ranges are widened).
    pub equal: bool,
}

impl Chart {
    pub fn new(title: impl Into<String>, x: Axis, y: Axis) -> Chart {
        Chart {
            title: title.into(),
            x,
            y,
            y2: None,
            shapes: Vec::new(),
            legend: Vec::new(),
            equal: false,
        }
    }
}

/// A picture that can be drawn on any plotters backend.
pub(crate) trait Draw {
    /// Size in pixels (PNG) or SVG user units.
    fn size(&self) -> (u32, u32);
    /// Draw on `canvas` (already filled white).
    fn draw<DB: DrawingBackend>(&self, canvas: &mut Canvas<'_, DB>) -> DrawResult<DB>;
}

/// Where a picture is drawn, and the record of what it drew.
pub(crate) struct Canvas<'a, DB: DrawingBackend> {
    pub root: &'a DrawingArea<DB, Shift>,
    pub target: Target,
    pub fonts: Fonts,
    pub layout: Layout,
}

/// `picture` drawn on `root`; its layout.
fn render<DB: DrawingBackend>(
    picture: &impl Draw,
    root: &DrawingArea<DB, Shift>,
    target: Target,
) -> Drawn<DB, Layout> {
    root.fill(&WHITE)?;
    let mut canvas = Canvas {
        root,
        target,
        fonts: Fonts::NORMAL,
        layout: Layout::default(),
    };
    picture.draw(&mut canvas)?;
    root.present()?;
    Ok(canvas.layout)
}

/// Render `picture` as a PNG at `png` and as an SVG beside it (same name,
/// `.svg`). Returns both paths.
pub(crate) fn save(picture: &impl Draw, png: &Path) -> Result<Vec<PathBuf>> {
    ensure_font()?;
    // Drawn under a hidden name that keeps the extension (the encoder
    // reads it), then renamed: a killed run leaves no half-written picture.
    let name = png.file_name().map(|n| n.to_string_lossy().into_owned());
    let tmp = png.with_file_name(format!(
        ".partial-{}-{}",
        std::process::id(),
        name.unwrap_or_default()
    ));
    let drawn = {
        let root = BitMapBackend::new(&tmp, picture.size()).into_drawing_area();
        render(picture, &root, Target::Png)
            .map_err(|e| anyhow!("cannot draw {}: {e}", png.display()))
            .and_then(|_| {
                root.present()
                    .map_err(|e| anyhow!("cannot draw {}: {e}", png.display()))
            })
    };
    if let Err(e) = drawn.and_then(|()| {
        std::fs::rename(&tmp, png).with_context(|| format!("cannot write {}", png.display()))
    }) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    let svg = png.with_extension("svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, picture.size()).into_drawing_area();
        render(picture, &root, Target::Svg)
            .map_err(|e| anyhow!("cannot draw {}: {e}", svg.display()))?;
    }
    halfcar_sim::output::write_atomically(&svg, text.as_bytes())?;
    Ok(vec![png.to_path_buf(), svg])
}

/// Render `picture` into memory: RGB pixels (row-major) and the layout.
#[cfg(test)]
pub(crate) fn render_rgb(picture: &impl Draw) -> (image::RgbImage, Layout) {
    ensure_font().unwrap();
    let (w, h) = picture.size();
    let mut buf = vec![0u8; (w * h * 3) as usize];
    let layout = {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        render(picture, &root, Target::Png).unwrap()
    };
    (image::RgbImage::from_raw(w, h, buf).unwrap(), layout)
}

/// Render `picture` as SVG text.
#[cfg(test)]
pub(crate) fn render_svg(picture: &impl Draw) -> String {
    ensure_font().unwrap();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, picture.size()).into_drawing_area();
        render(picture, &root, Target::Svg).unwrap();
    }
    text
}

/// Tick positions over `(lo, hi)` at a step of 1, 2 or 5 × 10^k giving at
/// most `max` ticks, and the decimals that step needs.
pub(crate) fn nice_ticks(lo: f64, hi: f64, max: usize) -> (Vec<f64>, usize) {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return (vec![lo], 1);
    }
    let raw = span / max.max(2) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= max as f64)
        .unwrap_or(10.0 * mag);
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let ticks = (first..=last).map(|i| i as f64 * step).collect();
    (ticks, decimals)
}

/// `v` with `decimals` decimals, a true minus sign and no "−0".
pub(crate) fn format_tick(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        Some(rest) => format!("−{rest}"),
        None => text,
    }
}

/// Label of the decade 10^k: plain from 0.001 to 1000, else 10 with a
/// superscript exponent.
pub(crate) fn decade_label(k: i32) -> String {
    if (-3..=3).contains(&k) {
        format_tick(10f64.powi(k), (-k).max(0) as usize)
    } else {
        const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
        let digits: String = k
            .unsigned_abs()
            .to_string()
            .chars()
            .map(|c| SUP[c.to_digit(10).unwrap_or(0) as usize])
            .collect();
        format!("10{}{digits}", if k < 0 { "⁻" } else { "" })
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

/// `[lo, hi]` of the positive finite values, widened to whole decades.
pub(crate) fn decade_range(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |r, v| {
            (r.0.min(v), r.1.max(v))
        });
    if !lo.is_finite() {
        return (0.1, 10.0);
    }
    let (a, b) = (lo.log10().floor(), hi.log10().ceil());
    let b = if b > a { b } else { a + 1.0 };
    (10f64.powf(a), 10f64.powf(b))
}

/// Thin a pixel polyline to the first, lowest, highest and last point of
/// every pixel column, in their order (the envelope: the thinned line covers
/// the same pixels). Lines with fewer points than twice their width in
/// pixels are returned whole.
pub(crate) fn envelope(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |r, p| {
            (r.0.min(p.0), r.1.max(p.0))
        });
    if points.len() < 8 || (points.len() as f64) < 2.0 * (hi - lo) {
        return points.to_vec();
    }
    let mut out = Vec::with_capacity(4 * (hi - lo) as usize + 8);
    let mut start = 0;
    while start < points.len() {
        // Columns as drawn: a point lands on the pixel its x rounds to.
        let column = points[start].0.round();
        let mut end = start + 1;
        while end < points.len() && points[end].0.round() == column {
            end += 1;
        }
        let run = &points[start..end];
        let (mut a, mut b) = (0, 0);
        for (i, p) in run.iter().enumerate() {
            if p.1 < run[a].1 {
                a = i;
            }
            if p.1 > run[b].1 {
                b = i;
            }
        }
        let mut keep = [0, a.min(b), a.max(b), run.len() - 1];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for k in keep {
            if k != last {
                out.push(run[k]);
                last = k;
            }
        }
        start = end;
    }
    out
}

/// Clip the segment `a`–`b` to `r` (Liang–Barsky); `None` when outside.
fn clip_segment(a: (f64, f64), b: (f64, f64), r: &Rect) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - r.x0 as f64),
        (dx, r.x1 as f64 - a.0),
        (-dy, a.1 - r.y0 as f64),
        (dy, r.y1 as f64 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// A pixel polyline clipped to `r`: the runs that stay inside.
pub(crate) fn clip_polyline(points: &[(f64, f64)], r: &Rect) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    if points.len() == 1 && r.contains(points[0]) {
        return vec![points.to_vec()];
    }
    for w in points.windows(2) {
        match clip_segment(w[0], w[1], r) {
            Some((a, b)) => {
                if current.last() != Some(&a) {
                    if current.len() > 1 {
                        runs.push(std::mem::take(&mut current));
                    }
                    current.clear();
                    current.push(a);
                }
                current.push(b);
                if b != w[1] {
                    runs.push(std::mem::take(&mut current));
                }
            }
            None => {
                if current.len() > 1 {
                    runs.push(std::mem::take(&mut current));
                }
                current.clear();
            }
        }
    }
    if current.len() > 1 {
        runs.push(current);
    }
    runs
}

/// Integer pixel paths to draw for one run: consecutive duplicates removed
/// and, for the bitmap, split where the line turns back by more than 120°
/// (plotters' wide-line rasterizer draws long spikes at such joints).
fn pixel_paths(run: &[(f64, f64)], target: Target) -> Vec<Vec<(i32, i32)>> {
    let mut pts: Vec<(i32, i32)> = Vec::with_capacity(run.len());
    for p in run {
        let q = (p.0.round() as i32, p.1.round() as i32);
        if pts.last() != Some(&q) {
            pts.push(q);
        }
    }
    if pts.len() < 2 || target == Target::Svg {
        return vec![pts];
    }
    let mut out = Vec::new();
    let mut current = vec![pts[0], pts[1]];
    for i in 2..pts.len() {
        let (a, b, c) = (pts[i - 2], pts[i - 1], pts[i]);
        let u = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
        let v = ((c.0 - b.0) as f64, (c.1 - b.1) as f64);
        let cos = (u.0 * v.0 + u.1 * v.1) / (u.0.hypot(u.1) * v.0.hypot(v.1));
        if cos < -0.5 {
            out.push(std::mem::replace(&mut current, vec![b]));
        }
        current.push(c);
    }
    out.push(current);
    out
}

/// Dashes of a pixel polyline: `(on, off)` px along its length.
fn dashes(run: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut phase = 0.0; // distance into the current on+off period
    let period = DASH.0 + DASH.1;
    for w in run.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let mut s = 0.0;
        while s < len {
            let in_on = phase < DASH.0;
            let room = if in_on {
                DASH.0 - phase
            } else {
                period - phase
            };
            let step = room.min(len - s);
            if in_on {
                let p = |t: f64| (a.0 + (b.0 - a.0) * t / len, a.1 + (b.1 - a.1) * t / len);
                out.push(vec![p(s), p(s + step)]);
            }
            s += step;
            phase = (phase + step) % period;
        }
    }
    out
}

/// Points along a pixel polyline at most 1 px apart.
fn sample(run: &[(f64, f64)], out: &mut Vec<(f64, f64)>) {
    if let Some(&p) = run.first() {
        out.push(p);
    }
    for w in run.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = (b.0 - a.0).hypot(b.1 - a.1).ceil().max(1.0) as usize;
        for i in 1..=n {
            let t = i as f64 / n as f64;
            out.push((a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t));
        }
    }
}

/// Pixel mapping of one chart.
#[derive(Clone, Copy, Debug)]
struct Map {
    area: Rect,
    x: (f64, f64),
    y: (f64, f64),
    x_log: bool,
    y_log: bool,
}

impl Map {
    fn px(&self, p: (f64, f64)) -> (f64, f64) {
        let (x, y) = (
            if self.x_log { p.0.log10() } else { p.0 },
            if self.y_log { p.1.log10() } else { p.1 },
        );
        (
            self.area.x0 as f64 + (x - self.x.0) / (self.x.1 - self.x.0) * self.area.width() as f64,
            self.area.y1 as f64
                - (y - self.y.0) / (self.y.1 - self.y.0) * self.area.height() as f64,
        )
    }
    /// Pixels per x unit and per y unit (linear axes).
    fn scale(&self) -> (f64, f64) {
        (
            self.area.width() as f64 / (self.x.1 - self.x.0),
            self.area.height() as f64 / (self.y.1 - self.y.0),
        )
    }
}

/// Tick marks of an axis over its mapped range: `(mapped value, label)`
/// and the minor grid positions (log axes: 2..9 of each decade).
fn axis_ticks(axis: &Axis, mapped: (f64, f64), max: usize) -> (Vec<(f64, String)>, Vec<f64>) {
    if axis.log {
        let (a, b) = (mapped.0.round() as i32, mapped.1.round() as i32);
        let major = (a..=b).map(|k| (k as f64, decade_label(k))).collect();
        let minor = (a..b)
            .flat_map(|k| (2..10).map(move |m| k as f64 + (m as f64).log10()))
            .collect();
        (major, minor)
    } else {
        let (t, d) = nice_ticks(mapped.0, mapped.1, max);
        (
            t.into_iter().map(|v| (v, format_tick(v, d))).collect(),
            Vec::new(),
        )
    }
}

const PAD: i32 = 8;
const TICK_LEN: i32 = 5;

impl<DB: DrawingBackend> Canvas<'_, DB> {
    fn style(&self, size: u32, colour: RGBColor, h: HPos, v: VPos) -> TextStyle<'static> {
        (FONT, size).into_font().color(&colour).pos(Pos::new(h, v))
    }

    /// Width and height of `text` at `size` px.
    pub fn text_size(&self, text: &str, size: u32) -> Drawn<DB, (i32, i32)> {
        let (w, h) = self
            .root
            .estimate_text_size(text, &self.style(size, TEXT, HPos::Left, VPos::Top))?;
        Ok((w as i32, h as i32))
    }

    /// Draw `text` with its `(h, v)` anchor at `at`; records and returns its box.
    pub fn text(
        &mut self,
        text: &str,
        size: u32,
        colour: RGBColor,
        at: (i32, i32),
        anchor: (HPos, VPos),
    ) -> Drawn<DB, Rect> {
        let (w, h) = self.text_size(text, size)?;
        let x0 = match anchor.0 {
            HPos::Left => at.0,
            HPos::Center => at.0 - w / 2,
            HPos::Right => at.0 - w,
        };
        let y0 = match anchor.1 {
            VPos::Top => at.1,
            VPos::Center => at.1 - h / 2,
            VPos::Bottom => at.1 - h,
        };
        self.root.draw_text(
            text,
            &self.style(size, colour, HPos::Left, VPos::Top),
            (x0, y0),
        )?;
        let rect = Rect::new(x0, y0, x0 + w, y0 + h);
        self.layout.texts.push(TextBox {
            text: text.to_string(),
            rect,
        });
        Ok(rect)
    }

    /// A title centred at the top of `cell`; the rest of the cell.
    pub fn title(&mut self, cell: Rect, title: &str) -> Drawn<DB, Rect> {
        let size = self.fonts.title;
        let r = self.text(
            title,
            size,
            TEXT,
            ((cell.x0 + cell.x1) / 2, cell.y0 + PAD),
            (HPos::Center, VPos::Top),
        )?;
        Ok(Rect::new(cell.x0, r.y1 + PAD / 2, cell.x1, cell.y1))
    }

    fn path(&self, pts: Vec<(i32, i32)>, colour: RGBAColor, width: u32) -> DrawResult<DB> {
        if pts.len() >= 2 {
            self.root
                .draw(&PathElement::new(pts, colour.stroke_width(width)))?;
        }
        Ok(())
    }

    /// A pixel polyline (already clipped) in the given style.
    fn polyline(
        &self,
        run: &[(f64, f64)],
        colour: RGBAColor,
        width: u32,
        dashed: bool,
    ) -> DrawResult<DB> {
        if dashed {
            for d in dashes(run) {
                for p in pixel_paths(&d, self.target) {
                    self.path(p, colour, width)?;
                }
            }
        } else {
            for p in pixel_paths(run, self.target) {
                self.path(p, colour, width)?;
            }
        }
        Ok(())
    }

    /// A ring of radius `r` px and `width` px around `c`: exact pixels on the
    /// bitmap (plotters' wide circles have notches), a stroked circle in SVG.
    fn ring(&self, c: (f64, f64), r: f64, width: u32, colour: RGBAColor) -> DrawResult<DB> {
        if self.target == Target::Svg {
            self.root.draw(&Circle::new(
                (c.0.round() as i32, c.1.round() as i32),
                r.round() as i32,
                colour.stroke_width(width),
            ))?;
            return Ok(());
        }
        let half = width as f64 / 2.0;
        let reach = (r + half).ceil() as i32 + 1;
        let (cx, cy) = (c.0.round() as i32, c.1.round() as i32);
        let (fx, fy) = (c.0 - cx as f64, c.1 - cy as f64);
        for dy in -reach..=reach {
            for dx in -reach..=reach {
                let d = (dx as f64 - fx).hypot(dy as f64 - fy);
                if (d - r).abs() <= half {
                    self.root.draw_pixel((cx + dx, cy + dy), &colour)?;
                }
            }
        }
        Ok(())
    }

    /// The size of the legend box for `entries`.
    fn legend_size(&self, entries: &[LegendEntry]) -> Drawn<DB, (i32, i32)> {
        let size = self.fonts.tick;
        let mut w = 0;
        for e in entries {
            w = w.max(self.text_size(&e.label, size)?.0);
        }
        let row = size as i32 * 3 / 2;
        Ok((w + 3 * PAD + 30, row * entries.len() as i32 + PAD))
    }

    fn legend(&mut self, entries: &[LegendEntry], at: Rect) -> DrawResult<DB> {
        self.root.draw(&Rectangle::new(
            [(at.x0, at.y0), (at.x1, at.y1)],
            WHITE.mix(0.92).filled(),
        ))?;
        self.root.draw(&Rectangle::new(
            [(at.x0, at.y0), (at.x1, at.y1)],
            LEGEND_BORDER.stroke_width(1),
        ))?;
        let size = self.fonts.tick;
        let row = size as i32 * 3 / 2;
        for (i, e) in entries.iter().enumerate() {
            let y = at.y0 + PAD / 2 + row * i as i32 + row / 2;
            let x = at.x0 + PAD;
            let sample = [(x as f64, y as f64), ((x + 30) as f64, y as f64)];
            self.polyline(&sample, e.colour, e.width.max(2), e.dashed)?;
            self.text(
                &e.label,
                size,
                TEXT,
                (x + 30 + PAD, y),
                (HPos::Left, VPos::Center),
            )?;
        }
        Ok(())
    }

    /// Draw `chart` in `cell`: title, axes with ticks and titles, shapes and
    /// legend.
    pub fn chart(&mut self, cell: Rect, chart: &Chart) -> DrawResult<DB> {
        let fonts = self.fonts;
        let inner = self.title(cell, &chart.title)?;
        let (_, label_h) = self.text_size("Ag", fonts.label)?;
        let (_, tick_h) = self.text_size("0", fonts.tick)?;
        let legend_size = if chart.legend.is_empty() {
            (0, 0)
        } else {
            self.legend_size(&chart.legend)?
        };
        // Margins from the widest tick label of a first guess at the ticks.
        let (mut xr, mut yr) = (chart.x.mapped(), chart.y.mapped());
        let tick_width = |c: &Self, ticks: &[(f64, String)]| -> Drawn<DB, i32> {
            let mut w = 0;
            for (_, t) in ticks {
                w = w.max(c.text_size(t, fonts.tick)?.0);
            }
            Ok(w)
        };
        let y_max = ((inner.height() - 3 * label_h) / (3 * tick_h)).clamp(3, 9) as usize;
        let left =
            tick_width(self, &axis_ticks(&chart.y, yr, y_max).0)?.max(3 * tick_h) + TICK_LEN + PAD;
        let right = match &chart.y2 {
            Some((f, _)) => {
                let (t, d) = nice_ticks(yr.0 * f, yr.1 * f, y_max);
                let labels: Vec<(f64, String)> =
                    t.iter().map(|v| (*v, format_tick(*v, d))).collect();
                tick_width(self, &labels)? + TICK_LEN + 2 * PAD
            }
            None => 3 * PAD,
        };
        // Room for half the widest x tick label beyond the right end.
        let x_guess = ((inner.width() - left - right) / 90).clamp(3, 12) as usize;
        let right = right.max(tick_width(self, &axis_ticks(&chart.x, xr, x_guess).0)? / 2 + PAD);
        let top = label_h + PAD;
        let bottom = tick_h + label_h + 3 * PAD;
        let mut area = Rect::new(
            inner.x0 + PAD + left,
            inner.y0 + top,
            inner.x1 - right,
            inner.y1 - bottom,
        );
        let mut legend_above = false;
        let mut map;
        let mut legend_at = None;
        loop {
            if chart.equal {
                // Widen the narrower range so one unit has the same pixels both ways.
                let (sx, sy) = (
                    area.width() as f64 / (xr.1 - xr.0),
                    area.height() as f64 / (yr.1 - yr.0),
                );
                let s = sx.min(sy);
                let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
                let (hx, hy) = (
                    0.5 * area.width() as f64 / s,
                    0.5 * area.height() as f64 / s,
                );
                xr = (cx - hx, cx + hx);
                yr = (cy - hy, cy + hy);
            }
            map = Map {
                area,
                x: xr,
                y: yr,
                x_log: chart.x.log,
                y_log: chart.y.log,
            };
            if chart.legend.is_empty() || legend_above {
                break;
            }
            // Obstacles: every data and reference pixel and every label.
            let (obstacles, labels) = self.shape_pixels(chart, &map)?;
            let (lw, lh) = legend_size;
            let inset = area.grow(-PAD);
            // Corners first, then the middles of the edges.
            let (cx, cy) = (
                (inset.x0 + inset.x1 - lw) / 2,
                (inset.y0 + inset.y1 - lh) / 2,
            );
            let candidates = [
                (inset.x1 - lw, inset.y0),
                (inset.x0, inset.y0),
                (inset.x1 - lw, inset.y1 - lh),
                (inset.x0, inset.y1 - lh),
                (cx, inset.y0),
                (cx, inset.y1 - lh),
                (inset.x1 - lw, cy),
                (inset.x0, cy),
            ]
            .map(|(x, y)| Rect::new(x, y, x + lw, y + lh));
            legend_at = candidates.into_iter().find(|c| {
                let g = c.grow(3);
                c.width() <= inset.width()
                    && c.height() <= inset.height()
                    && !obstacles.iter().any(|p| g.contains(*p))
                    && !labels.iter().any(|l| l.overlaps(&g))
            });
            if legend_at.is_some() {
                break;
            }
            // Every corner holds data: the legend goes above the axis titles.
            legend_above = true;
            area.y0 += lh + PAD;
            legend_at = Some(Rect::new(
                area.x1 - lw,
                area.y0 - top - lh,
                area.x1,
                area.y0 - top,
            ));
            xr = chart.x.mapped();
            yr = chart.y.mapped();
        }
        self.axes(chart, &map, y_max)?;
        let mut record = PlotLayout {
            area,
            log: (chart.x.log, chart.y.log),
            x_range: map.x,
            y_range: map.y,
            ..PlotLayout::default()
        };
        // Reference lines break around labels; labels are placed first.
        let labels = self.place_labels(chart, &map)?;
        for shape in &chart.shapes {
            match shape {
                Shape::Line(s) => {
                    let px: Vec<(f64, f64)> = s
                        .points
                        .iter()
                        .filter(|p| p.0.is_finite() && p.1.is_finite())
                        .map(|p| map.px(*p))
                        .collect();
                    for run in clip_polyline(&px, &area) {
                        let run = envelope(&run);
                        let pieces = if s.data {
                            vec![run]
                        } else {
                            cut_out(&run, &labels)
                        };
                        for piece in pieces {
                            sample(
                                &piece,
                                if s.data {
                                    &mut record.data
                                } else {
                                    &mut record.reference
                                },
                            );
                            self.polyline(&piece, s.colour, s.width, s.dashed)?;
                        }
                    }
                }
                Shape::Fill(pts, colour) => {
                    let px: Vec<(i32, i32)> = pts
                        .iter()
                        .map(|p| {
                            let q = map.px(*p);
                            (
                                q.0.clamp(area.x0 as f64, area.x1 as f64).round() as i32,
                                q.1.clamp(area.y0 as f64, area.y1 as f64).round() as i32,
                            )
                        })
                        .collect();
                    self.root.draw(&Polygon::new(px, colour.filled()))?;
                }
                Shape::Ring {
                    centre,
                    radius,
                    width,
                    colour,
                } => {
                    let c = map.px(*centre);
                    let r = radius * map.scale().0;
                    ring_points(c, r, &mut record.data);
                    self.ring(c, r, *width, *colour)?;
                }
                Shape::Dot {
                    centre,
                    radius,
                    colour,
                } => {
                    let c = map.px(*centre);
                    record.data.push(c);
                    self.root.draw(&Circle::new(
                        (c.0.round() as i32, c.1.round() as i32),
                        *radius as i32,
                        colour.filled(),
                    ))?;
                }
                Shape::Label { .. } => {}
            }
        }
        for (shape, rect) in chart
            .shapes
            .iter()
            .filter(|s| matches!(s, Shape::Label { .. }))
            .zip(&labels)
        {
            if let Shape::Label { text, colour, .. } = shape {
                self.root.draw(&Rectangle::new(
                    [(rect.x0, rect.y0), (rect.x1, rect.y1)],
                    WHITE.filled(),
                ))?;
                self.text(
                    text,
                    fonts.tick,
                    *colour,
                    (rect.x0 + 3, rect.y0 + 2),
                    (HPos::Left, VPos::Top),
                )?;
            }
        }
        record.labels = labels;
        if let Some(at) = legend_at {
            self.legend(&chart.legend, at)?;
            record.legend = Some(at);
        }
        record.ticks = self.tick_record(chart, &map, y_max);
        self.layout.plots.push(record);
        Ok(())
    }

    /// Pixel positions of everything a legend must not cover, and the label boxes.
    fn shape_pixels(&self, chart: &Chart, map: &Map) -> Drawn<DB, Obstacles> {
        let mut pts = Vec::new();
        for shape in &chart.shapes {
            match shape {
                Shape::Line(s) => {
                    let px: Vec<(f64, f64)> = s
                        .points
                        .iter()
                        .filter(|p| p.0.is_finite() && p.1.is_finite())
                        .map(|p| map.px(*p))
                        .collect();
                    for run in clip_polyline(&px, &map.area) {
                        sample(&envelope(&run), &mut pts);
                    }
                }
                Shape::Ring { centre, radius, .. } => {
                    ring_points(map.px(*centre), radius * map.scale().0, &mut pts)
                }
                Shape::Dot { centre, .. } => pts.push(map.px(*centre)),
                Shape::Fill(..) | Shape::Label { .. } => {}
            }
        }
        Ok((pts, self.place_labels(chart, map)?))
    }

    /// The boxes of the chart's labels (kept inside the plot area).
    fn place_labels(&self, chart: &Chart, map: &Map) -> Drawn<DB, Vec<Rect>> {
        let mut out = Vec::new();
        for shape in &chart.shapes {
            if let Shape::Label {
                at, text, offset, ..
            } = shape
            {
                let (w, h) = self.text_size(text, self.fonts.tick)?;
                let (w, h) = (w + 6, h + 4);
                let p = map.px(*at);
                let (px, py) = (p.0.round() as i32, p.1.round() as i32);
                let mut x0 = px + offset.0;
                if x0 + w > map.area.x1 - PAD {
                    // Mirror to the left of the point.
                    x0 = px - offset.0 - w;
                }
                let y0 = (py + offset.1).clamp(map.area.y0 + PAD, map.area.y1 - PAD - h);
                out.push(Rect::new(x0, y0, x0 + w, y0 + h));
            }
        }
        Ok(out)
    }

    fn tick_record(&self, chart: &Chart, map: &Map, y_max: usize) -> [Vec<(f64, String)>; 3] {
        let unmap = |log: bool, v: f64| if log { 10f64.powf(v) } else { v };
        let x_max = (map.area.width() / 90).clamp(3, 12) as usize;
        let x = axis_ticks(&chart.x, map.x, x_max)
            .0
            .into_iter()
            .map(|(v, s)| (unmap(chart.x.log, v), s))
            .collect();
        let y = axis_ticks(&chart.y, map.y, y_max)
            .0
            .into_iter()
            .map(|(v, s)| (unmap(chart.y.log, v), s))
            .collect();
        let y2 = match &chart.y2 {
            Some((f, _)) => {
                let (t, d) = nice_ticks(map.y.0 * f, map.y.1 * f, y_max);
                t.into_iter().map(|v| (v, format_tick(v, d))).collect()
            }
            None => Vec::new(),
        };
        [x, y, y2]
    }

    /// Grid, frame, ticks with labels and the axis titles.
    fn axes(&mut self, chart: &Chart, map: &Map, y_max: usize) -> DrawResult<DB> {
        let a = map.area;
        let fonts = self.fonts;
        let x_max = (a.width() / 90).clamp(3, 12) as usize;
        let (xt, xm) = axis_ticks(&chart.x, map.x, x_max);
        let (yt, ym) = axis_ticks(&chart.y, map.y, y_max);
        let xpx = |v: f64| {
            (a.x0 as f64 + (v - map.x.0) / (map.x.1 - map.x.0) * a.width() as f64).round() as i32
        };
        let ypx = |v: f64| {
            (a.y1 as f64 - (v - map.y.0) / (map.y.1 - map.y.0) * a.height() as f64).round() as i32
        };
        for v in &xm {
            self.path(
                vec![(xpx(*v), a.y0), (xpx(*v), a.y1)],
                GRID_MINOR.to_rgba(),
                1,
            )?;
        }
        for v in &ym {
            self.path(
                vec![(a.x0, ypx(*v)), (a.x1, ypx(*v))],
                GRID_MINOR.to_rgba(),
                1,
            )?;
        }
        for (v, _) in &xt {
            self.path(vec![(xpx(*v), a.y0), (xpx(*v), a.y1)], GRID.to_rgba(), 1)?;
        }
        for (v, _) in &yt {
            self.path(vec![(a.x0, ypx(*v)), (a.x1, ypx(*v))], GRID.to_rgba(), 1)?;
        }
        self.root.draw(&Rectangle::new(
            [(a.x0, a.y0), (a.x1, a.y1)],
            AXIS.stroke_width(1),
        ))?;
        for (v, label) in &xt {
            let x = xpx(*v);
            self.path(vec![(x, a.y1), (x, a.y1 + TICK_LEN)], AXIS.to_rgba(), 1)?;
            self.text(
                label,
                fonts.tick,
                TEXT,
                (x, a.y1 + TICK_LEN + 2),
                (HPos::Center, VPos::Top),
            )?;
        }
        for (v, label) in &yt {
            let y = ypx(*v);
            self.path(vec![(a.x0 - TICK_LEN, y), (a.x0, y)], AXIS.to_rgba(), 1)?;
            self.text(
                label,
                fonts.tick,
                TEXT,
                (a.x0 - TICK_LEN - 3, y),
                (HPos::Right, VPos::Center),
            )?;
        }
        if let Some((f, title)) = &chart.y2 {
            let (t, d) = nice_ticks(map.y.0 * f, map.y.1 * f, y_max);
            for v in t {
                let y = ypx(v / f);
                self.path(vec![(a.x1, y), (a.x1 + TICK_LEN, y)], AXIS.to_rgba(), 1)?;
                self.text(
                    &format_tick(v, d),
                    fonts.tick,
                    TEXT,
                    (a.x1 + TICK_LEN + 3, y),
                    (HPos::Left, VPos::Center),
                )?;
            }
            self.text(
                title,
                fonts.label,
                TEXT,
                (a.x1, a.y0 - 4),
                (HPos::Right, VPos::Bottom),
            )?;
        }
        self.text(
            &chart.y.title,
            fonts.label,
            TEXT,
            (a.x0, a.y0 - 4),
            (HPos::Left, VPos::Bottom),
        )?;
        let (_, tick_h) = self.text_size("0", fonts.tick)?;
        self.text(
            &chart.x.title,
            fonts.label,
            TEXT,
            ((a.x0 + a.x1) / 2, a.y1 + TICK_LEN + tick_h + PAD),
            (HPos::Center, VPos::Top),
        )?;
        Ok(())
    }
}

/// Pixel positions a legend must avoid, and the label boxes.
type Obstacles = (Vec<(f64, f64)>, Vec<Rect>);

/// Points on a circle at most 1 px apart.
fn ring_points(c: (f64, f64), r: f64, out: &mut Vec<(f64, f64)>) {
    let n = (std::f64::consts::TAU * r).ceil().max(8.0) as usize;
    for i in 0..n {
        let a = std::f64::consts::TAU * i as f64 / n as f64;
        out.push((c.0 + r * a.cos(), c.1 + r * a.sin()));
    }
}

/// The parts of a pixel polyline outside every box (grown by 3 px).
fn cut_out(run: &[(f64, f64)], boxes: &[Rect]) -> Vec<Vec<(f64, f64)>> {
    let mut pieces = vec![run.to_vec()];
    for b in boxes {
        let g = b.grow(3);
        let mut next = Vec::new();
        for piece in pieces {
            let mut dense = Vec::new();
            sample(&piece, &mut dense);
            let mut current: Vec<(f64, f64)> = Vec::new();
            for p in dense {
                if g.contains(p) {
                    if current.len() > 1 {
                        next.push(std::mem::take(&mut current));
                    }
                    current.clear();
                } else {
                    current.push(p);
                }
            }
            if current.len() > 1 {
                next.push(current);
            }
        }
        pieces = next;
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_even_and_labels_share_their_decimals() {
        let (t, d) = nice_ticks(2.8195, 2.8245, 8);
        let labels: Vec<String> = t.iter().map(|v| format_tick(*v, d)).collect();
        assert!(
            labels.iter().all(|l| l.len() == labels[0].len()),
            "{labels:?}"
        );
        let (t, d) = nice_ticks(0.0, 1200.0, 8);
        assert_eq!(format_tick(t[1], d), "200");
        assert_eq!(format_tick(-0.0001, 2), "0.00");
        assert_eq!(format_tick(-1.5, 1), "−1.5");
        assert_eq!(decade_label(-1), "0.1");
        assert_eq!(decade_label(-3), "0.001");
        assert_eq!(decade_label(3), "1000");
        assert_eq!(decade_label(-5), "10⁻⁵");
        assert_eq!(decade_range([0.004, 0.3]), (0.001, 1.0));
    }

    #[test]
    fn envelope_keeps_every_column_extreme_and_clipping_stays_inside() {
        // A fast oscillation: 100 samples per pixel column.
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| (i as f64 / 100.0, 50.0 + 40.0 * (i as f64 * 0.37).sin()))
            .collect();
        let e = envelope(&pts);
        assert!(e.len() <= 4 * 1000 + 4 && e.len() >= 2000, "{}", e.len());
        for col in 0..1000 {
            let full: Vec<f64> = pts
                .iter()
                .filter(|p| p.0.round() == col as f64)
                .map(|p| p.1)
                .collect();
            let thin: Vec<f64> = e
                .iter()
                .filter(|p| p.0.round() == col as f64)
                .map(|p| p.1)
                .collect();
            let mx = |v: &[f64]| v.iter().copied().fold(f64::MIN, f64::max);
            let mn = |v: &[f64]| v.iter().copied().fold(f64::MAX, f64::min);
            assert_eq!(
                (mx(&full), mn(&full)),
                (mx(&thin), mn(&thin)),
                "column {col}"
            );
        }
        let r = Rect::new(10, 10, 100, 100);
        let runs = clip_polyline(
            &[(0.0, 50.0), (50.0, 50.0), (50.0, 500.0), (60.0, 50.0)],
            &r,
        );
        assert_eq!(runs.len(), 2);
        assert!(runs.iter().flatten().all(|p| r.contains(*p)));
    }
}
