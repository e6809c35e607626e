//! A run's events as the live view sends them: the very JSON its recording's `/events`
//! channel holds (`ckcm_recording::Event`: `manifest` at the start, each `update`, the
//! `halt`, the `end`), each at its tick's time; and one event of the live view's own at
//! the end, `delivery`, saying what it sent of the run and what it lost.

use serde::Serialize;

use crate::daemon::RunView;
use crate::outcome::EndRecord;
use crate::recorder::{Event, Manifest, UpdateEvent};
use ckcm_engine::Halt;

/// The log time of run time `t_s` of a run whose tick 0 was at `started_unix_s`, ns since
/// the Unix epoch: the time its recording gives the same message (so a live view and the
/// recording share one timeline), and for a REALTIME run the tick's deadline.
pub fn log_time_ns(started_unix_s: f64, t_s: f64) -> u64 {
    let ns = (started_unix_s + t_s) * 1e9;
    if ns.is_finite() && ns > 0.0 {
        ns as u64
    } else {
        0
    }
}

fn json(event: &Event) -> Vec<u8> {
    serde_json::to_vec(event).expect("events serialize (the recorder writes the same)")
}

/// The `manifest` event: what the run was started with.
pub fn manifest(manifest: &Manifest) -> Vec<u8> {
    json(&Event::Manifest {
        tick: 0,
        manifest: Box::new(manifest.clone()),
    })
}

/// An `update` event: a controller update the loop took at `update.tick`.
pub fn update(update: &UpdateEvent) -> Vec<u8> {
    json(&Event::Update(update.clone()))
}

/// The `halt` event: the safe state applied at `halt.tick`.
pub fn halt(halt: &Halt) -> Vec<u8> {
    json(&Event::Halt {
        tick: halt.tick,
        halt: *halt,
    })
}

/// The `end` event of an ended run (`None` while it goes): its end record as the
/// recording's end event holds it.
pub fn end(run: &RunView) -> Option<Vec<u8>> {
    let ended = run.ended.as_ref().filter(|e| !e.is_interrupted())?;
    let record = EndRecord {
        updates: run.updates,
        controller: (run.updates > 0).then(|| run.spec.clone()),
        recording_error: None,
        ..ended.clone()
    };
    Some(json(&Event::End {
        tick: ended.ticks,
        end: Box::new(record),
    }))
}

/// What the live view sent of one run, its last event (kind `delivery`, the live view's
/// own; readers of recordings skip kinds they do not know).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Delivery<'a> {
    /// Always `delivery`.
    pub kind: &'static str,
    /// The run's tick count.
    pub tick: u64,
    /// The run.
    pub run_id: &'a str,
    /// Every how many ticks a sample.
    pub decimation: u64,
    /// Every how many ticks a scene.
    pub scene_every: u64,
    /// Samples handed to the SDK for the subscribed clients.
    pub samples_sent: u64,
    /// Samples owed (the multiples of `decimation` among the run's ticks) that the live
    /// view lost from its hub subscription, never handed to the SDK.
    pub samples_lost: u64,
    /// Samples owed that no client was subscribed for (not encoded).
    pub samples_unwatched: u64,
}

impl Delivery<'_> {
    /// As JSON bytes.
    pub fn to_json(&self) -> Vec<u8> {
        serde_json::to_vec(self).expect("plain data serializes")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ckcm_engine::HaltRule;

    #[test]
    fn log_times_are_the_recordings_and_never_wrap() {
        assert_eq!(log_time_ns(1_700_000_000.0, 0.5), 1_700_000_000_500_000_000);
        assert_eq!(log_time_ns(0.0, 0.0), 0);
        assert_eq!(log_time_ns(f64::NAN, 1.0), 0);
        assert_eq!(log_time_ns(-5.0, 1.0), 0);
    }

    #[test]
    fn events_are_the_recordings_json_and_delivery_is_its_own_kind() {
        let h = Halt {
            rule: HaltRule::Stopped,
            tick: 42,
            trigger_tick: 41,
            joint: None,
            value: 0.0,
            bound: 0.0,
            requested_unix_s: 1_766_400_000.25,
        };
        let bytes = halt(&h);
        let back: Event = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(back, Event::Halt { tick: 42, halt: h });
        let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(
            (v["kind"].as_str(), v["tick"].as_u64()),
            (Some("halt"), Some(42))
        );

        let d = Delivery {
            kind: "delivery",
            tick: 1000,
            run_id: "run-1",
            decimation: 4,
            scene_every: 32,
            samples_sent: 240,
            samples_lost: 10,
            samples_unwatched: 0,
        };
        let v: serde_json::Value = serde_json::from_slice(&d.to_json()).unwrap();
        assert_eq!(v["kind"], "delivery");
        assert_eq!(v["samples_lost"], 10);
        // A recording reader takes it for a kind it does not know, and skips it.
        let back: Event = serde_json::from_slice(&d.to_json()).unwrap();
        assert_eq!(back, Event::Other);
    }
}
