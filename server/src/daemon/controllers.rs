//! Controllers: create, read, list, update (live, at a tick boundary, when the
//! controller runs) and delete.

use std::time::Duration;

use ckcm_control::{Controller, ControllerConfig};

use super::registry::{ControllerEntry, creation_order};
use super::{ControllerView, Daemon, DaemonError, RunNotice};
use crate::recorder::UpdateEvent;
use crate::run::{RunCommand, UpdateRefused, UpdateReply};

impl Daemon {
    /// Creates a controller on `rig_id` after validating `config` for the rig's joints.
    pub fn create_controller(
        &self,
        rig_id: &str,
        config: ControllerConfig,
    ) -> Result<ControllerView, DaemonError> {
        Controller::<2>::new(&config).map_err(|e| DaemonError::fields("", &e.0))?;
        let mut reg = self.registry();
        reg.rig(rig_id)?;
        let id = self.new_id("ctl");
        reg.controllers.insert(
            id.clone(),
            ControllerEntry {
                rig_id: rig_id.to_owned(),
                config: config.clone(),
            },
        );
        Ok(ControllerView {
            id,
            rig_id: rig_id.to_owned(),
            config,
            active_run: None,
        })
    }

    /// One controller.
    pub fn get_controller(&self, id: &str) -> Result<ControllerView, DaemonError> {
        self.registry().controller_view(id)
    }

    /// Controllers, optionally of one rig.
    pub fn list_controllers(&self, rig_id: Option<&str>) -> Vec<ControllerView> {
        let reg = self.registry();
        let mut list = reg
            .controllers
            .iter()
            .filter(|(_, c)| rig_id.is_none_or(|r| c.rig_id == r))
            .filter_map(|(id, _)| reg.controller_view(id).ok())
            .collect::<Vec<_>>();
        list.sort_by_key(|c| creation_order(&c.id));
        list
    }

    /// Replaces a controller's parameters. While it runs, the new ones reach the loop at
    /// a tick boundary, and the run's recording gets an `update` event naming `caller`;
    /// the result names that tick. A rejected update changes nothing.
    pub async fn update_controller(
        &self,
        id: &str,
        config: ControllerConfig,
        lease_id: Option<&str>,
        caller: &str,
    ) -> Result<(ControllerView, Option<u64>), DaemonError> {
        let built =
            Controller::<2>::new(&config).map_err(|e| DaemonError::fields("spec.", &e.0))?;
        let pending = {
            let reg = self.registry();
            let entry = reg.controller(id)?;
            reg.check_lease(&entry.rig_id, lease_id)?;
            if let Some(rig) = reg.starting_with_controller(id) {
                return Err(DaemonError::FailedPrecondition(format!(
                    "controller `{id}`: a run of it is starting on rig `{rig}`; update it once StartRun has returned"
                )));
            }
            match reg.active_run_of_controller(id) {
                Some(run_id) => {
                    if config.period_s != entry.config.period_s {
                        return Err(DaemonError::InvalidArgument(format!(
                            "spec.period_s: cannot change while the controller runs (is {}, asked {})",
                            entry.config.period_s, config.period_s
                        )));
                    }
                    let (reply, answer) = tokio::sync::oneshot::channel();
                    // Built here, off the loop; the loop fills in the tick and sequence.
                    let event = Box::new(UpdateEvent {
                        tick: 0,
                        caller: caller.to_owned(),
                        controller: config.clone(),
                        sequence: 0,
                    });
                    reg.runs[run_id]
                        .handle
                        .commands
                        .try_send(RunCommand::Update {
                            controller: Box::new(built),
                            event,
                            reply,
                        })
                        .map_err(|_| {
                            DaemonError::FailedPrecondition(format!(
                                "run `{run_id}` is not taking commands; try again"
                            ))
                        })?;
                    Some((run_id.to_owned(), answer))
                }
                None => None,
            }
        };
        let mut run_id = None;
        let effective = match pending {
            None => None,
            // The boxes the loop hands back (old parameters, a refused event) are freed
            // here, off the loop.
            Some((run, answer)) => match tokio::time::timeout(Duration::from_secs(5), answer).await
            {
                Ok(Ok(UpdateReply {
                    effective: Ok(tick),
                    ..
                })) => {
                    run_id = Some(run);
                    Some(tick)
                }
                Ok(Ok(UpdateReply {
                    effective: Err(UpdateRefused::PeriodDiffers),
                    ..
                })) => {
                    return Err(DaemonError::InvalidArgument(
                        "spec.period_s: cannot change while the controller runs".into(),
                    ));
                }
                Ok(Ok(UpdateReply {
                    effective: Err(UpdateRefused::EventQueueFull),
                    ..
                })) => {
                    return Err(DaemonError::FailedPrecondition(format!(
                        "run `{run}` has {} updates waiting to be recorded; nothing changed, try again",
                        crate::run::EVENT_QUEUE_CAPACITY
                    )));
                }
                // The run ended before its next tick: the update applies to the stored
                // configuration only.
                Ok(Err(_)) => None,
                Err(_) => {
                    return Err(DaemonError::Internal(
                        "the run did not take the update within 5 s".into(),
                    ));
                }
            },
        };
        let mut reg = self.registry();
        if let (Some(run_id), Some(tick)) = (&run_id, effective) {
            let sequence = reg.note_update(run_id, config.clone());
            self.notices.send(RunNotice::Updated {
                run_id: run_id.clone(),
                rig_id: reg.controller(id)?.rig_id.clone(),
                update: std::sync::Arc::new(UpdateEvent {
                    tick,
                    caller: caller.to_owned(),
                    controller: config.clone(),
                    sequence,
                }),
            });
        }
        reg.controller_mut(id)?.config = config;
        let view = reg.controller_view(id).expect("present");
        Ok((view, effective))
    }

    /// Deletes a controller that is not running.
    pub fn delete_controller(&self, id: &str) -> Result<(), DaemonError> {
        let mut reg = self.registry();
        reg.controller(id)?;
        if let Some(run) = reg.active_run_of_controller(id) {
            return Err(DaemonError::FailedPrecondition(format!(
                "controller `{id}` is running in run `{run}`; stop the run first"
            )));
        }
        if let Some(rig) = reg.starting_with_controller(id) {
            return Err(DaemonError::FailedPrecondition(format!(
                "controller `{id}`: a run of it is starting on rig `{rig}`; stop the run first"
            )));
        }
        reg.controllers.remove(id);
        Ok(())
    }
}
