//! The run threads with a recording sink that fails: a failed sample write halts a
//! REALTIME run within one tick and ends it RECORDING_FAILED with the error in its
//! fault; a failed close fails a run that would have completed.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use ckcm_control::LawKind;
use ckcm_engine::HaltRule;
use ckcm_engine::reproduction::{PaperOptions, paper_engine};

use super::*;

/// A sink that takes `accept` samples, then fails as a full disk does; its close fails
/// too when `fail_finish`.
struct FailingSink {
    accept: u64,
    written: Arc<AtomicU64>,
    fail_finish: bool,
}

const ENOSPC: &str = "recording run-7.mcap: No space left on device (os error 28)";

impl SampleSink for FailingSink {
    fn sample(&mut self, _sample: &ckcm_engine::Sample<2>) -> Result<(), String> {
        if self.written.load(Ordering::Relaxed) == self.accept {
            return Err(ENOSPC.into());
        }
        self.written.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    fn update(&mut self, _update: &crate::recorder::UpdateEvent) -> Result<(), String> {
        Ok(())
    }

    fn setpoint(&mut self, _event: &ckcm_engine::SetpointEvent) -> Result<(), String> {
        Ok(())
    }

    fn law_module(&mut self, _tick: u64, _sha256: &str, _bytes: &[u8]) -> Result<(), String> {
        Ok(())
    }

    fn halt(&mut self, _halt: &ckcm_engine::Halt) -> Result<(), String> {
        Ok(())
    }

    fn finish(self, _end: &EndRecord) -> Result<(), String> {
        if self.fail_finish {
            Err("recording run-7.mcap: Input/output error (os error 5)".into())
        } else {
            Ok(())
        }
    }
}

/// Runs a paper engine of `duration_s` with `sink` to its end.
fn run_with(clock: ClockMode, duration_s: f64, sink: FailingSink) -> EndRecord {
    let options = PaperOptions {
        duration_s,
        ..PaperOptions::default()
    };
    let engine = paper_engine(LawKind::SynTdeNftsmc, &options).expect("paper setup");
    let engine = engine.map_plant(crate::link::RigPlant::from);
    let handle = spawn(
        ("t", Arc::new(RunStatus::new())),
        engine.into(),
        clock,
        RealtimePolicy::default(),
        sink,
        Watchdogs::default(),
        1024,
    )
    .expect("threads");
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        if let Some(end) = handle.status.ended() {
            return end;
        }
        assert!(Instant::now() < deadline, "the run did not end");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_failed_write_halts_a_realtime_run_within_one_tick() {
    let written = Arc::new(AtomicU64::new(0));
    let sink = FailingSink {
        accept: 100,
        written: Arc::clone(&written),
        fail_finish: false,
    };
    let end = run_with(ClockMode::Realtime, 20.0, sink);
    assert_eq!(end.reason, EndReason::RecordingFailed, "{end:?}");
    let halt = end.halt.expect("a halt record");
    assert_eq!(halt.rule, HaltRule::RecordingFailed);
    assert!(
        halt.tick >= halt.trigger_tick && halt.tick - halt.trigger_tick <= 1,
        "safe state at tick {} for a request at tick {}",
        halt.tick,
        halt.trigger_tick
    );
    // The write of tick 100 failed; the drain runs at most a few ms behind the loop.
    assert!((100..200).contains(&halt.trigger_tick), "{halt:?}");
    assert_eq!(end.ticks, halt.tick + 1, "the safe tick was the last");
    let fault = end.fault.expect("a fault");
    assert!(
        fault.starts_with("recording could not be written at tick")
            && fault.ends_with(&format!(": {ENOSPC}")),
        "{fault}"
    );
    assert_eq!(end.recording_error.as_deref(), Some(ENOSPC));
    assert_eq!(written.load(Ordering::Relaxed), 100);
}

#[test]
fn a_failed_write_ends_an_accelerated_run_recording_failed() {
    let sink = FailingSink {
        accept: 10,
        written: Arc::new(AtomicU64::new(0)),
        fail_finish: false,
    };
    let end = run_with(ClockMode::Accelerated, 60.0, sink);
    assert_eq!(end.reason, EndReason::RecordingFailed, "{end:?}");
    assert!(end.ticks < 60_000, "halted before the end: {}", end.ticks);
    assert!(
        end.fault
            .expect("a fault")
            .contains("No space left on device")
    );
}

#[test]
fn a_failed_close_fails_a_run_that_would_have_completed() {
    let sink = FailingSink {
        accept: u64::MAX,
        written: Arc::new(AtomicU64::new(0)),
        fail_finish: true,
    };
    let end = run_with(ClockMode::Accelerated, 0.5, sink);
    assert_eq!(end.reason, EndReason::RecordingFailed, "{end:?}");
    assert_eq!((end.ticks, end.halt), (500, None));
    assert_eq!(
        end.fault.as_deref(),
        Some("recording failed: recording run-7.mcap: Input/output error (os error 5)")
    );
}
