//! # halfcar-host
//!
//! Everything that runs `halfcar-core` on a Linux host: the `halfcar`
//! command line (`cli`, `commands`), scenarios (`scenario`), parameter
//! files (`paramfile`), progress bars (`progress`), recorded time series
//! (`trace`), pictures (`plots`), the real-time loop plumbing (`rt`) and the
//! iceoryx2 exchange with other processes (`ipc`).

pub mod cli;
pub mod commands;
pub mod ipc;
pub mod paramfile;
pub mod plots;
pub mod progress;
pub mod rt;
pub mod scenario;
pub mod trace;
