//! The car drawn to scale (equal axis scaling) in a pose: frame, links,
//! wheels, tire belts, wings, road (docs/model.md "Bodies and kinematics").
//! Every point comes from the core's kinematics (`Model::body_points`);
//! only the body outline and the rim radius are decoration.

use super::style::{save, Axis, Canvas, Chart, Draw, DrawResult, LegendEntry, Rect, Series, Shape};
use anyhow::{bail, Result};
use halfcar_core::coords::{Axle, NQ};
use halfcar_core::{BodyPoints, Model};
use plotters::prelude::*;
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

/// The car at one `q`: the core's body points and the angles a drawing
/// shows. Per-axle arrays are `[front, rear]`; metres and radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarPoints {
    /// Every body's points, from `Model::body_points`.
    pub body: BodyPoints,
    /// Wheel angles `theta_wk`.
    pub wheel_angle: [f64; 2],
    /// Tire belt angles `theta_tk`.
    pub tire_angle: [f64; 2],
    /// Wings on.
    pub wings: bool,
    /// Tire radius `r0`.
    pub r0: f64,
}

impl CarPoints {
    /// The points of `model`'s car at `q`.
    pub fn new(model: &Model, q: &[f64; NQ]) -> CarPoints {
        CarPoints {
            body: model.body_points(q),
            wheel_angle: Axle::ALL.map(|a| q[a.wheel()]),
            tire_angle: Axle::ALL.map(|a| q[a.tire_angle()]),
            wings: model.params().wings,
            r0: model.params().r0,
        }
    }

    /// Body side outline (a formula-student tub with roll hoop), in frame
    /// coordinates, sized from the hinge positions; it ends short of both
    /// tires. Drawing only.
    pub(crate) fn outline_local(model: &Model) -> Vec<V2> {
        let p = model.params();
        let (xr, xf) = (p.h_r_x, p.h_f_x);
        vec![
            [xr - 0.08, -0.11],
            [xf + 0.02, -0.11],
            [xf + 0.07, -0.05],
            [xf - 0.04, 0.05],
            [0.15, 0.14],
            [-0.08, 0.14],
            [-0.20, 0.40],
            [-0.27, 0.40],
            [-0.30, 0.16],
            [xr - 0.08, 0.12],
        ]
    }

    /// Where the wing's strut meets the body (frame coordinates).
    fn strut_root_local(model: &Model, axle: usize) -> V2 {
        let p = model.params();
        match axle {
            0 => [p.h_f_x + 0.04, -0.09],
            _ => [p.h_r_x - 0.06, 0.12],
        }
    }

    /// Every point the drawing uses: for the picture bounds and for
    /// [`mode_scale`].
    fn drawn_points(&self, model: &Model) -> Vec<V2> {
        let b = &self.body;
        let mut pts = vec![b.frame_centre];
        pts.extend(b.hinge);
        pts.extend(b.hub);
        pts.extend(b.tire_centre);
        for k in 0..2 {
            let (rim, r0) = (RIM_FRACTION * self.r0, self.r0);
            let (tw, tt) = (self.wheel_angle[k], self.tire_angle[k]);
            pts.push([b.hub[k][0] + rim * tw.cos(), b.hub[k][1] + rim * tw.sin()]);
            pts.push([
                b.tire_centre[k][0] + r0 * tt.cos(),
                b.tire_centre[k][1] + r0 * tt.sin(),
            ]);
        }
        pts.extend(
            CarPoints::outline_local(model)
                .into_iter()
                .map(|w| b.frame_point(w)),
        );
        if self.wings {
            pts.extend(b.wing);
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
        for t in self.body.tire_centre {
            add([t[0] - self.r0, t[1] - self.r0]);
            add([t[0] + self.r0, t[1] + self.r0]);
        }
        if self.wings {
            for w in self.body.wing {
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

/// A picture of one or more poses of the car.
pub(crate) struct CarPicture<'a> {
    model: &'a Model,
    /// `(points, style)` drawn in order (faint first).
    poses: Vec<(CarPoints, PoseStyle)>,
    road: &'a dyn Fn(f64) -> f64,
    title: String,
    /// Extra legend line (e.g. "faint: equilibrium").
    note: Option<String>,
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

    fn chart(&self) -> Chart {
        let (x0, x1, y0, y1) = self.bounds();
        let mut chart = Chart::new(
            &self.title,
            Axis::linear((x0, x1), "horizontal position x [m]"),
            Axis::linear((y0, y1), "height y [m]"),
        );
        chart.equal = true;
        // The road a little beyond the car (the equal scaling widens one range).
        let (cx, half) = (0.5 * (x0 + x1), 1.5 * (x1 - x0));
        let road: Vec<(f64, f64)> = (0..=600)
            .map(|i| {
                let x = cx - half + 2.0 * half * i as f64 / 600.0;
                (x, (self.road)(x))
            })
            .collect();
        let mut ground = road.clone();
        ground.extend([(cx + half, y0 - 10.0), (cx - half, y0 - 10.0)]);
        chart.shapes.push(Shape::Fill(ground, GROUND.to_rgba()));
        let mut road = Series::data(road, ROAD);
        road.width = 3;
        chart.legend.push(LegendEntry::of("road", &road));
        chart.shapes.push(Shape::Line(road));
        for (pose, style) in &self.poses {
            pose_shapes(&mut chart, self.model, pose, *style);
        }
        if let Some(note) = &self.note {
            chart
                .legend
                .push(LegendEntry::new(note, FRAME.mix(0.3), 4, false));
        }
        chart
    }
}

impl Draw for CarPicture<'_> {
    fn size(&self) -> (u32, u32) {
        (1400, 760)
    }

    fn draw<DB: DrawingBackend>(&self, canvas: &mut Canvas<'_, DB>) -> DrawResult<DB> {
        let (w, h) = self.size();
        canvas.chart(Rect::new(0, 0, w as i32, h as i32), &self.chart())
    }
}

/// The shapes of one pose.
fn pose_shapes(chart: &mut Chart, model: &Model, car: &CarPoints, style: PoseStyle) {
    let a = style.alpha;
    let b = &car.body;
    let pt = |p: V2| (p[0], p[1]);
    let line = |chart: &mut Chart,
                pts: Vec<(f64, f64)>,
                colour: RGBAColor,
                width: u32,
                label: Option<&str>| {
        let s = Series {
            points: pts,
            colour,
            width,
            dashed: false,
            data: true,
        };
        if let (Some(l), true) = (label, style.legend) {
            chart.legend.push(LegendEntry::of(l, &s));
        }
        chart.shapes.push(Shape::Line(s));
    };

    // Body outline and the frame line rear hinge → CoM → front hinge.
    let outline: Vec<(f64, f64)> = CarPoints::outline_local(model)
        .into_iter()
        .map(|w| pt(b.frame_point(w)))
        .collect();
    chart
        .shapes
        .push(Shape::Fill(outline.clone(), FRAME.mix(0.10 * a)));
    let mut closed = outline;
    closed.push(closed[0]);
    line(chart, closed, FRAME.mix(0.6 * a), 2, None);
    line(
        chart,
        vec![pt(b.hinge[1]), pt(b.frame_centre), pt(b.hinge[0])],
        FRAME.mix(a),
        5,
        Some("frame: rear hinge – centre of mass – front hinge"),
    );

    if car.wings {
        for k in 0..2 {
            let root = b.frame_point(CarPoints::strut_root_local(model, k));
            line(
                chart,
                vec![pt(root), pt(b.wing[k])],
                WING.mix(0.6 * a),
                2,
                None,
            );
            // A flat plate of 0.28 m chord, trailing edge 8° up (as for
            // downforce), fixed in the frame.
            let (sn, cs) = (b.pitch - 8f64.to_radians()).sin_cos();
            let (half, w) = (0.14, b.wing[k]);
            line(
                chart,
                vec![
                    (w[0] - half * cs, w[1] - half * sn),
                    (w[0] + half * cs, w[1] + half * sn),
                ],
                WING.mix(a),
                6,
                (k == 0).then_some("wings"),
            );
        }
    }

    // Links and hinges.
    for k in 0..2 {
        line(
            chart,
            vec![pt(b.hinge[k]), pt(b.hub[k])],
            LINK.mix(a),
            6,
            (k == 0).then_some("suspension links, hinge to hub"),
        );
        chart.shapes.push(Shape::Dot {
            centre: pt(b.hinge[k]),
            radius: 6,
            colour: LINK.mix(a),
        });
    }

    // Tire belts: a ring of radius r0 around (hub x, y_t), a mark at theta_t.
    for k in 0..2 {
        let c = b.tire_centre[k];
        chart.shapes.push(Shape::Ring {
            centre: pt(c),
            radius: car.r0,
            width: 4,
            colour: TIRE.mix(a),
        });
        let (sn, cs) = car.tire_angle[k].sin_cos();
        let (r_in, r_out) = (0.72 * car.r0, car.r0);
        line(
            chart,
            vec![
                (c[0] + r_in * cs, c[1] + r_in * sn),
                (c[0] + r_out * cs, c[1] + r_out * sn),
            ],
            TIRE.mix(a),
            5,
            None,
        );
    }
    if style.legend {
        chart.legend.push(LegendEntry::new(
            "tire belt (radius r0) with a mark at its angle",
            TIRE.mix(a),
            4,
            false,
        ));
    }

    // Wheels: a rim ring around the hub and a spoke at theta_w.
    let rim_r = RIM_FRACTION * car.r0;
    for k in 0..2 {
        let h = b.hub[k];
        chart.shapes.push(Shape::Ring {
            centre: pt(h),
            radius: rim_r,
            width: 3,
            colour: RIM.mix(a),
        });
        let (sn, cs) = car.wheel_angle[k].sin_cos();
        line(
            chart,
            vec![pt(h), (h[0] + rim_r * cs, h[1] + rim_r * sn)],
            RIM.mix(a),
            3,
            None,
        );
        chart.shapes.push(Shape::Dot {
            centre: pt(h),
            radius: 5,
            colour: RIM.mix(a),
        });
    }
    if style.legend {
        chart.legend.push(LegendEntry::new(
            "wheel rim with a spoke at its angle",
            RIM.mix(a),
            3,
            false,
        ));
    }

    // Centre of mass: a ringed cross.
    let c = pt(b.frame_centre);
    let d = 0.035;
    chart.shapes.push(Shape::Ring {
        centre: c,
        radius: d,
        width: 2,
        colour: BLACK.mix(a),
    });
    line(
        chart,
        vec![(c.0 - d, c.1), (c.0 + d, c.1)],
        BLACK.mix(a),
        2,
        None,
    );
    line(
        chart,
        vec![(c.0, c.1 - d), (c.0, c.1 + d)],
        BLACK.mix(a),
        2,
        None,
    );
    if style.legend {
        chart.legend.push(LegendEntry::new(
            "frame centre of mass",
            BLACK.mix(a),
            2,
            false,
        ));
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
    save(&pose_picture(model, q, road, title)?, path)?;
    Ok(())
}

/// The picture of [`car_pose_on_road`].
pub(crate) fn pose_picture<'a>(
    model: &'a Model,
    q: &[f64; NQ],
    road: &'a dyn Fn(f64) -> f64,
    title: &str,
) -> Result<CarPicture<'a>> {
    let bold = PoseStyle {
        alpha: 1.0,
        legend: true,
    };
    car_picture(model, &[(q, bold)], road, title, None)
}

/// Draw a mode shape: the equilibrium `q_eq` faint and the pose
/// `q_eq + scale·shape` bold (flat road), the scale chosen so that the
/// drawn point that moves most moves `largest` metres (see [`mode_scale`]);
/// the title says so.
pub fn mode_shape(
    model: &Model,
    q_eq: &[f64; NQ],
    shape: &[f64; NQ],
    largest: f64,
    title: &str,
    path: &Path,
) -> Result<()> {
    save(&mode_picture(model, q_eq, shape, largest, title)?, path)?;
    Ok(())
}

/// The picture of [`mode_shape`].
pub(crate) fn mode_picture<'a>(
    model: &'a Model,
    q_eq: &[f64; NQ],
    shape: &[f64; NQ],
    largest: f64,
    title: &str,
) -> Result<CarPicture<'a>> {
    check_q(shape, "mode shape")?;
    if !(largest.is_finite() && largest > 0.0) {
        bail!("mode shape motion {largest} m is not a positive length");
    }
    let (scale, title) = match mode_scale(model, q_eq, shape, largest) {
        Some(s) => (
            s,
            format!(
                "{title} — motion scaled so the largest is {}",
                length(largest)
            ),
        ),
        None => (0.0, format!("{title} — no motion")),
    };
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
    car_picture(
        model,
        &poses,
        &|_| 0.0,
        &title,
        Some("faint: the equilibrium".into()),
    )
}

/// A length in cm below 1 m, else in m.
fn length(m: f64) -> String {
    if m < 1.0 {
        format!("{} cm", (m * 1000.0).round() / 10.0)
    } else {
        format!("{m} m")
    }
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

fn car_picture<'a>(
    model: &'a Model,
    poses: &[(&[f64; NQ], PoseStyle)],
    road: &'a dyn Fn(f64) -> f64,
    title: &str,
    note: Option<String>,
) -> Result<CarPicture<'a>> {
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
    };
    let (x0, x1, y0, y1) = picture.bounds();
    if !(x1 - x0).is_finite() || x1 - x0 > 100.0 || y1 - y0 > 100.0 {
        bail!("the pose spans more than 100 m; not drawn");
    }
    Ok(picture)
}
