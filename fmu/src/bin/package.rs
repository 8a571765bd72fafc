//! `halfcar-fmu-package [--lib PATH] [--out PATH]`: zip the FMU.
//!
//! By default the library is the `libhalfcar_fmu.so` beside this binary
//! (`cargo build --release -p halfcar-fmu` builds both) and the FMU is
//! written to `halfcar.fmu`.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut lib = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(|d| d.join("libhalfcar_fmu.so")))
        .unwrap_or_else(|| PathBuf::from("libhalfcar_fmu.so"));
    let mut out = PathBuf::from("halfcar.fmu");
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let value = args.next();
        match (arg.as_str(), value) {
            ("--lib", Some(v)) => lib = v.into(),
            ("--out", Some(v)) => out = v.into(),
            _ => {
                eprintln!("usage: halfcar-fmu-package [--lib PATH] [--out PATH]");
                return ExitCode::from(2);
            }
        }
    }
    match halfcar_fmu::package(&lib, &out) {
        Ok(done) => {
            println!(
                "wrote {} (GUID {}); library {} bytes as built, {} bytes in the FMU{}",
                out.display(),
                halfcar_fmu::guid(),
                done.built_bytes,
                done.packaged_bytes,
                if done.stripped {
                    " (stripped)"
                } else {
                    " (not stripped: no `strip` installed)"
                }
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
