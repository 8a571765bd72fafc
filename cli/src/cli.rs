//! The `halfcar` command line: one subcommand per job, each defined in
//! `commands::<name>`.

use crate::commands;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Real-time pitch-plane model of a formula-student car, for HIL testing.
#[derive(Parser, Debug)]
#[command(name = "halfcar", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run the model in real time, exchanging state and inputs over iceoryx2.
    Run(commands::run::Args),
    /// Talk to a running model: monitor the state, drive it, or step it in lock-step.
    Client(commands::client::Args),
    /// Record a running model (or a replay) from outside to an MCAP file.
    Record(commands::record::Args),
    /// Publish a recording's state over iceoryx2 as a model would (recorded pace, or faster).
    Replay(commands::replay::Args),
    /// Serve a live view of a running model (or replay) on 127.0.0.1: the car, strip charts, flags.
    View(commands::view::Args),
    /// Run the scenario offline, as fast as possible (default: the 300 N·m standing start).
    Simulate(commands::simulate::Args),
    /// Find the static equilibrium and judge its stability.
    Equilibrium(commands::equilibrium::Args),
    /// Evaluate the model at one state: M(q), every force element, q̈, ṡ, outputs.
    Inspect(commands::inspect::Args),
    /// Print the parameters as a ready-to-edit TOML file (defaults, or --params/--scenario applied).
    Params(commands::params::Args),
    /// Run the scenario once per value of one parameter, in parallel; CSV and plot of a figure.
    Sweep(commands::sweep::Args),
    /// Linearize at the static equilibrium: M, D, K, B, A, C, D and the ZOH A_d, B_d (CSV or JSON).
    Linearize(commands::linearize::Args),
    /// Undamped and damped eigenmodes at the static equilibrium.
    Modes(commands::modes::Args),
    /// Frequency response (magnitude, phase) of the linearized model to road or torque input.
    Frf(commands::frf::Args),
}

/// Parse the arguments, run the command, map errors to a message and exit code 1.
pub(crate) fn main() -> ExitCode {
    restore_default_sigpipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => commands::simulate::run(args),
        Command::Equilibrium(args) => commands::equilibrium::run(args),
        Command::Inspect(args) => commands::inspect::run(args),
        Command::Params(args) => commands::params::run(args),
        Command::Sweep(args) => commands::sweep::run(args),
        Command::Linearize(args) => commands::linearize::run(args),
        Command::Modes(args) => commands::modes::run(args),
        Command::Frf(args) => commands::frf::run(args),
        Command::Run(args) => commands::run::run(args),
        Command::Client(args) => commands::client::run(args),
        Command::Record(args) => commands::record::run(args),
        Command::Replay(args) => commands::replay::run(args),
        Command::View(args) => commands::view::run(args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("halfcar: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// Die quietly on a closed pipe (`halfcar ... | head`) like other Unix
/// tools, instead of Rust's default of ignoring SIGPIPE and panicking in
/// `println!`.
fn restore_default_sigpipe() {
    // SAFETY: resetting a signal disposition to its default before any
    // thread is started has no memory-safety preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
