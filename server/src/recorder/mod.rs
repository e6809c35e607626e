//! The run recordings: the `ckcm-recording` crate (MCAP files of samples and events,
//! their reader, CSV), as the daemon's layer below the run threads.

pub use ckcm_recording::*;
