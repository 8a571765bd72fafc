//! The car drawn to scale (equal axis scaling) in a pose: frame, links,
//! wheels, tire belts, wings, road (MODEL.md "Bodies and kinematics").

use super::figure::{legend_corner, save_png, text, ticks, Draw, DrawResult, Fonts};
use anyhow::{bail, Result};
use halfcar_core::coords::{Axle, NQ, THETA_F, X_F, Y_F};
use halfcar_core::Model;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::cell::Cell;
use std::path::Path;

type V2 = [f64; 2];

/// Rim radius as a fraction of the tire radius `r0` (drawing only).
const RIM_FRACTION: f64 = 0.6;

/// Colours of the car's parts (bold pose).
const FRAME: RGBColor = RGBColor(31, 80, 160);
const LINK: RGBColor = RGBColor(230, 120, 0);
const RIM: RGBColor = RGBColor(90, 90, 90);
/// The tire belt colour; used for nothing else near a tire (the tests look for it).
pub(crate) const TIRE: RGBColor = RGBColor(20, 140, 80);
pub(crate) const WING: RGBColor = RGBColor(170, 30, 120);
pub(crate) const ROAD: RGBColor = RGBColor(60, 60, 60);
const GROUND: RGBColor = RGBColor(222, 214, 196);

/// The points of the car at one `q`, computed from MODEL.md's formulas:
/// hinge `H_k = r_f + R(theta_f) h_k`, hub `W_k = H_k + l_k (cos beta_k,
/// sin beta_k)`, tire centre `(W_k.x, y_tk)`, wing `P_k = r_f + R(theta_f) w_k`.
/// Per-axle arrays are `[front, rear]`; positions in metres, angles in rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarPoints {
    /// Frame centre of mass `r_f`.
    pub com: V2,
    /// Frame pitch `theta_f`.
    pub pitch: f64,
    /// Link hinges `H_k`.
    pub hinge: [V2; 2],
    /// Hubs `W_k` (wheel centres).
    pub hub: [V2; 2],
    /// Tire belt centres `(W_k.x, y_tk)`.
    pub tire: [V2; 2],
    /// Wheel angles `theta_wk`.
    pub wheel_angle: [f64; 2],
    /// Tire belt angles `theta_tk`.
    pub tire_angle: [f64; 2],
    /// Wing positions `P_k`.
    pub wing: [V2; 2],
    /// Wings on.
    pub wings: bool,
    /// Tire radius `r0`.
    pub r0: f64,
}

impl CarPoints {
    /// The points of `model`'s car at `q`.
    pub fn new(model: &Model, q: &[f64; NQ]) -> CarPoints {
        let p = model.params();
        let (s, c) = q[THETA_F].sin_cos();
        let com = [q[X_F], q[Y_F]];
        let body = |w: V2| [com[0] + c * w[0] - s * w[1], com[1] + s * w[0] + c * w[1]];
        let hinge = [body([p.h_f_x, p.h_f_y]), body([p.h_r_x, p.h_r_y])];
        let length = [p.l_f, p.l_r];
        let hub = Axle::ALL.map(|a| {
            let (i, b) = (a.index(), q[a.link()]);
            [
                hinge[i][0] + length[i] * b.cos(),
                hinge[i][1] + length[i] * b.sin(),
            ]
        });
        CarPoints {
            com,
            pitch: q[THETA_F],
            hinge,
            hub,
            tire: Axle::ALL.map(|a| [hub[a.index()][0], q[a.tire_height()]]),
            wheel_angle: Axle::ALL.map(|a| q[a.wheel()]),
            tire_angle: Axle::ALL.map(|a| q[a.tire_angle()]),
            wing: [body([p.w_f_x, p.w_f_y]), body([p.w_r_x, p.w_r_y])],
            wings: p.wings,
            r0: p.r0,
        }
    }

    /// A point fixed in the frame at `w` (frame coordinates) [m].
    pub fn frame_point(&self, w: V2) -> V2 {
        let (s, c) = self.pitch.sin_cos();
        [
            self.com[0] + c * w[0] - s * w[1],
            self.com[1] + s * w[0] + c * w[1],
        ]
    }

    /// Body side outline (a formula-student tub with roll hoop), in frame
    /// coordinates, sized from the hinge positions. Drawing only.
    fn outline_local(&self, model: &Model) -> Vec<V2> {
        let p = model.params();
        let (xr, xf) = (p.h_r_x, p.h_f_x);
        vec![
            [xr - 0.12, -0.11],
            [xf + 0.32, -0.10],
            [xf + 0.50, -0.06],
            [xf + 0.30, 0.05],
            [0.15, 0.14],
            [-0.08, 0.14],
            [-0.20, 0.40],
            [-0.27, 0.40],
            [-0.30, 0.16],
            [xr - 0.12, 0.12],
        ]
    }

    /// Where the wing's strut meets the body (frame coordinates).
    fn strut_root_local(&self, model: &Model, axle: usize) -> V2 {
        let p = model.params();
        match axle {
            0 => [p.h_f_x + 0.30, -0.08],
            _ => [p.h_r_x - 0.10, 0.12],
        }
    }

    /// Every point the drawing uses: for the picture bounds and for
    /// [`mode_scale`].
    fn drawn_points(&self, model: &Model) -> Vec<V2> {
        let mut pts = vec![self.com];
        pts.extend(self.hinge);
        pts.extend(self.hub);
        pts.extend(self.tire);
        for k in 0..2 {
            let (rim, r0) = (RIM_FRACTION * self.r0, self.r0);
            let (tw, tt) = (self.wheel_angle[k], self.tire_angle[k]);
            pts.push([
                self.hub[k][0] + rim * tw.cos(),
                self.hub[k][1] + rim * tw.sin(),
            ]);
            pts.push([
                self.tire[k][0] + r0 * tt.cos(),
                self.tire[k][1] + r0 * tt.sin(),
            ]);
        }
        pts.extend(
            self.outline_local(model)
                .into_iter()
                .map(|w| self.frame_point(w)),
        );
        if self.wings {
            pts.extend(self.wing);
        }
        pts
    }

    /// Bounding box `(x0, x1, y0, y1)` of the drawing [m], tires included.
    fn bounds(&self, model: &Model) -> (f64, f64, f64, f64) {
        let mut b = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        let mut add = |p: V2| {
            b = (b.0.min(p[0]), b.1.max(p[0]), b.2.min(p[1]), b.3.max(p[1]));
        };
        for p in self.drawn_points(model) {
            add(p);
        }
        for t in self.tire {
            add([t[0] - self.r0, t[1] - self.r0]);
            add([t[0] + self.r0, t[1] + self.r0]);
        }
        if self.wings {
            for w in self.wing {
                add([w[0] - 0.15, w[1] - 0.05]);
                add([w[0] + 0.15, w[1] + 0.05]);
            }
        }
        b
    }
}

/// How a pose is drawn.
#[derive(Clone, Copy)]
struct PoseStyle {
    /// Opacity of every colour (1 = bold).
    alpha: f64,
    /// Legend entries for this pose.
    legend: bool,
}

/// Pixel mapping of a drawn car picture: backend pixel = origin + scale·(x, −y).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct PixelMap {
    /// Pixel of the point (0, 0).
    pub origin: (f64, f64),
    /// Pixels per metre along x and along y.
    pub scale: (f64, f64),
}

impl PixelMap {
    #[cfg(test)]
    pub fn pixel(&self, p: V2) -> (f64, f64) {
        (
            self.origin.0 + self.scale.0 * p[0],
            self.origin.1 - self.scale.1 * p[1],
        )
    }
}

/// A picture of one or more poses of the car.
struct CarPicture<'a> {
    model: &'a Model,
    /// `(points, style)` drawn in order (faint first).
    poses: Vec<(CarPoints, PoseStyle)>,
    road: &'a dyn Fn(f64) -> f64,
    title: String,
    /// Extra legend line (e.g. "faint: equilibrium").
    note: Option<String>,
    /// Filled in while drawing.
    map: Cell<PixelMap>,
}

impl CarPicture<'_> {
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let mut b = self.poses.iter().map(|(p, _)| p.bounds(self.model)).fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |a, b| (a.0.min(b.0), a.1.max(b.1), a.2.min(b.2), a.3.max(b.3)),
        );
        // Room for the ground under the car and the road at its height.
        let road_lo = (0..=50)
            .map(|i| (self.road)(b.0 + (b.1 - b.0) * i as f64 / 50.0))
            .fold(f64::INFINITY, f64::min);
        b.2 = b.2.min(road_lo) - 0.08;
        let pad = 0.06;
        (b.0 - pad, b.1 + pad, b.2, b.3 + pad)
    }
}

impl Draw for CarPicture<'_> {
    fn size(&self) -> (u32, u32) {
        (1400, 760)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let fonts = Fonts::NORMAL;
        let area = root.titled(&self.title, text(fonts.title))?;
        let setup = |b: &mut ChartBuilder<'_, '_, DB>| {
            b.margin(16)
                .margin_top(8)
                .margin_right(36)
                .x_label_area_size(fonts.label * 2 + fonts.tick + 10)
                .y_label_area_size(fonts.label * 2 + fonts.tick * 3);
        };
        // Equal axis scaling: measure the plotting area, then widen the
        // narrower range so that one metre has the same pixels both ways.
        let (pw, ph) = {
            let mut b = ChartBuilder::on(&area);
            setup(&mut b);
            let probe = b.build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
            probe.plotting_area().dim_in_pixel()
        };
        let (x0, x1, y0, y1) = self.bounds();
        let s = (pw as f64 / (x1 - x0)).min(ph as f64 / (y1 - y0));
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (hx, hy) = (0.5 * pw as f64 / s, 0.5 * ph as f64 / s);
        let (x0, x1, y0, y1) = (cx - hx, cx + hx, cy - hy, cy + hy);
        let mut b = ChartBuilder::on(&area);
        setup(&mut b);
        let mut chart = b.build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .x_label_formatter(&ticks(x1 - x0))
            .y_label_formatter(&ticks(y1 - y0))
            .label_style(text(fonts.tick))
            .axis_desc_style(text(fonts.label))
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()?;
        let o = chart.backend_coord(&(0.0, 0.0));
        let e = chart.backend_coord(&(1.0, 1.0));
        self.map.set(PixelMap {
            origin: (o.0 as f64, o.1 as f64),
            scale: ((e.0 - o.0) as f64, (o.1 - e.1) as f64),
        });

        // Ground and road.
        let road: Vec<(f64, f64)> = (0..=400)
            .map(|i| {
                let x = x0 + (x1 - x0) * i as f64 / 400.0;
                (x, (self.road)(x))
            })
            .collect();
        let mut ground = road.clone();
        ground.extend([(x1, y0), (x0, y0)]);
        chart.draw_series(std::iter::once(Polygon::new(ground, GROUND.filled())))?;
        chart
            .draw_series(LineSeries::new(road, ROAD.stroke_width(3)))?
            .label("road")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 24, y)], ROAD.stroke_width(3)));

        for (pose, style) in &self.poses {
            draw_pose(&mut chart, self.model, pose, *style, s)?;
        }
        if let Some(note) = &self.note {
            let faint = FRAME.mix(0.3);
            chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
                .label(note)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 24, y)], faint.stroke_width(4))
                });
        }
        let pts: Vec<(f64, f64)> = self
            .poses
            .iter()
            .flat_map(|(p, _)| {
                let mut v: Vec<(f64, f64)> = p
                    .drawn_points(self.model)
                    .into_iter()
                    .map(|q| (q[0], q[1]))
                    .collect();
                for t in p.tire {
                    for k in 0..8 {
                        let a = k as f64 * std::f64::consts::FRAC_PI_4;
                        v.push((t[0] + p.r0 * a.cos(), t[1] + p.r0 * a.sin()));
                    }
                }
                v
            })
            .collect();
        chart
            .configure_series_labels()
            .position(legend_corner([pts.as_slice()], (x0, x1), (y0, y1)))
            .label_font(text(fonts.tick))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(160, 160, 160))
            .draw()?;
        Ok(())
    }
}

type CarChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Draw one pose. `px_per_m` converts radii to pixels.
fn draw_pose<DB: DrawingBackend>(
    chart: &mut CarChart<'_, DB>,
    model: &Model,
    car: &CarPoints,
    style: PoseStyle,
    px_per_m: f64,
) -> DrawResult<DB> {
    let a = style.alpha;
    let pt = |p: V2| (p[0], p[1]);
    let radius = |m: f64| (m * px_per_m).round().max(1.0) as i32;
    let label = |series: &mut SeriesAnno<'_, DB>, text: &str, colour: RGBAColor, width: u32| {
        if style.legend {
            series.label(text).legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 24, y)], colour.stroke_width(width))
            });
        }
    };

    // Body outline and the frame line rear hinge → CoM → front hinge.
    let outline: Vec<(f64, f64)> = car
        .outline_local(model)
        .into_iter()
        .map(|w| pt(car.frame_point(w)))
        .collect();
    chart.draw_series(std::iter::once(Polygon::new(
        outline.clone(),
        FRAME.mix(0.10 * a).filled(),
    )))?;
    let mut closed = outline;
    closed.push(closed[0]);
    chart.draw_series(std::iter::once(PathElement::new(
        closed,
        FRAME.mix(0.6 * a).stroke_width(2),
    )))?;
    let s = chart.draw_series(std::iter::once(PathElement::new(
        vec![pt(car.hinge[1]), pt(car.com), pt(car.hinge[0])],
        FRAME.mix(a).stroke_width(5),
    )))?;
    label(s, "frame: rear hinge – CoM – front hinge", FRAME.mix(a), 5);

    if car.wings {
        let mut drew = false;
        for k in 0..2 {
            let root = car.frame_point(car.strut_root_local(model, k));
            chart.draw_series(std::iter::once(PathElement::new(
                vec![pt(root), pt(car.wing[k])],
                WING.mix(0.6 * a).stroke_width(2),
            )))?;
            // A flat plate of 0.28 m chord, trailing edge 8° up (as for
            // downforce), fixed in the frame.
            let (sn, cs) = (car.pitch - 8f64.to_radians()).sin_cos();
            let half = 0.14;
            let w = car.wing[k];
            let s = chart.draw_series(std::iter::once(PathElement::new(
                vec![
                    (w[0] - half * cs, w[1] - half * sn),
                    (w[0] + half * cs, w[1] + half * sn),
                ],
                WING.mix(a).stroke_width(6),
            )))?;
            if !drew {
                label(s, "wings at w_F, w_R", WING.mix(a), 6);
                drew = true;
            }
        }
    }

    // Links, hinges.
    let s = chart.draw_series((0..2).map(|k| {
        PathElement::new(
            vec![pt(car.hinge[k]), pt(car.hub[k])],
            LINK.mix(a).stroke_width(6),
        )
    }))?;
    label(s, "suspension links (hinge → hub)", LINK.mix(a), 6);
    chart.draw_series((0..2).map(|k| Circle::new(pt(car.hinge[k]), 6, LINK.mix(a).filled())))?;

    // Tire belts: circle of radius r0 around (hub.x, y_t) and a mark at theta_t.
    let tire = TIRE.mix(a);
    let s = chart.draw_series(
        (0..2).map(|k| Circle::new(pt(car.tire[k]), radius(car.r0), tire.stroke_width(4))),
    )?;
    label(s, "tire belt (radius r0), mark at θ_t", tire, 4);
    chart.draw_series((0..2).map(|k| {
        let (sn, cs) = car.tire_angle[k].sin_cos();
        let c = car.tire[k];
        let (r_in, r_out) = (0.72 * car.r0, car.r0);
        PathElement::new(
            vec![
                (c[0] + r_in * cs, c[1] + r_in * sn),
                (c[0] + r_out * cs, c[1] + r_out * sn),
            ],
            tire.stroke_width(5),
        )
    }))?;

    // Wheels: rim circle around the hub and a spoke at theta_w.
    let rim_r = RIM_FRACTION * car.r0;
    let rim = RIM.mix(a);
    let s = chart.draw_series(
        (0..2).map(|k| Circle::new(pt(car.hub[k]), radius(rim_r), rim.stroke_width(3))),
    )?;
    label(s, "wheel rim, spoke at θ_w", rim, 3);
    chart.draw_series((0..2).map(|k| {
        let (sn, cs) = car.wheel_angle[k].sin_cos();
        let h = car.hub[k];
        PathElement::new(
            vec![pt(h), (h[0] + rim_r * cs, h[1] + rim_r * sn)],
            rim.stroke_width(3),
        )
    }))?;
    chart.draw_series((0..2).map(|k| Circle::new(pt(car.hub[k]), 5, rim.filled())))?;

    // Centre of mass: a ringed cross.
    let black = BLACK.mix(a);
    let c = pt(car.com);
    let d = 0.035;
    let s = chart.draw_series(std::iter::once(Circle::new(
        c,
        radius(d),
        black.stroke_width(2),
    )))?;
    label(s, "frame centre of mass", black, 2);
    chart.draw_series([
        PathElement::new(vec![(c.0 - d, c.1), (c.0 + d, c.1)], black.stroke_width(2)),
        PathElement::new(vec![(c.0, c.1 - d), (c.0, c.1 + d)], black.stroke_width(2)),
    ])?;
    Ok(())
}

type SeriesAnno<'a, DB> = plotters::chart::SeriesAnno<'a, DB>;

/// `v` with 3 significant digits, plain or in exponent form.
fn short(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-2 || v.abs() >= 1e4) {
        format!("{v:.2e}")
    } else {
        format!("{}", (v * 1e3).round() / 1e3)
    }
}

fn check_q(q: &[f64; NQ], what: &str) -> Result<()> {
    if let Some(i) = q.iter().position(|v| !v.is_finite()) {
        bail!(
            "{what}: coordinate {} ({}) is not finite",
            i,
            halfcar_core::coords::COORD_NAMES[i]
        );
    }
    Ok(())
}

/// Draw the car at `q` on a flat road (y = 0) to scale, as a PNG at `path`.
pub fn car_pose(model: &Model, q: &[f64; NQ], title: &str, path: &Path) -> Result<()> {
    car_pose_on_road(model, q, &|_| 0.0, title, path)
}

/// [`car_pose`] on a road profile `road(x)` [m → m].
pub fn car_pose_on_road(
    model: &Model,
    q: &[f64; NQ],
    road: &dyn Fn(f64) -> f64,
    title: &str,
    path: &Path,
) -> Result<()> {
    draw_car(
        model,
        &[(
            q,
            PoseStyle {
                alpha: 1.0,
                legend: true,
            },
        )],
        road,
        title,
        None,
        path,
    )
    .map(|_| ())
}

/// Draw a mode shape: the equilibrium `q_eq` faint and the pose
/// `q_eq + scale·shape` bold (flat road). See [`mode_scale`] for a scale
/// that makes the largest displacement visible.
pub fn mode_shape(
    model: &Model,
    q_eq: &[f64; NQ],
    shape: &[f64; NQ],
    scale: f64,
    title: &str,
    path: &Path,
) -> Result<()> {
    check_q(shape, "mode shape")?;
    if !scale.is_finite() {
        bail!("mode shape scale {scale} is not finite");
    }
    let q: [f64; NQ] = std::array::from_fn(|i| q_eq[i] + scale * shape[i]);
    let poses = [
        (
            q_eq,
            PoseStyle {
                alpha: 0.3,
                legend: false,
            },
        ),
        (
            &q,
            PoseStyle {
                alpha: 1.0,
                legend: true,
            },
        ),
    ];
    let note = format!("faint: equilibrium; bold: + {} × shape", short(scale));
    draw_car(model, &poses, &|_| 0.0, title, Some(note), path).map(|_| ())
}

/// The scale that moves the drawn point that moves most (centre of mass,
/// hinges, hubs, tire centres, rim spoke tips, tire marks, body outline,
/// wings) by `target` metres when the car is drawn at `q_eq + scale·shape`
/// (to first order). `None` when the shape moves nothing.
pub fn mode_scale(model: &Model, q_eq: &[f64; NQ], shape: &[f64; NQ], target: f64) -> Option<f64> {
    let norm = shape.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(norm.is_finite() && norm > 0.0) {
        return None;
    }
    let eps = 1e-6 / norm;
    let moved: [f64; NQ] = std::array::from_fn(|i| q_eq[i] + eps * shape[i]);
    let a = CarPoints::new(model, q_eq).drawn_points(model);
    let b = CarPoints::new(model, &moved).drawn_points(model);
    let per_unit = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]) / eps)
        .fold(0.0, f64::max);
    (per_unit > 0.0).then(|| target / per_unit)
}

fn draw_car(
    model: &Model,
    poses: &[(&[f64; NQ], PoseStyle)],
    road: &dyn Fn(f64) -> f64,
    title: &str,
    note: Option<String>,
    path: &Path,
) -> Result<PixelMap> {
    for (q, _) in poses {
        check_q(q, "pose")?;
    }
    let picture = CarPicture {
        model,
        poses: poses
            .iter()
            .map(|(q, s)| (CarPoints::new(model, q), *s))
            .collect(),
        road,
        title: title.to_string(),
        note,
        map: Cell::new(PixelMap::default()),
    };
    let (x0, x1, y0, y1) = picture.bounds();
    if !(x1 - x0).is_finite() || x1 - x0 > 100.0 || y1 - y0 > 100.0 {
        bail!("the pose spans more than 100 m; not drawn");
    }
    save_png(&picture, path)?;
    Ok(picture.map.get())
}

#[cfg(test)]
pub(crate) fn draw_car_for_test(model: &Model, q: &[f64; NQ], path: &Path) -> Result<PixelMap> {
    draw_car(
        model,
        &[(
            q,
            PoseStyle {
                alpha: 1.0,
                legend: true,
            },
        )],
        &|_| 0.0,
        "test",
        None,
        path,
    )
}
