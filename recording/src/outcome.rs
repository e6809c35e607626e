//! How a run ended: the types the run threads produce at the end of a run, the recorder
//! stores as a recording's end line, and the API reports.
//!
//! It depends only on the engine's halt and metrics types. The daemon's `outcome` module
//! re-exports it for the run threads; the recording's end event stores it.

use std::ops::{AddAssign, Sub};

use serde::{Deserialize, Deserializer, Serialize};

use ckcm_engine::{Halt, HaltRule, MetricsSummary};

/// Metrics whose floats serde_json wrote as `null` (NaN, ±∞) read back as NaN (the
/// samples' floats go through [`ckcm_engine::json_float`]).
mod lenient {
    use super::*;

    fn nan(v: Option<f64>) -> f64 {
        v.unwrap_or(f64::NAN)
    }

    fn nans(v: Vec<Option<f64>>) -> Vec<f64> {
        v.into_iter().map(nan).collect()
    }

    #[derive(Deserialize)]
    struct Metrics {
        aate_mm: Vec<Option<f64>>,
        aase_mm: Vec<Option<f64>>,
        aace_mm: Vec<Option<f64>>,
        aaee_n: Option<Vec<Option<f64>>>,
        rms_e_mm: Vec<Option<f64>>,
        max_abs_e_mm: Vec<Option<f64>>,
        max_abs_force_n: Option<f64>,
        chattering_n: Vec<Option<f64>>,
    }

    pub fn metrics<'de, D: Deserializer<'de>>(d: D) -> Result<MetricsSummary, D::Error> {
        let m = Metrics::deserialize(d)?;
        Ok(MetricsSummary {
            aate_mm: nans(m.aate_mm),
            aase_mm: nans(m.aase_mm),
            aace_mm: nans(m.aace_mm),
            aaee_n: m.aaee_n.map(nans),
            rms_e_mm: nans(m.rms_e_mm),
            max_abs_e_mm: nans(m.max_abs_e_mm),
            max_abs_force_n: nan(m.max_abs_force_n),
            chattering_n: nans(m.chattering_n),
        })
    }
}

/// Loop timing statistics of a run (REALTIME; zeros for ACCELERATED).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimingStats {
    /// Ticks measured.
    pub samples: u64,
    /// Period error percentiles and maximum, s.
    pub p50_s: f64,
    /// 99th percentile, s.
    pub p99_s: f64,
    /// 99.9th percentile, s.
    pub p999_s: f64,
    /// Maximum, s.
    pub max_s: f64,
    /// Ticks that ended after the next deadline.
    pub overruns: u64,
    /// Ticks that started a whole period or more late.
    pub missed_ticks: u64,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// Every tick ran.
    Completed,
    /// A client stopped it.
    Stopped,
    /// The plant faulted.
    Fault,
    /// The daemon shut down.
    Shutdown,
    /// The telemetry queue overflowed (REALTIME).
    Overflow,
    /// An operator pressed the e-stop.
    Estop,
    /// The client session's heartbeat lapsed.
    HeartbeatLost,
    /// The lease the run was started under was not retained.
    LeaseLost,
    /// Another operator took the lease over.
    LeaseRevoked,
    /// A safety limit tripped (see `halt`).
    LimitTrip,
    /// The recording could not be written or closed (`fault` names the error).
    RecordingFailed,
    /// A remote rig's link was lost (missing states, lockstep timeout, or the rig latched
    /// for missed commands); the daemon sent STOP.
    PlantLinkLost,
    /// A remote rig reported its own e-stop.
    RigEstop,
    /// A remote rig reported a fault of its own.
    RigFault,
    /// A streamed run's setpoint buffer stayed dry for longer than its `max_gap_s`.
    SetpointsStarved,
    /// A custom law trapped, overran its per-tick budget or wrote a non-finite force.
    ControllerFault,
    /// The daemon was killed mid-run: the recording has no end record (an earlier
    /// life's run, found at start); its ticks and metrics are those of the samples
    /// recovered. Never written to a file.
    Interrupted,
}

impl EndReason {
    /// Every end reason, in declaration order.
    pub const ALL: [EndReason; 17] = [
        EndReason::Completed,
        EndReason::Stopped,
        EndReason::Fault,
        EndReason::Shutdown,
        EndReason::Overflow,
        EndReason::Estop,
        EndReason::HeartbeatLost,
        EndReason::LeaseLost,
        EndReason::LeaseRevoked,
        EndReason::LimitTrip,
        EndReason::RecordingFailed,
        EndReason::PlantLinkLost,
        EndReason::RigEstop,
        EndReason::RigFault,
        EndReason::SetpointsStarved,
        EndReason::ControllerFault,
        EndReason::Interrupted,
    ];

    /// Its place in [`EndReason::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The snake_case name the recording's end line stores (`completed`,
    /// `heartbeat_lost`, …).
    pub fn name(self) -> &'static str {
        match self {
            EndReason::Completed => "completed",
            EndReason::Stopped => "stopped",
            EndReason::Fault => "fault",
            EndReason::Shutdown => "shutdown",
            EndReason::Overflow => "overflow",
            EndReason::Estop => "estop",
            EndReason::HeartbeatLost => "heartbeat_lost",
            EndReason::LeaseLost => "lease_lost",
            EndReason::LeaseRevoked => "lease_revoked",
            EndReason::LimitTrip => "limit_trip",
            EndReason::RecordingFailed => "recording_failed",
            EndReason::PlantLinkLost => "plant_link_lost",
            EndReason::RigEstop => "rig_estop",
            EndReason::RigFault => "rig_fault",
            EndReason::SetpointsStarved => "setpoints_starved",
            EndReason::ControllerFault => "controller_fault",
            EndReason::Interrupted => "interrupted",
        }
    }

    /// Whether the rig stays latched after this end until an explicit reset.
    pub fn latches(self) -> bool {
        !matches!(
            self,
            EndReason::Completed
                | EndReason::Stopped
                | EndReason::Shutdown
                | EndReason::Interrupted
        )
    }
}

/// The end of a run: the one type the run loop produces (its cause and final figures),
/// the drain thread completes (updates, the recording's error) and stores as the
/// recording's last line, the daemon keeps in its catalog and reports; an earlier life's
/// run without an end line is one too ([`EndRecord::interrupted`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EndRecord {
    /// Why the run ended.
    pub reason: EndReason,
    /// The fault, for `fault`.
    pub fault: Option<String>,
    /// Ticks run (= sample lines written).
    pub ticks: u64,
    /// Final metrics.
    #[serde(deserialize_with = "lenient::metrics")]
    pub metrics: MetricsSummary,
    /// Loop timing.
    pub timing: TimingStats,
    /// Why the safe state was applied: rule, tick, trigger tick, values.
    #[serde(default)]
    pub halt: Option<Halt>,
    /// Ticks with a saturated force, per joint.
    #[serde(default)]
    pub saturated_ticks: [u64; 2],
    /// Mid-run controller updates the run took (each an `update` event of the recording).
    #[serde(default)]
    pub updates: u64,
    /// The law, gains and options in effect at the end, when an update changed them
    /// (`None`: the manifest's).
    #[serde(default)]
    pub controller: Option<ckcm_control::ControllerConfig>,
    /// The link statistics of a run on a remote rig (`None`: a simulated rig).
    #[serde(default)]
    pub link: Option<LinkSummary>,
    /// Set if the recording could not be written completely (then this record is not
    /// in the file: never stored, absent from every file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording_error: Option<String>,
}

impl EndRecord {
    /// An end of `reason`, with its fault and halt, before the figures are filled in.
    pub fn new(reason: EndReason, fault: Option<String>, halt: Option<Halt>) -> Self {
        EndRecord {
            reason,
            fault,
            ticks: 0,
            metrics: ckcm_engine::MetricsAccumulator::<2>::new().summary(),
            timing: TimingStats::default(),
            halt,
            saturated_ticks: [0; 2],
            updates: 0,
            controller: None,
            link: None,
            recording_error: None,
        }
    }

    /// The end of a run whose daemon was killed: `ticks` complete samples recovered,
    /// with their `metrics`; no timing, halt or link.
    pub fn interrupted(ticks: u64, metrics: MetricsSummary) -> Self {
        EndRecord {
            ticks,
            metrics,
            ..EndRecord::new(EndReason::Interrupted, None, None)
        }
    }

    /// Whether this is an interrupted run's end.
    pub fn is_interrupted(&self) -> bool {
        self.reason == EndReason::Interrupted
    }
}

/// Who keeps time on a remote rig's link.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkMode {
    /// The rig sends a STATE every period on its own clock.
    RigClocked,
    /// The rig advances on each COMMAND.
    Lockstep,
}

/// Datagrams the daemon dropped by the checks of docs/rig-protocol.md §3, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MalformedCounts {
    /// Shorter than 20 or longer than 512 bytes.
    pub size: u64,
    /// Not "CKCM".
    pub magic: u64,
    /// Another protocol version.
    pub version: u64,
    /// Wrong CRC-32.
    pub crc: u64,
    /// Length field, type, dof, body length, or a field's value.
    pub layout: u64,
    /// Valid, but of another session, or a type the daemon does not take here.
    pub stale: u64,
    /// From another address than the rig's (dropped before any other check; a file
    /// written before it was counted reads 0).
    #[serde(default)]
    pub foreign: u64,
}

impl MalformedCounts {
    /// All kinds together.
    pub fn total(&self) -> u64 {
        self.size + self.magic + self.version + self.crc + self.layout + self.stale + self.foreign
    }
}

impl AddAssign for MalformedCounts {
    fn add_assign(&mut self, other: MalformedCounts) {
        self.size += other.size;
        self.magic += other.magic;
        self.version += other.version;
        self.crc += other.crc;
        self.layout += other.layout;
        self.stale += other.stale;
        self.foreign += other.foreign;
    }
}

/// The counts since `earlier` (a session's counts less those at a run's start).
impl Sub for MalformedCounts {
    type Output = MalformedCounts;

    fn sub(self, earlier: MalformedCounts) -> MalformedCounts {
        MalformedCounts {
            size: self.size - earlier.size,
            magic: self.magic - earlier.magic,
            version: self.version - earlier.version,
            crc: self.crc - earlier.crc,
            layout: self.layout - earlier.layout,
            stale: self.stale - earlier.stale,
            foreign: self.foreign - earlier.foreign,
        }
    }
}

/// The counts of a remote rig's link that add up, run after run: the one field list
/// that a run's statistics ([`LinkSummary`]), the run thread's link statistics, the
/// loop's side counters, the daemon's per-rig totals and the metrics share.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkCounters {
    /// STATEs used.
    pub states_received: u64,
    /// Ticks with no new STATE by their deadline.
    pub missing_states: u64,
    /// Sequences skipped.
    pub lost: u64,
    /// STATEs repeating the last sequence.
    pub duplicates: u64,
    /// STATEs older than the last one used.
    pub reordered: u64,
    /// Dropped datagrams, by kind.
    pub malformed: MalformedCounts,
    /// Lockstep COMMANDs sent again.
    pub resent_commands: u64,
}

impl AddAssign for LinkCounters {
    fn add_assign(&mut self, other: LinkCounters) {
        self.states_received += other.states_received;
        self.missing_states += other.missing_states;
        self.lost += other.lost;
        self.duplicates += other.duplicates;
        self.reordered += other.reordered;
        self.malformed += other.malformed;
        self.resent_commands += other.resent_commands;
    }
}

/// A run's link statistics on a remote rig (`Copy`: the run loop publishes it without
/// allocating): its counters, and the gauges (round trips, the rig's own totals, the
/// success rate) that do not add up over runs. Stored flat, as before the counters had
/// a type of their own.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkSummary {
    /// The link's mode.
    pub mode: LinkMode,
    /// Round trips measured.
    pub rtt_samples: u64,
    /// Round-trip median, s.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub rtt_p50_s: f64,
    /// 99th percentile, s.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub rtt_p99_s: f64,
    /// Maximum, s.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub rtt_max_s: f64,
    /// STATEs, misses, losses, malformed datagrams, resent COMMANDs.
    #[serde(flatten)]
    pub counters: LinkCounters,
    /// The rig's `missed_total` in its last STATE.
    pub rig_missed_total: u64,
    /// The rig's `late_total`.
    pub rig_late_total: u64,
    /// The rig's `malformed_total`.
    pub rig_malformed_total: u64,
    /// Share of the last 100 ticks whose COMMAND the rig applied.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub success_rate: f64,
}

/// The end reason of a halt rule: every rule by name (a new rule fails to compile until
/// it is mapped); the safety limits' trips are LIMIT_TRIP.
pub fn end_reason(rule: HaltRule) -> EndReason {
    match rule {
        HaltRule::EStop => EndReason::Estop,
        HaltRule::HeartbeatLost => EndReason::HeartbeatLost,
        HaltRule::LeaseLost => EndReason::LeaseLost,
        HaltRule::LeaseRevoked => EndReason::LeaseRevoked,
        HaltRule::Stopped => EndReason::Stopped,
        HaltRule::Shutdown => EndReason::Shutdown,
        HaltRule::RecordingFailed => EndReason::RecordingFailed,
        HaltRule::SetpointsStarved => EndReason::SetpointsStarved,
        HaltRule::ControllerFault => EndReason::ControllerFault,
        HaltRule::NonFinite
        | HaltRule::LegLength
        | HaltRule::Velocity
        | HaltRule::Workspace
        | HaltRule::Singularity
        | HaltRule::TrackingDivergence
        | HaltRule::SurfaceDivergence => EndReason::LimitTrip,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_end_reason_is_listed_once_by_its_stored_name() {
        for (i, reason) in EndReason::ALL.iter().enumerate() {
            assert_eq!(reason.index(), i);
            let stored = serde_json::to_string(reason).unwrap();
            assert_eq!(stored, format!("\"{}\"", reason.name()));
        }
    }

    /// A run's link statistics as today's code wrote them (the counters flat among the
    /// gauges, NaN round trips as `"nan"`).
    const OLD_LINK_JSON: &str = r#"{"mode":"lockstep","rtt_samples":0,"rtt_p50_s":"nan","rtt_p99_s":"nan","rtt_max_s":"nan","states_received":12,"missing_states":3,"lost":2,"duplicates":1,"reordered":4,"malformed":{"size":1,"magic":0,"version":0,"crc":2,"layout":0,"stale":5},"rig_missed_total":7,"rig_late_total":8,"rig_malformed_total":9,"success_rate":0.75,"resent_commands":6}"#;

    #[test]
    fn a_link_summary_written_before_its_counters_had_a_type_reads_and_writes_flat() {
        let link: LinkSummary = serde_json::from_str(OLD_LINK_JSON).unwrap();
        assert_eq!(link.mode, LinkMode::Lockstep);
        assert!(link.rtt_p50_s.is_nan() && link.rtt_max_s.is_nan());
        let c = link.counters;
        assert_eq!(
            (
                c.states_received,
                c.missing_states,
                c.lost,
                c.duplicates,
                c.reordered
            ),
            (12, 3, 2, 1, 4)
        );
        assert_eq!(
            (c.resent_commands, c.malformed.total(), c.malformed.foreign),
            (6, 8, 0)
        );
        assert_eq!((link.rig_missed_total, link.success_rate), (7, 0.75));
        // Written back, every field keeps its flat name.
        let again: serde_json::Value = serde_json::to_value(link).unwrap();
        let old: serde_json::Value = serde_json::from_str(OLD_LINK_JSON).unwrap();
        for (key, value) in old.as_object().unwrap() {
            if key != "malformed" {
                assert_eq!(&again[key], value, "{key}");
            }
        }
        assert_eq!(again["malformed"]["crc"], 2);
    }

    #[test]
    fn link_counters_add_field_by_field_and_malformed_ones_subtract() {
        let one = LinkCounters {
            states_received: 10,
            missing_states: 1,
            lost: 2,
            duplicates: 3,
            reordered: 4,
            malformed: MalformedCounts {
                size: 1,
                stale: 2,
                foreign: 3,
                ..MalformedCounts::default()
            },
            resent_commands: 5,
        };
        let mut sum = LinkCounters::default();
        sum += one;
        sum += one;
        assert_eq!(
            (
                sum.states_received,
                sum.missing_states,
                sum.lost,
                sum.duplicates
            ),
            (20, 2, 4, 6)
        );
        assert_eq!((sum.reordered, sum.resent_commands), (8, 10));
        assert_eq!((sum.malformed.stale, sum.malformed.total()), (4, 12));
        assert_eq!(sum.malformed - one.malformed, one.malformed);
    }

    /// An end line as today's daemon writes it: a halted run on a lockstep rig, the
    /// metrics with a NaN written as `null`, no `recording_error` field.
    const OLD_END_JSON: &str = r#"{"reason":"limit_trip","fault":"leg length limit at tick 41","ticks":42,"metrics":{"aate_mm":[1.5,null],"aase_mm":[0.1,0.2],"aace_mm":[0.3,0.4],"aaee_n":null,"rms_e_mm":[1.0,2.0],"max_abs_e_mm":[3.0,4.0],"max_abs_force_n":12.5,"chattering_n":[0.0,0.0]},"timing":{"samples":42,"p50_s":1e-5,"p99_s":2e-5,"p999_s":3e-5,"max_s":4e-5,"overruns":1,"missed_ticks":0},"halt":{"rule":"leg_length","tick":41,"trigger_tick":41,"joint":1,"value":0.61,"bound":0.6},"saturated_ticks":[3,0],"updates":0,"controller":null,"link":{"mode":"lockstep","rtt_samples":40,"rtt_p50_s":5e-5,"rtt_p99_s":9e-5,"rtt_max_s":1e-4,"states_received":41,"missing_states":1,"lost":0,"duplicates":0,"reordered":0,"malformed":{"size":0,"magic":0,"version":0,"crc":0,"layout":0,"stale":0},"rig_missed_total":0,"rig_late_total":0,"rig_malformed_total":0,"success_rate":1.0,"resent_commands":2}}"#;

    #[test]
    fn an_end_line_of_todays_daemon_reads_and_writes_back_without_a_recording_error() {
        let end: EndRecord = serde_json::from_str(OLD_END_JSON).unwrap();
        assert_eq!(
            (end.reason, end.ticks, end.updates),
            (EndReason::LimitTrip, 42, 0)
        );
        assert!(end.metrics.aate_mm[1].is_nan());
        assert_eq!(end.timing.overruns, 1);
        let halt = end.halt.expect("a halt");
        assert_eq!((halt.rule, halt.joint), (HaltRule::LegLength, Some(1)));
        assert!(halt.requested_unix_s.is_nan(), "older than the field");
        let link = end.link.expect("a link");
        assert_eq!(
            (link.counters.missing_states, link.counters.resent_commands),
            (1, 2)
        );
        assert_eq!(end.recording_error, None);
        assert!(!end.is_interrupted());
        let written = serde_json::to_value(&end).unwrap();
        assert!(written.get("recording_error").is_none(), "{written}");
        let back: EndRecord = serde_json::from_value(written).unwrap();
        assert_eq!(
            (back.reason, back.ticks, back.link),
            (end.reason, end.ticks, end.link)
        );
    }

    #[test]
    fn an_interrupted_end_has_the_recovered_figures_and_latches_nothing() {
        let metrics = ckcm_engine::MetricsAccumulator::<2>::new().summary();
        let end = EndRecord::interrupted(17, metrics);
        assert!(end.is_interrupted());
        assert_eq!(
            (end.ticks, end.fault.as_deref(), end.halt),
            (17, None, None)
        );
        assert_eq!(end.timing, TimingStats::default());
        assert!(!EndReason::Interrupted.latches());
        assert_eq!(EndReason::Interrupted.name(), "interrupted");
        assert_eq!(EndReason::ALL.last(), Some(&EndReason::Interrupted));
    }

    #[test]
    fn every_trip_ends_limit_trip_and_every_outside_cause_its_own_reason() {
        for rule in HaltRule::ALL {
            let reason = end_reason(rule);
            assert_eq!(reason == EndReason::LimitTrip, rule.is_trip(), "{rule:?}");
        }
        assert_eq!(end_reason(HaltRule::Shutdown), EndReason::Shutdown);
        assert_eq!(end_reason(HaltRule::LeaseRevoked), EndReason::LeaseRevoked);
        assert_eq!(
            end_reason(HaltRule::RecordingFailed),
            EndReason::RecordingFailed
        );
    }

    #[test]
    fn a_halt_displays_its_rule_ticks_joint_and_values() {
        let trip = Halt {
            rule: HaltRule::LegLength,
            tick: 41,
            trigger_tick: 41,
            joint: Some(1),
            value: 0.61,
            bound: 0.6,
            requested_unix_s: f64::NAN,
        };
        assert_eq!(
            trip.to_string(),
            format!(
                "{} at tick 41 (triggered at tick 41) joint 2: value 0.61, bound 0.6",
                HaltRule::LegLength.describe()
            )
        );
        let lapse = Halt {
            rule: HaltRule::HeartbeatLost,
            joint: None,
            value: 0.0125,
            bound: 0.5,
            requested_unix_s: 1.5,
            ..trip
        };
        assert_eq!(
            lapse.to_string(),
            format!(
                "{} at tick 41 (triggered at tick 41, requested at 1.500000 s since the Unix epoch): noticed 0.012500 s after its 0.500 s window",
                HaltRule::HeartbeatLost.describe()
            )
        );
        let stop = Halt {
            rule: HaltRule::Stopped,
            ..lapse
        };
        assert_eq!(
            stop.to_string(),
            format!(
                "{} at tick 41 (triggered at tick 41, requested at 1.500000 s since the Unix epoch)",
                HaltRule::Stopped.describe()
            ),
            "no values for a stop"
        );
    }
}
