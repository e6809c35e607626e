//! The proto forms of a remote rig's link: `RigLink` (GetRig) and `RunLink` (GetRun).

use ckcm_proto::v1 as pb;

use crate::link::{LinkState, LinkView};
use crate::outcome::{LinkCounters, LinkMode, LinkSummary};

fn mode(m: LinkMode) -> pb::LinkMode {
    match m {
        LinkMode::RigClocked => pb::LinkMode::RigClocked,
        LinkMode::Lockstep => pb::LinkMode::Lockstep,
    }
}

/// The state a rig's link shows.
pub(crate) fn state(s: LinkState) -> pb::LinkState {
    match s {
        LinkState::Disconnected => pb::LinkState::Disconnected,
        LinkState::Connected => pb::LinkState::Connected,
        LinkState::Running => pb::LinkState::Running,
        LinkState::Faulted => pb::LinkState::Faulted,
    }
}

impl From<&LinkView> for pb::RigLink {
    fn from(v: &LinkView) -> Self {
        let LinkView {
            address,
            mode: m,
            state: s,
            rig_time_s,
            status_bits,
            latch_reason,
            q,
            local_address,
            last_error,
            sessions,
            period_range_s,
            period_s,
            terms,
            daemon_force_limit_n: _,
            foreign_datagrams,
        } = v;
        pb::RigLink {
            address: address.clone(),
            mode: mode(*m).into(),
            state: state(*s).into(),
            rig_time_s: *rig_time_s,
            status_bits: u32::from(*status_bits),
            latch_reason: u32::from(*latch_reason),
            q_m: if q.iter().all(|x| x.is_nan()) {
                Vec::new()
            } else {
                q.to_vec()
            },
            local_address: local_address.map(|a| a.to_string()).unwrap_or_default(),
            last_error: last_error.clone().unwrap_or_default(),
            sessions: *sessions,
            period_min_s: period_range_s[0],
            period_max_s: period_range_s[1],
            period_s: *period_s,
            max_missed_in_row: terms.map(|t| u32::from(t.max_missed_in_row)),
            rig_force_limit_n: terms.map_or_else(Vec::new, |t| t.rig_force_limit_n.to_vec()),
            measures_velocity: terms.map(|t| t.measures_velocity),
            force_limit_n: v.force_limit_n().to_vec(),
            velocity_source: match terms {
                Some(t) if t.measures_velocity => "measured".into(),
                Some(_) => "difference".into(),
                None => String::new(),
            },
            foreign_datagrams: *foreign_datagrams,
        }
    }
}

/// A run's link statistics, with the daemon's socket of a going run.
pub(crate) fn run_link(s: &LinkSummary, local: Option<std::net::SocketAddr>) -> pb::RunLink {
    let LinkSummary {
        mode: m,
        rtt_samples,
        rtt_p50_s,
        rtt_p99_s,
        rtt_max_s,
        counters:
            LinkCounters {
                states_received,
                missing_states,
                lost,
                duplicates,
                reordered,
                malformed,
                resent_commands,
            },
        rig_missed_total,
        rig_late_total,
        rig_malformed_total,
        success_rate,
    } = *s;
    pb::RunLink {
        mode: mode(m).into(),
        rtt_samples,
        rtt_p50_s,
        rtt_p99_s,
        rtt_max_s,
        states_received,
        missing_states,
        lost,
        duplicates,
        reordered,
        malformed_size: malformed.size,
        malformed_magic: malformed.magic,
        malformed_version: malformed.version,
        malformed_crc: malformed.crc,
        malformed_layout: malformed.layout,
        stale: malformed.stale,
        foreign: malformed.foreign,
        rig_missed_total,
        rig_late_total,
        rig_malformed_total,
        success_rate,
        resent_commands,
        local_address: local.map(|a| a.to_string()).unwrap_or_default(),
    }
}
