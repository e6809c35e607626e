//! The proto forms of the daemon's views: rigs, leases, runs, and what a run reports
//! (halt, metrics, loop timing).

use ckcm_engine::{Halt, MetricsSummary};
use ckcm_proto::v1 as pb;

use super::ToProto;
use crate::config::SafePolicy;
use crate::daemon::{LeaseView, RigState, RigView, RunView};
use crate::run::{EndReason, TimingStats};

impl From<&RigView> for pb::Rig {
    fn from(r: &RigView) -> Self {
        let RigView {
            id,
            config,
            active_run,
            starting: _,
            estop,
            latch,
            lease,
            link,
        } = r;
        let m = &config.model;
        let limits = &config.limits;
        pb::Rig {
            id: id.to_string(),
            kind: match link {
                Some(_) => pb::RigKind::Remote,
                None => pb::RigKind::Simulated,
            }
            .into(),
            dof: 2,
            model: Some(pb::PlantModel {
                m_kg: m.m_kg,
                m1_kg: m.m1_kg,
                d_m: m.d_m,
                ls_m: m.ls_m,
                viscous_n_s_per_m: m.viscous_n_s_per_m.to_vec(),
                coulomb_n: m.coulomb_n.to_vec(),
                g_m_s2: m.g_m_s2,
            }),
            leg_min_m: config.legs.min_m,
            leg_max_m: config.legs.max_m,
            force_limit_n: config.force_limit_n.map(|f| f.to_vec()).unwrap_or_default(),
            substeps: config.substeps,
            state: match r.state() {
                RigState::Idle => pb::RigState::Idle,
                RigState::Running => pb::RigState::Running,
                RigState::Faulted => pb::RigState::Faulted,
                RigState::Estopped => pb::RigState::Estopped,
                RigState::Starting => pb::RigState::Starting,
            }
            .into(),
            active_run_id: active_run.clone().unwrap_or_default(),
            estop: estop.as_ref().map(|e| pb::EStopState {
                by: e.by.clone(),
                at_unix_s: e.at_unix_s,
                run_id: e.run_id.clone().unwrap_or_default(),
            }),
            latched: latch.as_ref().map(|l| pb::LatchedFault {
                run_id: l.run_id.clone(),
                end_reason: l.reason.to_proto().into(),
                halt: l.halt.as_ref().map(Halt::to_proto),
                fault: l.fault.clone().unwrap_or_default(),
            }),
            lease: lease.as_ref().map(pb::Lease::from),
            velocity_max_m_s: limits.velocity_max_m_s,
            condition_number_max: limits.condition_number_max,
            tracking_error_max_m: limits.tracking_error_max_m,
            surface_max: limits.surface_max,
            workspace_m: limits
                .workspace_m
                .map(|b| vec![b.x_min, b.x_max, b.y_min, b.y_max])
                .unwrap_or_default(),
            safe_state: match config.safe_state.policy {
                SafePolicy::ZeroForce => "zero_force",
                SafePolicy::Hold => "hold",
            }
            .into(),
            hold_s: match config.safe_state.policy {
                SafePolicy::ZeroForce => 0.0,
                SafePolicy::Hold => config.safe_state.hold_s,
            },
            link: link.as_ref().map(pb::RigLink::from),
        }
    }
}

impl From<&LeaseView> for pb::Lease {
    fn from(l: &LeaseView) -> Self {
        let LeaseView {
            id,
            rig_id,
            holder,
            timeout_s,
            stale,
            since_retained_s,
            acquired_unix_s,
            taken_over_from,
        } = l;
        pb::Lease {
            lease_id: id.to_string(),
            rig_id: rig_id.clone(),
            holder: holder.clone(),
            timeout_s: *timeout_s,
            stale: *stale,
            since_retained_s: *since_retained_s,
            acquired_unix_s: *acquired_unix_s,
            taken_over_from: taken_over_from.clone().unwrap_or_default(),
        }
    }
}

/// Joints are numbered from 1 on the wire (0: none).
impl ToProto for Halt {
    type Proto = pb::Halt;

    fn to_proto(&self) -> pb::Halt {
        pb::Halt {
            rule: self.rule.to_proto().into(),
            tick: self.tick,
            trigger_tick: self.trigger_tick,
            joint: self.joint.map_or(0, |j| j as u32 + 1),
            value: self.value,
            bound: self.bound,
            description: self.to_string(),
            requested_unix_s: if self.requested_unix_s.is_finite() {
                self.requested_unix_s
            } else {
                0.0
            },
        }
    }
}

/// Metrics over `ticks` ticks.
pub(super) fn metrics(m: &MetricsSummary, ticks: u64) -> pb::Metrics {
    pb::Metrics {
        ticks,
        aate_mm: m.aate_mm.clone(),
        aase_mm: m.aase_mm.clone(),
        aace_mm: m.aace_mm.clone(),
        aaee_n: m.aaee_n.clone().unwrap_or_default(),
        rms_e_mm: m.rms_e_mm.clone(),
        max_abs_e_mm: m.max_abs_e_mm.clone(),
        max_abs_force_n: m.max_abs_force_n,
        chattering_n: m.chattering_n.clone(),
    }
}

impl ToProto for TimingStats {
    type Proto = pb::LoopTiming;

    fn to_proto(&self) -> pb::LoopTiming {
        let t = self;
        pb::LoopTiming {
            samples: t.samples,
            period_error_p50_s: t.p50_s,
            period_error_p99_s: t.p99_s,
            period_error_p999_s: t.p999_s,
            period_error_max_s: t.max_s,
            overruns: t.overruns,
            missed_ticks: t.missed_ticks,
        }
    }
}

/// A going run reports its live figures, an ended one its end record, an interrupted
/// one the figures of the samples recovered (state INTERRUPTED, no end reason, no fault,
/// no timing).
impl From<&RunView> for pb::Run {
    fn from(r: &RunView) -> Self {
        let (state, reason, fault, summary, timing, ticks) = match &r.ended {
            Some(end) if end.reason == EndReason::Interrupted => (
                pb::RunState::Interrupted,
                pb::EndReason::Unspecified,
                String::new(),
                end.metrics.clone(),
                end.timing,
                end.ticks,
            ),
            Some(end) => (
                pb::RunState::Ended,
                end.reason.to_proto(),
                end.fault.clone().unwrap_or_default(),
                end.metrics.clone(),
                end.timing,
                end.ticks,
            ),
            None => (
                pb::RunState::Running,
                pb::EndReason::Unspecified,
                String::new(),
                r.live.metrics.summary(),
                r.live.timing,
                r.live.metrics.ticks(),
            ),
        };
        let done = r.ended.as_ref().map_or(r.ticks_done, |e| e.ticks);
        pb::Run {
            id: r.id.clone(),
            rig_id: r.rig_id.clone(),
            controller_id: r.controller_id.clone(),
            law: r.law.to_proto().into(),
            clock: pb::Clock::from(r.clock).into(),
            state: state.into(),
            end_reason: reason.into(),
            fault,
            ticks_done: done,
            total_ticks: r.total_ticks,
            period_s: r.period_s,
            progress: if r.total_ticks == 0 {
                0.0
            } else {
                done as f64 / r.total_ticks as f64
            },
            metrics: Some(metrics(&summary, ticks)),
            timing: Some(timing.to_proto()),
            telemetry_dropped: r.telemetry_dropped,
            recording_path: r.recording_path.display().to_string(),
            started_unix_s: r.started_unix_s,
            realtime_elevated: r.realtime_elevated,
            realtime_cpus: r.realtime_cpus.clone(),
            halt: r
                .ended
                .as_ref()
                .and_then(|e| e.halt.as_ref())
                .map(Halt::to_proto),
            saturated_ticks: r
                .ended
                .as_ref()
                .map_or(r.live.saturated_ticks, |e| e.saturated_ticks)
                .to_vec(),
            heartbeat_window_s: r.heartbeat_window_s.unwrap_or(0.0),
            lease_id: r.lease_id.clone().unwrap_or_default(),
            spec: Some(r.spec.to_proto()),
            updates: r.updates,
            recording_bytes: r.recording_bytes,
            link: r
                .ended
                .as_ref()
                .map_or(r.live.link, |e| e.link)
                .map(|l| super::link::run_link(&l, r.link_local_address)),
        }
    }
}
