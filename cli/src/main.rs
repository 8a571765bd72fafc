//! `halfcar`: the command line. Each subcommand is thin wiring in
//! `commands::<name>` over the libraries (`halfcar-core`, `halfcar-sim`,
//! `halfcar-hil`); the pictures (`plots`) and progress bars (`progress`)
//! live here because only the command line draws.

mod cli;
mod commands;
mod plots;
mod progress;

fn main() -> std::process::ExitCode {
    cli::main()
}
