//! The ckcm daemon's library: the closed-loop run engine that the daemon, the offline
//! reproduction, the tests and the benchmarks all drive, and the reproduction of the
//! paper's Tables 3-5 built on it.

pub mod engine;
pub mod reproduction;
