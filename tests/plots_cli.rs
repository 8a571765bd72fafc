//! The pictures the `halfcar` commands write, checked as a user gets them:
//! real PNG files of the stated size (read from the IHDR chunk), and none
//! with `--no-plots`.

use halfcar_suite::{halfcar, halfcar_json, temp_dir};
use std::path::{Path, PathBuf};

/// Width and height of a PNG file, from its signature and IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(bytes.len() > 33, "{} is too short", path.display());
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR", "{}: no IHDR first", path.display());
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

fn pictures(v: &serde_json::Value) -> Vec<PathBuf> {
    v["pictures"]
        .as_array()
        .expect("a `pictures` list")
        .iter()
        .map(|p| PathBuf::from(p.as_str().unwrap()))
        .collect()
}

#[test]
fn simulate_writes_the_time_series_and_the_car_at_start_and_end() {
    let dir = temp_dir("plots-simulate");
    let v = halfcar_json(&[
        "simulate",
        "--json",
        "--wings",
        "--duration",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let files = pictures(&v);
    // 7 figures as PNG and SVG, and two car pictures.
    assert_eq!(files.len(), 16, "{files:?}");
    for f in &files {
        assert!(f.starts_with(&dir), "{} is outside --out", f.display());
        let size = std::fs::metadata(f).unwrap().len();
        assert!(size > 20_000, "{} has only {size} bytes", f.display());
    }
    assert_eq!(png_size(&dir.join("speed.png")), (1200, 600));
    assert_eq!(png_size(&dir.join("overview.png")), (1800, 1500));
    assert_eq!(png_size(&dir.join("car_start.png")), (1400, 760));
    assert_eq!(png_size(&dir.join("car_end.png")), (1400, 760));
    // The start and end poses differ (the car moved 30 m and pitched).
    let start = std::fs::read(dir.join("car_start.png")).unwrap();
    let end = std::fs::read(dir.join("car_end.png")).unwrap();
    assert_ne!(start, end);
    let svg = std::fs::read_to_string(dir.join("speed.svg")).unwrap();
    assert!(svg.contains("wings on"), "titles name the wings");
    assert!(v["plot_time_s"].as_f64().unwrap() > 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn no_plots_writes_only_the_csv() {
    let dir = temp_dir("plots-none");
    let v = halfcar_json(&[
        "simulate",
        "--json",
        "--no-plots",
        "--duration",
        "0.5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(pictures(&v).is_empty());
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| !n.starts_with('.'))
        .collect();
    assert_eq!(names, ["simulate.csv"], "visible files");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn equilibrium_draws_its_pose_into_its_folder() {
    let dir = temp_dir("plots-equilibrium");
    let v = halfcar_json(&["equilibrium", "--json", "--out", dir.to_str().unwrap()]);
    let path = PathBuf::from(v["picture"].as_str().expect("a picture path"));
    assert_eq!(path, dir.join("equilibrium.png"));
    assert_eq!(png_size(&path), (1400, 760));
    // Without --out it goes to out/equilibrium, like every command's output.
    let v = halfcar_json(&["equilibrium", "--json"]);
    assert_eq!(v["picture"], "out/equilibrium/equilibrium.png");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn modes_and_frf_draw_every_mode_and_a_bode_plot_per_output() {
    let dir = temp_dir("plots-modes");
    let out = halfcar(&["modes", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for k in 0..11 {
        let (w, h) = png_size(&dir.join(format!("mode_{k:02}.png")));
        assert!(w >= 800 && h >= 400, "mode {k}: {w}x{h}");
    }
    let dir = temp_dir("plots-frf");
    let out = halfcar(&[
        "frf",
        "--input",
        "torque-rear",
        "--output",
        "pitch,normal_force_R",
        "--points",
        "40",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for name in ["pitch", "normal_force_R"] {
        let picture = dir.join(format!("bode_torque-rear_{name}.png"));
        let (w, h) = png_size(&picture);
        assert!(w >= 800 && h >= 600, "{name}: {w}x{h}");
        assert!(
            text.contains(&format!("picture         {}", picture.display())),
            "frf lists the pictures it wrote:\n{text}"
        );
    }
    let v = halfcar_json(&[
        "frf",
        "--input",
        "torque-rear",
        "--output",
        "pitch",
        "--points",
        "10",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let picture = dir.join("bode_torque-rear_pitch.png");
    assert_eq!(v["pictures"][0], picture.display().to_string());
    assert_eq!(v["outputs"][0]["picture"], picture.display().to_string());
}
