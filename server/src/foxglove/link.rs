//! The link statistics of a remote rig as the live view sends them: the rig's link (its
//! state, the last STATE's time, status bits and positions, as GetRig shows it) and,
//! while a run goes on it, the run's link statistics (round trips, missing and lost
//! STATEs, as GetRun shows them), one JSON message ([`super::channels::LINK_SCHEMA`]).
//! Both are read the way the handlers read them: the run's from its live snapshot, which
//! the loop publishes with `try_lock` and never waits on.

use serde::Serialize;

use crate::link::{LinkState, LinkView};
use crate::outcome::LinkSummary;

/// How often a remote rig's link statistics are sent, wall-clock (they change slowly,
/// and GetRig polls would see the same).
pub const LINK_EVERY: std::time::Duration = std::time::Duration::from_millis(500);

/// One link statistics message.
#[derive(Clone, Debug, Serialize)]
pub struct LiveLink<'a> {
    /// The rig.
    pub rig_id: &'a str,
    /// Its configured address.
    pub address: &'a str,
    /// `rig_clocked` or `lockstep`.
    pub mode: crate::outcome::LinkMode,
    /// `disconnected`, `connected`, `running` or `faulted`.
    pub state: &'static str,
    /// The rig's time of its last STATE, s (`null` before one).
    pub rig_time_s: Option<f64>,
    /// That STATE's status bits.
    pub status_bits: u16,
    /// Its latch reason.
    pub latch_reason: u8,
    /// Its positions, m (`null` where not finite).
    pub q_m: [Option<f64>; 2],
    /// Sessions opened since the daemon started.
    pub sessions: u64,
    /// Why the last handshake failed.
    pub last_error: Option<&'a str>,
    /// The run going on the rig.
    pub run_id: Option<&'a str>,
    /// That run's link statistics.
    pub run: Option<&'a LinkSummary>,
}

fn state_word(state: LinkState) -> &'static str {
    match state {
        LinkState::Disconnected => "disconnected",
        LinkState::Connected => "connected",
        LinkState::Running => "running",
        LinkState::Faulted => "faulted",
    }
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl<'a> LiveLink<'a> {
    /// The message of rig `rig_id`'s `link`, with run `run_id`'s `run` statistics.
    pub fn new(
        rig_id: &'a str,
        link: &'a LinkView,
        run_id: Option<&'a str>,
        run: Option<&'a LinkSummary>,
    ) -> Self {
        LiveLink {
            rig_id,
            address: &link.address,
            mode: link.mode,
            state: state_word(link.state),
            rig_time_s: finite(link.rig_time_s),
            status_bits: link.status_bits,
            latch_reason: link.latch_reason,
            q_m: [finite(link.q[0]), finite(link.q[1])],
            sessions: link.sessions,
            last_error: link.last_error.as_deref(),
            run_id,
            run,
        }
    }

    /// As JSON bytes.
    pub fn to_json(&self) -> Vec<u8> {
        serde_json::to_vec(self).expect("plain data serializes")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outcome::LinkMode;

    #[test]
    fn a_link_message_names_its_rig_state_and_run_and_has_no_nan() {
        let view = LinkView {
            address: "127.0.0.1:9000".into(),
            mode: LinkMode::Lockstep,
            state: LinkState::Connected,
            rig_time_s: f64::NAN,
            status_bits: 32,
            latch_reason: 0,
            q: [0.5, f64::NAN],
            local_address: None,
            last_error: None,
            sessions: 2,
            period_range_s: [1e-5, 1.0],
            period_s: 1e-3,
            terms: None,
            daemon_force_limit_n: [100.0; 2],
            foreign_datagrams: 0,
        };
        let json: serde_json::Value =
            serde_json::from_slice(&LiveLink::new("lab", &view, None, None).to_json()).unwrap();
        assert_eq!(json["rig_id"], "lab");
        assert_eq!(json["state"], "connected");
        assert_eq!(json["mode"], "lockstep");
        assert_eq!(json["rig_time_s"], serde_json::Value::Null);
        assert_eq!(json["q_m"], serde_json::json!([0.5, null]));
        assert_eq!(json["sessions"], 2);
        assert_eq!(json["run"], serde_json::Value::Null);
        // Every key the message has is one its schema declares.
        let schema: serde_json::Value =
            serde_json::from_str(super::super::channels::LINK_JSON_SCHEMA).unwrap();
        for key in json.as_object().unwrap().keys() {
            assert!(schema["properties"].get(key).is_some(), "{key}");
        }
    }
}
