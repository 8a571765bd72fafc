//! The pictures are real: they decode, have the stated size, show data
//! (many non-background pixels, several colours), the car is drawn to scale
//! and moves with q, and the 80 km/h label agrees with the run.

// Per-axle arrays are indexed in parallel by k.
#![allow(clippy::needless_range_loop)]

use super::car::{draw_car_for_test, TIRE};
use super::figure::colour;
use super::*;
use halfcar_core::coords::{BETA_F, NQ, THETA_F, X_F};
use halfcar_core::{Model, Params, State};
use halfcar_sim::record::Recorder;
use halfcar_sim::run::{plant_for, Crossing, SPEED_80_KMH};
use halfcar_sim::trace::Trace;
use halfcar_sim::Scenario;
use image::{Rgb, RgbImage};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// A scratch folder, removed when the test passes (kept for a look when it fails).
struct Scratch(PathBuf);

impl Scratch {
    fn join(&self, name: impl AsRef<Path>) -> PathBuf {
        self.0.join(name)
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("halfcar-plots-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

fn load(path: &Path) -> RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{} does not decode: {e}", path.display()))
        .to_rgb8()
}

/// Fraction of pixels that are not white, and the number of distinct colours.
fn content(img: &RgbImage) -> (f64, usize) {
    let non_white = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    let colours: HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    (
        non_white as f64 / (img.width() * img.height()) as f64,
        colours.len(),
    )
}

fn count(img: &RgbImage, c: plotters::style::RGBColor) -> usize {
    img.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count()
}

fn model(wings: bool) -> Model {
    Model::new(Params {
        wings,
        ..Params::default()
    })
    .unwrap()
}

fn equilibrium_q(model: &Model) -> [f64; NQ] {
    model.static_equilibrium().unwrap().state.q
}

/// A standing start of `duration` s (long enough to pass 80 km/h at 2.8 s).
fn run(wings: bool, duration: f64) -> (Trace, Option<f64>) {
    let mut scenario = Scenario::standing_start();
    scenario.duration = duration;
    scenario.wings = wings;
    let m = model(wings);
    let mut plant = plant_for(&m, &scenario).unwrap();
    let mut recorder = Recorder::new(scenario.steps(), 1, None).unwrap();
    let mut crossing = Crossing::new(SPEED_80_KMH);
    halfcar_sim::run(
        &mut plant,
        &m,
        &scenario,
        &mut [&mut recorder, &mut crossing],
    )
    .unwrap();
    recorder.finish().unwrap();
    (recorder.trace, crossing.time)
}

#[test]
fn time_series_figures_decode_and_show_the_run() {
    let (trace, t80) = run(false, 4.0);
    let t80 = t80.expect("the standing start passes 80 km/h within 4 s");
    let dir = scratch("series");
    let files = time_series(&trace, &dir, "run_").unwrap();
    let names = [
        "speed",
        "x_f",
        "y_f",
        "normal_forces",
        "beta_R",
        "pitch",
        "overview",
    ];
    assert_eq!(
        files.len(),
        2 * names.len(),
        "a 4 s run has no overview_start"
    );
    for name in names {
        let png = dir.join(format!("run_{name}.png"));
        let img = load(&png);
        let want = if name == "overview" {
            (1800, 1500)
        } else {
            (1200, 600)
        };
        assert_eq!(img.dimensions(), want, "{name}");
        let (ink, colours) = content(&img);
        assert!(ink > 0.03, "{name}: only {:.1} % non-white", 100.0 * ink);
        assert!(colours > 20, "{name}: {colours} colours");
        // The first data colour draws a line: at least a line's worth of pixels.
        assert!(count(&img, colour(0)) > 1000, "{name}: no data line");
        let svg = std::fs::read_to_string(dir.join(format!("run_{name}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("<polyline"),
            "{name}.svg"
        );
    }
    // Both tires in the force figure.
    let forces = load(&dir.join("run_normal_forces.png"));
    assert!(count(&forces, colour(1)) > 1000, "rear force line missing");
    // The label gives the crossing that the run itself found (step values,
    // not the recorded trace), and the axis units are written.
    let svg = std::fs::read_to_string(dir.join("run_speed.svg")).unwrap();
    assert!(
        svg.contains(&format!("80 km/h at t = {t80:.3} s")),
        "crossing label"
    );
    for unit in ["speed [km/h]", "speed [m/s]", "time t [s]"] {
        assert!(svg.contains(unit), "missing `{unit}`");
    }
    // The text is drawn: dark pixels in the title band.
    let speed = load(&dir.join("run_speed.png"));
    let title_ink = (0..speed.width())
        .flat_map(|x| (0..40).map(move |y| (x, y)))
        .filter(|&(x, y)| speed.get_pixel(x, y).0.iter().all(|&c| c < 80))
        .count();
    assert!(title_ink > 200, "no title text ({title_ink} dark pixels)");
}

#[test]
fn long_traces_are_decimated() {
    let mut trace = Trace::new();
    let n = 60_000;
    let idx = |name: &str| trace.names.iter().position(|c| c == name).unwrap();
    let (it, iv) = (idx("time"), idx("speed"));
    for col in &mut trace.columns {
        col.resize(n, 0.0);
    }
    for i in 0..n {
        let t = i as f64 * 1e-3;
        trace.columns[it][i] = t;
        trace.columns[iv][i] = 30.0 * (1.0 - (-t).exp()) + 0.5 * (200.0 * t).sin();
    }
    let dir = scratch("decimate");
    time_series(&trace, &dir, "").unwrap();
    let svg = std::fs::metadata(dir.join("speed.svg")).unwrap().len();
    // A 60 s run also gets a look at its first seconds.
    let start = load(&dir.join("overview_start.png"));
    assert_eq!(start.dimensions(), (1800, 1500));
    // 60 000 points would need more than 1 MB of coordinates.
    assert!(svg < 400_000, "speed.svg is {svg} bytes");
}

#[test]
fn comparison_overlays_every_trace() {
    let (off, _) = run(false, 3.0);
    let (on, _) = run(true, 3.0);
    let dir = scratch("compare");
    let files = time_series_compare(&[("wings off", &off), ("wings on", &on)], &dir, "").unwrap();
    assert_eq!(files.len(), 14);
    for name in ["speed", "normal_forces", "overview"] {
        let img = load(&dir.join(format!("{name}.png")));
        for i in 0..2 {
            assert!(count(&img, colour(i)) > 500, "{name}: trace {i} missing");
        }
    }
    // Front and rear forces get their own panels.
    assert_eq!(load(&dir.join("normal_forces.png")).height(), 1120);
    let svg = std::fs::read_to_string(dir.join("speed.svg")).unwrap();
    assert!(
        svg.contains("wings off") && svg.contains("wings on"),
        "legend"
    );
    // A trace without the needed columns is refused with its name.
    let err = time_series_compare(&[("empty", &Trace::default())], &dir, "x").unwrap_err();
    assert!(format!("{err:#}").contains("empty"), "{err:#}");
}

/// Pixels of `colour` within `radius` px of `centre`.
fn pixels_near(img: &RgbImage, c: Rgb<u8>, centre: (f64, f64), radius: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for (x, y, p) in img.enumerate_pixels() {
        let (dx, dy) = (x as f64 - centre.0, y as f64 - centre.1);
        if *p == c && dx.hypot(dy) <= radius {
            out.push((x as f64, y as f64));
        }
    }
    out
}

#[test]
fn car_points_follow_model_md() {
    let m = model(true);
    let mut q = equilibrium_q(&m);
    q[THETA_F] = 0.2;
    q[BETA_F] = -0.3;
    let car = CarPoints::new(&m, &q);
    let p = m.params();
    // The hub x is where the core reads the road: the same numbers.
    let (x_t, _) = m.tire_x(&State::at_rest(&m, q));
    for k in 0..2 {
        assert!((car.hub[k][0] - x_t[k]).abs() < 1e-12, "hub {k}");
        assert_eq!(car.tire[k][0], car.hub[k][0]);
    }
    // Rigid distances: hinge–hub = link length, CoM–hinge = |h_k|, CoM–wing = |w_k|.
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    assert!((dist(car.hinge[0], car.hub[0]) - p.l_f).abs() < 1e-12);
    assert!((dist(car.hinge[1], car.hub[1]) - p.l_r).abs() < 1e-12);
    assert!((dist(car.com, car.hinge[0]) - p.h_f_x.hypot(p.h_f_y)).abs() < 1e-12);
    assert!((dist(car.com, car.wing[1]) - p.w_r_x.hypot(p.w_r_y)).abs() < 1e-12);
    // Nose up: the front hinge rises relative to the rear one.
    assert!(car.hinge[0][1] - car.hinge[1][1] > 0.1);
}

#[test]
fn car_is_drawn_to_scale_and_moves_with_q() {
    let m = model(false);
    let q = equilibrium_q(&m);
    let dir = scratch("car");
    let path = dir.join("eq.png");
    let map = draw_car_for_test(&m, &q, &path).unwrap();
    let img = load(&path);
    assert_eq!(img.dimensions(), (1400, 760));
    let (ink, colours) = content(&img);
    assert!(ink > 0.10 && colours > 15, "{ink} {colours}");
    assert!(
        (map.scale.0 - map.scale.1).abs() <= 0.01 * map.scale.0,
        "axes not equal: {map:?}"
    );

    let car = CarPoints::new(&m, &q);
    let r0 = m.params().r0;
    let tire = Rgb([TIRE.0, TIRE.1, TIRE.2]);
    let mut centres = Vec::new();
    for k in 0..2 {
        let centre = map.pixel(car.tire[k]);
        let r_px = r0 * map.scale.0;
        let pts = pixels_near(&img, tire, centre, 1.3 * r_px);
        assert!(pts.len() > 500, "tire {k}: {} pixels", pts.len());
        // Most tire pixels lie on the circle of radius r0 (the rest is the θ_t mark).
        let on_ring = pts
            .iter()
            .filter(|p| ((p.0 - centre.0).hypot(p.1 - centre.1) - r_px).abs() <= 3.5)
            .count();
        assert!(
            on_ring as f64 > 0.8 * pts.len() as f64,
            "tire {k}: {on_ring} of {} on the ring",
            pts.len()
        );
        // A circle, not an ellipse: equal width and height in pixels.
        let (x0, x1) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |r, p| (r.0.min(p.0), r.1.max(p.0)));
        let (y0, y1) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |r, p| (r.0.min(p.1), r.1.max(p.1)));
        assert!(
            ((x1 - x0) - (y1 - y0)).abs() <= 3.0,
            "tire {k}: {}x{} px",
            x1 - x0,
            y1 - y0
        );
        // Its radius in pixels: the mean distance of the ring's pixels from
        // the centre of their bounding box.
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let ring: Vec<f64> = pts
            .iter()
            .map(|p| (p.0 - cx).hypot(p.1 - cy))
            .filter(|d| *d > 0.9 * r_px)
            .collect();
        let radius = ring.iter().sum::<f64>() / ring.len() as f64;
        centres.push((cx, radius, cy));
    }
    // Scale from the picture alone: tire diameter / 2 r0 = wheelbase px / wheelbase m.
    let wheelbase_m = car.tire[0][0] - car.tire[1][0];
    let per_m_wheelbase = (centres[0].0 - centres[1].0) / wheelbase_m;
    let per_m_tire = 0.5 * (centres[0].1 + centres[1].1) / r0;
    assert!(
        (per_m_wheelbase / per_m_tire - 1.0).abs() < 0.02,
        "wheelbase {per_m_wheelbase} px/m, tire {per_m_tire} px/m"
    );

    // Vertically too: the tire centre sits y_t above the road line (y = 0),
    // found as the rows that are mostly road-coloured.
    let road = super::car::ROAD;
    let rows: Vec<f64> = (0..img.height())
        .filter(|&y| {
            let n = (0..img.width())
                .filter(|&x| img.get_pixel(x, y).0 == [road.0, road.1, road.2])
                .count();
            n > img.width() as usize / 2
        })
        .map(f64::from)
        .collect();
    assert!(!rows.is_empty(), "no road line");
    let road_row = rows.iter().sum::<f64>() / rows.len() as f64;
    for k in 0..2 {
        let per_m_height = (road_row - centres[k].2) / car.tire[k][1];
        assert!(
            (per_m_height / per_m_tire - 1.0).abs() < 0.02,
            "tire {k}: {per_m_height} px/m vertically, {per_m_tire} px/m from the tire"
        );
    }

    // Another pose gives another picture.
    let mut q2 = q;
    q2[THETA_F] += 0.15;
    q2[BETA_F] -= 0.2;
    let path2 = dir.join("pitched.png");
    draw_car_for_test(&m, &q2, &path2).unwrap();
    let img2 = load(&path2);
    let differ = img
        .pixels()
        .zip(img2.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differ as f64 > 0.01 * (1400.0 * 760.0),
        "only {differ} pixels differ"
    );

    // Wings appear only when they are on.
    let wing = super::car::WING;
    assert_eq!(count(&img, wing), 0);
    let mw = model(true);
    let path3 = dir.join("wings.png");
    car_pose(&mw, &equilibrium_q(&mw), "wings", &path3).unwrap();
    assert!(count(&load(&path3), wing) > 200);
    // A non-finite pose is refused by name.
    let mut bad = q;
    bad[X_F] = f64::NAN;
    let err = car_pose(&m, &bad, "bad", &dir.join("bad.png")).unwrap_err();
    assert!(err.to_string().contains("x_f"), "{err}");
}

#[test]
fn mode_shape_shows_both_poses_and_scale_is_exact_for_a_translation() {
    let m = model(false);
    let q = equilibrium_q(&m);
    // Pure forward translation: every point moves by the scale itself.
    let mut shift = [0.0; NQ];
    shift[X_F] = 2.0;
    let s = mode_scale(&m, &q, &shift, 0.1).unwrap();
    assert!((s * 2.0 - 0.1).abs() < 1e-6, "scale {s}");
    assert_eq!(mode_scale(&m, &q, &[0.0; NQ], 0.1), None);
    // Pure pitch: the farthest drawn point from the CoM (the nose tip or
    // a tire edge mark) moves by scale × its distance.
    let mut pitch = [0.0; NQ];
    pitch[THETA_F] = 1.0;
    let sp = mode_scale(&m, &q, &pitch, 0.1).unwrap();
    assert!(sp > 0.1 / 1.5 && sp < 0.1 / 0.5, "pitch scale {sp}");

    let dir = scratch("mode");
    let path = dir.join("mode.png");
    mode_shape(&m, &q, &pitch, sp, "pitch mode", &path).unwrap();
    let img = load(&path);
    assert_eq!(img.dimensions(), (1400, 760));
    assert!(count(&img, TIRE) > 500, "bold pose missing");
    // The faint pose is a lighter tire colour.
    let blend = |c: u8| 0.3 * c as f64 + 0.7 * 255.0;
    let want = [blend(TIRE.0), blend(TIRE.1), blend(TIRE.2)];
    let faint = img
        .pixels()
        .filter(|p| {
            p.0.iter()
                .zip(want)
                .all(|(&a, b)| (a as f64 - b).abs() <= 3.0)
        })
        .count();
    assert!(
        faint > 500,
        "faint pose missing ({faint} pixels of the faint tire colour)"
    );
    assert!(mode_shape(&m, &q, &pitch, f64::INFINITY, "bad", &path).is_err());
}

#[test]
fn bode_plot_has_both_panels_and_checks_its_input() {
    // First-order low-pass at 2 Hz and a second curve at 10 Hz.
    let f: Vec<f64> = (0..200)
        .map(|i| 0.1 * 10f64.powf(i as f64 / 66.0))
        .collect();
    let curve = |fc: f64, label: &str| BodeCurve {
        label: label.into(),
        magnitude: f
            .iter()
            .map(|f| 1.0 / (1.0 + (f / fc).powi(2)).sqrt())
            .collect(),
        phase_deg: f.iter().map(|f| -(f / fc).atan().to_degrees()).collect(),
    };
    let dir = scratch("bode");
    let path = dir.join("bode.png");
    bode(
        &f,
        &[curve(2.0, "fc = 2 Hz"), curve(10.0, "fc = 10 Hz")],
        "low-pass",
        "m/m",
        &path,
    )
    .unwrap();
    let img = load(&path);
    assert_eq!(img.dimensions(), (1200, 900));
    let (ink, colours) = content(&img);
    assert!(ink > 0.03 && colours > 20, "{ink} {colours}");
    // Each curve in each panel: the top and bottom halves both hold both colours.
    for i in 0..2 {
        let c = colour(i);
        let top = img
            .enumerate_pixels()
            .filter(|(_, y, p)| *y < 450 && p.0 == [c.0, c.1, c.2])
            .count();
        let bottom = img
            .enumerate_pixels()
            .filter(|(_, y, p)| *y >= 480 && p.0 == [c.0, c.1, c.2])
            .count();
        assert!(top > 300 && bottom > 300, "curve {i}: {top} / {bottom}");
    }
    let mut short = curve(2.0, "short");
    short.phase_deg.pop();
    let err = bode(&f, &[short], "t", "m/m", &path).unwrap_err();
    assert!(err.to_string().contains("short"), "{err}");
    assert!(bode(&[0.0, 1.0], &[curve(2.0, "x")], "t", "m/m", &path).is_err());
}
