//! How a run ended (`EndReason`, `EndRecord`, `TimingStats`): defined with the recording
//! format in `ckcm-recording`, whose end event stores it; a leaf below both the run
//! threads and the recorder here.

pub use ckcm_recording::outcome::*;
