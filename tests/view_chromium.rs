//! The live view in a real browser: headless Chromium loads the page of
//! `halfcar view` against a running model, driven over the DevTools
//! protocol so that the test waits in real time for the page to follow the
//! model (headless virtual time does not wait for WebSocket messages). The
//! page shows a sample the model published while the browser was open,
//! with exactly the model's speed for that sample, after more than one
//! pushed message; the drawn page is not blank. The screenshot is kept in
//! the test's temporary folder (its path is printed), and is README's
//! picture with `HALFCAR_WRITE_GALLERY=1 cargo test --release --test
//! view_chromium`.

use base64::Engine;
use halfcar_hil::ipc::services::{self, Names};
use halfcar_suite::procs::*;
use halfcar_suite::temp_dir;
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Headless Chromium with the DevTools protocol on a WebSocket: one page,
/// driven by commands, killed on drop.
struct Browser {
    child: std::process::Child,
    page: tungstenite::WebSocket<TcpStream>,
    next_id: u64,
}

impl Browser {
    /// Start Chromium (its DevTools port chosen by itself and read from
    /// `DevToolsActivePort` in its profile folder) and connect to its page.
    fn start(dir: &Path) -> Browser {
        let profile = dir.join("profile");
        let child = Command::new("chromium")
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                "--hide-scrollbars",
                "--window-size=1200,800",
                "--remote-debugging-address=127.0.0.1",
                "--remote-debugging-port=0",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start chromium");
        let port_file = profile.join("DevToolsActivePort");
        let port: u16 = wait_until("chromium's DevTools port", PATIENCE, || {
            std::fs::read_to_string(&port_file)
                .ok()?
                .lines()
                .next()?
                .trim()
                .parse()
                .ok()
        });
        let ws = wait_until("chromium's page", PATIENCE, || page_socket_url(port));
        let stream = TcpStream::connect(("127.0.0.1", port)).expect("connect to DevTools");
        stream
            .set_read_timeout(Some(Duration::from_secs(30)))
            .unwrap();
        let (page, _) = tungstenite::client(ws.as_str(), stream).expect("DevTools WebSocket");
        Browser {
            child,
            page,
            next_id: 0,
        }
    }

    /// Send `method` with `params` and return the command's `result`.
    fn call(&mut self, method: &str, params: serde_json::Value) -> serde_json::Value {
        self.next_id += 1;
        let id = self.next_id;
        let msg = serde_json::json!({"id": id, "method": method, "params": params});
        self.page
            .send(tungstenite::Message::text(msg.to_string()))
            .expect("send a DevTools command");
        loop {
            let reply = self.page.read().expect("read from DevTools");
            let Ok(text) = reply.to_text() else { continue };
            let Ok(v) = serde_json::from_str::<serde_json::Value>(text) else {
                continue;
            };
            // Events (no `id`) and answers to other commands are skipped.
            if v["id"].as_u64() == Some(id) {
                assert!(v.get("error").is_none(), "{method}: {v}");
                return v["result"].clone();
            }
        }
    }

    /// The page's HTML as it is now.
    fn dom(&mut self) -> String {
        let r = self.call(
            "Runtime.evaluate",
            serde_json::json!({"expression": "document.documentElement.outerHTML", "returnByValue": true}),
        );
        r["result"]["value"]
            .as_str()
            .unwrap_or_default()
            .to_string()
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The DevTools WebSocket URL of the browser's page, from `/json/list`.
fn page_socket_url(port: u16) -> Option<String> {
    let mut http = TcpStream::connect(("127.0.0.1", port)).ok()?;
    http.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    http.write_all(b"GET /json/list HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        .ok()?;
    // The DevTools server may keep the connection open: read the head, then
    // exactly `Content-Length` bytes.
    let (mut bytes, mut buf) = (Vec::new(), [0u8; 4096]);
    let body = loop {
        let n = http.read(&mut buf).ok()?;
        if n == 0 {
            return None;
        }
        bytes.extend_from_slice(&buf[..n]);
        let text = String::from_utf8_lossy(&bytes);
        let Some((head, body)) = text.split_once("\r\n\r\n") else {
            continue;
        };
        let length: usize = head.lines().find_map(|l| {
            let (k, v) = l.split_once(':')?;
            k.eq_ignore_ascii_case("content-length")
                .then(|| v.trim().parse().ok())?
        })?;
        if body.len() >= length {
            break body[..length].to_string();
        }
    };
    let targets: serde_json::Value = serde_json::from_str(&body).ok()?;
    targets.as_array()?.iter().find(|t| t["type"] == "page")?["webSocketDebuggerUrl"]
        .as_str()
        .map(str::to_string)
}

/// The attribute `data-NAME` of the page's speed element.
fn shown<T: std::str::FromStr>(dom: &str, name: &str) -> Option<T> {
    let key = format!("data-{name}=\"");
    let at = dom.find(&key)? + key.len();
    dom[at..].split('"').next()?.parse().ok()
}

/// Every sample the model publishes, seq → speed [m/s], logged by a
/// subscriber of the test's own on a thread of its own until `stop`.
fn log_speeds(
    prefix: &str,
    stop: Arc<AtomicBool>,
) -> (Arc<Mutex<BTreeMap<u64, f64>>>, std::thread::JoinHandle<()>) {
    let log = Arc::new(Mutex::new(BTreeMap::new()));
    let (names, out) = (Names::new(prefix).unwrap(), log.clone());
    let thread = std::thread::spawn(move || {
        let node = services::node("halfcar-test").unwrap();
        let sub = services::state_service(&node, &names)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        while !stop.load(Ordering::Relaxed) {
            while let Ok(Some(s)) = sub.receive() {
                out.lock()
                    .unwrap()
                    .insert(s.seq, s.channel("speed").unwrap());
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    (log, thread)
}

/// The newest sequence number logged so far.
fn newest(log: &Mutex<BTreeMap<u64, f64>>) -> Option<(u64, f64)> {
    log.lock().unwrap().last_key_value().map(|(k, v)| (*k, *v))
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
    let stop = Arc::new(AtomicBool::new(false));
    let (log, logger) = log_speeds(&prefix, stop.clone());
    // Let the car get going.
    wait_until("the car to move", Duration::from_secs(30), || {
        newest(&log).filter(|(_, v)| *v > 0.5).map(|_| ())
    });

    // Open the page, then wait in real time until it has followed the model
    // (2 messages) or a minute has passed.
    let mut browser = Browser::start(&dir);
    let (seq_before, _) = newest(&log).unwrap();
    browser.call("Page.navigate", serde_json::json!({ "url": url }));
    let start = std::time::Instant::now();
    let dom = loop {
        let dom = browser.dom();
        let followed = shown::<f64>(&dom, "messages").is_some_and(|m| m >= 2.0);
        if followed || start.elapsed() > Duration::from_secs(60) {
            break dom;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let (seq_after, _) = newest(&log).unwrap();
    let get = |name: &str| -> f64 {
        shown(&dom, name).unwrap_or_else(|| panic!("no data-{name} in the page:\n{dom}"))
    };
    let (speed, seq, messages) = (get("speed"), get("seq") as u64, get("messages"));
    let (time, first_time) = (get("time"), get("first-time"));
    println!(
        "page: sample {seq} (t {time} s, speed {speed} m/s) after {messages} messages since t {first_time} s; \
         model published samples {seq_before}..{seq_after} while the browser ran"
    );
    // A sample the model published while the browser was open: the page is
    // live, not showing a sample from before it was opened.
    assert!(
        seq_before < seq && seq <= seq_after,
        "the page shows sample {seq}, the model published {seq_before}..{seq_after} meanwhile"
    );
    // The page shows that sample's speed as the model computed it, to the
    // last bit (JSON and JavaScript keep the shortest round-trip text); if
    // the test's own subscriber missed that sample, between its neighbours
    // (the car accelerates).
    let log_now = log.lock().unwrap().clone();
    match log_now.get(&seq) {
        Some(&model) => assert_eq!(
            speed.to_bits(),
            model.to_bits(),
            "sample {seq}: the page shows {speed} m/s, the model had {model} m/s"
        ),
        None => {
            let below = log_now.range(..seq).next_back().unwrap().1;
            let above = log_now.range(seq..).next().unwrap().1;
            assert!(
                below <= &speed && &speed <= above,
                "sample {seq}: the page shows {speed} m/s, the model had {below}..{above} m/s"
            );
        }
    }
    // It followed the model: more than one message, a later sample than the first.
    assert!(
        messages >= 2.0,
        "only {messages} message(s) reached the page"
    );
    assert!(
        time > first_time,
        "the page did not move on from t {first_time} s"
    );
    assert!(dom.contains("class=\"uplot"), "the charts were made");

    let shot = dir.join("live-view.png");
    let png = browser.call(
        "Page.captureScreenshot",
        serde_json::json!({"format": "png"}),
    );
    let png = base64::engine::general_purpose::STANDARD
        .decode(png["data"].as_str().expect("screenshot data"))
        .expect("base64 screenshot");
    std::fs::write(&shot, &png).unwrap();
    drop(browser);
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
    // README's picture of the view, rewritten on request (as the gallery
    // is), only once it has passed the checks above.
    if std::env::var_os("HALFCAR_WRITE_GALLERY").is_some() {
        std::fs::write(
            concat!(env!("CARGO_MANIFEST_DIR"), "/docs/live-view.png"),
            &png,
        )
        .unwrap();
    }
    stop.store(true, Ordering::Relaxed);
    logger.join().unwrap();
    drop(view);
    model.signal(15);
    let _ = model.finish(PATIENCE);
}
