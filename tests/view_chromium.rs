//! The live view in a real browser: headless Chromium loads the page of
//! `halfcar view` against a running model; the drawn page is not blank and
//! the speed it shows lies between the model's speed just before and just
//! after the page was read (the model accelerates). The screenshot is kept
//! in the test's temporary folder (its path is printed).

use halfcar_hil::ipc::services::{self, Names};
use halfcar_suite::procs::*;
use halfcar_suite::temp_dir;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

fn chromium(dir: &Path, url: &str, extra: &[String]) -> std::process::Output {
    let profile = dir.join(format!("profile-{}", extra.len()));
    let mut cmd = Command::new("chromium");
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--hide-scrollbars",
        "--window-size=1200,800",
        "--virtual-time-budget=3000",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .args(extra)
    .arg(url);
    halfcar_suite::tools::run_with_timeout(&mut cmd, Duration::from_secs(90))
}

/// The `data-speed` attribute of the page's speed element.
fn shown_speed(dom: &str) -> Option<f64> {
    let at = dom.find("data-speed=\"")? + "data-speed=\"".len();
    dom[at..].split('"').next()?.parse().ok()
}

#[test]
#[cfg_attr(
    not(has_chromium),
    ignore = "needs chromium (headless): bash .ci/setup.d/40-recording.sh"
)]
fn the_live_view_draws_the_car_and_follows_the_model() {
    let dog = Watchdog::new("live_view", Duration::from_secs(300));
    let dir = temp_dir("view");
    let prefix = unique_prefix("view");
    let model = Proc::model(&dog, &prefix, &["--json", "--quiet"]);
    let view = Proc::halfcar(
        &dog,
        "view",
        &["view", "--port", "0", "--service-prefix", &prefix],
    );
    let line = view.wait_for_stderr("http://127.0.0.1:", PATIENCE);
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap()
        .to_string();
    let names = Names::new(&prefix).unwrap();
    let node = services::node("halfcar-test").unwrap();
    let sub = services::state_service(&node, &names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let model_speed = || {
        wait_until("a state sample", PATIENCE, || {
            let mut last = None;
            while let Ok(Some(s)) = sub.receive() {
                last = Some(s.channel("speed").unwrap());
            }
            last
        })
    };
    // Let the car get going.
    wait_until("the car to move", Duration::from_secs(30), || {
        (model_speed() > 0.5).then_some(())
    });

    let before = model_speed();
    let dom = chromium(&dir, &url, &["--dump-dom".to_string()]);
    let after = model_speed();
    assert!(
        dom.status.success(),
        "{}",
        String::from_utf8_lossy(&dom.stderr)
    );
    let dom = String::from_utf8_lossy(&dom.stdout).into_owned();
    let shown = shown_speed(&dom).unwrap_or_else(|| panic!("no data-speed in the page:\n{dom}"));
    println!("speed: model {before:.3} before, page {shown:.3}, model {after:.3} after");
    assert!(
        before <= shown && shown <= after,
        "the page shows {shown} m/s, the model went from {before} to {after} m/s"
    );
    assert!(dom.contains("class=\"uplot"), "the charts were made");

    let shot = dir.join("live-view.png");
    let out = chromium(&dir, &url, &[format!("--screenshot={}", shot.display())]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).expect("a PNG screenshot").to_rgb8();
    // The car panel (left, below the header) holds the road, the frame and
    // the tires: many pixels that are neither the page's background nor white.
    let (w, h) = img.dimensions();
    let mut drawn = 0usize;
    let mut colours = std::collections::BTreeSet::new();
    for y in 60..(h.min(420)) {
        for x in 8..(w.min(568)) {
            let p = img.get_pixel(x, y).0;
            colours.insert(p);
            if p != [255, 255, 255] && p != [250, 250, 250] {
                drawn += 1;
            }
        }
    }
    println!(
        "screenshot: {} ({drawn} drawn pixels, {} colours)",
        shot.display(),
        colours.len()
    );
    assert!(
        drawn > 20_000,
        "the car panel looks blank ({drawn} drawn pixels)"
    );
    assert!(colours.len() > 20, "too few colours ({})", colours.len());
    // The tire colour of the drawing is there.
    assert!(colours.contains(&[20, 140, 80]), "no tire drawn");
    drop(view);
    model.signal(15);
    let _ = model.finish(PATIENCE);
}
