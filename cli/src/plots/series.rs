//! Time series of a run (MODEL.md analysis 6 and 7): forward speed with the
//! 80 km/h crossing, frame displacements, tire normal forces, rear link
//! angle and pitch, one figure each plus an overview, for one trace or
//! several overlaid.

use super::figure::{
    colour, legend_corner, padded_range, save_png, save_svg, text, ticks, Draw, DrawResult, Fonts,
};
use anyhow::{bail, Context, Result};
use halfcar_sim::trace::Trace;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// 80 km/h [m/s].
const V80: f64 = 80.0 / 3.6;
/// Length of the `overview_start` window [s].
const START_WINDOW: f64 = 5.0;
/// Points per plotted line at most (min/max pairs, see [`decimate`]).
const MAX_POINTS: usize = 4000;

/// Reduce `(x, y)` to at most `max_points` points for plotting, keeping the
/// envelope: the rows are cut into `max_points / 2` equal buckets and each
/// bucket gives its minimum and maximum, in time order. Non-finite points
/// are dropped. Short series are returned whole.
pub fn decimate(x: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    let finite = |i: usize| x[i].is_finite() && y[i].is_finite();
    if n <= max_points.max(4) {
        return (0..n)
            .filter(|&i| finite(i))
            .map(|i| (x[i], y[i]))
            .collect();
    }
    let buckets = (max_points / 2).max(2);
    let size = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for start in (0..n).step_by(size) {
        let end = (start + size).min(n);
        let mut lo: Option<usize> = None;
        let mut hi: Option<usize> = None;
        for i in (start..end).filter(|&i| finite(i)) {
            if lo.is_none_or(|j| y[i] < y[j]) {
                lo = Some(i);
            }
            if hi.is_none_or(|j| y[i] > y[j]) {
                hi = Some(i);
            }
        }
        if let (Some(a), Some(b)) = (lo, hi) {
            let (a, b) = (a.min(b), a.max(b));
            out.push((x[a], y[a]));
            if b != a {
                out.push((x[b], y[b]));
            }
        }
    }
    out
}

/// First upward crossing of `level` by `v(t)`, linearly interpolated
/// between the two rows around it (as `simulate` reports it).
pub fn crossing_time(t: &[f64], v: &[f64], level: f64) -> Option<f64> {
    let n = t.len().min(v.len());
    (1..n).find_map(|i| {
        let (v0, v1) = (v[i - 1], v[i]);
        (v0 < level && v1 >= level).then(|| t[i - 1] + (level - v0) / (v1 - v0) * (t[i] - t[i - 1]))
    })
}

/// One plotted line.
#[derive(Clone)]
struct Line {
    label: String,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
}

/// A vertical marker line with a label.
#[derive(Clone)]
struct Mark {
    x: f64,
    label: String,
    colour: RGBColor,
}

/// One set of axes.
#[derive(Clone)]
struct Panel {
    title: String,
    y_desc: String,
    lines: Vec<Line>,
    marks: Vec<Mark>,
    /// A dashed horizontal reference line and its legend label.
    level: Option<(f64, String)>,
    /// A right-hand axis showing the left value times a factor.
    secondary: Option<(f64, String)>,
}

/// Panels in a grid, sharing the time axis range.
struct Figure {
    panels: Vec<Panel>,
    columns: usize,
    size: (u32, u32),
    x_range: (f64, f64),
    fonts: Fonts,
}

impl Draw for Figure {
    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let rows = self.panels.len().div_ceil(self.columns);
        let areas = root.split_evenly((rows, self.columns));
        for (panel, area) in self.panels.iter().zip(&areas) {
            draw_panel(area, panel, self.x_range, self.fonts)?;
        }
        Ok(())
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    x: (f64, f64),
    fonts: Fonts,
) -> DrawResult<DB> {
    let ys = panel
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .chain(panel.level.as_ref().map(|l| l.0));
    let y = padded_range(ys, 0.06);
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&panel.title, text(fonts.title))
        .margin(12)
        .margin_right(if panel.secondary.is_some() { 12 } else { 28 })
        .x_label_area_size(fonts.label * 5 / 2 + fonts.tick)
        .y_label_area_size(fonts.label * 2 + fonts.tick * 4);
    if panel.secondary.is_some() {
        builder.right_y_label_area_size(fonts.label * 2 + fonts.tick * 3);
    }
    let chart = builder.build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    let mut chart = chart.set_secondary_coord(x.0..x.1, {
        let f = panel.secondary.as_ref().map_or(1.0, |s| s.0);
        (y.0 * f)..(y.1 * f)
    });
    chart
        .configure_mesh()
        .x_desc("time t [s]")
        .y_desc(&panel.y_desc)
        .x_label_formatter(&ticks(x.1 - x.0))
        .y_label_formatter(&ticks(y.1 - y.0))
        .label_style(text(fonts.tick))
        .axis_desc_style(text(fonts.label))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()?;
    if let Some((_, desc)) = &panel.secondary {
        chart
            .configure_secondary_axes()
            .y_desc(desc)
            .y_label_formatter(&ticks(
                (y.1 - y.0) * panel.secondary.as_ref().map_or(1.0, |s| s.0),
            ))
            .label_style(text(fonts.tick))
            .axis_desc_style(text(fonts.label))
            .draw()?;
    }
    if let Some((level, label)) = &panel.level {
        let grey = RGBColor(110, 110, 110);
        chart
            .draw_series(DashedLineSeries::new(
                [(x.0, *level), (x.1, *level)],
                10,
                6,
                grey.stroke_width(2),
            ))?
            .label(label)
            .legend(move |(px, py)| {
                PathElement::new([(px, py), (px + 24, py)], grey.stroke_width(2))
            });
    }
    for line in &panel.lines {
        let c = line.colour;
        chart
            .draw_series(LineSeries::new(
                line.points.iter().copied(),
                c.stroke_width(2),
            ))?
            .label(&line.label)
            .legend(move |(px, py)| PathElement::new([(px, py), (px + 24, py)], c.stroke_width(3)));
    }
    for (i, mark) in panel.marks.iter().enumerate() {
        let style = mark.colour.stroke_width(2);
        chart.draw_series(DashedLineSeries::new(
            [(mark.x, y.0), (mark.x, y.1)],
            6,
            4,
            style,
        ))?;
        // Labels right of the line near the bottom (a rising speed leaves
        // that free), stacked upwards for several traces; left of the line
        // when the text would run past the right edge.
        let label = text(fonts.tick).color(&mark.colour);
        let (w_px, _) = chart
            .plotting_area()
            .estimate_text_size(&mark.label, &label)?;
        let (plot_w, _) = chart.plotting_area().dim_in_pixel();
        let per_px = (x.1 - x.0) / plot_w.max(1) as f64;
        let gap = 8.0 * per_px;
        let fits = mark.x + gap + w_px as f64 * per_px < x.1;
        let tx = if fits {
            mark.x + gap
        } else {
            mark.x - gap - w_px as f64 * per_px
        };
        let at = (tx, y.0 + (0.12 + 0.07 * i as f64) * (y.1 - y.0));
        chart.draw_series(std::iter::once(Text::new(mark.label.clone(), at, label)))?;
    }
    let corner = legend_corner(panel.lines.iter().map(|l| l.points.as_slice()), x, y);
    chart
        .configure_series_labels()
        .position(corner)
        .label_font(text(fonts.tick))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .draw()?;
    Ok(())
}

/// The columns a time-series figure needs, decimated.
struct Prepared {
    time: (f64, f64),
    speed_kmh: Vec<(f64, f64)>,
    t80: Option<f64>,
    x_f: Vec<(f64, f64)>,
    y_f_mm: Vec<(f64, f64)>,
    force: [Vec<(f64, f64)>; 2],
    beta_r_deg: Vec<(f64, f64)>,
    pitch_deg: Vec<(f64, f64)>,
}

impl Prepared {
    /// The rows of `trace` with `time <= until` (all rows for infinity).
    fn new(trace: &Trace, until: f64) -> Result<Prepared> {
        let col = |name: &str| {
            trace
                .column(name)
                .with_context(|| format!("the trace has no column `{name}`"))
        };
        let t_all = col("time")?;
        if t_all.len() < 2 {
            bail!(
                "the trace has {} rows; a time series needs at least 2",
                t_all.len()
            );
        }
        let rows = t_all.partition_point(|&t| t <= until).max(2);
        let t = &t_all[..rows];
        let scaled = |name: &str, f: &dyn Fn(f64) -> f64| -> Result<Vec<(f64, f64)>> {
            let y: Vec<f64> = col(name)?[..rows].iter().map(|&v| f(v)).collect();
            Ok(decimate(t, &y, MAX_POINTS))
        };
        let speed = &col("speed")?[..rows];
        let y0 = col("q.y_f")?[0];
        Ok(Prepared {
            time: (t[0], t[rows - 1]),
            speed_kmh: scaled("speed", &|v| v * 3.6)?,
            t80: crossing_time(t, speed, V80),
            x_f: scaled("q.x_f", &|v| v)?,
            y_f_mm: scaled("q.y_f", &|v| (v - y0) * 1e3)?,
            force: [
                scaled("normal_force_F", &|v| v)?,
                scaled("normal_force_R", &|v| v)?,
            ],
            beta_r_deg: scaled("q.beta_R", &|v| v.to_degrees())?,
            pitch_deg: scaled("q.theta_f", &|v| v.to_degrees())?,
        })
    }
}

fn panel(title: &str, y_desc: &str, lines: Vec<Line>) -> Panel {
    Panel {
        title: title.into(),
        y_desc: y_desc.into(),
        lines,
        marks: Vec::new(),
        level: None,
        secondary: None,
    }
}

/// Build every panel for `traces` (one trace: per-channel colours; several:
/// one colour per trace). Returns `(file stem, panels of that figure)` and the
/// panels of the overview.
fn figures(
    traces: &[(&str, Prepared)],
    note: &str,
) -> (Vec<(&'static str, Vec<Panel>)>, Vec<Panel>) {
    let single = traces.len() == 1;
    let label = |i: usize, what: &str| {
        if single {
            what.to_string()
        } else {
            traces[i].0.to_string()
        }
    };
    let lines = |what: &str, get: &dyn Fn(&Prepared) -> &Vec<(f64, f64)>| -> Vec<Line> {
        traces
            .iter()
            .enumerate()
            .map(|(i, (_, p))| Line {
                label: label(i, what),
                colour: colour(i),
                points: get(p).clone(),
            })
            .collect()
    };
    let titled = |t: &str| {
        if note.is_empty() {
            t.to_string()
        } else {
            format!("{t} — {note}")
        }
    };

    let mut speed = panel(
        &titled("Forward speed ẋ_f"),
        "speed [km/h]",
        lines("ẋ_f", &|p| &p.speed_kmh),
    );
    speed.secondary = Some((1.0 / 3.6, "speed [m/s]".into()));
    speed.level = Some((80.0, "80 km/h".into()));
    speed.marks = traces
        .iter()
        .enumerate()
        .filter_map(|(i, (name, p))| {
            p.t80.map(|t| Mark {
                x: t,
                label: if single {
                    format!("80 km/h at t = {t:.3} s")
                } else {
                    format!("{name}: 80 km/h at {t:.3} s")
                },
                colour: colour(i),
            })
        })
        .collect();
    let x_f = panel(
        &titled("Horizontal frame displacement"),
        "x_f [m]",
        lines("x_f", &|p| &p.x_f),
    );
    let y_f = panel(
        &titled("Vertical frame displacement"),
        "y_f − y_f(0) [mm]",
        lines("y_f − y_f(0)", &|p| &p.y_f_mm),
    );
    let beta = panel(
        &titled("Rear link angle"),
        "β_R [deg]",
        lines("β_R", &|p| &p.beta_r_deg),
    );
    let pitch = panel(
        &titled("Frame pitch (nose up +)"),
        "θ_f [deg]",
        lines("θ_f", &|p| &p.pitch_deg),
    );
    let force_lines = |axle: usize| lines(["F_n,F", "F_n,R"][axle], &|p| &p.force[axle]);
    let forces = if single {
        let mut front = force_lines(0);
        let mut rear = force_lines(1);
        front[0].label = "front F_n,F".into();
        rear[0].label = "rear F_n,R".into();
        rear[0].colour = colour(1);
        front.append(&mut rear);
        vec![panel(
            &titled("Tire normal forces"),
            "normal force [N]",
            front,
        )]
    } else {
        let mk = |axle: usize| {
            panel(
                &titled(["Front tire normal force", "Rear tire normal force"][axle]),
                ["F_n,F [N]", "F_n,R [N]"][axle],
                force_lines(axle),
            )
        };
        vec![mk(0), mk(1)]
    };
    let mut overview = vec![speed.clone(), x_f.clone(), y_f.clone(), beta.clone()];
    overview.extend(forces.iter().cloned());
    if single {
        overview.push(pitch.clone());
    }
    (
        vec![
            ("speed", vec![speed]),
            ("x_f", vec![x_f]),
            ("y_f", vec![y_f]),
            ("normal_forces", forces),
            ("beta_R", vec![beta]),
            ("pitch", vec![pitch]),
        ],
        overview,
    )
}

/// Figures of one simulate trace, written to `out_dir` as
/// `{prefix}{name}.png` and `.svg` for `name` in `speed` (km/h left, m/s
/// right, 80 km/h crossing marked), `x_f` [m], `y_f` (y_f − y_f(0) [mm]),
/// `normal_forces` [N], `beta_R` (rear link angle [deg]), `pitch` [deg],
/// `overview` (all in one) and, for runs longer than 10 s, `overview_start`
/// (the first 5 s, where the transients are). Returns the files written.
#[cfg(test)]
pub fn time_series(trace: &Trace, out_dir: &Path, prefix: &str) -> Result<Vec<PathBuf>> {
    time_series_with(&[("", trace)], out_dir, prefix, "")
}

/// The same figures comparing several traces, one colour per trace, labelled
/// by the given names (e.g. `[("wings off", &a), ("wings on", &b)]`).
#[cfg(test)]
pub fn time_series_compare(
    traces: &[(&str, &Trace)],
    out_dir: &Path,
    prefix: &str,
) -> Result<Vec<PathBuf>> {
    time_series_with(traces, out_dir, prefix, "")
}

/// [`time_series_compare`] with `note` appended to every panel title (e.g.
/// "wings on"); with one trace it gives the [`time_series`] figures.
pub fn time_series_with(
    traces: &[(&str, &Trace)],
    out_dir: &Path,
    prefix: &str,
    note: &str,
) -> Result<Vec<PathBuf>> {
    if traces.is_empty() {
        bail!("no trace to plot");
    }
    let prepare = |until: f64| {
        traces
            .iter()
            .map(|(name, t)| {
                Prepared::new(t, until)
                    .map(|p| (*name, p))
                    .with_context(|| format!("trace `{name}`"))
            })
            .collect::<Result<Vec<_>>>()
    };
    let span = |prepared: &[(&str, Prepared)]| {
        let r = prepared
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |r, (_, p)| {
                (r.0.min(p.time.0), r.1.max(p.time.1))
            });
        if r.1 > r.0 {
            r
        } else {
            (r.0, r.0 + 1.0)
        }
    };
    let prepared = prepare(f64::INFINITY)?;
    let x_range = span(&prepared);
    let (singles, overview) = figures(&prepared, note);
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create output folder {}", out_dir.display()))?;
    let mut written = Vec::new();
    let mut save = |name: &str, figure: Figure| -> Result<()> {
        for (ext, png) in [("png", true), ("svg", false)] {
            let path = out_dir.join(format!("{prefix}{name}.{ext}"));
            if png {
                save_png(&figure, &path)?;
            } else {
                save_svg(&figure, &path)?;
            }
            written.push(path);
        }
        Ok(())
    };
    for (name, panels) in singles {
        let rows = panels.len() as u32;
        let size = (1200, 560 * rows.max(1) + 40 * (rows == 1) as u32);
        save(
            name,
            Figure {
                panels,
                columns: 1,
                size,
                x_range,
                fonts: Fonts::NORMAL,
            },
        )?;
    }
    let overview_size = (1800, 1500);
    save(
        "overview",
        Figure {
            panels: overview,
            columns: 2,
            size: overview_size,
            x_range,
            fonts: Fonts::SMALL,
        },
    )?;
    // The start, where the transients are, when a long run would squeeze it.
    if x_range.1 - x_range.0 > 2.0 * START_WINDOW {
        let start = prepare(x_range.0 + START_WINDOW)?;
        let note = if note.is_empty() {
            format!("first {START_WINDOW} s")
        } else {
            format!("{note}, first {START_WINDOW} s")
        };
        let (_, panels) = figures(&start, &note);
        let x_range = span(&start);
        save(
            "overview_start",
            Figure {
                panels,
                columns: 2,
                size: overview_size,
                x_range,
                fonts: Fonts::SMALL,
            },
        )?;
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimate_keeps_short_series_and_the_envelope_of_long_ones() {
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        assert_eq!(decimate(&x, &x, 100).len(), 10);
        // A fast oscillation under a slow ramp: the extremes must survive.
        let n = 60_000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
        let y: Vec<f64> = t.iter().map(|&t| t + (900.0 * t).sin()).collect();
        let d = decimate(&t, &y, 1000);
        assert!(d.len() <= 1000 && d.len() > 900, "{} points", d.len());
        let max = |v: &mut dyn Iterator<Item = f64>| v.fold(f64::NEG_INFINITY, f64::max);
        let min = |v: &mut dyn Iterator<Item = f64>| v.fold(f64::INFINITY, f64::min);
        assert_eq!(max(&mut d.iter().map(|p| p.1)), max(&mut y.iter().copied()));
        assert_eq!(min(&mut d.iter().map(|p| p.1)), min(&mut y.iter().copied()));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "time order");
        // Non-finite points are dropped.
        let mut z = y.clone();
        z[5] = f64::NAN;
        assert!(decimate(&t[..10], &z[..10], 100).len() == 9);
    }

    #[test]
    fn crossing_is_interpolated_within_the_row() {
        // v = 2 t crosses 3 at t = 1.5 exactly, between rows 1.0 and 2.0.
        let t = [0.0, 1.0, 2.0, 3.0];
        let v = [0.0, 2.0, 4.0, 6.0];
        assert!((crossing_time(&t, &v, 3.0).unwrap() - 1.5).abs() < 1e-12);
        assert_eq!(crossing_time(&t, &v, 7.0), None);
        // Only upward crossings count.
        assert_eq!(crossing_time(&t, &[5.0, 4.0, 2.0, 1.0], 3.0), None);
    }
}
