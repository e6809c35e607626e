//! The daemon under test (its gRPC services called directly, no network) and the
//! bookkeeping: snapshots, the judging of an outcome, the pool of controllers and runs.

use super::*;

// ---------------------------------------------------------------------------------------
// The daemon under test and the test's bookkeeping
// ---------------------------------------------------------------------------------------

/// What must not change on a rejection: rigs, controllers with their specs, runs with
/// their configuration (not their progress, which goes on by itself).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Snapshot {
    pub(crate) rigs: Vec<pb::Rig>,
    pub(crate) controllers: Vec<pb::Controller>,
    pub(crate) runs: Vec<RunConfig>,
}

/// A run's id, rig, controller, law, clock, total ticks, period (bits) and recording.
pub(crate) type RunConfig = (String, String, String, i32, i32, u64, u64, String);

#[derive(Clone, Debug)]
pub(crate) struct ControllerInfo {
    pub(crate) id: String,
    pub(crate) rig_id: String,
    pub(crate) period_s: f64,
}

#[derive(Default)]
pub(crate) struct Book {
    pub(crate) controllers: Vec<ControllerInfo>,
    /// Ended runs.
    pub(crate) runs: Vec<String>,
    pub(crate) snapshot: Option<Snapshot>,
    /// Panics counted when the current case began.
    pub(crate) panics_before: usize,
    pub(crate) cases: BTreeMap<&'static str, usize>,
    pub(crate) outcomes: BTreeMap<String, usize>,
}

pub(crate) struct Harness {
    pub(crate) rt: tokio::runtime::Runtime,
    pub(crate) api: Api,
    pub(crate) book: RefCell<Book>,
}

pub(crate) type CaseResult = Result<(), TestCaseError>;

/// The id `id` stands for: a known one picked by index (`none` while there is none), or
/// the text as drawn.
fn resolve(id: &Id, known: &[&str], none: &str) -> String {
    match id {
        Id::Known(_) if known.is_empty() => none.into(),
        Id::Known(i) => known[i % known.len()].into(),
        Id::Text(t) => t.clone(),
    }
}

impl Harness {
    pub(crate) fn call<T>(
        &self,
        f: impl Future<Output = Result<tonic::Response<T>, Status>>,
    ) -> Result<T, Status> {
        self.rt.block_on(async {
            tokio::time::timeout(CALL_TIMEOUT, f)
                .await
                .unwrap_or_else(|_| Err(Status::deadline_exceeded("the call hung")))
                .map(tonic::Response::into_inner)
        })
    }

    pub(crate) fn snapshot(&self) -> Snapshot {
        let mut rigs = self
            .call(RigService::list_rigs(
                &self.api,
                Request::new(pb::ListRigsRequest {}),
            ))
            .expect("list rigs")
            .rigs;
        for r in &mut rigs {
            r.state = 0;
            r.active_run_id.clear();
            // A run accepted earlier may trip on its own while a later request is judged;
            // the latch it leaves is that run's doing, not the request's.
            r.latched = None;
        }
        let mut controllers = self
            .call(ControllerService::list_controllers(
                &self.api,
                Request::new(pb::ListControllersRequest::default()),
            ))
            .expect("list controllers")
            .controllers;
        for c in &mut controllers {
            c.active_run_id.clear();
        }
        let runs = self
            .call(RunService::list_runs(
                &self.api,
                Request::new(pb::ListRunsRequest::default()),
            ))
            .expect("list runs")
            .runs
            .into_iter()
            .map(|r| {
                (
                    r.id,
                    r.rig_id,
                    r.controller_id,
                    r.law,
                    r.clock,
                    r.total_ticks,
                    r.period_s.to_bits(),
                    r.recording_path,
                )
            })
            .collect();
        Snapshot {
            rigs,
            controllers,
            runs,
        }
    }

    /// The state before a request: the last snapshot (state changes only by accepted
    /// requests, after which it is taken anew).
    pub(crate) fn before(&self) -> Snapshot {
        if let Some(s) = &self.book.borrow().snapshot {
            return s.clone();
        }
        let s = self.snapshot();
        self.book.borrow_mut().snapshot = Some(s.clone());
        s
    }

    pub(crate) fn state_changed(&self) {
        self.book.borrow_mut().snapshot = None;
    }

    pub(crate) fn tally(&self, outcome: String) {
        *self.book.borrow_mut().outcomes.entry(outcome).or_default() += 1;
    }

    /// Checks a result: a rejection by the rules, with the state unchanged.
    pub(crate) fn judge<T>(
        &self,
        req: Req,
        before: &Snapshot,
        result: Result<T, Status>,
    ) -> Result<Option<T>, TestCaseError> {
        let panics = PANICS.load(Ordering::SeqCst) - self.book.borrow().panics_before;
        prop_assert_eq!(
            panics,
            0,
            "{} panic(s) in this case (see the output above)",
            panics
        );
        match result {
            Ok(v) => {
                self.tally("accepted".into());
                Ok(Some(v))
            }
            Err(status) => {
                self.tally(format!("{:?}", status.code()));
                check_rejection(req, &status)?;
                let after = self.snapshot();
                prop_assert!(
                    *before == after,
                    "{req:?} was rejected ({}) but changed the state:\nbefore {before:?}\nafter {after:?}",
                    status.message()
                );
                Ok(None)
            }
        }
    }

    /// Makes the call `f` (not yet started) and judges it against the state before it.
    pub(crate) fn ask<T>(
        &self,
        req: Req,
        f: impl Future<Output = Result<tonic::Response<T>, Status>>,
    ) -> Result<Option<T>, TestCaseError> {
        let before = self.before();
        let result = self.call(f);
        self.judge(req, &before, result)
    }

    /// ResetRig of `rig_id`, by the property test.
    pub(crate) fn reset(&self, rig_id: String) -> Result<pb::Rig, Status> {
        let by = "proptest".into();
        self.call(
            self.api
                .reset_rig(Request::new(pb::ResetRigRequest { rig_id, by })),
        )
    }

    pub(crate) fn controller_id(&self, id: &Id) -> String {
        let book = self.book.borrow();
        let known: Vec<&str> = book.controllers.iter().map(|c| c.id.as_str()).collect();
        resolve(id, &known, "ctl-0")
    }

    pub(crate) fn run_id(&self, id: &Id) -> String {
        let book = self.book.borrow();
        let known: Vec<&str> = book.runs.iter().map(String::as_str).collect();
        resolve(id, &known, "run-0")
    }

    pub(crate) fn controller_info(&self, id: &str) -> Option<ControllerInfo> {
        self.book
            .borrow()
            .controllers
            .iter()
            .find(|c| c.id == id)
            .cloned()
    }

    pub(crate) fn count(&self, property: &'static str) {
        let mut book = self.book.borrow_mut();
        *book.cases.entry(property).or_default() += 1;
        book.panics_before = PANICS.load(Ordering::SeqCst);
    }

    /// Keeps a few controllers on each rig, and not too many in all.
    pub(crate) fn keep_pool(&self) {
        for rig in ["sim0", "sim1"] {
            let have = self
                .book
                .borrow()
                .controllers
                .iter()
                .filter(|c| c.rig_id == rig)
                .count();
            for _ in have..2 {
                let created = self
                    .call(ControllerService::create_controller(
                        &self.api,
                        Request::new(pb::CreateControllerRequest {
                            rig_id: rig.into(),
                            source: Some(pb::create_controller_request::Source::Preset(
                                pb::Law::SynTdeNftsmc.into(),
                            )),
                            preset_switching: None,
                        }),
                    ))
                    .expect("preset controller");
                self.remember_controller(&created);
            }
        }
        while self.book.borrow().controllers.len() > 12 {
            let oldest = self.book.borrow_mut().controllers.remove(0);
            self.call(ControllerService::delete_controller(
                &self.api,
                Request::new(pb::DeleteControllerRequest {
                    controller_id: oldest.id.clone(),
                }),
            ))
            .expect("delete an idle controller");
            self.state_changed();
        }
    }

    pub(crate) fn remember_controller(&self, c: &pb::Controller) {
        let period_s = c.spec.as_ref().map_or(f64::NAN, |s| s.period_s);
        let mut book = self.book.borrow_mut();
        match book.controllers.iter_mut().find(|k| k.id == c.id) {
            Some(k) => k.period_s = period_s,
            None => book.controllers.push(ControllerInfo {
                id: c.id.clone(),
                rig_id: c.rig_id.clone(),
                period_s,
            }),
        }
        book.snapshot = None;
    }

    pub(crate) fn forget_controller(&self, id: &str) {
        let mut book = self.book.borrow_mut();
        book.controllers.retain(|c| c.id != id);
        book.snapshot = None;
    }

    /// Shortens a valid duration that would make a long run on `controller`.
    pub(crate) fn bounded_duration(&self, controller: &str, duration_s: f64) -> f64 {
        match self.controller_info(controller) {
            Some(c)
                if duration_s.is_finite()
                    && duration_s > 0.0
                    && duration_s <= 3600.0
                    && duration_s / c.period_s > MAX_TEST_TICKS =>
            {
                c.period_s * 1000.0
            }
            _ => duration_s,
        }
    }

    /// Stops the runs and waits until they have ended.
    pub(crate) fn end_runs(&self, runs: &[String]) -> CaseResult {
        let mut latched = Vec::new();
        for run_id in runs {
            let stopped = self.call(RunService::stop_run(
                &self.api,
                Request::new(pb::StopRunRequest {
                    run_id: run_id.clone(),
                    ..Default::default()
                }),
            ));
            prop_assert!(stopped.is_ok(), "stop {run_id}: {stopped:?}");
            let ended = self.call(RunService::wait_run(
                &self.api,
                Request::new(pb::WaitRunRequest {
                    run_id: run_id.clone(),
                }),
            ));
            prop_assert!(
                ended
                    .as_ref()
                    .is_ok_and(|r| r.state == pb::RunState::Ended as i32),
                "wait {run_id}: {ended:?}"
            );
            // A run that ended by a trip (a lost heartbeat, a non-finite sensor, a limit)
            // latches its rig; reset it once every run is down, so later cases still
            // reach the accepted path.
            if let Ok(run) = &ended
                && ![
                    pb::EndReason::Completed as i32,
                    pb::EndReason::Stopped as i32,
                ]
                .contains(&run.end_reason)
            {
                self.tally(format!(
                    "latched by {:?}",
                    pb::EndReason::try_from(run.end_reason)
                ));
                latched.push(run.rig_id.clone());
            }
            self.book.borrow_mut().runs.push(run_id.clone());
        }
        for rig_id in latched {
            let reset = self.reset(rig_id.clone());
            prop_assert!(reset.is_ok(), "reset {rig_id}: {reset:?}");
        }
        self.state_changed();
        Ok(())
    }

    pub(crate) fn subscribe(
        &self,
        run_id: String,
        shape: &SubscribeShape,
    ) -> Result<tokio_stream::wrappers::ReceiverStream<Result<pb::TelemetryMessage, Status>>, Status>
    {
        self.call(TelemetryService::subscribe(
            &self.api,
            Request::new(pb::SubscribeRequest {
                run_id,
                decimation: shape.decimation,
                fields: shape.fields.clone(),
                from_start: shape.from_start,
            }),
        ))
    }

    /// Reads a stream to its end; every item must be Ok, and a telemetry stream of an
    /// ended run ends with its RunEnd.
    pub(crate) fn drain<T: std::fmt::Debug>(
        &self,
        stream: tokio_stream::wrappers::ReceiverStream<Result<T, Status>>,
        is_end: impl Fn(&T) -> bool,
        must_end: bool,
    ) -> CaseResult {
        let mut rx = stream.into_inner();
        let mut last_is_end = false;
        loop {
            let item = self
                .rt
                .block_on(async { tokio::time::timeout(CALL_TIMEOUT, rx.recv()).await })
                .map_err(|_| TestCaseError::fail("a stream hung"))?;
            match item {
                None => break,
                Some(Ok(v)) => last_is_end = is_end(&v),
                Some(Err(status)) => {
                    return Err(TestCaseError::fail(format!("a stream failed: {status:?}")));
                }
            }
        }
        prop_assert!(
            !must_end || last_is_end,
            "the telemetry stream ended without its RunEnd"
        );
        Ok(())
    }

    /// ReadRecording and ExportCsv of `run_id`, judged, each stream read to its end.
    pub(crate) fn read_and_export(&self, run_id: &str) -> CaseResult {
        let run_id = run_id.to_owned();
        let read = Request::new(pb::ReadRecordingRequest {
            run_id: run_id.clone(),
        });
        if let Some(stream) = self.ask(Req::Id("run_id"), self.api.read_recording(read))? {
            self.drain(stream, |_| false, false)?;
        }
        let csv = Request::new(pb::ExportCsvRequest { run_id });
        if let Some(stream) = self.ask(Req::Id("run_id"), self.api.export_csv(csv))? {
            self.drain(stream, |_| false, false)?;
        }
        Ok(())
    }

    /// A short valid run of `controller` (None if its period allows none).
    pub(crate) fn helper_run(
        &self,
        controller: &str,
        clock: pb::Clock,
    ) -> Result<Option<Result<pb::Run, Status>>, TestCaseError> {
        let Some(info) = self.controller_info(controller) else {
            return Ok(None);
        };
        if !(1e-5..=1e-2).contains(&info.period_s) {
            return Ok(None);
        }
        // An earlier run of random gains may have tripped and latched the rig: a helper
        // run needs it clear (a reset with a run going is refused, and then so is this).
        let _ = self.reset(info.rig_id.clone());
        self.state_changed();
        let request = pb::StartRunRequest {
            controller_id: controller.into(),
            trajectory: Some(pb::Trajectory {
                kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
            }),
            duration_s: info.period_s * 300.0,
            clock: clock.into(),
            simulation: None,
            ..Default::default()
        };
        Ok(Some(self.call(RunService::start_run(
            &self.api,
            Request::new(request),
        ))))
    }
}
