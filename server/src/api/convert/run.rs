//! The StartRun request, and ListRuns: its request (page size, filters, order, the page
//! token) and its reply (the next page's token).
//!
//! A page token is the last id of the page served (a key: runs added or deleted meanwhile
//! shift nothing), framed by a fingerprint of the filter and order it was issued for and
//! a check: `hex(filter) hex(id) hex(check)`. A token edited, made up, or used with
//! another filter or order is INVALID_ARGUMENT naming `page_token`.

use crate::daemon::{ControllerId, LeaseId, RigId, RunId};
use ckcm_plant_sim::TrajectorySpec;
use ckcm_proto::v1 as pb;

use super::{AtField, FieldErrors, FromProto, id, optional_id};
use crate::api::or_default;
use crate::daemon::{RunPage, RunPhase, RunQuery, SimulationOverrides, StartRun};
use crate::run::ClockMode;

/// ListRuns' page size when the request says 0.
pub const DEFAULT_PAGE_SIZE: usize = 100;
/// ListRuns' largest page.
pub const MAX_PAGE_SIZE: usize = 1000;

/// Checked in field order: page size, rig, states, order, then the token (which must
/// fit the filter and order).
impl TryFrom<pb::ListRunsRequest> for RunQuery {
    type Error = FieldErrors;

    fn try_from(req: pb::ListRunsRequest) -> Result<Self, FieldErrors> {
        let pb::ListRunsRequest {
            page_size,
            page_token,
            rig_id,
            states,
            order,
        } = req;
        let page_size = match page_size as usize {
            0 => DEFAULT_PAGE_SIZE,
            n if n <= MAX_PAGE_SIZE => n,
            n => {
                return Err(FieldErrors::new(
                    "page_size",
                    format!("must be 1-{MAX_PAGE_SIZE} (0: {DEFAULT_PAGE_SIZE}), got {n}"),
                ));
            }
        };
        let rig_id = optional_id::<RigId>("rig_id", rig_id)?;
        let mut phases = Vec::with_capacity(states.len());
        for (i, state) in states.into_iter().enumerate() {
            let phase = match pb::RunState::try_from(state) {
                Ok(pb::RunState::Running) => RunPhase::Running,
                Ok(pb::RunState::Ended) => RunPhase::Ended,
                Ok(pb::RunState::Interrupted) => RunPhase::Interrupted,
                _ => {
                    return Err(FieldErrors::new(
                        format!("states[{i}]"),
                        format!(
                            "must be RUN_STATE_RUNNING, RUN_STATE_ENDED or RUN_STATE_INTERRUPTED, got {state}"
                        ),
                    ));
                }
            };
            if !phases.contains(&phase) {
                phases.push(phase);
            }
        }
        phases.sort_by_key(|p| *p as u8);
        let newest_first = match pb::RunOrder::try_from(order) {
            Ok(pb::RunOrder::Unspecified | pb::RunOrder::OldestFirst) => false,
            Ok(pb::RunOrder::NewestFirst) => true,
            Err(_) => {
                return Err(FieldErrors::new(
                    "order",
                    format!(
                        "must be RUN_ORDER_OLDEST_FIRST or RUN_ORDER_NEWEST_FIRST, got {order}"
                    ),
                ));
            }
        };
        let mut query = RunQuery {
            page_size,
            after: None,
            rig_id,
            phases,
            newest_first,
        };
        if !page_token.is_empty() {
            query.after = Some(last_id_of(&query, &page_token)?);
        }
        Ok(query)
    }
}

impl From<RunPage> for pb::ListRunsResponse {
    fn from(page: RunPage) -> Self {
        let RunPage {
            query,
            runs,
            more_after,
            total_size,
        } = page;
        pb::ListRunsResponse {
            runs: runs.iter().map(pb::Run::from).collect(),
            next_page_token: more_after
                .map(|id| page_token(&query, &id))
                .unwrap_or_default(),
            total_size,
        }
    }
}

/// FNV-1a over `parts`, each closed by a separator byte (so `("ab", "c")` ≠ `("a", "bc")`).
fn fnv1a(parts: &[&[u8]]) -> u64 {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for part in parts {
        for &b in part.iter().chain(&[0xff]) {
            hash = (hash ^ u64::from(b)).wrapping_mul(PRIME);
        }
    }
    hash
}

/// The fingerprint of the filter and order of `query` (not its page size: pages may
/// differ in size).
fn filter_key(query: &RunQuery) -> u64 {
    let phases: Vec<u8> = query.phases.iter().map(|p| *p as u8).collect();
    fnv1a(&[
        b"ckcm.v1.ListRuns",
        query.rig_id.as_deref().unwrap_or("").as_bytes(),
        &phases,
        &[u8::from(query.newest_first)],
    ])
}

fn check(filter: u64, id: &str) -> u64 {
    fnv1a(&[
        b"ckcm.v1.ListRuns.check",
        &filter.to_le_bytes(),
        id.as_bytes(),
    ])
}

/// The token of the page after `last_id` under `query`'s filter and order.
fn page_token(query: &RunQuery, last_id: &str) -> String {
    let filter = filter_key(query);
    let id_hex: String = last_id.bytes().map(|b| format!("{b:02x}")).collect();
    format!("{filter:016x}{id_hex}{:016x}", check(filter, last_id))
}

/// The last id a token of `query`'s filter and order carries.
fn last_id_of(query: &RunQuery, token: &str) -> Result<String, FieldErrors> {
    let not_issued = || {
        FieldErrors::new(
            "page_token",
            format!(
                "not a token this daemon issued (pass `next_page_token` of the previous reply as is), got {} bytes",
                token.len()
            ),
        )
    };
    let hex = |s: &str| u64::from_str_radix(s, 16).ok();
    if token.len() < 34 || !token.len().is_multiple_of(2) || !token.is_ascii() {
        return Err(not_issued());
    }
    let (filter, rest) = token.split_at(16);
    let (id_hex, sum) = rest.split_at(rest.len() - 16);
    let bytes: Option<Vec<u8>> = (0..id_hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&id_hex[i..i + 2], 16).ok())
        .collect();
    let (Some(filter), Some(sum), Some(bytes)) = (hex(filter), hex(sum), bytes) else {
        return Err(not_issued());
    };
    let last_id = String::from_utf8(bytes).map_err(|_| not_issued())?;
    if check(filter, &last_id) != sum {
        return Err(not_issued());
    }
    if filter != filter_key(query) {
        return Err(FieldErrors::new(
            "page_token",
            "was issued for another filter or order (rig_id, states, order must stay as on the first page)",
        ));
    }
    id::<RunId>("page_token", last_id).map(String::from)
}

/// Checked field by field in request order: trajectory, clock, simulation (the
/// duration, heartbeat window and caps are the daemon's, against its configuration).
impl TryFrom<pb::StartRunRequest> for StartRun {
    type Error = FieldErrors;

    fn try_from(req: pb::StartRunRequest) -> Result<Self, FieldErrors> {
        let pb::StartRunRequest {
            controller_id,
            trajectory,
            duration_s,
            clock,
            simulation,
            heartbeat_window_s,
            lease_id,
        } = req;
        Ok(StartRun {
            controller_id: id::<ControllerId>("controller_id", controller_id)?,
            // An absent trajectory and one without a kind break the same rule.
            trajectory: TrajectorySpec::from_proto(trajectory.unwrap_or_default())
                .at("trajectory")?,
            duration_s,
            clock: ClockMode::from_proto(clock).at("clock")?,
            simulation: simulation
                .map(SimulationOverrides::try_from)
                .transpose()
                .at("simulation")?
                .unwrap_or_default(),
            heartbeat_window_s: or_default(heartbeat_window_s),
            lease_id: optional_id::<LeaseId>("lease_id", lease_id)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn list_runs_checks_its_page_size_states_order_and_token() {
        let query = |req: pb::ListRunsRequest| RunQuery::try_from(req).map_err(|e| e.to_string());
        let first = query(pb::ListRunsRequest::default()).unwrap();
        assert_eq!((first.page_size, first.newest_first), (100, false));
        assert_eq!(
            (first.after, first.rig_id, first.phases),
            (None, None, vec![])
        );
        for (size, ok) in [(1, true), (1000, true), (1001, false)] {
            let got = query(pb::ListRunsRequest {
                page_size: size,
                ..Default::default()
            });
            assert_eq!(got.is_ok(), ok, "{size}: {got:?}");
        }
        assert_eq!(
            query(pb::ListRunsRequest {
                page_size: 5000,
                ..Default::default()
            })
            .unwrap_err(),
            "page_size: must be 1-1000 (0: 100), got 5000"
        );
        assert!(
            query(pb::ListRunsRequest {
                states: vec![pb::RunState::Ended.into(), 0],
                ..Default::default()
            })
            .unwrap_err()
            .starts_with("states[1]: must be RUN_STATE_RUNNING")
        );
        assert!(
            query(pb::ListRunsRequest {
                order: 7,
                ..Default::default()
            })
            .unwrap_err()
            .starts_with("order: must be")
        );
        // A token round-trips under its own filter and order only.
        let newest = pb::ListRunsRequest {
            rig_id: "sim0".into(),
            states: vec![pb::RunState::Interrupted.into()],
            order: pb::RunOrder::NewestFirst.into(),
            ..Default::default()
        };
        let q = query(newest.clone()).unwrap();
        let token = page_token(&q, "run-20261212-134506-789");
        let next = query(pb::ListRunsRequest {
            page_token: token.clone(),
            page_size: 7,
            ..newest.clone()
        })
        .unwrap();
        assert_eq!(next.after.as_deref(), Some("run-20261212-134506-789"));
        let other = query(pb::ListRunsRequest {
            page_token: token.clone(),
            ..Default::default()
        })
        .unwrap_err();
        assert!(
            other.starts_with("page_token: was issued for another filter"),
            "{other}"
        );
        let mut edited = token.into_bytes();
        edited[20] = if edited[20] == b'0' { b'1' } else { b'0' };
        for bad in [
            String::from_utf8(edited).unwrap(),
            "garbage".into(),
            "ä".repeat(20),
        ] {
            let e = query(pb::ListRunsRequest {
                page_token: bad,
                ..newest.clone()
            })
            .unwrap_err();
            assert!(
                e.starts_with("page_token: not a token this daemon issued"),
                "{e}"
            );
        }
    }

    #[test]
    fn a_start_request_is_checked_in_field_order_and_zero_means_default() {
        let paper = || {
            Some(pb::Trajectory {
                kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
            })
        };
        let start = |req: pb::StartRunRequest| StartRun::try_from(req).map_err(|e| e.to_string());
        let m = start(pb::StartRunRequest {
            clock: 9,
            ..Default::default()
        })
        .unwrap_err();
        assert!(m.starts_with("trajectory: one of"), "{m}");
        let m = start(pb::StartRunRequest {
            trajectory: paper(),
            clock: 9,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(
            m,
            "clock: must be CLOCK_REALTIME or CLOCK_ACCELERATED, got 9"
        );
        let ok = start(pb::StartRunRequest {
            controller_id: "ctl-1".into(),
            trajectory: paper(),
            duration_s: 1.0,
            clock: pb::Clock::Accelerated.into(),
            ..Default::default()
        })
        .unwrap();
        assert_eq!(
            (ok.heartbeat_window_s, ok.lease_id, ok.simulation),
            (None, None, SimulationOverrides::default())
        );
    }
}
