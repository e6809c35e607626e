//! `ckcmctl runs follow`: a run's telemetry shown live. On a terminal, a progress bar
//! for ACCELERATED runs and a live line of error figures for REALTIME ones (both on
//! stderr, redrawn at most 20 times a second); otherwise one line per batch on stdout.
//! Final metrics at the end; `--output json` prints one document when the run ends.

use crate::stdout::{out, outln};
use std::time::Duration;

use ckcm_proto::v1 as pb;
use indicatif::{ProgressBar, ProgressStyle};
use pb::run_service_client::RunServiceClient;
use pb::telemetry_service_client::TelemetryServiceClient;
use serde_json::json;

use crate::connect::Ch;
use crate::failure::Failure;
use crate::output::{self, print_json};
use crate::{text, units};

/// Running error figures over the samples received.
#[derive(Default)]
struct LiveErrors {
    samples: u64,
    sum_sq_mm2: Vec<f64>,
    max_abs_mm: Vec<f64>,
}

impl LiveErrors {
    fn add(&mut self, e_m: &[f64]) {
        if self.sum_sq_mm2.len() < e_m.len() {
            self.sum_sq_mm2.resize(e_m.len(), 0.0);
            self.max_abs_mm.resize(e_m.len(), 0.0);
        }
        for (j, e) in e_m.iter().enumerate() {
            let mm = e * 1e3;
            self.sum_sq_mm2[j] += mm * mm;
            self.max_abs_mm[j] = self.max_abs_mm[j].max(mm.abs());
        }
        self.samples += 1;
    }

    fn rms_mm(&self) -> Vec<f64> {
        self.sum_sq_mm2
            .iter()
            .map(|s| (s / self.samples.max(1) as f64).sqrt())
            .collect()
    }
}

/// Lengths in mm, each in the unit that suits it (`13.73 mm, -97.49 µm`).
fn list(values_mm: &[f64]) -> String {
    units::each(values_mm, units::mm)
}

/// What `--decimation` means for this run, said once before the samples.
fn decimation_line(run: &pb::Run, decimation: u32) -> String {
    let every = decimation.max(1);
    let rate_hz = 1.0 / (run.period_s * f64::from(every));
    let which = if every == 1 {
        "every tick".to_owned()
    } else {
        format!("one tick in {every}")
    };
    format!(
        "following {}: {which} (decimation {every}, {} of samples)",
        run.id,
        units::quantity(rate_hz, "Hz")
    )
}

/// The bar (or spinner) for this run, hidden when stderr is not a terminal.
fn bar(run: &pb::Run) -> ProgressBar {
    if run.clock == pb::Clock::Accelerated as i32 {
        let bar = ProgressBar::new(run.total_ticks);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} ticks ({eta} left)  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar
    } else {
        let bar = ProgressBar::new_spinner();
        bar.set_style(
            ProgressStyle::with_template("{spinner} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.enable_steady_tick(Duration::from_millis(100));
        bar
    }
}

/// Aborts a task when dropped, so the heartbeat stops with the follow (and with it the
/// run, if nothing else keeps it alive).
struct AbortOnDrop(tokio::task::JoinHandle<()>);

impl Drop for AbortOnDrop {
    fn drop(&mut self) {
        self.0.abort();
    }
}

/// Sends RunService.Heartbeat every `window_s / 4` until the run ends or refuses it.
fn heartbeat_task(ch: Ch, run_id: String, window_s: f64) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        let mut client = RunServiceClient::new(ch);
        let mut every = tokio::time::interval(Duration::from_secs_f64((window_s / 4.0).max(0.002)));
        every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            every.tick().await;
            let beat = client.heartbeat(pb::HeartbeatRequest {
                run_id: run_id.clone(),
            });
            match tokio::time::timeout(Duration::from_secs_f64(window_s), beat).await {
                Ok(Ok(_)) => {}
                // Ended, or lapsed: the stream tells the rest.
                Ok(Err(status)) if status.code() == tonic::Code::FailedPrecondition => return,
                Ok(Err(_)) | Err(_) => {}
            }
        }
    })
}

/// Whether a run that ended for `reason` ended in a fault, so that `runs follow` and
/// `runs start --follow` exit 3: every end but COMPLETED (all ticks done) and STOPPED
/// (StopRun) — a halt (e-stop, lost heartbeat, lease lost or taken, limit trip, plant,
/// link or rig fault, telemetry overflow, recording failure) and SHUTDOWN too (the run
/// did not finish: a script must not take its figures for a whole run's).
pub fn is_fault(reason: pb::EndReason) -> bool {
    !matches!(reason, pb::EndReason::Completed | pb::EndReason::Stopped)
}

/// The failure of a run that ended in a fault (None when it did not): its id, end reason
/// and fault text.
fn faulted(run: &pb::Run) -> Option<Failure> {
    let reason = pb::EndReason::try_from(run.end_reason).unwrap_or_default();
    is_fault(reason).then(|| {
        Failure::RunFaulted(format!(
            "{} ended {}{}",
            text::shown(&run.id),
            reason.as_str_name(),
            output::clause(": ", &text::shown(&run.fault))
        ))
    })
}

/// Follows one run until it ends.
pub async fn follow(
    ch: &Ch,
    run_id: &str,
    decimation: u32,
    from_start: bool,
    json: bool,
) -> Result<(), Failure> {
    let run = RunServiceClient::new(ch.clone())
        .get_run(pb::GetRunRequest {
            run_id: run_id.to_owned(),
        })
        .await?
        .into_inner();
    follow_run(ch, run, decimation, from_start, json).await
}

/// Follows `run` (as StartRun or GetRun returned it) until it ends; a run that ended in
/// a fault is [`Failure::RunFaulted`] after its figures are shown.
pub async fn follow_run(
    ch: &Ch,
    run: pb::Run,
    decimation: u32,
    from_start: bool,
    json: bool,
) -> Result<(), Failure> {
    let run_id = run.id.as_str();
    // The run's deadman: beat at a quarter of its window for as long as this follows,
    // from before the subscription (a run just started has its whole window left).
    let heartbeat = (run.heartbeat_window_s > 0.0 && run.state == pb::RunState::Running as i32)
        .then(|| heartbeat_task(ch.clone(), run_id.to_owned(), run.heartbeat_window_s));
    let _stop_heartbeat = heartbeat.map(AbortOnDrop);
    let mut stream = TelemetryServiceClient::new(ch.clone())
        .subscribe(pb::SubscribeRequest {
            run_id: run_id.to_owned(),
            decimation,
            fields: vec![],
            from_start,
        })
        .await?
        .into_inner();
    let bar = if json {
        ProgressBar::hidden()
    } else {
        bar(&run)
    };
    let lines = !json && bar.is_hidden();
    if !json {
        // On stderr beside the bar; on stdout as the first of the plain lines.
        let said = decimation_line(&run, decimation);
        if lines {
            outln!("{said}");
        } else {
            eprintln!("{said}");
        }
    }
    let realtime = run.clock == pb::Clock::Realtime as i32;
    let mut live = LiveErrors::default();
    let mut batches = Vec::new();
    while let Some(message) = stream.message().await? {
        match message.message {
            Some(pb::telemetry_message::Message::Batch(b)) => {
                for s in &b.samples {
                    live.add(&s.e_m);
                }
                let Some(last) = b.samples.last() else {
                    continue;
                };
                let e_mm: Vec<f64> = last.e_m.iter().map(|v| v * 1e3).collect();
                if json {
                    batches.push(json!({"first_sequence": b.first_sequence, "samples": b.samples.len(), "lost_before": b.lost_before, "last_tick": last.tick, "e_m": last.e_m}));
                } else if lines {
                    outln!(
                        "t = {:8.3} s  tick {:>8}  e = ({}){}",
                        last.t_s,
                        last.tick,
                        list(&e_mm),
                        if b.lost_before > 0 {
                            format!("  [{} lost]", b.lost_before)
                        } else {
                            String::new()
                        }
                    );
                } else if realtime {
                    bar.set_message(format!(
                        "t = {:.3} s / {:.3} s   e = ({})   rms ({})   max |e| ({})   lost {}",
                        last.t_s,
                        run.total_ticks.saturating_sub(1) as f64 * run.period_s,
                        list(&e_mm),
                        list(&live.rms_mm()),
                        list(&live.max_abs_mm),
                        b.lost_total
                    ));
                } else {
                    bar.set_position(last.tick + 1);
                    bar.set_message(format!("e = ({})", list(&e_mm)));
                }
            }
            Some(pb::telemetry_message::Message::End(end)) => {
                bar.finish_and_clear();
                let r = end.run.unwrap_or_default();
                if json {
                    print_json(
                        &json!({"batches": batches, "delivered": end.delivered, "lost_total": end.lost_total, "run": output::run_json(&r)}),
                    );
                } else {
                    outln!(
                        "ended: {} samples received, {} lost",
                        end.delivered,
                        end.lost_total
                    );
                    out!("{}", output::run_rows(std::slice::from_ref(&r)));
                }
                return faulted(&r).map_or(Ok(()), Err);
            }
            None => {}
        }
    }
    bar.abandon();
    Err(Failure::Other("the stream ended before the run did".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_decimation_is_said_with_its_sample_rate() {
        let run = pb::Run {
            id: "run-1".into(),
            period_s: 1e-3,
            ..pb::Run::default()
        };
        assert_eq!(
            decimation_line(&run, 100),
            "following run-1: one tick in 100 (decimation 100, 10.00 Hz of samples)"
        );
        assert_eq!(
            decimation_line(&run, 0),
            "following run-1: every tick (decimation 1, 1.000 kHz of samples)"
        );
        assert_eq!(list(&[13.7277, -9.749e-2]), "13.73 mm, -97.49 µm");
    }

    #[test]
    fn only_completed_and_stopped_runs_are_not_faults() {
        use pb::EndReason as R;
        for reason in [R::Completed, R::Stopped] {
            assert!(!is_fault(reason), "{reason:?}");
        }
        for reason in [
            R::Unspecified,
            R::Fault,
            R::Shutdown,
            R::Overflow,
            R::Estop,
            R::HeartbeatLost,
            R::LeaseLost,
            R::LeaseRevoked,
            R::LimitTrip,
            R::RecordingFailed,
            R::PlantLinkLost,
            R::RigEstop,
            R::RigFault,
            R::SetpointsStarved,
            R::ControllerFault,
        ] {
            assert!(is_fault(reason), "{reason:?}");
        }
        let run = pb::Run {
            id: "run-1".into(),
            end_reason: R::HeartbeatLost as i32,
            fault: "no heartbeat for 1 s\u{1b}[2J".into(),
            ..pb::Run::default()
        };
        match faulted(&run) {
            Some(Failure::RunFaulted(m)) => assert_eq!(
                m,
                "run-1 ended END_REASON_HEARTBEAT_LOST: no heartbeat for 1 s\\x1b[2J"
            ),
            other => panic!("{other:?}"),
        }
        let done = pb::Run {
            end_reason: R::Completed as i32,
            ..run
        };
        assert!(faulted(&done).is_none());
    }

    #[test]
    fn live_errors_are_rms_and_max_in_mm() {
        let mut live = LiveErrors::default();
        live.add(&[0.003, -0.001]);
        live.add(&[-0.004, 0.0]);
        let rms = live.rms_mm();
        assert!((rms[0] - (12.5f64).sqrt()).abs() < 1e-12, "{rms:?}");
        assert!((rms[1] - (0.5f64).sqrt()).abs() < 1e-12, "{rms:?}");
        assert!((live.max_abs_mm[0] - 4.0).abs() < 1e-12);
        assert!((live.max_abs_mm[1] - 1.0).abs() < 1e-12);
    }
}
