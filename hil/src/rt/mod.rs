//! Real-time plumbing: the monotonic clock and absolute sleeps (`clock`),
//! scheduling, CPU affinity and locked memory (`sched`), the period grid
//! with its overrun policy (`pacer`), latency histograms (`stats`) and the
//! Ctrl-C/SIGTERM stop flag (`signals`).
//!
//! Nothing here allocates after construction; every function that the loop
//! calls per cycle is a system call or plain arithmetic.

pub mod clock;
pub mod pacer;
pub mod sched;
pub mod signals;
pub mod stats;
