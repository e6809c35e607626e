//! The daemon's own series (rigs, runs, loop, telemetry, recording, link, viewers): the
//! sampler stores what it last observed here, and each scrape encodes that as
//! Prometheus families through a `prometheus-client` collector of the daemon's
//! registry. Names, types and labels are listed in docs/metrics.md; every label value
//! comes from a bounded set (configured rig ids, end reasons, states, viewer names).

use std::fmt;
use std::sync::Mutex;

use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, NoLabelSet};
use prometheus_client::metrics::MetricType;

use super::encode::{counters, flag, gauges};
use super::viewers::ViewerReading;
use crate::daemon::{Observation, RigObservation, RigState};
use crate::link::LinkState;
use crate::outcome::LinkSummary;
use crate::run::{EndReason, PERIOD_ERROR_BOUNDS_NS, PeriodErrorCounts};

/// What the sampler observed at one instant.
#[derive(Clone, Debug, Default)]
pub struct Exposed {
    /// The rigs.
    pub observation: Observation,
    /// The attached viewers' counts, by name.
    pub viewers: Vec<(&'static str, ViewerReading)>,
    /// Observations made so far.
    pub samples: u64,
}

/// The latest observation, encoded on every scrape.
#[derive(Debug, Default)]
pub struct DaemonSeries {
    latest: Mutex<Exposed>,
}

impl DaemonSeries {
    /// Replaces what scrapes see.
    pub fn store(&self, exposed: Exposed) {
        *crate::sync::lock(&self.latest) = exposed;
    }

    /// What scrapes see now.
    pub fn latest(&self) -> Exposed {
        crate::sync::lock(&self.latest).clone()
    }
}

/// The lower-case name of a link state.
fn link_state_name(state: LinkState) -> &'static str {
    match state {
        LinkState::Disconnected => "disconnected",
        LinkState::Connected => "connected",
        LinkState::Running => "running",
        LinkState::Faulted => "faulted",
    }
}

/// Every link state.
const LINK_STATES: [LinkState; 4] = [
    LinkState::Disconnected,
    LinkState::Connected,
    LinkState::Running,
    LinkState::Faulted,
];

/// The `(le, count)` buckets (not cumulative) and the sum, s, of period-error counts.
pub fn period_error_buckets(counts: &PeriodErrorCounts) -> (Vec<(f64, u64)>, f64) {
    let bounds = PERIOD_ERROR_BOUNDS_NS
        .iter()
        // Division is correctly rounded: 1000 ns gives exactly the double of 1e-6.
        .map(|&ns| ns as f64 / 1e9)
        .chain(std::iter::once(f64::INFINITY));
    let buckets = bounds.zip(counts.buckets).collect();
    (buckets, counts.sum_ns as f64 / 1e9)
}

type Rig<'a> = [(&'static str, &'a str); 1];

/// A per-rig counter's name, help and how its value is read.
type RigCounter = (&'static str, &'static str, fn(&RigObservation) -> u64);
/// A link gauge's name, help and how its value is read.
type LinkGauge = (&'static str, &'static str, fn(&LinkSummary) -> f64);

fn rig(r: &RigObservation) -> Rig<'_> {
    [("rig", r.rig_id.as_str())]
}

/// One counter per rig.
fn per_rig(
    encoder: &mut DescriptorEncoder,
    rigs: &[RigObservation],
    name: &str,
    help: &str,
    value: impl Fn(&RigObservation) -> u64,
) -> fmt::Result {
    let rows: Vec<_> = rigs.iter().map(|r| (rig(r), value(r))).collect();
    counters(encoder, name, help, &rows)
}

/// One gauge per rig.
fn per_rig_gauge(
    encoder: &mut DescriptorEncoder,
    rigs: &[&RigObservation],
    name: &str,
    help: &str,
    value: impl Fn(&RigObservation) -> f64,
) -> fmt::Result {
    let rows: Vec<_> = rigs.iter().map(|r| (rig(r), value(r))).collect();
    gauges(encoder, name, help, rows)
}

/// The rigs' states, latches and e-stops.
fn encode_rigs(e: &mut DescriptorEncoder, rigs: &[RigObservation]) -> fmt::Result {
    let all: Vec<&RigObservation> = rigs.iter().collect();
    let states: Vec<_> = rigs
        .iter()
        .flat_map(|r| {
            RigState::ALL.iter().map(move |s| {
                (
                    [("rig", r.rig_id.as_str()), ("state", s.name())],
                    flag(r.state == *s),
                )
            })
        })
        .collect();
    gauges(
        e,
        "ckcm_rig_state",
        "1 for the state the rig is in (idle, running, faulted, estopped, starting), 0 for the others",
        states,
    )?;
    per_rig_gauge(
        e,
        &all,
        "ckcm_rig_estop_latched",
        "1 while the rig's e-stop is latched (until ResetRig)",
        |r| flag(r.estop_latched),
    )?;
    per_rig_gauge(
        e,
        &all,
        "ckcm_rig_fault_latched",
        "1 while the end of the rig's last run is latched (until ResetRig)",
        |r| flag(r.fault_latched),
    )?;
    per_rig(
        e,
        rigs,
        "ckcm_rig_estops",
        "E-stops that latched the rig",
        |r| r.totals.estops,
    )?;
    per_rig(
        e,
        rigs,
        "ckcm_rig_latches",
        "Runs whose end latched the rig until a reset",
        |r| r.totals.latches,
    )
}

/// Runs started, ended by reason, going.
fn encode_runs(e: &mut DescriptorEncoder, rigs: &[RigObservation]) -> fmt::Result {
    let all: Vec<&RigObservation> = rigs.iter().collect();
    per_rig(
        e,
        rigs,
        "ckcm_runs_started",
        "Runs started on the rig",
        |r| r.totals.runs_started,
    )?;
    let ended: Vec<_> = rigs
        .iter()
        .flat_map(|r| {
            // An interrupted run is one of an earlier life, never ended in this one.
            EndReason::ALL
                .iter()
                .filter(|reason| **reason != EndReason::Interrupted)
                .map(move |reason| {
                    (
                        [("rig", r.rig_id.as_str()), ("reason", reason.name())],
                        r.totals.ended(*reason),
                    )
                })
        })
        .collect();
    counters(
        e,
        "ckcm_runs_ended",
        "Runs ended on the rig, by end reason",
        &ended,
    )?;
    per_rig_gauge(
        e,
        &all,
        "ckcm_runs_active",
        "1 while a run is going on the rig",
        |r| flag(r.going.is_some()),
    )?;
    per_rig_gauge(
        e,
        &all,
        "ckcm_run_ticks_done",
        "Ticks the going run has done (0: none going)",
        |r| r.going.map_or(0.0, |g| g.ticks_done as f64),
    )?;
    per_rig_gauge(
        e,
        &all,
        "ckcm_run_ticks_planned",
        "Ticks the going run is planned for (0: none going)",
        |r| r.going.map_or(0.0, |g| g.total_ticks as f64),
    )?;
    per_rig(
        e,
        rigs,
        "ckcm_setpoints_accepted",
        "Streamed setpoints that entered a run's buffer (docs/setpoints.md)",
        |r| r.totals.setpoints_accepted,
    )?;
    per_rig(
        e,
        rigs,
        "ckcm_setpoints_refused",
        "Streamed setpoints refused: a rule of the gate, a full buffer or a malformed point",
        |r| r.totals.setpoints_refused,
    )?;
    per_rig_gauge(
        e,
        &all,
        "ckcm_setpoint_buffer_depth",
        "Points buffered ahead of playback in the going streamed run, at its last tick (0: none)",
        |r| {
            r.going
                .and_then(|g| g.setpoint_depth)
                .map_or(0.0, f64::from)
        },
    )?;
    per_rig(
        e,
        rigs,
        "ckcm_heartbeat_losses",
        "Runs halted because their client's heartbeat lapsed",
        |r| r.totals.ended(EndReason::HeartbeatLost),
    )
}

/// Loop health: the period-error histogram, overruns, missed ticks.
fn encode_loop(e: &mut DescriptorEncoder, rigs: &[RigObservation]) -> fmt::Result {
    if !rigs.is_empty() {
        let mut metric = e.encode_descriptor(
            "ckcm_loop_period_error_seconds",
            "Lateness of each REALTIME tick against its deadline, s (rig-clocked: the STATE inter-arrival's distance from the period), every tick counted once",
            None,
            MetricType::Histogram,
        )?;
        for r in rigs {
            let (buckets, sum) = period_error_buckets(&r.totals.period_error);
            let count = r.totals.period_error.count();
            metric
                .encode_family(&rig(r))?
                .encode_histogram::<NoLabelSet>(sum, count, &buckets, None)?;
        }
    }
    per_rig(
        e,
        rigs,
        "ckcm_loop_overruns",
        "REALTIME ticks that ended after the next deadline",
        |r| r.totals.overruns,
    )?;
    per_rig(
        e,
        rigs,
        "ckcm_loop_missed_ticks",
        "REALTIME ticks that started a whole period or more late (rig-clocked: no STATE)",
        |r| r.totals.missed_ticks,
    )
}

/// Telemetry subscribers and losses, recording bytes and failures.
fn encode_data(e: &mut DescriptorEncoder, rigs: &[RigObservation]) -> fmt::Result {
    let all: Vec<&RigObservation> = rigs.iter().collect();
    per_rig_gauge(
        e,
        &all,
        "ckcm_telemetry_subscribers",
        "Live telemetry subscribers of the going run",
        |r| r.going.map_or(0.0, |g| g.subscribers as f64),
    )?;
    per_rig(
        e,
        rigs,
        "ckcm_telemetry_dropped_samples",
        "Samples slow telemetry subscribers lost",
        |r| r.totals.telemetry_dropped,
    )?;
    per_rig(
        e,
        rigs,
        "ckcm_recording_bytes",
        "Bytes of recording files written",
        |r| r.totals.recording_bytes,
    )?;
    per_rig(
        e,
        rigs,
        "ckcm_recording_failures",
        "Runs whose recording could not be written completely",
        |r| r.totals.recording_failures,
    )
}

/// The links of remote rigs (no rows for simulated ones).
fn encode_links(e: &mut DescriptorEncoder, rigs: &[RigObservation]) -> fmt::Result {
    let remote: Vec<&RigObservation> = rigs.iter().filter(|r| r.link_state.is_some()).collect();
    let link_states: Vec<_> = remote
        .iter()
        .flat_map(|r| {
            LINK_STATES.iter().map(move |s| {
                (
                    [("rig", r.rig_id.as_str()), ("state", link_state_name(*s))],
                    flag(r.link_state == Some(*s)),
                )
            })
        })
        .collect();
    gauges(
        e,
        "ckcm_link_state",
        "1 for the state the remote rig's link is in (disconnected, connected, running, faulted), 0 for the others",
        link_states,
    )?;
    let totals: [RigCounter; 8] = [
        (
            "ckcm_link_sessions",
            "Handshakes (WELCOMEs) the remote rig's link has had",
            |r| r.link_sessions,
        ),
        ("ckcm_link_states_received", "STATEs the runs used", |r| {
            r.totals.link.states_received
        }),
        (
            "ckcm_link_missing_states",
            "Ticks with no new STATE by their deadline",
            |r| r.totals.link.missing_states,
        ),
        ("ckcm_link_lost", "STATE sequences skipped", |r| {
            r.totals.link.lost
        }),
        (
            "ckcm_link_duplicates",
            "STATEs repeating the last sequence",
            |r| r.totals.link.duplicates,
        ),
        (
            "ckcm_link_reordered",
            "STATEs older than the last one used",
            |r| r.totals.link.reordered,
        ),
        (
            "ckcm_link_malformed",
            "Datagrams dropped by the rig protocol's checks",
            |r| r.totals.link.malformed.total(),
        ),
        (
            "ckcm_link_resent_commands",
            "Lockstep COMMANDs sent again",
            |r| r.totals.link.resent_commands,
        ),
    ];
    for (name, help, value) in totals {
        let rows: Vec<_> = remote.iter().map(|r| (rig(r), value(r))).collect();
        counters(e, name, help, &rows)?;
    }
    let last: [LinkGauge; 4] = [
        (
            "ckcm_link_rtt_p50_seconds",
            "Round-trip median of the going run, or of the last run on the link, s (NaN: none yet)",
            |l| l.rtt_p50_s,
        ),
        (
            "ckcm_link_rtt_p99_seconds",
            "Round-trip 99th percentile of the going run, or of the last run on the link, s",
            |l| l.rtt_p99_s,
        ),
        (
            "ckcm_link_rtt_max_seconds",
            "Longest round trip of the going run, or of the last run on the link, s",
            |l| l.rtt_max_s,
        ),
        (
            "ckcm_link_success_ratio",
            "Share of the last 100 ticks whose COMMAND the rig applied, of the going or last run",
            |l| l.success_rate,
        ),
    ];
    for (name, help, value) in last {
        per_rig_gauge(e, &remote, name, help, |r| {
            r.last_link.as_ref().map_or(f64::NAN, value)
        })?;
    }
    Ok(())
}

/// The attached live viewers.
fn encode_viewers(
    e: &mut DescriptorEncoder,
    viewers: &[(&'static str, ViewerReading)],
) -> fmt::Result {
    let clients: Vec<_> = viewers
        .iter()
        .map(|(name, v)| ([("viewer", *name)], v.clients as f64))
        .collect();
    gauges(
        e,
        "ckcm_viewer_clients",
        "Clients connected to the live viewer",
        clients,
    )?;
    let dropped: Vec<_> = viewers
        .iter()
        .map(|(name, v)| ([("viewer", *name)], v.dropped_samples))
        .collect();
    counters(
        e,
        "ckcm_viewer_dropped_samples",
        "Samples the live viewer dropped for slow clients",
        &dropped,
    )
}

impl Collector for DaemonSeries {
    fn encode(&self, mut encoder: DescriptorEncoder) -> fmt::Result {
        let exposed = self.latest();
        let e = &mut encoder;
        let none: [(&str, &str); 0] = [];
        gauges(
            e,
            "ckcm_build_info",
            "The ckcmd version, as a label; always 1",
            vec![([("version", env!("CARGO_PKG_VERSION"))], 1.0)],
        )?;
        counters(
            e,
            "ckcm_metrics_samples",
            "Observations of the daemon the metrics sampler made (one a second)",
            &[(none, exposed.samples)],
        )?;
        let rigs = &exposed.observation.rigs;
        encode_rigs(e, rigs)?;
        encode_runs(e, rigs)?;
        encode_loop(e, rigs)?;
        encode_data(e, rigs)?;
        encode_links(e, rigs)?;
        encode_viewers(e, &exposed.viewers)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::PERIOD_ERROR_BUCKETS;

    #[test]
    fn buckets_are_the_side_counters_bounds_in_seconds_then_inf() {
        let mut counts = PeriodErrorCounts::default();
        counts.buckets[0] = 3;
        counts.buckets[PERIOD_ERROR_BUCKETS - 1] = 1;
        counts.sum_ns = 1_500_000_000;
        let (buckets, sum) = period_error_buckets(&counts);
        assert_eq!(buckets.len(), PERIOD_ERROR_BUCKETS);
        assert_eq!(buckets[0], (1e-6, 3));
        assert_eq!(buckets[6], (1e-4, 0));
        assert_eq!(buckets[14].0, 0.1);
        assert_eq!(buckets[15], (f64::INFINITY, 1));
        assert_eq!(sum, 1.5);
    }
}
