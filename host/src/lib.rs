//! # halfcar-host
//!
//! Everything that runs `halfcar-core` on a Linux host: the `halfcar`
//! command line (`cli`, `commands`), scenarios (`scenario`), recorded time
//! series (`trace`), pictures (`plots`).

pub mod cli;
pub mod commands;
pub mod plots;
pub mod scenario;
pub mod trace;
