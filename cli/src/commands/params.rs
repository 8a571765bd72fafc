//! `halfcar params`: the parameters as a ready-to-edit TOML file (the
//! defaults of docs/model.md, or the result of `--params`/`--scenario`/`--wings`).

use super::common::ModelArgs;
use anyhow::Result;
use halfcar_sim::paramfile::{markdown_table, render_toml};
use std::process::ExitCode;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print the Markdown table of every parameter (as in docs/scenarios.md) instead.
    #[arg(long)]
    pub markdown: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    if args.markdown {
        print!("{}", markdown_table());
    } else {
        print!("{}", render_toml(args.model.load()?.params()));
    }
    Ok(ExitCode::SUCCESS)
}
