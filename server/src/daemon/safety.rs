//! The safety operations: the e-stop (any operator, lease or not), the reset that clears
//! it and a run's latched end, and rig leases (acquire, take over, retain, release).
//!
//! A halt is asked through the run's lock-free halt cell; the e-stop then waits for the
//! run's end outside the registry lock.

use ckcm_control::params::short;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::registry::LeaseEntry;
use super::{Daemon, DaemonError, EstopRecord, LeaseView, RigView};
use crate::config::LEASE_TIMEOUT_RANGE_S;
use crate::run::Deadman;
use crate::wall_clock::unix_now;
use ckcm_engine::HaltRule;

impl Daemon {
    /// E-stops one rig, or every rig (`None`): latches the e-stop, makes the going run
    /// apply zero force at its next tick (ending ESTOP), and waits (up to 2 s) until it
    /// has. Any operator may press it, lease or not.
    pub async fn estop(&self, rig_id: Option<&str>, by: &str) -> Result<Vec<RigView>, DaemonError> {
        let (ids, watches) = {
            let mut reg = self.registry();
            let ids: Vec<String> = match rig_id {
                Some(id) => {
                    reg.rig(id)?;
                    vec![id.to_owned()]
                }
                None => reg.rigs.keys().cloned().collect(),
            };
            let mut watches = Vec::new();
            for id in &ids {
                let active = reg.active_run_of_rig(id).map(str::to_owned);
                if let Some(run_id) = &active {
                    let status = &reg.runs[run_id].handle.status;
                    status.request_halt(HaltRule::EStop);
                    watches.push(status.watch_end());
                }
                let rig = reg.rig_mut(id)?;
                if rig.estop.is_none() {
                    rig.totals.estops += 1;
                    rig.estop = Some(EstopRecord {
                        by: by.to_owned(),
                        at_unix_s: unix_now(),
                        run_id: active,
                    });
                }
                tracing::warn!(rig = %id, by, "e-stop latched");
            }
            (ids, watches)
        };
        for mut w in watches {
            let _ = tokio::time::timeout(Duration::from_secs(2), w.wait_for(Option::is_some)).await;
        }
        let reg = self.registry();
        Ok(ids.iter().filter_map(|id| reg.rig_view(id).ok()).collect())
    }

    /// Clears a rig's e-stop and the latched end of its last run, so runs may start
    /// again. Refused while a run is going.
    pub fn reset_rig(&self, rig_id: &str, by: &str) -> Result<RigView, DaemonError> {
        let link = {
            let reg = self.registry();
            reg.rig(rig_id)?;
            if let Some(run) = reg.active_run_of_rig(rig_id) {
                return Err(DaemonError::FailedPrecondition(format!(
                    "rig `{rig_id}` has run `{run}` going; stop it before a reset"
                )));
            }
            reg.rig(rig_id)?.link.clone()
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
        let cleared_estop = rig.estop.take();
        rig.reset_run = rig.last_run.clone();
        tracing::warn!(rig = %rig_id, by, estop_cleared = cleared_estop.is_some(), "rig reset");
        reg.rig_view(rig_id)
    }

    /// Acquires a rig's lease for `holder`. A live lease held by someone else is refused
    /// unless `take_over`, which revokes it (runs started under it halt LEASE_REVOKED)
    /// and records whom it was taken from.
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
        if holder.is_empty() || holder.len() > 128 || holder.chars().any(char::is_control) {
            return Err(DaemonError::InvalidArgument(
                "holder: must be 1-128 printable characters".into(),
            ));
        }
        let mut reg = self.registry();
        let rig = reg.rig(rig_id)?;
        let mut taken_over_from = None;
        if let Some(old) = rig.lease.as_ref().filter(|l| l.live()) {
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
            for run in reg.runs.values() {
                if run.running() && run.lease_id.as_deref() == Some(old_id.as_str()) {
                    run.handle.status.request_halt(HaltRule::LeaseRevoked);
                }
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
        reg.rig_mut(rig_id)?.lease = Some(entry);
        Ok(view)
    }

    /// Keeps a lease alive; a stale one cannot be revived (acquire it again).
    pub fn retain_lease(&self, lease_id: &str) -> Result<LeaseView, DaemonError> {
        let reg = self.registry();
        let rig_id = reg.rig_of_lease(lease_id)?;
        let lease = reg.rigs[&rig_id].lease.as_ref().expect("found");
        if !lease.timer.beat() {
            return Err(DaemonError::FailedPrecondition(format!(
                "lease_id: `{lease_id}` went stale (not retained within {} s); acquire the lease again",
                lease.timer.window().as_secs_f64()
            )));
        }
        Ok(lease.view(&rig_id))
    }

    /// Gives a lease back. Refused while a run started under it is going.
    pub fn release_lease(&self, lease_id: &str) -> Result<(), DaemonError> {
        let mut reg = self.registry();
        let rig_id = reg.rig_of_lease(lease_id)?;
        if let Some((run_id, _)) = reg
            .runs
            .iter()
            .find(|(_, r)| r.running() && r.lease_id.as_deref() == Some(lease_id))
        {
            return Err(DaemonError::FailedPrecondition(format!(
                "run `{run_id}` was started under lease `{lease_id}` and is going; stop it first"
            )));
        }
        reg.rig_mut(&rig_id)?.lease = None;
        Ok(())
    }
}
