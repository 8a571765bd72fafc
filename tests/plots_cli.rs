//! The pictures the `halfcar` commands write, checked as a user gets them:
//! real PNG files of the stated size (read from the IHDR chunk) with an SVG
//! beside each, human titles, and none with `--no-plots`.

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
    // 7 figures and two car pictures, each as PNG and SVG.
    assert_eq!(files.len(), 18, "{files:?}");
    for f in &files {
        assert!(f.starts_with(&dir), "{} is outside --out", f.display());
        let size = std::fs::metadata(f).unwrap().len();
        let least = if f.extension().unwrap() == "png" {
            20_000
        } else {
            5_000
        };
        assert!(size > least, "{} has only {size} bytes", f.display());
        if f.extension().unwrap() == "png" {
            assert!(
                files.contains(&f.with_extension("svg")),
                "no SVG beside {}",
                f.display()
            );
        }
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
        let svg = std::fs::read_to_string(dir.join(format!("mode_{k:02}.svg"))).unwrap();
        assert!(
            svg.contains("motion scaled so the largest is 5 cm"),
            "mode {k} title"
        );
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
    // Titles in words, not channel names.
    let svg = std::fs::read_to_string(dir.join("bode_torque-rear_normal_force_R.svg")).unwrap();
    assert!(
        svg.contains("Rear tire load response to rear drive torque"),
        "bode title"
    );
    assert!(svg.contains("magnitude [N/(N·m)]"), "bode unit");
    assert!(
        !svg.contains("normal_force_R"),
        "raw channel name in the Bode plot"
    );
}

#[test]
fn linear_runs_say_so_in_every_title() {
    let dir = temp_dir("plots-linear");
    let v = halfcar_json(&[
        "simulate",
        "--json",
        "--linear",
        "--duration",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    for f in pictures(&v)
        .iter()
        .filter(|f| f.extension().unwrap() == "svg")
    {
        let svg = std::fs::read_to_string(f).unwrap();
        assert!(
            svg.contains("linear model"),
            "{} does not say linear",
            f.display()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_draws_its_figure_in_words() {
    let dir = temp_dir("plots-sweep");
    let out = halfcar(&[
        "sweep",
        "--param",
        "k_s_r",
        "--values",
        "1200,1500",
        "--duration",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(png_size(&dir.join("sweep.png")), (1200, 700));
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).unwrap();
    assert!(svg.contains("time to 80 km/h [s]"), "axis title");
    assert!(!svg.contains("time_to_80kmh_s"), "raw column name");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The pictures of the gallery in docs/plots.md: `(name in docs/plots/,
/// folder, file the command writes there)`, and the commands that make them.
const GALLERY: [(&str, &str, &str); 12] = [
    ("start-speed.png", "start", "speed.png"),
    ("start-normal_forces.png", "start", "normal_forces.png"),
    ("start-pitch.png", "start", "pitch.png"),
    ("start-overview_start.png", "start", "overview_start.png"),
    ("start-car_end.png", "start", "car_end.png"),
    ("equilibrium.png", "equilibrium", "equilibrium.png"),
    ("mode_03.png", "modes", "mode_03.png"),
    (
        "bode-road-front-heave.png",
        "frf-road",
        "bode_road-front_heave.png",
    ),
    (
        "bode-torque-rear-normal_force_R.png",
        "frf-torque",
        "bode_torque-rear_normal_force_R.png",
    ),
    ("rough-normal_forces.png", "rough", "normal_forces.png"),
    ("rough-overview.png", "rough", "overview.png"),
    ("sweep-k_s_r.png", "sweep", "sweep.png"),
];

/// Run the commands of the gallery with their output under `dir`.
fn make_gallery(dir: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let rough = root.join("examples/iso8608-class-c.toml");
    let out = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let runs: Vec<Vec<String>> = vec![
        vec!["simulate".into(), "--out".into(), out("start")],
        vec!["equilibrium".into(), "--out".into(), out("equilibrium")],
        vec!["modes".into(), "--out".into(), out("modes")],
        vec![
            "frf".into(),
            "--input".into(),
            "road-front".into(),
            "--output".into(),
            "heave".into(),
            "--out".into(),
            out("frf-road"),
        ],
        vec![
            "frf".into(),
            "--input".into(),
            "torque-rear".into(),
            "--output".into(),
            "normal_force_R".into(),
            "--out".into(),
            out("frf-torque"),
        ],
        vec![
            "simulate".into(),
            "--scenario".into(),
            rough.to_str().unwrap().into(),
            "--out".into(),
            out("rough"),
        ],
        vec![
            "sweep".into(),
            "--param".into(),
            "k_s_r".into(),
            "--values".into(),
            "1200,1350,1470,1600,1800".into(),
            "--duration".into(),
            "4".into(),
            "--out".into(),
            out("sweep"),
        ],
    ];
    for args in runs {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = halfcar(&args);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

/// docs/plots.md shows the gallery of docs/plots/, made by the commands of
/// `make_gallery`; it must be what the code draws today (byte for byte:
/// plotters' PNGs are deterministic). To regenerate after a change:
/// `HALFCAR_WRITE_GALLERY=1 cargo test --release --test plots_cli gallery`.
#[test]
fn the_gallery_in_docs_is_current() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let docs = root.join("docs/plots");
    let dir = temp_dir("gallery");
    make_gallery(&dir);
    let write = std::env::var_os("HALFCAR_WRITE_GALLERY").is_some();
    if write {
        let _ = std::fs::remove_dir_all(&docs);
        std::fs::create_dir_all(&docs).unwrap();
    }
    let page = std::fs::read_to_string(root.join("docs/plots.md")).unwrap();
    let mut stale = Vec::new();
    for (name, folder, file) in GALLERY {
        let made = std::fs::read(dir.join(folder).join(file)).unwrap();
        let path = docs.join(name);
        if write {
            std::fs::write(&path, &made).unwrap();
        } else if std::fs::read(&path).ok() != Some(made) {
            stale.push(name);
        }
        assert!(
            page.contains(&format!("(plots/{name})")),
            "docs/plots.md does not show {name}"
        );
    }
    assert!(
        stale.is_empty(),
        "docs/plots/ is out of date for {stale:?}; regenerate with \
         `HALFCAR_WRITE_GALLERY=1 cargo test --release --test plots_cli gallery`"
    );
    // Nothing else in the folder.
    let mut files: Vec<String> = std::fs::read_dir(&docs)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    files.sort();
    let mut want: Vec<String> = GALLERY.iter().map(|g| g.0.to_string()).collect();
    want.sort();
    assert_eq!(files, want, "docs/plots/ holds other files");
    let _ = std::fs::remove_dir_all(&dir);
}
