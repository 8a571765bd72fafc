//! `halfcar replay`: publish a recording's state over the same iceoryx2
//! services as `halfcar run`, at the recorded pace (or faster), so that
//! clients, recorders and the live view can be tried without a model.

use super::common::print_json;
use anyhow::Result;
use halfcar_hil::ipc::services::{self, Names};
use halfcar_hil::replay::{replay, Pace};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The recording (`run --record`, `simulate --record` or `halfcar record`).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Replay this many times faster than recorded (0.5: half speed).
    #[arg(long, default_value_t = 1.0, conflicts_with = "max_speed")]
    pub speed: f64,
    /// As fast as possible.
    #[arg(long)]
    pub max_speed: bool,
    /// Prefix of the iceoryx2 service names (`<prefix>/state`, …).
    #[arg(long, default_value = services::DEFAULT_PREFIX)]
    pub service_prefix: String,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No status line.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let names = Names::new(&args.service_prefix)?;
    let pace = if args.max_speed {
        Pace::Max
    } else {
        Pace::Speed(args.speed)
    };
    let quiet = args.quiet;
    let r = replay(&args.file, &names, pace, |s| {
        if !quiet {
            eprintln!(
                "replay: t {:9.3} s  v {:7.3} m/s  seq {}",
                s.time,
                s.channel("speed").unwrap_or(f64::NAN),
                s.seq
            );
        }
    })?;
    if let Some(why) = &r.truncated {
        eprintln!("halfcar: warning: the recording ends early ({why}); replayed what it holds");
    }
    let summary = json!({
        "file": args.file,
        "published": r.published,
        "publish_failures": r.publish_failures,
        "recorded_s": r.recorded_s,
        "wall_s": r.wall_s,
        "last_time_s": r.last_time,
        "stopped": r.stopped,
        "truncated": r.truncated,
        "services": { "prefix": args.service_prefix },
    });
    if args.json {
        print_json(&summary)?;
    } else {
        println!(
            "replayed        {} samples of {} ({:.3} s recorded in {:.3} s){}",
            r.published,
            args.file.display(),
            r.recorded_s,
            r.wall_s,
            if r.stopped { ", stopped" } else { "" }
        );
    }
    Ok(ExitCode::SUCCESS)
}
