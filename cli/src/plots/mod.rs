//! Pictures: time series of a run, the car drawn to scale in a pose or a
//! mode shape, Bode plots and parameter sweeps. Every picture is a PNG with
//! an SVG beside it, drawn in one style (`style.rs`: fonts, colours, ticks,
//! legends) with human titles and units from one table (`labels.rs`).
//!
//! Text is drawn by plotters' pure-Rust `ab_glyph` backend from DejaVu Sans,
//! compiled into the binary (`host/assets/fonts/`, licence beside it), so no
//! system font library is needed. plotters must be used without its default
//! features everywhere in the workspace: feature unification would otherwise
//! bring back the system-font path (`font-kit`).

mod bode;
mod car;
pub mod labels;
mod run;
mod series;
mod style;
mod sweep;
#[cfg(test)]
mod tests;

pub use bode::{bode, BodeCurve};
pub use car::{car_pose, car_pose_on_road, mode_shape};
pub use run::run_pictures;
pub use series::time_series_with;
pub use sweep::sweep_plot;
#[cfg(test)]
pub use {
    car::mode_scale,
    series::{time_series, time_series_compare},
};

use anyhow::{bail, Result};
use std::sync::OnceLock;

/// Font family every picture uses (registered by [`ensure_font`]).
pub const FONT: &str = "sans-serif";

/// DejaVu Sans 2.37, unmodified (Bitstream Vera licence, see
/// `host/assets/fonts/LICENSE-DejaVu.txt`).
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Register the compiled-in font as [`FONT`] (once per process; cheap after
/// the first call). Every drawing function calls it.
pub fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, plotters::style::FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if !ok {
        bail!("the compiled-in font (DejaVu Sans) could not be loaded");
    }
    Ok(())
}
