//! `halfcar-bridge`: a running model reached from other hosts over Zenoh
//! (docs/remote.md). A separate process from the model, so nothing the
//! network does can block or slow the real-time loop: the bridge is one
//! more iceoryx2 client on the model's host (`serve`), and offers a remote
//! model as local iceoryx2 services on the client's host (`mirror`).
//!
//! - `wire`: payload bytes, type checks and key expressions;
//! - `zconfig`: the Zenoh session (explicit endpoints, no scouting);
//! - `forward`: counters, rate limits, request-response carrying;
//! - `serve`, `mirror`: the two roles, `role`: what they share;
//!   `status`: connected peers.

pub mod forward;
pub mod mirror;
pub mod role;
pub mod serve;
pub mod status;
pub mod wire;
pub mod zconfig;
