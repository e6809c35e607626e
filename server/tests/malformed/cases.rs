//! One case of each property: CreateController, UpdateController, StartRun (with
//! requests thrown at the run) and every other request.

use super::*;

impl Harness {
    // The four properties.

    pub(crate) fn create(&self, req: pb::CreateControllerRequest) -> CaseResult {
        self.count("CreateController");
        self.keep_pool();
        let before = self.before();
        let result = self.call(ControllerService::create_controller(
            &self.api,
            Request::new(req.clone()),
        ));
        if let Some(created) = self.judge(Req::Create, &before, result)? {
            let mut numbers = Vec::new();
            if let Some(pb::create_controller_request::Source::Spec(spec)) = &req.source {
                spec_numbers(spec, &mut numbers);
            }
            switching_numbers(&req.preset_switching, &mut numbers);
            prop_assert!(all_finite(&numbers), "accepted a non-finite value: {req:?}");
            prop_assert_eq!(&created.rig_id, &req.rig_id);
            let mut stored = Vec::new();
            spec_numbers(created.spec.as_ref().expect("spec"), &mut stored);
            prop_assert!(
                all_finite(&stored),
                "stored a non-finite value: {created:?}"
            );
            self.remember_controller(&created);
        }
        Ok(())
    }

    pub(crate) fn update(&self, case: UpdateCase) -> CaseResult {
        self.count("UpdateController");
        self.keep_pool();
        let controller_id = self.controller_id(&case.controller);
        let mut running = Vec::new();
        if case.while_running
            && let Some(started) = self.helper_run(&controller_id, pb::Clock::Realtime)?
        {
            let run = started.map_err(|s| TestCaseError::fail(format!("helper run: {s:?}")))?;
            self.state_changed();
            running.push(run.id);
        }
        self.update_spec(controller_id, case.spec)?;
        self.end_runs(&running)
    }

    /// UpdateController of `controller_id` to `spec`, judged; what is accepted is finite.
    fn update_spec(&self, controller_id: String, spec: Option<pb::ControllerSpec>) -> CaseResult {
        let req = pb::UpdateControllerRequest {
            controller_id,
            spec,
            ..Default::default()
        };
        let call = self.api.update_controller(Request::new(req.clone()));
        if let Some(updated) = self.ask(Req::Update, call)? {
            let mut numbers = Vec::new();
            spec_numbers(req.spec.as_ref().expect("spec"), &mut numbers);
            prop_assert!(all_finite(&numbers), "accepted a non-finite value: {req:?}");
            self.remember_controller(updated.controller.as_ref().expect("controller"));
        }
        Ok(())
    }

    pub(crate) fn start(&self, case: StartCase) -> CaseResult {
        self.count("StartRun");
        self.keep_pool();
        let mut req = case.request;
        req.controller_id = self.controller_id(&case.controller);
        req.duration_s = self.bounded_duration(&req.controller_id, req.duration_s);
        let before = self.before();
        let result = self.call(RunService::start_run(&self.api, Request::new(req.clone())));
        let Some(run) = self.judge(Req::Start, &before, result)? else {
            return Ok(());
        };
        prop_assert!(
            all_finite(&start_numbers(&req)),
            "accepted a non-finite value: {req:?}"
        );
        self.state_changed();
        let mut runs = vec![run.id.clone()];
        let f = case.followups;
        let subscription = match &f.subscribe {
            Some(shape) => {
                let before = self.before();
                let result = self.subscribe(run.id.clone(), shape);
                self.judge(Req::Subscribe, &before, result)?
            }
            None => None,
        };
        if let Some(spec) = f.update {
            self.update_spec(req.controller_id.clone(), Some(spec))?;
        }
        if f.read_recording {
            self.read_and_export(&run.id)?;
        }
        if f.delete_controller {
            let before = self.before();
            let result = self.call(ControllerService::delete_controller(
                &self.api,
                Request::new(pb::DeleteControllerRequest {
                    controller_id: req.controller_id.clone(),
                }),
            ));
            if self
                .judge(Req::Id("controller_id"), &before, result)?
                .is_some()
            {
                self.forget_controller(&req.controller_id);
            }
        }
        if let Some(same_rig) = f.second_run {
            let rig = &run.rig_id;
            let other = self
                .book
                .borrow()
                .controllers
                .iter()
                .find(|c| (c.rig_id == *rig) == same_rig && c.id != req.controller_id)
                .map(|c| c.id.clone());
            if let Some(other) = other {
                let before = self.before();
                if let Some(result) = self.helper_run(&other, pb::Clock::Accelerated)?
                    && let Some(second) = self.judge(Req::Start, &before, result)?
                {
                    self.state_changed();
                    runs.push(second.id);
                }
            }
        }
        self.end_runs(&runs)?;
        if let Some(stream) = subscription {
            self.drain(
                stream,
                |m| matches!(m.message, Some(pb::telemetry_message::Message::End(_))),
                true,
            )?;
        }
        if f.read_recording {
            self.read_and_export(&run.id)?;
        }
        Ok(())
    }

    pub(crate) fn other(&self, op: Other) -> CaseResult {
        self.count("Get/List/Delete/Stop/Wait/Subscribe/ReadRecording/ExportCsv/Heartbeat/EStop/ResetRig/Lease");
        self.keep_pool();
        let before = self.before();
        match op {
            Other::GetRig(rig_id) => {
                let request = Request::new(pb::GetRigRequest {
                    rig_id: rig_id.clone(),
                });
                if let Some(rig) = self.ask(Req::Id("rig_id"), self.api.get_rig(request))? {
                    prop_assert_eq!(rig.id, rig_id);
                }
            }
            Other::ListControllers(rig_id) => {
                let listed = self
                    .api
                    .list_controllers(Request::new(pb::ListControllersRequest {
                        rig_id: rig_id.clone(),
                    }));
                if let Some(list) = self.ask(Req::Id("rig_id"), listed)? {
                    prop_assert!(
                        list.controllers
                            .iter()
                            .all(|c| rig_id.is_empty() || c.rig_id == rig_id)
                    );
                }
            }
            Other::GetController(id) => {
                let controller_id = self.controller_id(&id);
                let request = Request::new(pb::GetControllerRequest { controller_id });
                self.ask(Req::Id("controller_id"), self.api.get_controller(request))?;
            }
            Other::DeleteController(id) => {
                let controller_id = self.controller_id(&id);
                let r = self.call(ControllerService::delete_controller(
                    &self.api,
                    Request::new(pb::DeleteControllerRequest {
                        controller_id: controller_id.clone(),
                    }),
                ));
                if self.judge(Req::Id("controller_id"), &before, r)?.is_some() {
                    self.forget_controller(&controller_id);
                }
            }
            Other::GetRun(id) => {
                let run_id = self.run_id(&id);
                let request = Request::new(pb::GetRunRequest { run_id });
                self.ask(Req::Id("run_id"), self.api.get_run(request))?;
            }
            Other::StopRun(id) => {
                let (run_id, lease_id) = (self.run_id(&id), String::new());
                let request = Request::new(pb::StopRunRequest { run_id, lease_id });
                self.ask(Req::Id("run_id"), self.api.stop_run(request))?;
            }
            Other::WaitRun(id) => {
                let run_id = self.run_id(&id);
                let request = Request::new(pb::WaitRunRequest { run_id });
                self.ask(Req::Id("run_id"), self.api.wait_run(request))?;
            }
            Other::Subscribe(id, shape) => {
                let r = self.subscribe(self.run_id(&id), &shape);
                if let Some(stream) = self.judge(Req::Subscribe, &before, r)? {
                    self.drain(
                        stream,
                        |m| matches!(m.message, Some(pb::telemetry_message::Message::End(_))),
                        true,
                    )?;
                }
            }
            Other::ReadRecording(id) | Other::ExportCsv(id) => {
                self.read_and_export(&self.run_id(&id))?;
            }
            Other::Heartbeat(id) => {
                let run_id = self.run_id(&id);
                let request = Request::new(pb::HeartbeatRequest { run_id });
                self.ask(Req::Id("run_id"), self.api.heartbeat(request))?;
            }
            Other::EStop(rig_id) => {
                // An empty rig_id e-stops every rig; an accepted one is reset at once so
                // later cases still reach the accepted path.
                let r = self.call(SafetyService::e_stop(
                    &self.api,
                    Request::new(pb::EStopRequest {
                        rig_id,
                        by: "proptest".into(),
                    }),
                ));
                if let Some(reply) = self.judge(Req::Id("rig_id"), &before, r)? {
                    for rig in reply.rigs {
                        prop_assert_eq!(rig.state, pb::RigState::Estopped as i32);
                        let reset = self.reset(rig.id.clone());
                        prop_assert!(reset.is_ok(), "reset {}: {reset:?}", rig.id);
                    }
                    self.state_changed();
                }
            }
            Other::ResetRig(rig_id) => {
                let r = self.reset(rig_id);
                if self.judge(Req::Id("rig_id"), &before, r)?.is_some() {
                    self.state_changed();
                }
            }
            Other::AcquireLease(req) => {
                let r = self.call(SafetyService::acquire_lease(&self.api, Request::new(req)));
                if let Some(lease) = self.judge(Req::Lease, &before, r)? {
                    prop_assert!(lease.timeout_s.is_finite() && lease.timeout_s > 0.0);
                    // Give it back, so later cases are not refused for want of a lease.
                    let released = self.call(SafetyService::release_lease(
                        &self.api,
                        Request::new(pb::ReleaseLeaseRequest {
                            lease_id: lease.lease_id.clone(),
                        }),
                    ));
                    prop_assert!(released.is_ok(), "release {}: {released:?}", lease.lease_id);
                    self.state_changed();
                }
            }
            Other::RetainLease(lease_id) => {
                let request = Request::new(pb::RetainLeaseRequest { lease_id });
                self.ask(Req::Id("lease_id"), self.api.retain_lease(request))?;
            }
            Other::ReleaseLease(lease_id) => {
                let r = self.call(SafetyService::release_lease(
                    &self.api,
                    Request::new(pb::ReleaseLeaseRequest { lease_id }),
                ));
                if self.judge(Req::Id("lease_id"), &before, r)?.is_some() {
                    self.state_changed();
                }
            }
        }
        Ok(())
    }
}
