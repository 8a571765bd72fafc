//! Time series of a run (docs/model.md analyses 6 and 7): forward speed
//! with the 80 km/h crossing, frame displacements, tire loads, rear link
//! angle and pitch, one figure each plus an overview, for one trace or
//! several overlaid. Lines are drawn at full resolution; the style thins
//! them per pixel column.

use super::labels::{capitalised, label, with_unit};
use super::style::{
    colour, padded_range, save, Axis, Canvas, Chart, Draw, DrawResult, Fonts, LegendEntry, Rect,
    Series, Shape,
};
use anyhow::{bail, Context, Result};
use halfcar_core::record::{column_index, COLUMNS};
use halfcar_sim::trace::Trace;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// 80 km/h [m/s].
const V80: f64 = 80.0 / 3.6;
/// Length of the `overview_start` window [s].
const START_WINDOW: f64 = 5.0;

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
    y_title: String,
    lines: Vec<Line>,
    marks: Vec<Mark>,
    /// A dashed horizontal reference line and its legend label.
    level: Option<(f64, String)>,
    /// A right-hand axis showing the left value times a factor, and its title.
    secondary: Option<(f64, String)>,
}

impl Panel {
    /// The chart of this panel over the time range `x`.
    fn chart(&self, x: (f64, f64)) -> Chart {
        let ys = self
            .lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.1))
            .chain(self.level.as_ref().map(|l| l.0));
        let y = padded_range(ys, 0.06);
        let mut chart = Chart::new(
            &self.title,
            Axis::linear(x, "time [s]"),
            Axis::linear(y, &self.y_title),
        );
        chart.y2 = self.secondary.clone();
        if let Some((level, label)) = &self.level {
            let s = Series::reference(vec![(x.0, *level), (x.1, *level)]);
            chart.legend.push(LegendEntry::of(label, &s));
            chart.shapes.push(Shape::Line(s));
        }
        // One line alone needs no legend: the axis title names it.
        let legend = self.lines.len() > 1 || self.level.is_some();
        for line in &self.lines {
            let s = Series::data(line.points.clone(), line.colour);
            if legend {
                chart.legend.push(LegendEntry::of(&line.label, &s));
            }
            chart.shapes.push(Shape::Line(s));
        }
        for (i, mark) in self.marks.iter().enumerate() {
            let mut s = Series::reference(vec![(mark.x, y.0), (mark.x, y.1)]);
            s.colour = mark.colour.to_rgba();
            chart.shapes.push(Shape::Line(s));
            // Right of the line near the bottom (a rising speed leaves that
            // free), stacked upwards for several traces.
            chart.shapes.push(Shape::Label {
                at: (mark.x, y.0 + (0.05 + 0.09 * i as f64) * (y.1 - y.0)),
                text: mark.label.clone(),
                colour: mark.colour,
                offset: (8, -24),
            });
        }
        chart
    }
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

    fn draw<DB: DrawingBackend>(&self, canvas: &mut Canvas<'_, DB>) -> DrawResult<DB> {
        canvas.fonts = self.fonts;
        let rows = self.panels.len().div_ceil(self.columns);
        let (w, h) = (
            self.size.0 as i32 / self.columns as i32,
            self.size.1 as i32 / rows as i32,
        );
        for (i, panel) in self.panels.iter().enumerate() {
            let (r, c) = ((i / self.columns) as i32, (i % self.columns) as i32);
            let cell = Rect::new(c * w, r * h, (c + 1) * w, (r + 1) * h);
            canvas.chart(cell, &panel.chart(self.x_range))?;
        }
        Ok(())
    }
}

/// The columns a time-series figure needs, in display units.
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
            Ok(t.iter()
                .zip(&col(name)?[..rows])
                .map(|(&t, &v)| (t, f(v)))
                .collect())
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

/// The SI unit of a recorded column.
fn si_unit(column: &str) -> &'static str {
    column_index(column).map_or("", |i| COLUMNS[i].unit)
}

fn panel(title: &str, y_title: String, lines: Vec<Line>) -> Panel {
    Panel {
        title: title.into(),
        y_title,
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
    let line_label = |i: usize, what: &str| {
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
                label: line_label(i, what),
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

    let speed_label = label("speed");
    let mut speed = panel(
        &titled(&capitalised(speed_label)),
        with_unit(speed_label, "km/h"),
        lines(speed_label, &|p| &p.speed_kmh),
    );
    speed.secondary = Some((1.0 / 3.6, with_unit(speed_label, si_unit("speed"))));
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
    let x_label = label("q.x_f");
    let x_f = panel(
        &titled(&capitalised(x_label)),
        with_unit(x_label, si_unit("q.x_f")),
        lines(x_label, &|p| &p.x_f),
    );
    let y_label = format!("{} change", label("q.y_f"));
    let y_f = panel(
        &titled(&capitalised(&format!("{y_label} from the start"))),
        with_unit(&y_label, "mm"),
        lines(&y_label, &|p| &p.y_f_mm),
    );
    let beta_label = label("q.beta_R");
    let beta = panel(
        &titled(&format!(
            "{} (180° = pointing straight back)",
            capitalised(beta_label)
        )),
        with_unit(beta_label, "deg"),
        lines(beta_label, &|p| &p.beta_r_deg),
    );
    let pitch_label = label("q.theta_f");
    let pitch = panel(
        &titled(&format!("{} (nose up +)", capitalised(pitch_label))),
        with_unit(pitch_label, "deg"),
        lines(pitch_label, &|p| &p.pitch_deg),
    );
    let force_name = ["normal_force_F", "normal_force_R"];
    let force_lines = |axle: usize| lines(label(force_name[axle]), &|p| &p.force[axle]);
    let forces = if single {
        let mut front = force_lines(0);
        let mut rear = force_lines(1);
        rear[0].colour = colour(1);
        front.append(&mut rear);
        vec![panel(
            &titled("Tire loads"),
            with_unit("tire load", si_unit("normal_force_F")),
            front,
        )]
    } else {
        let mk = |axle: usize| {
            let l = label(force_name[axle]);
            panel(
                &titled(&capitalised(l)),
                with_unit(l, si_unit(force_name[axle])),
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
    let figures = build(traces, note)?;
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create output folder {}", out_dir.display()))?;
    let mut written = Vec::new();
    for (name, figure) in figures {
        written.extend(save(&figure, &out_dir.join(format!("{prefix}{name}.png")))?);
    }
    Ok(written)
}

/// Every figure of [`time_series_with`], by file stem.
fn build(traces: &[(&str, &Trace)], note: &str) -> Result<Vec<(&'static str, Figure)>> {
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
    let mut out = Vec::new();
    for (name, panels) in singles {
        let rows = panels.len() as u32;
        let size = (1200, 560 * rows.max(1) + 40 * (rows == 1) as u32);
        let figure = Figure {
            panels,
            columns: 1,
            size,
            x_range,
            fonts: Fonts::NORMAL,
        };
        out.push((name, figure));
    }
    let overview_size = (1800, 1500);
    let figure = Figure {
        panels: overview,
        columns: 2,
        size: overview_size,
        x_range,
        fonts: Fonts::SMALL,
    };
    out.push(("overview", figure));
    // The start, where the transients are, when a long run would squeeze it.
    if x_range.1 - x_range.0 > 2.0 * START_WINDOW {
        let start = prepare(x_range.0 + START_WINDOW)?;
        let note = if note.is_empty() {
            format!("first {START_WINDOW} s")
        } else {
            format!("{note}, first {START_WINDOW} s")
        };
        let (_, panels) = figures(&start, &note);
        let figure = Figure {
            panels,
            columns: 2,
            size: overview_size,
            x_range: span(&start),
            fonts: Fonts::SMALL,
        };
        out.push(("overview_start", figure));
    }
    Ok(out)
}

/// The figures of `traces` (as [`time_series_with`] draws them) for the tests.
#[cfg(test)]
pub(crate) fn figures_for_test(
    traces: &[(&str, &Trace)],
    note: &str,
) -> Vec<(&'static str, impl Draw)> {
    build(traces, note).unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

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
