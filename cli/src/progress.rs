//! Progress bars for long offline work: drawn on stderr when it is a
//! terminal, hidden (and free) otherwise, so logs and pipes stay clean.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// A bar of `len` units labelled `what`; hidden unless stderr is a terminal.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    let style = ProgressStyle::with_template(
        "{msg:>10} [{elapsed_precise}] {wide_bar} {percent:>3}% eta {eta}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar.set_message(what.to_string());
    bar
}

/// Steps between bar updates.
const EVERY: u64 = 4096;

/// A run observer that advances a bar (its own, or one shared by several runs).
pub struct Progress {
    bar: ProgressBar,
    /// Steps taken and steps already shown.
    taken: u64,
    shown: u64,
    own: bool,
}

impl Progress {
    /// A bar of its own for a run of `steps` steps.
    pub fn new(steps: u64, what: &str) -> Progress {
        Progress {
            bar: bar(steps, what),
            taken: 0,
            shown: 0,
            own: true,
        }
    }

    /// Count on a bar that several runs share.
    pub fn shared(bar: &ProgressBar) -> Progress {
        Progress {
            bar: bar.clone(),
            taken: 0,
            shown: 0,
            own: false,
        }
    }

    /// Show the steps not yet shown; clear a bar of its own.
    pub fn finish(&mut self) {
        self.bar.inc(self.taken - self.shown);
        self.shown = self.taken;
        if self.own {
            self.bar.finish_and_clear();
        }
    }
}

impl halfcar_sim::Observer for Progress {
    fn step(
        &mut self,
        step: u64,
        _: &halfcar_core::AnyPlant,
        _: &halfcar_core::Input,
    ) -> anyhow::Result<()> {
        self.taken = step;
        if step - self.shown >= EVERY {
            self.bar.inc(step - self.shown);
            self.shown = step;
        }
        Ok(())
    }
}
