//! `halfcar view`: a live view in the browser. A subscriber of the state
//! (like any client, so the model never waits for it) keeps the latest
//! sample and a short history; a small HTTP server on 127.0.0.1 serves the
//! page (embedded in the binary: HTML, script, the uPlot charting library)
//! and `/state`, the JSON the page polls: the car drawn to scale (points
//! from `Model::body_points`), the road under it, flags, model health and
//! the strip-chart rows since the page's last poll. Works on a replay too.

use super::common::ModelArgs;
use anyhow::{anyhow, Result};
use halfcar_core::coords::{THETA_TF, THETA_TR, THETA_WF, THETA_WR, X_F};
use halfcar_core::Model;
use halfcar_hil::ipc::payload::{
    StateSample, FLAG_CLIENT_INPUT, FLAG_FAIL_SAFE, FLAG_LOCK_STEP, FLAG_STEP_ERROR,
};
use halfcar_hil::ipc::services::{self, Names};
use halfcar_hil::rt::clock::now_ns;
use halfcar_hil::rt::signals;
use halfcar_sim::Scenario;
use serde_json::{json, Value};
use std::collections::VecDeque;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Duration;

const INDEX_HTML: &str = include_str!("../../assets/view/index.html");
const VIEW_JS: &str = include_str!("../../assets/view/view.js");
const UPLOT_JS: &str = include_str!("../../assets/view/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("../../assets/view/uPlot.min.css");

/// Chart rows kept per second of simulated time.
const ROWS_PER_S: f64 = 50.0;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The car (and road) to draw: the same files as the model was given.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Port on 127.0.0.1.
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Prefix of the iceoryx2 service names (as given to `halfcar run` or `replay`).
    #[arg(long, default_value = services::DEFAULT_PREFIX)]
    pub service_prefix: String,
    /// Seconds of history in the strip charts.
    #[arg(long, default_value_t = 20.0)]
    pub history: f64,
    /// Stop after this long [s] (default: until Ctrl-C or SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
}

/// What the subscriber keeps for the page.
#[derive(Default)]
struct Live {
    latest: Option<StateSample>,
    received_ns: u64,
    samples: u64,
    /// Chart rows (t, speed, pitch°, Fn F, Fn R, slip F, slip R) and the
    /// index of the first one kept.
    rows: VecDeque<[f64; 7]>,
    first_row: u64,
    last_row_time: f64,
}

fn slip(s: &StateSample, wheel: &str) -> f64 {
    let v = s.channel("speed").unwrap_or(0.0);
    let w = s.channel(wheel).unwrap_or(0.0);
    (w - v) / v.abs().max(0.5)
}

impl Live {
    fn push(&mut self, s: &StateSample, keep: usize) {
        if let Some(l) = &self.latest {
            if s.time < l.time {
                // A new run (or replay) started: start the charts again.
                self.first_row += self.rows.len() as u64;
                self.rows.clear();
                self.last_row_time = f64::NEG_INFINITY;
            }
        }
        self.latest = Some(*s);
        self.received_ns = now_ns();
        self.samples += 1;
        if self.rows.is_empty() || s.time - self.last_row_time >= 1.0 / ROWS_PER_S {
            let ch = |n: &str| s.channel(n).unwrap_or(f64::NAN);
            self.rows.push_back([
                s.time,
                ch("speed"),
                ch("pitch").to_degrees(),
                ch("normal_force_F"),
                ch("normal_force_R"),
                slip(s, "wheel_surface_speed_F"),
                slip(s, "wheel_surface_speed_R"),
            ]);
            self.last_row_time = s.time;
            while self.rows.len() > keep {
                self.rows.pop_front();
                self.first_row += 1;
            }
        }
    }
}

/// The car and the road at `s`, in metres (x forward, y up).
fn drawing(model: &Model, scenario: &Scenario, s: &StateSample) -> Value {
    let p = model.body_points(&s.q);
    let pt = |v: [f64; 2]| json!([v[0], v[1]]);
    let r0 = model.params().r0;
    let x = s.q[X_F];
    let road: Vec<Value> = (0..=80)
        .map(|i| {
            let xi = x - 2.0 + 4.0 * i as f64 / 80.0;
            json!([xi, scenario.road.height_and_slope(xi).0])
        })
        .collect();
    json!({
        "pitch": p.pitch,
        "frame_centre": pt(p.frame_centre),
        "hinge": [pt(p.hinge[0]), pt(p.hinge[1])],
        "hub": [pt(p.hub[0]), pt(p.hub[1])],
        "tire_centre": [pt(p.tire_centre[0]), pt(p.tire_centre[1])],
        "contact": [pt(p.contact[0]), pt(p.contact[1])],
        "wing": [pt(p.wing[0]), pt(p.wing[1])],
        "wings": model.params().wings,
        "wheel_angle": [s.q[THETA_WF], s.q[THETA_WR]],
        "tire_angle": [s.q[THETA_TF], s.q[THETA_TR]],
        "r0": r0,
        "road": road,
    })
}

/// The JSON of `/state?after=N`.
fn state_json(live: &Live, model: &Model, scenario: &Scenario, after: u64) -> Value {
    let now = now_ns();
    let Some(s) = &live.latest else {
        return json!({ "connected": false, "samples": 0 });
    };
    let ch = |n: &str| s.channel(n).unwrap_or(f64::NAN);
    let start = after.max(live.first_row);
    let skip = (start - live.first_row) as usize;
    let rows: Vec<&[f64; 7]> = live.rows.iter().skip(skip).collect();
    json!({
        "connected": now.saturating_sub(live.received_ns) < 1_000_000_000,
        "age_s": now.saturating_sub(live.received_ns) as f64 * 1e-9,
        "samples": live.samples,
        "seq": s.seq,
        "time": s.time,
        "speed": ch("speed"),
        "pitch_deg": ch("pitch").to_degrees(),
        "normal_force": [ch("normal_force_F"), ch("normal_force_R")],
        "travel": [ch("travel_F"), ch("travel_R")],
        "slip": [slip(s, "wheel_surface_speed_F"), slip(s, "wheel_surface_speed_R")],
        "torque": [s.input[0], s.input[1]],
        "flags": {
            "fail_safe": s.flags & FLAG_FAIL_SAFE != 0,
            "client_input": s.flags & FLAG_CLIENT_INPUT != 0,
            "lock_step": s.flags & FLAG_LOCK_STEP != 0,
            "step_error": s.flags & FLAG_STEP_ERROR != 0,
        },
        "health": {
            "overruns": s.overruns,
            "inputs_accepted": s.inputs_accepted,
            "inputs_rejected": s.inputs_rejected,
            "fail_safe_entries": s.fail_safe_entries,
            "step_errors": s.step_errors,
        },
        "car": drawing(model, scenario, s),
        "rows_from": start,
        "rows_next": live.first_row + live.rows.len() as u64,
        "rows": rows,
    })
}

fn subscribe(names: Names, live: Arc<Mutex<Live>>, keep: usize) -> Result<()> {
    let node = services::node("halfcar-view")?;
    let sub = services::state_service(&node, &names)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("cannot subscribe to {}: {e:?}", names.state))?;
    while !signals::stop_requested() {
        let mut got = Vec::new();
        while let Ok(Some(s)) = sub.receive() {
            got.push(*s);
        }
        if !got.is_empty() {
            let mut l = live.lock().unwrap();
            for s in &got {
                l.push(s, keep);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

fn respond(
    req: tiny_http::Request,
    live: &Mutex<Live>,
    model: &Model,
    scenario: &Scenario,
) -> Result<()> {
    let url = req.url().to_string();
    let (path, query) = url.split_once('?').unwrap_or((&url, ""));
    let (body, kind): (String, &str) = match path {
        "/" | "/index.html" => (INDEX_HTML.into(), "text/html; charset=utf-8"),
        "/view.js" => (VIEW_JS.into(), "text/javascript"),
        "/uPlot.iife.min.js" => (UPLOT_JS.into(), "text/javascript"),
        "/uPlot.min.css" => (UPLOT_CSS.into(), "text/css"),
        "/state" => {
            let after = query
                .split('&')
                .find_map(|kv| kv.strip_prefix("after="))
                .and_then(|v| v.parse().ok())
                .unwrap_or(0);
            let l = live.lock().unwrap();
            (
                state_json(&l, model, scenario, after).to_string(),
                "application/json",
            )
        }
        _ => {
            let _ =
                req.respond(tiny_http::Response::from_string("not found").with_status_code(404));
            return Ok(());
        }
    };
    let header =
        tiny_http::Header::from_bytes("Content-Type", kind).map_err(|_| anyhow!("bad header"))?;
    let no_cache = tiny_http::Header::from_bytes("Cache-Control", "no-store")
        .map_err(|_| anyhow!("bad header"))?;
    let _ = req.respond(
        tiny_http::Response::from_string(body)
            .with_header(header)
            .with_header(no_cache),
    );
    Ok(())
}

pub fn run(args: Args) -> Result<ExitCode> {
    let setup = args.model.load()?;
    let names = Names::new(&args.service_prefix)?;
    if !(args.history.is_finite() && args.history > 0.0 && args.history <= 3600.0) {
        anyhow::bail!("--history must be between 0 and 3600 s");
    }
    let keep = (args.history * ROWS_PER_S) as usize + 1;
    signals::install();
    let server = tiny_http::Server::http(("127.0.0.1", args.port))
        .map_err(|e| anyhow!("cannot listen on 127.0.0.1:{}: {e}", args.port))?;
    let port = server
        .server_addr()
        .to_ip()
        .map(|a| a.port())
        .unwrap_or(args.port);
    eprintln!(
        "halfcar view: http://127.0.0.1:{port}/ (state from {})",
        names.state
    );
    let live = Arc::new(Mutex::new(Live::default()));
    let sub_live = live.clone();
    let subscriber = std::thread::Builder::new()
        .name("halfcar-view-sub".into())
        .spawn(move || subscribe(names, sub_live, keep))?;
    let end = args.duration.map(|d| now_ns() + (d.max(0.0) * 1e9) as u64);
    while !signals::stop_requested() && end.is_none_or(|e| now_ns() < e) {
        if subscriber.is_finished() {
            break;
        }
        if let Ok(Some(req)) = server.recv_timeout(Duration::from_millis(100)) {
            respond(req, &live, &setup.model, &setup.scenario)?;
        }
    }
    signals::request_stop();
    subscriber
        .join()
        .map_err(|_| anyhow!("the subscriber thread panicked"))??;
    Ok(ExitCode::SUCCESS)
}
