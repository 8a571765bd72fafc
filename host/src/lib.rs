//! # halfcar-host
//!
//! Everything that runs `halfcar-core` on a Linux host: the `halfcar`
//! command line (`cli`, `commands`), scenarios (`scenario`), parameter
//! files (`paramfile`), progress bars (`progress`), recorded time series
//! (`trace`), pictures (`plots`).

pub mod cli;
pub mod commands;
pub mod paramfile;
pub mod plots;
pub mod progress;
pub mod scenario;
pub mod trace;
