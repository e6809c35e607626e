//! The safety operations: the e-stop (any operator, lease or not), the reset that clears
//! it and a run's latched end, and rig leases (acquire, take over, retain, release).
//!
//! The e-stop, retain and release take only each rig's own safety lock
//! ([`super::rig_safety`]), never the registry's, so no StartRun, sweep, retention or
//! other rig's link can delay them. A halt is asked through the run's lock-free halt
//! cell; the e-stop then waits for the run's end outside every lock, and only its reply
//! (the rigs' views) takes the registry lock, which is never held across slow work.

use ckcm_control::params::short;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::rig_safety::{LeaseEntry, RunSlot};
use super::{Daemon, DaemonError, EstopRecord, LeaseId, LeaseView, RigId, RigView};
use crate::config::LEASE_TIMEOUT_RANGE_S;
use crate::run::Deadman;
use crate::wall_clock::unix_now;
use ckcm_engine::HaltRule;

/// The most characters of a free-text `by` or `holder` kept.
pub const MAX_NAME_CHARS: usize = 128;

/// A free-text name as the daemon keeps and echoes it: control characters (terminal
/// escape codes among them) written as escapes (`\n`, `\r`, `\t`, `\x1b`: the form
/// ckcmctl prints), cut to [`MAX_NAME_CHARS`]. An e-stop is never refused for its
/// `by`: it is cleaned instead.
pub fn clean_name(name: &str) -> String {
    let mut kept = String::with_capacity(name.len().min(4 * MAX_NAME_CHARS));
    for c in name.chars() {
        match c {
            '\n' => kept.push_str("\\n"),
            '\r' => kept.push_str("\\r"),
            '\t' => kept.push_str("\\t"),
            c if c.is_control() => kept.push_str(&format!("\\x{:02x}", u32::from(c))),
            c => kept.push(c),
        }
    }
    kept.chars().take(MAX_NAME_CHARS).collect()
}

impl Daemon {
    /// E-stops one rig, or every rig (`None`): latches the e-stop, makes the going run
    /// apply zero force at its next tick (ending ESTOP) or rolls back a start being
    /// prepared, and waits (up to 2 s) until the run has ended. Any operator may press
    /// it, lease or not. `arrived_unix_s` is when the request reached the daemon: the
    /// halt record keeps it.
    pub async fn estop(
        &self,
        rig_id: Option<&str>,
        by: &str,
        arrived_unix_s: f64,
    ) -> Result<Vec<RigView>, DaemonError> {
        let by = &clean_name(by);
        let rigs: Vec<(&String, _)> = match rig_id {
            Some(id) => {
                let (id, rig) = self
                    .safety
                    .rigs()
                    .find(|(r, _)| r.as_str() == id)
                    .ok_or_else(|| DaemonError::not_found::<RigId>(id))?;
                vec![(id, rig)]
            }
            None => self.safety.rigs().collect(),
        };
        let mut watches = Vec::new();
        for (id, rig) in &rigs {
            let mut state = rig.lock();
            let halted = match &state.run {
                RunSlot::Current(run) if run.running() => {
                    run.status.request_halt_at(HaltRule::EStop, arrived_unix_s);
                    watches.push(run.status.watch_end());
                    Some(run.run_id.clone())
                }
                RunSlot::Starting(start) => {
                    start
                        .status
                        .request_halt_at(HaltRule::EStop, arrived_unix_s);
                    None
                }
                _ => None,
            };
            if state.estop.is_none() {
                rig.count_estop();
                state.estop = Some(EstopRecord {
                    by: by.to_owned(),
                    at_unix_s: arrived_unix_s,
                    run_id: halted,
                });
            }
            drop(state);
            tracing::warn!(rig = %id, by, "e-stop latched");
        }
        for mut w in watches {
            let _ = tokio::time::timeout(Duration::from_secs(2), w.wait_for(Option::is_some)).await;
        }
        let ids: Vec<String> = rigs.iter().map(|(id, _)| (*id).clone()).collect();
        let reg = self.registry();
        Ok(ids.iter().filter_map(|id| reg.rig_view(id).ok()).collect())
    }

    /// Clears a rig's e-stop and the latched end of its last run, so runs may start
    /// again. Refused while a run is going or being started.
    pub fn reset_rig(&self, rig_id: &str, by: &str) -> Result<RigView, DaemonError> {
        let by = &clean_name(by);
        let link = {
            let reg = self.registry();
            let rig = reg.rig(rig_id)?;
            if let Some(run) = reg.active_run_of_rig(rig_id) {
                return Err(DaemonError::FailedPrecondition(format!(
                    "rig `{rig_id}` has run `{run}` going; stop it before a reset"
                )));
            }
            if rig.safety.lock().starting().is_some() {
                return Err(DaemonError::FailedPrecondition(format!(
                    "rig `{rig_id}`: a StartRun is preparing a run on it; reset once it has returned"
                )));
            }
            rig.link.clone()
        };
        // A remote rig gets RESET and is waited for (bounded) outside the registry lock.
        if let Some(link) = link
            && let Err(e) = link.reset()
        {
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}`: {e}"
            )));
        }
        let mut reg = self.registry();
        let rig = reg.rig_mut(rig_id)?;
        let cleared_estop = {
            let mut state = rig.safety.lock();
            if state.starting().is_some() {
                return Err(DaemonError::FailedPrecondition(format!(
                    "rig `{rig_id}`: a StartRun is preparing a run on it; reset once it has returned"
                )));
            }
            state.estop.take()
        };
        rig.reset_run = rig.last_run.clone();
        tracing::warn!(rig = %rig_id, by, estop_cleared = cleared_estop.is_some(), "rig reset");
        reg.rig_view(rig_id)
    }

    /// Acquires a rig's lease for `holder`. A live lease held by someone else is refused
    /// unless `take_over`, which revokes it (runs started under it halt LEASE_REVOKED, a
    /// start under it rolls back) and records whom it was taken from.
    pub fn acquire_lease(
        &self,
        rig_id: &str,
        holder: &str,
        timeout_s: Option<f64>,
        take_over: bool,
    ) -> Result<LeaseView, DaemonError> {
        let timeout_s = timeout_s.unwrap_or(self.config.safety.lease_timeout_s);
        let (lo, hi) = LEASE_TIMEOUT_RANGE_S;
        if !(timeout_s >= lo && timeout_s <= hi) {
            return Err(DaemonError::InvalidArgument(format!(
                "timeout_s: must be between {lo} and {hi} s (0: the configured {} s), got {}",
                self.config.safety.lease_timeout_s,
                short(timeout_s)
            )));
        }
        if holder.is_empty()
            || holder.chars().count() > MAX_NAME_CHARS
            || holder.chars().any(char::is_control)
        {
            return Err(DaemonError::InvalidArgument(format!(
                "holder: must be 1-{MAX_NAME_CHARS} printable characters"
            )));
        }
        let rig = self
            .safety
            .rig(rig_id)
            .ok_or_else(|| DaemonError::not_found::<RigId>(rig_id))?;
        let mut state = rig.lock();
        let mut taken_over_from = None;
        if let Some(old) = state.live_lease() {
            if !take_over {
                return Err(DaemonError::FailedPrecondition(format!(
                    "rig `{rig_id}` is leased by `{}` (lease `{}`, retained {:.3} s ago, timeout {} s); wait until it goes stale or take it over (take_over)",
                    old.holder,
                    old.id,
                    old.timer.since_last(Instant::now()).as_secs_f64(),
                    old.timer.window().as_secs_f64()
                )));
            }
            let old_id = old.id.clone();
            taken_over_from = Some(old.holder.clone());
            let now = unix_now();
            match &state.run {
                RunSlot::Current(run)
                    if run.running() && run.lease_id.as_deref() == Some(old_id.as_str()) =>
                {
                    run.status.request_halt_at(HaltRule::LeaseRevoked, now);
                }
                RunSlot::Starting(start) if start.lease_id.as_deref() == Some(old_id.as_str()) => {
                    start.status.request_halt_at(HaltRule::LeaseRevoked, now);
                }
                _ => {}
            }
            tracing::warn!(rig = %rig_id, from = %taken_over_from.as_deref().unwrap_or(""), to = holder, lease = %old_id, "lease taken over");
        }
        let entry = LeaseEntry {
            id: self.new_id("lease"),
            holder: holder.to_owned(),
            timer: Arc::new(Deadman::new(Duration::from_secs_f64(timeout_s))),
            acquired_unix_s: unix_now(),
            taken_over_from,
        };
        let view = entry.view(rig_id);
        state.lease = Some(entry);
        Ok(view)
    }

    /// Keeps a lease alive; a stale one cannot be revived (acquire it again).
    pub fn retain_lease(&self, lease_id: &str) -> Result<LeaseView, DaemonError> {
        let (rig_id, state) = self
            .safety
            .find_lease(lease_id)
            .ok_or_else(|| DaemonError::not_found::<LeaseId>(lease_id))?;
        let lease = state.lease.as_ref().expect("found by its id");
        if !lease.timer.beat() {
            return Err(DaemonError::FailedPrecondition(format!(
                "lease_id: `{lease_id}` went stale (not retained within {} s); acquire the lease again",
                lease.timer.window().as_secs_f64()
            )));
        }
        Ok(lease.view(rig_id))
    }

    /// Gives a lease back. Refused while a run started (or being started) under it goes.
    pub fn release_lease(&self, lease_id: &str) -> Result<(), DaemonError> {
        let (_, mut state) = self
            .safety
            .find_lease(lease_id)
            .ok_or_else(|| DaemonError::not_found::<LeaseId>(lease_id))?;
        match &state.run {
            RunSlot::Current(run) if run.running() && run.lease_id.as_deref() == Some(lease_id) => {
                return Err(DaemonError::FailedPrecondition(format!(
                    "run `{}` was started under lease `{lease_id}` and is going; stop it first",
                    run.run_id
                )));
            }
            RunSlot::Starting(start) if start.lease_id.as_deref() == Some(lease_id) => {
                return Err(DaemonError::FailedPrecondition(format!(
                    "a run is being started under lease `{lease_id}`; stop it once StartRun has returned"
                )));
            }
            _ => {}
        }
        state.lease = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_name_keeps_its_control_characters_as_escapes_and_at_most_128_characters() {
        assert_eq!(clean_name("alice"), "alice");
        assert_eq!(
            clean_name("\u{1b}[2J\u{1b}]0;pwned\u{7}bob"),
            "\\x1b[2J\\x1b]0;pwned\\x07bob"
        );
        assert!(!clean_name("a\nb\r\u{9b}c").chars().any(char::is_control));
        let long = "é".repeat(300);
        assert_eq!(clean_name(&long).chars().count(), MAX_NAME_CHARS);
    }

    #[tokio::test]
    async fn an_estop_by_a_name_with_escape_codes_is_taken_and_kept_escaped() {
        let dir = ckcm_testkit::ScratchDir::new("estop-by");
        let overrides = crate::config::Overrides {
            data_dir: Some(dir.path().to_path_buf()),
            ..crate::config::Overrides::default()
        };
        let config =
            crate::config::DaemonConfig::load(None, std::iter::empty(), &overrides).unwrap();
        let d = Daemon::new(config);
        let rigs = d
            .estop(Some("sim0"), "\u{1b}[31mmallory", 1.0)
            .await
            .unwrap();
        let estop = rigs[0].estop.as_ref().expect("latched");
        assert_eq!(estop.by, "\\x1b[31mmallory");
        assert_eq!(estop.at_unix_s, 1.0);
    }
}
