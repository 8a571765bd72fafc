//! `halfcar-bridge`: the model's iceoryx2 services over Zenoh (docs/remote.md).
//! `halfcar bridge …` runs this binary.

use clap::{Parser, Subcommand};
use halfcar_bridge::{mirror, serve};
use std::process::ExitCode;

/// Reach a running halfcar model from other hosts over Zenoh.
#[derive(Parser, Debug)]
#[command(name = "halfcar-bridge", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    role: Role,
}

#[derive(Subcommand, Debug)]
enum Role {
    /// On the model's host: state out, inputs and lock-step requests in
    /// (listens on tcp/127.0.0.1:7447 unless --listen says otherwise).
    Serve(serve::ServeArgs),
    /// On a client's host: a remote model offered as local iceoryx2
    /// services, for `halfcar client`, `record`, `view` (--connect ENDPOINT).
    Mirror(mirror::MirrorArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (result, json) = match &cli.role {
        Role::Serve(a) => (serve::serve(a), a.role.json),
        Role::Mirror(a) => (mirror::mirror(a), a.role.json),
    };
    match result {
        Ok(counts) => {
            if json {
                println!("{counts}");
            } else {
                eprintln!("halfcar-bridge: stopped: {counts}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("halfcar-bridge: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
